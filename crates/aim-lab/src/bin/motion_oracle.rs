//! Oracle experiment for issue 4's shape bar (docs/motion.md, "Oracle: known positions"): the five
//! shapes with the paper's jitter, imaged with MPGA as now, with the true per-chirp positions, and
//! with only the true x positions (y left to MPGA). Every image here goes through the same chain as
//! `pipeline::run` with cancellation off (exact dechirp, 3 x 3 looks at 50 % overlap, range gain),
//! with the dechirp reference and the former both on the positions named by the variant.
//!
//! `cargo run --release -p aim-lab --bin motion_oracle -- [traces]` (default 3) for the similarity
//! table; `-- [traces] estimate` for what MPGA finds where nothing is left to find; `-- [traces]
//! strips [strips] [rounds] [step]` for the exploratory strip refinement, `-- [traces] dx [rounds]
//! [step]` for the exploratory dx estimate from two image halves (AIM_DX_GAIN, AIM_DX_PHASE_ONLY);
//! neither is in the library.
use aim_dsp::autofocus::{autofocus_with, AutofocusMethod, AutofocusOptions};
use aim_dsp::autofocus::{correct, theorem1};
use aim_dsp::backprojection::{backproject, BpMode};
use aim_dsp::dechirp::{dechirp_with, DechirpMode};
use aim_dsp::fft::Fft;
use aim_dsp::geometry::{Acquisition, Window};
use aim_dsp::image::Image;
use aim_dsp::metrics::shape_score;
use aim_dsp::multilook::{combine, sub_apertures, sub_bands};
use aim_dsp::pipeline::Config;
use aim_dsp::rma::{rma, RmaOptions};
use aim_sim::motion::JitterSpec;
use aim_sim::{parse_scene, simulate, Scene, Simulated};

/// The paper's MPGA (no space-variant stage), which every figure of this example measures.
fn paper_mpga() -> AutofocusOptions {
    AutofocusOptions {
        space_variant_bands: 0,
        ..AutofocusOptions::new(AutofocusMethod::Mpga)
    }
}
/// The simulated recording exact-dechirped on `positions` over the window `w`.
fn dechirped(
    sim: &Simulated,
    positions: &[[f64; 2]],
    w: &Window,
    fft: &mut Fft,
) -> aim_dsp::dechirp::IfMatrix {
    let acq = &sim.acq;
    dechirp_with(
        &sim.samples,
        acq,
        acq.start_s.expect("start"),
        positions,
        w,
        DechirpMode::Exact,
        fft,
    )
    .expect("dechirp")
}

