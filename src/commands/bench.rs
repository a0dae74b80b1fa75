//! `aim bench`: speed figures from repeated runs, reported as medians.
//!
//! The whole-process figure runs the default `aim process` as a child (read WAV, the default chain,
//! write npy/PNG/report) and labels the chain from the stages the child's report lists, so the label
//! is always the chain that ran. The per-stage table is the same children's `timings_ms`. In-process
//! imaging (single-look RMA and back-projection on the same spectra), the simulator, and with
//! `--peers` the numpy peers of `scripts/peers/`, run in alternation with aim, follow.
use crate::app::process::checked;
use crate::app::trace::write_trace;
use crate::cli::bench::BenchArgs;
use crate::cli::process::ProcessArgs;
use aim_dsp::backprojection::{backproject, BpMode};
use aim_dsp::dechirp::dechirp;
use aim_dsp::fft::Fft;
use aim_dsp::rma::{rma, RmaOptions};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Median, min and max of a sample (zeros when empty).
fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let med = if v.is_empty() { 0.0 } else { v[v.len() / 2] };
    (
        med,
        v.first().copied().unwrap_or(0.0),
        v.last().copied().unwrap_or(0.0),
    )
}

fn median(v: &[f64]) -> f64 {
    stats(v.to_vec()).0
}

/// Appends `v` to the series named `k`, keeping first-seen order.
fn push(series: &mut Vec<(String, Vec<f64>)>, k: &str, v: f64) {
    match series.iter_mut().find(|(n, _)| n == k) {
        Some((_, l)) => l.push(v),
        None => series.push((k.to_string(), vec![v])),
    }
}

/// The series of a report's time that no stage accounts for (its "total" minus its stages).
const UNTIMED: &str = "untimed (total - stages)";

/// Appends a child report's `timings_ms`, and [`UNTIMED`]: what `aim process` does outside its
/// timed stages (sidecar, the recording checks' sync on the whole recording, report building).
/// A height map made beside the chain (`height.beside_chain`) overlaps the stages: not summed.
fn push_timings(series: &mut Vec<(String, Vec<f64>)>, rep: &Value) {
    let Some(t) = rep["timings_ms"].as_object() else {
        return;
    };
    let beside = rep["height"]["beside_chain"].as_bool() == Some(true);
    let mut sum = 0.0;
    for (k, v) in t {
        let v = v.as_f64().unwrap_or(f64::NAN);
        push(series, k, v);
        if k != "total" && !(beside && k == "height") {
            sum += v;
        }
    }
    if let Some(total) = t.get("total").and_then(Value::as_f64) {
        push(series, UNTIMED, total - sum);
    }
}

/// One `aim process` child: wall time in ms and its parsed report.
fn process_child(
    exe: &Path,
    trace: &Path,
    dir: &Path,
    looks: &str,
    extra: &[String],
) -> Result<(f64, Value), String> {
    let report = dir.join("bench.report.json");
    let t = Instant::now();
    let st = Command::new(exe)
        .arg("process")
        .arg(trace)
        .args(["--looks", looks, "--quiet"])
        .args(extra)
        .arg("--npy")
        .arg(dir.join("bench.npy"))
        .arg("--png")
        .arg(dir.join("bench.png"))
        .arg("--report")
        .arg(&report)
        .status()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    if !st.success() {
        return Err("aim process failed during the benchmark".into());
    }
    let text =
        std::fs::read_to_string(&report).map_err(|e| format!("{}: {e}", report.display()))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", report.display()))?;
    Ok((ms, v))
}

/// One peer run: wall time in ms and the in-process imaging time it printed.
fn peer_child(python: &str, script: &Path, trace: &Path, out: &Path) -> Result<(f64, f64), String> {
    let t = Instant::now();
    let o = Command::new(python)
        .arg(script)
        .arg(trace)
        .arg("--npy")
        .arg(out)
        .output()
        .map_err(|e| format!("cannot run {python}: {e}"))?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        return Err(format!(
            "{} failed: {}",
            script.display(),
            err.lines().last().unwrap_or("no message")
        ));
    }
    let line = String::from_utf8_lossy(&o.stdout);
    let v: Value = serde_json::from_str(line.trim())
        .map_err(|e| format!("{}: unreadable output ({e})", script.display()))?;
    let img = v["imaging_ms"]
        .as_f64()
        .ok_or_else(|| format!("{}: no imaging_ms in its output", script.display()))?;
    Ok((ms, img))
}

