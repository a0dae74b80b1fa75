//! Interpolation helpers: linear in 1-D, bilinear on regular grids. Out-of-range reads give zero.
use crate::C64;

/// Linear interpolation of uniformly sampled `y` (first sample at x0, spacing dx) at x; 0 outside.
pub(crate) fn linear_c(y: &[C64], x0: f64, dx: f64, x: f64) -> C64 {
    let u = (x - x0) / dx;
    if !(u >= 0.0) || u > (y.len() as f64 - 1.0) || y.is_empty() {
        return C64::new(0.0, 0.0);
    }
    let i = (u as usize).min(y.len().saturating_sub(2));
    if y.len() == 1 {
        return y[0];
    }
    let t = u - i as f64;
    y[i] * (1.0 - t) + y[i + 1] * t
}

/// Bilinear interpolation of a row-major grid (rows along y) at fractional (row, col); 0 outside.
pub(crate) fn bilinear(grid: &[f64], rows: usize, cols: usize, r: f64, c: f64) -> f64 {
    if rows == 0
        || cols == 0
        || !(r >= 0.0)
        || !(c >= 0.0)
        || r > (rows - 1) as f64
        || c > (cols - 1) as f64
    {
        return 0.0;
    }
    let r0 = (r as usize).min(rows.saturating_sub(2));
    let c0 = (c as usize).min(cols.saturating_sub(2));
    let (r1, c1) = ((r0 + 1).min(rows - 1), (c0 + 1).min(cols - 1));
    let (tr, tc) = (r - r0 as f64, c - c0 as f64);
    let g = |i: usize, j: usize| grid[i * cols + j];
    (1.0 - tr) * ((1.0 - tc) * g(r0, c0) + tc * g(r0, c1))
        + tr * ((1.0 - tc) * g(r1, c0) + tc * g(r1, c1))
}
