//! Two-stage interference cancellation (the paper's section 3) and its baselines.
//!
//! Stage 1 ([`mod@stage1`]) subtracts the clean-space recording of the direct path,
//! aligned to every chirp and scaled per chirp (AGC). Stage 2 ([`mod@stage2`]) estimates
//! the channel of every chirp by least squares and removes the taps outside the target's range span
//! [d1, d2] (from the image window), i.e. what is left of the direct path plus the background.
//! The cancellation is reported as the paper measures it: the energy over the echo window (where an
//! echo from the image window can be) before over after; on a trace with no object it is the
//! interference suppression.
pub mod align;
pub mod stage1;
pub mod stage2;
pub mod tails;

use crate::cancel::stage1::stage1;
use crate::cancel::stage2::{ChannelFilter, GUARD, LAMBDA_REL};
use crate::dechirp::two_way;
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::{m, DspError};
use alloc::string::String;
use alloc::vec::Vec;

/// Which cancellation to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CancelMethod {
    /// Plain subtraction of the pre-recorded direct path.
    Sub,
    /// Least-squares channel estimation alone, removing taps outside the target's range span.
    Ce,
    /// Stage 1: aligned subtraction scaled per chirp (AGC).
    S1,
    /// Stage 1 then stage 2 (the default).
    S1S2,
}

/// What the cancellation did.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CancelReport {
    /// Method that ran.
    pub method: String,
    /// Energy over the echo window before over after, dB.
    pub cancellation_db: Option<f64>,
    /// Per-chirp AGC scale c of stage 1.
    pub agc_scale: Vec<f64>,
    /// Clock offset of the direct-path recording relative to the trace, ppm (stage 1).
    pub clock_offset_ppm: Option<f64>,
    /// RMS of the direct path's per-chirp timing about its line fit, samples (stage 1).
    pub timing_residual_rms_samples: Option<f64>,
    /// Whether stage 1 and stage 2 ran.
    pub stage1: bool,
    /// Whether stage 2 ran.
    pub stage2: bool,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// Delay span [d1, d2] (s, two-way path / c) of the image window for a speaker at `p`.
