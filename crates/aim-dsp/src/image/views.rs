//! The library's arrays as ndarray views (the design card's array type): zero-copy, shaped as
//! the data are laid out, so a user can slice, reduce or save them (`ndarray-npy`) directly.
use super::{ComplexImage, Image};
use crate::spectra::RangeSpectra;
use crate::C64;
use ndarray::{Array2, ArrayView2, ArrayViewMut2, ShapeError};

impl Image {
    /// The image as a rows x cols view: row r at y(r) (near range first), column c at x(c).
    pub fn view(&self) -> ArrayView2<'_, f64> {
        let w = &self.window;
        ArrayView2::from_shape((w.rows, w.cols), &self.data).expect("rows * cols values")
    }

    /// [`Image::view`], mutable.
    pub fn view_mut(&mut self) -> ArrayViewMut2<'_, f64> {
        let w = self.window;
        ArrayViewMut2::from_shape((w.rows, w.cols), &mut self.data).expect("rows * cols values")
    }

    /// An image from a rows x cols array on `window` (any memory order); an error when the
    /// shape is not the window's.
    pub fn from_array(
        window: crate::geometry::Window,
        a: Array2<f64>,
    ) -> Result<Image, ShapeError> {
        if a.dim() != (window.rows, window.cols) {
            return Err(ShapeError::from_kind(ndarray::ErrorKind::IncompatibleShape));
        }
        let data = if a.is_standard_layout() {
            a.into_raw_vec_and_offset().0
        } else {
            a.iter().copied().collect()
        };
        Ok(Image { window, data })
    }
}

impl ComplexImage {
    /// The complex image as a rows x cols view, laid out as [`Image::view`].
    pub fn view(&self) -> ArrayView2<'_, C64> {
        let w = &self.window;
        ArrayView2::from_shape((w.rows, w.cols), &self.data).expect("rows * cols values")
    }
}

impl RangeSpectra {
    /// The range spectra (the IF matrix after its FFT) as an n_chirps x n_freq view: row n is
    /// chirp n, column k the frequency `f_start + k df`.
    pub fn view(&self) -> ArrayView2<'_, C64> {
        ArrayView2::from_shape((self.n_chirps, self.n_freq), &self.data)
            .expect("n_chirps * n_freq values")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Window;
    use alloc::vec;

    fn window() -> Window {
        Window {
            x_m: [-0.1, 0.1],
            y_m: [0.3, 0.5],
            cols: 3,
            rows: 2,
        }
    }

    #[test]
    fn views_index_as_at_does() {
        let im = Image {
            window: window(),
            data: vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
        };
        let v = im.view();
        assert_eq!(v.dim(), (2, 3));
        for r in 0..2 {
            for c in 0..3 {
                assert_eq!(v[[r, c]], im.at(r, c));
            }
        }
        // A transposed (Fortran-order) array comes back in the image's row-major order.
        let t = Array2::from_shape_vec((3, 2), vec![0.0, 3.0, 1.0, 4.0, 2.0, 5.0])
            .unwrap()
            .reversed_axes();
        assert_eq!(Image::from_array(window(), t).unwrap(), im);
        assert!(Image::from_array(window(), Array2::zeros((3, 2))).is_err());
    }

    #[test]
    fn spectra_view_is_chirps_by_frequency() {
        let s = RangeSpectra {
            n_chirps: 2,
            n_freq: 3,
            f_start: 10e3,
            df: 100.0,
            data: (0..6).map(|i| C64::new(i as f64, -(i as f64))).collect(),
        };
        let v = s.view();
        assert_eq!(v.dim(), (2, 3));
        assert_eq!(v[[1, 2]], C64::new(5.0, -5.0));
    }
}
