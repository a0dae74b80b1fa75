//! FFTs behind one small type: rustfft with `std`, an in-crate radix-2 + Bluestein FFT without it.
//!
//! Both are unnormalised: `inverse(forward(x)) = n x`.
use crate::C64;
use alloc::vec::Vec;

/// A reusable FFT engine; caches plans (rustfft) or twiddles (fallback) per length.
pub struct Fft {
    #[cfg(feature = "std")]
    planner: rustfft::FftPlanner<f64>,
    #[cfg(feature = "std")]
    scratch: Vec<C64>,
    /// Real-input plans (realfft: half the work of a complex FFT on real data).
    #[cfg(feature = "std")]
    real: realfft::RealFftPlanner<f64>,
    /// Single-precision plans, for estimates that need no more (the ambient stage's Welch).
    #[cfg(feature = "std")]
    planner32: rustfft::FftPlanner<f32>,
    #[cfg(feature = "std")]
    scratch32: Vec<num_complex::Complex32>,
}

impl Default for Fft {
    fn default() -> Self {
        Self::new()
    }
}

impl Fft {
    /// A new engine with empty caches.
    pub fn new() -> Self {
        Fft {
            #[cfg(feature = "std")]
            planner: rustfft::FftPlanner::new(),
            #[cfg(feature = "std")]
            scratch: Vec::new(),
            #[cfg(feature = "std")]
            real: realfft::RealFftPlanner::new(),
            #[cfg(feature = "std")]
            planner32: rustfft::FftPlanner::new(),
            #[cfg(feature = "std")]
            scratch32: Vec::new(),
        }
    }

    /// Forward FFTs in single precision of every consecutive `len`-sample chunk of `buf` (one
    /// plan for all; twice the SIMD lanes of f64), for power estimates whose 1e-7 relative
    /// rounding is far under their own variance. `buf.len()` must be a multiple of `len`.
    pub fn forward_chunks_f32(&mut self, buf: &mut [num_complex::Complex32], len: usize) {
        if len <= 1 || buf.is_empty() || !buf.len().is_multiple_of(len) {
            return;
        }
        #[cfg(feature = "std")]
        {
            let plan = self.planner32.plan_fft_forward(len);
            let need = plan.get_inplace_scratch_len();
            if self.scratch32.len() < need {
                self.scratch32
                    .resize(need, num_complex::Complex32::new(0.0, 0.0));
            }
            plan.process_with_scratch(buf, &mut self.scratch32[..need]);
        }
        #[cfg(not(feature = "std"))]
        {
            let mut z = alloc::vec![C64::new(0.0, 0.0); len];
            for c in buf.chunks_mut(len) {
                for (d, v) in z.iter_mut().zip(c.iter()) {
                    *d = C64::new(v.re as f64, v.im as f64);
                }
                fallback::fft(&mut z, false);
                for (d, v) in c.iter_mut().zip(&z) {
                    *d = num_complex::Complex32::new(v.re as f32, v.im as f32);
                }
            }
        }
    }

    /// Forward transform of the real `x` (even length n, used as scratch): the n/2 + 1 bins
    /// 0..=n/2 into `out`, as [`Fft::forward`] would give them.
    pub fn forward_real(&mut self, x: &mut [f64], out: &mut [C64]) {
        let n = x.len();
        debug_assert!(n.is_multiple_of(2) && out.len() == n / 2 + 1);
        #[cfg(feature = "std")]
        {
            let plan = self.real.plan_fft_forward(n);
            let need = plan.get_scratch_len();
            if self.scratch.len() < need {
                self.scratch.resize(need, C64::new(0.0, 0.0));
            }
            // Lengths are checked above; realfft reports nothing else.
            let _ = plan.process_with_scratch(x, out, &mut self.scratch[..need]);
        }
        #[cfg(not(feature = "std"))]
        {
            let mut z: Vec<C64> = x.iter().map(|&v| C64::new(v, 0.0)).collect();
            self.forward(&mut z);
            out.copy_from_slice(&z[..n / 2 + 1]);
        }
    }

