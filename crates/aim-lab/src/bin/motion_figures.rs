//! Measures autofocus on simulated hand jitter (issue 4): phase error of MPGA / MPGA without
//! quantisation compensation / PGA / MPGA on the exact dechirp; image correlation and peak with and
//! without autofocus; shape similarity; the paper's Figure 17 as PNGs in docs/img/.
//!
//! `cargo run --release -p aim-lab --bin motion_figures -- [traces] [part]` (parts: phase, points,
//! shapes, fig17; all by default). Diagnostics of the phase part (docs/motion.md): AIM_JITTER_SD,
//! AIM_MPGA_BANDS, AIM_MPGA_SLOPE=1, AIM_MPGA_SV=b, AIM_REFINE_ROUNDS, AIM_PHASE_QUADRATIC=1, AIM_PHASE_SV_CENTRE=1, AIM_TRUTH=echo|yz|signal; AIM_SURFACE=array
//! for the paper's array reflectors in place of rough surfaces.
use aim_dsp::autofocus::{AutofocusMethod, AutofocusOptions};
use aim_dsp::dechirp::{dechirp_with, DechirpMode};
use aim_dsp::fft::Fft;
use aim_dsp::image::Image;
use aim_dsp::metrics::{correlation, point_score, shape_score};
use aim_dsp::pipeline::{run, Config};
use aim_lab::autofocus_refined;
use aim_sim::motion::{detrend_order, range_error, JitterSpec};
use aim_sim::{parse_scene, simulate, Scene};
use std::f64::consts::PI;

fn scene(name: &str) -> Scene {
    let p = format!("{}/fixtures/scenes/{name}.toml", aim_lab::ROOT);
    let mut sc = parse_scene(&std::fs::read_to_string(&p).expect("fixture")).expect("scene");
    // AIM_SURFACE=array images the paper's homogeneous array reflectors instead of rough surfaces.
    if let Ok(v) = std::env::var("AIM_SURFACE") {
        sc.shapes
            .iter_mut()
            .for_each(|s| s.surface = Some(v.clone()));
    }
    sc
}

/// A diagnostic switch: the environment variable `name` parsed as a count.
fn env_usize(name: &str) -> Option<usize> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

