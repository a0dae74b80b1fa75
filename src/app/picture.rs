//! PNG pictures of images for the CLI: the library's picture (`aim_dsp::image::colormap`: colour
//! map or grayscale, far range at the top, ticks every 5 cm in centimetres, a colour bar) written
//! by `aim_audio::png`; errors as the CLI's one-line messages.
use aim_dsp::image::Image;
use std::path::Path;

/// Writes `im` as a PNG with axes in centimetres. `gray` selects a grayscale map like the paper's.
pub fn write_png(path: &Path, im: &Image, gray: bool) -> Result<(), String> {
    aim_audio::png::write_png(path, im, gray)
        .map_err(|e| format!("{}: cannot write PNG ({e})", path.display()))
}
