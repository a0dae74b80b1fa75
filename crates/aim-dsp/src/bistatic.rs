//! Exact RMA for a bistatic pair (a laptop: speaker and mic 10 to 35 cm apart, moving together).
//!
//! A point at (x_t, y) gives, after the azimuth FFT, S(kx, k) = A e^{-j kx x_t} e^{j Phi(kx, k; y)}
//! with the stationary-phase bistatic phase Phi = -(k (R_t + R_r) + kx u*) at the u* where
//! k (dR_t/du + dR_r/du) = -kx (no closed form: solved by safeguarded Newton). Phi is not linear in
//! y as the monostatic -y sqrt(4k^2 - kx^2) is, so the window is cut into range strips: in each,
//! Phi(y_j) is matched out and the local wavenumber ky = -dPhi/dy (envelope theorem: k (y/R_t +
//! (y - dy)/R_r)) is the generalised Stolt variable, leaving only a second-order residual
//! (1/2) Phi'' (y - y_j)^2 that the strip count keeps under [`STRIP_PHASE_TOL`]. With no offset it
//! is the monostatic RMA exactly.
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::image::ComplexImage;
use crate::rma::{azimuth_spectra, inverse_x, Azimuth, RmaOptions};
use crate::spectra::RangeSpectra;
use crate::{cis, m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// Largest second-order phase residual allowed at a strip's edge, rad (pi/32: a 0.3 % loss).
pub const STRIP_PHASE_TOL: f64 = PI / 32.0;

/// The stationary point of a bistatic pair: speaker at (u, 0) relative to the target's x, mic at
/// (u + dx, dy), target at range y; `s` = kx / k in (-2, 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stationary {
    /// Speaker x minus target x at the stationary point, m.
    pub u: f64,
    /// Speaker-to-target and target-to-mic distances, m.
    pub r_t: f64,
    /// Target-to-mic distance, m.
    pub r_r: f64,
}

/// Solves u/R_t + (u + dx)/R_r = -s (monotone in u, so Newton inside a shrinking bracket).
/// None when |s| >= 2 (evanescent) or the geometry is degenerate.
pub fn stationary(s: f64, off: [f64; 2], y: f64) -> Option<Stationary> {
    if !(m::fabs(s) < 2.0) || !(y > 0.0) || !((y - off[1]) != 0.0) {
        return None;
    }
    let (dx, dy) = (off[0], off[1]);
    let yr = y - dy;
    let eval = |u: f64| {
        let rt = m::sqrt(u * u + y * y);
        let rr = m::sqrt((u + dx) * (u + dx) + yr * yr);
        let g = u / rt + (u + dx) / rr + s;
        let dg = y * y / (rt * rt * rt) + yr * yr / (rr * rr * rr);
        (g, dg, rt, rr)
    };
    // Start from the monostatic answer about the midpoint.
    let sig = 0.5 * s;
    let ym = m::fabs(y - 0.5 * dy).max(1e-6);
    let mut u = -sig * ym / m::sqrt(1.0 - sig * sig) - 0.5 * dx;
    // A bracket: g is -2 at -inf and +2 at +inf.
    let (mut lo, mut hi) = (u - 1.0, u + 1.0);
    let mut grow = 1.0;
    while eval(lo).0 > 0.0 {
        grow *= 2.0;
        lo = u - grow;
        if grow > 1e6 {
            return None;
        }
    }
    grow = 1.0;
    while eval(hi).0 < 0.0 {
        grow *= 2.0;
        hi = u + grow;
        if grow > 1e6 {
            return None;
        }
    }
    for _ in 0..100 {
        let (g, dg, rt, rr) = eval(u);
        if g < 0.0 {
            lo = u;
        } else {
            hi = u;
        }
        let mut next = u - g / dg;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if m::fabs(next - u) < 1e-13 || hi - lo < 1e-13 {
            return Some(Stationary {
                u: next,
                r_t: rt,
                r_r: rr,
            });
        }
        u = next;
    }
    let (_, _, rt, rr) = eval(u);
    Some(Stationary {
        u,
        r_t: rt,
        r_r: rr,
    })
}

