//! methods.md (`aim eval --methods a,b,...`): every condition imaged under each `--denoise`
//! method beside the default, one table per group with a column per configuration: the group's
//! mean of every measure, the paper's mean beside it, and the floor each method measured.
use super::report::{mean_worst, of, verdict, TOL};
use super::run::Row;
use super::suite::{Condition, Suite};
use std::fmt::Write;

/// One measure: its label, how a row gives it, its paper figure, whether high is bad, the
/// verdict's tolerance and the printed precision.
struct Measure {
    label: &'static str,
    get: fn(&Row) -> Option<f64>,
    paper: fn(&Condition) -> Option<f64>,
    high_is_bad: bool,
    tol: f64,
    prec: usize,
}

fn shape_measures() -> Vec<Measure> {
    vec![
        Measure {
            label: "similarity s",
            get: |r| r.similarity,
            paper: |c| c.paper.and_then(|p| p.similarity),
            high_is_bad: false,
            tol: TOL,
            prec: 3,
        },
        Measure {
            label: "height error h_e",
            get: |r| r.height_error,
            paper: |c| c.paper.and_then(|p| p.height_error),
            high_is_bad: true,
            tol: TOL,
            prec: 3,
        },
        Measure {
            label: "width error w_e",
            get: |r| r.width_error,
            paper: |c| c.paper.and_then(|p| p.width_error),
            high_is_bad: true,
            tol: TOL,
            prec: 3,
        },
        Measure {
            label: "ratio error r_e",
            get: |r| r.ratio_error,
            paper: |c| c.paper.and_then(|p| p.ratio_error),
            high_is_bad: true,
            tol: TOL,
            prec: 3,
        },
        Measure {
            label: "artefacts % (>= 0.1 outside)",
            get: |r| r.artifact_pct,
            paper: |c| c.paper.and_then(|p| p.artifact_pct),
            high_is_bad: true,
            tol: 100.0 * TOL,
            prec: 1,
        },
        Measure {
            label: "floor measured (of the peak)",
            get: |r| r.denoise_floor,
            paper: |_| None,
            high_is_bad: true,
            tol: 0.0,
            prec: 3,
        },
    ]
}

fn point_measures() -> Vec<Measure> {
    vec![
        Measure {
            label: "-3 dB width x (cm)",
            get: |r| r.width_x_m.map(|v| 100.0 * v),
            paper: |_| None,
            high_is_bad: true,
            tol: 0.0,
            prec: 2,
        },
        Measure {
            label: "-3 dB width y (cm)",
            get: |r| r.width_y_m.map(|v| 100.0 * v),
            paper: |_| None,
            high_is_bad: true,
            tol: 0.0,
            prec: 2,
        },
        Measure {
            label: "PSLR (dB)",
            get: |r| r.pslr_db,
            paper: |_| None,
            high_is_bad: true,
            tol: 0.0,
            prec: 1,
        },
        Measure {
            label: "ISLR y (dB)",
            get: |r| r.islr_y_db,
            paper: |_| None,
            high_is_bad: true,
            tol: 0.0,
            prec: 1,
        },
        Measure {
            label: "floor measured (of the peak)",
            get: |r| r.denoise_floor,
            paper: |_| None,
            high_is_bad: true,
            tol: 0.0,
            prec: 3,
        },
    ]
}

/// The mean of a measure over the conditions' rows of one configuration.
fn mean_of(rows: &[Row], conds: &[&Condition], config: &str, m: &Measure) -> Option<f64> {
    let v: Vec<Option<f64>> = conds
        .iter()
        .flat_map(|c| of(rows, c))
        .filter(|r| r.config == config)
        .map(|r| (m.get)(r))
        .collect();
    mean_worst(&v, m.high_is_bad).map(|(mean, _)| mean)
}

/// The Markdown comparison: `configs` are the configuration names of the rows, in column order.
pub fn markdown(s: &Suite, rows: &[Row], configs: &[String], cmd: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# aim eval: denoise methods on suite `{}`\n", s.name);
    let _ = writeln!(
        o,
        "Command: `{cmd}`. Each cell: the mean over the group's conditions and seeds; the paper's \
         column is the mean over the conditions it has a figure for, and each of ours gets a \
         verdict against it over those same conditions (better / within 0.02 / worse; 2 points \
         for the artefact share). Per-condition figures: eval.csv (column `config`).\n"
    );
    let mut groups: Vec<&str> = Vec::new();
    for c in &s.conditions {
        if !groups.contains(&c.group.as_str()) {
            groups.push(&c.group);
        }
    }
    for g in groups {
        let conds: Vec<&Condition> = s.conditions.iter().filter(|c| c.group == g).collect();
        let point = conds
            .iter()
            .all(|c| of(rows, c).iter().all(|r| r.similarity.is_none()));
        let _ = writeln!(o, "## {g}\n");
        let _ = writeln!(o, "| measure | paper | {} |", configs.join(" | "));
        let _ = writeln!(o, "|---|---|{}", "---|".repeat(configs.len()));
        for m in if point {
            point_measures()
        } else {
            shape_measures()
        } {
            let with_paper: Vec<&Condition> = conds
                .iter()
                .copied()
                .filter(|c| (m.paper)(c).is_some())
                .collect();
            let pv: Vec<f64> = with_paper.iter().filter_map(|c| (m.paper)(c)).collect();
            let pmean = (!pv.is_empty()).then(|| pv.iter().sum::<f64>() / pv.len() as f64);
            let _ = write!(
                o,
                "| {} | {} |",
                m.label,
                pmean.map_or(String::new(), |v| format!("{v:.p$}", p = m.prec))
            );
            for cfg in configs {
                let cell = match mean_of(rows, &conds, cfg, &m) {
                    Some(v) => {
                        let mut t = format!("{v:.p$}", p = m.prec);
                        if let (Some(p), Some(ours)) = (pmean, mean_of(rows, &with_paper, cfg, &m))
                        {
                            t += &format!(" ({})", verdict(ours, p, m.high_is_bad, m.tol));
                        }
                        t
                    }
                    None => String::new(),
                };
                let _ = write!(o, " {cell} |");
            }
            let _ = writeln!(o);
        }
        let _ = writeln!(o);
    }
    o
}
