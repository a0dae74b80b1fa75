//! Lopes' enhanced Lee filter (Lopes, Touzi, Nezry 1990), as SAR practice applies it to keep point
//! targets: on the intensity I over a local window with coefficient of variation Ci, and the
//! speckle's Cu = 1 / sqrt(L) and Cmax = sqrt(1 + 2 / L): Ci <= Cu (homogeneous) -> the window's
//! mean; Ci >= Cmax (a point target or a sharp edge) -> the pixel as it is; between, the mean
//! and the pixel mixed with w = exp(-damping (Ci - Cu) / (Cmax - Ci)).
//!
//! Correlation: the grid is finer than a resolution cell, so a window of n pixels holds only
//! about n / cell independent speckle samples; the window is set in resolution cells (the caller's
//! `h`), so that its Ci is estimated from several cells rather than from one cell's pixels.
use super::lee::local_filter;
use crate::m;
use alloc::vec::Vec;

/// Enhanced-Lee-filtered magnitudes of `mag` (rows x cols), window (2 h.0 + 1) x (2 h.1 + 1)
/// pixels, speckle of `looks` looks, `damping` (Lopes': 1).
pub fn enhanced_lee(
    mag: &[f64],
    rows: usize,
    cols: usize,
    h: (usize, usize),
    looks: f64,
    damping: f64,
) -> Vec<f64> {
    let l = looks.max(1.0);
    let cu = 1.0 / m::sqrt(l);
    let cmax = m::sqrt(1.0 + 2.0 / l);
    local_filter(mag, rows, cols, h, |i, mu, var| {
        let ci = m::sqrt(var) / mu;
        if ci <= cu {
            mu
        } else if ci >= cmax {
            i
        } else {
            let w = m::exp(-damping * (ci - cu) / (cmax - ci));
            mu * w + i * (1.0 - w)
        }
    })
}
