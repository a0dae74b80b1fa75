//! `aim eval --pareto`: a suite (default quick) under every configuration that matters, the least
//! time of `aim process` and of each stage (in process, `--runs` interleaved runs after a warm-up
//! pass, one trace at a time so that runs do not compete for the cores), the accuracy, and the
//! Pareto front (pareto.md, pareto.png).
use super::run::{self, Row};
use super::{bar, simulate_all, suite, write_atomic, EvalArgs};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::fmt::Write;

/// The configurations: name and `aim process` flags over the defaults (one knob at a time, and
/// the cheapest chain). The first is the default; the focus knob takes every method (it acts on
/// the response scenes only).
pub fn configs() -> Vec<(&'static str, Vec<&'static str>)> {
    vec![
        (
            "default (rma, looks 1, mpga+strips, exact, focus auto, denoise sides)",
            vec![],
        ),
        (
            "the default before issue 25 (looks 3x3, denoise cut)",
            vec!["--looks", "3x3", "--denoise", "cut"],
        ),
        ("former bp", vec!["--former", "bp"]),
        ("looks 3", vec!["--looks", "3"]),
        ("looks 3x3", vec!["--looks", "3x3"]),
        ("autofocus none", vec!["--no-autofocus"]),
        ("autofocus pga", vec!["--autofocus", "pga"]),
        (
            "autofocus mpga (no strips)",
            vec!["--space-variant-bands", "0"],
        ),
        ("focus none", vec!["--no-focus"]),
        ("focus equalise", vec!["--focus", "equalise"]),
        ("focus clean", vec!["--focus", "clean"]),
        ("focus lasso", vec!["--focus", "lasso"]),
        ("denoise lee", vec!["--denoise", "lee"]),
        ("denoise floor", vec!["--denoise", "floor"]),
        ("denoise none", vec!["--denoise", "none"]),
        ("denoise guard", vec!["--denoise", "guard"]),
        ("denoise cut", vec!["--denoise", "cut"]),
        ("denoise sva", vec!["--denoise", "sva"]),
        ("denoise deblur-morph", vec!["--denoise", "deblur-morph"]),
        (
            "the default before issue 25's ninth session (denoise contrast)",
            vec!["--denoise", "contrast"],
        ),
        (
            "the default before issue 25's sixth session (denoise morph)",
            vec!["--denoise", "morph"],
        ),
        ("denoise tv", vec!["--denoise", "tv"]),
        ("denoise lasso", vec!["--denoise", "lasso"]),
        ("denoise elee", vec!["--denoise", "elee"]),
        ("denoise logtv", vec!["--denoise", "logtv"]),
        ("dechirp paper", vec!["--dechirp", "paper"]),
        ("grid 321x201", vec!["--grid", "321x201"]),
        (
            "lean (no autofocus, no focus, denoise cut)",
            vec!["--no-autofocus", "--no-focus", "--denoise", "cut"],
        ),
        (
            "lean (looks 3, no autofocus, no focus)",
            vec!["--looks", "3", "--no-autofocus", "--no-focus"],
        ),
    ]
}

/// One configuration's figures.
#[derive(Clone)]
struct Point {
    name: String,
    total_ms: f64,
    stages: BTreeMap<String, f64>,
    similarity: f64,
    /// The shape traces' mean height and width errors and artefact share (%), the paper's
    /// Table 2 and Figure 24 columns beside similarity.
    height_error: Option<f64>,
    width_error: Option<f64>,
    artefact_pct: Option<f64>,
    width_x_cm: Option<f64>,
    width_y_cm: Option<f64>,
    islr_db: Option<f64>,
    motion_corr: Option<f64>,
    failed: usize,
}

/// The least of a stage's runs: on a shared machine other work only ever adds time, so the
/// minimum is the estimate of a stage's own cost that load disturbs least (issue 29: medians of
/// the same rma stage read 52 to 206 ms across configurations at load 8-10).
fn least(v: Vec<f64>) -> f64 {
    v.into_iter().reduce(f64::min).unwrap_or(0.0)
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let x: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    (!x.is_empty()).then(|| x.iter().sum::<f64>() / x.len() as f64)
}

/// What "as accurate" compares.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Accuracy {
    /// The mean similarity over the shape traces alone.
    Similarity,
    /// The similarity, the shapes' size errors and artefact share, and the point traces' -3 dB
    /// widths and ISLR: a configuration that matches the shapes but blurs the point
    /// (`--focus equalise` against auto's CLEAN), or lights the background, is not as accurate.
    EveryColumn,
}

