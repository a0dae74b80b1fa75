//! The whole chain from one [`Config`], one way: recording -> synced periods -> cleaned -> IF
//! matrix -> range spectra -> looks -> image. Each step (in `steps`, `form`, `focus_step`) takes
//! one typed value and gives the next, and ends with its own lap ([`Stage`]); a [`Context`] owns
//! what runs share (FFT plans, MPGA's quantisation table) and a cancellation flag checked between
//! steps. The CLI, benchmarks and tests all go through [`run`] or [`Context::run`]; each stage's
//! time and figures come back in the [`Report`].
mod context;
mod focus_step;
mod form;
mod report;
mod steps;

pub use context::Context;
pub use report::{Report, Stage};

use crate::autofocus::AutofocusMethod;
use crate::cancel::CancelMethod;
use crate::dechirp::DechirpMode;
use crate::geometry::{Acquisition, Window};
use crate::image::{ComplexImage, Image};
use crate::multilook::smooth;
use crate::DspError;
use std::vec::Vec;

/// Which image former to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Former {
    /// Range Migration Algorithm (fast, the default).
    Rma,
    /// Back-projection (exact reference, slower).
    Bp,
}

/// Everything the pipeline needs besides the samples.
#[derive(Debug, Clone)]
pub struct Config {
    /// Acquisition; `start_s: None` means find it with sync.
    pub acq: Acquisition,
    /// Output window and grid.
    pub window: Window,
    /// Image former.
    pub former: Former,
    /// Sub-band looks for speckle reduction (1 = single look, full resolution).
    pub looks: usize,
    /// Sub-aperture looks (1 = whole aperture); the looks are every sub-band x sub-aperture pair.
    pub aperture_looks: usize,
    /// Overlap of neighbouring sub-bands and sub-apertures (0..0.9).
    pub look_overlap: f64,
    /// Gaussian smoothing of the intensity, sigma in m (0 = none).
    pub smooth_m: f64,
    /// Interference cancellation (None = off).
    pub cancel: Option<CancelMethod>,
    /// Clean-space recording of the direct path, for stage 1 and SUB.
    pub direct: Option<Vec<f64>>,
    /// Autofocus (None = off).
    pub autofocus: Option<AutofocusMethod>,
    /// MPGA removes the quantisation phase errors of a `Paper` dechirp (off only for comparisons).
    pub autofocus_quantisation: bool,
    /// MPGA's azimuth sub-bands of Theorem 1 (1 = the paper's single sum).
    pub autofocus_bands: usize,
    /// Sub-bands of MPGA's space-variant stage (0 = off: the paper's MPGA alone; default 3).
    pub autofocus_space_variant_bands: usize,
    /// How dechirp applies the reference delay (`Exact` by default: docs/motion.md).
    pub dechirp: DechirpMode,
    /// Undo the 1/R^2 spreading loss (two-way, to the aperture centre) so near and far parts of an
    /// object show at their reflectivity.
    pub range_gain: bool,
    /// Focus and denoise with a measured response (None = off; see `focus`).
    pub focus: Option<crate::focus::FocusConfig>,
    /// RMA with a mic offset: exact bistatic (default) or the midpoint approximation (comparisons).
    pub bistatic_exact: bool,
    /// Keep the full-band single-look complex image in [`Output::complex`] (off by default: with
    /// several looks it is an extra image formation that only analysis uses).
    pub complex: bool,
}

impl Config {
    /// Defaults for an acquisition: the paper's window, RMA, 3 x 3 looks at 50 % overlap, range gain.
    pub fn new(acq: Acquisition) -> Self {
        let window = Window::default_for(acq.range_m);
        Config {
            acq,
            window,
            former: Former::Rma,
            looks: 3,
            aperture_looks: 3,
            look_overlap: 0.5,
            smooth_m: 0.0,
            range_gain: true,
            focus: None,
            cancel: Some(CancelMethod::S1S2),
            direct: None,
            autofocus: Some(AutofocusMethod::Mpga),
            autofocus_quantisation: true,
            autofocus_bands: 1,
            autofocus_space_variant_bands: 3,
            dechirp: DechirpMode::Exact,
            bistatic_exact: true,
            complex: false,
        }
    }
}

