//! Issue 29's bar 2: every autofocus family on the same traces. The paper's jitter (6/2/2 mm) on
//! rough shapes (rectangle, triangle, diamond) and points (point, three points): median |phase
//! error| at 16 kHz and the correlation of the estimate with the true motion (constant and linear
//! removed from both, the metric; truth = the path change to the scene centre), and each
//! method's time; on the same scenes still (no jitter), the phantom motion each estimates. The
//! motion test is off here: this measures the estimators themselves.
//!
//! `cargo run --profile test -p aim-lab --bin motion_methods -- FIRST_SEED COUNT [still]`;
//! AIM_MD_APERTURES and AIM_ENTROPY_ITERS override the two new methods' defaults (tuning).
use aim_dsp::autofocus::correct;
use aim_dsp::autofocus::{
    autofocus_with, map_drift, min_entropy, AutofocusMethod, AutofocusOptions, MAP_DRIFT_ROUNDS,
};
use aim_dsp::dechirp::{dechirp_with, DechirpMode, IfMatrix};
use aim_dsp::fft::Fft;
use aim_dsp::geometry::{Acquisition, Window};
use aim_dsp::pipeline::Config;
use aim_dsp::rma::{rma, RmaOptions};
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
    /// MPGA (default options) plus the truth's quadratic: what recovering the quadratic alone
    /// would give (an oracle, not a method).
    MpgaTruthQuadratic,
    /// MPGA (default options), then the quadratic alone chosen by the focused RMA image's
    /// entropy (true) or its sharpness sum |I|^4 (false): a 1-D search.
    MpgaFocusQuadratic(bool),
    /// MPGA (default options), then the quadratic of Theorem 1 on the corrected data less the
    /// scene's own curvature predicted from the range profile (each range's echo energy times its
    /// path difference to the scene centre's, on the nominal positions).
    MpgaSceneCurvature,
    /// No estimator: the truth with its quadratic removed (what any method that removes the
    /// quadratic, MPGA's R_s, is left with at best).
    TruthNoQuadratic,
}

/// A method's options with the motion test off and the tuning overrides.
fn base(m: AutofocusMethod) -> AutofocusOptions {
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
}

/// The variants: label and how they run (the motion test off).
fn variants() -> Vec<(&'static str, Run)> {
    let paper = |m| AutofocusOptions {
        space_variant_bands: 0,
        ..base(m)
    };
    let iters = env_usize("AIM_ENTROPY_ITERS").unwrap_or(100);
    let all = vec![
        ("truth, quadratic removed (floor)", Run::TruthNoQuadratic),
        (
            "MPGA + strips + the truth's quadratic (oracle)",
            Run::MpgaTruthQuadratic,
        ),
        (
            "MPGA + strips, then image entropy over the quadratic",
            Run::MpgaFocusQuadratic(true),
        ),
        (
            "MPGA + strips, then image sharpness over the quadratic",
            Run::MpgaFocusQuadratic(false),
        ),
        (
            "MPGA + strips, quadratic less the range profile's curvature",
            Run::MpgaSceneCurvature,
        ),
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
    ];
    // AIM_VARIANTS: comma-separated substrings of the labels to run (all when unset).
    match std::env::var("AIM_VARIANTS") {
        Ok(f) => all
            .into_iter()
            .filter(|(l, _)| f.split(',').any(|w| l.contains(w)))
            .collect(),
        Err(_) => all,
    }
}

/// t^2 - 1/3 on t in [-1, 1] over the chirps: the quadratic, without constant.
fn quad(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| (2.0 * i as f64 / (n.max(2) - 1) as f64 - 1.0).powi(2) - 1.0 / 3.0)
        .collect()
}

/// `m` plus `a` times the quadratic [`quad`] of `n` chirps; with `AIM_DEBUG`, `a` and the
/// truth's own quadratic coefficient printed after `what` (mm).
fn add_quadratic(mut m: Vec<f64>, a: f64, n: usize, truth: &[f64], what: &str) -> Vec<f64> {
    let q = quad(n);
    if std::env::var("AIM_DEBUG").is_ok() {
        let qq: f64 = q.iter().map(|v| v * v).sum();
        let at: f64 = truth.iter().zip(&q).map(|(t, v)| t * v).sum::<f64>() / qq;
        eprintln!("{what}found {:.3} mm, truth {:.3} mm", a * 1e3, at * 1e3);
    }
    m.iter_mut().zip(&q).for_each(|(v, q)| *v += a * q);
    m
}

