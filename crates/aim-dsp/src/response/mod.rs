//! The combined speaker + microphone frequency response (the paper's section 5 and Figure 12).
//!
//! A [`Response`] is a gain in dB (and optionally a phase) sampled at increasing frequencies,
//! interpolated linearly in dB and phase in between and held constant beyond the ends. It comes
//! from a CSV file (`freq_hz,gain_db[,phase_rad]`, `#` comments), from a [`Parametric`] design
//! (a dip plus a tilt), or from a measurement: [`estimate_played_recorded`] (a device recording its
//! own periodic sweep) or [`estimate_with_without`] (the paper's plate procedure). The point response
//! that the Lasso focus needs follows from it by [`range_kernel`] or from a simulated point's image
//! by [`kernel_from_point_image`].
use crate::chirp::Chirp;
use crate::fft::Fft;
use crate::m;
use crate::{DspError, C64};
use alloc::format;
use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// A frequency response: gain (dB) and optional phase (rad) at strictly increasing frequencies (Hz).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Response {
    /// Frequencies, Hz, strictly increasing, finite.
    pub freq_hz: Vec<f64>,
    /// Gain at each frequency, dB.
    pub gain_db: Vec<f64>,
    /// Phase at each frequency, rad (None: zero phase).
    pub phase_rad: Option<Vec<f64>>,
}

impl Response {
    /// A checked response: same lengths, at least one point, finite values, increasing frequencies.
    pub fn new(
        freq_hz: Vec<f64>,
        gain_db: Vec<f64>,
        phase_rad: Option<Vec<f64>>,
    ) -> Result<Self, DspError> {
        let r = Response {
            freq_hz,
            gain_db,
            phase_rad,
        };
        r.validate()?;
        Ok(r)
    }

    /// A flat 0 dB response (the identity).
    pub fn flat() -> Self {
        Response {
            freq_hz: vec![0.0],
            gain_db: vec![0.0],
            phase_rad: None,
        }
    }

    /// Checks the invariants of [`Response::new`].
    pub fn validate(&self) -> Result<(), DspError> {
        let n = self.freq_hz.len();
        if n == 0 {
            return Err(DspError::TooShort(
                "a frequency response needs at least one point".into(),
            ));
        }
        if self.gain_db.len() != n || self.phase_rad.as_ref().is_some_and(|p| p.len() != n) {
            return Err(DspError::InvalidParameter(
                "response columns have different lengths".into(),
            ));
        }
        let values = self
            .freq_hz
            .iter()
            .chain(&self.gain_db)
            .chain(self.phase_rad.iter().flatten());
        if !values.clone().all(|v| v.is_finite()) {
            return Err(DspError::NonFinite);
        }
        if let Some(i) = (1..n).find(|&i| self.freq_hz[i] <= self.freq_hz[i - 1]) {
            return Err(DspError::InvalidParameter(format!(
                "response frequencies must increase: {} Hz follows {} Hz",
                self.freq_hz[i],
                self.freq_hz[i - 1]
            )));
        }
        Ok(())
    }

    /// Parses `freq_hz,gain_db[,phase_rad]` lines; `#` lines, blank lines and one leading
    /// `freq_hz,...` header are skipped. Every row must have the same number of columns.
    pub fn parse_csv(text: &str) -> Result<Self, DspError> {
        let (mut f, mut g, mut p) = (Vec::new(), Vec::new(), Vec::new());
        let mut cols = None;
        for (no, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty()
                || line.starts_with('#')
                || (f.is_empty() && line.starts_with("freq"))
            {
                continue;
            }
            let vals = parse_row(line, no + 1)?;
            if *cols.get_or_insert(vals.len()) != vals.len() {
                return Err(csv_error(
                    no + 1,
                    "has a different number of columns than the rows above",
                ));
            }
            f.push(vals[0]);
            g.push(vals[1]);
            if let Some(&ph) = vals.get(2) {
                p.push(ph);
            }
        }
        let phase = if cols == Some(3) { Some(p) } else { None };
        Response::new(f, g, phase).map_err(|e| match e {
            DspError::TooShort(_) => {
                DspError::TooShort("the response CSV holds no data rows".into())
            }
            other => other,
        })
    }

