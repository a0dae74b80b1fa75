//! Minimum-entropy autofocus (SAR practice, e.g. Kragh's MEA; ours here, not the paper's): one
//! range error per chirp, applied as e^{+j K_R^k r(n)} at every frequency (wide-band, like MPGA),
//! chosen to minimise the entropy of the range-Doppler image's intensity. The gradient of the
//! entropy w.r.t. each chirp's range is closed-form through the two FFTs (their adjoints), and a
//! limited-memory BFGS on it finds the minimum; constant and linear terms (which only shift the
//! image) are outside the search.
use super::shared::{correct, remove_poly};
use crate::dechirp::IfMatrix;
use crate::fft::Fft;
use crate::{m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// What minimum-entropy autofocus found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EntropyResult {
    /// Range error per chirp it removed, m (constant and linear terms none).
    pub motion_m: Vec<f64>,
    /// The image entropy before and after, nats.
    pub entropy: [f64; 2],
    /// Gradient iterations run.
    pub iterations: usize,
}

/// The range-Doppler image of an IF matrix: rows to range bins (inverse FFT, zero-padded), the
/// bins that hold the scene kept, each bin's chirps to Doppler (forward FFT, zero-padded).
pub(crate) struct Imager {
    nc: usize,
    nf: usize,
    nr: usize,
    na: usize,
    /// Range bins imaged (those with at least 1e-3 of the strongest bin's energy, at most 128).
    bins: Vec<usize>,
    /// K_R^k = 4 pi f_k / c per column, rad per m.
    kr: Vec<f64>,
}

impl Imager {
    /// The imager of `ifm`'s grid, its range bins chosen on `ifm`'s own energy.
    pub(crate) fn new(ifm: &IfMatrix, sound_speed: f64, fft: &mut Fft) -> Self {
        let s = &ifm.spectra;
        let (nc, nf) = (s.n_chirps, s.n_freq);
        let nr = nf.next_power_of_two();
        let na = (2 * nc).next_power_of_two();
        let mut prof = vec![C64::new(0.0, 0.0); nc * nr];
        for n in 0..nc {
            prof[n * nr..n * nr + nf].copy_from_slice(s.row(n));
        }
        fft.inverse_chunks(&mut prof, nr);
        let energy: Vec<f64> = (0..nr)
            .map(|r| (0..nc).map(|n| prof[n * nr + r].norm_sqr()).sum())
            .collect();
        let top = energy.iter().cloned().fold(0.0, f64::max);
        let mut bins: Vec<usize> = (0..nr).filter(|&r| energy[r] >= 1e-3 * top).collect();
        bins.sort_by(|&a, &b| energy[b].total_cmp(&energy[a]));
        bins.truncate(128);
        bins.sort_unstable();
        let kr = (0..nf)
            .map(|k| 4.0 * PI * (s.f_start + k as f64 * s.df) / sound_speed)
            .collect();
        Imager {
            nc,
            nf,
            nr,
            na,
            bins,
            kr,
        }
    }

    /// The image of `y` (chirps x frequencies, row-major): bins x Doppler, row-major.
    pub(crate) fn image(&self, y: &[C64], fft: &mut Fft) -> Vec<C64> {
        let (nc, nf, nr, na) = (self.nc, self.nf, self.nr, self.na);
        let mut prof = vec![C64::new(0.0, 0.0); nc * nr];
        for n in 0..nc {
            prof[n * nr..n * nr + nf].copy_from_slice(&y[n * nf..(n + 1) * nf]);
        }
        fft.inverse_chunks(&mut prof, nr);
        let mut img = vec![C64::new(0.0, 0.0); self.bins.len() * na];
        for (i, &r) in self.bins.iter().enumerate() {
            for n in 0..nc {
                img[i * na + n] = prof[n * nr + r];
            }
        }
        fft.forward_chunks(&mut img, na);
        img
    }

    /// The adjoint of [`Imager::image`]: bins x Doppler back to chirps x frequencies.
    fn adjoint(&self, img: &mut [C64], fft: &mut Fft) -> Vec<C64> {
        let (nc, nf, nr, na) = (self.nc, self.nf, self.nr, self.na);
        // The adjoint of the (unnormalised) forward FFT is the unnormalised inverse, and back.
        fft.inverse_chunks(img, na);
        let mut prof = vec![C64::new(0.0, 0.0); nc * nr];
        for (i, &r) in self.bins.iter().enumerate() {
            for n in 0..nc {
                prof[n * nr + r] = img[i * na + n];
            }
        }
        fft.forward_chunks(&mut prof, nr);
        let mut g = vec![C64::new(0.0, 0.0); nc * nf];
        for n in 0..nc {
            g[n * nf..(n + 1) * nf].copy_from_slice(&prof[n * nr..n * nr + nf]);
        }
        g
    }