/// Correlation of the magnitudes of two npy images of the same shape.
fn npy_correlation(a: &Path, b: &Path) -> Result<f64, String> {
    let (ra, ca, x) = aim_audio::npy::read_npy_f32(a).map_err(|e| e.to_string())?;
    let (rb, cb, y) = aim_audio::npy::read_npy_f32(b).map_err(|e| e.to_string())?;
    if (ra, ca) != (rb, cb) {
        return Err(format!(
            "{} is {ra}x{ca} but {} is {rb}x{cb}",
            a.display(),
            b.display()
        ));
    }
    let n = x.len() as f64;
    let (mx, my) = (
        x.iter().map(|&v| v as f64).sum::<f64>() / n,
        y.iter().map(|&v| v as f64).sum::<f64>() / n,
    );
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (&p, &q) in x.iter().zip(&y) {
        let (p, q) = (p as f64 - mx, q as f64 - my);
        sxy += p * q;
        sxx += p * p;
        syy += q * q;
    }
    Ok(sxy / (sxx * syy).sqrt().max(f64::MIN_POSITIVE))
}

/// Runs the benchmark and prints a table.
pub fn run(a: &BenchArgs) -> Result<(), String> {
    let runs = a.runs.max(1);
    crate::cli::process::parse_looks(&a.looks)?;
    // The recording, once, by the one checked path as `aim process` takes it: its plan (sidecar
    // under the `-- FLAGS`, the limits), its checks (their refusal, the two-clock correction) and
    // their warnings; a given one is read before anything is written. The in-process stages
    // time the chain `Plan::config` gives (at the corrected rate when the clocks differ).
    let read = |t: &Path| -> Result<_, String> {
        let w = aim_audio::read_wav(t).map_err(|e| e.to_string())?;
        let info = aim_audio::read_audio(t).map_err(|e| e.to_string())?.info;
        let pa = ProcessArgs::parse_tokens(t, &a.process_args)?;
        let mut plan = checked::plan(&pa, f64::from(w.sample_rate), w.frames(), true)?;
        let checks = plan.check(&w.channels[0], 0, &info)?;
        for m in plan.warnings.iter().chain(&checks.warnings) {
            eprintln!("warning: {m}");
        }
        let sc = plan.sidecar.clone().unwrap_or_default();
        Ok((t.to_path_buf(), w, sc, plan, checks, info))
    };
    let given = a.trace.as_deref().map(read).transpose()?;
    std::fs::create_dir_all(&a.dir).map_err(|e| format!("{}: {e}", a.dir.display()))?;
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let builtin = a.dir.join("bench.wav");
    if !a.memory.is_empty() || given.is_none() {
        write_trace(&aim_sim::default_scene(), &builtin, false)?;
    }
    if !a.memory.is_empty() {
        return run_memory_bench(a, &exe, &builtin);
    }
    let (trace, wav, sc, plan, checks, info) = match given {
        Some(g) => g,
        None => read(&builtin)?,
    };
    // 1. Whole process as a user runs it, and each stage as its report times it.
    let mut whole = Vec::new();
    let mut stages: Vec<(String, Vec<f64>)> = Vec::new();
    let mut rss = Vec::new();
    let (mut base_whole, mut base_stages) = (Vec::new(), Vec::new());
    // The two-mic run: the same flags and the height map.
    let mut two_args = a.process_args.clone();
    two_args.extend([
        "--height-npy".into(),
        a.dir.join("height.npy").display().to_string(),
    ]);
    let mut two = Vec::new();
    for _ in 0..runs {
        if a.height {
            two.push(process_child(&exe, &trace, &a.dir, &a.looks, &two_args)?.0);
        }
        if let Some(b) = &a.baseline {
            let (ms, rep) = process_child(b, &trace, &a.dir, &a.looks, &a.process_args)?;
            base_whole.push(ms);
            push_timings(&mut base_stages, &rep);
        }
        let (ms, rep) = process_child(&exe, &trace, &a.dir, &a.looks, &a.process_args)?;
        whole.push(ms);
        push_timings(&mut stages, &rep);
        if let Some(m) = rep["peak_rss_mib"].as_f64() {
            rss.push(m);
        }
    }
    let chain: Vec<&str> = stages
        .iter()
        .map(|(k, _)| k.as_str())
        .filter(|k| *k != "total" && *k != UNTIMED)
        .collect();
    // 2. In-process imaging: single-look RMA and back-projection on the same spectra.
    // The checked chain's configuration: the WAV's rate, whatever the sidecar says or (without
    // one) the default 48 kHz, the flags on top, corrected for two clocks, as `aim process`
    // images with it.
    let cfg = plan.config(&checks).clone();
    let acq = cfg.acq.clone();
    let mut fft = Fft::new();
    let direct = aim_dsp::sync::direct_delay_s(&acq);
    // A recording without its start in the sidecar is imaged from where sync finds it, as
    // `aim process` does.
    let start = match acq.start_s {
        Some(s) => s,
        None => {
            aim_dsp::sync::find_start(&wav.channels[0], &acq, direct, &mut fft)
                .map_err(|e| format!("{}: {e}", trace.display()))?
                .start_s
        }
    };
    let pos = acq.nominal_positions();
    let spectra = dechirp(&wav.channels[0], &acq, start, &pos, &cfg.window, &mut fft)
        .map_err(|e| e.to_string())?
        .to_spectra();
    let (mut t_dechirp, mut t_rma, mut t_bp) = (Vec::new(), Vec::new(), Vec::new());
    let (mut c_rma, mut c_bp) = (Vec::new(), Vec::new());
    let (mut t_read, mut t_check, mut t_sync) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        let t = Instant::now();
        std::hint::black_box(aim_audio::read_wav(&trace).map_err(|e| e.to_string())?);
        t_read.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        std::hint::black_box(plan.measure(&wav.channels[0], 0, &info));
        t_check.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        std::hint::black_box(
            aim_dsp::sync::find_start(&wav.channels[0], &acq, direct, &mut fft)
                .map_err(|e| e.to_string())?,
        );
        t_sync.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let sp = dechirp(&wav.channels[0], &acq, start, &pos, &cfg.window, &mut fft)
            .map_err(|e| e.to_string())?
            .to_spectra();
        t_dechirp.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(sp);
        let (t, c) = (Instant::now(), cpu_ms());
        rma(
            &spectra,
            &acq,
            &cfg.window,
            &RmaOptions::default(),
            &mut fft,
        )
        .map_err(|e| e.to_string())?;
        t_rma.push(t.elapsed().as_secs_f64() * 1e3);
        c_rma.push(cpu_ms() - c);
        let (t, c) = (Instant::now(), cpu_ms());
        backproject(
            &spectra,
            &pos,
            acq.mic_offset_m,
            acq.sound_speed,
            &cfg.window,
            BpMode::Oversampled(16),
            &mut fft,
        )
        .map_err(|e| e.to_string())?;
        t_bp.push(t.elapsed().as_secs_f64() * 1e3);
        c_bp.push(cpu_ms() - c);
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
    let extra = if a.process_args.is_empty() {
        String::new()
    } else {
        format!(" {}", a.process_args.join(" "))
    };
    // The rate the in-process stages image at, when the checks corrected two clocks.
    let imaged_at = if checks.reimage {
        format!(
            "; two clocks, imaged at {:.3} Hz as `aim process` does",
            acq.sample_rate
        )
    } else {
        String::new()
    };
    println!(
        "aim bench: {runs} runs each, median (min..max) in ms; trace {} ({:.1} s, {} chirps, {} frames at {} Hz{imaged_at})",
        trace.display(),
        wav.frames() as f64 / f64::from(wav.sample_rate),
        acq.n_chirps,
        wav.frames(),
        wav.sample_rate
    );
    let (m, lo, hi) = stats(whole.clone());
    println!(
        "  whole process `aim process --looks {}{extra} --npy --png --report` ({}): {m:.1} ({lo:.1}..{hi:.1})",
        a.looks,
        chain.join(" + ")
    );
    for (k, v) in &stages {
        let (m, lo, hi) = stats(v.clone());
        println!("    stage {k}: {m:.2} ({lo:.2}..{hi:.2})");
    }
    if !rss.is_empty() {
        let (m, lo, hi) = stats(rss);
        let rec_mib = (wav.frames() * 8) as f64 / (1 << 20) as f64;
        println!(
            "    peak resident memory, MiB: {m:.1} ({lo:.1}..{hi:.1}); the recording as f64 is {rec_mib:.2} MiB"
        );
    }
    let (md, lo, hi) = stats(t_dechirp.clone());
    let (mw, rlo, rhi) = stats(t_read);
    let mb = std::fs::metadata(&trace).map_or(0.0, |m| m.len() as f64 / 1e6);
    println!(
        "  in process, read the WAV (aim_audio::read_wav, {mb:.2} MB): {mw:.2} ({rlo:.2}..{rhi:.2}), {:.0} MB/s",
        mb / (mw / 1e3).max(1e-12)
    );
    let (mc, clo, chi) = stats(t_check);
    println!(
        "  in process, the recording checks of `aim process` (its report's `check` stage: sync on the whole recording, in-band share, direct-path noise): {mc:.2} ({clo:.2}..{chi:.2})"
    );
    let (ms, slo, shi) = stats(t_sync);
    println!("    of which sync on the whole recording (aim_dsp::sync::find_start): {ms:.2} ({slo:.2}..{shi:.2})");
    println!("  in process, dechirp to range spectra: {md:.2} ({lo:.2}..{hi:.2})");
    if let Some(b) = &a.baseline {
        println!(
            "  before/after, in alternation with {} (median ms):",
            b.display()
        );
        println!("    | stage | before | after | before/after |\n    |---|---|---|---|");
        let mut rows = vec![(
            "whole process".to_string(),
            base_whole.clone(),
            whole.clone(),
        )];
        for (k, v) in &stages {
            if let Some((_, bv)) = base_stages.iter().find(|(n, _)| n == k) {
                rows.push((k.clone(), bv.clone(), v.clone()));
            }
        }
        for (k, bv, v) in rows {
            let (mb, ma) = (median(&bv), median(&v));
            println!(
                "    | {k} | {mb:.2} | {ma:.2} | {:.2}x |",
                mb / ma.max(1e-9)
            );
        }
    }
    if a.height {
        let (mt, lo, hi) = stats(two.clone());
        let mo = median(&whole);
        // Each run's ratio to the one-channel run just after it, and their median.
        let pairs: Vec<f64> = two.iter().zip(&whole).map(|(t, o)| t / o).collect();
        println!(
            "  two mics (the height map, --height-npy), in alternation with the one-channel run: {mt:.1} ({lo:.1}..{hi:.1}); {:.2}x the one-channel {mo:.1} (median of each pair's ratio {:.2}x)",
            mt / mo.max(1e-9),
            median(&pairs)
        );
    }
    let (mr, lo, hi) = stats(t_rma.clone());
    println!("  in process, single-look RMA: {mr:.2} ({lo:.2}..{hi:.2})");
    let (mb, lo, hi) = stats(t_bp.clone());
    println!(
        "  in process, single-look back-projection (oversampled x16): {mb:.2} ({lo:.2}..{hi:.2}); {:.2}x the RMA",
        mb / mr.max(1e-9)
    );
    let (cr, cb) = (median(&c_rma), median(&c_bp));
    if cr > 0.0 {
        println!(
            "    CPU time over all threads (CLOCK_PROCESS_CPUTIME_ID), median: RMA {cr:.2}, back-projection {cb:.2}; {:.2}x",
            cb / cr
        );
    }
    let (m, lo, hi) = stats(sim_ms);
    println!("  simulate {n_scat} scatterers x 50 chirps: {m:.1} ({lo:.1}..{hi:.1})");
    if a.batch > 0 {
        run_batch_bench(a, &exe, &trace, runs.min(5))?;
    }
    if a.peers {
        // The peers read the start from the sidecar: a recording without one gets a copy that
        // has sync's, and aim's same chain runs on that copy too.
        let peer_trace = if acq.start_s.is_some() {
            trace.clone()
        } else {
            let t = a.dir.join("peer-trace.wav");
            std::fs::copy(&trace, &t).map_err(|e| format!("{}: {e}", t.display()))?;
            let mut side = sc.clone();
            side.acquisition.start_s = Some(start);
            side.save_for(&t).map_err(|e| e.to_string())?;
            t
        };
        let d = median(&t_dechirp);
        run_peers(
            a,
            &exe,
            &peer_trace,
            runs,
            d + median(&t_rma),
            d + median(&t_bp),
        )?;
    }
    Ok(())
}

