//! The height stage against theory and a naive 3-D back-projection: analytic range spectra of
//! points at known 3-D positions (no simulator, no dechirp), so every effect but geometry is absent.
use super::former3d::{dist3, subband_images, subband_images_fast, two_way3};
use super::*;
use crate::C64;
use core::f64::consts::PI;
use proptest::prelude::*;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

const C: f64 = 343.0;

/// 50 speakers along x over `l`, at y = z = 0.
fn speakers(l: f64) -> Vec<[f64; 3]> {
    (0..50)
        .map(|n| [-0.5 * l + l * n as f64 / 49.0, 0.0, 0.0])
        .collect()
}

/// S(n, f) of point scatterers (x, y, z, amplitude) for a mic at speaker + `mic`, 10-22 kHz at
/// 100 Hz, plus complex white noise of standard deviation `noise` per sample.
fn spectra(
    spk: &[[f64; 3]],
    mic: [f64; 3],
    pts: &[[f64; 4]],
    noise: f64,
    seed: u64,
) -> RangeSpectra {
    let (f0, df, nf) = (10_000.0, 100.0, 121);
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut data = Vec::with_capacity(spk.len() * nf);
    for &s in spk {
        for k in 0..nf {
            let f = f0 + df * k as f64;
            let mut v = C64::new(0.0, 0.0);
            for p in pts {
                let r = two_way3(s, mic, [p[0], p[1], p[2]]);
                let ph = -2.0 * PI * f * r / C;
                v += C64::new(ph.cos(), ph.sin()) * p[3];
            }
            let g = || -> f64 {
                // Box-Muller.
                let (u, w): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
                (-2.0 * u.ln()).sqrt() * (2.0 * PI * w).cos()
            };
            let mut g = g;
            v += C64::new(g(), g()) * (noise / 2f64.sqrt());
            data.push(v);
        }
    }
    RangeSpectra {
        n_chirps: spk.len(),
        n_freq: nf,
        f_start: f0,
        df,
        data,
    }
}

/// The exact path difference (mic b minus mic a at the origin) of a point at height z seen at the
/// pixel of the same slant range, for the central chirp's speaker at the origin.
fn exact_path(b: f64, r: f64, z: f64) -> f64 {
    let (p, p0) = ([0.0, r, z], [0.0, (r * r + z * z).sqrt(), 0.0]);
    let m = [0.0, 0.0, b];
    (dist3(m, p) - dist3(m, p0)) - (dist3([0.0; 3], p) - dist3([0.0; 3], p0))
}

fn cfg() -> HeightConfig {
    HeightConfig {
        band_hz: [10_000.0, 22_000.0],
        decimate: 1,
        ..HeightConfig::default()
    }
}

fn window_around(x: f64, y: f64, half: f64, px: f64) -> Window {
    let n = (2.0 * half / px).round() as usize + 1;
    Window {
        x_m: [x - half, x + half],
        y_m: [y - half, y + half],
        cols: n,
        rows: n,
    }
}

/// The height at the brightest pixel, the map and that pixel's index.
fn peak_height(mic_b: [f64; 3], p: [f64; 3], spk: &[[f64; 3]], half: f64) -> (HeightMap, usize) {
    let a = spectra(spk, [0.0; 3], &[[p[0], p[1], p[2], 1.0]], 0.0, 1);
    let b = spectra(spk, mic_b, &[[p[0], p[1], p[2], 1.0]], 0.0, 1);
    let y_img = (p[1] * p[1] + p[2] * p[2]).sqrt();
    let w = window_around(p[0], y_img, half, 0.003);
    let map = height_map(
        &Channel {
            spectra: &a,
            mic: [0.0; 3],
        },
        &Channel {
            spectra: &b,
            mic: mic_b,
        },
        spk,
        &w,
        &cfg(),
    )
    .unwrap();
    let i = (0..map.magnitude.len())
        .max_by(|&i, &j| map.magnitude[i].total_cmp(&map.magnitude[j]))
        .unwrap();
    (map, i)
}

/// The formers' test scene: two 3-D points (heights +3 and -2 cm) seen over a 25 cm swipe by a
/// mic 14 cm above the speaker and 1 cm along the swipe; (speakers, mic, spectra).
fn two_points() -> (Vec<[f64; 3]>, [f64; 3], RangeSpectra) {
    let spk = speakers(0.25);
    let mic = [0.01, 0.0, 0.14];
    let pts = [[0.02, 0.40, 0.03, 1.0], [-0.03, 0.43, -0.02, 0.7]];
    let s = spectra(&spk, mic, &pts, 0.0, 1);
    (spk, mic, s)
}

