//! Issue 29's bar 2: every autofocus family on the same traces. The paper's jitter (6/2/2 mm) on
//! rough shapes (rectangle, triangle, diamond) and points (point, three points): median |phase
//! error| at 16 kHz and the correlation of the estimate with the true motion (constant and linear
//! removed from both, the metric; truth = the path change to the scene centre), and each
//! method's time; on the same scenes still (no jitter), the phantom motion each estimates. The
//! motion test is off here: this measures the estimators themselves.
//!
//! `cargo run --profile test -p aim-lab --bin motion_methods -- FIRST_SEED COUNT [still]`;
//! AIM_MD_APERTURES and AIM_ENTROPY_ITERS override the two new methods' defaults (tuning).
use aim_dsp::autofocus::{
    autofocus_with, map_drift, min_entropy, AutofocusMethod, AutofocusOptions, MAP_DRIFT_ROUNDS,
};
use aim_dsp::dechirp::{dechirp_with, DechirpMode};
use aim_dsp::fft::Fft;
use aim_dsp::pipeline::Config;
use aim_sim::motion::{detrend_order, range_error, JitterSpec};
use aim_sim::{parse_scene, simulate, Scene};
use std::f64::consts::PI;
use std::time::Instant;

const ROUGH: [&str; 3] = ["rectangle", "triangle", "diamond"];
const POINTS: [&str; 2] = ["point", "three_points"];

fn scene(name: &str, seed: u64, jitter: bool) -> Scene {
    let p = format!("{}/fixtures/scenes/{name}.toml", aim_lab::ROOT);
    let mut sc = parse_scene(&std::fs::read_to_string(&p).expect("fixture")).expect("scene");
    sc.seed = seed;
    sc.motion.jitter = jitter.then(JitterSpec::default);
    sc
}

fn env_usize(name: &str) -> Option<usize> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt().max(1e-300)
}

/// How a variant runs: the pipeline's autofocus with options, or a research variant here.
#[derive(Clone, Copy)]
enum Run {
    Opts(AutofocusOptions),
    /// Minimum entropy keeping the quadratic (order 1 removed), after the paper's MPGA or not.
    EntropyKeepQuadratic {
        after_mpga: bool,
        iterations: usize,
    },
    /// Map drift keeping the quadratic, this many sub-apertures.
    MapDriftKeepQuadratic(usize),
    /// No estimator: the truth with its quadratic removed (what any method that removes the
    /// quadratic, MPGA's R_s, is left with at best).
    TruthNoQuadratic,
}

/// The variants: label and how they run (the motion test off).
fn variants() -> Vec<(&'static str, Run)> {
    let base = |m| {
        let mut o = AutofocusOptions {
            detect: false,
            ..AutofocusOptions::new(m)
        };
        if let Some(a) = env_usize("AIM_MD_APERTURES") {
            o.map_drift_apertures = a;
        }
        if let Some(i) = env_usize("AIM_ENTROPY_ITERS") {
            o.entropy_iterations = i;
        }
        o
    };
    let paper = |m| AutofocusOptions {
        space_variant_bands: 0,
        ..base(m)
    };
    let iters = env_usize("AIM_ENTROPY_ITERS").unwrap_or(100);
    vec![
        ("truth, quadratic removed (floor)", Run::TruthNoQuadratic),
        ("PGA", Run::Opts(base(AutofocusMethod::Pga))),
        (
            "MPGA, paper (no strips)",
            Run::Opts(paper(AutofocusMethod::Mpga)),
        ),
        (
            "MPGA + strips (default)",
            Run::Opts(base(AutofocusMethod::Mpga)),
        ),
        ("minimum entropy", Run::Opts(base(AutofocusMethod::Entropy))),
        ("map drift", Run::Opts(base(AutofocusMethod::MapDrift))),
        (
            "MPGA + strips, then entropy",
            Run::Opts(base(AutofocusMethod::MpgaEntropy)),
        ),
        (
            "MPGA paper, then entropy",
            Run::Opts(paper(AutofocusMethod::MpgaEntropy)),
        ),
        (
            "entropy keeping the quadratic",
            Run::EntropyKeepQuadratic {
                after_mpga: false,
                iterations: iters,
            },
        ),
        (
            "MPGA paper, then entropy keeping the quadratic",
            Run::EntropyKeepQuadratic {
                after_mpga: true,
                iterations: iters,
            },
        ),
        (
            "map drift keeping the quadratic, 2 apertures",
            Run::MapDriftKeepQuadratic(2),
        ),
        (
            "map drift keeping the quadratic, 3 apertures",
            Run::MapDriftKeepQuadratic(3),
        ),
    ]
}

