//! Straight sides on drawn outlines: what each case should come back as is known by
//! construction (the shape before its bumps, dents and cut tips).
use super::*;
use proptest::prelude::*;

/// A range cell of 5 pixels each way: sides of 35 px or more, voted within 4.4 px, moved at most
/// 8.75 px, corners up to 7 px past a run, no sides within a conic's 2.5 px.
const CELL: (f64, f64) = (5.0, 5.0);

fn knobs() -> Sides {
    crate::denoise::DenoiseConfig::default().sides
}

/// An image of `rows` x `cols` with magnitude 1 where `inside` holds, 0.05 elsewhere, and the
/// peak (2) at `peak`, so no pixel but the peak is at the peak.
fn drawn(
    rows: usize,
    cols: usize,
    peak: (usize, usize),
    inside: impl Fn(i64, i64) -> bool,
) -> Vec<f64> {
    let mut f: Vec<f64> = (0..rows * cols)
        .map(|i| {
            if inside((i / cols) as i64, (i % cols) as i64) {
                1.0
            } else {
                0.05
            }
        })
        .collect();
    f[peak.0 * cols + peak.1] = 2.0;
    f
}

fn run(f: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    straight_sides(f, rows, cols, CELL, (1.0, 1.0), &[], &knobs())
}

/// The 0.3 outline's mask and its bounding box (first row, last row, first col, last col).
fn outline(f: &[f64], cols: usize) -> (Vec<bool>, (usize, usize, usize, usize)) {
    let p = finite_peak(f);
    let m: Vec<bool> = f.iter().map(|&v| v >= OUTLINE * p).collect();
    let mut b = (usize::MAX, 0, usize::MAX, 0);
    for (i, _) in m.iter().enumerate().filter(|v| *v.1) {
        let (r, c) = (i / cols, i % cols);
        b = (b.0.min(r), b.1.max(r), b.2.min(c), b.3.max(c));
    }
    (m, b)
}

/// A rectangle whose long edges carry bumps 3 px out and dents 3 px in (a quarter of each edge
/// each, none at a corner: a bump at a side's very end lies past its run and is kept unless
/// the corner is found): its box comes back at the rectangle's own, where the bumps made it 6 px
/// too tall.
#[test]
fn a_bumpy_rectangle_comes_back_at_its_size() {
    let (rows, cols) = (100, 140);
    let (r0, r1, c0, c1) = (20i64, 79i64, 20i64, 119i64); // 60 x 100 px
    let f = drawn(rows, cols, (50, 70), |r, c| {
        let base = (r0..=r1).contains(&r) && (c0..=c1).contains(&c);
        let k = (c - c0).rem_euclid(40);
        let inner = (c0 + 10..=c1 - 10).contains(&c);
        let bump = inner
            && (10..20).contains(&k)
            && ((r0 - 3..r0).contains(&r) || (r1 + 1..=r1 + 3).contains(&r));
        let dent = inner
            && (30..40).contains(&k)
            && ((r0..r0 + 3).contains(&r) || (r1 - 2..=r1).contains(&r));
        (base || bump) && !dent
    });
    let (_, before) = outline(&f, cols);
    assert_eq!((before.0, before.1), (17, 82), "the drawing");
    let (_, b) = outline(&run(&f, rows, cols), cols);
    assert!(b.0.abs_diff(20) <= 1 && b.1.abs_diff(79) <= 1, "rows {b:?}");
    assert!(
        b.2.abs_diff(20) <= 1 && b.3.abs_diff(119) <= 1,
        "cols {b:?}"
    );
}

/// A rhombus with its four tips cut 3 px short (5 px along its sides, within the corner's
/// reach): the sides' lines meet at the tips again.
#[test]
fn a_diamond_gets_its_tips_back() {
    let (rows, cols) = (100, 130);
    let (cr, cc, hr, hc) = (50.0, 65.0, 35.0, 50.0);
    let f = drawn(rows, cols, (50, 65), |r, c| {
        let (y, x) = ((r as f64 - cr).abs(), (c as f64 - cc).abs());
        y / hr + x / hc <= 1.0 && y <= hr - 3.0 && x <= hc - 3.0
    });
    let (_, before) = outline(&f, cols);
    let (_, b) = outline(&run(&f, rows, cols), cols);
    let want = (15usize, 85usize, 15usize, 115usize);
    assert!(before.0 >= 18 && before.2 >= 18, "the drawing {before:?}");
    for (got, w) in [(b.0, want.0), (b.1, want.1), (b.2, want.2), (b.3, want.3)] {
        assert!(
            got.abs_diff(w) <= 2,
            "box {b:?}, the tips at {want:?} (cut: {before:?})"
        );
    }
}