    /// `data` with row n turned by e^{+j K_R^k r(n)}.
    fn turned(&self, data: &[C64], r: &[f64]) -> Vec<C64> {
        let nf = self.nf;
        let mut y = data.to_vec();
        for (n, &rn) in r.iter().enumerate() {
            for (k, v) in y[n * nf..(n + 1) * nf].iter_mut().enumerate() {
                let ph = self.kr[k] * rn;
                *v *= C64::new(m::cos(ph), m::sin(ph));
            }
        }
        y
    }

    /// Entropy of the image intensity of `data` turned by `r`, nats, and its gradient w.r.t. r
    /// (nats per m).
    pub(crate) fn entropy_grad(&self, data: &[C64], r: &[f64], fft: &mut Fft) -> (f64, Vec<f64>) {
        let y = self.turned(data, r);
        let mut img = self.image(&y, fft);
        let (e, w) = entropy_weights(&img);
        // dE = -(1/S) sum_x (log u - H0) du, du = 2 Re(conj(I) dI): the weighted image
        // back through the adjoint gives every chirp's share.
        let s: f64 = img.iter().map(|v| v.norm_sqr()).sum();
        img.iter_mut().zip(&w).for_each(|(v, wi)| *v *= *wi);
        let g = self.adjoint(&mut img, fft);
        let nf = self.nf;
        let grad = (0..self.nc)
            .map(|n| {
                let mut acc = 0.0;
                for k in 0..nf {
                    // dy/dr = j K y.
                    let dy = C64::new(0.0, self.kr[k]) * y[n * nf + k];
                    acc += (g[n * nf + k].conj() * dy).re;
                }
                if s > 0.0 {
                    -2.0 * acc / s
                } else {
                    0.0
                }
            })
            .collect();
        (e, grad)
    }
}

/// Natural logarithm (through the crate's log10, which has a no-std fallback).
fn ln(x: f64) -> f64 {
    m::log10(x) * core::f64::consts::LN_10
}

/// Entropy of |img|^2 normalised to unit sum, and each pixel's log u - sum p log u.
fn entropy_weights(img: &[C64]) -> (f64, Vec<f64>) {
    let s: f64 = img.iter().map(|v| v.norm_sqr()).sum();
    if !(s > 0.0) {
        return (0.0, vec![0.0; img.len()]);
    }
    let floor = s * 1e-300;
    let lu: Vec<f64> = img.iter().map(|v| ln(v.norm_sqr().max(floor))).collect();
    let h0: f64 = img
        .iter()
        .zip(&lu)
        .map(|(v, l)| v.norm_sqr() * l)
        .sum::<f64>()
        / s;
    (ln(s) - h0, lu.iter().map(|l| l - h0).collect())
}

/// Gradient iterations of minimum-entropy autofocus by default (set, not tuned; the method is
/// not the default, docs/motion.md "Autofocus families").
pub const ENTROPY_ITERATIONS: usize = 30;

