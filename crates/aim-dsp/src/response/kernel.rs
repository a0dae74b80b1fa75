//! The Lasso's 1-D point response from a response ([`range_kernel`]) or from a point's image
//! ([`kernel_from_point_image`]).
use super::Response;
use crate::m;
use crate::{DspError, C64};
use alloc::format;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// The 1-D range point response of an image with rows `dy_m` apart, from a response over [f_lo, f_hi].
///
/// p(m) = sum over f in the band of H(f) exp(i 4 pi (f - fc) m dy / c), on a 10 Hz grid, fc the
/// band centre (a flat-weighted band, as a dechirped linear chirp gives): the image of a point at row 0 seen
/// `m` rows away, baseband about fc (the phase of a point's pixel is arbitrary, so the kernel is
/// normalised to 1 + 0i at its centre tap). `taps` odd; the centre tap index is `taps / 2`. Use
/// [`kernel_from_point_image`] instead when the imaging chain's own phase convention matters.
pub fn range_kernel(
    resp: &Response,
    f_lo: f64,
    f_hi: f64,
    dy_m: f64,
    taps: usize,
    c: f64,
) -> Result<(Vec<C64>, usize), DspError> {
    if !(f_lo > 0.0 && f_hi > f_lo && dy_m > 0.0 && c > 0.0) || taps == 0 || taps > 100_000 {
        return Err(DspError::InvalidParameter(
            "range kernel needs 0 < f_lo < f_hi, dy > 0, c > 0, taps >= 1".into(),
        ));
    }
    let fc = 0.5 * (f_lo + f_hi);
    let nf = m::ceil((f_hi - f_lo) / 10.0) as usize + 1;
    let hs: Vec<(f64, C64)> = (0..nf)
        .map(|i| {
            let f = f_lo + (f_hi - f_lo) * i as f64 / (nf - 1).max(1) as f64;
            (f, resp.h(f))
        })
        .collect();
    let half = taps / 2;
    let k: Vec<C64> = (0..taps)
        .map(|t| {
            let mm = t as f64 - half as f64;
            hs.iter()
                .map(|&(f, h)| h * C64::from_polar(1.0, 4.0 * PI * (f - fc) * mm * dy_m / c))
                .sum::<C64>()
        })
        .collect();
    normalise_centre(k, half)
}

fn normalise_centre(k: Vec<C64>, centre: usize) -> Result<(Vec<C64>, usize), DspError> {
    let c0 = k[centre];
    if c0.norm() == 0.0 || !c0.re.is_finite() || !c0.im.is_finite() {
        return Err(DspError::NoSignal(
            "the point response is zero at its centre".into(),
        ));
    }
    Ok((k.iter().map(|v| v / c0).collect(), centre))
}

/// The point response from the image of one simulated point (row-major, rows = y): the column
/// through the brightest pixel, `taps` rows centred on it (zero beyond the image), scaled so the
/// centre tap is 1 + 0i. This is the paper's way: a point simulated through the measured response.
pub fn kernel_from_point_image(
    image: &[C64],
    rows: usize,
    cols: usize,
    taps: usize,
) -> Result<(Vec<C64>, usize), DspError> {
    if rows == 0 || cols == 0 || rows.checked_mul(cols) != Some(image.len()) {
        return Err(DspError::InvalidParameter(
            "point image size does not match rows x cols".into(),
        ));
    }
    crate::error::check_finite_c(image)?;
    if taps % 2 != 1 {
        return Err(DspError::InvalidParameter(format!(
            "kernel taps must be odd (got {taps})"
        )));
    }
    let peak = (0..image.len()).fold(0, |b, i| {
        if image[i].norm() > image[b].norm() {
            i
        } else {
            b
        }
    });
    let (r0, c0) = (peak / cols, peak % cols);
    let half = taps / 2;
    let k = (0..taps)
        .map(|t| {
            let r = r0 as isize + t as isize - half as isize;
            if (0..rows as isize).contains(&r) {
                image[r as usize * cols + c0]
            } else {
                C64::new(0.0, 0.0)
            }
        })
        .collect();
    normalise_centre(k, half)
}