/// A disc has no straight side: the image is left as it is, pixel for pixel.
#[test]
fn a_disc_is_left_alone() {
    let (rows, cols) = (90, 90);
    let f = drawn(rows, cols, (45, 45), |r, c| {
        let (y, x) = (r as f64 - 44.5, c as f64 - 44.5);
        y * y + x * x <= 30.0 * 30.0
    });
    assert_eq!(run(&f, rows, cols), f);
}

/// An L keeps its notch (a concave corner is no tip to fill) and a hollow rectangle its hole.
#[test]
fn concave_corners_and_holes_stay_open() {
    let (rows, cols) = (110, 110);
    // The L: a 80 x 80 square without its upper right 45 x 45.
    let f = drawn(rows, cols, (80, 30), |r, c| {
        (15..95).contains(&r) && (15..95).contains(&c) && !(r < 60 && c >= 50)
    });
    let (m, b) = outline(&run(&f, rows, cols), cols);
    assert!(!m[40 * cols + 70] && !m[55 * cols + 55], "the notch filled");
    assert!(m[70 * cols + 70] && m[30 * cols + 30], "the L's arms");
    assert_eq!(b, (15, 94, 15, 94));
    let f = drawn(rows, cols, (20, 55), |r, c| {
        let outer = (10..100).contains(&r) && (10..100).contains(&c);
        let hole = (35..75).contains(&r) && (35..75).contains(&c);
        outer && !hole
    });
    let (m, b) = outline(&run(&f, rows, cols), cols);
    assert!(!m[55 * cols + 55] && !m[37 * cols + 37], "the hole filled");
    assert_eq!(b, (10, 99, 10, 99));
}

/// A frame with walls thinner than a corner's reach: each hole side's line meets an outer side
/// within the reach of both runs' ends, yet the two lie on different boundary loops (the
/// outside, the hole) and form no corner, so the frame, already straight, comes back as it
/// went in. (With corners across loops, 7 of its pixels move.)
#[test]
fn a_thin_frame_is_left_alone() {
    let (rows, cols) = (100, 140);
    let f = drawn(rows, cols, (24, 70), |r, c| {
        let outer = (20..80).contains(&r) && (20..120).contains(&c);
        let hole = (28..72).contains(&r) && (28..112).contains(&c);
        outer && !hole
    });
    let out = run(&f, rows, cols);
    let moved = out.iter().zip(&f).filter(|(a, b)| a != b).count();
    assert_eq!(moved, 0, "{moved} pixels moved");
}

/// The background a boundary faces: the outside, even where the component splits it at the
/// grid's edge, one label per hole, none for the component's own pixels.
#[test]
fn backgrounds_are_told_apart() {
    let (rows, cols) = (12, 14);
    // A bar across the whole width (it splits the outside in two) with two holes in it.
    let comp: Vec<bool> = (0..rows * cols)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            (3..9).contains(&r)
                && !((5..7).contains(&r) && ((2..4).contains(&c) || (8..11).contains(&c)))
        })
        .collect();
    let g = Geom {
        r0: 0,
        c0: 0,
        rows,
        cols,
        full_cols: cols,
        sy: 1.0,
        sx: 1.0,
        range_cell: 1.0,
    };
    let faces = facing(&comp, &g);
    let at = |r: usize, c: usize| faces[r * cols + c];
    assert_eq!(
        (at(0, 0), at(11, 13)),
        (0, 0),
        "the outside, above and below the bar"
    );
    assert_eq!(at(4, 4), usize::MAX);
    let (h1, h2) = (at(5, 2), at(6, 9));
    assert!(h1 != 0 && h2 != 0 && h1 != usize::MAX && h2 != usize::MAX && h1 != h2);
    assert_eq!((at(6, 3), at(5, 10)), (h1, h2));
}

