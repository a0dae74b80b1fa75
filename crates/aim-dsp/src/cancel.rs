//! Two-stage interference cancellation (the paper's section 3) and its baselines.
//! Placeholder until the interference issue: it passes the recording through and says so.
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::DspError;
use alloc::string::String;
use alloc::vec::Vec;

/// Which cancellation to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CancelMethod {
    /// Plain subtraction of the pre-recorded direct path.
    Sub,
    /// Least-squares channel estimation alone, removing taps outside the target's range span.
    Ce,
    /// Stage 1: aligned subtraction scaled per chirp (AGC).
    S1,
    /// Stage 1 then stage 2 (the default).
    S1S2,
}

/// What the cancellation did.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CancelReport {
    /// Method that ran.
    pub method: String,
    /// Energy over the echo window before over after, dB.
    pub cancellation_db: Option<f64>,
    /// Per-chirp AGC scale c of stage 1.
    pub agc_scale: Vec<f64>,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// Cancels interference in `rec` (first chirp emitted at `start_s`), using the clean-space
/// recording `direct` when given. Returns the cleaned recording.
pub fn cancel(
    rec: &[f64],
    _direct: Option<&[f64]>,
    _acq: &Acquisition,
    _start_s: f64,
    _window: &Window,
    method: CancelMethod,
    _fft: &mut Fft,
) -> Result<(Vec<f64>, CancelReport), DspError> {
    let report = CancelReport {
        method: alloc::format!("{method:?}").to_lowercase(),
        warnings: alloc::vec![
            "interference cancellation is not implemented yet: stage skipped".into()
        ],
        ..Default::default()
    };
    Ok((rec.to_vec(), report))
}
