//! A recording's spectrogram (dB, Hann window) and a decimated min/max envelope of its waveform,
//! made in the worker thread so the UI only uploads them.
use aim_dsp::fft::Fft;
use aim_dsp::C64;

/// Magnitudes in dB, `frames` columns by `bins` rows (bin 0 = 0 Hz), row-major by frame.
#[derive(Debug, Clone)]
pub struct Spectrogram {
    pub frames: usize,
    pub bins: usize,
    pub db: Vec<f32>,
    /// Seconds between frames and Hz between bins.
    pub dt_s: f64,
    pub df_hz: f64,
}

/// FFT length of the spectrogram.
pub const NFFT: usize = 512;

/// At most `max_frames` frames over the whole recording (hop chosen to fit); None when shorter
/// than one FFT.
pub fn spectrogram(x: &[f64], fs: f64, max_frames: usize) -> Option<Spectrogram> {
    if x.len() < NFFT || fs <= 0.0 || max_frames == 0 {
        return None;
    }
    let hop = ((x.len() - NFFT) / max_frames.max(1)).max(NFFT / 4);
    let frames = (x.len() - NFFT) / hop + 1;
    let bins = NFFT / 2;
    let hann: Vec<f64> = (0..NFFT)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / NFFT as f64).cos())
        .collect();
    let mut fft = Fft::new();
    let mut buf = vec![C64::new(0.0, 0.0); NFFT];
    let mut db = Vec::with_capacity(frames * bins);
    for f in 0..frames {
        let s = &x[f * hop..f * hop + NFFT];
        for (b, (v, w)) in buf.iter_mut().zip(s.iter().zip(&hann)) {
            *b = C64::new(v * w, 0.0);
        }
        fft.forward(&mut buf);
        db.extend(
            buf[..bins]
                .iter()
                .map(|c| (10.0 * (c.norm_sqr() + 1e-20).log10()) as f32),
        );
    }
    Some(Spectrogram {
        frames,
        bins,
        db,
        dt_s: hop as f64 / fs,
        df_hz: fs / NFFT as f64,
    })
}

/// (min, max) of each of `n` equal slices of `x` (the waveform drawn at any zoom without aliasing).
pub fn envelope(x: &[f64], n: usize) -> Vec<(f32, f32)> {
    if x.is_empty() || n == 0 {
        return Vec::new();
    }
    let n = n.min(x.len());
    (0..n)
        .map(|i| {
            let s = &x[i * x.len() / n..((i + 1) * x.len() / n).max(i * x.len() / n + 1)];
            let lo = s.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            (lo as f32, hi as f32)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tone_peaks_in_its_bin() {
        let fs = 48_000.0;
        let f = 12_000.0;
        let x: Vec<f64> = (0..48_000)
            .map(|i| (2.0 * std::f64::consts::PI * f * i as f64 / fs).sin())
            .collect();
        let s = spectrogram(&x, fs, 100).unwrap();
        assert!(s.frames <= 101 && s.frames >= 90);
        let col = &s.db[5 * s.bins..6 * s.bins];
        let peak = col
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert_eq!(peak, (f / s.df_hz).round() as usize);
        assert!(spectrogram(&x[..100], fs, 10).is_none());
    }

    #[test]
    fn envelope_brackets_the_samples() {
        let x = [0.0, 1.0, -2.0, 3.0, 0.5, -0.5];
        let e = envelope(&x, 3);
        assert_eq!(e, vec![(0.0, 1.0), (-2.0, 3.0), (-0.5, 0.5)]);
        assert!(envelope(&[], 3).is_empty());
        assert_eq!(envelope(&x, 100).len(), 6);
    }
}
