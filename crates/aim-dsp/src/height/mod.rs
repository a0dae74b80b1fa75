//! Height from two microphones (the paper's section 6 future work, docs/height.md): each channel's
//! complex image on the z = 0 plane with its exact 3-D geometry, split into sub-bands; per pixel
//! the interferometric phase of the pair gives the path difference between the mics (about
//! B z / R for a vertical baseline B), unwrapped by the sub-bands' phase slope (split-spectrum),
//! then inverted to z through the exact geometry. Pixels whose two-mic coherence is low, or whose
//! height lies beyond the sub-bands' unambiguous interval, are NaN, never a height shown as right.
mod estimate;
pub mod former3d;
#[cfg(test)]
mod tests;

pub use estimate::{crb_height_m, crb_path_m, HeightPixel};

use crate::geometry::Window;
use crate::image::ComplexImage;
use crate::spectra::RangeSpectra;
use crate::{m, DspError};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

/// The height stage's settings; every default is here.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct HeightConfig {
    /// Sub-bands the band is split into for the coarse (unambiguous) estimate: 2 gives the
    /// widest sub-bands (finest sub-band range resolution) and an interval of +-c / (2 df_centres).
    pub sub_bands: usize,
    /// Side of the square averaging window (coherence, cross-products), m: about one resolution cell.
    pub window_m: f64,
    /// Extent along range of the envelope check (the two images' range centroids), m: a few
    /// range cells, so that the shift between the mics (half the path difference) stays inside.
    pub envelope_m: f64,
    /// Pixels below this two-mic coherence are NaN.
    pub min_coherence: f64,
    /// A pixel whose path difference lies more than this share of a carrier period from its
    /// neighbours' median (over twice `window_m`) picked a wrong wrap (section 3): NaN.
    pub max_wrap_share: f64,
    /// Resolve the carrier's wrap over connected surfaces (quality-guided region growing, each
    /// region's wrap by its pooled likelihood) rather than pixel by pixel: docs/height.md section 3.
    pub regions: bool,
    /// Form the two channels over common bands (docs/height.md section 3): mic b's band is mic
    /// a's scaled by the ratio of their path gradients along range on the z = 0 plane, so both
    /// see the same range wavenumbers of a surface there (InSAR's wavenumber shift, whose
    /// mismatch decorrelates rough surfaces); false forms both over the whole band.
    pub common_band: bool,
    /// With common bands, the first pass's surface slope (its median path gradient along range)
    /// gives that surface's own band ratio; when the reference plane's ratio misses it by more
    /// than this share of a sub-band's width (a coherence loss of about that share), both
    /// channels are formed again over the surface's bands and estimated again (a tilted surface;
    /// level ones keep the one pass and its time). 1 or more never re-forms.
    pub refit_loss: f64,
    /// Pixels dimmer than this fraction of the image's peak magnitude are NaN (no echo there).
    pub min_level: f64,
    /// Pixels less than this far above the median pixel power (the background when the object
    /// covers under half the window) are NaN, dB: noise alone then shows nothing.
    pub min_contrast_db: f64,
    /// Frequencies averaged together before forming (speed; exact to 1 % at 4, docs/height.md).
    pub decimate: usize,
    /// Band used, Hz (the chirp's by default: the caller sets it).
    pub band_hz: [f64; 2],
    /// Sound speed, m/s.
    pub sound_speed: f64,
}

impl Default for HeightConfig {
    fn default() -> Self {
        HeightConfig {
            sub_bands: 2,
            window_m: 0.015,
            envelope_m: 0.05,
            min_coherence: 0.5,
            max_wrap_share: 0.35,
            regions: true,
            common_band: true,
            refit_loss: 0.05,
            min_level: 0.1,
            min_contrast_db: 10.0,
            decimate: 4,
            band_hz: [10_000.0, 22_000.0],
            sound_speed: 343.0,
        }
    }
}

/// A height map on the image grid: z per pixel (NaN where not confident), the coherence and the
/// full-band magnitude of both channels, and what the map cannot say.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMap {
    /// The grid (rows = y ascending, cols = x ascending).
    pub window: Window,
    /// Height z of the scatterer seen at each pixel, m; NaN where not confident.
    pub z_m: Vec<f32>,
    /// Two-mic coherence per pixel, 0 to 1.
    pub coherence: Vec<f32>,
    /// Mean full-band magnitude of the two channels (the second look), max 1.
    pub magnitude: Vec<f32>,
    /// Each channel's full-band magnitude, on the scale of `magnitude`.
    pub channel_magnitude: [Vec<f32>; 2],
    /// Pixels with a height.
    pub confident: usize,
    /// Bright, coherent pixels left NaN because their height lies beyond the unambiguous interval.
    pub beyond: usize,
    /// The unambiguous height interval at the window's centre, +- m.
    pub unambiguous_m: f64,
    /// One line each: heights beyond the interval, no coherent scatterers.
    pub warnings: Vec<String>,
}

