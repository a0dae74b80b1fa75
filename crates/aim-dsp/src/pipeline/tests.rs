//! The chain's own contracts: a reused context gives what a fresh one gives, the cancellation
//! flag stops a run with a typed error, the full-band complex image only when asked for, and the
//! report's timing keys.
use super::*;
use crate::dechirp::DechirpMode;
use crate::geometry::Acquisition;
use crate::m;
use std::sync::atomic::Ordering;

/// A point at (2, 42) cm, each chirp's echo at its exact two-way delay (the mpga tests' scene).
fn point_trace() -> (std::vec::Vec<f64>, Acquisition) {
    let acq = Acquisition {
        start_s: Some(0.2),
        n_chirps: 24,
        ..Acquisition::default()
    };
    let fs = acq.sample_rate;
    let len = ((0.2 + acq.n_chirps as f64 * acq.period_s + 0.2) * fs) as usize;
    let mut rec = vec![0.0; len];
    for n in 0..acq.n_chirps {
        let x = acq.nominal_x(n);
        let r = m::sqrt((x - 0.02) * (x - 0.02) + 0.42 * 0.42);
        let t = 0.2 + n as f64 * acq.period_s + 2.0 * r / acq.sound_speed;
        acq.chirp.add_delayed(&mut rec, fs, t, 1.0);
    }
    (rec, acq)
}

fn config(acq: &Acquisition) -> Config {
    let mut cfg = Config::new(acq.clone());
    cfg.cancel.method = None;
    cfg.window.cols = 41;
    cfg.window.rows = 61;
    cfg
}

#[test]
fn a_reused_context_gives_the_fresh_runs_image() {
    let (rec, acq) = point_trace();
    let mut cfg = config(&acq);
    cfg.dechirp = DechirpMode::Paper; // so MPGA's quantisation table is cached and reused
    let fresh = run(&rec, &cfg).unwrap();
    let mut ctx = Context::new();
    let first = ctx.run(&rec, &cfg).unwrap();
    let again = ctx.run(&rec, &cfg).unwrap();
    assert_eq!(fresh.image, first.image);
    assert_eq!(first.image, again.image);
    // The image is of the point: its peak within a pixel of (2, 42) cm.
    let p = again.image.peak_position();
    let w = &cfg.window;
    assert!(
        (p[0] - 0.02).abs() <= w.dx() && (p[1] - 0.42).abs() <= w.dy(),
        "{p:?}"
    );
}

#[test]
fn the_cancel_flag_stops_the_run_until_resumed() {
    let (rec, acq) = point_trace();
    let cfg = config(&acq);
    let mut ctx = Context::new();
    ctx.cancel_flag().store(true, Ordering::Relaxed);
    assert_eq!(ctx.run(&rec, &cfg).unwrap_err(), DspError::Cancelled);
    ctx.resume();
    assert!(ctx.run(&rec, &cfg).is_ok());
}

#[test]
fn the_flag_is_shared_with_other_threads() {
    let (rec, acq) = point_trace();
    let cfg = config(&acq);
    let mut ctx = Context::new();
    let flag = ctx.cancel_flag();
    std::thread::spawn(move || flag.store(true, Ordering::Relaxed))
        .join()
        .unwrap();
    assert_eq!(ctx.run(&rec, &cfg).unwrap_err(), DspError::Cancelled);
}

#[test]
fn the_complex_image_only_when_asked_and_it_is_the_single_look() {
    let (rec, acq) = point_trace();
    let mut cfg = config(&acq);
    assert!(run(&rec, &cfg).unwrap().complex.is_none());
    cfg.complex = true;
    // The image before the denoise stage (whose default cut zeroes the background under its floor).
    cfg.denoise = crate::denoise::DenoiseConfig::with(crate::denoise::DenoiseMethod::None);
    cfg.looks = LooksConfig::new(3, 3);
    let multi = run(&rec, &cfg).unwrap();
    cfg.looks = LooksConfig::new(1, 1);
    let single = run(&rec, &cfg).unwrap();
    // The full-band image of a multi-look run is the single-look run's, whose magnitude it is.
    assert_eq!(multi.complex, single.complex);
    let mut mag = single.complex.unwrap().magnitude();
    apply_range_gain(&mut mag, acq.range_m);
    mag.normalise();
    let err = mag
        .data
        .iter()
        .zip(&single.image.data)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-12, "{err}");
}

#[test]
fn timings_keep_their_names_in_stage_order() {
    let (rec, mut acq) = point_trace();
    acq.start_s = None; // sync runs
    let cfg = config(&acq);
    let names: std::vec::Vec<std::string::String> = run(&rec, &cfg)
        .unwrap()
        .report
        .timings_ms
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    // "denoise": the image's floor is measured and reported even with the method off.
    assert_eq!(names, ["sync", "dechirp", "autofocus", "rma", "denoise"]);
}

/// A caller's own sync (the CLI's recording check) stands for the sync step: the same report and
/// the same image, bit for bit, as the run that syncs itself.
#[test]
fn a_known_sync_gives_the_syncing_runs_image() {
    let (mut rec, mut acq) = point_trace();
    // A direct path for sync to lock on (mic at the speaker: delay 0), 20 dB over the echo.
    for n in 0..acq.n_chirps {
        acq.chirp.add_delayed(
            &mut rec,
            acq.sample_rate,
            0.2 + n as f64 * acq.period_s,
            10.0,
        );
    }
    acq.start_s = None;
    let cfg = config(&acq);
    let own = run(&rec, &cfg).unwrap();
    let mut fft = crate::fft::Fft::new();
    let known =
        crate::sync::find_start(&rec, &acq, crate::sync::direct_delay_s(&acq), &mut fft).unwrap();
    assert!((known.start_s - 0.2).abs() < 1e-6, "{}", known.start_s);
    let reused = Context::new().run_synced(&rec, &cfg, &known).unwrap();
    assert_eq!(own.image.data, reused.image.data);
    assert_eq!(own.report.sync, reused.report.sync);
    assert_eq!(own.report.warnings, reused.report.warnings);
}

