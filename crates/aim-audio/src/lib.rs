//! Audio I/O for `aim`: WAV read and write (hound), the trace sidecar, and live capture (cpal).
#![forbid(unsafe_code)]

pub mod sidecar;
pub mod wav;

pub use sidecar::Sidecar;
pub use wav::{read_wav, write_wav, AudioError, SampleFormat, Wav};
