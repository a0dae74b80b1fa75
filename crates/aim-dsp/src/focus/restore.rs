//! Restoring a sparse Lasso solution with a Gaussian clean beam of the flat-response range width.
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;

/// Gaussian clean beam along y whose magnitude is -3 dB (1/sqrt 2) `width_m` apart, on rows `dy`
/// apart, peak 1, cut where it is 2^-12.5 (2.5 widths each side).
pub fn clean_beam(width_m: f64, dy: f64) -> Vec<f64> {
    let s = width_m / dy; // in rows
    let half = m::ceil(2.5 * s).max(1.0) as i64;
    (-half..=half)
        .map(|t| {
            let u = t as f64 / s;
            m::exp(-2.0 * core::f64::consts::LN_2 * u * u)
        })
        .collect()
}

/// Convolves every column of a row-major complex image with a real, centred, odd-length kernel.
pub(super) fn convolve_columns(x: &[C64], rows: usize, cols: usize, k: &[f64]) -> Vec<C64> {
    let half = (k.len() / 2) as i64;
    let mut out = vec![C64::new(0.0, 0.0); x.len()];
    for r in 0..rows {
        for (t, &w) in k.iter().enumerate() {
            let rr = r as i64 + t as i64 - half;
            if rr < 0 || rr >= rows as i64 {
                continue;
            }
            let src = &x[rr as usize * cols..(rr as usize + 1) * cols];
            let dst = &mut out[r * cols..(r + 1) * cols];
            for (d, s) in dst.iter_mut().zip(src) {
                *d += s * w;
            }
        }
    }
    out
}
