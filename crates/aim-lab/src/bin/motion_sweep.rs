//! Where autofocus breaks (issue 29): image quality against swipe-speed variation, jitter, an arc
//! and a swipe longer or shorter than the nominal aperture, per autofocus variant.
//!
//! `cargo run --profile test -p aim-lab --bin motion_sweep -- [seeds] [label prefix]` (3 seeds
//! by default, 1..; the prefix keeps some conditions, e.g. `jitter`).
//! Shapes score their similarity with the truth mask (threshold 0.3), the three points their
//! image's correlation with the ideal trajectory's image under the same variant.
use aim_dsp::autofocus::{AutofocusMethod, AutofocusOptions};
use aim_dsp::image::Image;
use aim_dsp::metrics::{correlation, shape_score};
use aim_dsp::pipeline::{run, Config};
use aim_sim::motion::{ArcSpec, JitterSpec, SpeedSpec};
use aim_sim::{parse_scene, simulate, Scene};

const SCENES: [&str; 3] = ["rectangle", "hollow_rectangle", "three_points"];

/// One condition: its label and how it changes the scene; `aperture` is the true swipe length
/// over the nominal one the processing assumes.
struct Condition {
    label: String,
    apply: Box<dyn Fn(&mut Scene)>,
    aperture: f64,
}

fn conditions() -> Vec<Condition> {
    let mut v = vec![Condition {
        label: "still".into(),
        apply: Box::new(|_| {}),
        aperture: 1.0,
    }];
    for s in [0.1, 0.2, 0.3, 0.4] {
        v.push(Condition {
            label: format!("speed {:.0} %", s * 100.0),
            apply: Box::new(move |sc| {
                sc.motion.speed = Some(SpeedSpec {
                    variation: s,
                    ..SpeedSpec::default()
                })
            }),
            aperture: 1.0,
        });
    }
    v.push(Condition {
        label: "jitter 6/2/2 mm (paper)".into(),
        apply: Box::new(|sc| sc.motion.jitter = Some(JitterSpec::default())),
        aperture: 1.0,
    });
    for mm in [2.0, 5.0, 10.0, 20.0] {
        v.push(Condition {
            label: format!("jitter {mm} mm, all axes"),
            apply: Box::new(move |sc| {
                sc.motion.jitter = Some(JitterSpec {
                    sd_m: [mm * 1e-3; 3],
                    ..JitterSpec::default()
                })
            }),
            aperture: 1.0,
        });
    }
    for r in [0.6, 0.5, 0.4, 0.3] {
        v.push(Condition {
            label: format!("arc radius {r} m"),
            apply: Box::new(move |sc| sc.motion.arc = Some(ArcSpec { radius_m: r })),
            aperture: 1.0,
        });
    }
    for a in [0.8, 0.9, 1.1, 1.2] {
        v.push(Condition {
            label: format!("aperture {:+.0} %", (a - 1.0) * 100.0),
            apply: Box::new(|_| {}),
            aperture: a,
        });
    }
    v
}

/// The variants compared: the default, MPGA without the motion test, PGA, none.
fn variants() -> Vec<(&'static str, Option<AutofocusOptions>)> {
    let def = AutofocusOptions::new(AutofocusMethod::Mpga);
    vec![
        ("default", Some(def)),
        (
            "MPGA always",
            Some(AutofocusOptions {
                detect: false,
                ..def
            }),
        ),
        (
            "PGA always",
            Some(AutofocusOptions {
                detect: false,
                ..AutofocusOptions::new(AutofocusMethod::Pga)
            }),
        ),
        ("none", None),
    ]
}

fn scene(name: &str, seed: u64) -> Scene {
    let p = format!("{}/fixtures/scenes/{name}.toml", aim_lab::ROOT);
    let mut sc = parse_scene(&std::fs::read_to_string(&p).expect("fixture")).expect("scene");
    sc.seed = seed;
    sc
}

/// The image of a scene under a condition and variant, with the estimated motion's rms (m), the
/// neighbouring chirps' coherence after autofocus and whether the uneven-swipe warning was given.
fn image(sc: &Scene, aperture: f64, af: Option<AutofocusOptions>) -> Outcome {
    let mut sc = sc.clone();
    sc.acquisition.aperture_m = Some(sc.acquisition().aperture_m * aperture);
    let sim = simulate(&sc).expect("sim");
    let mut acq = sim.acq.clone();
    acq.aperture_m /= aperture;
    let mut cfg = Config::new(acq);
    cfg.cancel.method = None;
    cfg.autofocus = af;
    let out = run(&sim.samples, &cfg).expect("run");
    let a = out.report.autofocus.as_ref();
    let mm = a.map_or(0.0, |a| {
        (a.motion_m.iter().map(|v| v * v).sum::<f64>() / a.motion_m.len().max(1) as f64).sqrt()
    });
    Outcome {
        image: out.image,
        motion_rms_m: mm,
        coherence: a
            .and_then(|a| a.after_test)
            .map_or(f64::NAN, |t| t.coherence),
        warned: a.is_some_and(|a| a.warnings.iter().any(|w| w.contains("uneven"))),
        mask: sim.mask.unwrap_or_default(),
        window: sim.mask_window,
    }
}

/// What one run gave.
struct Outcome {
    image: Image,
    motion_rms_m: f64,
    coherence: f64,
    warned: bool,
    mask: Vec<f32>,
    window: aim_dsp::geometry::Window,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    // An optional second argument keeps the conditions whose label starts with it.
    let only = std::env::args().nth(2).unwrap_or_default();
    let vars = variants();
    print!("| condition | scene |");
    for (name, _) in &vars {
        print!(" {name} |");
    }
    println!(" default's motion rms, mm | coherence after it | warned |");
    print!("|---|---|");
    for _ in 0..vars.len() + 3 {
        print!("---|");
    }
    println!();
    for c in conditions()
        .into_iter()
        .filter(|c| c.label.starts_with(&only))
    {
        for name in SCENES {
            let mut scores = vec![Vec::new(); vars.len()];
            let (mut mm, mut coh, mut warned) = (Vec::new(), Vec::new(), 0);
            for seed in 1..=seeds {
                let base = scene(name, seed);
                let mut sc = base.clone();
                (c.apply)(&mut sc);
                for (i, (_, af)) in vars.iter().enumerate() {
                    let o = image(&sc, c.aperture, *af);
                    let s = if name == "three_points" {
                        let ideal = image(&base, 1.0, *af);
                        correlation(&o.image.data, &ideal.image.data)
                    } else {
                        shape_score(&o.image, &o.mask, &o.window, 0.3).similarity
                    };
                    scores[i].push(s);
                    if i == 0 {
                        mm.push(o.motion_rms_m * 1e3);
                        coh.push(o.coherence);
                        warned += o.warned as usize;
                    }
                }
            }
            print!("| {} | {name} |", c.label);
            for s in &mut scores {
                print!(" {:.3} |", median(s));
            }
            println!(
                " {:.2} | {:.3} | {warned}/{seeds} |",
                median(&mut mm),
                median(&mut coh)
            );
        }
    }
}