/// The geometry of one channel: the speaker of every chirp in 3-D and the mic relative to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel<'a> {
    /// Range spectra, phase referenced to zero delay.
    pub spectra: &'a RangeSpectra,
    /// The mic's position relative to the speaker (x along the swipe, y to the object, z up), m.
    pub mic: [f64; 3],
}

/// The height map from two channels recorded over the same swipe (`speakers[n]`: chirp n's speaker
/// in 3-D). Channel `a` is the reference: z comes from b's path minus a's.
pub fn height_map(
    a: &Channel,
    b: &Channel,
    speakers: &[[f64; 3]],
    window: &Window,
    cfg: &HeightConfig,
) -> Result<HeightMap, DspError> {
    height_map_in(a, b, speakers, window, cfg, &mut crate::fft::Fft::new())
}

/// [`height_map`] with the caller's FFT plans ([`from_recordings`] keeps the dechirp's).
fn height_map_in(
    a: &Channel,
    b: &Channel,
    speakers: &[[f64; 3]],
    window: &Window,
    cfg: &HeightConfig,
    fft: &mut crate::fft::Fft,
) -> Result<HeightMap, DspError> {
    let bad = |m: &str| Err(DspError::InvalidParameter(m.into()));
    if cfg.sub_bands < 2 {
        return bad("the height stage needs at least 2 sub-bands");
    }
    let settings_ok = cfg.window_m.is_finite()
        && cfg.window_m >= 0.0
        && cfg.envelope_m.is_finite()
        && cfg.envelope_m >= 0.0
        && (0.0..=1.0).contains(&cfg.min_coherence)
        && (0.0..=1.0).contains(&cfg.min_level)
        && cfg.min_contrast_db.is_finite()
        && (0.0..=0.5).contains(&cfg.max_wrap_share)
        && cfg.refit_loss >= 0.0;
    if !settings_ok {
        return bad(
            "height settings out of range (windows >= 0, coherence and level in [0, 1], wrap share in [0, 0.5], refit loss >= 0)",
        );
    }
    let base = estimate::baseline(a.mic, b.mic);
    if !(base > 1e-4) {
        return bad("the two mics must be at least 0.1 mm apart for a height");
    }
    let gradients = estimate::range_gradients(speakers, [a.mic, b.mic], window);
    let ratio = if cfg.common_band {
        gradients[0] / gradients[1]
    } else {
        1.0
    };
    // Each channel decimated once, for the first pass and the refit; with `std`, at once.
    let dec = |ch: &Channel| {
        former3d::Decimated::new(
            ch.spectra,
            speakers,
            ch.mic,
            cfg.sound_speed,
            window,
            cfg.decimate,
        )
    };
    let (da, db) = join(|| dec(a), || dec(b));
    let pair = [&da?, &db?];
    // Channel b's plans, kept for the refit.
    let mut fft_b = crate::fft::Fft::new();
    let first = form_pair(pair, window, cfg, [fft, &mut fft_b], ratio)?.ok_or_else(|| {
        DspError::InvalidParameter(
            "the two mics see no common band: their geometry differs too much".into(),
        )
    })?;
    let est = estimate::Estimator::new(
        &first.0,
        &first.1,
        &first.2,
        window,
        cfg,
        speakers,
        [a.mic, b.mic],
        ratio,
    );
    // The heights wait for the refit's decision (a refit replaces this map).
    let levels = est.levels();
    let mut px = est.run(false, levels);
    // A tilted surface's own common band (docs/height.md section 3): b's path gradient there is
    // the plane's plus the surface's path slope (mic a's share of that slope is taken as b's,
    // exact when a sits at the speaker, as on phones).
    let refit = match est.path_slope(&px) {
        Some(slope) if cfg.common_band && cfg.refit_loss < 1.0 => {
            let r = gradients[0] / (gradients[1] + slope);
            let fc = first.2.iter().sum::<f64>() / first.2.len() as f64;
            let width = (first.2[first.2.len() - 1] - first.2[0]) / (first.2.len() - 1) as f64;
            let miss = m::fabs(r / ratio - 1.0) * fc;
            if r.is_finite() && r > 0.0 && miss > cfg.refit_loss * width {
                // Only the surface is formed again: the box around the pixels bright enough
                // for a height, widened so that their window sums lie inside it.
                let part = bright_part(&px, window, cfg);
                form_pair(pair, &part.window, cfg, [fft, &mut fft_b], r)?.map(|f| (r, part, f))
            } else {
                None
            }
        }
        _ => None,
    };
    // The map's last steps, on whichever pass it comes from: the wraps resolved over regions,
    // then the wrong wraps left without a height.
    let finish = |e: &estimate::Estimator, px: &mut [estimate::HeightPixel]| {
        if cfg.regions {
            e.unwrap_regions(px);
        }
        e.reject_wraps(px);
    };
    // The output's magnitudes are the first pass's (the whole grid, the plane's common band).
    let channel_magnitude = est.channel_magnitudes();
    let est = match &refit {
        Some((r, part, f)) => {
            let e = estimate::Estimator::new(
                &f.0,
                &f.1,
                &f.2,
                &part.window,
                cfg,
                speakers,
                [a.mic, b.mic],
                *r,
            );
            // The part holds the whole image's peak (the brightest pixel is bright) but not its
            // background: the contrast floor is the first pass's, measured on the whole grid
            // (one floor for the stage; the refit's own would sit about 0.6 dB lower on the
            // plate).
            let inner_levels = estimate::Levels {
                floor: levels.floor,
                ..e.levels()
            };
            let mut inner = e.run(true, inner_levels);
            finish(&e, &mut inner);
            // Outside the part every pixel was too dim for a height in the first pass.
            for p in px.iter_mut() {
                (p.z_m, p.beyond) = (None, false);
            }
            for (k, q) in inner.into_iter().enumerate() {
                let i = (part.row0 + k / part.window.cols) * window.cols + part.col0;
                let p = &mut px[i + k % part.window.cols];
                (p.z_m, p.coherence, p.beyond, p.path_m) = (q.z_m, q.coherence, q.beyond, q.path_m);
            }
            e
        }
        None => {
            est.solve(&mut px);
            finish(&est, &mut px);
            est
        }
    };
    let n = window.rows * window.cols;
    let mut z_m = Vec::with_capacity(n);
    let (mut coherence, mut magnitude) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let (mut confident, mut beyond) = (0, 0);
    for p in &px {
        coherence.push(p.coherence as f32);
        magnitude.push(p.level as f32);
        z_m.push(match p.z_m {
            Some(z) => {
                confident += 1;
                z as f32
            }
            None => f32::NAN,
        });
        beyond += p.beyond as usize;
    }
    let centre = [
        0.5 * (window.x_m[0] + window.x_m[1]),
        0.5 * (window.y_m[0] + window.y_m[1]),
    ];
    let unambiguous_m = est.unambiguous_z(centre);
    let mut warnings = Vec::new();
    if beyond > 0 {
        warnings.push(format!(
            "{beyond} bright coherent pixels lie beyond the unambiguous height interval (+-{:.1} cm at {:.2} m): left without a height",
            unambiguous_m * 100.0,
            centre[1]
        ));
    }
    if confident == 0 {
        warnings.push("no coherent scatterers: the two mics' images do not agree anywhere".into());
    }
    Ok(HeightMap {
        window: *window,
        z_m,
        coherence,
        magnitude,
        channel_magnitude,
        confident,
        beyond,
        unambiguous_m,
        warnings,
    })
}

