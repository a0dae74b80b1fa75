//! The point response, the paper's way: a unit point through the measured response, on the data's
//! grid ([`point_spectra`] in closed form, [`point_recording`] rendered), and the kernels the
//! Lasso takes from its image ([`kernel_of`], [`kernel_2d_of`], [`point_kernel`]).
use super::config::{FocusConfig, KernelMode};
use crate::geometry::{Acquisition, Window};
use crate::image::ComplexImage;
use crate::lasso::Kernel2d;
use crate::response::Response;
use crate::spectra::RangeSpectra;
use crate::{m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// A point response of either model, with its centre.
#[derive(Debug, Clone, PartialEq)]
pub enum PointKernel {
    /// 1-D: taps along y and the centre tap.
    Column(Vec<C64>, usize),
    /// 2-D.
    TwoD(Kernel2d),
}

impl PointKernel {
    /// The column through the centre (the whole kernel in 1-D) and its centre tap.
    pub fn centre_column(&self) -> (Vec<C64>, usize) {
        match self {
            PointKernel::Column(k, c) => (k.clone(), *c),
            PointKernel::TwoD(k) => (
                (0..k.rows)
                    .map(|r| k.data[r * k.cols + k.centre_c])
                    .collect(),
                k.centre_r,
            ),
        }
    }
}

/// A unit point's echo seen from a speaker at `spk`: two-way path R_tx + R_rx (speaker to point to
/// mic, the mic offset from `acq`), m, and amplitude 1 / (R_tx R_rx), as the simulator writes it.
fn echo_of(acq: &Acquisition, spk: [f64; 2], point: [f64; 2]) -> (f64, f64) {
    let d = |q: [f64; 2]| {
        let (dx, dy) = (q[0] - point[0], q[1] - point[1]);
        m::sqrt(dx * dx + dy * dy)
    };
    let rt = d(spk);
    let rr = d([spk[0] + acq.mic_offset_m[0], spk[1] + acq.mic_offset_m[1]]);
    (rt + rr, 1.0 / (rt * rr).max(1e-6))
}

/// Range spectra of one unit point at `point` (x, y), on the frequency grid of `like`, seen from the
/// nominal positions of `acq` through `resp` (the chirp's taper included).
pub fn point_spectra(
    resp: &Response,
    acq: &Acquisition,
    like: &RangeSpectra,
    point: [f64; 2],
) -> Result<RangeSpectra, DspError> {
    resp.validate()?;
    if like.n_chirps != acq.n_chirps || like.n_freq == 0 {
        return Err(DspError::InvalidParameter(
            "point spectra need the data's chirp count and a frequency grid".into(),
        ));
    }
    let ch = acq.chirp;
    let k_rate = ch.rate();
    let c = acq.sound_speed;
    let weights: Vec<C64> = (0..like.n_freq)
        .map(|k| {
            let f = like.freq(k);
            resp.h(f) * ch.envelope((f - ch.f0) / k_rate)
        })
        .collect();
    let pos = acq.nominal_positions();
    let mut data = vec![C64::new(0.0, 0.0); like.n_chirps * like.n_freq];
    for (n, p) in pos.iter().enumerate() {
        let (path, amp) = echo_of(acq, *p, point);
        for k in 0..like.n_freq {
            let ph = -2.0 * PI * like.freq(k) * path / c;
            data[n * like.n_freq + k] = weights[k] * C64::new(m::cos(ph), m::sin(ph)) * amp;
        }
    }
    Ok(RangeSpectra {
        data,
        ..like.clone()
    })
}

/// The recording a unit point at `point` would give: each chirp's echo delayed by its exact two-way
/// path and scaled by 1 / (R_tx R_rx), as the simulator renders an echo, then filtered through
/// `resp` as a real device filters everything it plays and records. Dechirped and imaged like the
/// data, it is the paper's "point simulated through the response". Unlike [`point_spectra`] (the
/// closed form) it carries the finite chirp's spectral ripple at the band edges, which the data
/// carry too: with it the focused point's sidelobes fall 9 dB further (docs/focus.md).
pub fn point_recording(
    resp: &Response,
    acq: &Acquisition,
    start_s: f64,
    positions: &[[f64; 2]],
    point: [f64; 2],
    len: usize,
) -> Result<Vec<f64>, DspError> {
    resp.validate()?;
    if !(start_s.is_finite() && point[0].is_finite() && point[1].is_finite()) {
        return Err(DspError::NonFinite);
    }
    let fs = acq.sample_rate;
    let c = acq.sound_speed;
    let mut out = vec![0.0; len];
    for (n, p) in positions.iter().enumerate() {
        let (path, amp) = echo_of(acq, *p, point);
        let t = start_s + n as f64 * acq.period_s + path / c;
        acq.chirp
            .add_delayed_as(acq.sweep(n), &mut out, fs, t, acq.sign(n) * amp);
    }
    crate::response::apply_response(resp, &out, fs)
}

/// The pixel centre nearest the window centre, where the point for the point response is placed.
pub fn centre_pixel(w: &Window) -> (usize, usize, [f64; 2]) {
    let (r, c) = (w.rows / 2, w.cols / 2);
    (r, c, [w.x(c), w.y(r)])
}

/// Kernel taps for a band of `band_hz` on rows `dy` apart: 2 * half + 1, half = half_cells range
/// cells, at least 3 rows and at most rows - 1.
pub fn taps_for(band_hz: f64, c: f64, dy: f64, half_cells: f64, rows: usize) -> usize {
    let cell = c / (2.0 * band_hz.max(1.0));
    let half = m::ceil(half_cells.max(0.5) * cell / dy) as usize;
    let half = half.clamp(1, (rows.saturating_sub(1) / 2).max(1));
    2 * half + 1
}

/// Band covered by a spectra grid, Hz.
pub fn band_of(s: &RangeSpectra) -> f64 {
    s.df * s.n_freq as f64
}

/// The point response for one look: `point_image` is the former's image of a unit point at
/// [`centre_pixel`]; returns (kernel, centre) with `taps` taps, the column through the point's
/// own pixel with the centre tap on it.
///
/// The centre is the pixel where the point *is*, not the brightest pixel of its image: the Lasso
/// puts a spike where the kernel's centre tap fits, so a kernel centred on a sidelobe or on one
/// half of a split main lobe (a notch splits it, and which half is brighter depends on the grid)
/// moves every focused point by that offset. Scaled to peak magnitude 1 with the centre's phase
/// (the paper's lambda assumes a kernel of peak 1); for a real-gain response the centre is the
/// peak, and this is the centre-tap-1 kernel.
pub fn kernel_of(point_image: &ComplexImage, taps: usize) -> Result<(Vec<C64>, usize), DspError> {
    let w = &point_image.window;
    let (r0, c0, _) = centre_pixel(w);
    kernel_at(point_image, r0, c0, taps)
}

/// [`kernel_of`] for a point at pixel (`r0`, `c0`).
pub fn kernel_at(
    point_image: &ComplexImage,
    r0: usize,
    c0: usize,
    taps: usize,
) -> Result<(Vec<C64>, usize), DspError> {
    let w = &point_image.window;
    let img = &point_image.data;
    if w.rows == 0 || w.cols == 0 || w.rows.checked_mul(w.cols) != Some(img.len()) {
        return Err(DspError::InvalidParameter(
            "point image size does not match rows x cols".into(),
        ));
    }
    if taps % 2 != 1 || r0 >= w.rows || c0 >= w.cols {
        return Err(DspError::InvalidParameter(alloc::format!(
            "kernel taps must be odd and the point inside the image (got {taps} at {r0}, {c0})"
        )));
    }
    crate::error::check_finite_c(img)?;
    let half = taps / 2;
    let k: Vec<C64> = (0..taps)
        .map(|t| {
            let r = r0 as isize + t as isize - half as isize;
            if (0..w.rows as isize).contains(&r) {
                img[r as usize * w.cols + c0]
            } else {
                C64::new(0.0, 0.0)
            }
        })
        .collect();
    let peak = k.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let centre = k[half];
    if !(peak > 0.0) || centre.norm() < 1e-6 * peak {
        return Err(DspError::NoSignal(
            "the point response is zero at the point".into(),
        ));
    }
    let scale = centre / centre.norm() * peak;
    Ok((k.into_iter().map(|v| v / scale).collect(), half))
}

/// The 2-D point response: `taps x taps_x` pixels of the point image centred on its brightest
/// pixel (zero beyond the image), scaled so the centre is 1 + 0i. Both counts must be odd.
pub fn kernel_2d_of(
    point_image: &ComplexImage,
    taps: usize,
    taps_x: usize,
) -> Result<Kernel2d, DspError> {
    let w = &point_image.window;
    let img = &point_image.data;
    if w.rows == 0 || w.cols == 0 || w.rows.checked_mul(w.cols) != Some(img.len()) {
        return Err(DspError::InvalidParameter(
            "point image size does not match rows x cols".into(),
        ));
    }
    if taps % 2 != 1 || taps_x % 2 != 1 {
        return Err(DspError::InvalidParameter(alloc::format!(
            "kernel taps must be odd (got {taps} x {taps_x})"
        )));
    }
    crate::error::check_finite_c(img)?;
    let peak = (0..img.len()).fold(0, |b, i| if img[i].norm() > img[b].norm() { i } else { b });
    let (r0, c0) = ((peak / w.cols) as isize, (peak % w.cols) as isize);
    let c_val = img[peak];
    if c_val.norm() == 0.0 {
        return Err(DspError::NoSignal(
            "the point response is zero at its centre".into(),
        ));
    }
    let (hr, hc) = ((taps / 2) as isize, (taps_x / 2) as isize);
    let mut data = Vec::with_capacity(taps * taps_x);
    for a in 0..taps as isize {
        for b in 0..taps_x as isize {
            let (r, c) = (r0 + a - hr, c0 + b - hc);
            data.push(
                if (0..w.rows as isize).contains(&r) && (0..w.cols as isize).contains(&c) {
                    img[r as usize * w.cols + c as usize] / c_val
                } else {
                    C64::new(0.0, 0.0)
                },
            );
        }
    }
    Ok(Kernel2d {
        data,
        rows: taps,
        cols: taps_x,
        centre_r: hr as usize,
        centre_c: hc as usize,
    })
}

/// The point response of `cfg.kernel`'s model from a point image (`taps` along y; in 2-D the
/// width along x covers the same metres as `taps` does along y, at most the image's width).
pub fn point_kernel(
    point_image: &ComplexImage,
    taps: usize,
    cfg: &FocusConfig,
) -> Result<PointKernel, DspError> {
    match cfg.research.kernel {
        KernelMode::Column => {
            let (k, c) = kernel_of(point_image, taps)?;
            Ok(PointKernel::Column(k, c))
        }
        KernelMode::TwoD => {
            let w = &point_image.window;
            let half_m = (taps / 2) as f64 * w.dy();
            let half = (m::ceil(half_m / w.dx().max(1e-12)) as usize)
                .clamp(1, (w.cols.saturating_sub(1) / 2).max(1));
            Ok(PointKernel::TwoD(kernel_2d_of(
                point_image,
                taps,
                2 * half + 1,
            )?))
        }
    }
}
