//! Re-projection refinement of the motion estimate after Theorem 1 (our addition beyond the
//! paper; opt-in, docs/motion.md has the measurements). Theorem 1 averages the scene's own phase
//! over all of its scatterers; here the scene is modelled instead: a coarse back-projected image
//! of the corrected data is re-projected to every chirp without that chirp's own contribution
//! (leave-one-out), each pixel weighted by its leave-one-out intensity (the gradient of the
//! sum-of-|I|^4 sharpness), and the chirp's residual range error is the r that best aligns its
//! data with the prediction,
//!
//! r_n = argmax_r Re sum_k conj(p_n(k)) s_n(k) e^{+j K_R^k r},
//!
//! with the same constant + linear + quadratic removal as Theorem 1's estimate.
use aim_dsp::autofocus::{correct, remove_poly};
use aim_dsp::dechirp::{two_way, IfMatrix};
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Window;
use aim_dsp::C64;
use std::f64::consts::PI;
use std::hash::{DefaultHasher, Hasher};
use std::sync::Arc;

/// Knobs of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineOptions {
    /// Rounds of image, re-project, estimate, correct (0 = off).
    pub rounds: usize,
    /// Pixel spacing of the coarse image, m (at most ~half the resolution cell).
    pub pixel_m: f64,
    /// Delay-profile oversampling for the linear interpolation.
    pub oversample: usize,
    /// Polynomial order removed from each round's estimate (2: as Theorem 1's).
    pub poly_order: usize,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            rounds: 3,
            pixel_m: 0.005,
            oversample: 16,
            poly_order: 2,
        }
    }
}

/// Where the data were taken and where the scene may be.
#[derive(Debug, Clone, Copy)]
pub struct Geometry<'a> {
    /// Nominal speaker position of every chirp (x, y), m.
    pub positions: &'a [[f64; 2]],
    /// Mic relative to the speaker, m.
    pub mic_offset_m: [f64; 2],
    /// Region the coarse image covers.
    pub window: &'a Window,
    /// Speed of sound, m/s.
    pub sound_speed: f64,
}

/// Per (chirp, pixel) interpolation index, weight and carrier of the coarse back-projection,
/// computed once per trajectory and grid (cached like the quantisation table).
#[derive(Debug, Clone, PartialEq)]
pub struct ReprojectTable {
    key: u64,
    /// Frequencies summed per block (the decimation of the IF row).
    pub decim: usize,
    /// Blocks per row.
    pub blocks: usize,
    /// Delay-profile length (FFT size).
    pub len: usize,
    /// Pixels of the coarse grid.
    pub pixels: usize,
    idx: Vec<u32>,
    frac: Vec<f32>,
    carrier: Vec<C64>,
}

fn key_of(ifm: &IfMatrix, g: &Geometry, opts: &RefineOptions) -> u64 {
    let s = &ifm.spectra;
    let mut h = DefaultHasher::new();
    let mut eat = |v: u64| h.write_u64(v);
    eat(s.n_chirps as u64);
    eat(s.n_freq as u64);
    eat(s.f_start.to_bits());
    eat(s.df.to_bits());
    eat(g.sound_speed.to_bits());
    eat(opts.pixel_m.to_bits());
    eat(opts.oversample as u64);
    for v in g
        .mic_offset_m
        .iter()
        .chain(&g.window.x_m)
        .chain(&g.window.y_m)
    {
        eat(v.to_bits());
    }
    for (p, t) in g.positions.iter().zip(&ifm.shift_s) {
        eat(p[0].to_bits());
        eat(p[1].to_bits());
        eat(t.to_bits());
    }
    h.finish()
}

