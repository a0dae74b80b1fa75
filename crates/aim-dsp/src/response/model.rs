//! The response model: [`Response`] (a table in dB and phase, interpolated), the [`Parametric`]
//! designs, and filtering a signal through a response ([`apply_response`]).
use crate::fft::Fft;
use crate::m;
use crate::{DspError, C64};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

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
        m::median(&mut v)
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

/// Linear interpolation in a table with increasing `xs`, constant beyond the ends.
pub(super) fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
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
pub(super) fn apply_hermitian(buf: &mut [C64], fs: f64, h: impl Fn(f64) -> C64) {
    let n = buf.len();
    for k in 0..=n / 2 {
        let hk = h(k as f64 * fs / n as f64);
        buf[k] *= hk;
        if k != 0 && k != n - k {
            buf[n - k] *= hk.conj();
        }
    }
}
