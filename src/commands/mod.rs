//! One module per command, each using `crate::app` (what several commands share), `crate::cli`
//! (the flags) and the libraries, never another command.
pub mod bench;
pub mod calibrate;
pub mod capture;
pub mod chirp;
pub mod demo;
pub mod devices;
pub mod eval;
pub mod image;
pub mod process;
pub mod simulate;
pub mod view;