/// The former equals the naive sum over chirps and every frequency, e^{+j 2 pi f tau} per
/// pixel, computed here without decimation or Horner's rule; decimating by 4 changes it by under 2 %.
#[test]
fn former_matches_a_naive_3d_backprojection() {
    let (spk, mic, s) = two_points();
    let w = Window {
        x_m: [-0.06, 0.06],
        y_m: [0.36, 0.48],
        cols: 13,
        rows: 13,
    };
    for (d, tol) in [(1usize, 1e-9), (4, 0.02)] {
        let (im, _) = subband_images(&s, &spk, mic, C, &w, [10_000.0, 22_000.0], 1, d).unwrap();
        let mut err: f64 = 0.0;
        let mut peak: f64 = 0.0;
        for r in 0..w.rows {
            for c in 0..w.cols {
                let p = [w.x(c), w.y(r), 0.0];
                let mut v = C64::new(0.0, 0.0);
                for (n, &sp) in spk.iter().enumerate() {
                    let tau = two_way3(sp, mic, p) / C;
                    for k in 0..s.n_freq {
                        let ph = 2.0 * PI * s.freq(k) * tau;
                        v += s.row(n)[k] * C64::new(ph.cos(), ph.sin());
                    }
                }
                // Decimation keeps the mean, not the sum, of each group of frequencies.
                let got = im[0].data[r * w.cols + c] * d as f64;
                err = err.max((got - v).norm());
                peak = peak.max(v.norm());
            }
        }
        assert!(
            err <= tol * peak,
            "decimate {d}: error {err:.3e} of peak {peak:.3e}"
        );
    }
}

/// The path difference between the mics is B z / R to first order (the physics), and the
/// full-band phase repeats every lambda R / B: 4.5 cm at 22 kHz, 9.8 cm at 10 kHz (R 0.4, B 0.14).
#[test]
fn path_difference_and_ambiguity_heights_follow_theory() {
    let (r, b) = (0.4, 0.14);
    for z in [-0.02, 0.005, 0.03] {
        let exact = (dist3([0.0, 0.0, b], [0.0, r, z]) - dist3([0.0, 0.0, b], [0.0, r, 0.0]))
            - (dist3([0.0; 3], [0.0, r, z]) - r);
        // Second order: the z^2 terms cancel between the mics only up to B^2 z / R^3 terms.
        assert!(
            (exact + b * z / r).abs() < 0.1 * (b * z / r).abs(),
            "z {z}: {exact}"
        );
    }
    let amb = |f: f64| C / f * r / b;
    assert!((amb(22_000.0) - 0.0445).abs() < 5e-4 && (amb(10_000.0) - 0.098).abs() < 5e-4);
}

/// The phase-difference estimator over `looks` looks reaches the Cramer-Rao bound
/// (1 - g^2) / (2 N g^2) within 25 % at high coherence (Monte Carlo, 3000 trials each; the excess is
/// small-sample, largest at 4 looks).
#[test]
fn phase_estimator_reaches_the_cramer_rao_bound() {
    let mut rng = SmallRng::seed_from_u64(7);
    let mut gauss = move || -> C64 {
        let (u, w): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
        let r = (-u.ln()).sqrt();
        C64::new(r * (2.0 * PI * w).cos(), r * (2.0 * PI * w).sin())
    };
    for (gamma, looks) in [(0.9f64, 16usize), (0.97, 9), (0.99, 4)] {
        let trials = 3000;
        let phi0: f64 = 0.7;
        let mut var = 0.0;
        for _ in 0..trials {
            let mut acc = C64::new(0.0, 0.0);
            for _ in 0..looks {
                let s = gauss();
                let (na, nb) = (gauss(), gauss());
                // Coherence gamma: signal power gamma / (1 - gamma) over unit noise.
                let g = (gamma / (1.0 - gamma)).sqrt();
                let a = s * g + na;
                let b = s * g * C64::new(phi0.cos(), phi0.sin()) + nb;
                acc += b * a.conj();
            }
            let e = (acc.arg() - phi0 + PI).rem_euclid(2.0 * PI) - PI;
            var += e * e / trials as f64;
        }
        let bound = (1.0 - gamma * gamma) / (2.0 * looks as f64 * gamma * gamma);
        let ratio = (var / bound).sqrt();
        assert!(
            (0.9..1.25).contains(&ratio),
            "gamma {gamma}, {looks} looks: std / bound {ratio:.3}"
        );
    }
    // The height bound scales as R / B: at 0.4 m, 14 cm, 16 kHz, coherence 0.9 and 4 looks, 1.7 mm.
    let z = crb_height_m(0.9, 4.0, 16_000.0, C, 0.4, 0.14);
    assert!((z - 1.67e-3).abs() < 0.02e-3, "{z}");
}

