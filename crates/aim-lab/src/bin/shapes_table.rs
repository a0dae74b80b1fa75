//! The foundation figures: the five shapes over several seeds (similarity, height/width/ratio
//! errors) and a point's resolution, for single-look and multi-look imaging.
//! Usage: cargo run --release -p aim-lab --bin shapes_table -- `[SEEDS] [LOOKS...]`, e.g. -- 3 1 3x3
use aim_dsp::metrics::{point_score, shape_score};
use aim_dsp::pipeline::{run, Config};
use std::path::Path;

fn looks(s: &str) -> (usize, usize) {
    let mut it = s
        .split('x')
        .map(|v| v.parse::<usize>().expect("looks like 3x3"));
    (it.next().unwrap_or(1), it.next().unwrap_or(1))
}

fn config(acq: &aim_dsp::geometry::Acquisition, l: (usize, usize)) -> Config {
    let mut cfg = Config::new(acq.clone());
    cfg.looks = aim_dsp::pipeline::LooksConfig::new(l.0, l.1);
    cfg.cancel.method = None;
    cfg.autofocus = None;
    cfg
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seeds: u64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(3);
    let modes: Vec<String> = if args.len() > 1 {
        args[1..].to_vec()
    } else {
        vec!["1".into(), "3x3".into()]
    };
    let root = Path::new(aim_lab::ROOT).join("fixtures/scenes");
    for mode in &modes {
        let l = looks(mode);
        let pt = aim_sim::parse_scene(&std::fs::read_to_string(root.join("point.toml")).unwrap())
            .unwrap();
        let sim = aim_sim::simulate(&pt).unwrap();
        let p = point_score(&run(&sim.samples, &config(&sim.acq, l)).unwrap().image);
        let err = ((p.peak_m[0] - 0.03).powi(2) + (p.peak_m[1] - 0.42).powi(2)).sqrt();
        println!("\nlooks {mode}: point at (3, 42) cm: -3 dB {:.2} x {:.2} cm, peak error {:.2} mm, PSLR {:.1} dB, ISLR(y) {:.1} dB",
            p.width_x_m * 100.0, p.width_y_m * 100.0, err * 1e3, p.pslr_db, p.islr_y_db);
        println!("| shape | s | h_e | w_e | r_e | (seeds 1..={seeds}, mean; min s) |");
        println!("|---|---|---|---|---|---|");
        let mut all = Vec::new();
        for name in [
            "rectangle",
            "triangle",
            "diamond",
            "circle",
            "hollow_rectangle",
        ] {
            let text = std::fs::read_to_string(root.join(format!("{name}.toml"))).unwrap();
            let mut acc = [0.0; 4];
            let mut min_s = f64::MAX;
            for seed in 1..=seeds {
                let mut sc = aim_sim::parse_scene(&text).unwrap();
                sc.seed = seed;
                let sim = aim_sim::simulate(&sc).unwrap();
                let out = run(&sim.samples, &config(&sim.acq, l)).unwrap();
                let s = shape_score(
                    &out.image,
                    sim.mask.as_ref().unwrap(),
                    &sim.mask_window,
                    0.3,
                );
                acc[0] += s.similarity;
                acc[1] += s.height_error;
                acc[2] += s.width_error;
                acc[3] += s.ratio_error;
                min_s = min_s.min(s.similarity);
                all.push(s.similarity);
            }
            let n = seeds as f64;
            println!(
                "| {name} | {:.2} | {:.2} | {:.2} | {:.2} | min {:.2} |",
                acc[0] / n,
                acc[1] / n,
                acc[2] / n,
                acc[3] / n,
                min_s
            );
        }
        let mean = all.iter().sum::<f64>() / all.len() as f64;
        let min = all.iter().cloned().fold(f64::MAX, f64::min);
        println!(
            "mean similarity {mean:.3}, lowest {min:.3} over {} traces",
            all.len()
        );
    }
}