    /// Formats as CSV: a comment header, then `freq_hz,gain_db[,phase_rad]` rows.
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "# aim frequency response (speaker + microphone), gain relative to the median\n",
        );
        s.push_str(if self.phase_rad.is_some() {
            "# freq_hz,gain_db,phase_rad\n"
        } else {
            "# freq_hz,gain_db\n"
        });
        for i in 0..self.freq_hz.len() {
            s.push_str(&format!("{},{:.4}", self.freq_hz[i], self.gain_db[i]));
            if let Some(p) = &self.phase_rad {
                s.push_str(&format!(",{:.6}", p[i]));
            }
            s.push('\n');
        }
        s
    }

    /// Gain in dB at any frequency: linear between points, held beyond the ends.
    pub fn gain_db_at(&self, f: f64) -> f64 {
        interp(&self.freq_hz, &self.gain_db, f)
    }

    /// Phase in rad at any frequency (0 without a phase column).
    pub fn phase_at(&self, f: f64) -> f64 {
        self.phase_rad
            .as_ref()
            .map_or(0.0, |p| interp(&self.freq_hz, p, f))
    }

    /// Complex gain H(f) = 10^(gain/20) e^(i phase).
    pub fn h(&self, f: f64) -> C64 {
        C64::from_polar(libm::pow(10.0, self.gain_db_at(f) / 20.0), self.phase_at(f))
    }

    /// Median gain in dB over the points within [lo, hi] (None when no point lies there).
    pub fn median_db(&self, lo: f64, hi: f64) -> Option<f64> {
        let mut v: Vec<f64> = self.in_band(lo, hi).map(|i| self.gain_db[i]).collect();
        median(&mut v)
    }

    /// Shifts the gain so that its median over [lo, hi] is 0 dB.
    pub fn normalise_median(&mut self, lo: f64, hi: f64) {
        if let Some(med) = self.median_db(lo, hi) {
            self.gain_db.iter_mut().for_each(|g| *g -= med);
        }
    }

    /// Strongest minus weakest gain over [lo, hi], dB.
    pub fn spread_db(&self, lo: f64, hi: f64) -> f64 {
        let (mn, mx) = self
            .in_band(lo, hi)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), i| {
                (a.min(self.gain_db[i]), b.max(self.gain_db[i]))
            });
        if mx >= mn {
            mx - mn
        } else {
            0.0
        }
    }

    /// The weakest point over [lo, hi]: (frequency Hz, gain dB).
    pub fn deepest_dip(&self, lo: f64, hi: f64) -> Option<(f64, f64)> {
        self.in_band(lo, hi)
            .map(|i| (self.freq_hz[i], self.gain_db[i]))
            .fold(None, |best, p| match best {
                Some((_, g)) if g <= p.1 => best,
                _ => Some(p),
            })
    }

    fn in_band(&self, lo: f64, hi: f64) -> impl Iterator<Item = usize> + '_ {
        (0..self.freq_hz.len()).filter(move |&i| self.freq_hz[i] >= lo && self.freq_hz[i] <= hi)
    }
}

fn csv_error(line: usize, what: &str) -> DspError {
    DspError::InvalidParameter(format!("response CSV line {line} {what}"))
}

fn parse_row(line: &str, no: usize) -> Result<Vec<f64>, DspError> {
    let cells: Vec<&str> = line.split(',').map(str::trim).collect();
    if !(2..=3).contains(&cells.len()) {
        return Err(csv_error(
            no,
            "must be freq_hz,gain_db or freq_hz,gain_db,phase_rad",
        ));
    }
    cells
        .iter()
        .map(|c| match c.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(csv_error(no, "holds a non-finite number")),
            Err(_) => Err(csv_error(
                no,
                &format!("holds `{c}`, which is not a number"),
            )),
        })
        .collect()
}

/// Linear interpolation in a table with increasing `xs`, constant beyond the ends.
fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let i = xs.partition_point(|&v| v <= x);
    let (x0, x1) = (xs[i - 1], xs[i]);
    ys[i - 1] + (ys[i] - ys[i - 1]) * (x - x0) / (x1 - x0)
}

