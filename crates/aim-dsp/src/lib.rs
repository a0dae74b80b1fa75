//! Signal core of `aim`: acoustic synthetic-aperture imaging after the AIM paper (MobiSys 2018).
//!
//! One stage per module, plain functions over owned buffers. `no_std` + `alloc` without the default
//! `std` feature (an in-crate FFT replaces rustfft, timings are not taken). No I/O, no printing, and
//! finite input never panics: bad input comes back as [`DspError`].
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]

extern crate alloc;

pub mod backprojection;
pub mod chirp;
pub mod dechirp;
pub mod error;
pub mod fft;
pub mod geometry;
pub mod image;
pub mod interp;
pub mod lasso;
pub mod matched;
pub mod metrics;
pub mod multilook;
#[cfg(feature = "std")]
pub mod pipeline;
pub mod response;
pub mod rma;
pub mod spectra;
pub mod sync;

pub use error::DspError;
pub use num_complex::Complex64 as C64;

/// Maths for no_std and std alike.
#[allow(unused_imports)]
pub(crate) mod m {
    pub use libm::{atan2, ceil, cos, exp, fabs, floor, log10, round, sin, sqrt};
}
