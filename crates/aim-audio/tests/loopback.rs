//! Live capture through a real sound server: cpal's ALSA `default` device plays into a PulseAudio
//! null sink and records its monitor (`.ci/pulse-setup.sh` starts it). No mocks.
//!
//! Without a reachable server these tests print "skipped: no sound server" and pass, unless
//! `AIM_REQUIRE_LOOPBACK=1` is set (CI), in which case they fail. The error-path tests (no server,
//! no such device) need no server and always run.
//!
//! Linux only: they drive PulseAudio's null sink through ALSA, `PULSE_SERVER` and SIGINT. Under
//! Wine, cpal's WASAPI reaches the same server through winepulse, but none of that setup applies.
#![cfg(target_os = "linux")]
use aim_audio::capture::{Capture, CaptureConfig, CaptureReport};
use aim_audio::{read_wav, Sidecar};
use aim_dsp::chirp::Chirp;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Captures share one null sink: run them one at a time.
static SINK: Mutex<()> = Mutex::new(());

const BIN: &str = env!("CARGO_BIN_EXE_aim-loopback");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aim-loopback-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// True when a loopback capture can be opened; panics instead when AIM_REQUIRE_LOOPBACK=1.
fn server_or_skip() -> bool {
    match Capture::open(CaptureConfig::new(tmp("probe.wav"))) {
        Ok(_) => true,
        Err(e) => {
            if std::env::var("AIM_REQUIRE_LOOPBACK").is_ok_and(|v| v == "1") {
                panic!("AIM_REQUIRE_LOOPBACK=1 but no loopback capture can be opened: {e}");
            }
            eprintln!("skipped: no sound server ({e})");
            false
        }
    }
}

fn run(cfg: CaptureConfig, stop: &AtomicBool) -> CaptureReport {
    Capture::open(cfg)
        .and_then(|c| c.run(stop, &mut |_| {}))
        .unwrap_or_else(|e| panic!("capture failed: {e}"))
}

/// Normalised correlation of the recording with the chirp starting at sample `pos` (fractional:
/// the chirp is evaluated analytically at the delayed times), computed directly (independent of
/// the FFT correlation the capture uses).
fn ncc_at(rec: &[f64], chirp: &Chirp, fs: f64, pos: f64) -> f64 {
    let lag = pos.floor() as usize;
    let delta = pos - lag as f64;
    let n = chirp.len_samples(fs);
    let (mut dot, mut e1, mut e2) = (0.0, 0.0, 0.0);
    for (i, v) in rec[lag..lag + n].iter().enumerate() {
        let t = chirp.value((i as f64 - delta) / fs);
        dot += v * t;
        e1 += v * v;
        e2 += t * t;
    }
    dot / (e1 * e2).sqrt().max(1e-300)
}

