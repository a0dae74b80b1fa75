//! Measuring a response: [`estimate_played_recorded`] (a device recording its own periodic sweep)
//! and [`estimate_with_without`] (the paper's plate procedure).
use super::Response;
use crate::chirp::Chirp;
use crate::fft::Fft;
use crate::m;
use crate::{DspError, C64};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// Settings shared by the two estimators: band, smoothing and normalisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateOptions {
    /// Lowest frequency reported, Hz.
    pub f_lo: f64,
    /// Highest frequency reported, Hz.
    pub f_hi: f64,
    /// Smoothing band: the median of the per-bin gain (dB) over each band of this width, Hz.
    pub band_hz: f64,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        EstimateOptions {
            f_lo: 10_000.0,
            f_hi: 22_000.0,
            band_hz: 100.0,
        }
    }
}

impl EstimateOptions {
    fn validate(&self, fs: f64) -> Result<(), DspError> {
        if !(fs > 0.0 && fs.is_finite()) {
            return Err(DspError::InvalidParameter(format!(
                "sample rate must be > 0 (got {fs})"
            )));
        }
        if !(self.f_lo >= 0.0 && self.f_hi > self.f_lo && self.f_hi <= fs / 2.0) {
            return Err(DspError::InvalidParameter(format!(
                "band {} to {} Hz must be increasing and below Nyquist ({} Hz)",
                self.f_lo,
                self.f_hi,
                fs / 2.0
            )));
        }
        if !(self.band_hz > 0.0 && self.band_hz <= self.f_hi - self.f_lo) {
            return Err(DspError::InvalidParameter(format!(
                "smoothing band {} Hz is out of range",
                self.band_hz
            )));
        }
        Ok(())
    }
}

/// From the spectra of the output (`num`) and input (`den`) on an n-bin grid: the median gain of
/// |num/den| per band, at the band centres, normalised to a 0 dB median over the band.
///
/// Bins where the input is 60 dB below its in-band peak are skipped (no energy to measure with).
fn smooth_ratio(
    num: &[C64],
    den: &[C64],
    fs: f64,
    o: &EstimateOptions,
) -> Result<Response, DspError> {
    let n = num.len();
    let df = fs / n as f64;
    let bin = |f: f64| m::round(f / df) as usize;
    let peak = (bin(o.f_lo)..=bin(o.f_hi).min(n / 2))
        .map(|k| den[k].norm())
        .fold(0.0, f64::max);
    if peak == 0.0 {
        return Err(DspError::NoSignal(
            "the reference signal has no energy in the band".into(),
        ));
    }
    let bands = m::floor((o.f_hi - o.f_lo) / o.band_hz + 1e-9) as usize;
    let (mut f, mut g) = (Vec::new(), Vec::new());
    for b in 0..bands {
        let lo = o.f_lo + b as f64 * o.band_hz;
        let (k0, k1) = (
            m::ceil(lo / df) as usize,
            (m::ceil((lo + o.band_hz) / df) as usize).min(n / 2 + 1),
        );
        let mut v: Vec<f64> = (k0..k1)
            .filter(|&k| den[k].norm() > 1e-3 * peak && num[k].norm() > 0.0)
            .map(|k| 20.0 * m::log10(num[k].norm() / den[k].norm()))
            .collect();
        if let Some(med) = m::median(&mut v) {
            f.push(lo + 0.5 * o.band_hz);
            g.push(med);
        }
    }
    let mut r = Response::new(f, g, None)
        .map_err(|_| DspError::NoSignal("no frequency band holds both signals".into()))?;
    r.normalise_median(o.f_lo, o.f_hi);
    Ok(r)
}

/// Where `short` best matches inside `long`: the lag L in [0, len_long - len_short] maximising
/// |sum_n long[L + n] short[n]| (by FFT).
fn best_lag(fft: &mut Fft, long: &[f64], short: &[f64]) -> usize {
    let n = (long.len() + short.len()).next_power_of_two();
    let mut a: Vec<C64> = (0..n)
        .map(|i| C64::new(long.get(i).copied().unwrap_or(0.0), 0.0))
        .collect();
    let mut b: Vec<C64> = (0..n)
        .map(|i| C64::new(short.get(i).copied().unwrap_or(0.0), 0.0))
        .collect();
    fft.forward(&mut a);
    fft.forward(&mut b);
    a.iter_mut().zip(&b).for_each(|(x, y)| *x *= y.conj());
    fft.inverse(&mut a);
    let last = long.len() - short.len();
    (0..=last).fold(0, |best, l| {
        if a[l].norm() > a[best].norm() {
            l
        } else {
            best
        }
    })
}

