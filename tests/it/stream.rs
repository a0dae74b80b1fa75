//! The streamed chain end to end: `aim process --stream` (chunked WAV, per-period processor)
//! against the offline `aim process` of the same file, on a short trace and on the same swipe
//! after a long lead-in; and `aim capture --process` through the PulseAudio loopback against the
//! offline processing of the WAV it captured.
use crate::util::{aim, corr, npy, remove_start, scratch, simulate};
use aim_audio::{read_wav, write_wav, SampleFormat, Sidecar, Wav};
use std::path::{Path, PathBuf};

fn process(trace: &Path, npy_out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["--npy", npy_out.to_str().unwrap()];
    args.extend_from_slice(extra);
    crate::util::process_report(trace, &npy_out.with_extension("json"), &args)
}

/// `trace` after 20 s of quiet noise, its sidecar without a start; returns the path and the
/// start the original sidecar gives, moved by the lead-in.
fn after_lead_in(d: &Path, trace: &Path) -> (PathBuf, Option<f64>) {
    let wav = read_wav(trace).unwrap();
    let rec = wav.channel(0).unwrap();
    let lead = 20.0;
    let mut x: u64 = 7;
    let mut long: Vec<f64> = (0..(lead * wav.sample_rate as f64) as usize)
        .map(|_| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-3
        })
        .collect();
    long.extend_from_slice(rec);
    let stem = trace.file_stem().unwrap().to_str().unwrap();
    let lp = d.join(format!("{stem}-long.wav"));
    let lw = Wav {
        sample_rate: wav.sample_rate,
        channels: vec![long],
    };
    write_wav(&lp, &lw, SampleFormat::Int16).unwrap();
    let mut side = Sidecar::load_for(trace).unwrap().unwrap();
    let start = side.acquisition.start_s.take().map(|s| s + lead);
    side.truth = None;
    side.save_for(&lp).unwrap();
    (lp, start)
}

#[test]
fn process_stream_equals_offline_short_and_after_a_long_lead_in() {
    let d = scratch("stream");
    let off = d.join("off.npy");
    let st = d.join("st.npy");
    for scene in ["point", "rectangle"] {
        let t = simulate(&d, scene);
        let ro = process(&t, &off, &[]);
        let r = process(&t, &st, &["--stream"]);
        assert_eq!(r["streamed"], true);
        // The sidecar gives the start: the same rows and chain, equal to float32 rounding.
        let c = corr(&npy(&off), &npy(&st));
        assert!(c >= 0.99999, "{scene}: streamed vs offline correlation {c}");
        // Both report the object's outline, the same box; the rectangle's (25 x 18 cm at
        // 0.40 m) within 3 cm of its truth each way.
        let (oo, os) = (&ro["outline"], &r["outline"]);
        for (k, i) in [("x_m", 0), ("x_m", 1), ("y_m", 0), ("y_m", 1)] {
            let (a, b) = (oo[k][i].as_f64().unwrap(), os[k][i].as_f64().unwrap());
            assert!(
                (a - b).abs() < 0.003,
                "{scene} {k}[{i}]: offline {a}, streamed {b}"
            );
        }
        if scene == "rectangle" {
            let (w, h) = (
                oo["width_m"].as_f64().unwrap(),
                oo["depth_m"].as_f64().unwrap(),
            );
            assert!(
                (w - 0.25).abs() < 0.03 && (h - 0.18).abs() < 0.03,
                "{w} x {h}"
            );
            let y = oo["y_m"][0].as_f64().unwrap() + h / 2.0;
            assert!((y - 0.40).abs() < 0.02, "centre in range {y}");
        }
        // The same swipe after 20 s of noise, start given: the chunked reader and the flat buffer.
        let (lp, start) = after_lead_in(&d, &t);
        let s = start.unwrap().to_string();
        process(&lp, &off, &["--start-s", &s]);
        let rs = process(&lp, &st, &["--stream", "--start-s", &s]);
        let c = corr(&npy(&off), &npy(&st));
        assert!(c >= 0.99999, "{scene} after a lead-in: correlation {c}");
        // Flat: the processor held a few periods, not the 25 s.
        let kept = rs["samples_kept_max"].as_u64().unwrap();
        assert!(kept < 16 * 4800, "kept {kept} samples");
    }
}

