//! Sub-sample alignment of chirp segments (stage 1 and sync): delay from the cross-spectrum's phase
//! slope, exact fractional shifts and band-limited resampling in the frequency domain.
//!
//! All work on the chirp's band only, so a delay of a fraction of a sample is exact (no interpolation
//! kernel) and whatever the recording holds outside the band does not bias it.
use crate::fft::Fft;
use crate::geometry::Acquisition;
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// Bins [lo, hi) of an n-point spectrum that hold the chirp (f0 - 1 kHz to f1 + 1 kHz, below Nyquist).
pub fn band_bins(acq: &Acquisition, n: usize) -> (usize, usize) {
    let fs = acq.sample_rate;
    let df = fs / n as f64;
    let lo = m::floor((acq.chirp.f0 - 1000.0).max(0.0) / df) as usize;
    let hi = (m::ceil((acq.chirp.f1 + 1000.0).min(0.5 * fs) / df) as usize).min(n / 2);
    (lo.max(1), hi.max(lo.max(1) + 1))
}

/// Every positive-frequency bin [1, n/2) of an n-point spectrum: for shifts and resampling.
pub fn full_bins(n: usize) -> (usize, usize) {
    (1, (n / 2).max(2))
}

/// Spectrum of a real segment zero-padded to n.
pub fn spectrum(x: &[f64], n: usize, fft: &mut Fft) -> Vec<C64> {
    let mut b = vec![C64::new(0.0, 0.0); n];
    for (o, &v) in b.iter_mut().zip(x) {
        o.re = v;
    }
    fft.forward(&mut b);
    b
}

/// Delay in samples of `s` relative to `t` (n-point spectra), with the match strength
/// |sum S T*| / sqrt(sum|S|^2 sum|T|^2) over the band (1 = the same waveform).
///
/// First the phase step between neighbouring bins (unambiguous for any delay below n/2), then a
/// weighted least-squares line through the residual phase (slope = the remaining delay, intercept
/// free so a constant phase does not bias it).
pub fn phase_delay(s: &[C64], t: &[C64], band: (usize, usize)) -> (f64, f64) {
    let n = s.len() as f64;
    let (lo, hi) = band;
    let z: Vec<C64> = (lo..hi).map(|k| s[k] * t[k].conj()).collect();
    let mut acc = C64::new(0.0, 0.0);
    for w in z.windows(2) {
        acc += w[1] * w[0].conj();
    }
    let mut d = -m::atan2(acc.im, acc.re) * n / (2.0 * PI);
    let mut r: Vec<C64> = Vec::with_capacity(z.len());
    for _ in 0..2 {
        // Residual phase after removing the current delay, fitted as a + b k.
        let (mut sw, mut sk, mut skk, mut sp, mut skp) = (0.0, 0.0, 0.0, 0.0, 0.0);
        undelay(&z, lo, d, n, &mut r);
        // Phases about their mean phasor, so a constant phase near pi (a chirp played negated,
        // `coded`) does not wrap between -pi and pi from bin to bin.
        let c0 = r.iter().sum::<C64>().conj();
        let c0 = if c0.norm_sqr() > 0.0 {
            c0.unscale(m::sqrt(c0.norm_sqr()))
        } else {
            C64::new(1.0, 0.0)
        };
        for (j, rk) in r.iter().enumerate() {
            let k = (lo + j) as f64;
            let w = rk.norm_sqr();
            let q = *rk * c0;
            let p = m::atan2(q.im, q.re);
            let kk = k - 0.5 * (lo + hi) as f64;
            sw += w;
            sk += w * kk;
            skk += w * kk * kk;
            sp += w * p;
            skp += w * kk * p;
        }
        let den = sw * skk - sk * sk;
        if !(den > 0.0) {
            break;
        }
        let b = (sw * skp - sk * sp) / den;
        d -= b * n / (2.0 * PI);
    }
    undelay(&z, lo, d, n, &mut r);
    let num: C64 = r.iter().sum();
    let es: f64 = (lo..hi).map(|k| s[k].norm_sqr()).sum();
    let et: f64 = (lo..hi).map(|k| t[k].norm_sqr()).sum();
    let q = if es > 0.0 && et > 0.0 {
        num.norm() / m::sqrt(es * et)
    } else {
        0.0
    };
    (d, q)
}

