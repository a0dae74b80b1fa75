//! The paper's image metrics (section 8.2) and point-response measures.
//!
//! Shape metrics work on the 160 x 120 grid over the 40 x 25 cm window: the image is resampled
//! (bilinear) onto it, a pixel is object where it is at least 0.3 of the maximum. [`outline`], the
//! box a user reads, takes the image's own grid instead.
use crate::geometry::Window;
use crate::image::Image;
use crate::{m, C64};
use alloc::vec::Vec;

/// The outline's level, relative to the image's maximum: a pixel at or over it is object (the
/// paper's section 8.2). The shape scores read the image there, and so does a user.
pub const OUTLINE: f64 = 0.3;

/// The paper's metric grid: 160 x 120 pixels over x in [-0.2, 0.2], y in r0 +- 0.125.
pub fn metric_window(range_m: f64) -> Window {
    Window {
        x_m: [-0.20, 0.20],
        y_m: [range_m - 0.125, range_m + 0.125],
        cols: 160,
        rows: 120,
    }
}

/// Similarity and size errors of an image against a ground-truth mask.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ShapeScore {
    /// Szymkiewicz-Simpson similarity S_c / sqrt(S_i S_g).
    pub similarity: f64,
    /// |h_i - h_g| / h_g, extents along y.
    pub height_error: f64,
    /// |w_i - w_g| / w_g, extents along x.
    pub width_error: f64,
    /// |r_i - r_g| / r_g with r = h / w.
    pub ratio_error: f64,
}

/// The first and last row and column of the set pixels (row-major, `cols` wide) and how many are
/// set; None when none is.
fn bounds(
    set: impl IntoIterator<Item = bool>,
    cols: usize,
) -> Option<([usize; 2], [usize; 2], usize)> {
    if cols == 0 {
        return None;
    }
    let (mut r, mut c, mut n) = ([usize::MAX, 0], [usize::MAX, 0], 0);
    for (i, _) in set.into_iter().enumerate().filter(|&(_, b)| b) {
        let (ri, ci) = (i / cols, i % cols);
        r = [r[0].min(ri), r[1].max(ri)];
        c = [c[0].min(ci), c[1].max(ci)];
        n += 1;
    }
    (n > 0).then_some((r, c, n))
}

/// Extent (max - min + one pixel) along rows and cols of the set pixels, in pixels.
fn extents(set: &[bool], cols: usize) -> (f64, f64) {
    match bounds(set.iter().copied(), cols) {
        Some((r, c, _)) => ((r[1] - r[0] + 1) as f64, (c[1] - c[0] + 1) as f64),
        None => (0.0, 0.0),
    }
}

/// Scores `image` against `mask` (values > 0.5 are object) on the mask's `window`.
pub fn shape_score(image: &Image, mask: &[f32], window: &Window, threshold: f64) -> ShapeScore {
    let mut im = image.resample(window);
    im.normalise();
    let obj: Vec<bool> = im.data.iter().map(|&v| v >= threshold).collect();
    let gt: Vec<bool> = mask.iter().map(|&v| v > 0.5).collect();
    let si = obj.iter().filter(|&&b| b).count() as f64;
    let sg = gt.iter().filter(|&&b| b).count() as f64;
    let sc = obj.iter().zip(&gt).filter(|(a, b)| **a && **b).count() as f64;
    let similarity = if si > 0.0 && sg > 0.0 {
        sc / m::sqrt(si * sg)
    } else {
        0.0
    };
    let (hi, wi) = extents(&obj, window.cols);
    let (hg, wg) = extents(&gt, window.cols);
    let rel = |a: f64, b: f64| if b > 0.0 { m::fabs(a - b) / b } else { 0.0 };
    let (ri, rg) = (
        if wi > 0.0 { hi / wi } else { 0.0 },
        if wg > 0.0 { hg / wg } else { 0.0 },
    );
    ShapeScore {
        similarity,
        height_error: rel(hi, hg),
        width_error: rel(wi, wg),
        ratio_error: rel(ri, rg),
    }
}

/// The largest finite value of `v` (0 when none is above 0): the peak the outline is read
/// against, and the one the denoise methods scale by.
pub(crate) fn finite_peak(v: &[f64]) -> f64 {
    v.iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
}

/// The object as a user reads it off an image: the box around every pixel at or over a level of
/// the peak (callers use [`OUTLINE`]), from pixel edge to pixel edge, an extent counted as the
/// shape scores count one (the last pixel minus the first plus one), but on the image's own grid
/// and peak (the scores resample onto the metric grid first: the two can differ by a pixel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outline {
    /// [left, right] edges along the swipe (x), m.
    pub x_m: [f64; 2],
    /// [near, far] edges in range (y), m.
    pub y_m: [f64; 2],
    /// Pixels at or over the level.
    pub pixels: usize,
}

impl Outline {
    /// Extent along the swipe, m.
    pub fn width_m(&self) -> f64 {
        self.x_m[1] - self.x_m[0]
    }