/// Only noise: no pixel is confident and the map says so.
#[test]
fn noise_alone_gives_no_coherent_scatterers() {
    let spk = speakers(0.25);
    let mic = [0.0, 0.0, 0.14];
    let a = spectra(&spk, [0.0; 3], &[], 1.0, 3);
    let b = spectra(&spk, mic, &[], 1.0, 4);
    let w = window_around(0.0, 0.4, 0.06, 0.003);
    let map = height_map(
        &Channel {
            spectra: &a,
            mic: [0.0; 3],
        },
        &Channel { spectra: &b, mic },
        &spk,
        &w,
        &cfg(),
    )
    .unwrap();
    assert!(
        map.confident < map.z_m.len() / 100,
        "{} confident",
        map.confident
    );
    let c = map.confident;
    assert!(
        c > 0
            || map
                .warnings
                .iter()
                .any(|w| w.contains("no coherent scatterers")),
        "{:?}",
        map.warnings
    );
}

/// Bad settings are typed errors, not panics.
#[test]
fn bad_settings_are_errors() {
    let spk = speakers(0.25);
    let a = spectra(&spk, [0.0; 3], &[[0.0, 0.4, 0.0, 1.0]], 0.0, 1);
    let w = window_around(0.0, 0.4, 0.03, 0.003);
    let ch = Channel {
        spectra: &a,
        mic: [0.0; 3],
    };
    assert!(
        height_map(&ch, &ch, &spk, &w, &cfg()).is_err(),
        "zero baseline"
    );
    let b = Channel {
        spectra: &a,
        mic: [0.0, 0.0, 0.1],
    };
    let one = HeightConfig {
        sub_bands: 1,
        ..cfg()
    };
    assert!(height_map(&ch, &b, &spk, &w, &one).is_err());
    assert!(height_map(&ch, &b, &spk[..10], &w, &cfg()).is_err());
    let refit = HeightConfig {
        refit_loss: -0.1,
        ..cfg()
    };
    assert!(height_map(&ch, &b, &spk, &w, &refit).is_err());
    // A mic 10 m beyond the object sees its range wavenumbers near zero: no band in common.
    let far = Channel {
        spectra: &a,
        mic: [0.0, 10.0, 0.0],
    };
    match height_map(&ch, &far, &spk, &w, &cfg()) {
        Err(e) => assert!(std::format!("{e}").contains("no common band"), "{e}"),
        Ok(m) => panic!("a map: {:?}", m.warnings),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// A point within the unambiguous interval gets its height at its brightest pixel, to 2 mm or
    /// 3 % of z, over baselines 2-30 cm, ranges 0.2-1.5 m and heights up to 0.85 of the interval
    /// (and half the range), including beyond the full-band phase's own ambiguity lambda R / B.
    #[test]
    fn heights_within_the_interval_are_right(
        b in 0.02f64..0.30, r in 0.2f64..1.5, frac in -0.85f64..0.85, x in -0.05f64..0.05
    ) {
        let spk = speakers(0.25);
        let mic = [0.0, 0.0, b];
        let half_path = C / (2.0 * 6_000.0); // sub-band centres 6 kHz apart (2 sub-bands)
        let z = (frac * half_path * r / b).clamp(-0.5 * r, 0.5 * r);
        prop_assume!(exact_path(b, r, z).abs() < 0.85 * half_path);
        let (map, i) = peak_height(mic, [x, r, z], &spk, 0.04);
        let got = map.z_m[i];
        prop_assert!(got.is_finite(), "no height at the peak: {:?}", map.warnings);
        let tol = 0.002f64.max(0.03 * z.abs());
        prop_assert!((got as f64 - z).abs() < tol, "z {z:.4} got {got:.4} (B {b:.3}, R {r:.2})");
    }

    /// A point beyond the interval is never shown with a wrong height at its peak: NaN and a
    /// warning (or, just past the nominal edge but inside the narrower common band's wider
    /// interval, its true height).
    #[test]
    fn heights_beyond_the_interval_are_flagged(
        b in 0.02f64..0.30, r in 0.2f64..1.5, frac in 1.15f64..1.6, sign in prop::bool::ANY
    ) {
        let got = beyond_case(b, r, frac, sign);
        prop_assume!(got.is_some());
        let (ok, why) = got.unwrap();
        prop_assert!(ok, "{}", why);
    }
}

/// A case outside CI's fixed proptest seed: just past the nominal interval (1.15 of it in path)
/// with a 28 cm baseline at 0.37 m, inside the common band's wider interval on its side, and
/// shown at its true height (-5.78 cm for -5.70): right, not a wrong wrap.
#[test]
fn a_point_inside_the_common_bands_wider_interval_is_shown_right() {
    let (ok, why) = beyond_case(
        0.278068158307574,
        0.3692549527727161,
        1.5024646973190343,
        false,
    )
    .expect("inside the domain");
    assert!(ok, "{why}");
}

/// [`heights_beyond_the_interval_are_flagged`]'s case: a point 1.15-1.6 unambiguous intervals up
/// (or down) for baseline `b` at range `r`; None when the case lies outside the property's
/// domain, else whether its peak is NaN with a "beyond" warning (or its true height, within
/// 5 mm), and what was seen.
fn beyond_case(b: f64, r: f64, frac: f64, sign: bool) -> Option<(bool, std::string::String)> {
    let half_path = C / (2.0 * 6_000.0);
    let z = frac * half_path * r / b * if sign { 1.0 } else { -1.0 };
    let d = exact_path(b, r, z).abs();
    if z.abs() >= 0.6 * r || d <= 1.15 * half_path || d >= 1.9 * half_path {
        return None;
    }
    let spk = speakers(0.25);
    // The window grows with range like the point's response (6 cm across at 1.5 m over this
    // swipe), so that the point covers under half of it as the contrast test assumes.
    let half = 0.04 * (r / 0.5).max(1.0);
    let (map, i) = peak_height([0.0, 0.0, b], [0.0, r, z], &spk, half);
    // The nominal interval above is the full band's; the common band is narrower when the mics'
    // geometries differ (a long baseline, a short range), which widens the estimator's own
    // interval: a point just past the nominal edge may lie inside it and be shown right. What
    // must never happen is a wrong height shown (issue 27's "beyond: a clear warning, not a
    // wrong height shown as right").
    let warned = map.z_m[i].is_nan() && map.warnings.iter().any(|w| w.contains("beyond"));
    let right = (f64::from(map.z_m[i]) - z).abs() < 0.005;
    let ok = warned || right;
    Some((
        ok,
        std::format!(
            "z {z:.4} shown as {} (B {b:.3}, R {r:.2}, coherence {:.3}, level {:.3}): {:?}",
            map.z_m[i],
            map.coherence[i],
            map.magnitude[i],
            map.warnings
        ),
    ))
}

/// The case outside CI's fixed proptest seed (NaN, but warned as "no coherent scatterers" instead
/// of "beyond"): not a decorrelation but the contrast test, which the point's response at 1.5 m,
/// wider than half the old fixed 8 cm window, failed at its own peak.
#[test]
fn a_far_point_beyond_the_interval_is_warned_as_beyond() {
    let (ok, why) = beyond_case(0.1477, 1.4924, 1.5773, true).expect("inside the domain");
    assert!(ok, "{why}");
}

/// The fast former (the back-projection engine's oversampled profiles) against the exact one, on
/// two sub-bands of two 3-D points seen from a mic 14 cm up: every pixel within 1 % of the peak,
/// and the interferometric quantity the height needs, the phase at the points' pixels, within
/// 0.01 rad.
#[test]
fn the_fast_former_matches_the_exact_one() {
    let (spk, mic, s) = two_points();
    let w = Window {
        x_m: [-0.06, 0.06],
        y_m: [0.36, 0.48],
        cols: 25,
        rows: 25,
    };
    let band = [10_000.0, 22_000.0];
    let (exact, ce) = subband_images(&s, &spk, mic, C, &w, band, 2, 4).unwrap();
    let mut fft = crate::fft::Fft::new();
    let (fast, cf) = subband_images_fast(&s, &spk, mic, C, &w, band, 2, 4, &mut fft).unwrap();
    assert_eq!(ce, cf);
    for (e, f) in exact.iter().zip(&fast) {
        let peak = e.data.iter().fold(0.0f64, |m, v| m.max(v.norm()));
        let err = e
            .data
            .iter()
            .zip(&f.data)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).norm()));
        assert!(err < 0.01 * peak, "max error {err} of peak {peak}");
        let i = (0..e.data.len())
            .max_by(|&i, &j| e.data[i].norm().total_cmp(&e.data[j].norm()))
            .unwrap();
        let dphi = (f.data[i] * e.data[i].conj()).arg();
        assert!(dphi.abs() < 0.01, "phase at the peak off by {dphi} rad");
    }
}

