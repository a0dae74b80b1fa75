//! The RMA for a recorded phase history from any rig (radar, sonar, a phone) whose positions lie
//! on a straight line parallel to x at even steps: the acoustic RMA's azimuth FFT, ky grid and
//! zoom-DFT inverse transforms (`super::azimuth`, `super::inverse_y`), with a Stolt step fit for
//! any band: the bulk phase at the scene's middle range is matched out before the interpolation
//! (the reference function multiply), and each kx row is oversampled along the wavenumber first,
//! so that linear interpolation holds at radar bands and ranges too. Rows are imaged at their
//! distance from the line, so planes above or below it are imaged as well.
use super::azimuth::{azimuth_spectra, inverse_x, Azimuth, Line};
use super::{inverse_y, KyGrid, RangeRows, RmaOptions};
use crate::backprojection::{Grid, PhaseHistory, PhaseSign, Volume};
use crate::fft::{fast_len, Fft};
use crate::scratch::Scratch;
use crate::spectra::RangeSpectra;
use crate::{cis, m, DspError, C64};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// How far a position may lie from the even line along x, as a fraction of the shortest
/// wavelength: 1/32 keeps the two-way phase error below 4 pi / 32 = pi / 8 at the highest
/// frequency (a 0.96 coherent gain at worst).
pub const LINE_TOLERANCE_WAVELENGTHS: f64 = 1.0 / 32.0;

/// Oversampling of each kx row along the wavenumber before the Stolt step's linear
/// interpolation (the back-projection engine oversamples its range profiles likewise).
const STOLT_UP: usize = 8;

/// A straight, evenly spaced aperture along x, as [`linear_aperture`] finds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearAperture {
    /// x of the position with the least x, m.
    pub x_first: f64,
    /// Step between positions along x, m (positive).
    pub spacing_m: f64,
    /// The line's y (the positions' mean), m.
    pub y_m: f64,
    /// The line's z (the positions' mean), m.
    pub z_m: f64,
    /// True when the rows run towards decreasing x.
    pub reversed: bool,
    /// The tolerance the positions met, m.
    pub tolerance_m: f64,
}

/// Whether `ph` is one the RMA path images: at least 2 positions, each within
/// [`LINE_TOLERANCE_WAVELENGTHS`] of the shortest wavelength of the even line from the first
/// position to the last, that line parallel to x within the same tolerance over its length, and
/// increasing, evenly spaced, positive frequencies. The error says which condition failed.
pub fn linear_aperture(ph: &PhaseHistory) -> Result<LinearAperture, DspError> {
    ph.validate()?;
    let bad = |s: alloc::string::String| Err(DspError::InvalidParameter(s));
    let (f0, _) = ph.even_grid()?;
    if !(f0 > 0.0) {
        return bad("the RMA path needs positive frequencies".into());
    }
    let p = ph.positions_m;
    let n = p.len();
    if n < 2 {
        return bad("the RMA path needs at least 2 positions".into());
    }
    let f_max = ph.freqs_hz[ph.freqs_hz.len() - 1];
    let tol = LINE_TOLERANCE_WAVELENGTHS * ph.speed_m_s / f_max;
    let step: [f64; 3] = core::array::from_fn(|i| (p[n - 1][i] - p[0][i]) / (n - 1) as f64);
    let len = m::sqrt(step.iter().map(|v| v * v).sum::<f64>());
    if !(len > 0.0) {
        return bad("the first and the last position coincide: no straight aperture".into());
    }
    let (mut worst, mut at) = (0.0f64, 0);
    for (i, q) in p.iter().enumerate() {
        let d: f64 = (0..3)
            .map(|k| {
                let e = q[k] - p[0][k] - step[k] * i as f64;
                e * e
            })
            .sum();
        if d > worst {
            (worst, at) = (d, i);
        }
    }
    let worst = m::sqrt(worst);
    if worst > tol {
        return bad(format!(
            "the positions are not straight and evenly spaced: position {at} lies {worst:.3e} m \
             off the even line from the first to the last (tolerance {tol:.3e} m, 1/32 of the \
             shortest wavelength)"
        ));
    }
    let drift = m::sqrt(step[1] * step[1] + step[2] * step[2]) * (n - 1) as f64;
    if drift > tol {
        return bad(format!(
            "the aperture is straight and even but runs along ({:.3}, {:.3}, {:.3}), not x: it \
             drifts {drift:.3e} m across x (tolerance {tol:.3e} m); rotate the positions and the \
             window to put it along x",
            step[0] / len,
            step[1] / len,
            step[2] / len
        ));
    }
    let mean = |k: usize| p.iter().map(|q| q[k]).sum::<f64>() / n as f64;
    let reversed = step[0] < 0.0;
    Ok(LinearAperture {
        x_first: if reversed { p[n - 1][0] } else { p[0][0] },
        spacing_m: m::fabs(step[0]),
        y_m: mean(1),
        z_m: mean(2),
        reversed,
        tolerance_m: tol,
    })
}

