//! `aim-loopback`: the capture machinery without the `aim` CLI, for the loopback tests and for
//! measuring captures through a sound server.
//!
//! ```text
//! aim-loopback capture OUT.wav [--seconds S] [--rate HZ] [--input ID] [--output ID] [--buffer FRAMES]
//! aim-loopback bench [--runs 10] [--seconds 5] [--rate HZ] [--buffer FRAMES] [--dir DIR]
//! ```
//! `capture` prints one JSON line with the report; Ctrl-C stops it cleanly (valid WAV and
//! sidecar kept) and it then exits with status 130. `bench` runs several captures and prints a
//! table: chirps found, spacing error, stream delay and its spread, xruns, CPU per audio second.
#![forbid(unsafe_code)]
use aim_audio::capture::{Capture, CaptureConfig, CaptureReport};
use aim_audio::interrupt_flag;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

struct Opts {
    positional: Vec<String>,
    seconds: f64,
    rate: Option<u32>,
    input: Option<String>,
    output: Option<String>,
    runs: usize,
    dir: Option<PathBuf>,
    buffer: Option<u32>,
}

fn parse(args: &[String]) -> Result<Opts, String> {
    let mut o = Opts {
        positional: vec![],
        seconds: 5.0,
        rate: None,
        input: None,
        output: None,
        runs: 10,
        dir: None,
        buffer: None,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{name} needs a value"))
        };
        match a.as_str() {
            "--seconds" => o.seconds = val(a)?.parse().map_err(|_| "--seconds: not a number")?,
            "--rate" => o.rate = Some(val(a)?.parse().map_err(|_| "--rate: not an integer")?),
            "--input" => o.input = Some(val(a)?),
            "--output" => o.output = Some(val(a)?),
            "--runs" => o.runs = val(a)?.parse().map_err(|_| "--runs: not an integer")?,
            "--buffer" => o.buffer = Some(val(a)?.parse().map_err(|_| "--buffer: not an integer")?),
            "--dir" => o.dir = Some(PathBuf::from(val(a)?)),
            s if s.starts_with("--") => return Err(format!("unknown option {s}")),
            s => o.positional.push(s.to_string()),
        }
    }
    Ok(o)
}

/// User + system CPU seconds of this process so far, from /proc/self/stat.
fn cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // Fields 14 and 15 of stat(5) (utime, stime) are 11 and 12 after "pid (comm) ".
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0) // USER_HZ is 100 on Linux
}

fn config(o: &Opts, path: PathBuf) -> Result<CaptureConfig, String> {
    let mut c = CaptureConfig::new(path)
        .with_seconds(o.seconds)
        .map_err(|e| e.0)?;
    c.preferred_rate = o.rate;
    if let Some(b) = o.buffer {
        c.buffer_frames = b;
    }
    c.input = o.input.clone();
    c.output = o.output.clone();
    Ok(c)
}

fn report_json(r: &CaptureReport, cpu: Option<f64>) -> serde_json::Value {
    let a = r.alignment.as_ref();
    json!({
        "wav": r.wav, "sidecar": r.sidecar, "sample_rate": r.sample_rate,
        "frames_requested": r.frames_requested, "frames_written": r.frames_written,
        "frames_dropped": r.frames_dropped, "xruns_input": r.xruns_input, "xruns_output": r.xruns_output,
        "frames_lost_input": r.frames_lost_input, "frames_lost_output": r.frames_lost_output,
        "gaps": r.gaps, "off_slot": r.off_slot, "input_jitter_frames": r.input_jitter_frames,
        "interrupted": r.interrupted, "chirps_planned": r.chirps_planned,
        "chirps_found": a.map(|a| a.chirps_found), "indices": a.map(|a| a.indices.clone()),
        "spacing_error_max": a.map(|a| a.spacing_error_max),
        "spacing_error_max_fine": a.map(|a| a.spacing_error_max_fine),
        "delay_samples": a.map(|a| a.delay_samples), "start_s": a.map(|a| a.start_s),
        "ncc_min": a.map(|a| a.ncc_min), "timestamp_delay_samples": r.timestamp_delay_samples,
        "first_input_s": r.first_input_s, "input": r.input.id, "output": r.output.id,
        "input_buffer_frames": r.input.buffer_frames, "output_buffer_frames": r.output.buffer_frames,
        "cpu_s": cpu, "warnings": r.warnings,
    })
}

