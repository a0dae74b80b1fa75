//! Recorded phase histories for `aim image`: NumPy `.npy` arrays (complex64 or complex128 samples,
//! float32 or float64 frequencies, positions and ranges) and MATLAB v5 `.mat` files in the AFRL
//! Gotcha layout (a struct `data` with `fp`, `freq`, `x`, `y`, `z`), read through `matrw`.
use crate::wav::AudioError;
use aim_dsp::C64;
use ndarray::ArrayD;
use ndarray_npy::{ReadNpyError, ReadNpyExt};
use num_complex::Complex;
use std::path::Path;

/// Largest phase-history file read, bytes (the Gotcha sample is 0.4 MB a file).
pub const MAX_HISTORY_BYTES: u64 = 2 << 30;

/// An array read from a file: its shape and its values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Array<T> {
    /// The length of each dimension.
    pub shape: Vec<usize>,
    /// The values, last dimension fastest.
    pub data: Vec<T>,
}

fn err(path: &Path, m: impl std::fmt::Display) -> AudioError {
    AudioError(format!("{}: {m}", path.display()))
}

fn row_major<T: Clone>(a: ArrayD<T>) -> Array<T> {
    let shape = a.shape().to_vec();
    let data = a.iter().cloned().collect();
    Array { shape, data }
}

/// Reads a complex `.npy` (complex64 or complex128, any number of dimensions) as f64 pairs; a
/// real array is refused by name, since real samples are not a phase history.
pub fn read_npy_complex(path: &Path) -> Result<Array<C64>, AudioError> {
    let b = crate::limits::read_bounded(path, MAX_HISTORY_BYTES, ".npy array")?;
    match ArrayD::<Complex<f32>>::read_npy(&b[..]) {
        Ok(a) => {
            let a = row_major(a);
            return Ok(Array {
                shape: a.shape,
                data: a
                    .data
                    .iter()
                    .map(|v| C64::new(f64::from(v.re), f64::from(v.im)))
                    .collect(),
            });
        }
        Err(ReadNpyError::WrongDescriptor(_)) => {}
        Err(e) => return Err(err(path, e)),
    }
    match ArrayD::<Complex<f64>>::read_npy(&b[..]) {
        Ok(a) => Ok(row_major(a)),
        Err(ReadNpyError::WrongDescriptor(d)) => Err(err(
            path,
            format!("the samples must be complex64 or complex128, not {d}"),
        )),
        Err(e) => Err(err(path, e)),
    }
}

/// Reads a real `.npy` (float32 or float64, any number of dimensions) as f64.
pub fn read_npy_real(path: &Path) -> Result<Array<f64>, AudioError> {
    let b = crate::limits::read_bounded(path, MAX_HISTORY_BYTES, ".npy array")?;
    match ArrayD::<f64>::read_npy(&b[..]) {
        Ok(a) => return Ok(row_major(a)),
        Err(ReadNpyError::WrongDescriptor(_)) => {}
        Err(e) => return Err(err(path, e)),
    }
    match ArrayD::<f32>::read_npy(&b[..]) {
        Ok(a) => {
            let a = row_major(a);
            Ok(Array {
                shape: a.shape,
                data: a.data.iter().map(|&v| f64::from(v)).collect(),
            })
        }
        Err(ReadNpyError::WrongDescriptor(d)) => Err(err(
            path,
            format!("the values must be float32 or float64, not {d}"),
        )),
        Err(e) => Err(err(path, e)),
    }
}

/// One AFRL (Gotcha) `.mat` file: `n_pos` rows of `freqs_hz.len()` samples, the positions (m,
/// scene centre at the origin).
#[derive(Debug, Clone, PartialEq)]
pub struct MatHistory {
    /// One row of frequencies per pulse.
    pub samples: Vec<C64>,
    /// The frequency of each column, Hz.
    pub freqs_hz: Vec<f64>,
    /// The antenna at each pulse (x, y, z), m.
    pub positions_m: Vec<[f64; 3]>,
}

