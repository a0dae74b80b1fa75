//! `aim process TRACE.wav`: read, image, write npy / PNG / JSON report (docs/architecture.md section 4).
pub mod checked;
pub mod height;
pub mod stream;

use crate::app::picture::write_png;
use crate::cli::process::ProcessArgs;
use aim_audio::npy::{read_npy_f32, write_npy_f32};
use aim_audio::read_audio;
use aim_dsp::metrics::{metric_window, outline, point_score, shape_score, OUTLINE};
use aim_dsp::pipeline::Context;
use serde_json::{json, Value};
use std::path::Path;
use std::time::Instant;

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
    /// The two-mic height map on the image's grid, when a height output was asked for.
    pub height: Option<aim_dsp::height::HeightMap>,
    /// The viewer's height layer ([`height::Want::Layer`]): its job, or why there is none.
    pub height_job: Option<Result<height::Job, String>>,
}

/// The channel imaged: `--channel`, else the sidecar's `channel` (what a capture's `--channel`
/// chose), else 0.
pub fn imaging_channel(a: &ProcessArgs) -> Result<usize, String> {
    if let Some(c) = a.channel {
        return Ok(c);
    }
    let side = aim_audio::Sidecar::load_for(&a.trace).map_err(|e| e.to_string())?;
    Ok(side.and_then(|s| s.channel).unwrap_or(0))
}

/// The acquisition a recording is imaged with, the one way every entry gets it: the sidecar's
/// (or the defaults) under the flags, validated, and held to the limits for `frames` samples
/// (errors refuse the recording; the limits' warnings are pushed).
pub fn acquisition(
    a: &ProcessArgs,
    acq: aim_dsp::geometry::Acquisition,
    frames: usize,
    warnings: &mut Vec<String>,
) -> Result<aim_dsp::geometry::Acquisition, String> {
    let mut acq = a.acq.apply(acq);
    if let Some(off) = a.geometry.mic_offset()? {
        acq.mic_offset_m = off;
    }
    acq.validate()
        .map_err(|e| format!("{}: {e}", a.trace.display()))?;
    // A bad flag is reported before the recording's limits, as `aim process` always did.
    crate::cli::hiargs::config(a, acq.clone())?;
    warnings.extend(crate::cli::limits::check_acquisition(&acq, frames)?);
    Ok(acq)
}

/// Reads and images a recording as `aim process` does and builds its report, writing nothing,
/// in the caller's pipeline context (plans and tables kept between traces; the viewer and batch
/// keep one). "total" in the report's timings is this call's time.
pub fn compute_in(a: &ProcessArgs, ctx: &mut Context) -> Result<Processed, String> {
    compute_with(a, ctx, height::want(a))
}

