//! `aim calibrate response|direct|room` flags.
use std::path::PathBuf;

/// Arguments of `aim calibrate response`.
#[derive(clap::Args, Debug, Clone)]
pub struct ResponseArgs {
    /// Recording of the chirp train with a small (2x2 cm) plate in front of the device.
    #[arg(long, value_name = "W.wav", requires = "without", conflicts_with_all = ["played", "recorded"])]
    pub with: Option<PathBuf>,
    /// Recording of the chirp train without the plate (same device, same place).
    #[arg(long, value_name = "WO.wav", requires = "with")]
    pub without: Option<PathBuf>,
    /// The signal the device played (a sweep; repeated back to back is best).
    #[arg(long, value_name = "P.wav", requires = "recorded")]
    pub played: Option<PathBuf>,
    /// What the device's microphone recorded while playing it.
    #[arg(long, value_name = "R.wav", requires = "played")]
    pub recorded: Option<PathBuf>,
    /// Channel of the recording(s) to use.
    #[arg(long, default_value_t = 0)]
    pub channel: usize,
    /// Output CSV (freq_hz,gain_db); the plot goes beside it with a .png extension.
    #[arg(short = 'o', long, default_value = "response.csv")]
    pub output: PathBuf,
    /// Lowest frequency (chirp start in --with mode), Hz.
    #[arg(long, default_value_t = 10_000.0)]
    pub f0: f64,
    /// Highest frequency (chirp end in --with mode), Hz.
    #[arg(long, default_value_t = 22_000.0)]
    pub f1: f64,
    /// Smoothing band: median gain per band of this width, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub band_hz: f64,
    /// Chirp length in --with mode, ms.
    #[arg(long, default_value_t = 10.0)]
    pub chirp_ms: f64,
    /// Chirp period in --with mode, ms.
    #[arg(long, default_value_t = 100.0)]
    pub period_ms: f64,
    /// Distance to the plate in --with mode, m.
    #[arg(long, default_value_t = 0.2)]
    pub plate_m: f64,
    /// Speed of sound, m/s.
    #[arg(long, default_value_t = 343.0)]
    pub sound_speed: f64,
}

/// Flags of `aim calibrate direct`.
#[derive(Debug, Clone, clap::Args)]
pub struct DirectArgs {
    /// Output WAV of the direct path.
    #[arg(short, long, default_value = "direct.wav")]
    pub output: PathBuf,
    /// Simulate the clean-space recording of this scene instead of recording live.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Seconds to record live (2.5 s holds 20 or more chirps: the clock offset and an averaged
    /// template come from them).
    #[arg(long, default_value_t = 2.5)]
    pub seconds: f64,
    /// Input (microphone) device name, live only.
    #[arg(long)]
    pub input: Option<String>,
    /// Output (speaker) device name, live only.
    #[arg(long = "output-device")]
    pub output_device: Option<String>,
    /// Write 32-bit float samples (simulated only; default the scene's format).
    #[arg(long)]
    pub float: bool,
    /// Geometry of the live device (the speaker that plays must be the one `aim capture` uses).
    #[command(flatten)]
    pub geometry: crate::cli::geometry::GeometryArgs,
}
/// The tail level against the echo region under which the five shapes stay within 0.03 of the
/// direct path alone, dB (docs/room.md: -31.9 dB, the 0.3 s room at 100 ms, lost 0.002, but
/// -31.1 dB, the 0.5 s room at 150 ms, lost 0.038 on aim's room model; -33.7 dB, the 0.8 s room
/// at 300 ms, lost at most 0.012: the edge lies within a dB, so 2 dB of margin). The echo region
/// holds the direct path's range sidelobes, so the figure is for the project's paper-setting
/// direct path (90 dB over a unit point at 5 mm).
pub const TAIL_TARGET_DB: f64 = -33.0;

/// Flags of `aim calibrate room`.
#[derive(Debug, Clone, clap::Args)]
pub struct RoomArgs {
    /// A recording of the chirp train in the room (WAV or any decodable file, with its sidecar).
    pub trace: Option<PathBuf>,
    /// Simulate the room of this scene instead (its `[room]`, one second recorded after the train).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Tail level to reach one period later, dB under the echo region.
    #[arg(long, default_value_t = TAIL_TARGET_DB, allow_negative_numbers = true)]
    pub target_db: f64,
}
