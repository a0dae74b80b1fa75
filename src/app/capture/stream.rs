//! `aim capture --process`: images the swipe while it is recorded. The capture's writer hands every
//! block to a thread running `aim_dsp::stream::StreamProcessor` (sync on the first chirps, then
//! cancellation and dechirp per period); once the last chirp's rows are in, the chain's last
//! stages run while a `checked::Tail` takes two more periods of the recording (the room's decay
//! after the train), and `aim process`'s checks run on it (crate::app::process::checked: their
//! refusal, their warnings, the two-clock correction, which forms the image again); then the
//! PNG, the npy and a report are written (to temporaries, flushed, renamed into place with the
//! WAV when the capture ends: crate::app::outputs), while the capture is still recording its
//! tail. When the stream's own chain fails (its sync), `aim process`'s chain images the kept
//! part once the capture ends (its error, then, is `aim process`'s). It prints how long after
//! the end of the last chirp's period the image was on disk.
use crate::app::outputs::Outputs;
use crate::app::process::checked::{self, Plan, Tail};
use crate::cli::process::ProcessArgs;
use aim_audio::capture::stream::StreamShared;
use aim_dsp::geometry::Acquisition;
use aim_dsp::stream::{StreamOptions, StreamProcessor};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

/// What the streamed processing did, for the summary line.
pub struct Streamed {
    /// The files written (PNG, npy, report).
    pub wrote: Vec<PathBuf>,
    /// Wall time from the end of the last chirp's period (the recording's clock, extrapolated from
    /// the arrival of the block that completed the rows) to the image on disk, ms.
    pub after_train_end_ms: f64,
    /// Wall time from the arrival of that block to the image on disk, ms.
    pub after_last_block_ms: f64,
    /// Frames in the block that completed the rows.
    pub last_block_frames: usize,
    /// Wall time from the end of the last chirp's period to the image that stands in memory
    /// (the stream's, or the one formed again after the checks), ms.
    pub formed_after_train_end_ms: f64,
    /// Recording after the rows were complete that the checks waited for (the room's tail), ms.
    pub room_wait_ms: f64,
    /// The chain's warnings (also in the report), for the command to say on stderr as
    /// `aim process` does.
    pub warnings: Vec<String>,
    /// The object's outline in cm, as `aim process` prints it (None for an empty image).
    pub outline: Option<String>,
}

/// The streamed result with its files written to temporaries (crate::app::outputs), to be committed
/// once the capture has kept its recording.
pub type Written = (Streamed, Outputs);

/// The tap a capture feeds and the processing thread's handle.
pub type Spawned = (Sender<Vec<f32>>, JoinHandle<Result<Written, String>>);

/// Starts the processing thread for a capture at `fs` of `frames` samples; returns the tap to
/// give the capture. The chain's configuration is the one checked path's
/// ([`checked::plan_of`]: `aim process`'s defaults on the capture's acquisition, its limits);
/// a plan the limits refuse is the error, before any block is taken.
pub fn spawn(
    acq: &Acquisition,
    fs: f64,
    frames: usize,
    wav: &Path,
    shared: Arc<StreamShared>,
) -> Result<Spawned, String> {
    let (tx, rx) = channel::<Vec<f32>>();
    let plan = plan(acq, fs, frames, wav)?;
    let wav = wav.to_path_buf();
    let h = std::thread::Builder::new()
        .name("aim-stream".into())
        .spawn(move || run(plan, rx, &wav, &shared))
        .map_err(|e| format!("the stream thread: {e}"))?;
    Ok((tx, h))
}

/// The plan of a capture's recording at `fs` of `frames` samples: `aim process`'s defaults on
/// the capture's acquisition, no start (the stream finds it), the limits. The command asks for it
/// before any device opens too, so a flag the limits refuse records nothing.
pub fn plan(acq: &Acquisition, fs: f64, frames: usize, wav: &Path) -> Result<Plan, String> {
    let mut acq = acq.clone();
    acq.sample_rate = fs;
    acq.start_s = None;
    checked::plan_of(
        &ProcessArgs::defaults(wav.to_path_buf()),
        acq,
        frames,
        Vec::new(),
    )
}

