//! Suites: a TOML list of conditions (scene, scene overrides, `aim process` flags, the paper's
//! figures), built in (`paper`, `quick`) or the user's own (docs/eval.md).
use aim_sim::{parse_scene, Scene};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A suite file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    /// Name for the reports.
    pub name: String,
    /// Seeds 1..=seeds when `--seeds` is not given (default 3).
    #[serde(default = "three")]
    pub seeds: usize,
    /// The first seed (default 1): a held-out suite runs seeds its thresholds were not chosen on.
    #[serde(default = "one")]
    pub first_seed: u64,
    /// The conditions, in report order (groups in order of first appearance).
    #[serde(rename = "condition")]
    pub conditions: Vec<Condition>,
    /// Where relative scene paths are resolved (the suite file's folder); None for built-ins.
    #[serde(skip)]
    pub base: Option<PathBuf>,
}

fn one() -> u64 {
    1
}

fn three() -> usize {
    3
}

/// One condition: a scene, changed as stated, imaged with the given flags.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// Table the condition belongs to, e.g. "line of sight".
    pub group: String,
    /// Row label, unique within the suite.
    pub name: String,
    /// Scene file: relative to the suite file, or one of the repository's `fixtures/scenes/`.
    pub scene: String,
    /// Keys merged into the scene (tables merge, anything else replaces), e.g.
    /// `set = { occluder = [{ preset = "bag" }] }`.
    #[serde(default)]
    pub set: Option<toml::Table>,
    /// Moves the whole scene (targets and image window) to this object range, m.
    #[serde(default)]
    pub range_m: Option<f64>,
    /// Speaker+mic response seen by the simulator and given to `aim process --response`:
    /// "paper_like" (fixtures/responses), "s4", "s5", "nexus6p" (estimated from the real phone
    /// recordings in fixtures/phones/, run from the repository), or a CSV path.
    #[serde(default)]
    pub response: Option<String>,
    /// Extra `aim process` flags; "{direct}" stands for the trace's calibration recording.
    #[serde(default)]
    pub process: Vec<String>,
    /// The paper's figures for this condition (Table 2, Figure 24).
    #[serde(default)]
    pub paper: Option<Paper>,
    /// What installs the recordings its `[[budget.source]]` files name (e.g.
    /// "scripts/setup-system --music"): when one is missing the row reads "skipped: not
    /// installed (...)" instead of failing the run; without it a missing file is an error.
    #[serde(default)]
    pub installed_by: Option<String>,
}

/// The paper's published figures for a condition.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Paper {
    pub similarity: Option<f64>,
    pub height_error: Option<f64>,
    pub width_error: Option<f64>,
    pub ratio_error: Option<f64>,
    /// Pixels over 0.1 outside the target, % (Figure 24).
    pub artifact_pct: Option<f64>,
}

/// Built-in scenes (the repository's fixtures), so that built-in suites run from anywhere.
const FIXTURES: &[(&str, &str)] = &[
    (
        "rectangle",
        include_str!("../../../fixtures/scenes/rectangle.toml"),
    ),
    (
        "triangle",
        include_str!("../../../fixtures/scenes/triangle.toml"),
    ),
    (
        "diamond",
        include_str!("../../../fixtures/scenes/diamond.toml"),
    ),
    (
        "circle",
        include_str!("../../../fixtures/scenes/circle.toml"),
    ),
    (
        "hollow_rectangle",
        include_str!("../../../fixtures/scenes/hollow_rectangle.toml"),
    ),
    (
        "hollow_rectangle_interference",
        include_str!("../../../fixtures/scenes/hollow_rectangle_interference.toml"),
    ),
    (
        "rectangle_interference",
        include_str!("../../../fixtures/scenes/rectangle_interference.toml"),
    ),
    (
        "rectangle_jitter",
        include_str!("../../../fixtures/scenes/rectangle_jitter.toml"),
    ),
    (
        "three_points_jitter",
        include_str!("../../../fixtures/scenes/three_points_jitter.toml"),
    ),
    (
        "whiteboard_none",
        include_str!("../../../fixtures/scenes/whiteboard_none.toml"),
    ),
    (
        "whiteboard_05",
        include_str!("../../../fixtures/scenes/whiteboard_05.toml"),
    ),
    (
        "whiteboard_06",
        include_str!("../../../fixtures/scenes/whiteboard_06.toml"),
    ),
    ("point", include_str!("../../../fixtures/scenes/point.toml")),
    ("gun", include_str!("../../../fixtures/scenes/gun.toml")),
    (
        "cleaver",
        include_str!("../../../fixtures/scenes/cleaver.toml"),
    ),
];