#[test]
fn process_stream_sync_on_the_first_chirps_matches_offline_sync() {
    // A scene with a direct path (what sync times; the echo-only scenes have none, and there
    // both syncs time a moving echo instead), after 20 s of noise, no start given.
    let d = scratch("stream-sync");
    let t = simulate(&d, "circle_interference");
    let (lp, truth) = after_lead_in(&d, &t);
    let off = d.join("off.npy");
    let st = d.join("st.npy");
    let ro = process(&lp, &off, &[]);
    let rs = process(&lp, &st, &["--stream"]);
    assert_eq!(rs["sync"]["source"], "sync");
    let fs = rs["sample_rate"].as_f64().unwrap();
    let so = ro["sync"]["start_s"].as_f64().unwrap();
    let ss = rs["sync"]["start_s"].as_f64().unwrap();
    eprintln!("sync: offline {so}, stream {ss}, sidecar {truth:?}");
    assert!(
        (so - ss).abs() * fs < 0.05,
        "start differs by {} samples",
        (so - ss).abs() * fs
    );
    // The independent reference: the start the simulator wrote, moved by the lead-in (the
    // assertion above compares two runs of `find_start`; issue 33, item 8).
    let truth = truth.expect("the simulated sidecar gives the start");
    for (name, s) in [("offline", so), ("stream", ss)] {
        assert!(
            (s - truth).abs() * fs < 1.0,
            "{name} sync {s} s, sidecar {truth} s: {} samples",
            (s - truth).abs() * fs
        );
    }
    let c = corr(&npy(&off), &npy(&st));
    eprintln!("sync after a lead-in: streamed vs offline correlation {c}");
    assert!(c >= 0.999, "correlation {c}");
}

#[test]
fn process_stream_refuses_what_it_cannot_do() {
    let d = scratch("stream-bad");
    let t = simulate(&d, "point");
    let o = aim(&[
        "process",
        t.to_str().unwrap(),
        "--stream",
        "--direct",
        t.to_str().unwrap(),
    ]);
    crate::util::assert_clean_failure(&o, "stage 1");
    let o = aim(&["process", d.join("none.wav").to_str().unwrap(), "--stream"]);
    crate::util::assert_clean_failure(&o, "no such file");
}

