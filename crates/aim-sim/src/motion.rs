//! Motion effects: hand jitter and swipe-speed variation. Without them the trajectory is the ideal
//! one: evenly spaced along x at y = z = 0.
//!
//! ```toml
//! [motion.jitter]            # the paper's measured hand error (section 8.1, Figure 15)
//! sd_m = [0.006, 0.002, 0.002]   # x, y, z standard deviation after removing constant + linear
//! smooth_chirps = 2.0            # Gaussian smoothing (sigma, chirps): a hand cannot jump
//! [motion.speed]
//! variation = 0.1                # relative standard deviation of the swipe speed
//! smooth_chirps = 8.0
//! [motion.arc]
//! radius_m = 0.45                # a swipe from the elbow: a circle about a pivot behind the device
//! ```
//! Motion uses its own random stream (seeded from the scene seed by the caller), so a scene with
//! jitter has the same scatterers as the same scene without it.
use aim_dsp::geometry::Acquisition;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

/// The `[motion]` table of a scene.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MotionSpec {
    /// Hand jitter around the line, when present.
    pub jitter: Option<JitterSpec>,
    /// Swipe-speed variation along the line, when present.
    pub speed: Option<SpeedSpec>,
    /// A swipe along an arc instead of a line, when present.
    pub arc: Option<ArcSpec>,
}

/// A swipe that turns about a pivot behind the device (an elbow): the device keeps its x but
/// falls back from the line by R - sqrt(R^2 - x^2) (27 mm at the ends of 25 cm for R = 0.3 m).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArcSpec {
    /// Radius of the arc, m (larger than half the aperture).
    pub radius_m: f64,
}

/// Smooth zero-mean Gaussian position error, per axis, with no constant, linear or second-order
/// trend: the paper (section 4.3, Figure 11) observes that a hand swiping along a line has a
/// near-zero second-order term, and MPGA relies on it (a quadratic range error is
/// indistinguishable from the scene's own secondary phase terms).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JitterSpec {
    /// Standard deviation along x, y, z after removing constant and linear trends, m.
    pub sd_m: [f64; 3],
    /// Gaussian smoothing sigma, in chirps (0 = white).
    pub smooth_chirps: f64,
}

impl Default for JitterSpec {
    fn default() -> Self {
        JitterSpec {
            sd_m: [0.006, 0.002, 0.002],
            smooth_chirps: 2.0,
        }
    }
}

/// Speed that wanders around the mean; the swipe still covers the aperture.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpeedSpec {
    /// Relative standard deviation of the speed (0.1 = 10 %).
    pub variation: f64,
    /// Gaussian smoothing sigma, in chirps.
    pub smooth_chirps: f64,
}

impl Default for SpeedSpec {
    fn default() -> Self {
        SpeedSpec {
            variation: 0.1,
            smooth_chirps: 8.0,
        }
    }
}

/// Gaussian smoothing with edge renormalisation (sigma in samples; <= 0 leaves `x` as it is).
pub fn smooth(x: &[f64], sigma: f64) -> Vec<f64> {
    // NaN and non-positive sigma alike leave the input as it is.
    if sigma.is_nan() || sigma <= 0.0 {
        return x.to_vec();
    }
    let h = (3.0 * sigma).ceil() as isize;
    let w: Vec<f64> = (-h..=h)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp())
        .collect();
    (0..x.len() as isize)
        .map(|n| {
            let (mut s, mut ws) = (0.0, 0.0);
            for (j, wj) in (-h..=h).zip(&w) {
                let m = n + j;
                if m >= 0 && (m as usize) < x.len() {
                    s += wj * x[m as usize];
                    ws += wj;
                }
            }
            s / ws
        })
        .collect()
}

