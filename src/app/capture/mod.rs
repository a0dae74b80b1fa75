//! The CLI side of live audio: the capture of `aim capture` and the recording that
//! `aim calibrate direct` makes. Calls `aim_audio`, and tells the person what is going on
//! (countdown, a progress bar with a swipe guide, what was written and measured) on stderr.
pub mod stream;

use crate::app::room::{choose_period, PeriodChoice};
use crate::cli::calibrate::TAIL_TARGET_DB;
use crate::cli::capture::{swipe_seconds, CaptureArgs, Period, DEFAULT_PERIOD_MS};
use aim_audio::capture::signal::InterruptGuard;
use aim_audio::capture::{Capture, CaptureConfig, CaptureReport, Progress};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use stream::process_outputs;

/// Draws the progress of a capture on stderr: a bar redrawn in place on a terminal, a line a
/// second otherwise (logs, CI).
struct ProgressLine {
    tty: bool,
    guide: bool,
    last: Option<Instant>,
    last_s: f64,
}

impl ProgressLine {
    fn new(guide: bool) -> Self {
        ProgressLine {
            tty: std::io::stderr().is_terminal(),
            guide,
            last: None,
            last_s: -1.0,
        }
    }

    fn draw(&mut self, p: &Progress) {
        let now = Instant::now();
        let fs = f64::from(p.sample_rate.max(1));
        let t = p.frames as f64 / fs;
        let total = p.total_frames as f64 / fs;
        let due = match self.last {
            None => true,
            Some(l) if self.tty => now.duration_since(l) >= Duration::from_millis(100),
            Some(_) => t - self.last_s >= 1.0 || p.frames >= p.total_frames,
        };
        if !due {
            return;
        }
        self.last = Some(now);
        self.last_s = t;
        let width = 30usize;
        let filled = ((t / total.max(1e-9)) * width as f64)
            .round()
            .clamp(0.0, width as f64) as usize;
        let bar: String = "#".repeat(filled) + &"-".repeat(width - filled);
        let what = if !self.guide {
            "recording, keep the space in front clear".to_string()
        } else if p.swipe_elapsed_s < 0.0 {
            "hold still at the start".to_string()
        } else if p.swipe_elapsed_s <= p.swipe_s {
            format!("swipe: {:4.1} of {:.0} cm", p.guide_cm(), p.swipe_cm())
        } else {
            "stop: recording the last echoes".to_string()
        };
        let line = format!("[{bar}] {t:4.1}/{total:.1} s  {what}");
        let mut e = std::io::stderr();
        if self.tty {
            let _ = write!(e, "\r{line:<80}");
        } else {
            let _ = writeln!(e, "{line}");
        }
        let _ = e.flush();
    }

    fn end(&self) {
        if self.tty && self.last.is_some() {
            eprintln!();
        }
    }
}

