//! The whole chain from one [`Config`], one way: recording -> synced periods -> cleaned -> IF
//! matrix -> range spectra -> looks -> image. Each step (in `steps`, `form`, `focus_step`) takes
//! one typed value and gives the next, and ends with its own lap ([`Stage`]); a [`Context`] owns
//! what runs share (FFT plans, MPGA's quantisation table) and a cancellation flag checked between
//! steps. The CLI, benchmarks and tests all go through [`run`] or [`Context::run`]; each stage's
//! time and figures come back in the [`Report`].
mod config;
mod context;
mod focus_step;
mod form;
pub mod gaps;
mod report;
mod steps;

pub use config::{CancelConfig, Config, Former, FormerConfig, LooksConfig};
pub use context::Context;
pub use report::{DechirpReport, Report, Stage, SyncReport};

use crate::dechirp::IfMatrix;
use crate::denoise::{self, DenoiseMethod};
use crate::geometry::Acquisition;
use crate::image::{ComplexImage, Image};
use crate::DspError;
use std::vec::Vec;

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

/// Where the chirp train's periods lie in a recording: what the steps after the IF matrix need of
/// it (the focus stage renders its point response on the same periods).
#[derive(Debug, Clone, PartialEq)]
pub struct Train {
    /// Emission time of the first chirp, s.
    pub start_s: f64,
    /// The device position of every chirp (nominal, along the swipe).
    pub positions: Vec<[f64; 2]>,
    /// Length of the recording, samples.
    pub rec_len: usize,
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

/// [`apply_range_gain`] for a bistatic pair: each pixel times R_t R_r / range^2, the distances
/// from the aperture centre's speaker and mic ([`Acquisition::spreading_m2`]).
pub fn apply_spreading_gain(image: &mut Image, acq: &Acquisition) {
    let w = image.window;
    let r2 = acq.range_m * acq.range_m;
    for r in 0..w.rows {
        for c in 0..w.cols {
            image.data[r * w.cols + c] *= acq.spreading_m2([w.x(c), w.y(r)]) / r2;
        }
    }
}

/// The resolution cell of `acq` on `w`'s grid, in pixels: c / 2B along y, lambda_c R / 2L along x.
pub fn resolution_cell(acq: &Acquisition, w: &crate::geometry::Window) -> denoise::Cell {
    let c = acq.sound_speed;
    let band = (acq.chirp.f1 - acq.chirp.f0).abs().max(1.0);
    let fc = 0.5 * (acq.chirp.f0 + acq.chirp.f1);
    denoise::Cell {
        rows: c / (2.0 * band) / w.dy(),
        cols: (c / fc) * acq.range_m / (2.0 * acq.aperture_m.max(1e-6)) / w.dx(),
    }
}

/// Runs the chain on one channel of samples with a fresh [`Context`].
pub fn run(rec: &[f64], cfg: &Config) -> Result<Output, DspError> {
    Context::new().run(rec, cfg)
}

/// The chain, step by step; [`Context::run`] calls it. `known`: the train found by the caller's
/// own sync of these samples under `cfg.acq` (used instead of running sync again).
fn chain(
    ctx: &mut Context,
    rec: &[f64],
    cfg: &Config,
    known: Option<&crate::sync::SyncResult>,
) -> Result<Output, DspError> {
    let mut report = Report::default();
    ctx.check()?;
    let rec = steps::check(rec, cfg)?;
    let mut laps = report::Laps::start();
    let periods = steps::sync(rec, cfg, known, ctx, &mut report, &mut laps)?;
    ctx.check()?;
    let cleaned = steps::clean(periods, cfg, ctx, &mut report, &mut laps)?;
    ctx.check()?;
    let cleaned = steps::ambient(cleaned, cfg, ctx, &mut report, &mut laps)?;
    ctx.check()?;
    let ifm = steps::dechirp(&cleaned, cfg, ctx, &mut report, &mut laps)?;
    ctx.check()?;
    let train = Train {
        start_s: cleaned.start_s,
        positions: cleaned.positions.clone(),
        rec_len: cleaned.samples.len(),
    };
    // The cleaned samples are done with; their memory, which cancellation has written (so its
    // pages are in), is autofocus's and then the RMA's working memory: fresh pages are slow to
    // fault in (0.8 ms for the strips' bands on the development VM).
    let spare = match cleaned.samples {
        std::borrow::Cow::Owned(v) => v,
        std::borrow::Cow::Borrowed(_) => Vec::new(),
    };
    after_if(ctx, ifm, &train, report, laps, cfg, spare)
}

/// The chain from the IF matrix on: the lost samples' chirps dropped, autofocus, the former and
/// its looks, focus, range gain. Autofocus and the full-band look work in `spare`'s memory where
/// it suffices (viewed as complex values; freed after the looks).
fn after_if(
    ctx: &mut Context,
    ifm: IfMatrix,
    train: &Train,
    mut report: Report,
    mut laps: report::Laps,
    cfg: &Config,
    mut spare: Vec<f64>,
) -> Result<Output, DspError> {
    ctx.check()?;
    // Only autofocus and the RMA's full-band look borrow it: otherwise it is freed now.
    if cfg.autofocus.is_none() && cfg.former.method != Former::Rma {
        spare = Vec::new();
    }
    let mut ifm = ifm;
    gaps::drop_lost(&mut ifm, train, cfg, &mut report)?;
    let even = spare.len() & !1;
    let work: &mut [crate::C64] =
        bytemuck::try_cast_slice_mut(&mut spare[..even]).unwrap_or_default();
    let ifm = steps::autofocus(ifm, cfg, ctx, &mut report, &mut laps, work)?;
    ctx.check()?;
    let former_stage = match cfg.former.method {
        Former::Rma => Stage::Rma,
        Former::Bp => Stage::Backprojection,
    };
    let mut spectra = ifm.to_spectra();
    drop(ifm);
    laps.lap(former_stage);
    // `--denoise lasso` without a response: the paper's Lasso with a flat device.
    let flat_lasso =
        (cfg.focus.is_none() && cfg.denoise.method == DenoiseMethod::Lasso).then(|| {
            let mut fc = crate::focus::FocusConfig::new(crate::response::Response::flat());
            fc.method = crate::focus::FocusMethod::Lasso;
            fc
        });
    let focus = cfg.focus.as_ref().or(flat_lasso.as_ref());
    let prepared = match focus {
        Some(fc) => Some(focus_step::prepare(
            &mut spectra,
            fc,
            train,
            cfg,
            ctx,
            &mut report,
            &mut laps,
        )?),
        None => None,
    };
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
    let mut looks = form::looks(&spectra, &former, full, ctx, work)?;
    drop(spare);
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
    // A refined focus (CLEAN, the Lasso) replaced the formed look with its deconvolution.
    let focused = report.focus.as_ref().is_some_and(|f| f.mode != "equalise");
    let mut image = looks.image;
    if cfg.range_gain {
        apply_spreading_gain(&mut image, &cfg.acq);
    }
    laps.lap(former_stage);
    // `--denoise sva`: the complex single look's side lobes nulled before its magnitudes (charged
    // to the denoise stage).
    let apodized = cfg.denoise.method.apodizes() && looks.count == 1 && !focused;
    if let (true, Some(c)) = (apodized, looks.complex.as_ref()) {
        let cell = resolution_cell(&cfg.acq, &cfg.window);
        let (rows, cols) = (c.window.rows, c.window.cols);
        let across = if cfg.denoise.sva_cols { cell.cols } else { 0.0 };
        image.data = denoise::sva(&c.data, rows, cols, (cell.rows, across))
            .iter()
            .map(|v| v.norm())
            .collect();
        if cfg.range_gain {
            apply_spreading_gain(&mut image, &cfg.acq);
        }
    }
    let mut dr = denoise::denoise_focused(
        &mut image,
        resolution_cell(&cfg.acq, &cfg.window),
        looks.count,
        focused,
        &cfg.denoise,
    );
    dr.apodized = apodized && looks.complex.is_some();
    report.denoise = Some(dr);
    image.normalise();
    laps.lap(Stage::Denoise);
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

#[cfg(test)]
mod tests;
