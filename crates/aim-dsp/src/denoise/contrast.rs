//! Edges placed by local contrast (issue 25, bar 3: true size; docs/focus.md section 6).
//!
//! Why: the image's outline is read at 0.3 of its global peak, but an incoherently blurred
//! plateau of intensity I0 crosses half of I0 (1/sqrt(2) of its magnitude) at its true edge,
//! whatever I0 is (a symmetric point response puts half its energy each side of a straight
//! edge). Where the object is bright near its edge, the 0.3 crossing moves out onto the blur's
//! tail; where it is dim, in. The outline's bounding box takes the largest of those bulges, so
//! residual brightness variation along the edge (a few cells wide after a one-cell despeckler)
//! sets the extents. Here each edge is placed at `level` of the LOCAL interior magnitude
//! instead: the interior is the 0.3 outline eroded by the blur's reach (pixels no edge's blur
//! touches), its level near a pixel the mean over a window of a few cells, and within the band
//! of the reach either side of the outline a pixel is object where its magnitude is at least
//! `level` of that. The image is then rendered so that its 0.3 outline is that boundary: object
//! pixels lifted to at least 0.3 of the peak, the rest capped under it, the boundary's own
//! pixels at 0.3 of the peak times their contrast over `level` (so the crossing lies between
//! pixels where the contrast crosses `level`, not at a pixel's edge). Nothing outside the band
//! changes, the peak stays the peak, and nothing outside the object is brightened to the outline.
use super::finite_peak;
use super::lee::{boxsum, summed};
use super::morph::{ellipse, rank};
use crate::metrics::OUTLINE;
use alloc::vec;
use alloc::vec::Vec;