/// Removes the least-squares constant, linear and (with `quadratic`) second-order trend in place.
pub fn detrend_order(x: &mut [f64], quadratic: bool) {
    detrend(x);
    let n = x.len();
    if quadratic && n >= 3 {
        // t^2 - mean(t^2) is orthogonal to 1 and t on the symmetric grid.
        let t2: Vec<f64> = (0..n)
            .map(|i| (2.0 * i as f64 / (n - 1) as f64 - 1.0).powi(2))
            .collect();
        let m2 = t2.iter().sum::<f64>() / n as f64;
        let p: Vec<f64> = t2.iter().map(|v| v - m2).collect();
        let pp: f64 = p.iter().map(|v| v * v).sum();
        let c = x.iter().zip(&p).map(|(a, b)| a * b).sum::<f64>() / pp;
        x.iter_mut().zip(&p).for_each(|(v, pi)| *v -= c * pi);
    }
}

/// Removes the least-squares constant and linear trend in place.
pub fn detrend(x: &mut [f64]) {
    let n = x.len();
    if n < 2 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return;
    }
    let t: Vec<f64> = (0..n)
        .map(|i| 2.0 * i as f64 / (n - 1) as f64 - 1.0)
        .collect();
    let mean = x.iter().sum::<f64>() / n as f64;
    let tt: f64 = t.iter().map(|v| v * v).sum();
    let slope = x.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>() / tt;
    for (v, ti) in x.iter_mut().zip(&t) {
        *v -= mean + slope * ti;
    }
}

/// A smooth, detrended Gaussian sequence with exactly standard deviation `sd`; `quadratic` also
/// removes the second-order trend (the paper's Figure 11: a hand's error has none to speak of).
fn smooth_noise(n: usize, sd: f64, sigma: f64, quadratic: bool, rng: &mut SmallRng) -> Vec<f64> {
    let white: Vec<f64> = (0..n).map(|_| StandardNormal.sample(rng)).collect();
    let mut x = smooth(&white, sigma);
    detrend_order(&mut x, quadratic);
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / n.max(1) as f64).sqrt();
    if rms > 0.0 {
        x.iter_mut().for_each(|v| *v *= sd / rms);
    }
    x
}

/// True speaker position (x, y, z) of every chirp.
pub fn trajectory(spec: &MotionSpec, acq: &Acquisition, rng: &mut SmallRng) -> Vec<[f64; 3]> {
    let n = acq.n_chirps;
    let mut pos: Vec<[f64; 3]> = (0..n).map(|i| [acq.nominal_x(i), 0.0, 0.0]).collect();
    if let Some(sp) = &spec.speed {
        // Speed per interval, positive; positions are its running sum scaled to the aperture.
        let g = smooth_noise(n.saturating_sub(1), 1.0, sp.smooth_chirps, false, rng);
        let v: Vec<f64> = g
            .iter()
            .map(|gi| (1.0 + sp.variation * gi).max(0.2))
            .collect();
        let total: f64 = v.iter().sum();
        let mut x = -0.5 * acq.aperture_m;
        for i in 0..n {
            pos[i][0] = x;
            if i + 1 < n {
                x += acq.aperture_m * v[i] / total;
            }
        }
    }
    if let Some(a) = &spec.arc {
        let r = a.radius_m.abs();
        for p in pos.iter_mut() {
            p[1] -= r - (r * r - p[0] * p[0]).max(0.0).sqrt();
        }
    }
    if let Some(j) = &spec.jitter {
        for (axis, &sd) in j.sd_m.iter().enumerate() {
            if sd != 0.0 {
                let e = smooth_noise(n, sd, j.smooth_chirps, true, rng);
                for (p, ei) in pos.iter_mut().zip(e) {
                    p[axis] += ei;
                }
            }
        }
    }
    pos
}

