//! What every autofocus shares: polynomial detrending of a motion estimate, the motion correction
//! of the IF matrix, the hash that keys per-trajectory caches, and the least phase worth
//! correcting (the motion test's bar and MPGA's early stop, here so neither imports the other).
use crate::dechirp::IfMatrix;
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// The least motion worth correcting, as an rms phase at the centre frequency, rad: an rms
/// phase error sigma keeps exp(-sigma^2) of the peak (Marechal), 0.999 at 0.0316 rad, the
/// issue's image-correlation bar.
pub const RELEVANT_PHASE_RAD: f64 = 0.0316;

/// FNV-1a over 64-bit words: the key of a per-trajectory cache.
pub(crate) struct Fnv(pub(crate) u64);

impl Fnv {
    /// Started on an IF matrix's frequency grid (chirps, bins, first bin, spacing).
    pub(crate) fn of_grid(ifm: &IfMatrix) -> Self {
        let s = &ifm.spectra;
        let mut h = Fnv(0xcbf2_9ce4_8422_2325);
        h.eat(s.n_chirps as u64);
        h.eat(s.n_freq as u64);
        h.eat(s.f_start.to_bits());
        h.eat(s.df.to_bits());
        h
    }

    /// Mixes in one word.
    pub(crate) fn eat(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// Least-squares polynomial of `order` (<= 3) over the normalised index t in [-1, 1], evaluated.
pub fn poly_fit(y: &[f64], order: usize) -> Vec<f64> {
    let n = y.len();
    let p = (order + 1).min(n).min(4);
    if p == 0 {
        return vec![0.0; n];
    }
    let t: Vec<f64> = (0..n)
        .map(|i| {
            if n > 1 {
                2.0 * i as f64 / (n - 1) as f64 - 1.0
            } else {
                0.0
            }
        })
        .collect();
    // Normal equations of at most 4 x 4 on [-1, 1]: well conditioned.
    let mut a = [[0.0f64; 5]; 4];
    for (ti, yi) in t.iter().zip(y) {
        let mut pw = [1.0; 4];
        for j in 1..4 {
            pw[j] = pw[j - 1] * ti;
        }
        for r in 0..p {
            for c in 0..p {
                a[r][c] += pw[r] * pw[c];
            }
            a[r][4] += pw[r] * yi;
        }
    }
    // Gaussian elimination with partial pivoting.
    for col in 0..p {
        let piv = (col..p)
            .max_by(|&i, &j| m::fabs(a[i][col]).total_cmp(&m::fabs(a[j][col])))
            .unwrap_or(col);
        a.swap(col, piv);
        if m::fabs(a[col][col]) < 1e-12 {
            return vec![0.0; n];
        }
        for r in 0..p {
            if r != col {
                let f = a[r][col] / a[col][col];
                let pivot_row = a[col];
                for (x, pv) in a[r][col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= f * pv;
                }
            }
        }
    }
    let coef: Vec<f64> = (0..p).map(|r| a[r][4] / a[r][r]).collect();
    t.iter()
        .map(|&ti| {
            let mut v = 0.0;
            let mut pw = 1.0;
            for cf in &coef {
                v += cf * pw;
                pw *= ti;
            }
            v
        })
        .collect()
}

/// `y` minus its least-squares polynomial of `order`.
pub fn remove_poly(y: &[f64], order: usize) -> Vec<f64> {
    let f = poly_fit(y, order);
    y.iter().zip(f).map(|(a, b)| a - b).collect()
}

/// Applies the motion correction e^{+j K_R^k r(n)} to every row.
pub fn correct(ifm: &mut IfMatrix, r: &[f64], sound_speed: f64) {
    let s = &mut ifm.spectra;
    let (f0, df, nf) = (s.f_start, s.df, s.n_freq);
    // Rotate by a recurrence: a sin/cos for the step and one for the phasor every 64 bins. The
    // 64-bin runs are independent recurrences, stepped side by side (one chain at a time waits
    // on each complex product); every bin gets the same products as one run after the other.
    const RUN: usize = 64;
    let runs = nf.div_ceil(RUN);
    let (mut wr, mut wi) = (vec![0.0; runs], vec![0.0; runs]);
    for (n, &rn) in r.iter().enumerate().take(s.n_chirps) {
        if rn == 0.0 {
            continue;
        }
        let ph0 = 4.0 * PI * f0 * rn / sound_speed;
        let dph = 4.0 * PI * df * rn / sound_speed;
        let (sr, si) = (m::cos(dph), m::sin(dph));
        for (q, (c, d)) in wr.iter_mut().zip(wi.iter_mut()).enumerate() {
            let ph = ph0 + dph * (q * RUN) as f64;
            (*c, *d) = (m::cos(ph), m::sin(ph));
        }
        let row = s.row_mut(n);
        for i in 0..RUN {
            for q in 0..runs {
                let Some(v) = row.get_mut(q * RUN + i) else {
                    continue;
                };
                let (c, d) = (wr[q], wi[q]);
                // num_complex's `*v *= w` and `w *= step`, term for term.
                *v = C64::new(v.re * c - v.im * d, v.im * c + v.re * d);
                (wr[q], wi[q]) = (c * sr - d * si, d * sr + c * si);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autofocus::testdata::{motion, synthetic};

    /// The runs stepped side by side give every bin the bits of the plain recurrence (the
    /// former loop: one phasor stepped bin after bin, renewed every 64 bins).
    #[test]
    fn correct_is_the_plain_recurrence_bit_for_bit() {
        let mut ifm = synthetic(&[(0.03, 0.41, 1.0), (-0.06, 0.38, 0.5)], &[0.0; 50]);
        let r = motion(50, 0.002);
        let mut plain = ifm.clone();
        let s = &mut plain.spectra;
        let (f0, df) = (s.f_start, s.df);
        for (n, &rn) in r.iter().enumerate() {
            let ph0 = 4.0 * PI * f0 * rn / 343.0;
            let dph = 4.0 * PI * df * rn / 343.0;
            let step = C64::new(m::cos(dph), m::sin(dph));
            let mut w = C64::new(0.0, 0.0);
            for (k, v) in s.row_mut(n).iter_mut().enumerate() {
                if k % 64 == 0 {
                    let ph = ph0 + dph * k as f64;
                    w = C64::new(m::cos(ph), m::sin(ph));
                }
                *v *= w;
                w *= step;
            }
        }
        correct(&mut ifm, &r, 343.0);
        assert_eq!(ifm.spectra.data, plain.spectra.data);
    }
}
