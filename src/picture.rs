//! PNG pictures of images: a perceptual colour map (or grayscale), far range at the top, x to the
//! right, tick marks every 5 cm labelled in centimetres, and a colour bar.
use aim_dsp::image::Image;
use image::{Rgb, RgbImage};
use std::path::Path;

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

fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, scale: i64, col: Rgb<u8>) {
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

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A perceptual map (an approximation of matplotlib's "inferno") from 0..1 to RGB.
fn inferno(v: f64) -> Rgb<u8> {
    const STOPS: [[f64; 3]; 6] = [
        [0.0, 0.0, 4.0],
        [40.0, 11.0, 84.0],
        [101.0, 21.0, 110.0],
        [188.0, 55.0, 84.0],
        [249.0, 142.0, 9.0],
        [252.0, 255.0, 164.0],
    ];
    let t = v.clamp(0.0, 1.0) * 5.0;
    let i = (t.floor() as usize).min(4);
    let f = t - i as f64;
    let c = |k: usize| (STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f).round() as u8;
    Rgb([c(0), c(1), c(2)])
}

/// The colour of a value in 0..1: grayscale (as the paper shows images) or the perceptual map.
pub fn colour(v: f64, gray: bool) -> [u8; 3] {
    if gray {
        let g = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        [g, g, g]
    } else {
        inferno(v).0
    }
}

/// Writes `im` as a PNG with axes in centimetres. `gray` selects a grayscale map like the paper's.
pub fn write_png(path: &Path, im: &Image, gray: bool) -> Result<(), String> {
    let w = &im.window;
    let scale = (480 / w.cols.max(1)).clamp(1, 8) as i64;
    let (pw, ph) = (w.cols as i64 * scale, w.rows as i64 * scale);
    let (ml, mb, mt, mr) = (44i64, 34i64, 10i64, 40i64);
    let mut img = RgbImage::from_pixel(
        (ml + pw + mr) as u32,
        (mt + ph + mb) as u32,
        Rgb([255, 255, 255]),
    );
    let cmap = |v: f64| Rgb(colour(v, gray));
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
    let black = Rgb([0, 0, 0]);
    // Ticks every 5 cm, labelled in cm.
    let first = |lo: f64| (lo * 20.0).ceil() as i64;
    for k in first(w.x_m[0])..=((w.x_m[1] * 20.0).floor() as i64) {
        let x = k as f64 / 20.0;
        let px = ml + ((x - w.x_m[0]) / w.dx() * scale as f64 + 0.5 * scale as f64).round() as i64;
        for t in 0..5 {
            put(&mut img, px, mt + ph + t, black);
        }
        let label = format!("{}", k * 5);
        text(
            &mut img,
            px - (label.len() as i64 * 4) / 2 * 2,
            mt + ph + 7,
            &label,
            2,
            black,
        );
    }
    for k in first(w.y_m[0])..=((w.y_m[1] * 20.0).floor() as i64) {
        let y = k as f64 / 20.0;
        let py =
            mt + ph - ((y - w.y_m[0]) / w.dy() * scale as f64 + 0.5 * scale as f64).round() as i64;
        for t in 0..5 {
            put(&mut img, ml - 1 - t, py, black);
        }
        let label = format!("{}", k * 5);
        text(
            &mut img,
            ml - 8 - label.len() as i64 * 8,
            py - 5,
            &label,
            2,
            black,
        );
    }
    text(&mut img, ml + pw - 40, mt + ph + 22, "x cm", 2, black);
    text(&mut img, 2, mt, "y", 2, black);
    text(&mut img, 2, mt + 12, "cm", 2, black);
    // Colour bar 0..1 on the right.
    for py in 0..ph {
        let v = 1.0 - py as f64 / (ph - 1).max(1) as f64;
        for dx in 0..10 {
            put(&mut img, ml + pw + 12 + dx, mt + py, cmap(v));
        }
    }
    text(&mut img, ml + pw + 25, mt, "1", 2, black);
    text(&mut img, ml + pw + 25, mt + ph - 10, "0", 2, black);
    img.save(path)
        .map_err(|e| format!("{}: cannot write PNG ({e})", path.display()))
}
