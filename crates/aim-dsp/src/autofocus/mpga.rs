//! MPGA (the paper's section 4.3): quantisation phase errors removed from a table computed once per
//! trajectory, then the motion error estimated from the IF signals with Theorem 1,
//!
//! E(n) = integral of sum_k Im(s_k' s_k^* / K_R^k) / sum_k |s_k|^2,  K_R^k = 4 pi f_k / c,
//!
//! its second-order part (the secondary phase terms R_s(n)) removed by a quadratic fit, and the
//! correction e^{+j K_R^k R_e(n)} applied per range index k. Repeated while it still moves.
use super::shared::{correct, remove_poly, Fnv};
use super::space_variant::{space_variant, SpaceVariantResult};
use super::subband::{
    band_sums as split_sums, buffers, columns_of, inverse_wavenumbers, pairs_of, split, Partition,
};
use crate::dechirp::{DechirpMode, IfMatrix};
use crate::fft::Fft;
use crate::scratch::Scratch;
use crate::{m, DspError, C64};
use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// MPGA's knobs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpgaOptions {
    /// Remove the quantisation phase errors of a `Paper`-mode dechirp first (the paper's step 1).
    pub quantisation: bool,
    /// Most estimate-and-correct rounds.
    pub max_iterations: usize,
    /// Stop once a round changes the motion estimate by less than this (rms), m (the
    /// space-variant stage stops on this tolerance alone).
    pub tolerance_m: f64,
    /// Also stop MPGA's rounds once a round's update is under [`super::RELEVANT_PHASE_RAD`] at
    /// the band's centre frequency (what further rounds add is smaller still); `false` runs them
    /// until `tolerance_m` or `max_iterations`.
    pub stop_when_irrelevant: bool,
    /// Azimuth sub-bands of Theorem 1 (1 = the paper's single sum), see `theorem1_bands` in mpga.rs.
    pub bands: usize,
    /// Half-span of the scene's range rates the sub-bands cover, m per chirp (the image
    /// window's half-width times the chirp spacing over the range); 0 = one band.
    pub rate_span_m: f64,
    /// Fit the increments of the sub-bands with a line in the range rate and keep its value at
    /// zero rate (the scene centre) instead of their weighted mean.
    pub fit_slope: bool,
    /// After the rounds above, this many azimuth sub-bands each corrected with its own range
    /// error (a space-variant correction for the along-track error, module `autofocus::space_variant`);
    /// 0 or 1 = off (the paper's MPGA alone).
    pub space_variant_bands: usize,
    /// Rounds of that stage.
    pub space_variant_rounds: usize,
}

impl Default for MpgaOptions {
    fn default() -> Self {
        MpgaOptions {
            quantisation: true,
            max_iterations: 6,
            tolerance_m: 2e-6,
            stop_when_irrelevant: true,
            bands: 1,
            rate_span_m: 0.0,
            fit_slope: false,
            space_variant_bands: 0,
            space_variant_rounds: 4,
        }
    }
}

/// What MPGA found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MpgaResult {
    /// Motion error R_e(n), m (constant, linear and quadratic terms removed).
    pub motion_m: Vec<f64>,
    /// Quantisation error removed per chirp, s of delay (phase 2 pi f q); empty when none.
    pub quantisation_s: Vec<f64>,
    /// Rounds run.
    pub iterations: usize,
    /// Things the user should know.
    pub warnings: Vec<String>,
    /// What the space-variant stage added on top of `motion_m`, when it ran.
    pub space_variant: Option<SpaceVariantResult>,
}

/// The quantisation phase table of one trajectory: e^{+j 2 pi f_k q(n)} as the `Paper` dechirp
/// leaves it, row-major like the IF matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantisationTable {
    /// Identifies the trajectory and grid the table is for.
    pub key: u64,
    /// q(n), s.
    pub delay_s: Vec<f64>,
    /// e^{+j 2 pi f_k q(n)}.
    pub phase: Vec<C64>,
}

