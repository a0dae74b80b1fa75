//! `aim eval`: the paper's evaluation as one command (docs/eval.md), and `aim eval --pareto`,
//! accuracy against time (docs/accuracy-vs-time.md).
mod methods;
mod montage;
mod pareto;
mod report;
mod run;
mod suite;

use crate::cli::eval::EvalArgs;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use run::Row;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A progress bar on stderr with the time left (hidden when stderr is not a terminal).
fn bar(n: usize, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(n as u64);
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed} elapsed, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// Writes `text` to `path` through a temporary name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    crate::app::outputs::write_one(path, bytes)
}

/// Simulated traces of a suite: (condition index, seed, trace path or error).
type Traces = Vec<(usize, u64, Result<PathBuf, String>)>;

/// Prepares the responses and simulates every (condition, seed) in parallel.
fn simulate_all(
    s: &suite::Suite,
    seeds: &[u64],
    out: &Path,
) -> Result<(Traces, BTreeMap<String, PathBuf>), String> {
    // Every scene must build before anything runs: a typo is one error, not a table of failures.
    for c in &s.conditions {
        s.scene(c, 1)?;
    }
    let skip = skipped(s)?;
    let mut responses = BTreeMap::new();
    for c in &s.conditions {
        if let Some(r) = &c.response {
            if !responses.contains_key(r) {
                responses.insert(
                    r.clone(),
                    run::materialise_response(r, &out.join("responses"))?,
                );
            }
        }
    }
    let dir = out.join("traces");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let tasks: Vec<(usize, u64)> = (0..s.conditions.len())
        .filter(|&i| skip[i].is_none())
        .flat_map(|i| seeds.iter().map(move |&k| (i, k)))
        .collect();
    let pb = bar(tasks.len(), "simulate");
    let traces = tasks
        .par_iter()
        .map(|&(i, k)| {
            let r = run::simulate(s, &s.conditions[i], k, &dir, &responses);
            pb.inc(1);
            (i, k, r)
        })
        .collect();
    pb.finish_and_clear();
    Ok((traces, responses))
}

/// Per condition, why it is skipped (a recording not installed), if it is.
fn skipped(s: &suite::Suite) -> Result<Vec<Option<String>>, String> {
    s.conditions.iter().map(|c| s.skipped(c)).collect()
}

/// Removes the traces (WAV, sidecar, calibration), keeping the truth masks for the montage.
fn remove_traces(traces: &Traces) {
    for (_, _, t) in traces {
        if let Ok(p) = t {
            for q in [
                p.clone(),
                p.with_extension("json"),
                p.with_extension("direct.wav"),
            ] {
                let _ = std::fs::remove_file(q);
            }
        }
    }
}

/// Runs `aim eval`.
pub fn run(a: &EvalArgs) -> Result<(), String> {
    let jobs = a.jobs.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    pool.install(|| {
        if a.pareto {
            pareto::run(a)
        } else {
            evaluate(a)
        }
    })
}

fn seeds_of(s: &suite::Suite, a: &EvalArgs) -> Result<Vec<u64>, String> {
    let k = a.seeds.unwrap_or(s.seeds);
    if !(1..=suite::MAX_SEEDS).contains(&k) {
        return Err(format!(
            "--seeds must be 1 to {} (got {k})",
            suite::MAX_SEEDS
        ));
    }
    Ok((s.first_seed..s.first_seed + k as u64).collect())
}

