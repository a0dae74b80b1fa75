//! Denoise the final magnitude image: measure its noise and speckle floor from the image itself
//! ([`floor_of`]: a CFAR level of a Rayleigh background fitted to the image's lowest quartile) and suppress what lies under it, after one
//! of several smoothers. Why, and the measurements: docs/focus.md, section "Denoise".
//!
//! Methods, each selectable ([`DenoiseMethod`]): `floor` (the floor alone, suppressed by the
//! non-negative garrote, [`Shrink`]; soft thresholding is the l1 prior's proximal step), `lee` (Lee's adaptive
//! speckle filter over a window of about two resolution cells, with the speckle's own equivalent
//! number of looks measured under the floor, then the floor), `tv` (total-variation denoising,
//! Chambolle's projection, with a weight set by the measured background spread, then the floor),
//! `lasso` (the paper's Lasso with the real forward model, run by the focus stage; a flat
//! device when no response is given), and `guard` (the floor, guarded against faint objects: a
//! hard cut at the floor capped under the 0.3 outline, and the garrote only as far as the floor
//! lies clear of the outline, [`guarded`]; where it does not, the garrote ate the object's own
//! edge: hand jitter, loud noise). Full-resolution despecklers for `--looks 1`, each followed by
//! `cut`: `logtv` (TV of the log amplitude inside the discrepancy ball of the speckle's theoretical
//! log variance, [`log_tv`]) and `elee` (Lopes' enhanced Lee, which keeps point targets,
//! [`enhanced_lee`], with isolated points kept as formed, [`point_guard`]), and `sva` (the complex
//! single look's range side lobes nulled by spatially variant apodization, [`sva`], before its
//! magnitudes are taken: the pipeline's part; then `elee`). After a refined focus (CLEAN, the Lasso) the image
//! is a deconvolution, not speckle: `elee` and `sva` run their cut alone ([`denoise_focused`]).
//! For true size (issue 25, bar 3), each after `sva`'s chain: `deblur` (the look's own point
//! response deconvolved with a TV prior, [`deblur`]), `morph` (a grey opening and closing by half
//! a cell, [`open_close`]), `deblur-morph` (both), `contrast` (`morph`, then each edge placed
//! at a share of the local interior level, [`place_edges`]) and `sides` (`contrast`, then the
//! outline's long straight sides put at their median and carried to their corners,
//! [`straight_sides`], and the edges' blur within a cell outside the outline zeroed,
//! [`clear_skirt`]; **the default**, with one look).
mod contrast;
mod deblur;
mod elee;
mod floor;
mod lee;
mod logtv;
mod morph;
mod points;
mod sides;
mod skirt;
mod sva;
#[cfg(test)]
mod tests;
mod tv;

pub use contrast::place_edges;
pub use deblur::{convolve_separable, deblur, intensity_kernel, tv_deconvolve};
pub use elee::enhanced_lee;
pub use floor::{floor_of, shrink, soft_threshold, Floor, Shrink};
pub use lee::lee;
pub use logtv::{log_amplitude_variance, log_tv};
pub use morph::{closing, ellipse, open_close, opening};
pub use points::point_guard;
pub use sides::{straight_sides, Sides};
pub use skirt::clear_skirt;
pub use sva::{apodize, sva, sva_component};
pub use tv::tv;

use crate::image::Image;
use alloc::vec::Vec;

