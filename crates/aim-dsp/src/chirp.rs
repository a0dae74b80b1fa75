//! The transmitted waveform: a linear up-chirp with raised-cosine tapers, its time reverse (the
//! down sweep), and trains of them following a [`Waveform`] schedule.
//!
//! x(t) = w(t) cos(2 pi (f0 t + K t^2 / 2)), 0 <= t <= T, K = (f1 - f0) / T, w a 0.5 ms raised-cosine
//! taper at each end (quieter clicks, cleaner spectrum). The down sweep is x(T - t): the same
//! spectrum magnitude, sweeping f1 to f0 (docs/room.md: why alternating them removes the earlier
//! chirps' room tails). Evaluated analytically at any time, so the simulator can delay it exactly.
use crate::m;
use crate::DspError;
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// The direction of one chirp's sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sweep {
    /// f0 to f1: x(t).
    #[default]
    Up,
    /// f1 to f0: x(T - t), the up sweep time-reversed.
    Down,
}

/// The schedule of sweeps over a train: which [`Sweep`] chirp n is.
///
/// `Up` is the paper's identical train; `UpDown` alternates (even chirps up, odd chirps down), so
/// the room's tail of chirp n - 1, dechirped by chirp n's reference, spreads over every range bin
/// (about 10 log10(B T) dB under a ghost) instead of lining up with the current chirp's echoes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Waveform {
    /// Every chirp sweeps up (the default; a sidecar without the field means this).
    #[default]
    Up,
    /// Every chirp sweeps down (as `up`, time-reversed; also what stage 1 runs on the odd chirps
    /// of `updown`).
    Down,
    /// Even chirps sweep up, odd chirps down.
    UpDown,
    /// Every chirp sweeps up, multiplied by +1 or -1 after a maximal-length sequence
    /// ([`Waveform::sign`]): the earlier chirps' room tails keep the current chirp's waveform (so
    /// stage 2 models them as for `up`), but their part that is static over the swipe no longer is
    /// once each chirp is multiplied back by its own sign.
    Coded,
}

/// Length of the sign code's period (a degree-7 maximal-length sequence).
const CODE_PERIOD: usize = 127;

/// The sign code's bits over one period: bit n of the maximal-length sequence of x^7 + x^6 + 1
/// from the all-ones state. Balanced over its period (64 ones, 63 zeros), and the product of the
/// code with itself shifted by k (1 <= k < 127) is again a shift of it. Built once, at compile
/// time, so a sign costs a lookup wherever a chirp is rendered.
const CODE_BITS: [u8; CODE_PERIOD] = {
    let mut bits = [0u8; CODE_PERIOD];
    let mut state: u8 = 0x7f;
    let mut n = 0;
    while n < CODE_PERIOD {
        bits[n] = state & 1;
        let fb = (state ^ (state >> 1)) & 1;
        state = (state >> 1) | (fb << 6);
        n += 1;
    }
    bits
};

/// The sign code: +1 for bit 0, -1 for bit 1 of [`CODE_BITS`].
fn code_sign(n: usize) -> f64 {
    if CODE_BITS[n % CODE_PERIOD] == 0 {
        1.0
    } else {
        -1.0
    }
}

impl Waveform {
    /// Every schedule, in the order `--waveform` lists them.
    pub const ALL: [Waveform; 4] = [
        Waveform::Up,
        Waveform::Down,
        Waveform::UpDown,
        Waveform::Coded,
    ];

    /// The sweep of chirp `n` (counted from the train's first chirp).
    pub fn sweep(self, n: usize) -> Sweep {
        match self {
            Waveform::Up | Waveform::Coded => Sweep::Up,
            Waveform::Down => Sweep::Down,
            Waveform::UpDown => {
                if n.is_multiple_of(2) {
                    Sweep::Up
                } else {
                    Sweep::Down
                }
            }
        }
    }

    /// The sign chirp n is played with: -1 or +1 after the code for `coded`, +1 otherwise.
    pub fn sign(self, n: usize) -> f64 {
        match self {
            Waveform::Coded => code_sign(n),
            _ => 1.0,
        }
    }

    /// The schedule of one sweep alone.
    pub fn only(sweep: Sweep) -> Waveform {
        match sweep {
            Sweep::Up => Waveform::Up,
            Sweep::Down => Waveform::Down,
        }
    }