/// Indices of the Pareto front: no other point is at least as fast and at least as accurate with
/// one of them strictly better. A configuration that failed on any trace is never on it (its
/// time and accuracy leave the failed traces out) and dominates nothing.
fn front(p: &[Point], by: Accuracy) -> Vec<usize> {
    (0..p.len())
        .filter(|&i| p[i].failed == 0 && dominating(p, i, by).is_empty())
        .collect()
}

/// Runs the Pareto evaluation.
pub fn run(a: &EvalArgs) -> Result<(), String> {
    let s = suite::load(&a.suite)?;
    let seeds = super::seeds_of(&s, a)?;
    let out = a.out.join("pareto");
    let (traces, responses) = simulate_all(&s, &seeds, &out)?;
    let img_dir = out.join("images");
    std::fs::create_dir_all(&img_dir).map_err(|e| format!("{}: {e}", img_dir.display()))?;
    let cfgs = configs();
    let runs = a.runs.max(1);
    let flag_lists: Vec<Vec<String>> = cfgs
        .iter()
        .map(|(_, f)| f.iter().map(|f| f.to_string()).collect())
        .collect();
    let mut traces_ok = Vec::new();
    for (i, k, t) in &traces {
        traces_ok.push((&s.conditions[*i], *k, t.as_ref().map_err(|e| e.clone())?));
    }
    let pb = bar((cfgs.len() * runs + 1) * traces.len(), "pareto");
    // One untimed pass of the default first: the first configuration timed would otherwise pay for
    // the cold caches (measured: every stage of it 1.5x slower than the same work later).
    for (c, k, t) in &traces_ok {
        let _ = run::image_and_score(
            &s,
            c,
            *k,
            t,
            (cfgs[0].0, &flag_lists[0]),
            &responses,
            &img_dir,
        );
        pb.inc(1);
    }
    // The timed runs interleaved (run r of every configuration before run r + 1 of any), so a slow
    // spell of the shared machine falls on all configurations alike rather than on one.
    let mut firsts: Vec<Vec<Option<Row>>> = vec![vec![None; traces_ok.len()]; cfgs.len()];
    let mut samples: Vec<Vec<BTreeMap<String, Vec<f64>>>> =
        vec![vec![BTreeMap::new(); traces_ok.len()]; cfgs.len()];
    for _ in 0..runs {
        for (ci, (name, _)) in cfgs.iter().enumerate() {
            for (ti, (c, k, t)) in traces_ok.iter().enumerate() {
                let row = run::image_and_score(
                    &s,
                    c,
                    *k,
                    t,
                    (name, &flag_lists[ci]),
                    &responses,
                    &img_dir,
                );
                for (st, ms) in &row.timings_ms {
                    samples[ci][ti].entry(st.clone()).or_default().push(*ms);
                }
                firsts[ci][ti].get_or_insert(row);
                pb.inc(1);
            }
        }
    }
    let mut points = Vec::new();
    let mut all_rows: Vec<Row> = Vec::new();
    for (ci, (name, _)) in cfgs.iter().enumerate() {
        let per_trace: Vec<Row> = firsts[ci]
            .iter_mut()
            .map(|r| r.take().expect("runs >= 1"))
            .collect();
        let mut stage_samples: BTreeMap<String, Vec<Vec<f64>>> = BTreeMap::new();
        for per in std::mem::take(&mut samples[ci]) {
            for (st, v) in per {
                stage_samples.entry(st).or_default().push(v);
            }
        }
        // Per stage: the least over runs of each trace, averaged over all traces (a stage that
        // runs on some traces only, as focus on the response scenes, counts 0 on the others).
        let n = traces.len().max(1) as f64;
        let stages: BTreeMap<String, f64> = stage_samples
            .into_iter()
            .map(|(st, v)| (st, v.into_iter().map(least).sum::<f64>() / n))
            .collect();
        let ok: Vec<&Row> = per_trace.iter().filter(|r| r.error.is_none()).collect();
        points.push(Point {
            name: name.to_string(),
            total_ms: stages.get("total").copied().unwrap_or(0.0),
            similarity: mean(ok.iter().filter_map(|r| r.similarity)).unwrap_or(0.0),
            height_error: mean(ok.iter().filter_map(|r| r.height_error)),
            width_error: mean(ok.iter().filter_map(|r| r.width_error)),
            artefact_pct: mean(ok.iter().filter_map(|r| r.artifact_pct)),
            width_x_cm: mean(ok.iter().filter_map(|r| r.width_x_m.map(|v| 100.0 * v))),
            width_y_cm: mean(ok.iter().filter_map(|r| r.width_y_m.map(|v| 100.0 * v))),
            islr_db: mean(ok.iter().filter_map(|r| r.islr_y_db)),
            motion_corr: mean(ok.iter().filter_map(|r| r.motion_corr)),
            failed: per_trace.len() - ok.len(),
            stages,
        });
        all_rows.extend(per_trace);
    }
    pb.finish_and_clear();
    if !a.keep_traces {
        super::remove_traces(&traces);
    }
    let f = front(&points, Accuracy::Similarity);
    let md = markdown(&points, &f, runs, seeds.len(), traces.len());
    write_atomic(&a.out.join("pareto.md"), md.as_bytes())?;
    write_atomic(
        &a.out.join("pareto.csv"),
        super::report::csv(&all_rows).as_bytes(),
    )?;
    plot(&a.out.join("pareto.png"), &points, &f)?;
    eprintln!("wrote {} and pareto.png", a.out.join("pareto.md").display());
    let failed: usize = points.iter().map(|q| q.failed).sum();
    if failed > 0 {
        return Err(format!(
            "{failed} runs of {} configurations x {} traces failed (the `failed` column of pareto.md; pareto.csv has each error)",
            points.len(),
            traces.len()
        ));
    }
    Ok(())
}

