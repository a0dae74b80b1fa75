//! Straight sides (issue 25, bar 3: true size; docs/focus.md section 6, "Straight sides").
//!
//! Why: after `contrast` the outline still wanders about its true edge in bumps a few cells
//! wide (residual speckle), and its bounding box, the size a user reads, takes the largest bump
//! along each edge: straight edges come out too long by most of a cell. Pointed corners fall
//! short instead (little area, little energy after the blur). Here each long straight side of
//! the 0.3 outline is found (a Hough vote of its boundary pixels, each voting for the directions
//! within 45 degrees of its own outward normal), put at the MEDIAN of its outer boundary (the
//! largest bump no longer sets it), and two sides of one boundary loop (the outside, or one
//! hole) whose lines meet near both runs' ends are carried on to that point (a convex corner's
//! tip, a concave corner's notch). An outline that a conic fits closely (a disc,
//! an ellipse: no straight sides to find) and short runs are left alone; so are the point
//! guard's pixels, the peak and non-finite pixels. The image is rendered so its 0.3 outline is
//! the new one: pixels taken in set just over 0.3 of the peak, pixels left out capped under it.
//! The numpy prototype it was chosen with is `crates/aim-lab/scripts/polygon_proto.py`.
use super::finite_peak;
use crate::metrics::OUTLINE;
use alloc::vec;
use alloc::vec::Vec;

/// The knobs, lengths in range resolution cells (c / 2B); [`super::DenoiseConfig`] holds them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sides {
    /// A side's least length.
    pub min_length: f64,
    /// The vote's inlier half-width about a line.
    pub tolerance: f64,
    /// How far a side may move the outline either way.
    pub reach: f64,
    /// The largest gap inside one side's run of boundary pixels.
    pub gap: f64,
    /// How far past a run's end the corner it meets may lie.
    pub corner: f64,
    /// An outline whose best-fit conic lies within this RMS distance has no sides.
    pub smooth: f64,
}

/// A boundary pixel's normal agrees with a side's within this angle (45 degrees, as cosine).
const AGREE_COS: f64 = core::f64::consts::FRAC_1_SQRT_2;
/// Least boundary pixels per pixel of a run's length (a dotted run is no side).
const DENSITY: f64 = 0.5;
/// How many votes are taken per component (a side, or a run too short to be one, per vote; at
/// most 16, one bit each in `apply_sides`).
const VOTES: usize = 12;
/// The directions voted on: whole degrees.
const DIRECTIONS: usize = 360;
/// The outline is smoothed over this many resolution cells (a Gaussian's sigma) for its normals.
const NORMAL_CELLS: f64 = 0.5;
/// Two sides this close to parallel (|cos| of the angle between normals) meet at no corner.
const PARALLEL_COS: f64 = 0.95;

/// Straightens the 0.3 outline of `f` (magnitudes, rows x cols) as the module says. `cell` is
/// the resolution cell in pixels (rows, cols): the range cell (rows) is the unit of every knob,
/// both set the normals' smoothing; `pitch` the pixel's size along (rows, cols) in any one unit
/// (its ratio makes distances isotropic; pixels more than twice as long one way are left alone);
/// `keep` the pixels left as they are (an empty slice keeps none). Input it cannot work on (see
/// `usable`) comes back unchanged.
pub fn straight_sides(
    f: &[f64],
    rows: usize,
    cols: usize,
    cell: (f64, f64),
    pitch: (f64, f64),
    keep: &[bool],
    knobs: &Sides,
) -> Vec<f64> {
    let Some(n) = rows.checked_mul(cols) else {
        return f.to_vec();
    };
    let (py, px) = pitch;
    if n == 0 || f.len() != n || rows < 2 || cols < 2 {
        return f.to_vec();
    }
    let peak = finite_peak(f);
    if !(peak > 0.0) || !usable(pitch, cell, rows, cols, knobs) {
        return f.to_vec();
    }
    let unit = py.min(px);
    let (sy, sx, range_cell) = (py / unit, px / unit, cell.0 * py / unit);
    let cut = OUTLINE * peak;
    let outline: Vec<bool> = f.iter().map(|&v| v >= cut).collect();
    let sigma = (cell.0 * NORMAL_CELLS, cell.1 * NORMAL_CELLS);
    let lmin = knobs.min_length * range_cell;
    // How far a component's sides can move the outline past its bounding box (`usable` has made
    // every knob finite and non-negative).
    let spread = knobs.reach + knobs.corner;
    let (label, boxes) = components(&outline, rows, cols);
    let mut out_mask = outline.clone();
    for (k, &(r0, r1, c0, c1)) in boxes.iter().enumerate() {
        let (h, w) = ((r1 - r0) as f64 * sy, (c1 - c0) as f64 * sx);
        if h * h + w * w < lmin * lmin {
            continue; // no side that long fits in it
        }
        // The component's own grid: its box, widened by the Gaussian's reach and the sides'.
        let (mr, mc) = (
            gauss_half(sigma.0) + 2 + crate::m::ceil(spread * range_cell / sy) as usize,
            gauss_half(sigma.1) + 2 + crate::m::ceil(spread * range_cell / sx) as usize,
        );
        let g = Geom {
            r0: r0.saturating_sub(mr),
            c0: c0.saturating_sub(mc),
            rows: (r1 + mr + 1).min(rows) - r0.saturating_sub(mr),
            cols: (c1 + mc + 1).min(cols) - c0.saturating_sub(mc),
            full_cols: cols,
            sy,
            sx,
            range_cell,
        };
        let comp: Vec<bool> = (0..g.rows * g.cols)
            .map(|i| label[g.global(i)] == k + 1)
            .collect();
        // The background each pixel faces (the outside or one hole); the component with its
        // holes filled is everything but the outside.
        let faces = facing(&comp, &g);
        let filled: Vec<bool> = faces.iter().map(|&l| l != 0).collect();
        let outer: Vec<(f64, f64)> = boundary(&filled, g.rows, g.cols)
            .iter()
            .map(|&i| g.xy(i))
            .collect();
        let Some(conic) = Conic::fit(&outer) else {
            continue;
        };
        if conic.rms(&outer) < knobs.smooth * range_cell {
            continue;
        }
        let b = boundary(&comp, g.rows, g.cols);
        let nrm = normals(&comp, &g, sigma, &b);
        let mut sides = find_sides(&b, &nrm, &g, &conic, &faces, knobs);
        if sides.is_empty() {
            continue;
        }
        let placed = apply_sides(&comp, &mut sides, &g, &faces, knobs);
        for (i, (&c, &p)) in comp.iter().zip(&placed).enumerate() {
            let j = g.global(i);
            out_mask[j] = (out_mask[j] && !c) || p;
        }
    }
    let mut out = f.to_vec();
    for i in 0..n {
        if outline[i] == out_mask[i] || keep.get(i).copied().unwrap_or(false) {
            continue;
        }
        if !f[i].is_finite() || f[i] >= peak {
            continue;
        }
        out[i] = if out_mask[i] {
            cut * 1.0001
        } else {
            f[i].min(cut * 0.9999)
        };
    }
    out
}

