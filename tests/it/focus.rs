//! Focus and denoise end to end: `aim process --response` on traces simulated through a response.
use crate::util::{aim, assert_clean_failure, fixture, scratch};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn simulate(d: &Path, scene: &Path) -> PathBuf {
    crate::util::simulate_to(scene, &d.join("t.wav"))
}

fn process(wav: &Path, extra: &[&str]) -> Value {
    let mut flags = vec!["--looks", "1"];
    flags.extend_from_slice(extra);
    report(wav, &flags)
}

/// `aim process WAV --no-cancel --no-autofocus FLAGS`: the report it writes.
fn report(wav: &Path, flags: &[&str]) -> Value {
    let rep = wav.with_extension("json.out");
    let mut args = vec![
        "process",
        wav.to_str().unwrap(),
        "--no-cancel",
        "--no-autofocus",
        "--report",
        rep.to_str().unwrap(),
        "-q",
    ];
    args.extend_from_slice(flags);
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
    // with focus at least 6 dB lower than without, and at most -10 dB. Measured -6.5 -> -20.0 dB
    // (the default: equalise + CLEAN on this point-like scene).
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
    // The focused point stays on the truth (measured 0.28 mm off).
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

/// The ten responses the default is held to: the paper-like one, the six measured from the real
/// phones (fixtures/phones), and three parametric notches.
const RESPONSES: [&str; 10] = [
    "paper_like",
    "s4_ch0",
    "s4_ch1",
    "s5_ch0",
    "s5_ch1",
    "nexus6p_ch0",
    "nexus6p_ch1",
    "notch_10db",
    "notch_20db",
    "notch_30db",
];

/// A scene file: `base` (a fixture scene without a response) seen through `csv`, with overrides.
fn scene_through(d: &Path, base: &str, csv: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(fixture(&format!("scenes/{base}.toml"))).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("range_m") || extra.is_empty())
        .map(|l| format!("{l}\n"))
        .collect();
    let scene = d.join(format!("{base}.toml"));
    std::fs::write(
        &scene,
        format!("{text}{extra}\n[response]\ncsv = \"{}\"\n", csv.display()),
    )
    .unwrap();
    scene
}

fn cell(v: &Value) -> f64 {
    v["truth"]["islr_cell_y_db"].as_f64().unwrap()
}

fn peak_error(v: &Value) -> f64 {
    v["truth"]["peak_error_m"].as_f64().unwrap()
}

/// The bar on points, for every response: with the default focus the ISLR beyond one
/// range cell is at least 3 dB below no focus and no worse than a flat device's + 1.5 dB, and the
/// peak within 1 mm. Measured: no focus -9.3 to +0.6 dB, default -20.2 to -20.4 dB, flat -11.2 dB,
/// peak 0.23 to 0.27 mm.
#[test]
fn default_focus_sharpens_a_point_through_every_response() {
    let flat = process(
        &simulate(&scratch("focus-all-flat"), &fixture("scenes/point.toml")),
        &[],
    );
    for name in RESPONSES {
        let d = scratch(&format!("focus-all-point-{name}"));
        let csv = fixture(&format!("responses/{name}.csv"));
        let wav = simulate(&d, &scene_through(&d, "point", &csv, ""));
        let c = csv.to_str().unwrap();
        let plain = process(&wav, &["--response", c, "--no-focus"]);
        let def = process(&wav, &["--response", c]);
        assert_eq!(def["focus"]["method"], "auto", "{name}");
        assert_eq!(
            def["focus"]["mode"], "equalise+clean",
            "{name}: {}",
            def["focus"]
        );
        let (a, b, f) = (cell(&plain), cell(&def), cell(&flat));
        assert!(
            b <= a - 3.0 && b <= f + 1.5,
            "{name}: {a} -> {b} (flat {f})"
        );
        assert!(
            peak_error(&def) < 0.001,
            "{name}: peak {}",
            peak_error(&def)
        );
    }
}