/// Which denoiser runs on the final image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DenoiseMethod {
    /// Off: the image as formed.
    None,
    /// The measured floor alone ([`Shrink`]).
    Floor,
    /// Lee's adaptive speckle filter, then the floor.
    Lee,
    /// Total-variation denoising, then the floor (measured best of the three on seeds 1 to 3 of
    /// the paper suite, docs/focus.md).
    Tv,
    /// The paper's Lasso (the focus stage's, with a flat device when no response is given);
    /// nothing more here.
    Lasso,
    /// `guard`'s hard cut alone: zero under the floor (at [`DenoiseConfig::cut_false_alarms`])
    /// capped at [`DenoiseConfig::guard`] of the peak, everything else as it was, so the 0.3
    /// outline (similarity, extents) cannot move.
    /// The default at 3 x 3 looks until issue 25 (it cost no scene any similarity there).
    Cut,
    /// The floor, guarded ([`guarded`]): a hard cut at the floor capped at
    /// [`DenoiseConfig::guard`] of the peak, the garrote fading out as the floor rises from
    /// [`DenoiseConfig::guard_from`] to the cap (faint objects: hand jitter, loud noise).
    Guard,
    /// TV of the log amplitude within the speckle's discrepancy ball ([`log_tv`]), then `cut`.
    LogTv,
    /// Lopes' enhanced Lee filter, isolated points kept as formed ([`enhanced_lee`],
    /// [`point_guard`]), then `cut`.
    Elee,
    /// Spatially variant apodization of the complex single look along range ([`sva`], applied
    /// by the pipeline before the magnitudes; along x too with [`DenoiseConfig::sva_cols`]), then
    /// `elee`.
    Sva,
    /// `sva`'s chain, then the outline's blur undone: the despeckled intensity deconvolved by
    /// the look's own intensity point response with a TV prior ([`deblur`]), then `cut`
    /// (issue 25, bar 3: true size).
    Deblur,
    /// `sva`'s chain, then a grey-scale opening and closing by an ellipse of
    /// [`DenoiseConfig::morph_cells`] resolution cells ([`open_close`]: the outline's bumps and
    /// dents narrower than it removed, straight edges kept where they are), then `cut` (issue
    /// 25, bar 3: true size).
    /// The default from issue 25's fourth session to its sixth: on held-out seeds, shapes and
    /// positions it matched or beat 3 x 3 looks with `cut` in every group, at 1.6 x 1.3 cm
    /// points instead of 2.4 x 2.0 (docs/focus.md section 6).
    Morph,
    /// `deblur`, then `morph`'s opening and closing, then `cut`: the blur undone, then the
    /// outline's raggedness (chosen on seeds 1 to 3 of paper_looks1.toml).
    DeblurMorph,
    /// `morph`'s chain, then each edge placed at [`DenoiseConfig::contrast_level`] of the
    /// object's LOCAL interior magnitude instead of at 0.3 of the global peak ([`place_edges`]:
    /// an incoherently blurred plateau crosses half its intensity at its true edge, however
    /// bright it is there), then `cut` (issue 25, bar 3: true size).
    /// The default from issue 25's sixth session to its ninth (docs/focus.md section 6).
    Contrast,
    /// `contrast`, then the outline's long straight sides found and each put at the median of
    /// its boundary, adjacent sides of one boundary loop carried to the corner where they meet
    /// ([`straight_sides`]:
    /// the bounding box no longer takes a side's largest speckle bump, nor misses a pointed
    /// tip), then `cut` (issue 25, bar 3: true size).
    /// The default (with one look): on los.toml's seeds 11 to 20 (its knobs were chosen on 1 to
    /// 10), the paper suite and heldout.toml, similarity rose and h_e and w_e fell in every group
    /// against `contrast` but the held-out shapes' h_e (+0.003 +- 0.006), at a background 0.02 to
    /// 0.4 points higher (docs/focus.md section 6, "Straight sides"); its corner reach was
    /// chosen again on seeds 1 to 20 with the one-loop rule (seeds 21 to 40 held out: h_e
    /// 0.040 -> 0.037; "Corners on one loop, a longer reach"). After the cut, the edges' blur
    /// within [`DenoiseConfig::skirt_cells`] outside the outline is zeroed ([`clear_skirt`]:
    /// background 3.6 -> 1.8 % on seeds 21 to 40, every score the same; "The edges' skirt").
    #[default]
    Sides,
}

/// The peak a method scales by (metrics' own: the outline reads the same peak).
pub(crate) use crate::metrics::finite_peak;

