//! Greedy coordinate descent for the column Lasso `min ||I - R x||^2 + lambda ||x||_1`.
//!
//! R is the same cropped convolution for every column, so its Gram matrix G = R^H R is built once:
//! banded (|i - j| < taps), Toeplitz inside, exact at the image edges (prefix sums over the
//! kernel's lagged products, so each entry is O(1)). Each column keeps q = R^H (I - R x); a
//! coordinate's exact minimiser is `soft(x_i + q_i / G_ii, lambda / (2 G_ii))`, and moving it by d
//! updates q by `-G[:, i] d` over the band only. The coordinate updated next is the one that
//! violates the KKT conditions most (Gauss-Southwell): on a point the first update is the point's
//! own pixel, not the first row above the threshold, which is what keeps oversampled grids (adjacent
//! rows nearly collinear) from splitting the point. It stops when the largest violation is at most
//! `kkt_tol * lambda`: the stop rule is optimality itself.
use super::fista::residual_energy;
use super::{l1, soft_threshold, LassoOptions, LassoStats, LinOp, PointOperator};
use crate::C64;
use alloc::vec;
use alloc::vec::Vec;

/// The banded Gram matrix of one column's R: `col[i][d + taps - 1] = G[i + d][i]`.
struct Gram {
    rows: usize,
    taps: usize,
    g: Vec<C64>,
}

impl Gram {
    fn new(rows: usize, kernel: &[C64], centre: usize) -> Self {
        let taps = kernel.len();
        let width = 2 * taps - 1;
        // prefix[d][t] = sum_{u < t} conj(k[u - d]) k[u], d in -(taps-1)..=taps-1.
        let mut prefix = vec![C64::new(0.0, 0.0); width * (taps + 1)];
        for di in 0..width {
            let d = di as isize - (taps as isize - 1);
            let base = di * (taps + 1);
            for t in 0..taps {
                let u = t as isize - d;
                let v = if (0..taps as isize).contains(&u) {
                    kernel[u as usize].conj() * kernel[t]
                } else {
                    C64::new(0.0, 0.0)
                };
                prefix[base + t + 1] = prefix[base + t] + v;
            }
        }
        let mut g = vec![C64::new(0.0, 0.0); rows * width];
        for i in 0..rows {
            // Taps t of column i land on row i + t - centre, which must lie in the image.
            let lo = (centre as isize - i as isize).max(0) as usize;
            let hi = ((rows + centre) as isize - i as isize).clamp(0, taps as isize) as usize;
            for di in 0..width {
                let d = di as isize - (taps as isize - 1);
                let j = i as isize + d;
                if !(0..rows as isize).contains(&j) || hi <= lo {
                    continue;
                }
                let base = di * (taps + 1);
                g[i * width + di] = prefix[base + hi] - prefix[base + lo];
            }
        }
        Gram { rows, taps, g }
    }

    fn diag(&self, i: usize) -> f64 {
        self.g[i * (2 * self.taps - 1) + self.taps - 1].re
    }

    /// q[j] -= G[j][i] * delta over the band of i.
    fn update(&self, q: &mut [C64], i: usize, delta: C64) {
        let width = 2 * self.taps - 1;
        let h = self.taps as isize - 1;
        let j0 = (i as isize - h).max(0) as usize;
        let j1 = (i + self.taps).min(self.rows);
        let col = &self.g[i * width..(i + 1) * width];
        let d0 = (j0 as isize - i as isize + h) as usize;
        for (qj, g) in q[j0..j1].iter_mut().zip(&col[d0..]) {
            *qj -= g * delta;
        }
    }
}

/// KKT violation of coordinate i (0 when optimal): `|2 q_i| - lambda` off the support, `|2 q_i -
/// lambda x_i / |x_i||` on it.
fn violation(q: C64, x: C64, lambda: f64) -> f64 {
    let a = x.norm();
    if a == 0.0 {
        (2.0 * q.norm() - lambda).max(0.0)
    } else {
        (q * 2.0 - x * (lambda / a)).norm()
    }
}

/// Solves every column of `image` (checked by `focus`, as are `op`'s `kernel` and `centre`) for
/// the absolute `lambda`; `iterations` counts coordinate updates (the most in a column), and
/// `column_iterations` their sum over the columns.
pub(super) fn focus_cd(
    op: &mut PointOperator,
    image: &[C64],
    kernel: &[C64],
    centre: usize,
    lambda: f64,
    opts: &LassoOptions,
) -> (Vec<C64>, LassoStats) {
    let (rows, cols) = op.shape();
    let lip = op.lipschitz();
    let mut b = vec![C64::new(0.0, 0.0); image.len()];
    op.adjoint(image, &mut b);
    let gram = Gram::new(rows, kernel, centre);
    let mut x = vec![C64::new(0.0, 0.0); image.len()];
    let mut stats = LassoStats {
        iterations: 0,
        objective: 0.0,
        lambda,
        converged: true,
        lipschitz: lip,
        column_iterations: 0,
    };
    // A column whose image is zero would make the tolerance zero; tie it to the image instead.
    let floor = 2.0 * b.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let tol = opts.kkt_tol
        * if lambda > 0.0 {
            lambda
        } else {
            floor.max(1e-300) * 1e-6
        };
    let cap = opts.max_iter.saturating_mul(rows).max(rows);
    let mut q = vec![C64::new(0.0, 0.0); rows];
    let mut xc = vec![C64::new(0.0, 0.0); rows];
    let mut viol = vec![0.0; rows];
    for j in 0..cols {
        for r in 0..rows {
            q[r] = b[r * cols + j];
            xc[r] = C64::new(0.0, 0.0);
        }
        let mut updates = 0;
        for r in 0..rows {
            viol[r] = violation(q[r], xc[r], lambda);
        }
        loop {
            let (i, worst) =
                viol.iter()
                    .enumerate()
                    .fold((0, 0.0), |a, (r, &v)| if v > a.1 { (r, v) } else { a });
            if worst <= tol {
                break;
            }
            if updates >= cap {
                stats.converged = false;
                break;
            }
            updates += 1;
            let gii = gram.diag(i);
            if !(gii > 0.0) {
                viol[i] = 0.0; // a row no tap reaches: R ignores it, x stays 0
                continue;
            }
            let xn = soft_threshold(xc[i] + q[i] / gii, lambda / (2.0 * gii));
            let delta = xn - xc[i];
            xc[i] = xn;
            gram.update(&mut q, i, delta);
            let h = gram.taps - 1;
            for r in i.saturating_sub(h)..(i + gram.taps).min(rows) {
                viol[r] = violation(q[r], xc[r], lambda);
            }
        }
        for r in 0..rows {
            x[r * cols + j] = xc[r];
        }
        stats.iterations = stats.iterations.max(updates);
        stats.column_iterations += updates;
    }
    let mut rx = vec![C64::new(0.0, 0.0); image.len()];
    op.apply(&x, &mut rx);
    stats.objective = residual_energy(image, &rx) + lambda * l1(&x);
    (x, stats)
}

/// The Gram matrix as a dense `rows x rows` row-major matrix (tests).
#[cfg(test)]
pub(super) fn gram_dense(rows: usize, kernel: &[C64], centre: usize) -> Vec<C64> {
    let gram = Gram::new(rows, kernel, centre);
    let mut out = vec![C64::new(0.0, 0.0); rows * rows];
    for i in 0..rows {
        let mut q = vec![C64::new(0.0, 0.0); rows];
        gram.update(&mut q, i, C64::new(-1.0, 0.0));
        for j in 0..rows {
            out[j * rows + i] = q[j];
        }
    }
    out
}
