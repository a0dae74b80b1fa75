//! `aim simulate` flags.
use std::path::PathBuf;

/// Flags of `aim simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    /// Scene file (TOML; see fixtures/scenes/ and docs/scenes.md).
    pub scene: PathBuf,
    /// Output WAV; the sidecar (.json) and mask (.truth.npy) go beside it.
    #[arg(short, long, default_value = "trace.wav")]
    pub output: PathBuf,
    /// Write 32-bit float samples instead of the scene's format.
    #[arg(long)]
    pub float: bool,
}
