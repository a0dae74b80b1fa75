//! `aim process --stream`: the WAV read in chunks (aim_audio::wav_chunks) and fed to the
//! per-period stream processor (aim_dsp::stream), so a long recording (a 10-minute one holding
//! a 5 s swipe) is imaged in memory that does not grow with its length. Same plan, checks, chain and
//! defaults as `aim process` (crate::app::process::checked); the options that need the whole
//! recording are refused with one line.
use crate::app::process::checked::{pcm_info, Tail};
use crate::app::process::Processed;
use crate::cli::process::ProcessArgs;
use aim_audio::wav_chunks::WavChunks;
use aim_dsp::stream::{StreamOptions, StreamProcessor};
use serde_json::{json, Value};
use std::time::Instant;

/// Frames read per chunk (about 85 ms at 48 kHz).
const CHUNK_FRAMES: usize = 4096;

/// Refuses, in one line, the options that need the whole recording.
fn refuse_whole(a: &ProcessArgs) -> Result<(), String> {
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
    if super::height::wanted(a) {
        return Err(
            "--stream images one channel: the height map (--height-npy, --height-png, --ply) needs the whole two-channel recording"
                .into(),
        );
    }
    Ok(())
}

/// Where the stream's samples come from: the WAV in chunks, or (a file the chunk reader does not
/// read: float64, a padded odd-sized chunk, another container) `aim process`'s own decoder,
/// whose error is then the command's, byte for byte; its samples are fed in the same chunks.
enum Source {
    Chunks(WavChunks),
    Decoded {
        samples: Vec<f64>,
        at: usize,
        fs: u32,
        info: aim_audio::AudioInfo,
    },
}

impl Source {
    fn open(a: &ProcessArgs) -> Result<Self, String> {
        let channel = crate::app::process::imaging_channel(a)?;
        match WavChunks::open(&a.trace, channel) {
            Ok(r) => Ok(Source::Chunks(r)),
            Err(_) => {
                let d = aim_audio::read_audio(&a.trace).map_err(|e| e.to_string())?;
                let mut wav = d.wav;
                wav.channel(channel)
                    .map_err(|e| format!("{}: {e}", a.trace.display()))?;
                Ok(Source::Decoded {
                    samples: std::mem::take(&mut wav.channels[channel]),
                    at: 0,
                    fs: wav.sample_rate,
                    info: d.info,
                })
            }
        }
    }

    fn sample_rate(&self) -> u32 {
        match self {
            Source::Chunks(r) => r.sample_rate(),
            Source::Decoded { fs, .. } => *fs,
        }
    }

    fn frames(&self) -> usize {
        match self {
            Source::Chunks(r) => r.frames(),
            Source::Decoded { samples, .. } => samples.len(),
        }
    }

    fn info(&self, a: &ProcessArgs) -> aim_audio::AudioInfo {
        match self {
            Source::Chunks(r) => {
                let bytes = std::fs::metadata(&a.trace).map_or(0, |m| m.len());
                pcm_info(bytes, r.frames(), f64::from(r.sample_rate()))
            }
            Source::Decoded { info, .. } => info.clone(),
        }
    }

    fn next_chunk(&mut self, buf: &mut Vec<f64>) -> Result<usize, String> {
        match self {
            Source::Chunks(r) => r.next_chunk(CHUNK_FRAMES, buf).map_err(|e| e.to_string()),
            Source::Decoded { samples, at, .. } => {
                let n = CHUNK_FRAMES.min(samples.len() - *at);
                buf.clear();
                buf.extend_from_slice(&samples[*at..*at + n]);
                *at += n;
                Ok(n)
            }
        }
    }
}