/// Images `ph` on `grid` by the RMA; refused (the error of [`linear_aperture`]) unless the
/// aperture is straight and even along x. The image matches [`crate::backprojection::image_history`]
/// up to a scale (the module tests measure how closely).
pub fn rma_history(ph: &PhaseHistory, grid: &Grid, fft: &mut Fft) -> Result<Volume, DspError> {
    grid.validate()?;
    let line = linear_aperture(ph)?;
    let (f0, df) = ph.even_grid()?;
    let c = ph.speed_m_s;
    let (n, nf) = (ph.positions_m.len(), ph.freqs_hz.len());
    // The samples in ascending x, under the minus sign, with absolute phase (any reference range
    // put back).
    let mut data = Vec::with_capacity(n * nf);
    for i in 0..n {
        let src = if line.reversed { n - 1 - i } else { i };
        let rref = ph.ref_range_m.map_or(0.0, |r| r[src]);
        for (&v, &f) in ph.samples[src * nf..(src + 1) * nf].iter().zip(ph.freqs_hz) {
            let v = if ph.sign == PhaseSign::Plus {
                v.conj()
            } else {
                v
            };
            data.push(if rref != 0.0 {
                v * cis(-4.0 * PI * f * rref / c)
            } else {
                v
            });
        }
    }
    let s = RangeSpectra {
        n_chirps: n,
        n_freq: nf,
        f_start: f0,
        df,
        data,
    };
    let w = grid.window;
    let opts = RmaOptions::default();
    let az = Line {
        x_first: line.x_first,
        spacing_m: line.spacing_m,
    };
    let mut scratch = Scratch::new(&mut [], 0);
    let Azimuth { a, kx, nx, dxa } = azimuth_spectra(&s, az, &w, &opts, fft, &mut scratch);
    // Each pixel row's distance from the line, per plane.
    let rho = |r: usize, z: f64| {
        let (dy, dz) = (w.y(r) - line.y_m, z - line.z_m);
        m::sqrt(dy * dy + dz * dz)
    };
    let (mut rho_lo, mut rho_hi) = (f64::INFINITY, 0.0f64);
    for &z in &grid.z_m {
        for r in 0..w.rows {
            rho_lo = rho_lo.min(rho(r, z));
            rho_hi = rho_hi.max(rho(r, z));
        }
    }
    let r0 = 0.5 * (rho_lo + rho_hi);
    let kk = |f: f64| 4.0 * PI * f / c;
    let (kk0, dkk) = (kk(f0), kk(df));
    let kk_last = kk0 + dkk * (nf - 1) as f64;
    // Lowest ky that carries signal: the widest angle from the aperture to the window; the ky
    // step keeps the data's own unambiguous range c / (2 df).
    let aperture = line.spacing_m * (n - 1) as f64;
    let dxmax = (w.x_m[1] - line.x_first).max(line.x_first + aperture - w.x_m[0]);
    let cos_min = rho_lo / m::sqrt(dxmax * dxmax + rho_lo * rho_lo);
    let ky_lo = kk0 * cos_min * 0.98;
    let nky = (m::ceil((kk_last - ky_lo) / dkk) as usize + 1).max(8);
    let ky = KyGrid {
        lo: ky_lo,
        step: (kk_last - ky_lo) / (nky - 1) as f64,
        n: nky,
    };
    let st = stolt(a, &kx, nf, (kk0, dkk), r0, ky, fft);
    let mut out = Vec::with_capacity(grid.z_m.len() * w.rows * w.cols);
    for &z in &grid.z_m {
        let dys: Vec<f64> = (0..w.rows).map(|r| w.y(r) - line.y_m).collect();
        let one_side = dys.iter().all(|&d| d >= 0.0) || dys.iter().all(|&d| d <= 0.0);
        let t = if m::fabs(z - line.z_m) <= line.tolerance_m && one_side {
            // In the line's plane, on one side: the rows' distances are even, one zoom DFT.
            let sgn = if dys[0] >= 0.0 && dys[w.rows - 1] >= 0.0 {
                1.0
            } else {
                -1.0
            };
            let rows = RangeRows::Even {
                y0: sgn * dys[0] - r0,
                dy: sgn * w.dy(),
                rows: w.rows,
            };
            inverse_y(&st, nx, ky, rows, fft)
        } else {
            let offs: Vec<f64> = (0..w.rows).map(|r| rho(r, z) - r0).collect();
            inverse_y(&st, nx, ky, RangeRows::At(&offs), fft)
        };
        let mut plane = inverse_x(&t, nx, dxa, &w, nky, fft);
        for (r, row) in plane.chunks_mut(w.cols).enumerate() {
            let g = m::sqrt(rho(r, z));
            row.iter_mut().for_each(|v| *v *= g);
        }
        out.extend(plane);
    }
    if ph.sign == PhaseSign::Plus {
        out.iter_mut().for_each(|v| *v = v.conj());
    }
    Ok(Volume {
        grid: grid.clone(),
        data: out,
    })
}

