//! The azimuth sub-band split of Theorem 1 over bands (`mpga`): a partition of unity over range
//! rate, and the split of the IF data into its bands (the space-variant stage splits the same
//! way block by block, and its tests hold it to this one).
use crate::fft::Fft;
use crate::spectra::RangeSpectra;
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// (bands, frequency columns, chirps, padded azimuth length) of the stage's buffers.
pub(crate) type Dims = (usize, usize, usize, usize);

/// An azimuth bin's lower band, the upper band's share, and its range rate (m per chirp).
pub(crate) type Pair = (usize, f64, f64);

/// A triangular partition of unity over range rate rho (m per chirp): `bands` bands centred
/// evenly on [-span, span], the end bands flat beyond it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Partition {
    /// Number of bands (at least 2).
    pub bands: usize,
    /// Half-span of the band centres, m per chirp.
    pub span_m: f64,
}

impl Partition {
    /// `bands` bands over +-`span_m`.
    pub fn new(bands: usize, span_m: f64) -> Self {
        Partition {
            bands: bands.max(2),
            span_m,
        }
    }

    /// Centre of band b, m per chirp.
    pub fn centre(&self, b: usize) -> f64 {
        -self.span_m + 2.0 * self.span_m * b as f64 / (self.bands - 1) as f64
    }

    /// The two bands that share range rate rho: (b, t) with weight 1 - t on band b and t on
    /// band b + 1 (t = 0 at and beyond the ends); the same weights as [`Partition::weight`].
    pub fn pair(&self, rho: f64) -> (usize, f64) {
        let half = 2.0 * self.span_m / (self.bands - 1) as f64;
        let u = (rho + self.span_m) / half;
        if !(u > 0.0) {
            (0, 0.0)
        } else if u >= (self.bands - 1) as f64 {
            (self.bands - 1, 0.0)
        } else {
            let b = (u as usize).min(self.bands - 2);
            (b, u - b as f64)
        }
    }

    /// Weight of band b at range rate rho; the weights of all bands sum to one.
    pub fn weight(&self, b: usize, rho: f64) -> f64 {
        let c = self.centre(b);
        let half = 2.0 * self.span_m / (self.bands - 1) as f64;
        if (b == 0 && rho <= c) || (b == self.bands - 1 && rho >= c) {
            1.0
        } else {
            let d = m::fabs(rho - c) / half;
            if d < 1.0 {
                1.0 - d
            } else {
                0.0
            }
        }
    }
}

/// 1 / K_R^k per column (0 where the frequency is not positive).
pub(crate) fn inverse_wavenumbers(s: &RangeSpectra, sound_speed: f64) -> Vec<f64> {
    (0..s.n_freq)
        .map(|k| {
            let f = s.freq(k);
            if f > 0.0 {
                sound_speed / (4.0 * PI * f)
            } else {
                0.0
            }
        })
        .collect()
}

/// The spectra frequency-major: column k's chirps at k n_chirps.
pub(crate) fn columns_of(s: &RangeSpectra) -> Vec<C64> {
    let (nc, nf) = (s.n_chirps, s.n_freq);
    let mut x = vec![C64::new(0.0, 0.0); nf * nc];
    for n in 0..nc {
        for k in 0..nf {
            x[k * nc + n] = s.data[n * nf + k];
        }
    }
    x
}

/// Scratch for [`split`]: the padded columns (nf na) and the bands (nb nf na).
pub(crate) fn buffers((nb, nf, _, na): Dims) -> (Vec<C64>, Vec<C64>) {
    (
        vec![C64::new(0.0, 0.0); nf * na],
        vec![C64::new(0.0, 0.0); nb * nf * na],
    )
}

