//! The image's own floor, on a Rayleigh model of the background (fully developed speckle, side
//! lobes and noise alike: P(v > t) = exp(-t^2 / 2 s^2)): the scale s from the lowest quartile of
//! the magnitudes, which the background alone fills, corrected for the share of the window the
//! object takes (an object can fill half of it: the paper's rectangle covers 45 %), and the floor
//! as the level only a share `pfa` of such a background exceeds (a CFAR level, s sqrt(2 ln 1/pfa)).
use crate::m;
use alloc::vec::Vec;

/// What [`floor_of`] measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floor {
    /// The level to suppress under (same units as the image).
    pub level: f64,
    /// The background's median magnitude (of the fitted Rayleigh).
    pub median: f64,
    /// The image's maximum.
    pub max: f64,
    /// Standard deviation of the magnitudes under `level` (the background's spread).
    pub sigma: f64,
    /// Equivalent number of looks of the intensity under `level`.
    pub enl: f64,
}

impl Floor {
    /// The median relative to the maximum (0 for an empty image).
    pub fn median_rel(&self) -> f64 {
        if self.max > 0.0 {
            self.median / self.max
        } else {
            0.0
        }
    }
}

/// The quantile of the whole image the background scale is read from.
const QUANTILE: f64 = 0.25;

/// The floor of `data` at false-alarm share `pfa` (clamped to 1e-6..0.5). With N pixels of which
/// N_b are background, the image's quantile q at share p is the background's quantile at share
/// p N / N_b, so s = q / sqrt(-2 ln(1 - p N / N_b)); N_b is unknown, and found by a fixed point:
/// the pixels under the floor t(s) are the background's 1 - pfa (8 rounds; N_b starts at N).
pub fn floor_of(data: &[f64], pfa: f64) -> Floor {
    let finite: Vec<f64> = data.iter().copied().filter(|v| v.is_finite()).collect();
    let max = finite.iter().copied().fold(0.0, f64::max);
    if finite.is_empty() || !(max > 0.0) {
        return Floor {
            level: 0.0,
            median: 0.0,
            max,
            sigma: 0.0,
            enl: 1.0,
        };
    }
    let ln = |x: f64| m::log10(x) * core::f64::consts::LN_10;
    let pfa = pfa.clamp(1e-6, 0.5);
    let n = finite.len() as f64;
    let q = quantile(finite.clone(), QUANTILE);
    let c = m::sqrt(2.0 * ln(1.0 / pfa));
    let (mut nb, mut s) = (n, 0.0);
    for _ in 0..8 {
        let share = (QUANTILE * n / nb).min(0.9);
        s = q / m::sqrt(-2.0 * ln(1.0 - share));
        let under = finite.iter().filter(|&&v| v < s * c).count() as f64;
        nb = (under / (1.0 - pfa)).clamp(QUANTILE * n / 0.9, n);
    }
    let level = s * c;
    let (mut k, mut s1, mut s2, mut i2) = (0.0, 0.0, 0.0, 0.0);
    for &v in finite.iter().filter(|&&v| v <= level) {
        k += 1.0;
        s1 += v;
        s2 += v * v;
        i2 += v * v * v * v;
    }
    let (sigma, enl) = if k > 1.0 {
        let var = (s2 / k - (s1 / k) * (s1 / k)).max(0.0);
        let (mi, vi) = (s2 / k, (i2 / k - (s2 / k) * (s2 / k)).max(0.0));
        (
            m::sqrt(var),
            if vi > 0.0 {
                (mi * mi / vi).max(0.5)
            } else {
                1.0
            },
        )
    } else {
        (0.0, 1.0)
    };
    Floor {
        level,
        median: s * m::sqrt(2.0 * core::f64::consts::LN_2),
        max,
        sigma,
        enl,
    }
}

/// The quantile at share `p` of `v` (taken by value: it is reordered).
fn quantile(mut v: Vec<f64>, p: f64) -> f64 {
    let k = ((p * v.len() as f64) as usize).min(v.len() - 1);
    let (_, mid, _) = v.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    *mid
}

/// How the pixels under the floor are suppressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Shrink {
    /// Zero under the floor, unchanged above (keeps the 0.3 outline, leaves lobes above it).
    Hard,
    /// v -> max(v - t, 0), the proximal step of t ||v||_1 (shrinks the object's outline too).
    Soft,
    /// The non-negative garrote (Breiman 1995), v -> v max(0, 1 - t^2 / v^2): between the two,
    /// near the floor as soft, far above it as hard (the default, measured: docs/focus.md).
    #[default]
    Garrote,
}

/// Suppresses `data` under the floor `t` by `rule`.
pub fn shrink(data: &mut [f64], t: f64, rule: Shrink) {
    for v in data {
        *v = match rule {
            Shrink::Hard if *v >= t => *v,
            Shrink::Soft => (*v - t).max(0.0),
            Shrink::Garrote if *v > t => *v - t * t / *v,
            _ => 0.0,
        };
    }
}

/// v -> max(v - t, 0): [`shrink`] with [`Shrink::Soft`].
pub fn soft_threshold(data: &mut [f64], t: f64) {
    shrink(data, t, Shrink::Soft);
}
