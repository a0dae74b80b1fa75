//! Temporary names for files on their way into place: hidden, beside the destination (so the
//! final rename stays on one file system), unique to the process, keeping the extension (writers
//! pick the format from it). One pattern, `.NAME.aim-tmp-PID-N.EXT`, for the binary's outputs and
//! the capture's files alike, and one counter, so no two temporaries of a process share a name.
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

static SERIAL: AtomicUsize = AtomicUsize::new(0);

/// The hidden temporary beside `dest`.
pub fn temp_for(dest: &Path) -> PathBuf {
    let n = SERIAL.fetch_add(1, Ordering::Relaxed);
    let stem = dest.file_stem().unwrap_or_default().to_string_lossy();
    let ext = dest
        .extension()
        .map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
    dest.with_file_name(format!(".{stem}.aim-tmp-{}-{n}{ext}", std::process::id()))
}