fn markdown(p: &[Point], f: &[usize], runs: usize, seeds: usize, traces: usize) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# aim eval --pareto: accuracy against time\n");
    let _ = writeln!(
        o,
        "Command: `aim eval --pareto --runs {runs} --seeds {seeds}`. The suite ({traces} traces, {seeds} seed(s)) imaged under each \
         configuration (`aim process` defaults plus the flags named). Time: in-process `timings_ms`, the \
         least of {runs} runs of each trace (after one untimed pass; run r of every configuration before run r + 1 of any), averaged over the traces, one trace at a time. Accuracy: mean \
         similarity, height and width errors and artefact share over the shape traces; the point traces' -3 dB widths and ISLR; the jitter trace's \
         correlation of the autofocus motion estimate with the true received-signal motion. Front: no other \
         configuration is both as fast and as accurate in mean similarity, one strictly better; front over every \
         column: nor both as fast and as good in the similarity, the shapes' h_e, w_e and artefact share (pixels at 0.1 of the peak outside the object, %) and the points' widths and ISLR. The focus \
         knob acts on the response scenes only.\n"
    );
    let mut stages: Vec<&String> = Vec::new();
    for q in p {
        for k in q.stages.keys() {
            if k != "total" && !stages.contains(&k) {
                stages.push(k);
            }
        }
    }
    let every = front(p, Accuracy::EveryColumn);
    let _ = write!(o, "| configuration | front | front, every column | total ms | mean s | h_e | w_e | artefacts % | width x cm | width y cm | ISLR dB | motion corr. | failed |");
    for st in &stages {
        let _ = write!(o, " {st} ms |");
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "|{}", "---|".repeat(13 + stages.len()));
    let o2 = |v: Option<f64>, prec: usize| v.map_or(String::new(), |x| format!("{x:.prec$}"));
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[a].total_ms.total_cmp(&p[b].total_ms));
    for i in order {
        let q = &p[i];
        let _ = write!(
            o,
            "| {} | {} | {} | {:.1} | {:.3} | {} | {} | {} | {} | {} | {} | {} | {} |",
            q.name,
            if f.contains(&i) { "yes" } else { "" },
            if every.contains(&i) { "yes" } else { "" },
            q.total_ms,
            q.similarity,
            o2(q.height_error, 3),
            o2(q.width_error, 3),
            o2(q.artefact_pct, 1),
            o2(q.width_x_cm, 2),
            o2(q.width_y_cm, 2),
            o2(q.islr_db, 1),
            o2(q.motion_corr, 3),
            q.failed
        );
        for st in &stages {
            let _ = write!(o, " {} |", o2(q.stages.get(*st).copied(), 1));
        }
        let _ = writeln!(o);
    }
    for (label, front, by) in [
        ("front (time, mean s)", f, Accuracy::Similarity),
        (
            "front over every column (time, mean s, h_e, w_e, artefacts, the points' widths and ISLR)",
            &every[..],
            Accuracy::EveryColumn,
        ),
    ] {
        let on = front.contains(&0);
        let _ = write!(
            o,
            "\nThe default is {} the {label}.",
            if on { "on" } else { "NOT on" }
        );
        let by = dominating(p, 0, by);
        if !by.is_empty() {
            let names: Vec<&str> = by.iter().map(|&j| p[j].name.as_str()).collect();
            let _ = write!(o, " It is dominated by: {}.", names.join("; "));
        }
        let _ = writeln!(o);
    }
    o
}