/// The built-in paper-like response CSV.
pub const PAPER_LIKE_CSV: &str = include_str!("../../../fixtures/responses/paper_like.csv");

/// Loads a built-in suite by name or a suite file.
pub fn load(name: &str) -> Result<Suite, String> {
    let (text, base) = match name {
        "paper" => (include_str!("paper.toml").to_string(), None),
        "quick" => (include_str!("quick.toml").to_string(), None),
        path => {
            let p = Path::new(path);
            let t = std::fs::read_to_string(p).map_err(|e| format!("{path}: {e}"))?;
            (t, Some(p.parent().unwrap_or(Path::new(".")).to_path_buf()))
        }
    };
    let mut s: Suite = toml::from_str(&text).map_err(|e| {
        format!(
            "{name}: invalid suite: {}",
            e.to_string().replace('\n', " ")
        )
    })?;
    s.base = base;
    if s.conditions.is_empty() {
        return Err(format!("{name}: the suite has no [[condition]]"));
    }
    if !(1..=MAX_SEEDS).contains(&s.seeds) {
        return Err(format!(
            "{name}: seeds must be 1 to {MAX_SEEDS} (got {})",
            s.seeds
        ));
    }
    if s.first_seed > u64::MAX - MAX_SEEDS as u64 {
        return Err(format!(
            "{name}: first_seed = {}: at most {}",
            s.first_seed,
            u64::MAX - MAX_SEEDS as u64
        ));
    }
    for (i, c) in s.conditions.iter().enumerate() {
        if s.conditions[..i].iter().any(|d| d.name == c.name) {
            return Err(format!("{name}: condition name '{}' is used twice", c.name));
        }
        if let Some(r) = c.range_m {
            check_range(&c.name, r)?;
        }
        if let Some(p) = &c.paper {
            let figures = [
                p.similarity,
                p.height_error,
                p.width_error,
                p.ratio_error,
                p.artifact_pct,
            ];
            if figures
                .iter()
                .flatten()
                .any(|v| !(v.is_finite() && v.abs() <= 1e6))
            {
                return Err(format!(
                    "{name}: condition '{}': the paper's figures must be finite numbers",
                    c.name
                ));
            }
        }
    }
    Ok(s)
}

/// Seeds a suite runs (its `seeds` and `--seeds`): 1 to 100.
pub const MAX_SEEDS: usize = 100;

/// A condition's `range_m`: beyond 0.15 m (the direct path's blind zone) and within the scene's
/// limit.
fn check_range(cond: &str, r: f64) -> Result<(), String> {
    let max = aim_sim::scene::limits::MAX_M;
    if r.is_finite() && r > 0.15 && r <= max {
        Ok(())
    } else {
        Err(format!(
            "condition '{cond}': range_m = {r}: must be over 0.15 m and at most {max} m"
        ))
    }
}

/// Deep merge: tables merge key by key, anything else replaces.
fn merge(dst: &mut toml::Table, src: &toml::Table) {
    for (k, v) in src {
        match (dst.get_mut(k), v) {
            (Some(toml::Value::Table(d)), toml::Value::Table(s)) => merge(d, s),
            _ => {
                dst.insert(k.clone(), v.clone());
            }
        }
    }
}

impl Suite {
    /// Why a condition is skipped: a recording its sources name is not installed (only for a
    /// condition with `installed_by`).
    pub fn skipped(&self, c: &Condition) -> Result<Option<String>, String> {
        let Some(by) = &c.installed_by else {
            return Ok(None);
        };
        let sc = self.scene(c, self.first_seed)?;
        let missing = sc
            .budget
            .as_ref()
            .is_some_and(|b| b.files().any(|f| !Path::new(f).exists()));
        Ok(missing.then(|| format!("skipped: not installed ({by})")))
    }

