//! Tests of the denoise stage against theory (the Rayleigh CFAR level, Lee's limits, TV's
//! constant-preserving and l1-shrinking behaviour) and independent naive implementations.
use super::*;
use crate::geometry::Window;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

/// Rayleigh magnitudes of scale `s`, by inversion: sqrt(-2 s^2 ln U).
fn rayleigh(n: usize, s: f64, seed: u64) -> Vec<f64> {
    let mut g = SmallRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let u: f64 = g.gen_range(1e-12..1.0);
            (-2.0 * s * s * u.ln()).sqrt()
        })
        .collect()
}

#[test]
fn floor_of_a_rayleigh_background_is_exceeded_by_pfa_of_it() {
    for &pfa in &[0.01, 0.05, 0.2] {
        let v = rayleigh(200_000, 0.3, 7);
        let f = floor_of(&v, pfa);
        let above = v.iter().filter(|&&x| x > f.level).count() as f64 / v.len() as f64;
        assert!(
            (above - pfa).abs() < 0.1 * pfa + 0.002,
            "pfa {pfa}: {above}"
        );
        // Theory: the median of a Rayleigh(s) is s sqrt(2 ln 2).
        assert!((f.median - 0.3 * (2.0 * 2f64.ln()).sqrt()).abs() < 0.005);
        // Single-look intensity is exponential: ENL 1 (truncated under the floor: a bit above).
        assert!(f.enl > 0.9 && f.enl < 2.5, "enl {}", f.enl);
    }
}

#[test]
fn soft_threshold_is_the_l1_prox() {
    // Independent: argmin over a fine grid of (u - v)^2 / 2 + t |u|, u >= 0.
    let t = 0.23;
    for &v in &[0.0, 0.1, 0.23, 0.5, 1.0] {
        let mut d = [v];
        soft_threshold(&mut d, t);
        let best = (0..=20_000)
            .map(|i| i as f64 * 1e-4)
            .min_by(|a, b| {
                let f = |u: f64| 0.5 * (u - v) * (u - v) + t * u;
                f(*a).total_cmp(&f(*b))
            })
            .unwrap();
        assert!((d[0] - best).abs() < 2e-4, "{v}: {} vs {best}", d[0]);
    }
}

#[test]
fn lee_flattens_a_homogeneous_field_and_keeps_a_point() {
    let (rows, cols) = (60, 60);
    let mut v = rayleigh(rows * cols, 0.1, 3);
    v[30 * cols + 30] = 5.0;
    let f = floor_of(&v, 0.05);
    let out = lee(&v, rows, cols, (4, 4), f.enl);
    let sd = |x: &[f64]| {
        let n = x.len() as f64;
        let m = x.iter().sum::<f64>() / n;
        (x.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / n).sqrt()
    };
    let bg = |x: &[f64]| x[..20 * cols].to_vec();
    assert!(
        sd(&bg(&out)) < 0.5 * sd(&bg(&v)),
        "{} {}",
        sd(&bg(&out)),
        sd(&bg(&v))
    );
    assert!(
        out[30 * cols + 30] > 0.9 * 5.0,
        "point {}",
        out[30 * cols + 30]
    );
}

#[test]
fn lee_matches_a_naive_window_loop() {
    let (rows, cols) = (17, 23);
    let v = rayleigh(rows * cols, 1.0, 11);
    let (h, enl) = ((2, 3), 1.3);
    let out = lee(&v, rows, cols, h, enl);
    for r in 0..rows {
        for c in 0..cols {
            let mut xs = Vec::new();
            for rr in r.saturating_sub(h.0)..(r + h.0 + 1).min(rows) {
                for cc in c.saturating_sub(h.1)..(c + h.1 + 1).min(cols) {
                    xs.push(v[rr * cols + cc] * v[rr * cols + cc]);
                }
            }
            let n = xs.len() as f64;
            let mu = xs.iter().sum::<f64>() / n;
            let var = xs.iter().map(|x| (x - mu) * (x - mu)).sum::<f64>() / n;
            let k = (1.0 - (1.0 / enl) / (var / (mu * mu))).max(0.0);
            let i = v[r * cols + c] * v[r * cols + c];
            let want = (mu + k * (i - mu)).max(0.0).sqrt();
            assert!((out[r * cols + c] - want).abs() < 1e-9, "({r},{c})");
        }
    }
}