/// Indices of the points that dominate point `i` (as fast and as accurate, one strictly better).
fn dominating(p: &[Point], i: usize, by: Accuracy) -> Vec<usize> {
    // Each accuracy column as (j's, i's), oriented so that higher is better; a column i lacks
    // cannot count against j, one j lacks and i has is not "as good".
    let columns = |j: usize| {
        let (a, b) = (&p[j], &p[i]);
        let mut c = vec![(Some(a.similarity), Some(b.similarity))];
        if by == Accuracy::EveryColumn {
            let neg = |v: Option<f64>| v.map(|x| -x);
            c.push((neg(a.height_error), neg(b.height_error)));
            c.push((neg(a.width_error), neg(b.width_error)));
            c.push((neg(a.artefact_pct), neg(b.artefact_pct)));
            c.push((neg(a.width_x_cm), neg(b.width_x_cm)));
            c.push((neg(a.width_y_cm), neg(b.width_y_cm)));
            c.push((neg(a.islr_db), neg(b.islr_db)));
        }
        c
    };
    let as_good = |(x, y): (Option<f64>, Option<f64>)| match (x, y) {
        (_, None) => true,
        (None, Some(_)) => false,
        (Some(x), Some(y)) => x >= y,
    };
    let better = |(x, y): (Option<f64>, Option<f64>)| matches!((x, y), (Some(x), Some(y)) if x > y);
    (0..p.len())
        .filter(|&j| {
            let c = columns(j);
            j != i
                && p[j].failed == 0
                && p[j].total_ms <= p[i].total_ms
                && c.iter().all(|&v| as_good(v))
                && (p[j].total_ms < p[i].total_ms || c.iter().any(|&v| better(v)))
        })
        .collect()
}

