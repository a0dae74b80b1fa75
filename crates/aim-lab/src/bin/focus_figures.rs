//! The focus issue's figures: a point and the Figure 18 bar through the paper-like response, with
//! and without focus and with a flat response for reference; the five shapes and the bar
//! (similarity, noise floor outside the target); the focus stage's time; and a picture of the bar.
//! Usage: cargo run --release -p aim-lab --bin focus_figures [-- --png docs/img] [--no-shapes]
//! (`--no-shapes` skips the slow shapes table.) Rows marked "2-D kernel" use `KernelMode::TwoD` (aim-dsp's `experimental` feature).
use aim_dsp::experimental::{KernelMode, Restore};
use aim_dsp::focus::{FocusConfig, FocusMethod};
use aim_dsp::image::Image;
use aim_dsp::metrics::islr_cell_db;
use aim_dsp::metrics::{outside_fraction, point_score, shape_score};
use aim_dsp::pipeline::{run, Config, Output};
use aim_dsp::response::{Parametric, Response};
use std::path::Path;

fn scene(name: &str) -> aim_sim::Simulated {
    let root = Path::new(aim_lab::ROOT).join("fixtures/scenes");
    let text = std::fs::read_to_string(root.join(format!("{name}.toml"))).unwrap();
    aim_sim::simulate(&aim_sim::parse_scene(&text).unwrap()).unwrap()
}

/// The configurations compared: (label, looks, focus).
#[derive(Clone, Copy)]
enum Mode {
    Plain(usize),
    Focus(Restore, bool, usize),
    Focus2d(Restore),
    Equalise(usize),
}

fn config(sim: &aim_sim::Simulated, mode: Mode, resp: &Response) -> Config {
    let mut cfg = Config::new(sim.acq.clone());
    cfg.cancel.method = None;
    cfg.autofocus = None;
    let (looks, focus) = match mode {
        Mode::Plain(l) => (l, None),
        Mode::Focus(restore, per_look, l) => {
            let mut f = FocusConfig::new(resp.clone());
            f.research_mut().restore = restore;
            f.research_mut().per_look = per_look;
            (l, Some(f))
        }
        Mode::Equalise(l) => {
            let mut f = FocusConfig::new(resp.clone());
            f.method = FocusMethod::Equalise;
            (l, Some(f))
        }
        Mode::Focus2d(restore) => {
            let mut f = FocusConfig::new(resp.clone());
            f.research_mut().restore = restore;
            f.research_mut().kernel = KernelMode::TwoD;
            (1, Some(f))
        }
    };
    cfg.looks = aim_dsp::pipeline::LooksConfig::new(looks, looks);
    cfg.focus = focus;
    cfg
}

fn focus_ms(out: &Output) -> f64 {
    out.report
        .timings_ms
        .iter()
        .find(|(k, _)| k == "focus")
        .map_or(0.0, |v| v.1)
}

/// ISLR "beyond one range cell" along y of a point: the column through the peak.
fn point_islr_cell(im: &Image, cell_m: f64) -> f64 {
    let w = &im.window;
    let (r, c) = im.argmax();
    let col: Vec<f64> = (0..w.rows).map(|i| im.at(i, c)).collect();
    islr_cell_db(&col, r, cell_m / w.dy())
}

