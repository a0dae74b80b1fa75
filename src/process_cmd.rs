//! `aim process TRACE.wav`: read, image, write npy / PNG / JSON report (docs/architecture.md section 4).
use crate::picture::write_png;
use aim_audio::npy::{read_npy_f32, write_npy_f32};
use aim_audio::{read_audio, Sidecar};
use aim_dsp::geometry::Acquisition;
use aim_dsp::metrics::{metric_window, point_score, shape_score};
use aim_dsp::pipeline::Context;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Clock offsets under this (ppm) are left alone: below a tenth of a sample over a swipe.
const CLOCK_MIN_PPM: f64 = 1.0;
/// Clock offsets over this (ppm) are refused: two audio clocks are within +-100 ppm or so.
const CLOCK_MAX_PPM: f64 = 1000.0;

/// Image former names on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormerArg {
    /// RMA for a monostatic device, back-projection when the mic sits apart (as exact there, and
    /// about 11x faster than the exact bistatic RMA: docs/phone.md).
    Auto,
    /// Range Migration Algorithm.
    Rma,
    /// Back-projection (exact reference).
    Bp,
}

/// Interference cancellation methods (the interference issue); the default is what runs
/// without `--cancel` (`aim process` and the viewer both take it from here).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum CancelArg {
    Sub,
    Ce,
    S1,
    #[default]
    S1s2,
}

/// Focus methods (the focus issue).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FocusArg {
    /// Equalise always; CLEAN with the 2-D point response only when the image is point-like (default).
    Auto,
    /// Lasso I = R X on the complex image (the paper's section 5).
    Lasso,
    /// Regularised inverse of the response on the range spectra.
    Equalise,
    /// Equalise, then CLEAN with the 2-D point response (whatever the scene).
    Clean,
}

/// Autofocus methods (the motion-error issue); the default is what runs without `--autofocus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum AutofocusArg {
    Pga,
    #[default]
    Mpga,
}

/// Dechirp modes on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DechirpArg {
    /// Whole-sample shift plus the exact fractional remainder (no quantisation error; default).
    Exact,
    /// The paper's whole-sample shift only; MPGA then removes the quantisation phase errors.
    Paper,
}

/// Acquisition flags: override the sidecar, which overrides the paper's defaults.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct AcqArgs {
    /// Chirp start frequency, Hz [default 10000].
    #[arg(long)]
    pub f0: Option<f64>,
    /// Chirp end frequency, Hz [default 22000].
    #[arg(long)]
    pub f1: Option<f64>,
    /// Chirp length, ms [default 10].
    #[arg(long)]
    pub chirp_ms: Option<f64>,
    /// Chirp period, ms [default 100].
    #[arg(long)]
    pub period_ms: Option<f64>,
    /// Sweep schedule of the train: up, down, updown or coded [default: the sidecar's, else up].
    #[arg(long, value_parser = crate::capture_cmd::parse_waveform)]
    pub waveform: Option<aim_dsp::chirp::Waveform>,
    /// Number of chirps in the swipe [default 50].
    #[arg(long)]
    pub chirps: Option<usize>,
    /// Swipe length, m [default 0.25].
    #[arg(long)]
    pub aperture_m: Option<f64>,
    /// Object centre range, m [default 0.40].
    #[arg(long)]
    pub range_m: Option<f64>,
    /// Emission time of the first chirp in the recording, s [default: from the sidecar, else found].
    #[arg(long)]
    pub start_s: Option<f64>,
    /// Speed of sound, m/s [default 343].
    #[arg(long)]
    pub sound_speed: Option<f64>,
}

impl AcqArgs {
    /// Applies the flags on top of `a`.
    pub fn apply(&self, mut a: Acquisition) -> Acquisition {
        if let Some(v) = self.f0 {
            a.chirp.f0 = v;
        }
        if let Some(v) = self.f1 {
            a.chirp.f1 = v;
        }
        if let Some(v) = self.chirp_ms {
            a.chirp.duration_s = v * 1e-3;
        }
        if let Some(v) = self.period_ms {
            a.period_s = v * 1e-3;
        }
        if let Some(v) = self.waveform {
            a.waveform = v;
        }
        if let Some(v) = self.chirps {
            a.n_chirps = v;
        }
        if let Some(v) = self.aperture_m {
            a.aperture_m = v;
        }
        if let Some(v) = self.range_m {
            a.range_m = v;
        }
        if let Some(v) = self.start_s {
            a.start_s = Some(v);
        }
        if let Some(v) = self.sound_speed {
            a.sound_speed = v;
        }
        a
    }
}

