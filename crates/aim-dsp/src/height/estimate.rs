//! Per pixel: the path difference between the mics as the maximum likelihood over the sub-bands'
//! cross-products within the unambiguous interval (the slope across the sub-bands resolves the
//! carrier's wraps, the carrier gives the precision: split-spectrum unwrapping), the coherence
//! after compensating it, an envelope check for heights beyond the interval, and z by the exact
//! geometry.
use super::former3d::dist3;
use super::HeightConfig;
use crate::geometry::Window;
use crate::image::ComplexImage;
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// What the estimator found at one pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightPixel {
    /// Height, m, when confident.
    pub z_m: Option<f64>,
    /// Two-mic coherence over the window, after compensating the estimated path difference in
    /// each sub-band.
    pub coherence: f64,
    /// Mean full-band magnitude of both channels relative to the peak.
    pub level: f64,
    /// Bright and coherent, but its height lies beyond the unambiguous interval.
    pub beyond: bool,
    /// The estimated path difference (mic b minus mic a), m, when estimated.
    pub path_m: f64,
}

/// The Cramer-Rao bound of the path difference between the mics, m: a phase difference measured
/// at `f_hz` with `looks` independent looks at coherence `gamma` has variance
/// (1 - gamma^2) / (2 looks gamma^2) (Rodriguez and Martin 1992), and the path is c phi / (2 pi f).
pub fn crb_path_m(gamma: f64, looks: f64, f_hz: f64, c: f64) -> f64 {
    let var_phi = (1.0 - gamma * gamma) / (2.0 * looks * gamma * gamma);
    c * m::sqrt(var_phi) / (2.0 * PI * f_hz)
}

/// The bound of the height, m: the path's bound times R / B (the path difference is B z / R).
pub fn crb_height_m(
    gamma: f64,
    looks: f64,
    f_hz: f64,
    c: f64,
    range_m: f64,
    baseline_m: f64,
) -> f64 {
    crb_path_m(gamma, looks, f_hz, c) * range_m / baseline_m
}

/// The inversion's precision, m: a micrometre, under a fiftieth of the best precision measured
/// (0.07 mm at 0 dB SNR, docs/height.md section 6), so no figure depends on it.
const Z_TOLERANCE_M: f64 = 1e-6;

/// A pixel takes a wrap other than its own maximum likelihood's only when that wrap's likelihood
/// is at least this share of the maximum: well above the 0.385 a noiseless pixel's neighbouring
/// wrap has with two sub-bands (docs/height.md section 3), so only near-ties are re-wrapped.
const REWRAP_TIE: f64 = 0.7;

/// The whole-period shifts a region's pooled likelihood chooses among.
const SHIFTS: [f64; 5] = [-2.0, -1.0, 0.0, 1.0, 2.0];

/// Distance between the two mics, m.
pub(crate) fn baseline(a: [f64; 3], b: [f64; 3]) -> f64 {
    dist3(a, b)
}

/// Mic a's and mic b's two-way path gradients along range (y) at the window's centre on the
/// z = 0 plane, averaged over the speakers. A rough surface there shows wavenumber k g to each,
/// so b's frequencies g_a / g_b times a's see the same surface spectrum (InSAR's common-band
/// filtering; the ratio is 1 when the mics are placed alike).
pub(crate) fn range_gradients(speakers: &[[f64; 3]], mics: [[f64; 3]; 2], w: &Window) -> [f64; 2] {
    let p = [
        0.5 * (w.x_m[0] + w.x_m[1]),
        0.5 * (w.y_m[0] + w.y_m[1]),
        0.0,
    ];
    let n = speakers.len().max(1) as f64;
    mics.map(|mic| {
        speakers
            .iter()
            .map(|s| {
                let q = [s[0] + mic[0], s[1] + mic[1], s[2] + mic[2]];
                (p[1] - s[1]) / dist3(p, *s).max(1e-12) + (p[1] - q[1]) / dist3(p, q).max(1e-12)
            })
            .sum::<f64>()
            / n
    })
}

