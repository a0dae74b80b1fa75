//! The paper's shapes (section 8.2) as membership tests, their areas, and rough-surface sampling.
use rand::Rng;

/// A shape placed in the x-y plane.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Shape {
    /// Axis-aligned rectangle.
    Rectangle,
    /// Isosceles triangle, base at the near edge, apex at the far edge.
    Triangle,
    /// Rhombus with vertices at the edge midpoints.
    Diamond,
    /// Ellipse inscribed in the box (a circle when width = height).
    Circle,
    /// Rectangle with a rectangular hole, border `thickness` wide.
    Hollow {
        /// Border width, m.
        thickness: f64,
    },
    /// A simple polygon (`kind = "polygon"`): vertices relative to the centre, m (see `polygon`).
    Polygon {
        /// Vertices relative to the centre, m.
        vertices: Vec<[f64; 2]>,
    },
}

/// A shape with its box: centre and full extents along x (width) and y (height).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Placed {
    /// The shape.
    pub shape: Shape,
    /// Centre of the box (x, y), m.
    pub center: [f64; 2],
    /// Extent along x, m.
    pub width: f64,
    /// Extent along y, m.
    pub height: f64,
}

/// The paper's default (width, height) in m for a kind, and the parsed shape.
pub(crate) fn parse_kind(kind: &str, thickness: Option<f64>) -> Result<(Shape, f64, f64), String> {
    Ok(match kind {
        "rectangle" => (Shape::Rectangle, 0.25, 0.18),
        "triangle" => (Shape::Triangle, 0.24, 0.17),
        "diamond" => (Shape::Diamond, 0.23, 0.17),
        "circle" => (Shape::Circle, 0.19, 0.19),
        "hollow_rectangle" => (Shape::Hollow { thickness: thickness.unwrap_or(0.05) }, 0.28, 0.18),
        "bar" => (Shape::Rectangle, 0.20, 0.02),
        other => {
            return Err(format!(
                "unknown shape kind '{other}' (rectangle, triangle, diamond, circle, hollow_rectangle, bar)"
            ))
        }
    })
}

impl Placed {
    /// True when (x, y) lies inside.
    pub(crate) fn contains(&self, x: f64, y: f64) -> bool {
        let u = (x - self.center[0]) / (0.5 * self.width); // -1..1 across
        let v = (y - self.center[1]) / (0.5 * self.height); // -1 near .. 1 far
        if !(-1.0..=1.0).contains(&u) || !(-1.0..=1.0).contains(&v) {
            return false;
        }
        match &self.shape {
            Shape::Rectangle => true,
            Shape::Triangle => u.abs() <= 0.5 * (1.0 - v),
            Shape::Diamond => u.abs() + v.abs() <= 1.0,
            Shape::Circle => u * u + v * v <= 1.0,
            Shape::Polygon { vertices } => {
                crate::polygon::contains(vertices, x - self.center[0], y - self.center[1])
            }
            &Shape::Hollow { thickness } => {
                let iw = 0.5 * self.width - thickness;
                let ih = 0.5 * self.height - thickness;
                let (dx, dy) = ((x - self.center[0]).abs(), (y - self.center[1]).abs());
                !(dx < iw && dy < ih)
            }
        }
    }

    /// Area in m^2 (analytic).
    pub(crate) fn area(&self) -> f64 {
        let (w, h) = (self.width, self.height);
        match &self.shape {
            Shape::Rectangle => w * h,
            Shape::Polygon { vertices } => crate::polygon::area(vertices),
            Shape::Triangle | Shape::Diamond => 0.5 * w * h,
            Shape::Circle => core::f64::consts::PI * 0.25 * w * h,
            &Shape::Hollow { thickness } => {
                w * h - (w - 2.0 * thickness).max(0.0) * (h - 2.0 * thickness).max(0.0)
            }
        }
    }

    /// Array reflectors: the points of a square lattice at `pitch`, centred on the shape, that lie
    /// inside it (no randomness: a homogeneous surface).
    pub(crate) fn lattice(&self, pitch: f64) -> Vec<[f64; 2]> {
        let nx = (0.5 * self.width / pitch).floor() as i64;
        let ny = (0.5 * self.height / pitch).floor() as i64;
        let mut out = Vec::new();
        for j in -ny..=ny {
            for i in -nx..=nx {
                let (x, y) = (
                    self.center[0] + i as f64 * pitch,
                    self.center[1] + j as f64 * pitch,
                );
                if self.contains(x, y) {
                    out.push([x, y]);
                }
            }
        }
        out
    }

    /// Rough surface: `count` scatterers uniformly at random inside the shape (rejection sampling).
    pub(crate) fn sample<R: Rng>(&self, count: usize, rng: &mut R) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(count);
        let mut tries = 0usize;
        while out.len() < count && tries < count * 1000 + 1000 {
            tries += 1;
            let x = self.center[0] + (rng.gen::<f64>() - 0.5) * self.width;
            let y = self.center[1] + (rng.gen::<f64>() - 0.5) * self.height;
            if self.contains(x, y) {
                out.push([x, y]);
            }
        }
        out
    }
}