    /// Inverse of [`Fft::forward_real`] without the 1/n factor: the real signal whose spectrum
    /// has bins 0..=n/2 `spec` (Hermitian; used as scratch, the imaginary parts of bins 0 and n/2
    /// are taken as zero) into `out` (length n).
    pub fn inverse_real(&mut self, spec: &mut [C64], out: &mut [f64]) {
        let n = out.len();
        debug_assert!(n.is_multiple_of(2) && spec.len() == n / 2 + 1);
        spec[0].im = 0.0;
        spec[n / 2].im = 0.0;
        #[cfg(feature = "std")]
        {
            let plan = self.real.plan_fft_inverse(n);
            let need = plan.get_scratch_len();
            if self.scratch.len() < need {
                self.scratch.resize(need, C64::new(0.0, 0.0));
            }
            let _ = plan.process_with_scratch(spec, out, &mut self.scratch[..need]);
        }
        #[cfg(not(feature = "std"))]
        {
            let mut z = alloc::vec![C64::new(0.0, 0.0); n];
            z[..n / 2 + 1].copy_from_slice(spec);
            for k in 1..n / 2 {
                z[n - k] = spec[k].conj();
            }
            self.inverse(&mut z);
            for (o, v) in out.iter_mut().zip(&z) {
                *o = v.re;
            }
        }
    }

    /// In-place forward transform, `X[k] = sum_n x[n] e^{-2 pi i n k / N}`.
    pub fn forward(&mut self, buf: &mut [C64]) {
        self.run_chunks(buf, buf.len(), false)
    }

    /// In-place inverse transform without the 1/N factor.
    pub fn inverse(&mut self, buf: &mut [C64]) {
        self.run_chunks(buf, buf.len(), true)
    }

    /// Forward FFTs of every consecutive `len`-sample chunk of `buf` (one plan for all: many short
    /// transforms cost less than one call each). `buf.len()` must be a multiple of `len`.
    pub fn forward_chunks(&mut self, buf: &mut [C64], len: usize) {
        self.run_chunks(buf, len, false)
    }

    /// Inverse FFTs of every consecutive `len`-sample chunk of `buf`, as [`Fft::forward_chunks`].
    pub fn inverse_chunks(&mut self, buf: &mut [C64], len: usize) {
        self.run_chunks(buf, len, true)
    }

    #[cfg(feature = "std")]
    fn run_chunks(&mut self, buf: &mut [C64], len: usize, inverse: bool) {
        if len <= 1 || buf.is_empty() || !buf.len().is_multiple_of(len) {
            return;
        }
        let plan = if inverse {
            self.planner.plan_fft_inverse(len)
        } else {
            self.planner.plan_fft_forward(len)
        };
        let need = plan.get_inplace_scratch_len();
        if self.scratch.len() < need {
            self.scratch.resize(need, C64::new(0.0, 0.0));
        }
        // rustfft transforms every len-chunk of the buffer in one call.
        plan.process_with_scratch(buf, &mut self.scratch[..need]);
    }

    #[cfg(not(feature = "std"))]
    fn run_chunks(&mut self, buf: &mut [C64], len: usize, inverse: bool) {
        if len <= 1 || !buf.len().is_multiple_of(len) {
            return;
        }
        for c in buf.chunks_mut(len) {
            fallback::fft(c, inverse)
        }
    }
}

/// The portable FFT used without `std` (and tested against the naive DFT with it).
pub mod fallback {
    use crate::m;
    use crate::C64;
    use alloc::vec;
    use alloc::vec::Vec;
    use core::f64::consts::PI;

    /// In-place FFT of any length: radix-2 for powers of two, Bluestein's chirp-z otherwise.
    pub fn fft(buf: &mut [C64], inverse: bool) {
        let n = buf.len();
        if n <= 1 {
            return;
        }
        if n.is_power_of_two() {
            radix2(buf, inverse);
        } else {
            bluestein(buf, inverse);
        }
    }

