//! The combined speaker+mic frequency response as a simulator effect (the focus issue): parametric
//! (dip + tilt) or read from a response CSV. Without it the chain is flat.
use aim_dsp::geometry::Acquisition;
use serde::Deserialize;

/// The `[response]` table of a scene (placeholder until the focus issue fills it in).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ResponseSpec {}

/// Filters the whole microphone signal through the response. Without a response it does nothing.
pub fn apply(_spec: &ResponseSpec, _acq: &Acquisition, _samples: &mut [f64]) -> Result<(), String> {
    Ok(())
}
