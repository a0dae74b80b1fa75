//! From image values to screen colours: linear or dB with a floor, through the backend's map.
use crate::backend::Backend;
use aim_dsp::image::Image;
use eframe::egui::{Color32, ColorImage};

/// How values are shown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Display {
    /// dB (20 log10 of the magnitude) instead of linear.
    pub db: bool,
    /// The bottom of the dB scale (negative), the colour map's 0.
    pub floor_db: f64,
    /// Grayscale map, as the paper shows images (`aim process --gray`).
    pub gray: bool,
}

impl Default for Display {
    fn default() -> Self {
        Display {
            db: false,
            floor_db: -30.0,
            gray: false,
        }
    }
}

impl Display {
    /// A magnitude (max 1) on the colour map's 0..1.
    pub fn level(&self, v: f64) -> f64 {
        if self.db {
            (1.0 - db(v) / self.floor_db).clamp(0.0, 1.0)
        } else {
            v.clamp(0.0, 1.0)
        }
    }

    /// The value shown at colour-map position t in 0..1 (for the colour bar's labels).
    pub fn value_at(&self, t: f64) -> f64 {
        if self.db {
            self.floor_db * (1.0 - t)
        } else {
            t
        }
    }
}

/// 20 log10 of a magnitude, floored at -200 dB so that zero stays finite.
pub fn db(v: f64) -> f64 {
    20.0 * v.max(1e-10).log10()
}

/// The image as colours, far range (last row) at the top, as `aim process --png` draws it.
pub fn to_colour_image(im: &Image, d: &Display, backend: &dyn Backend) -> ColorImage {
    let w = &im.window;
    let mut pixels = Vec::with_capacity(w.rows * w.cols);
    for r in (0..w.rows).rev() {
        for c in 0..w.cols {
            let v = im.at(r, c);
            let [cr, cg, cb] = if v.is_finite() {
                backend.colour(d.level(v), d.gray)
            } else {
                [255, 0, 255]
            };
            pixels.push(Color32::from_rgb(cr, cg, cb));
        }
    }
    ColorImage::new([w.cols, w.rows], pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn db_scale_maps_floor_to_zero_and_peak_to_one() {
        let d = Display {
            db: true,
            floor_db: -30.0,
            gray: false,
        };
        assert!((d.level(1.0) - 1.0).abs() < 1e-12);
        assert!(d.level(10f64.powf(-30.0 / 20.0)).abs() < 1e-9);
        assert_eq!(d.level(0.0), 0.0);
        assert!((d.value_at(0.0) + 30.0).abs() < 1e-12);
        assert!((db(0.1) + 20.0).abs() < 1e-9);
    }
}