/// Whether the environment variable `name` is `value`.
fn env_is(name: &str, value: &str) -> bool {
    std::env::var(name).is_ok_and(|v| v == value)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Residual phase at 16 kHz per chirp of one variant, constant and linear removed.
fn residual(sc: &Scene, mode: DechirpMode, method: AutofocusMethod, quant: bool) -> Vec<f64> {
    let sim = simulate(sc).expect("sim");
    let acq = &sim.acq;
    let cfg = Config::new(acq.clone());
    let mut fft = Fft::new();
    let pos = acq.nominal_positions();
    let start = acq.start_s.unwrap_or(0.2);
    let mut ifm =
        dechirp_with(&sim.samples, acq, start, &pos, &cfg.window, mode, &mut fft).expect("dechirp");
    let q_present = ifm.quantisation_s();
    let mut opts = AutofocusOptions {
        quantisation: quant,
        ..AutofocusOptions::new(method)
    };
    // AIM_MPGA_BANDS=3 measures Theorem 1 summed over azimuth sub-bands (not the default).
    if let Some(b) = env_usize("AIM_MPGA_BANDS") {
        opts.bands = b;
    }
    // AIM_MPGA_SLOPE=1 reads the sub-bands' line in range rate at the scene centre.
    opts.fit_slope = env_is("AIM_MPGA_SLOPE", "1");
    // AIM_MPGA_SV=b adds the space-variant stage with b sub-bands.
    if let Some(b) = env_usize("AIM_MPGA_SV") {
        opts.space_variant_bands = b;
    }
    // AIM_REFINE_ROUNDS=n sets the re-projection rounds after Theorem 1 (0 = the paper's MPGA).
    let refine_rounds = env_usize("AIM_REFINE_ROUNDS").unwrap_or(0);
    let mut rep =
        autofocus_refined(&mut ifm, acq, &cfg.window, &opts, refine_rounds, &mut fft).expect("af");
    // AIM_PHASE_SV_CENTRE=1 adds the space-variant stage's correction at the scene centre (rho =
    // 0: the middle of 3 strips) to MPGA's estimate, the total correction a scatterer there got.
    if env_is("AIM_PHASE_SV_CENTRE", "1") && rep.space_variant_m.len() == 3 {
        let mid = rep.space_variant_m[1].clone();
        rep.motion_m.iter_mut().zip(&mid).for_each(|(m, v)| *m += v);
    }
    let truth = truth_of(sc, &sim);
    let f = 16_000.0;
    let k = 4.0 * PI * f / acq.sound_speed;
    let mut r: Vec<f64> = (0..acq.n_chirps)
        .map(|n| {
            let removed = if rep.quantisation_phase_rad.is_empty() {
                0.0
            } else {
                rep.quantisation_phase_rad[n] * f / acq.chirp.centre()
            };
            k * (rep.motion_m[n] - truth[n]) + 2.0 * PI * f * q_present[n] - removed
        })
        .collect();
    detrend_residual(&mut r);
    r
}

/// Constant and linear terms off the residual (the metric); with AIM_PHASE_QUADRATIC=1
/// the second-order term too, which MPGA removes from its estimate by design (Theorem 1's R_s), so
/// that the truth's own second-order part is not counted against it.
fn detrend_residual(r: &mut [f64]) {
    detrend_order(r, env_is("AIM_PHASE_QUADRATIC", "1"));
}

/// The true range error per chirp, m: by default the two-way path change to the scene centre over
/// two (`range_error`); with AIM_TRUTH=echo the echo-energy-weighted mean of every scatterer's own
/// path change as that chirp sees them (what one range correction per chirp can match when the
/// along-track jitter moves scatterers at different x by different amounts).
fn truth_of(sc: &Scene, sim: &aim_sim::Simulated) -> Vec<f64> {
    if env_is("AIM_TRUTH", "signal") {
        return aim_sim::truth::received_range_error(sc, sim).expect("truth");
    }
    if env_is("AIM_TRUTH", "echo") {
        let acq = &sim.acq;
        let off = acq.mic_offset_m;
        let d = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        let mut e: Vec<f64> = sim
            .positions
            .iter()
            .enumerate()
            .map(|(n, &p)| {
                let nom = [acq.nominal_x(n), 0.0, 0.0];
                let (mut num, mut den) = (0.0, 0.0);
                for s in &sim.scatterers {
                    let q = [s[0], s[1], 0.0];
                    let path = |p: [f64; 3]| {
                        let (a, b) = (d(p, q), d([p[0] + off[0], p[1] + off[1], p[2]], q));
                        (a + b, s[2] / (a * b))
                    };
                    let (pt, amp) = path(p);
                    let (pn, _) = path(nom);
                    num += amp * amp * 0.5 * (pt - pn);
                    den += amp * amp;
                }
                num / den
            })
            .collect();
        aim_sim::motion::detrend(&mut e);
        e
    } else if env_is("AIM_TRUTH", "yz") {
        // The cross-track (y, z) deviation alone, the along-track error left out.
        let p: Vec<[f64; 3]> = sim
            .positions
            .iter()
            .enumerate()
            .map(|(n, p)| [sim.acq.nominal_x(n), p[1], p[2]])
            .collect();
        range_error(&p, &sim.acq)
    } else {
        range_error(&sim.positions, &sim.acq)
    }
}

fn jittered(name: &str, seed: u64) -> Scene {
    let mut sc = scene(name);
    sc.seed = seed;
    let mut j = JitterSpec::default();
    // AIM_JITTER_SD="x,y,z" (m) overrides the paper's jitter, to see which axis costs what.
    if let Ok(v) = std::env::var("AIM_JITTER_SD") {
        let p: Vec<f64> = v.split(',').filter_map(|t| t.trim().parse().ok()).collect();
        if p.len() == 3 {
            j.sd_m = [p[0], p[1], p[2]];
        }
    }
    sc.motion.jitter = Some(j);
    sc
}

fn phase_part(traces: u64) {
    println!(
        "## median |phase error| at 16 kHz over {traces} traces x (rectangle, triangle, diamond)"
    );
    let variants: [(&str, DechirpMode, AutofocusMethod, bool); 5] = [
        (
            "MPGA (paper dechirp + quantisation table)",
            DechirpMode::Paper,
            AutofocusMethod::Mpga,
            true,
        ),
        (
            "MPGA w/o quantisation compensation",
            DechirpMode::Paper,
            AutofocusMethod::Mpga,
            false,
        ),
        (
            "PGA (exact dechirp)",
            DechirpMode::Exact,
            AutofocusMethod::Pga,
            true,
        ),
        (
            "MPGA on the exact dechirp",
            DechirpMode::Exact,
            AutofocusMethod::Mpga,
            true,
        ),
        (
            "no autofocus (paper dechirp: motion + quantisation)",
            DechirpMode::Paper,
            AutofocusMethod::Mpga,
            false,
        ),
    ];
    for (i, (label, mode, method, quant)) in variants.iter().enumerate() {
        let mut all = Vec::new();
        for shape in ["rectangle", "triangle", "diamond"] {
            for seed in 1..=traces {
                let sc = jittered(shape, seed);
                if i == 4 {
                    // The error with nothing removed: truth motion + quantisation.
                    let sim = simulate(&sc).unwrap();
                    let acq = &sim.acq;
                    let k = 4.0 * PI * 16_000.0 / acq.sound_speed;
                    let mut fft = Fft::new();
                    let cfg = Config::new(acq.clone());
                    let ifm = dechirp_with(
                        &sim.samples,
                        acq,
                        acq.start_s.unwrap(),
                        &acq.nominal_positions(),
                        &cfg.window,
                        *mode,
                        &mut fft,
                    )
                    .unwrap();
                    let q = ifm.quantisation_s();
                    let t = truth_of(&sc, &sim);
                    let mut r: Vec<f64> = (0..acq.n_chirps)
                        .map(|n| -k * t[n] + 2.0 * PI * 16_000.0 * q[n])
                        .collect();
                    detrend_residual(&mut r);
                    all.extend(r.iter().map(|v| v.abs()));
                } else {
                    all.extend(
                        residual(&sc, *mode, *method, *quant)
                            .iter()
                            .map(|v| v.abs()),
                    );
                }
            }
        }
        println!("{label:55} {:.3} rad", median(&mut all));
    }
}

fn image_of(sc: &Scene, autofocus: Option<AutofocusMethod>) -> (Image, f64) {
    let sim = simulate(sc).expect("sim");
    let mut cfg = Config::new(sim.acq.clone());
    cfg.cancel.method = None;
    cfg.set_autofocus(autofocus);
    if let Some(b) = env_usize("AIM_MPGA_BANDS") {
        if let Some(o) = cfg.autofocus.as_mut() {
            o.bands = b;
        }
    }
    if let Some(b) = env_usize("AIM_MPGA_SV") {
        if let Some(o) = cfg.autofocus.as_mut() {
            o.space_variant_bands = b;
        }
    }
    cfg.complex = true;
    let out = run(&sim.samples, &cfg).expect("run");
    let peak = out
        .complex
        .expect("asked for")
        .data
        .iter()
        .map(|v| v.norm())
        .fold(0.0, f64::max);
    (out.image, peak)
}

fn points_part(traces: u64) {
    println!("## three points with the paper's jitter: correlation with the ideal image, peak / ideal peak (MPGA with its space-variant stage unless AIM_MPGA_SV=0)");
    for (label, af) in [
        ("MPGA", Some(AutofocusMethod::Mpga)),
        ("PGA", Some(AutofocusMethod::Pga)),
        ("none", None),
    ] {
        let (mut cs, mut ps) = (Vec::new(), Vec::new());
        for seed in 1..=traces {
            let mut ideal = scene("three_points");
            ideal.seed = seed;
            let (im0, p0) = image_of(&ideal, af);
            let (im1, p1) = image_of(&jittered("three_points", seed), af);
            cs.push(correlation(&im0.data, &im1.data));
            ps.push(p1 / p0);
        }
        println!(
            "{label:6} correlation median {:.3} (min {:.3}), peak median {:.3}",
            median(&mut cs.clone()),
            cs.iter().cloned().fold(1.0, f64::min),
            median(&mut ps)
        );
    }
}

fn shapes_part(traces: u64) {
    println!("## five shapes, similarity (median over seeds): ideal / jitter+MPGA / jitter+none (MPGA with its space-variant stage unless AIM_MPGA_SV=0)");
    for shape in [
        "rectangle",
        "triangle",
        "diamond",
        "circle",
        "hollow_rectangle",
    ] {
        let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 1..=traces {
            let mut ideal = scene(shape);
            ideal.seed = seed;
            let sim = simulate(&ideal).unwrap();
            let mask = sim.mask.clone().unwrap();
            let score = |im: &Image| shape_score(im, &mask, &sim.mask_window, 0.3).similarity;
            a.push(score(&image_of(&ideal, Some(AutofocusMethod::Mpga)).0));
            let j = jittered(shape, seed);
            b.push(score(&image_of(&j, Some(AutofocusMethod::Mpga)).0));
            c.push(score(&image_of(&j, None).0));
        }
        println!(
            "{shape:17} {:.3} / {:.3} / {:.3}",
            median(&mut a),
            median(&mut b),
            median(&mut c)
        );
    }
}

fn write_png(path: &str, im: &Image) {
    let w = im.window;
    let top = im.data.iter().cloned().fold(0.0, f64::max).max(1e-300);
    let mut buf = image::GrayImage::new(w.cols as u32, w.rows as u32);
    for r in 0..w.rows {
        for c in 0..w.cols {
            // Far at the top, as one looks at a scene in front.
            let v = (im.data[r * w.cols + c] / top * 255.0)
                .round()
                .clamp(0.0, 255.0) as u8;
            buf.put_pixel(c as u32, (w.rows - 1 - r) as u32, image::Luma([v]));
        }
    }
    buf.save(path).expect("png");
}

fn fig17_part() {
    println!("## Figure 17: a point against injected phase error (no autofocus)");
    let base = scene("point");
    let probe = |sd_y: f64| {
        let mut sc = base.clone();
        sc.motion.jitter = Some(JitterSpec {
            sd_m: [0.0, sd_y, 0.0],
            smooth_chirps: 2.0,
        });
        let sim = simulate(&sc).unwrap();
        let k = 4.0 * PI * 16_000.0 / sim.acq.sound_speed;
        let e = range_error(&sim.positions, &sim.acq);
        (
            sc,
            e.iter().map(|v| (k * v).abs()).sum::<f64>() / e.len() as f64,
        )
    };
    let (_, unit) = probe(1e-3);
    for target in [0.0, 0.2, 0.4, 0.8] {
        let (sc, mean) = probe(1e-3 * target / unit);
        let (im, peak) = image_of(&sc, None);
        let ps = point_score(&im);
        let (_, p0) = image_of(&base, None);
        let path = format!("{}/docs/img/fig17-phase-{:.1}.png", aim_lab::ROOT, target);
        write_png(&path, &im);
        println!("mean {mean:.2} rad: peak {:.3} of ideal, width x {:.2} cm, y {:.2} cm, PSLR {:.1} dB -> {path}", peak / p0, ps.width_x_m * 100.0, ps.width_y_m * 100.0, ps.pslr_db);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let traces: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let part = args.get(2).map(|s| s.as_str()).unwrap_or("all");
    if part == "all" || part == "phase" {
        phase_part(traces);
    }
    if part == "all" || part == "points" {
        points_part(traces);
    }
    if part == "all" || part == "shapes" {
        shapes_part(traces.min(10));
    }
    if part == "all" || part == "fig17" {
        fig17_part();
    }
}
