//! The blur's skirt outside a located outline (issue 25, bar 1: a quiet background).
//!
//! Why: once `contrast` and `sides` have put the 0.3 outline at the object's edge, what lies just
//! outside it under that level is the edge's own blur (an incoherently blurred plateau still holds
//! 0.3 to 0.7 of its level a fraction of a cell past its edge), and it lit the ring around every
//! object that made most of the background share on clean scenes. Within one resolution cell of
//! the outline nothing can be told from that blur (the Rayleigh criterion: two reflectors closer
//! than a cell are one), so those pixels are set to zero; beyond the cell the image is untouched,
//! so a separate reflector more than a cell away stays as formed. The outline itself, its 8
//! neighbours (they place the 0.3 contour between pixels), gaps in it smaller than the reach's
//! ellipse (the object's own speckle dips), the point guard's pixels and non-finite pixels never
//! change.
use super::finite_peak;
use super::morph::{ellipse, rank};
use super::sides::components;
use crate::metrics::OUTLINE;
use alloc::vec;
use alloc::vec::Vec;

/// Zeroes the pixels of `f` (magnitudes, rows x cols) under [`OUTLINE`] of its peak that lie
/// within the ellipse of `radii` pixels (rows, cols) of a pixel at or over it, as the module
/// says, except where `keep` is set (an empty `keep` keeps none); returns how many it zeroed.
/// Radii under one pixel along both axes reach nothing and change nothing.
pub fn clear_skirt(
    f: &mut [f64],
    rows: usize,
    cols: usize,
    radii: (f64, f64),
    keep: &[bool],
) -> usize {
    let n = rows.saturating_mul(cols);
    let peak = finite_peak(f);
    if n == 0 || f.len() != n || !(peak > 0.0) || !(radii.0 >= 1.0 || radii.1 >= 1.0) {
        return 0;
    }
    let cut = OUTLINE * peak;
    let outline: Vec<f64> = f
        .iter()
        .map(|&v| if v.is_finite() && v >= cut { 1.0 } else { 0.0 })
        .collect();
    let near = rank(&outline, rows, cols, &ellipse(radii), false);
    // Gaps under the outline smaller than the reach's ellipse are dips of the object's own
    // speckle, not background beside an edge: left as they are.
    let under: Vec<bool> = outline.iter().map(|&o| o < 0.5).collect();
    let (label, _) = components(&under, rows, cols);
    let mut area = vec![0usize; label.iter().copied().max().unwrap_or(0) + 1];
    for &l in &label {
        area[l] += 1;
    }
    let least = core::f64::consts::PI * radii.0.max(0.5) * radii.1.max(0.5);
    // The outline's 8 neighbours keep their values: the 0.3 contour runs between an outline
    // pixel and its neighbour, at a place the neighbour's value sets (as a bilinear reading of
    // the image finds it: the scores', a viewer's); zeroed, every edge would read up to half a
    // pixel tighter.
    let edge = rank(&outline, rows, cols, &ellipse((1.5, 1.5)), false);
    let mut cleared = 0;
    for (i, (v, &r)) in f.iter_mut().zip(&near).enumerate() {
        let clearable = (area[label[i]] as f64) >= least && edge[i] < 0.5 && v.is_finite();
        if r > 0.5 && clearable && *v < cut && *v != 0.0 && !keep.get(i).copied().unwrap_or(false) {
            *v = 0.0;
            cleared += 1;
        }
    }
    cleared
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 9 x 9 plateau at 1 in a 41 x 41 grid (rows and cols 16 to 24), its blur's tail 0.25 on
    /// the two pixels outside each edge, and a separate reflector at 0.2 eight pixels clear of
    /// that tail (11 from the plateau).
    fn scene() -> (Vec<f64>, usize, usize) {
        let inside = |v: usize| (16..25).contains(&v);
        let (mut f, rows, cols) = square(|r, c| if inside(r) && inside(c) { 1.0 } else { 0.25 });
        f[20 * cols + 35] = 0.2;
        (f, rows, cols)
    }

    /// A 41 x 41 grid at 0.01 whose 13 x 13 square of rows and cols 14 to 26 holds `value(r, c)`.
    fn square(value: impl Fn(usize, usize) -> f64) -> (Vec<f64>, usize, usize) {
        let (rows, cols) = (41, 41);
        let mut f = vec![0.01; rows * cols];
        for r in 14..27 {
            for c in 14..27 {
                f[r * cols + c] = value(r, c);
            }
        }
        (f, rows, cols)
    }

    /// How far (Chebyshev, pixels) (r, c) lies outside the plateau.
    fn off(r: usize, c: usize) -> usize {
        let d = |v: usize| 16usize.saturating_sub(v).max(v.saturating_sub(24));
        d(r).max(d(c))
    }

    #[test]
    fn the_skirt_goes_its_edge_ring_and_a_reflector_past_the_reach_stay() {
        let (mut f, rows, cols) = scene();
        let before = f.clone();
        let n = clear_skirt(&mut f, rows, cols, (3.0, 3.0), &[]);
        for r in 0..rows {
            for c in 0..cols {
                let (i, d) = (r * cols + c, off(r, c));
                match d {
                    0 => assert_eq!(f[i], 1.0, "the outline changed at {r},{c}"),
                    1 => assert_eq!(f[i], before[i], "the edge's ring moved at {r},{c}"),
                    2 => assert_eq!(f[i], 0.0, "the skirt kept {r},{c}"),
                    _ => {}
                }
            }
        }
        for r in 0..rows {
            for c in 0..cols {
                if off(r, c) >= 4 && !(r == 20 && c == 35) {
                    assert_eq!(f[r * cols + c], 0.01, "past the reach at {r},{c}");
                }
            }
        }
        assert_eq!(
            f[20 * cols + 35],
            0.2,
            "the reflector 11 px off the plateau was eaten"
        );
        let zeroed = f.iter().zip(&before).filter(|(a, b)| a != b).count();
        assert_eq!(n, zeroed, "the count is the pixels zeroed");
        assert!(zeroed >= 13 * 13 - 11 * 11, "{zeroed}");
    }

    #[test]
    fn the_reach_is_rows_then_cols_and_non_finite_pixels_stay() {
        let (mut f, rows, cols) = scene();
        // Above the plateau, two rows out (past a reach of one row); beside it, two columns out
        // (within four columns).
        let (above, beside) = (14 * cols + 20, 20 * cols + 14);
        f[22 * cols + 26] = f64::NEG_INFINITY;
        f[18 * cols + 26] = f64::INFINITY;
        clear_skirt(&mut f, rows, cols, (1.0, 4.0), &[]);
        assert_eq!(f[above], 0.25, "the rows' reach went past one row");
        assert_eq!(f[beside], 0.0, "the columns' reach stopped short");
        assert_eq!(f[22 * cols + 26], f64::NEG_INFINITY);
        assert_eq!(f[18 * cols + 26], f64::INFINITY);
        // The infinite pixel is no outline: a pixel three columns past it, within its reach but
        // five past the plateau's, stays.
        assert_eq!(f[18 * cols + 29], 0.01, "an infinite pixel grew a skirt");
    }

    #[test]
    fn kept_pixels_small_gaps_a_short_reach_and_empty_input_are_left_alone() {
        let (mut f, rows, cols) = scene();
        let before = f.clone();
        let keep: Vec<bool> = (0..rows * cols).map(|i| i == 14 * cols + 20).collect();
        clear_skirt(&mut f, rows, cols, (3.0, 3.0), &keep);
        assert_eq!(f[14 * cols + 20], 0.25, "the point guard's pixel moved");
        assert_eq!(f[14 * cols + 21], 0.0, "its neighbour in the skirt stayed");
        // A 3 x 3 dip inside a 13 x 13 plateau: under the reach's ellipse (pi 3^2 pixels), so
        // the object's own, and its middle (two pixels from the outline) stays.
        let dip = |v: usize| (19..22).contains(&v);
        let (mut g, rows, cols) = square(|r, c| if dip(r) && dip(c) { 0.2 } else { 1.0 });
        clear_skirt(&mut g, rows, cols, (3.0, 3.0), &[]);
        assert_eq!(g[20 * cols + 20], 0.2, "the dip was cleared");
        let mut h = before.clone();
        assert_eq!(clear_skirt(&mut h, rows, cols, (0.5, 0.5), &[]), 0);
        assert_eq!(h, before);
        let mut z = vec![0.0; 16];
        assert_eq!(clear_skirt(&mut z, 4, 4, (3.0, 3.0), &[]), 0);
        let mut nan = vec![f64::NAN; 16];
        assert_eq!(clear_skirt(&mut nan, 4, 4, (3.0, 3.0), &[]), 0);
        assert_eq!(clear_skirt(&mut [], 0, 0, (3.0, 3.0), &[]), 0);
    }
}