/// Whether the grid and knobs are ones the method works on: positive finite pitch and cell, pixels
/// at most [`MAX_ASPECT`] times longer one way than the other (lengths are counted in the smaller
/// side, so a side along the coarser axis would have too few pixels per unit to be dense), a
/// resolution cell no larger than the grid (no outline to straighten, and a smoothing kernel
/// longer than the image), and finite, non-negative knobs no longer than the grid's diagonal.
fn usable(pitch: (f64, f64), cell: (f64, f64), rows: usize, cols: usize, k: &Sides) -> bool {
    let pos = |v: f64| v > 0.0 && v.is_finite();
    if !(pos(pitch.0) && pos(pitch.1) && pos(cell.0) && pos(cell.1)) {
        return false;
    }
    let aspect = pitch.0.max(pitch.1) / pitch.0.min(pitch.1);
    if !(aspect <= MAX_ASPECT) || cell.0 > rows as f64 || cell.1 > cols as f64 {
        return false;
    }
    // The grid's diagonal in range cells bounds every length knob.
    let (h, w) = (rows as f64 * pitch.0, cols as f64 * pitch.1);
    let diag = crate::m::sqrt(h * h + w * w) / (cell.0 * pitch.0);
    [
        k.min_length,
        k.tolerance,
        k.reach,
        k.gap,
        k.corner,
        k.smooth,
    ]
    .iter()
    .all(|&v| v >= 0.0 && v <= diag.max(1.0))
}

/// Pixels longer than this many times their width are left alone ([`usable`]).
const MAX_ASPECT: f64 = 2.0;

/// A component's part of the grid (rows x cols from (r0, c0) of a grid `full_cols` wide), in
/// isotropic units (the smaller pixel side is 1).
struct Geom {
    r0: usize,
    c0: usize,
    rows: usize,
    cols: usize,
    full_cols: usize,
    sy: f64,
    sx: f64,
    /// A range resolution cell in those units.
    range_cell: f64,
}

impl Geom {
    /// Local pixel `i`'s place in the whole grid, in isotropic units (x along cols, y rows).
    fn xy(&self, i: usize) -> (f64, f64) {
        (
            (self.c0 + i % self.cols) as f64 * self.sx,
            (self.r0 + i / self.cols) as f64 * self.sy,
        )
    }

    /// Local pixel `i`'s index in the whole grid.
    fn global(&self, i: usize) -> usize {
        (self.r0 + i / self.cols) * self.full_cols + self.c0 + i % self.cols
    }
}

/// The outline's outward unit normals at its pixels `at` (indices into `mask`), in `g`'s
/// isotropic units: minus the gradient of the mask smoothed by a Gaussian of `sigma` pixels
/// (None where the gradient vanishes). Only the boundary's normals are read, so the smoothing's
/// second pass runs only where a gradient needs it.
fn normals(mask: &[bool], g: &Geom, sigma: (f64, f64), at: &[usize]) -> Vec<Option<(f64, f64)>> {
    let (rows, cols) = (g.rows, g.cols);
    let s = Smoothed::new(mask, rows, cols, sigma);
    at.iter()
        .map(|&i| {
            let (r, c) = (i / cols, i % cols);
            let gr = grad(r, rows, |k| s.at(k, c));
            let gc = grad(c, cols, |k| s.at(r, k));
            let (nx, ny) = (-gc / g.sx, -gr / g.sy);
            let h = crate::m::sqrt(nx * nx + ny * ny);
            (h > 1e-9).then(|| (nx / h, ny / h))
        })
        .collect()
}

