//! The recording's lost samples ([`Config::lost`]: a capture's gaps, silence in their place)
//! dropped from imaging: every chirp whose row reads a lost sample is zero-weighted (its row of
//! the IF matrix set to zero), and every other chirp keeps its row and its position.
//!
//! Zero-weighting, not removal, because the formers need it: RMA's azimuth FFT assumes one chirp
//! every `spacing_m` (removing rows would pull the later chirps' positions in and defocus them),
//! and back-projection's sum over chirps at their own positions is the same with a zero row as
//! without the chirp. A row holding silence over part of its window is not a smaller echo but a
//! wrong one (a truncated tone, the direct path half cancelled), so a touched row is dropped whole.
//! The chirps a capture found played off their slots ([`Config::off_slot`]: a starved output
//! plays every chirp after it late) are dropped the same way: their rows hold the scene at the
//! wrong time, and a per-chirp delay is not what dechirp's one start and period can take.
use super::{Config, Report, Train};
use crate::dechirp::{IfMatrix, RowReads};
use crate::spectra::RangeSpectra;
use crate::{DspError, C64};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

/// The least share of the chirps a swipe must keep to be imaged: under half, the aperture is
/// more hole than swipe (azimuth sidelobes of the holes as strong as the scene).
pub const MIN_KEPT_SHARE: f64 = 0.5;

/// The chirps of `train` whose rows depend on any of `cfg.lost`'s samples, in order: the samples
/// dechirp reads for the row, and, when they run, stage 2's segment of the chirp (its channel is
/// fitted over the whole segment) and the ambient stage's periods either side of it.
pub fn touched(cfg: &Config, train: &Train) -> Vec<usize> {
    if cfg.lost.is_empty() {
        return Vec::new();
    }
    let acq = &cfg.acq;
    let fs = acq.sample_rate;
    let reads = RowReads::new(acq, train.start_s, &train.positions, &cfg.window);
    let stage2 = matches!(
        cfg.cancel.method,
        Some(crate::cancel::CancelMethod::Ce | crate::cancel::CancelMethod::S1S2)
    );
    let seg = crate::cancel::stage2_segment_len(acq) as i64;
    let period = crate::m::ceil(acq.period_s * fs) as i64;
    (0..acq.n_chirps)
        .filter(|&n| {
            let (mut a, mut b) = reads.reads(n);
            let t = crate::m::floor((train.start_s + n as f64 * acq.period_s) * fs) as i64;
            if stage2 {
                let g = crate::cancel::stage2::GUARD as i64;
                a = a.min(t - g);
                b = b.max(t - g + seg);
            }
            if cfg.ambient.any() {
                a = a.min(t - period);
                b = b.max(t + period);
            }
            cfg.lost.iter().any(|&(at, k)| {
                let (g0, g1) = (at as i64, at.saturating_add(k) as i64);
                k > 0 && g0 < b && a < g1
            })
        })
        .collect()
}

