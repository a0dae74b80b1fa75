//! Scenes and trace synthesis for `aim`.
//!
//! A scene (TOML, see `fixtures/scenes/` and `docs/scenes.md`) names point scatterers and extended
//! shapes; [`simulate`] renders the microphone signal with exact delays (the chirp is evaluated
//! analytically at every delayed sample time) and amplitudes reflectivity / R^2. Every physical effect
//! is opt-in: a scene that does not name one does not get it.
#![forbid(unsafe_code)]

pub mod ambient;
pub mod interference;
pub mod motion;
pub mod occluder;
pub mod polygon;
pub mod render;
pub mod response_fx;
pub mod scene;
pub mod shapes;
pub mod truth;

pub use render::{simulate, Simulated};
pub use scene::{default_scene, parse_scene, Scene};
