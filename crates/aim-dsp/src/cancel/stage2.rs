//! Stage 2: least-squares channel estimation per chirp, removing every tap outside the target's
//! range span [d1, d2] (the set U2: residual direct path, table, walls, far clutter).
//!
//! The channel y = sum_i h_i x[n - i] is estimated in the frequency domain. The normal matrix of a
//! chirp that fills only 10 to 22 kHz of 0 to 24 kHz is nearly singular (the taps are not
//! identifiable out of band), so the solution is restricted to the chirp's band and regularised
//! (Tikhonov, lambda relative to the peak of |X|^2): H = X* Y / (|X|^2 + lambda) on the band. The
//! chirp is the same every period, so that filter is built once per trace and each chirp costs four
//! FFTs of the period. With a waveform schedule (`updown`) there is one filter per sweep, each chirp
//! estimated against its own.
use crate::cancel::align::full_bins;
use crate::chirp::Sweep;
use crate::fft::Fft;
use crate::geometry::Acquisition;
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;

/// Guard before the emission inside each segment, samples.
pub const GUARD: usize = 16;
/// Default Tikhonov weight relative to max |X|^2. With the spectral taper below an echo in U2 is
/// removed to about -43 dB of itself for any lambda in 1e-8..1e-4 (the floor is the chirp's energy
/// outside the taper's flat part); below 1e-4 the near-empty bins at the band edges amplify white
/// noise once the taps are masked (on the no-object scene S1+S2 falls from 60 to 52 dB at 1e-6).
pub const LAMBDA_REL: f64 = 1e-4;

/// Spectral weight of the channel estimate: 1 over the chirp's band (+-0.5 kHz) and a raised cosine
/// to 0 outside it (over at most 4 kHz, and up to Nyquist). Where the chirp has energy it is 1, so
/// removal is complete; outside, where the taps are not identifiable anyway, the smooth roll-off
/// keeps each echo's estimated impulse response compact, so a strong reflector next to the target
/// span does not leak its sidelobes into it.
fn taper(acq: &Acquisition, f: f64) -> f64 {
    let (a, b) = (acq.chirp.f0 - 1500.0, acq.chirp.f1 + 800.0);
    let lo_w = a.clamp(1.0, 4000.0);
    let hi_w = (0.5 * acq.sample_rate - b).clamp(1.0, 4000.0);
    let rc = |x: f64| 0.5 * (1.0 + m::cos(core::f64::consts::PI * x.clamp(0.0, 1.0)));
    if f < a {
        rc((a - f) / lo_w)
    } else if f > b {
        rc((f - b) / hi_w)
    } else {
        1.0
    }
}

/// The per-trace factorisation: the chirp's spectrum and its regularised in-band inverse.
pub struct ChannelFilter {
    /// FFT length.
    pub n: usize,
    /// Samples of each period the model covers (from GUARD before the emission).
    pub seg_len: usize,
    x: Vec<C64>,
    inv: Vec<C64>,
}

impl ChannelFilter {
    /// Factors the normal equations once for segments of `seg_len` samples (chirp at GUARD).
    pub fn new(acq: &Acquisition, seg_len: usize, lambda_rel: f64, fft: &mut Fft) -> Self {
        Self::new_as(acq, Sweep::Up, seg_len, lambda_rel, fft)
    }

    /// [`ChannelFilter::new`] for chirps sweeping as `sweep`.
    pub fn new_as(
        acq: &Acquisition,
        sweep: Sweep,
        seg_len: usize,
        lambda_rel: f64,
        fft: &mut Fft,
    ) -> Self {
        let fs = acq.sample_rate;
        let n = (seg_len + acq.chirp.len_samples(fs) + 1).next_power_of_two();
        let mut x = vec![0.0; n];
        acq.chirp
            .add_delayed_as(sweep, &mut x, fs, GUARD as f64 / fs, 1.0);
        let xs = crate::cancel::align::spectrum(&x, n, fft);
        let band = full_bins(n);
        let peak = xs[band.0..band.1]
            .iter()
            .fold(0.0f64, |a, v| a.max(v.norm_sqr()));
        let lam = lambda_rel.max(0.0) * peak + 1e-300;
        // Two-sided (Hermitian) so the taps stay real and masking them is exact.
        let inv = (0..n)
            .map(|k| {
                let kk = if k <= n / 2 { k } else { n - k };
                if (band.0..band.1).contains(&kk) {
                    xs[k].conj() * taper(acq, kk as f64 * fs / n as f64) / (xs[k].norm_sqr() + lam)
                } else {
                    C64::new(0.0, 0.0)
                }
            })
            .collect();
        ChannelFilter {
            n,
            seg_len,
            x: xs,
            inv,
        }
    }

