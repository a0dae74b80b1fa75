//! CLEAN (Hogbom 1974, as in acoular and the radio-astronomy imagers the paper cites) on the
//! complex image with the full 2-D point response as the dirty beam.
//!
//! Why CLEAN and not the column Lasso as the default's sparse refinement: the RMA image of a point
//! is not separable (the columns beside the peak are not scaled copies of the peak column), so a
//! 1-D model misfits every column but one and the Lasso explains the misfit with extra spikes,
//! which on finer grids moved the focused point by 1 cm (docs/focus.md). CLEAN subtracts the whole
//! 2-D point image, so a point is one component at its own pixel on any grid.
//!
//! Loop: find the brightest residual pixel p, fit the beam shifted onto p to the residual (least
//! squares over the overlap of the two windows), take `gain` times that amplitude as a component
//! at p and subtract it, until the brightest residual is below `stop_rel` of the image's maximum,
//! no component lowers the residual energy any more, or `max_iter`. Output: the
//! components convolved with a Gaussian clean beam plus the residual, so what CLEAN did not model
//! (noise, a far sidelobe outside the beam's window) is kept, not hidden.
use crate::{DspError, C64};
use alloc::vec;
use alloc::vec::Vec;

/// A component that lowers the residual energy by less than this fraction ends the loop.
const STALL: f64 = 1e-9;

/// CLEAN settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CleanOptions {
    /// Loop gain: the fraction of the brightest residual taken per component (0 < gain <= 1).
    pub gain: f64,
    /// Stop when the brightest residual is below this fraction of the image's maximum.
    pub stop_rel: f64,
    /// Component cap.
    pub max_iter: usize,
}

impl Default for CleanOptions {
    fn default() -> Self {
        CleanOptions {
            gain: 0.5,
            stop_rel: 0.01,
            max_iter: 1000,
        }
    }
}

/// What CLEAN did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct CleanStats {
    /// Components taken.
    pub iterations: usize,
    /// Brightest residual over the image's maximum at the end.
    pub residual_rel: f64,
    /// Whether it stopped on `stop_rel` (false: the cap).
    pub converged: bool,
}

/// A dirty beam: the complex image of a unit point (same grid as the data), with the point's own
/// pixel (`r0`, `c0`).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Beam<'a> {
    /// Row-major `rows x cols` complex point image.
    pub data: &'a [C64],
    /// Its point's row.
    pub r0: usize,
    /// Its point's column.
    pub c0: usize,
}

