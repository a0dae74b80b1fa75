//! `aim`: acoustic imaging with a phone or laptop. A thin command line over the aim crates.
#![forbid(unsafe_code)]

mod batch;
mod bench_cmd;
mod calibrate_cmd;
mod calibrate_room;
mod capture_cmd;
mod capture_process;
mod demo_cmd;
mod eval;
mod geometry_args;
mod hiargs;
mod image_cmd;
mod limits;
mod outputs;
mod picture;
mod plot;
mod process_cmd;
mod process_stream;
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
    /// Image a recorded phase history from any rig (radar, sonar): .npy arrays or AFRL .mat files.
    Image(image_cmd::ImageArgs),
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
    /// How reverberant the room is: RT60, the earlier chirps' tail level, a period to use.
    Room(calibrate_room::RoomArgs),
}

/// `aim capture`; with --process the image is formed while recording (src/capture_process.rs).
fn capture_then_process(a: &capture_cmd::CaptureArgs) -> Result<(), String> {
    if a.view {
        return view_cmd::run_capture_view(a);
    }
    if a.process {
        return capture_cmd::run_capture_process(a);
    }
    capture_cmd::run_capture(a).map(|_| ())
}

/// `--window x0,x1,y0,y1` (the documented comma form, also `--window=...`) as the four values
/// `--window x0 x1 y0 y1` that clap takes (a delimited value counts as one of its four).
fn split_window(args: impl Iterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut out = Vec::new();
    let mut next_is_window = false;
    for a in args {
        let s = a.to_string_lossy().into_owned();
        let val = if next_is_window {
            Some(s.as_str())
        } else {
            s.strip_prefix("--window=")
        };
        match val {
            Some(v) if v.contains(',') => {
                if !next_is_window {
                    out.push("--window".into());
                }
                out.extend(v.split(',').map(std::ffi::OsString::from));
            }
            _ => out.push(a),
        }
        next_is_window = s == "--window";
    }
    out
}

/// clap's error as one `error:` line (with its tip, and where to look), exit 1; help and version
/// print as clap prints them, exit 0.
fn parse_error(e: clap::Error) -> ! {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        e.exit();
    }
    let text = e.render().to_string();
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = lines.next().unwrap_or("error: invalid arguments");
    let first = first.strip_prefix("error:").unwrap_or(first).trim();
    let mut msg = if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        "a command is needed".to_string()
    } else {
        first.to_string()
    };
    if let Some(tip) = text.lines().map(str::trim).find(|l| l.starts_with("tip:")) {
        msg.push_str("; ");
        msg.push_str(tip);
    }
    // The command the user typed, for the pointer to its help.
    let words: Vec<String> = std::env::args()
        .skip(1)
        .take_while(|a| !a.starts_with('-'))
        .take(2)
        .collect();
    let cmd = match words.first().map(String::as_str) {
        Some("calibrate") => words.join(" "),
        Some(w) if Cli::command_has(w) => w.to_string(),
        _ => String::new(),
    };
    let cmd = if cmd.is_empty() {
        String::new()
    } else {
        format!(" {cmd}")
    };
    eprintln!("error: {msg} (see `aim{cmd} --help`)");
    std::process::exit(1);
}

impl Cli {
    /// True when `name` is one of the subcommands.
    fn command_has(name: &str) -> bool {
        use clap::CommandFactory;
        Cli::command()
            .get_subcommands()
            .any(|c| c.get_name() == name)
    }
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
    let cli = match Cli::try_parse_from(split_window(std::env::args_os())) {
        Ok(c) => c,
        Err(e) => parse_error(e),
    };
    if matches!(&cli.cmd, Cmd::View(a) if a.screenshot.is_some()) {
        quiet_display_probe();
    }
    let res = match &cli.cmd {
        Cmd::Demo(a) => demo_cmd::run_demo(a),
        Cmd::Simulate(a) => simulate_cmd::run_simulate(a),
        Cmd::Process(a) if batch::is_batch(a) => batch::run_batch(a),
        Cmd::Process(a) => process_cmd::process(a).map(|_| ()),
        Cmd::Image(a) => image_cmd::run_image(a),
        Cmd::Bench(a) => bench_cmd::run_bench(a),
        Cmd::Eval(a) => eval::run_eval(a),
        Cmd::Capture(a) => capture_then_process(a),
        Cmd::Devices(a) => capture_cmd::run_devices(a),
        Cmd::Chirp(a) => capture_cmd::run_chirp(a).map(|_| ()),
        Cmd::Calibrate(CalibrateCmd::Response(a)) => response_cmd::run_calibrate_response(a),
        Cmd::Calibrate(CalibrateCmd::Direct(a)) => calibrate_cmd::run_calibrate_direct(a),
        Cmd::Calibrate(CalibrateCmd::Room(a)) => calibrate_room::run_calibrate_room(a),
        Cmd::View(a) => view_cmd::run_view(a),
    };
    if let Err(e) = res {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

/// A headless `aim view --screenshot` needs no display, but the GPU stack probes for a Wayland
/// one, and libwayland prints "error: XDG_RUNTIME_DIR is invalid or not set" when that variable is
/// unset (CI, a root shell): a false error line on a run that succeeds. Pointing the variable at the
/// temporary folder (no Wayland socket there) silences the probe. Only for `view`, which plays no
/// sound (PulseAudio also reads it), and before any thread exists.
fn quiet_display_probe() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
}