impl DenoiseMethod {
    /// The name `--denoise` and the report use.
    pub fn name(self) -> &'static str {
        match self {
            DenoiseMethod::None => "none",
            DenoiseMethod::Floor => "floor",
            DenoiseMethod::Lee => "lee",
            DenoiseMethod::Tv => "tv",
            DenoiseMethod::Lasso => "lasso",
            DenoiseMethod::Cut => "cut",
            DenoiseMethod::Guard => "guard",
            DenoiseMethod::LogTv => "logtv",
            DenoiseMethod::Elee => "elee",
            DenoiseMethod::Sva => "sva",
            DenoiseMethod::Deblur => "deblur",
            DenoiseMethod::Morph => "morph",
            DenoiseMethod::DeblurMorph => "deblur-morph",
            DenoiseMethod::Contrast => "contrast",
            DenoiseMethod::Sides => "sides",
        }
    }

    /// Every method, in the order the report lists them.
    pub const ALL: [DenoiseMethod; 15] = [
        DenoiseMethod::None,
        DenoiseMethod::Floor,
        DenoiseMethod::Lee,
        DenoiseMethod::Tv,
        DenoiseMethod::Lasso,
        DenoiseMethod::Cut,
        DenoiseMethod::Guard,
        DenoiseMethod::LogTv,
        DenoiseMethod::Elee,
        DenoiseMethod::Sva,
        DenoiseMethod::Deblur,
        DenoiseMethod::Morph,
        DenoiseMethod::DeblurMorph,
        DenoiseMethod::Contrast,
        DenoiseMethod::Sides,
    ];

    /// Whether the method apodizes the complex single look before its magnitudes ([`sva`]).
    pub fn apodizes(self) -> bool {
        matches!(
            self,
            DenoiseMethod::Sva
                | DenoiseMethod::Deblur
                | DenoiseMethod::Morph
                | DenoiseMethod::DeblurMorph
                | DenoiseMethod::Contrast
                | DenoiseMethod::Sides
        )
    }
}

impl core::str::FromStr for DenoiseMethod {
    type Err = alloc::string::String;

    /// A method by its [`name`](DenoiseMethod::name).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        DenoiseMethod::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = DenoiseMethod::ALL.iter().map(|m| m.name()).collect();
                alloc::format!("unknown denoise method '{s}' ({})", names.join(", "))
            })
    }
}

/// Settings of the denoise stage; [`DenoiseConfig::default`] holds every default.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct DenoiseConfig {
    /// The method.
    pub method: DenoiseMethod,
    /// False-alarm probability of the floor of `floor`, `lee`, `tv` and `guard`: the share of a
    /// Rayleigh background above it.
    pub pfa: f64,
    /// The floor of `cut` (and of the cut after `logtv` and `elee`), as the number of background
    /// pixels expected over it in the whole image: its false-alarm probability is this over the
    /// pixel count (one: the classic one false alarm per image).
    pub cut_false_alarms: f64,
    /// How pixels under the floor are suppressed.
    pub shrink: Shrink,
    /// Lee's window half-size, in resolution cells along each axis.
    pub lee_cells: f64,
    /// TV weight, in units of the background's standard deviation times one pixel.
    pub tv_weight: f64,
    /// TV iterations (Chambolle's projection).
    pub tv_iters: usize,
    /// `guard`'s cap on the floor, relative to the peak: under the 0.3 outline (so a capped cut
    /// never moves it) and over the 0.1 artefact level (so the cut still clears the background);
    /// the garrote is off from a floor this high.
    pub guard: f64,
    /// `guard`: the floor, relative to the peak, up to which the garrote runs in full.
    pub guard_from: f64,
    /// `logtv`: primal-dual iterations.
    pub logtv_iters: usize,
    /// `elee`: the window's half-size, in resolution cells along each axis.
    pub elee_cells: f64,
    /// `elee`: Lopes' damping of the mix between the window's mean and the pixel.
    pub elee_damping: f64,
    /// `elee`: the point-target guard's contrast ([`point_guard`]), dB: how far a pixel must
    /// exceed its ring's mean intensity to be kept as a point; 0 or less turns the guard off.
    pub elee_point_db: f64,
    /// `sva`: apodize along x (cols) as well as along range (y). Off: along x the aperture's
    /// spectrum is no uniform band (its width varies with frequency and with the target's angle),
    /// so SVA's Nyquist model fails there, and on seeds 1 to 3 and 11 to 13 it took the shapes'
    /// similarity down by 0.05 to 0.07 (docs/focus.md).
    pub sva_cols: bool,
    /// `deblur`: the TV weight, in units of the object's mean intensity (the pixels over the
    /// cut's floor) times a pixel.
    pub deblur_weight: f64,
    /// `deblur`: Condat-Vu iterations.
    pub deblur_iters: usize,
    /// `deblur`: the point response's width, in resolution cells (1: theory's c / 2B and
    /// lambda R / 2L; the despeckler's window widens the blur it undoes).
    pub deblur_cells: f64,
    /// `deblur`: deconvolve the apodized look's raw intensity (TV then despeckles too) instead
    /// of the despeckled one.
    pub deblur_raw: bool,
    /// `morph`: the structuring ellipse's semi-axes, in resolution cells along each axis.
    pub morph_cells: f64,
    /// `contrast`: where an edge lies, as a share of the local interior magnitude. Theory:
    /// 1 / sqrt(2), the magnitude at half the plateau's intensity, where a symmetric point
    /// response blurs a straight edge of an incoherent plateau; chosen 0.8 on seeds 1 to 3 of the
    /// paper suite (five LoS shapes, h_e / w_e at 0.65 / 0.707 / 0.75 / 0.8 / 0.85: 0.063 / 0.055 /
    /// 0.051 / 0.047 / 0.044 and 0.063 / 0.058 / 0.057 / 0.053 / 0.055, similarity unchanged): the
    /// extents are the outline's largest excursion, which a level over the mean edge's trims.
    pub contrast_level: f64,
    /// `contrast`: the blur's reach, in resolution cells along each axis: the band either side
    /// of the 0.3 outline where edges are placed again, and the erosion that leaves the interior
    /// (pixels no edge's blur reaches). Half a cell, chosen on seeds 1 to 3 (0.5 / 0.6 / 0.75 / 1
    /// / 1.5: LoS similarity -0.000 / -0.006 / -0.010 / -0.015 / -0.040 against `morph`: a wider
    /// band reclassifies speckle dips inside the object).
    pub contrast_reach: f64,
    /// `contrast`: the half-size, in resolution cells along each axis, of the window the local
    /// interior magnitude is averaged over (wide enough to reach the interior from the band and
    /// to average the residual speckle; narrow enough to follow the object's brightness). 1.5
    /// cells, chosen on seeds 1 to 3 (1 / 1.5 / 2: h_e 0.060 / 0.055 / 0.053, w_e 0.063 / 0.058 /
    /// 0.057 at level 1 / sqrt(2); 1.5 / 2 at 0.8: 0.047 / 0.049, 0.053 / 0.057 at 0.75 ~ 0.8).
    pub contrast_window: f64,
    /// `sides`: the straight sides' knobs, lengths in range resolution cells ([`Sides`]).
    pub sides: Sides,
    /// `sides`: how far outside the final 0.3 outline, in resolution cells along each axis, the
    /// pixels under it are zeroed ([`clear_skirt`]: the edges' blur, which a cell cannot tell
    /// from anything else there); one cell, the Rayleigh criterion, not tuned; 0 = off.
    pub skirt_cells: f64,
}

