#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![deny(unreachable_pub)]

#[cfg(feature = "capture")]
pub mod capture;
pub mod decode;
mod error;
pub mod history;
pub mod limits;
pub mod npy;
pub mod ply;
#[cfg(feature = "png")]
pub mod png;
pub mod presets;
pub mod sidecar;
pub mod temp;
pub mod wav;
pub mod wav_chunks;

#[cfg(feature = "capture")]
pub use capture::devices::{find_device, list_devices, CaptureError, Direction};
#[cfg(feature = "capture")]
pub use capture::signal::interrupt_flag;
#[cfg(feature = "capture")]
pub use capture::{Capture, CaptureConfig, CaptureReport, Progress};
pub use decode::{read_audio, AudioInfo, Decoded};
pub use presets::Speaker;
pub use sidecar::Sidecar;
pub use wav::{read_wav, write_wav, AudioError, SampleFormat, Wav};