/// Runs minimum-entropy autofocus on `ifm` in place: at most `iterations` L-BFGS steps on the
/// range errors, the trends of order `order_removed` (1: constant and linear) kept out.
pub fn min_entropy(
    ifm: &mut IfMatrix,
    sound_speed: f64,
    iterations: usize,
    order_removed: usize,
    fft: &mut Fft,
) -> Result<EntropyResult, DspError> {
    let s = &ifm.spectra;
    crate::error::check_finite_c(&s.data)?;
    let nc = s.n_chirps;
    let mut out = EntropyResult {
        motion_m: vec![0.0; nc],
        ..Default::default()
    };
    if nc < 4 || s.n_freq == 0 {
        return Ok(out);
    }
    let im = Imager::new(ifm, sound_speed, fft);
    let data = ifm.spectra.data.clone();
    // Search in phase at the centre frequency (rad), which scales the problem to about 1.
    let kc = im.kr[im.nf / 2];
    let eval = |th: &[f64], fft: &mut Fft| {
        let r: Vec<f64> = th.iter().map(|t| t / kc).collect();
        let (e, g) = im.entropy_grad(&data, &r, fft);
        let g: Vec<f64> = g.iter().map(|v| v / kc).collect();
        (e, remove_poly(&g, order_removed))
    };
    let mut th = vec![0.0; nc];
    let (mut e, mut g) = eval(&th, fft);
    out.entropy = [e, e];
    let mut hist: Vec<(Vec<f64>, Vec<f64>, f64)> = Vec::new();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for it in 0..iterations {
        // L-BFGS two-loop recursion, memory 6.
        let mut q = g.clone();
        let mut alphas = Vec::with_capacity(hist.len());
        for (sv, yv, rho) in hist.iter().rev() {
            let a = rho * dot(sv, &q);
            q.iter_mut().zip(yv).for_each(|(qi, yi)| *qi -= a * yi);
            alphas.push(a);
        }
        let gamma = hist
            .last()
            .map(|(sv, yv, _)| dot(sv, yv) / dot(yv, yv).max(1e-300))
            .unwrap_or_else(|| 0.1 / m::sqrt(dot(&g, &g)).max(1e-300));
        q.iter_mut().for_each(|v| *v *= gamma);
        for ((sv, yv, rho), a) in hist.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(yv, &q);
            q.iter_mut()
                .zip(sv)
                .for_each(|(qi, si)| *qi += (a - b) * si);
        }
        let mut d: Vec<f64> = q.iter().map(|v| -v).collect();
        let mut slope = dot(&g, &d);
        if !(slope < 0.0) {
            d = g.iter().map(|v| -v * gamma).collect();
            slope = dot(&g, &d);
            hist.clear();
        }
        // Backtracking (Armijo) line search.
        let mut step = 1.0;
        let mut accepted = None;
        for _ in 0..12 {
            let trial: Vec<f64> = th.iter().zip(&d).map(|(t, di)| t + step * di).collect();
            let (et, gt) = eval(&trial, fft);
            if et <= e + 1e-4 * step * slope {
                accepted = Some((trial, et, gt));
                break;
            }
            step *= 0.5;
        }
        let Some((trial, et, gt)) = accepted else {
            break;
        };
        let sv: Vec<f64> = trial.iter().zip(&th).map(|(a, b)| a - b).collect();
        let yv: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&sv, &yv);
        if sy > 1e-12 {
            hist.push((sv, yv, 1.0 / sy));
            if hist.len() > 6 {
                hist.remove(0);
            }
        }
        let gain = e - et;
        th = trial;
        e = et;
        g = gt;
        out.iterations = it + 1;
        if gain < 1e-7 {
            break;
        }
    }
    out.entropy[1] = e;
    let r: Vec<f64> = th.iter().map(|t| t / kc).collect();
    let r = remove_poly(&r, order_removed);
    correct(ifm, &r, sound_speed);
    out.motion_m = r;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autofocus::testdata::{motion, rms, synthetic};

    const C: f64 = 343.0;

    #[test]
    fn gradient_matches_finite_differences() {
        let pts = [(0.03, 0.4, 1.0), (-0.05, 0.42, 0.7), (0.0, 0.38, 0.5)];
        let ifm = synthetic(&pts, &motion(50, 0.002));
        let mut fft = Fft::new();
        let im = Imager::new(&ifm, C, &mut fft);
        let r: Vec<f64> = (0..50).map(|n| 0.001 * m::sin(0.7 * n as f64)).collect();
        let (_, g) = im.entropy_grad(&ifm.spectra.data, &r, &mut fft);
        let scale = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for n in [0, 7, 24, 49] {
            let h = 1e-8;
            let mut a = r.clone();
            a[n] += h;
            let mut b = r.clone();
            b[n] -= h;
            let fd = (im.entropy_grad(&ifm.spectra.data, &a, &mut fft).0
                - im.entropy_grad(&ifm.spectra.data, &b, &mut fft).0)
                / (2.0 * h);
            assert!(
                (fd - g[n]).abs() <= 1e-4 * scale,
                "chirp {n}: analytic {} finite difference {fd}",
                g[n]
            );
        }
    }

    #[test]
    fn leaves_a_still_point_alone() {
        let mut ifm = synthetic(&[(0.0, 0.4, 1.0)], &[0.0; 50]);
        let before = ifm.spectra.data.clone();
        let r = min_entropy(&mut ifm, C, ENTROPY_ITERATIONS, 2, &mut Fft::new()).unwrap();
        assert!(rms(&r.motion_m) < 1e-7, "moved {} m", rms(&r.motion_m));
        let d: f64 = before
            .iter()
            .zip(&ifm.spectra.data)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(d < 1e-3, "data changed by {d}");
        // Points off the centre: the range-Doppler image is not the focused image (their range
        // curvature beyond the quadratic), so a small phantom is left (0.16 mm measured, under
        // the 0.2 mm held here; in the pipeline the motion test keeps still swipes untouched).
        let mut ifm = synthetic(
            &[(0.0, 0.4, 1.0), (0.06, 0.42, 1.0), (-0.06, 0.42, 1.0)],
            &[0.0; 50],
        );
        let r = min_entropy(&mut ifm, C, ENTROPY_ITERATIONS, 2, &mut Fft::new()).unwrap();
        assert!(rms(&r.motion_m) < 2e-4, "moved {} m", rms(&r.motion_m));
    }

    #[test]
    fn recovers_motion_on_a_point() {
        let truth = motion(50, 0.002);
        let mut ifm = synthetic(&[(0.02, 0.4, 1.0)], &truth);
        let r = min_entropy(&mut ifm, C, 60, 2, &mut Fft::new()).unwrap();
        let err: Vec<f64> = r.motion_m.iter().zip(&truth).map(|(a, b)| a - b).collect();
        let err = remove_poly(&err, 2);
        assert!(r.entropy[1] < r.entropy[0]);
        assert!(
            rms(&err) < 0.05 * rms(&truth),
            "residual {} m of {} m",
            rms(&err),
            rms(&truth)
        );
    }
}
