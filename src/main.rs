//! `aim`: acoustic imaging with a phone or laptop. A thin command line over the aim crates: `cli`
//! parses, `commands` runs one command each over `app` (what they share) and the libraries.
#![forbid(unsafe_code)]

mod app;
mod cli;
mod commands;

use cli::{CalibrateCmd, Cmd};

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
    let cli = cli::parse();
    if matches!(&cli.cmd, Cmd::View(a) if a.screenshot.is_some()) {
        quiet_display_probe();
    }
    let res = match &cli.cmd {
        Cmd::Demo(a) => commands::demo::run(a),
        Cmd::Simulate(a) => commands::simulate::run(a),
        Cmd::Process(a) => commands::process::run(a),
        Cmd::Image(a) => commands::image::run(a),
        Cmd::Bench(a) => commands::bench::run(a),
        Cmd::Eval(a) => commands::eval::run(a),
        Cmd::Capture(a) => commands::capture::run(a),
        Cmd::Devices(a) => commands::devices::run(a),
        Cmd::Chirp(a) => commands::chirp::run(a).map(|_| ()),
        Cmd::Calibrate(CalibrateCmd::Response(a)) => commands::calibrate::response::run(a),
        Cmd::Calibrate(CalibrateCmd::Direct(a)) => commands::calibrate::direct::run(a),
        Cmd::Calibrate(CalibrateCmd::Room(a)) => commands::calibrate::room::run(a),
        Cmd::View(a) => commands::view::run(a),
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
