//! Capture a swipe with the default sound devices and image it: play the chirp train, record,
//! align on the direct path (WAV + sidecar written), then run the pipeline on the recording.
//! Usage: cargo run --release --example capture_and_process -- [OUT.wav]   (Ctrl-C stops early)
use aim_audio::{interrupt_flag, read_wav, Capture, CaptureConfig, Sidecar};
use aim_dsp::pipeline::{run, Config};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "capture.wav".into());
    let capture = Capture::open(CaptureConfig::new(&out))?;
    println!(
        "swipe the device 25 cm along the object now ({} Hz)",
        capture.sample_rate()
    );
    let stop = interrupt_flag()?;
    let report = capture.run(&stop, &mut |_| {})?;
    // The sidecar holds the acquisition, including the measured emission time of the first chirp.
    let wav = read_wav(&report.wav)?;
    let mut acq = Sidecar::load_for(&report.wav)?
        .ok_or("no sidecar")?
        .acquisition;
    acq.sample_rate = f64::from(wav.sample_rate);
    let image = run(wav.channel(0)?, &Config::new(acq))?.image;
    let (r, c) = image.argmax();
    let (x, y) = (image.window.x(c), image.window.y(r));
    println!(
        "brightest at x = {:.1} cm, y = {:.1} cm",
        x * 100.0,
        y * 100.0
    );
    Ok(())
}
