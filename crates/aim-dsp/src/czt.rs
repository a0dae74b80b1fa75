//! Chirp-z (zoom) DFT: X_c = sum_p x_p e^{j p (theta0 + c dtheta)} for c = 0..m-1, by Bluestein's
//! identity pc = (p^2 + c^2 - (c - p)^2) / 2 and one FFT convolution. Evaluates a Fourier sum
//! exactly on any uniform output grid, so RMA needs no output interpolation.
use crate::fft::Fft;
use crate::{cis, C64};
use alloc::vec;
use alloc::vec::Vec;

/// A planned zoom DFT for inputs of length n and outputs of length m with step `dtheta`.
pub(crate) struct Czt {
    n: usize,
    m: usize,
    l: usize,
    /// e^{j (p theta0 + dtheta p^2 / 2)} for the inputs.
    pre: Vec<C64>,
    /// FFT of the chirp kernel b_k = e^{-j dtheta k^2 / 2}, k from -(n-1) to m-1 (wrapped).
    b_hat: Vec<C64>,
    /// e^{j dtheta c^2 / 2} for the outputs.
    post: Vec<C64>,
}

impl Czt {
    /// Plans the transform for a start angle `theta0` and step `dtheta`.
    pub(crate) fn new(n: usize, m_out: usize, theta0: f64, dtheta: f64, fft: &mut Fft) -> Self {
        // Any length >= n + m - 1 makes the circular convolution linear.
        let l = crate::fft::fast_len((n + m_out).saturating_sub(1));
        let mut b = vec![C64::new(0.0, 0.0); l];
        for (k, v) in b.iter_mut().enumerate().take(m_out) {
            *v = cis(-0.5 * dtheta * (k as f64) * (k as f64));
        }
        for k in 1..n {
            b[l - k] = cis(-0.5 * dtheta * (k as f64) * (k as f64));
        }
        fft.forward(&mut b);
        let post = (0..m_out)
            .map(|c| cis(0.5 * dtheta * (c as f64) * (c as f64)))
            .collect();
        let pre = (0..n)
            .map(|p| {
                let pf = p as f64;
                cis(pf * theta0 + 0.5 * dtheta * pf * pf)
            })
            .collect();
        Czt {
            n,
            m: m_out,
            l,
            pre,
            b_hat: b,
            post,
        }
    }

    /// X_c = sum_p x_p e^{j p (theta0 + c dtheta)}; `x.len()` must equal the planned n.
    pub(crate) fn run(&self, x: &[C64], fft: &mut Fft, work: &mut Vec<C64>) -> Vec<C64> {
        work.clear();
        work.resize(self.l, C64::new(0.0, 0.0));
        for ((w, &v), &e) in work.iter_mut().zip(x.iter().take(self.n)).zip(&self.pre) {
            *w = v * e;
        }
        fft.forward(work);
        for (w, b) in work.iter_mut().zip(&self.b_hat) {
            *w *= *b;
        }
        fft.inverse(work);
        let s = 1.0 / self.l as f64;
        (0..self.m).map(|c| work[c] * self.post[c] * s).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn czt_matches_direct_sum() {
        let mut fft = Fft::new();
        // Sizes down to one input or one output, and n + m - 1 at a padded length itself (162,
        // 2 x 3^4: the convolution fills the whole transform).
        for (n, mo) in [
            (37, 53),
            (1, 1),
            (1, 9),
            (9, 1),
            (2, 2),
            (100, 63),
            (161, 2),
        ] {
            let x: Vec<C64> = (0..n)
                .map(|i| C64::new((i as f64 * 0.7).sin(), (i as f64 * 0.3).cos()))
                .collect();
            let (th0, dth) = (-0.8, 0.013);
            let czt = Czt::new(x.len(), mo, th0, dth, &mut fft);
            let mut work = Vec::new();
            let got = czt.run(&x, &mut fft, &mut work);
            assert_eq!(got.len(), mo);
            for (c, g) in got.iter().enumerate() {
                let want: C64 = x
                    .iter()
                    .enumerate()
                    .map(|(p, &v)| v * cis(p as f64 * (th0 + c as f64 * dth)))
                    .sum();
                assert!(
                    (g - want).norm() < 1e-9 * (1.0 + want.norm()),
                    "n={n} m={mo} c={c}"
                );
            }
        }
    }
}