/// [`stationary`] from a nearby solution `u0` (the previous frequency's): plain Newton, which
/// converges in two or three steps from there; the bracketed solve when it does not.
pub fn stationary_near(s: f64, off: [f64; 2], y: f64, u0: f64) -> Option<Stationary> {
    let (dx, yr) = (off[0], y - off[1]);
    if m::fabs(s) < 2.0 && y > 0.0 && yr != 0.0 && u0.is_finite() {
        let mut u = u0;
        for _ in 0..8 {
            let rt = m::sqrt(u * u + y * y);
            let rr = m::sqrt((u + dx) * (u + dx) + yr * yr);
            let g = u / rt + (u + dx) / rr + s;
            if m::fabs(g) < 1e-13 {
                return Some(Stationary {
                    u,
                    r_t: rt,
                    r_r: rr,
                });
            }
            let dg = y * y / (rt * rt * rt) + yr * yr / (rr * rr * rr);
            u -= g / dg;
        }
    }
    stationary(s, off, y)
}

/// The bistatic phase Phi(kx, k; y) and the local range wavenumber ky = -dPhi/dy, with k = 2 pi f / c
/// (so the monostatic case gives Phi = -y sqrt(4k^2 - kx^2), ky = sqrt(4k^2 - kx^2)).
pub fn phase_and_ky(kx: f64, k: f64, off: [f64; 2], y: f64) -> Option<(f64, f64)> {
    let st = stationary(kx / k, off, y)?;
    let phi = -(k * (st.r_t + st.r_r) + kx * st.u);
    let ky = k * (y / st.r_t + (y - off[1]) / st.r_r);
    Some((phi, ky))
}

/// Range strips [row_start, row_end) with their centre y, few enough to be cheap, enough for the
/// second-order residual to stay under `STRIP_PHASE_TOL` at the highest frequency and widest angle.
fn strips(window: &Window, off: [f64; 2], k_hi: f64, s_max: f64) -> Vec<(usize, usize, f64)> {
    let rows = window.rows;
    let make = |n: usize| -> Vec<(usize, usize, f64)> {
        (0..n)
            .map(|j| {
                let (a, b) = (j * rows / n, (j + 1) * rows / n);
                (a, b, 0.5 * (window.y(a) + window.y(b - 1)))
            })
            .filter(|v| v.1 > v.0)
            .collect()
    };
    let residual = |y0: f64, y: f64| -> f64 {
        let mut worst = 0.0f64;
        for i in -4i32..=4 {
            let kx = k_hi * s_max * f64::from(i) / 4.0;
            if let (Some((p0, ky0)), Some((p1, _))) = (
                phase_and_ky(kx, k_hi, off, y0),
                phase_and_ky(kx, k_hi, off, y),
            ) {
                worst = worst.max(m::fabs(p1 - p0 + ky0 * (y - y0)));
            }
        }
        worst
    };
    let mut n = 1usize;
    loop {
        let st = make(n);
        let bad = st.iter().any(|&(a, b, yc)| {
            residual(yc, window.y(a)) > STRIP_PHASE_TOL
                || residual(yc, window.y(b - 1)) > STRIP_PHASE_TOL
        });
        if !bad || n >= rows {
            return st;
        }
        n = (2 * n).min(rows);
    }
}

