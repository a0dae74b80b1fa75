//! `aim view` flags.
use std::path::PathBuf;

/// Flags of `aim view`.
#[derive(Debug, Clone, clap::Args)]
pub struct ViewArgs {
    /// The recording (WAV) to image, or an image (.npy) to show.
    pub input: Option<PathBuf>,
    /// `aim process` flags for the image, as one string, e.g. "--no-cancel --looks 1".
    #[arg(long, value_name = "FLAGS", allow_hyphen_values = true)]
    pub set: Option<String>,
    /// Compare: `aim process` flags of a second configuration on top of --set, shown beside the
    /// first at the same scale, e.g. --compare=--no-autofocus.
    #[arg(long, value_name = "FLAGS", allow_hyphen_values = true)]
    pub compare: Option<String>,
    /// Render the first complete frame (after processing) to this PNG offscreen and exit.
    #[arg(long, value_name = "PNG")]
    pub screenshot: Option<PathBuf>,
    /// Window (or screenshot) size in points, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x800")]
    pub size: String,
    /// With --screenshot: then toggle autofocus and print the time to the first image, the
    /// re-process time and the frame times.
    #[arg(long)]
    pub timings: bool,
    /// Show dB (20 log10) instead of linear magnitude.
    #[arg(long)]
    pub db: bool,
    /// The grayscale colour map.
    #[arg(long)]
    pub gray: bool,
    /// Each channel's mic as "X,Y,Z;X,Y,Z", m relative to the speaker, for the height layer (as
    /// `aim process --mic-positions`) [default: the --device preset's, else the sidecar's mics_m].
    #[arg(long, value_parser = crate::cli::process::parse_mic_positions, allow_hyphen_values = true)]
    pub mic_positions: Option<crate::cli::process::MicPositions>,
    /// Start with the height layer shown (a two-mic recording with both mics' positions).
    #[arg(long)]
    pub height: bool,
}
