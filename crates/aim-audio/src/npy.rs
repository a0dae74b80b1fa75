//! `.npy` files of images and masks through `ndarray-npy` (NumPy's format, read by `numpy.load`):
//! 2-D float32, C order. Reading is bounded ([`crate::limits::MAX_AUDIO_BYTES`]) and views the
//! file's bytes before copying them, so a header that claims more data than the file holds is an
//! error, never an allocation.
use crate::wav::AudioError;
use ndarray::{Array2, ArrayView2};
use ndarray_npy::{ViewNpyError, ViewNpyExt, WriteNpyExt};
use std::io::{BufWriter, Write};
use std::path::Path;

/// Writes a rows x cols array as float32 `.npy`.
pub fn write_npy(path: &Path, a: &ArrayView2<'_, f32>) -> Result<(), AudioError> {
    let err = |e: &dyn std::fmt::Display| AudioError(format!("{}: {e}", path.display()));
    let f = std::fs::File::create(path).map_err(|e| err(&e))?;
    let mut w = BufWriter::new(f);
    a.write_npy(&mut w).map_err(|e| err(&e))?;
    w.flush().map_err(|e| err(&e))
}

/// Writes a rows x cols row-major slice as float32 `.npy` ([`write_npy`] of its view).
pub fn write_npy_f32(
    path: &Path,
    rows: usize,
    cols: usize,
    data: &[f32],
) -> Result<(), AudioError> {
    let v = ArrayView2::from_shape((rows, cols), data).map_err(|_| {
        AudioError(format!(
            "npy: {} values for a {rows} x {cols} array",
            data.len()
        ))
    })?;
    write_npy(path, &v)
}

/// Reads a 2-D float32 `.npy` (ours or NumPy's, C or Fortran order).
pub fn read_npy(path: &Path) -> Result<Array2<f32>, AudioError> {
    let err = |m: &dyn std::fmt::Display| AudioError(format!("{}: {m}", path.display()));
    let b = crate::limits::read_bounded(path, crate::limits::MAX_AUDIO_BYTES, ".npy array")?;
    match ArrayView2::<f32>::view_npy(&b) {
        Ok(v) => Ok(v.to_owned()),
        Err(ViewNpyError::MisalignedData) => {
            // The data start must be 4-byte aligned to be viewed: copy to an aligned start.
            let mut a: Vec<u8> = Vec::with_capacity(b.len() + 16);
            let pad = (16 - (a.as_ptr() as usize + 10) % 16) % 16;
            a.resize(pad, 0);
            a.extend_from_slice(&b);
            ArrayView2::<f32>::view_npy(&a[pad..])
                .map(|v| v.to_owned())
                .map_err(|e| err(&e))
        }
        Err(e) => Err(err(&e)),
    }
}

/// [`read_npy`] as (rows, cols, row-major data).
pub fn read_npy_f32(path: &Path) -> Result<(usize, usize, Vec<f32>), AudioError> {
    let a = read_npy(path)?;
    let (r, c) = a.dim();
    let data = if a.is_standard_layout() {
        a.into_raw_vec_and_offset().0
    } else {
        a.iter().copied().collect()
    };
    Ok((r, c, data))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("aim-npy-{}-{name}.npy", std::process::id()))
    }

    #[test]
    fn npy_round_trip() {
        let p = tmp("rt");
        let data: Vec<f32> = (0..12).map(|i| i as f32 * 0.5).collect();
        write_npy_f32(&p, 3, 4, &data).unwrap();
        let b = std::fs::read(&p).unwrap();
        // NumPy's layout: magic, version 1.0, a header padded so the data start is aligned.
        assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
        assert_eq!((b.len() - 4 * 12) % 16, 0);
        assert_eq!(read_npy_f32(&p).unwrap(), (3, 4, data));
        assert!(write_npy_f32(&p, 3, 5, &[0.0; 12]).is_err());
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn a_header_claiming_more_than_the_file_is_an_error() {
        let p = tmp("huge");
        let h = "{'descr': '<f4', 'fortran_order': False, 'shape': (4000000000000000000, 2), }";
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        let pad = 64 - (10 + h.len() + 1) % 64;
        let header = format!("{h}{}\n", " ".repeat(pad));
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        b.extend_from_slice(&[0u8; 64]);
        std::fs::write(&p, b).unwrap();
        let e = read_npy_f32(&p).unwrap_err().to_string();
        assert!(e.contains("aim-npy-"), "{e}");
        let _ = std::fs::remove_file(&p);
    }
}