    /// Extent in range, m.
    pub fn depth_m(&self) -> f64 {
        self.y_m[1] - self.y_m[0]
    }
}

/// The [`Outline`] of `image` at `level` (0 < level <= 1) of its largest finite value. None when
/// nothing is there to outline: no positive finite value (silence), a bad level, or data that
/// do not fill a grid of at least 2 x 2. Values that are not finite are never object.
pub fn outline(image: &Image, level: f64) -> Option<Outline> {
    let w = &image.window;
    let (rows, cols) = (w.rows, w.cols);
    if rows < 2
        || cols < 2
        || rows.checked_mul(cols) != Some(image.data.len())
        || !(level > 0.0 && level <= 1.0)
    {
        return None;
    }
    let peak = finite_peak(&image.data);
    if !(peak > 0.0) {
        return None;
    }
    let cut = level * peak;
    let set = image.data.iter().map(|&v| v.is_finite() && v >= cut);
    let (r, c, pixels) = bounds(set, cols)?;
    let (hx, hy) = (w.dx() / 2.0, w.dy() / 2.0);
    Some(Outline {
        x_m: [w.x(c[0]) - hx, w.x(c[1]) + hx],
        y_m: [w.y(r[0]) - hy, w.y(r[1]) + hy],
        pixels,
    })
}

/// Share of pixels at or above `level` outside the mask (the paper's artefact measure, Figure 24).
pub fn outside_fraction(image: &Image, mask: &[f32], window: &Window, level: f64) -> f64 {
    let mut im = image.resample(window);
    im.normalise();
    let outside: Vec<f64> = im
        .data
        .iter()
        .zip(mask)
        .filter(|(_, &g)| g <= 0.5)
        .map(|(&v, _)| v)
        .collect();
    if outside.is_empty() {
        return 0.0;
    }
    outside.iter().filter(|&&v| v >= level).count() as f64 / outside.len() as f64
}

/// Full width where a sampled profile stays above `level` of its peak, in samples, with linear
/// interpolation of the crossings (the -3 dB width of a magnitude profile uses level = 1/sqrt(2)).
pub fn width_at(profile: &[f64], peak: usize, level: f64) -> f64 {
    let p = profile[peak];
    if !(p > 0.0) {
        return 0.0;
    }
    let t = level * p;
    let mut left = 0.0;
    let mut i = peak;
    while i > 0 && profile[i - 1] >= t {
        i -= 1;
    }
    if i > 0 {
        left = i as f64 - (profile[i] - t) / (profile[i] - profile[i - 1]);
    }
    let mut j = peak;
    let mut right = (profile.len() - 1) as f64;
    while j + 1 < profile.len() && profile[j + 1] >= t {
        j += 1;
    }
    if j + 1 < profile.len() {
        right = j as f64 + (profile[j] - t) / (profile[j] - profile[j + 1]);
    }
    right - left
}

/// A point's image measured: -3 dB widths, peak position, peak sidelobe ratio.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointScore {
    /// -3 dB full width along x, m.
    pub width_x_m: f64,
    /// -3 dB full width along y, m.
    pub width_y_m: f64,
    /// Sub-pixel peak position (x, y), m.
    pub peak_m: [f64; 2],
    /// Highest sidelobe along the x and y cuts relative to the peak, dB (negative).
    pub pslr_db: f64,
    /// Energy beyond the main lobe over energy in it along the y cut, dB (integrated sidelobe ratio).
    pub islr_y_db: f64,
}

/// Main lobe bounds (first minima on each side) of a cut.
fn main_lobe(profile: &[f64], peak: usize) -> (usize, usize) {
    let mut l = peak;
    while l > 0 && profile[l - 1] <= profile[l] {
        l -= 1;
    }
    let mut r = peak;
    while r + 1 < profile.len() && profile[r + 1] <= profile[r] {
        r += 1;
    }
    (l, r)
}

/// Highest value of a cut outside the main lobe around `peak`, relative to the peak.
fn sidelobe(profile: &[f64], peak: usize) -> f64 {
    let (l, r) = main_lobe(profile, peak);
    let best = profile[..l]
        .iter()
        .chain(&profile[r + 1..])
        .cloned()
        .fold(0.0, f64::max);
    best / profile[peak]
}

/// Measures the image of a single point (magnitude image).
pub fn point_score(image: &Image) -> PointScore {
    let w = &image.window;
    let (r, c) = image.argmax();
    let row: Vec<f64> = (0..w.cols).map(|j| image.at(r, j)).collect();
    let col: Vec<f64> = (0..w.rows).map(|i| image.at(i, c)).collect();
    let s = 1.0 / m::sqrt(2.0);
    let pslr = sidelobe(&row, c).max(sidelobe(&col, r));
    let (l, rr) = main_lobe(&col, r);
    let e_main: f64 = col[l..=rr].iter().map(|v| v * v).sum();
    let e_all: f64 = col.iter().map(|v| v * v).sum();
    PointScore {
        width_x_m: width_at(&row, c, s) * w.dx(),
        width_y_m: width_at(&col, r, s) * w.dy(),
        peak_m: image.peak_position(),
        pslr_db: 20.0 * m::log10(pslr.max(1e-12)),
        islr_y_db: 10.0 * m::log10(((e_all - e_main) / e_main.max(1e-300)).max(1e-12)),
    }
}