/// Counts down on stderr; false when interrupted meanwhile.
fn countdown(n: u32, stop: &AtomicBool) -> bool {
    for i in (1..=n).rev() {
        eprintln!("starting in {i}...");
        crate::app::viewer::live_countdown(i);
        for _ in 0..20 {
            if stop.load(Ordering::SeqCst) {
                return false;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    !stop.load(Ordering::SeqCst)
}

/// Prints what a capture wrote and measured.
fn summary(r: &CaptureReport) {
    let fs = f64::from(r.sample_rate);
    eprintln!(
        "wrote {} ({} frames, {:.2} s at {} Hz) and {}",
        r.wav.display(),
        r.frames_written,
        r.frames_written as f64 / fs,
        r.sample_rate,
        r.sidecar.display()
    );
    match &r.alignment {
        Some(a) => eprintln!(
            "direct path: {}/{} chirps, stream delay {:.1} samples ({:.2} ms), spacing error {} samples",
            a.chirps_found,
            r.chirps_planned,
            a.delay_samples,
            1e3 * a.delay_samples / fs,
            a.spacing_error_max
        ),
        None => eprintln!("direct path: not found"),
    }
    // An interrupted capture is short on purpose; only frames that arrived and were not kept count.
    let short = if r.interrupted {
        0
    } else {
        r.frames_requested.saturating_sub(r.frames_written)
    };
    let lost = short + r.frames_dropped;
    eprintln!(
        "xruns: {} input, {} output; frames lost: {}",
        r.xruns_input, r.xruns_output, lost
    );
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
}

/// Opens the devices (errors before any countdown), counts down, runs the capture with a progress
/// line, prints a summary. An interrupted capture keeps its WAV and sidecar and is an error.
fn run_live(cfg: CaptureConfig, count: u32, guide: bool) -> Result<CaptureReport, String> {
    run_live_tapped(cfg, count, guide, &mut |_| None).and_then(unless_interrupted)
}

/// [`run_live`], with `tap` asked (once the devices are open) for a channel that gets every block;
/// an interrupted capture is `Ok` here (its files were kept).
pub fn run_live_tapped(
    cfg: CaptureConfig,
    count: u32,
    guide: bool,
    tap: &mut dyn FnMut(&Capture) -> Option<std::sync::mpsc::Sender<Vec<f32>>>,
) -> Result<CaptureReport, String> {
    let cap = Capture::open(cfg).map_err(|e| e.0)?;
    // Ctrl-C stops the capture cleanly while the guard lives; afterwards it simply exits.
    let guard = InterruptGuard::new().map_err(|e| e.0)?;
    let stop = guard.flag();
    let (i, o) = cap.devices();
    eprintln!(
        "input {} ({}), output {} ({}), {} Hz, {} chirps over {:.1} s",
        i.id,
        i.name,
        o.id,
        o.name,
        cap.sample_rate(),
        cap.config().acquisition.n_chirps,
        cap.config().swipe_s()
    );
    if !countdown(count, stop) {
        return Err("interrupted before recording: nothing written".into());
    }
    if guide {
        eprintln!(
            "go: hold still for {:.1} s, then swipe {:.0} cm at an even pace while the bar runs",
            cap.config().lead_in_s,
            cap.config().acquisition.aperture_m * 100.0
        );
    }
    let mut line = ProgressLine::new(guide);
    let tx = tap(&cap);
    let r = cap.run_tapped(
        stop,
        &mut |p| {
            line.draw(p);
            crate::app::viewer::live_progress(p);
        },
        tx,
    );
    drop(guard);
    line.end();
    let r = r.map_err(|e| e.0)?;
    summary(&r);
    Ok(r)
}

/// An interrupted capture kept its WAV and sidecar, and is still an error (exit 1).
pub fn unless_interrupted(r: CaptureReport) -> Result<CaptureReport, String> {
    if r.interrupted {
        return Err(format!(
            "interrupted: kept {:.2} s of audio in {} (a valid WAV, sidecar written)",
            r.frames_written as f64 / f64::from(r.sample_rate),
            r.wav.display()
        ));
    }
    Ok(r)
}

/// The recording, its sidecar and `more` (the images of `--process`, the screenshot of `--view`)
/// may be written (crate::app::outputs: a folder that exists, not a folder, not an input such as the
/// `--devices` table, not the same file twice). The capture itself writes them atomically.
pub fn check_out(path: &Path, inputs: &[&Path], more: &[PathBuf]) -> Result<(), String> {
    let mut outs = crate::app::outputs::Outputs::new();
    for i in inputs {
        outs.input(i);
    }
    outs.plan(path)?;
    outs.plan(&aim_audio::sidecar::sidecar_path(path))?;
    more.iter().try_for_each(|m| outs.plan(m))
}

/// [`check_out`] for a recording: a device or FIFO is refused, as the capture writes a WAV it
/// seeks in and reads back (to align it) before renaming it into place.
pub fn check_recording(path: &Path, inputs: &[&Path], more: &[PathBuf]) -> Result<(), String> {
    if aim_audio::temp::is_special(path) {
        return Err(format!(
            "{}: not a regular file: a capture writes a WAV it reads back, name a file",
            path.display()
        ));
    }
    check_out(path, inputs, more)
}

fn config(
    out: &Path,
    seconds: f64,
    period_ms: f64,
    input: Option<&str>,
    output: Option<&str>,
) -> Result<CaptureConfig, String> {
    let mut c = CaptureConfig::new(out)
        .with_period(period_ms / 1e3)
        .and_then(|c| c.with_seconds(seconds))
        .map_err(|e| e.0)?;
    c.input = input.map(str::to_string);
    c.output = output.map(str::to_string);
    Ok(c)
}

/// `aim capture`: returns the WAV written (the caller images it when `--process` is given).
pub fn run_capture(a: &CaptureArgs) -> Result<PathBuf, String> {
    let c = capture_config(a)?;
    run_live(c, a.countdown, true).map(|r| r.wav)
}

/// The capture's configuration from the flags; with `--period-ms auto` the room check runs first
/// (after every flag is checked, before the countdown).
pub fn capture_config(a: &CaptureArgs) -> Result<CaptureConfig, String> {
    let inputs: Vec<&Path> = a.geometry.devices.iter().map(PathBuf::as_path).collect();
    let mut more = Vec::new();
    if a.process {
        more.extend(process_outputs(&a.output));
    }
    more.extend(a.screenshot.iter().cloned());
    check_recording(&a.output, &inputs, &more)?;
    if !(a.volume > 0.0 && a.volume <= 1.0) {
        return Err(format!("--volume must be in (0, 1] (got {})", a.volume));
    }
    if !(a.range_m.is_finite() && a.range_m > 0.0) {
        return Err(format!("--range-m must be positive (got {})", a.range_m));
    }
    if a.countdown > 60 {
        return Err(format!("--countdown is at most 60 s (got {})", a.countdown));
    }
    if !(256..=96_000).contains(&a.buffer_frames) {
        return Err(format!(
            "--buffer-frames must be in 256..=96000 (got {})",
            a.buffer_frames
        ));
    }
    let period_ms = match a.period_ms {
        Period::Ms(p) => p,
        Period::Auto => {
            // The swipe's length is checked before the room is: a bad --seconds costs no check.
            config(
                &a.output,
                swipe_seconds(a.seconds, DEFAULT_PERIOD_MS),
                DEFAULT_PERIOD_MS,
                None,
                None,
            )?;
            room_check(a)?
        }
    };
    let mut c = config(
        &a.output,
        swipe_seconds(a.seconds, period_ms),
        period_ms,
        a.input.as_deref(),
        a.output_device.as_deref(),
    )?;
    devices_and_geometry(a, &mut c)?;
    Ok(c)
}

/// The flags a capture and its room check share: devices' rate and buffer, level, range,
/// waveform, microphone offset, speaker.
fn devices_and_geometry(a: &CaptureArgs, c: &mut CaptureConfig) -> Result<(), String> {
    c.preferred_rate = a.rate;
    c.buffer_frames = a.buffer_frames;
    c.amplitude = a.volume;
    c.acquisition.range_m = a.range_m;
    c.acquisition.waveform = a.waveform;
    if let Some(off) = a.geometry.mic_offset()? {
        c.acquisition.mic_offset_m = off;
    }
    c.speaker = a.geometry.speaker.into();
    // Every input channel (or --mono's one), each mic's 3-D position from the --device preset.
    let mics = a.geometry.mics()?;
    c.channels = a.input_channels(mics.as_ref().map(|m| m.0.len()));
    (c.mics_m, c.orientation) = mics.map_or((None, None), |(m, o)| (Some(m), Some(o)));
    Ok(())
}

/// The room check's train: this many chirps at the default period, after this lead-in, then
/// this much of the room's decay (about a second in all; the decay after the last chirp is what
/// `aim calibrate room` measures, and 0.7 s holds 30 dB of a 0.8 s room's decay with the streams'
/// delay to spare).
const CHECK_CHIRPS: usize = 2;
const CHECK_LEAD_IN_S: f64 = 0.3;
const CHECK_TAIL_S: f64 = 0.7;

/// `--period-ms auto`: plays a short train through the capture's devices, measures the room's
/// decay after it (crate::app::room) and returns the shortest period that puts the earlier chirps'
/// tails [`TAIL_TARGET_DB`] under the echo region, ms. Its recording is a temporary, removed after.
fn room_check(a: &CaptureArgs) -> Result<f64, String> {
    let dest = a.output.with_file_name(format!(
        "{}-room-check.wav",
        a.output.file_stem().unwrap_or_default().to_string_lossy()
    ));
    let tmp = aim_audio::temp::temp_for(&dest);
    let mut c = config(
        &tmp,
        CHECK_CHIRPS as f64 * DEFAULT_PERIOD_MS / 1e3,
        DEFAULT_PERIOD_MS,
        a.input.as_deref(),
        a.output_device.as_deref(),
    )?;
    devices_and_geometry(a, &mut c)?;
    c.lead_in_s = CHECK_LEAD_IN_S;
    c.tail_s = CHECK_TAIL_S;
    c.source = "room-check".into();
    eprintln!(
        "room check: {CHECK_CHIRPS} chirps and {CHECK_TAIL_S:.1} s of the room's decay; keep the space in front clear"
    );
    let side = aim_audio::sidecar::sidecar_path(&tmp);
    let measured = record_check(c, &tmp);
    let _ = std::fs::remove_file(&tmp);
    let _ = std::fs::remove_file(&side);
    let (est, period_s) = measured?;
    let rt = est
        .rt60_s
        .map_or("not measurable".into(), |t| format!("{t:.2} s"));
    let tail = est
        .tail_db
        .map_or("not measurable".into(), |l| format!("{l:+.1} dB"));
    let said = format!("reverberation time {rt}, tail one period later {tail}");
    let p = match choose_period(&est, period_s, TAIL_TARGET_DB) {
        PeriodChoice::Keep => {
            eprintln!("room check: {said}: keeping {DEFAULT_PERIOD_MS:.0} ms");
            period_s
        }
        PeriodChoice::Noise => {
            eprintln!("room check: {said}, but nothing decays (the recording's noise, which no period lowers): keeping {DEFAULT_PERIOD_MS:.0} ms");
            period_s
        }
        PeriodChoice::Longer(p) => {
            eprintln!(
                "room check: {said}: a period of {:.0} ms puts it {:.0} dB under",
                p * 1e3,
                -TAIL_TARGET_DB
            );
            p
        }
        PeriodChoice::Unreachable => {
            return Err(format!(
                "room check: {said}: no period up to 1 s puts the tail {:.0} dB under; image in a drier space or give --period-ms",
                -TAIL_TARGET_DB
            ))
        }
    };
    // Whole ms (the periods are multiples of 50 ms; the sidecar then holds 0.15, not 0.15000000000000002).
    Ok((p * 1e3).round())
}

/// Records the room check to `tmp` and measures it: the estimate and the period it was made at.
fn record_check(
    c: CaptureConfig,
    tmp: &Path,
) -> Result<(aim_dsp::cancel::tails::RoomEstimate, f64), String> {
    let cap = Capture::open(c).map_err(|e| e.0)?;
    let guard = InterruptGuard::new().map_err(|e| e.0)?;
    let r = cap.run(guard.flag(), &mut |_| {}).map_err(|e| e.0)?;
    drop(guard);
    if r.interrupted {
        return Err("interrupted during the room check: nothing written".into());
    }
    let d = aim_audio::decode::read_audio(tmp).map_err(|e| format!("room check: {e}"))?;
    let x = d
        .wav
        .channel(0)
        .map_err(|e| format!("room check: {e}"))?
        .to_vec();
    let side = aim_audio::sidecar::Sidecar::load_for(tmp)
        .map_err(|e| format!("room check: {e}"))?
        .ok_or("room check: the capture wrote no sidecar")?;
    let mut acq = side.acquisition;
    acq.sample_rate = f64::from(d.wav.sample_rate);
    let (_, est) = crate::app::room::estimate(&x, &acq).map_err(|e| format!("room check: {e}"))?;
    Ok((est, acq.period_s))
}

/// A clean-space recording of the direct path (speaker to mic, nothing in front) for
/// `aim calibrate direct`: the same machinery as a capture, sidecar source "calibrate-direct".
pub fn record_direct(
    out: &Path,
    seconds: f64,
    input: Option<&str>,
    output: Option<&str>,
    geometry: &crate::cli::geometry::GeometryArgs,
) -> Result<PathBuf, String> {
    let inputs: Vec<&Path> = geometry.devices.iter().map(PathBuf::as_path).collect();
    check_recording(out, &inputs, &[])?;
    let mut c = config(out, seconds, DEFAULT_PERIOD_MS, input, output)?;
    if let Some(off) = geometry.mic_offset()? {
        c.acquisition.mic_offset_m = off;
    }
    c.speaker = geometry.speaker.into();
    c.source = "calibrate-direct".into();
    eprintln!("recording the direct path: keep the device still with nothing within a metre in front of it");
    run_live(c, 0, false).map(|r| r.wav)
}