fn run(
    mut plan: Plan,
    rx: Receiver<Vec<f32>>,
    wav: &Path,
    shared: &StreamShared,
) -> Result<Written, String> {
    let fs = plan.acq.sample_rate;
    let name = wav.display().to_string();
    let chain = |e: aim_dsp::DspError| format!("{name}: {e}");
    let mut sp = StreamProcessor::new(plan.config_ahead().clone(), StreamOptions::default())
        .map_err(chain)?;
    // What the checks run on: the train, the periods before it and the room's tail after it.
    let mut tail = Tail::new(&plan.acq);
    let mut block64 = Vec::new();
    let mut last = None;
    let mut failed = None;
    let to64 = |block: &[f32], out: &mut Vec<f64>| {
        out.clear();
        out.extend(block.iter().map(|&v| f64::from(v)));
    };
    for block in rx.iter() {
        let arrived = Instant::now();
        to64(&block, &mut block64);
        let done = match failed {
            Some(_) => false,
            None => match sp.push(&block64) {
                Ok(()) => sp.is_complete(),
                Err(e) => {
                    // The stream's own chain failed (its sync on the first chirps): the tail
                    // keeps filling until the capture ends, for `aim process`'s chain below.
                    failed = Some(chain(e));
                    false
                }
            },
        };
        tail.push(&block64, done);
        if done {
            last = Some((arrived, block.len()));
            break;
        }
    }
    // A recording that ended before the rows did (interrupted): image what is there, as offline.
    let (arrived, frames) = last.unwrap_or((Instant::now(), 0));
    let received = sp.received();
    let train_end = sp.train_end_sample();
    let peak_kept = sp.peak_samples_kept();
    // The gaps the capture found by now (a gap's silence reaches the tap after it is recorded):
    // the chain drops the chirps they touch, as `aim process` does from the sidecar.
    let lost: Vec<(usize, usize)> = shared
        .gaps
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .iter()
        .map(|&(a, k)| (a as usize, k as usize))
        .collect();
    sp.set_lost(lost.clone());
    plan.config_mut().lost = lost;
    let info = checked::pcm_info(4 * received as u64, received, fs);
    // The chain's last stages at once; beside them the tail takes the room's decay after the
    // train (two periods, or what the capture records before it ends) and `aim process`'s checks
    // run on it, so the room-tail check sees the period after the last chirp.
    let mut formed_at = None;
    let rx_owned = rx;
    let (measured, out) = rayon::join(
        || {
            let rx = rx_owned;
            if last.is_some() {
                while !tail.full() {
                    match rx.recv() {
                        Ok(b) => {
                            to64(&b, &mut block64);
                            tail.push(&block64, true);
                        }
                        Err(_) => break,
                    }
                }
            }
            let (rec, offset) = tail.samples();
            plan.measure(rec, offset, &info)
        },
        || match failed.take() {
            Some(e) => Err(e),
            None => {
                let o = sp.finish().map_err(chain);
                formed_at = Some(Instant::now());
                o
            }
        },
    );
    let checks = plan.apply(measured)?;
    let (rec, offset) = tail.samples();
    let (out, stream_error) = match out {
        Ok(o) if !checks.reimage => (o, None),
        other => {
            formed_at = None;
            // `aim process`'s chain on the kept part: at the corrected rate (the stream ran at
            // the recorder's nominal one), or where the stream's own chain failed (its error,
            // then, is `aim process`'s; the stream's is kept in the report).
            // The gaps are on the recording's axis; the kept part starts at sample `offset`.
            let mut cfg = plan.config(&checks).clone();
            cfg.lost = checked::shift_lost(&cfg.lost, offset);
            let mut o = aim_dsp::pipeline::Context::new()
                .run(rec, &cfg)
                .map_err(chain)?;
            // On the recording's time axis, not the checked part's (sample `offset` is its first).
            o.report.sync.start_s += offset as f64 / cfg.acq.sample_rate;
            (o, other.err())
        }
    };
    let formed_at = formed_at.unwrap_or_else(Instant::now);
    let checked_len = rec.len();
    let room_wait_ms = tail.taken_after() as f64 / fs * 1e3;
    let paths = crate::app::capture::stream::process_outputs(wav);
    let (png, npy, rep) = (&paths[0], &paths[1], &paths[2]);
    // Planned (and alias-checked with the WAV and sidecar) before the capture started.
    let mut outs = Outputs::new();
    outs.plan_all(paths.iter().map(PathBuf::as_path))?;
    outs.write(png, |p| {
        crate::app::picture::write_png(p, &out.image, false)
    })?;
    let w = &out.image.window;
    let data: Vec<f32> = out.image.data.iter().map(|&v| v as f32).collect();
    outs.write(npy, |p| {
        aim_audio::npy::write_npy_f32(p, w.rows, w.cols, &data).map_err(|e| e.to_string())
    })?;
    let done = Instant::now();
    let after_last_block_ms = (done - arrived).as_secs_f64() * 1e3;
    // The block's last frame is `received`; the train ended (received - end) / fs before it.
    let before_block_ms = train_end.map_or(0.0, |e| (received as f64 - e) / fs * 1e3);
    let after_train_end_ms = after_last_block_ms + before_block_ms;
    let formed_after_train_end_ms = (formed_at - arrived).as_secs_f64() * 1e3 + before_block_ms;
    let r = &out.report;
    let mut warnings = std::mem::take(&mut plan.warnings);
    warnings.extend(checks.warnings.iter().cloned());
    warnings.extend(r.warnings.iter().cloned());
    let timings: serde_json::Map<String, serde_json::Value> = r
        .timings_ms
        .iter()
        .map(|(k, v)| (k.clone(), json!(v)))
        .collect();
    let report = json!({
        "trace": wav.display().to_string(),
        "streamed": true,
        "image": {"x_m": w.x_m, "y_m": w.y_m, "rows": w.rows, "cols": w.cols, "looks": r.looks},
        "chirps": r.chirps,
        "dropped_chirps": r.dropped_chirps,
        "sync": serde_json::to_value(&r.sync).unwrap_or_default(),
        "cancel": serde_json::to_value(&r.cancel).unwrap_or_default(),
        "autofocus": serde_json::to_value(&r.autofocus).unwrap_or_default(),
        "latency_ms": {"after_train_end": after_train_end_ms, "after_last_block": after_last_block_ms,
                       "last_block_frames": frames, "formed_after_train_end": formed_after_train_end_ms,
                       "room_tail_waited": room_wait_ms},
        "checked_samples": {"from": offset, "len": checked_len},
        "stream_error": stream_error,
        "samples_kept_max": peak_kept,
        "acquisition": plan.acq,
        "recording": checks.recording,
        "clock": checks.clock,
        "outline": crate::app::process::outline_report(&out.image),
        "timings_ms": timings,
        "warnings": warnings,
    });
    let outline = crate::app::process::outline_line(&report["outline"]);
    outs.write_bytes(
        rep,
        serde_json::to_string_pretty(&report)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    let s = Streamed {
        wrote: paths.clone(),
        after_train_end_ms,
        after_last_block_ms,
        last_block_frames: frames,
        formed_after_train_end_ms,
        room_wait_ms,
        warnings,
        outline,
    };
    Ok((s, outs))
}
/// The files `aim capture --process` writes beside the WAV: image, npy, report.
pub fn process_outputs(wav: &Path) -> Vec<PathBuf> {
    vec![
        wav.with_extension("png"),
        wav.with_extension("npy"),
        wav.with_extension("report.json"),
    ]
}
