//! The one error type of the signal core: every bad input becomes one of these, never a panic.
use alloc::string::String;
use core::fmt;

/// What went wrong, in words a user can act on.
#[derive(Debug, Clone, PartialEq)]
pub enum DspError {
    /// A parameter is out of its valid range (the message names it).
    InvalidParameter(String),
    /// The input holds NaN or infinite samples.
    NonFinite,
    /// The input is too short or empty for what was asked.
    TooShort(String),
    /// The recording holds no usable chirps.
    NoSignal(String),
    /// The run was cancelled through its context's flag (`pipeline::Context::cancel_flag`): a
    /// viewer interrupts a run its user superseded.
    Cancelled,
}

impl fmt::Display for DspError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DspError::InvalidParameter(s) => write!(f, "invalid parameter: {s}"),
            DspError::NonFinite => write!(f, "input holds NaN or infinite samples"),
            DspError::TooShort(s) => write!(f, "input too short: {s}"),
            DspError::NoSignal(s) => write!(f, "no signal: {s}"),
            DspError::Cancelled => write!(f, "cancelled"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for DspError {}

/// Checks that every sample is finite.
pub(crate) fn check_finite(x: &[f64]) -> Result<(), DspError> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(DspError::NonFinite)
    }
}

/// Checks that every complex value (an IF matrix's, an image's) is finite.
pub(crate) fn check_finite_c(x: &[crate::C64]) -> Result<(), DspError> {
    if x.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
        Ok(())
    } else {
        Err(DspError::NonFinite)
    }
}