/// Sums of a quantity over the averaging window around every pixel (edges: what lies inside).
fn box_sum<T: Copy + core::ops::AddAssign + Default>(
    v: &[T],
    rows: usize,
    cols: usize,
    hy: usize,
    hx: usize,
) -> Vec<T> {
    if rows == 0 || cols == 0 {
        return v.to_vec();
    }
    // Separable: along x, then along y; each sum adds its terms in ascending index as a plain
    // loop would, but a whole row at a time (contiguous, so it vectorises).
    let mut tmp = vec![T::default(); v.len()];
    for (src, dst) in v.chunks_exact(cols).zip(tmp.chunks_exact_mut(cols)) {
        for o in -(hx.min(cols) as isize)..=hx.min(cols) as isize {
            // Output c takes src[c + o] where 0 <= c + o < cols.
            let (c0, c1) = (
                (-o).max(0) as usize,
                (cols as isize - o).min(cols as isize) as usize,
            );
            let s0 = (c0 as isize + o) as usize;
            for (d, &x) in dst[c0..c1].iter_mut().zip(&src[s0..s0 + (c1 - c0)]) {
                *d += x;
            }
        }
    }
    let mut out = vec![T::default(); v.len()];
    for r in 0..rows {
        let dst = &mut out[r * cols..(r + 1) * cols];
        for rr in r.saturating_sub(hy)..(r + hy + 1).min(rows) {
            for (d, &x) in dst.iter_mut().zip(&tmp[rr * cols..(rr + 1) * cols]) {
                *d += x;
            }
        }
    }
    out
}

pub(crate) struct Estimator<'a> {
    window: &'a Window,
    cfg: &'a HeightConfig,
    centres: &'a [f64],
    /// Both mics' positions at every few chirps' speakers (the forward model's mean over the
    /// aperture).
    mic_at: Vec<[[f64; 3]; 2]>,
    /// b's frequencies over a's ([`wavenumber_ratio`]): a's path enters the phase at a's.
    ratio: f64,
    /// Each channel's full-band magnitude (the sum of its sub-band images).
    mag: [Vec<f64>; 2],
    /// The two channels' mean magnitude per pixel (the map's level) and its peak.
    mean: Vec<f64>,
    peak: f64,
    /// Per sub-band: window sums of b conj(a), and of each channel's power.
    sub_cross: Vec<Vec<C64>>,
    sub_power: [Vec<Vec<f64>>; 2],
    ycen: [Vec<f64>; 2],
    grid: Grid,
}

/// What a pixel's magnitude is measured against ([`Estimator::levels`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Levels {
    /// The peak magnitude: a pixel's level is its magnitude over it.
    pub(crate) peak: f64,
    /// The power a pixel must exceed (the contrast floor).
    pub(crate) floor: f64,
}

/// The coarse search's grid of path differences over the unambiguous interval, the same at every
/// pixel: each sub-band's phasor e^{j 2 pi f_k p / c} at every step, computed once.
struct Grid {
    /// Half the interval, m: the grid runs from -half to +half.
    half: f64,
    /// Step, m.
    h: f64,
    /// Steps across the interval (the grid has steps + 1 points).
    steps: usize,
    /// Per sub-band, the phasors' cosines and sines at the steps -1 to steps + 1 (entry s + 1
    /// is step s), apart so that a pixel's scan over them vectorises.
    cos: Vec<Vec<f64>>,
    sin: Vec<Vec<f64>>,
}

/// Half-width of the coarse estimate's unambiguous path interval for sub-bands centred at
/// `centres` (at least two), m: c / (2 spacing).
fn path_interval(centres: &[f64], c: f64) -> f64 {
    let k = centres.len();
    let spacing = (centres[k - 1] - centres[0]) / (k - 1) as f64;
    c / (2.0 * spacing)
}

/// The coarse search's step, m: a 48th of the highest sub-band's wavelength.
fn search_step(centres: &[f64], c: f64) -> f64 {
    let fmax = centres.iter().cloned().fold(0.0, f64::max);
    c / (fmax * 48.0)
}

impl Grid {
    /// The interval +-c / (2 spacing of the sub-band centres) in steps of a 48th of the highest
    /// sub-band's wavelength ([`Estimator::path_interval`], [`Estimator::search_step`]).
    fn new(centres: &[f64], c: f64) -> Self {
        let half = path_interval(centres, c);
        let steps = ((2.0 * half) / search_step(centres, c)).ceil() as usize;
        let h = 2.0 * half / steps as f64;
        let phasors: Vec<Vec<C64>> = centres
            .iter()
            .map(|&f| {
                (0..steps + 3)
                    .map(|e| crate::cis(2.0 * PI * f * (-half + h * (e as f64 - 1.0)) / c))
                    .collect()
            })
            .collect();
        let part = |f: fn(&C64) -> f64| phasors.iter().map(|t| t.iter().map(f).collect()).collect();
        Grid {
            half,
            h,
            steps,
            cos: part(|v| v.re),
            sin: part(|v| v.im),
        }
    }
}