/// A part of the grid: `window` covers rows `row0..` and columns `col0..` of the whole.
struct Part {
    window: Window,
    row0: usize,
    col0: usize,
}

/// The box around every pixel the first pass found bright enough for a height (above the level
/// and contrast floors: a path estimated), widened by the estimator's reach (the range
/// centroids' and the averaging window's half-widths, plus a window for pixels that the refit's
/// bands make bright), within the grid; the whole grid when none is bright.
fn bright_part(px: &[estimate::HeightPixel], w: &Window, cfg: &HeightConfig) -> Part {
    let cells = |len: f64, step: f64| (len / step.max(1e-12)).round() as usize;
    let reach_r = cells(
        0.5 * cfg.envelope_m.max(cfg.window_m) + cfg.window_m,
        w.dy(),
    );
    let reach_c = cells(1.5 * cfg.window_m, w.dx());
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for (i, p) in px.iter().enumerate() {
        if !p.path_m.is_nan() {
            let (r, c) = (i / w.cols, i % w.cols);
            (r0, r1, c0, c1) = (r0.min(r), r1.max(r), c0.min(c), c1.max(c));
        }
    }
    if r0 > r1 {
        return Part {
            window: *w,
            row0: 0,
            col0: 0,
        };
    }
    let (r0, c0) = (r0.saturating_sub(reach_r), c0.saturating_sub(reach_c));
    let (r1, c1) = (
        (r1 + reach_r).min(w.rows - 1),
        (c1 + reach_c).min(w.cols - 1),
    );
    // At least 2 x 2 pixels (a window's smallest).
    let (r1, c1) = (
        r1.max(r0 + 1).min(w.rows - 1),
        c1.max(c0 + 1).min(w.cols - 1),
    );
    let (r0, c0) = (r0.min(r1 - 1), c0.min(c1 - 1));
    Part {
        window: Window {
            x_m: [w.x(c0), w.x(c1)],
            y_m: [w.y(r0), w.y(r1)],
            cols: c1 - c0 + 1,
            rows: r1 - r0 + 1,
        },
        row0: r0,
        col0: c0,
    }
}