/// The RMA of [`crate::rma::rma`] for `acq.mic_offset_m` != 0 (speaker at the nominal positions).
pub fn rma_bistatic(
    s: &RangeSpectra,
    acq: &Acquisition,
    window: &Window,
    opts: &RmaOptions,
    fft: &mut Fft,
) -> Result<ComplexImage, DspError> {
    let off = acq.mic_offset_m;
    if !(off[0].is_finite() && off[1].is_finite()) || off[1] >= window.y_m[0] {
        return Err(DspError::InvalidParameter(
            "the mic offset must be finite and the mic nearer than the image window".into(),
        ));
    }
    let c = acq.sound_speed;
    let x_first = acq.nominal_x(0) + opts.x_offset_m;
    let Azimuth { a, kx, nx, dxa } = azimuth_spectra(s, acq, window, x_first, opts, fft);
    let kof = |f: f64| 2.0 * PI * f / c;
    let (k0, dk) = (kof(s.freq(0)), kof(s.df));
    let k_hi = kof(s.freq(s.n_freq - 1));
    // Widest angle that carries signal, from either end of the pair to the window's far corners.
    let x_last = x_first + acq.aperture_m;
    let dxmax = (window.x_m[1] - x_first)
        .max(x_last - window.x_m[0])
        .max(window.x_m[1] - x_first - off[0])
        .max(x_last + off[0] - window.x_m[0]);
    let ymin = (window.y_m[0] - off[1].max(0.0)).max(1e-3);
    let sin_max = dxmax / m::sqrt(dxmax * dxmax + ymin * ymin);
    let s_max = (2.0 * sin_max * 1.02).min(1.999);
    let strips = strips(window, off, k_hi, 0.5 * s_max);
    let nf = s.n_freq;
    // Phase and ky of every (p, k) for every strip, then one ky grid for all strips.
    let mut tables: Vec<(Vec<f64>, Vec<f64>)> = Vec::with_capacity(strips.len());
    let (mut ky_lo, mut ky_hi) = (f64::INFINITY, 0.0f64);
    for &(_, _, yc) in &strips {
        let mut phi = vec![f64::NAN; nx * nf];
        let mut ky = vec![f64::NAN; nx * nf];
        for p in 0..nx {
            let mut guess = f64::NAN;
            for k in 0..nf {
                let kk = k0 + dk * k as f64;
                if m::fabs(kx[p]) >= s_max * kk {
                    continue;
                }
                let Some(st) = stationary_near(kx[p] / kk, off, yc, guess) else {
                    continue;
                };
                guess = st.u;
                let ph = -(kk * (st.r_t + st.r_r) + kx[p] * st.u);
                let q = kk * (yc / st.r_t + (yc - off[1]) / st.r_r);
                phi[p * nf + k] = ph;
                ky[p * nf + k] = q;
                ky_lo = ky_lo.min(q);
                ky_hi = ky_hi.max(q);
            }
        }
        tables.push((phi, ky));
    }
    if !(ky_hi > ky_lo) {
        return Err(DspError::NoSignal(
            "no propagating wavenumbers for this geometry".into(),
        ));
    }
    let dky_max = 2.0 * PI / opts.range_extent_m;
    let nky = (m::ceil((ky_hi - ky_lo) / dky_max) as usize + 1).max(8);
    let dky = (ky_hi - ky_lo) / (nky - 1) as f64;
    let half = nx / 2;
    let mut t = vec![C64::new(0.0, 0.0); window.rows * nx];
    let mut st = vec![C64::new(0.0, 0.0); nky];
    for (&(ra, rb, yc), (phi, ky)) in strips.iter().zip(&tables) {
        // e^{j ky_q (y_r - y_j)} for the strip's rows: a direct sum, as strips hold few rows.
        let nr = rb - ra;
        let ev: Vec<C64> = (0..nr)
            .flat_map(|r| {
                let yy = window.y(ra + r) - yc;
                (0..nky).map(move |q| cis((ky_lo + dky * q as f64) * yy))
            })
            .collect();
        for p in 0..nx {
            // Generalised Stolt: for each uniform ky, the fractional frequency index where this
            // column's ky(k) (increasing in k) reaches it; the matched phase -Phi interpolated there.
            st.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
            let row = &a[p * nf..(p + 1) * nf];
            let (ph, kyr) = (&phi[p * nf..(p + 1) * nf], &ky[p * nf..(p + 1) * nf]);
            let mut k = 0usize;
            let mut any = false;
            for (q, v) in st.iter_mut().enumerate() {
                let target = ky_lo + dky * q as f64;
                while k + 1 < nf && !(kyr[k + 1] >= target && kyr[k].is_finite()) {
                    k += 1;
                }
                if k + 1 >= nf || !(kyr[k] <= target) || !kyr[k + 1].is_finite() {
                    continue;
                }
                let span = kyr[k + 1] - kyr[k];
                if !(span > 0.0) {
                    continue;
                }
                let w = (target - kyr[k]) / span;
                let val = row[k] * (1.0 - w) + row[k + 1] * w;
                let phase = ph[k] * (1.0 - w) + ph[k + 1] * w;
                *v = val * cis(-phase);
                any = true;
            }
            if !any {
                continue;
            }
            let pp = (p + half) % nx;
            for r in 0..nr {
                let e = &ev[r * nky..(r + 1) * nky];
                t[(ra + r) * nx + pp] = st.iter().zip(e).map(|(a, b)| a * b).sum();
            }
        }
    }
    let data = inverse_x(&t, nx, dxa, window, nky, fft);
    Ok(ComplexImage {
        window: *window,
        data,
    })
}

