//! The background thread that images: the UI submits settings and never waits. A newer submission
//! supersedes an older one: queued older jobs are dropped unstarted, and a run that finishes after
//! a newer submission is discarded, so the screen only ever shows the latest settings' result.
use crate::backend::{Backend, Processed};
use crate::settings::Settings;
use crate::spectrogram::{envelope, spectrogram, Spectrogram};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::time::Instant;

/// Frames of the spectrogram and points of the waveform envelope.
const SPEC_FRAMES: usize = 600;
const ENVELOPE_POINTS: usize = 2000;

/// A finished run.
#[derive(Debug, Clone)]
pub struct Done {
    /// The submission it answers.
    pub generation: u64,
    /// The settings it ran with.
    pub settings: Settings,
    /// The result, or the one-line error.
    pub result: Result<Arc<Output>, String>,
    /// Wall time of the run, ms.
    pub ms: f64,
}

/// What a run hands the UI: the backend's result and the recording's pictures.
#[derive(Debug)]
pub struct Output {
    pub processed: Processed,
    pub spectrogram: Option<Spectrogram>,
    pub envelope: Vec<(f32, f32)>,
}

/// One worker thread; dropped with its handle.
pub struct Worker {
    tx: Option<Sender<(u64, Settings)>>,
    rx: Receiver<Done>,
    latest: Arc<AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Worker {
    /// Starts the thread; `wake` is called after each result (the UI's request_repaint).
    pub fn new(backend: Arc<dyn Backend>, wake: impl Fn() + Send + 'static) -> Self {
        let (tx, jobs) = channel::<(u64, Settings)>();
        let (done_tx, rx) = channel();
        let latest = Arc::new(AtomicU64::new(0));
        let seen = latest.clone();
        let thread = std::thread::Builder::new()
            .name("aim-view-worker".into())
            .spawn(move || {
                while let Ok(mut job) = jobs.recv() {
                    // Only the newest queued job runs.
                    while let Ok(newer) = jobs.try_recv() {
                        job = newer;
                    }
                    let (generation, settings) = job;
                    if generation < seen.load(Ordering::SeqCst) {
                        continue;
                    }
                    let t = Instant::now();
                    let result = run_one(backend.as_ref(), &settings);
                    let ms = t.elapsed().as_secs_f64() * 1e3;
                    if generation < seen.load(Ordering::SeqCst) {
                        continue; // superseded while running
                    }
                    let done = Done {
                        generation,
                        settings,
                        result,
                        ms,
                    };
                    if done_tx.send(done).is_err() {
                        break;
                    }
                    wake();
                }
            })
            .expect("cannot start the viewer's worker thread");
        Worker {
            tx: Some(tx),
            rx,
            latest,
            thread: Some(thread),
        }
    }

    /// Queues a run with these settings and returns its generation; supersedes every earlier one.
    pub fn submit(&self, s: Settings) -> u64 {
        let g = self.latest.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(tx) = &self.tx {
            let _ = tx.send((g, s));
        }
        g
    }

    /// The generation of the newest submission (0 = none yet).
    pub fn latest(&self) -> u64 {
        self.latest.load(Ordering::SeqCst)
    }

    /// The newest finished run not yet taken, if any (older ones are dropped).
    pub fn poll(&self) -> Option<Done> {
        let mut last = None;
        while let Ok(d) = self.rx.try_recv() {
            if d.generation == self.latest() {
                last = Some(d);
            }
        }
        last
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the queue ends the thread after its current run; don't wait for it.
        self.tx = None;
        drop(self.thread.take());
    }
}

/// Runs the backend and makes the recording's pictures; a panic in the backend is an error line.
fn run_one(backend: &dyn Backend, s: &Settings) -> Result<Arc<Output>, String> {
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| backend.process(s)));
    let processed = match r {
        Ok(r) => r?,
        Err(_) => return Err("internal error while processing; please report it".into()),
    };
    let spectrogram = spectrogram(&processed.samples, processed.sample_rate, SPEC_FRAMES);
    let envelope = envelope(&processed.samples, ENVELOPE_POINTS);
    Ok(Arc::new(Output {
        processed,
        spectrogram,
        envelope,
    }))
}
