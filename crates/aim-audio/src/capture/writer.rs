//! The writer thread of a capture: takes blocks of interleaved frames (one sample per kept
//! channel) from the input callback through a bounded channel and appends them to a float32 WAV
//! of that many channels as they arrive, flushing (which rewrites the header) a few times a
//! second so the file on disk is always a valid WAV of what was recorded.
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

/// The recording's layout: channels per frame and the one imaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Channels in the WAV (samples per frame in each block).
    pub channels: u16,
    /// The channel `tap` gets, 0-based.
    pub imaging: usize,
}

/// Opens `path` for a float32 WAV of `layout.channels` channels at `rate` and starts the thread;
/// it ends after `total` frames, when the channel closes (the input stream was dropped), or when
/// `state.stop` is set. Errors name `shown` (the file the user asked for; `path` is its
/// temporary). The thread returns the number of frames in the finalised file. The imaging
/// channel of each block also goes to `tap`, when given, before it is written (the stream
/// processor of `aim capture --process` images one channel).
#[allow(clippy::too_many_arguments)]
pub fn spawn_writer(
    path: &Path,
    shown: &Path,
    rate: u32,
    layout: Layout,
    rx: Receiver<Vec<f32>>,
    total: u64,
    state: Arc<WriterState>,
    tap: Option<Sender<Vec<f32>>>,
) -> Result<JoinHandle<Result<u64, CaptureError>>, CaptureError> {
    if layout.channels == 0 || usize::from(layout.channels) <= layout.imaging {
        return Err(CaptureError(format!(
            "the recording's imaging channel {} is not among its {} channels",
            layout.imaging, layout.channels
        )));
    }
    let spec = hound::WavSpec {
        channels: layout.channels,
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
            let r = write_loop(w, layout, rx, total, state, tap, flush_every, err);
            if r.is_err() {
                st.failed.store(true, Ordering::SeqCst);
            }
            r
        })
        .map_err(|e| CaptureError(format!("cannot start the writer thread: {e}")))
}

/// The imaging channel of the first `frames` frames of `block` (`width` samples a frame).
fn one_channel(block: &[f32], width: usize, ch: usize, frames: usize) -> Vec<f32> {
    block
        .iter()
        .skip(ch)
        .step_by(width)
        .take(frames)
        .copied()
        .collect()
}

/// The writer thread's body (see [`spawn_writer`]).
#[allow(clippy::too_many_arguments)]
fn write_loop(
    mut w: hound::WavWriter<std::io::BufWriter<std::fs::File>>,
    layout: Layout,
    rx: Receiver<Vec<f32>>,
    total: u64,
    state: Arc<WriterState>,
    tap: Option<Sender<Vec<f32>>>,
    flush_every: u64,
    err: impl Fn(hound::Error) -> CaptureError,
) -> Result<u64, CaptureError> {
    let width = usize::from(layout.channels);
    let mut written = 0u64;
    let mut since_flush = 0u64;
    while written < total {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(block) => {
                let frames = (block.len() / width).min((total - written) as usize);
                if let Some(t) = &tap {
                    // A processor that has finished (or failed) no longer listens.
                    let _ = t.send(one_channel(&block, width, layout.imaging, frames));
                }
                for s in block.into_iter().take(frames * width) {
                    w.write_sample(s).map_err(&err)?;
                }
                written += frames as u64;
                since_flush += frames as u64;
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
        let frames = (block.len() / width).min((total - written) as usize);
        if let Some(t) = &tap {
            let _ = t.send(one_channel(&block, width, layout.imaging, frames));
        }
        for s in block.into_iter().take(frames * width) {
            w.write_sample(s).map_err(&err)?;
        }
        written += frames as u64;
    }
    state.frames_written.store(written, Ordering::SeqCst);
    w.finalize().map_err(&err)?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Interleaved blocks become a WAV of as many channels, each channel its own samples; the
    /// tap gets the imaging channel alone; the total cuts a block mid-way on a frame boundary.
    #[test]
    fn interleaved_blocks_give_every_channel_and_the_tap_one() {
        let d = std::env::temp_dir().join(format!("aim-writer-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("w.wav");
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<f32>>(8);
        let (ttx, trx) = std::sync::mpsc::channel::<Vec<f32>>();
        let layout = Layout {
            channels: 3,
            imaging: 1,
        };
        let st = Arc::new(WriterState::default());
        let h = spawn_writer(&p, &p, 48_000, layout, rx, 5, st, Some(ttx)).unwrap();
        // Frame i holds (i, 10 + i, 20 + i).
        let frame = |i: usize| [i as f32, 10.0 + i as f32, 20.0 + i as f32];
        tx.send((0..3).flat_map(frame).collect()).unwrap();
        tx.send((3..7).flat_map(frame).collect()).unwrap();
        drop(tx);
        assert_eq!(h.join().unwrap().unwrap(), 5);
        let w = crate::wav::read_wav(&p).unwrap();
        assert_eq!(w.channels.len(), 3);
        for (c, ch) in w.channels.iter().enumerate() {
            let want: Vec<f64> = (0..5).map(|i| (10 * c + i) as f64).collect();
            assert_eq!(ch, &want, "channel {c}");
        }
        let tapped: Vec<f32> = trx.iter().flatten().collect();
        assert_eq!(tapped, [10.0, 11.0, 12.0, 13.0, 14.0]);
        let bad = Layout {
            channels: 2,
            imaging: 2,
        };
        let (_t, r) = std::sync::mpsc::sync_channel::<Vec<f32>>(1);
        let e = spawn_writer(&p, &p, 48_000, bad, r, 1, Default::default(), None).unwrap_err();
        assert!(e.0.contains("imaging channel 2"), "{}", e.0);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
