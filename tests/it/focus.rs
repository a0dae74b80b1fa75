//! Focus and denoise end to end: `aim process --response` on traces simulated through a response.
use crate::util::{aim, assert_clean_failure, fixture, scratch};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn simulate(d: &Path, scene: &Path) -> PathBuf {
    let wav = d.join("t.wav");
    let o = aim(&[
        "simulate",
        scene.to_str().unwrap(),
        "-o",
        wav.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    wav
}

fn process(wav: &Path, extra: &[&str]) -> Value {
    let rep = wav.with_extension("json.out");
    let mut args = vec![
        "process",
        wav.to_str().unwrap(),
        "--looks",
        "1",
        "--no-cancel",
        "--no-autofocus",
        "--report",
        rep.to_str().unwrap(),
        "-q",
    ];
    args.extend_from_slice(extra);
    let o = aim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap()
}

#[test]
fn focus_lowers_the_range_sidelobes_of_a_point_through_a_paper_like_response() {
    let d = scratch("focus-point");
    let wav = simulate(&d, &fixture("scenes/point_response.toml"));
    let resp = fixture("responses/paper_like.csv");
    let plain = process(&wav, &[]);
    let warnings = plain["warnings"].to_string();
    assert!(warnings.contains("no --response"), "{warnings}");
    assert_eq!(plain["focus"]["applied"], false);
    let focused = process(&wav, &["--response", resp.to_str().unwrap()]);
    assert_eq!(focused["focus"]["applied"], true);
    assert!(focused["timings_ms"]["focus"].as_f64().unwrap() > 0.0);
    // The bar, on its own definition (energy beyond one range cell over the main lobe):
    // with focus at least 6 dB lower than without, and at most -10 dB. Measured -6.5 -> -15.3 dB.
    let (a, b) = (
        plain["truth"]["islr_cell_y_db"].as_f64().unwrap(),
        focused["truth"]["islr_cell_y_db"].as_f64().unwrap(),
    );
    assert!(
        b <= a - 6.0 && b <= -10.0,
        "ISLR beyond one cell {a} -> {b}"
    );
    let (a, b) = (
        plain["truth"]["islr_y_db"].as_f64().unwrap(),
        focused["truth"]["islr_y_db"].as_f64().unwrap(),
    );
    assert!(b < a - 6.0, "ISLR (first minima) {a} -> {b}");
    // The focused point stays on the truth (measured 0.3 mm off with the rendered point response).
    assert!(focused["truth"]["peak_error_m"].as_f64().unwrap() < 0.004);
    let off = process(&wav, &["--response", resp.to_str().unwrap(), "--no-focus"]);
    assert_eq!(off["focus"]["applied"], false);
}

#[test]
fn a_malformed_response_csv_is_one_clear_line() {
    let d = scratch("focus-badcsv");
    let wav = simulate(&d, &fixture("scenes/point.toml"));
    let bad = d.join("bad.csv");
    std::fs::write(&bad, "freq_hz,gain_db\n10000,0\n12000,abc\n").unwrap();
    let o = aim(&[
        "process",
        wav.to_str().unwrap(),
        "--response",
        bad.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, "bad.csv");
    let missing = d.join("missing.csv");
    let o = aim(&[
        "process",
        wav.to_str().unwrap(),
        "--response",
        missing.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, "missing.csv");
}

/// A 30 dB notch, and a response that is zero (-300 dB) over 15-17 kHz: the scene and the focus
/// both use it; the run must succeed with a finite image and the point where it is.
#[test]
fn focus_is_stable_with_a_deep_notch_and_a_dead_band() {
    let d = scratch("focus-notch");
    let notch = d.join("notch.csv");
    let dead = d.join("dead.csv");
    let mut a = String::from("freq_hz,gain_db\n");
    let mut b = a.clone();
    for i in 0..=140 {
        let f = 9000.0 + 100.0 * i as f64;
        let u = (f - 16000.0) / 400.0;
        a.push_str(&format!("{f},{:.3}\n", -30.0 * (-u * u).exp()));
        let g = if (15000.0..=17000.0).contains(&f) {
            -300.0
        } else {
            0.0
        };
        b.push_str(&format!("{f},{g}\n"));
    }
    std::fs::write(&notch, a).unwrap();
    std::fs::write(&dead, b).unwrap();
    for csv in [&notch, &dead] {
        let scene = d.join("s.toml");
        let text = std::fs::read_to_string(fixture("scenes/point.toml")).unwrap();
        std::fs::write(
            &scene,
            format!("{text}\n[response]\ncsv = \"{}\"\n", csv.display()),
        )
        .unwrap();
        let wav = simulate(&d, &scene);
        let r = process(&wav, &["--response", csv.to_str().unwrap()]);
        assert_eq!(r["focus"]["applied"], true);
        let (_, _, img) = {
            let npy = d.join("i.npy");
            let o = aim(&[
                "process",
                wav.to_str().unwrap(),
                "--looks",
                "1",
                "--no-cancel",
                "--no-autofocus",
                "--response",
                csv.to_str().unwrap(),
                "--npy",
                npy.to_str().unwrap(),
                "-q",
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            aim_audio::npy::read_npy_f32(&npy).unwrap()
        };
        assert!(img.iter().all(|v| v.is_finite()));
        let e = r["truth"]["peak_error_m"].as_f64().unwrap();
        assert!(e < 0.01, "{}: peak error {e}", csv.display());
    }
}

#[test]
fn equalise_brings_a_point_through_a_paper_like_response_close_to_a_flat_device() {
    let d = scratch("focus-equalise");
    let wav = simulate(&d, &fixture("scenes/point_response.toml"));
    let flat_wav = simulate(
        &scratch("focus-equalise-flat"),
        &fixture("scenes/point.toml"),
    );
    let resp = fixture("responses/paper_like.csv");
    let cell = |v: &Value| v["truth"]["islr_cell_y_db"].as_f64().unwrap();
    let plain = process(&wav, &[]);
    let flat = process(&flat_wav, &[]);
    let eq = process(
        &wav,
        &["--response", resp.to_str().unwrap(), "--focus", "equalise"],
    );
    assert_eq!(eq["focus"]["mode"], "equalise");
    assert!(eq["focus"]["equalise_max_gain_db"].as_f64().unwrap() > 6.0);
    // Measured: -6.5 (response) -> -10.6 dB (equalised), flat device -11.2 dB.
    let (a, b, f) = (cell(&plain), cell(&eq), cell(&flat));
    assert!(b < a - 3.0 && (b - f).abs() < 1.5, "{a} -> {b} (flat {f})");
    assert!(eq["truth"]["peak_error_m"].as_f64().unwrap() < 0.003);
}
