//! `aim eval`: the quick suite end to end (every group, line-of-sight similarity, no failure), a
//! user suite file, determinism, and bad suites.
use crate::util::{aim, assert_clean_failure, scratch};
use serde_json::Value;

/// The groups of the built-in quick suite, one per condition the paper evaluates.
const GROUPS: [&str; 9] = [
    "line of sight",
    "distance",
    "NLoS",
    "noise",
    "interference",
    "hand jitter",
    "device response",
    "weapons",
    "point",
];

#[test]
fn quick_suite_has_every_group_and_images_line_of_sight_shapes_well() {
    let d = scratch("eval-quick");
    let out = aim(&["eval", "--suite", "quick", "--out", d.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let md = std::fs::read_to_string(d.join("eval.md")).unwrap();
    for g in GROUPS {
        assert!(
            md.contains(&format!("## {g}\n")),
            "group {g} missing from eval.md"
        );
    }
    assert!(md.contains("Failed traces: 0."), "{md}");
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("eval.json")).unwrap()).unwrap();
    let rows = j["rows"].as_array().unwrap();
    assert!(rows.len() >= GROUPS.len());
    for r in rows {
        assert!(r["error"].is_null(), "{}: {}", r["condition"], r["error"]);
        let g = r["group"].as_str().unwrap();
        assert!(GROUPS.contains(&g), "unexpected group {g}");
        if g == "line of sight" {
            let s = r["similarity"].as_f64().unwrap();
            assert!(s >= 0.85, "{}: similarity {s}", r["condition"]);
        }
        if g == "hand jitter" {
            assert!(r["motion_corr"].as_f64().unwrap() > 0.5, "{r}");
        }
    }
    let csv = std::fs::read_to_string(d.join("eval.csv")).unwrap();
    assert_eq!(csv.lines().count(), rows.len() + 1);
    let png = image::open(d.join("montage.png")).unwrap();
    assert!(png.width() > 500 && png.height() > 200);
    // Traces are removed unless --keep-traces; nothing left half-written.
    let left: Vec<_> = std::fs::read_dir(d.join("traces"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wav") || n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_user_suite_runs_deterministically_with_overrides_and_range() {
    let d = scratch("eval-user");
    let suite = d.join("mine.toml");
    std::fs::write(
        &suite,
        r#"name = "mine"
seeds = 2
[[condition]]
group = "g"
name = "small rectangle far"
scene = "rectangle"
range_m = 0.6
set = { shape = [{ kind = "rectangle", width = 0.15, height = 0.10 }] }
process = ["--looks", "3"]
paper = { similarity = 0.5 }
"#,
    )
    .unwrap();
    let run = |sub: &str| {
        let o = d.join(sub);
        let out = aim(&[
            "eval",
            "--suite",
            suite.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--jobs",
            "2",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let j: Value =
            serde_json::from_str(&std::fs::read_to_string(o.join("eval.json")).unwrap()).unwrap();
        j["rows"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                (
                    r["seed"].as_u64().unwrap(),
                    r["similarity"].as_f64().unwrap(),
                )
            })
            .collect::<Vec<_>>()
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(a, b, "same suite and seeds, same figures");
    assert_eq!(a.len(), 2);
    assert_ne!(a[0].1, a[1].1, "two seeds, two speckle patterns");
    assert!(a.iter().all(|(_, s)| *s > 0.6), "{a:?}");
}

/// A budget source read as real recordings ship (the Vorbis fixture) runs through `aim eval`; a
/// row whose recording is not installed reads "skipped: not installed (...)" and the run passes.
#[test]
fn a_vorbis_source_runs_and_a_missing_recording_is_skipped() {
    let d = scratch("eval-music");
    let suite = d.join("music.toml");
    let ogg = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/audio/tones_1k_14k_44k1.ogg"
    );
    let absent = d.join("not-installed.ogg");
    std::fs::write(
        &suite,
        format!(
            r#"name = "music"
seeds = 1
[[condition]]
group = "g"
name = "rectangle, tones"
scene = "rectangle"
installed_by = "scripts/setup-system --music"
set = {{ budget = {{ preset = "paper", source = [{{ clip = "tones", file = "{ogg}", dba = 49.0, at_m = 0.5, distance_m = 1.0 }}] }} }}
[[condition]]
group = "g"
name = "rectangle, absent"
scene = "rectangle"
installed_by = "scripts/setup-system --music"
set = {{ budget = {{ preset = "paper", source = [{{ clip = "m", file = "{}", dba = 49.0 }}] }} }}
"#,
            absent.display()
        ),
    )
    .unwrap();
    let o = d.join("out");
    let out = aim(&[
        "eval",
        "--suite",
        suite.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(o.join("eval.md")).unwrap();
    assert!(md.contains("Failed traces: 0."), "{md}");
    let line = |name: &str| {
        md.lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("{name}: {md}"))
            .to_string()
    };
    assert!(
        line("rectangle, absent").contains("skipped: not installed (scripts/setup-system --music)")
    );
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(o.join("eval.json")).unwrap()).unwrap();
    let s = j["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["condition"] == "rectangle, tones")
        .and_then(|r| r["similarity"].as_f64())
        .unwrap();
    assert!(s > 0.6, "{s}");
}

#[test]
fn bad_suites_are_one_clean_error() {
    let d = scratch("eval-bad");
    let out = aim(&[
        "eval",
        "--suite",
        d.join("none.toml").to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_clean_failure(&out, "none.toml");
    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        "name = \"x\"\n[[condition]]\ngroup = \"g\"\nname = \"n\"\nscene = \"nosuchscene\"\n",
    )
    .unwrap();
    let out = aim(&[
        "eval",
        "--suite",
        bad.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("not found") && !err.contains("panicked"),
        "{err}"
    );
    std::fs::write(&bad, "name = \"x\"\nbogus = 1\n").unwrap();
    let out = aim(&[
        "eval",
        "--suite",
        bad.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_clean_failure(&out, "invalid suite");
    let out = aim(&[
        "eval",
        "--suite",
        "quick",
        "--seeds",
        "0",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_clean_failure(&out, "--seeds");
    // Item 4 of issue 33: --pareto checks the seeds as the evaluation does (before the mend it
    // wrote an empty report "the default is on the front" and exited 0).
    let out = aim(&[
        "eval",
        "--pareto",
        "--seeds",
        "0",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_clean_failure(&out, "--seeds");
}