/// Every check a complete capture must pass, from the report, the WAV and the sidecar.
/// `ncc` is the least normalised correlation accepted, taken at the sub-sample position: 0.99 at
/// 48 kHz (the sink's own rate); at 44.1 kHz PulseAudio resamples to the 48 kHz sink and back, and
/// its low-pass eats the top of a chirp that reaches 22 kHz, 50 Hz under Nyquist (measured 0.85 to
/// 0.88 over ten captures). At the integer lag it would swing from 0.5 to 0.86 with the
/// fraction of a sample the stream delay happens to have, which once failed a 0.5 bar.
fn check_complete(r: &CaptureReport, n: usize, rate: u32, ncc: f64) {
    assert_eq!(r.sample_rate, rate);
    assert!(!r.interrupted);
    assert_eq!(
        r.frames_written, r.frames_requested,
        "frames written must equal frames requested"
    );
    assert_eq!(r.frames_dropped, 0, "frames dropped by the writer");
    assert_eq!(
        (r.xruns_input, r.xruns_output),
        (0, 0),
        "xruns: samples lost or repeated"
    );
    let a = r.alignment.as_ref().expect("direct path found");
    assert_eq!(a.chirps_found, n, "every chirp present: {:?}", a.indices);
    assert_eq!(a.indices, (0..n).collect::<Vec<_>>());
    assert!(
        a.spacing_error_max <= 1.0,
        "chirp spacing off by {} samples",
        a.spacing_error_max
    );
    assert!(a.ncc_min > ncc, "direct path correlation {}", a.ncc_min);
    // The stream delay: positive (output starts after input) and below the 1 s tail.
    let fs = f64::from(rate);
    assert!(
        a.delay_samples > 0.0 && a.delay_samples < fs,
        "delay {}",
        a.delay_samples
    );

    // The WAV on disk holds exactly the requested frames, and the chirps sit where the sidecar
    // says: start_s + n * period, checked by direct correlation at those lags.
    let wav = read_wav(&r.wav).unwrap();
    assert_eq!(wav.sample_rate, rate);
    assert_eq!(wav.frames() as u64, r.frames_requested);
    let side = Sidecar::load_for(&r.wav).unwrap().expect("sidecar written");
    assert_eq!(side.source, "capture");
    assert_eq!(side.acquisition.sample_rate, fs);
    assert_eq!(side.acquisition.n_chirps, n);
    let start = side.acquisition.start_s.expect("start_s measured");
    let rec = wav.channel(0).unwrap();
    let ch = Chirp::default();
    let period = side.acquisition.period_s * fs;
    for k in 0..n {
        let pos = start * fs + k as f64 * period;
        let c = ncc_at(rec, &ch, fs, pos);
        assert!(c > ncc, "chirp {k} at sample {pos:.2}: correlation {c}");
        // And it is the peak: a sample either side correlates less.
        assert!(ncc_at(rec, &ch, fs, pos - 1.0) < c && ncc_at(rec, &ch, fs, pos + 1.0) < c);
    }
    let ex = &side.extra;
    assert_eq!(ex["interrupted"], false);
    assert_eq!(ex["frames_written"], r.frames_written);
    assert_eq!(ex["stream_delay"]["samples"], a.delay_samples);
    assert!(ex["devices"]["input"]["id"].is_string());
    assert_eq!(ex["xruns"]["input"], 0);
}

#[test]
fn loopback_48k_every_chirp_exact_spacing_delay_found_no_frame_lost() {
    let _g = SINK.lock().unwrap_or_else(|e| e.into_inner());
    if !server_or_skip() {
        return;
    }
    let cfg = CaptureConfig::new(tmp("full48.wav"));
    let r = run(cfg, &AtomicBool::new(false));
    check_complete(&r, 50, 48_000, 0.99);
}

/// Busy loops and a disk writer this test started; each ended by its own id when dropped.
struct Load(Vec<std::process::Child>);

