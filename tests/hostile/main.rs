//! The hostile-input suite (issue 17): every class of bad input the issue lists, each case run
//! through the real `aim` binary and checked for: exit status 1 and exactly one stderr line
//! starting `error:` (or exit 0, with the expected `warning:` line, when the input is valid), no
//! panic, no input changed (hashed before and after), no partial or temporary output left.
//!
//! Run with `cargo test --release --test hostile -- --nocapture` to see the per-class counts.
//!
//! Compare mode (scripts/hostile-compare): with `AIM_HOSTILE_BIN=PATH` the cases run against that
//! binary (e.g. one built before the hardening) instead of this build's, each under a memory
//! limit and a time limit (a hang or an abort counts as a failed case), inputs an earlier case
//! changed are restored, and the classes print their counts instead of failing. The fixtures
//! (traces, scenes) are still made by this build's binary.
// Its cases use Unix special files (/dev/zero, FIFOs, symbolic links): Unix only. What differs on
// Windows is in tests/platform.rs.
#![cfg(unix)]

mod capture;
mod numerics;
#[path = "../common/pulse.rs"]
mod pulse;
mod wavgen;

use std::collections::BTreeMap;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// What a case must end in.
#[derive(Clone, Debug)]
enum Expect {
    /// Exit 1, one `error:` line containing this (case-insensitive).
    Fail(&'static str),
    /// Exit 0 and a `warning:` line containing this.
    Warn(&'static str),
    /// Exit 0, no panic.
    Ok,
    /// Either a success or one clean `error:` line (mutated files that may or may not parse).
    Either,
}

/// One hostile case: the arguments of `aim`, run in `dir`.
struct Case {
    name: String,
    args: Vec<String>,
    expect: Expect,
    /// Extra environment (e.g. a shell wrapper sets a file-size limit).
    shell: Option<String>,
}

fn case(name: &str, args: &[&str], expect: Expect) -> Case {
    Case {
        name: name.into(),
        args: args.iter().map(|s| s.to_string()).collect(),
        expect,
        shell: None,
    }
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_aim")
}

/// The binary the cases run against: this build's, or `AIM_HOSTILE_BIN` in compare mode.
fn under_test() -> Option<String> {
    std::env::var("AIM_HOSTILE_BIN")
        .ok()
        .filter(|b| !b.is_empty())
}

/// Compare mode's limits per case: address space (KiB, for `ulimit -v`) and seconds.
const COMPARE_VMEM_KIB: u64 = 3 << 20;
const COMPARE_TIMEOUT_S: u32 = 20;

/// A fresh directory for one class.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aim-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The repository's fixtures.
fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

/// A simulated point trace with its sidecar (rendered once for the whole suite).
fn base() -> &'static PathBuf {
    static B: OnceLock<PathBuf> = OnceLock::new();
    B.get_or_init(|| {
        let d = scratch("base");
        let out = d.join("t.wav");
        let o = Command::new(bin())
            .args([
                "simulate",
                fixture("scenes/point.toml").to_str().unwrap(),
                "-o",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    })
}

/// Copies the base trace and its sidecar into `dir` as NAME.wav / NAME.json.
fn trace_in(dir: &Path, name: &str) -> PathBuf {
    let b = base();
    let t = dir.join(format!("{name}.wav"));
    std::fs::copy(b, &t).unwrap();
    std::fs::copy(b.with_extension("json"), t.with_extension("json")).unwrap();
    t
}

/// Every file under `dir` with a hash of its contents (a link: of its target's name, so a link
/// to /dev/zero is never read).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, u64> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let meta = std::fs::symlink_metadata(&p).unwrap();
            let mut h = std::collections::hash_map::DefaultHasher::new();
            if meta.file_type().is_symlink() {
                std::fs::read_link(&p).unwrap().hash(&mut h);
            } else if meta.is_dir() {
                stack.push(p.clone());
                continue;
            } else {
                std::fs::read(&p).unwrap().hash(&mut h);
            }
            m.insert(p, h.finish());
        }
    }
    m
}

fn run(c: &Case, dir: &Path) -> Output {
    if let Some(b) = under_test() {
        let quoted: Vec<String> = c.args.iter().map(|a| format!("'{a}'")).collect();
        return Command::new("sh")
            .arg("-c")
            .arg(format!(
                "{} ulimit -v {COMPARE_VMEM_KIB}; exec timeout -s KILL {COMPARE_TIMEOUT_S} '{b}' {}",
                c.shell.as_deref().unwrap_or(""),
                quoted.join(" ")
            ))
            .current_dir(dir)
            .output()
            .unwrap();
    }
    match &c.shell {
        Some(prefix) => {
            let quoted: Vec<String> = c.args.iter().map(|a| format!("'{a}'")).collect();
            Command::new("sh")
                .arg("-c")
                .arg(format!("{prefix} exec '{}' {}", bin(), quoted.join(" ")))
                .current_dir(dir)
                .output()
                .unwrap()
        }
        None => Command::new(bin())
            .args(&c.args)
            .current_dir(dir)
            .output()
            .unwrap(),
    }
}

/// The devices cases write to, with their minor numbers (major 1): one replaced by a regular
/// file (a binary staging a temporary beside it and renaming it onto it, as root) is a failed
/// case, and the node is made again so the next case sees a device. Compare mode runs an old
/// binary that does this: run it in a private /dev (a mount namespace with a tmpfs on /dev, its
/// nodes made with mknod), never on the machine's own.
const DEVICES: [(&str, u32); 2] = [("/dev/full", 7), ("/dev/null", 3)];

/// The [`DEVICES`] that are regular files now, each made a device again.
fn replaced_devices() -> Vec<&'static str> {
    let mut v = Vec::new();
    for (p, minor) in DEVICES {
        if std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file()) {
            v.push(p);
            let _ = std::fs::remove_file(p);
            let _ = Command::new("mknod")
                .args(["-m", "666", p, "c", "1", &minor.to_string()])
                .status();
        }
    }
    v
}