/// Median (sorts in place); None for an empty slice.
fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// A parametric response: a Gaussian dip (in dB) plus a linear tilt (zero phase).
///
/// gain(f) = -depth exp(-4 ln2 ((f - centre)/width)^2) + tilt (f - tilt_ref)/1000, so `width` is the
/// dip's full width at half its depth.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Parametric {
    /// Dip depth, dB (positive = a dip).
    pub dip_depth_db: f64,
    /// Dip centre, Hz.
    pub dip_centre_hz: f64,
    /// Dip full width at half depth, Hz.
    pub dip_width_hz: f64,
    /// Tilt, dB per kHz (positive: louder at high frequencies).
    pub tilt_db_per_khz: f64,
    /// Frequency where the tilt is 0 dB, Hz.
    pub tilt_ref_hz: f64,
}

impl Default for Parametric {
    /// Paper-like (Figure 12, Samsung S7): a 12 dB dip at 16 kHz, 1.5 kHz wide, and a mild tilt.
    fn default() -> Self {
        Parametric {
            dip_depth_db: 12.0,
            dip_centre_hz: 16_000.0,
            dip_width_hz: 1_500.0,
            tilt_db_per_khz: -0.3,
            tilt_ref_hz: 16_000.0,
        }
    }
}

impl Parametric {
    /// Gain in dB at f.
    pub fn gain_db(&self, f: f64) -> f64 {
        let u = (f - self.dip_centre_hz) / self.dip_width_hz.max(f64::MIN_POSITIVE);
        -self.dip_depth_db * m::exp(-4.0 * core::f64::consts::LN_2 * u * u)
            + self.tilt_db_per_khz * (f - self.tilt_ref_hz) / 1000.0
    }

    /// Sampled every `step_hz` from `lo_hz` to `hi_hz` as a [`Response`].
    pub fn to_response(&self, lo_hz: f64, hi_hz: f64, step_hz: f64) -> Result<Response, DspError> {
        let finite = [
            self.dip_depth_db,
            self.dip_centre_hz,
            self.dip_width_hz,
            self.tilt_db_per_khz,
            self.tilt_ref_hz,
        ];
        if !finite.iter().all(|v| v.is_finite()) || self.dip_width_hz <= 0.0 {
            return Err(DspError::InvalidParameter(
                "parametric response needs finite values and a width > 0".into(),
            ));
        }
        if !(step_hz > 0.0 && hi_hz > lo_hz && (hi_hz - lo_hz) / step_hz < 1e7) {
            return Err(DspError::InvalidParameter(
                "parametric response grid must have lo < hi and step > 0".into(),
            ));
        }
        let n = m::floor((hi_hz - lo_hz) / step_hz) as usize + 1;
        let f: Vec<f64> = (0..n).map(|i| lo_hz + i as f64 * step_hz).collect();
        let g = f.iter().map(|&x| self.gain_db(x)).collect();
        Response::new(f, g, None)
    }
}

/// Filters a real signal through H(f) (linear convolution: zero padded to a power of two >= 2 n).
///
/// H is applied with Hermitian symmetry, so the output is real; a zero-phase H is non-causal
/// (centred), as a measured response with its delay removed is.
pub fn apply_response(resp: &Response, x: &[f64], fs: f64) -> Result<Vec<f64>, DspError> {
    crate::error::check_finite(x)?;
    if !(fs > 0.0 && fs.is_finite()) {
        return Err(DspError::InvalidParameter(format!(
            "sample rate must be > 0 (got {fs})"
        )));
    }
    if x.is_empty() {
        return Ok(Vec::new());
    }
    let n = (2 * x.len()).next_power_of_two();
    let mut buf: Vec<C64> = (0..n)
        .map(|i| C64::new(x.get(i).copied().unwrap_or(0.0), 0.0))
        .collect();
    let mut fft = Fft::new();
    fft.forward(&mut buf);
    apply_hermitian(&mut buf, fs, |f| resp.h(f));
    fft.inverse(&mut buf);
    Ok(buf[..x.len()].iter().map(|v| v.re / n as f64).collect())
}

