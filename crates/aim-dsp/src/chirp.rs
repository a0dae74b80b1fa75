//! The transmitted waveform: a linear up-chirp with raised-cosine tapers, and trains of it.
//!
//! x(t) = w(t) cos(2 pi (f0 t + K t^2 / 2)), 0 <= t <= T, K = (f1 - f0) / T, w a 0.5 ms raised-cosine
//! taper at each end (quieter clicks, cleaner spectrum). Evaluated analytically at any time, so the
//! simulator can delay it exactly.
use crate::m;
use crate::DspError;
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// One chirp's design; defaults are the paper's (10 to 22 kHz in 10 ms, 0.5 ms tapers).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Chirp {
    /// Start frequency, Hz.
    pub f0: f64,
    /// End frequency, Hz.
    pub f1: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Raised-cosine taper length at each end, s.
    pub taper_s: f64,
}

impl Default for Chirp {
    fn default() -> Self {
        Chirp {
            f0: 10_000.0,
            f1: 22_000.0,
            duration_s: 0.010,
            taper_s: 0.0005,
        }
    }
}

impl Chirp {
    /// Sweep rate K in Hz/s.
    pub fn rate(&self) -> f64 {
        (self.f1 - self.f0) / self.duration_s
    }

    /// Bandwidth in Hz.
    pub fn bandwidth(&self) -> f64 {
        self.f1 - self.f0
    }

    /// Centre frequency in Hz.
    pub fn centre(&self) -> f64 {
        0.5 * (self.f0 + self.f1)
    }

    /// Checks the design against a sample rate: positive, increasing, below Nyquist.
    pub fn validate(&self, fs: f64) -> Result<(), DspError> {
        if !(self.f0.is_finite() && self.f1.is_finite() && self.duration_s.is_finite()) {
            return Err(DspError::InvalidParameter(
                "chirp parameters must be finite".into(),
            ));
        }
        if !(self.f0 > 0.0 && self.f1 > self.f0) {
            return Err(DspError::InvalidParameter(format!(
                "chirp must sweep up from a positive f0 (got {} to {} Hz)",
                self.f0, self.f1
            )));
        }
        if !(self.duration_s > 0.0)
            || !(self.taper_s >= 0.0)
            || 2.0 * self.taper_s > self.duration_s
        {
            return Err(DspError::InvalidParameter(
                "chirp duration and taper are inconsistent".into(),
            ));
        }
        if !(fs > 0.0) || self.f1 >= fs / 2.0 {
            return Err(DspError::InvalidParameter(format!(
                "sample rate {fs} Hz cannot hold a chirp up to {} Hz (needs more than {} Hz)",
                self.f1,
                2.0 * self.f1
            )));
        }
        Ok(())
    }

    /// Phase in radians at time t from the chirp start (defined for all t, extended analytically).
    pub fn phase(&self, t: f64) -> f64 {
        2.0 * PI * (self.f0 * t + 0.5 * self.rate() * t * t)
    }

    /// Amplitude envelope: 0 outside [0, T], raised-cosine tapers at the ends.
    pub fn envelope(&self, t: f64) -> f64 {
        let tt = self.duration_s;
        if !(0.0..=tt).contains(&t) {
            return 0.0;
        }
        let tp = self.taper_s;
        if tp <= 0.0 {
            return 1.0;
        }
        if t < tp {
            0.5 * (1.0 - m::cos(PI * t / tp))
        } else if t > tt - tp {
            0.5 * (1.0 - m::cos(PI * (tt - t) / tp))
        } else {
            1.0
        }
    }

    /// The real chirp at time t from its start.
    pub fn value(&self, t: f64) -> f64 {
        let e = self.envelope(t);
        if e == 0.0 {
            0.0
        } else {
            e * m::cos(self.phase(t))
        }
    }