impl Default for DenoiseConfig {
    /// `sides` (`sva`'s chain, the opening and closing over half a cell, each edge at 0.8 of
    /// the local interior, the long straight sides at their median, then `cut`: the floor at one
    /// expected false alarm in the image, capped at 0.25 of the peak); for the others: the floor at 20 % false alarm, the garrote under it, TV weight 2 sigma
    /// over 60 iterations, Lee over half a cell each side, `guard`'s garrote fading from a floor
    /// of 0.15 to 0.25 of the peak: chosen on seeds 1 to 3 of the paper suite (docs/focus.md).
    /// `logtv` runs 40 iterations; `elee` a window of one cell each side, damping 0.5 (the best
    /// similarity of 1.25, 1, 0.75, 0.5, 0.25 on seeds 1 to 3 at `--looks 1`, the point guard
    /// keeping the point's widths) and the point guard at 25 dB (between the brightest corner of
    /// a shape, 17 dB over its ring on seeds 1 to 3, and a bare point, 28 dB); `sva` along range
    /// only.
    fn default() -> Self {
        DenoiseConfig {
            method: DenoiseMethod::default(),
            pfa: 0.2,
            cut_false_alarms: 1.0,
            shrink: Shrink::Garrote,
            lee_cells: 0.5,
            tv_weight: 2.0,
            tv_iters: 60,
            guard: 0.25,
            guard_from: 0.15,
            logtv_iters: 40,
            elee_cells: 1.0,
            elee_damping: 0.5,
            elee_point_db: 25.0,
            sva_cols: false,
            deblur_weight: 0.3,
            deblur_iters: 200,
            deblur_cells: 1.0,
            deblur_raw: false,
            morph_cells: 0.5,
            contrast_level: 0.8,
            contrast_reach: 0.5,
            contrast_window: 1.5,
            // Chosen on seeds 1 to 10 of fixtures/suites/los.toml with the numpy prototype
            // (crates/aim-lab/scripts/polygon_proto.py), the corner's reach later on seeds 1 to
            // 20 (seeds 21 to 40 held out); at 10-22 kHz a range cell is 1.43 cm: sides of 10 cm
            // or more, voted within 1.25 cm, moved at most 2.5 cm, runs broken by gaps over
            // 2.5 cm, corners up to 2.6 cm past a run, no sides on an outline a conic fits
            // within 0.7 cm.
            sides: Sides {
                min_length: 7.0,
                tolerance: 0.875,
                reach: 1.75,
                gap: 1.75,
                corner: 1.8,
                smooth: 0.5,
            },
            skirt_cells: 1.0,
        }
    }
}

