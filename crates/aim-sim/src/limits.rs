//! The bounds of every scene value (`aim_sim::scene::limits`, re-exported there): its own
//! module so that the effects (interference's calibration table) use them without importing the scene.
/// Sample rate, Hz: 8 kHz (a phone's lowest) to 384 kHz (the highest audio interfaces).
pub const SAMPLE_RATE_HZ: (f64, f64) = (8_000.0, 384_000.0);
/// Chirps per swipe (the CLI's limit too): 10 000 at 100 ms is a 17-minute swipe.
pub const MAX_CHIRPS: usize = 10_000;
/// Samples of the rendered recording: 2^27 (47 minutes at 48 kHz; 1 GiB as f64).
pub const MAX_SAMPLES: f64 = (1u64 << 27) as f64;
/// Scatterers in the scene: 10^6 (the paper's shapes at the default density hold about 500).
pub const MAX_SCATTERERS: f64 = 1e6;
/// Scatterer echoes rendered (scatterers x chirps): 2 10^7, each a chirp's worth of samples
/// (about a minute of rendering on one core).
pub const MAX_SCATTERER_ECHOES: f64 = 2e7;
/// Seconds before the first chirp and after the last one: up to 60 s each.
pub const MAX_PAD_S: f64 = 60.0;
/// Positions, sizes and ranges, m: within 50 m of the device.
pub const MAX_M: f64 = 50.0;
/// Speed of sound, m/s: 100 to 2000 (air 331 to 355, water 1480).
pub const SOUND_SPEED: (f64, f64) = (100.0, 2000.0);
/// Recorder clock offset, ppm: +-1000 (two audio clocks are within +-100 or so).
pub const MAX_CLOCK_PPM: f64 = 1000.0;
/// Mics (channels) of one recording: 8 (laptop arrays hold 2 to 4, phones 2 or 3).
pub const MAX_MICS: usize = 8;
/// Smallest lattice pitch of an "array" surface, m (0.1 mm).
pub const MIN_PITCH_M: f64 = 1e-4;
