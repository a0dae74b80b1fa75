//! One trace of a suite: simulate the condition's scene at a seed, image it with `aim process`'s
//! own code (`app::process::process`, the same flags), score it against its truth.
use super::suite::{Condition, Suite, PAPER_LIKE_CSV};
use crate::app::process::process;
use crate::app::trace::write_trace;
use crate::cli::process::ProcessArgs;
use aim_audio::npy::read_npy_f32;
use aim_dsp::geometry::Window;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Pixels above this (of the peak) outside the target count as artefacts (the paper's Figure 24).
pub const ARTIFACT_LEVEL: f64 = 0.1;

/// What one trace gave. Missing figures are None (a shape has no point widths, and so on).
#[derive(Debug, Clone, Serialize, Default)]
pub struct Row {
    pub group: String,
    pub condition: String,
    pub config: String,
    pub seed: u64,
    pub similarity: Option<f64>,
    pub height_error: Option<f64>,
    pub width_error: Option<f64>,
    pub ratio_error: Option<f64>,
    pub artifact_pct: Option<f64>,
    pub width_x_m: Option<f64>,
    pub width_y_m: Option<f64>,
    pub peak_error_m: Option<f64>,
    pub pslr_db: Option<f64>,
    pub islr_y_db: Option<f64>,
    /// Correlation of the autofocus motion estimate with the received-signal truth (jitter scenes).
    pub motion_corr: Option<f64>,
    /// The denoise method that ran and the floor it measured, relative to the image's peak.
    pub denoise_method: Option<String>,
    pub denoise_floor: Option<f64>,
    /// `timings_ms` of the report: stage -> ms, plus total.
    pub timings_ms: BTreeMap<String, f64>,
    /// Why the trace failed, if it did.
    pub error: Option<String>,
    /// Why the condition was not run ("skipped: not installed (...)"): not a failure.
    pub skipped: Option<String>,
    /// The image (.npy) and the truth mask (.truth.npy), for the montage.
    #[serde(skip)]
    pub npy: Option<PathBuf>,
    #[serde(skip)]
    pub mask: Option<(PathBuf, Window)>,
}

/// Writes the response CSV a condition names into `dir`; returns its path.
pub fn materialise_response(name: &str, dir: &Path) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let out = dir.join(format!(
        "{}.csv",
        Path::new(name)
            .file_stem()
            .map_or("response".into(), |s| s.to_string_lossy())
    ));
    let text = match name {
        "paper_like" => PAPER_LIKE_CSV.to_string(),
        "s4" | "s5" | "nexus6p" => {
            use clap::Parser;
            #[derive(clap::Parser)]
            struct Wrap {
                #[command(flatten)]
                a: crate::cli::calibrate::ResponseArgs,
            }
            let rec = format!("fixtures/phones/{name}_mic_onhand.wav");
            let w = Wrap::try_parse_from([
                "r",
                "--played",
                "fixtures/phones/played_sweep.wav",
                "--recorded",
                &rec,
            ])
            .map_err(|e| e.to_string())?;
            let (r, _) = crate::app::response::estimate(&w.a).map_err(|e| {
                format!("response '{name}' (run aim eval from the repository): {e}")
            })?;
            r.to_csv()
        }
        path => std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?,
    };
    // Staged, flushed to disk and renamed, as every other output (crate::app::outputs).
    super::write_atomic(&out, text.as_bytes())?;
    Ok(out)
}