/// The period of a periodic signal (autocorrelation peak beyond `min_lag`), if it is clearly periodic.
fn detect_period(fft: &mut Fft, x: &[f64], min_lag: usize) -> Option<usize> {
    let len = x.len();
    if len < 2 * min_lag + 2 {
        return None;
    }
    let n = (2 * len).next_power_of_two();
    let mut a: Vec<C64> = (0..n)
        .map(|i| C64::new(x.get(i).copied().unwrap_or(0.0), 0.0))
        .collect();
    fft.forward(&mut a);
    a.iter_mut().for_each(|v| *v = C64::new(v.norm_sqr(), 0.0));
    fft.inverse(&mut a);
    let k = (min_lag..=len / 2).fold(
        min_lag,
        |best, l| if a[l].re > a[best].re { l } else { best },
    );
    // Normalised by the overlap, a periodic signal's autocorrelation at its period is near 1.
    let score = a[k].re / a[0].re * len as f64 / (len - k) as f64;
    (a[0].re > 0.0 && score > 0.5).then_some(k)
}

pub(super) fn to_spectrum(fft: &mut Fft, x: &[f64]) -> Vec<C64> {
    let mut b: Vec<C64> = x.iter().map(|&v| C64::new(v, 0.0)).collect();
    fft.forward(&mut b);
    b
}

/// Response from a device recording its own played signal (a sweep, repeated back to back or not).
///
/// The recording is aligned on the played signal by cross-correlation. When the played signal is
/// periodic (period P, found by autocorrelation) and the recording spans at least one period, the
/// whole periods of the recording are averaged and compared with one period of the played signal:
/// in steady state the recording is the circular convolution of that period with the device's
/// impulse response, so the ratio of their P-point DFTs is exact. Otherwise the aligned stretch of
/// the played signal is used as it is (approximate at the edges). H = Rec/Played, smoothed and
/// normalised by [`EstimateOptions`]. Gain only: the phase of an in-room measurement is dominated
/// by the delay and the echoes and is not reported.
pub fn estimate_played_recorded(
    played: &[f64],
    recorded: &[f64],
    fs: f64,
    o: &EstimateOptions,
) -> Result<Response, DspError> {
    o.validate(fs)?;
    crate::error::check_finite(played)?;
    crate::error::check_finite(recorded)?;
    if recorded.len() < 64 || played.len() < recorded.len().min(64) {
        return Err(DspError::TooShort(
            "the played and recorded signals need at least 64 samples".into(),
        ));
    }
    let mut fft = Fft::new();
    let min_lag = m::ceil(0.05 * fs) as usize;
    let period = detect_period(&mut fft, played, min_lag).filter(|&p| p <= recorded.len());
    let (rec, seg_len) = match period {
        Some(p) => (average_periods(recorded, 0, p), p),
        None => (recorded.to_vec(), recorded.len()),
    };
    if played.len() < seg_len {
        return Err(DspError::TooShort(format!(
            "the played signal ({} samples) is shorter than the recording ({} samples) and not periodic",
            played.len(),
            recorded.len()
        )));
    }
    let lag = best_lag(&mut fft, played, &rec);
    let seg = &played[lag..lag + seg_len];
    let num = to_spectrum(&mut fft, &rec);
    let den = to_spectrum(&mut fft, seg);
    smooth_ratio(&num, &den, fs, o)
}

/// Mean of the whole periods of x (length p) starting at `start`.
fn average_periods(x: &[f64], start: usize, p: usize) -> Vec<f64> {
    let k = (x.len() - start) / p;
    let mut avg = vec![0.0; p];
    for j in 0..k {
        for (a, v) in avg.iter_mut().zip(&x[start + j * p..start + (j + 1) * p]) {
            *a += v / k as f64;
        }
    }
    avg
}

