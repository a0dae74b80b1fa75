//! Is there motion to correct? The autofocus's motion test on still and jittered swipes of ten
//! scenes (issue 29): its calibration and its check, one line per trace.
//!
//! `cargo run --profile test -p aim-lab --bin motion_detect -- calibrate [first_seed] [seeds]`
//! (the still swipes' correlations and their 99th percentile) or `-- check [first_seed] [seeds]`
//! (the pipeline's default against no autofocus, on new seeds).
use aim_dsp::autofocus::{motion_test, remove_poly, theorem1, STILL_THRESHOLD};
use aim_dsp::dechirp::{dechirp_with, DechirpMode, IfMatrix};
use aim_dsp::fft::Fft;
use aim_dsp::metrics::correlation;
use aim_dsp::pipeline::run;
use aim_dsp::pipeline::Config;
use aim_sim::motion::JitterSpec;
use aim_sim::{parse_scene, simulate, Scene};

/// The ten scenes: seven shapes, a bar, one point and three points (ideal trajectory).
pub const SCENES: [&str; 10] = [
    "rectangle",
    "triangle",
    "diamond",
    "circle",
    "hollow_rectangle",
    "gun",
    "cleaver",
    "bar",
    "point",
    "three_points",
];

fn scene(name: &str, seed: u64) -> Scene {
    let text = if name == "bar" {
        "name = \"bar\"\nseed = 1\n[acquisition]\nrange_m = 0.40\n[[shape]]\nkind = \"bar\"\ncenter = [0.0, 0.40]\ndensity_per_cm2 = 1.0\n".to_string()
    } else {
        let p = format!("{}/fixtures/scenes/{name}.toml", aim_lab::ROOT);
        std::fs::read_to_string(&p).expect("fixture")
    };
    let mut sc = parse_scene(&text).expect("scene");
    sc.seed = seed;
    sc
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

fn ifm_of(sim: &aim_sim::Simulated) -> IfMatrix {
    let acq = &sim.acq;
    let cfg = Config::new(acq.clone());
    let mut fft = Fft::new();
    dechirp_with(
        &sim.samples,
        acq,
        acq.start_s.unwrap_or(0.2),
        &acq.nominal_positions(),
        &cfg.window,
        DechirpMode::Exact,
        &mut fft,
    )
    .expect("dechirp")
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Per trace: the test's correlation and common motion, still and jittered; the 99th
/// percentile of the still correlations (the false-alarm threshold) and the detection rate.
fn calibrate(first: u64, seeds: u64) {
    println!("scene seed moving statistic estimate_mm theorem1_rms_mm");
    let (mut still, mut hits, mut total) = (Vec::new(), 0usize, 0usize);
    for name in SCENES {
        for seed in first..first + seeds {
            for moving in [false, true] {
                let mut sc = scene(name, seed);
                if moving {
                    sc.motion.jitter = Some(JitterSpec::default());
                }
                let sim = simulate(&sc).expect("sim");
                let ifm = ifm_of(&sim);
                let c = sim.acq.sound_speed;
                let t = motion_test(&ifm, c, sim.acq.chirp.centre(), &mut Fft::new()).expect("t");
                let e = remove_poly(&theorem1(&ifm, c).expect("e"), 2);
                println!(
                    "{name} {seed} {} {:.3} {:.4} {:.4}",
                    moving as u8,
                    t.statistic,
                    t.estimate_rms_m * 1e3,
                    rms(&e) * 1e3
                );
                if moving {
                    total += 1;
                    hits += t.motion as usize;
                } else {
                    still.push(t.statistic);
                }
            }
        }
    }
    let n = still.len();
    println!(
        "still statistic: 99th percentile {:.3}, max {:.3} ({n} traces); jitter detected {hits} of {total} (threshold {STILL_THRESHOLD})",
        quantile(&mut still.clone(), 0.99),
        quantile(&mut still, 1.0)
    );
}

/// The pipeline with its default autofocus against `--autofocus none` on still swipes (applied
/// motion, image correlation) and on jittered ones (whether it corrected).
fn check(first: u64, seeds: u64) {
    println!("scene seed moving applied_mm corr_with_none corrected");
    let (mut worst_mm, mut worst_corr, mut missed, mut total) = (0.0f64, 1.0f64, 0usize, 0usize);
    for name in SCENES {
        for seed in first..first + seeds {
            for moving in [false, true] {
                let mut sc = scene(name, seed);
                if moving {
                    sc.motion.jitter = Some(JitterSpec::default());
                }
                let sim = simulate(&sc).expect("sim");
                let mut cfg = Config::new(sim.acq.clone());
                cfg.cancel.method = None;
                let with = run(&sim.samples, &cfg).expect("run");
                cfg.autofocus = None;
                let none = run(&sim.samples, &cfg).expect("run");
                let af = with.report.autofocus.expect("ran");
                let applied = rms(&af.motion_m);
                let corr = correlation(&with.image.data, &none.image.data);
                let corrected = af.motion_test.is_none_or(|t| t.motion);
                println!(
                    "{name} {seed} {} {:.4} {:.5} {}",
                    moving as u8,
                    applied * 1e3,
                    corr,
                    corrected as u8
                );
                if moving {
                    total += 1;
                    missed += (!corrected) as usize;
                } else {
                    worst_mm = worst_mm.max(applied);
                    worst_corr = worst_corr.min(corr);
                }
            }
        }
    }
    println!(
        "still: applied motion at most {:.4} mm rms, image correlation with none at least {:.5}; jitter: not corrected {missed} of {total}",
        worst_mm * 1e3,
        worst_corr
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, d: u64| args.get(i).and_then(|v| v.parse().ok()).unwrap_or(d);
    match args.first().map(String::as_str) {
        Some("check") => check(num(1, 101), num(2, 3)),
        _ => calibrate(num(1, 1), num(2, 20)),
    }
}
