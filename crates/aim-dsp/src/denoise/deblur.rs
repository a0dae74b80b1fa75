//! The outline's blur undone: TV-regularised, non-negative deconvolution of the intensity with the
//! look's own intensity point response (issue 25, bar 3, "true size"; docs/focus.md section 6).
//!
//! Why: a rough object's image is its reflectivity density sigma seen through the point response
//! h, and its mean intensity is E|z|^2 = |h|^2 (*) sigma. A despeckled image is that mean, so an
//! edge is a step blurred by |h|^2 (and by the despeckler's window), and the outline at 0.3 of
//! the peak in amplitude (0.09 in intensity) lies outside the true edge: measured on seeds 1 to
//! 3 of the paper suite, `--looks 1 --denoise sva`'s rectangle edges lie 1.0 cm (range) and
//! 1.1 to 1.3 cm (across) beyond the truth, every edge, with no stray lobe at 0.3 outside the
//! object (`cargo run --release -p aim-lab --bin size_diag`).
//!
//! What: sigma = argmin_{s >= 0} ||K s - f||^2 / 2 + weight TV(s), f the intensity, K the
//! separable convolution with the intensity point response (sinc^2 of the resolution cell per
//! axis; only its main lobe where the side lobes were apodized away), solved by the Condat-Vu
//! primal-dual algorithm (Condat 2013, his algorithm 3.1): the smooth data term by its gradient,
//! TV by its dual (a projection onto the weight ball), non-negativity by a projection. Steps
//! tau (L / 2 + sigma ||grad||^2) < 1, L = ||K||^2 <= 1 (a non-negative kernel of unit sum),
//! ||grad||^2 <= 8. The amplitude returned is sqrt(sigma).
use super::tv::{div, grad};
use crate::m;
use alloc::vec;
use alloc::vec::Vec;

/// The sampled intensity point response along one axis: sinc^2(n / cell), n in pixels, out to
/// `reach` cells (1: the main lobe alone, for an axis SVA apodized), normalised to unit sum.
pub fn intensity_kernel(cell_px: f64, reach: f64) -> Vec<f64> {
    let cell = cell_px.max(1e-3);
    let half = m::floor(cell * reach).max(0.0) as isize;
    let mut k: Vec<f64> = (-half..=half)
        .map(|n| {
            let u = core::f64::consts::PI * n as f64 / cell;
            if n == 0 {
                1.0
            } else {
                let s = m::sin(u) / u;
                s * s
            }
        })
        .collect();
    let sum: f64 = k.iter().sum();
    for v in &mut k {
        *v /= sum;
    }
    k
}

/// `x` (rows x cols) convolved with `ky` along rows (y) and `kx` along cols (x), odd symmetric
/// kernels centred, zero outside the grid: a symmetric operator (its own adjoint).
pub fn convolve_separable(
    x: &[f64],
    rows: usize,
    cols: usize,
    ky: &[f64],
    kx: &[f64],
    out: &mut [f64],
) {
    let (hy, hx) = ((ky.len() / 2) as isize, (kx.len() / 2) as isize);
    let mut tmp = vec![0.0; rows * cols];
    for r in 0..rows {
        let row = &x[r * cols..(r + 1) * cols];
        for c in 0..cols {
            let lo = (c as isize - hx).max(0) as usize;
            let hi = ((c as isize + hx) as usize).min(cols - 1);
            let mut acc = 0.0;
            for (j, &v) in row.iter().enumerate().take(hi + 1).skip(lo) {
                acc += kx[(j as isize - c as isize + hx) as usize] * v;
            }
            tmp[r * cols + c] = acc;
        }
    }
    for r in 0..rows {
        let lo = (r as isize - hy).max(0) as usize;
        let hi = ((r as isize + hy) as usize).min(rows - 1);
        let o = &mut out[r * cols..(r + 1) * cols];
        o.iter_mut().for_each(|v| *v = 0.0);
        for i in lo..=hi {
            let w = ky[(i as isize - r as isize + hy) as usize];
            for (ov, &tv) in o.iter_mut().zip(&tmp[i * cols..(i + 1) * cols]) {
                *ov += w * tv;
            }
        }
    }
}