/// -3 dB full widths (x, y) of a point's image at `p` for the pair's geometry: 0.886 2 pi over
/// the spread of the wavenumber the aperture and the band cover, kx = k (sin a_t + sin a_r) over
/// the swipe at the centre frequency and ky = k (cos a_t + cos a_r) over the band at the aperture
/// centre (for no offset: c / 2B and lambda_c R / 2L, times 0.886).
pub fn resolution(acq: &Acquisition, p: [f64; 2]) -> (f64, f64) {
    let off = acq.mic_offset_m;
    let c = acq.sound_speed;
    let angles = |xs: f64| {
        let (tx, ty) = (p[0] - xs, p[1]);
        let (rx, ry) = (p[0] - xs - off[0], p[1] - off[1]);
        let (rt, rr) = (m::sqrt(tx * tx + ty * ty), m::sqrt(rx * rx + ry * ry));
        (tx / rt + rx / rr, ty / rt + ry / rr)
    };
    let kc = 2.0 * PI * acq.chirp.centre() / c;
    let (s0, _) = angles(-0.5 * acq.aperture_m);
    let (s1, _) = angles(0.5 * acq.aperture_m);
    let (_, cmid) = angles(0.0);
    let dkx = kc * m::fabs(s1 - s0);
    let dky = 2.0 * PI * acq.chirp.bandwidth() / c * cmid;
    (0.886 * 2.0 * PI / dkx, 0.886 * 2.0 * PI / dky)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monostatic_limit_is_the_closed_form() {
        for &(kx, k, y) in &[(0.0, 300.0, 0.4), (150.0, 300.0, 0.3), (-500.0, 400.0, 0.5)] {
            let (phi, ky) = phase_and_ky(kx, k, [0.0, 0.0], y).unwrap();
            let want = m::sqrt(4.0 * k * k - kx * kx);
            assert!((ky - want).abs() < 1e-9 * want, "{ky} {want}");
            assert!((phi + y * want).abs() < 1e-9 * y * want, "{phi}");
        }
    }

    #[test]
    fn stationary_point_satisfies_its_equation_at_extreme_geometry() {
        for &s in &[-1.99, -1.2, 0.0, 0.7, 1.99] {
            for &off in &[[0.35, 0.0], [-0.35, 0.1], [0.1, -0.2], [2.0, 0.0]] {
                let st = stationary(s, off, 0.3).unwrap();
                let g = st.u / st.r_t + (st.u + off[0]) / st.r_r + s;
                assert!(g.abs() < 1e-9, "s {s} off {off:?}: g {g}");
            }
        }
        assert!(stationary(2.0, [0.3, 0.0], 0.4).is_none());
        assert!(stationary(f64::NAN, [0.3, 0.0], 0.4).is_none());
        assert!(stationary(0.5, [0.3, 0.4], 0.4).is_none());
    }

    #[test]
    fn ky_is_minus_the_y_derivative_of_the_phase() {
        let (kx, k, off, y) = (120.0, 350.0, [0.3, 0.08], 0.42);
        let h = 1e-6;
        let (p1, _) = phase_and_ky(kx, k, off, y + h).unwrap();
        let (p0, _) = phase_and_ky(kx, k, off, y - h).unwrap();
        let (_, ky) = phase_and_ky(kx, k, off, y).unwrap();
        assert!(((p0 - p1) / (2.0 * h) - ky).abs() < 1e-4 * ky);
    }

    #[test]
    fn phase_matches_a_numeric_azimuth_integral() {
        // Independent check of the stationary phase: the phase of sum_u e^{-j(k path(u) + kx u)}
        // (fine sampling over a long aperture) differs from Phi only by the stationary-phase pi/4.
        let (kx, k, off, y) = (90.0, 380.0, [0.3, 0.05], 0.4);
        let (phi, _) = phase_and_ky(kx, k, off, y).unwrap();
        let du = 2e-5;
        let mut acc = C64::new(0.0, 0.0);
        let st = stationary(kx / k, off, y).unwrap();
        for i in -40_000i32..=40_000 {
            let u = st.u + du * f64::from(i);
            let path =
                m::sqrt(u * u + y * y) + m::sqrt((u + off[0]).powi(2) + (y - off[1]).powi(2));
            // A smooth taper so the ends do not ring.
            let w = 0.5 + 0.5 * m::cos(PI * f64::from(i) / 40_000.0);
            acc += cis(-(k * path + kx * u)) * w;
        }
        let d = (acc.arg() - phi + PI / 4.0).rem_euclid(2.0 * PI);
        let d = d.min(2.0 * PI - d);
        assert!(d < 0.02, "numeric vs stationary phase differ by {d} rad");
    }
}