/// One-way range error of each chirp towards the scene centre (0, r0, 0), m: (true two-way path -
/// nominal two-way path) / 2, positive when the echo path is longer. Constant and linear terms are
/// removed, as autofocus cannot (and need not) see them.
pub fn range_error(positions: &[[f64; 3]], acq: &Acquisition) -> Vec<f64> {
    let c = [0.0, acq.range_m, 0.0];
    let off = acq.mic_offset_m;
    let d = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let path = |p: [f64; 3]| d(p, c) + d([p[0] + off[0], p[1] + off[1], p[2]], c);
    let mut e: Vec<f64> = positions
        .iter()
        .enumerate()
        .map(|(n, &p)| 0.5 * (path(p) - path([acq.nominal_x(n), 0.0, 0.0])))
        .collect();
    detrend(&mut e);
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ideal_without_tables() {
        let acq = Acquisition::default();
        let mut rng = SmallRng::seed_from_u64(1);
        let p = trajectory(&MotionSpec::default(), &acq, &mut rng);
        for (n, q) in p.iter().enumerate() {
            assert_eq!(*q, [acq.nominal_x(n), 0.0, 0.0]);
        }
    }

    #[test]
    fn jitter_has_the_asked_spread_and_is_smooth() {
        let acq = Acquisition::default();
        let spec = MotionSpec {
            jitter: Some(JitterSpec::default()),
            speed: None,
            arc: None,
        };
        let mut rng = SmallRng::seed_from_u64(7);
        let p = trajectory(&spec, &acq, &mut rng);
        for (axis, sd) in [0.006, 0.002, 0.002].iter().enumerate() {
            let mut e: Vec<f64> = p
                .iter()
                .enumerate()
                .map(|(n, q)| q[axis] - if axis == 0 { acq.nominal_x(n) } else { 0.0 })
                .collect();
            detrend(&mut e);
            let rms = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
            assert!((rms - sd).abs() < 1e-9, "axis {axis}: {rms}");
            // Smooth: chirp-to-chirp steps well below the spread.
            let step = (e.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>()
                / (e.len() - 1) as f64)
                .sqrt();
            assert!(step < 0.7 * sd, "axis {axis}: step {step}");
        }
        // Same seed, same trajectory; another seed, another one.
        let again = trajectory(&spec, &acq, &mut SmallRng::seed_from_u64(7));
        assert_eq!(p, again);
        let other = trajectory(&spec, &acq, &mut SmallRng::seed_from_u64(8));
        assert_ne!(p, other);
    }

    #[test]
    fn speed_variation_keeps_the_ends_and_order() {
        let acq = Acquisition::default();
        let spec = MotionSpec {
            jitter: None,
            speed: Some(SpeedSpec {
                variation: 0.3,
                smooth_chirps: 5.0,
            }),
            arc: None,
        };
        let p = trajectory(&spec, &acq, &mut SmallRng::seed_from_u64(3));
        assert!((p[0][0] + 0.125).abs() < 1e-12);
        assert!((p[49][0] - 0.125).abs() < 1e-12);
        assert!(p.windows(2).all(|w| w[1][0] > w[0][0]));
        let dev = p
            .iter()
            .enumerate()
            .map(|(n, q)| (q[0] - acq.nominal_x(n)).abs())
            .fold(0.0, f64::max);
        assert!(dev > 1e-3, "speed variation should move the chirps: {dev}");
    }

    #[test]
    fn an_arc_falls_back_at_the_ends_by_its_sagitta() {
        let acq = Acquisition::default();
        let spec = MotionSpec {
            arc: Some(ArcSpec { radius_m: 0.3 }),
            ..MotionSpec::default()
        };
        let p = trajectory(&spec, &acq, &mut SmallRng::seed_from_u64(1));
        // Sagitta of a 0.3 m circle at x = 0.125 m: 0.3 - sqrt(0.09 - 0.015625).
        let sag = 0.3 - (0.09f64 - 0.015625).sqrt();
        assert!((p[0][1] + sag).abs() < 1e-12, "{:?}", p[0]);
        assert!((p[49][1] + sag).abs() < 1e-12);
        assert!(p.iter().all(|q| q[1] <= 0.0 && q[2] == 0.0));
        assert!(p.iter().enumerate().all(|(n, q)| q[0] == acq.nominal_x(n)));
    }
}