/// The bar on extended objects, for every response: the five shapes at the default looks
/// and denoise, similarity (the mean over seeds 1 to 5) at least no focus minus 0.015, and the
/// focus gaining on average (the default equalises and keeps the looks). Seed by seed a chain's
/// own noise can exceed the focus's effect: with `contrast` (the default from issue 25's sixth
/// session) seed 1's triangle scores 0.853 through a flat device, where `morph` scored 0.879,
/// and the focus, which brings every response to the flat device's image, then reads -0.059
/// through the Galaxy S5 (whose unfocused image happens to score 0.912). Measured over seeds 1 to
/// 3: `contrast` worst -0.013 (the circle through the Nexus 6P's channel 0), mean +0.023;
/// `morph` -0.007 and +0.033 (on seed 1 alone, the bar this test had until then: -0.014 and
/// +0.022; at 3 x 3 looks with `cut` -0.006 and +0.020). `sides` (the default since issue 25's
/// ninth session) finds a side or not on a slightly different image, so its seed noise is
/// larger: over seeds 1 to 3 worst -0.0158 (the circle through the Nexus 6P's channel 0, and the
/// hollow rectangle through the paper-like response -0.0156), mean +0.020; over seeds 1 to 5,
/// the bar since then, worst -0.0097 (the same circle), mean +0.028.
#[test]
fn default_focus_never_hurts_the_shapes_through_any_response() {
    let mut gains = Vec::new();
    for name in RESPONSES {
        let csv = fixture(&format!("responses/{name}.csv"));
        let c = csv.to_str().unwrap();
        for shape in [
            "rectangle",
            "triangle",
            "diamond",
            "circle",
            "hollow_rectangle",
        ] {
            let mut gain = 0.0;
            for seed in 1..=5 {
                let d = scratch(&format!("focus-all-{shape}-{name}-{seed}"));
                let scene = scene_through(&d, shape, &csv, "");
                let text = std::fs::read_to_string(&scene).unwrap();
                assert!(text.contains("seed = 1\n"), "{shape}: no seed line");
                std::fs::write(
                    &scene,
                    text.replace("seed = 1\n", &format!("seed = {seed}\n")),
                )
                .unwrap();
                let wav = simulate(&d, &scene);
                let run = |extra: &[&str]| {
                    let mut flags = vec!["--response", c];
                    flags.extend_from_slice(extra);
                    report(&wav, &flags)
                };
                let plain = run(&["--no-focus"]);
                let def = run(&[]);
                assert_eq!(def["focus"]["mode"], "equalise", "{shape} {name} {seed}");
                let s = |v: &Value| v["truth"]["similarity"].as_f64().unwrap();
                gain += (s(&def) - s(&plain)) / 5.0;
            }
            assert!(
                gain >= -0.015,
                "{shape} through {name}: focus {gain:+.4} over seeds 1-5"
            );
            gains.push(gain);
        }
    }
    let mean = gains.iter().sum::<f64>() / gains.len() as f64;
    assert!(mean >= 0.01, "mean gain of focus {mean}: {gains:?}");
}

/// One grid: points off centre and a window not centred on the default range, through a real
/// phone's response and a 30 dB notch; the default's point within 1 mm of the truth.
fn point_on_truth_at(grid: &str) {
    let cases = [
        ("s4_ch1", "range_m = 0.40", [0.03, 0.42], None),
        (
            "nexus6p_ch1",
            "range_m = 0.40",
            [0.15, 0.51],
            Some([-0.12, 0.18, 0.42, 0.58]),
        ),
        ("notch_30db", "range_m = 0.30", [-0.08, 0.27], None),
        ("s5_ch0", "range_m = 0.60", [0.05, 0.63], None),
    ];
    for (name, range, at, window) in cases {
        let d = scratch(&format!("focus-grid-{grid}-{name}"));
        let csv = fixture(&format!("responses/{name}.csv"));
        let extra = format!(
            "[acquisition]\n{range}\n[[point]]\nx = {}\ny = {}\nreflectivity = 1.0\n",
            at[0], at[1]
        );
        let scene = d.join("p.toml");
        std::fs::write(
            &scene,
            format!(
                "name = \"p\"\nseed = 1\n{extra}\n[response]\ncsv = \"{}\"\n",
                csv.display()
            ),
        )
        .unwrap();
        let wav = simulate(&d, &scene);
        let range_m = range.trim_start_matches("range_m = ");
        let w: Vec<String> = window
            .map(|w| w.iter().map(|v| v.to_string()).collect())
            .unwrap_or_default();
        let mut args = vec!["--response", csv.to_str().unwrap(), "--grid", grid];
        args.extend(["--range-m", range_m]);
        if !w.is_empty() {
            args.push("--window");
            args.extend(w.iter().map(|s| s.as_str()));
        }
        let r = process(&wav, &args);
        assert_eq!(r["focus"]["mode"], "equalise+clean", "{grid} {name}");
        let e = peak_error(&r);
        assert!(e < 0.001, "{grid} {name} at {at:?}: peak {e} m off");
    }
}

