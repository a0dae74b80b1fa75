//! Focus and denoise (the paper's section 5): solve I = R X for a sparse complex image X by Lasso.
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
use crate::fft::Fft;
use crate::m;
use crate::{DspError, C64};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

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

/// The operator R (and R^H) of one image shape and kernel, by zero-padded FFT convolution per column.
pub struct PointOperator {
    rows: usize,
    cols: usize,
    n: usize,
    spectrum: Vec<C64>,
    fft: Fft,
    buf: Vec<C64>,
}

impl PointOperator {
    /// Builds R for `rows x cols` images and a kernel whose tap `centre` is the point's own pixel.
    pub fn new(rows: usize, cols: usize, kernel: &[C64], centre: usize) -> Result<Self, DspError> {
        check_shape(rows, cols, kernel, centre)?;
        let n = smooth_len(rows + kernel.len() - 1);
        let mut spectrum = vec![C64::new(0.0, 0.0); n];
        for (t, &k) in kernel.iter().enumerate() {
            // Tap t shifts by t - centre rows; negative shifts wrap to the end of the padded grid.
            let idx = (t + n - centre) % n;
            spectrum[idx] += k;
        }
        let mut fft = Fft::new();
        fft.forward(&mut spectrum);
        Ok(PointOperator {
            rows,
            cols,
            n,
            spectrum,
            fft,
            buf: vec![C64::new(0.0, 0.0); n],
        })
    }

    /// Lipschitz bound of the gradient of ||I - R X||^2: 2 max |K|^2 (see the module doc).
    pub fn lipschitz(&self) -> f64 {
        lipschitz_of(&self.spectrum)
    }

    /// out = R x (row-major images).
    pub fn apply(&mut self, x: &[C64], out: &mut [C64]) {
        self.filter(x, out, false)
    }

    /// out = R^H y (row-major images).
    pub fn adjoint(&mut self, y: &[C64], out: &mut [C64]) {
        self.filter(y, out, true)
    }

    fn filter(&mut self, x: &[C64], out: &mut [C64], conj: bool) {
        let (rows, cols, n) = (self.rows, self.cols, self.n);
        let scale = 1.0 / n as f64;
        for j in 0..cols {
            for (r, b) in self.buf.iter_mut().enumerate() {
                *b = if r < rows {
                    x[r * cols + j]
                } else {
                    C64::new(0.0, 0.0)
                };
            }
            self.fft.forward(&mut self.buf);
            for (b, k) in self.buf.iter_mut().zip(&self.spectrum) {
                *b *= if conj { k.conj() } else { *k };
            }
            self.fft.inverse(&mut self.buf);
            for r in 0..rows {
                out[r * cols + j] = self.buf[r] * scale;
            }
        }
    }
}

/// The smallest length >= `n` whose only prime factors are 2, 3 and 5: long enough for a linear
/// (not circular) convolution, and fast for any FFT (160 for 101 rows and 59 taps, not 256).
pub fn smooth_len(n: usize) -> usize {
    let mut best = n.max(1).next_power_of_two();
    let mut p5 = 1;
    while p5 < best {
        let mut p35 = p5;
        while p35 < best {
            let mut v = p35;
            while v < n {
                v *= 2;
            }
            best = best.min(v);
            p35 *= 3;
        }
        p5 *= 5;
    }
    best
}

/// 2 max |K|^2 over a padded circular convolution's spectrum: its eigenvalues, so an upper bound
/// of the gradient's Lipschitz constant for the cropped operator too.
fn lipschitz_of(spectrum: &[C64]) -> f64 {
    2.0 * spectrum.iter().map(|k| k.norm_sqr()).fold(0.0, f64::max)
}

/// What the proximal-gradient loop needs of an operator R.
trait LinOp {
    fn apply(&mut self, x: &[C64], out: &mut [C64]);
    fn adjoint(&mut self, y: &[C64], out: &mut [C64]);
    fn lipschitz(&self) -> f64;
}

impl LinOp for PointOperator {
    fn apply(&mut self, x: &[C64], out: &mut [C64]) {
        PointOperator::apply(self, x, out)
    }
    fn adjoint(&mut self, y: &[C64], out: &mut [C64]) {
        PointOperator::adjoint(self, y, out)
    }
    fn lipschitz(&self) -> f64 {
        PointOperator::lipschitz(self)
    }
}

/// A 2-D point response: `rows x cols` taps (row-major, rows = y), the point's own pixel at
/// (`centre_r`, `centre_c`).
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel2d {
    /// Taps, row-major.
    pub data: Vec<C64>,
    /// Kernel rows (along y).
    pub rows: usize,
    /// Kernel columns (along x).
    pub cols: usize,
    /// Row of the point's own pixel.
    pub centre_r: usize,
    /// Column of the point's own pixel.
    pub centre_c: usize,
}

/// R as a 2-D linear convolution cropped to the image:
/// `(R X)[r, j] = sum_{a,b} K[a, b] X[r - (a - centre_r), j - (b - centre_c)]`, by 2-D FFT on a
/// zero-padded `nr x nc` grid (nr >= rows + krows, nc >= cols + kcols, powers of two). The same
/// norm argument as in 1-D gives `||R||^2 <= max |DFT2(K)|^2`.
pub struct PointOperator2d {
    rows: usize,
    cols: usize,
    nr: usize,
    nc: usize,
    spectrum: Vec<C64>,
    fft: Fft,
    buf: Vec<C64>,
    col: Vec<C64>,
}