/// A rough plate tilted 30 degrees (400 random scatterers, heights -4.6 to +4.6 cm over 16 cm of
/// range at 0.4 m) in white noise, formed as `cfg` says: (RMS error, heights off by over 3 cm,
/// heights, mean coherence over the pixels with a height).
fn tilted_plate(cfg: &HeightConfig) -> (f64, usize, usize, f64) {
    let spk = speakers(0.25);
    let mic_b = [0.0, 0.0, 0.14];
    let t = 30f64.to_radians().tan();
    let mut rng = SmallRng::seed_from_u64(5);
    let pts: Vec<[f64; 4]> = (0..400)
        .map(|_| {
            let (x, y) = (rng.gen_range(-0.05..0.05), rng.gen_range(0.32..0.48));
            [x, y, (y - 0.4) * t, rng.gen_range(0.5..1.0)]
        })
        .collect();
    let a = spectra(&spk, [0.0; 3], &pts, 0.5, 11);
    let b = spectra(&spk, mic_b, &pts, 0.5, 12);
    let w = Window {
        x_m: [-0.12, 0.12],
        y_m: [0.26, 0.54],
        cols: 81,
        rows: 95,
    };
    // The plate's height at image range y' (slant range sqrt(y^2 + z^2) = y').
    let truth = |yp: f64| {
        let (qa, qb, qc) = (1.0 + t * t, -0.8 * t * t, 0.16 * t * t - yp * yp);
        ((-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa) - 0.4) * t
    };
    let chan = |s, mic| Channel { spectra: s, mic };
    let map = height_map(&chan(&a, [0.0; 3]), &chan(&b, mic_b), &spk, &w, cfg).unwrap();
    let shown: Vec<usize> = (0..map.z_m.len())
        .filter(|&i| map.z_m[i].is_finite())
        .collect();
    let e: Vec<f64> = shown
        .iter()
        .map(|&i| map.z_m[i] as f64 - truth(w.y(i / w.cols)))
        .collect();
    let n = e.len().max(1) as f64;
    let rms = (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
    let wrapped = e.iter().filter(|v| v.abs() > 0.03).count();
    let coh = shown.iter().map(|&i| map.coherence[i] as f64).sum::<f64>() / n;
    (rms, wrapped, e.len(), coh)
}

/// The tilted plate over the whole band (no common band, so that its pixels decorrelate):
/// pixel by pixel (35 of 1689 heights off by over 3 cm, RMS 1.3 cm) the sub-band envelope picks
/// neighbouring wraps on part of it (errors of a whole ambiguity height); resolving the wrap over
/// connected regions removes them (0 of 1792, RMS 0.39 cm).
#[test]
fn regions_resolve_the_wraps_of_a_tilted_surface() {
    let run = |regions: bool| {
        tilted_plate(&HeightConfig {
            regions,
            common_band: false,
            ..cfg()
        })
    };
    let (per_pixel, with) = (run(false), run(true));
    std::println!("per pixel {per_pixel:?}, regions {with:?}");
    assert!(
        per_pixel.1 > 0,
        "the scene must make some pixels wrap: {per_pixel:?}"
    );
    assert!(
        with.0 < 0.01 && with.1 * 4 < per_pixel.1,
        "{with:?} vs {per_pixel:?}"
    );
    assert!(
        with.2 * 10 >= per_pixel.2 * 8,
        "regions keep most heights: {with:?} vs {per_pixel:?}"
    );
}

/// Common bands (b's frequencies scaled by the ratio of the mics' range gradients) keep a rough
/// surface's two images coherent: on the tilted plate pixel by pixel the coherence rises and the
/// wraps that the whole band leaves go, first with the z = 0 plane's ratio, then with the
/// surface's own (its slope from the first pass): mean coherence 0.82 / 0.85 / 0.91, heights off
/// by over 3 cm 35 / 0 / 0, RMS 1.3 / 0.32 / 0.16 cm.
#[test]
fn common_bands_keep_a_rough_surface_coherent() {
    let run = |common_band: bool, refit_loss: f64| {
        tilted_plate(&HeightConfig {
            regions: false,
            common_band,
            refit_loss,
            ..cfg()
        })
    };
    let (whole, plane, surface) = (run(false, 1.0), run(true, 1.0), run(true, 0.05));
    std::println!("whole band {whole:?}, plane's bands {plane:?}, surface's {surface:?}");
    assert!(
        plane.3 > whole.3 + 0.01 && surface.3 > plane.3 + 0.01,
        "coherence: {surface:?} {plane:?} {whole:?}"
    );
    assert!(
        plane.1 * 4 < whole.1 && surface.1 <= plane.1 && surface.0 < 0.01,
        "{surface:?} {plane:?} {whole:?}"
    );
    assert!(surface.2 >= whole.2, "{surface:?} vs {whole:?}");
}

/// The refit forms only a part of the grid (the box around the bright pixels): there each
/// sub-band image is the whole grid's (the same pixels, delays and reference), to rounding.
#[test]
fn a_part_of_the_grid_is_formed_as_the_whole_grid_there() {
    let (spk, mic, s) = two_points();
    let w = window_around(0.0, 0.415, 0.06, 0.003);
    let d = former3d::Decimated::new(&s, &spk, mic, C, &w, 4).unwrap();
    let mut fft = crate::fft::Fft::new();
    let band = [10_000.0, 22_000.0];
    let (whole, _) = d.subband_images(&w, band, 2, &mut fft).unwrap();
    let (r0, c0, rows, cols) = (3, 5, 28, 16);
    let part = Window {
        x_m: [w.x(c0), w.x(c0 + cols - 1)],
        y_m: [w.y(r0), w.y(r0 + rows - 1)],
        cols,
        rows,
    };
    let (inner, _) = d.subband_images(&part, band, 2, &mut fft).unwrap();
    for (a, b) in whole.iter().zip(&inner) {
        let peak = a.data.iter().fold(0.0f64, |m, v| m.max(v.norm()));
        assert!(peak > 0.0);
        for r in 0..rows {
            for c in 0..cols {
                let (u, v) = (a.data[(r0 + r) * w.cols + c0 + c], b.data[r * cols + c]);
                assert!((u - v).norm() <= 1e-6 * peak, "pixel {r},{c}: {u} vs {v}");
            }
        }
    }
}

/// The refit's part: the bright pixels' box widened by the estimator's reach (the range
/// centroids' half-extent plus a window along range, one and a half windows across), clipped to
/// the grid; the whole grid when nothing is bright.
#[test]
fn the_refits_part_covers_the_bright_pixels_and_their_reach() {
    let w = window_around(0.0, 0.40, 0.10, 0.0025);
    let cfg = HeightConfig::default();
    let pixel = |bright: bool| estimate::HeightPixel {
        z_m: None,
        coherence: 0.0,
        level: 0.0,
        beyond: false,
        path_m: if bright { 0.0 } else { f64::NAN },
    };
    let mut px: Vec<_> = (0..w.rows * w.cols).map(|_| pixel(false)).collect();
    let whole = bright_part(&px, &w, &cfg);
    assert_eq!((whole.window, whole.row0, whole.col0), (w, 0, 0));
    // Two bright pixels: (row 40, col 30) and (row 50, col 45).
    px[40 * w.cols + 30] = pixel(true);
    px[50 * w.cols + 45] = pixel(true);
    let p = bright_part(&px, &w, &cfg);
    // Along range 0.025 + 0.015 m = 16 rows, across 0.0225 m = 9 columns at 2.5 mm.
    assert_eq!((p.row0, p.col0), (40 - 16, 30 - 9));
    assert_eq!(
        (p.window.rows, p.window.cols),
        (50 + 16 - 24 + 1, 45 + 9 - 21 + 1)
    );
    assert!((p.window.x_m[0] - w.x(21)).abs() < 1e-12 && (p.window.y_m[1] - w.y(66)).abs() < 1e-12);
    // Near the grid's edge the box is clipped to it.
    px[w.cols - 1] = pixel(true);
    let e = bright_part(&px, &w, &cfg);
    assert_eq!((e.row0, e.window.cols + e.col0), (0, w.cols));
}
