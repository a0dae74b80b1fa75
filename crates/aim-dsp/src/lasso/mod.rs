//! Focus and denoise (the paper's section 5): solve I = R X for a sparse complex image X by Lasso.
//!
//! One solver for every operator: R is any [`LinOp`] ([`solve`], [`objective`], [`kkt_violation`],
//! [`lambda_zero`]); [`focus`] is the column case the focus stage runs (R a 1-D convolution per
//! column, [`PointOperator`]: split into one problem per column, and the only case with the
//! coordinate-descent variant, `cd`). The 2-D operator is [`PointOperator2d`].
//!
//! `R` convolves every image column (along y, the rows) with the 1-D point response `kernel`, whose
//! tap `centre` sits on the imaged point: `(R X)[r, j] = sum_t kernel[t] X[r - (t - centre), j]`, with
//! X zero outside the image (a linear convolution cropped to the image, not a circular one).
//!
//! We minimise `F(X) = ||I - R X||^2 + lambda ||X||_1` over complex X, with `||X||_1 = sum |X_i|`,
//! by FISTA (default) or plain ISTA. Scaling of lambda, exactly: `lambda = lambda_rel * max_i |I_i|`,
//! so the default `lambda_rel = 0.01` is the paper's `lambda = 0.01` on an image normalised to max 1,
//! with the kernel normalised to peak 1 (as the image of a point normalised to max 1 is), and the
//! solution scales with the image. The smallest lambda that makes X = 0 optimal is
//! `lambda_max = 2 max_i |(R^H I)_i|` ([`lambda_zero`] gives it in `lambda_rel` units).
//!
//! Step size: `1/L` with `L = 2 max_k |K_k|^2`, K the N-point DFT of the kernel laid on the
//! zero-padded convolution grid (N >= rows + taps, a power of two). The padded circular convolution
//! C has exactly those eigenvalues, and R = P^T C P with P the zero-padding embedding (||P|| = 1),
//! so `||R||^2 <= max |K_k|^2` and L bounds the Lipschitz constant `2 ||R||^2` of the gradient.
//! That bound is cheap, deterministic and never below the truth (a power iteration would be tighter
//! but only from below, which can make ISTA diverge).
//!
//! Stopping: the relative change of the objective between two iterations, `|F_k - F_{k-1}| /
//! F_{k-1} < tol`, on 10 consecutive iterations, or `max_iter`. FISTA restarts its momentum when the objective rises (adaptive
//! restart, O'Donoghue and Candes 2015), which keeps it monotone after the restart and avoids its
//! ripples stopping or slowing it.

mod cd;
mod fista;
mod op;
#[cfg(test)]
mod tests;

pub use op::{smooth_len, Kernel2d, LinOp, PointOperator, PointOperator2d};

use crate::{DspError, C64};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;
use fista::{residual_energy, solve_at};

/// Which proximal-gradient iteration to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Method {
    /// Greedy (Gauss-Southwell) coordinate descent on the exact banded Gram matrix R^H R, stopped
    /// on the KKT conditions: its stop rule is optimality itself (it stops 100 times closer to the
    /// optimum than FISTA), but on the bench's problem it is 4 times slower (docs/focus.md).
    Cd,
    /// Accelerated (Beck and Teboulle 2009), with adaptive restart: O(1/k^2) in the objective.
    #[default]
    Fista,
    /// Plain iterative soft thresholding: O(1/k), kept as a reference.
    Ista,
}

/// Solver settings; [`Default`] is the paper's lambda with a 1e-6 relative-change stop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LassoOptions {
    /// lambda = lambda_rel * max |I| (0.01 = the paper's value on an image with max 1).
    pub lambda_rel: f64,
    /// Iteration cap.
    pub max_iter: usize,
    /// Stop when the objective changes by less than this fraction on 10 iterations in a row.
    pub tol: f64,
    /// Coordinate descent, FISTA or ISTA.
    pub method: Method,
    /// Coordinate descent's stop: the largest KKT violation at most this fraction of lambda.
    pub kkt_tol: f64,
}

impl LassoOptions {
    /// These options with another `lambda_rel`.
    pub fn with_rel(self, lambda_rel: f64) -> Self {
        LassoOptions { lambda_rel, ..self }
    }
}