fn plot(path: &std::path::Path, p: &[Point], f: &[usize]) -> Result<(), String> {
    super::montage::register_font();
    let (w, h) = (1000u32, 650u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let tmin = p
            .iter()
            .map(|q| q.total_ms)
            .fold(f64::MAX, f64::min)
            .max(0.1);
        let tmax = p
            .iter()
            .map(|q| q.total_ms)
            .fold(0.0, f64::max)
            .max(tmin * 1.1);
        let smin = p.iter().map(|q| q.similarity).fold(1.0, f64::min);
        let smax = p.iter().map(|q| q.similarity).fold(0.0, f64::max);
        let pad = ((smax - smin) * 0.15).max(0.01);
        let mut ch = ChartBuilder::on(&root)
            .caption("aim: accuracy against time", ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (tmin / 1.3..tmax * 1.3).log_scale(),
                (smin - pad)..(smax + pad),
            )
            .map_err(|e| e.to_string())?;
        ch.configure_mesh()
            .x_labels(6)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(WHITE.mix(0.0))
            .x_desc("time of aim process per trace, ms (log scale)")
            .y_desc("mean similarity on shapes")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        let mut fr: Vec<(f64, f64)> = f
            .iter()
            .map(|&i| (p[i].total_ms, p[i].similarity))
            .collect();
        fr.sort_by(|a, b| a.0.total_cmp(&b.0));
        ch.draw_series(LineSeries::new(fr, RED.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        ch.draw_series(
            p.iter()
                .enumerate()
                .skip(1)
                .map(|(_, q)| Circle::new((q.total_ms, q.similarity), 5, BLUE.filled())),
        )
        .map_err(|e| e.to_string())?
        .label("configuration")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLUE.filled()));
        ch.draw_series(std::iter::once(TriangleMarker::new(
            (p[0].total_ms, p[0].similarity),
            9,
            GREEN.filled(),
        )))
        .map_err(|e| e.to_string())?
        .label("default")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 7, GREEN.filled()));
        // Labels beside the markers, alternately above and below, so neighbours overlap less.
        let dy = 0.012 * (smax - smin + 2.0 * pad);
        ch.draw_series(p.iter().enumerate().map(|(i, q)| {
            let off = if i % 2 == 0 { dy } else { -0.3 * dy };
            Text::new(
                q.name.clone(),
                (q.total_ms * 1.04, q.similarity + off),
                ("sans-serif", 12).into_font().color(&BLACK),
            )
        }))
        .map_err(|e| e.to_string())?;
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or("plot buffer size")?;
    crate::app::outputs::write_rgb_png(path, &img)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(t: f64, s: f64) -> Point {
        Point {
            name: String::new(),
            total_ms: t,
            stages: BTreeMap::new(),
            similarity: s,
            height_error: None,
            width_error: None,
            artefact_pct: None,
            width_x_cm: None,
            width_y_cm: None,
            islr_db: None,
            motion_corr: None,
            failed: 0,
        }
    }

    #[test]
    fn the_front_keeps_only_undominated_points() {
        // (10, 0.8) is dominated by (5, 0.85); (20, 0.9) and (5, 0.85) and (1, 0.5) are not.
        let p = [
            pt(10.0, 0.8),
            pt(5.0, 0.85),
            pt(20.0, 0.9),
            pt(1.0, 0.5),
            pt(5.0, 0.85),
        ];
        assert_eq!(front(&p, Accuracy::Similarity), vec![1, 2, 3, 4]);
        assert_eq!(dominating(&p, 0, Accuracy::Similarity), vec![1, 4]);
        assert!(dominating(&p, 2, Accuracy::Similarity).is_empty());
    }

    /// Over every column, a configuration as fast with the same similarity but a wider point or
    /// a higher ISLR does not dominate (on the similarity alone it does); one missing the point
    /// figures dominates nothing that has them.
    #[test]
    fn every_column_counts_the_points() {
        let mut sharp = pt(10.0, 0.9);
        (sharp.width_y_cm, sharp.islr_db) = (Some(1.31), Some(-26.8));
        let mut blurred = pt(9.0, 0.9);
        (blurred.width_y_cm, blurred.islr_db) = (Some(1.35), Some(-19.5));
        let blind = pt(8.0, 0.95);
        let p = [sharp.clone(), blurred, blind];
        assert_eq!(dominating(&p, 0, Accuracy::Similarity), vec![1, 2]);
        assert!(dominating(&p, 0, Accuracy::EveryColumn).is_empty());
        assert_eq!(front(&p, Accuracy::EveryColumn), vec![0, 1, 2]);
        let mut sharper = sharp.clone();
        sharper.islr_db = Some(-30.0);
        let q = [sharp, sharper];
        assert_eq!(dominating(&q, 0, Accuracy::EveryColumn), vec![1]);
    }

    /// Sizes and the background count over every column: a lit background or a wrong width
    /// keeps a configuration off that front that similarity alone puts on it.
    #[test]
    fn every_column_counts_the_sizes_and_the_background() {
        let mut quiet = pt(10.0, 0.9);
        (quiet.height_error, quiet.width_error, quiet.artefact_pct) =
            (Some(0.05), Some(0.05), Some(4.0));
        let mut lit = pt(9.0, 0.9);
        (lit.height_error, lit.width_error, lit.artefact_pct) =
            (Some(0.05), Some(0.05), Some(30.0));
        let mut wide = pt(9.0, 0.9);
        (wide.height_error, wide.width_error, wide.artefact_pct) =
            (Some(0.05), Some(0.09), Some(4.0));
        let p = [quiet.clone(), lit, wide];
        assert_eq!(dominating(&p, 0, Accuracy::Similarity), vec![1, 2]);
        assert!(dominating(&p, 0, Accuracy::EveryColumn).is_empty());
        let mut truer = quiet.clone();
        truer.height_error = Some(0.04);
        assert_eq!(
            dominating(&[quiet, truer], 0, Accuracy::EveryColumn),
            vec![1]
        );
    }

    /// Item 4 of issue 33: a configuration with a failed trace (its failed trace adds 0 ms, so
    /// it looks fast) is neither on the front nor dominating (before the mend it was both).
    #[test]
    fn a_configuration_with_a_failed_trace_is_not_on_the_front() {
        let mut fast = pt(1.0, 0.95);
        fast.failed = 1;
        let p = [pt(10.0, 0.9), fast];
        for by in [Accuracy::Similarity, Accuracy::EveryColumn] {
            assert_eq!(front(&p, by), vec![0]);
            assert!(dominating(&p, 0, by).is_empty());
        }
    }
}
