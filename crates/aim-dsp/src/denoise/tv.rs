//! Total-variation denoising (Rudin, Osher, Fatemi): u = argmin ||u - f||^2 / 2 + weight TV(u),
//! by Chambolle's projection algorithm (2004): p <- (p + tau grad(div p - f / weight)) /
//! (1 + tau |grad(div p - f / weight)|), u = f - weight div p, tau = 1/8 (its convergence bound).
//! A piecewise-smooth prior: speckle within an object flattens, its edges stay.
use crate::m;
use alloc::vec;
use alloc::vec::Vec;

/// TV-denoised `f` (rows x cols) with `weight` (image units times a pixel), `iters` iterations.
pub fn tv(f: &[f64], rows: usize, cols: usize, weight: f64, iters: usize) -> Vec<f64> {
    let n = rows * cols;
    if !(weight > 0.0) || n == 0 {
        return f.to_vec();
    }
    let tau = 0.125;
    let (mut px, mut py) = (vec![0.0; n], vec![0.0; n]);
    let mut d = vec![0.0; n];
    for _ in 0..iters {
        div(&px, &py, rows, cols, &mut d);
        for v in d.iter_mut().zip(f) {
            *v.0 -= v.1 / weight;
        }
        for r in 0..rows {
            for c in 0..cols {
                let i = r * cols + c;
                let (gx, gy) = grad(&d, rows, cols, r, c);
                let norm = 1.0 + tau * m::sqrt(gx * gx + gy * gy);
                px[i] = (px[i] + tau * gx) / norm;
                py[i] = (py[i] + tau * gy) / norm;
            }
        }
    }
    div(&px, &py, rows, cols, &mut d);
    f.iter().zip(&d).map(|(v, dv)| v - weight * dv).collect()
}

/// The forward-difference gradient of `x` at (r, c), zero across the last column / row (the
/// boundary condition `div` is the negative adjoint of).
pub(super) fn grad(x: &[f64], rows: usize, cols: usize, r: usize, c: usize) -> (f64, f64) {
    let i = r * cols + c;
    let gx = if c + 1 < cols { x[i + 1] - x[i] } else { 0.0 };
    let gy = if r + 1 < rows {
        x[i + cols] - x[i]
    } else {
        0.0
    };
    (gx, gy)
}

/// The divergence of (px, py), the negative adjoint of the forward-difference gradient.
pub(super) fn div(px: &[f64], py: &[f64], rows: usize, cols: usize, out: &mut [f64]) {
    for r in 0..rows {
        for c in 0..cols {
            let i = r * cols + c;
            let dx = if c + 1 < cols { px[i] } else { 0.0 } - if c > 0 { px[i - 1] } else { 0.0 };
            let dy =
                if r + 1 < rows { py[i] } else { 0.0 } - if r > 0 { py[i - cols] } else { 0.0 };
            out[i] = dx + dy;
        }
    }
}
