//! The space-variant stage after MPGA: a range error per strip of the scene instead of one per
//! chirp, for the along-track part of hand motion (our addition; the paper's MPGA has one).
//!
//! An along-track error dx_n changes the path to a scatterer at x offset p by about
//! (x_n - p) dx_n / R: a different range error for every p, which one correction per chirp cannot
//! remove. Because the dechirp references the scene centre's range, such a scatterer's chirp
//! sequence has a nearly constant range rate rho ~ p dx / R (dx the chirp spacing), so filtering
//! every frequency column by range rate (a partition of unity, [`Partition`]) cuts the scene into
//! strips in x. Each round splits the current data, runs Theorem 1 in every band, fits each chirp
//! pair's band increments with a line in rho at the bands' energy centroids (the range error is
//! linear in p; a ridge keeps the slope at zero where the energy is bunched), gives every band the
//! line at its centre (the weights interpolate it back), takes the quadratic off (MPGA's R_s),
//! turns each band by its own e^{+j K_R^k r_b(n)} and sums the bands back.
//!
//! It is a fixed number of rounds, not a converged fit: a correction that differs between bands
//! also reaches the truncation sidelobes of a point that fall in another band, so many rounds
//! drift: a lone point with no error at all (at x = 10 cm) keeps 0.990 / 0.987 / 0.980 / 0.916 of
//! its focus after 2 / 4 / 8 / 20 rounds, while the shapes and the three points gain over 2 to 8
//! rounds (docs/motion.md). The default is 4.
use super::shared::remove_poly;
use super::subband::{bin_pair, inverse_wavenumbers, two_pi_nu, Dims, Partition};
use crate::dechirp::IfMatrix;
use crate::fft::Fft;
use crate::scratch::Scratch;
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// Ridge on the slope across bands, in units of the band span squared: a slope needs energy
/// spread over the strips to be trusted (measured on the shapes and points, docs/motion.md: 0.3
/// keeps the shapes' gain and the three points' peak; without it a lone point drifts).
const RIDGE: f64 = 0.3;

/// What the stage did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpaceVariantResult {
    /// The correction of every band, m per chirp, band-major (bands x n_chirps).
    pub band_m: Vec<f64>,
    /// The correction at rho = 0 (the scene centre), m per chirp.
    pub centre_m: Vec<f64>,
    /// Range rate at each band's centre, m per chirp.
    pub rate_m: Vec<f64>,
    /// Rounds run.
    pub rounds: usize,
}

