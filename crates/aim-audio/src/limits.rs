//! Size limits of what aim-audio reads, and the bounded reads that enforce them (a link to
//! `/dev/zero` or a multi-gigabyte file is one error line, never a memory blow-up).
use crate::error::AudioError;
use std::io::Read;
use std::path::Path;

/// Bytes of an audio file read into memory: 1 GiB (an hour of 48 kHz stereo 16-bit is 0.7 GB).
pub const MAX_AUDIO_BYTES: u64 = 1 << 30;
/// Decoded samples over all channels: 2^27 (134 million, about 47 minutes of 48 kHz mono; held
/// as f64 that is 1 GiB, and every stage copies its channel a few times).
pub const MAX_SAMPLES: usize = 1 << 27;
/// Bytes of a text input (sidecar, response CSV, scene TOML, device table): 16 MiB (a sidecar
/// with every chirp's position over 10 000 chirps is about 1 MB).
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

fn io_err(path: &Path, e: std::io::Error) -> AudioError {
    match e.kind() {
        std::io::ErrorKind::NotFound => AudioError(format!("{}: no such file", path.display())),
        _ => AudioError(format!("{}: {e}", path.display())),
    }
}

/// Reads at most `max` bytes of `path`; a longer file (or an endless device) is an error naming
/// the limit, `what` saying what the file is.
pub fn read_bounded(path: &Path, max: u64, what: &str) -> Result<Vec<u8>, AudioError> {
    let f = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    if let Ok(m) = f.metadata() {
        if m.is_dir() {
            return Err(AudioError(format!(
                "{}: is a folder, not a {what}",
                path.display()
            )));
        }
    }
    let mut buf = Vec::new();
    f.take(max + 1)
        .read_to_end(&mut buf)
        .map_err(|e| io_err(path, e))?;
    if buf.len() as u64 > max {
        return Err(AudioError(format!(
            "{}: a {what} over the limit of {} MiB",
            path.display(),
            max >> 20
        )));
    }
    Ok(buf)
}

/// Reads a UTF-8 text input of at most [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path, what: &str) -> Result<String, AudioError> {
    let b = read_bounded(path, MAX_TEXT_BYTES, what)?;
    String::from_utf8(b)
        .map_err(|_| AudioError(format!("{}: a {what} must be UTF-8 text", path.display())))
}