/// The Gaussian's half-width in pixels for `sigma`: out to 4 sigma (scipy's truncation).
fn gauss_half(sigma: f64) -> usize {
    (4.0 * sigma + 0.5) as usize
}

/// A central difference inside, one-sided at the ends (numpy's `gradient`).
fn grad(k: usize, len: usize, v: impl Fn(usize) -> f64) -> f64 {
    if k == 0 {
        v(1) - v(0)
    } else if k + 1 == len {
        v(k) - v(k - 1)
    } else {
        0.5 * (v(k + 1) - v(k - 1))
    }
}

/// A separable Gaussian of `sigma` pixels (rows, cols) of a mask, out to 4 sigma, mirrored at
/// the edges (the edge pixel repeated, as scipy's `reflect`): the pass along each row over the
/// whole grid, the pass along the columns only at the pixels asked for ([`Smoothed::at`]).
struct Smoothed {
    /// The mask smoothed along its rows.
    along_rows: Vec<f64>,
    kr: Vec<f64>,
    rows: usize,
    cols: usize,
}

/// `j` reflected into 0..len (the edge pixel repeated).
fn mirror(j: isize, len: usize) -> usize {
    let p = 2 * len as isize;
    let j = j.rem_euclid(p);
    (if j < len as isize { j } else { p - 1 - j }) as usize
}

impl Smoothed {
    fn new(mask: &[bool], rows: usize, cols: usize, sigma: (f64, f64)) -> Self {
        let kernel = |s: f64| -> Vec<f64> {
            let h = gauss_half(s);
            let k: Vec<f64> = (0..=2 * h)
                .map(|i| {
                    let d = i as f64 - h as f64;
                    crate::m::exp(-0.5 * d * d / (s * s))
                })
                .collect();
            let t: f64 = k.iter().sum();
            k.iter().map(|v| v / t).collect()
        };
        let (kr, kc) = (kernel(sigma.0), kernel(sigma.1));
        let h = kc.len() / 2;
        let mut along_rows = vec![0.0; rows * cols];
        // The dot of the kernel with a window of set pixels only, summed as any window is.
        let full: f64 = kc.iter().map(|b| 1.0 * b).sum();
        // One row at a time, padded by its mirror image, then a plain dot with the kernel where
        // the window holds both set and unset pixels (counted by running sums): a window of
        // unset pixels sums to zero, one of set pixels to `full`.
        let (mut pad, mut ones) = (vec![0.0; cols + 2 * h], vec![0usize; cols + 2 * h + 1]);
        for r in 0..rows {
            for (j, v) in pad.iter_mut().enumerate() {
                let set = mask[r * cols + mirror(j as isize - h as isize, cols)];
                *v = if set { 1.0 } else { 0.0 };
                ones[j + 1] = ones[j] + usize::from(set);
            }
            for j in 0..cols {
                along_rows[r * cols + j] = match ones[j + kc.len()] - ones[j] {
                    0 => 0.0,
                    n if n == kc.len() => full,
                    _ => pad[j..j + kc.len()]
                        .iter()
                        .zip(&kc)
                        .map(|(a, b)| a * b)
                        .sum(),
                };
            }
        }
        Smoothed {
            along_rows,
            kr,
            rows,
            cols,
        }
    }

    /// The smoothed mask at row `r`, column `c`.
    fn at(&self, r: usize, c: usize) -> f64 {
        let h = self.kr.len() / 2;
        (0..self.kr.len())
            .map(|i| {
                let row = mirror(r as isize + i as isize - h as isize, self.rows);
                self.along_rows[row * self.cols + c] * self.kr[i]
            })
            .sum()
    }
}

/// A bounding box: first row, last row, first col, last col.
pub(super) type Bounds = (usize, usize, usize, usize);

/// 4-connected components of `mask`, labelled 1.. in raster order of their first pixel, and
/// each one's bounding box.
pub(super) fn components(mask: &[bool], rows: usize, cols: usize) -> (Vec<usize>, Vec<Bounds>) {
    let mut label = vec![0usize; rows * cols];
    let mut boxes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..rows * cols {
        if !mask[start] || label[start] != 0 {
            continue;
        }
        boxes.push((start / cols, start / cols, start % cols, start % cols));
        let count = boxes.len();
        let b = &mut boxes[count - 1];
        label[start] = count;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (r, c) = (i / cols, i % cols);
            *b = (b.0.min(r), b.1.max(r), b.2.min(c), b.3.max(c));
            for j in neighbours(i, rows, cols).into_iter().flatten() {
                if mask[j] && label[j] == 0 {
                    label[j] = count;
                    stack.push(j);
                }
            }
        }
    }
    (label, boxes)
}

