//! PNG files of images, behind the default `png` feature: the library's picture
//! (`aim_dsp::image::colormap::render`: colour map, axes, colour bar) encoded with the `image`
//! crate.
//! Written to a temporary name beside the target, then renamed, so a failed write leaves no
//! half file.
use aim_dsp::image::colormap::{render, Picture};
use aim_dsp::image::Image;
use std::io;
use std::path::Path;

/// Writes `pic` as an 8-bit RGB PNG at `path`: encoded in memory, then written with every write
/// and flush checked; a regular file through a temporary renamed into place, a device or FIFO
/// ([`crate::temp::is_special`]) directly.
pub fn write_picture(path: &Path, pic: &Picture) -> io::Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    let mut bytes = Vec::new();
    image::write_buffer_with_format(
        &mut io::Cursor::new(&mut bytes),
        &pic.rgb,
        pic.width,
        pic.height,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(io::Error::other)?;
    if crate::temp::is_special(path) {
        return crate::temp::write_all(path, &bytes);
    }
    let tmp = path.with_file_name(format!(".{}.tmp.png", name.to_string_lossy()));
    crate::temp::write_all(&tmp, &bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .inspect_err(|_| {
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

    /// A PNG named `/dev/full` is written directly and its ENOSPC reported; the device stays a
    /// device (the old temporary-and-rename replaced it with a regular file when run as root).
    #[cfg(target_os = "linux")]
    #[test]
    fn a_full_device_is_an_error_and_stays_a_device() {
        let w = Window {
            x_m: [-0.1, 0.1],
            y_m: [0.3, 0.5],
            cols: 4,
            rows: 3,
        };
        let im = Image {
            window: w,
            data: vec![0.5; 12],
        };
        let e = write_png(Path::new("/dev/full"), &im, false).unwrap_err();
        assert_eq!(e.raw_os_error(), Some(28), "{e}");
        assert!(crate::temp::is_special(Path::new("/dev/full")));
        write_png(Path::new("/dev/null"), &im, true).unwrap();
    }
}
