//! End-to-end `aim calibrate response` on the real phone recordings in fixtures/phones (copied from their source with its licence: fixtures/phones/README.md).
use std::path::{Path, PathBuf};
use std::process::Command;

fn phones() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/phones")
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aim-calibrate-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Reads `freq_hz,gain_db` rows (skipping `#` comments).
fn read_csv(p: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(p).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split(',').map(|v| v.trim().parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect()
}

#[test]
fn nexus_6p_dip_near_16_1_khz_end_to_end() {
    let d = out_dir("nexus");
    let csv = d.join("resp.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_aim"))
        .args(["calibrate", "response", "--played"])
        .arg(phones().join("played_sweep.wav"))
        .arg("--recorded")
        .arg(phones().join("nexus6p_mic_onhand.wav"))
        .args(["--channel", "0", "-o"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8_lossy(&out.stdout);
    assert!(
        line.contains("spread") && line.contains("deepest dip"),
        "{line}"
    );
    assert!(d.join("resp.png").exists());
    let rows = read_csv(&csv);
    let band = |lo: f64, hi: f64| {
        rows.iter()
            .filter(move |(f, _)| *f >= lo && *f <= hi)
            .map(|(_, g)| *g)
    };
    let dip = band(15_600.0, 16_600.0).fold(f64::MAX, f64::min);
    let left = band(14_600.0, 15_400.0).fold(f64::MIN, f64::max);
    let right = band(16_800.0, 17_600.0).fold(f64::MIN, f64::max);
    assert!(
        left - dip >= 3.0 && right - dip >= 3.0,
        "dip {dip}, sides {left} {right}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bad_input_is_one_line_and_nonzero() {
    let out = Command::new(env!("CARGO_BIN_EXE_aim"))
        .args([
            "calibrate",
            "response",
            "--played",
            "/nonexistent/p.wav",
            "--recorded",
            "/nonexistent/r.wav",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("no such file"), "{err}");
}