/// The unit phasor exp(i ph).
fn rotor(ph: f64) -> C64 {
    C64::new(m::cos(ph), m::sin(ph))
}

/// `out[j] = z[j] exp(i 2 pi (lo + j) d / n)`: bins from `lo` of an n-point spectrum with a delay
/// of `d` samples taken out, the phasor by a recurrence (one sine and cosine per call, not per
/// bin) renormalised every 64 bins so its rounding stays at 1e-14 over any band.
fn undelay(z: &[C64], lo: usize, d: f64, n: f64, out: &mut Vec<C64>) {
    let step = rotor(2.0 * PI * d / n);
    let mut rot = rotor(2.0 * PI * lo as f64 * d / n);
    out.clear();
    for (j, zk) in z.iter().enumerate() {
        out.push(*zk * rot);
        rot *= step;
        if j % 64 == 63 {
            rot = rot.unscale(m::sqrt(rot.norm_sqr()));
        }
    }
}

/// The band part of spectrum `spec`, delayed by `d` samples, back in time (length n, real part).
pub fn shifted(spec: &[C64], d: f64, band: (usize, usize), fft: &mut Fft, buf: &mut Vec<C64>) {
    let n = spec.len();
    buf.clear();
    buf.resize(n, C64::new(0.0, 0.0));
    let step = -2.0 * PI * d / n as f64;
    let w = C64::new(m::cos(step), m::sin(step));
    let mut r = C64::new(m::cos(step * band.0 as f64), m::sin(step * band.0 as f64));
    for k in band.0..band.1 {
        // Analytic (one-sided) spectrum, doubled: the real part of the inverse is the signal.
        buf[k] = spec[k] * r * (2.0 / n as f64);
        r *= w;
    }
    fft.inverse(buf);
}

/// `len` samples of the band-limited signal x at positions u0 + j rho (x's own sample units).
///
/// A clock offset of some ppm moves the last sample by a small fraction of a sample, so the
/// stretch is a Taylor series about the shifted signal: x(v + e) = x + e x' + e^2 x''/2 + e^3 x'''/6
/// with v = u0 + j and e = j (rho - 1), each derivative exact in the frequency domain (four
/// inverse FFTs; far below -100 dB for |e| < 0.05 sample). Larger stretches use the direct DFT sum.
pub fn resample(
    x: &[f64],
    u0: f64,
    rho: f64,
    len: usize,
    acq: &Acquisition,
    fft: &mut Fft,
) -> Vec<f64> {
    let _ = acq;
    let n = (2 * x.len().max(len)).next_power_of_two();
    let spec = spectrum(x, n, fft);
    let band = full_bins(n);
    let nf = n as f64;
    let e_max = m::fabs(rho - 1.0) * len as f64;
    if e_max < 0.05 {
        // Derivatives of x shifted by u0: (i 2 pi k / n)^p times the shifted spectrum.
        let mut out = vec![0.0; len];
        let mut fact = 1.0;
        let mut buf = vec![C64::new(0.0, 0.0); n];
        for p in 0..4 {
            if p > 0 {
                fact *= p as f64;
            }
            buf.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
            for k in band.0..band.1 {
                let w = 2.0 * PI * k as f64 / nf;
                let ph = w * u0;
                let mut z = spec[k] * C64::new(m::cos(ph), m::sin(ph)) * (2.0 / nf);
                for _ in 0..p {
                    z *= C64::new(0.0, w);
                }
                buf[k] = z;
            }
            fft.inverse(&mut buf);
            for (j, o) in out.iter_mut().enumerate() {
                let e = j as f64 * (rho - 1.0);
                let ep = (0..p).fold(1.0, |a, _| a * e);
                *o += buf[j].re * ep / fact;
            }
        }
        return out;
    }
    (0..len)
        .map(|j| {
            let u = u0 + j as f64 * rho;
            let th = 2.0 * PI * u / nf;
            let w = C64::new(m::cos(th), m::sin(th));
            let mut r = C64::new(m::cos(th * band.0 as f64), m::sin(th * band.0 as f64));
            let mut acc = 0.0;
            for s in &spec[band.0..band.1] {
                acc += (*s * r).re;
                r *= w;
            }
            2.0 * acc / nf
        })
        .collect()
}