impl<'a> Estimator<'a> {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        ia: &[ComplexImage],
        ib: &[ComplexImage],
        centres: &'a [f64],
        window: &'a Window,
        cfg: &'a HeightConfig,
        speakers: &[[f64; 3]],
        mics: [[f64; 3]; 2],
        ratio: f64,
    ) -> Self {
        let (rows, cols) = (window.rows, window.cols);
        let n = rows * cols;
        let sum_bands = |im: &[ComplexImage]| {
            (0..n)
                .map(|i| im.iter().map(|b| b.data[i]).sum::<C64>())
                .collect::<Vec<C64>>()
        };
        let full = [sum_bands(ia), sum_bands(ib)];
        let hx = (0.5 * cfg.window_m / window.dx().max(1e-12)).round() as usize;
        let hy = (0.5 * cfg.window_m / window.dy().max(1e-12)).round() as usize;
        let cross = || -> Vec<Vec<C64>> {
            ia.iter()
                .zip(ib)
                .map(|(a, b)| {
                    let p: Vec<C64> = (0..n).map(|i| b.data[i] * a.data[i].conj()).collect();
                    box_sum(&p, rows, cols, hy, hx)
                })
                .collect()
        };
        let pw = |f: &[C64]| f.iter().map(|v| v.norm_sqr()).collect::<Vec<f64>>();
        let power = || {
            [ia, ib].map(|im| {
                im.iter()
                    .map(|b| box_sum(&pw(&b.data), rows, cols, hy, hx))
                    .collect::<Vec<_>>()
            })
        };
        let he = (0.5 * cfg.envelope_m / window.dy().max(1e-12)).round() as usize;
        let ycen = |p: &[f64]| {
            let wy: Vec<f64> = (0..n).map(|i| p[i] * window.y(i / cols)).collect();
            let (s, sy) = (
                box_sum(p, rows, cols, he, hx),
                box_sum(&wy, rows, cols, he, hx),
            );
            (0..n)
                .map(|i| sy[i] / s[i].max(1e-300))
                .collect::<Vec<f64>>()
        };
        // Each channel's full-band power: its range centroids and its magnitude.
        let full_power = [pw(&full[0]), pw(&full[1])];
        let centroids = || [ycen(&full_power[0]), ycen(&full_power[1])];
        // The window sums are independent: with `std`, on two cores.
        let ((sub_cross, sub_power), ycen) = super::join(|| super::join(cross, power), centroids);
        let mag: [Vec<f64>; 2] = full_power.map(|p| p.into_iter().map(m::sqrt).collect());
        let mean: Vec<f64> = (0..n).map(|i| 0.5 * (mag[0][i] + mag[1][i])).collect();
        let peak = mean.iter().cloned().fold(0.0, f64::max).max(1e-300);
        let step = speakers.len().div_ceil(9).max(1);
        let speakers: Vec<[f64; 3]> = speakers.iter().step_by(step).copied().collect();
        let mic_at = speakers
            .iter()
            .map(|s| mics.map(|o| [s[0] + o[0], s[1] + o[1], s[2] + o[2]]))
            .collect();
        let grid = Grid::new(centres, cfg.sound_speed);
        Estimator {
            window,
            cfg,
            centres,
            mic_at,
            ratio,
            mag,
            mean,
            peak,
            sub_cross,
            sub_power,
            ycen,
            grid,
        }
    }

    /// Half-width of the coarse estimate's unambiguous path interval, m: c / (2 spacing).
    fn path_interval(&self) -> f64 {
        path_interval(self.centres, self.cfg.sound_speed)
    }

    /// z whose path difference is `path` at pixel (x, y) within +-0.9 y, to [`Z_TOLERANCE_M`].
    /// The forward model: the path difference (mic b minus mic a) of a scatterer at height z seen
    /// at pixel (x, y) of the z = 0 image, averaged over the aperture's speakers; a's part scaled
    /// by a's frequencies over b's, since the cross-products' phase is taken at b's. Solved by
    /// false position with the Illinois step inside the bracket (the path is smooth and nearly
    /// linear in z, so a handful of evaluations instead of bisection's twenty), each evaluation
    /// with [`Self::forward`]; None when the geometry holds no such height.
    fn invert(&self, x: f64, y: f64, path: f64) -> Option<f64> {
        let g = self.forward(x, y);
        let f = |z: f64| g(z) - path;
        let zmax = 0.9 * y;
        let (mut lo, mut hi) = (-zmax, zmax);
        let (mut flo, mut fhi) = (f(lo), f(hi));
        if flo * fhi > 0.0 {
            return None;
        }
        let mut side = 0i8;
        let mut last = f64::NAN;
        for _ in 0..64 {
            if hi - lo <= Z_TOLERANCE_M {
                break;
            }
            let mut z = (lo * fhi - hi * flo) / (fhi - flo);
            if !(z > lo && z < hi) {
                z = 0.5 * (lo + hi);
            }
            // Converged: the step is far below the tolerance.
            if m::fabs(z - last) < 0.01 * Z_TOLERANCE_M {
                return Some(z);
            }
            last = z;
            let fz = f(z);
            if fz == 0.0 {
                return Some(z);
            }
            if (fz < 0.0) == (flo < 0.0) {
                (lo, flo) = (z, fz);
                if side == -1 {
                    fhi *= 0.5;
                }
                side = -1;
            } else {
                (hi, fhi) = (z, fz);
                if side == 1 {
                    flo *= 0.5;
                }
                side = 1;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// The forward model at pixel (x, y) as a function of z (the z = 0 distances computed once).
    fn forward(&self, x: f64, y: f64) -> impl Fn(f64) -> f64 + '_ {
        let p0 = [x, y, 0.0];
        let mics = &self.mic_at;
        let n = mics.len() as f64;
        let at_zero: f64 = mics
            .iter()
            .map(|q| dist3(q[1], p0) - dist3(q[0], p0) / self.ratio)
            .sum();
        move |z: f64| {
            let pz = [x, m::sqrt((y * y - z * z).max(1e-12)), z];
            let acc: f64 = mics
                .iter()
                .map(|q| dist3(q[1], pz) - dist3(q[0], pz) / self.ratio)
                .sum();
            (acc - at_zero) / n
        }
    }

    /// Whether [`Self::invert`] finds a height for `path` at pixel (x, y) (its bracket holds it).
    fn bracketed(&self, x: f64, y: f64, path: f64) -> bool {
        let g = self.forward(x, y);
        let zmax = 0.9 * y;
        !((g(-zmax) - path) * (g(zmax) - path) > 0.0)
    }

    /// The heights [`Self::run`] left NaN without `solve`: the same inversions, done now.
    pub(crate) fn solve(&self, px: &mut [HeightPixel]) {
        let cols = self.window.cols;
        let one = |(i, p): (usize, &mut HeightPixel)| {
            if p.z_m.is_some_and(f64::is_nan) {
                let (x, y) = (self.window.x(i % cols), self.window.y(i / cols));
                p.z_m = self.invert(x, y, p.path_m);
            }
        };
        #[cfg(feature = "std")]
        {
            use rayon::prelude::*;
            px.par_iter_mut().enumerate().for_each(one);
        }
        #[cfg(not(feature = "std"))]
        px.iter_mut().enumerate().for_each(one);
    }

    /// The unambiguous height interval at pixel (x, y), +- m (the smaller side).
    pub(crate) fn unambiguous_z(&self, p: [f64; 2]) -> f64 {
        let d = self.path_interval();
        let up = self.invert(p[0], p[1], d).map_or(0.9 * p[1], m::fabs);
        let down = self.invert(p[0], p[1], -d).map_or(0.9 * p[1], m::fabs);
        up.min(down)
    }

    /// The likelihood of path difference `p` at pixel `i`: Re sum_k C_k e^{j 2 pi f_k p / c}.
    fn likelihood(&self, i: usize, p: f64) -> f64 {
        let c = self.cfg.sound_speed;
        self.sub_cross
            .iter()
            .zip(self.centres)
            .map(|(cc, &f)| {
                let ph = 2.0 * PI * f * p / c;
                (cc[i] * C64::new(m::cos(ph), m::sin(ph))).re
            })
            .sum()
    }

    /// The coarse search's step, m: a 48th of the highest sub-band's wavelength.
    fn search_step(&self) -> f64 {
        search_step(self.centres, self.cfg.sound_speed)
    }

    /// The carrier's period in path, m: the likelihood's neighbouring maxima lie this far apart.
    fn carrier_period(&self) -> f64 {
        let fc = self.centres.iter().sum::<f64>() / self.centres.len() as f64;
        self.cfg.sound_speed / fc
    }

    /// The likelihood's local maximum nearest `p` at pixel `i` (hill climb on the search grid,
    /// then a parabola through the neighbours) and its value.
    fn local_max(&self, i: usize, p: f64) -> (f64, f64) {
        // Newton on the closed-form derivatives while the curvature is negative (a few steps
        // from a start within a quarter period), else a hill climb on the search grid.
        let c = self.cfg.sound_speed;
        let mut q = p;
        for _ in 0..6 {
            let (mut d1, mut d2) = (0.0, 0.0);
            for (cc, &f) in self.sub_cross.iter().zip(self.centres) {
                let w = 2.0 * PI * f / c;
                let v = cc[i] * C64::new(m::cos(w * q), m::sin(w * q));
                d1 -= w * v.im;
                d2 -= w * w * v.re;
            }
            if !(d2 < 0.0) {
                break;
            }
            let step = -d1 / d2;
            q += step;
            if m::fabs(step) < 1e-9 {
                if m::fabs(q - p) < 0.5 * self.carrier_period() {
                    return (q, self.likelihood(i, q));
                }
                break;
            }
        }
        let h = self.search_step();
        let (mut best, mut bv) = (p, self.likelihood(i, p));
        for _ in 0..48 {
            let (lo, hi) = (self.likelihood(i, best - h), self.likelihood(i, best + h));
            if hi > bv && hi >= lo {
                (best, bv) = (best + h, hi);
            } else if lo > bv {
                (best, bv) = (best - h, lo);
            } else {
                let den = lo - 2.0 * bv + hi;
                if den < 0.0 {
                    best += 0.5 * h * (lo - hi) / den;
                }
                return (best, self.likelihood(i, best));
            }
        }
        (best, bv)
    }

    /// Coarse path difference: the maximum over the interval of Re sum_k C_k e^{j 2 pi f_k d / c},
    /// on the search grid ([`Grid`]), refined by a parabola through the grid's neighbours.
    fn coarse(&self, i: usize) -> f64 {
        let g = &self.grid;
        // Re(C e^{j phi}) = C.re cos phi - C.im sin phi, summed over the sub-bands.
        let at = |s: usize| -> f64 {
            self.sub_cross
                .iter()
                .enumerate()
                .map(|(k, cc)| cc[i].re * g.cos[k][s] - cc[i].im * g.sin[k][s])
                .sum()
        };
        // Entry s + 1 is grid step s (one entry beyond each end for the parabola). The scan a
        // block of steps at a time: each block's sums band by band (the same terms added in the
        // same order as `at`), then the first maximum in step order.
        const BLOCK: usize = 64;
        let mut sums = [0.0f64; BLOCK];
        let (mut best, mut bv) = (1, f64::NEG_INFINITY);
        let mut e0 = 1;
        while e0 <= g.steps + 1 {
            let e1 = (e0 + BLOCK).min(g.steps + 2);
            let sums = &mut sums[..e1 - e0];
            sums.fill(0.0);
            for (k, cc) in self.sub_cross.iter().enumerate() {
                let (cr, ci) = (cc[i].re, cc[i].im);
                let terms = g.cos[k][e0..e1].iter().zip(&g.sin[k][e0..e1]);
                for (l, (&c, &s)) in sums.iter_mut().zip(terms) {
                    *l += cr * c - ci * s;
                }
            }
            for (j, &l) in sums.iter().enumerate() {
                if l > bv {
                    (best, bv) = (e0 + j, l);
                }
            }
            e0 = e1;
        }
        let (a, b) = (at(best - 1), at(best + 1));
        let mut p = -g.half + g.h * (best - 1) as f64;
        let den = a - 2.0 * bv + b;
        if den < 0.0 {
            p += 0.5 * g.h * (a - b) / den;
        }
        p
    }

    /// The surface's path gradient along range (d path / d y): the median over the pixels with a
    /// height whose neighbour two sub-band range cells further has one too (closer pairs share
    /// a cell's speckle and read flat; wrong wraps are outliers); None with fewer pairs than two
    /// averaging windows hold pixels.
    pub(crate) fn path_slope(&self, px: &[HeightPixel]) -> Option<f64> {
        let (rows, cols) = (self.window.rows, self.window.cols);
        let dy = self.window.dy();
        // Two sub-band range cells: c / (2 sub-band width) each, the width being the centres'
        // spacing.
        let cells = 2.0 * self.path_interval();
        let k = ((cells / dy.max(1e-12)).round() as usize).max(1);
        if rows <= k {
            return None;
        }
        let mut d: Vec<f64> = (0..(rows - k) * cols)
            .filter(|&i| px[i].z_m.is_some() && px[i + k * cols].z_m.is_some())
            .map(|i| (px[i + k * cols].path_m - px[i].path_m) / (k as f64 * dy))
            .collect();
        let min_px =
            2.0 * self.cfg.window_m * self.cfg.window_m / (self.window.dx() * dy).max(1e-300);
        if (d.len() as f64) < min_px.max(1.0) {
            return None;
        }
        let mid = d.len() / 2;
        Some(*d.select_nth_unstable_by(mid, f64::total_cmp).1)
    }

    /// Each channel's full-band magnitude over the peak of the two channels' mean.
    pub(crate) fn channel_magnitudes(&self) -> [Vec<f32>; 2] {
        let m = |k: usize| self.mag[k].iter().map(|v| (v / self.peak) as f32).collect();
        [m(0), m(1)]
    }

    /// Resolves the carrier's wrap over connected surfaces instead of pixel by pixel (the sub-band
    /// envelope alone picks a neighbouring wrap once a sub-band's phase noise passes about
    /// 0.3 rad, docs/height.md section 3). Quality-guided: from the most coherent unvisited pixel,
    /// each next pixel of the frontier (most coherent first) takes the likelihood maximum nearest
    /// its placed neighbours' mean path; a pixel farther than `max_wrap_share` of a carrier period
    /// from them starts its own region. Each region then takes the whole-period shift that
    /// maximises its summed likelihood (the envelope's evidence pooled over the region) within
    /// the unambiguous interval, and its heights are recomputed.
    pub(crate) fn unwrap_regions(&self, px: &mut [HeightPixel]) {
        use alloc::collections::BinaryHeap;
        let (rows, cols) = (self.window.rows, self.window.cols);
        let n = rows * cols;
        let period = self.carrier_period();
        let limit = self.cfg.max_wrap_share * period;
        let hx = (0.5 * self.cfg.window_m / self.window.dx().max(1e-12)).round() as usize;
        let hy = (0.5 * self.cfg.window_m / self.window.dy().max(1e-12)).round() as usize;
        // Coherence as an orderable key (in [0, 1]).
        let key = |i: usize| (px[i].coherence * 1e9) as u64;
        let mut region = vec![usize::MAX; n];
        let mut path = vec![f64::NAN; n];
        let mut waiting = vec![false; n];
        let mut seeds: Vec<usize> = (0..n).filter(|&i| px[i].z_m.is_some()).collect();
        seeds.sort_by_key(|&i| core::cmp::Reverse(key(i)));
        let mut regions: Vec<Vec<usize>> = Vec::new();
        let neighbours = |i: usize| {
            let (r, c) = ((i / cols) as isize, (i % cols) as isize);
            (-1isize..=1)
                .flat_map(move |dr| (-1isize..=1).map(move |dc| (r + dr, c + dc)))
                .filter(move |&(rr, cc)| {
                    (rr, cc) != (r, c)
                        && rr >= 0
                        && cc >= 0
                        && (rr as usize) < rows
                        && (cc as usize) < cols
                })
                .map(move |(rr, cc)| rr as usize * cols + cc as usize)
        };
        for &s in &seeds {
            if region[s] != usize::MAX {
                continue;
            }
            let id = regions.len();
            let mut members = vec![s];
            region[s] = id;
            path[s] = px[s].path_m;
            let mut heap = BinaryHeap::new();
            // A pixel waiting in the heap is not queued again: its copies would come out one
            // after the other with nothing placed between them, so only the first could count.
            let queued = |i: usize,
                          heap: &mut BinaryHeap<(u64, usize)>,
                          region: &[usize],
                          waiting: &mut [bool]| {
                for j in neighbours(i) {
                    if region[j] == usize::MAX && px[j].z_m.is_some() && !waiting[j] {
                        waiting[j] = true;
                        heap.push((key(j), j));
                    }
                }
            };
            queued(s, &mut heap, &region, &mut waiting);
            let mut placed: Vec<f64> = Vec::new();
            while let Some((_, j)) = heap.pop() {
                waiting[j] = false;
                if region[j] != usize::MAX {
                    continue;
                }
                // The reference: the median of the region's placed pixels within the averaging
                // window (not just the 8 neighbours, so that a chain of noisy pixels cannot walk
                // the region onto the next wrap).
                let (r, c) = (j / cols, j % cols);
                placed.clear();
                for rr in r.saturating_sub(hy)..(r + hy + 1).min(rows) {
                    for cc in c.saturating_sub(hx)..(c + hx + 1).min(cols) {
                        let q = rr * cols + cc;
                        if region[q] == id {
                            placed.push(path[q]);
                        }
                    }
                }
                let mid = placed.len() / 2;
                let reference = *placed.select_nth_unstable_by(mid, f64::total_cmp).1;
                let k = m::round((reference - px[j].path_m) / period);
                let (p, jp) = if k == 0.0 {
                    (px[j].path_m, 0.0)
                } else {
                    self.local_max(j, px[j].path_m + k * period)
                };
                // Continuity may overrule a pixel's own evidence only where it is nearly tied
                // (a clean pixel's neighbouring wrap holds 0.385 of its peak): otherwise the
                // pixel belongs to another surface (a step in height, a bridge of sidelobes).
                let tied = || jp >= REWRAP_TIE * self.likelihood(j, px[j].path_m);
                if m::fabs(p - reference) > limit || (k != 0.0 && !tied()) {
                    continue;
                }
                region[j] = id;
                path[j] = p;
                members.push(j);
                queued(j, &mut heap, &region, &mut waiting);
            }
            regions.push(members);
        }
        // A region smaller than two averaging windows holds too few independent looks for a
        // pooled wrap: it keeps its pixels' own.
        let min_px = 2.0 * self.cfg.window_m * self.cfg.window_m
            / (self.window.dx() * self.window.dy()).max(1e-300);
        for members in &regions {
            if (members.len() as f64) < min_px {
                // A point's response, a fragment: each pixel's own evidence, as flooded.
                for &i in members {
                    self.place(&mut px[i], i, path[i]);
                }
                continue;
            }
            // The shift the region's pooled likelihood prefers (its pixels then beyond the
            // interval are left without a height by `place`).
            // Each member's sub-band terms at its own path once; a shift d then turns band k's
            // term by the same e^{j w_k d} for every member.
            let c = self.cfg.sound_speed;
            let turns: Vec<[C64; 5]> = self
                .centres
                .iter()
                .map(|&f| {
                    core::array::from_fn(|s| crate::cis(2.0 * PI * f * SHIFTS[s] * period / c))
                })
                .collect();
            let mut totals = [0.0; 5];
            for &i in members {
                for (k, (cc, &f)) in self.sub_cross.iter().zip(self.centres).enumerate() {
                    let v = cc[i] * crate::cis(2.0 * PI * f * path[i] / c);
                    for (t, w) in totals.iter_mut().zip(&turns[k]) {
                        *t += (v * w).re;
                    }
                }
            }
            let mut best = (0i32, f64::NEG_INFINITY);
            for (&shift, &total) in SHIFTS.iter().zip(&totals) {
                if total > best.1 {
                    best = (shift as i32, total);
                }
            }
            for &i in members {
                let p = if best.0 == 0 {
                    path[i]
                } else {
                    self.local_max(i, path[i] + best.0 as f64 * period).0
                };
                self.place(&mut px[i], i, p);
            }
        }
    }

    /// The two-mic coherence at pixel `i` with path difference `p` compensated in each sub-band.
    fn coherence_at(&self, i: usize, p: f64) -> f64 {
        let c = self.cfg.sound_speed;
        let (mut acc, mut pa, mut pb) = (C64::new(0.0, 0.0), 0.0, 0.0);
        for (k, &f) in self.centres.iter().enumerate() {
            let ph = 2.0 * PI * f * p / c;
            acc += self.sub_cross[k][i] * C64::new(m::cos(ph), m::sin(ph));
            pa += self.sub_power[0][k][i];
            pb += self.sub_power[1][k][i];
        }
        (m::sqrt(acc.norm_sqr()) / m::sqrt(pa * pb).max(1e-300)).min(1.0)
    }

    /// Sets a pixel's path to `p`: its coherence at that path, the envelope check and its height.
    fn place(&self, px: &mut HeightPixel, i: usize, p: f64) {
        if p == px.path_m {
            return;
        }
        px.coherence = self.coherence_at(i, p);
        px.path_m = p;
        if px.coherence < self.cfg.min_coherence {
            px.z_m = None;
            return;
        }
        let cols = self.window.cols;
        let env = 2.0 * (self.ycen[1][i] - self.ycen[0][i]);
        let (x, y) = (self.window.x(i % cols), self.window.y(i / cols));
        px.z_m = if m::fabs(env - p) > self.path_interval() || m::fabs(p) >= self.path_interval() {
            None
        } else {
            self.invert(x, y, p)
        };
        px.beyond = px.z_m.is_none();
    }

    /// Leaves NaN every height whose path lies more than `max_wrap_share` of a carrier period
    /// from the median path of the confident pixels around it (a wrong wrap: the likelihood's
    /// sidelobe won); a pixel with no confident neighbour keeps its height.
    pub(crate) fn reject_wraps(&self, px: &mut [HeightPixel]) {
        let (rows, cols) = (self.window.rows, self.window.cols);
        let fc = self.centres.iter().sum::<f64>() / self.centres.len() as f64;
        let limit = self.cfg.max_wrap_share * self.cfg.sound_speed / fc;
        let hx = (self.cfg.window_m / self.window.dx().max(1e-12)).round() as usize;
        let hy = (self.cfg.window_m / self.window.dy().max(1e-12)).round() as usize;
        // Whether the median lies within `limit` of the pixel's path, without sorting: |p - x|
        // grows monotonically as x moves away from p (also in rounding), so the neighbours far
        // below, within and far above p are three runs of the sorted list, and the median (rank
        // n / 2) is within iff fewer than n / 2 + 1 lie below and fewer than n - n / 2 above.
        let keep = |i: usize| {
            if px[i].z_m.is_none() {
                return false;
            }
            let (r, c) = (i / cols, i % cols);
            let p = px[i].path_m;
            let (mut n, mut below, mut above) = (0usize, 0usize, 0usize);
            for rr in r.saturating_sub(hy)..(r + hy + 1).min(rows) {
                for cc in c.saturating_sub(hx)..(c + hx + 1).min(cols) {
                    let j = rr * cols + cc;
                    if j != i && px[j].z_m.is_some() {
                        let x = px[j].path_m;
                        let far = m::fabs(p - x) > limit;
                        n += 1;
                        below += (far && x < p) as usize;
                        above += (far && x > p) as usize;
                    }
                }
            }
            let mid = n / 2;
            n == 0 || (below <= mid && above < n - mid)
        };
        // Pixels are independent: with `std`, across the cores.
        #[cfg(feature = "std")]
        let keep: Vec<bool> = {
            use rayon::prelude::*;
            (0..rows * cols).into_par_iter().map(keep).collect()
        };
        #[cfg(not(feature = "std"))]
        let keep: Vec<bool> = (0..rows * cols).map(keep).collect();
        for (p, k) in px.iter_mut().zip(keep) {
            if !k {
                p.z_m = None;
            }
        }
    }

    /// The image's peak (the mean of both channels' full-band magnitudes) and its contrast
    /// floor: the median pixel power (noise, sidelobes) when the object fills less than half
    /// the window, raised by `min_contrast_db`.
    pub(crate) fn levels(&self) -> Levels {
        let mut pw: Vec<f64> = self.mean.iter().map(|v| v * v).collect();
        let mid = pw.len() / 2;
        let median = if pw.is_empty() {
            0.0
        } else {
            *pw.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let floor = median * m::exp(self.cfg.min_contrast_db / 10.0 * core::f64::consts::LN_10);
        Levels {
            peak: self.peak,
            floor,
        }
    }

    /// Every pixel's estimate against `levels` (this image's, or the first pass's when a refit
    /// forms only part of its grid); with `solve` false the heights are left NaN (`Some(NaN)` where
    /// [`Self::invert`] would find one) for [`Self::solve`], so that a pass whose map is replaced
    /// by a refit's does not pay for the inversions.
    pub(crate) fn run(&self, solve: bool, levels: Levels) -> Vec<HeightPixel> {
        let (rows, cols) = (self.window.rows, self.window.cols);
        let mag = &self.mean;
        let Levels { peak, floor } = levels;
        let interval = self.path_interval();
        let pixel = |i: usize| {
            let level = mag[i] / peak;
            let mut px = HeightPixel {
                z_m: None,
                coherence: 0.0,
                level,
                beyond: false,
                path_m: f64::NAN,
            };
            if level < self.cfg.min_level || mag[i] * mag[i] < floor {
                return px;
            }
            // The maximum likelihood over the sub-bands: coarse and fine at once, and free of
            // the full-band images' misregistration (b's image sits path / 2 further).
            let path = self.coarse(i);
            px.path_m = path;
            px.coherence = self.coherence_at(i, path);
            if px.coherence < self.cfg.min_coherence {
                return px;
            }
            // The envelope: b's image sits (path b - path a) / 2 further in range.
            let env = 2.0 * (self.ycen[1][i] - self.ycen[0][i]);
            if m::fabs(env - path) > interval {
                px.beyond = true;
                return px;
            }
            let (x, y) = (self.window.x(i % cols), self.window.y(i / cols));
            match if solve {
                self.invert(x, y, path)
            } else {
                self.bracketed(x, y, path).then_some(f64::NAN)
            } {
                Some(z) => px.z_m = Some(z),
                None => px.beyond = true,
            }
            px
        };
        // Pixels are independent: with `std`, across the cores.
        #[cfg(feature = "std")]
        {
            use rayon::prelude::*;
            (0..rows * cols).into_par_iter().map(pixel).collect()
        }
        #[cfg(not(feature = "std"))]
        {
            (0..rows * cols).map(pixel).collect()
        }
    }
}
