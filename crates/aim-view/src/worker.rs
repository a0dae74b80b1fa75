//! The background thread that images: the UI submits settings and never waits. Jobs go through a
//! latest-wins slot, never a queue: a submission replaces a job that has not started yet (it never
//! runs), raises the cancel flag of the run in progress (a backend that checks it stops early) and
//! is the next to run; a run that ends after a newer submission is thrown away, so the screen
//! only ever shows the newest settings' result.
use crate::backend::{Backend, Processed};
use crate::settings::Settings;
use crate::spectrogram::{envelope, spectrogram, Spectrogram};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::{Arc, Condvar, Mutex};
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

/// One submitted job and the flag that tells its run it was superseded.
struct Job {
    generation: u64,
    settings: Settings,
    cancel: Arc<AtomicBool>,
}

/// The slot between the UI and the thread.
#[derive(Default)]
struct Slot {
    /// The newest job not yet started (at most one: a newer submission replaces it).
    next: Option<Job>,
    /// The cancel flag of the run in progress.
    running: Option<Arc<AtomicBool>>,
    /// Generation of the newest submission.
    latest: u64,
    /// The handle was dropped: the thread ends.
    closed: bool,
}

type Shared = Arc<(Mutex<Slot>, Condvar)>;

/// One worker thread; dropped with its handle.
pub struct Worker {
    shared: Shared,
    rx: Receiver<Done>,
}