impl PointOperator2d {
    /// Builds R for `rows x cols` images and a 2-D kernel.
    pub fn new(rows: usize, cols: usize, k: &Kernel2d) -> Result<Self, DspError> {
        if k.rows.checked_mul(k.cols) != Some(k.data.len()) {
            return Err(DspError::InvalidParameter(format!(
                "2-D kernel has {} taps, not {} x {}",
                k.data.len(),
                k.rows,
                k.cols
            )));
        }
        if k.centre_c >= k.cols.max(1) {
            return Err(DspError::InvalidParameter(format!(
                "kernel centre column {} is outside the kernel ({} columns)",
                k.centre_c, k.cols
            )));
        }
        check_shape(rows, cols, &k.data, k.centre_r * k.cols + k.centre_c)?;
        if k.centre_r >= k.rows {
            return Err(DspError::InvalidParameter(format!(
                "kernel centre row {} is outside the kernel ({} rows)",
                k.centre_r, k.rows
            )));
        }
        let nr = (rows + k.rows).next_power_of_two();
        let nc = (cols + k.cols).next_power_of_two();
        let mut op = PointOperator2d {
            rows,
            cols,
            nr,
            nc,
            spectrum: vec![C64::new(0.0, 0.0); nr * nc],
            fft: Fft::new(),
            buf: vec![C64::new(0.0, 0.0); nr * nc],
            col: vec![C64::new(0.0, 0.0); nr],
        };
        let mut spec = vec![C64::new(0.0, 0.0); nr * nc];
        for a in 0..k.rows {
            for b in 0..k.cols {
                let (ir, ic) = ((a + nr - k.centre_r) % nr, (b + nc - k.centre_c) % nc);
                spec[ir * nc + ic] += k.data[a * k.cols + b];
            }
        }
        op.fft2(&mut spec, false, nr);
        op.spectrum = spec;
        Ok(op)
    }

    /// 2-D transform of an `nr x nc` grid whose rows from `live` on are zero (skipped in the row pass).
    fn fft2(&mut self, g: &mut [C64], inverse: bool, live: usize) {
        let nc = self.nc;
        if !inverse {
            for row in g.chunks_mut(nc).take(live) {
                self.fft.forward(row);
            }
        }
        for j in 0..nc {
            for (i, v) in self.col.iter_mut().enumerate() {
                *v = g[i * nc + j];
            }
            if inverse {
                self.fft.inverse(&mut self.col);
            } else {
                self.fft.forward(&mut self.col);
            }
            for (i, v) in self.col.iter().enumerate() {
                g[i * nc + j] = *v;
            }
        }
        if inverse {
            for row in g.chunks_mut(nc).take(live) {
                self.fft.inverse(row);
            }
        }
    }

    /// Lipschitz bound of the gradient of ||I - R X||^2: 2 max |DFT2(K)|^2.
    pub fn lipschitz(&self) -> f64 {
        lipschitz_of(&self.spectrum)
    }

    /// out = R x (row-major images).
    pub fn apply(&mut self, x: &[C64], out: &mut [C64]) {
        self.filter(x, out, false)
    }

    /// out = R^H y (row-major images).
    pub fn adjoint(&mut self, y: &[C64], out: &mut [C64]) {
        self.filter(y, out, true)
    }

    fn filter(&mut self, x: &[C64], out: &mut [C64], conj: bool) {
        let (rows, cols, nc) = (self.rows, self.cols, self.nc);
        let scale = 1.0 / (self.nr * self.nc) as f64;
        let mut g = core::mem::take(&mut self.buf);
        for v in g.iter_mut() {
            *v = C64::new(0.0, 0.0);
        }
        for r in 0..rows {
            g[r * nc..r * nc + cols].copy_from_slice(&x[r * cols..(r + 1) * cols]);
        }
        self.fft2(&mut g, false, rows);
        for (b, k) in g.iter_mut().zip(&self.spectrum) {
            *b *= if conj { k.conj() } else { *k };
        }
        self.fft2(&mut g, true, rows);
        for r in 0..rows {
            for j in 0..cols {
                out[r * cols + j] = g[r * nc + j] * scale;
            }
        }
        self.buf = g;
    }
}

impl LinOp for PointOperator2d {
    fn apply(&mut self, x: &[C64], out: &mut [C64]) {
        PointOperator2d::apply(self, x, out)
    }
    fn adjoint(&mut self, y: &[C64], out: &mut [C64]) {
        PointOperator2d::adjoint(self, y, out)
    }
    fn lipschitz(&self) -> f64 {
        PointOperator2d::lipschitz(self)
    }
}

fn check_shape(rows: usize, cols: usize, kernel: &[C64], centre: usize) -> Result<(), DspError> {
    if rows == 0 || cols == 0 {
        return Err(DspError::TooShort("the image is empty".into()));
    }
    if kernel.is_empty() {
        return Err(DspError::TooShort(
            "the point response kernel is empty".into(),
        ));
    }
    if centre >= kernel.len() {
        return Err(DspError::InvalidParameter(format!(
            "kernel centre {centre} is outside the kernel (it has {} taps)",
            kernel.len()
        )));
    }
    if !kernel.iter().all(|k| k.re.is_finite() && k.im.is_finite()) {
        return Err(DspError::NonFinite);
    }
    if kernel.iter().all(|k| k.norm_sqr() == 0.0) {
        return Err(DspError::InvalidParameter(
            "the point response kernel is all zero".into(),
        ));
    }
    Ok(())
}

fn check_image(image: &[C64], rows: usize, cols: usize) -> Result<(), DspError> {
    if rows.checked_mul(cols) != Some(image.len()) {
        return Err(DspError::InvalidParameter(format!(
            "image has {} pixels, not rows x cols = {rows} x {cols}",
            image.len()
        )));
    }
    if !image.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
        return Err(DspError::NonFinite);
    }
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
pub fn lambda_zero(
    image: &[C64],
    rows: usize,
    cols: usize,
    kernel: &[C64],
    centre: usize,
) -> Result<f64, DspError> {
    check_image(image, rows, cols)?;
    let peak = max_abs(image);
    if peak == 0.0 {
        return Ok(0.0);
    }
    let mut op = PointOperator::new(rows, cols, kernel, centre)?;
    let mut g = vec![C64::new(0.0, 0.0); image.len()];
    op.adjoint(image, &mut g);
    Ok(2.0 * max_abs(&g) / peak)
}