/// The 4 neighbours of pixel `i` inside the grid.
fn neighbours(i: usize, rows: usize, cols: usize) -> [Option<usize>; 4] {
    let (r, c) = (i / cols, i % cols);
    [
        (r > 0).then(|| i - cols),
        (r + 1 < rows).then(|| i + cols),
        (c > 0).then(|| i - 1),
        (c + 1 < cols).then(|| i + 1),
    ]
}

/// Per pixel of the component's grid, the background it belongs to: 0 the outside (every
/// stretch of background 4-connected to the grid's border, which the component can split where
/// it reaches the image's edge), k for the k-th hole, `usize::MAX` the component itself.
fn facing(comp: &[bool], g: &Geom) -> Vec<usize> {
    let (rows, cols) = (g.rows, g.cols);
    let gaps: Vec<bool> = comp.iter().map(|&c| !c).collect();
    let (mut label, boxes) = components(&gaps, rows, cols);
    let mut outside = vec![false; boxes.len() + 1];
    for (i, &l) in label.iter().enumerate() {
        let (r, c) = (i / cols, i % cols);
        if r == 0 || c == 0 || r + 1 == rows || c + 1 == cols {
            outside[l] = true;
        }
    }
    for (l, &c) in label.iter_mut().zip(comp) {
        *l = if c {
            usize::MAX
        } else if outside[*l] {
            0
        } else {
            *l
        };
    }
    label
}

/// The boundary loop a side lies on: the background most of its pixels' 4-neighbours outside
/// the component belong to ([`facing`]).
fn loop_of(near: &[usize], b: &[usize], faces: &[usize], g: &Geom) -> usize {
    let mut seen: Vec<(usize, usize)> = Vec::new();
    for &i in near {
        for j in neighbours(b[i], g.rows, g.cols).into_iter().flatten() {
            let f = faces[j];
            if f == usize::MAX {
                continue;
            }
            match seen.iter_mut().find(|v| v.0 == f) {
                Some(v) => v.1 += 1,
                None => seen.push((f, 1)),
            }
        }
    }
    seen.iter().max_by_key(|v| v.1).map_or(0, |v| v.0)
}

/// The mask's boundary pixels: set, with a 4-neighbour unset or off the grid.
fn boundary(mask: &[bool], rows: usize, cols: usize) -> Vec<usize> {
    (0..rows * cols)
        .filter(|&i| {
            mask[i]
                && neighbours(i, rows, cols)
                    .iter()
                    .any(|j| j.is_none_or(|j| !mask[j]))
        })
        .collect()
}

/// A least-squares conic through a boundary, in coordinates centred on its mean and scaled by
/// its larger spread (the fit is then well conditioned).
struct Conic {
    q: [f64; 6],
    mx: f64,
    my: f64,
    sc: f64,
}

impl Conic {
    /// The conic through the points (None for fewer than 6).
    fn fit(pts: &[(f64, f64)]) -> Option<Self> {
        if pts.len() < 6 {
            return None;
        }
        let len = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / len,
            pts.iter().map(|p| p.1).sum::<f64>() / len,
        );
        let sd = |f: &dyn Fn(&(f64, f64)) -> f64, m: f64| {
            crate::m::sqrt(pts.iter().map(|p| (f(p) - m) * (f(p) - m)).sum::<f64>() / len)
        };
        let sc = sd(&|p| p.0, mx).max(sd(&|p| p.1, my)).max(1.0);
        let mut c = Conic {
            q: [0.0; 6],
            mx,
            my,
            sc,
        };
        let mut a = [[0.0; 6]; 6];
        for p in pts {
            let d = c.row(*p);
            for i in 0..6 {
                for j in 0..6 {
                    a[i][j] += d[i] * d[j];
                }
            }
        }
        c.q = smallest_eigenvector(a);
        Some(c)
    }

    fn row(&self, p: (f64, f64)) -> [f64; 6] {
        let (u, v) = ((p.0 - self.mx) / self.sc, (p.1 - self.my) / self.sc);
        [u * u, u * v, v * v, u, v, 1.0]
    }

    /// The Sampson distance of `p` to the conic (its value over its gradient's length).
    fn distance(&self, p: (f64, f64)) -> f64 {
        let (d, q) = (self.row(p), &self.q);
        let val: f64 = d.iter().zip(q).map(|(x, y)| x * y).sum();
        let (u, v) = (d[3], d[4]);
        let gx = 2.0 * q[0] * u + q[1] * v + q[3];
        let gy = q[1] * u + 2.0 * q[2] * v + q[4];
        crate::m::fabs(val) / crate::m::sqrt(gx * gx + gy * gy).max(1e-12) * self.sc
    }

    /// The RMS distance of the points to it.
    fn rms(&self, pts: &[(f64, f64)]) -> f64 {
        let ss: f64 = pts
            .iter()
            .map(|&p| {
                let d = self.distance(p);
                d * d
            })
            .sum();
        crate::m::sqrt(ss / pts.len().max(1) as f64)
    }
}