/// [`compute_in`] with the height map as `want` says: the viewer's layer leaves it as a job.
pub fn compute_with(
    a: &ProcessArgs,
    ctx: &mut Context,
    want: height::Want,
) -> Result<Processed, String> {
    let t_all = Instant::now();
    let decoded = read_audio(&a.trace).map_err(|e| e.to_string())?;
    let mut wav = decoded.wav;
    let channel = imaging_channel(a)?;
    wav.channel(channel)
        .map_err(|e| format!("{}: {e}", a.trace.display()))?;
    // The height map needs both mics' channels and positions before anything is imaged.
    let mut height_in = height::prepare(a, &mut wav.channels, channel, want)?;
    // The channel moves out of the decoded file (the other channels are dropped): no copy.
    let samples = std::mem::take(&mut wav.channels[channel]);
    wav.channels.clear();
    let t_read = t_all.elapsed().as_secs_f64() * 1e3;
    // The one checked path: acquisition, limits, the recording's checks, the clock.
    let mut plan = checked::plan(
        a,
        wav.sample_rate as f64,
        samples.len(),
        decoded.info.lossless,
    )?;
    let acq = plan.acq.clone();
    // Side files first (they do not depend on the recording's checks), their warnings kept for
    // after the checks' and their errors for after the checks' errors, as before.
    let mut side_warnings: Vec<String> = Vec::new();
    let side: Result<(), String> = (|| {
        let cfg = plan.config_mut();
        if let Some(d) = &a.direct {
            crate::app::outputs::refuse_same(d, &a.trace, "--direct names the trace itself: give the clean-space recording of `aim calibrate direct`")?;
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
                dw.channel(channel)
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
                    crate::app::recording_check::check_response(&resp, &acq, &mut side_warnings);
                    cfg.focus = Some(crate::cli::hiargs::focus_config(a, resp));
                }
                None => side_warnings.push("no --response given: focus skipped".into()),
            }
        }
        Ok(())
    })();
    let mut warnings: Vec<String> = std::mem::take(&mut plan.warnings);
    // The height map asked for by an output runs beside the chain whenever its start is known
    // before the chain runs (given, or found by the checks' sync): the chain is mostly serial,
    // so the map takes the other core instead of waiting for the image (docs/height.md).
    let mut early: Option<(height::Job, height::Outcome)> = None;
    let (checks, t_check, out) = if plan.start_given() && side.is_ok() {
        // With the start given the checks cannot change the chain (they only warn, report, or
        // refuse the recording): both run at once, on two cores.
        let t_check = t_all.elapsed().as_secs_f64() * 1e3 - t_read;
        let cfg = plan.config_ahead();
        let ((measured, out), map) =
            height::beside(&mut height_in, want, cfg, cfg.acq.start_s, || {
                rayon::join(
                    || plan.measure(&samples, 0, &decoded.info),
                    || ctx.run(&samples, cfg),
                )
            });
        early = map;
        let checks = plan.apply(measured)?;
        debug_assert!(!checks.reimage);
        (checks, t_check, out)
    } else {
        let checks = plan.check(&samples, 0, &decoded.info)?;
        side?;
        // Everything between the read and the chain: sidecar, recording check, flags, side files.
        let t_check = t_all.elapsed().as_secs_f64() * 1e3 - t_read;
        let cfg = plan.config(&checks);
        // The check already ran sync on these samples; when the chain would run it again under the
        // same acquisition (no start given, no clock correction), its result stands for the chain's.
        let out = match &checks.sync {
            Some(s) if cfg.acq == acq => {
                let (out, map) = height::beside(&mut height_in, want, cfg, Some(s.start_s), || {
                    ctx.run_synced(&samples, cfg, s)
                });
                early = map;
                out
            }
            _ => ctx.run(&samples, cfg),
        };
        (checks, t_check, out)
    };
    warnings.extend(checks.warnings.iter().cloned());
    let (former, looks_cfg, chain_acq) = {
        let c = plan.config(&checks);
        (c.former.method, c.looks, c.acq.clone())
    };
    let sidecar = plan.sidecar.take();
    let recording = checks.recording;
    let clock = checks.clock;
    warnings.extend(side_warnings);
    let out = out.map_err(|e| format!("{}: {e}", a.trace.display()))?;
    let t_truth0 = Instant::now();
    warnings.extend(out.report.warnings.iter().cloned());
    let w = &out.image.window;
    let (truth, truth_mask) = score_truth(a, sidecar.as_ref(), &acq, &out.image, &mut warnings);
    let t_truth = t_truth0.elapsed().as_secs_f64() * 1e3;
    // The height map on the image's grid, from the chain's acquisition (clock-corrected when the
    // checks corrected it) and the start sync found.
    let height_job = height_in.map(|r| {
        r.map(|(pair, mics)| height::Job {
            pair,
            mics,
            acq: chain_acq.clone(),
            start_s: out.report.sync.start_s,
            window: *w,
        })
    });
    // The map made beside the chain stands when the chain imaged the grid and start it was made
    // for (always: both come from the configuration); otherwise it is made again, now.
    let height_job = match early {
        Some((job, map)) if job.window == *w && job.start_s == out.report.sync.start_s => {
            Some(Ok((job, Some(map))))
        }
        Some((job, _)) => Some(Ok((
            height::Job {
                window: *w,
                start_s: out.report.sync.start_s,
                ..job
            },
            None,
        ))),
        None => height_job.map(|r| r.map(|job| (job, None))),
    };
    let (height, height_report, height_job) = match (want, height_job) {
        (height::Want::Outputs, Some(Ok((job, done)))) => {
            // The report says whether the map's time overlapped the chain's stages.
            let beside = done.is_some();
            let (map, mut r) = done.unwrap_or_else(|| job.run())?;
            r["beside_chain"] = json!(beside);
            warnings.extend(map.warnings.iter().map(|m| format!("height: {m}")));
            (Some(map), r, None)
        }
        (_, job) => (None, Value::Null, job.map(|j| j.map(|(job, _)| job))),
    };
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
    if let Some(ms) = height_report.get("ms") {
        timings.insert("height".into(), ms.clone());
    }
    timings.insert("total".into(), json!(t_all.elapsed().as_secs_f64() * 1e3));
    let focus = match take("focus") {
        Value::Null => json!({"applied": false}),
        f => f,
    };
    let report = json!({
        "trace": a.trace.display().to_string(),
        "image": {"x_m": w.x_m, "y_m": w.y_m, "rows": w.rows, "cols": w.cols,
                   "former": format!("{former:?}").to_lowercase(),
                   "looks": {"sub_bands": looks_cfg.sub_bands, "sub_apertures": looks_cfg.sub_apertures,
                             "total": take("looks"), "overlap": looks_cfg.overlap}},
        "chirps": take("chirps"),
        "dropped_chirps": take("dropped_chirps"),
        "sample_rate": acq.sample_rate,
        "acquisition": acq,
        "recording": recording,
        "clock": clock,
        "sync": take("sync"),
        "dechirp": take("dechirp"),
        "cancel": take("cancel"),
        "ambient": take("ambient"),
        "autofocus": take("autofocus"),
        "focus": focus,
        "denoise": take("denoise"),
        "truth": truth,
        "outline": outline_report(&out.image),
        "height": height_report,
        "timings_ms": timings,
        "peak_rss_mib": crate::app::memory::peak_rss_mib(),
        "warnings": warnings,
    });
    Ok(Processed {
        report,
        image: out.image,
        samples,
        sample_rate: acq.sample_rate,
        truth_mask,
        height,
        height_job,
    })
}

