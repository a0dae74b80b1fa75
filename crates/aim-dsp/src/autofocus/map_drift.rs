//! Map-drift autofocus over sub-apertures (SAR practice, multi-aperture map drift; ours here, not
//! the paper's): the aperture is cut into overlapping sub-apertures, each imaged in range-Doppler;
//! a phase error's slope shifts a sub-aperture's image in Doppler, so the drift between
//! neighbouring sub-apertures' images (their cross-correlation's peak, summed over range bins)
//! is the change of the slope between their centres. The slopes, integrated, are the phase error
//! at the centre frequency; one range per chirp (-phase / K_c) corrects every frequency. Two
//! sub-apertures measure a quadratic (classic map drift); more, a piecewise-cubic error.
use super::shared::{correct, remove_poly};
use crate::dechirp::IfMatrix;
use crate::fft::Fft;
use crate::{DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// Sub-apertures of map drift by default (set, not tuned; the method is not the default,
/// docs/motion.md "Autofocus families").
pub const MAP_DRIFT_APERTURES: usize = 6;

/// Rounds of map drift by default (each re-images the corrected data).
pub const MAP_DRIFT_ROUNDS: usize = 4;

/// Doppler samples of a sub-aperture image (zero-padded: fine steps for the drift's peak).
const DOPPLER: usize = 256;

/// What map drift found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MapDriftResult {
    /// Range error per chirp it removed, m (constant and linear terms none).
    pub motion_m: Vec<f64>,
    /// Rounds run.
    pub iterations: usize,
}