/// The file stem of a trace: condition and seed, filesystem-safe.
pub fn stem(c: &Condition, seed: u64) -> String {
    let s: String = c
        .name
        .chars()
        .map(|ch| {
            if ch.is_ascii_alphanumeric() {
                ch.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    format!("{s}_s{seed}")
}

/// Simulates the condition at `seed` into `dir`; returns the trace path.
pub fn simulate(
    suite: &Suite,
    c: &Condition,
    seed: u64,
    dir: &Path,
    responses: &BTreeMap<String, PathBuf>,
) -> Result<PathBuf, String> {
    let mut scene = suite.scene(c, seed)?;
    if let Some(r) = &c.response {
        let p = responses.get(r).ok_or("response not prepared")?;
        scene.response = aim_sim::response_fx::ResponseSpec {
            csv: Some(p.display().to_string()),
            ..Default::default()
        };
    }
    let trace = dir.join(format!("{}.wav", stem(c, seed)));
    write_trace(&scene, &trace, false)?;
    Ok(trace)
}

/// Images `trace` with the condition's flags and `extra` (a configuration), scores it.
pub fn image_and_score(
    suite: &Suite,
    c: &Condition,
    seed: u64,
    trace: &Path,
    config: (&str, &[String]),
    responses: &BTreeMap<String, PathBuf>,
    out_dir: &Path,
) -> Row {
    let mut row = Row {
        group: c.group.clone(),
        condition: c.name.clone(),
        config: config.0.to_string(),
        seed,
        ..Default::default()
    };
    if let Err(e) = image_into(
        &mut row, suite, c, seed, trace, config.1, responses, out_dir,
    ) {
        row.error = Some(e);
    }
    row
}

#[allow(clippy::too_many_arguments)]
fn image_into(
    row: &mut Row,
    suite: &Suite,
    c: &Condition,
    seed: u64,
    trace: &Path,
    extra: &[String],
    responses: &BTreeMap<String, PathBuf>,
    out_dir: &Path,
) -> Result<(), String> {
    use clap::Parser;
    #[derive(clap::Parser)]
    struct Wrap {
        #[command(flatten)]
        a: ProcessArgs,
    }
    let tag: String = row
        .config
        .chars()
        .map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '_' })
        .collect();
    let base = out_dir.join(format!("{}_{tag}", stem(c, seed)));
    let npy = base.with_extension("npy");
    let direct = trace.with_extension("direct.wav");
    let mut argv: Vec<String> = vec!["process".into(), trace.display().to_string()];
    argv.extend(["--npy".into(), npy.display().to_string(), "--quiet".into()]);
    if let Some(r) = &c.response {
        argv.push("--response".into());
        argv.push(
            responses
                .get(r)
                .ok_or("response not prepared")?
                .display()
                .to_string(),
        );
    }
    for f in c.process.iter().chain(extra) {
        argv.push(f.replace("{direct}", &direct.display().to_string()));
    }
    let args = Wrap::try_parse_from(&argv)
        .map_err(|e| {
            format!(
                "condition '{}': bad process flags: {}",
                c.name,
                e.to_string().lines().next().unwrap_or("")
            )
        })?
        .a;
    let rep = process(&args)?.report;
    let f = |k: &str| rep["truth"][k].as_f64();
    row.similarity = f("similarity");
    row.height_error = f("height_error");
    row.width_error = f("width_error");
    row.ratio_error = f("ratio_error");
    row.width_x_m = f("width_x_m");
    row.width_y_m = f("width_y_m");
    row.peak_error_m = f("peak_error_m");
    row.pslr_db = f("pslr_db");
    row.islr_y_db = f("islr_y_db");
    row.denoise_method = rep["denoise"]["method"].as_str().map(String::from);
    row.denoise_floor = rep["denoise"]["floor_rel"].as_f64();
    if let Some(t) = rep["timings_ms"].as_object() {
        for (k, v) in t {
            row.timings_ms.insert(k.clone(), v.as_f64().unwrap_or(0.0));
        }
    }
    let img_win = Window {
        x_m: [
            rep["image"]["x_m"][0].as_f64().unwrap_or(0.0),
            rep["image"]["x_m"][1].as_f64().unwrap_or(0.0),
        ],
        y_m: [
            rep["image"]["y_m"][0].as_f64().unwrap_or(0.0),
            rep["image"]["y_m"][1].as_f64().unwrap_or(0.0),
        ],
        rows: rep["image"]["rows"].as_u64().unwrap_or(0) as usize,
        cols: rep["image"]["cols"].as_u64().unwrap_or(0) as usize,
    };
    let side = aim_audio::Sidecar::load_for(trace).map_err(|e| e.to_string())?;
    let truth = side.and_then(|s| s.truth);
    if let Some(t) = &truth {
        if let (Some(m), Some(w)) = (&t.mask_npy, t.window) {
            let mp = trace.parent().unwrap_or(Path::new(".")).join(m);
            row.artifact_pct = Some(artifact_pct(&npy, &img_win, &mp, &w)?);
            row.mask = Some((mp, w));
        }
    }
    row.npy = Some(npy);
    // The jitter scenes: how well the autofocus estimate follows the true motion error.
    let scene = suite.scene(c, seed)?;
    if scene.motion.jitter.is_some() {
        if let Some(est) = rep["autofocus"]["motion_m"].as_array() {
            let est: Vec<f64> = est.iter().filter_map(|v| v.as_f64()).collect();
            let sim = aim_sim::simulate(&scene)?;
            let truth = aim_sim::truth::received_range_error(&scene, &sim)?;
            row.motion_corr = correlation(&est, &truth);
        }
    }
    Ok(())
}

/// Pearson correlation, None when either side is constant or the lengths differ.
pub fn correlation(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// Whether the mask (over `mw`) is set at (x, y) (nearest cell; outside the mask window: no).
pub fn mask_at(mask: &[f32], mw: &Window, x: f64, y: f64) -> bool {
    let c = ((x - mw.x_m[0]) / mw.dx()).round();
    let r = ((y - mw.y_m[0]) / mw.dy()).round();
    if c < 0.0 || r < 0.0 || c as usize >= mw.cols || r as usize >= mw.rows {
        return false;
    }
    mask[r as usize * mw.cols + c as usize] > 0.5
}

/// Percentage of image pixels above [`ARTIFACT_LEVEL`] of the peak that lie outside the target.
fn artifact_pct(npy: &Path, iw: &Window, mask: &Path, mw: &Window) -> Result<f64, String> {
    let (r, c, img) = read_npy_f32(npy).map_err(|e| e.to_string())?;
    let (mr, mc, m) = read_npy_f32(mask).map_err(|e| e.to_string())?;
    if r != iw.rows || c != iw.cols || mr != mw.rows || mc != mw.cols || img.is_empty() {
        return Err("image or mask has an unexpected size".into());
    }
    let peak = img.iter().fold(0.0f32, |a, v| a.max(*v)) as f64;
    let mut n = 0usize;
    for i in 0..r {
        for j in 0..c {
            if img[i * c + j] as f64 > ARTIFACT_LEVEL * peak && !mask_at(&m, mw, iw.x(j), iw.y(i)) {
                n += 1;
            }
        }
    }
    Ok(100.0 * n as f64 / (r * c) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlation_of_a_line_and_its_mirror() {
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [-2.0, -4.0, -6.0, -8.0];
        assert!((correlation(&a, &a).unwrap() - 1.0).abs() < 1e-12);
        assert!((correlation(&a, &b).unwrap() + 1.0).abs() < 1e-12);
        assert!(correlation(&a, &[1.0, 1.0, 1.0, 1.0]).is_none());
    }
}
