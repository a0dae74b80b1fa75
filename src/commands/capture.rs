//! `aim capture`: play the chirps and record while the person swipes; with `--process` the
//! image is formed while recording, with `--view` the viewer follows the capture.
use crate::app::capture::{capture_config, run_capture, run_live_tapped, unless_interrupted};
#[cfg(feature = "viewer")]
use crate::app::viewer::{settings_of, CliBackend};
use crate::cli::capture::CaptureArgs;
#[cfg(feature = "viewer")]
use crate::cli::process::ProcessArgs;
#[cfg(feature = "viewer")]
use aim_view::{LiveEvent, Options};
use std::path::PathBuf;
#[cfg(feature = "viewer")]
use std::sync::Arc;

/// `aim capture`: with --view the viewer follows, with --process the image is formed while
/// recording, else the WAV and its sidecar.
pub fn run(a: &CaptureArgs) -> Result<(), String> {
    if a.view {
        // The command line's own mistakes first, whatever the build: a user told "built without
        // the viewer" would rebuild only to be told the screenshot names the sidecar.
        check_view(a)?;
        return run_view(a);
    }
    if a.process {
        return run_process(a);
    }
    run_capture(a).map(|_| ())
}

/// `aim capture --view`'s outputs (the recording, its sidecar and the screenshot) alias-checked
/// before anything starts.
fn check_view(a: &CaptureArgs) -> Result<(), String> {
    let inputs: Vec<&std::path::Path> = a.geometry.devices.iter().map(|p| p.as_path()).collect();
    let shot: Vec<PathBuf> = a.screenshot.iter().cloned().collect();
    crate::app::capture::check_recording(&a.output, &inputs, &shot)
}

/// `aim capture --view` on a build without the viewer (its outputs checked by [`check_view`]).
#[cfg(not(feature = "viewer"))]
fn run_view(_a: &CaptureArgs) -> Result<(), String> {
    Err(crate::app::viewer::NO_VIEWER.into())
}

/// `aim capture --process`: images each period as it is recorded (src/app/capture/stream.rs) and
/// writes the PNG, npy and report the moment the swipe's rows are in; prints how long after the
/// last chirp's period the image was written.
fn run_process(a: &CaptureArgs) -> Result<(), String> {
    let c = capture_config(a)?;
    let wav = c.output_path.clone();
    // The plan's refusal (a flag the limits refuse) before any device opens, at the rate the
    // devices are asked for first; the stream plans again at the rate they give.
    let fs = f64::from(
        a.rate
            .unwrap_or(aim_audio::capture::devices::STANDARD_RATES[0]),
    );
    crate::app::capture::stream::plan(&c.acquisition, fs, (c.total_s() * fs) as usize, &wav)?;
    let mut worker = None;
    let r = run_live_tapped(c, a.countdown, true, &mut |cap| {
        let fs = f64::from(cap.sample_rate());
        let frames = cap.total_frames() as usize;
        match crate::app::capture::stream::spawn(
            &cap.config().acquisition,
            fs,
            frames,
            &wav,
            cap.shared(),
        ) {
            Ok((tx, h)) => {
                worker = Some(Ok(h));
                Some(tx)
            }
            Err(e) => {
                worker = Some(Err(e));
                None
            }
        }
    });
    let streamed = worker.map(|w| {
        w.and_then(|h| {
            h.join()
                .unwrap_or_else(|_| Err("the stream thread panicked".into()))
        })
    });
    // The images were written to temporaries; they go into place only with a recording kept
    // (a failed capture drops them, a Ctrl-C keeps the partial swipe's image with its WAV).
    let r = r?;
    if r.frames_lost_input > 0 {
        // The device's losses are located from the timestamps when the capture ends, after the
        // rows were imaged without them: that image is not kept (the temporaries are dropped).
        return Err(format!(
            "the input lost {} frames while recording (see the warning in {}'s sidecar): the \
             recording is kept, repaired with silence where they were, but the image formed \
             while recording is not; image it with `aim process {}`",
            r.frames_lost_input,
            wav.display(),
            wav.display()
        ));
    }
    if !r.off_slot.is_empty() {
        // The direct path finds the late chirps when the capture ends, after the rows were
        // imaged at their nominal times: that image is not kept; `aim process` drops them.
        return Err(format!(
            "{} chirps were played off their slots (see the warning in {}'s sidecar): the \
             recording is kept with them listed (extra.off_slot), but the image formed while \
             recording is not; image it with `aim process {}`, which drops them",
            r.off_slot.len(),
            wav.display(),
            wav.display()
        ));
    }
    let streamed = match streamed {
        Some(Ok((s, outs))) => outs.commit().map(|_| s).map(Some),
        Some(Err(e)) => Err(e),
        None => Ok(None),
    };
    let r = unless_interrupted(r);
    let s = match streamed {
        Ok(Some(s)) => s,
        // An interruption is the more useful message; imaging a cut swipe may fail.
        // `aim process`'s line on the same recording (its refusal, its chain's error), and
        // what was kept.
        Err(e) => {
            return r.and(Err(format!(
                "{e}; {} and its sidecar kept, no image written",
                wav.display()
            )))
        }
        Ok(None) => return r.and(Err("the capture did not start".into())),
    };
    // The chain's warnings on stderr, as `aim process` says them (before, only in the report).
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    let names: Vec<String> = s.wrote.iter().map(|p| p.display().to_string()).collect();
    eprintln!(
        "image written {:.1} ms after the last chirp's period ended ({:.1} ms after the block of {} frames that completed it; formed at {:.1} ms, checked on the room's tail {:.0} ms after the rows); wrote {}",
        s.after_train_end_ms,
        s.after_last_block_ms,
        s.last_block_frames,
        s.formed_after_train_end_ms,
        s.room_wait_ms,
        names.join(", ")
    );
    if let Some(line) = &s.outline {
        eprintln!("{line}");
    }
    r.map(|_| ())
}

/// `aim capture --view`: the capture in a thread, the viewer following it, then the image.
#[cfg(feature = "viewer")]
fn run_view(a: &CaptureArgs) -> Result<(), String> {
    let status = crate::app::viewer::live_status();
    let cap = a.clone();
    let st = status.clone();
    std::thread::spawn(move || {
        st.publish(match crate::app::capture::run_capture(&cap) {
            Ok(wav) => LiveEvent::Done(wav),
            Err(e) => LiveEvent::Failed(e),
        })
    });
    let base = ProcessArgs::defaults(a.output.clone());
    let mut opts = Options::new(settings_of(&base));
    opts.live = Some(status);
    let backend = Arc::new(CliBackend::default());
    match &a.screenshot {
        Some(out) => {
            let mut outs = crate::app::outputs::Outputs::new();
            outs.plan(out)?;
            outs.write(out, |t| {
                aim_view::screenshot(backend, opts, t, false).map(|_| ())
            })?;
            outs.commit()?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        None => aim_view::run_window(backend, opts),
    }
}
