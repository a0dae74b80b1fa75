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
/// are left out (the grid's edge is no object: the window's own edge does not erode it). An `se`
/// made of whole rows centred on the pixel (an ellipse, a rectangle) takes [`rank_by_rows`];
/// any other, the definition ([`rank_naive`]).
pub(super) fn rank(
    f: &[f64],
    rows: usize,
    cols: usize,
    se: &[(isize, isize)],
    erode: bool,
) -> Vec<f64> {
    if rows * cols == 0 || f.len() != rows * cols {
        return f.to_vec();
    }
    match centred_rows(se) {
        Some(spans) => rank_by_rows(f, rows, cols, &spans, erode),
        None => rank_naive(f, rows, cols, se, erode),
    }
}

/// The value min (`erode`) or max leaves unchanged: where no offset stays on the grid.
fn neutral(erode: bool) -> f64 {
    if erode {
        f64::INFINITY
    } else {
        f64::NEG_INFINITY
    }
}

/// The rank filter by its definition: each pixel's min or max over the offsets that stay on the
/// grid (infinite where none does).
fn rank_naive(f: &[f64], rows: usize, cols: usize, se: &[(isize, isize)], erode: bool) -> Vec<f64> {
    let mut out = vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let mut acc = neutral(erode);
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

/// `se` as rows (dr, w), each the whole span dc = -w..=w, when it is made of such rows.
fn centred_rows(se: &[(isize, isize)]) -> Option<Vec<(isize, usize)>> {
    let mut spans: Vec<(isize, usize)> = Vec::new();
    for &(dr, _) in se {
        if !spans.iter().any(|s| s.0 == dr) {
            let w = se
                .iter()
                .filter(|o| o.0 == dr)
                .map(|o| o.1.unsigned_abs())
                .max()?;
            spans.push((dr, w));
        }
    }
    let whole = spans.iter().all(|&(dr, w)| {
        let row: Vec<isize> = se.iter().filter(|o| o.0 == dr).map(|o| o.1).collect();
        row.len() == 2 * w + 1 && (-(w as isize)..=w as isize).all(|dc| row.contains(&dc))
    });
    whole.then_some(spans)
}

/// The rank filter of an `se` of centred rows, separably: each row's running min (max) over
/// -w..=w grown one pixel each side at a time (w steps of two comparisons, not 2w + 1 look-ups
/// per pixel), then the rows of `se` combined. Min and max are exact whatever their order, so
/// the result equals [`rank_naive`]'s (the default morph ran 3.5 ms of a 17 ms chain that way).
fn rank_by_rows(
    f: &[f64],
    rows: usize,
    cols: usize,
    spans: &[(isize, usize)],
    erode: bool,
) -> Vec<f64> {
    let op = |a: f64, b: f64| if erode { a.min(b) } else { a.max(b) };
    let widest = spans.iter().map(|s| s.1).max().unwrap_or(0);
    // grown[w]: each pixel's min (max) over its row's columns c - w ..= c + w on the grid.
    let mut grown = vec![f.to_vec()];
    for w in 0..widest {
        let prev = &grown[w];
        let mut next = prev.clone();
        for (src, dst) in prev.chunks_exact(cols).zip(next.chunks_exact_mut(cols)) {
            for ((d, &l), &r) in dst[1..].iter_mut().zip(&src[..cols - 1]).zip(&src[1..]) {
                *d = op(l, r);
            }
            for (d, &r) in dst[..cols - 1].iter_mut().zip(&src[1..]) {
                *d = op(*d, r);
            }
        }
        grown.push(next);
    }
    let mut out = vec![neutral(erode); rows * cols];
    for &(dr, w) in spans {
        let src = &grown[w];
        for (r, dst) in out.chunks_exact_mut(cols).enumerate() {
            let rr = r as isize + dr;
            if rr < 0 || rr >= rows as isize {
                continue;
            }
            let row = &src[rr as usize * cols..(rr as usize + 1) * cols];
            for (d, &v) in dst.iter_mut().zip(row) {
                *d = op(*d, v);
            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The row-wise rank filter equals the definition, bit for bit, on any grid an ellipse
        /// or rectangle fits or overhangs, with NaNs and infinities among the values.
        #[test]
        fn rank_by_rows_equals_the_definition(
            rows in 1usize..12,
            cols in 1usize..14,
            radii in (0.0f64..4.5, 0.0f64..4.5),
            square in any::<bool>(),
            erode in any::<bool>(),
            vals in proptest::collection::vec(
                prop_oneof![8 => -2.0f64..2.0, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY)],
                168,
            ),
        ) {
            let f = &vals[..rows * cols];
            let se = if square {
                let (hr, hc) = (radii.0 as isize, radii.1 as isize);
                (-hr..=hr).flat_map(|a| (-hc..=hc).map(move |b| (a, b))).collect()
            } else {
                ellipse(radii)
            };
            let spans = centred_rows(&se).expect("centred rows");
            let fast = rank_by_rows(f, rows, cols, &spans, erode);
            let slow = rank_naive(f, rows, cols, &se, erode);
            prop_assert_eq!(fast.len(), slow.len());
            for (a, b) in fast.iter().zip(&slow) {
                prop_assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{a} vs {b}");
            }
        }
    }

    /// An element that is not whole centred rows takes the definition.
    #[test]
    fn other_elements_take_the_definition() {
        assert!(centred_rows(&[(0, 0), (0, 1)]).is_none());
        assert!(centred_rows(&[(0, -1), (0, 1)]).is_none());
        assert!(centred_rows(&[(-1, 0), (0, -1), (0, 0), (0, 1), (1, 0)]).is_some());
        let (rows, cols) = (5, 6);
        let f: Vec<f64> = (0..rows * cols).map(|i| ((i * 7) % 11) as f64).collect();
        let se = [(0, 0), (1, 2)];
        assert_eq!(
            rank(&f, rows, cols, &se, true),
            rank_naive(&f, rows, cols, &se, true)
        );
        assert!(rank(&[], 0, 3, &se, true).is_empty());
    }
}