impl ReprojectTable {
    /// Builds the table; `None` when the geometry leaves nothing to image.
    pub fn compute(ifm: &IfMatrix, g: &Geometry, opts: &RefineOptions) -> Option<Self> {
        let s = &ifm.spectra;
        let (nc, nf) = (s.n_chirps, s.n_freq);
        let w = g.window;
        if nc < 4 || nf < 16 || g.positions.len() != nc || ifm.shift_s.len() != nc {
            return None;
        }
        let step = opts.pixel_m.max(1e-4);
        let cols = (((w.x_m[1] - w.x_m[0]) / step).ceil() as usize + 1).clamp(2, 400);
        let rows = (((w.y_m[1] - w.y_m[0]) / step).ceil() as usize + 1).clamp(2, 400);
        let pix: Vec<[f64; 2]> = (0..rows)
            .flat_map(|r| {
                (0..cols).map(move |c| {
                    [
                        w.x_m[0] + (w.x_m[1] - w.x_m[0]) * c as f64 / (cols - 1) as f64,
                        w.y_m[0] + (w.y_m[1] - w.y_m[0]) * r as f64 / (rows - 1) as f64,
                    ]
                })
            })
            .collect();
        let np = pix.len();
        let mut dtau = Vec::with_capacity(nc * np);
        let mut span: f64 = 0.0;
        for (p, t) in g.positions.iter().zip(&ifm.shift_s) {
            for q in &pix {
                let d = two_way(*p, g.mic_offset_m, *q) / g.sound_speed - t;
                span = span.max(d.abs());
                dtau.push(d);
            }
        }
        // Blocks of `decim` frequencies keep a delay period 1 / (decim df) of >= 3 spans.
        let decim = ((1.0 / (3.0 * span * s.df)) as usize).clamp(1, nf / 16);
        let blocks = nf / decim;
        let len = (blocks * opts.oversample.max(2)).next_power_of_two();
        let dd = decim as f64 * s.df;
        let f0 = s.f_start + 0.5 * (decim - 1) as f64 * s.df;
        let mut idx = Vec::with_capacity(dtau.len());
        let mut frac = Vec::with_capacity(dtau.len());
        let mut carrier = Vec::with_capacity(dtau.len());
        for d in dtau {
            let mut u = d * len as f64 * dd;
            if u < 0.0 {
                u += len as f64;
            }
            let i = (u as usize).min(len - 1);
            idx.push(i as u32);
            frac.push((u - i as f64) as f32);
            carrier.push(aim_dsp::cis(2.0 * PI * f0 * d));
        }
        Some(ReprojectTable {
            key: key_of(ifm, g, opts),
            decim,
            blocks,
            len,
            pixels: np,
            idx,
            frac,
            carrier,
        })
    }
}

/// The table for this trajectory, from a one-entry cache per process (shared, not copied: it holds
/// a few MB).
pub fn reproject_table(
    ifm: &IfMatrix,
    g: &Geometry,
    opts: &RefineOptions,
) -> Option<Arc<ReprojectTable>> {
    {
        use std::sync::Mutex;
        static CACHE: Mutex<Option<Arc<ReprojectTable>>> = Mutex::new(None);
        let key = key_of(ifm, g, opts);
        if let Ok(mut c) = CACHE.lock() {
            if let Some(t) = c.as_ref().filter(|t| t.key == key) {
                return Some(t.clone());
            }
            let t = Arc::new(ReprojectTable::compute(ifm, g, opts)?);
            *c = Some(t.clone());
            return Some(t);
        }
    }
    ReprojectTable::compute(ifm, g, opts).map(Arc::new)
}