/// argmin_{s >= 0} ||K s - f||^2 / 2 + weight TV(s) (isotropic TV), K = [`convolve_separable`]
/// with `ky`, `kx`, by `iters` Condat-Vu iterations from s = f.
pub fn tv_deconvolve(
    f: &[f64],
    rows: usize,
    cols: usize,
    ky: &[f64],
    kx: &[f64],
    weight: f64,
    iters: usize,
) -> Vec<f64> {
    let n = rows * cols;
    if n == 0 || f.len() != n {
        return f.to_vec();
    }
    // tau (1/2 + 8 sigma) = 0.98 < 1.
    let (tau, sigma) = (1.0, 0.06);
    let mut x = f.to_vec();
    let (mut px, mut py) = (vec![0.0; n], vec![0.0; n]);
    let (mut kx_, mut grad_) = (vec![0.0; n], vec![0.0; n]);
    let mut d = vec![0.0; n];
    let mut bar = vec![0.0; n];
    for _ in 0..iters {
        // Primal: x <- max(0, x - tau (K^T (K x - f) + grad^T p)), grad^T = -div.
        convolve_separable(&x, rows, cols, ky, kx, &mut kx_);
        for (k, &fv) in kx_.iter_mut().zip(f) {
            *k -= fv;
        }
        convolve_separable(&kx_, rows, cols, ky, kx, &mut grad_);
        div(&px, &py, rows, cols, &mut d);
        for i in 0..n {
            let new = (x[i] - tau * (grad_[i] - d[i])).max(0.0);
            bar[i] = 2.0 * new - x[i];
            x[i] = new;
        }
        // Dual: p <- proj_{|p| <= weight}(p + sigma grad(2 x_new - x_old)).
        for r in 0..rows {
            for c in 0..cols {
                let i = r * cols + c;
                let (gx, gy) = grad(&bar, rows, cols, r, c);
                let (qx, qy) = (px[i] + sigma * gx, py[i] + sigma * gy);
                let norm = m::sqrt(qx * qx + qy * qy);
                let s = if norm > weight && norm > 0.0 {
                    weight / norm
                } else {
                    1.0
                };
                px[i] = qx * s;
                py[i] = qy * s;
            }
        }
    }
    x
}

/// The deblurred amplitude of `mag` (rows x cols): its intensity deconvolved by
/// [`tv_deconvolve`] with [`intensity_kernel`]s of `cell` (pixels, rows then cols), reaching
/// `reach` cells per axis (rows, cols), with TV weight `weight` in units of the mean intensity of
/// the pixels over `level` (the object's), `iters` iterations; then sqrt. Zeros outside stay
/// where the deconvolution puts them.
#[allow(clippy::too_many_arguments)]
pub fn deblur(
    mag: &[f64],
    rows: usize,
    cols: usize,
    cell: (f64, f64),
    reach: (f64, f64),
    level: f64,
    weight: f64,
    iters: usize,
) -> Vec<f64> {
    let n = rows * cols;
    let max = super::finite_peak(mag);
    if n == 0 || mag.len() != n || !(max > 0.0) {
        return mag.to_vec();
    }
    let f: Vec<f64> = mag
        .iter()
        .map(|&v| if v.is_finite() { v * v } else { 0.0 })
        .collect();
    let (mut s, mut k) = (0.0, 0usize);
    for &v in mag {
        if v.is_finite() && v > level {
            s += v * v;
            k += 1;
        }
    }
    let scale = if k > 0 { s / k as f64 } else { max * max };
    let fs: Vec<f64> = f.iter().map(|v| v / scale).collect();
    let ky = intensity_kernel(cell.0, reach.0);
    let kx = intensity_kernel(cell.1, reach.1);
    tv_deconvolve(&fs, rows, cols, &ky, &kx, weight, iters)
        .into_iter()
        .map(|v| m::sqrt(v.max(0.0) * scale))
        .collect()
}
