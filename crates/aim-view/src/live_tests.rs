//! The live view (`aim capture --view`) driven by a fake capture: the countdown, the progress
//! and the swipe guide on screen, nothing imaged while recording, the image as soon as the
//! recording ends; a failed capture is its one error line. Also: a superseded run in the UI.
use crate::app::Options;
use crate::headless::{harness, run_until_complete, Lazy};
use crate::live::{LiveEvent, LiveStatus};
use crate::worker::tests::{flat, job, wait_for, Slow};
use eframe::egui::accesskit::Role;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(60);

fn live_harness(b: Arc<Slow>) -> (Harness<'static, Lazy>, Arc<LiveStatus>) {
    let live = Arc::new(LiveStatus::default());
    let mut o = Options::new(job("3x3").with_trace(""));
    o.size = [900.0, 600.0];
    o.live = Some(live.clone());
    o.stable = true;
    (harness(b, o).expect("an offscreen wgpu adapter"), live)
}

fn progress(h: &Harness<'_, Lazy>) -> f64 {
    h.get_by_role(Role::ProgressIndicator)
        .accesskit_node()
        .numeric_value()
        .expect("the progress bar's value")
}

/// Some label on screen contains `text` (the status bar and the empty image panel both show the
/// live line).
fn shows(h: &Harness<'_, Lazy>, text: &str) {
    assert!(
        h.query_all_by_label_contains(text).count() > 0,
        "nothing on screen says '{text}'"
    );
}

fn recording(t_s: f64, swipe_elapsed_s: f64) -> LiveEvent {
    LiveEvent::Recording {
        t_s,
        total_s: 6.0,
        swipe_elapsed_s,
        swipe_s: 5.0,
        guide_cm: swipe_elapsed_s.clamp(0.0, 5.0) * 5.0,
    }
}

#[test]
fn live_view_shows_countdown_progress_then_the_image() {
    let b = Slow::new(5, true);
    let (mut h, live) = live_harness(b.clone());
    h.run_steps(2);
    shows(&h, "opening the audio devices");
    live.publish(LiveEvent::Countdown(3));
    h.run_steps(2);
    shows(&h, "starting in 3...");
    assert_eq!(progress(&h), 0.0);
    live.publish(LiveEvent::Countdown(1));
    h.run_steps(2);
    shows(&h, "starting in 1...");
    live.publish(recording(0.3, -0.2));
    h.run_steps(2);
    shows(&h, "recording  0.3/6.0 s  hold still at the start");
    live.publish(recording(1.5, 1.0));
    h.run_steps(2);
    shows(&h, "recording  1.5/6.0 s  swipe:  5.0 cm");
    // 1.5 of 6 s: the bar at 25 % (egui reports whole percent).
    assert_eq!(progress(&h), 25.0);
    live.publish(recording(4.5, 5.2));
    h.run_steps(2);
    shows(&h, "stop: recording the last echoes");
    assert_eq!(progress(&h), 75.0);
    // Nothing is imaged while the capture runs.
    assert!(b.log().is_empty(), "{:?}", b.log());
    assert_eq!(h.state_mut().app().a.results, 0);
    assert!(!h.state_mut().app().complete());

    let wav = PathBuf::from("captured.wav");
    live.publish(LiveEvent::Done(wav.clone()));
    run_until_complete(&mut h, WAIT).unwrap();
    let app = h.state_mut().app();
    assert_eq!(app.a.settings.trace, wav);
    assert_eq!(app.a.results, 1);
    assert_eq!(app.a.image().expect("the image").data, flat(1.0).data);
    assert_eq!(b.log(), ["start 3x3", "end 3x3"]);
    // The bar is gone, the status says it imaged.
    assert!(h.query_by_role(Role::ProgressIndicator).is_none());
    shows(&h, "imaged");
}

#[test]
fn failed_capture_is_one_error_line_and_complete() {
    let b = Slow::new(5, true);
    let (mut h, live) = live_harness(b.clone());
    live.publish(LiveEvent::Countdown(2));
    h.run_steps(2);
    live.publish(LiveEvent::Failed("no input device matches 'usb'".into()));
    h.run_steps(2);
    shows(&h, "error: no input device matches 'usb'");
    let app = h.state_mut().app();
    assert!(app.complete(), "a failed capture must end a headless run");
    assert_eq!(
        app.live_failure().as_deref(),
        Some("no input device matches 'usb'")
    );
    assert!(b.log().is_empty());
}

#[test]
fn ui_shows_the_newest_settings_result_after_quick_changes() {
    // The pipeline as it is today: a run cannot be interrupted.
    let b = Slow::new(50, false);
    b.gate.store(false, Ordering::SeqCst);
    let mut o = Options::new(job("1"));
    o.size = [900.0, 600.0];
    o.stable = true;
    let mut h = harness(b.clone(), o).unwrap();
    wait_for("run 1 starts", || b.log().contains(&"start 1".into()));
    for n in ["2", "3", "4"] {
        h.state_mut().app().a.settings.looks = n.into();
        h.step();
    }
    b.gate.store(true, Ordering::SeqCst);
    run_until_complete(&mut h, WAIT).unwrap();
    let app = h.state_mut().app();
    assert_eq!(app.a.results, 1, "run 1's stale result reached the screen");
    assert_eq!(app.a.image().unwrap().data, flat(4.0).data);
    assert_eq!(b.log(), ["start 1", "end 1", "start 4", "end 4"]);
}