/// Flags of `aim process`.
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessArgs {
    /// The recording: WAV (16/24/32-bit integer or 32-bit float), FLAC, OGG/Vorbis, MP3 or
    /// M4A/MP4 (AAC); any rate and channel count.
    pub trace: PathBuf,
    /// More recordings: with --out-dir, all are imaged in parallel across the cores.
    pub more_traces: Vec<PathBuf>,
    /// Batch output directory: each trace writes DIR/STEM.png, DIR/STEM.npy, DIR/STEM.report.json.
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// Write the image as a 2-D float32 .npy (rows = y near to far, cols = x).
    #[arg(long)]
    pub npy: Option<PathBuf>,
    /// Write the image as a PNG [default: TRACE.png when no output is named].
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Write a JSON report (window, timings, warnings, each stage's figures).
    #[arg(long)]
    pub report: Option<PathBuf>,
    #[command(flatten)]
    pub acq: AcqArgs,
    #[command(flatten)]
    pub geometry: crate::geometry_args::GeometryArgs,
    /// With a mic offset, image with the former midpoint approximation instead of the exact
    /// bistatic RMA (for comparison only).
    #[arg(long)]
    pub rma_midpoint: bool,
    /// Channel of a multi-channel recording.
    #[arg(long, default_value_t = 0)]
    pub channel: usize,
    /// Image former.
    #[arg(long, value_enum, default_value_t = crate::hiargs::default_former())]
    pub former: FormerArg,
    /// Speckle looks: sub-bands x sub-apertures, e.g. "3x3" (default), "3", or "1" for full resolution.
    #[arg(long, default_value_t = crate::hiargs::default_looks())]
    pub looks: String,
    /// Image window as x0,x1,y0,y1 in m [default: x -0.20..0.20, y range +- 0.125].
    #[arg(long, value_delimiter = ',', num_args = 4, allow_hyphen_values = true)]
    pub window: Option<Vec<f64>>,
    /// Pixel grid as COLSxROWS [default 161x101, 0.25 cm].
    #[arg(long, allow_hyphen_values = true)]
    pub grid: Option<String>,
    /// Grayscale PNG (as the paper shows images) instead of a perceptual colour map.
    #[arg(long)]
    pub gray: bool,
    /// Interference cancellation method.
    #[arg(long, value_enum)]
    pub cancel: Option<CancelArg>,
    /// Turn interference cancellation off.
    #[arg(long)]
    pub no_cancel: bool,
    /// Pre-recorded direct path (from `aim calibrate direct`).
    #[arg(long)]
    pub direct: Option<PathBuf>,
    /// Autofocus method.
    #[arg(long, value_enum)]
    pub autofocus: Option<AutofocusArg>,
    /// Turn autofocus off.
    #[arg(long)]
    pub no_autofocus: bool,
    /// MPGA's space-variant stage: strips of the scene in x, each corrected with its own range
    /// error (for along-track hand motion); 0 = the paper's MPGA alone; 2 to 4 strips (more
    /// measured worse: docs/motion.md).
    #[arg(long, default_value_t = crate::hiargs::default_space_variant_bands(), value_parser = clap::value_parser!(u16).range(0..=4))]
    pub space_variant_bands: u16,
    /// Dechirp: exact fractional shift, or the paper's whole-sample shift.
    #[arg(long, value_enum, default_value_t = crate::hiargs::default_dechirp())]
    pub dechirp: DechirpArg,
    /// With --dechirp paper: skip MPGA's quantisation compensation (for comparison).
    #[arg(long)]
    pub no_quantisation_compensation: bool,
    /// Speaker+mic frequency response CSV for focus and denoise.
    #[arg(long)]
    pub response: Option<PathBuf>,
    /// Turn focus and denoise off.
    #[arg(long)]
    pub no_focus: bool,
    /// With --response: auto (equalise, plus CLEAN when the scene is point-like), the paper's
    /// Lasso (one full-resolution look), or equalise (divide the response out; keeps --looks).
    #[arg(long, value_enum, default_value_t = crate::hiargs::default_focus())]
    pub focus: FocusArg,
    /// Denoise the final image under the floor it measures from itself: none, floor (soft
    /// threshold), lee (adaptive despeckle, then the floor), tv (total variation, then the
    /// floor), lasso (the paper's Lasso; a flat device without --response). Default: Config's.
    #[arg(long, value_parser = crate::hiargs::parse_denoise)]
    pub denoise: Option<aim_dsp::denoise::DenoiseMethod>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Read the WAV in chunks and image it period by period (flat memory for a long recording;
    /// cancellation stage 2 only, no focus stage): src/process_stream.rs.
    #[arg(long)]
    pub stream: bool,
}

impl ProcessArgs {
    /// The defaults of the command line for one trace.
    pub fn defaults(trace: PathBuf) -> Self {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Wrap {
            #[command(flatten)]
            a: ProcessArgs,
        }
        let mut w = Wrap::parse_from(["process", "trace.wav"]).a;
        w.trace = trace;
        w
    }
}

/// Parses "3x3", "3" or "1" into (sub-bands, sub-apertures).
pub fn parse_looks(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--looks must look like 3x3, 3 or 1 (got '{s}')");
    let parts: Vec<&str> = s.split('x').collect();
    let n = |p: &str| {
        p.trim()
            .parse::<usize>()
            .ok()
            .filter(|&v| (1..=16).contains(&v))
            .ok_or_else(bad)
    };
    match parts.as_slice() {
        [a] => Ok((n(a)?, 1)),
        [a, b] => Ok((n(a)?, n(b)?)),
        _ => Err(bad()),
    }
}

/// Parses "COLSxROWS" into (cols, rows).
pub fn parse_grid(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--grid must be COLSxROWS, e.g. 161x101 (got '{s}')");
    let (c, r) = s.split_once('x').ok_or_else(bad)?;
    Ok((
        c.trim().parse().map_err(|_| bad())?,
        r.trim().parse().map_err(|_| bad())?,
    ))
}

/// What a run produced, for the demo, the viewer and tests.
#[cfg_attr(not(feature = "viewer"), allow(dead_code))]
pub struct Processed {
    /// The JSON report (`--report`).
    pub report: Value,
    /// The image (`--png`, `--npy`).
    pub image: aim_dsp::image::Image,
    /// The channel that was imaged.
    pub samples: Vec<f64>,
    /// Its sample rate, Hz.
    pub sample_rate: f64,
    /// A simulated trace's truth mask (rows x cols on its window), when the sidecar names one.
    pub truth_mask: Option<(aim_dsp::geometry::Window, Vec<f32>)>,
}

/// Reads and images a recording as `aim process` does and builds its report, writing nothing,
/// in the caller's pipeline context (plans and tables kept between traces; the viewer and batch
/// keep one). "total" in the report's timings is this call's time.
pub fn compute_in(a: &ProcessArgs, ctx: &mut Context) -> Result<Processed, String> {
    let t_all = Instant::now();
    let decoded = read_audio(&a.trace).map_err(|e| e.to_string())?;
    let mut wav = decoded.wav;
    wav.channel(a.channel)
        .map_err(|e| format!("{}: {e}", a.trace.display()))?;
    // The channel moves out of the decoded file (the other channels are dropped): no copy.
    let samples = std::mem::take(&mut wav.channels[a.channel]);
    wav.channels.clear();
    let t_read = t_all.elapsed().as_secs_f64() * 1e3;
    let sidecar = Sidecar::load_for(&a.trace).map_err(|e| e.to_string())?;
    let mut warnings_pre: Vec<String> = Vec::new();
    let mut acq = sidecar
        .as_ref()
        .map(|s| s.acquisition.clone())
        .unwrap_or_default();
    acq.sample_rate = wav.sample_rate as f64;
    if !decoded.info.lossless && a.acq.start_s.is_none() && acq.start_s.take().is_some() {
        // A codec's priming delay (AAC: 1024 to 2112 samples) is not always in the container:
        // the sidecar's start is the WAV's, so find it in the decoded samples instead.
        warnings_pre.push(
            "encoder delay: the sidecar's start_s is the WAV's, ignored for lossy input; found by sync instead".into(),
        );
    }
    let mut acq = a.acq.apply(acq);
    if let Some(off) = a.geometry.mic_offset()? {
        acq.mic_offset_m = off;
    }
    acq.validate()
        .map_err(|e| format!("{}: {e}", a.trace.display()))?;
    let mut cfg = crate::hiargs::config(a, acq.clone())?;
    warnings_pre.extend(crate::limits::check_acquisition(&acq, samples.len())?);
    // Side files first (they do not depend on the recording's checks), their warnings kept for
    // after the checks' and their errors for after the checks' errors, as before.
    let mut side_warnings: Vec<String> = Vec::new();
    let side: Result<(), String> = (|| {
        if let Some(d) = &a.direct {
            crate::outputs::refuse_same(d, &a.trace, "--direct names the trace itself: give the clean-space recording of `aim calibrate direct`")?;
            let dw = read_audio(d).map_err(|e| e.to_string())?.wav;
            if dw.sample_rate != wav.sample_rate {
                return Err(format!(
                    "{}: the direct-path recording is at {} Hz but the trace at {} Hz",
                    d.display(),
                    dw.sample_rate,
                    wav.sample_rate
                ));
            }
            cfg.cancel.direct = Some(
                dw.channel(a.channel)
                    .map_err(|e| format!("{}: {e}", d.display()))?
                    .to_vec(),
            );
        }
        if !a.no_focus {
            match &a.response {
                Some(p) => {
                    let text = aim_audio::limits::read_text(p, "response CSV").map_err(|e| e.0)?;
                    let resp = aim_dsp::response::Response::parse_csv(&text)
                        .map_err(|e| format!("{}: {e}", p.display()))?;
                    crate::recording_check::check_response(&resp, &acq, &mut side_warnings);
                    cfg.focus = Some(crate::hiargs::focus_config(a, resp));
                }
                None => side_warnings.push("no --response given: focus skipped".into()),
            }
        }
        Ok(())
    })();
    if sidecar.is_none() && a.acq.start_s.is_none() {
        side_warnings.push("no sidecar and no --start-s: acquisition defaults used".into());
    }
    let mut warnings: Vec<String> = warnings_pre;
    let check = |w: &mut Vec<String>| {
        let t = Instant::now();
        let c = crate::recording_check::check(&samples, &acq, &decoded.info, w);
        (c, t.elapsed().as_secs_f64() * 1e3)
    };
    let mut clock = json!({"ppm": null, "corrected": false});
    let (checked, check_ms, t_check, out) = if cfg.acq.start_s.is_some() && side.is_ok() {
        // With the start given the chain needs nothing from the checks (they only warn, report,
        // or refuse the recording): both run at once, on two cores.
        let t_check = t_all.elapsed().as_secs_f64() * 1e3 - t_read;
        let mut check_w = Vec::new();
        let ((checked, check_ms), out) =
            rayon::join(|| check(&mut check_w), || ctx.run(&samples, &cfg));
        warnings.extend(check_w);
        (checked?, check_ms, t_check, out)
    } else {
        let (checked, check_ms) = check(&mut warnings);
        let checked = checked?;
        // Two devices: the recorder's clock against the player's, from the fitted chirp period. Its
        // true rate is then fs (1 + ppm): every time and delay downstream is in the player's seconds.
        if let Some(ppm) = checked.clock_ppm {
            if a.acq.start_s.is_none() && ppm.abs() >= CLOCK_MIN_PPM {
                if ppm.abs() > CLOCK_MAX_PPM {
                    return Err(format!(
                        "{}: the chirps come {ppm:.0} ppm off their period: more than +-{CLOCK_MAX_PPM:.0} ppm is not a clock offset (wrong --period-ms?)",
                        a.trace.display()
                    ));
                }
                cfg.acq.sample_rate *= 1.0 + ppm * 1e-6;
                clock = json!({"ppm": ppm, "corrected": true, "sample_rate": cfg.acq.sample_rate});
                warnings.push(format!(
                    "two clocks: the recording runs {ppm:+.1} ppm against the playback; corrected (its rate taken as {:.3} Hz)",
                    cfg.acq.sample_rate
                ));
            }
        }
        side?;
        // Everything between the read and the chain: sidecar, recording check, flags, side files.
        let t_check = t_all.elapsed().as_secs_f64() * 1e3 - t_read;
        // The check already ran sync on these samples; when the chain would run it again under the
        // same acquisition (no start given, no clock correction), its result stands for the chain's.
        let out = match &checked.sync {
            Some(s) if cfg.acq == acq => ctx.run_synced(&samples, &cfg, s),
            _ => ctx.run(&samples, &cfg),
        };
        (checked, check_ms, t_check, out)
    };
    let crate::recording_check::Checked {
        report: mut recording,
        clock_ppm,
        sync: _,
    } = checked;
    clock["ppm"] = json!(clock_ppm);
    // The checks' own time (in `timings_ms.check` when they ran before the chain; beside it when
    // they ran at the same time).
    recording["check_ms"] = json!(check_ms);
    warnings.extend(side_warnings);
    let out = out.map_err(|e| format!("{}: {e}", a.trace.display()))?;
    let t_truth0 = Instant::now();
    warnings.extend(out.report.warnings.iter().cloned());
    let w = &out.image.window;
    let mut truth_mask = None;
    // Scores against the ground truth of a simulated trace.
    let mut truth = Value::Null;
    if let Some(sc) = &sidecar {
        if let Some(tr) = &sc.truth {
            if let Some(mask_name) = &tr.mask_npy {
                let mp = a.trace.parent().unwrap_or(Path::new(".")).join(mask_name);
                if let Ok((r, c, mask)) = read_npy_f32(&mp) {
                    let mw = tr.window.unwrap_or_else(|| metric_window(acq.range_m));
                    if r == mw.rows && c == mw.cols {
                        let s = shape_score(&out.image, &mask, &mw, 0.3);
                        truth = json!({"similarity": s.similarity, "height_error": s.height_error,
                            "width_error": s.width_error, "ratio_error": s.ratio_error});
                        truth_mask = Some((mw, mask));
                    }
                }
            } else if tr.points.len() == 1 {
                let p = point_score(&out.image);
                let e = ((p.peak_m[0] - tr.points[0][0]).powi(2)
                    + (p.peak_m[1] - tr.points[0][1]).powi(2))
                .sqrt();
                // The focus issue's ISLR: energy farther than one range cell c / 2B from the peak,
                // along y through it, over the energy within.
                let w = &out.image.window;
                let (pr, pc) = out.image.argmax();
                let col: Vec<f64> = (0..w.rows).map(|r| out.image.at(r, pc)).collect();
                let cell_m = acq.sound_speed / (2.0 * acq.chirp.bandwidth());
                let islr_cell = aim_dsp::metrics::islr_cell_db(&col, pr, cell_m / w.dy());
                truth = json!({"width_x_m": p.width_x_m, "width_y_m": p.width_y_m, "peak_m": p.peak_m,
                    "peak_error_m": e, "pslr_db": p.pslr_db, "islr_y_db": p.islr_y_db,
                    "islr_cell_y_db": islr_cell});
            }
        }
    }
    let t_truth = t_truth0.elapsed().as_secs_f64() * 1e3;
    // The stages' part is the library's report as it serialises; the CLI adds its own fields.
    // Timings: read, check (sidecar, recording check, side files), the chain's stages, truth
    // (scores against a simulated trace's ground truth), total; `process` adds write.
    let mut stages = serde_json::to_value(&out.report).map_err(|e| e.to_string())?;
    let mut take = |k: &str| stages.get_mut(k).map(Value::take).unwrap_or(Value::Null);
    let mut timings = serde_json::Map::new();
    timings.insert("read".into(), json!(t_read));
    timings.insert("check".into(), json!(t_check));
    if let Value::Object(t) = take("timings_ms") {
        timings.extend(t);
    }
    timings.insert("truth".into(), json!(t_truth));
    timings.insert("total".into(), json!(t_all.elapsed().as_secs_f64() * 1e3));
    let focus = match take("focus") {
        Value::Null => json!({"applied": false}),
        f => f,
    };
    let report = json!({
        "trace": a.trace.display().to_string(),
        "image": {"x_m": w.x_m, "y_m": w.y_m, "rows": w.rows, "cols": w.cols,
                   "former": format!("{:?}", cfg.former.method).to_lowercase(),
                   "looks": {"sub_bands": cfg.looks.sub_bands, "sub_apertures": cfg.looks.sub_apertures,
                             "total": take("looks"), "overlap": cfg.looks.overlap}},
        "chirps": take("chirps"),
        "sample_rate": acq.sample_rate,
        "acquisition": acq,
        "recording": recording,
        "clock": clock,
        "sync": take("sync"),
        "dechirp": take("dechirp"),
        "cancel": take("cancel"),
        "autofocus": take("autofocus"),
        "focus": focus,
        "denoise": take("denoise"),
        "truth": truth,
        "timings_ms": timings,
        "peak_rss_mib": crate::bench_cmd::peak_rss_mib(),
        "warnings": warnings,
    });
    Ok(Processed {
        report,
        image: out.image,
        samples,
        sample_rate: acq.sample_rate,
        truth_mask,
    })
}

/// Images a recording with the given arguments; writes the requested files.
pub fn process(a: &ProcessArgs) -> Result<Processed, String> {
    process_in(a, &mut Context::new())
}

/// [`process`] in the caller's pipeline context (a batch keeps one per worker thread).
pub fn process_in(a: &ProcessArgs, ctx: &mut Context) -> Result<Processed, String> {
    let t_all = Instant::now();
    let png = a
        .png
        .clone()
        .or_else(|| (a.npy.is_none() && a.report.is_none()).then(|| a.trace.with_extension("png")));
    let mut outs = crate::outputs::Outputs::new();
    for i in crate::outputs::process_inputs(a) {
        outs.input(&i);
    }
    outs.plan_all(
        [&a.npy, &png, &a.report]
            .into_iter()
            .flatten()
            .map(|p| p.as_path()),
    )?;
    let mut done = if a.stream {
        crate::process_stream::compute(a)?
    } else {
        compute_in(a, ctx)?
    };
    let t0 = Instant::now();
    let im = &done.image;
    let w = &im.window;
    if let Some(p) = &a.npy {
        let data: Vec<f32> = im.data.iter().map(|&v| v as f32).collect();
        outs.write(p, |t| write_npy_f32(t, w.rows, w.cols, &data))?;
    }
    if let Some(p) = &png {
        outs.write(p, |t| write_png(t, im, a.gray))?;
    }
    let t_write = t0.elapsed().as_secs_f64() * 1e3;
    // The write and the whole command's time go last, after the stages.
    if let Some(Value::Object(t)) = done.report.get_mut("timings_ms") {
        let mut timings: serde_json::Map<String, Value> = std::mem::take(t)
            .into_iter()
            .filter(|(k, _)| k != "total")
            .collect();
        timings.insert("write".into(), json!(t_write));
        timings.insert("total".into(), json!(t_all.elapsed().as_secs_f64() * 1e3));
        *t = timings;
    }
    let report = &done.report;
    if let Some(p) = &a.report {
        outs.write_bytes(
            p,
            serde_json::to_string_pretty(report)
                .unwrap_or_default()
                .as_bytes(),
        )?;
    }
    let wrote = outs.commit()?;
    if !a.quiet {
        for wmsg in report["warnings"].as_array().into_iter().flatten() {
            eprintln!("warning: {}", wmsg.as_str().unwrap_or_default());
        }
        let names: Vec<String> = wrote.iter().map(|p| p.display().to_string()).collect();
        eprintln!(
            "imaged {} chirps in {:.0} ms; wrote {}",
            report["chirps"],
            t_all.elapsed().as_secs_f64() * 1e3,
            names.join(", ")
        );
    }
    Ok(done)
}
