//! `kind = "polygon"` shapes: an outline given as vertices in metres (the paper's weapons, Figure 21,
//! are `fixtures/scenes/gun.toml` and `cleaver.toml`).
//!
//! The vertices are relative to the shape's `center`; they are shifted so that their bounding box is
//! centred there, and scaled to `width` x `height` when those are given. The polygon must be simple
//! (edges do not cross); inside is decided by the even-odd rule, the area by the shoelace formula.
/// Checks a scene's vertices and centres them (scaled to `width` x `height` when given): (the
/// centred vertices, width, height). `render` makes them a `Shape::Polygon`, so this module needs
/// nothing of `shapes` (which uses it: no import circle).
pub(crate) fn centred(
    vertices: Option<&[[f64; 2]]>,
    width: Option<f64>,
    height: Option<f64>,
) -> Result<(Vec<[f64; 2]>, f64, f64), String> {
    let v = vertices.ok_or("a polygon shape needs vertices = [[x, y], ...] (m)")?;
    if v.len() < 3 || v.iter().flatten().any(|c| !c.is_finite()) {
        return Err("a polygon needs at least 3 finite vertices".into());
    }
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in v {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let (w0, h0) = (hi[0] - lo[0], hi[1] - lo[1]);
    if !(w0 > 0.0 && h0 > 0.0) || area(v) <= 1e-9 * w0 * h0 {
        return Err("a polygon must enclose a positive area".into());
    }
    let (w, h) = (width.unwrap_or(w0), height.unwrap_or(h0));
    let (sx, sy) = (w / w0, h / h0);
    let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let vertices = v
        .iter()
        .map(|p| [(p[0] - mid[0]) * sx, (p[1] - mid[1]) * sy])
        .collect();
    Ok((vertices, w, h))
}

/// True when (x, y) lies inside (even-odd rule; points on an edge may fall either way).
pub(crate) fn contains(v: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut inside = false;
    let mut j = v.len() - 1;
    for i in 0..v.len() {
        let (a, b) = (v[i], v[j]);
        if (a[1] > y) != (b[1] > y) && x < (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Enclosed area, m^2 (shoelace formula, either orientation).
pub(crate) fn area(v: &[[f64; 2]]) -> f64 {
    let n = v.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    0.5 * twice.abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::Shape;

    /// The polygon shape of `vertices` (as the renderer builds it).
    fn shape(
        v: Option<&[[f64; 2]]>,
        w: Option<f64>,
        h: Option<f64>,
    ) -> Result<(Shape, f64, f64), String> {
        centred(v, w, h).map(|(vertices, w, h)| (Shape::Polygon { vertices }, w, h))
    }
    use crate::shapes::Placed;

    #[test]
    fn a_square_polygon_matches_the_rectangle() {
        let sq = [[0.0, 0.0], [0.2, 0.0], [0.2, 0.1], [0.0, 0.1]];
        let (s, w, h) = shape(Some(&sq), None, None).unwrap();
        assert!((w - 0.2).abs() < 1e-12 && (h - 0.1).abs() < 1e-12);
        let p = Placed {
            shape: s,
            center: [0.0, 0.4],
            width: w,
            height: h,
        };
        assert!((p.area() - 0.02).abs() < 1e-12);
        assert!(p.contains(0.09, 0.44) && !p.contains(0.11, 0.4) && !p.contains(0.0, 0.46));
    }

    #[test]
    fn an_l_shape_counts_its_notch_as_outside_and_scales() {
        // 3 x 2 box with the top-right 1 x 1 cut out: area 5.
        let l = [
            [0.0, 0.0],
            [3.0, 0.0],
            [3.0, 1.0],
            [2.0, 1.0],
            [2.0, 2.0],
            [0.0, 2.0],
        ];
        assert!((area(&l) - 5.0).abs() < 1e-12);
        let (s, w, h) = shape(Some(&l), Some(0.3), Some(0.2)).unwrap();
        let p = Placed {
            shape: s,
            center: [0.0, 0.5],
            width: w,
            height: h,
        };
        assert!((p.area() - 0.05).abs() < 1e-12);
        // The notch (top right) is outside, the rest inside.
        assert!(!p.contains(0.12, 0.58) && p.contains(-0.12, 0.58) && p.contains(0.12, 0.42));
        // Rejection sampling stays inside.
        let mut rng = <rand::rngs::SmallRng as rand::SeedableRng>::seed_from_u64(1);
        assert!(p
            .sample(500, &mut rng)
            .iter()
            .all(|q| p.contains(q[0], q[1])));
    }

    #[test]
    fn degenerate_polygons_are_errors() {
        assert!(shape(None, None, None).is_err());
        assert!(shape(Some(&[[0.0, 0.0], [1.0, 0.0]]), None, None).is_err());
        assert!(shape(Some(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), None, None).is_err());
        assert!(shape(Some(&[[0.0, 0.0], [1.0, f64::NAN], [2.0, 2.0]]), None, None).is_err());
    }
}