    fn radix2(a: &mut [C64], inverse: bool) {
        let n = a.len();
        let mut j = 0usize;
        for i in 1..n {
            let mut bit = n >> 1;
            while j & bit != 0 {
                j ^= bit;
                bit >>= 1;
            }
            j |= bit;
            if i < j {
                a.swap(i, j);
            }
        }
        let sign = if inverse { 1.0 } else { -1.0 };
        let mut len = 2;
        while len <= n {
            let ang = sign * 2.0 * PI / len as f64;
            let half = len / 2;
            // Twiddles computed directly (not by recurrence) to keep the error at O(eps log n).
            let tw: Vec<C64> = (0..half)
                .map(|k| C64::new(m::cos(ang * k as f64), m::sin(ang * k as f64)))
                .collect();
            for start in (0..n).step_by(len) {
                for k in 0..half {
                    let u = a[start + k];
                    let v = a[start + k + half] * tw[k];
                    a[start + k] = u + v;
                    a[start + k + half] = u - v;
                }
            }
            len <<= 1;
        }
    }

    fn bluestein(a: &mut [C64], inverse: bool) {
        let n = a.len();
        let m2 = (2 * n - 1).next_power_of_two();
        let sign = if inverse { 1.0 } else { -1.0 };
        // w[k] = exp(sign * i pi k^2 / n), with k^2 reduced mod 2n for accuracy.
        let w: Vec<C64> = (0..n)
            .map(|k| {
                let kk = ((k as u128 * k as u128) % (2 * n as u128)) as f64;
                let ang = sign * PI * kk / n as f64;
                C64::new(m::cos(ang), m::sin(ang))
            })
            .collect();
        let mut x = vec![C64::new(0.0, 0.0); m2];
        for k in 0..n {
            x[k] = a[k] * w[k];
        }
        let mut y = vec![C64::new(0.0, 0.0); m2];
        y[0] = w[0].conj();
        for k in 1..n {
            y[k] = w[k].conj();
            y[m2 - k] = w[k].conj();
        }
        radix2(&mut x, false);
        radix2(&mut y, false);
        for (xi, yi) in x.iter_mut().zip(&y) {
            *xi *= *yi;
        }
        radix2(&mut x, true);
        let scale = 1.0 / m2 as f64;
        for k in 0..n {
            a[k] = x[k] * scale * w[k];
        }
    }
}

/// A length >= `n` that this build's FFT runs fast, for transforms whose length is free (zero
/// padding, Bluestein's convolution). With `std` (rustfft) the least even 2^a 3^b: measured with
/// rustfft 6.4, 162 and 324 points cost 0.78 and 0.63 of 256 and 512, while 150, 200 and 360 cost
/// 1.0, 1.24 and 0.86 of the next power of two. Without, the next power of two: the in-crate
/// fallback is radix-2, and any other length would go through its Bluestein, three times larger.
pub fn fast_len(n: usize) -> usize {
    let n = n.max(2);
    let best = n.next_power_of_two();
    #[cfg(feature = "std")]
    let best = {
        let mut best = best;
        let mut p3 = 1usize;
        while p3 < best {
            let mut v = 2 * p3;
            while v < n {
                v *= 2;
            }
            best = best.min(v);
            p3 *= 3;
        }
        best
    };
    best
}

/// Signed index of FFT bin `b` of `n`: 0, 1, .., n/2, then -(n/2 - 1), .., -1 (as f64).
pub fn signed_bin(b: usize, n: usize) -> f64 {
    if b <= n / 2 {
        b as f64
    } else {
        b as f64 - n as f64
    }
}

