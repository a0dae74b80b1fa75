//! A `[[budget.source]]` file decoded by the caller: the simulator reads no codec itself.
//!
//! Real recordings ship as Ogg Vorbis, FLAC, MP3 or WAV of any depth; decoding them is the I/O
//! crate's job (`aim_audio::read_audio`, symphonia and hound), and aim-sim depends only on
//! aim-dsp. So the caller hands a decoder to [`super::BudgetSpec::decode_files`], which keeps
//! each file's samples in its source; without one, a source's file must be a 16-bit PCM WAV
//! (the simulator's own reader, as for `[[ambient]]`).
use std::path::Path;
use std::sync::Arc;

/// A recording at its own rate, mixed to mono (the mean of its channels).
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// Sample rate, Hz.
    pub rate: f64,
    /// The samples (shared: the scenes of a run can hold one decode).
    pub samples: Arc<[f64]>,
}

impl Clip {
    /// The mean of `channels` (each the same length; one line naming what is wrong).
    pub fn mono(rate: f64, channels: &[Vec<f64>]) -> Result<Clip, String> {
        let n = channels.first().map_or(0, Vec::len);
        if !(rate.is_finite() && rate > 0.0) {
            return Err(format!("sample rate {rate} Hz: must be positive"));
        }
        if n == 0 || channels.iter().any(|c| c.len() != n) {
            return Err("no samples (or channels of different lengths)".into());
        }
        let k = channels.len() as f64;
        let samples: Arc<[f64]> = (0..n)
            .map(|i| channels.iter().map(|c| c[i]).sum::<f64>() / k)
            .collect();
        if samples.iter().any(|v| !v.is_finite()) {
            return Err("the samples are not finite".into());
        }
        Ok(Clip { rate, samples })
    }
}

/// Reads a recording as (rate Hz, channels); the error is one line naming the file.
pub type Decoder<'a> = &'a dyn Fn(&Path) -> Result<(f64, Vec<Vec<f64>>), String>;
