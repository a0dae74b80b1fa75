//! `aim capture`, `aim devices` and `aim chirp` flags.
use aim_dsp::chirp::Waveform;
use std::path::PathBuf;

/// The chirp period of `aim capture` and `aim chirp`, ms (the paper's).
pub const DEFAULT_PERIOD_MS: f64 = 100.0;

/// Chirps in a swipe when `--seconds` is not given (the paper's 50 over 25 cm).
const DEFAULT_CHIRPS: f64 = 50.0;

/// `aim capture --period-ms`: a period in ms, or chosen by a room check before the countdown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Period {
    /// This period, ms.
    Ms(f64),
    /// The shortest period the room allows, measured before the countdown (issue 26).
    Auto,
}

impl std::fmt::Display for Period {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Period::Ms(v) => write!(f, "{v}"),
            Period::Auto => f.write_str("auto"),
        }
    }
}

/// `auto` or a number of ms (its range is checked with the capture's configuration).
pub fn parse_period(s: &str) -> Result<Period, String> {
    if s.trim().eq_ignore_ascii_case("auto") {
        return Ok(Period::Auto);
    }
    s.trim()
        .parse::<f64>()
        .map(Period::Ms)
        .map_err(|_| format!("expected a period in ms or `auto` (got {s:?})"))
}

/// `--seconds` as given, else [`DEFAULT_CHIRPS`] periods.
pub fn swipe_seconds(seconds: Option<f64>, period_ms: f64) -> f64 {
    seconds.unwrap_or(DEFAULT_CHIRPS * period_ms / 1e3)
}

/// `aim capture`: play the chirps, record the echoes, write a WAV and its sidecar.
#[derive(clap::Args, Debug, Clone)]
pub struct CaptureArgs {
    /// The WAV to write (its sidecar goes beside it, same name with .json).
    #[arg(short = 'o', long = "output", value_name = "WAV")]
    pub output: PathBuf,
    /// Length of the swipe in seconds [default: 50 chirps: 5 s at the default period, 25 cm].
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Time between chirps, ms, or `auto`: a room check of about a second before the countdown
    /// (as `aim calibrate room` measures) picks the shortest period, a multiple of 50 ms, that puts
    /// the earlier chirps' tails 33 dB under. Longer lets a reverberant room's echoes die out
    /// between chirps (docs/room.md); the hand then swipes slower, 5 mm a chirp.
    #[arg(long, default_value_t = Period::Ms(DEFAULT_PERIOD_MS), value_name = "MS|auto", value_parser = parse_period)]
    pub period_ms: Period,
    /// Input (microphone) device: an id or part of a name from `aim devices`; default device if absent.
    #[arg(long = "input", value_name = "ID")]
    pub input: Option<String>,
    /// Output (speaker) device: an id or part of a name from `aim devices`; default device if absent.
    #[arg(long = "output-device", value_name = "ID")]
    pub output_device: Option<String>,
    /// Seconds of countdown before the chirps start.
    #[arg(long, default_value_t = 3)]
    pub countdown: u32,
    /// Image the swipe while recording (sync, cancellation, dechirp per period) and write the PNG,
    /// npy and report beside the WAV the moment its last chirp's rows are in.
    #[arg(long)]
    pub process: bool,
    /// Sample rate to try first, Hz (default: 48000, then 44100).
    #[arg(long, value_name = "HZ")]
    pub rate: Option<u32>,
    /// Frames per audio callback requested from the devices (about 4800 holds under load).
    #[arg(long, default_value_t = 4800, value_name = "FRAMES")]
    pub buffer_frames: u32,
    /// Peak level of the played chirps, 0 to 1 of full scale.
    #[arg(long, default_value_t = 0.5)]
    pub volume: f64,
    /// Distance to the object's centre, m (written to the sidecar for `aim process`).
    #[arg(long, default_value_t = 0.40, value_name = "M")]
    pub range_m: f64,
    #[command(flatten)]
    pub geometry: crate::cli::geometry::GeometryArgs,
    /// Sweep schedule: up (every chirp 10 to 22 kHz, the default), down, updown (alternating) or
    /// coded (up, signs by a maximal-length code); docs/room.md measures them in reverberant
    /// rooms. Written to the sidecar.
    #[arg(long, default_value = "up", value_parser = parse_waveform)]
    pub waveform: Waveform,
    /// The input channel imaged (`--process`, `--view`, and `aim process` by the sidecar), 0-based.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub channel: usize,
    /// Keep only the imaging channel (a mono file) instead of every channel the input offers
    /// (up to 2, or the --device preset's mic count up to 8): a smaller file, no height map.
    #[arg(long)]
    pub mono: bool,
    /// Follow the capture in the viewer (countdown, progress) and show the image when it ends.
    #[arg(long)]
    pub view: bool,
    /// With --view: no window; once the trace is imaged, render the viewer offscreen to this PNG.
    #[arg(long, value_name = "PNG", requires = "view")]
    pub screenshot: Option<PathBuf>,
}