/// Runs CLEAN on `image` (`rows x cols`, row-major); returns (components, residual, stats).
pub(super) fn clean(
    image: &[C64],
    rows: usize,
    cols: usize,
    beam: &Beam,
    opts: &CleanOptions,
) -> Result<(Vec<C64>, Vec<C64>, CleanStats), DspError> {
    let n = rows.checked_mul(cols).unwrap_or(0);
    if n == 0 || image.len() != n || beam.data.len() != n || beam.r0 >= rows || beam.c0 >= cols {
        return Err(DspError::InvalidParameter(
            "CLEAN needs an image and a beam of the same rows x cols, the beam's point inside"
                .into(),
        ));
    }
    if !(opts.gain > 0.0 && opts.gain <= 1.0 && opts.stop_rel.is_finite() && opts.stop_rel >= 0.0) {
        return Err(DspError::InvalidParameter(alloc::format!(
            "CLEAN gain must be in (0, 1] and stop_rel >= 0 (got {} and {})",
            opts.gain,
            opts.stop_rel
        )));
    }
    if !image
        .iter()
        .chain(beam.data)
        .all(|v| v.re.is_finite() && v.im.is_finite())
    {
        return Err(DspError::NonFinite);
    }
    let b0 = beam.data[beam.r0 * cols + beam.c0];
    let bpeak = beam.data.iter().map(|v| v.norm()).fold(0.0, f64::max);
    if !(b0.norm() > 1e-6 * bpeak) {
        return Err(DspError::NoSignal(
            "the point response is zero at the point".into(),
        ));
    }
    let mut res = image.to_vec();
    let mut comp = vec![C64::new(0.0, 0.0); n];
    let argmax = |v: &[C64]| {
        let mut best = (0, 0.0);
        for (i, z) in v.iter().enumerate() {
            let a = z.norm_sqr();
            if a > best.1 {
                best = (i, a);
            }
        }
        (best.0, crate::m::sqrt(best.1))
    };
    let (_, peak) = argmax(&res);
    let mut stats = CleanStats {
        converged: true,
        ..Default::default()
    };
    if peak == 0.0 {
        return Ok((comp, res, stats));
    }
    let stop = opts.stop_rel * peak;
    let mut energy: f64 = res.iter().map(|v| v.norm_sqr()).sum();
    loop {
        let (p, a) = argmax(&res);
        stats.residual_rel = a / peak;
        if a <= stop {
            break;
        }
        if stats.iterations >= opts.max_iter {
            stats.converged = false;
            break;
        }
        stats.iterations += 1;
        // Beam pixel (br, bc) lands on (br + pr - r0, bc + pc - c0).
        let (pr, pc) = ((p / cols) as isize, (p % cols) as isize);
        let (dr, dc) = (pr - beam.r0 as isize, pc - beam.c0 as isize);
        let r_lo = dr.max(0) as usize;
        let r_hi = (rows as isize + dr).min(rows as isize) as usize;
        let c_lo = dc.max(0) as usize;
        let c_hi = (cols as isize + dc).min(cols as isize) as usize;
        // The amplitude is the least-squares fit of the shifted beam to the residual (matching
        // pursuit), not residual[p] / beam[0] (Hogbom's): with a beam that fits the data only
        // approximately the latter can add more than it removes and diverge; the fit always
        // lowers the residual energy, by gain (2 - gain) |<B, res>|^2 / ||B||^2.
        let (mut dot, mut bb) = (C64::new(0.0, 0.0), 0.0);
        for r in r_lo..r_hi {
            let br = (r as isize - dr) as usize;
            let src = &beam.data[br * cols + (c_lo as isize - dc) as usize..];
            let dst = &res[r * cols + c_lo..r * cols + c_hi];
            for (d, s) in dst.iter().zip(src) {
                dot += s.conj() * d;
                bb += s.norm_sqr();
            }
        }
        if !(bb > 0.0) {
            break;
        }
        let amp = dot / bb * opts.gain;
        let gain_energy = opts.gain * (2.0 - opts.gain) * dot.norm_sqr() / bb;
        if gain_energy <= STALL * energy {
            break; // no component lowers the residual any more: what is left is not beam-shaped
        }
        energy -= gain_energy;
        comp[p] += amp;
        for r in r_lo..r_hi {
            let br = (r as isize - dr) as usize;
            let src = &beam.data[br * cols + (c_lo as isize - dc) as usize..];
            let dst = &mut res[r * cols + c_lo..r * cols + c_hi];
            for (d, s) in dst.iter_mut().zip(src) {
                *d -= s * amp;
            }
        }
    }
    Ok((comp, res, stats))
}

