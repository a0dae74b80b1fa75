//! Each lever on a scene with only the effect it is for: a point target plus a tone, clicks,
//! noisy chirps; and a quiet recording that must come out unchanged.
use super::*;
use crate::pipeline::{run, Config};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

/// A point at (2, 42) cm, each echo at its exact two-way delay, amplitude 1; 24 chirps.
fn point_trace() -> (Vec<f64>, Acquisition) {
    let acq = Acquisition {
        start_s: Some(0.2),
        n_chirps: 24,
        ..Acquisition::default()
    };
    let fs = acq.sample_rate;
    let len = ((0.2 + acq.n_chirps as f64 * acq.period_s + 0.1) * fs) as usize;
    let mut rec = vec![0.0; len];
    for n in 0..acq.n_chirps {
        let x = acq.nominal_x(n);
        let r = m::sqrt((x - 0.02) * (x - 0.02) + 0.42 * 0.42);
        let t = 0.2 + n as f64 * acq.period_s + 2.0 * r / acq.sound_speed;
        acq.chirp.add_delayed(&mut rec, fs, t, 1.0);
    }
    (rec, acq)
}

fn gauss(rng: &mut SmallRng) -> f64 {
    let (u, v): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
    m::sqrt(-2.0 * u.ln()) * m::cos(core::f64::consts::TAU * v)
}

fn image(rec: &[f64], acq: &Acquisition, amb: AmbientConfig) -> (Vec<f64>, Config) {
    let mut cfg = Config::new(acq.clone());
    cfg.cancel.method = None;
    cfg.autofocus = None;
    cfg.ambient = amb;
    let out = run(rec, &cfg).unwrap();
    (out.image.data, cfg)
}

fn corr(a: &[f64], b: &[f64]) -> f64 {
    crate::metrics::correlation(a, b)
}

/// Quiet (the point alone, plus 16-bit-like white noise 60 dB under the echo): every lever on
/// changes nothing, bit for bit.
#[test]
fn a_quiet_recording_is_left_alone() {
    let (mut rec, acq) = point_trace();
    let mut rng = SmallRng::seed_from_u64(1);
    rec.iter_mut().for_each(|v| *v += 1e-3 * gauss(&mut rng));
    let mut fft = Fft::new();
    let (out, rep) = ambient(
        &rec,
        &acq,
        0.2,
        &Window::default_for(0.4),
        &AmbientConfig::all(),
        &mut fft,
    )
    .unwrap();
    assert!(out.is_none(), "{rep:?}");
    assert!(rep.weights.iter().all(|&w| w == 1.0) && rep.tones_hz.is_empty() && rep.excised == 0);
    assert!(
        rep.noise_db.iter().all(|d| d.abs() < 1.0),
        "{:?}",
        rep.noise_db
    );
}

/// A tone at 15 kHz (a multiple of 10 Hz: the same in every period), 20 dB over the echo: found
/// within a bin, notched, and the image comes back to the clean one.
#[test]
fn a_coherent_tone_is_found_and_removed() {
    let (clean, acq) = point_trace();
    let fs = acq.sample_rate;
    let mut rec = clean.clone();
    for (i, v) in rec.iter_mut().enumerate() {
        *v += 10.0 * m::sin(core::f64::consts::TAU * 15_000.0 * i as f64 / fs);
    }
    let mut fft = Fft::new();
    let only = AmbientConfig {
        tones: true,
        ..AmbientConfig::default()
    };
    let (_, rep) = ambient(&rec, &acq, 0.2, &Window::default_for(0.4), &only, &mut fft).unwrap();
    assert!(
        !rep.tones_hz.is_empty() && rep.tones_hz.iter().all(|f| (f - 15_000.0).abs() <= 190.0),
        "{:?}",
        rep.tones_hz
    );
    let (want, _) = image(&clean, &acq, AmbientConfig::default());
    let (off, _) = image(&rec, &acq, AmbientConfig::default());
    let (on, _) = image(&rec, &acq, only);
    let (c_off, c_on) = (corr(&want, &off), corr(&want, &on));
    assert!(
        c_on > 0.95 && c_on > c_off + 0.1,
        "off {c_off:.3}, on {c_on:.3}"
    );
}

/// Clicks (1 ms bursts of in-band noise 30 dB over the echo) inside six chirps' echo windows:
/// excised there and nowhere else; the image comes back.
#[test]
fn transients_are_excised() {
    let (clean, acq) = point_trace();
    let fs = acq.sample_rate;
    let mut rec = clean.clone();
    let mut rng = SmallRng::seed_from_u64(2);
    let hit = [3usize, 7, 11, 15, 19, 22];
    for &c in &hit {
        let t0 = ((0.2 + c as f64 * acq.period_s + 0.004) * fs) as usize;
        for i in 0..48 {
            rec[t0 + i] += 30.0 * gauss(&mut rng);
        }
    }
    let only = AmbientConfig {
        excise: true,
        ..AmbientConfig::default()
    };
    let mut fft = Fft::new();
    let (_, rep) = ambient(&rec, &acq, 0.2, &Window::default_for(0.4), &only, &mut fft).unwrap();
    assert!(
        (hit.len()..=2 * hit.len()).contains(&rep.excised),
        "{}",
        rep.excised
    );
    let (want, _) = image(&clean, &acq, AmbientConfig::default());
    let (off, _) = image(&rec, &acq, AmbientConfig::default());
    let (on, _) = image(&rec, &acq, only);
    let (c_off, c_on) = (corr(&want, &off), corr(&want, &on));
    assert!(c_on > 0.9 && c_on > c_off, "off {c_off:.3}, on {c_on:.3}");
}

/// Three chirps under loud noise (40 dB up) for a period around them (a passing noise), the rest
/// quiet: those three weighted down by their gap noise (under 0.1); every chirp that shares no gap
/// with them keeps weight 1.
#[test]
fn noisy_chirps_are_weighted_by_their_gaps() {
    let (mut rec, acq) = point_trace();
    let fs = acq.sample_rate;
    let mut rng = SmallRng::seed_from_u64(3);
    rec.iter_mut().for_each(|v| *v += 1e-2 * gauss(&mut rng));
    let loud = [5usize, 13, 20];
    let p = (acq.period_s * fs) as usize;
    for &c in &loud {
        // From 40 ms before its emission to 60 ms after: both its gaps, nobody else's both.
        let s = (0.2 * fs) as usize + c * p - 2 * p / 5;
        for v in rec[s..s + p].iter_mut() {
            *v += 2.0 * gauss(&mut rng);
        }
    }
    let only = AmbientConfig {
        weight: true,
        ..AmbientConfig::default()
    };
    let mut fft = Fft::new();
    let (_, rep) = ambient(&rec, &acq, 0.2, &Window::default_for(0.4), &only, &mut fft).unwrap();
    for (c, w) in rep.weights.iter().enumerate() {
        if loud.contains(&c) {
            assert!(*w < 0.1, "chirp {c}: {w}");
        } else if !loud.iter().any(|&l| l + 1 == c || c + 1 == l) {
            assert_eq!(*w, 1.0, "chirp {c}");
        }
    }
}

/// Too short a period for a gap is one clear error.
#[test]
fn no_gap_is_an_error() {
    let (mut rec, mut acq) = point_trace();
    acq.period_s = 0.0125;
    acq.n_chirps = 4;
    rec.truncate((0.26 * acq.sample_rate) as usize);
    let mut fft = Fft::new();
    let e = ambient(
        &rec,
        &acq,
        0.2,
        &Window::default_for(0.4),
        &AmbientConfig::all(),
        &mut fft,
    );
    assert!(e.is_err());
}
