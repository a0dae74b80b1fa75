//! The Range Migration Algorithm (omega-k) for a straight, evenly sampled aperture.
//!
//! From range spectra S(n, f) (phase -2kR): azimuth FFT to S(kx, f); matched filter e^{j ky r0} with
//! ky = sqrt(4k^2 - kx^2) (evanescent part dropped); Stolt interpolation onto a uniform ky grid; and a
//! 2-D inverse transform, evaluated directly on the requested window's pixel centres (a separable DFT,
//! so the output needs no further interpolation).
use crate::czt::Czt;
use crate::fft::{signed_bin, Fft};
use crate::geometry::{Acquisition, Window};
use crate::image::ComplexImage;
use crate::interp::linear_c;
use crate::spectra::RangeSpectra;
use crate::{cis, m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// Knobs of the RMA; the defaults suit the paper's geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RmaOptions {
    /// Azimuth FFT length as a multiple of the aperture-plus-window extent (zero padding).
    pub azimuth_pad: f64,
    /// Unambiguous range extent of the Stolt grid, m (must exceed the span the low-pass keeps).
    pub range_extent_m: f64,
    /// Offset of the aperture centre along x, m (non-zero for a sub-aperture).
    pub x_offset_m: f64,
    /// With a mic offset: the exact bistatic former ([`crate::bistatic`]); false gives the
    /// former midpoint approximation (the monostatic RMA at the speaker-mic midpoint), for comparison.
    pub bistatic_exact: bool,
}

impl Default for RmaOptions {
    fn default() -> Self {
        RmaOptions {
            azimuth_pad: 1.5,
            range_extent_m: 1.2,
            x_offset_m: 0.0,
            bistatic_exact: true,
        }
    }
}

/// Forms the image of `s` (chirps evenly spaced from -L/2 to +L/2) on `window`.
pub fn rma(
    s: &RangeSpectra,
    acq: &Acquisition,
    window: &Window,
    opts: &RmaOptions,
    fft: &mut Fft,
) -> Result<ComplexImage, DspError> {
    window.validate()?;
    acq.validate()?;
    if s.n_chirps < 2 || s.n_freq < 2 || s.n_chirps != acq.n_chirps {
        return Err(DspError::TooShort(
            "RMA needs at least 2 chirps and 2 frequencies".into(),
        ));
    }
    if acq.mic_offset_m != [0.0, 0.0] && opts.bistatic_exact {
        return crate::bistatic::rma_bistatic(s, acq, window, opts, fft);
    }
    let c = acq.sound_speed;
    // Monostatic (or the midpoint approximation): the phase centre halfway between speaker and mic.
    let x_first = acq.nominal_x(0) + 0.5 * acq.mic_offset_m[0] + opts.x_offset_m;
    let Azimuth { a, kx, nx, dxa } = azimuth_spectra(s, acq, window, x_first, opts, fft);
    // 2 + 3. Matched filter and Stolt interpolation onto a uniform ky grid.
    let kk = |f: f64| 4.0 * PI * f / c;
    let f_lo = s.freq(0);
    let f_hi = s.freq(s.n_freq - 1);
    let r0 = acq.range_m;
    // Lowest ky that carries signal: the widest angle from the aperture to the window.
    let dxmax = (window.x_m[1] - x_first).max(x_first + acq.aperture_m - window.x_m[0]);
    let cos_min = window.y_m[0] / m::sqrt(dxmax * dxmax + window.y_m[0] * window.y_m[0]);
    let ky_lo = kk(f_lo) * cos_min * 0.98;
    let ky_hi = kk(f_hi);
    let dky_max = 2.0 * PI / opts.range_extent_m;
    let nky = (m::ceil((ky_hi - ky_lo) / dky_max) as usize + 1).max(8);
    let dky = (ky_hi - ky_lo) / (nky - 1) as f64;
    let mut st = vec![C64::new(0.0, 0.0); nx * nky]; // st[p * nky + q]
    let mf: Vec<C64> = (0..nky)
        .map(|q| cis((ky_lo + dky * q as f64) * r0))
        .collect();
    let kk0 = kk(f_lo);
    let dkk = kk(s.df);
    for p in 0..nx {
        let kx2 = kx[p] * kx[p];
        let row = &a[p * s.n_freq..(p + 1) * s.n_freq];
        for q in 0..nky {
            let ky = ky_lo + dky * q as f64;
            let kkq = m::sqrt(ky * ky + kx2);
            let v = linear_c(row, kk0, dkk, kkq);
            if v.re != 0.0 || v.im != 0.0 {
                st[p * nky + q] = v * mf[q];
            }
        }
    }
    // 4. Inverse 2-D transform straight onto the window's pixel centres,
    // image(x, y) = sum_p sum_q F e^{j(kx x + ky (y - r0))}, as two zoom DFTs.
    let rows = window.rows;
    let (y0, dy) = (window.y(0) - r0, window.dy());
    let czt_y = Czt::new(nky, rows, dky * y0, dky * dy, fft);
    let post_y: Vec<C64> = (0..rows)
        .map(|r| cis(ky_lo * (y0 + dy * r as f64)))
        .collect();
    let mut work = Vec::new();
    // t[r * nx + p'] with p' = p_signed + nx/2, so kx = (p' - nx/2) dkx.
    let half = nx / 2;
    let mut t = vec![C64::new(0.0, 0.0); rows * nx];
    for p in 0..nx {
        let srow = &st[p * nky..(p + 1) * nky];
        if srow.iter().all(|v| v.re == 0.0 && v.im == 0.0) {
            continue;
        }
        let out = czt_y.run(srow, fft, &mut work);
        let pp = (p + half) % nx;
        for (r, v) in out.into_iter().enumerate() {
            t[r * nx + pp] = v * post_y[r];
        }
    }
    let data = inverse_x(&t, nx, dxa, window, nky, fft);
    Ok(ComplexImage {
        window: *window,
        data,
    })
}

/// The azimuth spectra of every frequency column, referenced to the first chirp's x.
pub(crate) struct Azimuth {
    /// a[p * n_freq + k].
    pub a: Vec<C64>,
    /// Azimuth wavenumber of bin p, rad/m.
    pub kx: Vec<f64>,
    /// Azimuth FFT length.
    pub nx: usize,
    /// Chirp spacing, m.
    pub dxa: f64,
}

/// Step 1 of the RMA: zero-padded azimuth FFT of each frequency column, phase-referenced to
/// `x_first` (the x of chirp 0's phase centre).
pub(crate) fn azimuth_spectra(
    s: &RangeSpectra,
    acq: &Acquisition,
    window: &Window,
    x_first: f64,
    opts: &RmaOptions,
    fft: &mut Fft,
) -> Azimuth {
    let dxa = acq.spacing_m();
    let extent = (window.x_m[1] - window.x_m[0])
        + acq.aperture_m
        + 2.0 * m::fabs(window.x_m[0] + window.x_m[1]);
    let nx = ((m::ceil(extent * opts.azimuth_pad / dxa)) as usize)
        .max(s.n_chirps)
        .next_power_of_two();
    let kx: Vec<f64> = (0..nx)
        .map(|p| 2.0 * PI * signed_bin(p, nx) / (nx as f64 * dxa))
        .collect();
    let shift_x: Vec<C64> = kx.iter().map(|&k| cis(-k * x_first)).collect();
    let mut a = vec![C64::new(0.0, 0.0); nx * s.n_freq]; // a[p * n_freq + k]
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