impl QuantisationTable {
    /// The key of an IF matrix's trajectory: sample rate grid, shifts and nominal delays (FNV-1a).
    pub fn key_of(ifm: &IfMatrix) -> u64 {
        let mut h = Fnv::of_grid(ifm);
        for (a, b) in ifm.sample_shift_s.iter().zip(&ifm.nominal_delay_s) {
            h.eat(a.to_bits());
            h.eat(b.to_bits());
        }
        h.0
    }

    /// Computes the table for `ifm`'s trajectory.
    pub fn compute(ifm: &IfMatrix) -> Self {
        let s = &ifm.spectra;
        let delay_s: Vec<f64> = ifm
            .sample_shift_s
            .iter()
            .zip(&ifm.nominal_delay_s)
            .map(|(a, b)| a - b)
            .collect();
        let mut phase = Vec::with_capacity(s.n_chirps * s.n_freq);
        for &q in &delay_s {
            for k in 0..s.n_freq {
                let ph = 2.0 * PI * s.freq(k) * q;
                phase.push(C64::new(m::cos(ph), m::sin(ph)));
            }
        }
        QuantisationTable {
            key: Self::key_of(ifm),
            delay_s,
            phase,
        }
    }
}

/// The table for `ifm`, computed afresh (the tests' reference; [`QuantisationCache`] keeps it
/// between runs).
#[cfg(test)]
pub(super) fn quantisation_table(ifm: &IfMatrix) -> QuantisationTable {
    QuantisationTable::compute(ifm)
}

/// A one-entry cache of the quantisation table, owned by the caller (the pipeline's `Context`):
/// a trajectory is usually processed many times (looks, re-runs, benchmarks, the viewer).
#[derive(Debug, Clone, Default)]
pub struct QuantisationCache {
    table: Option<QuantisationTable>,
}

impl QuantisationCache {
    /// The table for `ifm`'s trajectory: the cached one when its key matches, else computed and kept.
    pub fn table(&mut self, ifm: &IfMatrix) -> &QuantisationTable {
        let key = QuantisationTable::key_of(ifm);
        if self.table.as_ref().is_none_or(|t| t.key != key) {
            self.table = None;
        }
        self.table
            .get_or_insert_with(|| QuantisationTable::compute(ifm))
    }
}

/// Theorem 1's E(n) for the current IF matrix, m; `None` when no row has energy.
pub fn theorem1(ifm: &IfMatrix, sound_speed: f64) -> Option<Vec<f64>> {
    let s = &ifm.spectra;
    let (nc, nf) = (s.n_chirps, s.n_freq);
    if nc == 0 || nf == 0 {
        return None;
    }
    let inv_kr = inverse_wavenumbers(s, sound_speed);
    let energy: Vec<f64> = (0..nc)
        .map(|n| s.row(n).iter().map(|v| v.norm_sqr()).sum())
        .collect();
    let top = energy.iter().cloned().fold(0.0, f64::max);
    if !(top > 0.0) || !top.is_finite() {
        return None;
    }
    let floor = top * 1e-12;
    let mut e = vec![0.0; nc];
    for n in 0..nc - 1 {
        let (a, b) = (s.row(n), s.row(n + 1));
        let num: f64 = a
            .iter()
            .zip(b)
            .zip(&inv_kr)
            .map(|((x, y), w)| (y * x.conj()).im * w)
            .sum();
        let den = 0.5 * (energy[n] + energy[n + 1]);
        // The IF data carry e^{-j K_R R_e}: a longer path turns the phase back.
        let d = if den > floor { -num / den } else { 0.0 };
        e[n + 1] = e[n] + d;
    }
    Some(e)
}