impl Drop for Load {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Saturates the machine: twice as many busy loops as cores, and a writer that rewrites 32 MB
/// with fsync over and over (the compile, index or sync a laptop is usually doing).
fn saturate(dir: &Path) -> Load {
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    let sh = |script: String| {
        Command::new("sh")
            .arg("-c")
            .arg(script)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("sh starts")
    };
    let mut v: Vec<_> = (0..2 * cores)
        .map(|_| sh("while :; do :; done".into()))
        .collect();
    let f = dir.join("load.bin");
    v.push(sh(format!(
        "while :; do dd if=/dev/zero of='{}' bs=1M count=32 conv=fsync; done",
        f.display()
    )));
    Load(v)
}

/// Capture on a saturated machine (issue 31): every chirp recorded at its exact spacing, or, when
/// the audio was starved nonetheless, the loss reported (the report's and the sidecar's xrun and
/// lost-frame counts agree, a warning says so, and lost frames are located and filled with
/// silence, the recording keeping its length): never a shorter or shifted recording in silence.
#[test]
fn loopback_under_load_every_chirp_or_the_loss_reported() {
    let _g = SINK.lock().unwrap_or_else(|e| e.into_inner());
    if !server_or_skip() {
        return;
    }
    let out = tmp("load48.wav");
    let load = saturate(out.parent().unwrap());
    std::thread::sleep(Duration::from_millis(500));
    let r = run(CaptureConfig::new(&out), &AtomicBool::new(false));
    drop(load);
    let _ = std::fs::remove_file(out.with_file_name("load.bin"));
    let a = r.alignment.as_ref();
    eprintln!(
        "under load ({} busy loops + a disk writer): {} of 50 chirps, spacing error max {:.3} \
         samples, xruns {} in / {} out, {} frames lost; warnings {:?}",
        2 * std::thread::available_parallelism().map_or(2, |n| n.get()),
        a.map_or(0, |a| a.chirps_found),
        a.map_or(f64::NAN, |a| a.spacing_error_max),
        r.xruns_input,
        r.xruns_output,
        r.frames_dropped,
        r.warnings
    );
    if r.xruns_input + r.xruns_output + r.frames_dropped == 0 {
        check_complete(&r, 50, 48_000, 0.99);
        return;
    }
    let side = Sidecar::load_for(&r.wav).unwrap().expect("sidecar written");
    let ex = &side.extra;
    assert_eq!(ex["xruns"]["input"], r.xruns_input);
    assert_eq!(ex["xruns"]["output"], r.xruns_output);
    assert_eq!(ex["frames_dropped"], r.frames_dropped);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("xruns") || w.contains("frames lost")),
        "{:?}",
        r.warnings
    );
    if r.frames_dropped > 0 {
        let gaps = ex["gaps"].as_array().expect("gaps listed");
        let sum: u64 = gaps.iter().map(|g| g["frames"].as_u64().unwrap()).sum();
        assert_eq!(sum, r.frames_dropped, "{gaps:?}");
        // Silence in their place: the WAV keeps every requested frame.
        assert_eq!(
            read_wav(&r.wav).unwrap().frames() as u64,
            r.frames_requested
        );
    }
}