/// Runs every case in `dir`; returns the failures (empty: all held).
fn check_cases(class: &str, dir: &Path, cases: &[Case]) -> Vec<String> {
    let mut bad = Vec::new();
    let originals = under_test().map(|_| contents(dir));
    for c in cases {
        let before = snapshot(dir);
        let out = run(c, dir);
        let after = snapshot(dir);
        let replaced = replaced_devices();
        // `timeout -s KILL` ends a hang with a signal: no exit code, counted as below.
        if let Some(o) = &originals {
            restore(o);
        }
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        let code = out.status.code();
        let mut why: Vec<String> = replaced
            .iter()
            .map(|p| format!("{p} replaced by a regular file"))
            .collect();
        if err.contains("panicked") || err.contains("internal error") || code.is_none() {
            why.push("panic or signal".to_string());
        }
        for (p, h) in &before {
            match after.get(p) {
                Some(h2) if h2 == h => {}
                Some(_) => why.push(format!("input changed: {}", p.display())),
                None => why.push(format!("input removed: {}", p.display())),
            }
        }
        let new: Vec<&PathBuf> = after.keys().filter(|p| !before.contains_key(*p)).collect();
        if new.iter().any(|p| p.to_string_lossy().contains(".aim-tmp")) {
            why.push(format!("temporary left: {new:?}"));
        }
        let failed_ok = matches!(c.expect, Expect::Fail(_))
            || (matches!(c.expect, Expect::Either) && code != Some(0));
        if failed_ok && !new.is_empty() {
            why.push(format!("partial output left: {new:?}"));
        }
        match &c.expect {
            Expect::Fail(s) => {
                if code != Some(1) {
                    why.push(format!("exit {code:?}, not 1"));
                }
                if lines.len() != 1 || !lines[0].starts_with("error: ") {
                    why.push("not one error: line".into());
                } else if !lines[0].to_lowercase().contains(&s.to_lowercase()) {
                    why.push(format!("'{s}' not in the message"));
                }
            }
            Expect::Warn(s) => {
                if code != Some(0) {
                    why.push(format!("exit {code:?}, not 0"));
                }
                let s = s.to_lowercase();
                if !lines
                    .iter()
                    .any(|l| l.starts_with("warning:") && l.to_lowercase().contains(&s))
                {
                    why.push(format!("no warning with '{s}'"));
                }
            }
            Expect::Ok => {
                if code != Some(0) {
                    why.push(format!("exit {code:?}, not 0"));
                }
            }
            Expect::Either => {
                if code != Some(0)
                    && (code != Some(1) || lines.len() != 1 || !lines[0].starts_with("error: "))
                {
                    why.push(format!("exit {code:?} without one error: line"));
                }
            }
        }
        // Valid cases' own outputs are removed, so the next case starts from the same files.
        for p in new {
            let _ = std::fs::remove_file(p);
        }
        if !why.is_empty() {
            bad.push(format!(
                "{class}/{}: {} -- stderr: {}",
                c.name,
                why.join("; "),
                err.trim()
            ));
        }
    }
    eprintln!(
        "hostile class {class}: {} of {} cases held",
        cases.len() - bad.len(),
        cases.len()
    );
    bad
}

/// The regular files under `dir` with their bytes (compare mode restores them after each case).
fn contents(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    snapshot(dir)
        .into_keys()
        .filter(|p| std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file()))
        .filter_map(|p| std::fs::read(&p).ok().map(|b| (p, b)))
        .collect()
}

fn restore(files: &[(PathBuf, Vec<u8>)]) {
    for (p, b) in files {
        // Written in place, so a hard link of the suite stays one.
        if std::fs::read(p).ok().as_deref() != Some(b.as_slice()) {
            let _ = std::fs::write(p, b);
        }
    }
}

/// The secondary entries of `aim process` (issue 33): each case of the `process` helper's form
/// (`aim process TRACE --npy TRACE.out.npy FLAGS...`) again through `--stream` and through a
/// batch of one (`--out-dir`), with the same expectation. Left out of `--stream`, and counted:
/// what it refuses by design (`--direct`, `--response` without `--no-focus`: tests/it/stream.rs).
fn secondary(cases: &[Case], dir: &Path) -> (Vec<Case>, Vec<Case>, usize) {
    let (mut stream, mut batch, mut left_out) = (Vec::new(), Vec::new(), 0);
    for c in cases {
        let a = &c.args;
        let ours =
            a.len() >= 4 && a[0] == "process" && a[2] == "--npy" && a[3].ends_with(".out.npy");
        if !ours {
            continue;
        }
        let rest = &a[4..];
        let has = |f: &str| rest.iter().any(|x| x == f);
        if !has("--direct") && (!has("--response") || has("--no-focus")) {
            let mut args = a.clone();
            args.push("--stream".into());
            stream.push(Case {
                name: c.name.clone(),
                args,
                expect: c.expect.clone(),
                shell: c.shell.clone(),
            });
        } else {
            left_out += 1;
        }
        let mut args = vec![a[0].clone(), a[1].clone(), "--out-dir".into()];
        args.push(s(&dir.join("batch-out")));
        args.extend(rest.iter().cloned());
        batch.push(Case {
            name: c.name.clone(),
            args,
            expect: c.expect.clone(),
            shell: c.shell.clone(),
        });
    }
    (stream, batch, left_out)
}

