//! `aim process` flags: what to image, the acquisition overrides, each stage's switches.
use aim_dsp::dechirp::DechirpMode;
use aim_dsp::focus::FocusMethod;
use aim_dsp::geometry::Acquisition;
use aim_dsp::pipeline::Config;
use std::path::PathBuf;

/// Image former names on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormerArg {
    /// RMA for a monostatic device, back-projection when the mic sits apart (as exact there, and
    /// about 11x faster than the exact bistatic RMA: docs/phone.md).
    Auto,
    /// Range Migration Algorithm.
    Rma,
    /// Back-projection (exact reference).
    Bp,
}

/// Interference cancellation methods (the interference issue); the default is what runs
/// without `--cancel` (`aim process` and the viewer both take it from here).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum CancelArg {
    Sub,
    Ce,
    S1,
    #[default]
    S1s2,
}

/// Focus methods (the focus issue).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FocusArg {
    /// Equalise always; CLEAN with the 2-D point response only when the image is point-like (default).
    Auto,
    /// Lasso I = R X on the complex image (the paper's section 5).
    Lasso,
    /// Regularised inverse of the response on the range spectra.
    Equalise,
    /// Equalise, then CLEAN with the 2-D point response (whatever the scene).
    Clean,
}

/// Autofocus methods (the motion-error issue); the default is what runs without `--autofocus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum AutofocusArg {
    Pga,
    #[default]
    Mpga,
    /// Minimum-entropy autofocus (not the paper's).
    Entropy,
    /// Map drift over sub-apertures (not the paper's).
    MapDrift,
    /// MPGA, then minimum entropy.
    MpgaEntropy,
}

/// Dechirp modes on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DechirpArg {
    /// Whole-sample shift plus the exact fractional remainder (no quantisation error; default).
    Exact,
    /// The paper's whole-sample shift only; MPGA then removes the quantisation phase errors.
    Paper,
}

/// Acquisition flags: override the sidecar, which overrides the paper's defaults.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct AcqArgs {
    /// Chirp start frequency, Hz [default 10000].
    #[arg(long)]
    pub f0: Option<f64>,
    /// Chirp end frequency, Hz [default 22000].
    #[arg(long)]
    pub f1: Option<f64>,
    /// Chirp length, ms [default 10].
    #[arg(long)]
    pub chirp_ms: Option<f64>,
    /// Chirp period, ms [default 100].
    #[arg(long)]
    pub period_ms: Option<f64>,
    /// Sweep schedule of the train: up, down, updown or coded [default: the sidecar's, else up].
    #[arg(long, value_parser = crate::cli::capture::parse_waveform)]
    pub waveform: Option<aim_dsp::chirp::Waveform>,
    /// Number of chirps in the swipe [default 50].
    #[arg(long)]
    pub chirps: Option<usize>,
    /// Swipe length, m [default 0.25].
    #[arg(long)]
    pub aperture_m: Option<f64>,
    /// Object centre range, m [default 0.40].
    #[arg(long)]
    pub range_m: Option<f64>,
    /// Emission time of the first chirp in the recording, s [default: from the sidecar, else found].
    #[arg(long)]
    pub start_s: Option<f64>,
    /// Speed of sound, m/s [default 343].
    #[arg(long)]
    pub sound_speed: Option<f64>,
}

impl AcqArgs {
    /// Applies the flags on top of `a`.
    pub fn apply(&self, mut a: Acquisition) -> Acquisition {
        if let Some(v) = self.f0 {
            a.chirp.f0 = v;
        }
        if let Some(v) = self.f1 {
            a.chirp.f1 = v;
        }
        if let Some(v) = self.chirp_ms {
            a.chirp.duration_s = v * 1e-3;
        }
        if let Some(v) = self.period_ms {
            a.period_s = v * 1e-3;
        }
        if let Some(v) = self.waveform {
            a.waveform = v;
        }
        if let Some(v) = self.chirps {
            a.n_chirps = v;
        }
        if let Some(v) = self.aperture_m {
            a.aperture_m = v;
        }
        if let Some(v) = self.range_m {
            a.range_m = v;
        }
        if let Some(v) = self.start_s {
            a.start_s = Some(v);
        }
        if let Some(v) = self.sound_speed {
            a.sound_speed = v;
        }
        a
    }
}

