//! What the user typed: the subcommands and their flags (clap), one module per command's flags,
//! and [`hiargs`], which turns `aim process`'s flags into the library's `Config`. Nothing here
//! imports `crate::app` or a command.
pub mod bench;
pub mod calibrate;
pub mod capture;
pub mod demo;
pub mod eval;
pub mod geometry;
pub mod hiargs;
pub mod image;
pub mod limits;
pub mod process;
pub mod simulate;
pub mod view;

use clap::{Parser, Subcommand};

/// Acoustic imaging with nothing but a phone or a laptop (synthetic-aperture sonar, after the AIM
/// paper, MobiSys 2018).
#[derive(Parser)]
#[command(name = "aim", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub cmd: Cmd,
}

// Parsed once per run: the size of the largest variant (process's flags) does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
pub enum Cmd {
    /// Simulate the built-in scene (a rectangle at 0.40 m), image it, write DIR/aim-demo.png.
    Demo(demo::DemoArgs),
    /// Render a scene file to a trace WAV with its sidecar and ground truth.
    Simulate(simulate::SimulateArgs),
    /// Image a recording: PNG, npy and a JSON report.
    Process(process::ProcessArgs),
    /// Image a recorded phase history from any rig (radar, sonar): .npy arrays or AFRL .mat files.
    Image(image::ImageArgs),
    /// Speed figures: whole `aim process`, each stage, the simulator.
    Bench(bench::BenchArgs),
    /// Play the chirp train and record the echoes while you swipe (live, with cpal).
    Capture(capture::CaptureArgs),
    /// List audio hosts and devices with their supported sample rates.
    Devices(capture::DevicesArgs),
    /// Write the chirp train as a WAV, to play from any player while recording with any recorder.
    Chirp(capture::ChirpArgs),
    /// The paper's evaluation (`--suite paper|quick|SUITE.toml`), or accuracy against time (`--pareto`).
    Eval(eval::EvalArgs),
    /// Calibrations: the speaker+mic frequency response, the clean-space direct path.
    #[command(subcommand)]
    Calibrate(CalibrateCmd),
    /// The viewer: the image with every stage switchable, compare, the recording; --screenshot.
    View(view::ViewArgs),
}

#[derive(Subcommand)]
pub enum CalibrateCmd {
    /// Measure the combined speaker+mic frequency response; write a CSV and a PNG plot.
    Response(calibrate::ResponseArgs),
    /// Record (or simulate with --scene) the clean-space direct path for `aim process --direct`.
    Direct(calibrate::DirectArgs),
    /// How reverberant the room is: RT60, the earlier chirps' tail level, a period to use.
    Room(calibrate::RoomArgs),
}

/// `--window x0,x1,y0,y1` (the documented comma form, also `--window=...`) as the four values
/// `--window x0 x1 y0 y1` that clap takes (a delimited value counts as one of its four).
pub fn split_window(args: impl Iterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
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

/// The command line parsed: clap's errors end here as one `error:` line (exit 1).
pub fn parse() -> Cli {
    match Cli::try_parse_from(split_window(std::env::args_os())) {
        Ok(c) => c,
        Err(e) => parse_error(e),
    }
}
