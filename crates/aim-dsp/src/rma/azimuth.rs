//! The steps both formers share: the azimuth spectra of the range spectra and the inverse
//! azimuth transform straight onto the window's columns.
use super::RmaOptions;
use crate::czt::Czt;
use crate::fft::{signed_bin, Fft};
use crate::geometry::{Acquisition, Window};
use crate::scratch::Scratch;
use crate::spectra::RangeSpectra;
use crate::{cis, m, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// The azimuth spectra of every frequency column, referenced to the first chirp's x.
pub(crate) struct Azimuth<'a> {
    /// a[p * n_freq + k].
    pub a: &'a mut [C64],
    /// Azimuth wavenumber of bin p, rad/m.
    pub kx: Vec<f64>,
    /// Azimuth FFT length.
    pub nx: usize,
    /// Chirp spacing, m.
    pub dxa: f64,
}

/// Where the rows of the range spectra were taken: evenly along x from `x_first` (the x of row
/// 0's phase centre) in steps of `spacing_m`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    /// x of row 0, m.
    pub x_first: f64,
    /// Step between rows, m (positive).
    pub spacing_m: f64,
}

impl Line {
    /// The acoustic rig's line: `acq`'s nominal positions, shifted by `x_offset_m`.
    pub(crate) fn of(acq: &Acquisition, x_first: f64) -> Self {
        Line {
            x_first,
            spacing_m: acq.spacing_m(),
        }
    }
}

/// Step 1 of the RMA: zero-padded azimuth FFT of each frequency column, phase-referenced to
/// the line's first x; in `scratch`'s memory (every value is written).
pub(crate) fn azimuth_spectra<'a>(
    s: &RangeSpectra,
    line: Line,
    window: &Window,
    opts: &RmaOptions,
    fft: &mut Fft,
    scratch: &'a mut Scratch,
) -> Azimuth<'a> {
    let (dxa, x_first) = (line.spacing_m, line.x_first);
    let aperture = dxa * (s.n_chirps.max(2) - 1) as f64;
    let extent =
        (window.x_m[1] - window.x_m[0]) + aperture + 2.0 * m::fabs(window.x_m[0] + window.x_m[1]);
    let nx = ((m::ceil(extent * opts.azimuth_pad / dxa)) as usize)
        .max(s.n_chirps)
        .next_power_of_two();
    let kx: Vec<f64> = (0..nx)
        .map(|p| 2.0 * PI * signed_bin(p, nx) / (nx as f64 * dxa))
        .collect();
    let shift_x: Vec<C64> = kx.iter().map(|&k| cis(-k * x_first)).collect();
    let a = scratch.take(nx * s.n_freq); // a[p * n_freq + k]
    let mut col = vec![C64::new(0.0, 0.0); nx];
    for k in 0..s.n_freq {
        col.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
        for (n, v) in col.iter_mut().enumerate().take(s.n_chirps) {
            *v = s.data[n * s.n_freq + k];
        }
        fft.forward(&mut col);
        for p in 0..nx {
            a[p * s.n_freq + k] = col[p] * shift_x[p];
        }
    }
    Azimuth { a, kx, nx, dxa }
}

/// Last step: the inverse azimuth transform of `t` (rows x nx, kx centred at nx/2) straight onto
/// the window's columns, normalised by 1 / (nx nky).
pub(crate) fn inverse_x(
    t: &[C64],
    nx: usize,
    dxa: f64,
    window: &Window,
    nky: usize,
    fft: &mut Fft,
) -> Vec<C64> {
    let (rows, cols) = (window.rows, window.cols);
    let half = nx / 2;
    let mut work = Vec::new();
    let dkx = 2.0 * PI / (nx as f64 * dxa);
    let (x0, dxw) = (window.x(0), window.dx());
    let czt_x = Czt::new(nx, cols, dkx * x0, dkx * dxw, fft);
    let post_x: Vec<C64> = (0..cols)
        .map(|c| cis(-(half as f64) * dkx * (x0 + dxw * c as f64)))
        .collect();
    let mut data = vec![C64::new(0.0, 0.0); rows * cols];
    for r in 0..rows {
        let out = czt_x.run(&t[r * nx..(r + 1) * nx], fft, &mut work);
        for (c, v) in out.into_iter().enumerate() {
            data[r * cols + c] = v * post_x[c];
        }
    }
    let norm = 1.0 / (nx * nky) as f64;
    data.iter_mut().for_each(|v| *v *= norm);
    data
}