/// The Lasso objective `||I - R X||^2 + lambda ||X||_1` for an absolute `lambda`.
pub fn objective(
    image: &[C64],
    x: &[C64],
    rows: usize,
    cols: usize,
    kernel: &[C64],
    centre: usize,
    lambda: f64,
) -> Result<f64, DspError> {
    check_image(image, rows, cols)?;
    check_image(x, rows, cols)?;
    let mut op = PointOperator::new(rows, cols, kernel, centre)?;
    let mut rx = vec![C64::new(0.0, 0.0); x.len()];
    op.apply(x, &mut rx);
    Ok(residual_energy(image, &rx) + lambda * l1(x))
}

/// Largest violation of the Lasso optimality (KKT) conditions, in units of `lambda`.
///
/// With G = 2 R^H (I - R X): where X_i = 0 it must hold |G_i| <= lambda, where X_i != 0
/// G_i = lambda X_i / |X_i|. Returns max over pixels of `max(|G_i| - lambda, 0)` (off the support)
/// or `|G_i - lambda X_i/|X_i||` (on it), divided by lambda (by 1 when lambda = 0).
pub fn kkt_violation(
    image: &[C64],
    x: &[C64],
    rows: usize,
    cols: usize,
    kernel: &[C64],
    centre: usize,
    lambda: f64,
) -> Result<f64, DspError> {
    check_image(image, rows, cols)?;
    check_image(x, rows, cols)?;
    let mut op = PointOperator::new(rows, cols, kernel, centre)?;
    Ok(kkt_of(&mut op, image, x, lambda))
}

fn kkt_of<O: LinOp>(op: &mut O, image: &[C64], x: &[C64], lambda: f64) -> f64 {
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
    if lambda > 0.0 {
        worst / lambda
    } else {
        worst
    }
}

/// Focuses a complex image: the Lasso solution X of I = R X (row-major, row = y, col = x).
///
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
    check_image(image, rows, cols)?;
    check_options(opts)?;
    if opts.method == Method::Cd {
        return crate::lasso::cd::focus_cd(image, rows, cols, kernel, centre, opts);
    }
    let lambda = lambda_abs(image, opts.lambda_rel);
    // R acts on each column alone and ||X||_1 sums over columns, so the problem splits into one
    // Lasso per column with the same lambda: each stops on its own (a column that settles early
    // costs no more), and a column whose KKT point is X = 0 costs nothing (exact screening).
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

/// [`focus`] with a 2-D point response ([`Kernel2d`], R a 2-D convolution): same solver, step
/// rule (L = 2 max |DFT2(K)|^2), lambda scaling and stopping rule.
pub fn focus_2d(
    image: &[C64],
    rows: usize,
    cols: usize,
    kernel: &Kernel2d,
    opts: &LassoOptions,
) -> Result<(Vec<C64>, LassoStats), DspError> {
    check_image(image, rows, cols)?;
    check_options(opts)?;
    let mut op = PointOperator2d::new(rows, cols, kernel)?;
    solve(&mut op, image, opts)
}

/// The Lasso objective of [`focus_2d`] for an absolute `lambda`.
pub fn objective_2d(
    image: &[C64],
    x: &[C64],
    rows: usize,
    cols: usize,
    kernel: &Kernel2d,
    lambda: f64,
) -> Result<f64, DspError> {
    check_image(image, rows, cols)?;
    check_image(x, rows, cols)?;
    let mut op = PointOperator2d::new(rows, cols, kernel)?;
    let mut rx = vec![C64::new(0.0, 0.0); x.len()];
    op.apply(x, &mut rx);
    Ok(residual_energy(image, &rx) + lambda * l1(x))
}

/// [`kkt_violation`] for the 2-D operator of [`focus_2d`].
pub fn kkt_violation_2d(
    image: &[C64],
    x: &[C64],
    rows: usize,
    cols: usize,
    kernel: &Kernel2d,
    lambda: f64,
) -> Result<f64, DspError> {
    check_image(image, rows, cols)?;
    check_image(x, rows, cols)?;
    let mut op = PointOperator2d::new(rows, cols, kernel)?;
    Ok(kkt_of(&mut op, image, x, lambda))
}

fn solve<O: LinOp>(
    op: &mut O,
    image: &[C64],
    opts: &LassoOptions,
) -> Result<(Vec<C64>, LassoStats), DspError> {
    Ok(solve_at(
        op,
        image,
        lambda_abs(image, opts.lambda_rel),
        opts,
    ))
}

/// [`solve`] for an absolute lambda.
fn solve_at<O: LinOp>(
    op: &mut O,
    image: &[C64],
    lambda: f64,
    opts: &LassoOptions,
) -> (Vec<C64>, LassoStats) {
    let lip = op.lipschitz();
    let energy: f64 = image.iter().map(|v| v.norm_sqr()).sum();
    let zero = vec![C64::new(0.0, 0.0); image.len()];
    let done = |iterations| LassoStats {
        iterations,
        objective: energy,
        lambda,
        converged: true,
        lipschitz: lip,
        column_iterations: 0,
    };
    if energy == 0.0 {
        return (zero, done(0));
    }
    let mut g = zero.clone();
    op.adjoint(image, &mut g);
    if 2.0 * max_abs(&g) <= lambda {
        return (zero, done(0));
    }
    iterate(op, image, lambda, lip, opts)
}

/// Consecutive iterations the relative change must stay below `tol`: FISTA's momentum makes single
/// iterations (a restart, the turn of a ripple) change the objective very little long before the end.
const PATIENCE: usize = 10;

/// Buffers of one proximal-gradient run.
struct State {
    x: Vec<C64>,
    x_prev: Vec<C64>,
    rx: Vec<C64>,
    rx_prev: Vec<C64>,
    y: Vec<C64>,
    ry: Vec<C64>,
    resid: Vec<C64>,
    grad: Vec<C64>,
}

