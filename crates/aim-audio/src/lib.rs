//! Audio I/O for `aim`: WAV read and write (hound), the trace sidecar, and live capture (cpal).
#![forbid(unsafe_code)]

pub mod capture;
pub mod capture_align;
pub mod capture_signal;
pub mod capture_stream;
pub mod capture_writer;
pub mod decode;
pub mod devices;
pub mod npy;
pub mod presets;
pub mod sidecar;
pub mod wav;

pub use capture::{Capture, CaptureConfig, CaptureReport, Progress};
pub use capture_signal::interrupt_flag;
pub use capture_stream::Speaker;
pub use decode::{read_audio, AudioInfo, Decoded};
pub use devices::{find_device, list_devices, CaptureError, Direction};
pub use sidecar::Sidecar;
pub use wav::{read_wav, write_wav, AudioError, SampleFormat, Wav};
