//! Interference effects (the interference issue): direct speaker-to-mic path, microphone AGC,
//! background reflectors, white noise, clock offset, and the clean-space calibration recording.
//! Each only when the scene names it.
use aim_dsp::geometry::Acquisition;
use rand::rngs::SmallRng;
use serde::Deserialize;

/// Scene tables of this module (placeholders until the interference issue fills them in).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InterferenceSpec {}

/// Adds the named effects to the echo signal. Without any named effect it does nothing.
pub fn add(
    _spec: &InterferenceSpec,
    _acq: &Acquisition,
    _positions: &[[f64; 3]],
    _samples: &mut [f64],
    _rng: &mut SmallRng,
) {
}

/// The clean-space calibration recording (direct path only) when the scene describes one.
pub fn calibration(
    _spec: &InterferenceSpec,
    _acq: &Acquisition,
    _rng: &mut SmallRng,
) -> Option<Vec<f64>> {
    None
}
