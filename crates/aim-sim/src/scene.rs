//! The scene file: acquisition overrides, targets, output format. Unknown keys are an error, so a
//! typo never silently drops an effect.
use aim_dsp::chirp::Chirp;
use aim_dsp::geometry::Acquisition;
use serde::Deserialize;

/// A whole scene.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// A name for reports.
    pub name: String,
    /// Seed for every random choice (scatterer positions, later effects).
    pub seed: u64,
    /// Acquisition parameters; anything left out takes the paper's default.
    pub acquisition: AcqSpec,
    /// Point scatterers.
    #[serde(rename = "point")]
    pub points: Vec<PointSpec>,
    /// Extended objects as rough surfaces.
    #[serde(rename = "shape")]
    pub shapes: Vec<ShapeSpec>,
    /// How the WAV is written.
    pub output: OutputSpec,
    /// Interference effects: direct path, AGC, reflectors, noise, clock (see `interference`).
    pub interference: crate::interference::InterferenceSpec,
    /// Motion effects: hand jitter, swipe speed (see `motion`).
    pub motion: crate::motion::MotionSpec,
    /// Speaker+mic frequency response (see `response_fx`).
    pub response: crate::response_fx::ResponseSpec,
    /// Thin layers between device and object: cloth, a bag (see `occluder`).
    #[serde(rename = "occluder")]
    pub occluders: Vec<crate::occluder::OccluderSpec>,
    /// Ambient noise sources: speech, music, in-band white noise (see `ambient`).
    pub ambient: Vec<crate::ambient::AmbientSpec>,
    /// A reverberant room around the device (see `room`).
    pub room: Option<crate::room::RoomSpec>,
}

/// Acquisition overrides (SI units; chirp length in ms as on the CLI).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct AcqSpec {
    /// Sample rate, Hz.
    pub sample_rate: Option<f64>,
    /// Chirp start frequency, Hz.
    pub f0: Option<f64>,
    /// Chirp end frequency, Hz.
    pub f1: Option<f64>,
    /// Chirp length, ms.
    pub chirp_ms: Option<f64>,
    /// Raised-cosine taper at each end of the chirp, ms.
    pub taper_ms: Option<f64>,
    /// Chirp period, ms.
    pub period_ms: Option<f64>,
    /// Number of chirps over the swipe.
    pub n_chirps: Option<usize>,
    /// Aperture (swipe length), m.
    pub aperture_m: Option<f64>,
    /// Nominal range of the scene centre, m.
    pub range_m: Option<f64>,
    /// Speed of sound, m/s.
    pub sound_speed: Option<f64>,
    /// Emission time of the first chirp in the recording, s (default 0.2).
    pub start_s: Option<f64>,
    /// Recording after the last chirp's period, s (default 0.1).
    pub tail_s: Option<f64>,
    /// Mic position relative to the speaker, m (default monostatic).
    pub mic_offset_m: Option<[f64; 2]>,
    /// Two devices: the recorder's clock runs this many ppm fast against the player's (a sample
    /// every 1 / (fs (1 + ppm 1e-6)) true seconds, labelled fs), within +-1000 (default 0).
    pub clock_ppm: Option<f64>,
}

/// One point scatterer.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// Along-track position, m.
    pub x: f64,
    /// Range position, m.
    pub y: f64,
    /// Reflectivity (default 1: an echo of amplitude 1 / R^2).
    #[serde(default = "one")]
    pub reflectivity: f64,
}

fn one() -> f64 {
    1.0
}

/// An extended object: scatterers inside a shape, either random (a rough surface, which gives
/// speckle; the default) or on a fine regular lattice (the paper's "array reflectors", section 4.2).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    /// rectangle, triangle, diamond, circle, hollow_rectangle, bar or polygon.
    pub kind: String,
    /// Vertices of a polygon relative to `center`, m (see `polygon`).
    pub vertices: Option<Vec<[f64; 2]>>,
    /// Centre (x, y), m; default (0, range).
    pub center: Option<[f64; 2]>,
    /// Extent along x, m; default the paper's for the kind.
    pub width: Option<f64>,
    /// Extent along y (range), m; default the paper's for the kind.
    pub height: Option<f64>,
    /// Border width of a hollow rectangle, m (default 0.05).
    pub thickness: Option<f64>,
    /// Scatterers per square centimetre (default 1.0).
    pub density_per_cm2: Option<f64>,
    /// Total reflectivity spread evenly over the scatterers (default 1 per scatterer for a rough
    /// surface; for an array, the rough surface's reflectivity per area at `density_per_cm2`).
    pub reflectivity: Option<f64>,
    /// "rough" (default: random positions, speckle) or "array" (the paper's closely spaced
    /// homogeneous reflectors: a square lattice of equal scatterers at `pitch_m`).
    pub surface: Option<String>,
    /// Lattice pitch of an "array" surface, m (default 2.5 mm: under a quarter of the shortest
    /// wavelength, so the lattice's own Bragg lobes fall outside the imaged band).
    pub pitch_m: Option<f64>,
}

/// Output format.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// "int16" (default) or "float32".
    pub format: String,
    /// Peak level of the written trace relative to full scale (default 0.5).
    pub peak: f64,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            format: "int16".into(),
            peak: 0.5,
        }
    }
}

impl Scene {
    /// The acquisition this scene describes (start_s filled in).
    pub fn acquisition(&self) -> Acquisition {
        let d = Acquisition::default();
        let a = &self.acquisition;
        let dc = Chirp::default();
        Acquisition {
            sample_rate: a.sample_rate.unwrap_or(d.sample_rate),
            chirp: Chirp {
                f0: a.f0.unwrap_or(dc.f0),
                f1: a.f1.unwrap_or(dc.f1),
                duration_s: a.chirp_ms.map_or(dc.duration_s, |v| v * 1e-3),
                taper_s: a.taper_ms.map_or(dc.taper_s, |v| v * 1e-3),
            },
            period_s: a.period_ms.map_or(d.period_s, |v| v * 1e-3),
            n_chirps: a.n_chirps.unwrap_or(d.n_chirps),
            aperture_m: a.aperture_m.unwrap_or(d.aperture_m),
            range_m: a.range_m.unwrap_or(d.range_m),
            sound_speed: a.sound_speed.unwrap_or(d.sound_speed),
            start_s: Some(a.start_s.unwrap_or(0.2)),
            mic_offset_m: a.mic_offset_m.unwrap_or([0.0, 0.0]),
        }
    }
}

/// Parses a scene from TOML text; the error names the line and key.
pub fn parse_scene(text: &str) -> Result<Scene, String> {
    toml::from_str(text).map_err(|e| format!("invalid scene: {}", e.to_string().replace('\n', " ")))
}

/// The built-in default: the paper's rectangle (25 x 18 cm) at 0.40 m, seed 1.
pub fn default_scene() -> Scene {
    parse_scene(include_str!("../default-scene.toml")).expect("built-in scene parses")
}