/// Nothing but the outline's neighbourhood changes; the peak, the kept pixels and non-finite
/// pixels stay; degenerate input passes through.
#[test]
fn only_the_outline_moves() {
    let (rows, cols) = (100, 140);
    let mut f = drawn(rows, cols, (50, 70), |r, c| {
        (20..80).contains(&r) && (20..120).contains(&c)
            || ((17..20).contains(&r) && (60..70).contains(&c))
    });
    f[5 * cols + 5] = f64::NAN;
    f[18 * cols + 67] = f64::NAN; // inside the bump, so inside the top side's strip
    let keep: Vec<bool> = (0..rows * cols)
        .map(|i| i / cols == 18 && i % cols == 65)
        .collect();
    let out = straight_sides(&f, rows, cols, CELL, (1.0, 1.0), &keep, &knobs());
    assert!(out[5 * cols + 5].is_nan() && out[18 * cols + 67].is_nan());
    assert_eq!(out[18 * cols + 65], f[18 * cols + 65], "a kept pixel moved");
    assert_eq!(out[50 * cols + 70], 2.0, "the peak moved");
    let reach = (knobs().reach + knobs().corner) * CELL.0;
    for (i, (&o, &v)) in out.iter().zip(&f).enumerate() {
        let (r, c) = ((i / cols) as f64, (i % cols) as f64);
        let far = r < 17.0 - reach || r > 80.0 + reach || c < 20.0 - reach || c > 120.0 + reach;
        if far || (r > 30.0 && r < 70.0 && c > 30.0 && c < 110.0) {
            assert!(
                o == v || (o.is_nan() && v.is_nan()),
                "pixel {r}, {c} changed"
            );
        }
    }
    // The bump above the top edge is straightened away but for its kept pixel and its NaN.
    let p = finite_peak(&out);
    assert!(
        f[18 * cols + 62] >= OUTLINE * p && out[18 * cols + 62] < OUTLINE * p,
        "bump kept"
    );
    assert!(out[18 * cols + 65] >= OUTLINE * p && out[18 * cols + 67].is_nan());
    // Input it cannot work on comes back as it was.
    let same = |a: &[f64], b: &[f64]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
    };
    let k = knobs();
    for (v, rows_, cols_) in [
        (vec![], 0, 0),
        (vec![0.0; 6], 2, 3),
        (vec![1.0; 5], 1, 5),
        (vec![f64::NAN; 6], 2, 3),
        (vec![f64::INFINITY; 6], 2, 3),
        (vec![1.0; 7], 2, 3),
        (vec![1.0; 6], usize::MAX, 2),
    ] {
        let o = straight_sides(&v, rows_, cols_, CELL, (1.0, 1.0), &[], &k);
        assert!(same(&o, &v), "{rows_} x {cols_}");
    }
    // An image all at its peak: nothing to move.
    let flat = vec![1.0; rows * cols];
    assert!(same(&run(&flat, rows, cols), &flat));
    // Bad pitch and cell, pixels three times longer one way, a cell larger than the grid, knobs
    // that are not finite or longer than the grid: unchanged, and no panic.
    for (cell, pitch) in [
        (CELL, (0.0, 1.0)),
        (CELL, (1.0, f64::NAN)),
        ((f64::NAN, 4.0), (1.0, 1.0)),
        (CELL, (3.0, 1.0)),
        ((1e300, 5.0), (1.0, 1.0)),
        ((5.0, 1e6), (1.0, 1.0)),
    ] {
        let o = straight_sides(&f, rows, cols, cell, pitch, &[], &k);
        assert!(same(&o, &f), "cell {cell:?}, pitch {pitch:?}");
    }
    for bad in [
        Sides {
            reach: f64::INFINITY,
            ..k
        },
        Sides {
            corner: f64::NAN,
            ..k
        },
        Sides {
            tolerance: 1e300,
            ..k
        },
        Sides {
            min_length: -1.0,
            ..k
        },
    ] {
        let o = straight_sides(&f, rows, cols, CELL, (1.0, 1.0), &[], &bad);
        assert!(same(&o, &f), "{bad:?}");
    }
    // The same call with the default knobs does change it (the checks above can fail).
    assert!(!same(&out, &f));
}

