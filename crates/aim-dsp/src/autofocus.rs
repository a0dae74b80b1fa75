//! Autofocus: PGA (baseline) and MPGA (the paper's section 4) on the IF matrix.
//! Placeholder until the motion-error issue: it leaves the IF matrix as it is and says so.
use crate::dechirp::IfMatrix;
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::DspError;
use alloc::string::String;
use alloc::vec::Vec;

/// Which autofocus to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum AutofocusMethod {
    /// Phase Gradient Algorithm on image signals (baseline, section 4.1).
    Pga,
    /// Modified PGA on IF signals with quantisation compensation (section 4.3, the default).
    Mpga,
}

/// What the autofocus estimated.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct AutofocusReport {
    /// Method that ran.
    pub method: String,
    /// Estimated motion error of every chirp, m, positive when the echo path was longer than
    /// nominal; constant and linear terms removed.
    pub motion_m: Vec<f64>,
    /// Quantisation phase errors removed (at the centre frequency), rad, per chirp.
    pub quantisation_phase_rad: Vec<f64>,
    /// Iterations run.
    pub iterations: usize,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// Estimates and removes motion phase errors from `ifm` in place.
pub fn autofocus(
    _ifm: &mut IfMatrix,
    _acq: &Acquisition,
    _window: &Window,
    method: AutofocusMethod,
    _fft: &mut Fft,
) -> Result<AutofocusReport, DspError> {
    Ok(AutofocusReport {
        method: alloc::format!("{method:?}").to_lowercase(),
        warnings: alloc::vec!["autofocus is not implemented yet: stage skipped".into()],
        ..Default::default()
    })
}
