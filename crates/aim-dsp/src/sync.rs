//! Coarse chirp sync: where in a recording the chirp train starts, from its strongest arrival.
//!
//! The recording is matched-filtered with the chirp, the envelope folded over the chirp period (so all
//! chirps add up), and the folded peak taken as the direct speaker-to-mic path, which on a real device
//! is 3 to 4 orders of magnitude above any echo. A recording without a direct path (a simulated scene
//! of echoes only) needs its start from the sidecar or `--start-s`.
use crate::fft::Fft;
use crate::geometry::Acquisition;
use crate::{m, DspError, C64};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

/// Where the train starts and how clearly it stands out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyncResult {
    /// Emission time of the first chirp, s.
    pub start_s: f64,
    /// Folded peak over the folded median: how clearly the chirps stand out of the noise.
    pub peak_ratio: f64,
}

/// Envelope of the recording's correlation with the chirp (|analytic matched-filter output|).
pub fn correlation_envelope(rec: &[f64], acq: &Acquisition, fft: &mut Fft) -> Vec<f64> {
    let fs = acq.sample_rate;
    let tx = acq.chirp.samples(fs);
    let n = (rec.len() + tx.len()).next_power_of_two();
    let mut a = vec![C64::new(0.0, 0.0); n];
    let mut b = vec![C64::new(0.0, 0.0); n];
    for (x, &v) in a.iter_mut().zip(rec) {
        x.re = v;
    }
    for (x, &v) in b.iter_mut().zip(&tx) {
        x.re = v;
    }
    fft.forward(&mut a);
    fft.forward(&mut b);
    // Cross-correlation, keeping positive frequencies only (analytic output, so |.| is the envelope).
    for (i, (x, y)) in a.iter_mut().zip(&b).enumerate() {
        *x = if i > 0 && i < n / 2 {
            *x * y.conj() * 2.0
        } else {
            C64::new(0.0, 0.0)
        };
    }
    fft.inverse(&mut a);
    a.iter()
        .take(rec.len())
        .map(|v| v.norm() / n as f64)
        .collect()
}

/// Finds the emission time of the first chirp, assuming the strongest arrival is the direct path
/// of `direct_delay_s` (speaker-to-mic distance / c).
pub fn find_start(
    rec: &[f64],
    acq: &Acquisition,
    direct_delay_s: f64,
    fft: &mut Fft,
) -> Result<SyncResult, DspError> {
    acq.validate()?;
    crate::error::check_finite(rec)?;
    let energy: f64 = rec.iter().map(|v| v * v).sum();
    if rec.is_empty() || !(energy > 0.0) {
        return Err(DspError::NoSignal("the recording is silent".into()));
    }
    let fs = acq.sample_rate;
    let p = m::round(acq.period_s * fs) as usize;
    let span = (acq.n_chirps - 1) * p;
    if rec.len() <= span + acq.chirp.len_samples(fs) {
        return Err(DspError::TooShort(format!(
            "the recording lasts {:.2} s, shorter than {} chirps every {:.0} ms",
            rec.len() as f64 / fs,
            acq.n_chirps,
            acq.period_s * 1e3
        )));
    }
    let env = correlation_envelope(rec, acq, fft);
    let nfold = rec.len() - span;
    let fold: Vec<f64> = (0..nfold)
        .map(|j| (0..acq.n_chirps).map(|n| env[j + n * p]).sum())
        .collect();
    let (jmax, vmax) = fold
        .iter()
        .enumerate()
        .fold((0, 0.0), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
    let mut sorted = fold.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).unwrap_or(core::cmp::Ordering::Equal));
    let median = sorted[sorted.len() / 2].max(1e-300);
    let ratio = vmax / median;
    if ratio < 8.0 {
        return Err(DspError::NoSignal(format!(
            "no chirps found (the strongest folded correlation is only {ratio:.1} times its median)"
        )));
    }
    let frac = if jmax > 0 && jmax + 1 < fold.len() {
        let (a, b, c) = (fold[jmax - 1], fold[jmax], fold[jmax + 1]);
        let den = a - 2.0 * b + c;
        if den.abs() > 0.0 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    } else {
        0.0
    };
    Ok(SyncResult {
        start_s: (jmax as f64 + frac) / fs - direct_delay_s,
        peak_ratio: ratio,
    })
}