/// A capture whose audio threads really starve (issue 31): `aim-loopback capture` under
/// `chrt --idle` (SCHED_IDLE: it runs only when nothing else wants a core) while twice as many
/// busy loops as cores and an fsyncing disk writer run. Whatever the device lost is located from
/// the callbacks' timestamps: the sidecar's gaps add up to every frame lost (the writer's and the
/// device's), the WAV keeps its length and holds silence in every gap, and the direct path of
/// every chirp found sits on its slot (a gap put back at the wrong place or size would move the
/// chirps after it), or a warning says they do not (a starved output plays the chirps after it
/// late). A run that lost nothing says so with its figures; one that stalled past the capture's
/// stall limit is one clear error (never a shorter or shifted recording in silence).
#[test]
fn loopback_starved_capture_locates_every_lost_frame() {
    let _g = SINK.lock().unwrap_or_else(|e| e.into_inner());
    if !server_or_skip() {
        return;
    }
    if Command::new("chrt").arg("--version").output().is_err() {
        eprintln!("skipped: no chrt to run the capture under SCHED_IDLE");
        return;
    }
    let out = tmp("starved48.wav");
    let load = saturate(out.parent().unwrap());
    std::thread::sleep(Duration::from_millis(500));
    let mut child = Command::new("chrt")
        .args(["--idle", "0", BIN, "capture"])
        .arg(&out)
        .args(["--seconds", "5"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("chrt starts");
    // The load lasts the capture's 5 s and a margin, then stops: a SCHED_IDLE process gets next
    // to no CPU while normal-priority busy loops run, so a load left on until the child exits
    // starves its alignment step too and turns a slow machine into a "hang".
    let _ = wait_for_exit(&mut child, Duration::from_secs(10));
    drop(load);
    let status = wait_deadline(&mut child, Duration::from_secs(120));
    let _ = std::fs::remove_file(out.with_file_name("load.bin"));
    let (so, se) = output_of(child);
    if !status.success() {
        // Starved past the stall limit: refused in one line, nothing kept in its place.
        let lines: Vec<&str> = se.lines().filter(|l| l.starts_with("error")).collect();
        eprintln!("starved capture refused: {se}");
        assert_eq!(lines.len(), 1, "{se}");
        assert!(!se.contains("panicked"), "{se}");
        return;
    }
    let r: serde_json::Value = serde_json::from_str(so.trim()).expect("one JSON report");
    let lost = r["frames_dropped"].as_u64().unwrap() + r["frames_lost_input"].as_u64().unwrap();
    eprintln!(
        "starved (SCHED_IDLE, {} busy loops + a disk writer): {} of 50 chirps, spacing error max \
         {:.3} samples, xruns {} in / {} out, writer lost {}, input lost {} (timestamp jitter \
         {:.1} frames), output late {}; gaps {}; warnings {}",
        2 * std::thread::available_parallelism().map_or(2, |n| n.get()),
        r["chirps_found"],
        r["spacing_error_max"].as_f64().unwrap_or(f64::NAN),
        r["xruns_input"],
        r["xruns_output"],
        r["frames_dropped"],
        r["frames_lost_input"],
        r["input_jitter_frames"].as_f64().unwrap_or(f64::NAN),
        r["frames_lost_output"],
        r["gaps"],
        r["warnings"]
    );
    let wav = read_wav(&out).unwrap();
    assert_eq!(wav.frames() as u64, r["frames_requested"].as_u64().unwrap());
    let side = Sidecar::load_for(&out).unwrap().expect("sidecar written");
    let gaps = side.gaps().expect("gaps listed");
    let sum: u64 = gaps.iter().map(|g| g.1).sum();
    assert_eq!(sum, lost, "the gaps are every frame lost: {gaps:?}");
    if lost == 0 {
        eprintln!(
            "no frame of the recording lost on this run (the output's lateness, if any, is above)"
        );
    } else {
        let warned = r["warnings"].as_array().unwrap();
        assert!(
            warned.iter().any(|w| w.as_str().unwrap().contains("lost")),
            "{warned:?}"
        );
        // The silence is where the gaps say.
        let x = wav.channel(0).unwrap();
        for &(a, k) in &gaps {
            let (a, k) = (a as usize, k as usize);
            assert!(
                x[a..(a + k).min(x.len())].iter().all(|&v| v == 0.0),
                "gap {a}+{k}"
            );
        }
    }
    // The chirps found sit on their slots after every gap (the repair put the time back), or a
    // warning says they do not (a late output moves the chirps played after it).
    if let Some(e) = r["spacing_error_max"].as_f64().filter(|&e| e > 2.0) {
        let warned = r["warnings"].as_array().unwrap();
        assert!(
            warned
                .iter()
                .any(|w| w.as_str().unwrap().contains("off their slots")),
            "chirps off their slots by {e} samples, not said: {warned:?}"
        );
    }
    // Off by more than the capture's limit at the sub-sample peaks: the late chirps are listed in
    // the sidecar, for imaging to drop them (or, off at most spacings, no train: said so).
    if let Some(e) = r["spacing_error_max_fine"].as_f64().filter(|&e| e > 2.0) {
        let off = side.off_slot().expect("off_slot listed");
        let warned = r["warnings"].as_array().unwrap();
        assert!(
            !off.is_empty()
                || warned
                    .iter()
                    .any(|w| w.as_str().unwrap().contains("none is listed as late")),
            "chirps off their slots by {e} samples, none listed and not said: {warned:?}"
        );
    }
}

#[test]
fn loopback_44k1_generates_the_chirp_for_the_rate() {
    let _g = SINK.lock().unwrap_or_else(|e| e.into_inner());
    if !server_or_skip() {
        return;
    }
    let mut cfg = CaptureConfig::new(tmp("full44.wav"))
        .with_seconds(1.5)
        .unwrap();
    cfg.preferred_rate = Some(44_100);
    let r = run(cfg, &AtomicBool::new(false));
    check_complete(&r, 15, 44_100, 0.75);
}

#[test]
fn stop_flag_mid_capture_leaves_a_valid_wav_and_sidecar() {
    let _g = SINK.lock().unwrap_or_else(|e| e.into_inner());
    if !server_or_skip() {
        return;
    }
    let path = tmp("stopped.wav");
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let t = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(2000));
        s2.store(true, Ordering::SeqCst);
    });
    let r = run(CaptureConfig::new(&path), &stop);
    t.join().unwrap();
    assert!(r.interrupted);
    assert!(r.frames_written > 0 && r.frames_written < r.frames_requested);
    let wav = read_wav(&path).unwrap();
    assert_eq!(wav.frames() as u64, r.frames_written);
    let side = Sidecar::load_for(&path).unwrap().unwrap();
    assert_eq!(side.extra["interrupted"], true);
    // The chirps that made it in are all there and the sidecar describes just those.
    let a = r.alignment.expect("some chirps recorded in 2 s");
    assert!(a.chirps_found >= 5, "{}", a.chirps_found);
    assert_eq!(side.acquisition.n_chirps, a.chirps_found);
}