/// The textbook O(N^2) DFT, the reference that the FFTs are tested against.
pub fn naive_dft(x: &[C64], inverse: bool) -> Vec<C64> {
    let n = x.len();
    let sign = if inverse { 1.0 } else { -1.0 };
    (0..n)
        .map(|k| {
            let mut acc = C64::new(0.0, 0.0);
            for (j, v) in x.iter().enumerate() {
                let kj = ((k as u128 * j as u128) % n as u128) as f64;
                let ang = sign * 2.0 * core::f64::consts::PI * kj / n as f64;
                acc += *v * C64::new(crate::m::cos(ang), crate::m::sin(ang));
            }
            acc
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::SmallRng, Rng, SeedableRng};

    fn random(n: usize, seed: u64) -> Vec<C64> {
        let mut r = SmallRng::seed_from_u64(seed);
        (0..n)
            .map(|_| C64::new(r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0)))
            .collect()
    }

    fn max_err(a: &[C64], b: &[C64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max)
    }

    /// Single-precision chunks: each chunk's transform within f32 rounding of the f64 DFT.
    #[test]
    fn f32_chunks_match_the_dft_to_single_precision() {
        let mut fft = Fft::new();
        let x = random(3 * 256, 5);
        let mut z: Vec<num_complex::Complex32> = x
            .iter()
            .map(|v| num_complex::Complex32::new(v.re as f32, v.im as f32))
            .collect();
        fft.forward_chunks_f32(&mut z, 256);
        for c in 0..3 {
            let want = naive_dft(&x[c * 256..(c + 1) * 256], false);
            let got: Vec<C64> = z[c * 256..(c + 1) * 256]
                .iter()
                .map(|v| C64::new(v.re as f64, v.im as f64))
                .collect();
            // |X| is about 16 here; f32 rounding over 8 stages is about 1e-5 of it.
            let e = max_err(&got, &want);
            assert!(e < 1e-4 && e > 0.0, "chunk {c}: {e}");
        }
    }

    #[test]
    fn engine_matches_naive_dft_on_seeded_random_input() {
        let mut fft = Fft::new();
        for (i, &n) in [1usize, 2, 3, 5, 8, 12, 17, 64, 100, 480, 509, 1024]
            .iter()
            .enumerate()
        {
            for inverse in [false, true] {
                let x = random(n, 7 + i as u64);
                let want = naive_dft(&x, inverse);
                let mut got = x.clone();
                if inverse {
                    fft.inverse(&mut got);
                } else {
                    fft.forward(&mut got);
                }
                let tol = 1e-10 * (n as f64).max(1.0);
                assert!(max_err(&got, &want) < tol, "n={n} inverse={inverse}");
            }
        }
    }

    #[test]
    fn fallback_matches_naive_dft_on_seeded_random_input() {
        for (i, &n) in [2usize, 4, 6, 7, 16, 30, 128, 250, 480, 1000]
            .iter()
            .enumerate()
        {
            for inverse in [false, true] {
                let x = random(n, 100 + i as u64);
                let want = naive_dft(&x, inverse);
                let mut got = x.clone();
                fallback::fft(&mut got, inverse);
                assert!(max_err(&got, &want) < 1e-10 * n as f64, "n={n}");
            }
        }
    }

    #[test]
    fn real_transforms_match_the_complex_ones() {
        for n in [2usize, 16, 4096, 4800] {
            let x: Vec<f64> = random(n, n as u64).iter().map(|v| v.re).collect();
            let mut z: Vec<C64> = x.iter().map(|&v| C64::new(v, 0.0)).collect();
            let mut f = Fft::new();
            f.forward(&mut z);
            let mut half = vec![C64::new(0.0, 0.0); n / 2 + 1];
            f.forward_real(&mut x.clone(), &mut half);
            assert!(max_err(&half, &z[..n / 2 + 1]) < 1e-9 * n as f64, "n {n}");
            let mut back = vec![0.0; n];
            f.inverse_real(&mut half, &mut back);
            let e = back
                .iter()
                .zip(&x)
                .fold(0.0f64, |m, (b, x)| m.max((b / n as f64 - x).abs()));
            assert!(e < 1e-12, "n {n}: round trip error {e}");
        }
    }

    #[cfg(feature = "std")]
    #[test]
    fn fast_lengths_are_the_least_even_3_smooth_lengths() {
        let smooth = |mut v: usize| {
            if !v.is_multiple_of(2) {
                return false;
            }
            for p in [2, 3] {
                while v.is_multiple_of(p) {
                    v /= p;
                }
            }
            v == 1
        };
        for n in 0..2000 {
            let l = fast_len(n);
            assert!(l >= n && smooth(l), "{n} -> {l}");
            assert!((n.max(2)..l).all(|v| !smooth(v)), "{n} -> {l}");
        }
        assert_eq!(
            (fast_len(153), fast_len(191), fast_len(322)),
            (162, 192, 324)
        );
    }

    #[test]
    fn round_trip_scales_by_n() {
        let mut fft = Fft::new();
        let x = random(300, 3);
        let mut y = x.clone();
        fft.forward(&mut y);
        fft.inverse(&mut y);
        for (a, b) in x.iter().zip(&y) {
            assert!((a * 300.0 - b).norm() < 1e-9);
        }
    }
}