/// The focused RMA image's entropy (or minus its sharpness) after removing a quadratic a.
fn image_cost(
    ifm: &IfMatrix,
    acq: &Acquisition,
    w: &Window,
    a: f64,
    entropy: bool,
    fft: &mut Fft,
) -> f64 {
    let mut d = ifm.clone();
    let q: Vec<f64> = quad(acq.n_chirps).iter().map(|v| a * v).collect();
    correct(&mut d, &q, acq.sound_speed);
    let im = rma(&d.spectra, acq, w, &RmaOptions::default(), fft).expect("rma");
    let p: Vec<f64> = im.data.iter().map(|v| v.norm_sqr()).collect();
    let e: f64 = p.iter().sum();
    if entropy {
        -p.iter()
            .filter(|&&v| v > 0.0)
            .map(|&v| (v / e) * (v / e).ln())
            .sum::<f64>()
    } else {
        -p.iter().map(|&v| (v / e) * (v / e)).sum::<f64>()
    }
}

/// The quadratic (m, coefficient of t^2 - 1/3) that minimises [`image_cost`]: a grid of 2 mm
/// half-width, then golden section around its best.
fn focus_quadratic(
    ifm: &IfMatrix,
    acq: &Acquisition,
    w: &Window,
    entropy: bool,
    fft: &mut Fft,
) -> f64 {
    let mut f = |a: f64| image_cost(ifm, acq, w, a, entropy, fft);
    if std::env::var("AIM_SCAN").is_ok() {
        let c: Vec<String> = (-12..=12)
            .map(|i| format!("{:.4}", f(i as f64 * 0.5e-3)))
            .collect();
        eprintln!("scan -6..6 mm: {}", c.join(" "));
    }
    let step = 0.25e-3;
    let grid: Vec<f64> = (-8..=8).map(|i| i as f64 * step).collect();
    let costs: Vec<f64> = grid.iter().map(|&a| f(a)).collect();
    let best = (0..grid.len())
        .min_by(|&i, &j| costs[i].total_cmp(&costs[j]))
        .unwrap();
    let (mut lo, mut hi) = (grid[best] - step, grid[best] + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..10 {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    0.5 * (lo + hi)
}

/// Coefficient of `quad` in `y` (least squares; `quad` has zero mean, no linear part).
fn quad_coef(y: &[f64]) -> f64 {
    let q = quad(y.len());
    let qq: f64 = q.iter().map(|v| v * v).sum();
    y.iter().zip(&q).map(|(a, b)| a * b).sum::<f64>() / qq
}

/// Theorem 1's quadratic on `ifm` less the scene's curvature: every range of the window weighted
/// by its echo energy (range profile over all chirps), its path difference to the scene centre's
/// on the nominal track as the scene term R_s(n).
fn scene_curvature_quadratic(ifm: &IfMatrix, acq: &Acquisition, w: &Window, fft: &mut Fft) -> f64 {
    let s = &ifm.spectra;
    let (nc, nf) = (s.n_chirps, s.n_freq);
    let e = aim_dsp::autofocus::theorem1(ifm, acq.sound_speed).unwrap_or(vec![0.0; nc]);
    let n = (4 * nf).next_power_of_two();
    let dr = acq.sound_speed / (2.0 * n as f64 * s.df);
    let mut prof = vec![0.0; n];
    let mut buf = vec![aim_dsp::C64::new(0.0, 0.0); n];
    for i in 0..nc {
        buf.iter_mut()
            .for_each(|v| *v = aim_dsp::C64::new(0.0, 0.0));
        buf[..nf].copy_from_slice(s.row(i));
        fft.inverse(&mut buf);
        prof.iter_mut()
            .zip(&buf)
            .for_each(|(p, v)| *p += v.norm_sqr());
    }
    let r0 = acq.range_m;
    let path = |x: f64, y: f64| (x * x + y * y).sqrt();
    let mut rs = vec![0.0; nc];
    let mut tot = 0.0;
    for (j, &pw) in prof.iter().enumerate() {
        let jj = if j < n / 2 {
            j as f64
        } else {
            j as f64 - n as f64
        };
        let y = r0 + jj * dr;
        if y < w.y_m[0] || y > w.y_m[1] {
            continue;
        }
        tot += pw;
        for (i, r) in rs.iter_mut().enumerate() {
            let x = acq.nominal_x(i);
            *r += pw * (path(x, y) - path(x, r0));
        }
    }
    if tot > 0.0 {
        rs.iter_mut().for_each(|v| *v /= tot);
    }
    if std::env::var("AIM_DEBUG").is_ok() {
        let jm = (0..n).max_by(|&a, &b| prof[a].total_cmp(&prof[b])).unwrap();
        eprintln!(
            "E quad {:.3} mm, R_s quad {:.3} mm, profile peak bin {jm} of {n} (dr {:.4} mm)",
            quad_coef(&e) * 1e3,
            quad_coef(&rs) * 1e3,
            dr * 1e3
        );
    }
    quad_coef(&e) - quad_coef(&rs)
}

/// A points-only scene's truth as its points see it (a diagnostic, `AIM_TRUTH=points`): each
/// point's own path change, weighted by its echo energy (reflectivity / R^2, squared).
fn points_truth(sc: &Scene, positions: &[[f64; 3]], acq: &Acquisition) -> Vec<f64> {
    let off = acq.mic_offset_m;
    let d = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let mut out = vec![0.0; positions.len()];
    let mut tot = 0.0;
    for p in &sc.points {
        let c = [p.x, p.y, p.z];
        let path = |q: [f64; 3]| d(q, c) + d([q[0] + off[0], q[1] + off[1], q[2]], c);
        let w = (p.reflectivity / (p.x * p.x + p.y * p.y)).powi(2);
        tot += w;
        for (n, (o, &q)) in out.iter_mut().zip(positions).enumerate() {
            *o += w * 0.5 * (path(q) - path([acq.nominal_x(n), 0.0, 0.0]));
        }
    }
    out.iter_mut().for_each(|v| *v /= tot.max(1e-300));
    out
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
                let mut truth = if std::env::var("AIM_TRUTH").is_ok_and(|v| v == "points")
                    && sc.shapes.is_empty()
                {
                    points_truth(&sc, &sim.positions, acq)
                } else {
                    range_error(&sim.positions, acq)
                };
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
                        Run::MpgaTruthQuadratic => {
                            let o = base(AutofocusMethod::Mpga);
                            let mut m = autofocus_with(&mut ifm, acq, &cfg.window, &o, &mut fft)
                                .expect("mpga")
                                .motion_m;
                            let mut q = truth.clone();
                            let q0 = q.clone();
                            detrend_order(&mut q, true);
                            m.iter_mut()
                                .zip(q0.iter().zip(&q))
                                .for_each(|(a, (t, r))| *a += t - r);
                            m
                        }
                        Run::MpgaFocusQuadratic(entropy) => {
                            let o = base(AutofocusMethod::Mpga);
                            let m = autofocus_with(&mut ifm, acq, &cfg.window, &o, &mut fft)
                                .expect("mpga")
                                .motion_m;
                            let a = focus_quadratic(&ifm, acq, &cfg.window, entropy, &mut fft);
                            add_quadratic(m, a, acq.n_chirps, &truth, &format!("{name} {seed}: "))
                        }
                        Run::MpgaSceneCurvature => {
                            let o = base(AutofocusMethod::Mpga);
                            let m = autofocus_with(&mut ifm, acq, &cfg.window, &o, &mut fft)
                                .expect("mpga")
                                .motion_m;
                            let a = scene_curvature_quadratic(&ifm, acq, &cfg.window, &mut fft);
                            add_quadratic(
                                m,
                                a,
                                acq.n_chirps,
                                &truth,
                                &format!("{name} {seed}: curvature "),
                            )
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