fn evaluate(a: &EvalArgs) -> Result<(), String> {
    let t0 = std::time::Instant::now();
    let s = suite::load(&a.suite)?;
    let seeds = seeds_of(&s, a)?;
    let (traces, responses) = simulate_all(&s, &seeds, &a.out)?;
    let img_dir = a.out.join("images");
    std::fs::create_dir_all(&img_dir).map_err(|e| format!("{}: {e}", img_dir.display()))?;
    // The default, then each `--methods` method: (config name, extra flags).
    let mut configs: Vec<(String, Vec<String>)> = vec![("default".into(), Vec::new())];
    for m in &a.methods {
        configs.push((
            format!("denoise {}", m.name()),
            vec!["--denoise".into(), m.name().into()],
        ));
    }
    let jobs: Vec<(usize, usize)> = (0..traces.len())
        .flat_map(|t| (0..configs.len()).map(move |k| (t, k)))
        .collect();
    let pb = bar(jobs.len(), "image");
    let all: Vec<Row> = jobs
        .par_iter()
        .map(|&(t, k)| {
            let (i, seed, trace) = &traces[t];
            let c = &s.conditions[*i];
            let (name, flags) = &configs[k];
            let row = match trace {
                Ok(p) => run::image_and_score(&s, c, *seed, p, (name, flags), &responses, &img_dir),
                Err(e) => Row {
                    group: c.group.clone(),
                    condition: c.name.clone(),
                    config: name.clone(),
                    seed: *seed,
                    error: Some(e.clone()),
                    ..Default::default()
                },
            };
            pb.inc(1);
            row
        })
        .collect();
    pb.finish_and_clear();
    // A skipped condition keeps its rows, saying why (not installed), in every configuration.
    let mut all = all;
    for (i, why) in skipped(&s)?.into_iter().enumerate() {
        let Some(why) = why else { continue };
        for &seed in &seeds {
            for (name, _) in &configs {
                all.push(Row {
                    group: s.conditions[i].group.clone(),
                    condition: s.conditions[i].name.clone(),
                    config: name.clone(),
                    seed,
                    skipped: Some(why.clone()),
                    ..Default::default()
                });
            }
        }
    }
    let rows: Vec<Row> = all
        .iter()
        .filter(|r| r.config == "default")
        .cloned()
        .collect();
    if !a.keep_traces {
        remove_traces(&traces);
    }
    let wall = t0.elapsed().as_secs_f64();
    let mut cmd = format!("aim eval --suite {} --seeds {}", a.suite, seeds.len());
    if !a.methods.is_empty() {
        let names: Vec<&str> = a.methods.iter().map(|m| m.name()).collect();
        cmd += &format!(" --methods {}", names.join(","));
    }
    write_atomic(
        &a.out.join("eval.md"),
        report::markdown(&s, &rows, &cmd).as_bytes(),
    )?;
    write_atomic(&a.out.join("eval.csv"), report::csv(&all).as_bytes())?;
    if !a.methods.is_empty() {
        let names: Vec<String> = configs.iter().map(|c| c.0.clone()).collect();
        write_atomic(
            &a.out.join("methods.md"),
            methods::markdown(&s, &all, &names, &cmd).as_bytes(),
        )?;
        let before: Vec<Row> = all
            .iter()
            .filter(|r| r.config == "denoise none")
            .cloned()
            .collect();
        if !before.is_empty() {
            montage::write(&a.out.join("montage_before.png"), &s, &before)?;
        }
    }
    let json = serde_json::json!({"suite": s.name, "seeds": seeds, "command": cmd,
        "wall_s": wall, "conditions": s.conditions, "rows": all});
    write_atomic(
        &a.out.join("eval.json"),
        serde_json::to_string_pretty(&json)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    if rows.iter().any(|r| r.npy.is_some()) {
        montage::write(&a.out.join("montage.png"), &s, &rows)?;
    }
    let failed = all.iter().filter(|r| r.error.is_some()).count();
    let skipped = rows.iter().filter(|r| r.skipped.is_some()).count();
    eprintln!(
        "evaluated {} traces ({} conditions x {} seeds) in {wall:.1} s; {failed} failed; {skipped} skipped; wrote {}",
        rows.len() - skipped,
        s.conditions.len(),
        seeds.len(),
        a.out.join("eval.md").display()
    );
    for r in rows
        .iter()
        .filter(|r| r.skipped.is_some() && r.seed == seeds[0])
    {
        eprintln!(
            "note: {}: {}",
            r.condition,
            r.skipped.as_deref().unwrap_or("")
        );
    }
    for r in all.iter().filter(|r| r.error.is_some()) {
        eprintln!(
            "warning: {} ({}) seed {}: {}",
            r.condition,
            r.config,
            r.seed,
            r.error.as_deref().unwrap_or("")
        );
    }
    if failed > 0 {
        return Err(format!(
            "{failed} of {} images failed (see eval.md, eval.csv)",
            all.len()
        ));
    }
    Ok(())
}
