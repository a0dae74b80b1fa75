//! The whole chain from one `Config`: sync, dechirp, image formation (per look), multi-look.
//! The CLI, benchmarks and tests all go through [`run`]; each stage's time and figures come back
//! in the [`Report`].
use crate::autofocus::{autofocus_with, AutofocusMethod, AutofocusOptions, AutofocusReport};
use crate::backprojection::{backproject, BpMode};
use crate::cancel::{cancel, CancelMethod, CancelReport};
use crate::dechirp::{dechirp_with, DechirpMode};
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::image::{ComplexImage, Image};
use crate::multilook::{combine, smooth, sub_apertures, sub_bands};
use crate::rma::{rma, RmaOptions};
use crate::sync::find_start;
use crate::DspError;
use std::string::String;
use std::time::Instant;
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
        }
    }
}

/// What the run measured.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// (stage, milliseconds) in order.
    pub timings_ms: Vec<(String, f64)>,
    /// Things the user should know.
    pub warnings: Vec<String>,
    /// Chirps used.
    pub chirps: usize,
    /// Emission time of the first chirp, s, and where it came from ("given" or "sync").
    pub start_s: f64,
    /// "given" or "sync".
    pub start_source: String,
    /// Folded correlation peak over median, when sync ran.
    pub sync_peak_ratio: Option<f64>,
    /// Chirps sync found on the line through their arrivals, when sync ran.
    pub sync_chirps_found: Option<usize>,
    /// Chirps sync did not find (dropouts) or found off their slot.
    pub sync_missing: Vec<usize>,
    /// RMS of the chirps' arrival times about the fitted line, microseconds.
    pub sync_residual_rms_us: Option<f64>,
    /// Largest |arrival - line|, microseconds.
    pub sync_residual_max_us: Option<f64>,
    /// Fitted chirp period, s.
    pub sync_period_s: Option<f64>,
    /// Dechirp low-pass cut-off, Hz.
    pub lpf_hz: f64,
    /// Looks averaged.
    pub looks: usize,
    /// The cancellation stage's figures, when it ran.
    pub cancel: Option<CancelReport>,
    /// The autofocus stage's figures, when it ran.
    pub autofocus: Option<AutofocusReport>,
    /// The focus stage's figures, when it ran.
    pub focus: Option<crate::focus::FocusReport>,
}

/// The image (normalised magnitude), the full-band complex image, and the report.
#[derive(Debug, Clone)]
pub struct Output {
    /// Final magnitude image, max 1.
    pub image: Image,
    /// Full-band single-look complex image (for autofocus and focus stages).
    pub complex: ComplexImage,
    /// Timings and figures.
    pub report: Report,
}