/// Chirp numbers as runs ("3-5, 9").
fn runs(v: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            format!("{}", v[i])
        } else {
            format!("{}-{}", v[i], v[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

/// Zeroes rows `rows` of `s`.
pub(super) fn zero_rows(s: &mut RangeSpectra, rows: &[usize]) {
    for &n in rows {
        if n < s.n_chirps {
            s.row_mut(n)
                .iter_mut()
                .for_each(|v| *v = C64::new(0.0, 0.0));
        }
    }
}

/// Drops from `ifm` the chirps the lost samples touch (see the module) and the chirps played off
/// their slots ([`Config::off_slot`]), with one warning saying how many, which and why; refuses
/// the recording when fewer than [`MIN_KEPT_SHARE`] of them are left.
pub(super) fn drop_lost(
    ifm: &mut IfMatrix,
    train: &Train,
    cfg: &Config,
    report: &mut Report,
) -> Result<(), DspError> {
    let n = cfg.acq.n_chirps;
    let by_gaps = touched(cfg, train);
    let mut late: Vec<usize> = cfg.off_slot.iter().copied().filter(|&c| c < n).collect();
    late.sort_unstable();
    late.dedup();
    let mut dropped: Vec<usize> = by_gaps.iter().chain(&late).copied().collect();
    dropped.sort_unstable();
    dropped.dedup();
    if dropped.is_empty() {
        return Ok(());
    }
    let fs = cfg.acq.sample_rate;
    let at: Vec<String> = cfg
        .lost
        .iter()
        .filter(|(_, k)| *k > 0)
        .map(|(a, k)| format!("{k} at {:.3} s", *a as f64 / fs))
        .collect();
    // Why, in one clause per cause.
    let mut why: Vec<String> = Vec::new();
    if !by_gaps.is_empty() {
        why.push(format!(
            "the recording lost frames ({}), which chirps {} read",
            at.join(", "),
            runs(&by_gaps)
        ));
    }
    if !late.is_empty() {
        why.push(format!(
            "chirps {} were played off their slots (the output ran late: sidecar extra.off_slot)",
            runs(&late)
        ));
    }
    let kept = n - dropped.len();
    if (kept as f64) < MIN_KEPT_SHARE * n as f64 {
        return Err(DspError::TooShort(format!(
            "{} of the recording's {n} chirps cannot be imaged ({}), leaving {kept}: too few to \
             image (at least {:.0} % must be kept); record the swipe again",
            dropped.len(),
            why.join("; "),
            MIN_KEPT_SHARE * 100.0
        )));
    }
    zero_rows(&mut ifm.spectra, &dropped);
    report.warnings.push(format!(
        "{} of {n} chirps dropped from imaging: {} (their rows zero-weighted, the other chirps at \
         their positions)",
        dropped.len(),
        why.join("; ")
    ));
    report.dropped_chirps = dropped;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Acquisition;

    /// A gap touches the chirps whose dechirp reads it, and no others: a gap inside the quiet end
    /// of a period touches nothing, one across a chirp's window touches that chirp, one sample is
    /// enough, and a gap past the recording touches nothing.
    #[test]
    fn a_gap_touches_the_chirps_that_read_it() {
        let acq = Acquisition {
            start_s: Some(0.1),
            ..Acquisition::default()
        };
        let mut cfg = Config::new(acq.clone());
        // Dechirp's reads alone (stage 2 off; with it, its segment of each chirp as well).
        cfg.cancel.method = None;
        let train = Train {
            start_s: 0.1,
            positions: acq.nominal_positions(),
            rec_len: 0,
        };
        let reads = RowReads::new(&cfg.acq, 0.1, &train.positions, &cfg.window);
        let (a, b) = reads.reads(7);
        let (_, b6) = reads.reads(6);
        let (a8, _) = reads.reads(8);
        assert!(b6 <= a && b <= a8, "rows 6, 7, 8 read apart here");
        cfg.lost = alloc::vec![(a as usize + 10, 1)];
        assert_eq!(touched(&cfg, &train), [7]);
        cfg.lost = alloc::vec![(b as usize, (a8 - b) as usize)];
        assert!(touched(&cfg, &train).is_empty(), "between rows 7 and 8");
        cfg.lost = alloc::vec![(b as usize - 1, (a8 - b) as usize + 2)];
        assert_eq!(touched(&cfg, &train), [7, 8]);
        cfg.lost = alloc::vec![(10_000_000, 5)];
        assert!(touched(&cfg, &train).is_empty());
        // Stage 2 fits chirp 7's channel over 40 ms after its emission: a gap there touches it.
        let t7 = ((0.1 + 7.0 * acq.period_s) * acq.sample_rate).floor() as usize;
        cfg.lost = alloc::vec![(b as usize + 5, 10)];
        assert!(touched(&cfg, &train).is_empty());
        cfg.cancel.method = Some(crate::cancel::CancelMethod::S1S2);
        assert!(t7 + crate::cancel::stage2_segment_len(&acq) > b as usize + 15);
        assert_eq!(touched(&cfg, &train), [7]);
        assert_eq!(runs(&[1, 2, 3, 7, 9, 10]), "1-3, 7, 9-10");
    }
}