/// Normalised correlation of two magnitude images on the same grid (1 = identical up to scale).
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let ab: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let aa: f64 = a.iter().map(|x| x * x).sum();
    let bb: f64 = b.iter().map(|x| x * x).sum();
    if aa > 0.0 && bb > 0.0 {
        ab / m::sqrt(aa * bb)
    } else {
        0.0
    }
}

/// Integrated sidelobe ratio of a magnitude profile, "beyond one range cell": energy farther than
/// `cell_px` samples from `peak` over the energy within, dB.
pub fn islr_cell_db(profile: &[f64], peak: usize, cell_px: f64) -> f64 {
    let (mut inside, mut outside) = (0.0, 0.0);
    for (i, v) in profile.iter().enumerate() {
        let d = m::fabs(i as f64 - peak as f64);
        if d <= cell_px {
            inside += v * v;
        } else {
            outside += v * v;
        }
    }
    10.0 * m::log10((outside / inside.max(1e-300)).max(1e-12))
}

/// ISLR (beyond one range cell) of a kernel, dB.
pub fn kernel_islr_db(kernel: &[C64], centre: usize, band_hz: f64, c: f64, dy: f64) -> f64 {
    let mag: Vec<f64> = kernel.iter().map(|v| v.norm()).collect();
    islr_cell_db(&mag, centre, c / (2.0 * band_hz.max(1.0)) / dy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    fn image(rows: usize, cols: usize, data: Vec<f64>) -> Image {
        Image {
            window: Window {
                x_m: [-0.2, 0.2],
                y_m: [0.275, 0.525],
                cols,
                rows,
            },
            data,
        }
    }

    /// A block of 8 x 5 pixels (2.5 mm apart) at rows 20-24, columns 70-77, on a background
    /// under the level: 2 cm by 1.25 cm between pixel edges, where its pixels lie.
    #[test]
    fn a_block_is_outlined_from_pixel_edge_to_pixel_edge() {
        let (rows, cols) = (101, 161);
        let mut d = vec![0.1; rows * cols];
        for r in 20..25 {
            for c in 70..78 {
                d[r * cols + c] = if (r, c) == (22, 73) { 2.0 } else { 0.8 };
            }
        }
        let o = outline(&image(rows, cols, d.clone()), OUTLINE).unwrap();
        assert_eq!(o.pixels, 40);
        assert!((o.width_m() - 0.020).abs() < 1e-12, "{}", o.width_m());
        assert!((o.depth_m() - 0.0125).abs() < 1e-12, "{}", o.depth_m());
        assert!((o.x_m[0] - (-0.2 + 69.5 * 0.0025)).abs() < 1e-12);
        assert!((o.y_m[0] - (0.275 + 19.5 * 0.0025)).abs() < 1e-12);
        // Read at half the peak, or at the peak itself (the level is inclusive), only the bright
        // pixel is left: one pixel's extent, centred on it.
        for level in [0.5, 1.0] {
            let one = outline(&image(rows, cols, d.clone()), level).unwrap();
            assert_eq!(one.pixels, 1, "{level}");
            assert!((one.width_m() - 0.0025).abs() < 1e-12);
            assert!((one.x_m[0] + one.x_m[1] - 2.0 * (-0.2 + 73.0 * 0.0025)).abs() < 1e-12);
        }
    }

    /// Silence, bad levels, a wrong length and values that are not finite give no outline or
    /// are left out of it; nothing panics.
    #[test]
    fn nothing_to_outline_is_none_and_non_finite_values_are_not_object() {
        assert_eq!(outline(&image(4, 5, vec![0.0; 20]), OUTLINE), None);
        assert_eq!(outline(&image(4, 5, vec![f64::NAN; 20]), OUTLINE), None);
        assert_eq!(outline(&image(4, 5, vec![1.0; 19]), OUTLINE), None);
        assert_eq!(outline(&image(1, 20, vec![1.0; 20]), OUTLINE), None);
        for bad in [0.0, -0.3, 1.5, f64::NAN] {
            assert_eq!(outline(&image(4, 5, vec![1.0; 20]), bad), None, "{bad}");
        }
        let mut d = vec![0.0; 20];
        d[7] = 1.0;
        d[0] = f64::INFINITY;
        d[19] = f64::NAN;
        let o = outline(&image(4, 5, d), OUTLINE).unwrap();
        assert_eq!(o.pixels, 1);
        assert!((o.width_m() - 0.1).abs() < 1e-12, "{}", o.width_m());
    }
}