/// Issue 33: `--stream` goes through `aim process`'s one checked path: the same limits (a train
/// longer than the recording is refused with the same line), and the recording's checks on the
/// part of the stream it kept (a silent recording is refused with `aim process`'s line; white
/// noise imaged from a given start is warned about; the report has the `recording` object).
/// Before: the limits, then a warning that the checks did not run, and the noise imaged quietly.
#[test]
fn process_stream_holds_the_limits_and_checks_of_process() {
    let d = scratch("stream-checks");
    let t = simulate(&d, "point");
    let long = ["--chirps", "1000"];
    let mut args = vec!["process", t.to_str().unwrap()];
    args.extend_from_slice(&long);
    let offline = aim(&args);
    crate::util::assert_clean_failure(&offline, "of recording");
    args.push("--stream");
    let streamed = aim(&args);
    crate::util::assert_clean_failure(&streamed, "of recording");
    assert_eq!(offline.stderr, streamed.stderr, "the same refusal");
    let npy_out = d.join("st.npy");
    let r = process(&t, &npy_out, &["--stream"]);
    assert!(
        r["recording"]["band_kept"].as_f64().unwrap() > 0.97,
        "{}",
        r["recording"]
    );
    assert_eq!(r["recording"]["lossless"], true);
    assert_eq!(r["clock"]["corrected"], false);
    let said = r["warnings"].as_array().unwrap();
    assert!(
        !said.iter().any(|w| w.as_str().unwrap().contains("not run")),
        "{said:?}"
    );
    // Six seconds of white noise and of silence at 48 kHz, no sidecar.
    let n = 6 * 48_000;
    let mut x = 0x9e3779b97f4a7c15u64;
    let noise: Vec<f64> = (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.4
        })
        .collect();
    for (name, samples, flags, expect) in [
        ("noise", noise, vec!["--start-s", "0.2"], "no chirp train"),
        ("silence", vec![0.0; n], vec![], "silent"),
    ] {
        let w = d.join(format!("{name}.wav"));
        aim_audio::write_wav(
            &w,
            &aim_audio::Wav {
                sample_rate: 48_000,
                channels: vec![samples],
            },
            aim_audio::SampleFormat::Float32,
        )
        .unwrap();
        let run = |stream: bool| {
            let mut a = vec![
                "process",
                w.to_str().unwrap(),
                "--npy",
                npy_out.to_str().unwrap(),
            ];
            a.extend_from_slice(&flags);
            if stream {
                a.push("--stream");
            }
            aim(&a)
        };
        let (off, st) = (run(false), run(true));
        let (eo, es) = (
            String::from_utf8_lossy(&off.stderr),
            String::from_utf8_lossy(&st.stderr),
        );
        assert_eq!(off.status.code(), st.status.code(), "{name}: {eo} / {es}");
        if off.status.success() {
            let line = |e: &str| {
                e.lines()
                    .find(|l| l.starts_with("warning:") && l.contains(expect))
                    .map(str::to_string)
            };
            assert!(line(&eo).is_some(), "{name}: {eo}");
            assert_eq!(line(&eo), line(&es), "{name}: the same warning");
        } else {
            crate::util::assert_clean_failure(&st, expect);
            assert_eq!(off.stderr, st.stderr, "{name}: the same refusal");
        }
    }
}

/// Issue 33: a recorder 100 ppm fast against the player, no start given: `--stream` measures the
/// offset with `aim process`'s checks (on the part of the stream it kept) and corrects it as
/// `aim process` does, saying so in the same warning; the images agree. Before, the stream
/// imaged at the nominal rate without a word.
#[test]
fn process_stream_corrects_two_clocks_as_process_does() {
    let d = scratch("stream-clock");
    let text = std::fs::read_to_string(crate::util::fixture("scenes/circle_interference.toml"))
        .unwrap()
        .replacen("[acquisition]\n", "[acquisition]\nclock_ppm = 100.0\n", 1);
    let sc = d.join("ck.toml");
    std::fs::write(&sc, text).unwrap();
    let t = crate::util::simulate_to(&sc, &d.join("ck.wav"));
    crate::util::remove_start(&t);
    let (off, st) = (d.join("off.npy"), d.join("st.npy"));
    let ro = process(&t, &off, &[]);
    let rs = process(&t, &st, &["--stream"]);
    let two = |r: &serde_json::Value| {
        r["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|w| w.as_str())
            .find(|w| w.starts_with("two clocks"))
            .map(str::to_string)
    };
    for (name, r) in [("offline", &ro), ("stream", &rs)] {
        assert_eq!(r["clock"]["corrected"], true, "{name}: {}", r["clock"]);
        let ppm = r["clock"]["ppm"].as_f64().unwrap();
        assert!((ppm - 100.0).abs() < 1.0, "{name}: {ppm} ppm");
        assert!(two(r).is_some(), "{name}: {}", r["warnings"]);
    }
    let c = corr(&npy(&off), &npy(&st));
    eprintln!("two clocks: streamed vs offline correlation {c}");
    assert!(c >= 0.999, "correlation {c}");
}

/// One loopback capture at a time: the tests of this binary run in parallel, and two captures
/// through the one loopback sink would record each other's chirps.
pub(crate) static LOOPBACK: std::sync::Mutex<()> = std::sync::Mutex::new(());

pub(crate) fn loopback() -> std::sync::MutexGuard<'static, ()> {
    LOOPBACK.lock().unwrap_or_else(|e| e.into_inner())
}