/// The Stolt step: per kx row of the azimuth spectra `a` (nx rows of `nf`, wavenumbers kk0 +
/// k dkk), the bulk phase e^{j ky r0} matched out (evanescent wavenumbers dropped), the row
/// oversampled [`STOLT_UP`] times by zero-padding its profile, and read at kk = sqrt(ky^2 + kx^2)
/// for every ky of the grid, weighted by ky^{-1/2}. Returns st[p * ky.n + q].
///
/// The weight, with the output's sqrt(rho) row gain, gives every position and frequency the
/// same weight, as back-projection does: by stationary phase a point at distance rho images
/// with the weight sqrt(ky / rho) per position and frequency without them.
fn stolt(
    a: &[C64],
    kx: &[f64],
    nf: usize,
    (kk0, dkk): (f64, f64),
    r0: f64,
    ky: KyGrid,
    fft: &mut Fft,
) -> Vec<C64> {
    let nx = kx.len();
    let len = fast_len(2 * nf);
    let up_len = len * STOLT_UP;
    let (pos, neg) = (len / 2, len - len / 2);
    let kk_last = kk0 + dkk * (nf - 1) as f64;
    let scale = 1.0 / len as f64;
    let ky_floor = 1e-3 * kk0;
    let mut st = vec![C64::new(0.0, 0.0); nx * ky.n];
    let mut buf = vec![C64::new(0.0, 0.0); len];
    let mut up = vec![C64::new(0.0, 0.0); up_len];
    for p in 0..nx {
        let kx2 = kx[p] * kx[p];
        if kk_last * kk_last <= kx2 {
            continue;
        }
        buf.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
        for (k, (b, &v)) in buf.iter_mut().zip(&a[p * nf..(p + 1) * nf]).enumerate() {
            let kk = kk0 + dkk * k as f64;
            if kk * kk > kx2 {
                *b = v * cis(m::sqrt(kk * kk - kx2) * r0);
            }
        }
        fft.inverse(&mut buf);
        up.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
        up[..pos].copy_from_slice(&buf[..pos]);
        up[up_len - neg..].copy_from_slice(&buf[pos..]);
        fft.forward(&mut up);
        let last = (STOLT_UP * (nf - 1)) as f64;
        for (q, v) in st[p * ky.n..(p + 1) * ky.n].iter_mut().enumerate() {
            let kyq = ky.lo + ky.step * q as f64;
            let u = (m::sqrt(kyq * kyq + kx2) - kk0) / dkk * STOLT_UP as f64;
            if !(u >= 0.0 && u <= last) {
                continue;
            }
            let i = (u as usize).min(up_len - 2);
            let t = u - i as f64;
            *v = (up[i] * (1.0 - t) + up[i + 1] * t) * (scale / m::sqrt(kyq.max(ky_floor)));
        }
    }
    st
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backprojection::testdata::history;
    use crate::backprojection::{image_history, HistoryMode};
    use crate::geometry::Window;

    /// A simulated linear rig: its band, wave speed, positions, point targets (on pixel centres)
    /// and grid, with an optional reference range per position.
    struct Rig {
        name: &'static str,
        freqs: Vec<f64>,
        c: f64,
        pos: Vec<[f64; 3]>,
        pts: Vec<([f64; 3], f64)>,
        grid: Grid,
        refs: Option<Vec<f64>>,
    }

    /// The acoustic band: 10 to 22 kHz in 100 Hz steps at 343 m/s, 101 positions 4 mm apart along
    /// x at the origin, three points from 0.30 to 0.58 m, the plane of the line (z = 0).
    fn acoustic() -> Rig {
        let w = Window {
            x_m: [-0.2, 0.2],
            y_m: [0.25, 0.65],
            cols: 81,
            rows: 81,
        };
        Rig {
            name: "acoustic",
            freqs: (0..121).map(|k| 10_000.0 + 100.0 * k as f64).collect(),
            c: 343.0,
            pos: (0..101)
                .map(|n| [-0.2 + 0.004 * n as f64, 0.0, 0.0])
                .collect(),
            pts: vec![
                ([w.x(20), w.y(10), 0.0], 1.0),
                ([w.x(45), w.y(40), 0.0], 0.8),
                ([w.x(65), w.y(66), 0.0], 0.6),
            ],
            grid: Grid {
                window: w,
                z_m: vec![0.0],
            },
            refs: None,
        }
    }

    /// A radar-like band: a rail SAR at 2.0 to 2.6 GHz in 5 MHz steps (the coffee-can radar's
    /// S band), 81 positions 2.5 cm apart on a rail 1 m above the ground plane it images, three
    /// points from 5 to 14 m, motion-compensated to (0, 9, 0).
    fn radar() -> Rig {
        let w = Window {
            x_m: [-3.0, 3.0],
            y_m: [3.0, 16.0],
            cols: 121,
            rows: 131,
        };
        let pos: Vec<[f64; 3]> = (0..81)
            .map(|n| [-1.0 + 0.025 * n as f64, 0.0, 1.0])
            .collect();
        let refs = pos
            .iter()
            .map(|p| (p[0] * p[0] + (p[1] - 9.0).powi(2) + p[2] * p[2]).sqrt())
            .collect();
        Rig {
            name: "radar",
            freqs: (0..121).map(|k| 2.0e9 + 5.0e6 * k as f64).collect(),
            c: 299_792_458.0,
            pos,
            pts: vec![
                ([w.x(40), w.y(20), 0.0], 1.0),
                ([w.x(65), w.y(60), 0.0], 0.8),
                ([w.x(85), w.y(110), 0.0], 0.7),
            ],
            grid: Grid {
                window: w,
                z_m: vec![0.0],
            },
            refs: Some(refs),
        }
    }

    /// Pearson correlation of two images' magnitudes.
    fn corr_mag(a: &[C64], b: &[C64]) -> f64 {
        let (x, y): (Vec<f64>, Vec<f64>) =
            a.iter().zip(b).map(|(a, b)| (a.norm(), b.norm())).unzip();
        let n = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
        for (a, b) in x.iter().zip(&y) {
            sxy += (a - mx) * (b - my);
            sxx += (a - mx) * (a - mx);
            syy += (b - my) * (b - my);
        }
        sxy / (sxx * syy).sqrt()
    }

    /// The brightest pixel (col, row) of plane `z` within 6 pixels of (col, row).
    fn local_peak(v: &Volume, z: usize, at: (usize, usize)) -> (usize, usize) {
        let w = v.grid.window;
        let plane = &v.data[z * w.rows * w.cols..(z + 1) * w.rows * w.cols];
        let mut best = (at, -1.0);
        for r in at.1.saturating_sub(6)..(at.1 + 7).min(w.rows) {
            for c in at.0.saturating_sub(6)..(at.0 + 7).min(w.cols) {
                let m = plane[r * w.cols + c].norm();
                if m > best.1 {
                    best = ((c, r), m);
                }
            }
        }
        best.0
    }

    fn pixel(w: &Window, p: [f64; 3]) -> (usize, usize) {
        let c = ((p[0] - w.x_m[0]) / w.dx()).round() as usize;
        let r = ((p[1] - w.y_m[0]) / w.dy()).round() as usize;
        (c, r)
    }

    /// What [`compare`] measures: the correlation of the magnitudes; the complex correlation; at
    /// each target's pixel the RMA's value over back-projection's, through the one complex gain
    /// that fits the RMA image to back-projection's best; each target's brightest pixel (col, row)
    /// in the RMA image and in back-projection's.
    struct Agreement {
        mag: f64,
        complex: f64,
        ratios: Vec<f64>,
        peaks: Vec<((usize, usize), (usize, usize))>,
    }

    /// Both formers on `rig` under `sign`.
    fn compare(rig: &Rig, sign: PhaseSign) -> Agreement {
        let data = history(
            &rig.pts,
            &rig.pos,
            &rig.freqs,
            rig.c,
            sign,
            rig.refs.as_deref(),
        );
        let ph = PhaseHistory {
            samples: &data,
            freqs_hz: &rig.freqs,
            positions_m: &rig.pos,
            ref_range_m: rig.refs.as_deref(),
            speed_m_s: rig.c,
            sign,
        };
        let mut fft = Fft::new();
        let rma = rma_history(&ph, &rig.grid, &mut fft).unwrap();
        let bp = image_history(&ph, &rig.grid, HistoryMode::default(), &mut fft).unwrap();
        let mag = corr_mag(&rma.data, &bp.data);
        let dot: C64 = rma
            .data
            .iter()
            .zip(&bp.data)
            .map(|(a, b)| b * a.conj())
            .sum();
        let na: f64 = rma.data.iter().map(|v| v.norm_sqr()).sum();
        let nb: f64 = bp.data.iter().map(|v| v.norm_sqr()).sum();
        let gain = dot / na;
        let w = rig.grid.window;
        let n = w.rows * w.cols;
        let mut peaks = Vec::new();
        let mut ratios = Vec::new();
        for (p, _) in &rig.pts {
            let Some(z) = rig.grid.z_m.iter().position(|z| (p[2] - z).abs() < 1e-9) else {
                continue;
            };
            let at = pixel(&w, *p);
            let i = z * n + at.1 * w.cols + at.0;
            ratios.push((rma.data[i] * gain).norm() / bp.data[i].norm());
            peaks.push((local_peak(&rma, z, at), local_peak(&bp, z, at)));
        }
        Agreement {
            mag,
            complex: dot.norm() / (na * nb).sqrt(),
            ratios,
            peaks,
        }
    }

    /// The bars of both tests: magnitudes correlate to 0.999, the complex images to 0.999 up to
    /// one complex gain, each target's value within 1 % of back-projection's through that gain,
    /// and each target's brightest pixel the same in both images and within one pixel of its own.
    fn check(a: &Agreement, rig: &Rig, what: &str) {
        std::println!(
            "{what}: magnitude corr {:.6}, complex corr {:.6}, ratios {:?}, peaks (rma, bp) {:?}",
            a.mag,
            a.complex,
            a.ratios,
            a.peaks
        );
        assert!(a.mag >= 0.999, "{what}: magnitude correlation {}", a.mag);
        assert!(
            a.complex >= 0.999,
            "{what}: complex correlation {}",
            a.complex
        );
        assert!(
            a.ratios.iter().all(|r| (r - 1.0).abs() <= 0.01),
            "{what}: {:?}",
            a.ratios
        );
        let on: Vec<(usize, usize)> = rig
            .pts
            .iter()
            .filter(|(p, _)| rig.grid.z_m.iter().any(|z| (p[2] - z).abs() < 1e-9))
            .map(|(p, _)| pixel(&rig.grid.window, *p))
            .collect();
        assert_eq!(a.peaks.len(), rig.pts.len(), "{what}");
        for (&(r, b), want) in a.peaks.iter().zip(&on) {
            assert_eq!(
                r, b,
                "{what}: the RMA peaks at {r:?}, back-projection at {b:?}"
            );
            assert!(
                r.0.abs_diff(want.0) <= 1 && r.1.abs_diff(want.1) <= 1,
                "{what}: peak {r:?}, target at {want:?}"
            );
        }
    }

    /// The RMA against back-projection (x16) on simulated linear phase histories: the acoustic
    /// band in the line's plane (the zoom-DFT range transform), the radar band on a ground plane
    /// 1 m below a rail with a reference range (the direct range transform, the phase put back),
    /// each under both signs and with the positions in either order; bars in [`check`].
    #[test]
    fn rma_matches_back_projection_on_linear_histories() {
        for rig in [acoustic(), radar()] {
            for sign in [PhaseSign::Minus, PhaseSign::Plus] {
                for reversed in [false, true] {
                    let mut r = rig_clone(&rig);
                    if reversed {
                        r.pos.reverse();
                        if let Some(f) = r.refs.as_mut() {
                            f.reverse();
                        }
                    }
                    let what = std::format!("{} {sign:?} reversed {reversed}", r.name);
                    check(&compare(&r, sign), &r, &what);
                }
            }
        }
    }

    fn rig_clone(r: &Rig) -> Rig {
        Rig {
            name: r.name,
            freqs: r.freqs.clone(),
            c: r.c,
            pos: r.pos.clone(),
            pts: r.pts.clone(),
            grid: r.grid.clone(),
            refs: r.refs.clone(),
        }
    }

    /// A 3-D grid through the acoustic points' plane and 3 cm either side: the planes off the
    /// line go through the direct range transform and still match back-projection.
    #[test]
    fn planes_off_the_line_match_back_projection() {
        let mut rig = acoustic();
        rig.grid.z_m = vec![-0.03, 0.0, 0.03];
        rig.pts[1].0[2] = 0.03;
        rig.pts[2].0[2] = -0.03;
        check(&compare(&rig, PhaseSign::Minus), &rig, "3-D acoustic");
    }

    /// What the RMA path refuses: a bent, an uneven or an oblique aperture, uneven frequencies;
    /// jitter within the tolerance passes.
    #[test]
    fn only_straight_even_apertures_along_x_qualify() {
        let rig = acoustic();
        let data = history(
            &rig.pts,
            &rig.pos,
            &rig.freqs,
            rig.c,
            PhaseSign::Minus,
            None,
        );
        let check = |pos: &[[f64; 3]], freqs: &[f64]| {
            linear_aperture(&PhaseHistory {
                samples: &data,
                freqs_hz: freqs,
                positions_m: pos,
                ref_range_m: None,
                speed_m_s: rig.c,
                sign: PhaseSign::Minus,
            })
        };
        let tol = LINE_TOLERANCE_WAVELENGTHS * 343.0 / 22_000.0;
        let a = check(&rig.pos, &rig.freqs).unwrap();
        assert!(!a.reversed && (a.spacing_m - 0.004).abs() < 1e-12 && a.x_first == -0.2);
        let mut jitter = rig.pos.clone();
        jitter[50][1] += 0.9 * tol;
        assert!(check(&jitter, &rig.freqs).is_ok());
        let mut bent = rig.pos.clone();
        bent[50][1] += 2.0 * tol;
        let e = check(&bent, &rig.freqs).unwrap_err().to_string();
        assert!(e.contains("position 50"), "{e}");
        let mut uneven = rig.pos.clone();
        uneven[30][0] += 0.001;
        assert!(check(&uneven, &rig.freqs).is_err());
        let oblique: Vec<[f64; 3]> = rig.pos.iter().map(|p| [p[0], 0.1 * p[0], 0.0]).collect();
        let e = check(&oblique, &rig.freqs).unwrap_err().to_string();
        assert!(e.contains("not x"), "{e}");
        let mut f = rig.freqs.clone();
        f[5] += 30.0;
        assert!(check(&rig.pos, &f).is_err());
        let curved: Vec<[f64; 3]> = rig
            .pos
            .iter()
            .map(|p| [p[0], 0.2 * p[0] * p[0], 0.0])
            .collect();
        assert!(check(&curved, &rig.freqs).is_err());
        let mut g = rig.grid.clone();
        g.z_m.clear();
        let ph = PhaseHistory {
            samples: &data,
            freqs_hz: &rig.freqs,
            positions_m: &bent,
            ref_range_m: None,
            speed_m_s: rig.c,
            sign: PhaseSign::Minus,
        };
        assert!(rma_history(&ph, &rig.grid, &mut Fft::new()).is_err());
        assert!(rma_history(
            &PhaseHistory {
                positions_m: &rig.pos,
                ..ph
            },
            &g,
            &mut Fft::new()
        )
        .is_err());
    }
}
