//! From image values to screen colours: linear or dB with a floor, through the backend's map; the
//! height layer over the intensity image.
use crate::backend::{Backend, Height};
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
    /// The two-mic height layer where a run has one: confident pixels coloured by height over the
    /// grey intensity image.
    pub height: bool,
}

impl Default for Display {
    fn default() -> Self {
        Display {
            db: false,
            floor_db: -30.0,
            gray: false,
            height: false,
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

/// The image as colours, far range (last row) at the top, as `aim process --png` draws it. With
/// `height` (the layer shown, on the image's grid), pixels with a confident height take its
/// colour and the rest the grey intensity image.
pub fn to_colour_image(
    im: &Image,
    d: &Display,
    backend: &dyn Backend,
    height: Option<&Height>,
) -> ColorImage {
    let w = &im.window;
    let height = height.filter(|h| h.map.z_m.len() == w.rows * w.cols);
    let mut pixels = Vec::with_capacity(w.rows * w.cols);
    for r in (0..w.rows).rev() {
        for c in 0..w.cols {
            let v = im.at(r, c);
            let z = height.and_then(|h| h.colour(f64::from(h.map.z_m[r * w.cols + c])));
            let [cr, cg, cb] = if let Some(z) = z {
                z
            } else if v.is_finite() {
                backend.colour(d.level(v), d.gray || height.is_some())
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
            height: false,
        };
        assert!((d.level(1.0) - 1.0).abs() < 1e-12);
        assert!(d.level(10f64.powf(-30.0 / 20.0)).abs() < 1e-9);
        assert_eq!(d.level(0.0), 0.0);
        assert!((d.value_at(0.0) + 30.0).abs() < 1e-12);
        assert!((db(0.1) + 20.0).abs() < 1e-9);
    }
}