impl DenoiseConfig {
    /// The defaults with another method.
    pub fn with(method: DenoiseMethod) -> Self {
        DenoiseConfig {
            method,
            ..Self::default()
        }
    }
}

/// What the denoise stage measured and did.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DenoiseReport {
    /// The method that ran.
    pub method: &'static str,
    /// The floor suppressed, relative to the image's maximum before the stage.
    pub floor_rel: f64,
    /// The background's median, relative to the image's maximum (what the floor comes from).
    pub median_rel: f64,
    /// Equivalent number of looks of the background (mean^2 / variance of the intensity under
    /// the floor): 1 for fully developed single-look speckle.
    pub enl: f64,
    /// Share of pixels left above zero.
    pub kept_share: f64,
    /// `guard` and `cut`: the measured floor reached the cap, so the cut ran at the cap and the
    /// garrote not at all.
    pub capped: bool,
    /// `guard`: the garrote's level, relative to the maximum (the floor's, faded).
    pub garrote_rel: f64,
    /// `elee`: pixels the point-target guard kept as formed.
    pub points: usize,
    /// `sides`: pixels of the edges' blur zeroed within [`DenoiseConfig::skirt_cells`] of the
    /// outline.
    pub skirt: usize,
    /// `sva`: the complex single look was apodized (false with more looks, or after a refined
    /// focus: neither image is that look's).
    pub apodized: bool,
    /// `elee`, `sva`: a refined focus (CLEAN, the Lasso) made the image, so the despeckler was
    /// skipped and the cut ran alone.
    pub focused: bool,
}

/// The resolution cell in pixels (rows, cols): c / 2B along y, lambda_c R / 2L along x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Along y (rows), pixels.
    pub rows: f64,
    /// Along x (cols), pixels.
    pub cols: f64,
}

/// The level under which the background's spread and looks are measured.
const STATS_PFA: f64 = 0.05;

/// Denoises `image` in place with `cfg` (the resolution `cell` sets Lee's window; `looks`, the
/// looks averaged into each pixel, sets the speckle statistics of `logtv` and `elee`). The image
/// need not be normalised; it is not renormalised.
pub fn denoise(image: &mut Image, cell: Cell, looks: usize, cfg: &DenoiseConfig) -> DenoiseReport {
    denoise_focused(image, cell, looks, false, cfg)
}