impl Worker {
    /// Starts the thread; `wake` is called after each result (the UI's request_repaint).
    pub fn new(backend: Arc<dyn Backend>, wake: impl Fn() + Send + 'static) -> Self {
        let shared: Shared = Arc::default();
        let (done_tx, rx) = channel();
        let slot = shared.clone();
        std::thread::Builder::new()
            .name("aim-view-worker".into())
            .spawn(move || {
                while let Some(job) = next_job(&slot) {
                    let t = Instant::now();
                    let result = run_job(backend.as_ref(), &job.settings, &job.cancel);
                    let ms = t.elapsed().as_secs_f64() * 1e3;
                    {
                        let (m, _) = &*slot;
                        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
                        s.running = None;
                        // Superseded while running: its result (or its "cancelled" error) is stale.
                        if job.cancel.load(Ordering::SeqCst) || job.generation < s.latest {
                            continue;
                        }
                    }
                    let done = Done {
                        generation: job.generation,
                        settings: job.settings,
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
        Worker { shared, rx }
    }

    /// Puts a run with these settings in the slot and returns its generation; it supersedes
    /// every earlier one (an unstarted one never runs, a running one is told to stop).
    pub fn submit(&self, settings: Settings) -> u64 {
        let (m, cv) = &*self.shared;
        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
        s.latest += 1;
        if let Some(r) = &s.running {
            r.store(true, Ordering::SeqCst);
        }
        s.next = Some(Job {
            generation: s.latest,
            settings,
            cancel: Arc::new(AtomicBool::new(false)),
        });
        cv.notify_one();
        s.latest
    }

    /// The generation of the newest submission (0 = none yet).
    pub fn latest(&self) -> u64 {
        let (m, _) = &*self.shared;
        m.lock().unwrap_or_else(|p| p.into_inner()).latest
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
        // Ends the thread after (or, with a backend that checks the flag, during) its current
        // run; don't wait for it.
        let (m, cv) = &*self.shared;
        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
        s.closed = true;
        s.next = None;
        if let Some(r) = &s.running {
            r.store(true, Ordering::SeqCst);
        }
        cv.notify_one();
    }
}

/// Waits for the slot's job and marks it running; None once the handle is dropped.
fn next_job(slot: &Shared) -> Option<Job> {
    let (m, cv) = &**slot;
    let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
    loop {
        if s.closed {
            return None;
        }
        if let Some(job) = s.next.take() {
            s.running = Some(job.cancel.clone());
            return Some(job);
        }
        s = cv.wait(s).unwrap_or_else(|p| p.into_inner());
    }
}

/// One run: the backend with the job's cancel flag (the pipeline's cancellation plugs in on the
/// backend's side), then the recording's pictures; a panic in the backend is an error line.
pub fn run_job(
    backend: &dyn Backend,
    settings: &Settings,
    cancel: &Arc<AtomicBool>,
) -> Result<Arc<Output>, String> {
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        backend.process(settings, cancel)
    }));
    let processed = match r {
        Ok(r) => r?,
        Err(_) => return Err("internal error while processing; please report it".into()),
    };
    if cancel.load(Ordering::SeqCst) {
        return Err("superseded by a newer change".into());
    }
    let spectrogram = spectrogram(&processed.samples, processed.sample_rate, SPEC_FRAMES);
    let envelope = envelope(&processed.samples, ENVELOPE_POINTS);
    Ok(Arc::new(Output {
        processed,
        spectrogram,
        envelope,
    }))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::settings::tests::defaults;
    use aim_dsp::geometry::Window;
    use aim_dsp::image::Image;
    use std::path::Path;
    use std::time::Duration;

    /// A slow backend that logs each run: "start N", then "end N" or "cancelled N", where N is
    /// the run's looks field. With `honour_cancel` it stops as soon as the flag is up (as the
    /// pipeline will); without, it runs its full time (as the pipeline does today). Run "1" waits
    /// at its start until `gate` opens, so a test can submit while it is surely running.
    pub(crate) struct Slow {
        pub log: Mutex<Vec<String>>,
        pub run_ms: u64,
        pub honour_cancel: bool,
        pub gate: AtomicBool,
    }

    impl Slow {
        pub(crate) fn new(run_ms: u64, honour_cancel: bool) -> Arc<Self> {
            Arc::new(Slow {
                log: Mutex::new(Vec::new()),
                run_ms,
                honour_cancel,
                gate: AtomicBool::new(true),
            })
        }
        pub(crate) fn log(&self) -> Vec<String> {
            self.log.lock().unwrap().clone()
        }
    }

    /// A 4 x 4 image whose every pixel is `v`.
    pub(crate) fn flat(v: f64) -> Image {
        let mut w = Window::default_for(0.4);
        w.rows = 4;
        w.cols = 4;
        Image {
            window: w,
            data: vec![v; 16],
        }
    }

    impl Backend for Slow {
        fn process(&self, s: &Settings, cancel: &Arc<AtomicBool>) -> Result<Processed, String> {
            let n = s.looks.clone();
            self.log.lock().unwrap().push(format!("start {n}"));
            while n == "1" && !self.gate.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(1));
            }
            let t = Instant::now();
            while t.elapsed() < Duration::from_millis(self.run_ms) {
                if self.honour_cancel && cancel.load(Ordering::SeqCst) {
                    self.log.lock().unwrap().push(format!("cancelled {n}"));
                    return Err("cancelled".into());
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            self.log.lock().unwrap().push(format!("end {n}"));
            if let Some(e) = n.strip_prefix("bad") {
                return Err(format!("bad input {e}"));
            }
            let v: f64 = n.parse().unwrap_or(1.0);
            Ok(Processed {
                image: flat(v),
                report: serde_json::json!({ "run": n, "warnings": [] }),
                samples: Vec::new(),
                sample_rate: 0.0,
                truth_mask: None,
                height: Err("a test image has no height layer".into()),
            })
        }
        fn defaults(&self) -> Settings {
            defaults()
        }
        fn write_png(&self, _: &Path, _: &Image, _: bool) -> Result<(), String> {
            Ok(())
        }
        fn colour(&self, v: f64, _: bool) -> [u8; 3] {
            let g = (v.clamp(0.0, 1.0) * 255.0) as u8;
            [g, g, g]
        }
    }

    pub(crate) fn job(n: &str) -> Settings {
        let mut s = defaults().with_trace("t.wav");
        s.looks = n.into();
        s
    }

    /// Waits (a guard against a hang, not a timing bar) until `f` holds.
    pub(crate) fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
        let t = Instant::now();
        while !f() {
            assert!(t.elapsed() < Duration::from_secs(60), "never: {what}");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The newest submission's result, waiting for it.
    fn result(w: &Worker) -> Done {
        let mut got = None;
        wait_for("a result", || {
            got = w.poll();
            got.is_some()
        });
        got.unwrap()
    }

    fn superseded_runs(honour_cancel: bool) {
        let b = Slow::new(100, honour_cancel);
        b.gate.store(false, Ordering::SeqCst);
        let w = Worker::new(b.clone(), || {});
        w.submit(job("1"));
        wait_for("run 1 starts", || b.log().contains(&"start 1".into()));
        for n in ["2", "3", "4", "5"] {
            w.submit(job(n));
        }
        b.gate.store(true, Ordering::SeqCst);
        let d = result(&w);
        assert_eq!(d.generation, 5);
        assert_eq!(d.settings.looks, "5");
        let out = d.result.expect("run 5's image");
        assert_eq!(out.processed.image.data, flat(5.0).data);
        // Stale jobs 2, 3, 4 never ran; 1 was told to stop (and did, when it checks the flag).
        let first_end = if honour_cancel {
            "cancelled 1"
        } else {
            "end 1"
        };
        assert_eq!(b.log(), ["start 1", first_end, "start 5", "end 5"]);
        // Nothing else arrives: run 1's result was dropped, not queued behind 5.
        std::thread::sleep(Duration::from_millis(50));
        assert!(w.poll().is_none());
        assert_eq!(b.log().len(), 4);
    }

    #[test]
    fn newest_wins_and_stale_jobs_never_run_with_a_cancelling_backend() {
        superseded_runs(true);
    }

    #[test]
    fn newest_wins_and_stale_jobs_never_run_with_a_backend_that_ignores_the_flag() {
        superseded_runs(false);
    }

    #[test]
    fn a_submission_after_the_result_runs_again_and_errors_pass_through() {
        let b = Slow::new(5, true);
        let w = Worker::new(b.clone(), || {});
        w.submit(job("1"));
        assert!(result(&w).result.is_ok());
        w.submit(job("bad7"));
        let e = result(&w).result.expect_err("an error");
        assert_eq!(e, "bad input 7");
        assert_eq!(b.log(), ["start 1", "end 1", "start bad7", "end bad7"]);
    }

    #[test]
    fn dropping_the_worker_stops_a_cancelling_run() {
        let b = Slow::new(60_000, true);
        let w = Worker::new(b.clone(), || {});
        w.submit(job("1"));
        wait_for("run 1 starts", || b.log().contains(&"start 1".into()));
        drop(w);
        wait_for("run 1 stops", || b.log().contains(&"cancelled 1".into()));
    }
}