/// Settings of the paper's with/without-plate measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WithWithout {
    /// The transmitted chirp.
    pub chirp: Chirp,
    /// Chirp period, s (a whole number of samples).
    pub period_s: f64,
    /// Distance from the device to the plate, m.
    pub plate_range_m: f64,
    /// Speed of sound, m/s.
    pub sound_speed: f64,
    /// Band, smoothing and normalisation.
    pub estimate: EstimateOptions,
}

impl Default for WithWithout {
    fn default() -> Self {
        WithWithout {
            chirp: Chirp::default(),
            period_s: 0.1,
            plate_range_m: 0.2,
            sound_speed: 343.0,
            estimate: EstimateOptions {
                band_hz: 100.0,
                ..EstimateOptions::default()
            },
        }
    }
}

/// The paper's in-room procedure: recordings of the chirp train with and without a small plate.
///
/// Each recording is folded into one mean chirp period starting 5 ms before its direct path (found
/// by matched filtering, the strongest arrival). The plate-free mean is aligned on the plate one to a
/// fraction of a sample (circular cross-correlation, then the phase slope of the cross-spectrum; the
/// mean period is periodic, so the shift is exact), and subtracted: what remains is the plate's echo,
/// delayed by 2R/c. It is gated to [2R/c - 2 ms, 2R/c + T + 4 ms] (T the chirp length) to drop what
/// differs later (people, far echoes) and compared with the transmitted chirp: H = Echo/Chirp. The
/// plate is a point (its reflectivity flat over the band) at one range, so its 1/R^2 spreading and
/// reflectivity are one constant, removed with everything else by the 0 dB median normalisation.
pub fn estimate_with_without(
    with: &[f64],
    without: &[f64],
    fs: f64,
    w: &WithWithout,
) -> Result<Response, DspError> {
    w.estimate.validate(fs)?;
    w.chirp.validate(fs)?;
    crate::error::check_finite(with)?;
    crate::error::check_finite(without)?;
    let p = period_samples(w.period_s, fs)?;
    let tau = 2.0 * w.plate_range_m / w.sound_speed;
    if !(tau > 0.0 && tau + w.chirp.duration_s + 0.01 < w.period_s) {
        return Err(DspError::InvalidParameter(format!(
            "the plate echo (at {:.2} ms) must fall inside the chirp period",
            tau * 1e3
        )));
    }
    let mut fft = Fft::new();
    let pre = m::round(0.005 * fs) as usize;
    let a_w = fold_on_direct_path(&mut fft, with, &w.chirp, fs, p, pre)?;
    let a_wo = fold_on_direct_path(&mut fft, without, &w.chirp, fs, p, pre)?;
    let mut d_w = to_spectrum(&mut fft, &a_w);
    let mut d_wo = to_spectrum(&mut fft, &a_wo);
    align_spectrum(&mut fft, &d_w, &mut d_wo, fs, &w.estimate);
    d_w.iter_mut().zip(&d_wo).for_each(|(a, b)| *a -= b);
    fft.inverse(&mut d_w);
    let t0 = pre as f64 + (tau - 0.002) * fs;
    let t1 = pre as f64 + (tau + w.chirp.duration_s + 0.004) * fs;
    let echo: Vec<f64> = d_w
        .iter()
        .enumerate()
        .map(|(i, v)| v.re / p as f64 * gate(i as f64, t0, t1, 0.0005 * fs))
        .collect();
    let mut reference = vec![0.0; p];
    for (i, v) in w.chirp.samples(fs).into_iter().enumerate() {
        reference[(pre + i) % p] += v;
    }
    let num = to_spectrum(&mut fft, &echo);
    let den = to_spectrum(&mut fft, &reference);
    smooth_ratio(&num, &den, fs, &w.estimate)
}

fn period_samples(period_s: f64, fs: f64) -> Result<usize, DspError> {
    let p = period_s * fs;
    if !(p.is_finite() && p >= 16.0 && (p - m::round(p)).abs() < 1e-6) {
        return Err(DspError::InvalidParameter(format!(
            "chirp period {period_s} s must be a whole number of samples at {fs} Hz"
        )));
    }
    Ok(m::round(p) as usize)
}

