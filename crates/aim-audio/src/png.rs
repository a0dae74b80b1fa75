//! PNG files of images, behind the default `png` feature: the library's picture
//! (`aim_dsp::image::colormap::render`: colour map, axes, colour bar) encoded with the `image`
//! crate.
//! Written to a temporary name beside the target, then renamed, so a failed write leaves no
//! half file.
use aim_dsp::image::colormap::{render, Picture};
use aim_dsp::image::Image;
use std::io;
use std::path::Path;

/// Writes `pic` as an 8-bit RGB PNG at `path`.
pub fn write_picture(path: &Path, pic: &Picture) -> io::Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    let tmp = path.with_file_name(format!(".{}.tmp.png", name.to_string_lossy()));
    image::save_buffer_with_format(
        &tmp,
        &pic.rgb,
        pic.width,
        pic.height,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io::Error::other(e)
    })?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// Writes `im` as a PNG picture with axes in centimetres (`gray`: the paper's grayscale map).
pub fn write_png(path: &Path, im: &Image, gray: bool) -> io::Result<()> {
    write_picture(path, &render(im, gray))
}

#[cfg(test)]
mod tests {
    use super::*;
    use aim_dsp::geometry::Window;

    #[test]
    fn writes_a_png_that_decodes_to_the_picture() {
        let w = Window {
            x_m: [-0.1, 0.1],
            y_m: [0.3, 0.5],
            cols: 21,
            rows: 11,
        };
        let data = (0..w.rows * w.cols).map(|i| i as f64 / 230.0).collect();
        let im = Image { window: w, data };
        let dir = std::env::temp_dir().join(format!("aim-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("im.png");
        write_png(&p, &im, false).unwrap();
        let back = image::open(&p).unwrap().to_rgb8();
        let pic = render(&im, false);
        assert_eq!((back.width(), back.height()), (pic.width, pic.height));
        assert_eq!(back.into_raw(), pic.rgb);
        // No temporary left beside it; a missing directory is an error, not a panic.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        assert!(write_png(&dir.join("no/such/dir.png"), &im, false).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