    /// The distinct sweeps the schedule uses.
    pub fn sweeps(self) -> &'static [Sweep] {
        match self {
            Waveform::Up | Waveform::Coded => &[Sweep::Up],
            Waveform::Down => &[Sweep::Down],
            Waveform::UpDown => &[Sweep::Up, Sweep::Down],
        }
    }

    /// Where chirp n's sweep stands in [`Waveform::sweeps`]: which of a per-sweep table (filters,
    /// templates, spectra) chirp n uses.
    pub fn sweep_index(self, n: usize) -> usize {
        let sw = self.sweep(n);
        self.sweeps().iter().position(|&s| s == sw).unwrap_or(0)
    }

    /// The name used by `--waveform`, scene files and the sidecar.
    pub fn name(self) -> &'static str {
        match self {
            Waveform::Up => "up",
            Waveform::Down => "down",
            Waveform::UpDown => "updown",
            Waveform::Coded => "coded",
        }
    }

    /// Parses a name given by [`Waveform::name`].
    pub fn parse(s: &str) -> Result<Waveform, DspError> {
        Waveform::ALL
            .into_iter()
            .find(|w| w.name() == s)
            .ok_or_else(|| {
                DspError::InvalidParameter(format!(
                    "unknown waveform '{s}' (expected up, down, updown or coded)"
                ))
            })
    }
}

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

    /// Phase of the analytic `sweep` at time t from its start, rad: the up sweep's [`Chirp::phase`],
    /// or -phase(T - t) for the down sweep (so its real part is x(T - t)).
    pub fn phase_as(&self, sweep: Sweep, t: f64) -> f64 {
        match sweep {
            Sweep::Up => self.phase(t),
            Sweep::Down => -self.phase(self.duration_s - t),
        }
    }

    /// Constant, linear and quadratic coefficients (c, a, b) of the phase c + 2 pi (a t + b t^2 / 2).
    fn phase_poly(&self, sweep: Sweep) -> (f64, f64, f64) {
        match sweep {
            Sweep::Up => (0.0, self.f0, self.rate()),
            Sweep::Down => (-self.phase(self.duration_s), self.f1, -self.rate()),
        }
    }

    /// The real `sweep` at time t from its start.
    pub fn value_as(&self, sweep: Sweep, t: f64) -> f64 {
        let e = self.envelope(t);
        if e == 0.0 {
            0.0
        } else {
            e * m::cos(self.phase_as(sweep, t))
        }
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
        self.add_delayed_as(Sweep::Up, out, fs, t0, amp);
    }

    /// [`Chirp::add_delayed`] for either sweep (the envelope is symmetric, the phase quadratic).
    pub fn add_delayed_as(&self, sweep: Sweep, out: &mut [f64], fs: f64, t0: f64, amp: f64) {
        let i0 = m::ceil(t0 * fs).max(0.0) as usize;
        let i1 =
            ((m::floor((t0 + self.duration_s) * fs) as i64 + 1).max(0) as usize).min(out.len());
        if i0 >= i1 {
            return;
        }
        let (c0, fa, k) = self.phase_poly(sweep);
        let ts = i0 as f64 / fs - t0;
        let cis = |ph: f64| crate::C64::new(m::cos(ph), m::sin(ph));
        let mut z = cis(c0 + 2.0 * PI * (fa * ts + 0.5 * k * ts * ts));
        let mut w = cis(2.0 * PI * (fa / fs + k * ts / fs + 0.5 * k / (fs * fs)));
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
        self.samples_as(Sweep::Up, fs)
    }

    /// The `sweep` sampled at fs from t = 0.
    pub fn samples_as(&self, sweep: Sweep, fs: f64) -> Vec<f64> {
        (0..self.len_samples(fs))
            .map(|i| self.value_as(sweep, i as f64 / fs))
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
    chirp_train_with(
        chirp,
        Waveform::Up,
        fs,
        period_s,
        n_chirps,
        start_s,
        total_s,
    )
}

