//! `aim process TRACE.wav`: image a recording (docs/architecture.md section 4); several traces, or
//! `--out-dir`, image as a batch across the cores.
mod batch;

use crate::cli::process::ProcessArgs;

/// Runs `aim process`: one trace, or a batch.
pub fn run(a: &ProcessArgs) -> Result<(), String> {
    if batch::is_batch(a) {
        batch::run_batch(a)
    } else {
        crate::app::process::process(a).map(|_| ())
    }
}