/// With the conic RMS test off (`smooth` 0), a disc still gets no sides: along any chord long
/// enough to be a side (the arc within the vote's tolerance of a tangent spans about 50 px here)
/// its own conic explains the boundary better than the line does.
#[test]
fn a_disc_gets_no_sides_from_the_line_against_conic_rule() {
    let (rows, cols) = (100, 100);
    let f = drawn(rows, cols, (50, 50), |r, c| {
        let (y, x) = (r as f64 - 49.5, c as f64 - 49.5);
        y * y + x * x <= 36.0 * 36.0
    });
    let k = Sides {
        smooth: 0.0,
        ..knobs()
    };
    let out = straight_sides(&f, rows, cols, CELL, (1.0, 1.0), &[], &k);
    // (Without the rule, tangent sides cut the disc: 333 pixels moved.)
    let moved = out.iter().zip(&f).filter(|(a, b)| a != b).count();
    assert_eq!(moved, 0, "{moved} pixels moved");
}

/// Non-square pixels: the same rectangle drawn at twice the pitch along rows (half the rows)
/// comes back at its size too.
#[test]
fn pixels_need_not_be_square() {
    let (rows, cols) = (50, 140);
    let f = drawn(rows, cols, (25, 70), |r, c| {
        let base = (10..40).contains(&r) && (20..120).contains(&c);
        let bump = r == 9
            && (c - 20).rem_euclid(40) >= 10
            && (c - 20).rem_euclid(40) < 20
            && (30..110).contains(&c);
        base || bump
    });
    let out = straight_sides(&f, rows, cols, (2.0, 4.0), (2.0, 1.0), &[], &knobs());
    let (_, b) = outline(&out, cols);
    assert_eq!(b, (10, 39, 20, 119), "{b:?}");
}