/// Multiplies a spectrum of length n by h(f) on bins 0..=n/2 and conj(h) on their mirror.
fn apply_hermitian(buf: &mut [C64], fs: f64, h: impl Fn(f64) -> C64) {
    let n = buf.len();
    for k in 0..=n / 2 {
        let hk = h(k as f64 * fs / n as f64);
        buf[k] *= hk;
        if k != 0 && k != n - k {
            buf[n - k] *= hk.conj();
        }
    }
}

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
        if let Some(med) = median(&mut v) {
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

fn to_spectrum(fft: &mut Fft, x: &[f64]) -> Vec<C64> {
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

/// The 1-D range point response of an image with rows `dy_m` apart, from a response over [f_lo, f_hi].
///
/// p(m) = sum over f in the band of H(f) exp(i 4 pi (f - fc) m dy / c), on a 10 Hz grid, fc the
/// band centre (a flat-weighted band, as a dechirped linear chirp gives): the image of a point at row 0 seen
/// `m` rows away, baseband about fc (the phase of a point's pixel is arbitrary, so the kernel is
/// normalised to 1 + 0i at its centre tap). `taps` odd; the centre tap index is `taps / 2`. Use
/// [`kernel_from_point_image`] instead when the imaging chain's own phase convention matters.
pub fn range_kernel(
    resp: &Response,
    f_lo: f64,
    f_hi: f64,
    dy_m: f64,
    taps: usize,
    c: f64,
) -> Result<(Vec<C64>, usize), DspError> {
    if !(f_lo > 0.0 && f_hi > f_lo && dy_m > 0.0 && c > 0.0) || taps == 0 || taps > 100_000 {
        return Err(DspError::InvalidParameter(
            "range kernel needs 0 < f_lo < f_hi, dy > 0, c > 0, taps >= 1".into(),
        ));
    }
    let fc = 0.5 * (f_lo + f_hi);
    let nf = m::ceil((f_hi - f_lo) / 10.0) as usize + 1;
    let hs: Vec<(f64, C64)> = (0..nf)
        .map(|i| {
            let f = f_lo + (f_hi - f_lo) * i as f64 / (nf - 1).max(1) as f64;
            (f, resp.h(f))
        })
        .collect();
    let half = taps / 2;
    let k: Vec<C64> = (0..taps)
        .map(|t| {
            let mm = t as f64 - half as f64;
            hs.iter()
                .map(|&(f, h)| h * C64::from_polar(1.0, 4.0 * PI * (f - fc) * mm * dy_m / c))
                .sum::<C64>()
        })
        .collect();
    normalise_centre(k, half)
}

fn normalise_centre(k: Vec<C64>, centre: usize) -> Result<(Vec<C64>, usize), DspError> {
    let c0 = k[centre];
    if c0.norm() == 0.0 || !c0.re.is_finite() || !c0.im.is_finite() {
        return Err(DspError::NoSignal(
            "the point response is zero at its centre".into(),
        ));
    }
    Ok((k.iter().map(|v| v / c0).collect(), centre))
}

/// The point response from the image of one simulated point (row-major, rows = y): the column
/// through the brightest pixel, `taps` rows centred on it (zero beyond the image), scaled so the
/// centre tap is 1 + 0i. This is the paper's way: a point simulated through the measured response.
pub fn kernel_from_point_image(
    image: &[C64],
    rows: usize,
    cols: usize,
    taps: usize,
) -> Result<(Vec<C64>, usize), DspError> {
    if rows == 0 || cols == 0 || rows.checked_mul(cols) != Some(image.len()) {
        return Err(DspError::InvalidParameter(
            "point image size does not match rows x cols".into(),
        ));
    }
    if !image.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
        return Err(DspError::NonFinite);
    }
    if taps % 2 != 1 {
        return Err(DspError::InvalidParameter(format!(
            "kernel taps must be odd (got {taps})"
        )));
    }
    let peak = (0..image.len()).fold(0, |b, i| {
        if image[i].norm() > image[b].norm() {
            i
        } else {
            b
        }
    });
    let (r0, c0) = (peak / cols, peak % cols);
    let half = taps / 2;
    let k = (0..taps)
        .map(|t| {
            let r = r0 as isize + t as isize - half as isize;
            if (0..rows as isize).contains(&r) {
                image[r as usize * cols + c0]
            } else {
                C64::new(0.0, 0.0)
            }
        })
        .collect();
    normalise_centre(k, half)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chirp::chirp_train;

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
        let r =
            Response::new(vec![1000.0, 2000.0], vec![0.0, -20.0], Some(vec![0.0, 1.0])).unwrap();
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
}