    /// The text of a condition's scene file.
    fn scene_text(&self, c: &Condition) -> Result<String, String> {
        if let Some(base) = &self.base {
            let p = base.join(&c.scene);
            if p.exists() {
                return std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()));
            }
        }
        // Only a bare name may be a built-in scene: a path with a folder that is not there is an
        // error (docs/eval.md), not the built-in of the same stem.
        if Path::new(&c.scene).components().count() > 1 {
            let at = match &self.base {
                Some(b) => b.join(&c.scene).display().to_string(),
                None => c.scene.clone(),
            };
            return Err(format!(
                "condition '{}': scene '{}' not found ({at} does not exist)",
                c.name, c.scene
            ));
        }
        let stem = Path::new(&c.scene)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        FIXTURES
            .iter()
            .find(|(n, _)| *n == stem || *n == c.scene)
            .map(|(_, t)| t.to_string())
            .ok_or_else(|| format!("condition '{}': scene '{}' not found", c.name, c.scene))
    }

    /// The scene of a condition at a seed (overrides merged, moved to its range).
    pub fn scene(&self, c: &Condition, seed: u64) -> Result<Scene, String> {
        let text = self.scene_text(c)?;
        let mut t: toml::Table =
            toml::from_str(&text).map_err(|e| format!("condition '{}': {e}", c.name))?;
        if let Some(set) = &c.set {
            merge(&mut t, set);
        }
        let text = toml::to_string(&t).map_err(|e| e.to_string())?;
        let mut sc = parse_scene(&text).map_err(|e| format!("condition '{}': {e}", c.name))?;
        sc.seed = seed;
        if let Some(r) = c.range_m {
            check_range(&c.name, r)?;
            let dy = r - sc.acquisition().range_m;
            sc.acquisition.range_m = Some(r);
            for s in &mut sc.shapes {
                s.center = s.center.map(|c| [c[0], c[1] + dy]);
            }
            for p in &mut sc.points {
                p.y += dy;
            }
            for o in &mut sc.occluders {
                o.center = o.center.map(|c| [c[0], c[1] + dy]);
            }
        }
        // Moved, the scene is checked again as a whole (a target moved past its limits).
        sc.validate()
            .map_err(|e| format!("condition '{}': {e}", c.name))?;
        if sc.name.is_empty() {
            sc.name = c.name.clone();
        }
        Ok(sc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every numeric field of the suite file, from its schema (`aim_sim::schema`), set to each
    /// hostile value: the suite is refused with one line, or it loads and every condition's scene
    /// builds or is refused; its seeds stay within MAX_SEEDS. A new field joins by itself.
    #[test]
    fn every_numeric_suite_field_bounded() {
        let fields = aim_sim::schema::numeric_fields::<Suite>();
        assert!(
            fields.contains(&"condition[].range_m".to_string()),
            "{fields:?}"
        );
        let dir = std::env::temp_dir().join(format!("aim-suite-probe-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.toml");
        let (mut refused, mut loaded) = (0, 0);
        for f in &fields {
            for v in aim_sim::schema::HOSTILE_TOML {
                let (top, cond) = match f.strip_prefix("condition[].") {
                    None => (format!("{f} = {v}\n"), String::new()),
                    Some(rest) => match rest.split_once('.') {
                        None => (String::new(), format!("{rest} = {v}\n")),
                        Some((t, k)) if !k.contains('.') => {
                            (String::new(), format!("{t} = {{ {k} = {v} }}\n"))
                        }
                        _ => panic!("{f}: nested deeper than the test builds"),
                    },
                };
                let text = format!(
                    "name = \"probe\"\n{top}[[condition]]\ngroup = \"g\"\nname = \"c\"\nscene = \"point\"\n{cond}"
                );
                std::fs::write(&p, &text).unwrap();
                match load(p.to_str().unwrap()) {
                    Err(e) => {
                        assert!(!e.contains('\n'), "{f} = {v}: {e}");
                        refused += 1;
                    }
                    Ok(s) => {
                        loaded += 1;
                        assert!((1..=MAX_SEEDS).contains(&s.seeds), "{f} = {v}");
                        for c in &s.conditions {
                            if let Ok(sc) = s.scene(c, s.first_seed) {
                                sc.validate().unwrap();
                            }
                        }
                    }
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
        eprintln!(
            "{} suite fields x 9 values: {refused} refused, {loaded} loaded",
            fields.len()
        );
    }

    #[test]
    fn built_in_suites_parse_and_every_scene_builds() {
        for name in ["quick", "paper"] {
            let s = load(name).unwrap();
            for c in &s.conditions {
                let sc = s.scene(c, 2).unwrap();
                assert_eq!(sc.seed, 2);
                if let Some(r) = c.range_m {
                    assert_eq!(sc.acquisition().range_m, r);
                }
            }
        }
    }

    /// Item 5 of issue 33: a suite's scene path that is not there is an error, never the built-in
    /// scene of the same stem (before the mend, `mine/rectangle.toml` became `rectangle`).
    #[test]
    fn a_missing_scene_path_is_an_error_not_the_built_in_of_its_stem() {
        let dir = std::env::temp_dir().join(format!("aim-suite-missing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = Suite {
            base: Some(dir.clone()),
            ..load("quick").unwrap()
        };
        let mut c = s.conditions[0].clone();
        c.scene = "mine/rectangle.toml".into();
        let Err(e) = s.scene(&c, 1) else {
            panic!("a missing scene file must be refused");
        };
        assert!(
            e.contains("mine/rectangle.toml") && e.contains("not found"),
            "{e}"
        );
        // A bare stem still names a built-in scene.
        c.scene = "rectangle".into();
        assert!(s.scene(&c, 1).is_ok());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A condition whose recording is not installed is skipped with the command that installs
    /// it; installed, or without `installed_by`, it runs (a missing file then fails the trace).
    #[test]
    fn a_recording_not_installed_skips_its_condition() {
        let dir = std::env::temp_dir().join(format!("aim-suite-skip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let here = dir.join("here.ogg");
        std::fs::write(&here, b"x").unwrap();
        // TOML literal strings ('...'): a Windows temp path's backslashes are not escapes there.
        let cond = |file: &std::path::Path, by: bool| {
            format!(
                "[[condition]]\ngroup = \"g\"\nname = '{}{by}'\nscene = \"point\"\n{}set = {{ budget = {{ preset = \"paper\", source = [{{ clip = \"m\", file = '{}', dba = 49.0 }}] }} }}\n",
                file.display(),
                if by { "installed_by = \"scripts/setup-system --music\"\n" } else { "" },
                file.display()
            )
        };
        let absent = dir.join("absent.ogg");
        let text = format!(
            "name = \"s\"\n{}{}{}",
            cond(&absent, true),
            cond(&here, true),
            cond(&absent, false)
        );
        let p = dir.join("s.toml");
        std::fs::write(&p, text).unwrap();
        let s = load(p.to_str().unwrap()).unwrap();
        let why: Vec<Option<String>> = s.conditions.iter().map(|c| s.skipped(c).unwrap()).collect();
        assert_eq!(
            why,
            vec![
                Some("skipped: not installed (scripts/setup-system --music)".into()),
                None,
                None
            ]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The repository's music suite parses and every scene builds (its recordings need not be
    /// installed to build the scenes).
    #[test]
    fn the_music_suite_parses() {
        let p = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/suites/music.toml");
        let s = load(p).unwrap();
        assert_eq!(s.conditions.len(), 55);
        for c in &s.conditions {
            s.scene(c, 1).unwrap();
        }
    }

    #[test]
    fn set_merges_tables_and_replaces_the_rest() {
        let mut a: toml::Table = toml::from_str("[x]\na = 1\nb = 2\n[[y]]\nk = 1").unwrap();
        let b: toml::Table = toml::from_str("[x]\nb = 3\n[[y]]\nk = 2\n[[y]]\nk = 3").unwrap();
        merge(&mut a, &b);
        assert_eq!(a["x"]["a"].as_integer(), Some(1));
        assert_eq!(a["x"]["b"].as_integer(), Some(3));
        assert_eq!(a["y"].as_array().map(|v| v.len()), Some(2));
    }
}
