//! `aim view --screenshot` through the real binary: a headless render of a simulated trace, the
//! size asked for, an image that is not blank; bad input is one error line and a non-zero exit.
#![cfg(feature = "viewer")]
use std::path::PathBuf;
use std::process::Command;

fn aim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_aim"))
        .args(args)
        .output()
        .expect("run aim")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aim-view-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn screenshot_of_a_simulated_trace() {
    let d = scratch("shot");
    let out = aim(&["demo", "--out", d.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let wav = d.join("aim-demo.wav");
    let png = d.join("shot.png");
    let out = aim(&[
        "view",
        wav.to_str().unwrap(),
        "--screenshot",
        png.to_str().unwrap(),
        "--size",
        "900x600",
        "--compare=--no-autofocus",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let img = image::open(&png).expect("a PNG").to_rgb8();
    assert_eq!((img.width(), img.height()), (900, 600));
    // Not blank: many distinct colours (the two images, their colour maps, the text).
    let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 200, "only {} colours", colours.len());
    // No temporary file left behind.
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn screenshot_of_bad_input_is_one_error_line() {
    let d = scratch("bad");
    let png = d.join("shot.png");
    let missing = d.join("missing.wav");
    let out = aim(&[
        "view",
        missing.to_str().unwrap(),
        "--screenshot",
        png.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    // The graphics driver may log its own lines first; aim's is one `error:` line, the last.
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: ") && last.contains("missing.wav"),
        "{err}"
    );
    assert_eq!(err.matches("missing.wav").count(), 1, "{err}");
    assert!(!png.exists());
    let out = aim(&["view", "x.wav", "--size", "big"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("error: --size"));
}
