//! What differs between the platforms the design card names (Linux, Windows, macOS) and must not
//! change what `aim` does: line endings of the text inputs (scenes, response CSVs), file names with
//! spaces, native path forms (on Windows a drive letter and backslashes), and the refusals that keep
//! an input from being overwritten (a hard link to it, the same file named another way). These run
//! on every platform; CI runs them on Linux and, cross-compiled, under Wine (scripts/windows-test).
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn aim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aim"))
        .args(args)
        .output()
        .expect("aim runs")
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A failure with exactly one `error:` line and no panic.
fn one_error_line(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "expected a failure, got success");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aim platform {}-{}", std::process::id(), name));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The same text with CRLF line endings (as a Windows editor saves it).
fn crlf(text: &str) -> String {
    text.replace("\r\n", "\n").replace('\n', "\r\n")
}

#[test]
fn a_scene_with_crlf_line_endings_renders_the_same_trace() {
    let d = scratch("crlf scene");
    let text = std::fs::read_to_string(fixture("scenes/point.toml")).unwrap();
    let lf = d.join("point lf.toml");
    let cr = d.join("point crlf.toml");
    std::fs::write(&lf, text.replace("\r\n", "\n")).unwrap();
    std::fs::write(&cr, crlf(&text)).unwrap();
    assert!(std::fs::read(&cr).unwrap().windows(2).any(|w| w == b"\r\n"));
    for (scene, wav) in [(&lf, "lf.wav"), (&cr, "crlf.wav")] {
        ok(&aim(&["simulate", s(scene), "-o", s(&d.join(wav))]));
    }
    assert_eq!(
        std::fs::read(d.join("lf.wav")).unwrap(),
        std::fs::read(d.join("crlf.wav")).unwrap(),
        "the CRLF scene must render the same samples"
    );
}

#[test]
fn a_response_csv_with_crlf_line_endings_gives_the_same_image() {
    let d = scratch("crlf csv");
    let wav = d.join("point trace.wav");
    ok(&aim(&[
        "simulate",
        s(&fixture("scenes/point.toml")),
        "-o",
        s(&wav),
    ]));
    let text = std::fs::read_to_string(fixture("responses/paper_like.csv")).unwrap();
    let lf = d.join("resp lf.csv");
    let cr = d.join("resp crlf.csv");
    std::fs::write(&lf, text.replace("\r\n", "\n")).unwrap();
    std::fs::write(&cr, crlf(&text)).unwrap();
    for (csv, npy) in [(&lf, "lf.npy"), (&cr, "crlf.npy")] {
        ok(&aim(&[
            "process",
            s(&wav),
            "--response",
            s(csv),
            "--npy",
            s(&d.join(npy)),
            "--quiet",
        ]));
    }
    assert_eq!(
        std::fs::read(d.join("lf.npy")).unwrap(),
        std::fs::read(d.join("crlf.npy")).unwrap()
    );
}

#[test]
fn file_names_with_spaces_are_read_and_written() {
    let d = scratch("spaces");
    let wav = d.join("my swipe 1.wav");
    ok(&aim(&[
        "simulate",
        s(&fixture("scenes/point.toml")),
        "-o",
        s(&wav),
    ]));
    let png = d.join("the image.png");
    let rep = d.join("the report.json");
    ok(&aim(&[
        "process",
        s(&wav),
        "--png",
        s(&png),
        "--report",
        s(&rep),
        "--quiet",
    ]));
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    assert_eq!(r["chirps"], 50);
}

#[test]
fn an_output_on_an_input_is_refused_however_it_is_named() {
    let d = scratch("alias");
    let wav = d.join("t.wav");
    ok(&aim(&[
        "simulate",
        s(&fixture("scenes/point.toml")),
        "-o",
        s(&wav),
    ]));
    let before = std::fs::read(&wav).unwrap();
    std::fs::hard_link(&wav, d.join("hard.png")).unwrap();
    let sub = d.join("sub");
    std::fs::create_dir(&sub).unwrap();
    let mut names = vec![
        wav.clone(),
        d.join("hard.png"),
        sub.join("..").join("t.wav"),
    ];
    if cfg!(windows) {
        // The same file in Windows' other spellings: forward slashes, and another case (NTFS
        // and Wine's mapping are case-insensitive).
        names.push(PathBuf::from(s(&wav).replace('\\', "/")));
        names.push(d.join("T.WAV"));
    }
    for n in &names {
        let o = aim(&["process", s(&wav), "--png", s(n)]);
        let e = one_error_line(&o);
        assert!(e.contains("overwrite the input"), "{}: {e}", n.display());
    }
    assert_eq!(
        std::fs::read(&wav).unwrap(),
        before,
        "the input is untouched"
    );
}

/// On Windows: an absolute path with its drive letter and backslashes, and a relative one with
/// backslashes, as a Windows user types them.
#[cfg(windows)]
#[test]
fn windows_paths_with_drive_letters_and_backslashes() {
    let d = scratch("drive");
    let abs = std::fs::canonicalize(&d).unwrap();
    // canonicalize gives the verbatim form (\\?\C:\...); a user types C:\...
    let typed = s(&abs).trim_start_matches(r"\\?\").to_string();
    assert!(
        typed.as_bytes().get(1) == Some(&b':') && typed.contains('\\'),
        "{typed}"
    );
    let wav = format!(r"{typed}\a trace.wav");
    ok(&aim(&[
        "simulate",
        s(&fixture("scenes/point.toml")),
        "-o",
        &wav,
    ]));
    let png = format!(r"{typed}\out\img.png");
    std::fs::create_dir(format!(r"{typed}\out")).unwrap();
    ok(&aim(&["process", &wav, "--png", &png, "--quiet"]));
    assert!(Path::new(&png).exists());
    // Relative, with backslashes, from the scratch folder.
    let o = Command::new(env!("CARGO_BIN_EXE_aim"))
        .current_dir(&d)
        .args([
            "process",
            r".\a trace.wav",
            "--npy",
            r"out\img.npy",
            "--quiet",
        ])
        .output()
        .unwrap();
    ok(&o);
    assert!(d.join("out").join("img.npy").exists());
}