/// Runs `rounds` rounds on `ifm` in place (stops once a round moves the energy-weighted
/// correction by less than `tolerance_m` rms). `part` gives the bands; fewer than 4 chirps, no
/// energy, a span that is not positive and finite, or a K_R that overflows leave the data
/// untouched. `scratch` holds the bands and the split's tables ([`words`] values; memory the
/// caller reuses: fresh pages are slow to fault in). The data are turned in place, row-major,
/// without a frequency-major copy.
pub(super) fn space_variant(
    ifm: &mut IfMatrix,
    sound_speed: f64,
    part: &Partition,
    rounds: usize,
    tolerance_m: f64,
    fft: &mut Fft,
    scratch: &mut Scratch,
) -> SpaceVariantResult {
    let s = &mut ifm.spectra;
    let (nc, nf, nb) = (s.n_chirps, s.n_freq, part.bands);
    let mut out = SpaceVariantResult {
        band_m: vec![0.0; nb * nc],
        centre_m: vec![0.0; nc],
        rate_m: (0..nb).map(|b| part.centre(b)).collect(),
        rounds: 0,
    };
    let span_ok = part.span_m.is_finite() && part.span_m > 0.0;
    if nc < 4 || nf == 0 || rounds == 0 || !(sound_speed > 0.0) || !span_ok {
        return out;
    }
    let kr: Vec<f64> = (0..nf)
        .map(|k| 4.0 * PI * s.freq(k) / sound_speed)
        .collect();
    if kr.iter().any(|v| !v.is_finite()) {
        return out;
    }
    let dims = (nb, nf, nc, padded(nc));
    let inv_kr = inverse_wavenumbers(s, sound_speed);
    let mut bands = Bands::new(part, &kr, &inv_kr, dims, scratch.take(Bands::words(dims)));
    bands.split(&s.data, fft);
    for round in 0..rounds {
        let (num, den) = (&bands.num, &bands.den);
        let top = den.iter().cloned().fold(0.0, f64::max);
        if !(top > 0.0) || !top.is_finite() {
            break;
        }
        let floor = top * 1e-12;
        let centroid: Vec<f64> = bands
            .moment
            .iter()
            .enumerate()
            .map(|(b, &(e, er))| if e > 0.0 { er / e } else { part.centre(b) })
            .collect();
        // Theorem 1 per band gives each band's increment, which belongs to the band's energy
        // centroid. The range error of a scatterer at offset p is linear in p (hence in rho):
        // fit the increments of each chirp pair with a line in rho and give every band the
        // line at its centre, which the bands' weights interpolate back. The line leaves no
        // band free to drift against its neighbours (with a value per band, the middle band of
        // two points is free: measured to wander off over rounds).
        let mut e = vec![0.0; nb * nc];
        let mut energy = vec![0.0; nb];
        for n in 0..nc - 1 {
            let (mut sw, mut sr, mut srr, mut sd, mut srd) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for b in 0..nb {
                let w = den[b * nc + n];
                energy[b] += w;
                if w <= floor {
                    continue;
                }
                // The IF data carry e^{-j K_R R_e}: a longer path turns the phase back.
                let (d, x) = (-num[b * nc + n] / w, centroid[b]);
                sw += w;
                sr += w * x;
                srr += w * x * x;
                sd += w * d;
                srd += w * x * d;
            }
            // Ridge on the slope: energy bunched in rho (one bright point, say) does not fix a
            // slope, which would then follow noise out to the far bands.
            for b in 0..nb {
                let d = if sw <= floor {
                    0.0
                } else {
                    let (mr, md) = (sr / sw, sd / sw);
                    let var = (srr / sw - mr * mr).max(0.0);
                    let cov = srd / sw - mr * md;
                    let slope = cov / (var + RIDGE * part.span_m * part.span_m);
                    md + slope * (part.centre(b) - mr)
                };
                e[b * nc + n + 1] = e[b * nc + n] + d;
            }
        }
        // MPGA's R_s: the quadratic comes off every band.
        let mut r = vec![0.0; nb * nc];
        for b in 0..nb {
            r[b * nc..(b + 1) * nc].copy_from_slice(&remove_poly(&e[b * nc..(b + 1) * nc], 2));
        }
        let sum: f64 = energy.iter().sum();
        let mut change = 0.0;
        for b in 0..nb {
            let w0 = part.weight(b, 0.0);
            for n in 0..nc {
                let v = r[b * nc + n];
                out.band_m[b * nc + n] += v;
                out.centre_m[n] += w0 * v;
                change += energy[b] / sum * v * v;
            }
        }
        out.rounds += 1;
        // Turn every band by its own correction and sum the bands back; split the sum again
        // only when another round will read it.
        let last = round + 1 == rounds || m::sqrt(change / nc as f64) < tolerance_m;
        let dkr = 4.0 * PI * s.df / sound_speed;
        bands.turn_and_sum(&r, dkr, &mut s.data, if last { None } else { Some(fft) });
        if last {
            break;
        }
    }
    out
}

/// The azimuth length the bands are split at: zero-padded by a quarter (the band filters are
/// smooth in azimuth frequency, so their impulse responses are short; measured: the same images
/// as padding to twice the chirps).
fn padded(nc: usize) -> usize {
    (nc + nc / 4 + 1).next_power_of_two()
}

/// The working memory (complex values) [`space_variant`] takes from its scratch for `bands`
/// bands over `n_freq` columns and `n_chirps` chirps.
pub(super) fn words(bands: usize, n_freq: usize, n_chirps: usize) -> usize {
    Bands::words((bands, n_freq, n_chirps, padded(n_chirps)))
}