fn scene(name: &str) -> Scene {
    let p = format!("{}/fixtures/scenes/{name}.toml", aim_lab::ROOT);
    parse_scene(&std::fs::read_to_string(&p).expect("fixture")).expect("scene")
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Former {
    Rma,
    Bp,
}

#[derive(Clone, Copy, PartialEq)]
enum Af {
    None,
    /// The library's MPGA (quadratic in the chirp index removed from Theorem 1's E(n)).
    Mpga,
    /// MPGA with Theorem 1 summed over 3 azimuth sub-bands (`AutofocusOptions::bands`).
    MpgaBands,
    /// MPGA with the quadratic removed in the chirps' x positions instead of their index: the
    /// scene's own range history R_s is smooth in where the chirp was, not in when.
    MpgaX,
}

/// Least-squares polynomial of `order` in `x` (normalised to [-1, 1]), evaluated at `x`.
fn poly_in(y: &[f64], x: &[f64], order: usize) -> Vec<f64> {
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let t: Vec<f64> = x.iter().map(|v| 2.0 * (v - lo) / (hi - lo) - 1.0).collect();
    let p = order + 1;
    let mut a = vec![vec![0.0; p + 1]; p];
    for (ti, yi) in t.iter().zip(y) {
        let pw: Vec<f64> = (0..p).map(|j| ti.powi(j as i32)).collect();
        for r in 0..p {
            for c in 0..p {
                a[r][c] += pw[r] * pw[c];
            }
            a[r][p] += pw[r] * yi;
        }
    }
    for col in 0..p {
        for r in 0..p {
            if r != col {
                let f = a[r][col] / a[col][col];
                let pr = a[col].clone();
                for (v, q) in a[r].iter_mut().zip(&pr) {
                    *v -= f * q;
                }
            }
        }
    }
    t.iter()
        .map(|ti| (0..p).map(|j| a[j][p] / a[j][j] * ti.powi(j as i32)).sum())
        .collect()
}

/// MPGA's loop (6 rounds of Theorem 1, polynomial removed, correction) with the quadratic
/// removed in the positions `xs` rather than the chirp index.
fn mpga_x(ifm: &mut aim_dsp::dechirp::IfMatrix, xs: &[f64], c: f64) {
    for _ in 0..6 {
        let Some(e) = theorem1(ifm, c) else { return };
        let f = poly_in(&e, xs, 2);
        let r: Vec<f64> = e.iter().zip(&f).map(|(a, b)| a - b).collect();
        correct(ifm, &r, c);
    }
}

/// The pipeline's image (cancellation off) with the dechirp reference and the former on
/// `positions`; the range correction `pre` (m per chirp, `autofocus::correct`) after the dechirp when
/// given, then the autofocus `af`. RMA assumes the nominal grid.
fn image_on(
    sim: &Simulated,
    positions: &[[f64; 2]],
    pre: Option<&[f64]>,
    af: Af,
    former: Former,
) -> Image {
    let acq = &sim.acq;
    // 3 x 3 looks, as the module says (the library's default until issue 25).
    let mut cfg = Config::new(acq.clone());
    cfg.looks = aim_dsp::pipeline::LooksConfig::new(3, 3);
    let mut fft = Fft::new();
    let mut ifm = dechirped(sim, positions, &cfg.window, &mut fft);
    if let Some(r) = pre {
        correct(&mut ifm, r, acq.sound_speed);
    }
    match af {
        Af::None => {}
        Af::Mpga => {
            let opts = paper_mpga();
            autofocus_with(&mut ifm, acq, &cfg.window, &opts, &mut fft).expect("mpga");
        }
        Af::MpgaBands => {
            let opts = AutofocusOptions {
                bands: 3,
                ..paper_mpga()
            };
            autofocus_with(&mut ifm, acq, &cfg.window, &opts, &mut fft).expect("mpga");
        }
        Af::MpgaX => {
            let xs: Vec<f64> = positions.iter().map(|p| p[0]).collect();
            mpga_x(&mut ifm, &xs, acq.sound_speed);
        }
    }
    let spectra = ifm.to_spectra();
    let mut mags = Vec::new();
    for (n0, len) in sub_apertures(spectra.n_chirps, cfg.looks.sub_apertures, cfg.looks.overlap) {
        let sa = spectra.sub_aperture(n0, n0 + len);
        for sb in sub_bands(&sa, cfg.looks.sub_bands, cfg.looks.overlap) {
            let im = match former {
                Former::Rma => {
                    let sub = Acquisition {
                        n_chirps: len,
                        aperture_m: acq.spacing_m() * (len - 1) as f64,
                        ..acq.clone()
                    };
                    let x_offset_m = acq.nominal_x(n0) + 0.5 * sub.aperture_m;
                    let o = RmaOptions {
                        x_offset_m,
                        ..RmaOptions::default()
                    };
                    rma(&sb, &sub, &cfg.window, &o, &mut fft).expect("rma")
                }
                Former::Bp => backproject(
                    &sb,
                    &positions[n0..n0 + len],
                    acq.mic_offset_m,
                    acq.sound_speed,
                    &cfg.window,
                    BpMode::Oversampled(16),
                    &mut fft,
                )
                .expect("bp"),
            };
            mags.push(im.data.iter().map(|v| v.norm()).collect::<Vec<f64>>());
        }
    }
    looks_image(&mags, cfg.window, acq.range_m)
}

/// The pipeline's last steps on the looks' magnitudes: incoherent mean, range gain, max 1.
fn looks_image(mags: &[Vec<f64>], window: aim_dsp::geometry::Window, range_m: f64) -> Image {
    let mut image = Image {
        window,
        data: combine(mags),
    };
    aim_dsp::pipeline::apply_range_gain(&mut image, range_m);
    image.normalise();
    image
}

/// The simulator's true speaker positions in the image plane (z, 2 mm sd, changes the path by
/// z^2 / 2R ~ 5 um: left out).
fn true_xy(sim: &Simulated) -> Vec<[f64; 2]> {
    sim.positions.iter().map(|p| [p[0], p[1]]).collect()
}

/// The true range error of every chirp towards the scene centre with nothing removed, m: the one
/// range correction per chirp that is right at the scene centre (3-D path, z included).
fn true_range(sim: &Simulated) -> Vec<f64> {
    let acq = &sim.acq;
    let (c, off) = ([0.0, acq.range_m, 0.0], acq.mic_offset_m);
    let d = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let path = |p: [f64; 3]| d(p, c) + d([p[0] + off[0], p[1] + off[1], p[2]], c);
    sim.positions
        .iter()
        .enumerate()
        .map(|(n, &p)| 0.5 * (path(p) - path([acq.nominal_x(n), 0.0, 0.0])))
        .collect()
}

/// MPGA's estimate on data dechirped on `positions` (the true ones: nothing left to find but
/// the z jitter's ~5 um), as the median |phase| at 16 kHz, constant and linear removed, rad.
fn mpga_estimate_rad(sim: &Simulated, positions: &[[f64; 2]], bands: usize) -> Vec<f64> {
    let acq = &sim.acq;
    let cfg = Config::new(acq.clone());
    let mut fft = Fft::new();
    let mut ifm = dechirped(sim, positions, &cfg.window, &mut fft);
    let opts = AutofocusOptions {
        bands,
        ..paper_mpga()
    };
    let rep = autofocus_with(&mut ifm, acq, &cfg.window, &opts, &mut fft).expect("mpga");
    let k = 4.0 * std::f64::consts::PI * 16_000.0 / acq.sound_speed;
    rep.motion_m.iter().map(|v| (k * v).abs()).collect()
}

/// `-- N estimate`: what MPGA finds where there is nothing to find (dechirped on the true
/// positions), per shape, ideal trajectory against the jittered one.
fn estimate_part(traces: u64) {
    println!("## MPGA's estimate where nothing is left to find, median |phase| at 16 kHz, rad");
    println!("shape | ideal trajectory | jitter, dechirped on the true positions | the same two with 3 azimuth sub-bands");
    for shape in [
        "rectangle",
        "triangle",
        "diamond",
        "circle",
        "hollow_rectangle",
    ] {
        let (mut a, mut b, mut a3, mut b3) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for seed in 1..=traces {
            let mut ideal = scene(shape);
            ideal.seed = seed;
            let si = simulate(&ideal).expect("sim");
            let nom = si.acq.nominal_positions();
            a.extend(mpga_estimate_rad(&si, &nom, 1));
            a3.extend(mpga_estimate_rad(&si, &nom, 3));
            let mut jit = ideal.clone();
            jit.motion.jitter = Some(JitterSpec::default());
            let sj = simulate(&jit).expect("sim");
            b.extend(mpga_estimate_rad(&sj, &true_xy(&sj), 1));
            b3.extend(mpga_estimate_rad(&sj, &true_xy(&sj), 3));
        }
        println!(
            "{shape} | {:.3} | {:.3} | {:.3} | {:.3}",
            median(&mut a),
            median(&mut b),
            median(&mut a3),
            median(&mut b3)
        );
    }
}

/// The data of the part of the complex image `im` with x in `[x_range[0], x_range[1])`: the adjoint
/// of back-projection on `pos`, every `step`-th frequency, referenced like `ifm` (its `shift_s`),
/// with the part's energy and energy-centroid x, m.
fn strip_data(
    ifm: &aim_dsp::dechirp::IfMatrix,
    im: &aim_dsp::image::ComplexImage,
    pos: &[[f64; 2]],
    acq: &Acquisition,
    x_range: [f64; 2],
    step: usize,
) -> (aim_dsp::dechirp::IfMatrix, f64, f64) {
    let w = im.window;
    let c = acq.sound_speed;
    let nc = pos.len();
    let top = im.data.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let nf = ifm.spectra.n_freq.div_ceil(step);
    let (f0, df) = (ifm.spectra.f_start, ifm.spectra.df * step as f64);
    let mut data = vec![aim_dsp::C64::new(0.0, 0.0); nc * nf];
    let (mut cx, mut ce) = (0.0, 0.0);
    for r in 0..w.rows {
        for col in 0..w.cols {
            let x = w.x(col);
            if x < x_range[0] || x >= x_range[1] {
                continue;
            }
            let v = im.data[r * w.cols + col];
            if v.norm() < 1e-3 * top {
                continue;
            }
            cx += v.norm_sqr() * x;
            ce += v.norm_sqr();
            for (n, p) in pos.iter().enumerate() {
                let tau = aim_dsp::dechirp::two_way(*p, acq.mic_offset_m, [x, w.y(r)]) / c
                    - ifm.shift_s[n];
                let ph0 = -2.0 * std::f64::consts::PI * f0 * tau;
                let dph = -2.0 * std::f64::consts::PI * df * tau;
                let st = aim_dsp::C64::new(dph.cos(), dph.sin());
                let mut e = v * aim_dsp::C64::new(ph0.cos(), ph0.sin());
                for d in &mut data[n * nf..(n + 1) * nf] {
                    *d += e;
                    e *= st;
                }
            }
        }
    }
    let energy: f64 = data.iter().map(|v| v.norm_sqr()).sum();
    let strip = aim_dsp::dechirp::IfMatrix {
        spectra: aim_dsp::RangeSpectra {
            n_chirps: nc,
            n_freq: nf,
            f_start: f0,
            df,
            data,
        },
        ..ifm.clone()
    };
    (strip, energy, if ce > 0.0 { cx / ce } else { 0.0 })
}

/// Estimates the along-track error dx_n from the data (exploratory): dechirp on the current x
/// positions, MPGA, back-project on them, split the image at x = 0, re-project both halves,
/// Theorem 1 on each (quadratic removed); the range error of a part at x = p moves with
/// (x_n - p) dx_n / R, so dx_n = -(E_left - E_right) R / (p_left - p_right). `rounds` times,
/// each on the positions of the last. Returns the positions (x estimated, y nominal).
fn estimate_x(sim: &Simulated, rounds: usize, step: usize) -> Vec<[f64; 2]> {
    let acq = &sim.acq;
    let cfg = Config::new(acq.clone());
    let w = cfg.window;
    let mut fft = Fft::new();
    let mut pos = acq.nominal_positions();
    for _ in 0..rounds {
        let mut ifm = dechirped(sim, &pos, &w, &mut fft);
        let opts = paper_mpga();
        autofocus_with(&mut ifm, acq, &w, &opts, &mut fft).expect("mpga");
        let im = backproject(
            &ifm.to_spectra(),
            &pos,
            acq.mic_offset_m,
            acq.sound_speed,
            &w,
            BpMode::Oversampled(16),
            &mut fft,
        )
        .expect("bp");
        let (l, _, pl) = strip_data(&ifm, &im, &pos, acq, [f64::NEG_INFINITY, 0.0], step);
        let (r, _, pr) = strip_data(&ifm, &im, &pos, acq, [0.0, f64::INFINITY], step);
        let (Some(el), Some(er)) = (theorem1(&l, acq.sound_speed), theorem1(&r, acq.sound_speed))
        else {
            break;
        };
        let (el, er) = (
            aim_dsp::autofocus::remove_poly(&el, 2),
            aim_dsp::autofocus::remove_poly(&er, 2),
        );
        // AIM_DX_GAIN scales each round's update (1 by default; < 1 damps a noisy estimate).
        let gain: f64 = std::env::var("AIM_DX_GAIN")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1.0);
        for (n, p) in pos.iter_mut().enumerate() {
            p[0] -= gain * (el[n] - er[n]) * acq.range_m / (pl - pr);
        }
    }
    pos
}