/// [`denoise`] of an image a refined focus made (`focused`: CLEAN's components, the Lasso's
/// sparse solution), which is not speckle: `elee` and `sva` run their cut alone.
pub fn denoise_focused(
    image: &mut Image,
    cell: Cell,
    looks: usize,
    focused: bool,
    cfg: &DenoiseConfig,
) -> DenoiseReport {
    let (rows, cols) = (image.window.rows, image.window.cols);
    // Every method that apodizes runs elee's despeckler (then its own step) and the cut.
    let despeckles = cfg.method == DenoiseMethod::Elee || cfg.method.apodizes();
    let cuts = despeckles || matches!(cfg.method, DenoiseMethod::Cut | DenoiseMethod::LogTv);
    let skip = focused && despeckles;
    let pfa = if cuts {
        cfg.cut_false_alarms / (rows * cols).max(1) as f64
    } else {
        cfg.pfa
    };
    let fl = floor_of(&image.data, pfa);
    // The background's spread and looks are measured under a fixed 5 % level, whatever `pfa`.
    let bg = floor_of(&image.data, STATS_PFA);
    let mut report = DenoiseReport {
        method: cfg.method.name(),
        floor_rel: 0.0,
        median_rel: fl.median_rel(),
        enl: bg.enl,
        kept_share: 1.0,
        capped: false,
        garrote_rel: 0.0,
        points: 0,
        skirt: 0,
        apodized: false,
        focused: skip,
    };
    if image.data.len() != rows * cols || !(fl.max > 0.0) {
        return report;
    }
    // `sides`: the point guard's pixels, which the skirt's clearing after the cut keeps.
    let mut skirt_keep: Option<Vec<bool>> = None;
    let smoothed: Option<Vec<f64>> = match cfg.method {
        DenoiseMethod::None | DenoiseMethod::Lasso => return report,
        DenoiseMethod::Floor | DenoiseMethod::Cut | DenoiseMethod::Guard => None,
        _ if skip => None,
        DenoiseMethod::Lee => {
            let h = (
                half(cell.rows, cfg.lee_cells),
                half(cell.cols, cfg.lee_cells),
            );
            Some(lee(&image.data, rows, cols, h, bg.enl))
        }
        DenoiseMethod::Tv => Some(tv(
            &image.data,
            rows,
            cols,
            cfg.tv_weight * bg.sigma,
            cfg.tv_iters,
        )),
        DenoiseMethod::LogTv => Some(log_tv(
            &image.data,
            rows,
            cols,
            log_amplitude_variance(speckle_looks(looks, bg.enl)),
            cfg.logtv_iters,
        )),
        DenoiseMethod::Deblur | DenoiseMethod::DeblurMorph if cfg.deblur_raw => {
            Some(deblur_of(&image.data, (rows, cols), cell, looks, &fl, cfg))
        }
        DenoiseMethod::Elee
        | DenoiseMethod::Sva
        | DenoiseMethod::Deblur
        | DenoiseMethod::Morph
        | DenoiseMethod::DeblurMorph
        | DenoiseMethod::Contrast
        | DenoiseMethod::Sides => {
            let h = (
                half(cell.rows, cfg.elee_cells),
                half(cell.cols, cfg.elee_cells),
            );
            let mut out = enhanced_lee(
                &image.data,
                rows,
                cols,
                h,
                speckle_looks(looks, bg.enl),
                cfg.elee_damping,
            );
            let mut keep = Vec::new();
            if cfg.elee_point_db > 0.0 {
                let ratio = crate::m::exp(cfg.elee_point_db / 10.0 * core::f64::consts::LN_10);
                keep = point_guard(&image.data, rows, cols, (cell.rows, cell.cols), ratio);
                for ((o, &v), &k) in out.iter_mut().zip(&image.data).zip(&keep) {
                    if k {
                        *o = v;
                    }
                }
                report.points = keep.iter().filter(|&&k| k).count();
            }
            if matches!(
                cfg.method,
                DenoiseMethod::Deblur | DenoiseMethod::DeblurMorph
            ) {
                let fl = floor_of(&out, pfa);
                out = deblur_of(&out, (rows, cols), cell, looks, &fl, cfg);
            }
            if matches!(
                cfg.method,
                DenoiseMethod::Morph
                    | DenoiseMethod::DeblurMorph
                    | DenoiseMethod::Contrast
                    | DenoiseMethod::Sides
            ) {
                let r = (cell.rows * cfg.morph_cells, cell.cols * cfg.morph_cells);
                let before = out.clone();
                out = open_close(&out, rows, cols, r);
                // Isolated points (the guard's) are no outline: kept as they were before it,
                // as the despeckler keeps them (an opening flattens a lobe narrower than B).
                for ((o, &b), &k) in out.iter_mut().zip(&before).zip(&keep) {
                    if k {
                        *o = o.max(b);
                    }
                }
            }
            if matches!(cfg.method, DenoiseMethod::Contrast | DenoiseMethod::Sides) {
                let (rc, wc) = (cfg.contrast_reach, cfg.contrast_window);
                out = place_edges(
                    &out,
                    rows,
                    cols,
                    (cell.rows * rc, cell.cols * rc),
                    (cell.rows * wc, cell.cols * wc),
                    cfg.contrast_level,
                    &keep,
                );
            }
            if cfg.method == DenoiseMethod::Sides {
                let pitch = (image.window.dy(), image.window.dx());
                out = straight_sides(
                    &out,
                    rows,
                    cols,
                    (cell.rows, cell.cols),
                    pitch,
                    &keep,
                    &cfg.sides,
                );
                skirt_keep = Some(keep);
            }
            Some(out)
        }
    };
    // The floor of the smoothed image: smoothing narrows the background's spread, so its level
    // is measured again rather than carried over.
    let fl = match smoothed {
        Some(s) => {
            image.data = s;
            floor_of(&image.data, pfa)
        }
        None => fl,
    };
    let level = if cuts || cfg.method == DenoiseMethod::Guard {
        let (cut, mut garrote) = guarded(fl.level / fl.max, cfg.guard_from, cfg.guard);
        if cfg.method != DenoiseMethod::Guard {
            garrote = 0.0;
        }
        report.capped = fl.level > cfg.guard * fl.max;
        report.garrote_rel = garrote;
        let (cut, garrote) = (cut * fl.max, garrote * fl.max);
        for v in &mut image.data {
            // Exact zeros stay zero (a zero floor would make the garrote 0/0); NaN passes on.
            *v = if *v < cut || *v == 0.0 {
                0.0
            } else {
                *v - garrote * garrote / *v
            };
        }
        cut
    } else {
        shrink(&mut image.data, fl.level, cfg.shrink);
        fl.level
    };
    // After the cut, so the floor is measured without the skirt's zeros (they are no background
    // statistics: measured with them, the floor fell and let more noise through).
    if let Some(keep) = skirt_keep {
        let a = cfg.skirt_cells;
        report.skirt = clear_skirt(
            &mut image.data,
            rows,
            cols,
            (cell.rows * a, cell.cols * a),
            &keep,
        );
    }
    report.floor_rel = level / fl.max;
    report.kept_share =
        image.data.iter().filter(|&&v| v > 0.0).count() as f64 / image.data.len().max(1) as f64;
    report
}

