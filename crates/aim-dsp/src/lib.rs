#![doc = include_str!("../README.md")]
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(unsafe_code)]
#![warn(missing_docs)]
#![deny(unreachable_pub)]
// `!(x > 0.0)` is meant: it also rejects NaN, which `x <= 0.0` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

extern crate alloc;

// The ambient stage and the height map use std's float methods and formatting (they serve the
// pipeline, itself std-only).
#[cfg(feature = "std")]
pub mod ambient;
pub mod autofocus;
pub mod backprojection;
pub mod cancel;
pub mod chirp;
mod czt;
pub mod dechirp;
pub mod denoise;
mod error;
pub mod fft;
pub mod focus;
pub mod geometry;
#[cfg(feature = "std")]
pub mod height;
pub mod image;
pub mod imaging;
mod interp;
pub mod lasso;
pub mod matched;
pub mod metrics;
pub mod multilook;
#[cfg(feature = "std")]
pub mod pipeline;
pub mod quality;
pub mod response;
pub mod rma;
mod scratch;
mod spectra;
#[cfg(feature = "std")]
pub mod stream;
pub mod sync;
pub mod taper;

pub use error::DspError;
// The bistatic former lives beside the monostatic one (rma/), at its own path too.
pub use num_complex::Complex64 as C64;
pub use rma::bistatic;

// The types a user of the library meets, at the crate root (the modules keep their full paths).
pub use autofocus::{AutofocusMethod, AutofocusOptions, AutofocusReport};
pub use cancel::{CancelMethod, CancelReport};
pub use chirp::Chirp;
pub use dechirp::{DechirpMode, IfMatrix};
pub use fft::Fft;
pub use focus::{FocusConfig, FocusMethod};
pub use geometry::{Acquisition, Window};
pub use image::Image;
pub use metrics::{Outline, PointScore, ShapeScore};
#[cfg(feature = "std")]
pub use pipeline::{run, Config, Former, Output, Report};
pub use response::{Parametric, Response};
pub use spectra::RangeSpectra;

/// Research-only items for crates/aim-lab (the figure scripts), not part of the product API: the
/// Lasso stage's 2-D kernel and output form ([`FocusConfig::research_mut`]), the 2-D operator,
/// and the synthetic autofocus data the tests use.
#[cfg(feature = "experimental")]
pub mod experimental {
    pub use crate::autofocus::testdata;
    pub use crate::focus::{FocusResearch, KernelMode, Restore};
    pub use crate::lasso::{Kernel2d, PointOperator2d};
}

/// e^{j ph}: the unit phasor every stage builds its phase factors from.
pub fn cis(ph: f64) -> C64 {
    C64::new(m::cos(ph), m::sin(ph))
}

/// Maths for no_std and std alike: the platform's libm with `std` (faster), the `libm` crate without.
#[allow(unused_imports, dead_code)]
pub(crate) mod m {
    #[cfg(not(feature = "std"))]
    pub(crate) use libm::{atan2, ceil, cos, exp, fabs, floor, log10, round, sin, sqrt};

    #[cfg(feature = "std")]
    mod fast {
        macro_rules! f1 {
            ($($name:ident => $method:ident),*) => {$(
                #[inline]
                pub(crate) fn $name(x: f64) -> f64 {
                    x.$method()
                }
            )*};
        }
        f1!(ceil => ceil, cos => cos, exp => exp, fabs => abs, floor => floor, log10 => log10,
            round => round, sin => sin, sqrt => sqrt);
        #[inline]
        pub(crate) fn atan2(y: f64, x: f64) -> f64 {
            y.atan2(x)
        }
    }
    #[cfg(feature = "std")]
    pub(crate) use fast::*;

    /// Median (sorts in place; the mean of the middle two for an even count); None for an empty
    /// slice.
    pub(crate) fn median(v: &mut [f64]) -> Option<f64> {
        if v.is_empty() {
            return None;
        }
        v.sort_unstable_by(f64::total_cmp);
        let n = v.len();
        Some(if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        })
    }
}