impl Default for LassoOptions {
    fn default() -> Self {
        LassoOptions {
            lambda_rel: 0.01,
            max_iter: 2000,
            tol: 1e-6,
            method: Method::Fista,
            kkt_tol: 1e-3,
        }
    }
}

/// What the solver did.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LassoStats {
    /// Iterations run (0 when the answer was known without iterating).
    pub iterations: usize,
    /// Final objective ||I - R X||^2 + lambda ||X||_1.
    pub objective: f64,
    /// The absolute lambda used.
    pub lambda: f64,
    /// Whether the relative-change rule stopped it (false: the cap did).
    pub converged: bool,
    /// The Lipschitz bound L used for the step 1/L.
    pub lipschitz: f64,
    /// Work done: iterations summed over the independent problems (the columns in [`focus`], where
    /// `iterations` is the most any column took); equal to `iterations` for one problem.
    pub column_iterations: usize,
}
fn check_image(image: &[C64], (rows, cols): (usize, usize)) -> Result<(), DspError> {
    if rows.checked_mul(cols) != Some(image.len()) {
        return Err(DspError::InvalidParameter(format!(
            "image has {} pixels, not rows x cols = {rows} x {cols}",
            image.len()
        )));
    }
    crate::error::check_finite_c(image)?;
    Ok(())
}

