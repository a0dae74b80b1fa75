//! The response: CSV, interpolation, filtering and the two estimators against known devices.
use super::measure::to_spectrum;
use super::model::apply_hermitian;
use super::*;
use crate::chirp::chirp_train;
use crate::fft::Fft;
use crate::{m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

#[test]
fn csv_round_trips_with_and_without_phase() {
    let r = Response::new(
        vec![10e3, 16e3, 22e3],
        vec![0.0, -6.5, 1.25],
        Some(vec![0.0, 0.5, -0.25]),
    )
    .unwrap();
    assert_eq!(Response::parse_csv(&r.to_csv()).unwrap(), r);
    let g = Response::new(vec![1.0, 2.0], vec![3.0, 4.0], None).unwrap();
    assert_eq!(Response::parse_csv(&g.to_csv()).unwrap(), g);
    let with_header = "freq_hz,gain_db\n# note\n\n100, -1\n200,2\n";
    assert_eq!(
        Response::parse_csv(with_header).unwrap().gain_db,
        vec![-1.0, 2.0]
    );
}

#[test]
fn csv_errors_name_the_problem() {
    let msg = |s: &str| Response::parse_csv(s).unwrap_err().to_string();
    assert!(msg("100,1\n200\n").contains("line 2"));
    assert!(msg("100,1\n200,abc\n").contains("`abc`"));
    assert!(msg("100,1\n100,2\n").contains("increase"));
    assert!(msg("100,1\n50,2\n").contains("increase"));
    assert!(msg("100,1\nNaN,2\n").contains("non-finite"));
    assert!(msg("100,1\n200,1,0.5\n").contains("columns"));
    assert!(msg("# only comments\n").contains("no data"));
    assert!(msg("1,2,3,4\n").contains("line 1"));
}

#[test]
fn interpolation_is_linear_in_db_and_phase_and_held_at_the_ends() {
    let r = Response::new(vec![1000.0, 2000.0], vec![0.0, -20.0], Some(vec![0.0, 1.0])).unwrap();
    assert!((r.gain_db_at(1500.0) + 10.0).abs() < 1e-12);
    assert!((r.phase_at(1250.0) - 0.25).abs() < 1e-12);
    assert_eq!(r.gain_db_at(10.0), 0.0);
    assert_eq!(r.gain_db_at(1e6), -20.0);
    let h = r.h(2000.0);
    assert!((h.norm() - 0.1).abs() < 1e-12 && (h.arg() - 1.0).abs() < 1e-12);
    assert_eq!(Response::flat().h(12345.0), C64::new(1.0, 0.0));
}

#[test]
fn parametric_dip_has_its_depth_width_and_tilt() {
    let p = Parametric {
        dip_depth_db: 10.0,
        dip_centre_hz: 16e3,
        dip_width_hz: 1e3,
        tilt_db_per_khz: 0.5,
        tilt_ref_hz: 16e3,
    };
    assert!((p.gain_db(16e3) + 10.0).abs() < 1e-12);
    assert!((p.gain_db(16.5e3) - (-5.0 + 0.25)).abs() < 1e-9);
    assert!((p.gain_db(26e3) - 5.0).abs() < 1e-6);
    let r = p.to_response(10e3, 22e3, 50.0).unwrap();
    assert_eq!(r.freq_hz.len(), 241);
    let (f, g) = r.deepest_dip(10e3, 22e3).unwrap();
    assert!((f - 16e3).abs() < 100.0 && g < -9.9);
    assert!(Parametric {
        dip_width_hz: 0.0,
        ..p
    }
    .to_response(10e3, 22e3, 50.0)
    .is_err());
}

#[test]
fn apply_response_scales_a_tone_by_its_gain() {
    let fs = 48_000.0;
    let r = Parametric::default().to_response(0.0, 24e3, 25.0).unwrap();
    let f = 16_000.0;
    let x: Vec<f64> = (0..4800)
        .map(|i| m::cos(2.0 * PI * f * i as f64 / fs))
        .collect();
    let y = apply_response(&r, &x, fs).unwrap();
    let rms = |v: &[f64]| m::sqrt(v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64);
    let gain = 20.0 * m::log10(rms(&y[1000..3800]) / rms(&x[1000..3800]));
    assert!(
        (gain - r.gain_db_at(f)).abs() < 0.1,
        "{gain} vs {}",
        r.gain_db_at(f)
    );
}

/// A circular fractional delay of a periodic signal of length n (FFT phase ramp).
fn delay(x: &[f64], d: f64) -> Vec<f64> {
    let mut fft = Fft::new();
    let mut b = to_spectrum(&mut fft, x);
    let n = b.len();
    for (k, v) in b.iter_mut().enumerate() {
        let kk = if k > n / 2 {
            k as f64 - n as f64
        } else {
            k as f64
        };
        *v *= if 2 * k == n {
            C64::new(m::cos(2.0 * PI * kk * d / n as f64), 0.0)
        } else {
            C64::from_polar(1.0, -2.0 * PI * kk * d / n as f64)
        };
    }
    fft.inverse(&mut b);
    b.iter().map(|v| v.re / n as f64).collect()
}

/// The same filter as `apply_response`, circular (the whole train is periodic).
fn filter_circular(r: &Response, x: &[f64], fs: f64) -> Vec<f64> {
    let mut fft = Fft::new();
    let mut b = to_spectrum(&mut fft, x);
    let n = b.len() as f64;
    apply_hermitian(&mut b, fs, |f| r.h(f));
    fft.inverse(&mut b);
    b.iter().map(|v| v.re / n).collect()
}

fn truth() -> Response {
    let p = Parametric {
        dip_depth_db: 8.0,
        dip_centre_hz: 16e3,
        dip_width_hz: 1200.0,
        tilt_db_per_khz: -0.4,
        tilt_ref_hz: 16e3,
    };
    let mut r = p.to_response(0.0, 24e3, 20.0).unwrap();
    r.normalise_median(10e3, 22e3);
    r
}

fn max_error_db(est: &Response, truth: &Response, lo: f64, hi: f64) -> f64 {
    (0..est.freq_hz.len())
        .filter(|&i| est.freq_hz[i] >= lo && est.freq_hz[i] <= hi)
        .map(|i| (est.gain_db[i] - truth.gain_db_at(est.freq_hz[i])).abs())
        .fold(0.0, f64::max)
}

#[test]
fn with_without_recovers_a_known_response() {
    let fs = 48_000.0;
    let w = WithWithout::default();
    let (p, periods) = (4800, 20);
    let train = chirp_train(
        &w.chirp,
        fs,
        w.period_s,
        periods,
        0.0,
        (p * periods) as f64 / fs,
    );
    // Common part: direct path (strong) and a room echo at 30 ms; the plate echo is 60 dB down.
    let common: Vec<f64> = train
        .iter()
        .zip(delay(&train, 0.03 * fs))
        .map(|(d, r)| d + 0.3 * r)
        .collect();
    let tau = 2.0 * 0.2 / 343.0;
    let echo = delay(&filter_circular(&truth(), &train, fs), tau * fs);
    let start = 1234.0;
    let with: Vec<f64> = delay(&common, start)
        .iter()
        .zip(delay(&echo, start))
        .map(|(c, e)| c + 1e-3 * e)
        .collect();
    // The plate-free take starts at another, fractional, point of the train.
    let without = delay(&common, start + 517.37);
    let est = estimate_with_without(&with, &without, fs, &w).unwrap();
    let err = max_error_db(&est, &truth(), 10.5e3, 21.5e3);
    assert!(err < 0.5, "max error {err} dB");
    let (f, _) = est.deepest_dip(10e3, 22e3).unwrap();
    assert!((f - 16e3).abs() <= 150.0, "dip at {f}");
    // Without the plate there is nothing to measure: the difference is (nearly) zero.
    assert!(matches!(
        estimate_with_without(&without, &without, fs, &w),
        Err(DspError::NoSignal(_))
    ));
}

#[test]
fn played_recorded_recovers_a_known_response_from_a_misaligned_period() {
    let fs = 48_000.0;
    let p = 48_001; // one sweep of 1 s + 1 sample, repeated, like the real played_sweep.wav
    let sweep: Vec<f64> = (0..p)
        .map(|i| {
            let t = i as f64 / fs;
            0.5 * m::cos(PI * 24_000.0 * t * t)
        })
        .collect();
    let mut played = vec![0.0; 4800];
    for _ in 0..4 {
        played.extend_from_slice(&sweep);
    }
    // The device: response + 3.3-sample latency, recording one period from an arbitrary point.
    let through = delay(&filter_circular(&truth(), &sweep, fs), 3.3);
    let rec: Vec<f64> = (0..p).map(|i| 0.8 * through[(i + 20_000) % p]).collect();
    let est = estimate_played_recorded(&played, &rec, fs, &EstimateOptions::default()).unwrap();
    let err = max_error_db(&est, &truth(), 10.0e3, 22e3);
    assert!(err < 0.3, "max error {err} dB");
}

#[test]
fn estimators_reject_bad_input() {
    let o = EstimateOptions::default();
    assert!(estimate_played_recorded(&[0.0; 10], &[0.0; 10], 48e3, &o).is_err());
    assert_eq!(
        estimate_played_recorded(&[f64::NAN; 1000], &[0.0; 100], 48e3, &o).unwrap_err(),
        DspError::NonFinite
    );
    assert!(estimate_played_recorded(&[1.0; 1000], &[1.0; 100], 30e3, &o).is_err());
    let w = WithWithout::default();
    assert!(estimate_with_without(&[0.0; 100], &[0.0; 100], 48e3, &w).is_err());
    assert!(matches!(
        estimate_with_without(&[0.0; 20000], &[0.0; 20000], 48e3, &w),
        Err(DspError::NoSignal(_))
    ));
    let bad = WithWithout {
        period_s: 0.10001,
        ..w
    };
    assert!(estimate_with_without(&[0.0; 20000], &[0.0; 20000], 48e3, &bad).is_err());
}

#[test]
fn range_kernel_of_a_flat_response_is_the_band_sinc() {
    let c = 343.0;
    let dy = 0.0015;
    let (k, centre) = range_kernel(&Response::flat(), 10e3, 22e3, dy, 31, c).unwrap();
    assert_eq!(centre, 15);
    assert_eq!(k[15], C64::new(1.0, 0.0));
    // First null of the sinc at c / (2 B) = 1.43 cm.
    let null = c / (2.0 * 12e3) / dy;
    let i = m::round(null) as usize;
    assert!(
        k[15 + i].norm() < 0.1 && k[15 - i].norm() < 0.1,
        "{}",
        k[15 + i].norm()
    );
    // The paper-like dip widens the main lobe and raises the sidelobes.
    let (kd, _) = range_kernel(&truth(), 10e3, 22e3, dy, 31, c).unwrap();
    let side = |k: &[C64]| k[15 + i + 2..].iter().map(|v| v.norm_sqr()).sum::<f64>();
    assert!(side(&kd) > 2.0 * side(&k));
}

#[test]
fn kernel_from_point_image_takes_the_peak_column() {
    let (rows, cols) = (9, 3);
    let mut img = vec![C64::new(0.0, 0.0); rows * cols];
    img[4 * cols + 1] = C64::new(0.0, 2.0);
    img[5 * cols + 1] = C64::new(1.0, 0.0);
    img[3 * cols + 2] = C64::new(0.5, 0.0);
    let (k, c) = kernel_from_point_image(&img, rows, cols, 5).unwrap();
    assert_eq!(c, 2);
    assert_eq!(k[2], C64::new(1.0, 0.0));
    assert!((k[3] - C64::new(0.0, -0.5)).norm() < 1e-12);
    assert_eq!(k[1], C64::new(0.0, 0.0));
    assert!(kernel_from_point_image(&img, rows, cols, 4).is_err());
}
