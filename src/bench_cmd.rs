//! `aim bench`: speed figures from repeated runs in one process, reported as medians.
//! Whole-process time runs `aim process` as a child (read WAV, image, write npy/PNG/report).
use crate::simulate_cmd::write_trace;
use aim_audio::read_wav;
use aim_dsp::pipeline::{run, Config};
use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

/// Flags of `aim bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Repetitions of each measurement.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Working directory for the benchmark trace and outputs.
    #[arg(long, default_value = "out/bench")]
    pub dir: PathBuf,
    /// Speckle looks for the pipeline runs, as for `aim process`.
    #[arg(long, default_value = "3x3")]
    pub looks: String,
}

fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let med = if v.is_empty() { 0.0 } else { v[v.len() / 2] };
    (
        med,
        v.first().copied().unwrap_or(0.0),
        v.last().copied().unwrap_or(0.0),
    )
}

/// Runs the benchmark and prints a table.
pub fn run_bench(a: &BenchArgs) -> Result<(), String> {
    let runs = a.runs.max(1);
    std::fs::create_dir_all(&a.dir).map_err(|e| format!("{}: {e}", a.dir.display()))?;
    let trace = a.dir.join("bench.wav");
    let scene = aim_sim::default_scene();
    write_trace(&scene, &trace, false)?;
    // 1. Whole process, as a user runs it.
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut whole = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let st = Command::new(&exe)
            .arg("process")
            .arg(&trace)
            .args([
                "--looks",
                &a.looks,
                "--quiet",
                "--no-cancel",
                "--no-autofocus",
                "--no-focus",
            ])
            .arg("--npy")
            .arg(a.dir.join("bench.npy"))
            .arg("--png")
            .arg(a.dir.join("bench.png"))
            .arg("--report")
            .arg(a.dir.join("bench.report.json"))
            .status()
            .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
        if !st.success() {
            return Err("aim process failed during the benchmark".into());
        }
        whole.push(t.elapsed().as_secs_f64() * 1e3);
    }
    // 2. Stages, in process.
    let wav = read_wav(&trace).map_err(|e| e.to_string())?;
    let sc = aim_audio::Sidecar::load_for(&trace)
        .map_err(|e| e.to_string())?
        .unwrap_or_default();
    let mut cfg = Config::new(sc.acquisition.clone());
    let (lb, la) = crate::process_cmd::parse_looks(&a.looks)?;
    cfg.looks = lb;
    cfg.aperture_looks = la;
    let mut stages: Vec<(String, Vec<f64>)> = Vec::new();
    for _ in 0..runs {
        let out = run(&wav.channels[0], &cfg).map_err(|e| e.to_string())?;
        for (k, v) in out.report.timings_ms {
            match stages.iter_mut().find(|(n, _)| *n == k) {
                Some((_, l)) => l.push(v),
                None => stages.push((k, vec![v])),
            }
        }
    }
    // 3. The simulator on a 1000-scatterer scene (the rectangle at 1000 / 450 per cm^2).
    let mut big = aim_sim::default_scene();
    big.shapes[0].density_per_cm2 = Some(1000.0 / 450.0);
    let mut sim_ms = Vec::new();
    let mut n_scat = 0;
    for _ in 0..runs.min(5) {
        let t = Instant::now();
        let s = aim_sim::simulate(&big)?;
        sim_ms.push(t.elapsed().as_secs_f64() * 1e3);
        n_scat = s.scatterers.len();
    }
    println!(
        "aim bench: {} runs each, median (min..max) in ms, looks {}",
        runs, a.looks
    );
    let (m, lo, hi) = stats(whole);
    println!(
        "  aim process, whole process, default chain (5 s, 50 chirps, read+cancel+dechirp+MPGA+RMA+npy+png+report): {m:.1} ({lo:.1}..{hi:.1})"
    );
    for (k, v) in stages {
        let (m, lo, hi) = stats(v);
        println!("  stage {k}: {m:.2} ({lo:.2}..{hi:.2})");
    }
    let (m, lo, hi) = stats(sim_ms);
    println!("  simulate {n_scat} scatterers x 50 chirps: {m:.1} ({lo:.1}..{hi:.1})");
    Ok(())
}
