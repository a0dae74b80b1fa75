//! Issue 26's distance table: the five shapes from 0.4 to 2 m in free field, without and with the
//! paper's sound budget (`[budget] preset = "paper"`: speaker 49 dBA at 0.5 m, room 35 dBA, mic
//! 31 dBA, air 20 C / 50 %), then 10 dB louder and with longer chirps; the range where the mean
//! similarity falls below 0.7. Default pipeline of `aim process` (start given, no direct path).
//! Usage: cargo run --release -p aim-lab --bin budget_figures -- [seeds=1]
//!   [ranges=0.4,0.6,0.8,1.0,1.5,2.0] [columns=quiet,paper,paper+10,chirp20,chirp40,chirp80]
//!   [ambient=none|all|weight,whiten,tones,excise]
use aim_dsp::ambient::AmbientConfig;
use aim_dsp::metrics::shape_score;
use aim_dsp::pipeline::{run, Config};
use aim_sim::budget::BudgetSpec;
use aim_sim::{parse_scene, simulate, Scene};
use std::path::Path;
use std::time::Instant;

const SHAPES: [&str; 5] = [
    "rectangle",
    "triangle",
    "diamond",
    "circle",
    "hollow_rectangle",
];

fn score(scene: &Scene, amb: AmbientConfig) -> f64 {
    let sim = simulate(scene).unwrap_or_else(|e| panic!("{e}"));
    let mut cfg = Config::new(sim.acq.clone());
    cfg.ambient = amb;
    let out = run(&sim.samples, &cfg).unwrap_or_else(|e| panic!("{e}"));
    shape_score(
        &out.image,
        sim.mask.as_ref().unwrap(),
        &sim.mask_window,
        0.3,
    )
    .similarity
}

/// The scene moved to range `r` (shapes with it), as `aim eval` moves its distance rows.
fn at_range(mut sc: Scene, r: f64) -> Scene {
    let dy = r - sc.acquisition().range_m;
    sc.acquisition.range_m = Some(r);
    for s in &mut sc.shapes {
        s.center = s.center.map(|c| [c[0], c[1] + dy]);
    }
    sc
}

fn column(sc: &mut Scene, col: &str) {
    let paper = || BudgetSpec {
        preset: Some("paper".into()),
        ..Default::default()
    };
    match col {
        "quiet" => {}
        "paper" => sc.budget = Some(paper()),
        "paper+10" => {
            sc.budget = Some(BudgetSpec {
                speaker_dba: Some(59.0),
                ..paper()
            })
        }
        c if c.starts_with("chirp") => {
            let ms: f64 = c[5..].parse().expect("chirpMS");
            sc.acquisition.chirp_ms = Some(ms);
            sc.budget = Some(paper());
        }
        c => panic!("unknown column {c}"),
    }
}

/// Where the mean first falls below 0.7 (linear between the rows), or None.
fn crossing(ranges: &[f64], means: &[f64]) -> Option<f64> {
    (1..ranges.len()).find_map(|i| {
        (means[i - 1] >= 0.7 && means[i] < 0.7).then(|| {
            ranges[i - 1]
                + (ranges[i] - ranges[i - 1]) * (means[i - 1] - 0.7) / (means[i - 1] - means[i])
        })
    })
}

fn main() {
    let mut seeds = 1u64;
    let mut ranges = vec![0.4, 0.6, 0.8, 1.0, 1.5, 2.0];
    let mut cols: Vec<String> = ["quiet", "paper", "paper+10", "chirp20", "chirp40"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut amb = AmbientConfig::default();
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("key=value");
        match k {
            "seeds" => seeds = v.parse().expect("a count"),
            "ranges" => ranges = v.split(',').map(|x| x.parse().expect("a range")).collect(),
            "columns" => cols = v.split(',').map(String::from).collect(),
            "ambient" => amb = aim_dsp::ambient::AmbientConfig::parse(v).unwrap(),
            _ => panic!("unknown key {k}"),
        }
    }
    let root = Path::new(aim_lab::ROOT).join("fixtures/scenes");
    let t0 = Instant::now();
    println!("mean similarity of the five shapes, seeds 1..={seeds}, ambient {amb:?}\n");
    println!("| range | {} |", cols.join(" | "));
    println!("|---|{}", "---|".repeat(cols.len()));
    let mut means = vec![Vec::new(); cols.len()];
    for &r in &ranges {
        let mut cells = Vec::new();
        for (j, col) in cols.iter().enumerate() {
            let mut sum = 0.0;
            for shape in SHAPES {
                let text = std::fs::read_to_string(root.join(format!("{shape}.toml"))).unwrap();
                for seed in 1..=seeds {
                    let mut sc = at_range(parse_scene(&text).unwrap(), r);
                    sc.seed = seed;
                    column(&mut sc, col);
                    sum += score(&sc, amb);
                }
            }
            let m = sum / (5 * seeds) as f64;
            means[j].push(m);
            cells.push(format!("{m:.3}"));
        }
        println!("| {r} m | {} |", cells.join(" | "));
    }
    let cross: Vec<String> = means
        .iter()
        .map(|m| crossing(&ranges, m).map_or("none".into(), |x| format!("{x:.2} m")))
        .collect();
    println!("| below 0.7 from | {} |", cross.join(" | "));
    eprintln!("{:.1} s", t0.elapsed().as_secs_f64());
}