/// `a` and `b`, independent halves of the stage (the two channels, the estimator's window sums):
/// with `std` on two cores (rayon), without it one after the other.
fn join<RA: Send, RB: Send>(
    a: impl FnOnce() -> RA + Send,
    b: impl FnOnce() -> RB + Send,
) -> (RA, RB) {
    #[cfg(feature = "std")]
    let both = rayon::join(a, b);
    #[cfg(not(feature = "std"))]
    let both = (a(), b());
    both
}

/// Both channels' sub-band images on `window` over common bands for band ratio `ratio` (b's
/// frequencies over a's, both inside the configured band) and b's sub-band centres; None when no
/// band is common.
#[allow(clippy::type_complexity)]
fn form_pair(
    [a, b]: [&former3d::Decimated; 2],
    window: &Window,
    cfg: &HeightConfig,
    ffts: [&mut crate::fft::Fft; 2],
    ratio: f64,
) -> Result<Option<(Vec<ComplexImage>, Vec<ComplexImage>, Vec<f64>)>, DspError> {
    let [lo, hi] = cfg.band_hz;
    let band_a = [lo.max(lo / ratio), hi.min(hi / ratio)];
    if !(ratio.is_finite() && band_a[1] > band_a[0]) {
        return Ok(None);
    }
    let form = |ch: &former3d::Decimated, band: [f64; 2], fft: &mut crate::fft::Fft| {
        ch.subband_images(window, band, cfg.sub_bands, fft)
    };
    let band_b = band_a.map(|f| f * ratio);
    // The channels are independent: with `std`, formed at once (the engine's serial parts, its
    // profiles' FFTs, overlap), each with its own plans.
    let [fft_a, fft_b] = ffts;
    let (ra, rb) = join(|| form(a, band_a, fft_a), || form(b, band_b, fft_b));
    let (ia, _) = ra?;
    // The cross-products carry the path at b's frequencies: the estimator works with b's centres.
    let (ib, centres) = rb?;
    Ok(Some((ia, ib, centres)))
}

/// The height map straight from two channels of a recording whose first chirp was emitted at
/// `start_s`: each is dechirped exactly with its own mic ([`crate::dechirp::dechirp`]) over the
/// nominal swipe (speaker at (x_n, 0, 0)), then [`height_map`]. No cancellation, no autofocus:
/// the caller runs those first when the recording needs them.
#[allow(clippy::too_many_arguments)]
pub fn from_recordings(
    rec_a: &[f64],
    rec_b: &[f64],
    mics: [[f64; 3]; 2],
    acq: &crate::geometry::Acquisition,
    start_s: f64,
    window: &Window,
    cfg: &HeightConfig,
    fft: &mut crate::fft::Fft,
) -> Result<HeightMap, DspError> {
    let pos2 = acq.nominal_positions();
    let spectra = |rec: &[f64], mic: [f64; 3], fft: &mut crate::fft::Fft| {
        let acq_k = crate::geometry::Acquisition {
            mic_offset_m: [mic[0], mic[1]],
            ..acq.clone()
        };
        crate::dechirp::dechirp(rec, &acq_k, start_s, &pos2, window, fft).map(|m| m.to_spectra())
    };
    // The two channels are independent: with `std`, dechirped on two cores (b with plans of
    // its own).
    let (sa, sb) = join(
        || spectra(rec_a, mics[0], fft),
        || spectra(rec_b, mics[1], &mut crate::fft::Fft::new()),
    );
    let (sa, sb) = (sa?, sb?);
    let speakers: Vec<[f64; 3]> = pos2.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let cfg = HeightConfig {
        band_hz: [
            acq.chirp.f0.min(acq.chirp.f1),
            acq.chirp.f0.max(acq.chirp.f1),
        ],
        sound_speed: acq.sound_speed,
        ..cfg.clone()
    };
    height_map_in(
        &Channel {
            spectra: &sa,
            mic: mics[0],
        },
        &Channel {
            spectra: &sb,
            mic: mics[1],
        },
        &speakers,
        window,
        &cfg,
        fft,
    )
}