/// Refines the motion estimate of an already corrected IF matrix in place; returns the extra
/// correction applied per chirp, m (positive = longer echo path), empty when nothing was done.
pub fn refine(ifm: &mut IfMatrix, g: &Geometry, opts: &RefineOptions, fft: &mut Fft) -> Vec<f64> {
    if opts.rounds == 0 {
        return Vec::new();
    }
    let Some(t) = reproject_table(ifm, g, opts) else {
        return Vec::new();
    };
    let s = &ifm.spectra;
    let nc = s.n_chirps;
    let (nb, len, np, decim) = (t.blocks, t.len, t.pixels, t.decim);
    let c = g.sound_speed;
    // Block sums: a boxcar in frequency, i.e. a gentle real taper over the kept delays.
    let mut x = vec![C64::new(0.0, 0.0); nc * nb];
    for n in 0..nc {
        let row = s.row(n);
        for (j, v) in x[n * nb..(n + 1) * nb].iter_mut().enumerate() {
            *v = row[j * decim..(j + 1) * decim].iter().sum();
        }
    }
    let kr: Vec<f64> = (0..nb)
        .map(|j| {
            4.0 * PI * (s.f_start + (j as f64 * decim as f64 + 0.5 * (decim - 1) as f64) * s.df) / c
        })
        .collect();
    let mut total = vec![0.0; nc];
    let mut prof = vec![C64::new(0.0, 0.0); nc * len];
    let mut image = vec![C64::new(0.0, 0.0); np];
    let mut h = vec![C64::new(0.0, 0.0); len];
    let lerp = |p: &[C64], i: usize, f: f32| {
        let f = f as f64;
        p[i] * (1.0 - f) + p[(i + 1) & (len - 1)] * f
    };
    for _ in 0..opts.rounds {
        // Coarse back-projection: per chirp the delay profile, read at each pixel's delay.
        image.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
        for n in 0..nc {
            let p = &mut prof[n * len..(n + 1) * len];
            p.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
            p[..nb].copy_from_slice(&x[n * nb..(n + 1) * nb]);
            fft.inverse(p);
            let base = n * np;
            for (q, im) in image.iter_mut().enumerate() {
                *im += t.carrier[base + q] * lerp(p, t.idx[base + q] as usize, t.frac[base + q]);
            }
        }
        let top = image.iter().map(|v| v.norm_sqr()).fold(0.0, f64::max);
        if !(top > 0.0) || !top.is_finite() {
            break;
        }
        let mut dr = vec![0.0; nc];
        for n in 0..nc {
            // Re-projection of the image without chirp n, each pixel weighted by its intensity
            // without chirp n (adjoint of the interpolation).
            let p = &prof[n * len..(n + 1) * len];
            h.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
            let base = n * np;
            for (q, im) in image.iter().enumerate() {
                let (i, f, w) = (
                    t.idx[base + q] as usize,
                    t.frac[base + q],
                    t.carrier[base + q],
                );
                let loo = *im - w * lerp(p, i, f);
                let v = loo * w.conj() * (loo.norm_sqr() / top);
                let f = f as f64;
                h[i] += v * (1.0 - f);
                h[(i + 1) & (len - 1)] += v * f;
            }
            fft.forward(&mut h);
            // Newton on r of Re sum conj(p) x e^{j K r}, from r = 0, a few steps.
            let xs = &x[n * nb..(n + 1) * nb];
            let cj: Vec<C64> = h[..nb].iter().zip(xs).map(|(p, v)| p.conj() * v).collect();
            let lim = PI / (4.0 * kr[nb / 2]);
            let mut r = 0.0;
            for _ in 0..4 {
                let (mut d1, mut d2) = (0.0, 0.0);
                for (cv, k) in cj.iter().zip(&kr) {
                    let z = *cv * aim_dsp::cis(k * r);
                    d1 -= k * z.im;
                    d2 -= k * k * z.re;
                }
                if !(d2 < 0.0) {
                    break;
                }
                r = (r - (d1 / d2).clamp(-lim, lim)).clamp(-lim, lim);
            }
            dr[n] = r;
        }
        let dr = remove_poly(&dr, opts.poly_order);
        for n in 0..nc {
            for (v, k) in x[n * nb..(n + 1) * nb].iter_mut().zip(&kr) {
                *v *= aim_dsp::cis(k * dr[n]);
            }
            total[n] += dr[n];
        }
    }
    correct(ifm, &total, c);
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use aim_dsp::autofocus::{mpga, MpgaOptions};
    use aim_dsp::experimental::testdata::{motion, rms, synthetic};
    use aim_dsp::geometry::{Acquisition, Window};

    const C: f64 = 343.0;

    /// rms error (second-order part removed, which neither can see) of MPGA alone and of MPGA
    /// followed by `rounds` of refinement, against the injected motion `re`, m.
    fn errors(points: &[(f64, f64, f64)], re: &[f64], rounds: usize) -> (f64, f64) {
        let acq = Acquisition::default();
        let win = Window::default_for(acq.range_m);
        let pos = acq.nominal_positions();
        let mut ifm = synthetic(points, re);
        ifm.shift_s = pos
            .iter()
            .map(|p| two_way(*p, [0.0, 0.0], [0.0, acq.range_m]) / C)
            .collect();
        let r = mpga(&mut ifm, C, &MpgaOptions::default()).unwrap();
        let g = Geometry {
            positions: &pos,
            mic_offset_m: [0.0, 0.0],
            window: &win,
            sound_speed: C,
        };
        let o = RefineOptions {
            rounds,
            ..RefineOptions::default()
        };
        let extra = refine(&mut ifm, &g, &o, &mut Fft::new());
        assert!(ifm
            .spectra
            .data
            .iter()
            .all(|v| v.re.is_finite() && v.im.is_finite()));
        let truth = remove_poly(re, 1);
        let both: Vec<f64> = (0..re.len())
            .map(|n| r.motion_m[n] + extra.get(n).copied().unwrap_or(0.0))
            .collect();
        let err = |a: &[f64]| {
            let d: Vec<f64> = a.iter().zip(&truth).map(|(x, y)| x - y).collect();
            rms(&remove_poly(&d, 2))
        };
        (err(&r.motion_m), err(&both))
    }

    #[test]
    fn refinement_removes_the_scene_term_theorem1_leaves_on_points() {
        // A point off the scene centre: Theorem 1 leaves its range curvature beyond second order
        // (tens of micrometres); the re-projected model of the scene does not.
        let pts = [(0.03, 0.42, 1.0)];
        let re = motion(50, 0.002);
        let (mpga_only, refined) = errors(&pts, &re, 3);
        assert!(mpga_only > 2e-5, "MPGA alone should miss: {mpga_only}");
        assert!(refined < 0.1 * mpga_only, "{refined} vs {mpga_only}");
    }

    #[test]
    fn ideal_trajectory_stays_near_zero() {
        let (mpga_only, refined) = errors(&[(0.0, 0.40, 1.0)], &[0.0; 50], 3);
        assert!(mpga_only < 1e-9, "{mpga_only}");
        // 5 um is 0.003 rad at 16 kHz.
        assert!(refined < 5e-6, "{refined}");
    }

    #[test]
    fn silence_and_tiny_inputs_do_nothing() {
        let acq = Acquisition::default();
        let win = Window::default_for(acq.range_m);
        let pos = acq.nominal_positions();
        let mut ifm = synthetic(&[(0.0, 0.40, 1.0)], &[0.0; 50]);
        ifm.spectra
            .data
            .iter_mut()
            .for_each(|v| *v = C64::new(0.0, 0.0));
        let g = Geometry {
            positions: &pos,
            mic_offset_m: [0.0, 0.0],
            window: &win,
            sound_speed: C,
        };
        let r = refine(&mut ifm, &g, &RefineOptions::default(), &mut Fft::new());
        assert!(r.iter().all(|v| *v == 0.0), "{r:?}");
        assert!(ifm.spectra.data.iter().all(|v| *v == C64::new(0.0, 0.0)));
        // Positions that do not match the chirps: nothing done.
        let r = refine(
            &mut ifm,
            &Geometry {
                positions: &pos[..3],
                ..g
            },
            &RefineOptions::default(),
            &mut Fft::new(),
        );
        assert!(r.is_empty());
    }
}