struct Acc {
    phase: Vec<f64>,
    corr: Vec<f64>,
    phantom: Vec<f64>,
    ms: Vec<f64>,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let first: u64 = args.get(1).and_then(|v| v.parse().ok()).unwrap_or(1);
    let count: u64 = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(5);
    let still = args.get(3).is_some_and(|v| v == "still");
    let vars = variants();
    let mut acc: Vec<[Acc; 2]> = vars
        .iter()
        .map(|_| {
            [0, 1].map(|_| Acc {
                phase: vec![],
                corr: vec![],
                phantom: vec![],
                ms: vec![],
            })
        })
        .collect();
    for (g, group) in [&ROUGH[..], &POINTS[..]].iter().enumerate() {
        for name in group.iter() {
            for seed in first..first + count {
                let sc = scene(name, seed, !still);
                let sim = simulate(&sc).expect("sim");
                let acq = &sim.acq;
                let cfg = Config::new(acq.clone());
                let mut fft = Fft::new();
                let ifm0 = dechirp_with(
                    &sim.samples,
                    acq,
                    acq.start_s.unwrap_or(0.2),
                    &acq.nominal_positions(),
                    &cfg.window,
                    DechirpMode::Exact,
                    &mut fft,
                )
                .expect("dechirp");
                let mut truth = range_error(&sim.positions, acq);
                detrend_order(&mut truth, false);
                let k = 4.0 * PI * 16_000.0 / acq.sound_speed;
                for (v, (_, run)) in vars.iter().enumerate() {
                    let mut ifm = ifm0.clone();
                    let t0 = Instant::now();
                    let c = acq.sound_speed;
                    let motion = match *run {
                        Run::Opts(o) => {
                            autofocus_with(&mut ifm, acq, &cfg.window, &o, &mut fft)
                                .expect("autofocus")
                                .motion_m
                        }
                        Run::EntropyKeepQuadratic {
                            after_mpga,
                            iterations,
                        } => {
                            let mut m0 = vec![0.0; acq.n_chirps];
                            if after_mpga {
                                let o = AutofocusOptions {
                                    detect: false,
                                    space_variant_bands: 0,
                                    ..AutofocusOptions::new(AutofocusMethod::Mpga)
                                };
                                m0 = autofocus_with(&mut ifm, acq, &cfg.window, &o, &mut fft)
                                    .expect("mpga")
                                    .motion_m;
                            }
                            let e = min_entropy(&mut ifm, c, iterations, 1, &mut fft).expect("e");
                            m0.iter().zip(&e.motion_m).map(|(a, b)| a + b).collect()
                        }
                        Run::MapDriftKeepQuadratic(a) => {
                            map_drift(&mut ifm, c, a, MAP_DRIFT_ROUNDS, 1, &mut fft)
                                .expect("md")
                                .motion_m
                        }
                        Run::TruthNoQuadratic => {
                            let mut t = truth.clone();
                            detrend_order(&mut t, true);
                            t
                        }
                    };
                    let ms = t0.elapsed().as_secs_f64() * 1e3;
                    let mut est = motion;
                    detrend_order(&mut est, false);
                    let a = &mut acc[v][g];
                    a.ms.push(ms);
                    if still {
                        let rms =
                            (est.iter().map(|x| x * x).sum::<f64>() / est.len() as f64).sqrt();
                        a.phantom.push(rms * 1e3);
                    } else {
                        let mut r: Vec<f64> =
                            est.iter().zip(&truth).map(|(e, t)| k * (e - t)).collect();
                        detrend_order(&mut r, false);
                        a.phase.extend(r.iter().map(|x| x.abs()));
                        a.corr.push(pearson(&est, &truth));
                    }
                }
            }
        }
    }
    println!(
        "seeds {first}..{}, {}; rough = rectangle/triangle/diamond, points = point/three_points",
        first + count - 1,
        if still {
            "still"
        } else {
            "paper's jitter 6/2/2 mm"
        }
    );
    if still {
        println!(
            "| method | rough: phantom mm rms, median / max | points: median / max | ms median |"
        );
        println!("|---|---|---|---|");
    } else {
        println!("| method | rough: median phase err rad | rough: corr median / min | points: phase rad | points: corr median / min | ms median |");
        println!("|---|---|---|---|---|---|");
    }
    for (v, (label, _)) in vars.iter().enumerate() {
        let [r, p] = &mut acc[v];
        let mut ms: Vec<f64> = r.ms.iter().chain(&p.ms).cloned().collect();
        let ms = median(&mut ms);
        let mn = |x: &[f64]| x.iter().cloned().fold(f64::INFINITY, f64::min);
        let mx = |x: &[f64]| x.iter().cloned().fold(0.0, f64::max);
        if still {
            println!(
                "| {label} | {:.3} / {:.3} | {:.3} / {:.3} | {ms:.2} |",
                median(&mut r.phantom.clone()),
                mx(&r.phantom),
                median(&mut p.phantom.clone()),
                mx(&p.phantom)
            );
        } else {
            println!(
                "| {label} | {:.3} | {:.3} / {:.3} | {:.3} | {:.3} / {:.3} | {ms:.2} |",
                median(&mut r.phase),
                median(&mut r.corr.clone()),
                mn(&r.corr),
                median(&mut p.phase),
                median(&mut p.corr.clone()),
                mn(&p.corr)
            );
        }
    }
}