#[test]
fn tv_keeps_a_constant_and_shrinks_a_disc_by_its_perimeter_over_area() {
    let (rows, cols) = (40, 40);
    let flat = vec![0.7; rows * cols];
    let out = tv(&flat, rows, cols, 0.5, 100);
    assert!(out.iter().all(|v| (v - 0.7).abs() < 1e-9));
    // A square of side a on zero: ROF lowers it by weight * perimeter / area = 4 weight / a
    // (away from the domain's edge), and keeps its mean: the theory of the ROF model.
    let a = 12;
    let mut f = vec![0.0; rows * cols];
    for r in 14..14 + a {
        for c in 14..14 + a {
            f[r * cols + c] = 1.0;
        }
    }
    let w = 0.6;
    let out = tv(&f, rows, cols, w, 3000);
    let inside = out[20 * cols + 20];
    let want = 1.0 - 4.0 * w / a as f64;
    assert!((inside - want).abs() < 0.03, "{inside} vs {want}");
    let (s0, s1): (f64, f64) = (f.iter().sum(), out.iter().sum());
    assert!((s0 - s1).abs() < 1e-6 * s0.max(1.0));
}

#[test]
fn denoise_quiets_the_background_and_keeps_the_object() {
    let w = Window {
        x_m: [-0.2, 0.2],
        y_m: [0.275, 0.525],
        cols: 161,
        rows: 101,
    };
    let (rows, cols) = (w.rows, w.cols);
    // Speckled object (4x the background's scale) on a Rayleigh background.
    let bg = rayleigh(rows * cols, 0.1, 5);
    let ob = rayleigh(rows * cols, 0.4, 6);
    let inside = |r: usize, c: usize| (40..60).contains(&r) && (60..100).contains(&c);
    let data: Vec<f64> = (0..rows * cols)
        .map(|i| {
            if inside(i / cols, i % cols) {
                ob[i]
            } else {
                bg[i]
            }
        })
        .collect();
    let cell = Cell {
        rows: 6.0,
        cols: 7.0,
    };
    for m in [
        DenoiseMethod::Floor,
        DenoiseMethod::Lee,
        DenoiseMethod::Tv,
        DenoiseMethod::Guard,
    ] {
        let mut im = Image {
            window: w,
            data: data.clone(),
        };
        let rep = denoise(&mut im, cell, 1, &DenoiseConfig::with(m));
        im.normalise();
        let share = |pred: &dyn Fn(usize, usize) -> bool, lvl: f64| {
            let idx: Vec<usize> = (0..rows * cols)
                .filter(|&i| pred(i / cols, i % cols))
                .collect();
            idx.iter().filter(|&&i| im.data[i] >= lvl).count() as f64 / idx.len() as f64
        };
        let out_share = share(&|r, c| !inside(r, c), 0.1);
        let before = {
            let mx = data.iter().cloned().fold(0.0, f64::max);
            data.iter()
                .enumerate()
                .filter(|(i, &v)| !inside(i / cols, i % cols) && v >= 0.1 * mx)
                .count() as f64
                / (rows * cols - 800) as f64
        };
        assert!(
            out_share < 0.5 * before,
            "{}: {out_share} vs {before}",
            m.name()
        );
        assert!(share(&|r, c| inside(r, c), 1e-9) > 0.6, "{}", m.name());
        assert!(rep.floor_rel > 0.0 && rep.floor_rel < 0.5, "{rep:?}");
        assert_eq!(rep.method, m.name());
    }
}

#[test]
fn none_leaves_the_image_alone() {
    let w = Window {
        x_m: [-0.2, 0.2],
        y_m: [0.275, 0.525],
        cols: 30,
        rows: 20,
    };
    let data = rayleigh(600, 1.0, 9);
    let mut im = Image {
        window: w,
        data: data.clone(),
    };
    let rep = denoise(
        &mut im,
        Cell {
            rows: 3.0,
            cols: 3.0,
        },
        1,
        &DenoiseConfig::with(DenoiseMethod::None),
    );
    assert_eq!(im.data, data);
    assert_eq!(rep.floor_rel, 0.0);
}