/// `components` convolved with the separable real kernels `ky` (along rows) and `kx` (along
/// columns), both odd and centred, plus `residual`.
pub(super) fn restore(
    components: &[C64],
    residual: &[C64],
    rows: usize,
    cols: usize,
    ky: &[f64],
    kx: &[f64],
) -> Vec<C64> {
    let (hy, hx) = ((ky.len() / 2) as isize, (kx.len() / 2) as isize);
    let mut tmp = vec![C64::new(0.0, 0.0); rows * cols];
    for (i, c) in components.iter().enumerate() {
        if c.norm_sqr() == 0.0 {
            continue;
        }
        let (r, col) = ((i / cols) as isize, (i % cols) as isize);
        for (t, &w) in kx.iter().enumerate() {
            let cc = col + t as isize - hx;
            if (0..cols as isize).contains(&cc) {
                tmp[r as usize * cols + cc as usize] += c * w;
            }
        }
    }
    let mut out = residual.to_vec();
    for r in 0..rows as isize {
        for (t, &w) in ky.iter().enumerate() {
            let rr = r + t as isize - hy;
            if !(0..rows as isize).contains(&rr) {
                continue;
            }
            let src = &tmp[r as usize * cols..(r as usize + 1) * cols];
            let dst = &mut out[rr as usize * cols..(rr as usize + 1) * cols];
            for (d, s) in dst.iter_mut().zip(src) {
                *d += s * w;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blob(rows: usize, cols: usize, r0: f64, c0: f64) -> Vec<C64> {
        (0..rows * cols)
            .map(|i| {
                let (r, c) = ((i / cols) as f64 - r0, (i % cols) as f64 - c0);
                let a = (-(r * r) / 8.0 - (c * c) / 18.0).exp();
                C64::from_polar(a * (1.0 + 0.3 * (r / 2.0).cos()), 0.4 * r)
            })
            .collect()
    }

    #[test]
    fn clean_finds_two_points_at_their_pixels_and_restores_exactly_where_modelled() {
        let (rows, cols) = (41, 31);
        let beam = blob(rows, cols, 20.0, 15.0);
        let b = Beam {
            data: &beam,
            r0: 20,
            c0: 15,
        };
        let mut img = vec![C64::new(0.0, 0.0); rows * cols];
        for (pr, pc, a) in [
            (9usize, 7usize, C64::new(0.0, 2.0)),
            (30, 24, C64::new(-1.0, 0.5)),
        ] {
            let (dr, dc) = (pr as isize - 20, pc as isize - 15);
            for r in 0..rows as isize {
                for c in 0..cols as isize {
                    let (br, bc) = (r - dr, c - dc);
                    if (0..rows as isize).contains(&br) && (0..cols as isize).contains(&bc) {
                        img[(r as usize) * cols + c as usize] +=
                            beam[br as usize * cols + bc as usize] * a;
                    }
                }
            }
        }
        let o = CleanOptions {
            stop_rel: 1e-6,
            ..Default::default()
        };
        let (comp, res, st) = clean(&img, rows, cols, &b, &o).unwrap();
        assert!(st.converged && st.residual_rel <= 1e-6, "{st:?}");
        assert!((comp[9 * cols + 7] - C64::new(0.0, 2.0)).norm() < 1e-4);
        assert!((comp[30 * cols + 24] - C64::new(-1.0, 0.5)).norm() < 1e-4);
        let elsewhere: f64 = comp
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 9 * cols + 7 && *i != 30 * cols + 24)
            .map(|(_, v)| v.norm())
            .sum();
        assert!(elsewhere < 1e-4, "{elsewhere}");
        assert!(res.iter().all(|v| v.norm() < 3e-6));
        // Restoring with a delta beam gives the components back (plus the tiny residual).
        let out = restore(&comp, &res, rows, cols, &[1.0], &[0.0, 1.0, 0.0]);
        assert!(out.iter().zip(&comp).all(|(a, b)| (a - (b)).norm() < 1e-5));
    }

    #[test]
    fn clean_rejects_bad_input_and_returns_zero_for_silence() {
        let beam = blob(5, 5, 2.0, 2.0);
        let b = Beam {
            data: &beam,
            r0: 2,
            c0: 2,
        };
        let zero = vec![C64::new(0.0, 0.0); 25];
        let (c, r, st) = clean(&zero, 5, 5, &b, &CleanOptions::default()).unwrap();
        assert!(c.iter().chain(&r).all(|v| v.norm() == 0.0) && st.iterations == 0);
        let mut nan = zero.clone();
        nan[3] = C64::new(f64::NAN, 0.0);
        assert!(clean(&nan, 5, 5, &b, &CleanOptions::default()).is_err());
        assert!(clean(&zero, 5, 4, &b, &CleanOptions::default()).is_err());
        let bad = CleanOptions {
            gain: 0.0,
            ..Default::default()
        };
        assert!(clean(&zero, 5, 5, &b, &bad).is_err());
        let dead = vec![C64::new(0.0, 0.0); 25];
        let bd = Beam {
            data: &dead,
            r0: 2,
            c0: 2,
        };
        assert!(clean(&beam, 5, 5, &bd, &CleanOptions::default()).is_err());
    }
}
