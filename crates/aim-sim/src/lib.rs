#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod ambient;
mod echo;
pub mod interference;
pub mod motion;
pub mod occluder;
pub mod polygon;
pub mod render;
pub mod response_fx;
pub mod room;
pub mod scene;
pub mod shapes;
pub mod truth;

pub use render::{simulate, Simulated};
pub use scene::{default_scene, parse_scene, Scene};