/// A window equal to 1 on [t0, t1] with raised-cosine edges of length `edge` outside it.
fn gate(t: f64, t0: f64, t1: f64, edge: f64) -> f64 {
    if t >= t0 && t <= t1 {
        1.0
    } else if t < t0 && t > t0 - edge {
        0.5 * (1.0 + m::cos(PI * (t0 - t) / edge))
    } else if t > t1 && t < t1 + edge {
        0.5 * (1.0 + m::cos(PI * (t - t1) / edge))
    } else {
        0.0
    }
}

/// Mean chirp period of a recording, starting `pre` samples before its direct path.
fn fold_on_direct_path(
    fft: &mut Fft,
    x: &[f64],
    chirp: &Chirp,
    fs: f64,
    p: usize,
    pre: usize,
) -> Result<Vec<f64>, DspError> {
    let c = chirp.samples(fs);
    if x.len() < 2 * p + c.len() {
        return Err(DspError::TooShort(format!(
            "a recording needs at least two chirp periods ({} samples)",
            2 * p
        )));
    }
    let n = (x.len() + c.len()).next_power_of_two();
    let mut a: Vec<C64> = (0..n)
        .map(|i| C64::new(x.get(i).copied().unwrap_or(0.0), 0.0))
        .collect();
    let mut b: Vec<C64> = (0..n)
        .map(|i| C64::new(c.get(i).copied().unwrap_or(0.0), 0.0))
        .collect();
    fft.forward(&mut a);
    fft.forward(&mut b);
    a.iter_mut().zip(&b).for_each(|(u, v)| *u *= v.conj());
    fft.inverse(&mut a);
    let mut folded = vec![0.0; p];
    for (i, v) in a.iter().take(x.len()).enumerate() {
        folded[i % p] += v.norm();
    }
    if folded.iter().all(|&v| v == 0.0) {
        return Err(DspError::NoSignal("the recording holds no chirp".into()));
    }
    let direct = (0..p).fold(0, |best, i| if folded[i] > folded[best] { i } else { best });
    let start = (direct + p - pre % p) % p;
    Ok(average_periods(x, start, p))
}

/// Shifts the spectrum `b` (of a periodic signal) onto `a`: integer lag, then two phase-slope steps.
fn align_spectrum(fft: &mut Fft, a: &[C64], b: &mut [C64], fs: f64, o: &EstimateOptions) {
    let n = a.len();
    let mut xc: Vec<C64> = a.iter().zip(b.iter()).map(|(u, v)| u * v.conj()).collect();
    fft.inverse(&mut xc);
    let lag = (0..n).fold(0, |best, i| {
        if xc[i].norm() > xc[best].norm() {
            i
        } else {
            best
        }
    });
    let mut shift = if lag > n / 2 {
        lag as f64 - n as f64
    } else {
        lag as f64
    };
    let (k0, k1) = (
        m::ceil(o.f_lo * n as f64 / fs) as usize,
        (m::floor(o.f_hi * n as f64 / fs) as usize).min(n / 2),
    );
    for _ in 0..3 {
        // b = a delayed by d: arg a(k) conj(b(k) e^{-i w shift}) = w (d + shift); least squares in w.
        let (mut num, mut den) = (0.0, 0.0);
        for k in k0..=k1 {
            let w = 2.0 * PI * k as f64 / n as f64;
            let z = a[k] * (b[k] * C64::from_polar(1.0, -w * shift)).conj();
            let weight = z.norm();
            num += weight * w * z.arg();
            den += weight * w * w;
        }
        if den > 0.0 {
            shift -= num / den;
        }
    }
    for (k, v) in b.iter_mut().enumerate() {
        let kk = if k > n / 2 {
            k as f64 - n as f64
        } else {
            k as f64
        };
        let w = 2.0 * PI * kk / n as f64;
        // Keep the Nyquist bin real so the shifted signal stays real.
        *v *= if 2 * k == n {
            C64::new(m::cos(w * shift), 0.0)
        } else {
            C64::from_polar(1.0, -w * shift)
        };
    }
}
