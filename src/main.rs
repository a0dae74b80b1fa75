//! `aim`: acoustic imaging with a phone or laptop. A thin command line over the aim crates.
#![forbid(unsafe_code)]

mod batch;
mod bench_cmd;
mod calibrate_cmd;
mod capture_cmd;
mod demo_cmd;
mod eval;
mod geometry_args;
mod hiargs;
mod picture;
mod plot;
mod process_cmd;
mod recording_check;
mod response_cmd;
mod simulate_cmd;
mod view_cmd;

use clap::{Parser, Subcommand};

/// Acoustic imaging with nothing but a phone or a laptop (synthetic-aperture sonar, after the AIM
/// paper, MobiSys 2018).
#[derive(Parser)]
#[command(name = "aim", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

// Parsed once per run: the size of the largest variant (process's flags) does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Cmd {
    /// Simulate the built-in scene (a rectangle at 0.40 m), image it, write DIR/aim-demo.png.
    Demo(demo_cmd::DemoArgs),
    /// Render a scene file to a trace WAV with its sidecar and ground truth.
    Simulate(simulate_cmd::SimulateArgs),
    /// Image a recording: PNG, npy and a JSON report.
    Process(process_cmd::ProcessArgs),
    /// Speed figures: whole `aim process`, each stage, the simulator.
    Bench(bench_cmd::BenchArgs),
    /// Play the chirp train and record the echoes while you swipe (live, with cpal).
    Capture(capture_cmd::CaptureArgs),
    /// List audio hosts and devices with their supported sample rates.
    Devices(capture_cmd::DevicesArgs),
    /// Write the chirp train as a WAV, to play from any player while recording with any recorder.
    Chirp(capture_cmd::ChirpArgs),
    /// The paper's evaluation (`--suite paper|quick|SUITE.toml`), or accuracy against time (`--pareto`).
    Eval(eval::EvalArgs),
    /// Calibrations: the speaker+mic frequency response, the clean-space direct path.
    #[command(subcommand)]
    Calibrate(CalibrateCmd),
    /// The viewer: the image with every stage switchable, compare, the recording; --screenshot.
    View(view_cmd::ViewArgs),
}

#[derive(Subcommand)]
enum CalibrateCmd {
    /// Measure the combined speaker+mic frequency response; write a CSV and a PNG plot.
    Response(response_cmd::ResponseArgs),
    /// Record (or simulate with --scene) the clean-space direct path for `aim process --direct`.
    Direct(calibrate_cmd::DirectArgs),
}

/// `aim capture`, then `aim process` on the result when --process is given.
fn capture_then_process(a: &capture_cmd::CaptureArgs) -> Result<(), String> {
    if a.view {
        return view_cmd::run_capture_view(a);
    }
    let wav = capture_cmd::run_capture(a)?;
    if a.process {
        let mut pa = process_cmd::ProcessArgs::defaults(wav.clone());
        pa.png = Some(wav.with_extension("png"));
        pa.report = Some(wav.with_extension("report.json"));
        process_cmd::process(&pa)?;
    }
    Ok(())
}

fn main() {
    // A bug must still end in one line, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("error: internal error ({msg}); please report it");
    }));
    let cli = Cli::parse();
    let res = match &cli.cmd {
        Cmd::Demo(a) => demo_cmd::run_demo(a),
        Cmd::Simulate(a) => simulate_cmd::run_simulate(a),
        Cmd::Process(a) if batch::is_batch(a) => batch::run_batch(a),
        Cmd::Process(a) => process_cmd::process(a).map(|_| ()),
        Cmd::Bench(a) => bench_cmd::run_bench(a),
        Cmd::Eval(a) => eval::run_eval(a),
        Cmd::Capture(a) => capture_then_process(a),
        Cmd::Devices(a) => capture_cmd::run_devices(a),
        Cmd::Chirp(a) => capture_cmd::run_chirp(a).map(|_| ()),
        Cmd::Calibrate(CalibrateCmd::Response(a)) => response_cmd::run_calibrate_response(a),
        Cmd::Calibrate(CalibrateCmd::Direct(a)) => calibrate_cmd::run_calibrate_direct(a),
        Cmd::View(a) => view_cmd::run_view(a),
    };
    if let Err(e) = res {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