#[test]
fn guarded_runs_the_garrote_in_full_then_fades_it_out_and_caps_the_cut() {
    assert_eq!(guarded(0.1, 0.15, 0.25), (0.1, 0.1));
    assert_eq!(guarded(0.15, 0.15, 0.25), (0.15, 0.15));
    let (cut, g) = guarded(0.2, 0.15, 0.25);
    assert!(
        (cut - 0.2).abs() < 1e-15 && (g - 0.1).abs() < 1e-12,
        "{cut} {g}"
    );
    assert_eq!(guarded(0.25, 0.15, 0.25), (0.25, 0.0));
    assert_eq!(guarded(0.6, 0.15, 0.25), (0.25, 0.0));
}

#[test]
fn guard_is_the_floor_on_a_clean_image_and_a_hard_cut_under_the_outline_on_a_faint_one() {
    let w = Window {
        x_m: [-0.2, 0.2],
        y_m: [0.275, 0.525],
        cols: 40,
        rows: 30,
    };
    let cell = Cell {
        rows: 3.0,
        cols: 3.0,
    };
    let run = |data: &[f64], m| {
        let mut im = Image {
            window: w,
            data: data.to_vec(),
        };
        let rep = denoise(&mut im, cell, 1, &DenoiseConfig::with(m));
        (im.data, rep)
    };
    // Clean: a Rayleigh(1) background and one strong point: the floor (~1.8) is far under
    // guard_from (0.15 x 100), so guard does what floor does.
    let mut clean = rayleigh(1200, 1.0, 3);
    clean[615] = 100.0;
    let (g, rg) = run(&clean, DenoiseMethod::Guard);
    let (f, rf) = run(&clean, DenoiseMethod::Floor);
    for (a, b) in g.iter().zip(&f) {
        assert!((a - b).abs() < 1e-12, "{a} {b}");
    }
    assert!(
        !rg.capped && (rg.floor_rel - rf.floor_rel).abs() < 1e-12,
        "{rg:?}"
    );
    assert!((rg.garrote_rel - rf.floor_rel).abs() < 1e-12, "{rg:?}");
    // Faint: the peak only ~4x the background scale, so the floor (~1.8) passes the cap:
    // everything under 0.25 of the peak goes, everything at or above it is kept as it was, so
    // the 0.3 outline (similarity, extents) cannot move.
    let mut faint = rayleigh(1200, 1.0, 4);
    let peak = faint.iter().cloned().fold(0.0, f64::max).max(3.0);
    faint[615] = peak;
    let (g, rg) = run(&faint, DenoiseMethod::Guard);
    assert!(rg.capped && (rg.floor_rel - 0.25).abs() < 1e-12, "{rg:?}");
    assert_eq!(rg.garrote_rel, 0.0);
    for (a, b) in faint.iter().zip(&g) {
        let want = if *a >= 0.25 * peak { *a } else { 0.0 };
        assert_eq!(*b, want);
    }
    // `cut` is the same cut on both images, without the garrote.
    let (c, rc) = run(&faint, DenoiseMethod::Cut);
    assert_eq!(c, g);
    assert!(rc.capped && rc.garrote_rel == 0.0, "{rc:?}");
    // On the clean image `cut` zeroes under its own floor, one false alarm in the 1200 pixels:
    // higher than `floor`'s (20 % of the background over it), under the cap.
    let (c, rc) = run(&clean, DenoiseMethod::Cut);
    let t = floor_of(&clean, 1.0 / 1200.0).level;
    assert!(!rc.capped && t > rf.floor_rel * 100.0, "{rc:?} {t}");
    assert!((rc.floor_rel - t / 100.0).abs() < 1e-12, "{rc:?} {t}");
    for (a, b) in clean.iter().zip(&c) {
        assert_eq!(*b, if *a < t { 0.0 } else { *a });
    }
    let over = c.iter().filter(|&&v| v > 0.0 && v < 100.0).count();
    assert!(
        over <= 6,
        "{over} background pixels over the floor, one expected"
    );
    // A quarter or more of exact zeros (a zero floor): still finite, the zeros stay zero.
    let mut sparse = vec![0.0; 1200];
    sparse[615] = 1.0;
    sparse[100] = 0.5;
    for m in [DenoiseMethod::Cut, DenoiseMethod::Guard] {
        let (out, _) = run(&sparse, m);
        assert!(out.iter().all(|v| v.is_finite()), "{}", m.name());
        assert_eq!(out[615], 1.0);
    }
    // The unguarded floor eats into the outline there: some pixel at >= 0.3 of the peak drops.
    let (f, _) = run(&faint, DenoiseMethod::Floor);
    let fmax = f.iter().cloned().fold(0.0, f64::max);
    let lost = faint
        .iter()
        .zip(&f)
        .filter(|(a, b)| **a >= 0.3 * peak && **b < 0.3 * fmax)
        .count();
    assert!(lost > 0);
}