impl State {
    fn new(len: usize) -> Self {
        let z = vec![C64::new(0.0, 0.0); len];
        State {
            x: z.clone(),
            x_prev: z.clone(),
            rx: z.clone(),
            rx_prev: z.clone(),
            y: z.clone(),
            ry: z.clone(),
            resid: z.clone(),
            grad: z,
        }
    }
}

/// The proximal-gradient loop: one R and one R^H per iteration (R Y follows from R X by linearity).
fn iterate<O: LinOp>(
    op: &mut O,
    image: &[C64],
    lambda: f64,
    lip: f64,
    opts: &LassoOptions,
) -> (Vec<C64>, LassoStats) {
    let mut s = State::new(image.len());
    let step = 1.0 / lip;
    let mut t = 1.0;
    let mut f_prev: f64 = image.iter().map(|v| v.norm_sqr()).sum();
    let mut converged = false;
    let mut iterations = 0;
    let mut calm = 0;
    while iterations < opts.max_iter {
        iterations += 1;
        // Gradient step at Y: Z = Y - step * 2 R^H (R Y - I), then the prox of step * lambda |.|.
        for ((r, ry), i) in s.resid.iter_mut().zip(&s.ry).zip(image) {
            *r = ry - i;
        }
        op.adjoint(&s.resid, &mut s.grad);
        core::mem::swap(&mut s.x_prev, &mut s.x);
        core::mem::swap(&mut s.rx_prev, &mut s.rx);
        for ((xn, y), g) in s.x.iter_mut().zip(&s.y).zip(&s.grad) {
            *xn = soft_threshold(y - g * (2.0 * step), step * lambda);
        }
        op.apply(&s.x, &mut s.rx);
        let f = residual_energy(image, &s.rx) + lambda * l1(&s.x);
        // The proximal-gradient loop runs FISTA for `Cd` too (the 2-D operator has no banded Gram).
        let beta = match opts.method {
            Method::Ista => 0.0,
            Method::Fista | Method::Cd if f > f_prev => {
                t = 1.0; // adaptive restart: drop the momentum that overshot
                0.0
            }
            Method::Fista | Method::Cd => {
                let t_next = 0.5 * (1.0 + m::sqrt(1.0 + 4.0 * t * t));
                let b = (t - 1.0) / t_next;
                t = t_next;
                b
            }
        };
        extrapolate(&mut s, beta);
        let change = (f - f_prev).abs() / f_prev.max(f64::MIN_POSITIVE);
        f_prev = f;
        calm = if change < opts.tol { calm + 1 } else { 0 };
        if calm >= PATIENCE {
            converged = true;
            break;
        }
    }
    let stats = LassoStats {
        iterations,
        objective: f_prev,
        lambda,
        converged,
        lipschitz: lip,
        column_iterations: iterations,
    };
    (s.x, stats)
}

mod cd;

fn residual_energy(image: &[C64], rx: &[C64]) -> f64 {
    image.iter().zip(rx).map(|(i, r)| (i - r).norm_sqr()).sum()
}