/// Reads `a.trace` in chunks through the stream processor; the image and report as `compute`
/// gives them (`samples` is empty: the recording is never held whole). The recording's checks
/// (`aim process`'s, by the same [`Plan`](crate::app::process::checked::Plan)) run when the stream ends, on the part a [`Tail`] kept:
/// the train, the periods before it and two after, whatever the recording's length. A refusal of
/// theirs is the command's error; when they correct the clock, or the stream's chain fails (its
/// sync on the first chirps), the image is formed by `aim process`'s chain from that part (its
/// error, then, is `aim process`'s).
pub fn compute(a: &ProcessArgs) -> Result<Processed, String> {
    let t_all = Instant::now();
    let mut r = Source::open(a)?;
    let fs = f64::from(r.sample_rate());
    let lossless = match &r {
        Source::Chunks(_) => true,
        Source::Decoded { info, .. } => info.lossless,
    };
    refuse_whole(a)?;
    let mut plan = crate::app::process::checked::plan(a, fs, r.frames(), lossless)?;
    let info = r.info(a);
    let mut tail = Tail::new(&plan.acq);
    // The reader's errors are the command's first (as `aim process` reads before it checks);
    // the chain's come after the checks', whose refusal is `aim process`'s.
    let trace = a.trace.display().to_string();
    let chain = |e: aim_dsp::DspError| format!("{trace}: {e}");
    let mut streamed: Result<StreamProcessor, String> =
        StreamProcessor::new(plan.config_ahead().clone(), StreamOptions::default()).map_err(chain);
    let mut buf = Vec::with_capacity(CHUNK_FRAMES);
    let mut read_ms = 0.0;
    loop {
        let t = Instant::now();
        let n = r.next_chunk(&mut buf)?;
        read_ms += t.elapsed().as_secs_f64() * 1e3;
        if n == 0 {
            break;
        }
        let done = match &mut streamed {
            Ok(sp) => match sp.push(&buf) {
                Ok(()) => sp.is_complete(),
                Err(e) => {
                    streamed = Err(chain(e));
                    false
                }
            },
            Err(_) => false,
        };
        tail.push(&buf, done);
        // The rows are in and the checks have their periods after the train: the rest of a long
        // recording changes nothing.
        if tail.full() {
            break;
        }
    }
    let (rec, offset) = tail.samples();
    let checks = plan.check(rec, offset, &info)?;
    let (kept, out) = match streamed {
        Ok(sp) => (sp.peak_samples_kept(), sp.finish().map_err(chain)),
        Err(e) => (0, Err(e)),
    };
    let (out, stream_error) = match out {
        Ok(o) if !checks.reimage => (o, None),
        other => {
            // `aim process`'s chain on the kept part: at the corrected rate, or where the
            // stream's own chain failed (its error kept in the report).
            // The kept part's first sample is the recording's `offset`: a given start moves by
            // as much, and the start found goes back onto the recording's time axis.
            let mut cfg = plan.config(&checks).clone();
            let dt = offset as f64 / cfg.acq.sample_rate;
            if let Some(s0) = &mut cfg.acq.start_s {
                *s0 -= dt;
            }
            cfg.lost = crate::app::process::checked::shift_lost(&cfg.lost, offset);
            let mut o = aim_dsp::pipeline::Context::new()
                .run(rec, &cfg)
                .map_err(chain)?;
            o.report.sync.start_s += dt;
            (o, other.err())
        }
    };
    let former = plan.config(&checks).former.method;
    let rep = &out.report;
    let w = &out.image.window;
    let mut timings = serde_json::Map::new();
    timings.insert("read".into(), json!(read_ms));
    for (k, v) in &rep.timings_ms {
        timings.insert(k.clone(), json!(v));
    }
    timings.insert("check".into(), json!(checks.check_ms));
    timings.insert("total".into(), json!(t_all.elapsed().as_secs_f64() * 1e3));
    let mut warnings = std::mem::take(&mut plan.warnings);
    warnings.extend(checks.warnings.iter().cloned());
    warnings.extend(rep.warnings.iter().cloned());
    let (truth, truth_mask) = crate::app::process::score_truth(
        a,
        plan.sidecar.as_ref(),
        &plan.acq,
        &out.image,
        &mut warnings,
    );
    let report = json!({
        "trace": a.trace.display().to_string(),
        "streamed": true,
        "frames": r.frames(),
        "samples_kept_max": kept,
        "checked_samples": {"from": offset, "len": rec.len()},
        "image": {"x_m": w.x_m, "y_m": w.y_m, "rows": w.rows, "cols": w.cols,
                  "former": format!("{former:?}").to_lowercase(), "looks": {"total": rep.looks}},
        "chirps": rep.chirps,
        "dropped_chirps": rep.dropped_chirps,
        "sample_rate": fs,
        "acquisition": plan.acq,
        "recording": checks.recording,
        "clock": checks.clock,
        "sync": serde_json::to_value(&rep.sync).unwrap_or(Value::Null),
        "dechirp": serde_json::to_value(&rep.dechirp).unwrap_or(Value::Null),
        "cancel": serde_json::to_value(&rep.cancel).unwrap_or(Value::Null),
        "autofocus": serde_json::to_value(&rep.autofocus).unwrap_or(Value::Null),
        "stream_error": stream_error,
        "truth": truth,
        "outline": crate::app::process::outline_report(&out.image),
        "timings_ms": timings,
        "peak_rss_mib": crate::app::memory::peak_rss_mib(),
        "warnings": warnings,
    });
    Ok(Processed {
        report,
        image: out.image,
        samples: Vec::new(),
        sample_rate: fs,
        truth_mask,
        height: None,
        height_job: None,
    })
}
