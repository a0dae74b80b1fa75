//! The Lasso on one complex image: solve with a point kernel of either model, then restore.
use super::config::{FocusConfig, Restore};
use super::point::PointKernel;
use super::restore::{clean_beam, convolve_columns};
use crate::image::ComplexImage;
use crate::lasso::{focus as lasso, solve, LassoStats, PointOperator2d};
use crate::{DspError, C64};

/// Result of focusing one complex image.
#[derive(Debug, Clone)]
pub struct Focused {
    /// The output (restored or sparse), same window.
    pub image: ComplexImage,
    /// The solver's figures.
    pub stats: LassoStats,
}

/// Focuses one complex image with its point response and restores it (`band_hz` sets the beam).
pub fn focus_image(
    image: &ComplexImage,
    kernel: &[C64],
    centre: usize,
    band_hz: f64,
    c: f64,
    cfg: &FocusConfig,
) -> Result<Focused, DspError> {
    focus_image_with(
        image,
        &PointKernel::Column(kernel.to_vec(), centre),
        band_hz,
        c,
        cfg,
    )
}

/// [`focus_image`] with a point response of either model.
pub fn focus_image_with(
    image: &ComplexImage,
    kernel: &PointKernel,
    band_hz: f64,
    c: f64,
    cfg: &FocusConfig,
) -> Result<Focused, DspError> {
    let w = &image.window;
    let (x, stats) = match kernel {
        PointKernel::Column(k, centre) => {
            lasso(&image.data, w.rows, w.cols, k, *centre, &cfg.lasso)?
        }
        PointKernel::TwoD(k) => solve(
            &mut PointOperator2d::new(w.rows, w.cols, k)?,
            &image.data,
            &cfg.lasso,
        )?,
    };
    let data = match cfg.research.restore {
        Restore::Sparse => x,
        Restore::Beam => {
            let fwhm = 0.886 * c / (2.0 * band_hz.max(1.0));
            convolve_columns(&x, w.rows, w.cols, &clean_beam(fwhm, w.dy()))
        }
    };
    Ok(Focused {
        image: ComplexImage { window: *w, data },
        stats,
    })
}