/// |phase| at 16 kHz of the range error at the scene centre left after dechirping on `pos` and
/// MPGA (the positions' own centre path change plus MPGA's estimate against the truth; constant
/// and linear removed, the metric), rad per chirp.
fn centre_phase_error(sim: &Simulated, pos: &[[f64; 2]]) -> Vec<f64> {
    let acq = &sim.acq;
    let cfg = Config::new(acq.clone());
    let mut fft = Fft::new();
    let mut ifm = dechirped(sim, pos, &cfg.window, &mut fft);
    let opts = paper_mpga();
    let rep = autofocus_with(&mut ifm, acq, &cfg.window, &opts, &mut fft).expect("mpga");
    let truth = aim_sim::motion::range_error(&sim.positions, acq);
    let centre = [0.0, acq.range_m];
    let off = acq.mic_offset_m;
    let k = 4.0 * std::f64::consts::PI * 16_000.0 / acq.sound_speed;
    let mut r: Vec<f64> = (0..acq.n_chirps)
        .map(|n| {
            let nom = [acq.nominal_x(n), 0.0];
            let moved = 0.5
                * (aim_dsp::dechirp::two_way(pos[n], off, centre)
                    - aim_dsp::dechirp::two_way(nom, off, centre));
            k * (moved + rep.motion_m[n] - truth[n])
        })
        .collect();
    aim_sim::motion::detrend(&mut r);
    r.iter().map(|v| v.abs()).collect()
}