    /// Adds `amp` times the chirp starting at time `t0` (s, any real value) to `out` sampled at fs.
    ///
    /// The phase advances by an exact second-order phasor recurrence (the phase is quadratic in the
    /// sample index), so each sample costs a complex multiply instead of a cosine; the drift over a
    /// chirp is below 1e-12.
    pub fn add_delayed(&self, out: &mut [f64], fs: f64, t0: f64, amp: f64) {
        let i0 = m::ceil(t0 * fs).max(0.0) as usize;
        let i1 =
            ((m::floor((t0 + self.duration_s) * fs) as i64 + 1).max(0) as usize).min(out.len());
        if i0 >= i1 {
            return;
        }
        let k = self.rate();
        let ts = i0 as f64 / fs - t0;
        let cis = |ph: f64| crate::C64::new(m::cos(ph), m::sin(ph));
        let mut z = cis(self.phase(ts));
        let mut w = cis(2.0 * PI * (self.f0 / fs + k * ts / fs + 0.5 * k / (fs * fs)));
        let u = cis(2.0 * PI * k / (fs * fs));
        let tp = self.taper_s;
        for (j, o) in out[i0..i1].iter_mut().enumerate() {
            let t = ts + j as f64 / fs;
            let e = if t < tp || t > self.duration_s - tp {
                self.envelope(t)
            } else {
                1.0
            };
            *o += amp * e * z.re;
            z *= w;
            w *= u;
        }
    }

    /// Number of samples the chirp spans at rate fs.
    pub fn len_samples(&self, fs: f64) -> usize {
        m::ceil(self.duration_s * fs) as usize + 1
    }

    /// The chirp sampled at fs from t = 0.
    pub fn samples(&self, fs: f64) -> Vec<f64> {
        (0..self.len_samples(fs))
            .map(|i| self.value(i as f64 / fs))
            .collect()
    }
}

/// A chirp repeated every `period_s`, the first starting at `start_s`, over `total_s` of signal.
pub fn chirp_train(
    chirp: &Chirp,
    fs: f64,
    period_s: f64,
    n_chirps: usize,
    start_s: f64,
    total_s: f64,
) -> Vec<f64> {
    let len = m::ceil(total_s * fs).max(0.0) as usize;
    let mut out = vec![0.0; len];
    for n in 0..n_chirps {
        let t0 = start_s + n as f64 * period_s;
        let i0 = m::floor(t0 * fs).max(0.0) as usize;
        let i1 = ((m::ceil((t0 + chirp.duration_s) * fs) as usize) + 1).min(len);
        for (i, o) in out.iter_mut().enumerate().take(i1).skip(i0) {
            *o += chirp.value(i as f64 / fs - t0);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chirp_sweeps_between_f0_and_f1() {
        let c = Chirp::default();
        // Instantaneous frequency from the phase derivative.
        let f = |t: f64| (c.phase(t + 1e-7) - c.phase(t - 1e-7)) / (2e-7 * 2.0 * PI);
        assert!((f(0.0) - 10_000.0).abs() < 1e-3);
        assert!((f(0.010) - 22_000.0).abs() < 1e-3);
        assert_eq!(c.value(-1e-6), 0.0);
        assert_eq!(c.value(0.0101), 0.0);
        assert!((c.value(0.005).abs()) <= 1.0);
    }

    #[test]
    fn recurrence_matches_direct_evaluation() {
        let c = Chirp::default();
        let fs = 48_000.0;
        let t0 = 0.012_345_678;
        let mut a = vec![0.0; 2000];
        c.add_delayed(&mut a, fs, t0, 0.7);
        for (i, v) in a.iter().enumerate() {
            let want = 0.7 * c.value(i as f64 / fs - t0);
            assert!((v - want).abs() < 1e-10, "sample {i}: {v} vs {want}");
        }
    }

    #[test]
    fn validate_rejects_8khz_for_a_22khz_chirp() {
        assert!(Chirp::default().validate(8000.0).is_err());
        assert!(Chirp::default().validate(48_000.0).is_ok());
        assert!(Chirp::default().validate(44_100.0).is_ok());
    }

    #[test]
    fn train_places_chirps_at_the_period() {
        let c = Chirp::default();
        let x = chirp_train(&c, 48_000.0, 0.1, 3, 0.05, 0.4);
        assert_eq!(x.len(), 19_200);
        let e = |a: usize, b: usize| x[a..b].iter().map(|v| v * v).sum::<f64>();
        assert!(e(2400, 2880) > 100.0);
        assert!(e(7200, 7680) > 100.0);
        assert!(e(3000, 7100) == 0.0);
    }
}
