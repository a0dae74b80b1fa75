//! Aligning a capture on its direct path: the speaker-to-mic arrival of every chirp is the
//! strongest peak of the recording's correlation with the chirp. Play and record are two streams
//! with no common clock start, so this is how the emission time of the first chirp (the sidecar's
//! `start_s`) and the stream delay are found.
use crate::capture::devices::CaptureError;
use aim_dsp::chirp::Chirp;
use aim_dsp::fft::Fft;
use aim_dsp::C64;

/// What the direct path says about a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// Chirp peaks found (each at least `threshold` of the strongest).
    pub chirps_found: usize,
    /// Chirp number of each peak counted from the first found (0, 1, 2, ... without gaps).
    pub indices: Vec<usize>,
    /// Sub-sample peak positions in the recording, samples.
    pub positions: Vec<f64>,
    /// Largest |spacing - nominal period| between consecutive integer peaks, samples.
    pub spacing_error_max: f64,
    /// Largest |spacing - nominal period| between consecutive sub-sample peaks, samples.
    pub spacing_error_max_fine: f64,
    /// Emission time of the first found chirp in the recording, s (sub-sample).
    pub start_s: f64,
    /// Recording position of the first chirp minus its position in the played signal, samples.
    pub delay_samples: f64,
    /// Smallest normalised correlation of a found peak with the chirp delayed to that peak's
    /// sub-sample position (1 = exact copy).
    pub ncc_min: f64,
}

/// Correlation of `x` with `t` at every lag 0..=x.len()-t.len(), by FFT, and its envelope (the
/// magnitude of the analytic correlation: smooth, and the same for a chirp played negated).
fn correlate(x: &[f64], t: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = (x.len() + t.len()).next_power_of_two();
    let mut a: Vec<C64> = x.iter().map(|&v| C64::new(v, 0.0)).collect();
    a.resize(n, C64::new(0.0, 0.0));
    let mut b: Vec<C64> = t.iter().map(|&v| C64::new(v, 0.0)).collect();
    b.resize(n, C64::new(0.0, 0.0));
    let mut fft = Fft::new();
    fft.forward(&mut a);
    fft.forward(&mut b);
    for (p, q) in a.iter_mut().zip(&b) {
        *p *= q.conj();
    }
    // The analytic correlation: positive frequencies doubled, negative ones dropped. Its real
    // part is the correlation itself (x and t are real), its magnitude the envelope.
    for (k, v) in a.iter_mut().enumerate() {
        if k > n / 2 {
            *v = C64::new(0.0, 0.0);
        } else if k > 0 && k < n / 2 {
            *v *= 2.0;
        }
    }
    fft.inverse(&mut a);
    let lags = x.len() + 1 - t.len();
    let c = a.iter().take(lags).map(|c| c.re / n as f64).collect();
    let e = a.iter().take(lags).map(|c| c.norm() / n as f64).collect();
    (c, e)
}

