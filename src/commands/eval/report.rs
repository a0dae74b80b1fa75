//! eval.md (one table per group, ours beside the paper's, mean and worst over seeds) and eval.csv.
use super::run::Row;
use super::suite::{Condition, Suite};
use std::fmt::Write;

/// Mean and worst of the present values (worst = largest when `high_is_bad`, else smallest).
pub fn mean_worst(v: &[Option<f64>], high_is_bad: bool) -> Option<(f64, f64)> {
    let x: Vec<f64> = v
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if x.is_empty() {
        return None;
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let worst = if high_is_bad {
        x.iter().copied().fold(f64::MIN, f64::max)
    } else {
        x.iter().copied().fold(f64::MAX, f64::min)
    };
    Some((mean, worst))
}

fn mw(
    rows: &[&Row],
    f: impl Fn(&Row) -> Option<f64>,
    high_is_bad: bool,
    scale: f64,
    prec: usize,
) -> String {
    let v: Vec<Option<f64>> = rows.iter().map(|r| f(r).map(|x| x * scale)).collect();
    match mean_worst(&v, high_is_bad) {
        Some((m, w)) if rows.len() > 1 => format!("{m:.prec$} / {w:.prec$}"),
        Some((m, _)) => format!("{m:.prec$}"),
        None => "".into(),
    }
}

/// The verdict of ours (the mean over seeds) against the paper's figure: "better", "within"
/// (0.02 of it: 2 points for the artefact share, whose figures are in %) or "worse".
pub fn verdict(ours: f64, paper: f64, high_is_bad: bool, tol: f64) -> &'static str {
    let d = if high_is_bad {
        paper - ours
    } else {
        ours - paper
    };
    if d.abs() <= tol {
        "within"
    } else if d > 0.0 {
        "better"
    } else {
        "worse"
    }
}

/// [`mw`] with the verdict against `paper` appended when the paper has a figure.
fn mwv(
    rows: &[&Row],
    f: impl Fn(&Row) -> Option<f64> + Copy,
    high_is_bad: bool,
    prec: usize,
    paper: Option<f64>,
    tol: f64,
) -> String {
    let cell = mw(rows, f, high_is_bad, 1.0, prec);
    let v: Vec<Option<f64>> = rows.iter().map(|r| f(r)).collect();
    match (paper, mean_worst(&v, high_is_bad)) {
        (Some(p), Some((m, _))) => format!("{cell} ({})", verdict(m, p, high_is_bad, tol)),
        _ => cell,
    }
}

fn paper(v: Option<f64>, prec: usize) -> String {
    v.map_or(String::new(), |x| format!("{x:.prec$}"))
}

/// How close to the paper's figure counts as "within" (the 0.02).
pub const TOL: f64 = 0.02;

/// The rows of one condition.
pub fn of<'a>(rows: &'a [Row], c: &Condition) -> Vec<&'a Row> {
    rows.iter()
        .filter(|r| r.condition == c.name && r.error.is_none() && r.skipped.is_none())
        .collect()
}

/// Why a condition was skipped, if it was.
fn skipped<'a>(rows: &'a [Row], c: &Condition) -> Option<&'a str> {
    rows.iter()
        .find(|r| r.condition == c.name && r.skipped.is_some())
        .and_then(|r| r.skipped.as_deref())
}