/// True when a loopback capture can be opened; panics instead when AIM_REQUIRE_LOOPBACK=1.
pub(crate) fn server_or_skip(d: &Path) -> bool {
    match aim_audio::Capture::open(aim_audio::CaptureConfig::new(d.join("probe.wav"))) {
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

/// `aim capture -o DIR/cap.wav --countdown 0 EXTRA...` through the loopback (one capture at a
/// time), asserted to succeed: the WAV and what the command printed on stderr. None when there
/// is no sound server (the test is skipped).
fn loopback_capture(d: &Path, extra: &[&str]) -> Option<(PathBuf, String)> {
    let _one = loopback();
    if !server_or_skip(d) {
        return None;
    }
    let wav = d.join("cap.wav");
    let mut args = vec!["capture", "-o", wav.to_str().unwrap(), "--countdown", "0"];
    args.extend_from_slice(extra);
    let o = aim(&args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    Some((wav, err))
}

#[test]
fn capture_process_streams_the_image_equal_to_offline() {
    let d = scratch("capture-stream");
    let Some((wav, err)) = loopback_capture(&d, &["--seconds", "3", "--process"]) else {
        return;
    };
    let line = err
        .lines()
        .find(|l| l.starts_with("image written"))
        .unwrap_or_else(|| panic!("no latency line: {err}"));
    // The latency is printed, not asserted (no timed test): shown with --nocapture.
    eprintln!("{line}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(wav.with_extension("report.json")).unwrap())
            .unwrap();
    assert_eq!(rep["streamed"], true);
    assert!(rep["latency_ms"]["after_train_end"].as_f64().is_some());
    let streamed = npy(&wav.with_extension("npy"));
    // Offline on the captured WAV: its sidecar's start (the capture's alignment on all chirps),
    // and with the start the stream found (the same rows, so only the chain is compared).
    let off = d.join("off.npy");
    process(&wav, &off, &[]);
    let c_side = corr(&npy(&off), &streamed);
    let start = rep["sync"]["start_s"].as_f64().unwrap().to_string();
    process(&wav, &off, &["--start-s", &start]);
    let c_same = corr(&npy(&off), &streamed);
    eprintln!(
        "loopback: streamed vs offline correlation {c_side} (sidecar start), {c_same} (same start)"
    );
    assert!(c_same >= 0.999, "same start: correlation {c_same}");
    assert!(c_side >= 0.999, "sidecar start: correlation {c_side}");
    // Everything was written under temporary names and renamed into place: none is left.
    let left: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".aim-tmp"))
        .collect();
    assert!(left.is_empty(), "temporaries left: {left:?}");
}

/// `aim capture --period-ms 200` through the loopback: the sidecar holds the period and every
/// chirp is found at it.
#[test]
fn capture_at_a_longer_period_finds_every_chirp() {
    let d = scratch("capture-period");
    let Some((wav, err)) = loopback_capture(&d, &["--seconds", "2", "--period-ms", "200"]) else {
        return;
    };
    assert!(err.contains("10/10 chirps"), "{err}");
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(wav.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(side["acquisition"]["period_s"].as_f64().unwrap(), 0.2);
    assert_eq!(side["acquisition"]["n_chirps"].as_u64().unwrap(), 10);
    assert!((side["acquisition"]["aperture_m"].as_f64().unwrap() - 0.05).abs() < 1e-9);
}

/// `aim capture --waveform coded` through the loopback: every chirp found, the sidecar names the
/// code, and the start the capture's alignment writes agrees with sync's on the recording to a
/// fraction of a sample (a negated chirp timed on its signed peak was 1.4 samples late).
#[test]
fn capture_of_a_coded_train_starts_where_sync_finds_it() {
    let d = scratch("capture-coded");
    let Some((wav, err)) = loopback_capture(&d, &["--seconds", "2", "--waveform", "coded"]) else {
        return;
    };
    assert!(err.contains("20/20 chirps"), "{err}");
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(wav.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(side["acquisition"]["waveform"], "coded");
    let given = remove_start(&wav).unwrap();
    let r = process(&wav, &d.join("out.npy"), &[]);
    let found = r["sync"]["start_s"].as_f64().unwrap();
    assert!(
        (found - given).abs() * 48_000.0 < 0.5,
        "capture {given} s, sync {found} s"
    );
}
