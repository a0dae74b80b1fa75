//! Bad input: one clear error line, a non-zero exit, never a panic.
use crate::util::{aim, assert_clean_failure, scratch};
use aim_audio::{write_wav, SampleFormat, Wav};

fn process(path: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut a = vec!["process", path.to_str().unwrap(), "--npy", "/dev/null"];
    a.extend_from_slice(extra);
    aim(&a)
}

#[test]
fn missing_file() {
    let d = scratch("missing");
    assert_clean_failure(&process(&d.join("nope.wav"), &[]), "no such file");
}

#[test]
fn empty_file() {
    let d = scratch("empty");
    let p = d.join("e.wav");
    std::fs::write(&p, b"").unwrap();
    assert_clean_failure(&process(&p, &[]), "empty");
}

#[test]
fn not_a_wav() {
    let d = scratch("notwav");
    let p = d.join("n.wav");
    std::fs::write(&p, "hello, I am a text file and not a recording at all").unwrap();
    assert_clean_failure(&process(&p, &[]), "not a valid WAV");
}

#[test]
fn truncated_wav() {
    let d = scratch("trunc");
    let p = d.join("t.wav");
    let w = Wav {
        sample_rate: 48_000,
        channels: vec![vec![0.1; 48_000]],
    };
    write_wav(&p, &w, SampleFormat::Int16).unwrap();
    let b = std::fs::read(&p).unwrap();
    std::fs::write(&p, &b[..b.len() / 3 + 1]).unwrap();
    assert_clean_failure(&process(&p, &[]), "truncated");
}

#[test]
fn nan_samples() {
    let d = scratch("nan");
    let p = d.join("n.wav");
    let mut x = vec![0.0; 10_000];
    x[5000] = f64::NAN;
    write_wav(
        &p,
        &Wav {
            sample_rate: 48_000,
            channels: vec![x],
        },
        SampleFormat::Float32,
    )
    .unwrap();
    assert_clean_failure(&process(&p, &[]), "not a finite number");
}

#[test]
fn eight_khz_cannot_hold_a_22khz_chirp() {
    let d = scratch("8k");
    let p = d.join("8k.wav");
    write_wav(
        &p,
        &Wav {
            sample_rate: 8000,
            channels: vec![vec![0.01; 48_000]],
        },
        SampleFormat::Int16,
    )
    .unwrap();
    assert_clean_failure(
        &process(&p, &[]),
        "8000 Hz cannot hold a chirp up to 22000 Hz",
    );
}

#[test]
fn silence() {
    let d = scratch("silence");
    let p = d.join("s.wav");
    write_wav(
        &p,
        &Wav {
            sample_rate: 48_000,
            channels: vec![vec![0.0; 48_000 * 6]],
        },
        SampleFormat::Int16,
    )
    .unwrap();
    assert_clean_failure(&process(&p, &[]), "silent");
    assert_clean_failure(&process(&p, &["--start-s", "0.2"]), "silent");
    // The recording's own fault is named before a side file's, with or without a start (the
    // checks run beside the chain only when every side file has been read).
    let bad = d.join("missing.csv");
    for extra in [
        &["--response", bad.to_str().unwrap()][..],
        &["--start-s", "0.2", "--response", bad.to_str().unwrap()],
    ] {
        assert_clean_failure(&process(&p, extra), "silent");
    }
}

#[test]
fn no_chirps_in_noise() {
    let d = scratch("noise");
    let p = d.join("n.wav");
    let mut s = 12345u64;
    let x: Vec<f64> = (0..48_000 * 6)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2
        })
        .collect();
    write_wav(
        &p,
        &Wav {
            sample_rate: 48_000,
            channels: vec![x],
        },
        SampleFormat::Int16,
    )
    .unwrap();
    assert_clean_failure(&process(&p, &[]), "no chirps found");
}

#[test]
fn too_short_for_the_swipe() {
    let d = scratch("short");
    let p = d.join("s.wav");
    write_wav(
        &p,
        &Wav {
            sample_rate: 48_000,
            channels: vec![vec![0.01; 48_000]],
        },
        SampleFormat::Int16,
    )
    .unwrap();
    assert_clean_failure(&process(&p, &["--start-s", "0.1"]), "recording");
}

#[test]
fn bad_flags_and_scene() {
    let d = scratch("flags");
    let p = d.join("s.wav");
    write_wav(
        &p,
        &Wav {
            sample_rate: 48_000,
            channels: vec![vec![0.01; 480]],
        },
        SampleFormat::Int16,
    )
    .unwrap();
    assert_clean_failure(&process(&p, &["--looks", "0x2"]), "--looks");
    assert_clean_failure(&process(&p, &["--channel", "3"]), "channel 3");
    let sc = d.join("bad.toml");
    std::fs::write(&sc, "name = \"x\"\n[[shape]]\nkind = \"hexagon\"\n").unwrap();
    assert_clean_failure(
        &aim(&[
            "simulate",
            sc.to_str().unwrap(),
            "-o",
            d.join("o.wav").to_str().unwrap(),
        ]),
        "hexagon",
    );
    std::fs::write(
        &sc,
        "name = \"x\"\n[[point]]\nx = 0.0\ny = 0.4\nreflectivty = 1\n",
    )
    .unwrap();
    assert_clean_failure(
        &aim(&[
            "simulate",
            sc.to_str().unwrap(),
            "-o",
            d.join("o.wav").to_str().unwrap(),
        ]),
        "reflectivty",
    );
}

/// Item 6 of issue 33: a truth mask that cannot be scored against (wrong shape, missing) is a
/// warning with a null truth; before the mend the truth was null without a word.
#[test]
fn a_bad_truth_mask_is_warned_about() {
    let d = crate::util::scratch("bad-mask");
    let t = crate::util::simulate(&d, "rectangle");
    let side = aim_audio::Sidecar::load_for(&t).unwrap().unwrap();
    let mask = d.join(side.truth.unwrap().mask_npy.unwrap());
    let rep = d.join("r.json");
    let good = crate::util::process_report(&t, &rep, &["--looks", "1"]);
    assert!(good["truth"]["similarity"].as_f64().is_some());
    aim_audio::npy::write_npy_f32(&mask, 2, 2, &[0.0; 4]).unwrap();
    let said = |r: &serde_json::Value, what: &str| {
        assert!(r["truth"].is_null(), "{}", r["truth"]);
        let w = r["warnings"].as_array().unwrap();
        assert!(
            w.iter().any(|w| w.as_str().unwrap().starts_with(what)),
            "'{what}' not in {w:?}"
        );
    };
    said(
        &crate::util::process_report(&t, &rep, &["--looks", "1"]),
        "truth: the mask",
    );
    std::fs::remove_file(&mask).unwrap();
    let o = crate::util::aim(&["process", t.to_str().unwrap(), "--looks", "1"]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: truth: the mask cannot be read"),
        "{err}"
    );
}
