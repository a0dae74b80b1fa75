//! Autofocus on the IF matrix, before image formation: PGA (the baseline, section 4.1, in `pga`)
//! and MPGA (section 4.3, the default, in `mpga`). Both report the motion error per chirp in the
//! same units so that they compare; and two families of SAR practice the paper does not use,
//! minimum-entropy (`entropy`) and map drift over sub-apertures (`map_drift`), and MPGA refined by
//! minimum entropy.
mod detect;
mod entropy;
mod map_drift;
mod mpga;
mod pga;
mod shared;
mod space_variant;
mod subband;
#[cfg(any(test, feature = "experimental"))]
pub mod testdata;

pub use detect::{motion_test, MotionTest, STILL_THRESHOLD};
pub use entropy::{min_entropy, EntropyResult, ENTROPY_ITERATIONS};
pub use map_drift::{map_drift, MapDriftResult, MAP_DRIFT_APERTURES, MAP_DRIFT_ROUNDS};
pub use mpga::{
    mpga, mpga_cached, theorem1, MpgaOptions, MpgaResult, QuantisationCache, QuantisationTable,
};
pub use pga::{pga, PgaResult};
pub use shared::{correct, poly_fit, remove_poly, RELEVANT_PHASE_RAD};
pub use space_variant::SpaceVariantResult;
pub use subband::Partition;

use crate::dechirp::IfMatrix;
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::{DspError, C64};
use alloc::string::String;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// Which autofocus to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum AutofocusMethod {
    /// Phase Gradient Algorithm on image signals (baseline, section 4.1).
    Pga,
    /// Modified PGA on IF signals with quantisation compensation (section 4.3, the default).
    Mpga,
    /// Minimum-entropy autofocus: one range per chirp minimising the range-Doppler image's
    /// entropy (not the paper's).
    Entropy,
    /// Map drift over sub-apertures (not the paper's).
    MapDrift,
    /// MPGA (with its options), then minimum entropy from where it left the data.
    MpgaEntropy,
}

/// Autofocus knobs beyond the method.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AutofocusOptions {
    /// The method.
    pub method: AutofocusMethod,
    /// MPGA: remove the quantisation phase errors of a `Paper`-mode dechirp (ignored by PGA).
    pub quantisation: bool,
    /// Most estimate-and-correct rounds.
    pub max_iterations: usize,
    /// MPGA: azimuth sub-bands of Theorem 1 (1 = the paper's single sum). Research only (the
    /// `experimental` feature, crates/aim-lab): no CLI flag or bar's test uses it.
    #[cfg(feature = "experimental")]
    pub bands: usize,
    /// MPGA: combine the sub-bands by a line in range rate read at the scene centre. Research
    /// only, as `bands`.
    #[cfg(feature = "experimental")]
    pub fit_slope: bool,
    /// MPGA: sub-bands of the space-variant stage after Theorem 1, each corrected with its own
    /// range error (0 or 1 = off: the paper's MPGA alone).
    pub space_variant_bands: usize,
    /// MPGA: rounds of the space-variant stage.
    pub space_variant_rounds: usize,
    /// Minimum entropy: gradient iterations.
    pub entropy_iterations: usize,
    /// Map drift: sub-apertures.
    pub map_drift_apertures: usize,
    /// Correct only when the data show motion common to the scene ([`motion_test`]: a false
    /// alarm under 0.5 % on still swipes); off = always correct (the paper). Exact dechirp only.
    pub detect: bool,
}

/// Theorem 1's azimuth sub-bands by default. Measured (docs/motion.md): 3 sub-bands take the
/// median phase error from 0.254 to 0.242 rad but cost ~60 ms instead of ~1 ms; the paper's
/// single sum stays the default (and the only choice without the `experimental` feature).
const THEOREM1_BANDS: usize = 1;

/// Coherence of neighbouring chirps after autofocus ([`MotionTest::coherence`]) under which the
/// image is past recovery. Measured (docs/motion.md, "The breaking point", `motion_sweep`): 0.82
/// to 0.93 up to 5 mm of jitter on every axis, where the default recovers the image; 0.69 to 0.84
/// at 10 mm, where it recovers part; 0.42 to 0.50 at 20 mm, where it does nothing.
pub const UNEVEN_COHERENCE: f64 = 0.75;

impl AutofocusOptions {
    /// Theorem 1's sub-bands and whether to fit their slope: the research knobs where enabled.
    fn sub_bands(&self) -> (usize, bool) {
        #[cfg(feature = "experimental")]
        return (self.bands, self.fit_slope);
        #[cfg(not(feature = "experimental"))]
        (THEOREM1_BANDS, false)
    }