/// Waits for a child with a deadline; kills it and fails if it hangs.
fn wait_deadline(child: &mut std::process::Child, limit: Duration) -> std::process::ExitStatus {
    wait_for_exit(child, limit).unwrap_or_else(|| {
        let _ = child.kill();
        panic!("child still running after {limit:?}: a hang");
    })
}

/// The child's exit status once it exits within `limit`, else None (it keeps running).
fn wait_for_exit(
    child: &mut std::process::Child,
    limit: Duration,
) -> Option<std::process::ExitStatus> {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return Some(s);
        }
        if t0.elapsed() > limit {
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn output_of(mut child: std::process::Child) -> (String, String) {
    use std::io::Read;
    let (mut o, mut e) = (String::new(), String::new());
    child.stdout.take().unwrap().read_to_string(&mut o).unwrap();
    child.stderr.take().unwrap().read_to_string(&mut e).unwrap();
    (o, e)
}

fn wav_has_data(p: &Path) -> bool {
    std::fs::metadata(p).is_ok_and(|m| m.len() > 44 + 4 * 48_000)
}

#[test]
fn sigint_to_a_capturing_process_leaves_a_valid_wav_and_sidecar() {
    let _g = SINK.lock().unwrap_or_else(|e| e.into_inner());
    if !server_or_skip() {
        return;
    }
    let path = tmp("sigint.wav");
    let _ = std::fs::remove_file(&path);
    let mut child = Command::new(BIN)
        .args(["capture", path.to_str().unwrap(), "--seconds", "5"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until at least a second of audio is on disk (the writer flushes every 1/4 s), in the
    // capture's temporary: the WAV itself appears only when the capture ends.
    let t0 = Instant::now();
    let staged = || {
        temporaries(path.parent().unwrap(), "sigint")
            .into_iter()
            .next()
    };
    while !staged().is_some_and(|t| wav_has_data(&t)) {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "no audio written within 10 s"
        );
        assert!(child.try_wait().unwrap().is_none(), "capture exited early");
        std::thread::sleep(Duration::from_millis(20));
    }
    // The file is already a valid WAV while recording (header flushed).
    assert!(
        !path.exists(),
        "the WAV is renamed into place only at the end"
    );
    let during = read_wav(&staged().unwrap()).expect("valid WAV mid-capture");
    assert!(during.frames() > 0);
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let status = wait_deadline(&mut child, Duration::from_secs(10));
    let (out, err) = output_of(child);
    assert_eq!(
        status.code(),
        Some(130),
        "interrupted capture exits 130; stderr: {err}"
    );
    assert!(err.contains("interrupted"), "{err}");
    let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(report["interrupted"], true);
    let wav = read_wav(&path).expect("valid WAV after SIGINT");
    assert_eq!(
        wav.frames() as u64,
        report["frames_written"].as_u64().unwrap()
    );
    assert!(wav.frames() >= during.frames() && (wav.frames() as u64) < 6 * 48_000 + 24_000);
    let side = Sidecar::load_for(&path)
        .unwrap()
        .expect("sidecar after SIGINT");
    assert_eq!(side.extra["interrupted"], true);
    assert_eq!(
        temporaries(path.parent().unwrap(), "sigint"),
        Vec::<PathBuf>::new()
    );
}

/// The capture temporaries of `stem` in `dir` (`.STEM.aim-tmp-*`).
fn temporaries(dir: &Path, stem: &str) -> Vec<PathBuf> {
    let pre = format!(".{stem}.aim-tmp-");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&pre))
        .map(|e| e.path())
        .collect();
    v.sort();
    v
}