/// The unit eigenvector of the symmetric `a`'s least eigenvalue (cyclic Jacobi rotations).
fn smallest_eigenvector(mut a: [[f64; 6]; 6]) -> [f64; 6] {
    let mut v = [[0.0; 6]; 6];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..100 {
        let off: f64 = (0..6)
            .flat_map(|i| (0..6).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let diag: f64 = (0..6).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..5 {
            for q in p + 1..6 {
                if a[p][q] == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let sign = if theta < 0.0 { -1.0 } else { 1.0 };
                let t = sign / (crate::m::fabs(theta) + crate::m::sqrt(theta * theta + 1.0));
                let c = 1.0 / crate::m::sqrt(t * t + 1.0);
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (ap, aq) = (a[p], a[q]);
                for (k, (x, y)) in ap.iter().zip(&aq).enumerate() {
                    a[p][k] = c * x - s * y;
                    a[q][k] = s * x + c * y;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let k = (0..6)
        .min_by(|&i, &j| a[i][i].total_cmp(&a[j][j]))
        .unwrap_or(0);
    core::array::from_fn(|i| v[i][k])
}

/// One straight side: the line n . p = rho (n the outward unit normal, t along it), the run
/// [s0, s1] along t its boundary covers, [e0, e1] that run carried on to its corners, and the
/// sides it meets at a corner (whether convex), and the boundary loop it lies on.
struct Side {
    n: (f64, f64),
    t: (f64, f64),
    rho: f64,
    s0: f64,
    s1: f64,
    e0: f64,
    e1: f64,
    corners: Vec<(usize, bool)>,
    /// The background its pixels face: 0 the outside, else one hole's label.
    loop_id: usize,
}

fn dot(a: (f64, f64), b: (f64, f64)) -> f64 {
    a.0 * b.0 + a.1 * b.1
}

/// The component's straight sides, one Hough vote at a time (at most [`VOTES`]).
fn find_sides(
    b: &[usize],
    nrm: &[Option<(f64, f64)>],
    g: &Geom,
    conic: &Conic,
    faces: &[usize],
    k: &Sides,
) -> Vec<Side> {
    if b.len() < 8 {
        return Vec::new();
    }
    let p: Vec<(f64, f64)> = b.iter().map(|&i| g.xy(i)).collect();
    let mut alive: Vec<bool> = nrm.iter().map(|v| v.is_some()).collect();
    let u = g.range_cell;
    let (tol, reach, gap, lmin) = (k.tolerance * u, k.reach * u, k.gap * u, k.min_length * u);
    let least = lmin * DENSITY;
    let dirs: Vec<(f64, f64)> = (0..DIRECTIONS)
        .map(|d| {
            let a = d as f64 * core::f64::consts::PI / 180.0;
            (crate::m::cos(a), crate::m::sin(a))
        })
        .collect();
    let agrees = |i: usize, d: (f64, f64)| nrm[i].is_some_and(|v| dot(v, d) >= AGREE_COS);
    // The median offset along `n` of the pixels of a run.
    let median_along = |run: &[usize], n: (f64, f64)| {
        crate::m::median(&mut run.iter().map(|&i| dot(p[i], n)).collect::<Vec<_>>())
    };
    let w = crate::m::round(tol).max(0.0) as usize;
    let mut sides = Vec::new();
    let mut acc = Accumulator::new(g, &dirs, &p, nrm);
    // A pixel dies once: uncounted as it does.
    let kill = |i: usize, alive: &mut [bool], acc: &mut Accumulator| {
        if alive[i] {
            alive[i] = false;
            if let Some(nv) = nrm[i] {
                acc.touch(p[i], nv, &dirs, false);
            }
        }
    };
    for _ in 0..VOTES {
        if (alive.iter().filter(|&&a| a).count() as f64) < least {
            break;
        }
        let Some((votes, d, rho0)) = vote(&dirs, least, w, &mut acc) else {
            break;
        };
        // The window (w = round(tol) bins each side) holds every inlier of its line, so a run
        // from fewer votes is too sparse for a side, and pixels only die: no later vote can
        // make one either (the prototype votes on; it finds nothing more).
        if votes < least {
            break;
        }
        let t = (-d.1, d.0);
        let inl: Vec<usize> = (0..p.len())
            .filter(|&i| alive[i] && agrees(i, d) && crate::m::fabs(dot(p[i], d) - rho0) <= tol)
            .collect();
        if inl.len() < 2 {
            break;
        }
        let run = longest_run(&inl, |i| dot(p[i], t), gap);
        let (s0, s1) = (dot(p[run[0]], t), dot(p[run[run.len() - 1]], t));
        let length = s1 - s0;
        if length < lmin || (run.len() as f64) < DENSITY * length {
            for &i in &run {
                kill(i, &mut alive, &mut acc);
            }
            continue;
        }
        // The line refitted (total least squares) through the run, then the run taken again
        // about the refitted line and refitted once more: the vote's window ties directions a
        // few degrees apart, and a tilted winner cuts a straight side's run short.
        let (n1, _) = fit_line(&p, &run, d);
        let Some(mid1) = median_along(&run, n1) else {
            continue;
        };
        let t1 = (-n1.1, n1.0);
        let again: Vec<usize> = (0..p.len())
            .filter(|&i| alive[i] && agrees(i, n1) && crate::m::fabs(dot(p[i], n1) - mid1) <= tol)
            .collect();
        let run = if again.len() >= 2 {
            let r2 = longest_run(&again, |i| dot(p[i], t1), gap);
            if r2.len() >= run.len() {
                r2
            } else {
                run
            }
        } else {
            run
        };
        let (n2, t2) = fit_line(&p, &run, d);
        let s = |i: usize| dot(p[i], t2);
        let (s0, s1) = run
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), &i| {
                (a.min(s(i)), z.max(s(i)))
            });
        let Some(mid) = median_along(&run, n2) else {
            continue;
        };
        let near: Vec<usize> = (0..p.len())
            .filter(|&i| {
                agrees(i, n2)
                    && s(i) >= s0
                    && s(i) <= s1
                    && crate::m::fabs(dot(p[i], n2) - mid) <= reach
            })
            .collect();
        // The side's offset: the median over its run of the outermost boundary pixel at each
        // position along it.
        let mut outer: Vec<(i64, f64, usize)> = near
            .iter()
            .map(|&i| (crate::m::round(s(i)) as i64, dot(p[i], n2), i))
            .collect();
        outer.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
        outer.dedup_by_key(|v| v.0);
        let mut offs: Vec<f64> = outer.iter().map(|v| v.1).collect();
        let Some(rho) = crate::m::median(&mut offs) else {
            continue;
        };
        // A side only where a line explains its boundary better than the outline's own conic
        // does: an arc of a disc (or a speckled ellipse the conic test let through) is curved
        // along its run, and the conic follows it where the line cannot.
        let len = outer.len() as f64;
        let line_ss: f64 = outer.iter().map(|v| (v.1 - rho) * (v.1 - rho)).sum();
        let conic_ss: f64 = outer
            .iter()
            .map(|v| {
                let d = conic.distance(p[v.2]);
                d * d
            })
            .sum();
        if conic_ss / len <= line_ss / len {
            for &i in &near {
                kill(i, &mut alive, &mut acc);
            }
            continue;
        }
        sides.push(Side {
            n: n2,
            t: t2,
            rho,
            s0,
            s1,
            e0: s0,
            e1: s1,
            corners: Vec::new(),
            loop_id: loop_of(&near, b, faces, g),
        });
        for &i in &near {
            kill(i, &mut alive, &mut acc);
        }
    }
    sides
}

/// The Hough accumulator: per direction, the live boundary pixels whose normal agrees with it
/// (within 45 degrees) counted by the whole part of their offset along it, kept as pixels die
/// (each pixel is added once and taken out once, not counted again at every vote).
struct Accumulator {
    /// Per direction, the offset of its bin 0.
    lo: Vec<i64>,
    width: usize,
    count: Vec<u32>,
    /// Per direction, the pixels counted.
    agree: Vec<usize>,
    /// Per direction, the bins ever counted (first, last).
    span: Vec<(usize, usize)>,
    /// Per direction, its best window as last read, until a pixel of it is counted or dies
    /// (a vote's kills touch a quarter of the directions; the rest keep their windows).
    best: Vec<Option<(f64, usize)>>,
    /// The running sums of one direction's bins (scratch).
    sums: Vec<f64>,
}

impl Accumulator {
    /// Every live pixel of `p` counted.
    fn new(g: &Geom, dirs: &[(f64, f64)], p: &[(f64, f64)], nrm: &[Option<(f64, f64)>]) -> Self {
        let (h, w) = (g.rows as f64 * g.sy, g.cols as f64 * g.sx);
        let origin = g.xy(0);
        let lo = dirs
            .iter()
            .map(|&d| {
                let corners = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)];
                let least = corners
                    .iter()
                    .map(|c| dot((origin.0 + c.0, origin.1 + c.1), d))
                    .fold(f64::INFINITY, f64::min);
                crate::m::floor(least) as i64 - 1
            })
            .collect();
        let width = crate::m::ceil(crate::m::sqrt(h * h + w * w)) as usize + 3;
        let mut acc = Accumulator {
            lo,
            width,
            count: vec![0; dirs.len() * width],
            agree: vec![0; dirs.len()],
            span: vec![(usize::MAX, 0); dirs.len()],
            best: vec![None; dirs.len()],
            sums: vec![0.0; width + 1],
        };
        for (pt, nv) in p.iter().zip(nrm) {
            if let Some(nv) = nv {
                acc.touch(*pt, *nv, dirs, true);
            }
        }
        acc
    }

    /// Counts (`add`) or uncounts one pixel at `pt` with unit normal `nv`.
    fn touch(&mut self, pt: (f64, f64), nv: (f64, f64), dirs: &[(f64, f64)], add: bool) {
        let nd = dirs.len() as i64;
        // Only directions within 45 degrees of the normal can agree: a quarter of the circle.
        let deg = crate::m::atan2(nv.1, nv.0) * 180.0 / core::f64::consts::PI;
        let first = floor_i64(deg) - 46;
        for k in first..first + 93 {
            // (A wrap by hand: k lies within a turn of the circle; a division per step cost
            // much of the stage's time.)
            let di = (if k < 0 {
                k + nd
            } else if k >= nd {
                k - nd
            } else {
                k
            }) as usize;
            let d = dirs[di];
            // The window's ends only: inside it every direction agrees.
            if (k - first < 3 || k - first > 89) && dot(nv, d) < AGREE_COS {
                continue;
            }
            let bin = (floor_i64(dot(pt, d)) - self.lo[di]) as usize;
            if bin >= self.width {
                continue;
            }
            let c = &mut self.count[di * self.width + bin];
            self.best[di] = None;
            if add {
                *c += 1;
                self.agree[di] += 1;
                self.span[di] = (self.span[di].0.min(bin), self.span[di].1.max(bin));
            } else {
                *c -= 1;
                self.agree[di] -= 1;
            }
        }
    }
}

impl Accumulator {
    /// Direction `di`'s best window of `w` bins either side of a bin: its votes and the bin
    /// (the first, lowest offset, on a tie), its bins read from its first counted one to its last.
    fn window(&mut self, di: usize, w: usize) -> (f64, usize) {
        if let Some(v) = self.best[di] {
            return v;
        }
        let row = &self.count[di * self.width..(di + 1) * self.width];
        let sums = &mut self.sums;
        let (mut a, mut z) = self.span[di];
        while a < z && row[a] == 0 {
            a += 1;
        }
        while z > a && row[z] == 0 {
            z -= 1;
        }
        sums[a] = 0.0;
        for k in a..=z {
            sums[k + 1] = sums[k] + f64::from(row[k]);
        }
        let mut top = (f64::NEG_INFINITY, a);
        for k in a..=z {
            let (from, to) = (k.saturating_sub(w).max(a), k.saturating_add(w).min(z));
            let votes = sums[to + 1] - sums[from];
            if votes > top.0 {
                top = (votes, k);
            }
        }
        self.best[di] = Some(top);
        top
    }
}

/// One vote: for each direction, its counted pixels summed over `w` bins either side of each
/// bin; the most votes, the direction and the offset (the bin's centre). Directions with fewer
/// than `least` agreeing pixels do not vote; ties go to the first direction, then the least
/// offset, each direction's bins read from its first counted one to its last (the prototype's).
fn vote(
    dirs: &[(f64, f64)],
    least: f64,
    w: usize,
    acc: &mut Accumulator,
) -> Option<(f64, (f64, f64), f64)> {
    let nd = dirs.len();
    let voting =
        |acc: &Accumulator, di: usize| (acc.agree[di] as f64) >= least && acc.agree[di] > 0;
    // A bound first, from the direction most pixels agree with: a direction with fewer agreeing
    // pixels than it cannot win or tie, so it is skipped (the result is the full search's).
    let first = (0..nd)
        .filter(|&di| voting(acc, di))
        .max_by_key(|&di| acc.agree[di]);
    let bound = first.map_or(f64::INFINITY, |di| acc.window(di, w).0);
    let mut best: Option<(f64, (f64, f64), f64)> = None;
    for (di, &d) in dirs.iter().enumerate() {
        if !(voting(acc, di) && acc.agree[di] as f64 >= bound) {
            continue;
        }
        let (votes, k) = acc.window(di, w);
        if best.is_none_or(|bv| votes > bv.0) {
            best = Some((votes, d, (acc.lo[di] + k as i64) as f64 + 0.5));
        }
    }
    best
}

/// The floor of a finite `x` well inside i64's range, without a libm call.
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    t - i64::from((t as f64) > x)
}

