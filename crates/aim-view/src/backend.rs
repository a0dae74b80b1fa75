//! What the viewer needs from the command line: image a trace as `aim process` does, write the
//! PNG `aim process --png` writes, read an image .npy, and the colour maps.
use crate::settings::Settings;
use aim_dsp::geometry::Window;
use aim_dsp::image::Image;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// One run's result.
#[derive(Debug, Clone)]
pub struct Processed {
    /// The image, normalised to max 1.
    pub image: Image,
    /// `aim process --report`'s JSON.
    pub report: serde_json::Value,
    /// The channel that was imaged (empty for an image file).
    pub samples: Vec<f64>,
    /// Its sample rate, Hz.
    pub sample_rate: f64,
    /// A simulated trace's truth mask on its window.
    pub truth_mask: Option<(Window, Vec<f32>)>,
    /// The two-mic height layer: `Ok(Some)` computed (the run's [`Settings::height`] was on),
    /// `Ok(None)` offered but not computed (the switch was off: the map costs about as much as
    /// the image), or the one line saying why there is none (one channel, no mic positions, an
    /// image file).
    pub height: Result<Option<Height>, String>,
}

impl Processed {
    /// The height layer, when this run computed it.
    pub fn computed_height(&self) -> Option<&Height> {
        self.height.as_ref().ok()?.as_ref()
    }
}

/// The height layer (issue 27, docs/height.md): `aim process --height-npy`'s map on the image's
/// grid and `--height-png`'s colour range.
#[derive(Debug, Clone)]
pub struct Height {
    /// z per pixel (NaN where not confident) and the two-mic coherence.
    pub map: aim_dsp::height::HeightMap,
    /// Colours run from -span_m (dark) to +span_m (bright), as in `--height-png`.
    pub span_m: f64,
}

impl Height {
    /// The colour of height `z_m` under `--height-png`'s map over -span_m..+span_m, or None where
    /// there is no confident height (NaN).
    pub fn colour(&self, z_m: f64) -> Option<[u8; 3]> {
        aim_dsp::image::colormap::height_colour(z_m, -self.span_m, self.span_m)
    }
}

/// The command line's side of the viewer (implemented in the `aim` binary).
pub trait Backend: Send + Sync + 'static {
    /// Images a trace with these settings, or reads an image file; one-line error otherwise.
    /// `cancel` turns true when a newer run supersedes this one: a backend that checks it may
    /// stop early (its result is thrown away either way).
    fn process(&self, s: &Settings, cancel: &Arc<AtomicBool>) -> Result<Processed, String>;
    /// The switches' defaults (the command line's own, so the viewer never keeps a copy); the
    /// trace is empty.
    fn defaults(&self) -> Settings;
    /// Writes the image as `aim process --png` does (`gray`: the grayscale map).
    fn write_png(&self, path: &Path, image: &Image, gray: bool) -> Result<(), String>;
    /// The colour of a value in 0..1 under `aim process`'s map (`gray` or the perceptual one).
    fn colour(&self, v: f64, gray: bool) -> [u8; 3];
    /// What a run is doing beyond imaging, for the status line ("computing height"); the
    /// backend's, so a compare's two sides share it.
    fn phase(&self) -> Option<&'static str> {
        None
    }
}