/// The peer table: each peer and aim's same chain (`aim process --looks 1 --no-cancel
/// --no-autofocus --former rma|bp`: range compression and image formation, as the peers do) in
/// alternation, whole process and in-process imaging (range compression + former), with the
/// ratios and each peer's image checked against aim's (correlation of the magnitudes).
fn run_peers(
    a: &BenchArgs,
    exe: &Path,
    trace: &Path,
    runs: usize,
    aim_rma_ms: f64,
    aim_bp_ms: f64,
) -> Result<(), String> {
    let peers = [
        ("numpy omega-k", "omegak.py", "rma", aim_rma_ms),
        (
            "numpy back-projection",
            "backprojection.py",
            "bp",
            aim_bp_ms,
        ),
    ];
    for (_, s, _, _) in &peers {
        let p = a.peers_dir.join(s);
        if !p.is_file() {
            return Err(format!(
                "{}: no such peer script (run aim bench from the repository's root, or name the folder with --peers-dir)",
                p.display()
            ));
        }
    }
    println!("  peers against aim's same chain `aim process --looks 1 --no-cancel --no-autofocus --former rma|bp` ({runs} runs each, in alternation; median ms; imaging = range compression + image formation):");
    println!(
        "    | peer | peer whole | aim whole | ratio | peer imaging | aim imaging | ratio | corr |"
    );
    println!("    |---|---|---|---|---|---|---|---|");
    for (name, script, former, aim_img) in peers {
        let dir = a.dir.join(format!("peer-{former}"));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let aim_args: Vec<String> = ["--former", former, "--no-cancel", "--no-autofocus"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let peer_npy = dir.join("peer.npy");
        let (mut pw, mut pi, mut aw) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..runs {
            let (w, i) = peer_child(&a.python, &a.peers_dir.join(script), trace, &peer_npy)?;
            pw.push(w);
            pi.push(i);
            aw.push(process_child(exe, trace, &dir, "1", &aim_args)?.0);
        }
        let corr = npy_correlation(&peer_npy, &dir.join("bench.npy"))?;
        let (pw, pi, aw) = (median(&pw), median(&pi), median(&aw));
        println!(
            "    | {name} | {pw:.1} | {aw:.1} | {:.1}x | {pi:.2} | {aim_img:.2} | {:.1}x | {corr:.4} |",
            pw / aw.max(1e-9),
            pi / aim_img.max(1e-9)
        );
    }
    Ok(())
}

/// CPU time this process's threads have run so far, ms (CLOCK_PROCESS_CPUTIME_ID, exact to the
/// nanosecond for running threads too; 0 off Unix): unlike wall time, it does not count waiting
/// for a core on a loaded machine.
fn cpu_ms() -> f64 {
    #[cfg(unix)]
    {
        let t = rustix::time::clock_gettime(rustix::time::ClockId::ProcessCPUTime);
        t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 / 1e6
    }
    #[cfg(not(unix))]
    {
        0.0
    }
}

/// Batch throughput: `aim process` over `a.batch` copies of the trace with `--out-dir`, with one
/// thread and with all cores, in alternation.
fn run_batch_bench(a: &BenchArgs, exe: &Path, trace: &Path, runs: usize) -> Result<(), String> {
    let dir = a.dir.join("batch");
    let input = dir.join("in");
    std::fs::create_dir_all(&input).map_err(|e| format!("{}: {e}", input.display()))?;
    let copy = |from: &Path, to: &Path| {
        std::fs::copy(from, to).map_err(|e| format!("{}: {e}", to.display()))
    };
    let mask = trace.with_extension("truth.npy");
    if mask.is_file() {
        copy(&mask, &input.join(mask.file_name().unwrap_or_default()))?;
    }
    let mut traces = Vec::new();
    for i in 0..a.batch {
        let t = input.join(format!("trace{i:03}.wav"));
        copy(trace, &t)?;
        let side = aim_audio::sidecar::sidecar_path(trace);
        if side.is_file() {
            copy(&side, &aim_audio::sidecar::sidecar_path(&t))?;
        }
        traces.push(t);
    }
    let run = |threads: Option<&str>| -> Result<f64, String> {
        let mut c = Command::new(exe);
        c.arg("process")
            .args(&traces)
            .arg("--out-dir")
            .arg(dir.join("out"))
            .args(["--looks", &a.looks, "--quiet"])
            .args(&a.process_args);
        if let Some(n) = threads {
            c.env("RAYON_NUM_THREADS", n);
        }
        let t = Instant::now();
        let st = c
            .status()
            .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
        if !st.success() {
            return Err("the batch failed during the benchmark".into());
        }
        Ok(t.elapsed().as_secs_f64() * 1e3)
    };
    let (mut one, mut all) = (Vec::new(), Vec::new());
    let (mut cpu_one, mut cpu_all) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        let c = children_cpu_ms();
        one.push(run(Some("1"))?);
        cpu_one.push(children_cpu_ms() - c);
        let c = children_cpu_ms();
        all.push(run(None)?);
        cpu_all.push(children_cpu_ms() - c);
    }
    let (m1, ma) = (median(&one), median(&all));
    let per_s = |ms: f64| a.batch as f64 / (ms / 1e3);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "  batch of {} traces (`aim process T1.wav ... --out-dir`, {runs} runs in alternation, median): one thread {m1:.0} ms ({:.1} traces/s), {cores} cores {ma:.0} ms ({:.1} traces/s); throughput {:.2}x",
        a.batch,
        per_s(m1),
        per_s(ma),
        m1 / ma.max(1e-9)
    );
    // The CPU-time model: on `cores` idle cores the one-thread batch takes its CPU time, the
    // parallel one at least its CPU time over the threads that share the traces (the busiest
    // thread has ceil(N / P) of the N traces); the ratio is what an idle machine would give.
    let (c1, ca) = (median(&cpu_one), median(&cpu_all));
    if c1 > 0.0 && ca > 0.0 {
        let p = cores.min(a.batch.max(1));
        let busiest = a.batch.div_ceil(p) as f64 / a.batch.max(1) as f64;
        println!(
            "    CPU time of the children (user + sys, median): one thread {c1:.0} ms, {cores} cores {ca:.0} ms; wall/CPU {:.2} and {:.2} (above 1: waiting for a core, the machine is loaded: load average {}); predicted throughput on {p} idle cores {:.2}x",
            m1 / c1,
            ma / ca,
            load_average(),
            c1 / (ca * busiest)
        );
    }
    Ok(())
}