/// The Markdown report.
pub fn markdown(s: &Suite, rows: &[Row], cmd: &str) -> String {
    let mut o = String::new();
    let seeds: std::collections::BTreeSet<u64> = rows.iter().map(|r| r.seed).collect();
    let _ = writeln!(o, "# aim eval: suite `{}`\n", s.name);
    let _ = writeln!(
        o,
        "Command: `{cmd}`. {} traces ({} conditions x {} seeds: {:?}), each simulated with only the \
         effect it names, imaged by `aim process`'s own code with its defaults plus the condition's \
         flags, scored against its truth. Each cell of ours is *mean / worst* over the seeds \
         (worst: lowest similarity, highest error); in brackets the verdict of the mean against the \
         paper's figure: better, within 0.02 of it (2 points for the artefact share) or worse. \
         Paper: Table 2 and Figure 24 of the AIM paper.\n",
        rows.iter().filter(|r| r.skipped.is_none()).count(),
        s.conditions.len(),
        seeds.len(),
        seeds
    );
    let failed: Vec<&Row> = rows.iter().filter(|r| r.error.is_some()).collect();
    let _ = writeln!(o, "Failed traces: {}.\n", failed.len());
    for r in &failed {
        let _ = writeln!(
            o,
            "- {} seed {}: {}",
            r.condition,
            r.seed,
            r.error.as_deref().unwrap_or("")
        );
    }
    let skips: Vec<(&str, &str)> = s
        .conditions
        .iter()
        .filter_map(|c| skipped(rows, c).map(|w| (c.name.as_str(), w)))
        .collect();
    if !skips.is_empty() {
        let _ = writeln!(o, "Skipped conditions: {}.\n", skips.len());
        for (name, why) in &skips {
            let _ = writeln!(o, "- {name}: {why}");
        }
        let _ = writeln!(o);
    }
    let mut groups: Vec<&str> = Vec::new();
    for c in &s.conditions {
        if !groups.contains(&c.group.as_str()) {
            groups.push(&c.group);
        }
    }
    for g in groups {
        let conds: Vec<&Condition> = s.conditions.iter().filter(|c| c.group == g).collect();
        let _ = writeln!(o, "## {g}\n");
        let is_point = conds
            .iter()
            .all(|c| of(rows, c).iter().all(|r| r.similarity.is_none()));
        let jitter = conds
            .iter()
            .any(|c| of(rows, c).iter().any(|r| r.motion_corr.is_some()));
        if is_point {
            let _ = writeln!(o, "| condition | -3 dB width x (cm) | -3 dB width y (cm) | peak error (mm) | PSLR (dB) | ISLR y (dB) |{}", if jitter { " motion corr. |" } else { "" });
            let _ = writeln!(
                o,
                "|---|---|---|---|---|---|{}",
                if jitter { "---|" } else { "" }
            );
            for c in conds {
                if let Some(why) = skipped(rows, c) {
                    let _ = writeln!(o, "| {} | {why} | | | | |", c.name);
                    continue;
                }
                let r = of(rows, c);
                let _ = write!(
                    o,
                    "| {} | {} | {} | {} | {} | {} |",
                    c.name,
                    mw(&r, |r| r.width_x_m, true, 100.0, 2),
                    mw(&r, |r| r.width_y_m, true, 100.0, 2),
                    mw(&r, |r| r.peak_error_m, true, 1000.0, 1),
                    mw(&r, |r| r.pslr_db, true, 1.0, 1),
                    mw(&r, |r| r.islr_y_db, true, 1.0, 1),
                );
                if jitter {
                    let _ = write!(o, " {} |", mw(&r, |r| r.motion_corr, false, 1.0, 3));
                }
                let _ = writeln!(o);
            }
        } else {
            let _ = writeln!(o, "| condition | s paper | s ours | h_e paper | h_e ours | w_e paper | w_e ours | r_e paper | r_e ours | artefacts % paper | artefacts % ours |{}", if jitter { " motion corr. |" } else { "" });
            let _ = writeln!(
                o,
                "|---|---|---|---|---|---|---|---|---|---|---|{}",
                if jitter { "---|" } else { "" }
            );
            for c in conds {
                let p = c.paper.unwrap_or_default();
                if let Some(why) = skipped(rows, c) {
                    let _ = writeln!(
                        o,
                        "| {} | {} | {why} | | | | | | | | |",
                        c.name,
                        paper(p.similarity, 2)
                    );
                    continue;
                }
                let r = of(rows, c);
                let _ = write!(
                    o,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    c.name,
                    paper(p.similarity, 2),
                    mwv(&r, |r| r.similarity, false, 3, p.similarity, TOL),
                    paper(p.height_error, 2),
                    mwv(&r, |r| r.height_error, true, 2, p.height_error, TOL),
                    paper(p.width_error, 2),
                    mwv(&r, |r| r.width_error, true, 2, p.width_error, TOL),
                    paper(p.ratio_error, 2),
                    mwv(&r, |r| r.ratio_error, true, 2, p.ratio_error, TOL),
                    paper(p.artifact_pct, 0),
                    mwv(&r, |r| r.artifact_pct, true, 1, p.artifact_pct, 100.0 * TOL),
                );
                if jitter {
                    let _ = write!(o, " {} |", mw(&r, |r| r.motion_corr, false, 1.0, 3));
                }
                let _ = writeln!(o);
            }
            let all: Vec<&Row> = rows
                .iter()
                .filter(|r| r.group == g && r.error.is_none() && r.skipped.is_none())
                .collect();
            let _ = writeln!(
                o,
                "| **group mean** | | {} | | | | | | | | |{}",
                mw(&all, |r| r.similarity, false, 1.0, 3),
                if jitter { " |" } else { "" }
            );
        }
        let _ = writeln!(o);
    }
    o
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

/// One CSV row per trace and configuration; stage timings as `ms_<stage>` columns.
pub fn csv(rows: &[Row]) -> String {
    let mut stages: Vec<String> = Vec::new();
    for r in rows {
        for k in r.timings_ms.keys() {
            if !stages.contains(k) {
                stages.push(k.clone());
            }
        }
    }
    let mut o = String::from("group,condition,config,seed,similarity,height_error,width_error,ratio_error,artifact_pct,width_x_m,width_y_m,peak_error_m,pslr_db,islr_y_db,motion_corr");
    for s in &stages {
        let _ = write!(o, ",ms_{s}");
    }
    o.push_str(",error\n");
    let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    for r in rows {
        let _ = write!(
            o,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            q(&r.group),
            q(&r.condition),
            q(&r.config),
            r.seed,
            opt(r.similarity),
            opt(r.height_error),
            opt(r.width_error),
            opt(r.ratio_error),
            opt(r.artifact_pct),
            opt(r.width_x_m),
            opt(r.width_y_m),
            opt(r.peak_error_m),
            opt(r.pslr_db),
            opt(r.islr_y_db),
            opt(r.motion_corr)
        );
        for s in &stages {
            let _ = write!(o, ",{}", opt(r.timings_ms.get(s).copied()));
        }
        // A skipped condition says so where a failure would (not counted as one).
        let why = r.error.as_deref().or(r.skipped.as_deref());
        let _ = writeln!(o, ",{}", why.map(q).unwrap_or_default());
    }
    o
}

#[cfg(test)]
mod tests {
    use super::verdict;

    /// A skipped condition shows its reason in its row and in the list, and is not a failure.
    #[test]
    fn a_skipped_condition_says_why() {
        let s = super::super::suite::load("quick").unwrap();
        let c = &s.conditions[0];
        let rows = vec![super::Row {
            group: c.group.clone(),
            condition: c.name.clone(),
            config: "default".into(),
            seed: 1,
            skipped: Some("skipped: not installed (scripts/setup-system --music)".into()),
            ..Default::default()
        }];
        let md = super::markdown(&s, &rows, "aim eval");
        assert!(md.contains("Failed traces: 0."), "{md}");
        assert!(md.contains("Skipped conditions: 1."), "{md}");
        let row = format!("| {} |", c.name);
        let line = md.lines().find(|l| l.starts_with(&row)).unwrap();
        assert!(line.contains("skipped: not installed"), "{line}");
        assert!(super::csv(&rows).contains("skipped: not installed"));
    }

    #[test]
    fn verdicts_against_the_paper() {
        // Similarity: higher is better; errors: lower is better; 0.02 either side is within.
        assert_eq!(verdict(0.92, 0.89, false, 0.02), "better");
        assert_eq!(verdict(0.88, 0.89, false, 0.02), "within");
        assert_eq!(verdict(0.80, 0.89, false, 0.02), "worse");
        assert_eq!(verdict(0.15, 0.02, true, 0.02), "worse");
        assert_eq!(verdict(0.01, 0.05, true, 0.02), "better");
        assert_eq!(verdict(7.5, 7.0, true, 2.0), "within");
    }
}
