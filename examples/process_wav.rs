//! Process a WAV file from Rust: read it (and its sidecar if any), image it, print the peak.
//! Usage: cargo run --release --example process_wav -- trace.wav
use aim_audio::{read_wav, Sidecar};
use aim_dsp::pipeline::{run, Config};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path: PathBuf = std::env::args()
        .nth(1)
        .ok_or("usage: process_wav TRACE.wav")?
        .into();
    let wav = read_wav(&path)?;
    let mut acq = Sidecar::load_for(&path)?
        .map(|s| s.acquisition)
        .unwrap_or_default();
    acq.sample_rate = wav.sample_rate as f64;
    let out = run(wav.channel(0)?, &Config::new(acq))?;
    let (r, c) = out.image.argmax();
    let w = out.image.window;
    println!(
        "{} x {} image; brightest at x = {:.1} cm, y = {:.1} cm",
        w.cols,
        w.rows,
        w.x(c) * 100.0,
        w.y(r) * 100.0
    );
    for (stage, ms) in &out.report.timings_ms {
        println!("  {stage}: {ms:.1} ms");
    }
    Ok(())
}