/// Y = X + beta (X - X_prev), and R Y likewise from R X and R X_prev.
fn extrapolate(s: &mut State, beta: f64) {
    for (((y, x), xp), (ry, (rx, rxp))) in
        s.y.iter_mut()
            .zip(&s.x)
            .zip(&s.x_prev)
            .zip(s.ry.iter_mut().zip(s.rx.iter().zip(&s.rx_prev)))
    {
        *y = x + (x - xp) * beta;
        *ry = rx + (rx - rxp) * beta;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_len_is_the_next_5_smooth_length() {
        let naive = |n: usize| {
            (n.max(1)..)
                .find(|&v| {
                    let mut v = v;
                    for p in [2, 3, 5] {
                        while v % p == 0 {
                            v /= p;
                        }
                    }
                    v == 1
                })
                .unwrap()
        };
        for n in 0..2000 {
            assert_eq!(smooth_len(n), naive(n), "{n}");
        }
        assert_eq!(smooth_len(159), 160);
    }
    use core::f64::consts::PI;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    fn c(re: f64, im: f64) -> C64 {
        C64::new(re, im)
    }

    fn rand_c(rng: &mut SmallRng) -> C64 {
        c(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
    }

    /// Direct (non-FFT) linear convolution of each column: the reference for R.
    fn conv_direct(x: &[C64], rows: usize, cols: usize, k: &[C64], centre: usize) -> Vec<C64> {
        let mut out = vec![c(0.0, 0.0); x.len()];
        for j in 0..cols {
            for r in 0..rows {
                for (t, kt) in k.iter().enumerate() {
                    let src = r as isize - (t as isize - centre as isize);
                    if (0..rows as isize).contains(&src) {
                        out[r * cols + j] += kt * x[src as usize * cols + j];
                    }
                }
            }
        }
        out
    }

    /// A kernel from a band response sampled on `n` bins: inverse DFT, centred, cut to `taps`.
    fn kernel_from_band(h: &[C64], taps: usize) -> (Vec<C64>, usize) {
        let n = h.len();
        let mut buf = h.to_vec();
        Fft::new().inverse(&mut buf);
        let half = taps / 2;
        let k: Vec<C64> = (0..taps)
            .map(|t| buf[(t + n - half) % n] / n as f64)
            .collect();
        let peak = max_abs(&k);
        (k.iter().map(|v| v / peak).collect(), half)
    }

    /// A band of `width` of `n` DFT bins around 0 (a smeared, oversampled point response, as in a
    /// real image whose pixels are finer than the range resolution), with a Gaussian dip of
    /// `depth_db` a sixth of the band below its centre.
    fn notch_band(n: usize, width: usize, depth_db: f64) -> Vec<C64> {
        (0..n)
            .map(|i| {
                let f = if i <= n / 2 {
                    i as f64
                } else {
                    i as f64 - n as f64
                };
                if f.abs() > width as f64 / 2.0 {
                    return c(0.0, 0.0);
                }
                let u = (f + width as f64 / 6.0) / 1.5;
                c(libm::pow(10.0, -depth_db * m::exp(-u * u) / 20.0), 0.0)
            })
            .collect()
    }

    /// A sparse random X, its image R X plus complex noise of the given amplitude.
    fn problem(
        seed: u64,
        rows: usize,
        cols: usize,
        k: &[C64],
        centre: usize,
        noise: f64,
    ) -> (Vec<C64>, Vec<C64>) {
        let mut rng = SmallRng::seed_from_u64(seed);
        let x: Vec<C64> = (0..rows * cols)
            .map(|_| {
                if rng.gen_bool(0.08) {
                    rand_c(&mut rng) * 2.0
                } else {
                    c(0.0, 0.0)
                }
            })
            .collect();
        let mut img = conv_direct(&x, rows, cols, k, centre);
        for v in img.iter_mut() {
            *v += rand_c(&mut rng) * noise;
        }
        (x, img)
    }

    fn tight(lambda_rel: f64, method: Method) -> LassoOptions {
        LassoOptions {
            lambda_rel,
            max_iter: 50_000,
            tol: 1e-15,
            method,
            kkt_tol: 1e-9,
        }
    }

    #[test]
    fn cd_gram_is_the_dense_r_h_r() {
        let mut rng = SmallRng::seed_from_u64(11);
        let rows = 17;
        let k: Vec<C64> = (0..6).map(|_| rand_c(&mut rng)).collect();
        for centre in [0, 2, 5] {
            let g = cd::gram_dense(rows, &k, centre);
            let mut e = vec![c(0.0, 0.0); rows];
            for i in 0..rows {
                e.iter_mut().for_each(|v| *v = c(0.0, 0.0));
                e[i] = c(1.0, 0.0);
                let ri = conv_direct(&e, rows, 1, &k, centre);
                for j in 0..rows {
                    e.iter_mut().for_each(|v| *v = c(0.0, 0.0));
                    e[j] = c(1.0, 0.0);
                    let rj = conv_direct(&e, rows, 1, &k, centre);
                    let want: C64 = rj.iter().zip(&ri).map(|(a, b)| a.conj() * b).sum();
                    assert!((g[j * rows + i] - want).norm() < 1e-12, "G[{j}][{i}]");
                }
            }
        }
    }

    #[test]
    fn cd_meets_kkt_and_reaches_fista_objective_on_seeded_random_problems() {
        for seed in 0..4 {
            let mut rng = SmallRng::seed_from_u64(200 + seed);
            let (rows, cols) = (48, 5);
            let k: Vec<C64> = (0..9).map(|_| rand_c(&mut rng)).collect();
            let (_, img) = problem(seed, rows, cols, &k, 3, 0.05);
            let (x, st) = focus(&img, rows, cols, &k, 3, &tight(0.05, Method::Cd)).unwrap();
            assert!(st.converged);
            let v = kkt_violation(&img, &x, rows, cols, &k, 3, st.lambda).unwrap();
            assert!(v < 1e-6, "seed {seed}: KKT violation {v} lambda");
            let f = objective(&img, &x, rows, cols, &k, 3, st.lambda).unwrap();
            assert!((f - st.objective).abs() <= 1e-9 * f);
            let (_, sf) = focus(&img, rows, cols, &k, 3, &tight(0.05, Method::Fista)).unwrap();
            assert!(
                (f - sf.objective).abs() <= 1e-7 * f,
                "{f} vs {}",
                sf.objective
            );
            // The default tolerance (1e-3 lambda) is within 1e-4 of the optimum's objective.
            let (_, sd) = focus(
                &img,
                rows,
                cols,
                &k,
                3,
                &LassoOptions {
                    method: Method::Cd,
                    ..LassoOptions::default()
                }
                .with_rel(0.05),
            )
            .unwrap();
            assert!(sd.objective - f <= 1e-4 * f, "{} vs {f}", sd.objective);
        }
    }

    #[test]
    fn cd_puts_a_point_on_its_row_on_an_oversampled_kernel() {
        // A smooth, heavily oversampled kernel (adjacent taps 0.99 correlated): one spike in, one
        // spike out, at the same row, whatever the grid.
        for (taps, s) in [(31, 4.0), (121, 16.0)] {
            let k: Vec<C64> = (0..taps)
                .map(|t| {
                    let u = (t as f64 - (taps / 2) as f64) / s;
                    c(m::exp(-u * u) * m::cos(1.3 * u), 0.0)
                })
                .collect();
            let rows = 3 * taps;
            let mut x = vec![c(0.0, 0.0); rows];
            x[rows / 2 + 7] = c(0.0, 1.0);
            let img = conv_direct(&x, rows, 1, &k, taps / 2);
            let cd = LassoOptions {
                method: Method::Cd,
                ..LassoOptions::default()
            };
            let (xs, _) = focus(&img, rows, 1, &k, taps / 2, &cd).unwrap();
            let peak = (0..rows).fold(0, |b, r| if xs[r].norm() > xs[b].norm() { r } else { b });
            assert_eq!(peak, rows / 2 + 7, "taps {taps}");
            let nz = xs.iter().filter(|v| v.norm() > 0.0).count();
            assert!(nz <= 3, "taps {taps}: {nz} non-zero");
        }
    }

    #[test]
    fn operator_matches_direct_convolution_and_its_adjoint() {
        let mut rng = SmallRng::seed_from_u64(1);
        let (rows, cols) = (23, 4);
        let k: Vec<C64> = (0..7).map(|_| rand_c(&mut rng)).collect();
        let x: Vec<C64> = (0..rows * cols).map(|_| rand_c(&mut rng)).collect();
        let y: Vec<C64> = (0..rows * cols).map(|_| rand_c(&mut rng)).collect();
        for centre in [0, 3, 6] {
            let mut op = PointOperator::new(rows, cols, &k, centre).unwrap();
            let mut rx = vec![c(0.0, 0.0); x.len()];
            op.apply(&x, &mut rx);
            let want = conv_direct(&x, rows, cols, &k, centre);
            assert!(rx.iter().zip(&want).all(|(a, b)| (a - b).norm() < 1e-12));
            let mut rhy = vec![c(0.0, 0.0); y.len()];
            op.adjoint(&y, &mut rhy);
            let lhs: C64 = rx.iter().zip(&y).map(|(a, b)| a * b.conj()).sum();
            let rhs: C64 = x.iter().zip(&rhy).map(|(a, b)| a * b.conj()).sum();
            assert!((lhs - rhs).norm() < 1e-10 * lhs.norm().max(1.0));
        }
    }

    #[test]
    fn lipschitz_bound_is_above_the_power_iteration_estimate() {
        let mut rng = SmallRng::seed_from_u64(2);
        let (rows, cols) = (40, 1);
        let k: Vec<C64> = (0..11).map(|_| rand_c(&mut rng)).collect();
        let mut op = PointOperator::new(rows, cols, &k, 5).unwrap();
        let mut v: Vec<C64> = (0..rows).map(|_| rand_c(&mut rng)).collect();
        let (mut a, mut b) = (vec![c(0.0, 0.0); rows], vec![c(0.0, 0.0); rows]);
        let mut est = 0.0;
        for _ in 0..500 {
            op.apply(&v, &mut a);
            op.adjoint(&a, &mut b);
            est = m::sqrt(b.iter().map(|z| z.norm_sqr()).sum::<f64>());
            v = b.iter().map(|z| z / est).collect();
        }
        assert!(
            op.lipschitz() >= 2.0 * est * (1.0 - 1e-12),
            "{} < {}",
            op.lipschitz(),
            2.0 * est
        );
        assert!(op.lipschitz() < 2.0 * est * 1.5, "bound too loose");
    }

    #[test]
    fn kkt_holds_on_seeded_random_problems() {
        for seed in 0..4 {
            let mut rng = SmallRng::seed_from_u64(100 + seed);
            let (rows, cols) = (48, 5);
            let k: Vec<C64> = (0..9).map(|_| rand_c(&mut rng)).collect();
            let (_, img) = problem(seed, rows, cols, &k, 4, 0.05);
            let opts = tight(0.05, Method::Fista);
            let (x, st) = focus(&img, rows, cols, &k, 4, &opts).unwrap();
            let v = kkt_violation(&img, &x, rows, cols, &k, 4, st.lambda).unwrap();
            assert!(v < 1e-5, "seed {seed}: KKT violation {v} lambda");
            assert!(x.iter().any(|z| z.norm() > 0.0) && x.iter().any(|z| z.norm() == 0.0));
            let f = objective(&img, &x, rows, cols, &k, 4, st.lambda).unwrap();
            assert!((f - st.objective).abs() <= 1e-9 * f);
        }
    }

    #[test]
    fn kkt_detects_a_wrong_solution() {
        let mut rng = SmallRng::seed_from_u64(7);
        let k: Vec<C64> = (0..5).map(|_| rand_c(&mut rng)).collect();
        let (x_true, img) = problem(7, 30, 3, &k, 2, 0.05);
        let lambda = lambda_abs(&img, 0.05);
        assert!(kkt_violation(&img, &x_true, 30, 3, &k, 2, lambda).unwrap() > 0.1);
    }

    #[test]
    fn all_zero_image_gives_zero_without_iterating() {
        let k = [c(1.0, 0.0), c(0.5, 0.2)];
        let img = vec![c(0.0, 0.0); 12];
        let (x, st) = focus(&img, 4, 3, &k, 0, &LassoOptions::default()).unwrap();
        assert!(x.iter().all(|z| *z == c(0.0, 0.0)));
        assert_eq!(st.iterations, 0);
        assert_eq!(st.objective, 0.0);
    }

    #[test]
    fn lambda_at_the_zero_threshold_gives_exactly_zero() {
        let mut rng = SmallRng::seed_from_u64(3);
        let k: Vec<C64> = (0..9).map(|_| rand_c(&mut rng)).collect();
        let (_, img) = problem(3, 40, 4, &k, 4, 0.1);
        let z = lambda_zero(&img, 40, 4, &k, 4).unwrap();
        let at = LassoOptions {
            lambda_rel: z * (1.0 + 1e-9),
            ..LassoOptions::default()
        };
        let (x, _) = focus(&img, 40, 4, &k, 4, &at).unwrap();
        assert!(x.iter().all(|v| *v == c(0.0, 0.0)));
        for big in [10.0 * z, 1e12] {
            let o = LassoOptions {
                lambda_rel: big,
                ..LassoOptions::default()
            };
            assert!(focus(&img, 40, 4, &k, 4, &o)
                .unwrap()
                .0
                .iter()
                .all(|v| *v == c(0.0, 0.0)));
        }
        // Even when iterating (ISTA from zero), the first step stays at zero at the threshold.
        let below = LassoOptions {
            lambda_rel: 0.9 * z,
            ..LassoOptions::default()
        };
        assert!(focus(&img, 40, 4, &k, 4, &below)
            .unwrap()
            .0
            .iter()
            .any(|v| v.norm() > 0.0));
    }

    #[test]
    fn lambda_near_zero_converges_to_least_squares() {
        let mut rng = SmallRng::seed_from_u64(4);
        let mut k: Vec<C64> = (0..7).map(|_| rand_c(&mut rng) * 0.3).collect();
        k[3] += c(1.0, 0.0); // diagonally dominant: well conditioned
        let (_, img) = problem(4, 32, 3, &k, 3, 0.0);
        let o = LassoOptions {
            lambda_rel: 1e-12,
            max_iter: 20_000,
            tol: 1e-16,
            method: Method::Fista,
            kkt_tol: 1e-3,
        };
        let (x, st) = focus(&img, 32, 3, &k, 3, &o).unwrap();
        assert!(x.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
        let energy: f64 = img.iter().map(|v| v.norm_sqr()).sum();
        assert!(
            st.objective < 1e-8 * energy,
            "objective {} vs energy {energy}",
            st.objective
        );
    }

    #[test]
    fn stable_with_a_30_db_notch() {
        let (k, centre) = kernel_from_band(&notch_band(64, 24, 30.0), 31);
        let (rows, cols) = (80, 6);
        let (_, img) = problem(5, rows, cols, &k, centre, 0.01);
        for lambda_rel in [0.01, 1e-9] {
            let o = LassoOptions {
                lambda_rel,
                max_iter: 5000,
                tol: 1e-12,
                method: Method::Fista,
                kkt_tol: 1e-3,
            };
            let (x, st) = focus(&img, rows, cols, &k, centre, &o).unwrap();
            assert!(x.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
            let energy: f64 = img.iter().map(|v| v.norm_sqr()).sum();
            assert!(
                st.objective < energy,
                "lambda_rel {lambda_rel}: objective {}",
                st.objective
            );
            assert!(
                max_abs(&x) < 1e3 * max_abs(&img),
                "blow-up: {}",
                max_abs(&x)
            );
        }
        let (x, st) = focus(&img, rows, cols, &k, centre, &tight(0.01, Method::Fista)).unwrap();
        assert!(kkt_violation(&img, &x, rows, cols, &k, centre, st.lambda).unwrap() < 1e-4);
    }

    #[test]
    fn stable_when_part_of_the_band_is_zero() {
        let mut band = notch_band(64, 24, 0.0);
        for v in band.iter_mut().take(8).skip(3) {
            *v = c(0.0, 0.0);
        }
        let (k, centre) = kernel_from_band(&band, 31);
        let (rows, cols) = (80, 6);
        let (_, img) = problem(6, rows, cols, &k, centre, 0.01);
        let (x, st) = focus(&img, rows, cols, &k, centre, &tight(0.01, Method::Fista)).unwrap();
        assert!(x.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
        assert!(kkt_violation(&img, &x, rows, cols, &k, centre, st.lambda).unwrap() < 1e-4);
        let o = LassoOptions {
            lambda_rel: 1e-12,
            max_iter: 3000,
            tol: 0.0,
            method: Method::Fista,
            kkt_tol: 1e-3,
        };
        let (x0, _) = focus(&img, rows, cols, &k, centre, &o).unwrap();
        assert!(x0.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
        assert!(
            max_abs(&x0) < 1e3 * max_abs(&img),
            "blow-up: {}",
            max_abs(&x0)
        );
    }

    #[test]
    fn fista_matches_ista_in_fewer_iterations() {
        let (k, centre) = kernel_from_band(&notch_band(64, 24, 12.0), 31);
        let (rows, cols) = (60, 4);
        let (_, img) = problem(8, rows, cols, &k, centre, 0.02);
        let o = |method| LassoOptions {
            lambda_rel: 0.01,
            max_iter: 200_000,
            tol: 1e-12,
            method,
            kkt_tol: 1e-3,
        };
        let (_, f) = focus(&img, rows, cols, &k, centre, &o(Method::Fista)).unwrap();
        let (_, i) = focus(&img, rows, cols, &k, centre, &o(Method::Ista)).unwrap();
        assert!(f.converged && i.converged);
        assert!(
            (f.objective - i.objective).abs() < 1e-6 * f.objective,
            "{} vs {}",
            f.objective,
            i.objective
        );
        assert!(
            f.iterations * 2 < i.iterations,
            "FISTA {} vs ISTA {}",
            f.iterations,
            i.iterations
        );
    }

    /// Direct 2-D linear convolution cropped to the image: the reference for the 2-D R.
    fn conv2_direct(x: &[C64], rows: usize, cols: usize, k: &Kernel2d) -> Vec<C64> {
        let mut out = vec![c(0.0, 0.0); x.len()];
        for r in 0..rows {
            for j in 0..cols {
                for a in 0..k.rows {
                    for b in 0..k.cols {
                        let sr = r as isize - (a as isize - k.centre_r as isize);
                        let sc = j as isize - (b as isize - k.centre_c as isize);
                        if (0..rows as isize).contains(&sr) && (0..cols as isize).contains(&sc) {
                            out[r * cols + j] +=
                                k.data[a * k.cols + b] * x[sr as usize * cols + sc as usize];
                        }
                    }
                }
            }
        }
        out
    }

    fn rand_kernel2d(
        rng: &mut SmallRng,
        rows: usize,
        cols: usize,
        cr: usize,
        cc: usize,
    ) -> Kernel2d {
        Kernel2d {
            data: (0..rows * cols).map(|_| rand_c(rng)).collect(),
            rows,
            cols,
            centre_r: cr,
            centre_c: cc,
        }
    }

    #[test]
    fn operator_2d_matches_direct_convolution_and_its_adjoint() {
        let mut rng = SmallRng::seed_from_u64(11);
        let (rows, cols) = (19, 13);
        let x: Vec<C64> = (0..rows * cols).map(|_| rand_c(&mut rng)).collect();
        let y: Vec<C64> = (0..rows * cols).map(|_| rand_c(&mut rng)).collect();
        for (cr, cc) in [(0, 0), (3, 2), (6, 4)] {
            let k = rand_kernel2d(&mut rng, 7, 5, cr, cc);
            let mut op = PointOperator2d::new(rows, cols, &k).unwrap();
            let mut rx = vec![c(0.0, 0.0); x.len()];
            op.apply(&x, &mut rx);
            let want = conv2_direct(&x, rows, cols, &k);
            assert!(rx.iter().zip(&want).all(|(a, b)| (a - b).norm() < 1e-11));
            let mut rhy = vec![c(0.0, 0.0); y.len()];
            op.adjoint(&y, &mut rhy);
            let lhs: C64 = rx.iter().zip(&y).map(|(a, b)| a * b.conj()).sum();
            let rhs: C64 = x.iter().zip(&rhy).map(|(a, b)| a * b.conj()).sum();
            assert!((lhs - rhs).norm() < 1e-10 * lhs.norm().max(1.0));
            // Power iteration on R^H R stays below the bound.
            let mut v = x.clone();
            let (mut a, mut b) = (vec![c(0.0, 0.0); x.len()], vec![c(0.0, 0.0); x.len()]);
            let mut est = 0.0;
            for _ in 0..300 {
                op.apply(&v, &mut a);
                op.adjoint(&a, &mut b);
                est = m::sqrt(b.iter().map(|z| z.norm_sqr()).sum::<f64>());
                v = b.iter().map(|z| z / est).collect();
            }
            assert!(op.lipschitz() >= 2.0 * est * (1.0 - 1e-12));
        }
        // A 1-column 2-D kernel is the 1-D operator.
        let k1: Vec<C64> = (0..7).map(|_| rand_c(&mut rng)).collect();
        let k2 = Kernel2d {
            data: k1.clone(),
            rows: 7,
            cols: 1,
            centre_r: 3,
            centre_c: 0,
        };
        let (mut a, mut b) = (vec![c(0.0, 0.0); x.len()], vec![c(0.0, 0.0); x.len()]);
        PointOperator::new(rows, cols, &k1, 3)
            .unwrap()
            .apply(&x, &mut a);
        PointOperator2d::new(rows, cols, &k2)
            .unwrap()
            .apply(&x, &mut b);
        assert!(a.iter().zip(&b).all(|(p, q)| (p - q).norm() < 1e-11));
    }

    #[test]
    fn kkt_holds_on_a_seeded_random_2d_problem() {
        for seed in 0..3 {
            let mut rng = SmallRng::seed_from_u64(200 + seed);
            let (rows, cols) = (24, 17);
            let k = rand_kernel2d(&mut rng, 7, 5, 3, 2);
            let x_true: Vec<C64> = (0..rows * cols)
                .map(|_| {
                    if rng.gen_bool(0.08) {
                        rand_c(&mut rng) * 2.0
                    } else {
                        c(0.0, 0.0)
                    }
                })
                .collect();
            let mut img = conv2_direct(&x_true, rows, cols, &k);
            for v in img.iter_mut() {
                *v += rand_c(&mut rng) * 0.05;
            }
            let opts = tight(0.05, Method::Fista);
            let (x, st) = focus_2d(&img, rows, cols, &k, &opts).unwrap();
            assert!(st.converged);
            let v = kkt_violation_2d(&img, &x, rows, cols, &k, st.lambda).unwrap();
            assert!(v < 1e-5, "seed {seed}: KKT violation {v} lambda");
            assert!(x.iter().any(|z| z.norm() > 0.0) && x.iter().any(|z| z.norm() == 0.0));
            let f = objective_2d(&img, &x, rows, cols, &k, st.lambda).unwrap();
            assert!((f - st.objective).abs() <= 1e-9 * f);
            assert!(kkt_violation_2d(&img, &x_true, rows, cols, &k, st.lambda).unwrap() > 0.1);
        }
        let zero = vec![c(0.0, 0.0); 12];
        let k = rand_kernel2d(&mut SmallRng::seed_from_u64(1), 3, 3, 1, 1);
        let (x, st) = focus_2d(&zero, 4, 3, &k, &LassoOptions::default()).unwrap();
        assert!(x.iter().all(|z| *z == c(0.0, 0.0)) && st.iterations == 0);
        let bad = Kernel2d {
            centre_c: 3,
            ..k.clone()
        };
        assert!(focus_2d(&zero, 4, 3, &bad, &LassoOptions::default()).is_err());
        let bad = Kernel2d { rows: 2, ..k };
        assert!(focus_2d(&zero, 4, 3, &bad, &LassoOptions::default()).is_err());
    }

    #[test]
    fn phase_survives_the_soft_threshold() {
        let z = C64::from_polar(2.0, 0.7 * PI);
        let s = soft_threshold(z, 0.5);
        assert!((s.norm() - 1.5).abs() < 1e-12 && (s.arg() - z.arg()).abs() < 1e-12);
        assert_eq!(soft_threshold(z, 2.0), c(0.0, 0.0));
    }

    #[test]
    fn bad_input_is_an_error() {
        let k = [c(1.0, 0.0)];
        let mut img = vec![c(1.0, 0.0); 6];
        let o = LassoOptions::default();
        assert!(focus(&img, 2, 2, &k, 0, &o).is_err());
        assert!(focus(&img, 2, 3, &k, 1, &o).is_err());
        assert!(focus(&img, 2, 3, &[], 0, &o).is_err());
        assert!(focus(&img, 2, 3, &[c(0.0, 0.0)], 0, &o).is_err());
        assert!(focus(&img, 0, 0, &k, 0, &o).is_err());
        let neg = LassoOptions {
            lambda_rel: -1.0,
            ..o
        };
        assert!(focus(&img, 2, 3, &k, 0, &neg).is_err());
        img[2] = c(f64::NAN, 0.0);
        assert_eq!(
            focus(&img, 2, 3, &k, 0, &o).unwrap_err(),
            DspError::NonFinite
        );
        let kn = [c(f64::INFINITY, 0.0)];
        assert_eq!(
            focus(&[c(1.0, 0.0); 6], 2, 3, &kn, 0, &o).unwrap_err(),
            DspError::NonFinite
        );
    }
}