/// [`deblur`] of `mag` for the `deblur` method: the point response of one look (its range side
/// lobes apodized away: the main lobe alone) or, with more looks, of a sub-band x sub-aperture
/// look (half the band and half the aperture: twice the cell, side lobes kept); `fl` the floor
/// over which the object's mean intensity is taken.
fn deblur_of(
    mag: &[f64],
    (rows, cols): (usize, usize),
    cell: Cell,
    looks: usize,
    fl: &Floor,
    cfg: &DenoiseConfig,
) -> Vec<f64> {
    let (widen, reach_rows) = if looks <= 1 { (1.0, 1.0) } else { (2.0, 3.0) };
    let w = cfg.deblur_cells * widen;
    deblur(
        mag,
        rows,
        cols,
        (cell.rows * w, cell.cols * w),
        (reach_rows, 3.0),
        fl.level,
        cfg.deblur_weight,
        cfg.deblur_iters,
    )
}

/// `guard`'s two levels for a floor at `floor` of the peak, both relative to the peak: the hard
/// cut, min(floor, `cap`), and the garrote's level, the floor in full up to `from`, fading
/// linearly to 0 at `cap`. Chosen on seeds 1 to 3 of the paper suite (docs/focus.md): the garrote
/// narrows the outline where speckle lobes hang on it, and where the floor nears the outline
/// it erodes a faint object's edge instead (the hand-jitter rectangle's floors are 0.21 of its
/// peak); the hard cut under the cap never moves the 0.3 outline.
pub fn guarded(floor: f64, from: f64, cap: f64) -> (f64, f64) {
    let w = if floor <= from {
        1.0
    } else if floor >= cap {
        0.0
    } else {
        (cap - floor) / (cap - from)
    };
    (floor.min(cap), floor * w)
}

/// The speckle's looks for the despecklers' statistics: 1 (theory: fully developed single-look
/// speckle) for a single-look image; for more, the background's measured ENL within 1..=looks,
/// since the sub-band x sub-aperture looks overlap and are not independent.
fn speckle_looks(looks: usize, enl: f64) -> f64 {
    if looks <= 1 {
        1.0
    } else {
        enl.clamp(1.0, looks as f64)
    }
}

/// Half-size in pixels of `cells` resolution cells of `cell_px` pixels (at least 1).
fn half(cell_px: f64, cells: f64) -> usize {
    (crate::m::ceil(cell_px * cells) as usize).max(1)
}
