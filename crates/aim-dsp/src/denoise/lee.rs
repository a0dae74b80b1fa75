//! Lee's adaptive speckle filter (Lee 1980, as SAR practice applies it): on the intensity I,
//! out = mu + k (I - mu) over a local window, k = max(0, 1 - Cu^2 / Ci^2), with Ci the window's
//! coefficient of variation and Cu^2 = 1 / ENL the speckle's. Homogeneous areas become their mean,
//! edges and points (Ci >> Cu) keep their pixels. Box sums by summed-area tables: O(pixels).
use crate::m;
use alloc::vec;
use alloc::vec::Vec;

/// Lee-filtered magnitudes of `mag` (rows x cols), window (2 h.0 + 1) x (2 h.1 + 1) pixels,
/// speckle of `enl` equivalent looks.
pub fn lee(mag: &[f64], rows: usize, cols: usize, h: (usize, usize), enl: f64) -> Vec<f64> {
    let cu2 = 1.0 / enl.max(0.5);
    local_filter(mag, rows, cols, h, |i, mu, var| {
        let ci2 = var / (mu * mu);
        let k = if ci2 > 0.0 {
            (1.0 - cu2 / ci2).max(0.0)
        } else {
            0.0
        };
        mu + k * (i - mu)
    })
}

/// The magnitudes of a filter on the intensity that sees, per pixel, its intensity `i` and its
/// window's mean `mu` (> 0) and variance (box sums over summed-area tables); a pixel whose
/// window is all zero stays as it is. Lee's and the enhanced Lee's common frame.
pub(super) fn local_filter(
    mag: &[f64],
    rows: usize,
    cols: usize,
    h: (usize, usize),
    f: impl Fn(f64, f64, f64) -> f64,
) -> Vec<f64> {
    let int: Vec<f64> = mag.iter().map(|v| v * v).collect();
    let sq: Vec<f64> = int.iter().map(|v| v * v).collect();
    let (s1, s2) = (summed(&int, rows, cols), summed(&sq, rows, cols));
    let mut out = vec![0.0; rows * cols];
    for r in 0..rows {
        let (r0, r1) = (r.saturating_sub(h.0), (r + h.0 + 1).min(rows));
        for c in 0..cols {
            let (c0, c1) = (c.saturating_sub(h.1), (c + h.1 + 1).min(cols));
            let n = ((r1 - r0) * (c1 - c0)) as f64;
            let mu = boxsum(&s1, cols, r0, r1, c0, c1) / n;
            let var = (boxsum(&s2, cols, r0, r1, c0, c1) / n - mu * mu).max(0.0);
            let i = int[r * cols + c];
            let v = if mu > 0.0 { f(i, mu, var) } else { i };
            out[r * cols + c] = m::sqrt(v.max(0.0));
        }
    }
    out
}

/// Summed-area table with a zero row and column in front: (rows + 1) x (cols + 1).
pub(super) fn summed(v: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let w = cols + 1;
    let mut s = vec![0.0; (rows + 1) * w];
    for r in 0..rows {
        let mut run = 0.0;
        for c in 0..cols {
            run += v[r * cols + c];
            s[(r + 1) * w + c + 1] = s[r * w + c + 1] + run;
        }
    }
    s
}

/// Sum over rows r0..r1 and cols c0..c1 from a [`summed`] table.
pub(super) fn boxsum(s: &[f64], cols: usize, r0: usize, r1: usize, c0: usize, c1: usize) -> f64 {
    let w = cols + 1;
    s[r1 * w + c1] - s[r0 * w + c1] - s[r1 * w + c0] + s[r0 * w + c0]
}