#[test]
fn a_capture_replaces_the_previous_files_whole_and_leaves_no_temporary() {
    let _g = SINK.lock().unwrap_or_else(|e| e.into_inner());
    if !server_or_skip() {
        return;
    }
    let path = tmp("replace.wav");
    std::fs::write(&path, "old recording").unwrap();
    std::fs::write(path.with_extension("json"), "old sidecar").unwrap();
    let stop = AtomicBool::new(false);
    let r = run(CaptureConfig::new(&path).with_seconds(1.0).unwrap(), &stop);
    assert_eq!(r.wav, path);
    assert_eq!(r.sidecar, path.with_extension("json"));
    assert_eq!(read_wav(&path).unwrap().frames() as u64, r.frames_written);
    assert_eq!(Sidecar::load_for(&path).unwrap().unwrap().source, "capture");
    assert_eq!(
        temporaries(path.parent().unwrap(), "replace"),
        Vec::<PathBuf>::new()
    );
}

#[test]
fn a_capture_that_cannot_write_leaves_the_previous_files() {
    let _g = SINK.lock().unwrap_or_else(|e| e.into_inner());
    if !server_or_skip() {
        return;
    }
    // A file-size limit of 64 KiB (about 1/3 s of float32 at 48 kHz) with SIGXFSZ ignored: the
    // write fails with EFBIG mid-capture, as on a full disk (root ignores a read-only folder).
    let path = tmp("nowrite.wav");
    std::fs::write(&path, "old recording").unwrap();
    std::fs::write(path.with_extension("json"), "old sidecar").unwrap();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 64; exec '{BIN}' capture '{}' --seconds 2",
            path.display()
        ))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = wait_deadline(&mut child, Duration::from_secs(20));
    let (_, err) = output_of(child);
    assert_eq!(status.code(), Some(1), "stderr: {err}");
    assert!(
        err.contains("nowrite.wav"),
        "the error names the file: {err}"
    );
    assert!(
        !err.contains("aim-tmp"),
        "the error names the file, not its temporary: {err}"
    );
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old recording");
    assert_eq!(
        std::fs::read_to_string(path.with_extension("json")).unwrap(),
        "old sidecar"
    );
    assert_eq!(
        temporaries(path.parent().unwrap(), "nowrite"),
        Vec::<PathBuf>::new()
    );
}

fn has_sound_card() -> bool {
    std::fs::read_to_string("/proc/asound/cards").is_ok_and(|s| s.contains('['))
}

#[test]
fn no_sound_server_is_one_clear_error_within_seconds() {
    if has_sound_card() {
        eprintln!("skipped: a sound card is present, ALSA would not need the server");
        return;
    }
    let path = tmp("noserver.wav");
    let t0 = Instant::now();
    let mut child = Command::new(BIN)
        .args(["capture", path.to_str().unwrap(), "--seconds", "1"])
        .env("PULSE_SERVER", "unix:/nonexistent/aim-no-server")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = wait_deadline(&mut child, Duration::from_secs(10));
    let (_, err) = output_of(child);
    assert!(
        t0.elapsed() < Duration::from_secs(5),
        "took {:?}",
        t0.elapsed()
    );
    assert_eq!(status.code(), Some(1), "stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected, got: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(lines[0].contains("sound server"), "{err}");
    assert!(!err.contains("panicked"));
    assert!(
        !path.exists(),
        "no WAV is left behind by a capture that never started"
    );
}

#[test]
fn missing_device_is_one_clear_error() {
    let path = tmp("nodevice.wav");
    std::fs::write(&path, "old recording").unwrap();
    let mut child = Command::new(BIN)
        .args([
            "capture",
            path.to_str().unwrap(),
            "--input",
            "no-such-mic-3141",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = wait_deadline(&mut child, Duration::from_secs(10));
    let (_, err) = output_of(child);
    assert_eq!(status.code(), Some(1), "stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected, got: {err}");
    assert!(
        lines[0].contains("no-such-mic-3141") || lines[0].contains("sound server"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old recording");
    assert_eq!(
        temporaries(path.parent().unwrap(), "nodevice"),
        Vec::<PathBuf>::new()
    );
}
