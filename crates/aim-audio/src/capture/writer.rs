//! The writer thread of a capture: takes blocks of samples from the input callback through a
//! bounded channel and appends them to a float32 WAV as they arrive, flushing (which rewrites the
//! header) a few times a second so the file on disk is always a valid WAV of what was recorded.
use crate::capture::devices::CaptureError;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Counters the writer shares with the capture loop.
#[derive(Debug, Default)]
pub struct WriterState {
    /// Frames on disk so far (after the last write call; flushed at most 1/4 s later).
    pub frames_written: AtomicU64,
    /// Set by the capture loop to make the writer drain what it has and finish.
    pub stop: AtomicBool,
    /// Set by the writer when a write failed (disk full, file-size limit): the capture stops at
    /// once with the writer's error, rather than waiting to call the input stalled.
    pub failed: AtomicBool,
}

/// Opens `path` for a mono float32 WAV at `rate` and starts the thread; it ends after `total`
/// frames, when the channel closes (the input stream was dropped), or when `state.stop` is set.
/// Errors name `shown` (the file the user asked for; `path` is its temporary).
/// The thread returns the number of frames in the finalised file. Each block also goes to `tap`,
/// when given, before it is written (the stream processor of `aim capture --process`).
pub fn spawn_writer(
    path: &Path,
    shown: &Path,
    rate: u32,
    rx: Receiver<Vec<f32>>,
    total: u64,
    state: Arc<WriterState>,
    tap: Option<Sender<Vec<f32>>>,
) -> Result<JoinHandle<Result<u64, CaptureError>>, CaptureError> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: rate,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let p: PathBuf = shown.to_path_buf();
    let err = move |e: hound::Error| CaptureError(format!("{}: {e}", p.display()));
    let w = hound::WavWriter::create(path, spec).map_err(&err)?;
    let flush_every = u64::from(rate / 4).max(1);
    std::thread::Builder::new()
        .name("aim-capture-writer".into())
        .spawn(move || {
            let st = state.clone();
            let r = write_loop(w, rx, total, state, tap, flush_every, err);
            if r.is_err() {
                st.failed.store(true, Ordering::SeqCst);
            }
            r
        })
        .map_err(|e| CaptureError(format!("cannot start the writer thread: {e}")))
}

/// The writer thread's body (see [`spawn_writer`]).
fn write_loop(
    mut w: hound::WavWriter<std::io::BufWriter<std::fs::File>>,
    rx: Receiver<Vec<f32>>,
    total: u64,
    state: Arc<WriterState>,
    tap: Option<Sender<Vec<f32>>>,
    flush_every: u64,
    err: impl Fn(hound::Error) -> CaptureError,
) -> Result<u64, CaptureError> {
    let mut written = 0u64;
    let mut since_flush = 0u64;
    while written < total {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(block) => {
                if let Some(t) = &tap {
                    let keep = block.len().min((total - written) as usize);
                    // A processor that has finished (or failed) no longer listens.
                    let _ = t.send(block[..keep].to_vec());
                }
                for s in block.into_iter().take((total - written) as usize) {
                    w.write_sample(s).map_err(&err)?;
                    written += 1;
                    since_flush += 1;
                }
                state.frames_written.store(written, Ordering::SeqCst);
                if since_flush >= flush_every {
                    w.flush().map_err(&err)?;
                    since_flush = 0;
                }
            }
            Err(RecvTimeoutError::Timeout) => {
                if state.stop.load(Ordering::SeqCst) {
                    break;
                }
            }
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
    // Drain whatever the callback had already queued when we were told to stop.
    while let Ok(block) = rx.try_recv() {
        if let Some(t) = &tap {
            let _ = t.send(block[..block.len().min((total - written) as usize)].to_vec());
        }
        for s in block.into_iter().take((total - written) as usize) {
            w.write_sample(s).map_err(&err)?;
            written += 1;
        }
    }
    state.frames_written.store(written, Ordering::SeqCst);
    w.finalize().map_err(&err)?;
    Ok(written)
}
