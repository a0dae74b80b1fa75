//! Point targets, told apart from speckle and edges as SAR despeckling does before it filters
//! (the refined/enhanced Lee's point-target test): a pixel that is the brightest within one
//! resolution cell each side and whose intensity exceeds `ratio` times the mean intensity of the
//! ring between 2 and 3 cells around it is an isolated point; its response, everything inside the
//! ring, is then kept as formed, so the despeckler mixes no window mean into its main lobe and
//! side lobes (widths and ISLR stay those of the single-look image).
//!
//! The ratio comes from the speckle's own law: single-look intensity is exponential, so a
//! speckle pixel exceeds k times its surroundings' mean with probability exp(-k); k = ln(1 / pfa).
//! An object's edge or corner dims its ring by at most 2 to 4 times, which a k of 20 or more
//! leaves at a false-alarm chance of exp(-5) per corner cell or less.
use super::lee::{boxsum, summed};
use alloc::vec;
use alloc::vec::Vec;

/// The guard: which pixels (rows x cols, row-major) lie inside the ring of an isolated point
/// of `mag` (magnitudes), with a resolution cell of `cell` = (rows, cols) pixels.
pub fn point_guard(
    mag: &[f64],
    rows: usize,
    cols: usize,
    cell: (f64, f64),
    ratio: f64,
) -> Vec<bool> {
    let mut keep = vec![false; rows * cols];
    if mag.len() != rows * cols || rows == 0 || cols == 0 {
        return keep;
    }
    let px = |c: f64, k: f64| (crate::m::ceil(c * k) as usize).max(k as usize);
    let (max_r, max_c) = (px(cell.0, 1.0), px(cell.1, 1.0));
    let (in_r, in_c) = (px(cell.0, 2.0), px(cell.1, 2.0));
    let (out_r, out_c) = (px(cell.0, 3.0), px(cell.1, 3.0));
    let int: Vec<f64> = mag
        .iter()
        .map(|v| if v.is_finite() { v * v } else { 0.0 })
        .collect();
    let s = summed(&int, rows, cols);
    let bounds = |r: usize, c: usize, hr: usize, hc: usize| {
        (
            r.saturating_sub(hr),
            (r + hr + 1).min(rows),
            c.saturating_sub(hc),
            (c + hc + 1).min(cols),
        )
    };
    for r in 0..rows {
        for c in 0..cols {
            let i = int[r * cols + c];
            if !(i > 0.0) {
                continue;
            }
            let (a0, a1, b0, b1) = bounds(r, c, out_r, out_c);
            let (i0, i1, j0, j1) = bounds(r, c, in_r, in_c);
            let n = ((a1 - a0) * (b1 - b0) - (i1 - i0) * (j1 - j0)) as f64;
            if n < 1.0 {
                continue;
            }
            let ring =
                (boxsum(&s, cols, a0, a1, b0, b1) - boxsum(&s, cols, i0, i1, j0, j1)).max(0.0) / n;
            if i <= ratio * ring {
                continue;
            }
            let (m0, m1, n0, n1) = bounds(r, c, max_r, max_c);
            let is_max = (m0..m1).all(|y| (n0..n1).all(|x| int[y * cols + x] <= i));
            if !is_max {
                continue;
            }
            for y in i0..i1 {
                keep[y * cols + j0..y * cols + j1].fill(true);
            }
        }
    }
    keep
}