    /// Removes from `seg` (GUARD samples before a chirp's emission, then the period) every channel
    /// tap outside [keep_lo, keep_hi] (tap positions in samples from the segment start; the
    /// chirp itself sits at GUARD). `buf` and `h` are scratch of length n.
    pub fn remove_outside(
        &self,
        seg: &mut [f64],
        keep_lo: f64,
        keep_hi: f64,
        fft: &mut Fft,
        buf: &mut Vec<C64>,
        h: &mut Vec<C64>,
    ) {
        // Every signal here is real (the segment, the taps, what is subtracted): real-input FFTs
        // over the n / 2 + 1 non-negative bins, half the work of complex ones.
        let n = self.n;
        let nh = n / 2 + 1;
        let mut r = vec![0.0; n];
        r[..seg.len().min(n)].copy_from_slice(&seg[..seg.len().min(n)]);
        buf.clear();
        buf.resize(nh, C64::new(0.0, 0.0));
        fft.forward_real(&mut r, buf);
        // Channel estimate (real taps, times n from the unnormalised inverse).
        h.clear();
        h.extend(buf.iter().zip(&self.inv).map(|(y, f)| *y * *f));
        fft.inverse_real(h, &mut r);
        // Keep only the U2 taps (outside the target span), which is what we subtract.
        let lo = m::ceil(keep_lo).max(0.0) as usize;
        let hi = (m::floor(keep_hi).max(-1.0) + 1.0) as usize;
        for v in r.iter_mut().take(hi.min(n)).skip(lo.min(n)) {
            *v = 0.0;
        }
        fft.forward_real(&mut r, h);
        // y - x * h_U2, with the 1 / n of both inverses.
        let scale = 1.0 / (n as f64 * n as f64);
        for (b, (x, hk)) in buf.iter_mut().zip(self.x.iter().zip(h.iter())) {
            *b = *x * *hk * scale;
        }
        fft.inverse_real(buf, &mut r);
        for (s, b) in seg.iter_mut().zip(r.iter()) {
            *s -= b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ill-conditioned case: a chirp filling only 10-22 kHz of 0-24 kHz. Taps outside the
    /// span go, taps inside stay, and nothing blows up.
    #[test]
    fn removes_u2_keeps_u1_in_an_ill_conditioned_band() {
        let acq = Acquisition::default();
        let fs = acq.sample_rate;
        let mut fft = Fft::new();
        let seg_len = 4000;
        let f = ChannelFilter::new(&acq, seg_len, LAMBDA_REL, &mut fft);
        let g = GUARD as f64 / fs;
        // U1: target echoes 2.0-2.6 ms; U2: what stage 1 left of the direct path, a table at 0.9 ms
        // and a wall at 6.4 ms, each about 20 dB above the targets.
        let mut u1 = vec![0.0; seg_len];
        for (d, a) in [(2.0e-3, 1e-3), (2.31e-3, 0.7e-3), (2.6e-3, 1.2e-3)] {
            acq.chirp.add_delayed(&mut u1, fs, g + d, a);
        }
        let mut y = u1.clone();
        for (d, a) in [(0.7 / fs, 0.01), (0.87e-3, 0.01), (6.41e-3, 0.005)] {
            acq.chirp.add_delayed(&mut y, fs, g + d, a);
        }
        let y0 = y.clone();
        let (mut b, mut h) = (Vec::new(), Vec::new());
        let lo = GUARD as f64 + 1.6e-3 * fs;
        let hi = GUARD as f64 + 3.0e-3 * fs;
        f.remove_outside(&mut y, lo, hi, &mut fft, &mut b, &mut h);
        assert!(y.iter().all(|v| v.is_finite()));
        let err: f64 = y.iter().zip(&u1).map(|(a, b)| (a - b).powi(2)).sum();
        let e1: f64 = u1.iter().map(|v| v * v).sum();
        let rel = 10.0 * (err / e1).log10();
        let e2: f64 = y0.iter().zip(&u1).map(|(a, b)| (a - b).powi(2)).sum();
        assert!(
            10.0 * (e2 / err).log10() > 35.0,
            "U2 removed by only {:.1} dB",
            10.0 * (e2 / err).log10()
        );
        assert!(rel < -15.0, "residual {rel:.1} dB of the target echoes");
    }
}
