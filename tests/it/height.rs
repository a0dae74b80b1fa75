//! The two-mic height map through `aim process` (issue 27, docs/height.md): `--height-npy`,
//! `--height-png`, `--ply` and `--mic-positions` on a simulated two-channel recording, and the
//! recordings and flags it refuses.
use crate::util::{aim, assert_clean_failure, fixture, scratch, simulate_to};
use std::path::Path;

/// The two squares of fixtures/scenes/height_squares.toml at another seed than the one tuned on.
fn squares(d: &Path, seed: u64) -> std::path::PathBuf {
    let text = std::fs::read_to_string(fixture("scenes/height_squares.toml")).unwrap();
    let scene = d.join("squares.toml");
    std::fs::write(&scene, text.replace("seed = 1", &format!("seed = {seed}"))).unwrap();
    simulate_to(&scene, &d.join("squares.wav"))
}

fn median(mut v: Vec<f64>) -> f64 {
    assert!(!v.is_empty(), "no confident pixel");
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the height outputs on `wav` with `extra` flags; returns (left, right) squares' median z
/// (x < 0, x > 0 over the confident pixels) and the report.
fn heights(d: &Path, wav: &Path, extra: &[&str]) -> (f64, f64, serde_json::Value) {
    let p = |n: &str| d.join(n).to_str().unwrap().to_string();
    let (h, png, ply, im, rep) = (p("h.npy"), p("h.png"), p("h.ply"), p("i.npy"), p("r.json"));
    let mut args = vec![
        "process",
        wav.to_str().unwrap(),
        "--height-npy",
        &h,
        "--height-png",
        &png,
        "--ply",
        &ply,
        "--npy",
        &im,
        "--report",
        &rep,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = aim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (r, c, z) = aim_audio::npy::read_npy_f32(Path::new(&h)).unwrap();
    let (ri, ci, _) = aim_audio::npy::read_npy_f32(Path::new(&im)).unwrap();
    assert_eq!((r, c), (ri, ci), "the height map is on the image's grid");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    let w = &report["image"];
    let (x0, x1) = (w["x_m"][0].as_f64().unwrap(), w["x_m"][1].as_f64().unwrap());
    let x = |col: usize| x0 + (x1 - x0) * col as f64 / (c - 1) as f64;
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for (i, &v) in z.iter().enumerate() {
        if v.is_finite() {
            if x(i % c) < 0.0 {
                &mut left
            } else {
                &mut right
            }
            .push(v as f64);
        }
    }
    let finite = left.len() + right.len();
    assert_eq!(
        report["height"]["confident"], finite,
        "report counts the map's pixels"
    );
    // The point cloud holds exactly the confident pixels, one line each after the header.
    let cloud = std::fs::read_to_string(&ply).unwrap();
    assert!(
        cloud.contains(&format!("element vertex {finite}\n")),
        "{}",
        &cloud[..200]
    );
    assert_eq!(
        cloud.lines().skip_while(|l| *l != "end_header").count() - 1,
        finite
    );
    let pic = image::open(&png).unwrap();
    assert!(pic.width() as usize > c, "a picture with axes and a legend");
    (median(left), median(right), report)
}

/// Issue 27's second bar through the command line, on a seed not tuned on: two squares at
/// z = -5 and +5 cm each come back within 1.5 cm, the mics taken from the sidecar. Without the
/// sidecar's mics, `--mic-positions` with the same positions gives the very same map, and without
/// either the run is refused; the flag's positions are the ones used (reported).
#[test]
fn two_squares_heights_from_the_sidecar_and_from_the_flag() {
    let d = scratch("height-squares");
    let wav = squares(&d, 7);
    let (l, r, report) = heights(&d, &wav, &[]);
    assert!(
        (l + 0.05).abs() < 0.015 && (r - 0.05).abs() < 0.015,
        "medians {l} {r}"
    );
    assert_eq!(report["height"]["mics_m"][1][2], 0.14, "the sidecar's mics");
    assert!(report["timings_ms"]["height"].as_f64().unwrap() > 0.0);
    let from_sidecar = std::fs::read(d.join("h.npy")).unwrap();
    // The sidecar without its mics: the flag alone carries the geometry.
    let mut side = aim_audio::Sidecar::load_for(&wav).unwrap().unwrap();
    side.mics_m = None;
    side.save_for(&wav).unwrap();
    let h = d.join("h2.npy");
    let o = aim(&[
        "process",
        wav.to_str().unwrap(),
        "--height-npy",
        h.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, "--mic-positions");
    let (l2, r2, report2) = heights(&d, &wav, &["--mic-positions", "0,0,0;0,0,0.14"]);
    assert_eq!((l2, r2), (l, r));
    assert_eq!(
        std::fs::read(d.join("h.npy")).unwrap(),
        from_sidecar,
        "the same map"
    );
    assert_eq!(report2["height"]["mics_m"], report["height"]["mics_m"]);
    // Another baseline is the one used: reported, and a different map.
    let o = aim(&[
        "process",
        wav.to_str().unwrap(),
        "--height-npy",
        h.to_str().unwrap(),
        "--mic-positions",
        "0,0,0;0,0,0.10",
        "--report",
        d.join("r3.json").to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r3: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r3.json")).unwrap()).unwrap();
    assert_eq!(r3["height"]["mics_m"][1][2], 0.10);
    assert_ne!(std::fs::read(&h).unwrap(), from_sidecar);
    std::fs::remove_dir_all(&d).unwrap();
}

/// What the height outputs refuse, each in one line with nothing written: a one-mic recording,
/// a malformed or single `--mic-positions`, a mic out of range, `--stream`, a batch.
#[test]
fn height_outputs_refuse_what_they_cannot_use() {
    let d = scratch("height-bad");
    let mono = simulate_to(&fixture("scenes/point.toml"), &d.join("mono.wav"));
    let two = squares(&d, 3);
    let h = d.join("h.npy");
    let hs = h.to_str().unwrap();
    let run = |wav: &Path, extra: &[&str]| {
        let mut args = vec!["process", wav.to_str().unwrap(), "--height-npy", hs];
        args.extend_from_slice(extra);
        aim(&args)
    };
    assert_clean_failure(&run(&mono, &[]), "two mics");
    assert_clean_failure(
        &run(&mono, &["--mic-positions", "0,0,0;0,0,0.14"]),
        "two mics",
    );
    assert_clean_failure(&run(&two, &["--mic-positions", "0,0"]), "--mic-positions");
    assert_clean_failure(
        &run(&two, &["--mic-positions", "0,0,0"]),
        "two mic positions",
    );
    assert_clean_failure(
        &run(&two, &["--mic-positions", "0,0,0;0,0,9"]),
        "out of range",
    );
    assert_clean_failure(&run(&two, &["--stream"]), "--stream");
    assert_clean_failure(
        &run(&two, &["--out-dir", d.to_str().unwrap()]),
        "do not apply",
    );
    assert!(!h.exists(), "nothing written on a refusal");
    std::fs::remove_dir_all(&d).unwrap();
}

/// With the start given (the sidecar's), the map runs beside the chain and says so in the report;
/// the squares come back within 1.5 cm (issue 27's second bar) on another seed than the others.
#[test]
fn the_map_runs_beside_the_chain_from_a_given_start() {
    let d = scratch("height-beside");
    let wav = squares(&d, 11);
    let (l, r, report) = heights(&d, &wav, &[]);
    assert_eq!(report["sync"]["source"], "given");
    assert_eq!(report["height"]["beside_chain"], true);
    assert!(
        (l + 0.05).abs() < 0.015 && (r - 0.05).abs() < 0.015,
        "medians {l} {r}"
    );
}