/// `-- N dx [ROUNDS] [STEP]`: the dx estimate's error against the truth (rms, constant, linear
/// and quadratic removed from both, m) and the five shapes imaged as oracle (c) on the estimated
/// x instead of the true x (MPGA, and MPGA with 3 sub-bands).
fn dx_part(traces: u64, rounds: usize, step: usize) {
    println!("## dx estimated from two halves of the image: {rounds} rounds, every {step}th frequency, {traces} seeds");
    println!("shape | true dx rms mm | dx error rms mm | ideal MPGA RMA | jitter MPGA RMA | est. x, MPGA, BP | est. x, MPGA 3 bands, BP | true x, MPGA, BP | half the true dx, MPGA, BP | phase MPGA | phase est. x + MPGA (rad)");
    // AIM_DX_PHASE_ONLY=1: the phase columns only, on the three shapes, pooled as well.
    let phase_only = std::env::var("AIM_DX_PHASE_ONLY").is_ok_and(|v| v == "1");
    let shapes: &[&str] = if phase_only {
        &["rectangle", "triangle", "diamond"]
    } else {
        &[
            "rectangle",
            "triangle",
            "diamond",
            "circle",
            "hollow_rectangle",
        ]
    };
    let mut pooled: Vec<Vec<f64>> = vec![Vec::new(); 2];
    let mut times = Vec::new();
    for shape in shapes {
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); 10];
        for seed in 1..=traces {
            let mut ideal = scene(shape);
            ideal.seed = seed;
            let si = simulate(&ideal).expect("sim");
            let mask = si.mask.clone().expect("mask");
            let score = |im: &Image| shape_score(im, &mask, &si.mask_window, 0.3).similarity;
            let nom = si.acq.nominal_positions();
            let mut jit = ideal.clone();
            jit.motion.jitter = Some(JitterSpec::default());
            let sj = simulate(&jit).expect("sim");
            let t0 = std::time::Instant::now();
            let est = estimate_x(&sj, rounds, step);
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            let mut dt: Vec<f64> = sj
                .positions
                .iter()
                .zip(&nom)
                .map(|(p, q)| p[0] - q[0])
                .collect();
            let mut de: Vec<f64> = est.iter().zip(&nom).map(|(p, q)| p[0] - q[0]).collect();
            aim_sim::motion::detrend_order(&mut dt, true);
            aim_sim::motion::detrend_order(&mut de, true);
            let rms = |v: &[f64]| (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt();
            let err: Vec<f64> = de.iter().zip(&dt).map(|(a, b)| a - b).collect();
            cols[0].push(rms(&dt) * 1e3);
            cols[1].push(rms(&err) * 1e3);
            for (col, p) in [(8, &nom), (9, &est)] {
                let e = centre_phase_error(&sj, p);
                pooled[col - 8].extend(e.iter().cloned());
                cols[col].extend(e);
            }
            if phase_only {
                continue;
            }
            cols[2].push(score(&image_on(&si, &nom, None, Af::Mpga, Former::Rma)));
            cols[3].push(score(&image_on(&sj, &nom, None, Af::Mpga, Former::Rma)));
            cols[4].push(score(&image_on(&sj, &est, None, Af::Mpga, Former::Bp)));
            cols[5].push(score(&image_on(&sj, &est, None, Af::MpgaBands, Former::Bp)));
            let x_only: Vec<[f64; 2]> = sj
                .positions
                .iter()
                .zip(&nom)
                .map(|(t, n)| [t[0], n[1]])
                .collect();
            cols[6].push(score(&image_on(&sj, &x_only, None, Af::Mpga, Former::Bp)));
            let half: Vec<[f64; 2]> = sj
                .positions
                .iter()
                .zip(&nom)
                .map(|(t, n)| [n[0] + 0.5 * (t[0] - n[0]), n[1]])
                .collect();
            cols[7].push(score(&image_on(&sj, &half, None, Af::Mpga, Former::Bp)));
        }
        let med: Vec<String> = cols
            .iter_mut()
            .map(|c| format!("{:.3}", median(c)))
            .collect();
        println!("{shape} | {}", med.join(" | "));
    }
    if phase_only {
        println!(
            "pooled (rectangle, triangle, diamond): phase MPGA {:.3}, est. x + MPGA {:.3} rad",
            median(&mut pooled[0]),
            median(&mut pooled[1])
        );
    }
    println!(
        "estimate_x: median {:.0} ms per call (dechirp, MPGA, back-projection, two re-projections per round)",
        median(&mut times)
    );
}

