//! Issue 18's figures: the five shapes' similarity in reverberant rooms against the same scene
//! with the direct path alone, the chirps found by sync (no `--direct`, no start given), with the
//! default pipeline of `aim process` (cancellation S1+S2, which without a direct-path recording is
//! stage 2 alone; MPGA; 3 x 3 looks).
//! Usage: cargo run --release -p aim-lab --bin room_figures -- [seeds=1] [period_ms=100]
//!   [rooms=0.3,0.5,0.8] [level_db=70] [device=1.8,1.4,1.0] [waveform=up|updown]
//! Rows: shape; columns: free field (no direct path, start given), direct path alone (sync),
//! each room (sync). Room: 4 x 5 x 2.7 m, RT60 by Eyring, the device at `device`.
use aim_dsp::metrics::shape_score;
use aim_dsp::pipeline::{run, Config};
use aim_sim::interference::DirectSpec;
use aim_sim::room::RoomSpec;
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

fn nums(v: &str) -> Vec<f64> {
    v.split(',').map(|x| x.parse().expect("a number")).collect()
}

/// Similarity of one scene; `sync`: the start is left to sync.
fn score(scene: &Scene, sync: bool) -> f64 {
    let sim = simulate(scene).unwrap_or_else(|e| panic!("{e}"));
    let mut acq = sim.acq.clone();
    if sync {
        acq.start_s = None;
    }
    // The chain docs/room.md's figures were made with (issue 18): 3 x 3 looks, no denoise.
    let mut cfg = Config::new(acq);
    cfg.looks = aim_dsp::pipeline::LooksConfig::new(3, 3);
    cfg.denoise = aim_dsp::denoise::DenoiseConfig::with(aim_dsp::denoise::DenoiseMethod::None);
    let out = run(&sim.samples, &cfg).unwrap_or_else(|e| panic!("{e}"));
    shape_score(
        &out.image,
        sim.mask.as_ref().unwrap(),
        &sim.mask_window,
        0.3,
    )
    .similarity
}

fn main() {
    let (mut seeds, mut period, mut rooms, mut level) = (1u64, 100.0, vec![0.3, 0.5, 0.8], 70.0);
    let mut device = [1.8, 1.4, 1.0];
    let mut waveform = aim_dsp::chirp::Waveform::Up;
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("key=value");
        match k {
            "seeds" => seeds = v.parse().expect("a count"),
            "period_ms" => period = nums(v)[0],
            "rooms" => rooms = nums(v),
            "level_db" => level = nums(v)[0],
            "device" => device = nums(v).try_into().expect("three coordinates"),
            "waveform" => waveform = aim_dsp::chirp::Waveform::parse(v).expect("a waveform"),
            _ => panic!("unknown key {k}"),
        }
    }
    let root = Path::new(aim_lab::ROOT).join("fixtures/scenes");
    let mut cols = vec!["free field".to_string(), "direct alone".to_string()];
    cols.extend(rooms.iter().map(|t| format!("RT60 {t} s")));
    println!("waveform {}, period {period} ms, direct path {level} dB over a unit point at 5 mm, seeds 1..={seeds}, device at {device:?} in 4 x 5 x 2.7 m\n", waveform.name());
    println!("| shape | {} |", cols.join(" | "));
    println!("|---|{}", "---|".repeat(cols.len()));
    let mut sums = vec![0.0; cols.len()];
    let t0 = Instant::now();
    for shape in SHAPES {
        let text = std::fs::read_to_string(root.join(format!("{shape}.toml"))).unwrap();
        let mut row = vec![0.0; cols.len()];
        for seed in 1..=seeds {
            let mut base = parse_scene(&text).unwrap();
            base.seed = seed;
            base.acquisition.period_ms = Some(period);
            base.acquisition.waveform = Some(waveform);
            row[0] += score(&base, false);
            let mut direct = base.clone();
            direct.interference.direct = Some(DirectSpec {
                level_db: level,
                distance_m: Some(0.005),
            });
            row[1] += score(&direct, true);
            for (i, &t) in rooms.iter().enumerate() {
                let mut s = direct.clone();
                s.room = Some(RoomSpec {
                    size_m: [4.0, 5.0, 2.7],
                    device_m: device,
                    rt60_s: Some(t),
                    absorption: None,
                    early_ms: None,
                    length_s: None,
                    density_per_s: None,
                });
                row[2 + i] += score(&s, true);
            }
        }
        row.iter_mut().for_each(|v| *v /= seeds as f64);
        sums.iter_mut().zip(&row).for_each(|(s, v)| *s += v);
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.3}")).collect();
        println!("| {shape} | {} |", cells.join(" | "));
    }
    let cells: Vec<String> = sums.iter().map(|v| format!("**{:.3}**", v / 5.0)).collect();
    println!("| mean | {} |", cells.join(" | "));
    eprintln!("{:.1} s", t0.elapsed().as_secs_f64());
}