/// Theorem 1's numerator sum_k Im(s_{n+1} s_n^*) / K_R^k and energy per band and chirp pair
/// (band-major) of the bands [`split`] left in `subs`; `inv_kr` holds 1 / K_R^k (0 where the
/// frequency is not positive, whose energy still counts, as in `mpga::theorem1`).
pub(crate) fn band_sums(
    subs: &[C64],
    (nb, nf, nc, na): Dims,
    inv_kr: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let mut num = vec![0.0; nb * nc];
    let mut den = vec![0.0; nb * nc];
    if nc < 2 {
        return (num, den);
    }
    for b in 0..nb {
        let (nb_, db) = (
            &mut num[b * nc..(b + 1) * nc],
            &mut den[b * nc..(b + 1) * nc],
        );
        for (k, &inv) in inv_kr.iter().enumerate().take(nf) {
            let yc = &subs[(b * nf + k) * na..(b * nf + k) * na + nc];
            let mut p0 = yc[0].norm_sqr();
            for n in 0..nc - 1 {
                let p1 = yc[n + 1].norm_sqr();
                nb_[n] += (yc[n + 1] * yc[n].conj()).im * inv;
                db[n] += 0.5 * (p0 + p1);
                p0 = p1;
            }
        }
    }
    (num, den)
}

/// 2 pi nu_j of azimuth bin `j` of `na` (cycles per chirp; bins from na / 2 on are negative, the
/// middle one included): the range rate of bin j at column k is this over kr_k.
pub(crate) fn two_pi_nu(j: usize, na: usize) -> f64 {
    let nu = if j < na / 2 {
        j as f64 / na as f64
    } else {
        (j as f64 - na as f64) / na as f64
    };
    2.0 * PI * nu
}

/// The bin whose 2 pi nu is `two_pi_nu` at a column of wavenumber `kr`: its two bands, the
/// split between them and its range rate rho = 2 pi nu / kr (band 0 whole where kr is not
/// positive).
pub(crate) fn bin_pair(part: &Partition, kr: f64, two_pi_nu: f64) -> Pair {
    if kr > 0.0 {
        let rho = two_pi_nu / kr;
        let (b, t) = part.pair(rho);
        (b, t, rho)
    } else {
        (0, 0.0, 0.0)
    }
}

/// [`bin_pair`] for every (column k, azimuth bin j) of `na` bins.
pub(crate) fn pairs_of(part: &Partition, kr: &[f64], na: usize) -> Vec<Pair> {
    kr.iter()
        .flat_map(|&kr| (0..na).map(move |j| bin_pair(part, kr, two_pi_nu(j, na))))
        .collect()
}

/// Splits the frequency-major data `x` (nf columns of nc chirps) into the bands: `subs` holds band
/// b's column k at (b nf + k) na, its first nc samples the band's share (they sum to `x` over the
/// bands). Returns each band's energy and energy x range rate. `pairs` gives every (column,
/// azimuth bin)'s two bands, their split and its range rate; `cols` is scratch (nf na).
pub(crate) fn split(
    x: &[C64],
    (nb, nf, nc, na): Dims,
    pairs: &[Pair],
    cols: &mut [C64],
    subs: &mut [C64],
    fft: &mut Fft,
) -> Vec<(f64, f64)> {
    let scale = 1.0 / na as f64;
    // Every column zero-padded, transformed in one batch.
    for k in 0..nf {
        let c = &mut cols[k * na..(k + 1) * na];
        c[..nc].copy_from_slice(&x[k * nc..(k + 1) * nc]);
        c[nc..].iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
    }
    fft.forward_chunks(cols, na);
    // Split every azimuth bin between its two bands; keep each band's centroid moments.
    subs.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
    let mut moment = vec![(0.0, 0.0); nb];
    for k in 0..nf {
        let p = &pairs[k * na..(k + 1) * na];
        for (j, (v, &(b, t, rho))) in cols[k * na..(k + 1) * na].iter().zip(p).enumerate() {
            let e = v.norm_sqr();
            subs[(b * nf + k) * na + j] = *v * ((1.0 - t) * scale);
            moment[b].0 += (1.0 - t) * (1.0 - t) * e;
            moment[b].1 += (1.0 - t) * (1.0 - t) * e * rho;
            if t > 0.0 {
                subs[((b + 1) * nf + k) * na + j] = *v * (t * scale);
                moment[b + 1].0 += t * t * e;
                moment[b + 1].1 += t * t * e * rho;
            }
        }
    }
    fft.inverse_chunks(subs, na);
    moment
}
