//! Image formation checked against independent references: back-projection from matched-filtered
//! spectra (no dechirp, no Stolt) and the theoretical resolution.
use aim_dsp::backprojection::{backproject, BpMode};
use aim_dsp::dechirp::dechirp;
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Window;
use aim_dsp::matched::matched_spectra;
use aim_dsp::metrics::{correlation, point_score};
use aim_dsp::pipeline::{run, Config};
use aim_dsp::rma::{rma, RmaOptions};
use aim_sim::{parse_scene, simulate};

fn scene(points: &[(f64, f64, f64)]) -> aim_sim::Scene {
    let mut t =
        String::from("name = \"pts\"\nseed = 3\n[output]\nformat = \"float32\"\npeak = 0.5\n");
    for (x, y, a) in points {
        t.push_str(&format!(
            "[[point]]\nx = {x}\ny = {y}\nreflectivity = {a}\n"
        ));
    }
    parse_scene(&t).unwrap()
}

/// RMA of the dechirped IF data against exact back-projection of matched-filter spectra.
fn rma_vs_bp(points: &[(f64, f64, f64)]) -> f64 {
    let sim = simulate(&scene(points)).unwrap();
    let acq = sim.acq.clone();
    let win = Window {
        x_m: [-0.2, 0.2],
        y_m: [0.275, 0.525],
        cols: 81,
        rows: 51,
    };
    let mut fft = Fft::new();
    let start = acq.start_s.unwrap();
    let ifm = dechirp(
        &sim.samples,
        &acq,
        start,
        &acq.nominal_positions(),
        &win,
        &mut fft,
    )
    .unwrap();
    let im_rma = rma(
        &ifm.to_spectra(),
        &acq,
        &win,
        &RmaOptions::default(),
        &mut fft,
    )
    .unwrap()
    .magnitude();
    let ms = matched_spectra(&sim.samples, &acq, start, &mut fft).unwrap();
    let im_bp = backproject(
        &ms,
        &acq.nominal_positions(),
        acq.mic_offset_m,
        acq.sound_speed,
        &win,
        BpMode::Exact,
        &mut fft,
    )
    .unwrap()
    .magnitude();
    let (pr, pb) = (im_rma.peak_position(), im_bp.peak_position());
    assert!(
        (pr[0] - pb[0]).abs() < 1.5e-3 && (pr[1] - pb[1]).abs() < 1.5e-3,
        "peaks {pr:?} vs {pb:?}"
    );
    correlation(&im_rma.data, &im_bp.data)
}

#[test]
fn rma_matches_backprojection_on_a_point() {
    let c = rma_vs_bp(&[(0.03, 0.42, 1.0)]);
    assert!(c >= 0.95, "normalised correlation {c}");
}

#[test]
fn rma_matches_backprojection_on_three_points() {
    let c = rma_vs_bp(&[(-0.08, 0.36, 1.0), (0.0, 0.42, 0.7), (0.10, 0.47, 0.5)]);
    assert!(c >= 0.95, "normalised correlation {c}");
}

#[test]
fn fast_backprojection_matches_exact() {
    let sim = simulate(&scene(&[(0.03, 0.42, 1.0)])).unwrap();
    let acq = sim.acq.clone();
    let win = Window {
        x_m: [-0.05, 0.1],
        y_m: [0.37, 0.47],
        cols: 31,
        rows: 21,
    };
    let mut fft = Fft::new();
    let ms = matched_spectra(&sim.samples, &acq, acq.start_s.unwrap(), &mut fft).unwrap();
    let p = acq.nominal_positions();
    let a = backproject(
        &ms,
        &p,
        [0.0; 2],
        acq.sound_speed,
        &win,
        BpMode::Exact,
        &mut fft,
    )
    .unwrap();
    let b = backproject(
        &ms,
        &p,
        [0.0; 2],
        acq.sound_speed,
        &win,
        BpMode::Oversampled(16),
        &mut fft,
    )
    .unwrap();
    let peak = a.data.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let err = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    assert!(
        err < 0.01 * peak,
        "oversampled BP differs by {err} of {peak}"
    );
}

#[test]
fn point_resolution_meets_theory() {
    // Theory at 0.42 m: cross-range 0.886 * lambda_c R / (2L) ~ 1.6 cm, range 0.886 c / 2B = 1.27 cm.
    let sim = simulate(&scene(&[(0.03, 0.42, 1.0)])).unwrap();
    let mut cfg = Config::new(sim.acq.clone());
    cfg.looks = aim_dsp::pipeline::LooksConfig::new(1, 1);
    let out = run(&sim.samples, &cfg).unwrap();
    let p = point_score(&out.image);
    assert!(p.width_x_m <= 0.0170, "x width {}", p.width_x_m);
    assert!(p.width_y_m <= 0.0145, "y width {}", p.width_y_m);
    assert!(
        p.width_y_m >= 0.0120,
        "y width {} beats the bandwidth limit: suspicious",
        p.width_y_m
    );
    let err = ((p.peak_m[0] - 0.03).powi(2) + (p.peak_m[1] - 0.42).powi(2)).sqrt();
    assert!(err <= 0.003, "peak error {err}");
    assert!(p.pslr_db < -10.0, "PSLR {}", p.pslr_db);
}

#[test]
fn works_at_44100_hz() {
    let mut s = scene(&[(0.0, 0.40, 1.0)]);
    s.acquisition.sample_rate = Some(44_100.0);
    let sim = simulate(&s).unwrap();
    let mut cfg = Config::new(sim.acq.clone());
    cfg.looks = aim_dsp::pipeline::LooksConfig::new(1, 1);
    let p = point_score(&run(&sim.samples, &cfg).unwrap().image);
    assert!(
        (p.peak_m[0]).abs() < 0.003 && (p.peak_m[1] - 0.40).abs() < 0.003,
        "{:?}",
        p.peak_m
    );
    assert!(p.width_y_m <= 0.0145, "y width {}", p.width_y_m);
}