    /// The defaults of a method.
    pub fn new(method: AutofocusMethod) -> Self {
        AutofocusOptions {
            method,
            quantisation: true,
            max_iterations: 6,
            #[cfg(feature = "experimental")]
            bands: THEOREM1_BANDS,
            #[cfg(feature = "experimental")]
            fit_slope: false,
            // Measured (docs/motion.md): 3 strips corrected on their own take the hollow
            // rectangle under jitter from 0.744 to 0.824 similarity (ideal 0.842, 10 seeds);
            // MPGA + strips take 4.2 ms against MPGA's 0.7 ms.
            space_variant_bands: 3,
            space_variant_rounds: 4,
            entropy_iterations: ENTROPY_ITERATIONS,
            map_drift_apertures: MAP_DRIFT_APERTURES,
            // Measured (docs/motion.md): without the test MPGA moves still swipes' images by a
            // phantom motion of 0.2 to 1.6 mm rms.
            detect: true,
        }
    }
}

/// What the autofocus estimated.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct AutofocusReport {
    /// Method that ran.
    pub method: String,
    /// Estimated motion error of every chirp, m, positive when the echo path was longer than
    /// nominal; constant and linear terms removed.
    pub motion_m: Vec<f64>,
    /// Quantisation phase errors removed (at the centre frequency), rad, per chirp.
    pub quantisation_phase_rad: Vec<f64>,
    /// Iterations run.
    pub iterations: usize,
    /// MPGA's space-variant stage: the range rate at each sub-band's centre, m per chirp (a
    /// scatterer at x offset p from the scene centre has about p x chirp spacing / range); empty
    /// when the stage is off.
    pub space_variant_rate_m: Vec<f64>,
    /// The stage's correction per sub-band (rows) and chirp, m, on top of `motion_m`: an echo at
    /// the centre rate of band b was corrected by `motion_m` + `space_variant_m[b]`; between two
    /// centres the bands' weights interpolate the two rows.
    pub space_variant_m: Vec<Vec<f64>>,
    /// Rounds of the space-variant stage.
    pub space_variant_rounds: usize,
    /// The test for motion to correct, when it ran; when it found none nothing was corrected.
    pub motion_test: Option<MotionTest>,
    /// The same test on the corrected data, when a correction ran (its coherence tells whether
    /// the swipe was past what autofocus recovers).
    pub after_test: Option<MotionTest>,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// Estimates and removes motion phase errors from `ifm` in place with a method's defaults.
pub fn autofocus(
    ifm: &mut IfMatrix,
    acq: &Acquisition,
    window: &Window,
    method: AutofocusMethod,
    fft: &mut Fft,
) -> Result<AutofocusReport, DspError> {
    autofocus_with(ifm, acq, window, &AutofocusOptions::new(method), fft)
}

/// [`autofocus`] with every option.
pub fn autofocus_with(
    ifm: &mut IfMatrix,
    acq: &Acquisition,
    window: &Window,
    opts: &AutofocusOptions,
    fft: &mut Fft,
) -> Result<AutofocusReport, DspError> {
    autofocus_cached(
        ifm,
        acq,
        window,
        opts,
        fft,
        &mut QuantisationCache::default(),
    )
}

/// [`autofocus_with`] keeping MPGA's quantisation table in the caller's `cache` between runs.
pub fn autofocus_cached(
    ifm: &mut IfMatrix,
    acq: &Acquisition,
    window: &Window,
    opts: &AutofocusOptions,
    fft: &mut Fft,
    cache: &mut QuantisationCache,
) -> Result<AutofocusReport, DspError> {
    autofocus_in(ifm, acq, window, opts, fft, cache, &mut [])
}