/// The strip refinement (exploratory, not in the library): after MPGA, back-project the
/// corrected data, split the complex image into `strips` equal strips in x, re-project each strip
/// to the data (the adjoint of back-projection, every `step`-th frequency), run Theorem 1 on
/// every strip's data and correct by the energy-weighted mean of the strips' E(n), quadratic
/// removed: the scene's energy centroid then moves only within a strip, not across the object.
/// Returns the estimated range error (MPGA's plus the refinement's), m, and the corrected IF matrix.
fn strip_refine(
    sim: &Simulated,
    strips: usize,
    rounds: usize,
    step: usize,
) -> (Vec<f64>, aim_dsp::dechirp::IfMatrix) {
    let acq = &sim.acq;
    let cfg = Config::new(acq.clone());
    let w = cfg.window;
    let mut fft = Fft::new();
    let pos = acq.nominal_positions();
    let mut ifm = dechirped(sim, &pos, &w, &mut fft);
    let opts = paper_mpga();
    let rep = autofocus_with(&mut ifm, acq, &w, &opts, &mut fft).expect("mpga");
    let mut total = rep.motion_m.clone();
    let c = acq.sound_speed;
    let nc = acq.n_chirps;
    for _ in 0..rounds {
        let spectra = ifm.to_spectra();
        let im = backproject(
            &spectra,
            &pos,
            acq.mic_offset_m,
            c,
            &w,
            BpMode::Oversampled(16),
            &mut fft,
        )
        .expect("bp");
        let mut est = vec![0.0; nc];
        let mut wsum = 0.0;
        for j in 0..strips {
            let x0 = w.x_m[0] + (w.x_m[1] - w.x_m[0]) * j as f64 / strips as f64;
            let x1 = w.x_m[0] + (w.x_m[1] - w.x_m[0]) * (j + 1) as f64 / strips as f64;
            let x1 = if j + 1 < strips { x1 } else { f64::INFINITY };
            let (strip, energy, _) = strip_data(&ifm, &im, &pos, acq, [x0, x1], step);
            if let Some(e) = theorem1(&strip, c) {
                let r = aim_dsp::autofocus::remove_poly(&e, 2);
                for (a, b) in est.iter_mut().zip(&r) {
                    *a += energy * b;
                }
                wsum += energy;
            }
        }
        if wsum > 0.0 {
            est.iter_mut().for_each(|v| *v /= wsum);
        }
        correct(&mut ifm, &est, c);
        for (t, e) in total.iter_mut().zip(&est) {
            *t += e;
        }
    }
    (total, ifm)
}

