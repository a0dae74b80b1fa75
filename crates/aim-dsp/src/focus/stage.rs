//! The stages as the pipeline runs them: CLEAN ([`clean_stage`], the default's sparse
//! refinement) and the paper's Lasso ([`stage`]), on one set-up: a unit point at the window's
//! centre pixel on the data's grid, equalised like the data, imaged by the data's former.
use super::clean::{self, Beam};
use super::config::{FocusConfig, FocusReport, KernelMode, Restore};
use super::equalise::equalise;
use super::lasso::focus_image_with;
use super::point::{band_of, centre_pixel, kernel_of, point_kernel, taps_for, PointKernel};
use super::restore::clean_beam;
use crate::geometry::{Acquisition, Window};
use crate::image::ComplexImage;
use crate::lasso::LassoStats;
use crate::metrics::kernel_islr_db;
use crate::spectra::RangeSpectra;
use crate::{m, DspError, C64};
use alloc::vec::Vec;

/// The unit point both stages model the data with: at the centre pixel (`r0`, `c0`) of the
/// window, its range spectra on the data's grid, equalised when the data were, and its image.
struct CentrePoint {
    spectra: RangeSpectra,
    image: ComplexImage,
    r0: usize,
    c0: usize,
}

/// [`CentrePoint`] from the point's spectra (computed once by the caller, at [`centre_pixel`])
/// and the pipeline's `form(spectra, first_chirp)`.
fn centre_point<F>(
    spectra: &RangeSpectra,
    w: &Window,
    cfg: &FocusConfig,
    form: &mut F,
    point: RangeSpectra,
) -> Result<CentrePoint, DspError>
where
    F: FnMut(&RangeSpectra, usize) -> Result<ComplexImage, DspError>,
{
    let (r0, c0, _) = centre_pixel(w);
    let mut pt = point;
    if pt.n_chirps != spectra.n_chirps || pt.n_freq != spectra.n_freq {
        return Err(DspError::InvalidParameter(
            "the point's spectra are not on the data's grid".into(),
        ));
    }
    if cfg.method.equalises() {
        // The data were equalised before forming: so is the point that models them.
        equalise(&mut pt, &cfg.response, cfg.equalise_rel)?;
    }
    let image = form(&pt, 0)?;
    Ok(CentrePoint {
        spectra: pt,
        image,
        r0,
        c0,
    })
}

/// The sparse refinement of the default (and of `--focus clean`): CLEAN with the 2-D image of a
/// unit point at [`centre_pixel`] (`point`: its spectra on the data's grid, equalised like the
/// data when `cfg.method` equalises), restored with a Gaussian clean beam of the flat-response
/// range width (0.886 c / 2B) and of the dirty beam's own -3 dB width along x, plus the residual.
/// Returns the magnitude (not normalised) and the report.
pub fn clean_stage<F>(
    spectra: &RangeSpectra,
    acq: &Acquisition,
    complex: &ComplexImage,
    cfg: &FocusConfig,
    mut form: F,
    point: RangeSpectra,
) -> Result<(Vec<f64>, FocusReport), DspError>
where
    F: FnMut(&RangeSpectra, usize) -> Result<ComplexImage, DspError>,
{
    let w = complex.window;
    let c = acq.sound_speed;
    let CentrePoint {
        image: beam_img,
        r0,
        c0,
        ..
    } = centre_point(spectra, &w, cfg, &mut form, point)?;
    let band = band_of(spectra);
    // On magnitudes: the complex point image is not shift-invariant along x (a point off the
    // aperture's axis is seen squinted, its image carries a linear phase along x of about 0.7 rad
    // over the main lobe at 3 cm off axis, which a shifted complex beam cannot subtract: measured,
    // complex CLEAN diverged on the (3, 42) cm point), while its magnitude is (docs/focus.md).
    let real = |v: &[C64]| -> Vec<C64> { v.iter().map(|z| C64::new(z.norm(), 0.0)).collect() };
    // Scaled to 1 at the point, so components are in the image's units (as the residual is).
    let b0 = beam_img.data[r0 * w.cols + c0].norm();
    if !(b0 > 0.0) {
        return Err(DspError::NoSignal(
            "the point response is zero at the point".into(),
        ));
    }
    let beam_mag: Vec<C64> = beam_img
        .data
        .iter()
        .map(|z| C64::new(z.norm() / b0, 0.0))
        .collect();
    let beam = Beam {
        data: &beam_mag,
        r0,
        c0,
    };
    let (comp, res, st) = clean::clean(&real(&complex.data), w.rows, w.cols, &beam, &cfg.clean)?;
    let row: Vec<f64> = (0..w.cols)
        .map(|j| beam_img.data[r0 * w.cols + j].norm())
        .collect();
    let width_x = crate::metrics::width_at(&row, c0, 1.0 / m::sqrt(2.0)) * w.dx();
    let fwhm_y = 0.886 * c / (2.0 * band.max(1.0));
    let out = clean::restore(
        &comp,
        &res,
        w.rows,
        w.cols,
        &clean_beam(fwhm_y, w.dy()),
        &clean_beam(width_x.max(w.dx()), w.dx()),
    );
    let taps = taps_for(band, c, w.dy(), cfg.half_cells, w.rows);
    let (k, kc) = kernel_of(&beam_img, taps)?;
    let e_in: f64 = complex.data.iter().map(|v| v.norm_sqr()).sum();
    let e_out: f64 = out.iter().map(|v| v.norm_sqr()).sum();
    let report = FocusReport {
        applied: true,
        method: cfg.method.name(),
        mode: "clean",
        restore: "beam",
        images: 1,
        kernel: "2d",
        taps: w.rows,
        kernel_cols: w.cols,
        iterations: st.iterations,
        column_iterations: st.iterations,
        converged: st.converged,
        energy_kept: if e_in > 0.0 { e_out / e_in } else { 0.0 },
        kernel_islr_db: kernel_islr_db(&k, kc, band, c, w.dy()),
        ..Default::default()
    };
    Ok((out.iter().map(|v| v.norm()).collect(), report))
}