/// Back-projection's own rayon loop inside the parallel looks: on a pool of more threads than
/// cores, a thread waiting in it is handed another look, which must not find the first look's FFT
/// plans borrowed (it panicked, "already borrowed", in about a quarter of such runs). The image
/// equals one thread's.
#[test]
fn parallel_looks_with_back_projection_on_many_threads() {
    let (rec, acq) = point_trace();
    let mut cfg = config(&acq);
    cfg.former.method = Former::Bp;
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&rec, &cfg).unwrap().image);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(8)
        .build()
        .unwrap();
    for _ in 0..40 {
        let img = pool.install(|| run(&rec, &cfg).unwrap().image);
        assert_eq!(img.data, one.data);
    }
}

/// `--denoise sva` at one look: the complex look apodized before its magnitudes, so the point
/// keeps `elee`'s -3 dB widths (the same formed main lobe) with lower side lobes: along range by
/// default, lower still along both axes (`sva_cols`).
#[test]
fn sva_lowers_a_points_side_lobes_at_the_same_widths() {
    let (rec, acq) = point_trace();
    let mut cfg = Config::new(acq.clone());
    cfg.cancel.method = None;
    (cfg.looks.sub_bands, cfg.looks.sub_apertures) = (1, 1);
    let score = |m: DenoiseMethod, cols: bool| {
        let mut c = cfg.clone();
        c.denoise = crate::denoise::DenoiseConfig::with(m);
        c.denoise.sva_cols = cols;
        let out = run(&rec, &c).unwrap();
        let d = out.report.denoise.clone().unwrap();
        (crate::metrics::point_score(&out.image), d.apodized)
    };
    let (elee, a0) = score(DenoiseMethod::Elee, false);
    assert!(!a0);
    // Measured: ISLR y -11.6 -> -16.0 dB (range) and -24.9 (both), PSLR -12.9 -> -16.6 and
    // -24.6 dB, widths 1.51 x 1.35 cm -> the same (range) and 1.51 x 1.29 (both).
    for (cols, islr, pslr) in [(false, 3.0, 2.0), (true, 8.0, 6.0)] {
        let (sva, a1) = score(DenoiseMethod::Sva, cols);
        assert!(a1);
        assert!(
            (sva.width_x_m / elee.width_x_m - 1.0).abs() < 0.05
                && (sva.width_y_m / elee.width_y_m - 1.0).abs() < 0.05,
            "{sva:?} {elee:?}"
        );
        assert!(
            sva.islr_y_db < elee.islr_y_db - islr && sva.pslr_db < elee.pslr_db - pslr,
            "{cols}: {sva:?} {elee:?}"
        );
    }
}

/// The spare memory autofocus and the RMA borrow from the cleaned samples is only written before
/// it is read: filled with NaN (and long enough for both), the motion-corrected data, the
/// autofocus report and the image are bit for bit those of runs with memory of their own.
#[test]
fn the_spare_samples_memory_changes_nothing() {
    use crate::autofocus::testdata::{motion, synthetic};
    use crate::autofocus::{autofocus_cached, autofocus_in, AutofocusOptions, QuantisationCache};
    use crate::fft::Fft;
    use crate::rma::{rma, rma_in, RmaOptions};
    let acq = Acquisition::default();
    let window = crate::geometry::Window::default_for(acq.range_m);
    let before = synthetic(&[(0.03, 0.41, 1.0), (-0.05, 0.38, 0.6)], &motion(50, 0.002));
    let opts = AutofocusOptions::new(crate::autofocus::AutofocusMethod::Mpga);
    let mut fft = Fft::new();
    let mut own = before.clone();
    let r0 = autofocus_cached(
        &mut own,
        &acq,
        &window,
        &opts,
        &mut fft,
        &mut QuantisationCache::default(),
    )
    .unwrap();
    let mut spare =
        vec![crate::C64::new(f64::NAN, f64::NAN); 4 * before.spectra.data.len() + 200_000];
    let mut used = before.clone();
    let r1 = autofocus_in(
        &mut used,
        &acq,
        &window,
        &opts,
        &mut fft,
        &mut QuantisationCache::default(),
        &mut spare,
    )
    .unwrap();
    assert!(r0.motion_test.is_some_and(|t| t.motion), "the scene moves");
    let written = |s: &[crate::C64]| s.iter().filter(|v| !v.re.is_nan()).count();
    assert!(
        written(&spare) > 2 * before.spectra.data.len(),
        "the strips' bands went into the spare"
    );
    assert_eq!(r0, r1);
    assert_eq!(own.spectra.data, used.spectra.data);
    let s = own.to_spectra();
    let a = rma(&s, &acq, &window, &RmaOptions::default(), &mut fft).unwrap();
    spare
        .iter_mut()
        .for_each(|v| *v = crate::C64::new(f64::NAN, f64::NAN));
    let b = rma_in(
        &s,
        &acq,
        &window,
        &RmaOptions::default(),
        &mut fft,
        &mut spare,
    )
    .unwrap();
    assert!(
        written(&spare) >= s.data.len(),
        "the azimuth spectra went into the spare"
    );
    assert!(a.data.iter().all(|v| v.re.is_finite()));
    assert_eq!(a.data, b.data);
}
