//! Minimal `.npy` (NumPy format 1.0) for 2-D little-endian float32 arrays: images and masks.
use crate::wav::AudioError;
use std::path::Path;

/// Writes a rows x cols row-major array as float32 `.npy`.
pub fn write_npy_f32(
    path: &Path,
    rows: usize,
    cols: usize,
    data: &[f32],
) -> Result<(), AudioError> {
    if Some(data.len()) != rows.checked_mul(cols) {
        return Err(AudioError(format!(
            "npy: {} values for a {rows} x {cols} array",
            data.len()
        )));
    }
    let mut header =
        format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    // Pad so that magic (6) + version (2) + length (2) + header + newline is a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 4 * data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, out).map_err(|e| AudioError(format!("{}: {e}", path.display())))
}

/// Reads a 2-D float32 `.npy` written by [`write_npy_f32`] (or NumPy): (rows, cols, data).
pub fn read_npy_f32(path: &Path) -> Result<(usize, usize, Vec<f32>), AudioError> {
    let err = |m: &str| AudioError(format!("{}: {m}", path.display()));
    let b = crate::limits::read_bounded(path, crate::limits::MAX_AUDIO_BYTES, ".npy array")?;
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(err("not a .npy file"));
    }
    let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = std::str::from_utf8(b.get(10..10 + hl).ok_or_else(|| err("truncated header"))?)
        .map_err(|_| err("bad header"))?;
    if !header.contains("'<f4'") || header.contains("'fortran_order': True") {
        return Err(err(
            "only little-endian float32 C-order arrays are supported",
        ));
    }
    let shape = header
        .split("'shape': (")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| err("no shape"))?;
    let dims: Vec<usize> = shape
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    if dims.len() != 2 {
        return Err(err("expected a 2-D array"));
    }
    let body = &b[10 + hl..];
    let want = dims[0].checked_mul(dims[1]).and_then(|n| n.checked_mul(4));
    if want != Some(body.len()) {
        return Err(err("data length does not match the shape"));
    }
    let data = body
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((dims[0], dims[1], data))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_round_trip() {
        let p = std::env::temp_dir().join(format!("aim-npy-{}.npy", std::process::id()));
        let data: Vec<f32> = (0..12).map(|i| i as f32 * 0.5).collect();
        write_npy_f32(&p, 3, 4, &data).unwrap();
        let b = std::fs::read(&p).unwrap();
        assert_eq!((b.len() - 48) % 64, 0);
        assert_eq!(read_npy_f32(&p).unwrap(), (3, 4, data));
    }
}
