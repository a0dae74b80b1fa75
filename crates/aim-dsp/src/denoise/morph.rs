//! Grey-scale morphology for the outline's raggedness (issue 25, bar 3; docs/focus.md section 6).
//!
//! Why: after `sva`'s despeckling a rectangle's 0.3 outline lies, column by column, within 0.1
//! to 0.25 cm of the true edge (median), but the extents are the outline's bounding box, so they
//! are set by its largest excursion along the edge: +0.9 to +1.25 cm on seeds 1 to 3 (residual
//! speckle at the edge; no stray lobe: `aim-lab --bin size_diag`). An opening (erosion, then
//! dilation, by a flat structuring element B) removes every bright bump narrower than B at every
//! grey level and leaves a straight edge where it is (the opening of a half-plane by a convex B
//! is the half-plane); the closing after it fills the dark dents narrower than B. The pair is
//! the classic morphological speckle filter (Safa and Flouzat 1989). Its cost: a convex corner
//! of angle theta is cut by r (1 / sin(theta / 2) - 1) for a disc of radius r.
use crate::m;
use alloc::vec;
use alloc::vec::Vec;

/// The offsets (dr, dc) of an elliptical flat structuring element with semi-axes `radii` (rows,
/// cols) in pixels (at least the centre).
pub fn ellipse(radii: (f64, f64)) -> Vec<(isize, isize)> {
    let (ar, ac) = (radii.0.max(0.0), radii.1.max(0.0));
    let (hr, hc) = (m::floor(ar) as isize, m::floor(ac) as isize);
    let mut out = Vec::new();
    for dr in -hr..=hr {
        for dc in -hc..=hc {
            let u = if ar > 0.0 { dr as f64 / ar } else { 0.0 };
            let v = if ac > 0.0 { dc as f64 / ac } else { 0.0 };
            if u * u + v * v <= 1.0 + 1e-9 {
                out.push((dr, dc));
            }
        }
    }
    out
}

/// Min (`erode`) or max over `se` around each pixel of `f` (rows x cols); neighbours off the grid
/// are left out (the grid's edge is no object: the window's own edge does not erode it).
fn rank(f: &[f64], rows: usize, cols: usize, se: &[(isize, isize)], erode: bool) -> Vec<f64> {
    let mut out = vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let mut acc = if erode {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            };
            for &(dr, dc) in se {
                let (rr, cc) = (r as isize + dr, c as isize + dc);
                if rr < 0 || cc < 0 || rr >= rows as isize || cc >= cols as isize {
                    continue;
                }
                let v = f[rr as usize * cols + cc as usize];
                acc = if erode { acc.min(v) } else { acc.max(v) };
            }
            out[r * cols + c] = acc;
        }
    }
    out
}

/// The grey-scale opening of `f` by `se` (erosion by `se`, then dilation by its reflection).
pub fn opening(f: &[f64], rows: usize, cols: usize, se: &[(isize, isize)]) -> Vec<f64> {
    let refl: Vec<(isize, isize)> = se.iter().map(|&(a, b)| (-a, -b)).collect();
    rank(&rank(f, rows, cols, se, true), rows, cols, &refl, false)
}

/// The grey-scale closing of `f` by `se` (dilation, then erosion by the reflection).
pub fn closing(f: &[f64], rows: usize, cols: usize, se: &[(isize, isize)]) -> Vec<f64> {
    let refl: Vec<(isize, isize)> = se.iter().map(|&(a, b)| (-a, -b)).collect();
    rank(&rank(f, rows, cols, se, false), rows, cols, &refl, true)
}

/// Opening then closing of `f` by an ellipse of `radii` pixels: bumps, then dents, narrower
/// than it removed.
pub fn open_close(f: &[f64], rows: usize, cols: usize, radii: (f64, f64)) -> Vec<f64> {
    if rows * cols == 0 || f.len() != rows * cols {
        return f.to_vec();
    }
    let se = ellipse(radii);
    closing(&opening(f, rows, cols, &se), rows, cols, &se)
}