/// The total least squares line through `p[run]`: its unit normal (on `d`'s side) and tangent.
fn fit_line(p: &[(f64, f64)], run: &[usize], d: (f64, f64)) -> ((f64, f64), (f64, f64)) {
    let len = run.len() as f64;
    let (mx, my) = (
        run.iter().map(|&i| p[i].0).sum::<f64>() / len,
        run.iter().map(|&i| p[i].1).sum::<f64>() / len,
    );
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for &i in run {
        let (x, y) = (p[i].0 - mx, p[i].1 - my);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    let a = 0.5 * crate::m::atan2(2.0 * sxy, sxx - syy);
    let t = (crate::m::cos(a), crate::m::sin(a));
    let mut n = (-t.1, t.0);
    if dot(n, d) < 0.0 {
        n = (-n.0, -n.1);
    }
    (n, (-n.1, n.0))
}

/// The longest run of `items` ordered by `key` with no step over `gap` (ties: the first).
fn longest_run(items: &[usize], key: impl Fn(usize) -> f64, gap: f64) -> Vec<usize> {
    let mut o: Vec<(f64, usize)> = items.iter().map(|&i| (key(i), i)).collect();
    o.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut best, mut start) = ((0, 0), 0);
    for j in 1..=o.len() {
        if j == o.len() || o[j].0 - o[j - 1].0 > gap {
            if o[j - 1].0 - o[start].0 > o[best.1].0 - o[best.0].0 {
                best = (start, j - 1);
            }
            start = j;
        }
    }
    o[best.0..=best.1].iter().map(|v| v.1).collect()
}

