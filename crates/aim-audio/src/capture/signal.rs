//! Ctrl-C (SIGINT, and SIGTERM) during a capture: while an [`InterruptGuard`] is alive the first
//! signal only sets its stop flag, so the capture finishes the WAV and writes the sidecar; a second
//! one exits at once with status 130. With no guard alive (before or after a capture, e.g. while
//! `--process` images the trace) a signal exits with 130 straight away, as a user expects.
use crate::capture::devices::CaptureError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static FLAG: OnceLock<Result<Arc<AtomicBool>, String>> = OnceLock::new();
static ARMED: AtomicBool = AtomicBool::new(false);

fn install() -> Result<Arc<AtomicBool>, CaptureError> {
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // Only one handler can exist per process (a `ctrlc` rule), so all captures share it.
        ctrlc::set_handler(move || {
            if !ARMED.load(Ordering::SeqCst) {
                eprintln!("\ninterrupted");
                std::process::exit(130);
            }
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

/// While alive, Ctrl-C sets [`InterruptGuard::flag`] instead of ending the process.
pub struct InterruptGuard {
    flag: Arc<AtomicBool>,
}

impl InterruptGuard {
    /// Installs the handler on first use, clears the flag and arms it.
    pub fn new() -> Result<InterruptGuard, CaptureError> {
        let flag = install()?;
        flag.store(false, Ordering::SeqCst);
        ARMED.store(true, Ordering::SeqCst);
        Ok(InterruptGuard { flag })
    }

    /// The stop flag to hand to [`crate::capture::Capture::run`].
    pub fn flag(&self) -> &AtomicBool {
        &self.flag
    }
}

impl Drop for InterruptGuard {
    fn drop(&mut self) {
        ARMED.store(false, Ordering::SeqCst);
    }
}

/// The process-wide stop flag, armed for the rest of the process (for simple programs that run
/// one capture and exit); prefer [`InterruptGuard`] when other work follows.
pub fn interrupt_flag() -> Result<Arc<AtomicBool>, CaptureError> {
    let flag = install()?;
    ARMED.store(true, Ordering::SeqCst);
    Ok(flag)
}