/// The whole stage as the pipeline runs it. `form(spectra, first_chirp)` is the pipeline's image
/// former and `point` the range spectra of a unit point at [`centre_pixel`] on the data's grid,
/// computed once beforehand (the pipeline dechirps [`point_recording`](crate::focus::point_recording); [`point_spectra`](crate::focus::point_spectra) is the
/// analytic shortcut), so the point
/// goes through the same chain as the data; `complex` is the data's full-band image from
/// `spectra`. Returns the focused magnitude (not normalised) and the report.
///
/// Full band (default): one kernel from the full-band point image, one Lasso, and the result replaces
/// the multi-look image. Per look: every sub-band x sub-aperture look of `looks` (as
/// `multilook::sub_bands` / `sub_apertures` cut them, with `overlap`) is formed again, for the data
/// and for the point, focused with its own kernel and beam, and the magnitudes are averaged
/// incoherently (`multilook::combine`).
#[allow(clippy::too_many_arguments)]
pub fn stage<F>(
    spectra: &RangeSpectra,
    acq: &Acquisition,
    complex: &ComplexImage,
    looks: (usize, usize),
    overlap: f64,
    cfg: &FocusConfig,
    mut form: F,
    point: RangeSpectra,
) -> Result<(Vec<f64>, FocusReport), DspError>
where
    F: FnMut(&RangeSpectra, usize) -> Result<ComplexImage, DspError>,
{
    use crate::multilook::{combine, sub_apertures, sub_bands};
    let w = complex.window;
    let c = acq.sound_speed;
    let CentrePoint {
        spectra: point,
        image: full_point,
        ..
    } = centre_point(spectra, &w, cfg, &mut form, point)?;
    let band = band_of(spectra);
    let taps = taps_for(band, c, w.dy(), cfg.half_cells, w.rows);
    let pk = point_kernel(&full_point, taps, cfg)?;
    let (k, centre) = pk.centre_column();
    let mut report = FocusReport {
        applied: true,
        method: cfg.method.name(),
        mode: if cfg.research.per_look {
            "per_look"
        } else {
            "full_band"
        },
        restore: match cfg.research.restore {
            Restore::Beam => "beam",
            Restore::Sparse => "sparse",
        },
        kernel: match cfg.research.kernel {
            KernelMode::TwoD => "2d",
            KernelMode::Column => "column",
        },
        taps,
        kernel_cols: match &pk {
            PointKernel::Column(..) => 1,
            PointKernel::TwoD(k2) => k2.cols,
        },
        lambda_rel: cfg.lasso.lambda_rel,
        converged: true,
        kernel_islr_db: kernel_islr_db(&k, centre, band, c, w.dy()),
        ..Default::default()
    };
    let note = |st: &LassoStats, r: &mut FocusReport| {
        r.images += 1;
        r.iterations += st.iterations;
        r.column_iterations += st.column_iterations;
        r.converged &= st.converged;
    };
    if !cfg.research.per_look || looks.0 * looks.1 <= 1 {
        let full = focus_image_with(complex, &pk, band, c, cfg)?;
        note(&full.stats, &mut report);
        let e_in: f64 = complex.data.iter().map(|v| v.norm_sqr()).sum();
        let e_out: f64 = full.image.data.iter().map(|v| v.norm_sqr()).sum();
        report.energy_kept = if e_in > 0.0 { e_out / e_in } else { 0.0 };
        return Ok((full.image.data.iter().map(|v| v.norm()).collect(), report));
    }
    let mut mags = Vec::new();
    for (n0, len) in sub_apertures(spectra.n_chirps, looks.1, overlap) {
        let (sa, pa) = (
            spectra.sub_aperture(n0, n0 + len),
            point.sub_aperture(n0, n0 + len),
        );
        for (sb, pb) in sub_bands(&sa, looks.0, overlap)
            .iter()
            .zip(sub_bands(&pa, looks.0, overlap).iter())
        {
            let b = band_of(sb);
            let t = taps_for(b, c, w.dy(), cfg.half_cells, w.rows);
            let kl = point_kernel(&form(pb, n0)?, t, cfg)?;
            let f = focus_image_with(&form(sb, n0)?, &kl, b, c, cfg)?;
            note(&f.stats, &mut report);
            mags.push(f.image.data.iter().map(|v| v.norm()).collect::<Vec<f64>>());
        }
    }
    Ok((combine(&mags), report))
}
