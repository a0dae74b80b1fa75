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
use super::azimuth::{azimuth_spectra, inverse_x, Azimuth, Line};
use super::options::RmaOptions;
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::image::ComplexImage;
use crate::scratch::Scratch;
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

/// Nodes of a strip's [`SlopeTable`] over (-s_max, s_max): with exact slopes the cubic Hermite
/// error is below 1e-6 rad of phase at the top of the band (test `slope_table_matches_the_solve`).
pub const TABLE_NODES: usize = 1024;

/// The bistatic phase and range wavenumber scale with k at fixed s = kx / k: Phi = k phi(s; y) with
/// phi = -(R_t + R_r + s u*), ky = k psi(s; y) with psi = y / R_t + (y - dy) / R_r. One strip's phi
/// and psi on a uniform grid in s, with their exact slopes (phi' = -u* by the envelope theorem,
/// psi' = psi_u du*/ds, du*/ds = -1 / g_u), evaluated by cubic Hermite interpolation.
#[derive(Debug, Clone)]
pub struct SlopeTable {
    s0: f64,
    ds: f64,
    /// (phi, phi', psi, psi') per node; NaN where the geometry has no stationary point.
    nodes: Vec<[f64; 4]>,
}

impl SlopeTable {
    /// The table of range `y` for the pair `off` over |s| <= `s_max`, `n` nodes (at least 2).
    pub fn new(off: [f64; 2], y: f64, s_max: f64, n: usize) -> Self {
        let n = n.max(2);
        let (s0, ds) = (-s_max, 2.0 * s_max / (n - 1) as f64);
        let (dx, yr) = (off[0], y - off[1]);
        let mut guess = f64::NAN;
        let nodes = (0..n)
            .map(|i| {
                let s = s0 + ds * i as f64;
                let Some(st) = stationary_near(s, off, y, guess) else {
                    return [f64::NAN; 4];
                };
                guess = st.u;
                let (u, rt, rr) = (st.u, st.r_t, st.r_r);
                let (rt3, rr3) = (rt * rt * rt, rr * rr * rr);
                let g_u = y * y / rt3 + yr * yr / rr3;
                let psi_u = -y * u / rt3 - yr * (u + dx) / rr3;
                [-(rt + rr + s * u), -u, y / rt + yr / rr, -psi_u / g_u]
            })
            .collect();
        SlopeTable { s0, ds, nodes }
    }

    /// The k > 0 where k psi(kx / k) = `ky`, by Newton from `k_start` (d/dk of k psi(kx/k) is
    /// psi - s psi' > 0, so the root is unique); None when it leaves the table.
    pub fn solve_k(&self, kx: f64, ky: f64, k_start: f64) -> Option<f64> {
        // A step that leaves the table (the root nearer the evanescent edge) is halved back
        // towards the last k inside it.
        let (mut k, mut inside) = (k_start, f64::NAN);
        for _ in 0..60 {
            let s = kx / k;
            let Some((psi, dpsi)) = self.psi_and_slope(s) else {
                if !inside.is_finite() {
                    return None;
                }
                k = 0.5 * (k + inside);
                continue;
            };
            inside = k;
            let f = k * psi - ky;
            let d = psi - s * dpsi;
            if !(d > 0.0) {
                return None;
            }
            let next = k - f / d;
            if m::fabs(next - k) <= 1e-12 * k {
                return Some(next);
            }
            k = if next > 0.0 { next } else { 0.5 * k };
        }
        None
    }

    /// psi and (linearly interpolated) psi' at `s`, for [`SlopeTable::solve_k`]'s Newton steps.
    fn psi_and_slope(&self, s: f64) -> Option<(f64, f64)> {
        let (_, psi) = self.eval(s)?;
        let t = (s - self.s0) / self.ds;
        let i = (t as usize).min(self.nodes.len() - 2);
        let w = t - i as f64;
        let d = self.nodes[i][3] * (1.0 - w) + self.nodes[i + 1][3] * w;
        d.is_finite().then_some((psi, d))
    }