/// Flags of `aim process`.
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessArgs {
    /// The recording: WAV (16/24/32-bit integer or 32-bit float), FLAC, OGG/Vorbis, MP3 or
    /// M4A/MP4 (AAC); any rate and channel count.
    pub trace: PathBuf,
    /// More recordings: with --out-dir, all are imaged in parallel across the cores.
    pub more_traces: Vec<PathBuf>,
    /// Batch output directory: each trace writes DIR/STEM.png, DIR/STEM.npy, DIR/STEM.report.json.
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// Write the image as a 2-D float32 .npy (rows = y near to far, cols = x).
    #[arg(long)]
    pub npy: Option<PathBuf>,
    /// Write the image as a PNG [default: TRACE.png when no output is named].
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Write a JSON report (window, timings, warnings, each stage's figures).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the two-mic height map (docs/height.md) as a 2-D float32 .npy on the image's grid:
    /// z in m per pixel, NaN where not confident. Needs a recording of two mics (channels 0, 1).
    #[arg(long)]
    pub height_npy: Option<PathBuf>,
    /// Write the height map as a PNG coloured by height, the legend in cm.
    #[arg(long)]
    pub height_png: Option<PathBuf>,
    /// Write the height map's confident pixels as a point cloud (ASCII PLY: MeshLab,
    /// CloudCompare, Open3D).
    #[arg(long)]
    pub ply: Option<PathBuf>,
    /// Each channel's mic as "X,Y,Z;X,Y,Z", m relative to the speaker (X along the swipe, Y
    /// towards the object, Z up), for the height map [default: the sidecar's mics_m].
    #[arg(long, value_parser = parse_mic_positions, allow_hyphen_values = true)]
    pub mic_positions: Option<MicPositions>,
    #[command(flatten)]
    pub acq: AcqArgs,
    #[command(flatten)]
    pub geometry: crate::cli::geometry::GeometryArgs,
    /// With a mic offset, image with the former midpoint approximation instead of the exact
    /// bistatic RMA (for comparison only).
    #[arg(long)]
    pub rma_midpoint: bool,
    /// Channel of a multi-channel recording [default: the sidecar's `channel` (a capture's
    /// `--channel`), else 0].
    #[arg(long)]
    pub channel: Option<usize>,
    /// Image former.
    #[arg(long, value_enum, default_value_t = default_former())]
    pub former: FormerArg,
    /// Speckle looks: sub-bands x sub-apertures, e.g. "1" (default: full resolution, the
    /// denoise stage despeckles), "3", or "3x3".
    #[arg(long, default_value_t = default_looks())]
    pub looks: String,
    /// Image window as x0,x1,y0,y1 in m [default: x -0.20..0.20, y range +- 0.125].
    #[arg(long, value_delimiter = ',', num_args = 4, allow_hyphen_values = true)]
    pub window: Option<Vec<f64>>,
    /// Pixel grid as COLSxROWS [default 161x101, 0.25 cm].
    #[arg(long, allow_hyphen_values = true)]
    pub grid: Option<String>,
    /// Grayscale PNG (as the paper shows images) instead of a perceptual colour map.
    #[arg(long)]
    pub gray: bool,
    /// Interference cancellation method.
    #[arg(long, value_enum)]
    pub cancel: Option<CancelArg>,
    /// Turn interference cancellation off.
    #[arg(long)]
    pub no_cancel: bool,
    /// The ambient stage before dechirp (docs/room.md): what the gaps between chirps hear of the
    /// room, used by the levers named here, comma-separated: weight, whiten, tones, excise; or all,
    /// or none [default none].
    #[arg(long, value_parser = aim_dsp::ambient::AmbientConfig::parse, value_name = "LEVERS")]
    pub ambient: Option<aim_dsp::ambient::AmbientConfig>,
    /// Pre-recorded direct path (from `aim calibrate direct`).
    #[arg(long)]
    pub direct: Option<PathBuf>,
    /// Autofocus method.
    #[arg(long, value_enum)]
    pub autofocus: Option<AutofocusArg>,
    /// Turn autofocus off.
    #[arg(long)]
    pub no_autofocus: bool,
    /// MPGA's space-variant stage: strips of the scene in x, each corrected with its own range
    /// error (for along-track hand motion); 0 = the paper's MPGA alone; 2 to 4 strips (more
    /// measured worse: docs/motion.md).
    #[arg(long, default_value_t = default_space_variant_bands(), value_parser = clap::value_parser!(u16).range(0..=4))]
    pub space_variant_bands: u16,
    /// Dechirp: exact fractional shift, or the paper's whole-sample shift.
    #[arg(long, value_enum, default_value_t = default_dechirp())]
    pub dechirp: DechirpArg,
    /// With --dechirp paper: skip MPGA's quantisation compensation (for comparison).
    #[arg(long)]
    pub no_quantisation_compensation: bool,
    /// Speaker+mic frequency response CSV for focus and denoise.
    #[arg(long)]
    pub response: Option<PathBuf>,
    /// Turn focus and denoise off.
    #[arg(long)]
    pub no_focus: bool,
    /// With --response: auto (equalise, plus CLEAN when the scene is point-like), the paper's
    /// Lasso (one full-resolution look), or equalise (divide the response out; keeps --looks).
    #[arg(long, value_enum, default_value_t = default_focus())]
    pub focus: FocusArg,
    /// Denoise the final image under the floor it measures from itself: none, floor (soft
    /// threshold), lee (adaptive despeckle, then the floor), tv (total variation, then the
    /// floor), lasso (the paper's Lasso; a flat device without --response), cut (zero under the
    /// floor at one false alarm per image, capped under the 0.3 outline), guard (cut at the 20 %
    /// floor, and the garrote while the floor is low); for --looks 1: logtv (TV of the log
    /// amplitude, weight from the speckle's theory, then cut), elee (enhanced Lee, isolated points
    /// kept as formed, then cut), sva (spatially variant apodization of the complex look's range
    /// side lobes, then elee), deblur (sva, then the intensity deconvolved by the look's point
    /// response with a TV prior, then cut), morph (sva, then a grey opening and closing by half
    /// a resolution cell, then cut; with more than one look the apodization is skipped: no
    /// single complex look to apodize), deblur-morph (both, in that order; issue 25's true size,
    /// docs/focus.md), contrast (morph, then each edge placed at 0.8 of the object's local
    /// interior level instead of 0.3 of the global peak, then cut), sides (contrast, then the
    /// outline's long straight sides put at their median and carried to the corners where they
    /// meet, then cut, then the edges' blur within a resolution cell outside the outline
    /// zeroed). Default: sides (Config's).
    #[arg(long, value_parser = parse_denoise)]
    pub denoise: Option<aim_dsp::denoise::DenoiseMethod>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Read the WAV in chunks and image it period by period (flat memory for a long recording;
    /// cancellation stage 2 only, no focus stage).
    #[arg(long)]
    pub stream: bool,
}

impl ProcessArgs {
    /// The defaults of the command line for one trace.
    pub fn defaults(trace: PathBuf) -> Self {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Wrap {
            #[command(flatten)]
            a: ProcessArgs,
        }
        let mut w = Wrap::parse_from(["process", "trace.wav"]).a;
        w.trace = trace;
        w
    }

    /// `aim process TRACE FLAGS...` (one token each), parsed by `aim process`'s own parser: what
    /// another command that images a recording under `aim process` flags runs (`bench -- FLAGS`).
    pub fn parse_tokens(trace: &std::path::Path, flags: &[String]) -> Result<Self, String> {
        use clap::{Args, FromArgMatches};
        let cmd = ProcessArgs::augment_args(clap::Command::new("process").no_binary_name(true));
        let argv = std::iter::once(trace.display().to_string()).chain(flags.iter().cloned());
        let one = |e: clap::Error| {
            let s = e.to_string();
            s.lines()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("bad flags")
                .trim_start_matches("error: ")
                .to_string()
        };
        let m = cmd.try_get_matches_from(argv).map_err(one)?;
        ProcessArgs::from_arg_matches(&m).map_err(one)
    }
}

/// Parses "3x3", "3" or "1" into (sub-bands, sub-apertures).
pub fn parse_looks(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--looks must look like 3x3, 3 or 1 (got '{s}')");
    let parts: Vec<&str> = s.split('x').collect();
    let n = |p: &str| {
        p.trim()
            .parse::<usize>()
            .ok()
            .filter(|&v| (1..=16).contains(&v))
            .ok_or_else(bad)
    };
    match parts.as_slice() {
        [a] => Ok((n(a)?, 1)),
        [a, b] => Ok((n(a)?, n(b)?)),
        _ => Err(bad()),
    }
}

/// `--denoise`'s value: a [`DenoiseMethod`](aim_dsp::denoise::DenoiseMethod) by name.
pub fn parse_denoise(s: &str) -> Result<aim_dsp::denoise::DenoiseMethod, String> {
    s.parse()
}

/// `--mic-positions`: each channel's mic, (x, y, z) relative to the speaker, m.
#[derive(Debug, Clone, PartialEq)]
pub struct MicPositions(pub Vec<[f64; 3]>);

/// Parses "X,Y,Z;X,Y,Z" (one triple per channel) into [`MicPositions`].
pub fn parse_mic_positions(s: &str) -> Result<MicPositions, String> {
    let bad = || {
        format!(
            "--mic-positions must look like \"0,0,0;0,0,0.14\" (X,Y,Z in m per channel; got '{s}')"
        )
    };
    s.split(';')
        .map(|t| {
            let v: Vec<f64> = t
                .split(',')
                .map(|x| x.trim().parse::<f64>().map_err(|_| bad()))
                .collect::<Result<_, _>>()?;
            match v.as_slice() {
                [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
                _ => Err(bad()),
            }
        })
        .collect::<Result<Vec<_>, _>>()
        .map(MicPositions)
}

/// Parses "COLSxROWS" into (cols, rows).
pub fn parse_grid(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--grid must be COLSxROWS, e.g. 161x101 (got '{s}')");
    let (c, r) = s.split_once('x').ok_or_else(bad)?;
    Ok((
        c.trim().parse().map_err(|_| bad())?,
        r.trim().parse().map_err(|_| bad())?,
    ))
}

/// The library's defaults, where the flags' defaults come from.
pub(crate) fn defaults() -> Config {
    Config::new(Acquisition::default())
}

/// `--looks` default: `Config`'s sub-bands x sub-apertures ("1x1").
pub fn default_looks() -> String {
    let d = defaults();
    format!("{}x{}", d.looks.sub_bands, d.looks.sub_apertures)
}

/// `--former` default: `Config`'s choice for the acquisition at hand
/// ([`aim_dsp::pipeline::FormerConfig::for_acquisition`]).
pub fn default_former() -> FormerArg {
    FormerArg::Auto
}

/// `--space-variant-bands` default: `Config`'s.
pub fn default_space_variant_bands() -> u16 {
    defaults()
        .autofocus
        .map_or(0, |o| o.space_variant_bands as u16)
}

/// `--dechirp` default: `Config`'s.
pub fn default_dechirp() -> DechirpArg {
    match defaults().dechirp {
        DechirpMode::Exact => DechirpArg::Exact,
        DechirpMode::Paper => DechirpArg::Paper,
    }
}

/// `--focus` default: `FocusConfig`'s method.
pub fn default_focus() -> FocusArg {
    match FocusMethod::default() {
        FocusMethod::Auto => FocusArg::Auto,
        FocusMethod::Lasso => FocusArg::Lasso,
        FocusMethod::Equalise => FocusArg::Equalise,
        FocusMethod::Clean => FocusArg::Clean,
    }
}
