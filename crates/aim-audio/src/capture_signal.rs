//! Ctrl-C (SIGINT, and SIGTERM) as a stop flag: the first signal asks a running capture to stop
//! cleanly (finish the WAV, write the sidecar); a second one exits at once with status 130.
use crate::devices::CaptureError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static FLAG: OnceLock<Result<Arc<AtomicBool>, String>> = OnceLock::new();

/// The process-wide interrupt flag, installing the signal handler on first use.
///
/// Only one handler can exist per process (a `ctrlc` rule), so every caller shares this flag.
/// Clear it with `store(false)` before reusing it for a second capture in the same process.
pub fn interrupt_flag() -> Result<Arc<AtomicBool>, CaptureError> {
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                eprintln!("\ninterrupted twice: exiting now");
                std::process::exit(130);
            }
        })
        .map(|_| flag)
        .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))
    })
    .clone()
    .map_err(CaptureError)
}