#[test]
fn log_amplitude_variance_is_the_trigamma_over_four() {
    // Theory: Var ln A = psi1(L) / 4; psi1(1) = pi^2 / 6, psi1(2) = pi^2 / 6 - 1.
    let p6 = core::f64::consts::PI.powi(2) / 6.0;
    assert!((log_amplitude_variance(1.0) - p6 / 4.0).abs() < 1e-9);
    assert!((log_amplitude_variance(2.0) - (p6 - 1.0) / 4.0).abs() < 1e-9);
    // And the Rayleigh samples' own log variance agrees (independent: sampled).
    let v = rayleigh(100_000, 1.0, 5);
    let l: Vec<f64> = v.iter().map(|x| x.ln()).collect();
    let mu = l.iter().sum::<f64>() / l.len() as f64;
    let var = l.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / l.len() as f64;
    assert!((var - p6 / 4.0).abs() < 0.01, "{var}");
}

/// A 40 x 40 scene: a 20 x 20 square of amplitude 1 on a background of 0.1, times single-look
/// speckle, and one speckle-free point of 3, a resolution cell of 3 x 3 pixels, at (4..7, 4..7).
fn speckled_square(seed: u64) -> (Vec<f64>, Vec<f64>) {
    let (rows, cols) = (40, 40);
    let sp = rayleigh(rows * cols, 1.0 / 2f64.sqrt(), seed);
    let truth: Vec<f64> = (0..rows * cols)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            if (10..30).contains(&r) && (10..30).contains(&c) {
                1.0
            } else {
                0.1
            }
        })
        .collect();
    let mut f: Vec<f64> = truth.iter().zip(&sp).map(|(t, s)| t * s).collect();
    for r in 4..7 {
        for c in 4..7 {
            f[r * cols + c] = 3.0;
        }
    }
    (truth, f)
}