fn check_options(o: &LassoOptions) -> Result<(), DspError> {
    if !(o.lambda_rel.is_finite() && o.lambda_rel >= 0.0) {
        return Err(DspError::InvalidParameter(format!(
            "lambda_rel must be >= 0 (got {})",
            o.lambda_rel
        )));
    }
    if !(o.kkt_tol.is_finite() && o.kkt_tol > 0.0) {
        return Err(DspError::InvalidParameter(format!(
            "kkt_tol must be > 0 (got {})",
            o.kkt_tol
        )));
    }
    if !(o.tol.is_finite() && o.tol >= 0.0) {
        return Err(DspError::InvalidParameter(format!(
            "tol must be >= 0 (got {})",
            o.tol
        )));
    }
    Ok(())
}
fn max_abs(x: &[C64]) -> f64 {
    x.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

fn l1(x: &[C64]) -> f64 {
    x.iter().map(|v| v.norm()).sum()
}

/// Complex soft threshold: shrinks the magnitude by `t` (to zero below it) and keeps the phase.
pub fn soft_threshold(z: C64, t: f64) -> C64 {
    let a = z.norm();
    if a <= t {
        C64::new(0.0, 0.0)
    } else {
        z * ((a - t) / a)
    }
}

/// The absolute lambda that `lambda_rel` means for this image: `lambda_rel * max |I|`.
pub fn lambda_abs(image: &[C64], lambda_rel: f64) -> f64 {
    lambda_rel * max_abs(image)
}
/// `lambda_max / max|I|` = `2 max|R^H I| / max|I|`: any `lambda_rel` at or above it gives X = 0.
pub fn lambda_zero<O: LinOp>(op: &mut O, image: &[C64]) -> Result<f64, DspError> {
    check_image(image, op.shape())?;
    let peak = max_abs(image);
    if peak == 0.0 {
        return Ok(0.0);
    }
    let mut g = vec![C64::new(0.0, 0.0); image.len()];
    op.adjoint(image, &mut g);
    Ok(2.0 * max_abs(&g) / peak)
}

/// The Lasso objective `||I - R X||^2 + lambda ||X||_1` for an absolute `lambda`.
pub fn objective<O: LinOp>(
    op: &mut O,
    image: &[C64],
    x: &[C64],
    lambda: f64,
) -> Result<f64, DspError> {
    check_image(image, op.shape())?;
    check_image(x, op.shape())?;
    let mut rx = vec![C64::new(0.0, 0.0); x.len()];
    op.apply(x, &mut rx);
    Ok(residual_energy(image, &rx) + lambda * l1(x))
}

/// Largest violation of the Lasso optimality (KKT) conditions, in units of `lambda`.
///
/// With G = 2 R^H (I - R X): where X_i = 0 it must hold |G_i| <= lambda, where X_i != 0
/// G_i = lambda X_i / |X_i|. Returns max over pixels of `max(|G_i| - lambda, 0)` (off the support)
/// or `|G_i - lambda X_i/|X_i||` (on it), divided by lambda (by 1 when lambda = 0).
pub fn kkt_violation<O: LinOp>(
    op: &mut O,
    image: &[C64],
    x: &[C64],
    lambda: f64,
) -> Result<f64, DspError> {
    check_image(image, op.shape())?;
    check_image(x, op.shape())?;
    let mut rx = vec![C64::new(0.0, 0.0); x.len()];
    op.apply(x, &mut rx);
    let res: Vec<C64> = image.iter().zip(&rx).map(|(i, r)| i - r).collect();
    let mut g = vec![C64::new(0.0, 0.0); x.len()];
    op.adjoint(&res, &mut g);
    let worst = g
        .iter()
        .zip(x)
        .map(|(gi, xi)| {
            let gi = gi * 2.0;
            let a = xi.norm();
            if a == 0.0 {
                (gi.norm() - lambda).max(0.0)
            } else {
                (gi - xi * (lambda / a)).norm()
            }
        })
        .fold(0.0, f64::max);
    Ok(if lambda > 0.0 { worst / lambda } else { worst })
}

/// The Lasso solution X of I = R X for any operator: one proximal-gradient problem over the whole
/// image (step 1/L with L = `op.lipschitz()`, lambda scaling and stopping rule of the module doc).
/// `Method::Cd` runs FISTA here (only the column operator has the banded Gram CD needs: [`focus`]).
///
/// Non-finite input is an error; an all-zero image, or `lambda_rel >= lambda_zero`, returns X = 0
/// without iterating.
pub fn solve<O: LinOp>(
    op: &mut O,
    image: &[C64],
    opts: &LassoOptions,
) -> Result<(Vec<C64>, LassoStats), DspError> {
    check_image(image, op.shape())?;
    check_options(opts)?;
    Ok(solve_at(
        op,
        image,
        lambda_abs(image, opts.lambda_rel),
        opts,
    ))
}

/// Focuses a complex image with a column kernel: the Lasso solution X of I = R X (row-major,
/// row = y, col = x), R the [`PointOperator`] of `kernel` with its tap `centre` on the point.
///
/// R acts on each column alone and ||X||_1 sums over columns, so the problem splits into one
/// Lasso per column with the same lambda: each stops on its own (a column that settles early
/// costs no more), and a column whose KKT point is X = 0 costs nothing (exact screening).
/// Non-finite input is an error; an all-zero image, or `lambda_rel >= lambda_zero`, returns X = 0
/// without iterating.
pub fn focus(
    image: &[C64],
    rows: usize,
    cols: usize,
    kernel: &[C64],
    centre: usize,
    opts: &LassoOptions,
) -> Result<(Vec<C64>, LassoStats), DspError> {
    // The one set of checks for both solvers (the operator checks the kernel and the shape).
    check_image(image, (rows, cols))?;
    check_options(opts)?;
    let mut op = PointOperator::new(rows, cols, kernel, centre)?;
    let lambda = lambda_abs(image, opts.lambda_rel);
    if opts.method == Method::Cd {
        return Ok(cd::focus_cd(&mut op, image, kernel, centre, lambda, opts));
    }
    let mut op = PointOperator::new(rows, 1, kernel, centre)?;
    let lip = op.lipschitz();
    let mut x = vec![C64::new(0.0, 0.0); image.len()];
    let mut col = vec![C64::new(0.0, 0.0); rows];
    let mut stats = LassoStats {
        iterations: 0,
        objective: 0.0,
        lambda,
        converged: true,
        lipschitz: lip,
        column_iterations: 0,
    };
    for j in 0..cols {
        for (r, v) in col.iter_mut().enumerate() {
            *v = image[r * cols + j];
        }
        let (xj, st) = solve_at(&mut op, &col, lambda, opts);
        for (r, v) in xj.iter().enumerate() {
            x[r * cols + j] = *v;
        }
        stats.iterations = stats.iterations.max(st.iterations);
        stats.column_iterations += st.iterations;
        stats.objective += st.objective;
        stats.converged &= st.converged;
    }
    Ok((x, stats))
}
