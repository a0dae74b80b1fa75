//! One [`Config`] for the whole chain, nesting each stage's own settings; it holds the only copy
//! of every default ([`Config::new`]).
use crate::autofocus::{AutofocusMethod, AutofocusOptions};
use crate::cancel::CancelMethod;
use crate::dechirp::DechirpMode;
use crate::denoise::DenoiseConfig;
use crate::focus::FocusConfig;
use crate::geometry::{Acquisition, Window};
use std::vec::Vec;

/// Which image former to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Former {
    /// Range Migration Algorithm (fast, the default).
    #[default]
    Rma,
    /// Back-projection (exact reference, slower).
    Bp,
}

/// Interference cancellation settings.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct CancelConfig {
    /// The method (None = off).
    pub method: Option<CancelMethod>,
    /// Clean-space recording of the direct path, for stage 1 and SUB.
    pub direct: Option<Vec<f64>>,
}

impl Default for CancelConfig {
    /// Both stages (S1 + S2); stage 1 runs only with a direct-path recording.
    fn default() -> Self {
        CancelConfig {
            method: Some(CancelMethod::S1S2),
            direct: None,
        }
    }
}

/// Speckle looks: every sub-band x sub-aperture pair, averaged incoherently.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct LooksConfig {
    /// Sub-band looks (1 = the full band).
    pub sub_bands: usize,
    /// Sub-aperture looks (1 = the whole aperture).
    pub sub_apertures: usize,
    /// Overlap of neighbouring sub-bands and sub-apertures (0..0.9).
    pub overlap: f64,
}

impl Default for LooksConfig {
    /// One look (the full band and the whole aperture): the denoise stage's despeckler takes the
    /// speckle out instead, at no cost in resolution (issue 25: 3 x 3 looks widened a point 1.5 to
    /// 2x; `--looks 1 --denoise morph` scored at or above them on every held-out group,
    /// docs/focus.md section 6). The overlap, 50 %, serves `--looks 3x3` and the like.
    fn default() -> Self {
        LooksConfig {
            sub_bands: 1,
            sub_apertures: 1,
            overlap: 0.5,
        }
    }
}

impl LooksConfig {
    /// One look of `sub_bands` x `sub_apertures` at the default overlap.
    pub fn new(sub_bands: usize, sub_apertures: usize) -> Self {
        LooksConfig {
            sub_bands,
            sub_apertures,
            ..Self::default()
        }
    }

    /// True when more than one look is formed.
    pub fn multi(&self) -> bool {
        self.sub_bands > 1 || self.sub_apertures > 1
    }
}

/// Image formation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct FormerConfig {
    /// The former.
    pub method: Former,
    /// RMA with a mic offset: exact bistatic (default) or the midpoint approximation (comparisons).
    pub bistatic_exact: bool,
}

impl Default for FormerConfig {
    /// RMA, exact bistatic.
    fn default() -> Self {
        FormerConfig {
            method: Former::Rma,
            bistatic_exact: true,
        }
    }
}

impl FormerConfig {
    /// The default former for an acquisition: RMA for a monostatic device; back-projection when
    /// the mic sits apart from the speaker, where it is as exact and measured 11x faster over the
    /// whole process than the exact bistatic RMA (laptop scene, 0.30 m: 33 against 366 ms, the
    /// same similarity; docs/phone.md).
    pub fn for_acquisition(acq: &Acquisition) -> Self {
        let bistatic = acq.mic_offset_m != [0.0, 0.0];
        FormerConfig {
            method: if bistatic { Former::Bp } else { Former::Rma },
            ..FormerConfig::default()
        }
    }
}

/// Everything the pipeline needs besides the samples, one field per stage.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Config {
    /// Acquisition; `start_s: None` means find it with sync.
    pub acq: Acquisition,
    /// Output window and grid.
    pub window: Window,
    /// Interference cancellation.
    pub cancel: CancelConfig,
    /// The ambient stage's levers (all off by default; docs/room.md, "Ambient-aware processing").
    pub ambient: crate::ambient::AmbientConfig,
    /// How dechirp applies the reference delay (`Exact` by default: docs/motion.md).
    pub dechirp: DechirpMode,
    /// Autofocus (None = off).
    pub autofocus: Option<AutofocusOptions>,
    /// Speckle looks.
    pub looks: LooksConfig,
    /// Image former.
    pub former: FormerConfig,
    /// Undo the 1/R^2 spreading loss (two-way, to the aperture centre) so near and far parts of an
    /// object show at their reflectivity.
    pub range_gain: bool,
    /// Focus and denoise with a measured response (None = off; see `focus`).
    pub focus: Option<FocusConfig>,
    /// Denoise the final image: its floor measured from the image, what lies under it suppressed
    /// (default `sides`: on the single look SVA, enhanced Lee, an opening and closing by half
    /// a cell, each edge placed at 0.8 of the object's local interior magnitude, the outline's
    /// long straight sides put at their median and carried to their corners, then `cut`: zero
    /// under the floor at one false alarm per image, capped under the 0.3 outline; docs/focus.md
    /// section 6).
    pub denoise: DenoiseConfig,
    /// Keep the full-band single-look complex image in `Output::complex` (off by default: with
    /// several looks it is an extra image formation that only analysis uses).
    pub complex: bool,
    /// Samples the recording lost (first sample, count), each held as silence in its place (a
    /// capture's `extra.gaps`): the chirps whose rows read any of them are dropped from imaging
    /// ([`crate::pipeline`]'s `gaps`). Empty by default.
    pub lost: Vec<(usize, usize)>,
    /// Chirps played off their slots (a capture's `extra.off_slot`: the output ran late, so
    /// every chirp after it came late): dropped from imaging as the lost samples' chirps are,
    /// since a row imaged at its nominal time but recorded late is a wrong row. Empty by default.
    pub off_slot: Vec<usize>,
}

impl Default for Config {
    /// [`Config::new`] for the default acquisition.
    fn default() -> Self {
        Config::new(Acquisition::default())
    }
}

impl Config {
    /// Defaults for an acquisition: the paper's window, S1 + S2 cancellation, exact dechirp, MPGA,
    /// RMA (back-projection for a bistatic pair: [`FormerConfig::for_acquisition`]), one look
    /// ([`LooksConfig::default`]), range gain, no focus, denoise `sides`
    /// ([`DenoiseConfig::default`]).
    pub fn new(acq: Acquisition) -> Self {
        let window = Window::default_for(acq.range_m);
        let former = FormerConfig::for_acquisition(&acq);
        Config {
            acq,
            window,
            cancel: CancelConfig::default(),
            ambient: crate::ambient::AmbientConfig::default(),
            dechirp: DechirpMode::Exact,
            autofocus: Some(AutofocusOptions::new(AutofocusMethod::Mpga)),
            looks: LooksConfig::default(),
            former,
            range_gain: true,
            focus: None,
            denoise: DenoiseConfig::default(),
            complex: false,
            lost: Vec::new(),
            off_slot: Vec::new(),
        }
    }

    /// Sets the autofocus method (None = off), with that method's default options.
    pub fn set_autofocus(&mut self, method: Option<AutofocusMethod>) {
        self.autofocus = method.map(AutofocusOptions::new);
    }
}