/// [`chirp_train`] with chirp n sweeping as `waveform.sweep(n)` says.
pub fn chirp_train_with(
    chirp: &Chirp,
    waveform: Waveform,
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
        let (sw, sign) = (waveform.sweep(n), waveform.sign(n));
        for (i, o) in out.iter_mut().enumerate().take(i1).skip(i0) {
            *o += sign * chirp.value_as(sw, i as f64 / fs - t0);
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
        // Inside the tapers the value is the unit envelope times the cosine of the phase (the
        // former `abs() <= 1` held for any cosine; issue 33, item 8).
        for t in [0.003, 0.005, 0.007] {
            assert_eq!(c.envelope(t), 1.0, "t = {t}");
            assert!((c.value(t) - m::cos(c.phase(t))).abs() < 1e-15, "t = {t}");
        }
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
    fn down_sweep_is_the_up_sweep_reversed_and_its_recurrence_is_exact() {
        let c = Chirp::default();
        let fs = 48_000.0;
        for t in [0.0, 0.0003, 0.0049, 0.0071, 0.01] {
            let (d, u) = (c.value_as(Sweep::Down, t), c.value(c.duration_s - t));
            assert!((d - u).abs() < 1e-9, "t {t}: {d} vs {u}");
        }
        // Instantaneous frequency f1 - K t.
        let f = |t: f64| {
            (c.phase_as(Sweep::Down, t + 1e-7) - c.phase_as(Sweep::Down, t - 1e-7))
                / (2e-7 * 2.0 * PI)
        };
        assert!((f(0.0) - 22_000.0).abs() < 1e-3 && (f(0.010) - 10_000.0).abs() < 1e-3);
        let t0 = 0.012_345_678;
        let mut a = vec![0.0; 2000];
        c.add_delayed_as(Sweep::Down, &mut a, fs, t0, 0.7);
        for (i, v) in a.iter().enumerate() {
            let want = 0.7 * c.value_as(Sweep::Down, i as f64 / fs - t0);
            assert!((v - want).abs() < 1e-10, "sample {i}: {v} vs {want}");
        }
    }

    #[test]
    fn updown_alternates_and_names_round_trip() {
        let w = Waveform::UpDown;
        assert_eq!(w.sweep(0), Sweep::Up);
        assert_eq!(w.sweep(1), Sweep::Down);
        assert_eq!(w.sweep(50), Sweep::Up);
        assert_eq!(Waveform::Up.sweep(7), Sweep::Up);
        for w in Waveform::ALL {
            assert_eq!(Waveform::parse(w.name()).unwrap(), w);
        }
        assert!(Waveform::parse("sideways").is_err());
        let c = Chirp::default();
        let x = chirp_train_with(&c, w, 48_000.0, 0.1, 2, 0.05, 0.3);
        let i = (0.153 * 48_000.0) as usize;
        let t0 = 0.05 + 0.1;
        assert!((x[i] - c.value_as(Sweep::Down, i as f64 / 48_000.0 - t0)).abs() < 1e-9);
    }

    /// The code is the m-sequence: period 127, 64 minus signs in a period, every shifted product
    /// sums to -1 (two-valued autocorrelation); a `coded` train is the `up` train with the signs.
    #[test]
    fn the_sign_code_is_a_maximal_length_sequence() {
        let s: Vec<f64> = (0..254).map(|n| Waveform::Coded.sign(n)).collect();
        assert_eq!(&s[..127], &s[127..]);
        assert_eq!(s[..127].iter().filter(|&&v| v < 0.0).count(), 64);
        for k in 1..127 {
            let r: f64 = (0..127).map(|n| s[n] * s[n + k]).sum();
            assert_eq!(r, -1.0, "shift {k}");
        }
        assert!((0..60).all(|n| Waveform::UpDown.sign(n) == 1.0));
        let c = Chirp::default();
        let up = chirp_train_with(&c, Waveform::Up, 48_000.0, 0.1, 8, 0.05, 0.9);
        let coded = chirp_train_with(&c, Waveform::Coded, 48_000.0, 0.1, 8, 0.05, 0.9);
        for n in 0..8 {
            let i = ((0.055 + 0.1 * n as f64) * 48_000.0) as usize;
            assert_eq!(coded[i], Waveform::Coded.sign(n) * up[i], "chirp {n}");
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

#[cfg(all(test, feature = "std"))]
#[path = "chirp_schedule_tests.rs"]
mod schedule_tests;
