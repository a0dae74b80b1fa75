//! The Range Migration Algorithm (omega-k) for a straight, evenly sampled aperture.
//!
//! From range spectra S(n, f) (phase -2kR): azimuth FFT to S(kx, f); matched filter e^{j ky r0} with
//! ky = sqrt(4k^2 - kx^2) (evanescent part dropped); Stolt interpolation onto a uniform ky grid; and a
//! 2-D inverse transform, evaluated directly on the requested window's pixel centres (a separable DFT,
//! so the output needs no further interpolation).
mod azimuth;
pub mod bistatic;
pub mod history;
mod options;

pub use history::{linear_aperture, rma_history, LinearAperture};
pub use options::RmaOptions;

use crate::czt::Czt;
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::image::ComplexImage;
use crate::interp::linear_c;
use crate::scratch::Scratch;
use crate::spectra::RangeSpectra;
use crate::{cis, m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use azimuth::{azimuth_spectra, inverse_x, Azimuth, Line};
use core::f64::consts::PI;

/// The uniform ky grid of the Stolt step: `n` wavenumbers from `lo` in steps of `step`, rad/m.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KyGrid {
    pub lo: f64,
    pub step: f64,
    pub n: usize,
}

/// The ranges [`inverse_y`] evaluates, relative to the matched range r0.
pub(crate) enum RangeRows<'a> {
    /// `rows` ranges from `y0` in steps of `dy`: one zoom DFT per kx.
    Even { y0: f64, dy: f64, rows: usize },
    /// Any ranges (a plane off the line, a window across it): a direct sum.
    At(&'a [f64]),
}

/// The inverse range transform of the Stolt grid `st` (nx rows of `ky.n`) onto `rows`:
/// t[r * nx + p'] = sum_q st[p, q] e^{j ky_q y_r}, p' = p + nx/2 (mod nx) so that kx comes out
/// centred for [`inverse_x`].
pub(crate) fn inverse_y(
    st: &[C64],
    nx: usize,
    ky: KyGrid,
    rows: RangeRows,
    fft: &mut Fft,
) -> Vec<C64> {
    let kyq = |q: usize| ky.lo + ky.step * q as f64;
    let (n_rows, czt, table) = match rows {
        RangeRows::Even { y0, dy, rows } => {
            let czt_y = Czt::new(ky.n, rows, ky.step * y0, ky.step * dy, fft);
            let post: Vec<C64> = (0..rows)
                .map(|r| cis(ky.lo * (y0 + dy * r as f64)))
                .collect();
            (rows, Some((czt_y, post)), Vec::new())
        }
        RangeRows::At(ys) => {
            let e: Vec<C64> = ys
                .iter()
                .flat_map(|&y| (0..ky.n).map(move |q| cis(kyq(q) * y)))
                .collect();
            (ys.len(), None, e)
        }
    };
    let mut work = Vec::new();
    let half = nx / 2;
    let mut t = vec![C64::new(0.0, 0.0); n_rows * nx];
    for p in 0..nx {
        let srow = &st[p * ky.n..(p + 1) * ky.n];
        if srow.iter().all(|v| v.re == 0.0 && v.im == 0.0) {
            continue;
        }
        let pp = (p + half) % nx;
        match &czt {
            Some((czt_y, post)) => {
                let out = czt_y.run(srow, fft, &mut work);
                for (r, v) in out.into_iter().enumerate() {
                    t[r * nx + pp] = v * post[r];
                }
            }
            None => {
                // Only the ky span this kx row's band reaches (about half the grid at radar
                // bands) is summed.
                let nz = |v: &C64| v.re != 0.0 || v.im != 0.0;
                let a = srow.iter().position(nz).unwrap_or(0);
                let b = srow.iter().rposition(nz).map_or(0, |b| b + 1);
                for (r, e) in table.chunks(ky.n).enumerate() {
                    t[r * nx + pp] = srow[a..b].iter().zip(&e[a..b]).map(|(x, y)| x * y).sum();
                }
            }
        }
    }
    t
}

/// Forms the image of `s` (chirps evenly spaced from -L/2 to +L/2) on `window`.
pub fn rma(
    s: &RangeSpectra,
    acq: &Acquisition,
    window: &Window,
    opts: &RmaOptions,
    fft: &mut Fft,
) -> Result<ComplexImage, DspError> {
    rma_in(s, acq, window, opts, fft, &mut [])
}

/// [`rma`] with its azimuth spectra in `spare` where it is long enough (memory the caller has
/// already touched and no longer needs; its contents are overwritten): the same image.
pub(crate) fn rma_in(
    s: &RangeSpectra,
    acq: &Acquisition,
    window: &Window,
    opts: &RmaOptions,
    fft: &mut Fft,
    spare: &mut [C64],
) -> Result<ComplexImage, DspError> {
    window.validate()?;
    acq.validate()?;
    if s.n_chirps < 2 || s.n_freq < 2 || s.n_chirps != acq.n_chirps {
        return Err(DspError::TooShort(
            "RMA needs at least 2 chirps and 2 frequencies".into(),
        ));
    }
    if acq.mic_offset_m != [0.0, 0.0] && opts.bistatic_exact {
        return bistatic::rma_bistatic(s, acq, window, opts, fft);
    }
    let c = acq.sound_speed;
    // Monostatic (or the midpoint approximation): the phase centre halfway between speaker and mic.
    let x_first = acq.nominal_x(0) + 0.5 * acq.mic_offset_m[0] + opts.x_offset_m;
    let mut scratch = Scratch::new(spare, 0);
    let Azimuth { a, kx, nx, dxa } =
        azimuth_spectra(s, Line::of(acq, x_first), window, opts, fft, &mut scratch);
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
    let ky = KyGrid {
        lo: ky_lo,
        step: dky,
        n: nky,
    };
    let rows = RangeRows::Even {
        y0: window.y(0) - r0,
        dy: window.dy(),
        rows: window.rows,
    };
    let t = inverse_y(&st, nx, ky, rows, fft);
    let data = inverse_x(&t, nx, dxa, window, nky, fft);
    Ok(ComplexImage {
        window: *window,
        data,
    })
}