/// CPU time (user + sys) of this process's waited-for children so far, ms (cutime + cstime of
/// /proc/self/stat, in USER_HZ = 100 ticks a second; 0 off Linux).
fn children_cpu_ms() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name in parentheses start at field 3; cutime is 16, cstime 17.
    let rest = s.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(13) + tick(14)) * 10.0
}

/// The 1-minute load average ("-" off Linux).
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "-".into())
}

/// `--memory`: the bench trace as it is (5 s) and after a lead-in of quiet noise, so that it lasts
/// each given number of minutes (16-bit; the sidecar's start moved by the lead-in, so both runs
/// skip sync: the stream's sync on the first chirps does not lock on this trace, see
/// docs/speed.md); the child's peak RSS (VmHWM) for the whole read and for `--stream`, and from
/// the longest and shortest rows the MiB each added MiB of recording (as f64) costs: the copies
/// of the recording a run holds (0 = flat).
fn run_memory_bench(a: &BenchArgs, exe: &Path, trace: &Path) -> Result<(), String> {
    use aim_audio::{read_wav, write_wav, SampleFormat, Sidecar, Wav};
    let wav = read_wav(trace).map_err(|e| e.0)?;
    let fs = wav.sample_rate;
    let rec = wav.channel(0).map_err(|e| e.0)?;
    let side = Sidecar::load_for(trace)
        .map_err(|e| e.to_string())?
        .ok_or("the bench trace has no sidecar")?;
    let start = side.acquisition.start_s.unwrap_or(0.0);
    println!(
        "peak resident memory (VmHWM of the child), default chain, {} looks",
        a.looks
    );
    println!(
        "| recording | samples as f64 MiB | aim process MiB | aim process --stream MiB | stream kept samples |"
    );
    println!("|---|---|---|---|---|");
    let mut lengths = vec![None];
    lengths.extend(a.memory.iter().map(|&m| Some(m)));
    let mut rows: Vec<(f64, Option<f64>, Option<f64>)> = Vec::new();
    for min in lengths {
        let total = match min {
            None => rec.len(),
            Some(min) if min.is_finite() && min > 0.0 && min <= 60.0 => {
                (min * 60.0 * f64::from(fs)) as usize
            }
            Some(min) => return Err(format!("--memory: minutes in (0, 60] (got {min})")),
        };
        if total < rec.len() {
            return Err(format!("--memory {min:?}: shorter than the 5 s trace"));
        }
        let lead = total - rec.len();
        // Deterministic low noise (an LCG: no dependency), 60 dB under the chirps.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut long: Vec<f64> = (0..lead)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-3
            })
            .collect();
        long.extend_from_slice(rec);
        let label = min.map_or("5s".to_string(), |m| format!("{m}min"));
        let p = a.dir.join(format!("memory-{label}.wav"));
        write_wav(
            &p,
            &Wav {
                sample_rate: fs,
                channels: vec![long],
            },
            SampleFormat::Int16,
        )
        .map_err(|e| e.0)?;
        let mut sc = side.clone();
        sc.acquisition.start_s = Some(start + lead as f64 / f64::from(fs));
        sc.truth = None;
        sc.save_for(&p).map_err(|e| e.to_string())?;
        let mut row = Vec::new();
        for extra in [&[][..], &["--stream".to_string()][..]] {
            let mut args = a.process_args.clone();
            args.extend_from_slice(extra);
            let (_, rep) = process_child(exe, &p, &a.dir, &a.looks, &args)?;
            row.push((
                rep["peak_rss_mib"].as_f64(),
                rep["samples_kept_max"].as_u64(),
            ));
        }
        let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.1}"));
        let mib = total as f64 * 8.0 / 1048576.0;
        println!(
            "| {label} ({total} frames) | {mib:.1} | {} | {} | {} |",
            f(row[0].0),
            f(row[1].0),
            row[1].1.map_or("-".into(), |v| v.to_string())
        );
        rows.push((mib, row[0].0, row[1].0));
        let _ = std::fs::remove_file(&p);
        let _ = std::fs::remove_file(p.with_extension("json"));
    }
    if let (Some(s), Some(l)) = (rows.first(), rows.last()) {
        if l.0 > s.0 {
            let slope = |a: Option<f64>, b: Option<f64>| {
                a.zip(b)
                    .map_or("-".into(), |(a, b)| format!("{:.2}", (b - a) / (l.0 - s.0)))
            };
            println!(
                "  MiB of peak RSS per MiB of recording (as f64), {:.1} to {:.1} MiB: aim process {}, --stream {}",
                s.0,
                l.0,
                slope(s.1, l.1),
                slope(s.2, l.2)
            );
        }
    }
    Ok(())
}
