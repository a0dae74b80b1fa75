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

/// True when a loopback capture can be opened (scripts/test starts the PulseAudio loopback:
/// .ci/pulse-setup.sh); fails instead under AIM_REQUIRE_LOOPBACK=1, as the capture tests do.
fn loopback_or_skip() -> bool {
    let probe = std::env::temp_dir().join(format!("aim-view-probe-{}.wav", std::process::id()));
    match aim_audio::capture::Capture::open(aim_audio::capture::CaptureConfig::new(probe)) {
        Ok(_) => true,
        Err(e) => {
            if std::env::var("AIM_REQUIRE_LOOPBACK").is_ok_and(|v| v == "1") {
                panic!("AIM_REQUIRE_LOOPBACK=1 but no loopback capture can be opened: {e}");
            }
            eprintln!("skipped: no sound server ({e})");
            false
        }
    }
}

/// `aim capture --view --screenshot` for real: the chirps through the loopback, the viewer
/// following the capture headless, the recording imaged and the window rendered once it is.
#[test]
fn capture_view_screenshot_through_the_loopback() {
    if !loopback_or_skip() {
        return;
    }
    let d = scratch("capture");
    let wav = d.join("cap.wav");
    let png = d.join("cap-view.png");
    let out = aim(&[
        "capture",
        "-o",
        wav.to_str().unwrap(),
        "--seconds",
        "2",
        "--countdown",
        "1",
        "--view",
        "--screenshot",
        png.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("starting in 1..."), "{err}");
    assert!(err.contains(&format!("wrote {}", png.display())), "{err}");
    let rec = aim_audio::read_wav(&wav).expect("the capture's WAV");
    assert!(rec.frames() > 2 * 44_100, "{} frames", rec.frames());
    assert!(wav.with_extension("json").exists(), "no sidecar");
    let img = image::open(&png).expect("a PNG").to_rgb8();
    assert_eq!((img.width(), img.height()), (1280, 800));
    let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 200, "only {} colours", colours.len());
}

/// A capture that cannot start ends a headless live view with its one error line, no PNG.
#[test]
fn capture_view_of_a_missing_device_is_one_error_line() {
    let d = scratch("capture-bad");
    let png = d.join("shot.png");
    let out = aim(&[
        "capture",
        "-o",
        d.join("cap.wav").to_str().unwrap(),
        "--input",
        "no-such-device-aim-test",
        "--countdown",
        "0",
        "--view",
        "--screenshot",
        png.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let last = err.lines().last().unwrap_or_default();
    assert!(last.starts_with("error: "), "{err}");
    // The graphics stack may log its own lines; aim's error is the last and the only one.
    assert!(last.contains("no-such-device-aim-test"), "{err}");
    assert_eq!(err.matches("no-such-device-aim-test").count(), 1, "{err}");
    assert!(!png.exists());
    // --screenshot belongs to --view.
    let out = aim(&["capture", "-o", "x.wav", "--screenshot", "s.png"]);
    assert!(!out.status.success());
}