#[test]
fn log_tv_despeckles_within_the_ball_and_keeps_the_edges_and_a_point() {
    let (rows, cols) = (40, 40);
    let (truth, f) = speckled_square(9);
    let var = log_amplitude_variance(1.0);
    let u = log_tv(&f, rows, cols, var, 200);
    let lf: Vec<f64> = f.iter().map(|v| v.ln()).collect();
    let lu: Vec<f64> = u.iter().map(|v| v.ln()).collect();
    // The discrepancy constraint holds, and it is active (the ball's boundary).
    let e2: f64 = lf.iter().zip(&lu).map(|(a, b)| (a - b).powi(2)).sum();
    let r2 = (rows * cols) as f64 * var;
    assert!(e2 <= r2 * 1.0001 && e2 > 0.95 * r2, "{e2} {r2}");
    // Less total variation than the speckled log, and the log contrast of the square (about
    // ln 10 = 2.3) kept to within a third: inside / outside geometric means.
    assert!(
        logtv::total_variation(&lu, rows, cols) < 0.5 * logtv::total_variation(&lf, rows, cols)
    );
    let gm = |pred: &dyn Fn(usize) -> bool| {
        let v: Vec<f64> = (0..rows * cols)
            .filter(|&i| pred(i))
            .map(|i| lu[i])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let contrast = gm(&|i| truth[i] == 1.0)
        - gm(&|i| {
            truth[i] == 0.1 && !(4..7).contains(&(i / cols)) && !(4..7).contains(&(i % cols))
        });
    assert!((contrast - 10f64.ln()).abs() < 0.75, "contrast {contrast}");
    // The speckle within the square is flatter: its log spread well under the speckle's.
    let inner: Vec<f64> = (0..rows * cols)
        .filter(|&i| (13..27).contains(&(i / cols)) && (13..27).contains(&(i % cols)))
        .map(|i| lu[i])
        .collect();
    let m = inner.iter().sum::<f64>() / inner.len() as f64;
    let sd = (inner.iter().map(|x| (x - m).powi(2)).sum::<f64>() / inner.len() as f64).sqrt();
    assert!(sd < 0.5 * var.sqrt(), "sd {sd}");
    // The point stays the brightest: its centre over every pixel of the square.
    let sq_max = (0..rows * cols)
        .filter(|&i| truth[i] == 1.0)
        .map(|i| u[i])
        .fold(0.0, f64::max);
    assert!(u[5 * cols + 5] > sq_max, "{} {sq_max}", u[5 * cols + 5]);
}

#[test]
fn enhanced_lee_keeps_a_point_and_flattens_speckle() {
    let (rows, cols) = (40, 40);
    let (_, f) = speckled_square(4);
    let out = enhanced_lee(&f, rows, cols, (4, 4), 1.0, 1.0);
    // Lopes: Ci >= Cmax keeps the pixel: the point (a cell in a window of 3 x 3 cells), untouched.
    assert_eq!(out[5 * cols + 5], 3.0);
    // Homogeneous speckle inside the square: the intensity's spread falls (ENL rises above 1).
    let enl = |v: &[f64]| {
        let i: Vec<f64> = (0..rows * cols)
            .filter(|&k| (13..27).contains(&(k / cols)) && (13..27).contains(&(k % cols)))
            .map(|k| v[k] * v[k])
            .collect();
        let m = i.iter().sum::<f64>() / i.len() as f64;
        m * m / (i.iter().map(|x| (x - m).powi(2)).sum::<f64>() / i.len() as f64)
    };
    assert!(enl(&out) > 3.0 * enl(&f), "{} {}", enl(&out), enl(&f));
}

#[test]
fn point_guard_finds_the_isolated_point_and_not_the_speckle() {
    let (rows, cols) = (40, 40);
    for seed in [4, 5, 6] {
        let (_, f) = speckled_square(seed);
        // ln(1 / 1e-9) = 20.7: the speckle's exponential tail at one look.
        let keep = point_guard(&f, rows, cols, (1.0, 1.0), 20.7);
        // The point's response, everything within 2 cells of it, is kept...
        for r in 3..8 {
            for c in 3..8 {
                assert!(keep[r * cols + c], "seed {seed}: ({r}, {c}) not kept");
            }
        }
        // ...and no pixel of the speckled square (mean intensity 1, single look) nor of the
        // background is taken for a point: the guard is the point's neighbourhood alone.
        let far = (0..rows * cols)
            .filter(|&k| keep[k] && (k / cols > 8 || k % cols > 8))
            .count();
        assert_eq!(far, 0, "seed {seed}");
        // A ratio over the point's own contrast finds nothing.
        assert!(!point_guard(&f, rows, cols, (1.0, 1.0), 2e3).contains(&true));
    }
}

/// The speckled square's window (x -0.2 to 0.2 m, y 0.3 to 0.5 m) on rows x cols; a one-pixel cell.
fn square_grid(rows: usize, cols: usize) -> (Window, Cell) {
    let w = Window {
        x_m: [-0.2, 0.2],
        y_m: [0.3, 0.5],
        cols,
        rows,
    };
    (
        w,
        Cell {
            rows: 1.0,
            cols: 1.0,
        },
    )
}

#[test]
fn elee_with_the_guard_keeps_the_point_and_its_ring_as_formed() {
    let (rows, cols) = (40, 40);
    let (_, f) = speckled_square(4);
    let (w, cell) = square_grid(rows, cols);
    let mut guarded = Image {
        window: w,
        data: f.clone(),
    };
    let rep = denoise(
        &mut guarded,
        cell,
        1,
        &DenoiseConfig::with(DenoiseMethod::Elee),
    );
    // The point is 3 x 3 equal pixels, each the brightest within a cell: the union of their
    // 5 x 5 neighbourhoods (2 cells each side), 7 x 7.
    assert_eq!(rep.points, 49);
    let mut off = DenoiseConfig::with(DenoiseMethod::Elee);
    off.elee_point_db = 0.0;
    let mut plain = Image {
        window: w,
        data: f.clone(),
    };
    assert_eq!(denoise(&mut plain, cell, 1, &off).points, 0);
    // Around the point, where the unguarded filter mixes the window's mean into the point's
    // neighbours, the guarded image is the image as formed, then `cut` (denoise does not
    // normalise): every pixel of the 7 x 7 block as it was, or zero under the cut.
    let max = f.iter().cloned().fold(0.0, f64::max);
    let as_formed = |out: &[f64], r: usize, c: usize| {
        let v = f[r * cols + c];
        out[r * cols + c] == if v < rep.floor_rel * max { 0.0 } else { v }
    };
    let block: Vec<(usize, usize)> = (2..9).flat_map(|r| (2..9).map(move |c| (r, c))).collect();
    assert!(block.iter().all(|&(r, c)| as_formed(&guarded.data, r, c)));
    assert!(block.iter().any(
        |&(r, c)| plain.data[r * cols + c] > 0.0 && plain.data[r * cols + c] != f[r * cols + c]
    ));
    assert_eq!(guarded.data[5 * cols + 5], 3.0);
}

/// After a refined focus (CLEAN, the Lasso: a deconvolution, not speckle) `elee` and `sva` run
/// their cut alone: the image `cut` leaves, and the report says so; unfocused, `elee` smooths.
#[test]
fn a_focused_image_gets_the_cut_alone() {
    let (rows, cols) = (40, 40);
    let (_, f) = speckled_square(4);
    let (window, cell) = square_grid(rows, cols);
    let image = || Image {
        window,
        data: f.clone(),
    };
    let mut cut = image();
    let rc = denoise(&mut cut, cell, 1, &DenoiseConfig::with(DenoiseMethod::Cut));
    assert!(!rc.focused);
    for m in [DenoiseMethod::Elee, DenoiseMethod::Sva] {
        let mut im = image();
        let r = denoise_focused(&mut im, cell, 1, true, &DenoiseConfig::with(m));
        assert!(r.focused && r.method == m.name());
        assert_eq!(im.data, cut.data, "{m:?}");
        let mut im = image();
        let r = denoise_focused(&mut im, cell, 1, false, &DenoiseConfig::with(m));
        assert!(!r.focused);
        assert_ne!(im.data, cut.data, "{m:?}");
    }
}

/// Naive 2-D "same" convolution with the outer product of `ky` and `kx`, zero outside.
fn naive_conv2(x: &[f64], rows: usize, cols: usize, ky: &[f64], kx: &[f64]) -> Vec<f64> {
    let (hy, hx) = ((ky.len() / 2) as isize, (kx.len() / 2) as isize);
    let mut out = vec![0.0; rows * cols];
    for r in 0..rows as isize {
        for c in 0..cols as isize {
            let mut acc = 0.0;
            for (a, &wy) in ky.iter().enumerate() {
                for (b, &wx) in kx.iter().enumerate() {
                    let (rr, cc) = (r + a as isize - hy, c + b as isize - hx);
                    if rr >= 0 && cc >= 0 && rr < rows as isize && cc < cols as isize {
                        acc += wy * wx * x[(rr * cols as isize + cc) as usize];
                    }
                }
            }
            out[(r * cols as isize + c) as usize] = acc;
        }
    }
    out
}

#[test]
fn intensity_kernel_is_sinc_squared_of_unit_sum() {
    let k = intensity_kernel(4.0, 3.0);
    assert_eq!(k.len(), 25);
    assert!((k.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    let c = k.len() / 2;
    // Theory: sinc^2(1/2) = (2/pi)^2 of the centre at half a cell, nulls at whole cells.
    let half = (2.0 / std::f64::consts::PI).powi(2);
    assert!((k[c + 2] / k[c] - half).abs() < 1e-12);
    assert!(k[c + 4] < 1e-30 && k[c - 8] < 1e-30);
    assert_eq!(k[c + 3], k[c - 3]);
    // The main lobe alone: up to (not past) the first null.
    assert_eq!(intensity_kernel(4.0, 1.0).len(), 9);
}

#[test]
fn separable_convolution_equals_the_naive_one_and_is_self_adjoint() {
    let (rows, cols) = (17, 23);
    let mut g = SmallRng::seed_from_u64(5);
    let x: Vec<f64> = (0..rows * cols).map(|_| g.gen_range(0.0..1.0)).collect();
    let y: Vec<f64> = (0..rows * cols).map(|_| g.gen_range(0.0..1.0)).collect();
    let (ky, kx) = (intensity_kernel(3.3, 1.0), intensity_kernel(2.7, 3.0));
    let mut kxx = vec![0.0; rows * cols];
    convolve_separable(&x, rows, cols, &ky, &kx, &mut kxx);
    let naive = naive_conv2(&x, rows, cols, &ky, &kx);
    for (a, b) in kxx.iter().zip(&naive) {
        assert!((a - b).abs() < 1e-12);
    }
    let mut kyy = vec![0.0; rows * cols];
    convolve_separable(&y, rows, cols, &ky, &kx, &mut kyy);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    assert!((dot(&kxx, &y) - dot(&x, &kyy)).abs() < 1e-10);
}

/// ||K s - f||^2 / 2 + weight TV(s), the objective `tv_deconvolve` minimises.
fn deconv_objective(
    s: &[f64],
    f: &[f64],
    rows: usize,
    cols: usize,
    k: (&[f64], &[f64]),
    w: f64,
) -> f64 {
    let mut ks = vec![0.0; rows * cols];
    convolve_separable(s, rows, cols, k.0, k.1, &mut ks);
    let data: f64 = ks.iter().zip(f).map(|(a, b)| 0.5 * (a - b) * (a - b)).sum();
    let mut tvs = 0.0;
    for r in 0..rows {
        for c in 0..cols {
            let i = r * cols + c;
            let gx = if c + 1 < cols { s[i + 1] - s[i] } else { 0.0 };
            let gy = if r + 1 < rows {
                s[i + cols] - s[i]
            } else {
                0.0
            };
            tvs += (gx * gx + gy * gy).sqrt();
        }
    }
    data + w * tvs
}

#[test]
fn tv_deconvolution_restores_a_blurred_rectangles_outline() {
    // A rectangle of unit reflectivity blurred by sinc^2 cells of 6 x 7 px: its 0.3 amplitude
    // outline (0.09 intensity) lies 2 or more pixels outside; deconvolved, within one pixel.
    let (rows, cols) = (60, 70);
    let (r0, r1, c0, c1) = (20usize, 39usize, 15usize, 54usize);
    let truth: Vec<f64> = (0..rows * cols)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            if (r0..=r1).contains(&r) && (c0..=c1).contains(&c) {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    let (ky, kx) = (intensity_kernel(6.0, 1.0), intensity_kernel(7.0, 3.0));
    let mut f = vec![0.0; rows * cols];
    convolve_separable(&truth, rows, cols, &ky, &kx, &mut f);
    let bbox = |v: &[f64]| {
        let mx = v.iter().cloned().fold(0.0, f64::max);
        let set: Vec<usize> = (0..v.len()).filter(|&i| v[i] >= 0.09 * mx).collect();
        let rs = set.iter().map(|i| i / cols);
        let cs = set.iter().map(|i| i % cols);
        (
            rs.clone().min().unwrap(),
            rs.max().unwrap(),
            cs.clone().min().unwrap(),
            cs.max().unwrap(),
        )
    };
    let b = bbox(&f);
    assert!(
        r0 - b.0 >= 2 && b.1 - r1 >= 2 && c0 - b.2 >= 2 && b.3 - c1 >= 2,
        "{b:?}"
    );
    let w = 1e-3;
    let s = tv_deconvolve(&f, rows, cols, &ky, &kx, w, 600);
    let d = bbox(&s);
    for (got, want) in [(d.0, r0), (d.1, r1), (d.2, c0), (d.3, c1)] {
        assert!(got.abs_diff(want) <= 1, "{d:?}");
    }
    // A minimiser: no worse than the truth (data term 0) nor the blurred image.
    let k = (&ky[..], &kx[..]);
    let o = deconv_objective(&s, &f, rows, cols, k, w);
    let ot = deconv_objective(&truth, &f, rows, cols, k, w);
    eprintln!(
        "objective {o} truth {ot} blurred {}",
        deconv_objective(&f, &f, rows, cols, k, w)
    );
    assert!(o <= ot * 1.05);
    assert!(o < deconv_objective(&f, &f, rows, cols, k, w));
    assert!(s.iter().all(|&v| v >= 0.0));
}

/// The binary opening by definition: the union of the translates of `se` that fit in `set`.
fn naive_binary_opening(
    set: &[bool],
    rows: usize,
    cols: usize,
    se: &[(isize, isize)],
) -> Vec<bool> {
    let mut out = vec![false; rows * cols];
    let at = |r: isize, c: isize| {
        // Off the grid counts as inside (the erosion leaves those neighbours out).
        r < 0
            || c < 0
            || r >= rows as isize
            || c >= cols as isize
            || set[(r * cols as isize + c) as usize]
    };
    for r in 0..rows as isize {
        for c in 0..cols as isize {
            if se.iter().all(|&(a, b)| at(r + a, c + b)) {
                for &(a, b) in se {
                    let (rr, cc) = (r + a, c + b);
                    if rr >= 0 && cc >= 0 && rr < rows as isize && cc < cols as isize {
                        out[(rr * cols as isize + cc) as usize] = true;
                    }
                }
            }
        }
    }
    out
}

#[test]
fn opening_matches_its_definition_and_is_an_idempotent_anti_extensive_filter() {
    let (rows, cols) = (24, 31);
    let mut g = SmallRng::seed_from_u64(9);
    let f: Vec<f64> = (0..rows * cols).map(|_| g.gen_range(0.0..1.0)).collect();
    let se = ellipse((2.0, 2.6));
    assert!(se.contains(&(0, 0)) && se.contains(&(2, 0)) && !se.contains(&(2, 2)));
    let o = opening(&f, rows, cols, &se);
    assert!(o.iter().zip(&f).all(|(a, b)| a <= b));
    assert_eq!(opening(&o, rows, cols, &se), o);
    let cl = closing(&f, rows, cols, &se);
    assert!(cl.iter().zip(&f).all(|(a, b)| a >= b));
    assert_eq!(closing(&cl, rows, cols, &se), cl);
    // Grey opening commutes with thresholding: each level set is the binary opening.
    for t in [0.3, 0.5, 0.8] {
        let set: Vec<bool> = f.iter().map(|&v| v >= t).collect();
        let want = naive_binary_opening(&set, rows, cols, &se);
        let got: Vec<bool> = o.iter().map(|&v| v >= t).collect();
        assert_eq!(got, want, "level {t}");
    }
}

#[test]
fn open_close_keeps_a_straight_edge_and_removes_a_narrow_bump() {
    let (rows, cols) = (40, 40);
    // A half-plane (rows >= 20) with a bump 2 px wide and 4 high on its edge, and a dent.
    let mut f: Vec<f64> = (0..rows * cols)
        .map(|i| if i / cols >= 20 { 1.0 } else { 0.0 })
        .collect();
    for r in 16..20 {
        f[r * cols + 10] = 1.0;
        f[r * cols + 11] = 1.0;
    }
    f[20 * cols + 30] = 0.0;
    // A disc of radius 2.5 px: its tips are 3 px wide, so it fits neither the bump nor the dent.
    let out = open_close(&f, rows, cols, (2.5, 2.5));
    let want: Vec<f64> = (0..rows * cols)
        .map(|i| if i / cols >= 20 { 1.0 } else { 0.0 })
        .collect();
    let diff: Vec<(usize, usize, f64)> = (0..rows * cols)
        .filter(|&i| out[i] != want[i])
        .map(|i| (i / cols, i % cols, out[i]))
        .collect();
    assert!(
        diff.is_empty(),
        "bump or dent left, or the edge moved: {diff:?}"
    );
}