/// [`autofocus_cached`] working in `spare` where it is long enough: memory the caller has
/// already touched and no longer needs (the pipeline's cleaned samples; their contents are
/// overwritten). The same results whatever `spare` holds.
pub(crate) fn autofocus_in(
    ifm: &mut IfMatrix,
    acq: &Acquisition,
    window: &Window,
    opts: &AutofocusOptions,
    fft: &mut Fft,
    cache: &mut QuantisationCache,
    spare: &mut [C64],
) -> Result<AutofocusReport, DspError> {
    acq.validate()?;
    let c = acq.sound_speed;
    let fc = acq.chirp.centre();
    let mut rep = AutofocusReport {
        method: alloc::format!("{:?}", opts.method).to_lowercase(),
        ..Default::default()
    };
    // One buffer for both tests' range profiles and the space-variant bands and tables: fresh
    // memory is slow to fault in on the development VM (setting up the bands, 277 new pages,
    // took 0.8 ms).
    let s = &ifm.spectra;
    let need = s.data.len().max(space_variant::words(
        opts.space_variant_bands,
        s.n_freq,
        s.n_chirps,
    ));
    let mut scratch = crate::scratch::Scratch::new(spare, need);
    // The test runs on the exact dechirp (the default); the paper's whole-sample dechirp leaves
    // quantisation errors that MPGA's table must remove whatever the motion.
    if opts.detect && ifm.mode == crate::dechirp::DechirpMode::Exact {
        let t = detect::motion_test_in(ifm, c, fc, fft, &mut scratch);
        rep.motion_test = t;
        if t.is_some_and(|t| !t.motion) {
            rep.motion_m = alloc::vec![0.0; ifm.spectra.n_chirps];
            return Ok(rep);
        }
    }
    match opts.method {
        AutofocusMethod::Mpga | AutofocusMethod::MpgaEntropy => {
            let r = mpga::mpga_in(
                ifm,
                c,
                &MpgaOptions {
                    quantisation: opts.quantisation,
                    max_iterations: opts.max_iterations,
                    bands: opts.sub_bands().0,
                    // The window's widest x offset from its centre, as a range rate per chirp.
                    rate_span_m: 0.5 * (window.x_m[1] - window.x_m[0]) * acq.aperture_m
                        / (acq.n_chirps.max(2) - 1) as f64
                        / acq.range_m,
                    fit_slope: opts.sub_bands().1,
                    space_variant_bands: opts.space_variant_bands,
                    space_variant_rounds: opts.space_variant_rounds,
                    ..MpgaOptions::default()
                },
                cache,
                fft,
                &mut scratch,
            )?;
            rep.motion_m = r.motion_m;
            rep.quantisation_phase_rad =
                r.quantisation_s.iter().map(|q| 2.0 * PI * fc * q).collect();
            rep.iterations = r.iterations;
            rep.warnings = r.warnings;
            if let Some(sv) = r.space_variant {
                let nc = sv.centre_m.len();
                rep.space_variant_m = sv.band_m.chunks(nc.max(1)).map(|c| c.to_vec()).collect();
                rep.space_variant_rate_m = sv.rate_m;
                rep.space_variant_rounds = sv.rounds;
            }
            if opts.method == AutofocusMethod::MpgaEntropy {
                let e = min_entropy(ifm, c, opts.entropy_iterations, 2, fft)?;
                rep.motion_m
                    .iter_mut()
                    .zip(&e.motion_m)
                    .for_each(|(a, b)| *a += b);
                rep.iterations += e.iterations;
            }
        }
        AutofocusMethod::Entropy => {
            let e = min_entropy(ifm, c, opts.entropy_iterations, 2, fft)?;
            rep.motion_m = e.motion_m;
            rep.iterations = e.iterations;
        }
        AutofocusMethod::MapDrift => {
            let r = map_drift(ifm, c, opts.map_drift_apertures, MAP_DRIFT_ROUNDS, 2, fft)?;
            rep.motion_m = r.motion_m;
            rep.iterations = r.iterations;
        }
        AutofocusMethod::Pga => {
            let r = pga(ifm, opts.max_iterations, fft)?;
            // The data carry e^{-j K_c R_e}: a phase e at the centre frequency is R_e = -e / K_c.
            let kc = 4.0 * PI * fc / c;
            rep.motion_m = r.phase_rad.iter().map(|e| -e / kc).collect();
            rep.iterations = r.iterations;
            rep.warnings = r.warnings;
        }
    }
    // Past what the method recovers (docs/motion.md, "The breaking point"): neighbouring chirps
    // still decorrelated after the correction.
    if rep.motion_test.is_some_and(|t| t.motion) {
        rep.after_test = detect::motion_test_in(ifm, c, fc, fft, &mut scratch);
        if let Some(t) = rep.after_test.filter(|t| t.coherence < UNEVEN_COHERENCE) {
            rep.warnings.push(alloc::format!(
                "the swipe was too uneven: neighbouring chirps cohere {:.2} after autofocus, under the {:.2} it recovers; swipe again, slower and steadier",
                t.coherence, UNEVEN_COHERENCE
            ));
        }
    }
    Ok(rep)
}