fn run_capture(o: &Opts) -> Result<ExitCode, String> {
    let out = o
        .positional
        .get(1)
        .ok_or("capture needs an output WAV path")?;
    let stop = interrupt_flag().map_err(|e| e.0)?;
    let cap = Capture::open(config(o, PathBuf::from(out))?).map_err(|e| e.0)?;
    eprintln!(
        "recording {} frames at {} Hz",
        cap.total_frames(),
        cap.sample_rate()
    );
    let c0 = cpu_s();
    let r = cap.run(&stop, &mut |_| {}).map_err(|e| e.0)?;
    let cpu = c0.zip(cpu_s()).map(|(a, b)| b - a);
    println!("{}", report_json(&r, cpu));
    if r.interrupted {
        eprintln!(
            "interrupted: kept {} frames in {}",
            r.frames_written,
            r.wav.display()
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

fn stats(v: &[f64]) -> (f64, f64, f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, sd, lo, hi)
}

fn run_bench(o: &Opts) -> Result<ExitCode, String> {
    let dir = o
        .dir
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("aim-loopback-bench"));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let stop = interrupt_flag().map_err(|e| e.0)?;
    println!(
        "{:>3} {:>6} {:>5} {:>7} {:>9} {:>9} {:>12} {:>10} {:>6} {:>8} {:>7}",
        "run",
        "rate",
        "buf",
        "chirps",
        "space_err",
        "fine_err",
        "delay_smp",
        "ts_delay",
        "xruns",
        "lost",
        "cpu/s"
    );
    let (mut delays, mut cpus, mut all_ok) = (Vec::new(), Vec::new(), true);
    let mut rate = 48_000.0;
    for i in 0..o.runs {
        let path = dir.join(format!("run{i:02}.wav"));
        let c0 = cpu_s();
        let r = Capture::open(config(o, path)?)
            .and_then(|c| c.run(&stop, &mut |_| {}))
            .map_err(|e| e.0)?;
        let cpu = c0.zip(cpu_s()).map(|(a, b)| b - a);
        rate = f64::from(r.sample_rate);
        let audio_s = r.frames_written as f64 / f64::from(r.sample_rate);
        let cps = cpu.map(|c| c / audio_s);
        let a = r.alignment.as_ref();
        let found = a.map_or(0, |a| a.chirps_found);
        let lost = r.frames_requested - r.frames_written + r.frames_dropped;
        all_ok &=
            found == r.chirps_planned && a.is_some_and(|a| a.spacing_error_max <= 1.0) && lost == 0;
        if let Some(a) = a {
            delays.push(a.delay_samples);
        }
        cpus.extend(cps);
        println!(
            "{:>3} {:>6} {:>5} {:>3}/{:<3} {:>9.0} {:>9.3} {:>12.2} {:>10.1} {:>3}/{:<2} {:>8} {:>7.4}",
            i,
            r.sample_rate,
            r.input.buffer_frames.unwrap_or(0),
            found,
            r.chirps_planned,
            a.map_or(f64::NAN, |a| a.spacing_error_max),
            a.map_or(f64::NAN, |a| a.spacing_error_max_fine),
            a.map_or(f64::NAN, |a| a.delay_samples),
            r.timestamp_delay_samples.unwrap_or(f64::NAN),
            r.xruns_input,
            r.xruns_output,
            lost,
            cps.unwrap_or(f64::NAN),
        );
        if stop.load(std::sync::atomic::Ordering::SeqCst) {
            break;
        }
    }
    let (m, sd, lo, hi) = stats(&delays);
    println!("stream delay over {} runs: mean {m:.1} samples, sd {sd:.1}, min {lo:.1}, max {hi:.1}, spread (max-min) {:.1} samples = {:.2} ms", delays.len(), hi - lo, 1e3 * (hi - lo) / rate);
    let (cm, _, _, chi) = stats(&cpus);
    println!("cpu (user+sys) per second of audio: mean {cm:.4} s/s, max {chi:.4} s/s");
    println!(
        "{}",
        if all_ok {
            "all runs: every chirp found, spacing within 1 sample, no frame lost"
        } else {
            "SOME RUNS FAILED the checks above"
        }
    );
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let r = parse(&args).and_then(|o| match o.positional.first().map(String::as_str) {
        Some("capture") => run_capture(&o),
        Some("bench") => run_bench(&o),
        _ => Err("usage: aim-loopback capture OUT.wav [--seconds S] [--rate HZ] [--input ID] [--output ID] | bench [--runs N] [--seconds S] [--rate HZ] [--dir DIR]".into()),
    });
    match r {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
