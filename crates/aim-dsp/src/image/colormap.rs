//! Pictures of images without any file format: a perceptual colour map (or grayscale) and the
//! whole labelled picture as RGB pixels (far range at the top, x to the right, ticks every 5 cm
//! labelled in centimetres, a colour bar), so a library user gets the CLI's pictures. Pure maths,
//! no_std; `aim_audio::png` (or any encoder) writes the pixels to a file.
use super::Image;
use crate::m;
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

/// RGB pixels, row-major from the top-left, 3 bytes a pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Picture {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// width * height * 3 bytes.
    pub rgb: Vec<u8>,
}

impl Picture {
    fn filled(width: u32, height: u32, c: [u8; 3]) -> Self {
        let mut rgb = vec![0u8; width as usize * height as usize * 3];
        for p in rgb.chunks_exact_mut(3) {
            p.copy_from_slice(&c);
        }
        Picture { width, height, rgb }
    }

    /// The pixel at (x, y) from the top-left.
    pub fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// 3x5 bitmap glyphs for the few characters the labels need.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        'x' => [0b000, 0b101, 0b010, 0b101, 0b000],
        'y' => [0b101, 0b101, 0b011, 0b001, 0b110],
        'c' => [0b000, 0b111, 0b100, 0b100, 0b111],
        'm' => [0b000, 0b111, 0b111, 0b101, 0b101],
        _ => [0; 5],
    }
}

fn text(img: &mut Picture, x: i64, y: i64, s: &str, scale: i64, col: [u8; 3]) {
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (r, bits) in g.iter().enumerate() {
            for b in 0..3 {
                if bits & (0b100 >> b) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(
                                img,
                                x + (i as i64 * 4 + b) * scale + dx,
                                y + r as i64 * scale + dy,
                                col,
                            );
                        }
                    }
                }
            }
        }
    }
}

fn put(img: &mut Picture, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width && (y as u32) < img.height {
        let i = (y as usize * img.width as usize + x as usize) * 3;
        img.rgb[i..i + 3].copy_from_slice(&c);
    }
}

/// A perceptual map (an approximation of matplotlib's "inferno") from 0..1 to RGB.
pub fn inferno(v: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 6] = [
        [0.0, 0.0, 4.0],
        [40.0, 11.0, 84.0],
        [101.0, 21.0, 110.0],
        [188.0, 55.0, 84.0],
        [249.0, 142.0, 9.0],
        [252.0, 255.0, 164.0],
    ];
    // NaN shows as the map's bottom.
    let t = if v.is_nan() {
        0.0
    } else {
        v.clamp(0.0, 1.0) * 5.0
    };
    let i = (m::floor(t) as usize).min(4);
    let f = t - i as f64;
    let c = |k: usize| m::round(STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f) as u8;
    [c(0), c(1), c(2)]
}

/// The colour of a value in 0..1: grayscale (as the paper shows images) or the perceptual map.
pub fn colour(v: f64, gray: bool) -> [u8; 3] {
    if gray {
        let g = if v.is_nan() {
            0
        } else {
            m::round(v.clamp(0.0, 1.0) * 255.0) as u8
        };
        [g, g, g]
    } else {
        inferno(v)
    }
}

/// Tick step (m), the label's scale from metres and its unit for window `w`.
fn ticks(w: &crate::geometry::Window) -> (f64, f64, &'static str) {
    let span = (w.x_m[1] - w.x_m[0]).max(w.y_m[1] - w.y_m[0]);
    if span <= 1.0 {
        return (0.05, 100.0, "cm");
    }
    let raw = span / 6.0;
    let p = libm::pow(10.0, m::floor(m::log10(raw)));
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|k| k * p)
        .min_by(|a, b| m::fabs(m::log10(a / raw)).total_cmp(&m::fabs(m::log10(b / raw))))
        .unwrap_or(p);
    if step < 1.0 {
        (step, 100.0, "cm")
    } else {
        (step, 1.0, "m")
    }
}

/// The picture of `im` with axes in centimetres (metres for a window wider than a few metres).
/// `gray` selects a grayscale map like the paper's.
pub fn render(im: &Image, gray: bool) -> Picture {
    render_with(im, |v| colour(v, gray), |v| colour(v, gray), ["1", "0"])
}

/// The colour of a height `z_m` on the `lo_m..hi_m` scale (inferno, dark at `lo_m`), None where
/// there is no height (NaN): `render_height`'s map, which the viewer's height layer shares.
pub fn height_colour(z_m: f64, lo_m: f64, hi_m: f64) -> Option<[u8; 3]> {
    let span = (hi_m - lo_m).max(1e-9);
    (!z_m.is_nan()).then(|| inferno((z_m - lo_m) / span))
}

/// The grey of a pixel with no height in a height picture.
pub const NO_HEIGHT: [u8; 3] = [200, 200, 200];

/// A height map's picture: z in metres coloured from `lo_m` (dark) to `hi_m` (bright), NaN (no
/// confident height) light grey, the colour bar labelled in centimetres.
pub fn render_height(z: &Image, lo_m: f64, hi_m: f64) -> Picture {
    let cmap = |v: f64| height_colour(v, lo_m, hi_m).unwrap_or(NO_HEIGHT);
    let (top, bottom) = (
        format!("{:.0}cm", hi_m * 100.0),
        format!("{:.0}cm", lo_m * 100.0),
    );
    render_with(z, cmap, inferno, [&top, &bottom])
}