/// Reads an AFRL Gotcha `.mat` (MATLAB v5, compressed or not): the struct `data` with fields `fp`
/// (frequencies x pulses, complex), `freq` (Hz), `x`, `y`, `z` (m, one per pulse). The parser
/// runs behind `catch_unwind`: a malformed file is an error line, never a panic.
pub fn read_mat_afrl(path: &Path) -> Result<MatHistory, AudioError> {
    use matrw::MatVariable;
    let b = crate::limits::read_bounded(path, MAX_HISTORY_BYTES, ".mat file")?;
    let parsed = std::panic::catch_unwind(|| matrw::load_matfile_from_u8(&b));
    let mat = match parsed {
        Ok(Ok(m)) => m,
        _ => return Err(err(path, "not a readable MATLAB v5 (.mat) file")),
    };
    let data = &mat["data"];
    if !matches!(data, MatVariable::Structure(_)) {
        return Err(err(path, "no struct `data` (the AFRL layout)"));
    }
    type Parts = (Vec<usize>, Vec<f64>, Option<Vec<f64>>);
    // Real and imaginary parts of a numeric field, column-major, in f64.
    let numeric = |name: &str| -> Result<Parts, AudioError> {
        let v = &data[name];
        if !matches!(v, MatVariable::NumericArray(_)) {
            return Err(err(path, format!("no numeric field `data.{name}`")));
        }
        let wide = |x: Vec<f32>| x.into_iter().map(f64::from).collect::<Vec<f64>>();
        let complex = v.is_complex() == Some(true);
        let (re, im) = match v.numeric_type() {
            Some(matrw::MatlabType::F64(_)) => (
                v.to_vec::<f64>(),
                complex.then(|| v.comp_to_vec::<f64>()).flatten(),
            ),
            Some(matrw::MatlabType::F32(_)) => (
                v.to_vec::<f32>().map(wide),
                complex.then(|| v.comp_to_vec::<f32>().map(wide)).flatten(),
            ),
            _ => (None, None),
        };
        let re = re.ok_or_else(|| err(path, format!("`data.{name}` is not float32 or float64")))?;
        Ok((v.dim(), re, im))
    };
    let real = |name: &str| numeric(name).map(|(_, re, _)| re);
    let freqs_hz = real("freq")?;
    let (x, y, z) = (real("x")?, real("y")?, real("z")?);
    let n_pos = x.len();
    if y.len() != n_pos || z.len() != n_pos {
        return Err(err(
            path,
            "`data.x`, `data.y` and `data.z` differ in length",
        ));
    }
    let (dim, re, im) = numeric("fp")?;
    let n_freq = freqs_hz.len();
    if dim.len() != 2 || dim[0] != n_freq || dim[1] != n_pos || re.len() != n_freq * n_pos {
        return Err(err(
            path,
            format!("`data.fp` is {dim:?}, not {n_freq} frequencies x {n_pos} pulses"),
        ));
    }
    let im = im.unwrap_or_else(|| vec![0.0; re.len()]);
    // MATLAB is column-major: fp(k, n) is element k + n * n_freq, which is already one row of
    // frequencies per pulse.
    let samples = re.iter().zip(&im).map(|(&a, &b)| C64::new(a, b)).collect();
    let positions_m = (0..n_pos).map(|n| [x[n], y[n], z[n]]).collect();
    Ok(MatHistory {
        samples,
        freqs_hz,
        positions_m,
    })
}

/// Writes a float32 `.npy` of any shape (row-major `data`).
pub fn write_npy_real(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), AudioError> {
    write_nd(path, shape, data)
}

/// Writes a complex64 `.npy` of any shape (row-major `data`, rounded to f32 pairs).
pub fn write_npy_complex(path: &Path, shape: &[usize], data: &[C64]) -> Result<(), AudioError> {
    let c: Vec<Complex<f32>> = data
        .iter()
        .map(|v| Complex::new(v.re as f32, v.im as f32))
        .collect();
    write_nd(path, shape, &c)
}

fn write_nd<T: ndarray_npy::WritableElement>(
    path: &Path,
    shape: &[usize],
    data: &[T],
) -> Result<(), AudioError> {
    use ndarray_npy::WriteNpyExt;
    use std::io::Write;
    let v = ndarray::ArrayViewD::from_shape(ndarray::IxDyn(shape), data)
        .map_err(|_| err(path, format!("{} values for shape {shape:?}", data.len())))?;
    let f = std::fs::File::create(path).map_err(|e| err(path, e))?;
    let mut w = std::io::BufWriter::new(f);
    v.write_npy(&mut w).map_err(|e| err(path, e))?;
    w.flush().map_err(|e| err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("aim-history-{}-{name}", std::process::id()))
    }

    #[test]
    fn complex_and_real_npy_round_trip_and_wrong_dtypes_are_named() {
        let (pc, pr) = (tmp("c.npy"), tmp("r.npy"));
        let c: Vec<C64> = (0..6).map(|i| C64::new(i as f64, -(i as f64))).collect();
        write_npy_complex(&pc, &[2, 3], &c).unwrap();
        let back = read_npy_complex(&pc).unwrap();
        assert_eq!(back.shape, vec![2, 3]);
        assert_eq!(back.data[4], C64::new(4.0, -4.0));
        write_npy_real(&pr, &[3], &[1.0, 2.5, -3.0]).unwrap();
        assert_eq!(read_npy_real(&pr).unwrap().data, vec![1.0, 2.5, -3.0]);
        let e = read_npy_complex(&pr).unwrap_err().to_string();
        assert!(e.contains("complex64 or complex128"), "{e}");
        let e = read_npy_real(&pc).unwrap_err().to_string();
        assert!(e.contains("float32 or float64"), "{e}");
        let _ = std::fs::remove_file(&pc);
        let _ = std::fs::remove_file(&pr);
    }

    #[test]
    fn a_file_that_is_not_a_mat_file_is_an_error() {
        let p = tmp("bad.mat");
        std::fs::write(&p, b"MATLAB 5.0 MAT-file, but nothing after it").unwrap();
        assert!(read_mat_afrl(&p).is_err());
        let _ = std::fs::remove_file(&p);
    }
}