/// Theorem 1 with the scene split in azimuth before the sum: for every frequency k the chirp
/// sequence s_k(n) goes through `bands` filters that partition its azimuth spectrum by range
/// rate rho = 2 pi nu / K_R^k (m per chirp; a scatterer at x offset p from the scene centre has
/// rho ~ +p dx / R, the same at every k), the numerator and energy of Theorem 1 are summed per
/// band, and the per-chirp increments of the bands are combined (weighted mean, or the value at
/// rho = 0 of a weighted line). Scatterers at different x no longer beat against each other in
/// one sum (speckle), and with the line the along-track jitter's space-variant part (range error
/// ~ (x_n - p) dx / R) is read at the scene centre. `None` when no band has energy.
pub(super) fn theorem1_bands(
    ifm: &IfMatrix,
    sound_speed: f64,
    bands: usize,
    rate_span_m: f64,
    fit_slope: bool,
    fft: &mut Fft,
) -> Option<Vec<f64>> {
    let nc = ifm.spectra.n_chirps;
    if bands <= 1 || !(rate_span_m > 0.0) || nc < 2 || ifm.spectra.n_freq == 0 {
        return theorem1(ifm, sound_speed);
    }
    let part = Partition::new(bands, rate_span_m);
    let (num, den) = band_sums(ifm, sound_speed, &part, fft)?;
    let floor = den.iter().cloned().fold(0.0, f64::max) * 1e-12;
    let mut e = vec![0.0; nc];
    for n in 0..nc - 1 {
        // Weighted least squares of the band increments d_b = -num_b / den_b (weights den_b)
        // on rho_b: sum w, sum w rho, sum w rho^2, sum w d, sum w rho d.
        let (mut sw, mut sr, mut srr, mut sd, mut srd) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for b in 0..bands {
            let w = den[b * nc + n];
            if w <= floor {
                continue;
            }
            let d = -num[b * nc + n] / w;
            let r = part.centre(b);
            sw += w;
            sr += w * r;
            srr += w * r * r;
            sd += w * d;
            srd += w * r * d;
        }
        let d = if sw <= floor {
            0.0
        } else {
            let det = sw * srr - sr * sr;
            if fit_slope && det > 1e-9 * sw * srr {
                (srr * sd - sr * srd) / det
            } else {
                sd / sw
            }
        };
        e[n + 1] = e[n] + d;
    }
    Some(e)
}

/// Theorem 1's numerator and energy per band and chirp pair (band-major); `None` if all zero.
fn band_sums(
    ifm: &IfMatrix,
    sound_speed: f64,
    part: &Partition,
    fft: &mut Fft,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let s = &ifm.spectra;
    let nc = s.n_chirps;
    if nc < 2 {
        return None;
    }
    let nf = s.n_freq;
    let kr: Vec<f64> = (0..nf)
        .map(|k| 4.0 * PI * s.freq(k) / sound_speed)
        .collect();
    // Zero-padded to twice the chirps (what this estimator was measured with).
    let dims = (part.bands, nf, nc, (2 * nc).next_power_of_two());
    let (mut cols, mut subs) = buffers(dims);
    let pairs = pairs_of(part, &kr, dims.3);
    let x = columns_of(s);
    split(&x, dims, &pairs, &mut cols, &mut subs, fft);
    let inv_kr = inverse_wavenumbers(s, sound_speed);
    let (num, den) = split_sums(&subs, dims, &inv_kr);
    let top = den.iter().cloned().fold(0.0, f64::max);
    if !(top > 0.0) || !top.is_finite() {
        return None;
    }
    Some((num, den))
}

/// Runs MPGA on `ifm` in place.
pub fn mpga(
    ifm: &mut IfMatrix,
    sound_speed: f64,
    opts: &MpgaOptions,
) -> Result<MpgaResult, DspError> {
    mpga_cached(ifm, sound_speed, opts, &mut QuantisationCache::default())
}

/// [`mpga`] with the quantisation table taken from (and kept in) the caller's `cache`.
pub fn mpga_cached(
    ifm: &mut IfMatrix,
    sound_speed: f64,
    opts: &MpgaOptions,
    cache: &mut QuantisationCache,
) -> Result<MpgaResult, DspError> {
    mpga_in(
        ifm,
        sound_speed,
        opts,
        cache,
        &mut Fft::new(),
        &mut Scratch::new(&mut [], 0),
    )
}

