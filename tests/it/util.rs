//! Helpers shared by the integration tests.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aim-it-{}-{}", std::process::id(), name));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the built `aim` binary.
pub fn aim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aim"))
        .args(args)
        .output()
        .expect("aim runs")
}

/// Runs `aim process TRACE --report REPORT --quiet EXTRA...`, asserts it succeeded, and returns
/// the report.
pub fn process_report(trace: &Path, report: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "process",
        trace.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let out = aim(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap()
}

/// `aim simulate fixtures/scenes/SCENE.toml -o DIR/SCENE.wav`, asserted to succeed: the trace.
pub fn simulate(d: &Path, scene: &str) -> PathBuf {
    simulate_to(
        &fixture(&format!("scenes/{scene}.toml")),
        &d.join(format!("{scene}.wav")),
    )
}

/// `aim simulate SCENE -o WAV` (any scene file), asserted to succeed: `wav`.
pub fn simulate_to(scene: &Path, wav: &Path) -> PathBuf {
    let o = aim(&[
        "simulate",
        scene.to_str().unwrap(),
        "-o",
        wav.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    wav.to_path_buf()
}

/// Takes the start out of `trace`'s sidecar (so `aim process` finds it by sync, as for a user's
/// recording) and returns what it was.
pub fn remove_start(trace: &Path) -> Option<f64> {
    let mut side = aim_audio::Sidecar::load_for(trace).unwrap().unwrap();
    let start = side.acquisition.start_s.take();
    side.save_for(trace).unwrap();
    start
}

/// The repository's fixtures directory.
pub fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

/// Asserts a failed run: non-zero exit, exactly one line on stderr starting with "error:", no panic.
pub fn assert_clean_failure(out: &Output, expect: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "should fail: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "panic: {err}"
    );
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected, got: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(
        lines[0].to_lowercase().contains(&expect.to_lowercase()),
        "'{expect}' not in: {err}"
    );
}

/// The float32 image of an `.npy` file `aim` wrote.
pub fn npy(p: &Path) -> Vec<f32> {
    aim_audio::npy::read_npy_f32(p).unwrap().2
}

/// Pearson correlation of two images on the same grid.
pub fn corr(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let n = a.len() as f64;
    let ma = a.iter().map(|&v| v as f64).sum::<f64>() / n;
    let mb = b.iter().map(|&v| v as f64).sum::<f64>() / n;
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        let (x, y) = (x as f64 - ma, y as f64 - mb);
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    ab / (aa * bb).sqrt()
}

pub use crate::pulse::{pactl_load, PulseModules};
