//! The earlier chirps' room tails (issue 18): how strong the reverberation of a chirp train is one
//! period later, measured from the recording itself (`aim calibrate room`).
//!
//! After the last chirp of a train nothing new is emitted, so the matched-filter power from then on
//! is the room's decay alone: its Schroeder backward integral gives the reverberation time, and the
//! power over the echo region one period after the last chirp, against the power over the last
//! chirp's own echo region, is the level at which the earlier chirps' tails land on the object.
use crate::cancel::window_delays;
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::{m, DspError};
use alloc::vec::Vec;

/// The decay is fitted from this long after the last chirp's emission, s (past the chirp, its
/// matched-filter support, and the room's strongest early reflections).
pub const DECAY_FROM_S: f64 = 0.03;

/// What the recording says about the room.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomEstimate {
    /// Reverberation time from the decay after the last chirp, s (None: too little decay).
    pub rt60_s: Option<f64>,
    /// Decay range the fit used, dB.
    pub fit_range_db: f64,
    /// Power over the echo region one period after the last chirp over the power over the last
    /// chirp's echo region, dB (None when the recording ends before it).
    pub tail_db: Option<f64>,
}

/// Measures the room from a chirp train whose first chirp is emitted at `start_s`.
pub fn measure(
    rec: &[f64],
    acq: &Acquisition,
    start_s: f64,
    window: &Window,
    fft: &mut Fft,
) -> Result<RoomEstimate, DspError> {
    acq.validate()?;
    crate::error::check_finite(rec)?;
    let fs = acq.sample_rate;
    // Only from just before the last chirp on (the envelope at a sample needs the samples after
    // it alone): times below are counted from `a`.
    let last_abs = start_s + (acq.n_chirps - 1) as f64 * acq.period_s;
    let a = (m::floor((last_abs - 0.01) * fs).max(0.0) as usize).min(rec.len());
    let env = crate::sync::correlation_envelope(&rec[a..], acq, fft);
    let pw: Vec<f64> = env.iter().map(|v| v * v).collect();
    let last = last_abs - a as f64 / fs;
    let pos = *acq
        .nominal_positions()
        .last()
        .ok_or_else(|| DspError::InvalidParameter("no chirps".into()))?;
    let (d1, d2) = window_delays(acq, pos, window);
    let sum = |t0: f64, t1: f64| -> Option<f64> {
        let (i0, i1) = (m::floor(t0 * fs) as usize, m::ceil(t1 * fs) as usize);
        (i1 <= pw.len() && i0 < i1).then(|| pw[i0..i1].iter().sum())
    };
    let echo = sum(last + d1, last + d2);
    let tail = sum(last + acq.period_s + d1, last + acq.period_s + d2);
    let tail_db = match (echo, tail) {
        (Some(e), Some(t)) if e > 0.0 && t > 0.0 => Some(10.0 * m::log10(t / e)),
        _ => None,
    };
    let i0 = m::ceil((last + DECAY_FROM_S) * fs) as usize;
    let (rt60_s, fit_range_db) = if i0 + 100 < pw.len() {
        fit_decay(&pw[i0..], fs)
    } else {
        (None, 0.0)
    };
    Ok(RoomEstimate {
        rt60_s,
        fit_range_db,
        tail_db,
    })
}