/// The picture of `im` under the colour map `cmap`, with the colour bar's ends labelled `ends`
/// (top, bottom); `bar` colours a fraction 0..1 of the bar.
fn render_with(
    im: &Image,
    cmap: impl Fn(f64) -> [u8; 3],
    bar: impl Fn(f64) -> [u8; 3],
    ends: [&str; 2],
) -> Picture {
    let w = &im.window;
    let scale = (480 / w.cols.max(1)).clamp(1, 8) as i64;
    let (pw, ph) = (w.cols as i64 * scale, w.rows as i64 * scale);
    let (ml, mb, mt, mr) = (44i64, 34i64, 10i64, 40i64);
    let mr = mr.max(28 + 8 * ends.iter().map(|e| e.len() as i64).max().unwrap_or(1));
    let mut img = Picture::filled(
        (ml + pw + mr) as u32,
        (mt + ph + mb) as u32,
        [255, 255, 255],
    );
    for r in 0..w.rows {
        for c in 0..w.cols {
            let col = cmap(im.at(r, c));
            // Far range (last row) at the top.
            let y0 = mt + (w.rows - 1 - r) as i64 * scale;
            for dy in 0..scale {
                for dx in 0..scale {
                    put(&mut img, ml + c as i64 * scale + dx, y0 + dy, col);
                }
            }
        }
    }
    let black = [0, 0, 0];
    // Ticks every 5 cm for a window up to a metre (the acoustic images), else at a round step
    // (1, 2 or 5 times a power of ten) giving about six ticks, labelled in cm below a metre's
    // step and in m from it (radar scenes).
    let (step, unit_scale, unit) = ticks(w);
    let first = |lo: f64| m::ceil(lo / step - 1e-9) as i64;
    let last = |hi: f64| m::floor(hi / step + 1e-9) as i64;
    let label = |k: i64| format!("{}", m::round(k as f64 * step * unit_scale) as i64);
    for k in first(w.x_m[0])..=last(w.x_m[1]) {
        let x = k as f64 * step;
        let px = ml + m::round((x - w.x_m[0]) / w.dx() * scale as f64 + 0.5 * scale as f64) as i64;
        for t in 0..5 {
            put(&mut img, px, mt + ph + t, black);
        }
        let label = label(k);
        text(
            &mut img,
            px - (label.len() as i64 * 4) / 2 * 2,
            mt + ph + 7,
            &label,
            2,
            black,
        );
    }
    for k in first(w.y_m[0])..=last(w.y_m[1]) {
        let y = k as f64 * step;
        let py =
            mt + ph - m::round((y - w.y_m[0]) / w.dy() * scale as f64 + 0.5 * scale as f64) as i64;
        for t in 0..5 {
            put(&mut img, ml - 1 - t, py, black);
        }
        let label = label(k);
        text(
            &mut img,
            ml - 8 - label.len() as i64 * 8,
            py - 5,
            &label,
            2,
            black,
        );
    }
    text(
        &mut img,
        ml + pw - 40,
        mt + ph + 22,
        &format!("x {unit}"),
        2,
        black,
    );
    text(&mut img, 2, mt, "y", 2, black);
    text(&mut img, 2, mt + 12, unit, 2, black);
    // Colour bar on the right, bottom value to top value.
    for py in 0..ph {
        let v = 1.0 - py as f64 / (ph - 1).max(1) as f64;
        for dx in 0..10 {
            put(&mut img, ml + pw + 12 + dx, mt + py, bar(v));
        }
    }
    text(&mut img, ml + pw + 25, mt, ends[0], 2, black);
    text(&mut img, ml + pw + 25, mt + ph - 10, ends[1], 2, black);
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Window;

    #[test]
    fn the_maps_ends_and_bad_values() {
        assert_eq!(colour(0.0, true), [0, 0, 0]);
        assert_eq!(colour(1.0, true), [255, 255, 255]);
        assert_eq!(inferno(0.0), [0, 0, 4]);
        assert_eq!(inferno(1.0), [252, 255, 164]);
        assert_eq!(inferno(2.0), inferno(1.0));
        assert_eq!(inferno(f64::NAN), inferno(0.0));
        assert_eq!(colour(f64::NAN, true), [0, 0, 0]);
        // Perceptual: brightness rises along the map.
        let lum = |c: [u8; 3]| 0.3 * c[0] as f64 + 0.59 * c[1] as f64 + 0.11 * c[2] as f64;
        let l: Vec<f64> = (0..=20).map(|i| lum(inferno(i as f64 / 20.0))).collect();
        assert!(l.windows(2).all(|p| p[1] > p[0]), "{l:?}");
    }

    #[test]
    fn the_picture_puts_far_range_on_top() {
        let w = Window {
            x_m: [-0.2, 0.2],
            y_m: [0.3, 0.5],
            cols: 40,
            rows: 20,
        };
        let mut data = vec![0.0; w.rows * w.cols];
        data[(w.rows - 1) * w.cols] = 1.0; // far row, first column
        let p = render(&Image { window: w, data }, true);
        let scale = 8; // 480 / 40 pixels, at most 8 a cell
        assert_eq!(p.width as usize, 44 + 40 * scale + 40);
        assert_eq!(p.height as usize, 10 + 20 * scale + 34);
        assert_eq!(p.rgb.len(), (p.width * p.height * 3) as usize);
        // The far row's first pixel at the top-left of the plot area, white; below it black.
        assert_eq!(p.at(44 + 1, 10 + 1), [255, 255, 255]);
        assert_eq!(p.at(44 + 1, 10 + scale as u32 + 1), [0, 0, 0]);
    }
}