fn lap(t: &mut Instant, report: &mut Report, name: &str) {
    let now = Instant::now();
    report
        .timings_ms
        .push((name.into(), (now - *t).as_secs_f64() * 1e3));
    *t = now;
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

/// Runs the chain on one channel of samples.
pub fn run(rec: &[f64], cfg: &Config) -> Result<Output, DspError> {
    let mut report = Report {
        looks: cfg.looks.max(1),
        ..Default::default()
    };
    let mut fft = Fft::new();
    let acq = &cfg.acq;
    acq.validate()?;
    cfg.window.validate()?;
    crate::error::check_finite(rec)?;
    if rec.iter().all(|&v| v == 0.0) {
        return Err(DspError::NoSignal("the recording is silent".into()));
    }
    let mut t = Instant::now();
    let start = match acq.start_s {
        Some(s) => {
            report.start_source = "given".into();
            s
        }
        None => {
            let off = acq.mic_offset_m;
            let direct = (off[0] * off[0] + off[1] * off[1]).sqrt() / acq.sound_speed;
            let r = find_start(rec, acq, direct, &mut fft)?;
            report.start_source = "sync".into();
            report.sync_peak_ratio = Some(r.peak_ratio);
            report.sync_chirps_found = Some(r.chirps_found);
            report.sync_missing = r.missing.clone();
            report.sync_residual_rms_us = Some(r.residual_rms_s * 1e6);
            report.sync_residual_max_us = Some(r.residual_max_s * 1e6);
            report.sync_period_s = Some(r.period_s);
            report.warnings.push(
                "start of the chirp train found from the strongest arrival, taken as the direct path".into(),
            );
            report.warnings.extend(r.warnings.iter().cloned());
            lap(&mut t, &mut report, "sync");
            r.start_s
        }
    };
    report.start_s = start;
    let cleaned;
    let rec = match cfg.cancel {
        Some(method) => {
            let (clean, cr) = cancel(
                rec,
                cfg.direct.as_deref(),
                acq,
                start,
                &cfg.window,
                method,
                &mut fft,
            )?;
            report.warnings.extend(cr.warnings.iter().cloned());
            report.cancel = Some(cr);
            cleaned = clean;
            lap(&mut t, &mut report, "cancel");
            &cleaned[..]
        }
        None => rec,
    };
    let positions = acq.nominal_positions();
    let ifm = dechirp_with(
        rec,
        acq,
        start,
        &positions,
        &cfg.window,
        cfg.dechirp,
        &mut fft,
    )?;
    report.lpf_hz = ifm.lpf_hz;
    report.chirps = acq.n_chirps;
    lap(&mut t, &mut report, "dechirp");
    run_from_if(ifm, rec.len(), start, report, cfg, fft, t)
}

/// The chain after dechirp (autofocus, former, looks, focus) on an IF matrix whose first chirp was
/// emitted at `start` in a recording of `rec_len` samples: what [`run`] does, for callers that
/// dechirp themselves (the per-period stream processor, `stream`).
pub fn run_from_if(
    mut ifm: crate::dechirp::IfMatrix,
    rec_len: usize,
    start: f64,
    mut report: Report,
    cfg: &Config,
    mut fft: Fft,
    mut t: Instant,
) -> Result<Output, DspError> {
    let acq = &cfg.acq;
    let positions = acq.nominal_positions();
    if let Some(method) = cfg.autofocus {
        let opts = AutofocusOptions {
            quantisation: cfg.autofocus_quantisation,
            #[cfg(feature = "experimental")]
            bands: cfg.autofocus_bands,
            space_variant_bands: cfg.autofocus_space_variant_bands,
            ..AutofocusOptions::new(method)
        };
        let ar = autofocus_with(&mut ifm, acq, &cfg.window, &opts, &mut fft)?;
        report.warnings.extend(ar.warnings.iter().cloned());
        report.autofocus = Some(ar);
        lap(&mut t, &mut report, "autofocus");
    }
    let mut spectra = ifm.to_spectra();
    let mut equalised = None;
    if let Some(fc) = cfg.focus.as_ref().filter(|f| f.method.equalises()) {
        let t0 = Instant::now();
        let warn = crate::focus::inversion_warnings(&fc.response, &spectra, fc.equalise_rel);
        report.warnings.extend(warn);
        let most = crate::focus::equalise(&mut spectra, &fc.response, fc.equalise_rel)?;
        let d = t0.elapsed();
        t += d; // the former's lap leaves the focus out
        equalised = Some((most, d.as_secs_f64() * 1e3));
    }
    if !(spectra.energy() > 0.0) {
        return Err(DspError::NoSignal(
            "no echo energy inside the image window".into(),
        ));
    }
    let form = |s: &crate::spectra::RangeSpectra,
                n0: usize,
                fft: &mut Fft|
     -> Result<ComplexImage, DspError> {
        let n = s.n_chirps;
        let sub = Acquisition {
            n_chirps: n,
            aperture_m: acq.spacing_m() * (n - 1) as f64,
            ..acq.clone()
        };
        let x_offset_m = positions[n0][0] + 0.5 * sub.aperture_m;
        match cfg.former {
            Former::Rma => rma(
                s,
                &sub,
                &cfg.window,
                &RmaOptions {
                    x_offset_m,
                    bistatic_exact: cfg.bistatic_exact,
                    ..RmaOptions::default()
                },
                fft,
            ),
            Former::Bp => backproject(
                s,
                &positions[n0..n0 + n],
                acq.mic_offset_m,
                acq.sound_speed,
                &cfg.window,
                BpMode::Oversampled(16),
                fft,
            ),
        }
    };
    let complex = form(&spectra, 0, &mut fft)?;
    let mut image = if cfg.looks > 1 || cfg.aperture_looks > 1 {
        let mut mags = Vec::new();
        for (n0, len) in sub_apertures(spectra.n_chirps, cfg.aperture_looks, cfg.look_overlap) {
            let sa = spectra.sub_aperture(n0, n0 + len);
            for sb in sub_bands(&sa, cfg.looks, cfg.look_overlap) {
                let im = form(&sb, n0, &mut fft)?;
                mags.push(im.data.iter().map(|v| v.norm()).collect::<Vec<f64>>());
            }
        }
        report.looks = mags.len();
        Image {
            window: cfg.window,
            data: combine(&mags),
        }
    } else {
        Image {
            window: cfg.window,
            data: complex.data.iter().map(|v| v.norm()).collect(),
        }
    };
    // Which focus runs, and why: equalise alone, or the Lasso (asked for, or a point-like scene).
    let band = crate::focus::band_of(&spectra);
    let choice = cfg.focus.as_ref().map(|fc| match fc.method {
        crate::focus::FocusMethod::Lasso => (true, 0.0, "--focus lasso".to_string()),
        crate::focus::FocusMethod::Clean => (true, 0.0, "--focus clean".to_string()),
        crate::focus::FocusMethod::Equalise => (false, 0.0, "--focus equalise".to_string()),
        crate::focus::FocusMethod::Auto => {
            let (yes, share) = crate::focus::point_like(&complex, band, acq);
            let why = format!(
                "auto: {:.0} % of the equalised image's energy is within one resolution cell of its peak ({} {:.0} %)",
                100.0 * share,
                if yes { ">=" } else { "<" },
                100.0 * crate::focus::POINT_LIKE_SHARE
            );
            let what = if yes {
                "point-like, equalise + CLEAN"
            } else {
                "extended, equalise only"
            };
            (yes, share, format!("{why}: {what}"))
        }
    });
    let (equalise_ms, equalise_db) =
        equalised.map_or((0.0, 0.0), |(most, ms)| (ms, 20.0 * most.log10()));
    if let (Some((false, cells, reason)), Some(fc)) = (&choice, &cfg.focus) {
        report.focus = Some(crate::focus::FocusReport {
            applied: true,
            method: fc.method.name(),
            reason: reason.clone(),
            point_share: *cells,
            mode: "equalise",
            restore: "none",
            kernel: "none",
            images: report.looks,
            lambda_rel: 0.0,
            converged: true,
            equalise_max_gain_db: equalise_db,
            ..Default::default()
        });
        report.timings_ms.push(("focus".into(), equalise_ms));
    } else if let (Some((true, cells, reason)), Some(fc)) = (&choice, &cfg.focus) {
        let t0 = Instant::now();
        let looks = (cfg.looks.max(1), cfg.aperture_looks.max(1));
        let form_look = |s: &crate::spectra::RangeSpectra, n0| form(s, n0, &mut fft);
        // The point goes through the exact dechirp: the data's quantisation error, if any, is
        // MPGA's to remove, and the point response should be the ideal one.
        let mut point_fft = Fft::new();
        // CLEAN fits the point's magnitude, where the closed-form spectra (no rendering, no
        // dechirp) match the rendered point closely; the Lasso's complex column needs the rendered
        // one (docs/focus.md, section 3).
        let analytic = fc.method != crate::focus::FocusMethod::Lasso;
        let point = |at: [f64; 2]| {
            if analytic {
                return crate::focus::point_spectra(&fc.response, acq, &spectra, at);
            }
            let r =
                crate::focus::point_recording(&fc.response, acq, start, &positions, at, rec_len)?;
            dechirp_with(
                &r,
                acq,
                start,
                &positions,
                &cfg.window,
                DechirpMode::Exact,
                &mut point_fft,
            )
            .map(|m| m.to_spectra())
        };
        let (data, fr) = if fc.method == crate::focus::FocusMethod::Lasso {
            crate::focus::stage(
                &spectra,
                acq,
                &complex,
                looks,
                cfg.look_overlap,
                fc,
                form_look,
                point,
            )?
        } else {
            crate::focus::clean_stage(&spectra, acq, &complex, fc, form_look, point)?
        };
        image.data = data;
        let per_look = fc.research.per_look && fc.method == crate::focus::FocusMethod::Lasso;
        report.looks = if per_look { report.looks } else { 1 };
        report.focus = Some(crate::focus::FocusReport {
            reason: reason.clone(),
            point_share: *cells,
            equalise_max_gain_db: equalise_db,
            mode: if fc.method.equalises() {
                "equalise+clean"
            } else {
                fr.mode
            },
            ..fr
        });
        let d = t0.elapsed();
        report
            .timings_ms
            .push(("focus".into(), d.as_secs_f64() * 1e3 + equalise_ms));
        t += d; // the former's lap below leaves the focus out
    }
    if cfg.range_gain {
        apply_spreading_gain(&mut image, acq);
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
    lap(
        &mut t,
        &mut report,
        match cfg.former {
            Former::Rma => "rma",
            Former::Bp => "backprojection",
        },
    );
    if image.data.iter().any(|v| !v.is_finite()) {
        return Err(DspError::NonFinite);
    }
    Ok(Output {
        image,
        complex,
        report,
    })
}