/// Runs map drift on `ifm` in place with `apertures` sub-apertures (at least 2, 50 % overlap)
/// for `rounds` rounds, the trends of order `order_removed` left alone (2 in the pipeline: a
/// scatterer off the scene centre has a quadratic of its own, MPGA's R_s; 1 lets two
/// sub-apertures measure a quadratic, classic map drift).
pub fn map_drift(
    ifm: &mut IfMatrix,
    sound_speed: f64,
    apertures: usize,
    rounds: usize,
    order_removed: usize,
    fft: &mut Fft,
) -> Result<MapDriftResult, DspError> {
    let s = &ifm.spectra;
    crate::error::check_finite_c(&s.data)?;
    let (nc, nf) = (s.n_chirps, s.n_freq);
    let mut out = MapDriftResult {
        motion_m: vec![0.0; nc],
        ..Default::default()
    };
    let k = apertures.max(2);
    // Sub-apertures of length l overlapping by half: (k + 1) l / 2 = nc.
    let l = (2 * nc / (k + 1)).min(nc);
    if nf == 0 || l < 4 {
        return Ok(out);
    }
    let kc = 4.0 * PI * s.freq(nf / 2) / sound_speed;
    let nr = nf.next_power_of_two();
    let starts: Vec<usize> = (0..k).map(|j| j * (nc - l) / (k - 1)).collect();
    let centres: Vec<f64> = starts
        .iter()
        .map(|&s0| s0 as f64 + 0.5 * (l - 1) as f64)
        .collect();
    let mut total = vec![0.0; nc];
    for round in 0..rounds.max(1) {
        let s = &ifm.spectra;
        let mut prof = vec![C64::new(0.0, 0.0); nc * nr];
        for n in 0..nc {
            prof[n * nr..n * nr + nf].copy_from_slice(s.row(n));
        }
        fft.inverse_chunks(&mut prof, nr);
        let energy: Vec<f64> = (0..nr)
            .map(|r| (0..nc).map(|n| prof[n * nr + r].norm_sqr()).sum())
            .collect();
        let top = energy.iter().cloned().fold(0.0, f64::max);
        if !(top > 0.0) {
            break;
        }
        let mut bins: Vec<usize> = (0..nr).filter(|&r| energy[r] >= 0.01 * top).collect();
        bins.sort_by(|&a, &b| energy[b].total_cmp(&energy[a]));
        bins.truncate(64);
        let nb = bins.len();
        // Each sub-aperture's magnitude image, bins x Doppler, then its spectrum along Doppler
        // (the correlation theorem).
        let spec: Vec<Vec<C64>> = starts
            .iter()
            .map(|&s0| {
                let mut img = vec![C64::new(0.0, 0.0); nb * DOPPLER];
                for (i, &r) in bins.iter().enumerate() {
                    for n in 0..l {
                        img[i * DOPPLER + n] = prof[(s0 + n) * nr + r];
                    }
                }
                fft.forward_chunks(&mut img, DOPPLER);
                img.iter_mut().for_each(|v| *v = C64::new(v.norm(), 0.0));
                fft.forward_chunks(&mut img, DOPPLER);
                img
            })
            .collect();
        let mut slope = vec![0.0; k];
        for j in 0..k - 1 {
            let mut corr = vec![C64::new(0.0, 0.0); DOPPLER];
            for i in 0..nb {
                for (t, c) in corr.iter_mut().enumerate() {
                    *c += spec[j][i * DOPPLER + t].conj() * spec[j + 1][i * DOPPLER + t];
                }
            }
            fft.inverse(&mut corr);
            // corr[tau] = sum_nu a(nu) b(nu + tau): b drifted by tau Doppler samples.
            let val = |t: isize| corr[t.rem_euclid(DOPPLER as isize) as usize].re;
            let lim = (DOPPLER / 4) as isize;
            let peak = (-lim..=lim)
                .max_by(|&a, &b| val(a).total_cmp(&val(b)))
                .unwrap_or(0);
            let (ym, y0, yp) = (val(peak - 1), val(peak), val(peak + 1));
            let den = ym - 2.0 * y0 + yp;
            let frac = if den < 0.0 {
                (0.5 * (ym - yp) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            slope[j + 1] = slope[j] + 2.0 * PI * (peak as f64 + frac) / DOPPLER as f64;
        }
        // The slope per chirp through the centres (lines extended at both ends), integrated.
        let slope_at = |n: f64| {
            let j = (1..k - 1).find(|&j| n < centres[j]).unwrap_or(k - 1).max(1);
            let t = (n - centres[j - 1]) / (centres[j] - centres[j - 1]);
            slope[j - 1] + t * (slope[j] - slope[j - 1])
        };
        let mut psi = vec![0.0; nc];
        for n in 1..nc {
            psi[n] = psi[n - 1] + 0.5 * (slope_at((n - 1) as f64) + slope_at(n as f64));
        }
        // The data carry e^{-j K_c R_e}: a phase psi is R_e = -psi / K_c.
        let r = remove_poly(
            &psi.iter().map(|p| -p / kc).collect::<Vec<_>>(),
            order_removed,
        );
        correct(ifm, &r, sound_speed);
        total.iter_mut().zip(&r).for_each(|(t, v)| *t += v);
        out.iterations = round + 1;
        let rms = crate::m::sqrt(r.iter().map(|v| v * v).sum::<f64>() / nc as f64);
        if kc * rms < 1e-4 {
            break;
        }
    }
    out.motion_m = remove_poly(&total, order_removed);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autofocus::testdata::{rms, synthetic};

    const C: f64 = 343.0;

    #[test]
    fn two_apertures_recover_a_quadratic_on_a_point() {
        let truth: Vec<f64> = (0..50).map(|n| 4e-6 * (n as f64 - 24.5).powi(2)).collect();
        let truth = remove_poly(&truth, 1);
        let mut ifm = synthetic(&[(0.0, 0.4, 1.0)], &truth);
        let r = map_drift(&mut ifm, C, 2, 6, 1, &mut Fft::new()).unwrap();
        let err: Vec<f64> = r.motion_m.iter().zip(&truth).map(|(a, b)| a - b).collect();
        assert!(
            rms(&err) < 0.01 * rms(&truth),
            "residual {} m of {} m",
            rms(&err),
            rms(&truth)
        );
    }

    #[test]
    fn leaves_still_points_alone() {
        // The centre, and a pair either side of it.
        for p in [(0.0, 0.4), (0.08, 0.43)] {
            let mut ifm = synthetic(&[(p.0, p.1, 1.0), (-p.0, p.1, 1.0)], &[0.0; 50]);
            let r = map_drift(
                &mut ifm,
                C,
                MAP_DRIFT_APERTURES,
                MAP_DRIFT_ROUNDS,
                2,
                &mut Fft::new(),
            )
            .unwrap();
            // Exactly still at the centre; 0.04 mm measured for the pair (their range
            // curvature beyond the quadratic), under the 0.05 mm held here.
            let bound = if p.0 == 0.0 { 1e-7 } else { 5e-5 };
            assert!(
                rms(&r.motion_m) < bound,
                "{p:?}: moved {} m",
                rms(&r.motion_m)
            );
        }
    }
}
