//! Interference cancellation end to end: `aim simulate` writes the trace and its clean-space
//! direct path, `aim process` syncs a plain 16-bit WAV from the direct path and cancels.
use crate::util::{aim, assert_clean_failure, fixture, scratch};
use aim_audio::{read_wav, write_wav, SampleFormat, Wav};
use std::path::{Path, PathBuf};

/// Simulates `scene` into `dir` and copies the trace alone (no sidecar) to `plain.wav`.
fn simulate_plain(dir: &Path, scene: &Path) -> (PathBuf, PathBuf) {
    let t = crate::util::simulate_to(scene, &dir.join("t.wav"));
    let plain = dir.join("plain.wav");
    std::fs::copy(&t, &plain).unwrap();
    (plain, dir.join("t.direct.wav"))
}

fn report(trace: &Path, direct: &Path, extra: &[&str]) -> serde_json::Value {
    let r = trace.with_extension("report.json");
    let mut a = vec![
        "process",
        trace.to_str().unwrap(),
        "--direct",
        direct.to_str().unwrap(),
        "--no-autofocus",
        "--report",
        r.to_str().unwrap(),
        "-q",
    ];
    a.extend_from_slice(extra);
    let out = aim(&a);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&r).unwrap()).unwrap()
}

fn db(r: &serde_json::Value) -> f64 {
    r["cancel"]["cancellation_db"].as_f64().unwrap()
}

/// The paper's no-object test: 70 dB direct path, 2 % AGC, 20 ppm clock offset, table and wall,
/// noise 60 dB under the direct path, 16-bit. S1+S2 reaches 41 dB; S1 beats SUB by 5 dB.
#[test]
fn no_object_cancellation_ranks_like_the_paper() {
    let d = scratch("intf-noobject");
    let (plain, direct) = simulate_plain(&d, &fixture("scenes/interference_noobject.toml"));
    assert!(direct.exists(), "aim simulate writes the calibration");
    let s1s2 = report(&plain, &direct, &[]);
    assert_eq!(s1s2["sync"]["source"], "sync");
    assert_eq!(s1s2["sync"]["chirps_found"], 50);
    assert!(s1s2["sync"]["residual_rms_us"].as_f64().unwrap() < 0.5);
    assert!(db(&s1s2) >= 41.0, "S1+S2 {}", db(&s1s2));
    let ppm = s1s2["cancel"]["clock_offset_ppm"].as_f64().unwrap();
    assert!((ppm - 20.0).abs() < 0.5, "clock offset {ppm}");
    assert_eq!(s1s2["cancel"]["agc_scale"].as_array().unwrap().len(), 50);
    let sub = report(&plain, &direct, &["--cancel", "sub"]);
    let s1 = report(&plain, &direct, &["--cancel", "s1"]);
    assert!(
        db(&s1) >= db(&sub) + 5.0,
        "S1 {} vs SUB {}",
        db(&s1),
        db(&sub)
    );
    let ce = report(&plain, &direct, &["--cancel", "ce"]);
    assert!(db(&s1s2) > db(&ce) && db(&s1s2) > db(&s1));
}

/// A dropout (one chirp's period silent) is reported and the other chirps keep their times.
#[test]
fn a_dropout_is_reported_not_fatal() {
    let d = scratch("intf-dropout");
    let (plain, direct) = simulate_plain(&d, &fixture("scenes/interference_noobject.toml"));
    let mut w = read_wav(&plain).unwrap();
    let fs = w.sample_rate as usize;
    let (a, b) = (fs / 5 + 7 * fs / 10 - 100, fs / 5 + 8 * fs / 10 - 100);
    w.channels[0][a..b].iter_mut().for_each(|v| *v = 0.0);
    write_wav(&plain, &w, SampleFormat::Int16).unwrap();
    let r = report(&plain, &direct, &[]);
    assert_eq!(r["sync"]["chirps_found"], 49);
    assert_eq!(r["sync"]["missing"], serde_json::json!([7]));
    let warned = r["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|v| v.as_str().unwrap_or("").contains("dropout"));
    assert!(warned, "{}", r["warnings"]);
    assert!((r["sync"]["start_s"].as_f64().unwrap() - 0.2).abs() < 30e-6);
}

/// A direct path 80 dB over the rectangle's echo (its echo is then about 2 LSB of the 16-bit trace),
/// noise 10 dB under the echo: imaged with sync from the direct path and --direct.
#[test]
fn eighty_db_direct_path_still_images_the_rectangle() {
    let d = scratch("intf-80db");
    let text = std::fs::read_to_string(fixture("scenes/rectangle_interference.toml"))
        .unwrap()
        .replace("level_db = 90.0", "level_db = 107.0")
        .replace("level_db = -70.0", "level_db = -90.0");
    let scene = d.join("s.toml");
    std::fs::write(&scene, text).unwrap();
    let t = d.join("t.wav");
    let out = aim(&[
        "simulate",
        scene.to_str().unwrap(),
        "-o",
        t.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Keep the sidecar (for the truth) but drop its start so sync must find it.
    let sc = t.with_extension("json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&sc).unwrap()).unwrap();
    v["acquisition"]["start_s"] = serde_json::Value::Null;
    std::fs::write(&sc, v.to_string()).unwrap();
    let r = report(&t, &d.join("t.direct.wav"), &[]);
    assert_eq!(r["sync"]["source"], "sync");
    let s = r["truth"]["similarity"].as_f64().unwrap();
    assert!(s > 0.8, "similarity {s}");
}

#[test]
fn a_silent_direct_path_recording_is_a_clear_error() {
    let d = scratch("intf-silent-direct");
    let (plain, _) = simulate_plain(&d, &fixture("scenes/interference_noobject.toml"));
    let silent = d.join("silent.wav");
    let w = Wav {
        sample_rate: 48_000,
        channels: vec![vec![0.0; 48_000]],
    };
    write_wav(&silent, &w, SampleFormat::Int16).unwrap();
    let out = aim(&[
        "process",
        plain.to_str().unwrap(),
        "--direct",
        silent.to_str().unwrap(),
        "--npy",
        "/dev/null",
    ]);
    assert_clean_failure(&out, "silent");
}

#[test]
fn calibrate_direct_simulates_the_scene_direct_path() {
    let d = scratch("intf-calibrate");
    let o = d.join("direct.wav");
    let scene = fixture("scenes/interference_noobject.toml");
    let out = aim(&[
        "calibrate",
        "direct",
        "-o",
        o.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let w = read_wav(&o).unwrap();
    assert!(w.channels[0].iter().any(|v| v.abs() > 0.1));
    let out = aim(&[
        "calibrate",
        "direct",
        "-o",
        o.to_str().unwrap(),
        "--scene",
        fixture("scenes/rectangle.toml").to_str().unwrap(),
    ]);
    assert_clean_failure(&out, "no [interference.direct]");
}