/// Finds every chirp of a train with period `period_s` in `rec` (rate `fs`), the first chirp
/// having been played `lead_in_s` after the start of the played signal. Peaks below `threshold`
/// times the strongest are taken as missing.
pub fn align(
    rec: &[f64],
    fs: f64,
    chirp: &Chirp,
    period_s: f64,
    max_chirps: usize,
    lead_in_s: f64,
    threshold: f64,
) -> Result<Alignment, CaptureError> {
    let t = chirp.samples(fs);
    if rec.len() < t.len() + 1 {
        return Err(CaptureError(
            "the recording is shorter than one chirp".into(),
        ));
    }
    let (c, env) = correlate(rec, &t);
    // Peaks are found on the envelope, then taken to the correlation's own peak next to it with
    // its sign out: a chirp played negated (`--waveform coded`) correlates at -peak, where the
    // largest positive value is a sidelobe a sample off.
    let (g, peak) = env
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| CaptureError("empty correlation".into()))?;
    if peak.is_nan() || peak <= 0.0 || !peak.is_finite() {
        return Err(CaptureError("no chirp in the recording (silence?)".into()));
    }
    let period = period_s * fs;
    let half = (period * 0.1).max(2.0);
    let mut peaks: Vec<(i64, usize)> = Vec::new(); // (m relative to the strongest, lag)
    let span = max_chirps as i64;
    for m in -span..=span {
        let centre = g as f64 + m as f64 * period;
        let lo = (centre - half).round();
        let hi = (centre + half).round();
        if hi < 0.0 || lo >= c.len() as f64 {
            continue;
        }
        let (lo, hi) = (lo.max(0.0) as usize, (hi as usize).min(c.len() - 1));
        let (k, v) = env[lo..=hi]
            .iter()
            .copied()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        if v >= threshold * peak {
            let ke = lo + k;
            let s = if c[ke] < 0.0 { -1.0 } else { 1.0 };
            let (a, b) = (ke.saturating_sub(1), (ke + 1).min(c.len() - 1));
            let kc = (a..=b)
                .max_by(|&i, &j| (s * c[i]).total_cmp(&(s * c[j])))
                .unwrap_or(ke);
            peaks.push((m, kc));
        }
    }
    // Keep at most `max_chirps`, the strongest-anchored run starting at the first found.
    let m0 = peaks.first().map_or(0, |p| p.0);
    peaks.retain(|p| p.0 - m0 < max_chirps as i64);
    // Energy of each window, for the normalised correlation.
    let mut pre = vec![0.0; rec.len() + 1];
    for (i, v) in rec.iter().enumerate() {
        pre[i + 1] = pre[i] + v * v;
    }
    let mut positions = Vec::with_capacity(peaks.len());
    let mut ncc_min = f64::INFINITY;
    for &(_, k) in &peaks {
        // The parabola through the peak with its sign taken out.
        let s = if c[k] < 0.0 { -1.0 } else { 1.0 };
        let fine = if k > 0 && k + 1 < c.len() {
            let (a, b, d) = (s * c[k - 1], s * c[k], s * c[k + 1]);
            let den = a - 2.0 * b + d;
            if den.abs() > 0.0 {
                k as f64 + (0.5 * (a - d) / den).clamp(-0.5, 0.5)
            } else {
                k as f64
            }
        } else {
            k as f64
        };
        positions.push(fine);
        // The correlation is taken with the chirp delayed by the peak's fraction of a sample
        // (evaluated analytically): at an integer lag a half-sample offset alone would cost a
        // chirp reaching 22 kHz at 44.1 kHz about half its correlation.
        let delta = fine - k as f64;
        let (mut dot, mut et) = (0.0, 0.0);
        for (i, v) in rec[k..k + t.len()].iter().enumerate() {
            let ti = chirp.value((i as f64 - delta) / fs);
            dot += v * ti;
            et += ti * ti;
        }
        let e = pre[k + t.len()] - pre[k];
        ncc_min = ncc_min.min(s * dot / (e * et).sqrt().max(f64::MIN_POSITIVE));
    }
    let mut err = 0.0f64;
    let mut err_fine = 0.0f64;
    for w in 0..peaks.len().saturating_sub(1) {
        let dm = (peaks[w + 1].0 - peaks[w].0) as f64;
        err = err.max(((peaks[w + 1].1 as f64 - peaks[w].1 as f64) - dm * period).abs());
        err_fine = err_fine.max(((positions[w + 1] - positions[w]) - dm * period).abs());
    }
    let first = positions[0];
    Ok(Alignment {
        chirps_found: peaks.len(),
        indices: peaks.iter().map(|p| (p.0 - m0) as usize).collect(),
        spacing_error_max: err,
        spacing_error_max_fine: err_fine,
        start_s: first / fs,
        delay_samples: first - lead_in_s * fs,
        ncc_min,
        positions,
    })
}

/// The least normalised correlation with the chirp ([`Alignment::ncc_min`]) of the peaks a
/// direct-path train is timed by: a loopback's is 0.99, hum's and noise's a few hundredths.
pub const TRAIN_NCC_MIN: f64 = 0.5;