    /// (phi, psi) at `s`; None outside the table or next to a node without a solution.
    pub fn eval(&self, s: f64) -> Option<(f64, f64)> {
        let t = (s - self.s0) / self.ds;
        if !(t >= 0.0) {
            return None;
        }
        let i = (t as usize).min(self.nodes.len() - 2);
        let w = t - i as f64;
        if w > 1.0 + 1e-9 {
            return None;
        }
        let (a, b) = (&self.nodes[i], &self.nodes[i + 1]);
        // Cubic Hermite basis on [0, 1], slopes scaled by the node spacing.
        let (w2, w3) = (w * w, w * w * w);
        let h00 = 2.0 * w3 - 3.0 * w2 + 1.0;
        let h10 = w3 - 2.0 * w2 + w;
        let h01 = -2.0 * w3 + 3.0 * w2;
        let h11 = w3 - w2;
        let h = self.ds;
        let phi = h00 * a[0] + h10 * h * a[1] + h01 * b[0] + h11 * h * b[1];
        let psi = h00 * a[2] + h10 * h * a[3] + h01 * b[2] + h11 * h * b[3];
        (phi.is_finite() && psi.is_finite()).then_some((phi, psi))
    }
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

/// The RMA of [`super::rma`] for `acq.mic_offset_m` != 0 (speaker at the nominal positions).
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
    let mut scratch = Scratch::new(&mut [], 0);
    let Azimuth { a, kx, nx, dxa } =
        azimuth_spectra(s, Line::of(acq, x_first), window, opts, fft, &mut scratch);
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
    let k_last = k0 + dk * (nf - 1) as f64;
    // One table in s = kx / k per strip (a Newton solve per node, not per (kx, k)); the ky grid
    // spans every strip's psi over the band.
    let tabs: Vec<SlopeTable> = strips
        .iter()
        .map(|&(_, _, yc)| SlopeTable::new(off, yc, s_max, TABLE_NODES))
        .collect();
    let (mut ky_lo, mut ky_hi) = (f64::INFINITY, 0.0f64);
    for t in &tabs {
        for nd in t.nodes.iter().filter(|nd| nd[2].is_finite()) {
            ky_lo = ky_lo.min(k0 * nd[2]);
            ky_hi = ky_hi.max(k_last * nd[2]);
        }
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
    for (&(ra, rb, yc), tab) in strips.iter().zip(&tabs) {
        // e^{j ky_q (y_r - y_j)} for the strip's rows: a direct sum, as strips hold few rows.
        let nr = rb - ra;
        let ev: Vec<C64> = (0..nr)
            .flat_map(|r| {
                let yy = window.y(ra + r) - yc;
                (0..nky).map(move |q| cis((ky_lo + dky * q as f64) * yy))
            })
            .collect();
        for p in 0..nx {
            // Generalised Stolt: for each uniform ky, the k where k psi(kx / k) reaches it (Newton
            // from the previous ky's k: ky increases with k), the data interpolated there and the
            // exact phase k phi(kx / k) matched out.
            st.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
            let row = &a[p * nf..(p + 1) * nf];
            let kxp = kx[p];
            let mut kk = k_last;
            let mut any = false;
            for (q, v) in st.iter_mut().enumerate() {
                let target = ky_lo + dky * q as f64;
                let Some(k) = tab.solve_k(kxp, target, kk) else {
                    continue;
                };
                kk = k;
                let fi = (k - k0) / dk;
                if !(fi >= 0.0 && fi <= (nf - 1) as f64) {
                    continue;
                }
                let Some((phi, _)) = tab.eval(kxp / k) else {
                    continue;
                };
                let i = (fi as usize).min(nf - 2);
                let w = fi - i as f64;
                *v = (row[i] * (1.0 - w) + row[i + 1] * w) * cis(-k * phi);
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

/// -3 dB full widths (x, y) of a point's image at `p` for the pair's geometry, from the bistatic
/// resolution theory. The echo's phase k (R_t + R_r) has the wavenumber vector K = k (u_t + u_r) =
/// 2 k cos(beta/2) u_b (u_t, u_r unit vectors from speaker and mic to the point, beta the bistatic
/// angle between them, u_b their bisector). Over the band and the swipe K covers an annular sector:
/// radially (along the bisector at the aperture centre, at angle theta_0 from y) an extent
/// dK_r = 4 pi B cos(beta/2) / c, hence the range resolution c / (2 B cos(beta/2)); across it
/// dK_a = K_c dtheta, with dtheta the span of the bisector's angle over the swipe (the bistatic
/// cross-range resolution). The point response is sinc(dK_r rho_r / 2) sinc(dK_a rho_a / 2) in the
/// sector's own frame; when the bisector is tilted (theta_0 != 0: the pair's midpoint is not
/// abreast of the point), the x and y cuts the metrics measure mix the two, so the widths are
/// those of the product along x (rho_r = x sin theta_0, rho_a = x cos theta_0) and along y. For
/// no offset and a point abreast of the swipe: 0.886 c / 2B and 0.886 lambda_c R / 2L.
/// [`ideal_psf_widths`] is the independent numerical check.
pub fn resolution(acq: &Acquisition, p: [f64; 2]) -> (f64, f64) {
    let off = acq.mic_offset_m;
    let c = acq.sound_speed;
    // Angles from +y of the rays speaker -> point and mic -> point, speaker at x = xs.
    let angles = |xs: f64| {
        let a_t = m::atan2(p[0] - xs, p[1]);
        let a_r = m::atan2(p[0] - xs - off[0], p[1] - off[1]);
        (0.5 * (a_t + a_r), a_t - a_r)
    };
    let half = 0.5 * acq.aperture_m;
    let (theta0, beta) = angles(0.0);
    let span = m::fabs(angles(half).0 - angles(-half).0);
    let cb = m::cos(0.5 * beta);
    let dk_r = 4.0 * PI * acq.chirp.bandwidth() * cb / c;
    let dk_a = 4.0 * PI * acq.chirp.centre() * cb / c * span;
    let (st, ct) = (m::sin(theta0), m::cos(theta0));
    let width = |a: f64, b: f64| {
        // |sinc(a x / 2) sinc(b x / 2)| = 1/sqrt(2), the first crossing from the peak, by bisection.
        let f = |x: f64| sinc(0.5 * a * x) * sinc(0.5 * b * x);
        let target = core::f64::consts::FRAC_1_SQRT_2;
        let mut hi = 2.8 / a.abs().max(b.abs()).max(1e-12);
        while f(hi) > target {
            hi *= 1.5;
        }
        let mut lo = 0.0;
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo + hi
    };
    (width(dk_r * st, dk_a * ct), width(dk_r * ct, dk_a * st))
}

/// sin(x) / x.
fn sinc(x: f64) -> f64 {
    if m::fabs(x) < 1e-8 {
        1.0
    } else {
        m::sin(x) / x
    }
}

/// -3 dB full widths (x, y) of the ideal bistatic point response at `p`, numerically: the
/// magnitude of sum over chirps and frequencies of w_n e^{j k (L_n(p) - L_n(q))} (L_n the
/// speaker -> q -> mic path of chirp n, w_n = 1 / (R_t R_r) the echo's spreading, a flat band of
/// `n_freq` frequencies) along x and y through `p`. The matched filter with no dechirp, Stolt
/// or window: the independent reference for [`resolution`].
pub fn ideal_psf_widths(acq: &Acquisition, p: [f64; 2], n_freq: usize) -> (f64, f64) {
    let off = acq.mic_offset_m;
    let c = acq.sound_speed;
    let nf = n_freq.max(2);
    let ks: Vec<f64> = (0..nf)
        .map(|i| {
            let f = acq.chirp.f0 + (acq.chirp.f1 - acq.chirp.f0) * i as f64 / (nf - 1) as f64;
            2.0 * PI * f / c
        })
        .collect();
    let path = |xs: f64, q: [f64; 2]| {
        let t = m::sqrt((q[0] - xs) * (q[0] - xs) + q[1] * q[1]);
        let (u, v) = (q[0] - xs - off[0], q[1] - off[1]);
        let r = m::sqrt(u * u + v * v);
        (t + r, t * r)
    };
    let xs: Vec<f64> = (0..acq.n_chirps).map(|n| acq.nominal_x(n)).collect();
    let amp = |q: [f64; 2]| {
        let mut acc = C64::new(0.0, 0.0);
        for &x in &xs {
            let (l0, w) = path(x, p);
            let (l1, _) = path(x, q);
            for &k in &ks {
                acc += cis(k * (l0 - l1)) / w;
            }
        }
        acc.norm()
    };
    let peak = amp(p);
    let cut = |dir: [f64; 2]| {
        let at = |d: f64| amp([p[0] + dir[0] * d, p[1] + dir[1] * d]) / peak;
        let target = core::f64::consts::FRAC_1_SQRT_2;
        let side = |sgn: f64| {
            // March out in 0.5 mm steps to the first crossing, then bisect.
            let mut hi = 0.0005;
            while at(sgn * hi) > target && hi < 0.2 {
                hi += 0.0005;
            }
            let mut lo = hi - 0.0005;
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if at(sgn * mid) > target {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        };
        side(1.0) + side(-1.0)
    };
    (cut([1.0, 0.0]), cut([0.0, 1.0]))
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
    fn slope_table_matches_the_solve() {
        // The table's phase k phi(s) and ky = k psi(s) against the per-point Newton solve, at the
        // top of the band (k = 2 pi 22 kHz / c), across s up to the steepest angle the former
        // uses, for laptop and extreme pairs.
        let k = 2.0 * PI * 22_000.0 / 343.0;
        for &(off, y) in &[([0.35, 0.0], 0.3), ([0.0, 0.10], 0.28), ([-0.3, 0.08], 0.5)] {
            let s_max = 1.9;
            let tab = SlopeTable::new(off, y, s_max, TABLE_NODES);
            let mut worst = (0.0f64, 0.0f64);
            for i in 0..=997 {
                let s = -s_max + 2.0 * s_max * f64::from(i) / 997.0;
                let (phi, ky) = phase_and_ky(s * k, k, off, y).unwrap();
                let (tp, tq) = tab.eval(s).unwrap();
                worst.0 = worst.0.max((k * tp - phi).abs());
                worst.1 = worst.1.max((k * tq - ky).abs() / ky);
            }
            assert!(worst.0 < 1e-6 && worst.1 < 1e-9, "{off:?} {y}: {worst:?}");
            assert!(tab.eval(s_max * 1.01).is_none() && tab.eval(-s_max * 1.01).is_none());
        }
    }

    #[test]
    fn resolution_theory_matches_the_ideal_kernel() {
        // The closed-form widths against the numerical point response of the ideal bistatic
        // kernel, over laptop and phone pairs and points abreast of and off the swipe's centre.
        // Measured: the theory is 0 to 5.3 % wider along x (it takes the cross-range extent at
        // the centre frequency, where the sector's kx projection is a trapezoid over the band)
        // and within 2 % along y; bound 6 %.
        let mut worst = 0.0f64;
        for &off in &[
            [0.0, 0.0],
            [0.2, 0.0],
            [0.35, 0.0],
            [0.0, 0.10],
            [-0.3, 0.08],
            [0.35, 0.1],
        ] {
            for &p in &[[0.03, 0.42], [-0.1, 0.35], [0.12, 0.5]] {
                let acq = Acquisition {
                    mic_offset_m: off,
                    ..Default::default()
                };
                let (tx, ty) = resolution(&acq, p);
                let (nx, ny) = ideal_psf_widths(&acq, p, 64);
                let e = (tx / nx - 1.0).abs().max((ty / ny - 1.0).abs());
                worst = worst.max(e);
                #[cfg(feature = "std")]
                std::eprintln!(
                    "{off:?} {p:?}: theory {:.2} x {:.2} cm, kernel {:.2} x {:.2} cm",
                    tx * 100.0,
                    ty * 100.0,
                    nx * 100.0,
                    ny * 100.0
                );
                assert!(
                    e < 0.06,
                    "{off:?} {p:?}: theory {tx} {ty}, kernel {nx} {ny}"
                );
            }
        }
        // No offset, a point abreast: the textbook 0.886 c / 2B and 0.886 lambda R / 2L.
        let acq = Acquisition::default();
        let (tx, ty) = resolution(&acq, [0.0, 0.4]);
        assert!((ty / (0.886 * acq.range_resolution()) - 1.0).abs() < 1e-3);
        let lr = 0.886 * acq.sound_speed / acq.chirp.centre() * 0.4 / (2.0 * acq.aperture_m);
        // The sector's span 2 atan(L / 2R) is 3 % under the small-angle L / R at 0.40 m.
        let span = 2.0 * m::atan2(0.5 * acq.aperture_m, 0.4) / (acq.aperture_m / 0.4);
        assert!((tx * span / lr - 1.0).abs() < 0.005, "{tx} {lr} {span}");
        assert!(worst > 0.0);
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
