//! The focus and denoise stage (the paper's section 5) with a measured speaker+mic response.
//! Default ([`FocusMethod::Auto`]): [`equalise`] the range spectra always, then [`clean_stage`]
//! only when the image is point-like ([`point_like`]); the paper's Lasso ([`stage`]) and the
//! others stay selectable. Why, with the measurements: docs/focus.md.
//!
//! Point response, the paper's way: a point is simulated through the measured response and imaged
//! by the same former on the same window and frequency grid as the data. The point's range spectra
//! are written analytically (what the dechirp gives for one point, see `spectra`):
//! `S(n, f) = H(f) w(f) e^{-j 2 pi f (R_tx + R_rx) / c} / (R_tx R_rx)`, with `w` the chirp's own
//! raised-cosine envelope at the instant it sweeps through f. The point sits on the pixel centre
//! nearest the window centre, and the column through that pixel, centred on it, is the kernel
//! ([`kernel_of`]).
//!
//! Output: the Lasso solution X is a set of sparse spikes (a point becomes about one pixel). Shown
//! raw it looks like stars, so by default each column of X is *restored* with a Gaussian beam whose
//! -3 dB width is the flat-response range resolution of the band (0.886 c / 2B), as the CLEAN
//! algorithms the paper cites restore their components with a "clean beam": the image then shows
//! what a flat device would have shown, without the response's smear and with the noise the Lasso
//! removed. [`Restore::Sparse`] returns |X| as it is.
mod clean;
mod config;
mod equalise;
mod lasso;
mod point;
mod restore;
mod stage;
#[cfg(test)]
mod tests;

pub use config::{FocusConfig, FocusMethod, FocusReport, FocusResearch, KernelMode, Restore};
pub use equalise::{equalise, inversion_warnings, EQUALISE_REL};
pub use lasso::{focus_image, focus_image_with, Focused};
pub use point::{
    band_of, centre_pixel, kernel_2d_of, kernel_at, kernel_of, point_kernel, point_recording,
    point_spectra, taps_for, PointKernel,
};
pub use restore::clean_beam;
pub use stage::{clean_stage, stage};

use crate::geometry::Acquisition;
use crate::image::ComplexImage;
use crate::m;
use alloc::vec::Vec;

/// A scene is point-like when at least this share of its full-band image's energy lies within
/// one resolution cell (c / 2B along y, lambda_c R / 2L along x) of its brightest pixel: an
/// isolated point puts 0.82 to 0.85 there (the equalised sinc's main lobe), the five shapes of
/// the paper's set 0.09 to 0.17 through all ten test responses (docs/focus.md). The half-maximum
/// area was tried first and failed: the triangle's single-look speckle lit only 3.2 cells.
pub const POINT_LIKE_SHARE: f64 = 0.5;

/// The share of `complex`'s energy within one resolution cell (band `band_hz`, `acq`'s centre
/// frequency, range and aperture) of its brightest pixel, and whether it makes the scene
/// point-like ([`POINT_LIKE_SHARE`]).
pub fn point_like(complex: &ComplexImage, band_hz: f64, acq: &Acquisition) -> (bool, f64) {
    let w = &complex.window;
    let e: Vec<f64> = complex.data.iter().map(|v| v.norm_sqr()).collect();
    let total: f64 = e.iter().sum();
    if !(total > 0.0) || e.len() != w.rows * w.cols {
        return (false, 0.0);
    }
    let p = (0..e.len()).fold(0, |b, i| if e[i] > e[b] { i } else { b });
    let (pr, pc) = (p / w.cols, p % w.cols);
    let c = acq.sound_speed;
    let fc = 0.5 * (acq.chirp.f0 + acq.chirp.f1);
    let cell_y = c / (2.0 * band_hz.max(1.0));
    let cell_x = (c / fc) * acq.range_m / (2.0 * acq.aperture_m.max(1e-6));
    let (hy, hx) = (
        m::ceil(cell_y / w.dy()) as usize,
        m::ceil(cell_x / w.dx()) as usize,
    );
    let mut near = 0.0;
    for r in pr.saturating_sub(hy)..(pr + hy + 1).min(w.rows) {
        for col in pc.saturating_sub(hx)..(pc + hx + 1).min(w.cols) {
            near += e[r * w.cols + col];
        }
    }
    let share = near / total;
    (share >= POINT_LIKE_SHARE, share)
}