/// `aim devices`: list audio hosts and devices with the rates they support.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct DevicesArgs {}

/// `aim chirp`: write the chirp train as a 16-bit WAV, so any phone player can play it.
#[derive(clap::Args, Debug, Clone)]
pub struct ChirpArgs {
    /// The WAV to write (its sidecar goes beside it).
    #[arg(short = 'o', long = "output", value_name = "WAV")]
    pub output: PathBuf,
    /// Length of the swipe in seconds [default: 50 chirps: 5 s at the default period].
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Time between chirps, ms (as `aim capture --period-ms`; written to the sidecar).
    #[arg(long, default_value_t = DEFAULT_PERIOD_MS, value_name = "MS")]
    pub period_ms: f64,
    /// Sample rate of the file, Hz.
    #[arg(long, default_value_t = 48_000, value_name = "HZ")]
    pub rate: u32,
    /// Silence before the first chirp, s (time to start the recorder and the swipe).
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    pub lead_in: f64,
    /// Peak level of the chirps, 0 to 1 of full scale.
    #[arg(long, default_value_t = 0.5)]
    pub volume: f64,
    /// The geometry of the device that will play and record (written to the sidecar).
    #[command(flatten)]
    pub geometry: crate::cli::geometry::GeometryArgs,
    /// Sweep schedule: up (the default), down, updown (alternating) or coded (up, signs by a
    /// maximal-length code). Written to the sidecar,
    /// so `aim process` of a recording of the file needs that sidecar (or `--waveform`).
    #[arg(long, default_value = "up", value_parser = parse_waveform)]
    pub waveform: Waveform,
}

impl CaptureArgs {
    /// The input channels these flags ask for, with `mics` the preset's mic count (it narrows
    /// how many are opened).
    pub fn input_channels(&self, mics: Option<usize>) -> aim_audio::capture::stream::InputChannels {
        use aim_audio::capture::stream::{InputChannels, Keep, MAX_INPUT_CHANNELS};
        let most = usize::from(MAX_INPUT_CHANNELS);
        InputChannels {
            imaging: self.channel,
            keep: if self.mono { Keep::One } else { Keep::All },
            // At least up to the imaging channel: --channel 3 opens 4 channels.
            want: mics
                .unwrap_or(usize::from(InputChannels::default().want))
                .max(self.channel.saturating_add(1))
                .min(most) as u16,
        }
    }
}

/// `--waveform`'s parser: a name of [`Waveform::name`].
pub fn parse_waveform(s: &str) -> Result<Waveform, String> {
    Waveform::parse(s).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_period_is_ms_or_auto() {
        assert_eq!(parse_period("150"), Ok(Period::Ms(150.0)));
        assert_eq!(parse_period(" Auto "), Ok(Period::Auto));
        let e = parse_period("fast").unwrap_err();
        assert!(e.contains("`auto`"), "{e}");
        // The default reads back through the parser as clap shows it.
        assert_eq!(
            parse_period(&Period::Ms(DEFAULT_PERIOD_MS).to_string()),
            Ok(Period::Ms(DEFAULT_PERIOD_MS))
        );
    }
}
