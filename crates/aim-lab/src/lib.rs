//! Research experiments of `aim`, kept out of the product: the figure scripts that measure what
//! `docs/*.md` report (in `src/bin/`, with their `AIM_*` diagnostic switches) and the autofocus
//! knobs only they use. Not published.
//!
//! - [`reproject`]: the re-projection refinement after Theorem 1 (measured in docs/motion.md; it
//!   does not lower the median phase error on the rough-surface shapes, so the product's MPGA
//!   does not run it).
//! - [`autofocus_refined`]: the product's autofocus followed by that refinement.
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// `!(x > 0.0)` is meant: it also rejects NaN, which `x <= 0.0` would let through (as in aim-dsp).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod reproject;

/// The repository's root (the scripts read `fixtures/` and write `docs/img/` there).
pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

use aim_dsp::autofocus::AutofocusReport;
use aim_dsp::autofocus::{autofocus_with, remove_poly, AutofocusMethod, AutofocusOptions};
use aim_dsp::dechirp::IfMatrix;
use aim_dsp::fft::Fft;
use aim_dsp::geometry::{Acquisition, Window};
use aim_dsp::DspError;
use reproject::{refine, Geometry, RefineOptions};

/// [`autofocus_with`], then (MPGA only) `refine_rounds` rounds of the re-projection refinement;
/// the reported motion is MPGA's estimate plus the refinement's, linear trend removed.
/// `refine_rounds = 0` is the product's autofocus exactly.
pub fn autofocus_refined(
    ifm: &mut IfMatrix,
    acq: &Acquisition,
    window: &Window,
    opts: &AutofocusOptions,
    refine_rounds: usize,
    fft: &mut Fft,
) -> Result<AutofocusReport, DspError> {
    let mut rep = autofocus_with(ifm, acq, window, opts, fft)?;
    if opts.method != AutofocusMethod::Mpga || refine_rounds == 0 {
        return Ok(rep);
    }
    let positions = acq.nominal_positions();
    let g = Geometry {
        positions: &positions,
        mic_offset_m: acq.mic_offset_m,
        window,
        sound_speed: acq.sound_speed,
    };
    let ro = RefineOptions {
        rounds: refine_rounds,
        ..RefineOptions::default()
    };
    let extra = refine(ifm, &g, &ro, fft);
    if extra.len() == rep.motion_m.len() {
        let sum: Vec<f64> = rep
            .motion_m
            .iter()
            .zip(&extra)
            .map(|(a, b)| a + b)
            .collect();
        rep.motion_m = remove_poly(&sum, 1);
    }
    Ok(rep)
}
