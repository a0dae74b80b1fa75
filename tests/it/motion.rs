//! Motion errors end to end: a jittered trace's `autofocus.motion_m` follows the true range error
//! recorded in the sidecar, and the ideal trajectory gives an estimate near zero.
use crate::util::{fixture, scratch};
use serde_json::Value;
use std::path::Path;

/// One-way range error to the scene centre from the sidecar's true positions, detrended, m.
fn truth_error(positions: &[Value], range_m: f64, aperture_m: f64) -> Vec<f64> {
    let n = positions.len();
    let mut e: Vec<f64> = positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let q: Vec<f64> = p
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let x0 = -0.5 * aperture_m + aperture_m * i as f64 / (n - 1) as f64;
            let d = (q[0].powi(2) + (q[1] - range_m).powi(2) + q[2].powi(2)).sqrt();
            d - (x0 * x0 + range_m * range_m).sqrt()
        })
        .collect();
    let t: Vec<f64> = (0..n)
        .map(|i| 2.0 * i as f64 / (n - 1) as f64 - 1.0)
        .collect();
    let mean = e.iter().sum::<f64>() / n as f64;
    let slope =
        e.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>() / t.iter().map(|v| v * v).sum::<f64>();
    e.iter_mut()
        .zip(&t)
        .for_each(|(v, ti)| *v -= mean + slope * ti);
    e
}

/// `aim simulate` of `scene` into `d`, then `aim process --report --quiet` with `extra`: the
/// report.
fn simulate_and_process(d: &Path, scene: &Path, extra: &[&str]) -> Value {
    let wav = crate::util::simulate_to(scene, &d.join("t.wav"));
    crate::util::process_report(&wav, &d.join("r.json"), extra)
}

fn run(scene: &str, name: &str) -> (Vec<f64>, Vec<f64>) {
    let d = scratch(name);
    let r = simulate_and_process(&d, &fixture(scene), &["--no-focus"]);
    let est: Vec<f64> = r["autofocus"]["motion_m"]
        .as_array()
        .expect("motion_m")
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(est.len(), r["chirps"].as_u64().unwrap() as usize);
    let side: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("t.json")).unwrap()).unwrap();
    let pos = side["truth"]["positions"]
        .as_array()
        .expect("truth positions")
        .clone();
    let truth = truth_error(
        &pos,
        r["acquisition"]["range_m"].as_f64().unwrap(),
        r["acquisition"]["aperture_m"].as_f64().unwrap(),
    );
    (est, truth)
}

/// `a - b` without its second-order part, which autofocus cannot see (Theorem 1's R_s).
fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    aim_dsp::autofocus::remove_poly(&d, 2)
}

fn rms(a: &[f64]) -> f64 {
    (a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn jitter_is_recovered_from_three_points() {
    let (est, truth) = run("scenes/three_points_jitter.toml", "mot3");
    assert!(
        rms(&truth) > 1e-3,
        "the fixture should jitter: {}",
        rms(&truth)
    );
    let err = diff(&est, &truth);
    // The 6 mm along-track jitter moves each point's range by x_p dx / R (1.5 mm at x = 0.10): the
    // truth is the error towards the centre, which no point sees exactly.
    assert!(
        rms(&err) < 0.45 * rms(&truth),
        "error {} of {}",
        rms(&err),
        rms(&truth)
    );
}

#[test]
fn jitter_is_recovered_from_a_rough_rectangle() {
    let (est, truth) = run("scenes/rectangle_jitter.toml", "motrect");
    let err = diff(&est, &truth);
    assert!(
        rms(&err) < 0.4 * rms(&truth),
        "error {} of {}",
        rms(&err),
        rms(&truth)
    );
}

#[test]
fn ideal_trajectory_gives_near_zero() {
    let (est, truth) = run("scenes/three_points.toml", "mot0");
    assert!(rms(&truth) < 1e-12);
    // Issue 29's bar: at most 0.1 mm (0.06 rad at 16 kHz) applied to a steady swipe.
    assert!(rms(&est) <= 1e-4, "{}", rms(&est));
}

/// Similarity to the ground truth of a hollow rectangle (seed `seed`, with or without the paper's
/// jitter) imaged by `aim process` with `extra` options.
fn hollow_similarity(seed: u64, jitter: bool, extra: &[&str]) -> f64 {
    let d = scratch(&format!("hollow-{seed}-{jitter}-{}", extra.join("")));
    let scene = d.join("s.toml");
    let motion = if jitter {
        "[motion.jitter]\nsd_m = [0.006, 0.002, 0.002]\n"
    } else {
        ""
    };
    std::fs::write(
        &scene,
        format!("seed = {seed}\n[[shape]]\nkind = \"hollow_rectangle\"\n{motion}"),
    )
    .unwrap();
    let r = simulate_and_process(&d, &scene, extra);
    r["truth"]["similarity"].as_f64().expect("similarity")
}

#[test]
fn strips_bring_a_jittered_hollow_rectangle_to_its_ideal() {
    // The along-track jitter (6 mm) moves the two side walls' paths by opposite amounts; one range
    // error per chirp (the paper's MPGA) leaves the frame blurred into its hole.
    let (mut ideal, mut paper, mut ours) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 1..=3 {
        // The ideal image with the paper's MPGA, so that the stage cannot hide a cost to clean
        // scenes in the reference.
        ideal.push(hollow_similarity(
            seed,
            false,
            &["--space-variant-bands", "0"],
        ));
        paper.push(hollow_similarity(
            seed,
            true,
            &["--space-variant-bands", "0"],
        ));
        ours.push(hollow_similarity(seed, true, &[]));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (i, p, o) = (mean(&ideal), mean(&paper), mean(&ours));
    // The strips win back at least half of what the jitter cost the paper's MPGA. (Until issue
    // 25 the bar was "within 0.05 of the ideal" at 3 x 3 looks: gap 0.034, half-loss share 59 %;
    // at one look the ideal rose to 0.895 and a residual phase error costs more: gap 0.055,
    // share 55 %, the strips' gain over the paper's MPGA 0.049 -> 0.066; with `contrast`, the
    // default since issue 25's sixth session: ideal 0.898, paper's MPGA 0.769, strips 0.846,
    // share 60 %, gap 0.052.)
    assert!(
        o - p >= 0.5 * (i - p) && i - o <= 0.06,
        "ideal {ideal:?}, paper's MPGA {paper:?}, with strips {ours:?}"
    );
    assert!(o > p + 0.02, "paper's MPGA {paper:?}, with strips {ours:?}");
}
