//! The operators R the solvers take: [`LinOp`] (what a solver needs of R), the 1-D column
//! convolution [`PointOperator`] and the 2-D one [`PointOperator2d`], both by zero-padded FFT.
use crate::fft::Fft;
use crate::{DspError, C64};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

/// What the Lasso solvers need of a linear operator R on row-major complex images.
pub trait LinOp {
    /// (rows, cols) of the images R maps (to images of the same shape).
    fn shape(&self) -> (usize, usize);
    /// out = R x.
    fn apply(&mut self, x: &[C64], out: &mut [C64]);
    /// out = R^H y.
    fn adjoint(&mut self, y: &[C64], out: &mut [C64]);
    /// An upper bound of the Lipschitz constant 2 ||R||^2 of the gradient of ||I - R X||^2 (never
    /// below the truth, or the proximal-gradient step can diverge).
    fn lipschitz(&self) -> f64;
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

impl LinOp for PointOperator {
    fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    fn apply(&mut self, x: &[C64], out: &mut [C64]) {
        self.filter(x, out, false)
    }
    fn adjoint(&mut self, y: &[C64], out: &mut [C64]) {
        self.filter(y, out, true)
    }
    /// 2 max |K|^2 (see the module doc of `lasso`).
    fn lipschitz(&self) -> f64 {
        lipschitz_of(&self.spectrum)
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
    fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    fn apply(&mut self, x: &[C64], out: &mut [C64]) {
        self.filter(x, out, false)
    }
    fn adjoint(&mut self, y: &[C64], out: &mut [C64]) {
        self.filter(y, out, true)
    }
    /// 2 max |DFT2(K)|^2.
    fn lipschitz(&self) -> f64 {
        lipschitz_of(&self.spectrum)
    }
}

pub(super) fn check_shape(
    rows: usize,
    cols: usize,
    kernel: &[C64],
    centre: usize,
) -> Result<(), DspError> {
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
