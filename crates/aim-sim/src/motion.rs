//! Motion effects (the motion-error issue): hand jitter and swipe-speed variation. Without them the
//! trajectory is the ideal one: evenly spaced along x at y = z = 0.
use aim_dsp::geometry::Acquisition;
use rand::rngs::SmallRng;
use serde::Deserialize;

/// Scene tables of this module (placeholders until the motion issue fills them in).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MotionSpec {}

/// True speaker position (x, y, z) of every chirp.
pub fn trajectory(_spec: &MotionSpec, acq: &Acquisition, _rng: &mut SmallRng) -> Vec<[f64; 3]> {
    (0..acq.n_chirps)
        .map(|n| [acq.nominal_x(n), 0.0, 0.0])
        .collect()
}
