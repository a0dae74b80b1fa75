//! `aim demo` flags.
use std::path::PathBuf;

/// Flags of `aim demo`.
#[derive(Debug, Clone, clap::Args)]
pub struct DemoArgs {
    /// Directory for aim-demo.wav, its sidecar and aim-demo.png.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Another scene instead of the built-in rectangle.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Speckle looks, as for `aim process`.
    #[arg(long, default_value_t = crate::cli::process::default_looks())]
    pub looks: String,
}