/// Least-squares line y = a + b x through the points whose `keep` is set: (a, b).
pub fn line_fit(x: &[f64], y: &[f64], keep: &[bool]) -> (f64, f64) {
    let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((&xi, &yi), &k) in x.iter().zip(y).zip(keep) {
        if k {
            n += 1.0;
            sx += xi;
            sy += yi;
            sxx += xi * xi;
            sxy += xi * yi;
        }
    }
    if n < 1.0 {
        return (0.0, 0.0);
    }
    let den = n * sxx - sx * sx;
    if n < 2.0 || !(den.abs() > 0.0) {
        return (sy / n, 0.0);
    }
    let b = (n * sxy - sx * sy) / den;
    ((sy - b * sx) / n, b)
}

/// Line fit that drops points more than `tol` from a first fit, then refits: (a, b, kept mask).
pub fn robust_line_fit(x: &[f64], y: &[f64], keep: &[bool], tol: f64) -> (f64, f64, Vec<bool>) {
    let (a, b) = line_fit(x, y, keep);
    let mut k2: Vec<bool> = keep
        .iter()
        .zip(x.iter().zip(y))
        .map(|(&k, (&xi, &yi))| k && m::fabs(yi - a - b * xi) <= tol)
        .collect();
    if k2.iter().filter(|&&v| v).count() < 2 {
        k2 = keep.to_vec();
    }
    let (a, b) = line_fit(x, y, &k2);
    (a, b, k2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_delay_finds_fractional_and_large_delays() {
        let acq = Acquisition::default();
        let mut fft = Fft::new();
        let n = 2048;
        for &d in &[0.0, 0.37, -0.81, 3.25, 40.6] {
            let mut a = vec![0.0; n];
            let mut b = vec![0.0; n];
            acq.chirp.add_delayed(&mut a, 48e3, 100.0 / 48e3, 1.0);
            acq.chirp.add_delayed(&mut b, 48e3, (100.0 + d) / 48e3, 0.5);
            let (e, q) = phase_delay(
                &spectrum(&b, n, &mut fft),
                &spectrum(&a, n, &mut fft),
                band_bins(&acq, n),
            );
            assert!((e - d).abs() < 1e-3, "{d}: {e}");
            assert!(q > 0.999);
        }
    }

    #[test]
    fn shift_and_resample_are_exact_in_band() {
        let acq = Acquisition::default();
        let mut fft = Fft::new();
        let n = 2048;
        let mut a = vec![0.0; 1024];
        acq.chirp.add_delayed(&mut a, 48e3, 100.0 / 48e3, 1.0);
        let mut want = vec![0.0; n];
        acq.chirp.add_delayed(&mut want, 48e3, 100.4 / 48e3, 1.0);
        let mut buf = Vec::new();
        shifted(
            &spectrum(&a, n, &mut fft),
            0.4,
            full_bins(n),
            &mut fft,
            &mut buf,
        );
        let err: f64 = (0..n).map(|i| (buf[i].re - want[i]).powi(2)).sum::<f64>();
        let e: f64 = want.iter().map(|v| v * v).sum();
        // The reference (the analytic chirp sampled) aliases what lies above Nyquist: -47 dB.
        assert!(err / e < 1e-4, "shift error {}", err / e);
        // Stretch by 20 ppm and start 0.3 samples late.
        let rho = 1.0 + 20e-6;
        let y = resample(&a, 0.3, rho, 700, &acq, &mut fft);
        let mut err = 0.0;
        for (j, v) in y.iter().enumerate() {
            let t = (0.3 + j as f64 * rho - 100.0) / 48e3;
            err += (v - acq.chirp.value(t)).powi(2);
        }
        assert!(err / e < 1e-4, "resample error {}", err / e);
        // The Taylor path (small stretch) and the direct sum (large stretch) agree.
        let t = resample(&a, 0.3, 1.0 + 2e-5, 700, &acq, &mut fft);
        let d = resample(&a, 0.3, 1.0 + 2e-3, 700, &acq, &mut fft);
        assert!(d.iter().all(|v| v.is_finite()));
        let mut d2 = vec![0.0; 700];
        for (j, o) in d2.iter_mut().enumerate() {
            *o = resample(&a, 0.3 + j as f64 * (1.0 + 2e-5), 1.0, 1, &acq, &mut fft)[0];
        }
        let diff: f64 = t.iter().zip(&d2).map(|(a, b)| (a - b).powi(2)).sum();
        assert!(diff / e < 1e-12, "taylor vs direct {}", diff / e);
    }
}
