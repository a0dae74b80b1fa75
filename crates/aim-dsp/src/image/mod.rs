//! Images over a window: complex and magnitude grids, normalisation, resampling, peak finding;
//! ndarray views of them, and their pictures ([`colormap`]).
//!
//! Row index = y ascending (near to far), column index = x ascending (docs/architecture.md section 3).
use crate::geometry::Window;
use crate::interp::bilinear;
use alloc::vec::Vec;

pub mod colormap;
mod complex;
mod views;

pub use complex::ComplexImage;

/// A magnitude image on a window, row-major, normalised to a maximum of 1 (unless all zero).
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Where the pixel centres lie.
    pub window: Window,
    /// rows * cols values.
    pub data: Vec<f64>,
}

impl Image {
    /// Scales so that the maximum is 1; an all-zero image stays zero.
    pub fn normalise(&mut self) {
        let mx = self.data.iter().cloned().fold(0.0, f64::max);
        if mx > 0.0 && mx.is_finite() {
            for v in &mut self.data {
                *v /= mx;
            }
        }
    }

    /// Value at (row, col).
    pub fn at(&self, r: usize, c: usize) -> f64 {
        self.data[r * self.window.cols + c]
    }

    /// Bilinear sample at physical (x, y); 0 outside the window.
    pub fn sample(&self, x: f64, y: f64) -> f64 {
        let w = &self.window;
        bilinear(
            &self.data,
            w.rows,
            w.cols,
            (y - w.y_m[0]) / w.dy(),
            (x - w.x_m[0]) / w.dx(),
        )
    }

    /// This image resampled onto another window (bilinear), not renormalised.
    pub fn resample(&self, to: &Window) -> Image {
        let mut data = Vec::with_capacity(to.rows * to.cols);
        for r in 0..to.rows {
            for c in 0..to.cols {
                data.push(self.sample(to.x(c), to.y(r)));
            }
        }
        Image { window: *to, data }
    }

    /// (row, col) of the largest pixel.
    pub fn argmax(&self) -> (usize, usize) {
        let mut best = (0, f64::MIN);
        for (i, &v) in self.data.iter().enumerate() {
            if v > best.1 {
                best = (i, v);
            }
        }
        (best.0 / self.window.cols, best.0 % self.window.cols)
    }

    /// Peak position (x, y) in metres, refined to sub-pixel by a parabola through 3 pixels per axis.
    pub fn peak_position(&self) -> [f64; 2] {
        let (r, c) = self.argmax();
        let w = &self.window;
        let refine = |a: f64, b: f64, cc: f64| {
            let den = a - 2.0 * b + cc;
            if den.abs() > 1e-300 {
                (0.5 * (a - cc) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        };
        let dc = if c > 0 && c + 1 < w.cols {
            refine(self.at(r, c - 1), self.at(r, c), self.at(r, c + 1))
        } else {
            0.0
        };
        let dr = if r > 0 && r + 1 < w.rows {
            refine(self.at(r - 1, c), self.at(r, c), self.at(r + 1, c))
        } else {
            0.0
        };
        [w.x(c) + dc * w.dx(), w.y(r) + dr * w.dy()]
    }
}