/// The pipeline's image (RMA, 3 x 3 looks, range gain) of an already corrected IF matrix.
fn image_of_ifm(sim: &Simulated, ifm: &aim_dsp::dechirp::IfMatrix) -> Image {
    let acq = &sim.acq;
    let cfg = Config::new(acq.clone());
    let mut fft = Fft::new();
    let spectra = ifm.to_spectra();
    let mut mags = Vec::new();
    for (n0, len) in sub_apertures(spectra.n_chirps, cfg.looks.sub_apertures, cfg.looks.overlap) {
        let sa = spectra.sub_aperture(n0, n0 + len);
        for sb in sub_bands(&sa, cfg.looks.sub_bands, cfg.looks.overlap) {
            let sub = Acquisition {
                n_chirps: len,
                aperture_m: acq.spacing_m() * (len - 1) as f64,
                ..acq.clone()
            };
            let o = RmaOptions {
                x_offset_m: acq.nominal_x(n0) + 0.5 * sub.aperture_m,
                ..RmaOptions::default()
            };
            let im = rma(&sb, &sub, &cfg.window, &o, &mut fft).expect("rma");
            mags.push(im.data.iter().map(|v| v.norm()).collect::<Vec<f64>>());
        }
    }
    looks_image(&mags, cfg.window, acq.range_m)
}