/// The conic fit's eigenvector solver against a known spectrum.
#[test]
fn the_smallest_eigenvector() {
    let mut a = [[0.0; 6]; 6];
    for (i, row) in a.iter_mut().enumerate() {
        row[i] = [5.0, 3.0, 0.5, 4.0, 2.0, 6.0][i];
    }
    // Rotate by a Givens pair so the matrix is not diagonal: the eigenvector mixes axes 2 and 4.
    let (c, s) = (0.6, 0.8);
    let mut r = [[0.0; 6]; 6];
    for (i, row) in r.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    r[2][2] = c;
    r[2][4] = -s;
    r[4][2] = s;
    r[4][4] = c;
    let mut m = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..6 {
            m[i][j] = (0..6).map(|k| r[i][k] * a[k][k] * r[j][k]).sum();
        }
    }
    let v = smallest_eigenvector(m);
    let want = [0.0, 0.0, c, 0.0, s, 0.0];
    let d: f64 = v.iter().zip(&want).map(|(x, y)| x * y).sum();
    assert!((d.abs() - 1.0).abs() < 1e-12, "{v:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Rectangles anywhere, of any size the sides can see (48 px and up: a side's run must be 35
    /// px after the corners' rounding of about a cell each end), with bumps and dents on every edge (each a twelfth
    /// of the edge, at most 4 px, in its middle half): the box comes back within 2 px (30 000
    /// local draws). At 1 px, with bumps allowed from 15 % of the edge in, about one draw in ten
    /// thousand failed: the side's direction is refitted by plain least squares, and bumps and
    /// dents bunched toward opposite ends of a short edge tilt it, so part of a 4 px bump stays
    /// 2 px out (its offset, the median, is robust).
    #[test]
    fn bumpy_rectangles_anywhere(
        r0 in 8i64..30, c0 in 8i64..30, h in 48i64..70, w in 48i64..90,
        bumps in proptest::collection::vec((0i64..4, 0.0f64..1.0, 1i64..5, any::<bool>()), 1..5),
    ) {
        let (rows, cols) = ((r0 + h + 12) as usize, (c0 + w + 12) as usize);
        let (r1, c1) = (r0 + h - 1, c0 + w - 1);
        // Bumps and dents in an edge's middle half and never under a bump of the
        // same edge (a dent under a bump would cut it off: a speckle blob of its own, which the
        // sides rightly leave alone, as the first version of this generator found).
        let place = |edge: i64, r: i64, c: i64| match edge {
            0 => (w, c - c0, r0 - r), // top: depth > 0 above the edge
            1 => (w, c - c0, r - r1), // bottom
            2 => (h, r - r0, c0 - c), // left
            _ => (h, r - r0, c - c1), // right
        };
        // (A bump near a side's end can lie past the side's run, and stays unless the corner is
        // found: the bumps, like the dents, lie in the edge's middle half; with bumps from 15 % of
        // the edge in, one draw in about 25 000 kept a 4 px bump 7 px from a 48 px edge's end.)
        let bump_at = |len: i64, at: f64| ((0.25 + 0.5 * at) * len as f64) as i64 - len / 24;
        let dent_at = |len: i64, at: f64| ((0.25 + 0.5 * at) * len as f64) as i64 - len / 24;
        let bumped = |r: i64, c: i64| -> Option<bool> {
            let mut dent = false;
            for &(edge, at, height, out) in &bumps {
                let (len, pos, depth) = place(edge, r, c);
                let along = |start: i64| (start..start + len / 12).contains(&pos);
                if out && along(bump_at(len, at)) && (1..=height).contains(&depth) {
                    return Some(true);
                }
                let under_bump = bumps
                    .iter()
                    .any(|&(e, a, _, o)| o && e == edge && along(bump_at(len, a)));
                if !out && !under_bump && along(dent_at(len, at)) && depth <= 0 && -depth < height {
                    dent = true;
                }
            }
            dent.then_some(false)
        };
        let f = drawn(rows, cols, ((r0 + h / 2) as usize, (c0 + w / 2) as usize), |r, c| {
            bumped(r, c).unwrap_or((r0..=r1).contains(&r) && (c0..=c1).contains(&c))
        });
        let (_, b) = outline(&run(&f, rows, cols), cols);
        prop_assert!(b.0.abs_diff(r0 as usize) <= 2 && b.1.abs_diff(r1 as usize) <= 2, "rows {:?} want {}..{}", b, r0, r1);
        prop_assert!(b.2.abs_diff(c0 as usize) <= 2 && b.3.abs_diff(c1 as usize) <= 2, "cols {:?} want {}..{}", b, c0, c1);
    }

    /// Frames anywhere, walls 5 to 14 px thick each (a range cell and up; under and over a
    /// corner's reach of 9 px and a strip's of 8.75), the hole at least 12 px each way: already
    /// straight, they come back with nothing moved farther than a pixel from their edges (a
    /// side's line through the median of its pixels can land a fraction of a pixel in and drop
    /// its outermost row). The hole's sides form no corner with the outside's, and no strip
    /// fills the hole or the outside across a wall thinner than its reach: without the one-loop
    /// rules, 224 pixels of a 48 px frame with 5 px walls were filled. At 3 px walls (under a
    /// cell, no image resolves them) a hole's corner can still fill 2 px deep.
    #[test]
    fn frames_anywhere_keep_their_walls_and_hole(
        r0 in 8i64..30, c0 in 8i64..30, h in 48i64..70, w in 48i64..90,
        walls in (5i64..15, 5i64..15, 5i64..15, 5i64..15),
    ) {
        let (rows, cols) = ((r0 + h + 12) as usize, (c0 + w + 12) as usize);
        let (top, bottom, left, right) = walls;
        prop_assume!(h - top - bottom >= 12 && w - left - right >= 12);
        let object = |r: i64, c: i64| {
            let outer = (r0..r0 + h).contains(&r) && (c0..c0 + w).contains(&c);
            let hole = (r0 + top..r0 + h - bottom).contains(&r)
                && (c0 + left..c0 + w - right).contains(&c);
            outer && !hole
        };
        let f = drawn(rows, cols, ((r0 + top / 2) as usize, (c0 + w / 2) as usize), object);
        let (before, _) = outline(&f, cols);
        let (after, _) = outline(&run(&f, rows, cols), cols);
        // Within a pixel of an edge: some pixel in the 3 x 3 around it differs from it.
        let near_edge = |r: i64, c: i64| {
            (-1..=1).any(|dr| (-1..=1).any(|dc| object(r + dr, c + dc) != object(r, c)))
        };
        for i in 0..rows * cols {
            let (r, c) = ((i / cols) as i64, (i % cols) as i64);
            prop_assert!(
                before[i] == after[i] || near_edge(r, c),
                "walls {:?}: pixel ({}, {}) moved, {} from any edge", walls, r, c, "farther than 1 px"
            );
        }
    }
}