/// Columns split and turned per block: a block's padded transforms stay in cache, and only the
/// first `nc` samples of each band are kept (perf on the jittered trace: allocating and clearing
/// the whole-matrix buffers took 19 % of the autofocus, the pair table 10 %).
const BLOCK: usize = 16;

/// The stage's bands of the current data, frequency-major and unpadded (band b's column k at
/// (b nf + k) nc), with Theorem 1's sums over them, and the split's fixed tables and scratch.
struct Bands<'s> {
    dims: Dims,
    /// Every (column, azimuth bin)'s lower band, the upper band's share ([`Partition::pair`])
    /// and range rate (column k's bin j at k na + j).
    lower: &'s mut [u32],
    share: &'s mut [f64],
    rate: &'s mut [f64],
    /// K_R^k per column and its inverse.
    kr: Vec<f64>,
    inv_kr: Vec<f64>,
    /// One block's padded columns (BLOCK na) and padded bands (nb BLOCK na).
    pad: Vec<C64>,
    work: Vec<C64>,
    subs: &'s mut [C64],
    /// Theorem 1's numerator and energy per band and chirp pair (band-major), as
    /// [`super::subband::band_sums`].
    num: Vec<f64>,
    den: Vec<f64>,
    /// Each band's energy and energy x range rate.
    moment: Vec<(f64, f64)>,
    /// Scratch: one band column's energies (nc).
    power: Vec<f64>,
}

/// One band's moments (energy, energy x range rate) while bins are added to them.
struct Held {
    band: usize,
    e: f64,
    er: f64,
}

impl Held {
    const NONE: Held = Held {
        band: usize::MAX,
        e: 0.0,
        er: 0.0,
    };

    fn take(moment: &[(f64, f64)], band: usize) -> Held {
        let (e, er) = moment[band];
        Held { band, e, er }
    }

    /// Adds a bin of weighted energy `we` at range rate `rho`.
    fn add(&mut self, we: f64, rho: f64) {
        self.e += we;
        self.er += we * rho;
    }

    /// Writes the moments back.
    fn put(&self, moment: &mut [(f64, f64)]) {
        if let Some(m) = moment.get_mut(self.band) {
            *m = (self.e, self.er);
        }
    }
}

impl<'s> Bands<'s> {
    /// The complex values [`Bands::new`] takes for `dims`: the bands (nb nf nc) and the tables
    /// (a share and a range rate per bin, f64, and a lower band, u32).
    fn words(dims: Dims) -> usize {
        let (nb, nf, nc, na) = dims;
        let bins = nf * na;
        nb * nf * nc + (2 * bins + bins.div_ceil(2)).div_ceil(2)
    }

    /// The tables for `dims` and the bands, in `mem` ([`Bands::words`] values, contents
    /// overwritten: the caller's spare memory, whose pages are already in).
    fn new(part: &Partition, kr: &[f64], inv_kr: &[f64], dims: Dims, mem: &'s mut [C64]) -> Self {
        let (nb, nf, nc, na) = dims;
        let bins = nf * na;
        let (subs, rest) = mem.split_at_mut(nb * nf * nc);
        // Views of the rest as f64 and u32 (smaller sizes and alignments: these casts cannot fail).
        let rest: &mut [f64] = bytemuck::cast_slice_mut(rest);
        let (share, rest) = rest.split_at_mut(bins);
        let (rate, rest) = rest.split_at_mut(bins);
        let lower: &mut [u32] = bytemuck::cast_slice_mut(rest);
        let lower = &mut lower[..bins];
        let two_pi_nu: Vec<f64> = (0..na).map(|j| two_pi_nu(j, na)).collect();
        for (k, &kr) in kr.iter().enumerate() {
            for (j, &c) in two_pi_nu.iter().enumerate() {
                let (b, t, rho) = bin_pair(part, kr, c);
                lower[k * na + j] = b as u32;
                share[k * na + j] = t;
                rate[k * na + j] = rho;
            }
        }
        subs.fill(C64::new(0.0, 0.0));
        Bands {
            subs,
            dims,
            lower,
            share,
            rate,
            kr: kr.to_vec(),
            inv_kr: inv_kr.to_vec(),
            pad: vec![C64::new(0.0, 0.0); BLOCK * na],
            work: vec![C64::new(0.0, 0.0); nb * BLOCK * na],
            num: vec![0.0; nb * nc],
            den: vec![0.0; nb * nc],
            moment: vec![(0.0, 0.0); nb],
            power: vec![0.0; nc],
        }
    }