/// Places the edges of `f` (magnitudes, rows x cols) at `level` of the local interior level, as
/// the module says: `reach` the band's half-width (and the interior's erosion) and `window` the
/// interior mean's half-size, both in pixels (rows, cols); pixels where `keep` is set (the
/// point guard's) keep their value (an empty `keep` keeps none).
pub fn place_edges(
    f: &[f64],
    rows: usize,
    cols: usize,
    reach: (f64, f64),
    window: (f64, f64),
    level: f64,
    keep: &[bool],
) -> Vec<f64> {
    let n = rows * cols;
    let peak = finite_peak(f);
    if n == 0 || f.len() != n || !(peak > 0.0) || !(level > 0.0) {
        return f.to_vec();
    }
    // The level the image is read at, which the rendering places at the located boundary.
    let cut = OUTLINE * peak;
    let outline: Vec<f64> = f
        .iter()
        .map(|&v| if v >= cut { 1.0 } else { 0.0 })
        .collect();
    let se = ellipse(reach);
    let interior = rank(&outline, rows, cols, &se, true);
    let near = rank(&outline, rows, cols, &se, false);
    // The interior's mean magnitude over each pixel's window (summed-area tables).
    let fi: Vec<f64> = f
        .iter()
        .zip(&interior)
        .map(|(&v, &i)| if i > 0.5 && v.is_finite() { v } else { 0.0 })
        .collect();
    let (sf, si) = (summed(&fi, rows, cols), summed(&interior, rows, cols));
    let (wr, wc) = (
        crate::m::ceil(window.0.max(0.0)) as usize,
        crate::m::ceil(window.1.max(0.0)) as usize,
    );
    // Each band pixel's contrast, f / local interior level (None: outside the band, or no
    // interior within its window, or not finite).
    let mut contrast: Vec<Option<f64>> = vec![None; n];
    for r in 0..rows {
        let (r0, r1) = (r.saturating_sub(wr), (r + wr + 1).min(rows));
        for c in 0..cols {
            let i = r * cols + c;
            if !(near[i] > 0.5) || interior[i] > 0.5 || !f[i].is_finite() {
                continue;
            }
            let (c0, c1) = (c.saturating_sub(wc), (c + wc + 1).min(cols));
            let count = boxsum(&si, cols, r0, r1, c0, c1);
            if count < 0.5 {
                continue;
            }
            let local = boxsum(&sf, cols, r0, r1, c0, c1) / count;
            if local > 0.0 {
                contrast[i] = Some(f[i] / local);
            }
        }
    }
    let inside: Vec<bool> = (0..n)
        .map(|i| match contrast[i] {
            Some(g) => g >= level,
            None => outline[i] > 0.5,
        })
        .collect();
    let mut out = f.to_vec();
    for r in 0..rows {
        for c in 0..cols {
            let i = r * cols + c;
            let Some(g) = contrast[i] else { continue };
            // The point guard's pixels, and the peak itself (a bright rim facing the device: the
            // outline is read against it, so lowering it would move every edge again).
            if keep.get(i).copied().unwrap_or(false) || f[i] >= peak {
                continue;
            }
            // The value whose 0.3 crossing is the contrast's crossing of `level`.
            let t = (cut * g / level).min(peak);
            let boundary = (r > 0 && inside[i - cols] != inside[i])
                || (r + 1 < rows && inside[i + cols] != inside[i])
                || (c > 0 && inside[i - 1] != inside[i])
                || (c + 1 < cols && inside[i + 1] != inside[i]);
            out[i] = if boundary {
                t
            } else if inside[i] {
                f[i].max(t)
            } else {
                f[i].min(t)
            };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An object of magnitude `obj(r, c)` (0 outside it), blurred incoherently: its intensity
    /// convolved with a Gaussian point response of `sigma` pixels, then the magnitude.
    fn blurred(
        rows: usize,
        cols: usize,
        sigma: f64,
        obj: impl Fn(usize, usize) -> f64,
    ) -> Vec<f64> {
        let int: Vec<f64> = (0..rows * cols)
            .map(|i| {
                let a = obj(i / cols, i % cols);
                a * a
            })
            .collect();
        let h = (3.0 * sigma) as isize + 1;
        let k: Vec<f64> = (-h..=h)
            .map(|d| crate::m::exp(-(d * d) as f64 / (2.0 * sigma * sigma)))
            .collect();
        let s: f64 = k.iter().sum();
        let k: Vec<f64> = k.iter().map(|v| v / s).collect();
        let mut out = vec![0.0; rows * cols];
        super::super::convolve_separable(&int, rows, cols, &k, &k, &mut out);
        out.iter().map(|&v| crate::m::sqrt(v)).collect()
    }

    /// The 0.3 outline's row and column extents (the metric's bounding box), in whole pixels.
    fn extents(f: &[f64], rows: usize, cols: usize) -> (usize, usize) {
        let p = finite_peak(f);
        let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
        for r in 0..rows {
            for c in 0..cols {
                if f[r * cols + c] >= OUTLINE * p {
                    r0 = r0.min(r);
                    r1 = r1.max(r);
                    c0 = c0.min(c);
                    c1 = c1.max(c);
                }
            }
        }
        (r1 + 1 - r0, c1 + 1 - c0)
    }

    const K: f64 = core::f64::consts::FRAC_1_SQRT_2;

    fn run(f: &[f64], rows: usize, cols: usize, sigma: f64) -> Vec<f64> {
        let reach = (2.5 * sigma, 2.5 * sigma);
        let window = (5.0 * sigma, 5.0 * sigma);
        place_edges(f, rows, cols, reach, window, K, &[])
    }

    /// A blurred rectangle (a ramp of brightness across it, 1 to 0.6, so the global 0.3
    /// outline is too wide at its bright end): its outline comes back at its true size within a
    /// pixel, where the 0.3 outline of the blurred image is off by more.
    #[test]
    fn rectangle_at_true_size() {
        let (rows, cols, sigma) = (60, 80, 2.5);
        let (r0, r1, c0, c1) = (15, 45, 20, 60); // 30 x 40 pixels
        let f = blurred(rows, cols, sigma, |r, c| {
            if (r0..r1).contains(&r) && (c0..c1).contains(&c) {
                1.0 - 0.4 * (c - c0) as f64 / (c1 - c0) as f64
            } else {
                0.0
            }
        });
        let (h0, w0) = extents(&f, rows, cols);
        let (h, w) = extents(&run(&f, rows, cols, sigma), rows, cols);
        assert!(
            (h as isize - 30).abs() <= 1,
            "height {h} (0.3 outline {h0})"
        );
        assert!((w as isize - 40).abs() <= 1, "width {w} (0.3 outline {w0})");
        assert!(
            h0 as isize - 30 >= 3,
            "the 0.3 outline was already right: {h0}"
        );
    }

    /// A blurred disc keeps its diameter within a pixel each way.
    #[test]
    fn disc_at_true_size() {
        let (rows, cols, sigma, rad) = (70, 70, 2.5, 20.0);
        let f = blurred(rows, cols, sigma, |r, c| {
            let (y, x) = (r as f64 - 34.5, c as f64 - 34.5);
            if y * y + x * x <= rad * rad {
                1.0
            } else {
                0.0
            }
        });
        let (h, w) = extents(&run(&f, rows, cols, sigma), rows, cols);
        assert!(
            (h as isize - 40).abs() <= 1 && (w as isize - 40).abs() <= 1,
            "{h} x {w}"
        );
    }

    /// A hollow rectangle keeps its hole: the middle stays under the outline.
    #[test]
    fn hollow_rectangle_keeps_its_hole() {
        let (rows, cols, sigma) = (70, 90, 2.0);
        let f = blurred(rows, cols, sigma, |r, c| {
            let outer = (10..60).contains(&r) && (10..80).contains(&c);
            let hole = (25..45).contains(&r) && (30..60).contains(&c);
            if outer && !hole {
                1.0
            } else {
                0.0
            }
        });
        let out = run(&f, rows, cols, sigma);
        let p = finite_peak(&out);
        assert!(out[35 * cols + 45] < OUTLINE * p, "the hole filled");
        // The hole's width at its middle row: 30 pixels within one.
        let row = &out[35 * cols..36 * cols];
        let open = (10..80).filter(|&c| row[c] < OUTLINE * p).count();
        assert!((open as isize - 30).abs() <= 1, "hole {open} wide");
        let (h, w) = extents(&out, rows, cols);
        assert!(
            (h as isize - 50).abs() <= 1 && (w as isize - 70).abs() <= 1,
            "{h} x {w}"
        );
    }

    /// A kept point is left as it is, and the peak stays the peak.
    #[test]
    fn kept_point_and_peak_unchanged() {
        let (rows, cols, sigma) = (40, 40, 2.0);
        let f = blurred(rows, cols, sigma, |r, c| {
            if r == 20 && c == 20 {
                1.0
            } else {
                0.0
            }
        });
        let keep: Vec<bool> = (0..rows * cols)
            .map(|i| (i / cols).abs_diff(20) <= 6 && (i % cols).abs_diff(20) <= 6)
            .collect();
        let out = place_edges(&f, rows, cols, (5.0, 5.0), (10.0, 10.0), K, &keep);
        for (i, (&o, &v)) in out.iter().zip(&f).enumerate() {
            if keep[i] {
                assert_eq!(o, v);
            }
        }
        assert_eq!(finite_peak(&out), finite_peak(&f));
    }

    /// The peak stays the peak with no point guard: a bright rim on the object's near edge (the
    /// brightest pixels sit in the band, where edges are placed again) keeps its value.
    #[test]
    fn a_bright_rim_keeps_the_peak() {
        // Barely blurred, so the rim's row is itself the located boundary.
        let (rows, cols, sigma) = (60, 80, 0.3);
        let f = blurred(rows, cols, sigma, |r, c| {
            if (15..45).contains(&r) && (20..60).contains(&c) {
                if r < 16 {
                    1.0
                } else {
                    0.5
                }
            } else {
                0.0
            }
        });
        let out = place_edges(&f, rows, cols, (2.0, 2.0), (4.0, 4.0), K, &[]);
        let (p, q) = (finite_peak(&f), finite_peak(&out));
        assert_eq!(p, q, "peak {p} -> {q}");
    }

    /// Nothing far from the outline changes and no background is lifted to it: a faint blob
    /// under the outline, away from the object, stays as it was.
    #[test]
    fn background_untouched() {
        let (rows, cols, sigma) = (60, 80, 2.0);
        let f = blurred(rows, cols, sigma, |r, c| {
            if (10..30).contains(&r) && (10..30).contains(&c) {
                1.0
            } else if (45..50).contains(&r) && (60..65).contains(&c) {
                0.25
            } else {
                0.0
            }
        });
        let out = run(&f, rows, cols, sigma);
        for r in 40..rows {
            for c in 50..cols {
                assert_eq!(out[r * cols + c], f[r * cols + c]);
            }
        }
        // Degenerate input passes through.
        assert!(place_edges(&[], 0, 0, (1.0, 1.0), (1.0, 1.0), K, &[]).is_empty());
        assert_eq!(
            place_edges(&[0.0; 4], 2, 2, (1.0, 1.0), (1.0, 1.0), K, &[]),
            vec![0.0; 4]
        );
    }
}