/// [`mpga_cached`] on the caller's FFT plans, its space-variant bands in `scratch` (memory the
/// caller reuses).
pub(super) fn mpga_in(
    ifm: &mut IfMatrix,
    sound_speed: f64,
    opts: &MpgaOptions,
    cache: &mut QuantisationCache,
    fft: &mut Fft,
    scratch: &mut Scratch,
) -> Result<MpgaResult, DspError> {
    if !(sound_speed.is_finite() && sound_speed > 0.0) {
        return Err(DspError::InvalidParameter(
            "the sound speed must be positive".into(),
        ));
    }
    let nc = ifm.spectra.n_chirps;
    let mut out = MpgaResult {
        motion_m: vec![0.0; nc],
        ..Default::default()
    };
    crate::error::check_finite_c(&ifm.spectra.data)?;
    if ifm.mode == DechirpMode::Paper {
        if opts.quantisation && ifm.sample_shift_s.len() == nc && ifm.nominal_delay_s.len() == nc {
            let t = cache.table(ifm);
            for (v, p) in ifm.spectra.data.iter_mut().zip(&t.phase) {
                *v *= p.conj();
            }
            out.quantisation_s = t.delay_s.clone();
        } else {
            out.warnings
                .push("quantisation phase errors of the whole-sample dechirp left in".into());
        }
    }
    if nc < 4 {
        out.warnings
            .push("fewer than 4 chirps: motion error not estimated".into());
        return Ok(out);
    }
    let mut total = vec![0.0; nc];
    // A round whose update is under the least phase worth correcting (at the band's centre)
    // changed the image by less than that, and the rounds converge geometrically (each update a
    // fifth to a third of the last on the jittered traces): what further rounds would add is
    // smaller still. A band whose centre is not above 0 Hz has no such phase: the tolerance alone.
    let s = &ifm.spectra;
    let centre_hz = s.f_start + 0.5 * s.df * s.n_freq.saturating_sub(1) as f64;
    let relevant_m = if centre_hz > 0.0 && opts.stop_when_irrelevant {
        super::shared::RELEVANT_PHASE_RAD * sound_speed / (4.0 * PI * centre_hz)
    } else {
        0.0
    };
    for it in 0..opts.max_iterations.max(1) {
        let Some(e) = theorem1_bands(
            ifm,
            sound_speed,
            opts.bands,
            opts.rate_span_m,
            opts.fit_slope,
            fft,
        ) else {
            out.warnings
                .push("no echo energy: motion error not estimated".into());
            return Ok(out);
        };
        let r = remove_poly(&e, 2);
        correct(ifm, &r, sound_speed);
        let mut change = 0.0;
        for (t, v) in total.iter_mut().zip(&r) {
            *t += v;
            change += v * v;
        }
        out.iterations = it + 1;
        let rms = m::sqrt(change / nc as f64);
        if rms < opts.tolerance_m || rms < relevant_m {
            break;
        }
    }
    if opts.space_variant_bands >= 2 && opts.rate_span_m.is_finite() && opts.rate_span_m > 0.0 {
        let part = Partition::new(opts.space_variant_bands, opts.rate_span_m);
        out.space_variant = Some(space_variant(
            ifm,
            sound_speed,
            &part,
            opts.space_variant_rounds,
            opts.tolerance_m,
            fft,
            scratch,
        ));
    }
    out.motion_m = remove_poly(&total, 1);
    Ok(out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::autofocus::testdata::{
        along_track, focus_on, motion, rms, synthetic, uniform, SPAN,
    };
    use crate::dechirp::{dechirp_with, DechirpMode};
    use crate::fft::Fft;
    use crate::geometry::{Acquisition, Window};

    const C: f64 = 343.0;

    /// `count` reflectors with seeded pseudo-random places and strengths over 20 x 6 cm at 0.40 m.
    fn patch(count: usize) -> Vec<(f64, f64, f64)> {
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = || uniform(&mut state);
        (0..count)
            .map(|_| (-0.1 + 0.2 * next(), 0.37 + 0.06 * next(), 0.5 + next()))
            .collect()
    }

    fn recovered(points: &[(f64, f64, f64)], amp: f64) -> (f64, f64) {
        let re = motion(50, amp);
        let mut ifm = synthetic(points, &re);
        let r = mpga(&mut ifm, C, &MpgaOptions::default()).unwrap();
        let truth = remove_poly(&re, 1);
        let err: Vec<f64> = r.motion_m.iter().zip(&truth).map(|(a, b)| a - b).collect();
        (rms(&err), rms(&truth))
    }

    #[test]
    fn injected_motion_of_one_bright_point_is_recovered() {
        let (err, truth) = recovered(&[(0.03, 0.42, 1.0)], 0.002);
        assert!(truth > 1e-3, "{truth}");
        // 0.1 mm is 0.06 rad at 16 kHz.
        assert!(err < 1e-4, "rms error {err} of {truth}");
    }

    #[test]
    fn injected_motion_of_array_reflectors_is_recovered() {
        // 200 reflectors at random (seeded) places over a 20 x 6 cm patch: the rough-surface model
        // of the simulator, the paper's array reflectors.
        let pts = patch(200);
        // The scene's own term (Theorem 1's R_s beyond second order) is what MPGA cannot see; the
        // injected motion must come out on top of it.
        let re = motion(50, 0.002);
        let mut moved = synthetic(&pts, &re);
        let with = mpga(&mut moved, C, &MpgaOptions::default()).unwrap();
        let mut still = synthetic(&pts, &[0.0; 50]);
        let without = mpga(&mut still, C, &MpgaOptions::default()).unwrap();
        let truth = remove_poly(&re, 1);
        let err: Vec<f64> = (0..50)
            .map(|n| with.motion_m[n] - without.motion_m[n] - truth[n])
            .collect();
        assert!(
            rms(&err) < 0.1 * rms(&truth),
            "{} of {}",
            rms(&err),
            rms(&truth)
        );
        // And the scene term of a dense 20 x 6 cm patch stays below 1 mm (0.6 rad at 16 kHz).
        assert!(rms(&without.motion_m) < 1e-3, "{}", rms(&without.motion_m));
    }

    /// The rounds stop once an update is under the relevant phase; a round more would then
    /// move the estimate by less than that too, and so do all the rounds the stop saved (the
    /// estimate and the data within that phase of the ones every round gives).
    #[test]
    fn rounds_stop_once_an_update_no_longer_matters() {
        let base = synthetic(&patch(200), &motion(50, 0.002));
        let mut ifm = base.clone();
        let r = mpga(&mut ifm, C, &MpgaOptions::default()).unwrap();
        assert!(r.iterations < 6, "{} rounds", r.iterations);
        let mut all = base.clone();
        let every = MpgaOptions {
            tolerance_m: 0.0,
            stop_when_irrelevant: false,
            ..MpgaOptions::default()
        };
        let full = mpga(&mut all, C, &every).unwrap();
        assert_eq!(full.iterations, 6, "without the stop every round runs");
        let kc = 4.0 * PI * 16_000.0 / C;
        let gap: Vec<f64> = r
            .motion_m
            .iter()
            .zip(&full.motion_m)
            .map(|(a, b)| a - b)
            .collect();
        assert!(
            kc * rms(&gap) < crate::autofocus::RELEVANT_PHASE_RAD,
            "{} rad",
            kc * rms(&gap)
        );
        // The corrected data: each chirp's phase within that of every round's (Marechal: the
        // image keeps exp(-sigma^2) > 0.999 of its peak).
        let (mut dot, mut ee, mut ff) = (C64::new(0.0, 0.0), 0.0, 0.0);
        for (a, b) in ifm.spectra.data.iter().zip(&all.spectra.data) {
            dot += a * b.conj();
            ee += a.norm_sqr();
            ff += b.norm_sqr();
        }
        let coherence = dot.norm() / m::sqrt(ee * ff);
        assert!(coherence > 0.999, "{coherence}");
        let once = MpgaOptions {
            max_iterations: 1,
            ..MpgaOptions::default()
        };
        let more = mpga(&mut ifm, C, &once).unwrap();
        let phase = kc * rms(&more.motion_m);
        assert!(phase < crate::autofocus::RELEVANT_PHASE_RAD, "{phase} rad");
    }

    #[test]
    fn ideal_trajectory_gives_near_zero() {
        let re = vec![0.0; 50];
        for (pts, bound) in [(vec![(0.03, 0.42, 1.0)], 1e-4), (patch(200), 1e-3)] {
            let mut ifm = synthetic(&pts, &re);
            let r = mpga(&mut ifm, C, &MpgaOptions::default()).unwrap();
            assert!(rms(&r.motion_m) < bound, "{}", rms(&r.motion_m));
        }
    }

    #[test]
    fn empty_columns_and_silence_do_not_divide_by_zero() {
        let re = motion(50, 0.002);
        let mut ifm = synthetic(&[(0.0, 0.40, 1.0)], &re);
        // Half the band empty and a few silent chirps.
        let nf = ifm.spectra.n_freq;
        for n in 0..50 {
            let row = ifm.spectra.row_mut(n);
            for v in row[..nf / 2].iter_mut() {
                *v = C64::new(0.0, 0.0);
            }
            if n % 10 == 3 {
                row.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
            }
        }
        let r = mpga(&mut ifm, C, &MpgaOptions::default()).unwrap();
        assert!(r.motion_m.iter().all(|v| v.is_finite()));
        assert!(ifm
            .spectra
            .data
            .iter()
            .all(|v| v.re.is_finite() && v.im.is_finite()));
        // All silent: zero estimate and a warning, no NaN.
        ifm.spectra
            .data
            .iter_mut()
            .for_each(|v| *v = C64::new(0.0, 0.0));
        let r = mpga(&mut ifm, C, &MpgaOptions::default()).unwrap();
        assert!(r.motion_m.iter().all(|&v| v == 0.0));
        assert!(!r.warnings.is_empty());
        // Non-finite input is an error.
        ifm.spectra.data[7] = C64::new(f64::NAN, 0.0);
        assert!(mpga(&mut ifm, C, &MpgaOptions::default()).is_err());
    }

    #[test]
    fn quantisation_table_turns_the_paper_dechirp_into_the_exact_one() {
        // Independent reference: the same recording dechirped both ways.
        let acq = Acquisition {
            start_s: Some(0.2),
            ..Acquisition::default()
        };
        let fs = acq.sample_rate;
        let mut rec = vec![0.0; ((0.2 + 5.2) * fs) as usize];
        for n in 0..acq.n_chirps {
            let x = acq.nominal_x(n);
            let r = m::sqrt((x - 0.02) * (x - 0.02) + 0.43 * 0.43);
            acq.chirp.add_delayed(
                &mut rec,
                fs,
                0.2 + n as f64 * acq.period_s + 2.0 * r / C,
                1.0,
            );
        }
        let win = Window::default_for(acq.range_m);
        let pos = acq.nominal_positions();
        let mut fft = Fft::new();
        let ex = dechirp_with(&rec, &acq, 0.2, &pos, &win, DechirpMode::Exact, &mut fft).unwrap();
        let pa = dechirp_with(&rec, &acq, 0.2, &pos, &win, DechirpMode::Paper, &mut fft).unwrap();
        let q = pa.quantisation_s();
        assert!(
            q.iter().any(|v| m::fabs(*v) > 0.2 / fs),
            "shifts should be fractional"
        );
        assert!(q.iter().all(|v| m::fabs(*v) <= 0.5 / fs + 1e-12));
        let mut pa2 =
            dechirp_with(&rec, &acq, 0.2, &pos, &win, DechirpMode::Paper, &mut fft).unwrap();
        let t = quantisation_table(&pa2);
        let mut cache = QuantisationCache::default();
        assert_eq!(&t, cache.table(&pa2), "cached table is the computed one");
        assert_eq!(&t, cache.table(&pa2), "and stays so when taken again");
        for (v, p) in pa2.spectra.data.iter_mut().zip(&t.phase) {
            *v *= p.conj();
        }
        let num: f64 = pa2
            .spectra
            .data
            .iter()
            .zip(&ex.spectra.data)
            .map(|(a, b)| (a - b).norm_sqr())
            .sum();
        let den: f64 = ex.spectra.data.iter().map(|v| v.norm_sqr()).sum();
        assert!(num / den < 1e-20, "relative difference {}", num / den);
        // And the paper's dechirp without the table differs visibly.
        let raw = dechirp_with(&rec, &acq, 0.2, &pos, &win, DechirpMode::Paper, &mut fft).unwrap();
        let num: f64 = raw
            .spectra
            .data
            .iter()
            .zip(&ex.spectra.data)
            .map(|(a, b)| (a - b).norm_sqr())
            .sum();
        assert!(num / den > 1e-2, "{}", num / den);
    }

    /// The fit removes a polynomial of its order exactly (a cubic with order 3, a quadratic with
    /// order 2) and not one of a higher order (a cubic with order 2 leaves its cubic part): the
    /// former name said "cubic" over a quadratic (issue 33, item 8).
    #[test]
    fn poly_fit_on_normalised_index_is_exact_for_its_order_only() {
        let poly = |c3: f64| -> Vec<f64> {
            (0..500)
                .map(|i| {
                    let t = i as f64;
                    1.0 + 2e-3 * t - 3e-6 * t * t + c3 * t * t * t
                })
                .collect()
        };
        let quadratic = remove_poly(&poly(0.0), 2);
        assert!(
            quadratic.iter().all(|v| m::fabs(*v) < 1e-9),
            "{:?}",
            &quadratic[..3]
        );
        let cubic = poly(1e-8);
        let r3 = remove_poly(&cubic, 3);
        assert!(r3.iter().all(|v| m::fabs(*v) < 1e-9), "{:?}", &r3[..3]);
        let r2 = remove_poly(&cubic, 2);
        let worst = r2.iter().fold(0.0f64, |a, v| a.max(m::fabs(*v)));
        assert!(worst > 1e-3, "order 2 left only {worst} of a cubic");
    }

    /// Focus on each point after the paper's MPGA and after MPGA with the space-variant stage.
    fn both(pts: &[(f64, f64)], dx: &[f64]) -> Vec<(f64, f64)> {
        let opts = MpgaOptions {
            rate_span_m: SPAN,
            ..MpgaOptions::default()
        };
        let mut paper = along_track(pts, dx);
        mpga(&mut paper, C, &opts).unwrap();
        let mut ours = along_track(pts, dx);
        let r = mpga(
            &mut ours,
            C,
            &MpgaOptions {
                space_variant_bands: 3,
                ..opts
            },
        )
        .unwrap();
        assert!(r.space_variant.expect("the stage ran").rounds >= 1);
        pts.iter()
            .map(|&p| (focus_on(&paper, p), focus_on(&ours, p)))
            .collect()
    }

    #[test]
    fn strips_far_apart_each_get_their_own_along_track_correction() {
        // Two points 20 cm apart in x (and 8 cm in range, so each chirp tells them apart): an
        // along-track error dx_n moves their paths by (x_n - p) dx_n / R, opposite amounts, which
        // one range error per chirp cannot undo for both.
        let dx = motion(50, 0.002);
        for (paper, ours) in both(&[(-0.1, 0.36), (0.1, 0.44)], &dx) {
            assert!(ours > 0.985, "MPGA {paper}, with strips {ours}");
            assert!(
                1.0 - ours < 0.6 * (1.0 - paper),
                "MPGA {paper}, with strips {ours}"
            );
        }
    }

    #[test]
    fn a_lone_point_loses_little() {
        // One point and no error: nothing to find. The stage is a fixed number of rounds, not a
        // converged fit (docs/motion.md): it costs a lone point 0.008 of focus (0.995 -> 0.987);
        // it must not cost more than 0.015.
        for (paper, ours) in both(&[(0.1, 0.44)], &[0.0; 50]) {
            assert!(paper - ours < 0.015, "MPGA {paper}, with strips {ours}");
        }
    }

    #[test]
    fn a_span_that_is_not_finite_skips_the_space_variant_stage() {
        let mut d = synthetic(&[(0.05, 0.41, 1.0)], &motion(50, 0.002));
        let r = mpga(
            &mut d,
            C,
            &MpgaOptions {
                rate_span_m: f64::INFINITY,
                space_variant_bands: 3,
                ..MpgaOptions::default()
            },
        )
        .unwrap();
        assert!(r.space_variant.is_none());
        assert!(d
            .spectra
            .data
            .iter()
            .all(|v| v.re.is_finite() && v.im.is_finite()));
    }
}