/// `-- N strips [S] [ROUNDS] [STEP]`: the strip refinement's shape similarity (ideal trajectory
/// and jittered, both refined) and median phase error at 16 kHz (jittered, constant and linear
/// removed, the metric) against MPGA's.
fn strips_part(traces: u64, strips: usize, rounds: usize, step: usize) {
    println!(
        "## strip refinement: {strips} strips, {rounds} rounds, every {step}th frequency, {traces} seeds"
    );
    println!("shape | ideal+MPGA | jitter+MPGA | ideal+strips | jitter+strips | phase MPGA | phase strips (rad)");
    let k = 4.0 * std::f64::consts::PI * 16_000.0 / 343.0;
    for shape in [
        "rectangle",
        "triangle",
        "diamond",
        "circle",
        "hollow_rectangle",
    ] {
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); 6];
        for seed in 1..=traces {
            let mut ideal = scene(shape);
            ideal.seed = seed;
            let si = simulate(&ideal).expect("sim");
            let mask = si.mask.clone().expect("mask");
            let score = |im: &Image| shape_score(im, &mask, &si.mask_window, 0.3).similarity;
            let mut jit = ideal.clone();
            jit.motion.jitter = Some(JitterSpec::default());
            let sj = simulate(&jit).expect("sim");
            let (_, i0) = strip_refine(&si, 1, 0, step);
            let (m0, j0) = strip_refine(&sj, 1, 0, step);
            let (_, i1) = strip_refine(&si, strips, rounds, step);
            let (m1, j1) = strip_refine(&sj, strips, rounds, step);
            cols[0].push(score(&image_of_ifm(&si, &i0)));
            cols[1].push(score(&image_of_ifm(&sj, &j0)));
            cols[2].push(score(&image_of_ifm(&si, &i1)));
            cols[3].push(score(&image_of_ifm(&sj, &j1)));
            let truth = aim_sim::motion::range_error(&sj.positions, &sj.acq);
            let kk = k * 343.0 / sj.acq.sound_speed;
            for (col, m) in [(4, &m0), (5, &m1)] {
                let mut r: Vec<f64> = m.iter().zip(&truth).map(|(a, b)| kk * (a - b)).collect();
                aim_sim::motion::detrend(&mut r);
                cols[col].extend(r.iter().map(|v| v.abs()));
            }
        }
        let med: Vec<String> = cols
            .iter_mut()
            .map(|c| format!("{:.3}", median(c)))
            .collect();
        println!("{shape} | {}", med.join(" | "));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let traces: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3);
    if args.get(2).is_some_and(|p| p == "strips") {
        let g = |i: usize, d: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
        strips_part(traces, g(3, 2), g(4, 1), g(5, 4));
        return;
    }
    if args.get(2).is_some_and(|p| p == "dx") {
        let g = |i: usize, d: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
        dx_part(traces, g(3, 1), g(4, 4));
        return;
    }
    if args.get(2).is_some_and(|p| p == "estimate") {
        estimate_part(traces);
        return;
    }
    let labels = [
        "ideal, MPGA, RMA (the pipeline)",
        "ideal, MPGA, BP",
        "ideal, no autofocus, BP",
        "jitter, MPGA, RMA (the pipeline)",
        "(a) jitter, MPGA, BP",
        "(b) jitter, true x and y, no autofocus, BP",
        "(b') jitter, true x and y, MPGA, BP",
        "(c) jitter, true x only, MPGA, BP",
        "(c0) jitter, true x only, no autofocus, BP",
        "(d) jitter, nominal, true range error at the centre, no autofocus, RMA",
        "(d') (d) then MPGA, RMA",
        "ideal, MPGA-x, BP (check: = ideal MPGA BP)",
        "(b'') jitter, true x and y, MPGA-x, BP",
        "(c'') jitter, true x only, MPGA-x, BP",
        "(e) jitter, true y only, no autofocus, BP",
        "(e') jitter, true y only, MPGA, BP",
        "(f) jitter, true x and y, MPGA 3 sub-bands, BP",
        "(g) jitter, true x only, MPGA 3 sub-bands, BP",
    ];
    println!("## five shapes, paper's jitter, similarity (median over {traces} seeds)");
    println!("shape | {}", labels.join(" | "));
    for shape in [
        "rectangle",
        "triangle",
        "diamond",
        "circle",
        "hollow_rectangle",
    ] {
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); labels.len()];
        for seed in 1..=traces {
            let mut ideal = scene(shape);
            ideal.seed = seed;
            let si = simulate(&ideal).expect("sim");
            let mask = si.mask.clone().expect("mask");
            let score = |im: &Image| shape_score(im, &mask, &si.mask_window, 0.3).similarity;
            let nom = si.acq.nominal_positions();
            let mut jit = ideal.clone();
            jit.motion.jitter = Some(JitterSpec::default());
            let sj = simulate(&jit).expect("sim");
            let tru = true_xy(&sj);
            let x_only: Vec<[f64; 2]> = tru.iter().zip(&nom).map(|(t, n)| [t[0], n[1]]).collect();
            let y_only: Vec<[f64; 2]> = tru.iter().zip(&nom).map(|(t, n)| [n[0], t[1]]).collect();
            let tr = true_range(&sj);
            let v = [
                score(&image_on(&si, &nom, None, Af::Mpga, Former::Rma)),
                score(&image_on(&si, &nom, None, Af::Mpga, Former::Bp)),
                score(&image_on(&si, &nom, None, Af::None, Former::Bp)),
                score(&image_on(&sj, &nom, None, Af::Mpga, Former::Rma)),
                score(&image_on(&sj, &nom, None, Af::Mpga, Former::Bp)),
                score(&image_on(&sj, &tru, None, Af::None, Former::Bp)),
                score(&image_on(&sj, &tru, None, Af::Mpga, Former::Bp)),
                score(&image_on(&sj, &x_only, None, Af::Mpga, Former::Bp)),
                score(&image_on(&sj, &x_only, None, Af::None, Former::Bp)),
                score(&image_on(&sj, &nom, Some(&tr), Af::None, Former::Rma)),
                score(&image_on(&sj, &nom, Some(&tr), Af::Mpga, Former::Rma)),
                score(&image_on(&si, &nom, None, Af::MpgaX, Former::Bp)),
                score(&image_on(&sj, &tru, None, Af::MpgaX, Former::Bp)),
                score(&image_on(&sj, &x_only, None, Af::MpgaX, Former::Bp)),
                score(&image_on(&sj, &y_only, None, Af::None, Former::Bp)),
                score(&image_on(&sj, &y_only, None, Af::Mpga, Former::Bp)),
                score(&image_on(&sj, &tru, None, Af::MpgaBands, Former::Bp)),
                score(&image_on(&sj, &x_only, None, Af::MpgaBands, Former::Bp)),
            ];
            for (c, x) in cols.iter_mut().zip(v) {
                c.push(x);
            }
        }
        let med: Vec<String> = cols
            .iter_mut()
            .map(|c| format!("{:.3}", median(c)))
            .collect();
        println!("{shape} | {}", med.join(" | "));
    }
}
