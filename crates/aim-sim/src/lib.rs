#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![deny(unreachable_pub)]

mod ambient;
pub mod budget;
mod echo;
pub mod interference;
pub mod limits;
pub mod motion;
mod occluder;
mod polygon;
mod render;
pub mod response_fx;
pub mod room;
pub mod scene;
pub mod schema;
mod shapes;
pub mod truth;

pub use render::{simulate, Simulated};
pub use scene::{default_scene, parse_scene, Scene};