/// The component's mask with each side put in place and corners carried out.
fn apply_sides(
    comp: &[bool],
    sides: &mut [Side],
    g: &Geom,
    faces: &[usize],
    k: &Sides,
) -> Vec<bool> {
    let (reach, cmax) = (k.reach * g.range_cell, k.corner * g.range_cell);
    for i in 0..sides.len() {
        for j in i + 1..sides.len() {
            let (a, b) = (&sides[i], &sides[j]);
            // Corners join sides of one boundary loop only: the outside's side and a hole's
            // meet nowhere on the object, however near their lines come.
            if a.loop_id != b.loop_id {
                continue;
            }
            let det = a.n.0 * b.n.1 - a.n.1 * b.n.0;
            if crate::m::fabs(dot(a.n, b.n)) > PARALLEL_COS || det == 0.0 {
                continue;
            }
            let q = (
                (a.rho * b.n.1 - a.n.1 * b.rho) / det,
                (a.n.0 * b.rho - a.rho * b.n.0) / det,
            );
            let (sa, sb) = (dot(q, a.t), dot(q, b.t));
            let da = crate::m::fabs(sa - a.s0).min(crate::m::fabs(sa - a.s1));
            let db = crate::m::fabs(sb - b.s0).min(crate::m::fabs(sb - b.s1));
            if !(da <= cmax && db <= cmax) {
                continue;
            }
            let mid_b = (
                0.5 * (b.s0 + b.s1) * b.t.0 + b.rho * b.n.0,
                0.5 * (b.s0 + b.s1) * b.t.1 + b.rho * b.n.1,
            );
            let convex = dot(a.n, mid_b) <= a.rho;
            let a = &mut sides[i];
            a.e0 = a.e0.min(sa);
            a.e1 = a.e1.max(sa);
            a.corners.push((j, convex));
            let b = &mut sides[j];
            b.e0 = b.e0.min(sb);
            b.e1 = b.e1.max(sb);
            b.corners.push((i, convex));
        }
    }
    let n = comp.len();
    let mut out = comp.to_vec();
    let inside = |s: &Side, pt: (f64, f64)| dot(pt, s.n) <= s.rho + 1e-9;
    let strip = |s: &Side, pt: (f64, f64)| {
        let (rho, t) = (dot(pt, s.n), dot(pt, s.t));
        crate::m::fabs(rho - s.rho) <= reach && t >= s.e0 - 0.5 && t <= s.e1 + 0.5
    };
    let past = |s: &Side, pt: (f64, f64)| {
        let t = dot(pt, s.t);
        t < s.s0 || t > s.s1
    };
    // The backgrounds no side may fill but its own loop's: the outside, and every hole with a
    // side of its own or at least a strip's disc of pixels (pi reach^2); smaller holes without
    // sides are speckle gaps in the object, filled like any dent.
    let labels = || faces.iter().copied().filter(|&l| l != usize::MAX);
    let mut area = vec![0usize; labels().max().unwrap_or(0) + 1];
    for l in labels() {
        area[l] += 1;
    }
    let disc = core::f64::consts::PI * reach * reach / (g.sy * g.sx);
    let real = |l: usize| l == 0 || area[l] as f64 >= disc || sides.iter().any(|s| s.loop_id == l);
    let real: Vec<bool> = (0..area.len()).map(real).collect();
    for (i, o) in out.iter_mut().enumerate().take(n) {
        let pt = g.xy(i);
        // A side fills background of its own loop, or a speckle gap, not another loop's: a
        // strip reaching across a wall thinner than the reach would otherwise fill the frame's
        // hole (or the outside) beyond it.
        let fills = |s: &Side| {
            comp[i] || faces[i] == s.loop_id || !real.get(faces[i]).copied().unwrap_or(true)
        };
        // The sides whose strips hold the pixel (VOTES <= 16 sides: a bit each).
        let cover: u16 = (0..sides.len())
            .filter(|&k| strip(&sides[k], pt))
            .fold(0, |m, k| m | 1 << k);
        if cover == 0 {
            continue;
        }
        if cover.count_ones() == 1 {
            // One side's strip: its half-plane, and past its run's ends its corners' too.
            let s = &sides[cover.trailing_zeros() as usize];
            let mut v = inside(s, pt);
            if past(s, pt) {
                for &(j, convex) in &s.corners {
                    let w = inside(&sides[j], pt);
                    v = if convex { v && w } else { v || w };
                }
            }
            *o = v && fills(s);
            continue;
        }
        // Where two sides that meet at a corner overlap: both half-planes (convex) or either
        // (concave); the last such pair decides, as in the prototype.
        for a in (0..sides.len()).filter(|&a| cover & 1 << a != 0) {
            for &(b, convex) in &sides[a].corners {
                if cover & 1 << b != 0 {
                    let (va, vb) = (inside(&sides[a], pt), inside(&sides[b], pt));
                    *o = (if convex { va && vb } else { va || vb }) && fills(&sides[a]);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests;