/// The chirps `a` finds off their slots, with how far (samples, late positive): a spacing off
/// the nominal `period` (samples between found peaks) by more than `tol` is a step every later
/// chirp keeps (a starved output plays everything after it late), so the offsets are the sum of
/// those steps, and a drift of the clocks (well under `tol` a period) is not one. Chirp numbers
/// are counted from the first found one (the sidecar's `start_s`), `k` per period (one per
/// sweep of the schedule), under `n_chirps`; a chirp not found next to an offset one is taken
/// as off too (its place is not known). Steps at more than a quarter of the spacings are no
/// train of direct paths (noise or hum, where each period's strongest peak is anywhere, gave a
/// step at 19 of 19) and give none: a late output is an event, not every period. Nor do peaks
/// that are no chirp (the weakest correlating under [`TRAIN_NCC_MIN`]: hum's peaks line up a
/// whole number of its cycles apart and once jump by one).
pub fn off_slot(
    a: &Alignment,
    period: f64,
    k: usize,
    n_chirps: usize,
    tol: f64,
) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    let mut mark = |i: usize, d: f64| {
        for c in (i * k..(i + 1) * k).filter(|&c| c < n_chirps) {
            out.push((c, d));
        }
    };
    let n = a.positions.len().min(a.indices.len());
    let stepped = (1..n)
        .filter(|&w| {
            let di = (a.indices[w] - a.indices[w - 1]) as f64;
            (a.positions[w] - a.positions[w - 1] - di * period).abs() > tol
        })
        .count();
    // A NaN correlation is no chirp either.
    let chirp_like = a
        .ncc_min
        .partial_cmp(&TRAIN_NCC_MIN)
        .is_some_and(|o| o.is_ge());
    if stepped * 4 > n.saturating_sub(1) || !chirp_like {
        return out;
    }
    let mut off = 0.0f64;
    for w in 1..n {
        let (i0, i1) = (a.indices[w - 1], a.indices[w]);
        let step = a.positions[w] - a.positions[w - 1] - (i1 - i0) as f64 * period;
        let next = if step.abs() > tol { off + step } else { off };
        for i in i0 + 1..i1 {
            if off.abs() > tol || next.abs() > tol {
                mark(i, next);
            }
        }
        if next.abs() > tol {
            mark(i1, next);
        }
        off = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use aim_dsp::chirp::chirp_train;

    #[test]
    fn finds_a_delayed_train_exactly() {
        let fs = 44_100.0;
        let ch = Chirp::default();
        // A train whose first chirp is at 0.5 s + 1234 samples, plus a weak echo 2 ms later.
        let start = 0.5 + 1234.0 / fs;
        let mut x = chirp_train(&ch, fs, 0.1, 20, start, 3.0);
        let echo = chirp_train(&ch, fs, 0.1, 20, start + 0.002, 3.0);
        for (a, b) in x.iter_mut().zip(&echo) {
            *a += 0.01 * b;
        }
        let al = align(&x, fs, &ch, 0.1, 20, 0.5, 0.3).unwrap();
        assert_eq!(al.chirps_found, 20);
        assert_eq!(al.indices, (0..20).collect::<Vec<_>>());
        assert!(
            (al.delay_samples - 1234.0).abs() < 0.05,
            "{}",
            al.delay_samples
        );
        assert_eq!(al.spacing_error_max, 0.0);
        assert!(al.ncc_min > 0.99);
    }

    /// A `coded` train (chirps played negated by the code, the first among them) is found as the
    /// plain one: every chirp at the plain train's position, the correlation near 1 (the signed
    /// peak would take a sidelobe a sample off for the negated chirps).
    #[test]
    fn finds_a_sign_coded_train_as_a_plain_one() {
        use aim_dsp::chirp::{chirp_train_with, Waveform};
        for fs in [48_000.0, 44_100.0] {
            let ch = Chirp::default();
            let start = 0.5 + 321.3 / fs;
            let x = chirp_train_with(&ch, Waveform::Coded, fs, 0.1, 20, start, 3.0);
            assert!(Waveform::Coded.sign(0) < 0.0);
            let al = align(&x, fs, &ch, 0.1, 20, 0.5, 0.3).unwrap();
            let plain = align(
                &chirp_train(&ch, fs, 0.1, 20, start, 3.0),
                fs,
                &ch,
                0.1,
                20,
                0.5,
                0.3,
            )
            .unwrap();
            assert_eq!(al.chirps_found, 20);
            for (a, b) in al.positions.iter().zip(&plain.positions) {
                assert!((a - b).abs() < 1e-6, "{fs}: {a} against {b}");
            }
            assert!(
                (al.delay_samples - 321.3).abs() < 0.15,
                "{fs}: {}",
                al.delay_samples
            );
            assert!(
                (al.ncc_min - plain.ncc_min).abs() < 1e-9 && al.ncc_min > 0.95,
                "{fs}: {} against {}",
                al.ncc_min,
                plain.ncc_min
            );
        }
    }

    #[test]
    fn a_half_sample_offset_keeps_the_correlation_near_one() {
        // At 44.1 kHz the chirp's top is 50 Hz under Nyquist: half a sample off, the integer-lag
        // correlation is about 0.4; taken at the sub-sample peak it stays near 1.
        let fs = 44_100.0;
        let ch = Chirp::default();
        let start = 0.5 + 1234.5 / fs;
        let x = chirp_train(&ch, fs, 0.1, 20, start, 3.0);
        let al = align(&x, fs, &ch, 0.1, 20, 0.5, 0.3).unwrap();
        assert_eq!(al.chirps_found, 20);
        assert!(
            (al.delay_samples - 1234.5).abs() < 0.1,
            "{}",
            al.delay_samples
        );
        assert!(al.ncc_min > 0.95, "{}", al.ncc_min);
        let t = ch.samples(fs);
        let k = ((start * fs) as usize).min(x.len() - t.len());
        let dot: f64 = x[k..k + t.len()].iter().zip(&t).map(|(a, b)| a * b).sum();
        let e: f64 = x[k..k + t.len()].iter().map(|v| v * v).sum();
        let et: f64 = t.iter().map(|v| v * v).sum();
        assert!(
            dot / (e * et).sqrt() < 0.7,
            "integer lag {}",
            dot / (e * et).sqrt()
        );
    }

    /// A train whose output ran 210 samples (4.4 ms at 48 kHz, the delay measured on a starved
    /// capture) late from chirp 12 on: chirps 12-19 are off their slots by 210 samples and no
    /// other is; an on-time train has none, nor one whose clock drifts 50 ppm.
    #[test]
    fn chirps_played_late_are_found_off_their_slots() {
        let fs = 48_000.0;
        let ch = Chirp::default();
        let p = 0.1 * fs;
        let mut x = chirp_train(&ch, fs, 0.1, 20, 0.3, 2.5);
        let on = align(&x, fs, &ch, 0.1, 20, 0.3, 0.3).unwrap();
        assert!(off_slot(&on, p, 1, 20, 2.0).is_empty());
        let at = ((0.3 + 11.5 * 0.1) * fs) as usize;
        x.splice(at..at, std::iter::repeat_n(0.0, 210));
        let late = align(&x, fs, &ch, 0.1, 20, 0.3, 0.3).unwrap();
        let off = off_slot(&late, p, 1, 20, 2.0);
        assert_eq!(
            off.iter().map(|o| o.0).collect::<Vec<_>>(),
            (12..20).collect::<Vec<_>>()
        );
        assert!(off.iter().all(|o| (o.1 - 210.0).abs() < 0.1), "{off:?}");
        // Two sweeps a period (updown): both chirps of each late period.
        let two = off_slot(&late, p, 2, 40, 2.0);
        assert_eq!(two.first().map(|o| o.0), Some(24));
        assert_eq!(two.len(), 16);
        let drift = chirp_train(&ch, fs, 0.1 * (1.0 + 50e-6), 20, 0.3, 2.5);
        let d = align(&drift, fs, &ch, 0.1, 20, 0.3, 0.3).unwrap();
        assert!(off_slot(&d, p, 1, 20, 2.0).is_empty());
        // Peaks anywhere in their periods (the hostile suite's hum and white noise): no train.
        let mut noise = late.clone();
        for (i, q) in noise.positions.iter_mut().enumerate() {
            *q += ((i * 7919) % 400) as f64;
        }
        assert!(off_slot(&noise, p, 1, 20, 2.0).is_empty());
        // One step, but peaks that are no chirp (hum): none either.
        let mut hum = late.clone();
        hum.ncc_min = 0.05;
        assert!(off_slot(&hum, p, 1, 20, 2.0).is_empty());
        assert!(late.ncc_min >= TRAIN_NCC_MIN, "{}", late.ncc_min);
    }

    #[test]
    fn reports_a_missing_chirp_and_silence() {
        let fs = 48_000.0;
        let ch = Chirp::default();
        let mut x = chirp_train(&ch, fs, 0.1, 10, 0.3, 1.5);
        // Blank chirp 4.
        let i0 = ((0.3 + 0.4) * fs) as usize;
        x[i0 - 10..i0 + 600].iter_mut().for_each(|v| *v = 0.0);
        let al = align(&x, fs, &ch, 0.1, 10, 0.3, 0.3).unwrap();
        assert_eq!(al.chirps_found, 9);
        assert!(!al.indices.contains(&4));
        assert!(align(&vec![0.0; 10_000], fs, &ch, 0.1, 10, 0.3, 0.3).is_err());
    }
}
