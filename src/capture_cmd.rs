//! The CLI side of live audio: `aim capture`, `aim devices`, `aim chirp`, and the recording that
//! `aim calibrate direct` makes. Parses, calls `aim_audio`, and tells the person what is going on
//! (countdown, a progress bar with a swipe guide, what was written and measured) on stderr.
use aim_audio::capture::devices::{format_listing, list_devices};
use aim_audio::capture::signal::InterruptGuard;
use aim_audio::capture::{transmit_signal, Capture, CaptureConfig, CaptureReport, Progress};
use aim_audio::{write_wav, SampleFormat, Sidecar, Wav};
use aim_dsp::chirp::Waveform;
use aim_dsp::geometry::Acquisition;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The chirp period of `aim capture` and `aim chirp`, ms (the paper's).
const DEFAULT_PERIOD_MS: f64 = 100.0;

/// Chirps in a swipe when `--seconds` is not given (the paper's 50 over 25 cm).
const DEFAULT_CHIRPS: f64 = 50.0;

/// `--seconds` as given, else [`DEFAULT_CHIRPS`] periods.
fn swipe_seconds(seconds: Option<f64>, period_ms: f64) -> f64 {
    seconds.unwrap_or(DEFAULT_CHIRPS * period_ms / 1e3)
}

/// `aim capture`: play the chirps, record the echoes, write a WAV and its sidecar.
#[derive(clap::Args, Debug, Clone)]
pub struct CaptureArgs {
    /// The WAV to write (its sidecar goes beside it, same name with .json).
    #[arg(short = 'o', long = "output", value_name = "WAV")]
    pub output: PathBuf,
    /// Length of the swipe in seconds [default: 50 chirps: 5 s at the default period, 25 cm].
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Time between chirps, ms. Longer lets a reverberant room's echoes die out between chirps
    /// (`aim calibrate room` recommends one; docs/room.md); the hand then swipes slower, 5 mm a chirp.
    #[arg(long, default_value_t = DEFAULT_PERIOD_MS, value_name = "MS")]
    pub period_ms: f64,
    /// Input (microphone) device: an id or part of a name from `aim devices`; default device if absent.
    #[arg(long = "input", value_name = "ID")]
    pub input: Option<String>,
    /// Output (speaker) device: an id or part of a name from `aim devices`; default device if absent.
    #[arg(long = "output-device", value_name = "ID")]
    pub output_device: Option<String>,
    /// Seconds of countdown before the chirps start.
    #[arg(long, default_value_t = 3)]
    pub countdown: u32,
    /// Image the swipe while recording (sync, cancellation, dechirp per period) and write the PNG,
    /// npy and report beside the WAV the moment its last chirp's rows are in.
    #[arg(long)]
    pub process: bool,
    /// Sample rate to try first, Hz (default: 48000, then 44100).
    #[arg(long, value_name = "HZ")]
    pub rate: Option<u32>,
    /// Frames per audio callback requested from the devices (about 4800 holds under load).
    #[arg(long, default_value_t = 4800, value_name = "FRAMES")]
    pub buffer_frames: u32,
    /// Peak level of the played chirps, 0 to 1 of full scale.
    #[arg(long, default_value_t = 0.5)]
    pub volume: f64,
    /// Distance to the object's centre, m (written to the sidecar for `aim process`).
    #[arg(long, default_value_t = 0.40, value_name = "M")]
    pub range_m: f64,
    #[command(flatten)]
    pub geometry: crate::geometry_args::GeometryArgs,
    /// Sweep schedule: up (every chirp 10 to 22 kHz, the default), down, updown (alternating) or
    /// coded (up, signs by a maximal-length code); docs/room.md measures them in reverberant
    /// rooms. Written to the sidecar.
    #[arg(long, default_value = "up", value_parser = parse_waveform)]
    pub waveform: Waveform,
    /// Follow the capture in the viewer (countdown, progress) and show the image when it ends.
    #[arg(long)]
    pub view: bool,
    /// With --view: no window; once the trace is imaged, render the viewer offscreen to this PNG.
    #[arg(long, value_name = "PNG", requires = "view")]
    pub screenshot: Option<PathBuf>,
}

/// `aim devices`: list audio hosts and devices with the rates they support.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct DevicesArgs {}

/// `aim chirp`: write the chirp train as a 16-bit WAV, so any phone player can play it.
#[derive(clap::Args, Debug, Clone)]
pub struct ChirpArgs {
    /// The WAV to write (its sidecar goes beside it).
    #[arg(short = 'o', long = "output", value_name = "WAV")]
    pub output: PathBuf,
    /// Length of the swipe in seconds [default: 50 chirps: 5 s at the default period].
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Time between chirps, ms (as `aim capture --period-ms`; written to the sidecar).
    #[arg(long, default_value_t = DEFAULT_PERIOD_MS, value_name = "MS")]
    pub period_ms: f64,
    /// Sample rate of the file, Hz.
    #[arg(long, default_value_t = 48_000, value_name = "HZ")]
    pub rate: u32,
    /// Silence before the first chirp, s (time to start the recorder and the swipe).
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    pub lead_in: f64,
    /// Peak level of the chirps, 0 to 1 of full scale.
    #[arg(long, default_value_t = 0.5)]
    pub volume: f64,
    /// The geometry of the device that will play and record (written to the sidecar).
    #[command(flatten)]
    pub geometry: crate::geometry_args::GeometryArgs,
    /// Sweep schedule: up (the default), down, updown (alternating) or coded (up, signs by a
    /// maximal-length code). Written to the sidecar,
    /// so `aim process` of a recording of the file needs that sidecar (or `--waveform`).
    #[arg(long, default_value = "up", value_parser = parse_waveform)]
    pub waveform: Waveform,
}

/// `--waveform`'s parser: a name of [`Waveform::name`].
pub fn parse_waveform(s: &str) -> Result<Waveform, String> {
    Waveform::parse(s).map_err(|e| e.to_string())
}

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
        crate::view_cmd::live_countdown(i);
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
fn run_live_tapped(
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
            crate::view_cmd::live_progress(p);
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
fn unless_interrupted(r: CaptureReport) -> Result<CaptureReport, String> {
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
/// may be written (crate::outputs: a folder that exists, not a folder, not an input such as the
/// `--devices` table, not the same file twice). The capture itself writes them atomically.
pub fn check_out(path: &Path, inputs: &[&Path], more: &[PathBuf]) -> Result<(), String> {
    let mut outs = crate::outputs::Outputs::new();
    for i in inputs {
        outs.input(i);
    }
    outs.plan(path)?;
    outs.plan(&aim_audio::sidecar::sidecar_path(path))?;
    more.iter().try_for_each(|m| outs.plan(m))
}

/// The files `aim capture --process` writes beside the WAV: image, npy, report.
pub fn process_outputs(wav: &Path) -> Vec<PathBuf> {
    vec![
        wav.with_extension("png"),
        wav.with_extension("npy"),
        wav.with_extension("report.json"),
    ]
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

/// `aim capture --process`: images each period as it is recorded (src/capture_process.rs) and
/// writes the PNG, npy and report the moment the swipe's rows are in; prints how long after the
/// last chirp's period the image was written.
pub fn run_capture_process(a: &CaptureArgs) -> Result<(), String> {
    let c = capture_config(a)?;
    let wav = c.output_path.clone();
    let mut worker = None;
    let r = run_live_tapped(c, a.countdown, true, &mut |cap| {
        let fs = f64::from(cap.sample_rate());
        let (tx, h) = crate::capture_process::spawn(&cap.config().acquisition, fs, &wav);
        worker = Some(h);
        Some(tx)
    });
    let streamed = worker.map(|h| {
        h.join()
            .unwrap_or_else(|_| Err("the stream thread panicked".into()))
    });
    // The images were written to temporaries; they go into place only with a recording kept
    // (a failed capture drops them, a Ctrl-C keeps the partial swipe's image with its WAV).
    let r = r?;
    let streamed = match streamed {
        Some(Ok((s, outs))) => outs.commit().map(|_| s).map(Some),
        Some(Err(e)) => Err(e),
        None => Ok(None),
    };
    let r = unless_interrupted(r);
    let s = match streamed {
        Ok(Some(s)) => s,
        // An interruption is the more useful message; imaging a cut swipe may fail.
        Err(e) => {
            return r.and(Err(format!(
                "{}: streamed imaging failed: {e}",
                wav.display()
            )))
        }
        Ok(None) => return r.and(Err("the capture did not start".into())),
    };
    let names: Vec<String> = s.wrote.iter().map(|p| p.display().to_string()).collect();
    eprintln!(
        "image written {:.1} ms after the last chirp's period ended ({:.1} ms after the block of {} frames that completed it); wrote {}",
        s.after_train_end_ms,
        s.after_last_block_ms,
        s.last_block_frames,
        names.join(", ")
    );
    r.map(|_| ())
}

/// The capture's configuration from the flags.
fn capture_config(a: &CaptureArgs) -> Result<CaptureConfig, String> {
    let inputs: Vec<&Path> = a.geometry.devices.iter().map(PathBuf::as_path).collect();
    let mut more = Vec::new();
    if a.process {
        more.extend(process_outputs(&a.output));
    }
    more.extend(a.screenshot.iter().cloned());
    check_out(&a.output, &inputs, &more)?;
    let mut c = config(
        &a.output,
        swipe_seconds(a.seconds, a.period_ms),
        a.period_ms,
        a.input.as_deref(),
        a.output_device.as_deref(),
    )?;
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
    c.preferred_rate = a.rate;
    c.buffer_frames = a.buffer_frames;
    c.amplitude = a.volume;
    c.acquisition.range_m = a.range_m;
    c.acquisition.waveform = a.waveform;
    if let Some(off) = a.geometry.mic_offset()? {
        c.acquisition.mic_offset_m = off;
    }
    c.speaker = a.geometry.speaker.into();
    Ok(c)
}

/// A clean-space recording of the direct path (speaker to mic, nothing in front) for
/// `aim calibrate direct`: the same machinery as a capture, sidecar source "calibrate-direct".
pub fn record_direct(
    out: &Path,
    seconds: f64,
    input: Option<&str>,
    output: Option<&str>,
    geometry: &crate::geometry_args::GeometryArgs,
) -> Result<PathBuf, String> {
    let inputs: Vec<&Path> = geometry.devices.iter().map(PathBuf::as_path).collect();
    check_out(out, &inputs, &[])?;
    let mut c = config(out, seconds, DEFAULT_PERIOD_MS, input, output)?;
    if let Some(off) = geometry.mic_offset()? {
        c.acquisition.mic_offset_m = off;
    }
    c.speaker = geometry.speaker.into();
    c.source = "calibrate-direct".into();
    eprintln!("recording the direct path: keep the device still with nothing within a metre in front of it");
    run_live(c, 0, false).map(|r| r.wav)
}

/// `aim devices`.
pub fn run_devices(_a: &DevicesArgs) -> Result<(), String> {
    let hosts = list_devices();
    print!("{}", format_listing(&hosts));
    if hosts.iter().all(|h| h.devices.is_empty()) {
        eprintln!("no audio devices found: is a sound server running, or a sound card present?");
    }
    Ok(())
}

/// `aim chirp`: writes the train (16-bit, `lead_in` of silence first and 0.5 s after) and a sidecar.
pub fn run_chirp(a: &ChirpArgs) -> Result<PathBuf, String> {
    let inputs: Vec<&Path> = a.geometry.devices.iter().map(PathBuf::as_path).collect();
    check_out(&a.output, &inputs, &[])?;
    if !(a.volume > 0.0 && a.volume <= 1.0) {
        return Err(format!("--volume must be in (0, 1] (got {})", a.volume));
    }
    if !(a.lead_in.is_finite() && (0.0..=60.0).contains(&a.lead_in)) {
        return Err(format!(
            "--lead-in must be in [0, 60] s (got {})",
            a.lead_in
        ));
    }
    let mut c = CaptureConfig::new(&a.output)
        .with_period(a.period_ms / 1e3)
        .and_then(|c| c.with_seconds(swipe_seconds(a.seconds, a.period_ms)))
        .map_err(|e| e.0)?;
    c.acquisition.waveform = a.waveform;
    let fs = f64::from(a.rate);
    c.acquisition
        .chirp
        .validate(fs)
        .map_err(|e| format!("--rate {}: {e}", a.rate))?;
    let mut s = transmit_signal(&c.acquisition, fs, a.lead_in, a.volume);
    s.resize(s.len() + (0.5 * fs) as usize, 0.0);
    let n = s.len();
    let mut outs = crate::outputs::Outputs::new();
    let sp = aim_audio::sidecar::sidecar_path(&a.output);
    outs.plan_all([a.output.as_path(), sp.as_path()])?;
    let train = Wav {
        sample_rate: a.rate,
        channels: vec![s],
    };
    outs.write(&a.output, |t| write_wav(t, &train, SampleFormat::Int16))?;
    let acq = Acquisition {
        sample_rate: fs,
        start_s: Some(a.lead_in),
        mic_offset_m: a.geometry.mic_offset()?.unwrap_or([0.0, 0.0]),
        ..c.acquisition.clone()
    };
    let mut extra = serde_json::Map::new();
    extra.insert("lead_in_s".into(), serde_json::json!(a.lead_in));
    extra.insert("amplitude".into(), serde_json::json!(a.volume));
    extra.insert(
        "note".into(),
        serde_json::json!("the transmitted train; start_s is the first chirp's time in this file, not in a recording of it"),
    );
    let side = Sidecar {
        acquisition: acq,
        source: "chirp".into(),
        truth: None,
        extra,
    };
    outs.write(&sp, |t| side.save(t))?;
    outs.commit()?;
    eprintln!(
        "wrote {} ({} chirps ({}) over {:.1} s, {:.2} s in all at {} Hz, 16-bit) and {}",
        a.output.display(),
        c.acquisition.n_chirps,
        a.waveform.name(),
        c.swipe_s(),
        n as f64 / fs,
        a.rate,
        sp.display()
    );
    eprintln!(
        "play it on the phone while recording, swipe as it plays, then `aim process` the recording"
    );
    Ok(a.output.clone())
}
