//! Total-variation despeckling of the log amplitude at full resolution. Speckle is multiplicative;
//! in the log it is additive, with a variance theory gives: psi1(L) / 4 for the amplitude of an
//! L-look intensity (pi^2 / 24 single-look), psi1 the trigamma function. So no weight is tuned:
//! the discrepancy principle sets it, u = argmin TV(u) subject to ||u - log f||^2 <= N var, solved
//! by Chambolle and Pock's primal-dual algorithm (2011, their algorithm 1: the dual step projects
//! onto the unit ball, the primal step onto the residual ball, theta = 1).
//!
//! Correlation: the grid is finer than a resolution cell, so neighbouring speckle samples are
//! correlated. The ball's radius is the noise's expected energy, N var, which correlation does not
//! change (each pixel's marginal variance is still psi1(L) / 4); it only widens the energy's
//! spread, by a relative sd of sqrt(2 cell / N) (about 7 % at 161 x 101 and 6.9 x 5.7 pixels a cell).
use super::tv::{div, grad};
use crate::m;
use alloc::vec;
use alloc::vec::Vec;

/// The variance of the log amplitude of L-look speckle: psi1(L) / 4.
pub fn log_amplitude_variance(looks: f64) -> f64 {
    trigamma(looks.max(1.0)) / 4.0
}

/// psi1(x) for x > 0: the recurrence psi1(x) = psi1(x + 1) + 1 / x^2 up to x >= 6, then the
/// asymptotic series (error under 1e-10 there).
fn trigamma(mut x: f64) -> f64 {
    let mut acc = 0.0;
    while x < 6.0 {
        acc += 1.0 / (x * x);
        x += 1.0;
    }
    let x2 = 1.0 / (x * x);
    acc + 1.0 / x
        + x2 / 2.0
        + x2 / x * (1.0 / 6.0 - x2 * (1.0 / 30.0 - x2 * (1.0 / 42.0 - x2 / 30.0)))
}

/// Despeckled magnitudes of `mag` (rows x cols): TV of the log amplitude within the discrepancy
/// ball of log variance `var`, `iters` primal-dual iterations. Zeros stay zero; the result is
/// exp of the solution (a geometric mean: the same scale factor on all speckle, which the
/// pipeline's normalisation removes).
pub fn log_tv(mag: &[f64], rows: usize, cols: usize, var: f64, iters: usize) -> Vec<f64> {
    let n = rows * cols;
    let max = super::finite_peak(mag);
    if n == 0 || mag.len() != n || !(max > 0.0) || !(var > 0.0) {
        return mag.to_vec();
    }
    let ln = |x: f64| m::log10(x) * core::f64::consts::LN_10;
    // Exact zeros (an earlier cut) and non-finite pixels sit at -120 dB of the peak in the log.
    let tiny = max * 1e-6;
    let f: Vec<f64> = mag
        .iter()
        .map(|&v| ln(if v.is_finite() && v > tiny { v } else { tiny }))
        .collect();
    let radius2 = n as f64 * var;
    // Steps with tau sigma ||grad||^2 < 1 (||grad||^2 <= 8).
    let (tau, sigma) = (0.35, 0.35);
    let mut u = f.clone();
    let mut bar = f.clone();
    let (mut px, mut py) = (vec![0.0; n], vec![0.0; n]);
    let mut d = vec![0.0; n];
    for _ in 0..iters {
        // Dual: p <- proj_{|p| <= 1}(p + sigma grad bar).
        for r in 0..rows {
            let row = r * cols;
            for c in 0..cols {
                let i = row + c;
                let (gx, gy) = grad(&bar, rows, cols, r, c);
                let (qx, qy) = (px[i] + sigma * gx, py[i] + sigma * gy);
                let norm2 = qx * qx + qy * qy;
                let s = if norm2 > 1.0 {
                    1.0 / m::sqrt(norm2)
                } else {
                    1.0
                };
                px[i] = qx * s;
                py[i] = qy * s;
            }
        }
        // Primal: u <- proj_ball(u + tau div p), the ball around f of radius^2 N var.
        div(&px, &py, rows, cols, &mut d);
        let mut e2 = 0.0;
        for (di, (ui, fi)) in d.iter_mut().zip(u.iter().zip(&f)) {
            *di = ui + tau * *di - fi;
            e2 += *di * *di;
        }
        let k = if e2 > radius2 {
            m::sqrt(radius2 / e2)
        } else {
            1.0
        };
        for i in 0..n {
            let new = f[i] + k * d[i];
            bar[i] = 2.0 * new - u[i];
            u[i] = new;
        }
    }
    u.iter()
        .zip(mag)
        .map(|(&v, &o)| if o == 0.0 { 0.0 } else { m::exp(v) })
        .collect()
}

/// The total variation of `u` (isotropic, forward differences), for the tests.
#[cfg(test)]
pub(crate) fn total_variation(u: &[f64], rows: usize, cols: usize) -> f64 {
    let mut t = 0.0;
    for r in 0..rows {
        for c in 0..cols {
            let (gx, gy) = grad(u, rows, cols, r, c);
            t += m::sqrt(gx * gx + gy * gy);
        }
    }
    t
}