pub fn window_delays(acq: &Acquisition, p: [f64; 2], window: &Window) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for i in 0..=8 {
        for j in 0..=8 {
            let q = [
                window.x_m[0] + (window.x_m[1] - window.x_m[0]) * i as f64 / 8.0,
                window.y_m[0] + (window.y_m[1] - window.y_m[0]) * j as f64 / 8.0,
            ];
            let d = two_way(p, acq.mic_offset_m, q) / acq.sound_speed;
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    (lo, hi)
}

/// Energy of `x` over every chirp's echo window: from the earliest echo of the image window to the
/// end of the latest one.
pub fn echo_window_energy(x: &[f64], acq: &Acquisition, start_s: f64, window: &Window) -> f64 {
    let fs = acq.sample_rate;
    let mut e = 0.0;
    for (n, p) in acq.nominal_positions().into_iter().enumerate() {
        let (d1, d2) = window_delays(acq, p, window);
        let t = start_s + n as f64 * acq.period_s;
        let i0 = m::ceil((t + d1) * fs).max(0.0) as usize;
        let i1 = (m::floor((t + d2 + acq.chirp.duration_s) * fs).max(0.0) as usize).min(x.len());
        e += x[i0.min(i1)..i1].iter().map(|v| v * v).sum::<f64>();
    }
    e
}

/// Stage 2 over every chirp of `rec` in place: keeps the taps of [d1, d2] (plus a guard of three
/// range resolution cells) and removes all others up to 40 ms (or the next chirp). Each chirp's
/// channel is estimated against its own sweep (the waveform schedule).
pub fn stage2(
    rec: &mut [f64],
    acq: &Acquisition,
    start_s: f64,
    window: &Window,
    fft: &mut Fft,
) -> Result<(), DspError> {
    stage2_rows(rec, 0, acq, start_s, window, 0..acq.n_chirps, fft)
}

/// Samples of each period stage 2 models, from [`GUARD`] before the emission.
pub fn stage2_segment_len(acq: &Acquisition) -> usize {
    let fs = acq.sample_rate;
    let p = m::floor(acq.period_s * fs) as usize;
    // The model spans 40 ms of delay (6.8 m of path: table, walls, furniture); later echoes are
    // far outside any echo window and would only double the FFTs.
    let lc = acq.chirp.len_samples(fs);
    p.saturating_sub(2 * GUARD)
        .min(lc + m::ceil(0.04 * fs) as usize)
        .max(lc + 2 * GUARD)
}

/// [`stage2()`] over the chirps `rows` only, on a piece of the recording that starts at sample
/// `offset` of it (the per-period stream processor): the same per chirp, provided the piece holds
/// each chirp's whole segment.
pub fn stage2_rows(
    rec: &mut [f64],
    offset: usize,
    acq: &Acquisition,
    start_s: f64,
    window: &Window,
    rows: core::ops::Range<usize>,
    fft: &mut Fft,
) -> Result<(), DspError> {
    let fs = acq.sample_rate;
    let seg_len = stage2_segment_len(acq);
    let sweeps = acq.waveform.sweeps();
    let filters: Vec<ChannelFilter> = sweeps
        .iter()
        .map(|&sw| ChannelFilter::new_as(acq, sw, seg_len, LAMBDA_REL, fft))
        .collect();
    let guard = 3.0 / acq.chirp.bandwidth() * fs;
    let (mut buf, mut h) = (Vec::new(), Vec::new());
    let mut seg = alloc::vec![0.0; seg_len];
    let positions = acq.nominal_positions();
    for (n, &pos) in positions.iter().enumerate().take(rows.end).skip(rows.start) {
        let t = (start_s + n as f64 * acq.period_s) * fs;
        let i0 = m::floor(t) as i64 - GUARD as i64 - offset as i64;
        let frac = t - m::floor(t);
        for (j, v) in seg.iter_mut().enumerate() {
            let k = i0 + j as i64;
            *v = if k >= 0 && (k as usize) < rec.len() {
                rec[k as usize]
            } else {
                0.0
            };
        }
        let (d1, d2) = window_delays(acq, pos, window);
        let lo = GUARD as f64 + frac + d1 * fs - guard;
        let hi = GUARD as f64 + frac + d2 * fs + guard;
        filters[acq.waveform.sweep_index(n)]
            .remove_outside(&mut seg, lo, hi, fft, &mut buf, &mut h);
        for (j, v) in seg.iter().enumerate() {
            let k = i0 + j as i64;
            if k >= 0 && (k as usize) < rec.len() {
                rec[k as usize] = *v;
            }
        }
    }
    Ok(())
}

/// Stage 1 following the waveform schedule: with one sweep, [`stage1()`]; with `updown`, stage 1 on
/// the even (up) and the odd (down) chirps apart, each a train of period 2P against the direct-path
/// recording's chirps of the same sweep (the recording is made with the same schedule).
pub fn stage1_scheduled(
    rec: &mut [f64],
    cal: &[f64],
    acq: &Acquisition,
    start_s: f64,
    plain: bool,
    fft: &mut Fft,
) -> Result<stage1::Stage1Report, DspError> {
    if acq.waveform.sweeps().len() == 1 {
        return stage1(rec, cal, acq, start_s, plain, fft);
    }
    let mut all = stage1::Stage1Report {
        agc_scale: alloc::vec![0.0; acq.n_chirps],
        ..Default::default()
    };
    let parts = 2usize;
    let mut ppm = 0.0;
    for part in 0..parts {
        let n_sub = (acq.n_chirps + parts - 1 - part) / parts;
        let sub = Acquisition {
            n_chirps: n_sub,
            period_s: acq.period_s * parts as f64,
            waveform: crate::chirp::Waveform::only(acq.sweep(part)),
            ..acq.clone()
        };
        let r = stage1(
            rec,
            cal,
            &sub,
            start_s + part as f64 * acq.period_s,
            plain,
            fft,
        )?;
        for (j, c) in r.agc_scale.iter().enumerate() {
            all.agc_scale[part + parts * j] = *c;
        }
        ppm += r.clock_ppm / parts as f64;
        all.calibration_chirps += r.calibration_chirps;
        all.residual_rms_samples = all.residual_rms_samples.max(r.residual_rms_samples);
        all.warnings.extend(r.warnings);
    }
    all.clock_ppm = ppm;
    Ok(all)
}

/// Cancels interference in `rec` (first chirp emitted at `start_s`), using the clean-space
/// recording `direct` when given. Returns the cleaned recording.
pub fn cancel(
    rec: &[f64],
    direct: Option<&[f64]>,
    acq: &Acquisition,
    start_s: f64,
    window: &Window,
    method: CancelMethod,
    fft: &mut Fft,
) -> Result<(Vec<f64>, CancelReport), DspError> {
    acq.validate()?;
    window.validate()?;
    crate::error::check_finite(rec)?;
    let mut report = CancelReport {
        method: alloc::format!("{method:?}").to_lowercase(),
        ..Default::default()
    };
    let mut out = rec.to_vec();
    let wants_s1 = matches!(
        method,
        CancelMethod::Sub | CancelMethod::S1 | CancelMethod::S1S2
    );
    if wants_s1 {
        match direct {
            Some(d) => {
                let r =
                    stage1_scheduled(&mut out, d, acq, start_s, method == CancelMethod::Sub, fft)?;
                report.stage1 = true;
                report.agc_scale = r.agc_scale;
                report.clock_offset_ppm = Some(r.clock_ppm);
                report.timing_residual_rms_samples = Some(r.residual_rms_samples);
                report.warnings.extend(r.warnings);
            }
            None => report.warnings.push(
                "no direct-path recording (--direct, from `aim calibrate direct`): stage 1 skipped"
                    .into(),
            ),
        }
    }
    if matches!(method, CancelMethod::Ce | CancelMethod::S1S2) {
        stage2(&mut out, acq, start_s, window, fft)?;
        report.stage2 = true;
    }
    let before = echo_window_energy(rec, acq, start_s, window);
    let after = echo_window_energy(&out, acq, start_s, window);
    if before > 0.0 && after > 0.0 {
        report.cancellation_db = Some(10.0 * m::log10(before / after));
    }
    if out.iter().any(|v| !v.is_finite()) {
        return Err(DspError::NonFinite);
    }
    Ok((out, report))
}
