//! The focus stage's settings and report: the method, the Lasso's output form and kernel model,
//! and every default of the stage ([`FocusConfig::new`]).
use super::clean::CleanOptions;
use super::equalise::EQUALISE_REL;
use crate::lasso::LassoOptions;
use crate::response::Response;

/// How the Lasso's sparse X becomes the output image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Restore {
    /// Every column of X convolved with a Gaussian of the flat-response -3 dB range width.
    #[default]
    Beam,
    /// X itself (spikes).
    Sparse,
}

/// Which point-response model R the Lasso uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum KernelMode {
    /// The column through the point image's peak; R a 1-D convolution along y per column (the
    /// default: measured better than 2-D on the point and the bar, see docs/focus.md).
    #[default]
    Column,
    /// The full 2-D complex point image around its peak; R a 2-D convolution by 2-D FFT.
    TwoD,
}

/// What the focus stage does with the response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FocusMethod {
    /// The default: always [`equalise`](crate::focus::equalise); then, only when the equalised image is point-like
    /// ([`point_like`](crate::focus::point_like)), a Lasso refinement with the equalised point response. Designed from the
    /// measurements in docs/focus.md: equalising never made an image worse on any of the ten
    /// responses, the Lasso sharpens points but breaks extended, speckled targets.
    #[default]
    Auto,
    /// The paper's: the Lasso I = R X on the full-band complex image (sparse targets).
    Lasso,
    /// Ours, for extended targets: divide the response out of the range spectra (regularised,
    /// [`equalise`](crate::focus::equalise)) before image formation, so the multi-look image is kept.
    Equalise,
    /// Equalise, then CLEAN (`clean`) with the equalised 2-D point image, whatever the scene.
    Clean,
}

impl FocusMethod {
    /// Whether the range spectra are equalised before image formation.
    pub fn equalises(self) -> bool {
        matches!(
            self,
            FocusMethod::Auto | FocusMethod::Equalise | FocusMethod::Clean
        )
    }

    /// The name the report and `--focus` use.
    pub fn name(self) -> &'static str {
        match self {
            FocusMethod::Auto => "auto",
            FocusMethod::Lasso => "lasso",
            FocusMethod::Equalise => "equalise",
            FocusMethod::Clean => "clean",
        }
    }
}

/// Settings of the focus stage.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FocusConfig {
    /// The measured combined speaker+mic response.
    pub response: Response,
    /// Lasso settings (lambda relative to the image's maximum, default the paper's 0.01).
    pub lasso: LassoOptions,
    /// Half length of the point response, in range cells c / 2B of the imaged band (default 5); in
    /// 2-D mode also its half width along x, in the same metres.
    pub half_cells: f64,
    /// Lasso (the paper's) or spectral equalisation (ours, for extended targets).
    pub method: FocusMethod,
    /// Equalisation's regulariser, relative to the median |H|^2 over the band (default 1e-3: up
    /// to 25 dB of gain over the median level where the response is weakest, see [`equalise`](crate::focus::equalise)).
    pub equalise_rel: f64,
    /// CLEAN settings (the default's sparse refinement).
    pub clean: CleanOptions,
    /// The research-only settings (aim-lab's figures), not a product knob: set through
    /// [`FocusConfig::research_mut`] with the `experimental` feature.
    pub(crate) research: FocusResearch,
}

/// Research-only settings of the Lasso stage, which no CLI flag or bar's test uses: the figures
/// of docs/focus.md compare them (crates/aim-lab, through the `experimental` feature).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(not(feature = "experimental"), allow(unreachable_pub))]
pub struct FocusResearch {
    /// Point-response model (default the 1-D column).
    pub kernel: KernelMode,
    /// Output form (default: restored with the clean beam).
    pub restore: Restore,
    /// Focus every speckle look before the incoherent mean (true) or the full-band single look
    /// only, which then replaces the multi-look image (false, the default: see docs/focus.md).
    pub per_look: bool,
}

impl FocusConfig {
    /// Defaults for a response.
    pub fn new(response: Response) -> Self {
        FocusConfig {
            response,
            lasso: LassoOptions::default(),
            half_cells: 5.0,
            method: FocusMethod::Auto,
            equalise_rel: EQUALISE_REL,
            clean: CleanOptions::default(),
            research: FocusResearch::default(),
        }
    }

    /// The research-only settings (the `experimental` feature, for crates/aim-lab).
    #[cfg(feature = "experimental")]
    pub fn research_mut(&mut self) -> &mut FocusResearch {
        &mut self.research
    }
}

/// What the focus stage did.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FocusReport {
    /// Whether the stage ran.
    pub applied: bool,
    /// The method asked for: "auto" (default), "lasso" or "equalise".
    pub method: &'static str,
    /// What ran and why (for "auto": the measured energy share against [`POINT_LIKE_SHARE`](crate::focus::POINT_LIKE_SHARE)).
    pub reason: alloc::string::String,
    /// Share of the full-band image's energy within one resolution cell of its peak ("auto").
    pub point_share: f64,
    /// What ran: "equalise", "equalise+clean", "clean" or (the Lasso) "full_band" / "per_look".
    pub mode: &'static str,
    /// "beam", "sparse" or "none" (equalise).
    pub restore: &'static str,
    /// Images focused (1, or the number of looks).
    pub images: usize,
    /// "2d", "column" or "none" (equalise).
    pub kernel: &'static str,
    /// Point-response taps along y of the full-band kernel (odd; centre at taps / 2).
    pub taps: usize,
    /// Point-response taps along x (1 in column mode).
    pub kernel_cols: usize,
    /// lambda relative to each image's maximum.
    pub lambda_rel: f64,
    /// Iterations, summed over the images (per image, the most any column took).
    pub iterations: usize,
    /// Column iterations summed over columns and images: the work done.
    pub column_iterations: usize,
    /// Whether every solve stopped on the relative-change rule (false: one hit max_iter).
    pub converged: bool,
    /// Energy of the output over that of the input image (full-band mode; 0 per look).
    pub energy_kept: f64,
    /// ISLR along y of the point response itself (energy beyond one range cell over within), dB.
    pub kernel_islr_db: f64,
    /// Equalise mode: the largest gain applied, dB relative to the strongest frequency's.
    pub equalise_max_gain_db: f64,
}