    /// Splits the data `x` (row-major, chirps x columns) into the bands (they sum to `x`) and
    /// sums them.
    fn split(&mut self, x: &[C64], fft: &mut Fft) {
        self.clear_sums();
        let nf = self.dims.1;
        for k0 in (0..nf).step_by(BLOCK) {
            self.split_block(x, k0, (k0 + BLOCK).min(nf), fft);
        }
    }

    fn clear_sums(&mut self) {
        self.num.iter_mut().for_each(|v| *v = 0.0);
        self.den.iter_mut().for_each(|v| *v = 0.0);
        self.moment.iter_mut().for_each(|v| *v = (0.0, 0.0));
    }

    /// Columns k0..k1 of `x`: zero-padded, transformed, every azimuth bin shared between its two
    /// bands, transformed back, kept, and added to Theorem 1's sums and the bands' moments.
    fn split_block(&mut self, x: &[C64], k0: usize, k1: usize, fft: &mut Fft) {
        let (nb, nf, nc, na) = self.dims;
        let bk = k1 - k0;
        let scale = 1.0 / na as f64;
        let pad = &mut self.pad[..bk * na];
        for (i, c) in pad.chunks_exact_mut(na).enumerate() {
            for (n, v) in c[..nc].iter_mut().enumerate() {
                *v = x[n * nf + k0 + i];
            }
            c[nc..].iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
        }
        fft.forward_chunks(pad, na);
        let work = &mut self.work[..nb * bk * na];
        work.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
        // The moments of the bands the bins are going to now, held out of memory (a sum through
        // memory waits on its last store): the same additions in the same order.
        let mut lo = Held::NONE;
        let mut hi = Held::NONE;
        let moment = &mut self.moment;
        for i in 0..bk {
            let k = k0 + i;
            for j in 0..na {
                let (v, b, t, rho) = (
                    pad[i * na + j],
                    self.lower[k * na + j] as usize,
                    self.share[k * na + j],
                    self.rate[k * na + j],
                );
                let e = v.norm_sqr();
                work[(b * bk + i) * na + j] = v * ((1.0 - t) * scale);
                if lo.band != b {
                    lo.put(moment);
                    lo = if hi.band == b {
                        core::mem::replace(&mut hi, Held::NONE)
                    } else {
                        Held::take(moment, b)
                    };
                }
                lo.add((1.0 - t) * (1.0 - t) * e, rho);
                if t > 0.0 {
                    work[((b + 1) * bk + i) * na + j] = v * (t * scale);
                    if hi.band != b + 1 {
                        hi.put(moment);
                        hi = Held::take(moment, b + 1);
                    }
                    hi.add(t * t * e, rho);
                }
            }
        }
        lo.put(moment);
        hi.put(moment);
        fft.inverse_chunks(work, na);
        for i in 0..bk {
            let k = k0 + i;
            let inv = self.inv_kr[k];
            for b in 0..nb {
                let yc = &work[(b * bk + i) * na..(b * bk + i) * na + nc];
                self.subs[(b * nf + k) * nc..(b * nf + k + 1) * nc].copy_from_slice(yc);
                let (nb_, db) = (
                    &mut self.num[b * nc..(b + 1) * nc],
                    &mut self.den[b * nc..(b + 1) * nc],
                );
                // The energies first, so that the loop over chirp pairs carries no value.
                let p = &mut self.power[..nc];
                for (p, y) in p.iter_mut().zip(yc) {
                    *p = y.norm_sqr();
                }
                for n in 0..nc - 1 {
                    nb_[n] += (yc[n + 1] * yc[n].conj()).im * inv;
                    db[n] += 0.5 * (p[n] + p[n + 1]);
                }
            }
        }
    }