/// The image (normalised magnitude), the full-band complex image when asked for, and the report.
#[derive(Debug, Clone)]
pub struct Output {
    /// Final magnitude image, max 1.
    pub image: Image,
    /// Full-band single-look complex image, when [`Config::complex`] asked for it (or a single
    /// look or the focus stage formed it anyway).
    pub complex: Option<ComplexImage>,
    /// Timings and figures.
    pub report: Report,
}

/// Undoes the 1/R^2 spreading of an image's magnitudes relative to the scene's range: each pixel
/// times (x^2 + y^2) / range^2, so near and far parts of an object show alike.
pub fn apply_range_gain(image: &mut Image, range_m: f64) {
    let w = image.window;
    for r in 0..w.rows {
        for c in 0..w.cols {
            let (x, y) = (w.x(c), w.y(r));
            image.data[r * w.cols + c] *= (x * x + y * y) / (range_m * range_m);
        }
    }
}

/// Runs the chain on one channel of samples with a fresh [`Context`].
pub fn run(rec: &[f64], cfg: &Config) -> Result<Output, DspError> {
    Context::new().run(rec, cfg)
}

/// The chain, step by step; [`Context::run`] calls it.
fn chain(ctx: &mut Context, rec: &[f64], cfg: &Config) -> Result<Output, DspError> {
    let mut report = Report::default();
    ctx.check()?;
    let rec = steps::check(rec, cfg)?;
    let mut laps = report::Laps::start();
    let periods = steps::sync(rec, cfg, ctx, &mut report, &mut laps)?;
    ctx.check()?;
    let cleaned = steps::clean(periods, cfg, ctx, &mut report, &mut laps)?;
    ctx.check()?;
    let ifm = steps::dechirp(&cleaned, cfg, ctx, &mut report, &mut laps)?;
    ctx.check()?;
    let ifm = steps::autofocus(ifm, cfg, ctx, &mut report, &mut laps)?;
    ctx.check()?;
    let former_stage = match cfg.former {
        Former::Rma => Stage::Rma,
        Former::Bp => Stage::Backprojection,
    };
    let mut spectra = ifm.to_spectra();
    drop(ifm);
    laps.lap(former_stage);
    let focus = cfg.focus.as_ref();
    let prepared = match focus {
        Some(fc) => Some(focus_step::prepare(
            &mut spectra,
            fc,
            &cleaned,
            cfg,
            ctx,
            &mut report,
            &mut laps,
        )?),
        None => None,
    };
    drop(cleaned);
    if !(spectra.energy() > 0.0) {
        return Err(DspError::NoSignal(
            "no echo energy inside the image window".into(),
        ));
    }
    ctx.check()?;
    let former = form::ImageFormer {
        cfg,
        positions: &cfg.acq.nominal_positions(),
    };
    // The full-band complex image: when asked for, and for every focus that reads it.
    let full =
        cfg.complex || focus.is_some_and(|fc| fc.method != crate::focus::FocusMethod::Equalise);
    let mut looks = form::looks(&spectra, &former, full, ctx)?;
    laps.lap(former_stage);
    if let (Some(fc), Some(prepared)) = (focus, prepared) {
        ctx.check()?;
        focus_step::refine(
            &mut looks,
            &spectra,
            prepared,
            fc,
            &former,
            ctx,
            &mut report,
            &mut laps,
        )?;
    }
    report.looks = looks.count;
    let mut image = looks.image;
    finish(&mut image, cfg);
    laps.lap(former_stage);
    report.timings_ms = laps.into_timings();
    if image.data.iter().any(|v| !v.is_finite()) {
        return Err(DspError::NonFinite);
    }
    Ok(Output {
        image,
        complex: if cfg.complex { looks.complex } else { None },
        report,
    })
}

/// The image's last touches: range gain, optional smoothing, normalised to a maximum of 1.
fn finish(image: &mut Image, cfg: &Config) {
    if cfg.range_gain {
        apply_range_gain(image, cfg.acq.range_m);
    }
    if cfg.smooth_m > 0.0 {
        let w = &cfg.window;
        let inten: Vec<f64> = image.data.iter().map(|v| v * v).collect();
        let sm = smooth(
            &inten,
            w.rows,
            w.cols,
            cfg.smooth_m / w.dy(),
            cfg.smooth_m / w.dx(),
        );
        image.data = sm.into_iter().map(|v| v.max(0.0).sqrt()).collect();
    }
    image.normalise();
}

#[cfg(test)]
mod tests;
