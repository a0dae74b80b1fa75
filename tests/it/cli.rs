//! The `aim` program end to end: simulate a scene, process the trace, read the report.
use crate::util::{self, aim, fixture, scratch};
use serde_json::Value;

fn simulate_and_process(scene: &str, extra: &[&str]) -> Value {
    let d = scratch(&format!("e2e-{scene}-{}", extra.join("")));
    let wav = util::simulate_to(&fixture(&format!("scenes/{scene}.toml")), &d.join("t.wav"));
    let (npy, png, rep) = (d.join("i.npy"), d.join("i.png"), d.join("r.json"));
    let mut args = vec![
        "process",
        wav.to_str().unwrap(),
        "--npy",
        npy.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--report",
        rep.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = aim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    // The npy holds exactly the reported grid.
    let (r, c, data) = aim_audio::npy::read_npy_f32(&npy).unwrap();
    assert_eq!(r as u64, report["image"]["rows"].as_u64().unwrap());
    assert_eq!(c as u64, report["image"]["cols"].as_u64().unwrap());
    let mx = data.iter().cloned().fold(0.0f32, f32::max);
    assert!((mx - 1.0).abs() < 1e-6, "image max {mx}");
    report
}

#[test]
fn point_end_to_end_report() {
    let r = simulate_and_process("point", &["--looks", "1"]);
    assert_eq!(r["chirps"], 50);
    assert_eq!(r["image"]["x_m"][0].as_f64().unwrap(), -0.2);
    assert!(r["timings_ms"]["dechirp"].as_f64().is_some());
    assert!(r["timings_ms"]["rma"].as_f64().is_some());
    // Every part of the command is timed, once: the parts are disjoint laps inside the total.
    let tm = r["timings_ms"].as_object().unwrap();
    for k in [
        "read", "check", "cancel", "dechirp", "truth", "write", "total",
    ] {
        assert!(
            tm.get(k).and_then(Value::as_f64).is_some(),
            "no {k} in {tm:?}"
        );
    }
    let parts: f64 = tm
        .iter()
        .filter(|(k, _)| *k != "total")
        .map(|(_, v)| v.as_f64().unwrap())
        .sum();
    assert!(parts <= tm["total"].as_f64().unwrap() + 1e-6, "{tm:?}");
    assert!(r["warnings"].is_array());
    let t = &r["truth"];
    assert!(t["peak_error_m"].as_f64().unwrap() <= 0.003, "{t}");
    assert!(t["width_x_m"].as_f64().unwrap() <= 0.017, "{t}");
    assert!(t["width_y_m"].as_f64().unwrap() <= 0.0145, "{t}");
}

#[test]
fn point_end_to_end_with_backprojection() {
    let r = simulate_and_process("point", &["--looks", "1", "--former", "bp"]);
    assert!(r["timings_ms"]["backprojection"].as_f64().is_some());
    assert!(r["truth"]["peak_error_m"].as_f64().unwrap() <= 0.003);
}

#[test]
fn five_shapes_end_to_end() {
    let mut sims = Vec::new();
    for s in [
        "rectangle",
        "triangle",
        "diamond",
        "circle",
        "hollow_rectangle",
    ] {
        let r = simulate_and_process(s, &[]);
        let sim = r["truth"]["similarity"].as_f64().unwrap();
        assert!(sim >= 0.6, "{s}: similarity {sim}");
        sims.push(sim);
    }
    let mean = sims.iter().sum::<f64>() / sims.len() as f64;
    assert!(mean >= 0.75, "mean similarity {mean}: {sims:?}");
}

#[test]
fn demo_writes_a_picture() {
    let d = scratch("demo");
    let o = aim(&["demo", "--out", d.to_str().unwrap()]);
    let so = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(so.contains("similarity"), "{so}");
    // The object's size as a user reads it off the picture, in cm.
    assert!(
        so.contains("object outline") && so.contains(" cm along the swipe"),
        "{so}"
    );
    assert!(d.join("aim-demo.png").exists());
}

#[test]
fn dechirp_modes_are_selectable_and_paper_mode_reports_quantisation() {
    let q = |r: &Value| -> f64 {
        let v = r["autofocus"]["quantisation_phase_rad"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        v.iter().map(|x| x.as_f64().unwrap().abs()).sum::<f64>()
    };
    let exact = simulate_and_process("three_points_jitter", &["--dechirp", "exact"]);
    let paper = simulate_and_process("three_points_jitter", &["--dechirp", "paper"]);
    assert_eq!(
        q(&exact),
        0.0,
        "the exact dechirp leaves no quantisation error to remove"
    );
    assert!(
        q(&paper) > 1.0,
        "the paper's whole-sample shift has quantisation errors to remove"
    );
    assert_eq!(paper["autofocus"]["motion_m"].as_array().unwrap().len(), 50);
}

/// `--waveform`: `aim chirp` writes it to the sidecar, a scene's `waveform = "updown"` (or
/// `"coded"`) reaches the sidecar and `aim process` images it as it does `up` (free field: the
/// same image), and an unknown name is one clear error.
#[test]
fn the_updown_waveform_goes_through_chirp_simulate_and_process() {
    let d = scratch("waveform");
    let wav = d.join("train.wav");
    let o = aim(&["chirp", "-o", wav.to_str().unwrap(), "--waveform", "updown"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let side: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("train.json")).unwrap()).unwrap();
    assert_eq!(side["acquisition"]["waveform"], "updown");
    let bad = aim(&[
        "chirp",
        "-o",
        wav.to_str().unwrap(),
        "--waveform",
        "sideways",
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("sideways"));
    let base = std::fs::read_to_string(fixture("scenes/rectangle.toml")).unwrap();
    let mut sim = Vec::new();
    for w in ["up", "updown", "coded"] {
        let text = base.replace(
            "[acquisition]",
            &format!("[acquisition]\nwaveform = \"{w}\""),
        );
        let sc = d.join(format!("{w}.toml"));
        std::fs::write(&sc, text).unwrap();
        let t = d.join(format!("{w}.wav"));
        let o = aim(&["simulate", sc.to_str().unwrap(), "-o", t.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let side: Value =
            serde_json::from_str(&std::fs::read_to_string(t.with_extension("json")).unwrap())
                .unwrap();
        assert_eq!(side["acquisition"]["waveform"], w);
        let r = crate::util::process_report(&t, &d.join(format!("{w}.r.json")), &[]);
        sim.push(r["truth"]["similarity"].as_f64().unwrap());
    }
    for (w, s) in [("updown", sim[1]), ("coded", sim[2])] {
        assert!((sim[0] - s).abs() < 0.01, "up {} {w} {s}", sim[0]);
    }
}

/// `--period-ms`: `aim chirp` plays 50 chirps at the period over the same 25 cm (sidecar and file
/// length), and a period out of range is one clear error.
#[test]
fn chirp_takes_a_longer_period_for_rooms() {
    let d = scratch("period");
    let wav = d.join("train.wav");
    let o = aim(&["chirp", "-o", wav.to_str().unwrap(), "--period-ms", "300"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let side: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("train.json")).unwrap()).unwrap();
    let acq = &side["acquisition"];
    assert_eq!(acq["period_s"].as_f64().unwrap(), 0.3);
    assert_eq!(acq["n_chirps"].as_u64().unwrap(), 50);
    assert!((acq["aperture_m"].as_f64().unwrap() - 0.25).abs() < 1e-9);
    let w = aim_audio::read_wav(&wav).unwrap();
    let secs = w.frames() as f64 / f64::from(w.sample_rate);
    // 0.5 s lead-in, 50 x 0.3 s, 0.5 s after.
    assert!((secs - 16.0).abs() < 0.01, "{secs} s");
    let bad = aim(&[
        "chirp",
        "-o",
        d.join("b.wav").to_str().unwrap(),
        "--period-ms",
        "10",
    ]);
    crate::util::assert_clean_failure(&bad, "--period-ms");
    assert!(!d.join("b.wav").exists());
}

/// Sync without a start on a recording of echoes only (no speaker-to-mic path, as a simulated
/// scene without `[interference.direct]`): the strongest arrival wanders with the object's range,
/// and the report says the range origin is unreliable; with the direct path it does not.
#[test]
fn sync_on_echoes_alone_warns_that_the_range_origin_is_unreliable() {
    let d = scratch("echo_sync");
    for (scene, warned) in [("point", true), ("rectangle_interference", false)] {
        let t = crate::util::simulate(&d, scene);
        assert!(
            crate::util::remove_start(&t).is_some(),
            "{scene}: no start to remove"
        );
        let r = crate::util::process_report(&t, &d.join(format!("{scene}.r.json")), &[]);
        let said = r["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("looks like an echo"));
        assert_eq!(said, warned, "{scene}: {}", r["warnings"]);
    }
}

/// `aim calibrate room --scene`: the three fixture rooms' reverberation times within 5 %, and the
/// periods that bring the tail 33 dB under (docs/room.md: each within 0.03 of the direct path
/// alone on both room models at that period).
#[test]
fn calibrate_room_finds_each_fixture_rooms_time_and_period() {
    for (room, rt60, period) in [("03", 0.30, 150), ("05", 0.50, 200), ("08", 0.80, 300)] {
        let sc = fixture(&format!("scenes/room_rectangle_{room}.toml"));
        let o = aim(&["calibrate", "room", "--scene", sc.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = String::from_utf8_lossy(&o.stdout);
        let t: f64 = out
            .split("reverberation time: ")
            .nth(1)
            .and_then(|s| s.split(" s").next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no reverberation time in {out}"));
        assert!((t / rt60 - 1.0).abs() < 0.05, "room {room}: {t} s");
        assert!(
            out.contains(&format!("recommended: a period of {period} ms")),
            "room {room}: {out}"
        );
    }
}

/// `aim process` measures the room from the recording's end: the 0.5 s fixture room's tail one
/// period later (-25 dB) draws a warning with the period that cures it; a free-field scene's level
/// there (noise, no decay) does not, with or without an object.
#[test]
fn process_warns_of_a_reverberant_room_and_names_the_period() {
    let d = scratch("room_warn");
    for (scene, want) in [
        ("room_rectangle_05", Some("a period of 200 ms")),
        ("rectangle_interference", None),
        ("interference_noobject", None),
    ] {
        let t = crate::util::simulate(&d, scene);
        let r = crate::util::process_report(&t, &d.join(format!("{scene}.r.json")), &[]);
        let tail = r["recording"]["room_tail_db"].as_f64().unwrap();
        let room: Vec<&str> = r["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(Value::as_str)
            .filter(|w| w.starts_with("room:"))
            .collect();
        match want {
            Some(p) => {
                // The figure docs/room.md's table gives for this room (-25.1 dB, measured by
                // `aim calibrate room`, whose test checks the RT60 behind it against the scene's
                // 0.5 s): `process` reads the same room, within a dB, and over the -33 dB target
                // that draws the warning.
                assert!((tail + 25.1).abs() < 1.0, "{scene}: tail {tail} dB");
                assert!(tail > -33.0, "{scene}: tail {tail} dB under the target");
                assert!(room.len() == 1 && room[0].contains(p), "{scene}: {room:?}");
            }
            None => assert!(room.is_empty(), "{scene}: tail {tail} dB, {room:?}"),
        }
    }
}

/// `aim bench --runs 1 --trace WAV --dir DIR EXTRA...`: one run of the benchmark on a recording.
fn bench_trace(
    wav: &std::path::Path,
    dir: &std::path::Path,
    extra: &[&str],
) -> std::process::Output {
    let mut args = vec![
        "bench",
        "--runs",
        "1",
        "--trace",
        wav.to_str().unwrap(),
        "--dir",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    util::aim(&args)
}

#[test]
fn bench_runs_on_a_given_recording_and_refuses_a_missing_one() {
    let d = util::scratch("bench-trace");
    let wav = util::simulate(&d, "point");
    // Without its start, as a user's recording: the in-process stages image from sync's start.
    util::remove_start(&wav);
    let work = d.join("work");
    let o = bench_trace(&wav, &work, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(&format!("trace {} (", wav.display())) && text.contains("50 chirps"),
        "{text}"
    );
    assert!(
        text.contains("stage rma:") && text.contains("single-look RMA:"),
        "{text}"
    );
    // The built-in trace was not written: the figures are the given recording's.
    assert!(!work.join("bench.wav").exists());
    // A missing file and one that is not a WAV: one error line each, and nothing written.
    let not_wav = d.join("notes.wav");
    std::fs::write(&not_wav, b"not a recording").unwrap();
    for (bad, name) in [
        (d.join("nothing.wav"), "nothing.wav"),
        (not_wav, "notes.wav"),
    ] {
        let fresh = d.join(format!("work-{name}"));
        let o = bench_trace(&bad, &fresh, &[]);
        util::assert_clean_failure(&o, name);
        assert!(!fresh.exists(), "{name}: {} was written", fresh.display());
    }
}

/// Issue 33: `aim bench --trace` plans a recording by `aim process`'s one checked path: on a
/// 44.1 kHz WAV without a sidecar, the in-process stages run at the WAV's rate (said in the
/// header) and the warning is `aim process`'s own line.
#[test]
fn bench_trace_plans_at_the_wavs_rate_and_warns_without_a_sidecar() {
    let d = util::scratch("bench-44k");
    let text = std::fs::read_to_string(util::fixture("scenes/point.toml"))
        .unwrap()
        .replacen(
            "[acquisition]\n",
            "[acquisition]\nsample_rate = 44100.0\n",
            1,
        );
    let sc = d.join("p44.toml");
    std::fs::write(&sc, text).unwrap();
    let wav = util::simulate_to(&sc, &d.join("p44.wav"));
    std::fs::remove_file(wav.with_extension("json")).unwrap();
    let o = bench_trace(&wav, &d.join("work"), &["--looks", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.lines()
            .any(|l| l == "warning: no sidecar and no --start-s: acquisition defaults used"),
        "{err}"
    );
    let text = String::from_utf8_lossy(&o.stdout);
    // The WAV's rate (this scene has no direct path: sync times the echo, whose drift along the
    // swipe the checks may take for two clocks, as `aim process` does on it).
    assert!(text.contains("frames at 44100 Hz"), "{text}");
}

/// Issue 33: `aim bench --trace` times the chain `aim process` images with: on a two-device
/// recording (100 ppm, no start in the sidecar) it prints process's "two clocks" warning and its
/// in-process stages run at the corrected rate, which its header names (before, the stages ran
/// at the nominal 48 kHz without a word).
#[test]
fn bench_trace_times_the_clock_corrected_chain() {
    let d = util::scratch("bench-clock");
    let text = std::fs::read_to_string(util::fixture("scenes/point.toml"))
        .unwrap()
        .replacen("[acquisition]\n", "[acquisition]\nclock_ppm = 100.0\n", 1)
        // The speaker heard directly, as a real microphone hears it: sync times it.
        + "[interference.direct]\nlevel_db = 90.0\ndistance_m = 0.005\n";
    let sc = d.join("ck.toml");
    std::fs::write(&sc, text).unwrap();
    let wav = util::simulate_to(&sc, &d.join("ck.wav"));
    util::remove_start(&wav);
    let o = bench_trace(&wav, &d.join("work"), &["--looks", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.lines()
            .any(|l| l.starts_with("warning: two clocks: the recording runs +")),
        "{err}"
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let head = text.lines().next().unwrap_or_default();
    let rate: f64 = head
        .split("two clocks, imaged at ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("no corrected rate in the header: {head}"));
    // 48 kHz x (1 + 100 ppm), within the 1 ppm sync fits the period to.
    assert!((rate - 48_004.8).abs() < 0.05, "{rate} Hz: {head}");
    assert!(head.contains("frames at 48000 Hz"), "{head}");
}

/// Item 7 of issue 33: `aim calibrate room` on a recording without a sidecar says it uses the
/// acquisition defaults, as `aim process` does (before the mend it used them without a word).
#[test]
fn calibrate_room_warns_without_a_sidecar() {
    let d = scratch("room_nosidecar");
    let t = crate::util::simulate(&d, "point");
    std::fs::remove_file(t.with_extension("json")).unwrap();
    let o = aim(&["calibrate", "room", t.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: no sidecar") && err.contains("acquisition defaults used"),
        "{err}"
    );
}