    /// x (row-major) = sum over bands of band b turned by e^{+j kr_k r_b(n)} (`r` band-major),
    /// then, with `fft`, x split again. K_R^k is linear in k (step `dkr`), so each (band, chirp) phasor
    /// steps by a fixed rotation, renewed every 64 columns.
    fn turn_and_sum(&mut self, r: &[f64], dkr: f64, x: &mut [C64], mut fft: Option<&mut Fft>) {
        let (nb, nf, nc, _) = self.dims;
        // The phasors as separate real and imaginary parts, so that the loop over chirps
        // vectorises; the products are num_complex's, term for term (the same bits).
        let (sr, si): (Vec<f64>, Vec<f64>) =
            r.iter().map(|v| (m::cos(dkr * v), m::sin(dkr * v))).unzip();
        let (mut wr, mut wi) = (vec![1.0; nb * nc], vec![0.0; nb * nc]);
        let (mut ar, mut ai) = (vec![0.0; nc], vec![0.0; nc]);
        if fft.is_some() {
            self.clear_sums();
        }
        for k0 in (0..nf).step_by(BLOCK) {
            let k1 = (k0 + BLOCK).min(nf);
            for k in k0..k1 {
                if k % 64 == 0 {
                    for ((c, d), v) in wr.iter_mut().zip(wi.iter_mut()).zip(r) {
                        let ph = self.kr[k] * v;
                        (*c, *d) = (m::cos(ph), m::sin(ph));
                    }
                }
                ar.iter_mut().for_each(|v| *v = 0.0);
                ai.iter_mut().for_each(|v| *v = 0.0);
                for b in 0..nb {
                    let yc = &self.subs[(b * nf + k) * nc..(b * nf + k + 1) * nc];
                    let band = b * nc..(b + 1) * nc;
                    let (wrb, wib) = (&mut wr[band.clone()], &mut wi[band.clone()]);
                    let (srb, sib) = (&sr[band.clone()], &si[band]);
                    for n in 0..nc {
                        let (y, c, d) = (yc[n], wrb[n], wib[n]);
                        ar[n] += y.re * c - y.im * d;
                        ai[n] += y.re * d + y.im * c;
                        wrb[n] = c * srb[n] - d * sib[n];
                        wib[n] = d * srb[n] + c * sib[n];
                    }
                }
                for (n, (&re, &im)) in ar.iter().zip(&ai).enumerate() {
                    x[n * nf + k] = C64::new(re, im);
                }
            }
            if let Some(fft) = fft.as_deref_mut() {
                self.split_block(x, k0, k1, fft);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autofocus::shared::correct;
    use crate::autofocus::subband::{band_sums, buffers, columns_of, pairs_of, split};
    use crate::autofocus::testdata::{motion, synthetic, uniform, SPAN};

    const C: f64 = 343.0;

    #[test]
    fn partition_pairs_are_its_weights_and_sum_to_one() {
        for bands in [2, 3, 5] {
            let part = Partition::new(bands, 2e-3);
            for i in -60..=60 {
                let rho = i as f64 * 1e-4;
                let (b, t) = part.pair(rho);
                let total: f64 = (0..bands).map(|q| part.weight(q, rho)).sum();
                assert!((total - 1.0).abs() < 1e-12, "{bands} {rho} {total}");
                assert!((part.weight(b, rho) - (1.0 - t)).abs() < 1e-12);
                if t > 0.0 {
                    assert!((part.weight(b + 1, rho) - t).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn the_bands_sum_to_the_data() {
        let ifm = synthetic(&[(-0.08, 0.37, 1.0), (0.05, 0.43, 0.7)], &motion(50, 0.002));
        let mut fft = Fft::new();
        // The split of mpga::theorem1_bands (padding to twice the chirps), back in row order.
        let s = &ifm.spectra;
        let dims = (3, s.n_freq, s.n_chirps, 128);
        let kr: Vec<f64> = (0..s.n_freq).map(|k| 4.0 * PI * s.freq(k) / C).collect();
        let (mut cols, mut subs) = buffers(dims);
        let pairs = pairs_of(&Partition::new(3, SPAN), &kr, 128);
        split(&columns_of(s), dims, &pairs, &mut cols, &mut subs, &mut fft);
        let bands: Vec<Vec<C64>> = (0..3)
            .map(|b| {
                let mut d = vec![C64::new(0.0, 0.0); s.n_chirps * s.n_freq];
                for k in 0..s.n_freq {
                    for n in 0..s.n_chirps {
                        d[n * s.n_freq + k] = subs[(b * s.n_freq + k) * 128 + n];
                    }
                }
                d
            })
            .collect();
        let top = ifm
            .spectra
            .data
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        for (i, v) in ifm.spectra.data.iter().enumerate() {
            let sum: C64 = bands.iter().map(|b| b[i]).sum();
            assert!((sum - v).norm() < 1e-12 * top, "{i}");
        }
        // A round that corrects nothing gives the data back too.
        let mut still = synthetic(&[], &[0.0; 50]);
        let r = space_variant(
            &mut still,
            C,
            &Partition::new(3, SPAN),
            4,
            2e-6,
            &mut fft,
            &mut Scratch::new(&mut [], 0),
        );
        assert!(still.spectra.data.iter().all(|v| v.norm() == 0.0));
        assert!(r.band_m.iter().chain(&r.centre_m).all(|v| *v == 0.0));
    }

    /// Seeded pseudo-random complex values.
    fn noise(len: usize, mut state: u64) -> Vec<C64> {
        let mut next = || uniform(&mut state) - 0.5;
        (0..len).map(|_| C64::new(next(), next())).collect()
    }

    /// The stage's bands over the default geometry's grid (nf 481, nc 50, na 64), K_R^k, 1 / K_R^k.
    fn layout(nb: usize, subs: &mut Vec<C64>) -> (Bands<'_>, Vec<f64>) {
        let (nf, nc, na) = (481, 50, 64);
        let kr: Vec<f64> = (0..nf)
            .map(|k| 4.0 * PI * (10_000.0 + 25.0 * k as f64) / C)
            .collect();
        let inv_kr: Vec<f64> = kr.iter().map(|v| 1.0 / v).collect();
        let dims = (nb, nf, nc, na);
        subs.resize(Bands::words(dims), C64::new(0.0, 0.0));
        let bands = Bands::new(&Partition::new(nb, SPAN), &kr, &inv_kr, dims, subs);
        (bands, kr)
    }

    #[test]
    fn the_stages_blocks_are_the_whole_matrix_split_bit_for_bit() {
        // The reference: the split over all columns at once that mpga::theorem1_bands uses.
        let mut mem = Vec::new();
        let (mut bands, kr) = layout(3, &mut mem);
        let dims @ (nb, nf, nc, na) = bands.dims;
        // Row-major (the stage's), and frequency-major for the reference.
        let x = noise(nf * nc, 11);
        let xt: Vec<C64> = (0..nf * nc).map(|i| x[(i % nc) * nf + i / nc]).collect();
        let mut fft = Fft::new();
        let (mut cols, mut subs) = buffers(dims);
        let pairs = pairs_of(&Partition::new(nb, SPAN), &kr, na);
        let moment = split(&xt, dims, &pairs, &mut cols, &mut subs, &mut fft);
        let (num, den) = band_sums(&subs, dims, &bands.inv_kr);
        bands.split(&x, &mut fft);
        assert_eq!(bands.moment, moment);
        assert_eq!(bands.num, num);
        assert_eq!(bands.den, den);
        for b in 0..nb {
            for k in 0..nf {
                let whole = &subs[(b * nf + k) * na..(b * nf + k) * na + nc];
                assert_eq!(&bands.subs[(b * nf + k) * nc..(b * nf + k + 1) * nc], whole);
            }
        }
        // Turned by nothing and split again in the same pass: the same bands.
        let mut back = vec![C64::new(0.0, 0.0); nf * nc];
        let dkr = 4.0 * PI * 25.0 / C;
        let before = bands.subs.to_vec();
        bands.turn_and_sum(&vec![0.0; nb * nc], dkr, &mut back, Some(&mut fft));
        let worst = before
            .iter()
            .zip(bands.subs.iter())
            .fold(0.0f64, |w, (a, b)| w.max((a - b).norm()));
        assert!(worst < 1e-12, "{worst}");
        // The fused split's sums are those of a split of the data it wrote, bit for bit.
        let mut mem = Vec::new();
        let (mut again, _) = layout(3, &mut mem);
        again.split(&back, &mut fft);
        assert_eq!(again.subs, bands.subs);
        assert_eq!(again.num, bands.num);
        assert_eq!(again.den, bands.den);
        assert_eq!(again.moment, bands.moment);
    }

    #[test]
    fn the_stages_split_sums_back_and_turns_like_mpga() {
        let mut mem = Vec::new();
        let (mut bands, _) = layout(3, &mut mem);
        let (nb, nf, nc, _) = bands.dims;
        let x = noise(nf * nc, 7);
        let mut fft = Fft::new();
        bands.split(&x, &mut fft);
        // No correction: the bands sum to the data.
        let mut back = vec![C64::new(0.0, 0.0); nf * nc];
        let dkr = 4.0 * PI * 25.0 / C;
        bands.turn_and_sum(&vec![0.0; nb * nc], dkr, &mut back, None);
        for (a, b) in x.iter().zip(&back) {
            assert!((a - b).norm() < 1e-12, "{a} {b}");
        }
        // The same correction in every band is MPGA's correction of the whole data (this holds
        // the per-column phasor recurrence against mpga::correct's).
        let r0: Vec<f64> = motion(nc, 0.002);
        let r: Vec<f64> = (0..nb).flat_map(|_| r0.iter().cloned()).collect();
        bands.turn_and_sum(&r, dkr, &mut back, None);
        let mut whole = synthetic(&[], &[0.0; 50]);
        whole.spectra.data.copy_from_slice(&x);
        correct(&mut whole, &r0, C);
        for n in 0..nc {
            for k in 0..nf {
                let d = (whole.spectra.data[n * nf + k] - back[n * nf + k]).norm();
                assert!(d < 1e-9, "chirp {n} column {k}: {d}");
            }
        }
    }

    #[test]
    fn bad_spans_and_sound_speeds_leave_the_data_alone() {
        let mut fft = Fft::new();
        let base = synthetic(&[(0.05, 0.41, 1.0)], &motion(50, 0.002));
        for (span, c) in [(f64::INFINITY, C), (f64::NAN, C), (0.0, C), (SPAN, 1e-310)] {
            let mut d = base.clone();
            let r = space_variant(
                &mut d,
                c,
                &Partition::new(3, span),
                4,
                2e-6,
                &mut fft,
                &mut Scratch::new(&mut [], 0),
            );
            assert_eq!(r.rounds, 0, "{span} {c}");
            assert_eq!(d.spectra.data, base.spectra.data, "{span} {c}");
        }
    }

    #[test]
    fn silence_and_few_chirps_are_left_alone() {
        let mut fft = Fft::new();
        let part = Partition::new(3, SPAN);
        let mut z = synthetic(&[], &[0.0; 50]);
        let r = space_variant(
            &mut z,
            C,
            &part,
            4,
            2e-6,
            &mut fft,
            &mut Scratch::new(&mut [], 0),
        );
        assert_eq!(r.rounds, 0);
        assert!(z.spectra.data.iter().all(|v| *v == C64::new(0.0, 0.0)));
        let mut few = synthetic(&[(0.0, 0.4, 1.0)], &[0.0; 50]);
        few.spectra.n_chirps = 3;
        few.spectra.data.truncate(3 * few.spectra.n_freq);
        let before = few.spectra.data.clone();
        space_variant(
            &mut few,
            C,
            &part,
            4,
            2e-6,
            &mut fft,
            &mut Scratch::new(&mut [], 0),
        );
        assert_eq!(few.spectra.data, before);
    }
}