#[test]
fn default_focus_puts_the_point_on_the_truth_at_161x101() {
    point_on_truth_at("161x101");
}

#[test]
fn default_focus_puts_the_point_on_the_truth_at_321x201() {
    point_on_truth_at("321x201");
}

#[test]
fn default_focus_puts_the_point_on_the_truth_at_641x401() {
    point_on_truth_at("641x401");
}

/// Hard responses: notches of 0 to 40 dB, a band 400 dB down (zero in f64 terms after the dB to
/// linear step: 1e-20), +-1 dB seeded random ripple on the paper-like response, and a CSV that
/// covers 12-18 kHz only. Each: the run succeeds, the image is finite, the gain stays within the
/// regulariser's 24 dB, and a warning says where the response cannot be inverted.
#[test]
fn focus_is_finite_and_bounded_on_hard_responses() {
    let d = scratch("focus-hard");
    let row = |f: f64, g: f64| format!("{f},{g:.4}\n");
    let mut cases: Vec<(String, String, bool)> = Vec::new();
    for depth in [0.0, 20.0, 40.0] {
        let mut t = String::from("freq_hz,gain_db\n");
        for i in 0..=140 {
            let f = 9000.0 + 100.0 * i as f64;
            let u = (f - 16000.0) / 900.0;
            t.push_str(&row(f, -depth * (-u * u).exp()));
        }
        cases.push((format!("notch{depth}"), t, depth > 30.0));
    }
    let mut dead = String::from("freq_hz,gain_db\n");
    for i in 0..=140 {
        let f = 9000.0 + 100.0 * i as f64;
        let g = if (15000.0..=17000.0).contains(&f) {
            -400.0
        } else {
            0.0
        };
        dead.push_str(&row(f, g));
    }
    cases.push(("dead".into(), dead, true));
    let mut ripple = String::from("freq_hz,gain_db\n");
    let mut s: u64 = 12345;
    let text = std::fs::read_to_string(fixture("responses/paper_like.csv")).unwrap();
    for l in text
        .lines()
        .filter(|l| l.chars().next().is_some_and(|c| c.is_ascii_digit()))
    {
        let mut it = l.split(',');
        let (f, g): (f64, f64) = (
            it.next().unwrap().parse().unwrap(),
            it.next().unwrap().parse().unwrap(),
        );
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (s >> 11) as f64 / (1u64 << 53) as f64;
        ripple.push_str(&row(f, g + 2.0 * u - 1.0));
    }
    cases.push(("ripple".into(), ripple, false));
    let mut part = String::from("freq_hz,gain_db\n");
    for i in 0..=60 {
        let f = 12000.0 + 100.0 * i as f64;
        part.push_str(&row(f, -6.0 * ((f - 15000.0) / 1000.0).cos()));
    }
    cases.push(("partial".into(), part, true));
    for (name, text, warns) in cases {
        let csv = d.join(format!("{name}.csv"));
        std::fs::write(&csv, text).unwrap();
        let wav = simulate(&d, &scene_through(&d, "point", &csv, ""));
        let npy = d.join(format!("{name}.npy"));
        let r = process(
            &wav,
            &[
                "--response",
                csv.to_str().unwrap(),
                "--npy",
                npy.to_str().unwrap(),
            ],
        );
        assert_eq!(r["focus"]["applied"], true, "{name}");
        let (_, _, img) = aim_audio::npy::read_npy_f32(&npy).unwrap();
        assert!(
            img.iter().all(|v| v.is_finite()),
            "{name}: non-finite image"
        );
        let gain = r["focus"]["equalise_max_gain_db"].as_f64().unwrap();
        assert!(gain <= 24.0 + 1e-6, "{name}: gain {gain} dB");
        let w = r["warnings"].to_string();
        let said = w.contains("cannot be inverted") || w.contains("covers");
        assert_eq!(said, warns, "{name}: warnings {w}");
        assert!(peak_error(&r) < 0.003, "{name}: peak {}", peak_error(&r));
    }
}
