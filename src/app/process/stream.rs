//! `aim process --stream`: the WAV read in chunks (aim_audio::wav_chunks) and fed to the
//! per-period stream processor (aim_dsp::stream), so a long recording (a 10-minute one holding
//! a 5 s swipe) is imaged in memory that does not grow with its length. Same chain and defaults as
//! `aim process`; the options that need the whole recording are refused with one line.
use crate::app::process::Processed;
use crate::cli::process::ProcessArgs;
use aim_audio::wav_chunks::WavChunks;
use aim_audio::Sidecar;
use aim_dsp::pipeline::Config;
use aim_dsp::stream::{StreamOptions, StreamProcessor};
use serde_json::{json, Value};
use std::time::Instant;

/// Frames read per chunk (about 85 ms at 48 kHz).
const CHUNK_FRAMES: usize = 4096;

/// The chain's configuration: the acquisition as [`crate::app::process::acquisition`] gives it
/// to `aim process` (same limits, same warnings), for a recording of `frames` samples.
fn config(
    a: &ProcessArgs,
    fs: f64,
    frames: usize,
    warnings: &mut Vec<String>,
) -> Result<Config, String> {
    if a.direct.is_some() {
        return Err(
            "--stream runs cancellation stage 2 only: --direct (stage 1) needs the whole trace"
                .into(),
        );
    }
    if a.response.is_some() && !a.no_focus {
        return Err(
            "--stream does not run the focus stage: leave out --response (or add --no-focus)"
                .into(),
        );
    }
    let sidecar = Sidecar::load_for(&a.trace).map_err(|e| e.to_string())?;
    if sidecar.is_none() && a.acq.start_s.is_none() {
        warnings.push("no sidecar and no --start-s: acquisition defaults used".into());
    }
    let mut acq = sidecar.map(|s| s.acquisition).unwrap_or_default();
    acq.sample_rate = fs;
    let acq = crate::app::process::acquisition(a, acq, frames, warnings)?;
    // The band, noise and clock checks read the whole recording, which --stream never holds:
    // said, not skipped in silence.
    warnings.push(
        "--stream: the recording checks (band, noise, in-band share, two-clock correction) need the whole recording and were not run; `aim process` without --stream runs them".into(),
    );
    crate::cli::hiargs::config(a, acq)
}

/// Reads `a.trace` in chunks through the stream processor; the image and report as `compute`
/// gives them (`samples` is empty: the recording is never held whole).
pub fn compute(a: &ProcessArgs) -> Result<Processed, String> {
    let t_all = Instant::now();
    let mut r = WavChunks::open(&a.trace, a.channel).map_err(|e| e.to_string())?;
    let fs = f64::from(r.sample_rate());
    let mut warnings = Vec::new();
    let cfg = config(a, fs, r.frames(), &mut warnings)?;
    let mut sp = StreamProcessor::new(cfg.clone(), StreamOptions::default())
        .map_err(|e| format!("{}: {e}", a.trace.display()))?;
    let mut buf = Vec::with_capacity(CHUNK_FRAMES);
    let mut read_ms = 0.0;
    loop {
        let t = Instant::now();
        let n = r
            .next_chunk(CHUNK_FRAMES, &mut buf)
            .map_err(|e| e.to_string())?;
        read_ms += t.elapsed().as_secs_f64() * 1e3;
        if n == 0 {
            break;
        }
        sp.push(&buf)
            .map_err(|e| format!("{}: {e}", a.trace.display()))?;
    }
    let kept = sp.peak_samples_kept();
    let out = sp
        .finish()
        .map_err(|e| format!("{}: {e}", a.trace.display()))?;
    let rep = &out.report;
    let w = &out.image.window;
    let mut timings = serde_json::Map::new();
    timings.insert("read".into(), json!(read_ms));
    for (k, v) in &rep.timings_ms {
        timings.insert(k.clone(), json!(v));
    }
    timings.insert("total".into(), json!(t_all.elapsed().as_secs_f64() * 1e3));
    let report = json!({
        "trace": a.trace.display().to_string(),
        "streamed": true,
        "frames": r.frames(),
        "samples_kept_max": kept,
        "image": {"x_m": w.x_m, "y_m": w.y_m, "rows": w.rows, "cols": w.cols,
                  "former": format!("{:?}", cfg.former.method).to_lowercase(), "looks": {"total": rep.looks}},
        "chirps": rep.chirps,
        "sample_rate": fs,
        "acquisition": cfg.acq,
        "sync": serde_json::to_value(&rep.sync).unwrap_or(Value::Null),
        "dechirp": serde_json::to_value(&rep.dechirp).unwrap_or(Value::Null),
        "cancel": serde_json::to_value(&rep.cancel).unwrap_or(Value::Null),
        "autofocus": serde_json::to_value(&rep.autofocus).unwrap_or(Value::Null),
        "timings_ms": timings,
        "peak_rss_mib": crate::app::memory::peak_rss_mib(),
        "warnings": warnings.iter().chain(&rep.warnings).collect::<Vec<_>>(),
    });
    Ok(Processed {
        report,
        image: out.image,
        samples: Vec::new(),
        sample_rate: fs,
        truth_mask: None,
    })
}
