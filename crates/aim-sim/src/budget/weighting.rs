//! A-weighting (IEC 61672-1) and shaped Gaussian noise, the two tools of the sound budget.
use aim_dsp::fft::Fft;
use aim_dsp::C64;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, StandardNormal};

/// Reference sound pressure, Pa (0 dB SPL).
pub const P_REF: f64 = 20e-6;

/// The A-weighting's power gain at `f` Hz (IEC 61672-1, 0 dB at 1 kHz).
pub fn a_weight_power(f: f64) -> f64 {
    let f2 = f * f;
    let (a, b, c, d) = (
        20.6f64.powi(2),
        107.7f64.powi(2),
        737.9f64.powi(2),
        12194f64.powi(2),
    );
    let ra = d * f2 * f2 / ((f2 + a) * ((f2 + b) * (f2 + c)).sqrt() * (f2 + d));
    // +2.00 dB normalises to 0 dB at 1 kHz.
    (ra * 10f64.powf(2.0 / 20.0)).powi(2)
}

/// Ratio of a signal's A-weighted power to its flat power (1 for a 1 kHz tone), by FFT.
pub fn a_weighted_fraction(x: &[f64], fs: f64) -> f64 {
    let n = x.len().next_multiple_of(2).max(2);
    let mut buf = vec![0.0; n];
    buf[..x.len()].copy_from_slice(x);
    let mut spec = vec![C64::new(0.0, 0.0); n / 2 + 1];
    Fft::new().forward_real(&mut buf, &mut spec);
    let (mut w, mut all) = (0.0, 0.0);
    for (k, v) in spec.iter().enumerate().skip(1) {
        let p = v.norm_sqr();
        w += p * a_weight_power(k as f64 * fs / n as f64);
        all += p;
    }
    if all > 0.0 {
        w / all
    } else {
        0.0
    }
}

/// `n` samples of Gaussian noise of unit RMS whose power spectral density is `psd(f)` (any
/// scale; zero where it is zero), drawn in the frequency domain.
pub fn shaped_noise(n: usize, fs: f64, psd: impl Fn(f64) -> f64, rng: &mut SmallRng) -> Vec<f64> {
    let m = n.next_multiple_of(2).max(2);
    let mut spec: Vec<C64> = (0..=m / 2)
        .map(|k| {
            let g = psd(k as f64 * fs / m as f64).max(0.0).sqrt();
            let (re, im): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
            C64::new(g * re, g * im)
        })
        .collect();
    spec[0] = C64::new(0.0, 0.0);
    let mut out = vec![0.0; m];
    Fft::new().inverse_real(&mut spec, &mut out);
    out.truncate(n);
    let rms = (out.iter().map(|v| v * v).sum::<f64>() / n.max(1) as f64).sqrt();
    if rms > 0.0 {
        out.iter_mut().for_each(|v| *v /= rms);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// IEC 61672-1 Table 3's A-weighting, dB, at the exact base-ten frequencies 1000 10^(k/10)
    /// Hz of its nominal 31.5 Hz ... 20 kHz, within its 0.1 dB rounding.
    #[test]
    fn a_weighting_matches_the_standard() {
        for (k, db) in [
            (-15, -39.4),
            (-10, -19.1),
            (0, 0.0),
            (6, 1.0),
            (10, -2.5),
            (12, -6.6),
            (13, -9.3),
        ] {
            let f = 1000.0 * 10f64.powf(k as f64 / 10.0);
            let got = 10.0 * a_weight_power(f).log10();
            assert!((got - db).abs() < 0.1, "{f} Hz: {got:.2} dB, table {db}");
        }
    }

    /// Noise shaped to a band has its power there, at unit RMS; the A-weighted fraction of a
    /// 1 kHz tone is 1.
    #[test]
    fn shaped_noise_follows_its_spectrum() {
        let mut rng = <SmallRng as rand::SeedableRng>::seed_from_u64(1);
        let fs = 48_000.0;
        let x = shaped_noise(
            48_000,
            fs,
            |f| f64::from((4000.0..8000.0).contains(&f)),
            &mut rng,
        );
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        assert!((rms - 1.0).abs() < 1e-12);
        // A flat 4-8 kHz band: its A-weighted fraction is the band's mean weighting.
        let want = (0..4000)
            .map(|i| a_weight_power(4000.0 + i as f64))
            .sum::<f64>()
            / 4000.0;
        let got = a_weighted_fraction(&x, fs);
        assert!((got / want - 1.0).abs() < 0.02, "{got} against {want}");
        let tone: Vec<f64> = (0..48_000)
            .map(|i| (core::f64::consts::TAU * 1000.0 * i as f64 / fs).sin())
            .collect();
        assert!((a_weighted_fraction(&tone, fs) - 1.0).abs() < 1e-3);
    }
}