/// Bar sidelobe ratio along y: per-row energy summed over the bar's columns (|x| < 8 cm); energy
/// farther than one range cell from the bar's near or far edge over the energy within.
fn bar_islr(im: &Image, y0: f64, half_depth: f64, cell_m: f64) -> f64 {
    let w = &im.window;
    let (mut inside, mut outside) = (0.0, 0.0);
    for r in 0..w.rows {
        let e: f64 = (0..w.cols)
            .filter(|&c| w.x(c).abs() < 0.08)
            .map(|c| im.at(r, c).powi(2))
            .sum();
        if (w.y(r) - y0).abs() <= half_depth + cell_m {
            inside += e;
        } else {
            outside += e;
        }
    }
    10.0 * (outside / inside).log10()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let png_dir = args
        .iter()
        .position(|a| a == "--png")
        .and_then(|i| args.get(i + 1).cloned());
    let resp = Parametric::default()
        .to_response(0.0, 30_000.0, 10.0)
        .unwrap();
    let cell = 343.0 / (2.0 * 12_000.0);
    let beam = Mode::Focus(Restore::Beam, false, 1);
    let sparse = Mode::Focus(Restore::Sparse, false, 1);

    println!("## Point at (3, 42) cm, single look (looks 1x1), 161 x 101 pixels of 2.5 mm");
    println!("| case | -3 dB width y | ISLR y, point_score (first minima) | ISLR y, beyond one range cell (1.43 cm) | focus ms | iterations (most in a column) | column iterations (sum) |");
    println!("|---|---|---|---|---|---|---|");
    let flat = scene("point");
    let pr = scene("point_response");
    for (label, sim, mode) in [
        ("flat response, no focus", &flat, Mode::Plain(1)),
        ("paper-like, no focus", &pr, Mode::Plain(1)),
        ("paper-like, focus (beam)", &pr, beam),
        ("paper-like, focus (sparse X)", &pr, sparse),
        ("flat response, focus (beam)", &flat, beam),
        ("paper-like, equalise", &pr, Mode::Equalise(1)),
        (
            "paper-like, focus 2-D kernel (beam)",
            &pr,
            Mode::Focus2d(Restore::Beam),
        ),
        (
            "paper-like, focus 2-D kernel (sparse X)",
            &pr,
            Mode::Focus2d(Restore::Sparse),
        ),
    ] {
        let r = if !matches!(mode, Mode::Plain(..)) && std::ptr::eq(sim, &flat) {
            Response::flat()
        } else {
            resp.clone()
        };
        let out = run(&sim.samples, &config(sim, mode, &r)).unwrap();
        let p = point_score(&out.image);
        println!(
            "| {label} | {:.2} cm | {:.1} dB | {:.1} dB | {:.0} | {} | {} |",
            p.width_y_m * 100.0,
            p.islr_y_db,
            point_islr_cell(&out.image, cell),
            focus_ms(&out),
            out.report.focus.as_ref().map_or(0, |f| f.iterations),
            out.report.focus.as_ref().map_or(0, |f| f.column_iterations)
        );
    }

    println!("\n## Figure 18 bar (20 x 2 cm at 0.40 m), single look: sidelobe ratio along y");
    println!("| case | bar ISLR y (beyond one cell of its edges) | similarity | outside > 0.1 |");
    println!("|---|---|---|---|");
    let bar = scene("bar_response");
    let mut pics = Vec::new();
    for (label, mode) in [
        ("no focus", Mode::Plain(1)),
        ("focus (beam)", beam),
        ("focus (sparse X)", sparse),
        ("equalise", Mode::Equalise(1)),
        ("equalise, 3x3 looks", Mode::Equalise(3)),
        ("no focus, 3x3 looks", Mode::Plain(3)),
        ("focus 2-D kernel (beam)", Mode::Focus2d(Restore::Beam)),
        (
            "focus 2-D kernel (sparse X)",
            Mode::Focus2d(Restore::Sparse),
        ),
    ] {
        let out = run(&bar.samples, &config(&bar, mode, &resp)).unwrap();
        let mask = bar.mask.as_ref().unwrap();
        let s = shape_score(&out.image, mask, &bar.mask_window, 0.3);
        println!(
            "| {label} | {:.1} dB | {:.2} | {:.3} |",
            bar_islr(&out.image, 0.40, 0.01, cell),
            s.similarity,
            outside_fraction(&out.image, mask, &bar.mask_window, 0.1)
        );
        pics.push(out.image);
    }
    if let Some(dir) = &png_dir {
        let path = Path::new(dir).join("focus-bar.png");
        write_side_by_side(&path, &pics[..2]);
        println!("\nwrote {}", path.display());
    }
    if args.iter().any(|a| a == "--no-shapes") {
        return;
    }

    println!("\n## Shapes through the paper-like response (seed 1): similarity / share of pixels > 0.1 outside the target / focus ms");
    println!("| shape | no focus 3x3 | no focus 1 | focus full band (beam) | focus per look 3x3 (beam) | focus full band (sparse) | equalise 3x3 |");
    println!("|---|---|---|---|---|---|---|");
    let modes = [
        Mode::Plain(3),
        Mode::Plain(1),
        beam,
        Mode::Focus(Restore::Beam, true, 3),
        sparse,
        Mode::Equalise(3),
    ];
    let mut sums = vec![[0.0; 3]; modes.len()];
    let names = [
        "bar",
        "rectangle",
        "triangle",
        "diamond",
        "circle",
        "hollow_rectangle",
    ];
    for name in names {
        let sim = scene(&format!("{name}_response"));
        let mask = sim.mask.as_ref().unwrap();
        let mut cells = Vec::new();
        for (i, &mode) in modes.iter().enumerate() {
            let out = run(&sim.samples, &config(&sim, mode, &resp)).unwrap();
            let s = shape_score(&out.image, mask, &sim.mask_window, 0.3).similarity;
            let o = outside_fraction(&out.image, mask, &sim.mask_window, 0.1);
            let ms = focus_ms(&out);
            sums[i][0] += s;
            sums[i][1] += o;
            sums[i][2] += ms;
            cells.push(format!("{s:.2} / {o:.3} / {ms:.0}"));
        }
        println!("| {name} | {} |", cells.join(" | "));
    }
    let n = names.len() as f64;
    let mean: Vec<String> = sums
        .iter()
        .map(|v| format!("{:.2} / {:.3} / {:.0}", v[0] / n, v[1] / n, v[2] / n))
        .collect();
    println!("| mean | {} |", mean.join(" | "));
}

/// Grayscale PNG of images side by side (white gap), each normalised to max 1, 3x upscaled.
fn write_side_by_side(path: &Path, ims: &[Image]) {
    let w = ims[0].window;
    let (s, gap) = (3u32, 12u32);
    let (cw, ch) = (w.cols as u32 * s, w.rows as u32 * s);
    let total = cw * ims.len() as u32 + gap * (ims.len() as u32 - 1);
    let mut img = image::GrayImage::from_pixel(total, ch, image::Luma([255]));
    for (k, im) in ims.iter().enumerate() {
        let x0 = k as u32 * (cw + gap);
        for py in 0..ch {
            for px in 0..cw {
                // Row 0 is the nearest range: draw far at the top, as the paper does.
                let r = w.rows - 1 - (py / s) as usize;
                let v = im.at(r, (px / s) as usize).clamp(0.0, 1.0);
                img.put_pixel(x0 + px, py, image::Luma([(v * 255.0).round() as u8]));
            }
        }
    }
    img.save(path).unwrap();
}