/// Reverberation time of a decaying power sequence: its Schroeder integral against the integral
/// of an exponential truncated where the recording ends (so the missing late part does not bend
/// the estimate), best over T in 0.02..5 s by least squares over the first 30 dB of the curve.
pub fn fit_decay(power: &[f64], fs: f64) -> (Option<f64>, f64) {
    let mut acc = 0.0;
    let mut e: Vec<f64> = power
        .iter()
        .rev()
        .map(|v| {
            acc += v;
            acc
        })
        .collect();
    e.reverse();
    let e0 = e[0];
    if !(e0 > 0.0) {
        return (None, 0.0);
    }
    // Every 48th point, down to 30 dB or the curve's last tenth (where it has no samples left).
    let n = e.len();
    let pts: Vec<(f64, f64)> = (0..n * 9 / 10)
        .step_by(48)
        .map(|i| {
            (
                i as f64 / fs,
                10.0 * m::log10(e[i].max(f64::MIN_POSITIVE) / e0),
            )
        })
        .filter(|p| p.1 >= -30.0)
        .collect();
    let range = pts.last().map_or(0.0, |p| -p.1);
    if pts.len() < 5 || range < 3.0 {
        return (None, range);
    }
    let tt = n as f64 / fs;
    let cost = |t60: f64| -> f64 {
        let k = 6.0 * core::f64::consts::LN_10 / t60; // power decays as e^{-k t}
        let den = 1.0 - m::exp(-k * tt);
        pts.iter()
            .map(|&(t, db)| {
                let model = 10.0 * m::log10(((m::exp(-k * t) - m::exp(-k * tt)) / den).max(1e-30));
                (model - db) * (model - db)
            })
            .sum()
    };
    // Golden-section on log T after a coarse scan.
    let mut best = (f64::INFINITY, 0.0);
    for i in 0..=200 {
        let t = 0.02 * m::exp(i as f64 / 200.0 * 5.52); // 0.02 .. 5 s
        let c = cost(t);
        if c < best.0 {
            best = (c, t);
        }
    }
    // A best T at the scan's end is no decay (a flat or rising power).
    if best.1 > 4.9 {
        return (None, range);
    }
    let (mut lo, mut hi) = (best.1 * 0.97, best.1 * 1.03);
    for _ in 0..40 {
        let (a, b) = (lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo));
        if cost(a) < cost(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    (Some(0.5 * (lo + hi)), range)
}

/// Shortest period (a multiple of 50 ms, at least `period_s`, at most 1 s) at which the earlier
/// chirps' tails fall `target_db` or more under the echo region, from the measured tail level at
/// `period_s` and the reverberation time (60 dB per RT60).
pub fn recommend_period(est: &RoomEstimate, period_s: f64, target_db: f64) -> Option<f64> {
    let (rt, tail) = (est.rt60_s?, est.tail_db?);
    let k0 = m::ceil(period_s / 0.05 - 1e-9) as usize;
    (k0..=20)
        .map(|k| k as f64 * 0.05)
        .find(|&p| tail - 60.0 * (p - period_s) / rt <= target_db + 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exponential_decay_gives_its_time_even_cut_short() {
        let fs = 48000.0;
        for t60 in [0.2, 0.5, 1.0] {
            let k = 6.0 * core::f64::consts::LN_10 / t60;
            // 0.3 s recorded: a 1 s decay is cut 18 dB down, which bends a plain Schroeder fit.
            let p: Vec<f64> = (0..(0.3 * fs) as usize)
                .map(|i| m::exp(-k * i as f64 / fs))
                .collect();
            let (t, _) = fit_decay(&p, fs);
            let t = t.unwrap();
            assert!((t / t60 - 1.0).abs() < 0.01, "{t60}: {t}");
        }
    }

    #[test]
    fn silence_and_flat_power_give_no_time() {
        assert_eq!(fit_decay(&[0.0; 1000], 48000.0).0, None);
        assert_eq!(fit_decay(&[1.0; 1000], 48000.0).0, None);
    }

    #[test]
    fn the_period_recommended_brings_the_tail_under_the_target() {
        let est = RoomEstimate {
            rt60_s: Some(0.6),
            fit_range_db: 20.0,
            tail_db: Some(0.0),
        };
        // 60 dB per 0.6 s: 10 dB per 100 ms; 20 dB under needs 200 ms more.
        let p = recommend_period(&est, 0.1, -20.0).unwrap();
        assert!((p - 0.3).abs() < 1e-9, "{p}");
        assert_eq!(recommend_period(&est, 0.1, -200.0), None);
    }
}