fn assert_all(class: &str, dir: &Path, cases: Vec<Case>) {
    let mut bad = check_cases(class, dir, &cases);
    let (stream, batch, left_out) = secondary(&cases, dir);
    if !stream.is_empty() || !batch.is_empty() {
        eprintln!(
            "hostile class {class}: {left_out} cases left out of --stream (refused by design)"
        );
        bad.extend(check_cases(&format!("{class} --stream"), dir, &stream));
        bad.extend(check_cases(&format!("{class} batch"), dir, &batch));
    }
    if under_test().is_some() {
        for b in &bad {
            eprintln!("hostile case failed: {}", b.lines().next().unwrap_or(""));
        }
        return;
    }
    assert!(
        bad.is_empty(),
        "{} of {} failed:\n{}",
        bad.len(),
        cases.len() + stream.len() + batch.len(),
        bad.join("\n")
    );
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// `aim process TRACE --npy /dev/null`-like cases with extra flags (outputs in the class dir).
fn process(t: &Path, extra: &[&str], expect: Expect, name: &str) -> Case {
    let mut a = vec![
        "process".to_string(),
        s(t),
        "--npy".into(),
        s(&t.with_extension("out.npy")),
    ];
    a.extend(extra.iter().map(|x| x.to_string()));
    Case {
        name: name.into(),
        args: a,
        expect,
        shell: None,
    }
}

#[test]
fn sizes_and_values_at_the_boundary() {
    let d = scratch("sizes");
    let cases = sizes_cases(&d);
    assert_all("sizes", &d, cases);
}

/// The sizes class's cases, their files made in `d` (the capture class lists them too).
fn sizes_cases(d: &Path) -> Vec<Case> {
    let d = d.to_path_buf();
    let t = trace_in(&d, "t");
    let mut cases = vec![];
    for (name, flags, why) in [
        (
            "grid-overflow",
            vec!["--grid", "9223372036854775808x2"],
            "limit",
        ),
        ("grid-long-side", vec!["--grid", "2x8000000"], "limit"),
        ("grid-zero", vec!["--grid", "0x0"], "window"),
        ("grid-negative", vec!["--grid", "-5x10"], "--grid"),
        (
            "chirps-usize-max",
            vec!["--chirps", "18446744073709551615"],
            "limit",
        ),
        ("chirps-million", vec!["--chirps", "1000000"], "limit"),
        ("chirps-too-long", vec!["--chirps", "5000"], "recording"),
        (
            "aperture-nano",
            vec!["--aperture-m", "1e-9"],
            "--aperture-m",
        ),
        ("range-huge", vec!["--range-m", "1e300"], "--range-m"),
        (
            "sound-speed-huge",
            vec!["--sound-speed", "1e12"],
            "--sound-speed",
        ),
        ("start-nan", vec!["--start-s", "NaN"], "--start-s NaN"),
        ("start-negative", vec!["--start-s=-1"], "--start-s"),
        ("start-past-end", vec!["--start-s", "100"], "recording"),
        ("period-tiny", vec!["--period-ms", "1e-9"], "period"),
        ("window-empty", vec!["--window", "0,0,0,0"], "window"),
        (
            "window-huge",
            vec!["--window", "-1e9,1e9,0.1,0.5"],
            "window",
        ),
        ("f1-past-nyquist", vec!["--f1", "1e9"], "hz"),
        ("channel-missing", vec!["--channel", "99"], "channel 99"),
        ("looks-huge", vec!["--looks", "1000x1000"], "--looks"),
        (
            "mic-offset-nan",
            vec!["--mic-offset", "nan,0"],
            "mic-offset",
        ),
        (
            "response-dev-zero",
            vec!["--response", "/dev/zero"],
            "limit",
        ),
        ("response-folder", vec!["--response", "/tmp"], "folder"),
    ] {
        cases.push(process(&t, &flags, Expect::Fail(why), name));
    }
    // Crafted sidecars.
    let mut crafted = |name: &str, json: &str, expect: Expect| {
        let t = trace_in(&d, name);
        std::fs::write(t.with_extension("json"), json).unwrap();
        cases.push(process(&t, &[], expect, name));
    };
    crafted(
        "side-chirps",
        r#"{"acquisition": {"n_chirps": 4000000000000000000}}"#,
        Expect::Fail("limit"),
    );
    crafted(
        "side-range",
        r#"{"acquisition": {"range_m": 1e300}}"#,
        Expect::Fail("range"),
    );
    crafted(
        "side-not-json",
        "{ this is not json",
        Expect::Fail("not a valid sidecar"),
    );
    crafted(
        "side-start-huge",
        r#"{"acquisition": {"start_s": 1e300}}"#,
        Expect::Fail("--start-s"),
    );
    crafted(
        "side-mask-4e18-rows",
        r#"{"acquisition": {"start_s": 0.2}, "truth": {"mask_npy": "m.npy", "window": {"x_m": [-0.2, 0.2], "y_m": [0.3, 0.5], "cols": 2, "rows": 4000000000000000000}}}"#,
        Expect::Warn("truth:"),
    );
    let m = d.join("m.npy");
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    let h = "{'descr': '<f4', 'fortran_order': False, 'shape': (4000000000000000000, 2), }\n";
    npy.extend_from_slice(&(h.len() as u16).to_le_bytes());
    npy.extend_from_slice(h.as_bytes());
    npy.extend_from_slice(&[0u8; 64]);
    std::fs::write(&m, npy).unwrap();
    let z = trace_in(&d, "side-dev-zero");
    std::fs::remove_file(z.with_extension("json")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", z.with_extension("json")).unwrap();
    cases.push(process(
        &z,
        &[],
        Expect::Fail("limit"),
        "side-link-dev-zero",
    ));
    cases
}

#[test]
fn scenes_and_calibration_bounded() {
    let d = scratch("scenes");
    let mut cases = vec![];
    for (name, body, why) in [
        (
            "density-1e9",
            "[[shape]]\nkind = \"rectangle\"\ndensity_per_cm2 = 1e9\n",
            "density_per_cm2",
        ),
        (
            "tail-1e6",
            "[acquisition]\ntail_s = 1e6\n[[point]]\nx = 0.0\ny = 0.4\n",
            "tail_s",
        ),
        (
            "rate-1e12",
            "[acquisition]\nsample_rate = 1e12\n[[point]]\nx = 0.0\ny = 0.4\n",
            "sample_rate",
        ),
        (
            "clock-1e9",
            "[acquisition]\nclock_ppm = 1e9\n[[point]]\nx = 0.0\ny = 0.4\n",
            "clock_ppm",
        ),
        (
            "chirps-1e6",
            "[acquisition]\nn_chirps = 1000000\n[[point]]\nx = 0.0\ny = 0.4\n",
            "n_chirps",
        ),
        (
            "reflectivity-nan",
            "[[point]]\nx = 0.0\ny = 0.4\nreflectivity = nan\n",
            "reflectivity",
        ),
        (
            "peak-zero",
            "[output]\npeak = 0.0\n[[point]]\nx = 0.0\ny = 0.4\n",
            "peak",
        ),
        (
            "sound-speed-tiny",
            "[acquisition]\nsound_speed = 1e-12\n[[point]]\nx = 0.0\ny = 0.4\n",
            "sound_speed",
        ),
        (
            "echo-past-end",
            "[acquisition]\ntail_s = 0.0\n[[point]]\nx = 0.0\ny = 40.0\nreflectivity = 0.0\n",
            "silence",
        ),
        (
            "array-pitch-tiny",
            "[[shape]]\nkind = \"rectangle\"\nsurface = \"array\"\npitch_m = 1e-9\n",
            "pitch_m",
        ),
        (
            "scene-typo",
            "[[point]]\nx = 0.0\ny = 0.4\nreflectivty = 1\n",
            "reflectivty",
        ),
        // [interference.calibration], bounded as the trace is (issue 31).
        (
            "calibration-chirps-1e9",
            "[[point]]\nx = 0.0\ny = 0.4\n[interference.direct]\n[interference.calibration]\nchirps = 1000000000\n",
            "chirps",
        ),
        (
            "calibration-clock-1e9",
            "[[point]]\nx = 0.0\ny = 0.4\n[interference.direct]\n[interference.calibration]\nclock_ppm = 1e9\n",
            "clock_ppm",
        ),
        (
            "calibration-offset-1e12",
            "[[point]]\nx = 0.0\ny = 0.4\n[interference.direct]\n[interference.calibration]\nstart_offset_samples = 1e12\n",
            "start_offset_samples",
        ),
        (
            "calibration-offset-nan",
            "[[point]]\nx = 0.0\ny = 0.4\n[interference.direct]\n[interference.calibration]\nstart_offset_samples = nan\n",
            "start_offset_samples",
        ),
    ] {
        let p = d.join(format!("{name}.toml"));
        std::fs::write(&p, format!("name = \"{name}\"\n{body}")).unwrap();
        cases.push(case(
            name,
            &["simulate", &s(&p), "-o", &s(&d.join(format!("{name}.wav")))],
            Expect::Fail(why),
        ));
    }
    let zero = d.join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    cases.push(case(
        "scene-dev-zero",
        &["simulate", &s(&zero), "-o", &s(&d.join("z.wav"))],
        Expect::Fail("limit"),
    ));
    let played = s(&fixture("phones/played_sweep.wav"));
    let rec = s(&fixture("phones/s5_mic_onhand.wav"));
    let out = s(&d.join("r.csv"));
    cases.push(case(
        "band-hz-tiny",
        &[
            "calibrate",
            "response",
            "--played",
            &played,
            "--recorded",
            &rec,
            "--band-hz",
            "1e-6",
            "-o",
            &out,
        ],
        Expect::Fail("--band-hz"),
    ));
    cases.push(case(
        "f0-nan",
        &[
            "calibrate",
            "response",
            "--played",
            &played,
            "--recorded",
            &rec,
            "--f0",
            "nan",
            "-o",
            &out,
        ],
        Expect::Fail("--f0"),
    ));
    let noise = d.join("noise.wav");
    wavgen::write_pcm16(&noise, 48_000, &wavgen::noise(48_000 * 4, 0.3, 7));
    cases.push(case(
        "calibrate-white-noise",
        &[
            "calibrate",
            "response",
            "--played",
            &played,
            "--recorded",
            &s(&noise),
            "-o",
            &out,
        ],
        Expect::Fail("not in this recording"),
    ));
    // Regression: noise whose correlation with the 600 000-sample played file is just over 2^20
    // long, so half the FFT was zero padding and the old median (padding included) was ~0: the
    // figure was 314 dB and the noise taken for the played signal.
    let noise2 = d.join("noise-9s.wav");
    let len = (1 << 20) + 1000 - 600_000;
    wavgen::write_pcm16(&noise2, 48_000, &wavgen::noise(len, 0.3, 8));
    cases.push(case(
        "calibrate-white-noise-half-padding",
        &[
            "calibrate",
            "response",
            "--played",
            &played,
            "--recorded",
            &s(&noise2),
            "-o",
            &out,
        ],
        Expect::Fail("not in this recording"),
    ));
    assert_all("scenes", &d, cases);
}

#[test]
fn outputs_never_overwrite_inputs() {
    let d = scratch("alias");
    std::fs::create_dir(d.join("sub")).unwrap();
    let t = trace_in(&d, "t");
    let abs = s(&t);
    let mut cases = vec![
        case(
            "dot-slash-sidecar",
            &["process", "t.wav", "--png", "./t.json"],
            Expect::Fail("overwrite the input"),
        ),
        case(
            "absolute-trace",
            &["process", "t.wav", "--npy", &abs],
            Expect::Fail("overwrite the input"),
        ),
        case(
            "dotdot-trace",
            &["process", "t.wav", "--report", "sub/../t.wav"],
            Expect::Fail("overwrite the input"),
        ),
        case(
            "same-output-twice",
            &["process", "t.wav", "--npy", "o.npy", "--report", "o.npy"],
            Expect::Fail("same file"),
        ),
        case(
            "same-output-via-dotdot",
            &[
                "process",
                "t.wav",
                "--npy",
                "o.npy",
                "--png",
                "sub/../o.npy",
            ],
            Expect::Fail("same file"),
        ),
        case(
            "direct-is-trace",
            &["process", "t.wav", "--direct", "./t.wav", "--npy", "o.npy"],
            Expect::Fail("trace itself"),
        ),
        case(
            "response-output",
            &["process", "t.wav", "--response", "r.csv", "--npy", "r.csv"],
            Expect::Fail("overwrite the input"),
        ),
        case(
            "simulate-over-scene",
            &["simulate", "s.toml", "-o", "s.toml"],
            Expect::Fail("overwrite the input"),
        ),
        case(
            "simulate-wav-is-sidecar",
            &["simulate", "s.toml", "-o", "out.json"],
            Expect::Fail("same file"),
        ),
        case(
            "chirp-wav-is-sidecar",
            &["chirp", "-o", "c.json"],
            Expect::Fail("same file"),
        ),
        case(
            "calibrate-direct-over-scene",
            &["calibrate", "direct", "--scene", "s.toml", "-o", "s.toml"],
            Expect::Fail("overwrite the input"),
        ),
        case(
            "batch-over-trace",
            &["process", "b.npy", "--out-dir", "."],
            Expect::Fail("overwrite the input"),
        ),
    ];
    std::fs::copy(fixture("responses/paper_like.csv"), d.join("r.csv")).unwrap();
    std::fs::copy(fixture("scenes/point.toml"), d.join("s.toml")).unwrap();
    std::fs::copy(base(), d.join("b.npy")).unwrap();
    std::os::unix::fs::symlink(&t, d.join("link.png")).unwrap();
    cases.push(case(
        "symlink-to-trace",
        &["process", "t.wav", "--png", "link.png"],
        Expect::Fail("overwrite the input"),
    ));
    std::fs::hard_link(t.with_extension("json"), d.join("hard.npy")).unwrap();
    cases.push(case(
        "hardlink-to-sidecar",
        &["process", "t.wav", "--npy", "hard.npy"],
        Expect::Fail("overwrite the input"),
    ));
    // A WAV named .png: its default image name is itself.
    std::fs::copy(base(), d.join("w.png")).unwrap();
    cases.push(case(
        "wav-named-png",
        &["process", "w.png"],
        Expect::Fail("overwrite the input"),
    ));
    std::fs::copy(fixture("phones/played_sweep.wav"), d.join("P.wav")).unwrap();
    std::fs::copy(fixture("phones/s5_mic_onhand.wav"), d.join("R.wav")).unwrap();
    cases.push(case(
        "calibrate-over-played",
        &[
            "calibrate",
            "response",
            "--played",
            "P.wav",
            "--recorded",
            "R.wav",
            "-o",
            "P.wav",
        ],
        Expect::Fail("overwrite the input"),
    ));
    std::fs::copy(fixture("phones/played_sweep.wav"), d.join("Q.png")).unwrap();
    cases.push(case(
        "calibrate-plot-over-played",
        &[
            "calibrate",
            "response",
            "--played",
            "Q.png",
            "--recorded",
            "R.wav",
            "-o",
            "Q.csv",
        ],
        Expect::Fail("overwrite the input"),
    ));
    // Capture: its WAV, sidecar, --process images and --view screenshot, checked before any
    // device is opened (no sound server needed).
    std::fs::copy(
        fixture("../crates/aim-audio/devices.toml"),
        d.join("dev.toml"),
    )
    .unwrap();
    for (name, args, why) in [
        (
            "capture-over-devices-table",
            vec!["capture", "-o", "dev.toml", "--devices", "dev.toml"],
            "overwrite the input",
        ),
        (
            "capture-wav-is-sidecar",
            vec!["capture", "-o", "c.json"],
            "same file",
        ),
        (
            "capture-process-image-is-wav",
            vec!["capture", "-o", "c.png", "--process"],
            "same file",
        ),
        (
            "capture-screenshot-is-sidecar",
            vec![
                "capture",
                "-o",
                "c.wav",
                "--view",
                "--screenshot",
                "./c.json",
            ],
            "same file",
        ),
        (
            "capture-to-folder",
            vec!["capture", "-o", "sub", "--countdown", "0"],
            "is a folder",
        ),
    ] {
        cases.push(case(name, &args, Expect::Fail(why)));
    }
    assert_all("alias", &d, cases);
}

#[test]
fn failures_leave_no_partial_output() {
    let d = scratch("partial");
    std::fs::create_dir(d.join("dir.png")).unwrap();
    let _t = trace_in(&d, "t");
    // Earlier good outputs of the same names: a failed run must leave them as they are.
    for f in ["o.npy", "o.png", "o.json"] {
        std::fs::write(d.join(f), "previous good file").unwrap();
    }
    let mut cases = vec![
        case(
            "png-to-folder",
            &["process", "t.wav", "--npy", "n.npy", "--png", "dir.png"],
            Expect::Fail("is a folder"),
        ),
        case(
            "png-no-folder",
            &[
                "process",
                "t.wav",
                "--npy",
                "n.npy",
                "--png",
                "nowhere/x.png",
            ],
            Expect::Fail("no such folder"),
        ),
        case(
            "report-no-folder",
            &[
                "process",
                "t.wav",
                "--npy",
                "o.npy",
                "--report",
                "nowhere/r.json",
            ],
            Expect::Fail("no such folder"),
        ),
        case(
            "late-stage-failure",
            &[
                "process", "t.wav", "--npy", "o.npy", "--png", "o.png", "--chirps", "5000",
            ],
            Expect::Fail("recording"),
        ),
        case(
            "simulate-renders-silence",
            &["simulate", "silent.toml", "-o", "o.wav"],
            Expect::Fail("silence"),
        ),
    ];
    std::fs::write(
        d.join("silent.toml"),
        "name = \"s\"\n[acquisition]\ntail_s = 0.0\n[[point]]\nx = 0.0\ny = 40.0\nreflectivity = 0.0\n",
    )
    .unwrap();
    // A write that fails half-way (the file-size limit, EFBIG with SIGXFSZ ignored): the npy
    // (under the limit) is written, the report (over it) fails, and neither may land.
    let mut efbig = case(
        "file-size-limit",
        &[
            "process", "t.wav", "--grid", "8x4", "--npy", "o.npy", "--png", "o.png", "--report",
            "o.json",
        ],
        Expect::Fail("too large"),
    );
    efbig.shell = Some("trap '' XFSZ; ulimit -f 4;".into());
    cases.push(efbig);
    // A capture from a device that does not exist leaves the previous recording of that name
    // (the message names the device, or the sound server when none runs: either is one line).
    cases.push(case(
        "capture-no-such-device",
        &[
            "capture",
            "-o",
            "o.wav",
            "--input",
            "no-such-mic-3141",
            "--countdown",
            "0",
        ],
        Expect::Fail(""),
    ));
    std::fs::write(d.join("o.wav"), "previous good file").unwrap();
    assert_all("partial", &d, cases);
}

#[test]
fn parser_errors_are_one_line() {
    let d = scratch("parser");
    let cases = parser_cases(&d);
    assert_all("parser", &d, cases);
}

/// The parser class's cases, their files made in `d` (the capture class lists them too).
fn parser_cases(d: &Path) -> Vec<Case> {
    let d = d.to_path_buf();
    let t = trace_in(&d, "t");
    let mut cases = vec![
        case(
            "unknown-flag",
            &["process", "t.wav", "--bogus"],
            Expect::Fail("unexpected argument"),
        ),
        case("no-command", &[], Expect::Fail("command")),
        case(
            "unknown-command",
            &["frobnicate"],
            Expect::Fail("unrecognized subcommand"),
        ),
        case(
            "missing-value",
            &["process", "t.wav", "--looks"],
            Expect::Fail("value is required"),
        ),
        case(
            "bad-enum",
            &["process", "t.wav", "--former", "xyz"],
            Expect::Fail("invalid value"),
        ),
        case(
            "range-u16",
            &["process", "t.wav", "--space-variant-bands", "9"],
            Expect::Fail("invalid value"),
        ),
        case(
            "chirps-not-number",
            &["process", "t.wav", "--chirps", "abc"],
            Expect::Fail("invalid value"),
        ),
        case(
            "chirps-negative",
            &["process", "t.wav", "--chirps", "-3"],
            Expect::Fail("-3"),
        ),
        case(
            "calibrate-no-sub",
            &["calibrate"],
            Expect::Fail("calibrate"),
        ),
        case(
            "window-three-values",
            &["process", "t.wav", "--window", "1,2,3", "--npy", "o.npy"],
            Expect::Fail("--window"),
        ),
        case(
            "looks-zero",
            &["process", "t.wav", "--looks", "0x2", "--npy", "o.npy"],
            Expect::Fail("--looks"),
        ),
    ];
    cases.push(process(
        &t,
        &["--window", "-0.2,0.2,0.3,0.5", "--looks", "1"],
        Expect::Ok,
        "window-comma-form",
    ));
    cases
}

#[test]
fn containers_read_right_or_refused() {
    let d = scratch("formats");
    let cases = formats_cases(&d);
    assert_all("formats", &d, cases);
}

/// The formats class's cases, their files made in `d` (the capture class lists them too).
fn formats_cases(d: &Path) -> Vec<Case> {
    let d = d.to_path_buf();
    let b = std::fs::read(base()).unwrap();
    let (fmt, data) = wavgen::split(&b);
    let sidecar = std::fs::read(base().with_extension("json")).unwrap();
    let mut cases = vec![];
    let mut add = |name: &str, bytes: Vec<u8>, expect: Expect| {
        let p = d.join(format!("{name}.wav"));
        std::fs::write(&p, bytes).unwrap();
        std::fs::write(p.with_extension("json"), &sidecar).unwrap();
        cases.push(process(&p, &["--looks", "1"], expect, name));
    };
    // Valid files the former reader refused or misread.
    add(
        "odd-chunk-padded",
        wavgen::riff(&[
            (b"fmt ", fmt.clone()),
            (b"LIST", b"odd".to_vec()),
            (b"data", data.clone()),
        ]),
        Expect::Ok,
    );
    add(
        "extensible-24-in-32",
        wavgen::extensible_24_in_32(&data),
        Expect::Ok,
    );
    add("float64", wavgen::float64(&data), Expect::Ok);
    // Malformed containers.
    add(
        "no-fmt",
        wavgen::riff(&[(b"data", data.clone())]),
        Expect::Fail("no fmt chunk"),
    );
    add(
        "no-data",
        wavgen::riff(&[(b"fmt ", fmt.clone())]),
        Expect::Fail("no data chunk"),
    );
    let mut f0 = fmt.clone();
    f0[2..4].copy_from_slice(&0u16.to_le_bytes());
    add(
        "zero-channels",
        wavgen::riff(&[(b"fmt ", f0), (b"data", data.clone())]),
        Expect::Fail("no channels"),
    );
    let mut fr = fmt.clone();
    fr[4..8].copy_from_slice(&0u32.to_le_bytes());
    add(
        "zero-rate",
        wavgen::riff(&[(b"fmt ", fr), (b"data", data.clone())]),
        Expect::Fail("0 Hz"),
    );
    let mut fb = fmt.clone();
    fb[12..14].copy_from_slice(&0u16.to_le_bytes());
    add(
        "zero-block-align",
        wavgen::riff(&[(b"fmt ", fb), (b"data", data.clone())]),
        Expect::Fail("block alignment"),
    );
    let mut ft = fmt.clone();
    ft[0..2].copy_from_slice(&0x55u16.to_le_bytes());
    add(
        "mp3-in-wav",
        wavgen::riff(&[(b"fmt ", ft), (b"data", data.clone())]),
        Expect::Fail("not supported"),
    );
    let mut huge = wavgen::riff(&[(b"fmt ", fmt.clone()), (b"data", data[..1000].to_vec())]);
    let at = huge.len() - 1000 - 4;
    huge[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    add("data-size-max", huge, Expect::Fail("truncated"));
    let mut list = wavgen::riff(&[(b"fmt ", fmt.clone()), (b"LIST", vec![0; 8])]);
    let at = list.len() - 8 - 4;
    list[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    add("chunk-size-overflow", list, Expect::Fail("no data chunk"));
    add(
        "short-fmt",
        wavgen::riff(&[(b"fmt ", fmt[..8].to_vec()), (b"data", data.clone())]),
        Expect::Fail("too short"),
    );
    add(
        "text-file",
        b"hello, I am not a recording".to_vec(),
        Expect::Fail("not a valid WAV"),
    );
    add("empty", Vec::new(), Expect::Fail("empty"));
    // Header mutations: any byte of the first 64 set to a seeded random value; either the file
    // still reads, or one clean error line (never a panic, a hang, an abort).
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for i in 0..24 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let mut m = b.clone();
        let pos = (state % 64) as usize;
        m[pos] = (state >> 32) as u8;
        if i % 3 == 0 {
            m[(pos + 7) % 44] = 0xff;
        }
        add(&format!("mutation-{i:02}-byte-{pos}"), m, Expect::Either);
    }
    cases
}

#[test]
fn honest_successes_warn_or_fail() {
    let d = scratch("honest");
    let cases = honest_cases(&d);
    assert_all("honest", &d, cases);
}

/// The honest class's cases, their files made in `d` (the capture class lists them too).
fn honest_cases(d: &Path) -> Vec<Case> {
    let d = d.to_path_buf();
    let n = 48_000 * 6;
    let mut cases = vec![];
    let mut wav = |name: &str, x: Vec<f64>, flags: &[&str], expect: Expect| {
        let p = d.join(format!("{name}.wav"));
        wavgen::write_float(&p, 48_000, &x);
        cases.push(process(&p, flags, expect, name));
    };
    wav(
        "white-noise-with-start",
        wavgen::noise(n, 0.2, 3),
        &["--start-s", "0.2"],
        Expect::Warn("no chirp train"),
    );
    wav(
        "dc-with-start",
        vec![0.3; n],
        &["--start-s", "0.2"],
        Expect::Warn("no chirp train"),
    );
    wav(
        "tone-with-start",
        (0..n).map(|i| 0.3 * (i as f64 * 0.2).sin()).collect(),
        &["--start-s", "0.2"],
        Expect::Warn("no chirp train"),
    );
    wav(
        "denormal",
        vec![1e-40; n],
        &["--start-s", "0.2"],
        Expect::Fail("silent"),
    );
    wav("silence", vec![0.0; n], &[], Expect::Fail("silent"));
    wav(
        "white-noise",
        wavgen::noise(n, 0.2, 5),
        &[],
        Expect::Fail("no chirps found"),
    );
    let t = trace_in(&d, "t");
    cases.push(process(
        &t,
        &["--sound-speed", "1000", "--looks", "1"],
        Expect::Warn("implausible sound speed"),
        "sound-speed-water-ish",
    ));
    cases.push(process(
        &t,
        &["--range-m", "8", "--looks", "1"],
        Expect::Warn("implausible range"),
        "range-8m",
    ));
    let r = d.join("high.csv");
    std::fs::write(&r, "freq_hz,gain_db\n30000,0\n30100,1\n30200,0\n").unwrap();
    cases.push(process(
        &t,
        &["--response", &s(&r), "--looks", "1"],
        Expect::Warn("response covers"),
        "response-out-of-band",
    ));
    // Chirps in the wrong band: a 3-6 kHz train imaged as 10-22 kHz from a given start.
    let sc = d.join("low.toml");
    std::fs::write(
        &sc,
        "name = \"low\"\n[acquisition]\nf0 = 3000.0\nf1 = 6000.0\n[[point]]\nx = 0.0\ny = 0.4\n",
    )
    .unwrap();
    let low = d.join("low.wav");
    let o = Command::new(bin())
        .args(["simulate", &s(&sc), "-o", &s(&low)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_file(low.with_extension("json")).unwrap();
    cases.push(process(
        &low,
        &["--start-s", "0.2", "--looks", "1"],
        Expect::Warn("no chirp train"),
        "wrong-band-with-start",
    ));
    // The microphone's recordings of the capture class, with a capture's acquisition: what
    // `aim process` says of each is what `aim capture --process` must say (tests/hostile/capture.rs).
    for r in capture::recordings() {
        let p = d.join(format!("{}.wav", r.name));
        wavgen::write_float(&p, 48_000, &r.samples);
        cases.push(process(&p, &capture::MIC_FLAGS, r.expect.clone(), r.name));
    }
    cases
}

/// A disk that fills (issue 31): `/dev/full` as an output fails the run with one `error:` line
/// and leaves the earlier files of the same run as they were; `/dev/null` is written directly
/// and the run succeeds (the device is never replaced by a rename, and the files derived from
/// its name, such as a sidecar, go to the device too rather than beside it).
#[cfg(target_os = "linux")]
#[test]
fn full_disk_is_an_error() {
    let d = scratch("full");
    let _t = trace_in(&d, "t");
    for f in ["o.npy", "o.png", "o.json", "o.csv", "o.wav"] {
        std::fs::write(d.join(f), "previous good file").unwrap();
    }
    let full = "/dev/full";
    let scene = s(&fixture("scenes/point.toml"));
    // A name derived from a device's (chirp's and simulate's sidecar, /dev/null.json) must not
    // appear among the devices.
    let devices = || -> Vec<_> {
        let mut v: Vec<_> = std::fs::read_dir("/dev")
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        v.sort();
        v
    };
    let devices_before = devices();
    let mut cases = vec![];
    for (name, args) in [
        (
            "process-png",
            vec!["process", "t.wav", "--npy", "o.npy", "--png", full],
        ),
        (
            "process-npy",
            vec!["process", "t.wav", "--npy", full, "--png", "o.png"],
        ),
        (
            "process-report",
            vec!["process", "t.wav", "--npy", "o.npy", "--report", full],
        ),
        ("chirp-wav", vec!["chirp", "-o", full]),
        ("simulate-wav", vec!["simulate", &scene, "-o", full]),
    ] {
        cases.push(case(name, &args, Expect::Fail("no space left")));
    }
    let played = s(&fixture("phones/played_sweep.wav"));
    let rec = s(&fixture("phones/s5_mic_onhand.wav"));
    cases.push(case(
        "calibrate-response-csv",
        &[
            "calibrate",
            "response",
            "--played",
            &played,
            "--recorded",
            &rec,
            "-o",
            full,
        ],
        Expect::Fail("no space left"),
    ));
    for (name, args) in [
        (
            "process-png-null",
            vec![
                "process",
                "t.wav",
                "--npy",
                "/dev/null",
                "--png",
                "/dev/null",
            ],
        ),
        (
            "process-report-null",
            vec![
                "process",
                "t.wav",
                "--npy",
                "/dev/null",
                "--report",
                "/dev/null",
            ],
        ),
        ("chirp-null", vec!["chirp", "-o", "/dev/null"]),
        ("simulate-null", vec!["simulate", &scene, "-o", "/dev/null"]),
    ] {
        cases.push(case(name, &args, Expect::Ok));
    }
    // A recording is seeked in and read back before its rename: a device is refused up front.
    cases.push(case(
        "capture-null",
        &["capture", "-o", "/dev/null"],
        Expect::Fail("not a regular file"),
    ));
    assert_all("full-disk", &d, cases);
    let new: Vec<_> = devices()
        .into_iter()
        .filter(|n| !devices_before.contains(n))
        .collect();
    if under_test().is_some() {
        // An older binary may have made them (as root): counted as failures, then removed.
        for n in &new {
            eprintln!("hostile case failed: created /dev/{}", n.to_string_lossy());
            let p = Path::new("/dev").join(n);
            if std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_file()) {
                let _ = std::fs::remove_file(p);
            }
        }
        return;
    }
    assert!(new.is_empty(), "files created among the devices: {new:?}");
    for dev in ["/dev/full", "/dev/null"] {
        let m = std::fs::metadata(dev).unwrap();
        assert!(!m.is_file(), "{dev} was replaced by a regular file");
    }
}

/// The sidecar's fields, from its schema (`aim_sim::schema::numeric_fields::<Sidecar>`), each set
/// to each hostile JSON value (issue 31): `aim process` on the trace gives one clean error or a
/// run within the time and memory limits, never a panic, a kill or an abort. A field added to the
/// sidecar joins by itself.
#[test]
fn sidecar_fields_bounded() {
    let fields = aim_sim::schema::numeric_fields::<aim_audio::Sidecar>();
    assert!(
        fields.contains(&"acquisition.n_chirps".to_string()),
        "{fields:?}"
    );
    let root = scratch("sidecar-fields");
    let side0: serde_json::Value =
        serde_json::from_slice(&std::fs::read(base().with_extension("json")).unwrap()).unwrap();
    let (mut n, mut bad) = (0, Vec::new());
    for (fi, f) in fields.iter().enumerate() {
        for (vi, v) in ["-1", "0", "1e30", "-1e30", "1e300", "9223372036854775807"]
            .iter()
            .enumerate()
        {
            let d = root.join(format!("{fi}-{vi}"));
            std::fs::create_dir_all(&d).unwrap();
            std::fs::hard_link(base(), d.join("t.wav")).unwrap();
            let mut doc = side0.clone();
            set_json(&mut doc, &fields, f, serde_json::from_str(v).unwrap());
            std::fs::write(d.join("t.json"), doc.to_string()).unwrap();
            let mut c = case(
                &format!("{f} = {v}"),
                &["process", "t.wav", "--npy", "o.npy"],
                Expect::Either,
            );
            // A hang or a runaway allocation ends in a signal, counted as a failure.
            c.shell = Some("ulimit -v 3145728; ulimit -t 60;".into());
            bad.extend(check_cases("sidecar-fields", &d, &[c]));
            n += 1;
        }
    }
    eprintln!(
        "hostile class sidecar-fields: {} of {n} cases held ({} fields)",
        n - bad.len(),
        fields.len()
    );
    if under_test().is_none() {
        assert!(
            bad.is_empty(),
            "{} of {n} failed:\n{}",
            bad.len(),
            bad.join("\n")
        );
    }
}

/// Sets the field at the schema path `path` (`truth.points[][0]`) of `doc` to `v`, building the
/// objects and arrays on the way that are missing (a list's first element; a fixed array of
/// zeros as long as the schema lists).
fn set_json(doc: &mut serde_json::Value, fields: &[String], path: &str, v: serde_json::Value) {
    use serde_json::Value as J;
    let mut node = doc;
    let mut key = String::new();
    for seg in path.split('.') {
        let (name, rest) = seg.split_at(seg.find('[').unwrap_or(seg.len()));
        key = if key.is_empty() {
            name.to_string()
        } else {
            format!("{key}.{name}")
        };
        if !node.is_object() {
            *node = J::Object(Default::default());
        }
        node = node.as_object_mut().unwrap().entry(name).or_insert(J::Null);
        for idx in rest.split(']').filter(|s| !s.is_empty()) {
            let i: usize = idx.trim_start_matches('[').parse().unwrap_or(0);
            key.push_str(&format!("{idx}]"));
            let len = fields
                .iter()
                .filter_map(|f| {
                    let r = f.strip_prefix(key.trim_end_matches(&format!("{idx}]")))?;
                    r.strip_prefix('[')?
                        .split(']')
                        .next()?
                        .parse::<usize>()
                        .ok()
                })
                .max()
                .map_or(1, |m| m + 1);
            if !node.is_array() || node.as_array().unwrap().len() <= i {
                let mut a = node.as_array().cloned().unwrap_or_default();
                a.resize(len.max(i + 1), J::from(0.0));
                *node = J::Array(a);
            }
            node = &mut node.as_array_mut().unwrap()[i];
        }
    }
    *node = v;
}
