//! Taylor taper (Carrara, Goodman and Majewski, *Spotlight SAR*, appendix D): the usual sidelobe
//! control of SAR image formation, over frequency and over positions (`aim image --taylor`).
use crate::m;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// The n-point Taylor window for a peak sidelobe `sll_db` below the main lobe (e.g. 20), with
/// nbar = floor(2 A^2 + 0.5) + 1 terms (A = acosh(10^(sll/20)) / pi), sampled at the centres of
/// n equal cells of [-1/2, 1/2] and normalised to 1 at the middle (SciPy's `windows.taylor`).
pub fn taylor(n: usize, sll_db: f64) -> Vec<f64> {
    if n == 0 {
        return Vec::new();
    }
    let r = libm::pow(10.0, sll_db / 20.0);
    let a = libm::log(r + m::sqrt(r * r - 1.0)) / PI; // acosh(r) / pi
    let nbar = (2.0 * a * a + 0.5) as usize + 1;
    let half = nbar as f64 - 0.5;
    let sigma2 = (nbar * nbar) as f64 / (a * a + half * half);
    let f: Vec<f64> = (1..nbar)
        .map(|i| {
            let fi = i as f64;
            let (mut num, mut den) = (1.0, 1.0);
            for j in 1..nbar {
                let fj = j as f64;
                num *= 1.0 - fi * fi / sigma2 / (a * a + (fj - 0.5) * (fj - 0.5));
                if i != j {
                    den *= 1.0 - fi * fi / (fj * fj);
                }
            }
            let sign = if (i + 1) % 2 == 0 { 1.0 } else { -1.0 };
            sign * num / den
        })
        .collect();
    let w: Vec<f64> = (0..n)
        .map(|k| {
            let xi = (k as f64 + 0.5) / n as f64 - 0.5;
            1.0 + f
                .iter()
                .enumerate()
                .map(|(i, &fm)| fm * m::cos(2.0 * PI * (i + 1) as f64 * xi))
                .sum::<f64>()
        })
        .collect();
    let top = 1.0 + f.iter().sum::<f64>();
    w.into_iter().map(|v| v / top).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against SciPy's `scipy.signal.windows.taylor(n, nbar, sll, norm=True)` (an independent
    /// implementation, run once): n = 11 at 20 dB (nbar 3), three points of n = 424 at 30 dB
    /// (nbar 4).
    #[test]
    fn matches_scipy() {
        let want = [
            0.5346963465627783,
            0.6037205884335918,
            0.7226078259689811,
            0.855899860909514,
            0.9604246073913266,
            1.0,
        ];
        let w = taylor(11, 20.0);
        for (k, &v) in want.iter().enumerate() {
            assert!(
                (w[k] - v).abs() < 1e-12 && (w[10 - k] - v).abs() < 1e-12,
                "{k}: {}",
                w[k]
            );
        }
        let w = taylor(424, 30.0);
        for (k, v) in [
            (0, 0.24310211406678475),
            (100, 0.6318905169719451),
            (211, 0.9999912212908724),
        ] {
            assert!((w[k] - v).abs() < 1e-12, "{k}: {}", w[k]);
        }
    }
}
