//! The live view of `aim capture --view`: the capture thread publishes its phase here and the
//! viewer shows it, then opens the trace when the recording ends.
use std::path::PathBuf;
use std::sync::Mutex;

/// What the capture is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveEvent {
    /// Opening the devices.
    Opening,
    /// Seconds left before the chirps start.
    Countdown(u32),
    /// Recording: seconds done of total; seconds since the first chirp (negative in the lead-in)
    /// of the swipe's length; centimetres the hand should have moved.
    Recording {
        t_s: f64,
        total_s: f64,
        swipe_elapsed_s: f64,
        swipe_s: f64,
        guide_cm: f64,
    },
    /// Written: the trace to image.
    Done(PathBuf),
    /// The capture failed (one line).
    Failed(String),
}

/// Shared between the capture thread and the viewer.
pub struct LiveStatus {
    state: Mutex<(LiveEvent, u64)>,
    wake: Mutex<Option<Box<dyn Fn() + Send>>>,
}

impl Default for LiveStatus {
    fn default() -> Self {
        LiveStatus {
            state: Mutex::new((LiveEvent::Opening, 0)),
            wake: Mutex::new(None),
        }
    }
}

impl std::fmt::Debug for LiveStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveStatus")
            .field("state", &self.get())
            .finish()
    }
}

impl LiveStatus {
    /// Records an event and wakes the viewer.
    pub fn publish(&self, e: LiveEvent) {
        if let Ok(mut s) = self.state.lock() {
            s.0 = e;
            s.1 += 1;
        }
        if let Ok(w) = self.wake.lock() {
            if let Some(w) = w.as_ref() {
                w();
            }
        }
    }

    /// The latest event and a counter of events so far.
    pub fn get(&self) -> (LiveEvent, u64) {
        self.state
            .lock()
            .map(|s| s.clone())
            .unwrap_or((LiveEvent::Failed("capture state lost".into()), 0))
    }

    /// Sets what wakes the viewer on an event.
    pub fn set_wake(&self, f: impl Fn() + Send + 'static) {
        if let Ok(mut w) = self.wake.lock() {
            *w = Some(Box::new(f));
        }
    }

    /// The line the viewer shows for the current phase.
    pub fn line(&self) -> String {
        match self.get().0 {
            LiveEvent::Opening => "opening the audio devices...".into(),
            LiveEvent::Countdown(n) => format!("starting in {n}..."),
            LiveEvent::Recording {
                t_s,
                total_s,
                swipe_elapsed_s,
                swipe_s,
                guide_cm,
            } => {
                let what = if swipe_elapsed_s < 0.0 {
                    "hold still at the start".to_string()
                } else if swipe_elapsed_s <= swipe_s {
                    format!("swipe: {guide_cm:4.1} cm")
                } else {
                    "stop: recording the last echoes".to_string()
                };
                format!("recording {t_s:4.1}/{total_s:.1} s  {what}")
            }
            LiveEvent::Done(p) => format!("recorded {}", p.display()),
            LiveEvent::Failed(e) => format!("error: {e}"),
        }
    }

    /// Fraction of the recording done, 0..1 (0 before it starts).
    pub fn fraction(&self) -> f32 {
        match self.get().0 {
            LiveEvent::Recording { t_s, total_s, .. } if total_s > 0.0 => {
                (t_s / total_s).clamp(0.0, 1.0) as f32
            }
            LiveEvent::Done(_) => 1.0,
            _ => 0.0,
        }
    }
}