/// The object's outline as a user reads the image (the box around the pixels at or over
/// [`OUTLINE`] of the peak, edge to edge; null for an image with nothing in it). Shared by
/// `aim process`, `--stream` and `aim capture --process`.
pub fn outline_report(image: &aim_dsp::Image) -> Value {
    match outline(image, OUTLINE) {
        Some(o) => json!({
            "level": OUTLINE,
            "x_m": o.x_m,
            "y_m": o.y_m,
            "width_m": o.width_m(),
            "depth_m": o.depth_m(),
            "pixels": o.pixels,
        }),
        None => Value::Null,
    }
}

/// The outline's line for the terminal: what a user measures off the picture, in cm.
pub fn outline_line(o: &Value) -> Option<String> {
    let cm = |k: &str, i: usize| o[k][i].as_f64().map(|v| v * 100.0);
    Some(format!(
        "object outline (at {:.0} % of the peak): {:.1} cm along the swipe (x {:.1} to {:.1} cm) by \
         {:.1} cm in range ({:.1} to {:.1} cm from the device)",
        o["level"].as_f64()? * 100.0,
        o["width_m"].as_f64()? * 100.0,
        cm("x_m", 0)?,
        cm("x_m", 1)?,
        o["depth_m"].as_f64()? * 100.0,
        cm("y_m", 0)?,
        cm("y_m", 1)?,
    ))
}

/// Scores an image against the ground truth of a simulated trace (its sidecar's truth: a shape
/// mask, or one point); a mask that cannot be scored against is a warning, not a silent null.
/// Shared by `aim process` and `--stream`.
pub fn score_truth(
    a: &ProcessArgs,
    sidecar: Option<&aim_audio::Sidecar>,
    acq: &aim_dsp::geometry::Acquisition,
    image: &aim_dsp::image::Image,
    warnings: &mut Vec<String>,
) -> (Value, Option<(aim_dsp::geometry::Window, Vec<f32>)>) {
    let mut truth_mask = None;
    let mut truth = Value::Null;
    if let Some(sc) = sidecar {
        if let Some(tr) = &sc.truth {
            if let Some(mask_name) = &tr.mask_npy {
                let mp = a.trace.parent().unwrap_or(Path::new(".")).join(mask_name);
                // A mask that cannot be scored against is said, not a silent null truth.
                let mw = tr.window.unwrap_or_else(|| metric_window(acq.range_m));
                match read_npy_f32(&mp) {
                    Ok((r, c, mask)) if r == mw.rows && c == mw.cols => {
                        let s = shape_score(image, &mask, &mw, OUTLINE);
                        truth = json!({"similarity": s.similarity, "height_error": s.height_error,
                            "width_error": s.width_error, "ratio_error": s.ratio_error});
                        truth_mask = Some((mw, mask));
                    }
                    Ok((r, c, _)) => warnings.push(format!(
                        "truth: the mask {} is {r}x{c}, its window {}x{}: not scored",
                        mp.display(),
                        mw.rows,
                        mw.cols
                    )),
                    Err(e) => {
                        warnings.push(format!("truth: the mask cannot be read ({e}): not scored"))
                    }
                }
            } else if tr.points.len() == 1 {
                let p = point_score(image);
                let e = ((p.peak_m[0] - tr.points[0][0]).powi(2)
                    + (p.peak_m[1] - tr.points[0][1]).powi(2))
                .sqrt();
                // The focus issue's ISLR: energy farther than one range cell c / 2B from the peak,
                // along y through it, over the energy within.
                let w = &image.window;
                let (pr, pc) = image.argmax();
                let col: Vec<f64> = (0..w.rows).map(|r| image.at(r, pc)).collect();
                let cell_m = acq.sound_speed / (2.0 * acq.chirp.bandwidth());
                let islr_cell = aim_dsp::metrics::islr_cell_db(&col, pr, cell_m / w.dy());
                truth = json!({"width_x_m": p.width_x_m, "width_y_m": p.width_y_m, "peak_m": p.peak_m,
                    "peak_error_m": e, "pslr_db": p.pslr_db, "islr_y_db": p.islr_y_db,
                    "islr_cell_y_db": islr_cell});
            }
        }
    }
    (truth, truth_mask)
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
    let mut outs = crate::app::outputs::Outputs::new();
    for i in crate::app::outputs::process_inputs(a) {
        outs.input(&i);
    }
    outs.plan_all(
        [&a.npy, &png, &a.report]
            .into_iter()
            .flatten()
            .map(|p| p.as_path())
            .chain(height::outputs(a)),
    )?;
    let mut done = if a.stream {
        crate::app::process::stream::compute(a)?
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
    if let Some(map) = &done.height {
        height::write(&mut outs, a, map)?;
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
        if let Some(line) = outline_line(&report["outline"]) {
            eprintln!("{line}");
        }
    }
    Ok(done)
}
