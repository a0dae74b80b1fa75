//! Time-domain back-projection: for every pixel and chirp, the range-compressed echo at that pixel's
//! two-way delay, summed coherently. Slow but exact, and it takes any per-chirp positions (autofocus
//! output, a laptop's speaker away from its mic), so it is the reference RMA is tested against.
//!
//! The fast mode carries no sine or cosine per pixel: the carrier e^{j 2 pi fc tau} is split into a
//! per-sample table folded into the oversampled echo (`h[i] = g[i] e^{j theta i}`) and the fractional
//! remainder e^{j theta t}, t in [0, 1), from a short even/odd polynomial. It runs in f32 (tables,
//! delays from per-chirp column distance tables, accumulation: 1e-5 of the peak, correlation 1 -
//! 1e-9 against the f64 form), each image row as three loops over the columns (delays, gathers,
//! interpolation and carrier) that vectorise 4 wide, and with `std` the rows run in parallel (rayon).
use crate::czt::Czt;
use crate::dechirp::two_way;
use crate::fft::Fft;
use crate::geometry::Window;
use crate::image::ComplexImage;
use crate::spectra::RangeSpectra;
use crate::{m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// How echoes are read at a pixel's delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BpMode {
    /// Sum over every frequency: exact band-limited evaluation, O(pixels x chirps x freqs).
    Exact,
    /// Range-compress by an FFT oversampled this many times, then interpolate linearly (fast).
    Oversampled(usize),
}

/// Back-projects `s` (phase -2 pi f R / c) onto `window`; `positions[n]` is the speaker of chirp n,
/// the mic sits at speaker + `mic_offset`.
pub fn backproject(
    s: &RangeSpectra,
    positions: &[[f64; 2]],
    mic_offset: [f64; 2],
    sound_speed: f64,
    window: &Window,
    mode: BpMode,
    fft: &mut Fft,
) -> Result<ComplexImage, DspError> {
    window.validate()?;
    if positions.len() != s.n_chirps || s.n_freq == 0 {
        return Err(DspError::InvalidParameter(
            "one position per chirp is needed".into(),
        ));
    }
    let data = match mode {
        BpMode::Exact => exact(s, positions, mic_offset, sound_speed, window),
        BpMode::Oversampled(up) => {
            oversampled(s, positions, mic_offset, sound_speed, window, up, fft)
        }
    };
    Ok(ComplexImage {
        window: *window,
        data,
    })
}

/// The exact sum over frequencies at every pixel (Horner in e^{j 2 pi df tau}).
fn exact(
    s: &RangeSpectra,
    positions: &[[f64; 2]],
    off: [f64; 2],
    sound_speed: f64,
    window: &Window,
) -> Vec<C64> {
    let (rows, cols) = (window.rows, window.cols);
    let mut data = vec![C64::new(0.0, 0.0); rows * cols];
    for (n, &p) in positions.iter().enumerate() {
        let row = s.row(n);
        for r in 0..rows {
            for c in 0..cols {
                let tau = two_way(p, off, [window.x(c), window.y(r)]) / sound_speed;
                let w = C64::new(m::cos(2.0 * PI * s.df * tau), m::sin(2.0 * PI * s.df * tau));
                let mut acc = C64::new(0.0, 0.0);
                for &x in row.iter().rev() {
                    acc = acc * w + x;
                }
                let ph = 2.0 * PI * s.f_start * tau;
                data[r * cols + c] += acc * C64::new(m::cos(ph), m::sin(ph));
            }
        }
    }
    data
}

/// Largest |x| for which [`cis_series::<6>`] (to x^11) is accurate to f32 rounding: the first term
/// left out is 1 / 12! = 2.1e-9 at |x| = 1.
const CIS_SMALL_MAX: f32 = 1.0;

/// Largest |x| for which four terms ([`cis_series::<4>`], to x^7) stay under 1.7e-9 (0.3^8 / 8!).
const CIS_SHORT_MAX: f32 = 0.3;

/// Taylor coefficients of cos (k = 0..5: (-1)^k / (2k)!) and of sin / x ((-1)^k / (2k+1)!).
const CIS_COEF: ([f32; 6], [f32; 6]) = {
    let (mut c, mut s) = ([0.0; 6], [0.0; 6]);
    let (mut k, mut f) = (0, 1.0f64); // f = (2k)!
    while k < 6 {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        c[k] = (sign / f) as f32;
        s[k] = (sign / (f * (2 * k + 1) as f64)) as f32;
        f *= ((2 * k + 1) * (2 * k + 2)) as f64;
        k += 1;
    }
    (c, s)
};

/// e^{j x} for |x| <= [`CIS_SMALL_MAX`] from the Taylor series of cos and sin to x^(2N-1), in f32:
/// no branches, no table, so a loop over it vectorises.
#[inline(always)]
fn cis_series<const N: usize>(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let (cc, sc) = &CIS_COEF;
    let (mut c, mut s) = (cc[N - 1], sc[N - 1]);
    for k in (0..N - 1).rev() {
        c = c * x2 + cc[k];
        s = s * x2 + sc[k];
    }
    (c, x * s)
}

/// Square root of an f32 (the platform's with `std`, libm's without).
#[inline(always)]
fn sqrtf(x: f32) -> f32 {
    #[cfg(feature = "std")]
    {
        x.sqrt()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sqrtf(x)
    }
}

/// One chirp's oversampled echo around the window's delays, as f32 interpolation entries
/// `[a.re, a.im, d.re, d.im]`: `e[j]` is echo sample `i = base + j` (a) and the step to sample
/// i + 1 (d), so that a + t d is the linear interpolation at i + t. In the fast mode the carrier
/// e^{j theta i} (and e^{j theta / 2}) is folded in. Entries outside the echo are zero, and so are
/// the first and last whenever the echo ends inside the table, so a delay clamped to the table
/// reads zero there as the plain interpolation does.
struct Table {
    e: Vec<[f32; 4]>,
    base: i64,
}

/// Geometry of one chirp: speaker and mic, and the squared x distances from each to every column
/// (f32, computed once per chirp and reused by every row).
struct Look {
    p: [f64; 2],
    q: [f64; 2],
    dxp: Vec<f32>,
    /// None when the mic is at the speaker (the default): one root per pixel.
    dxq: Option<Vec<f32>>,
}

/// Two-way path range [min, max] from `p` via any point of the window to `q`, m.
fn path_span(p: [f64; 2], q: [f64; 2], w: &Window) -> (f64, f64) {
    let near = |a: [f64; 2]| {
        let dx = a[0] - a[0].clamp(w.x_m[0], w.x_m[1]);
        let dy = a[1] - a[1].clamp(w.y_m[0], w.y_m[1]);
        m::sqrt(dx * dx + dy * dy)
    };
    let far = |a: [f64; 2]| {
        let dx = m::fabs(a[0] - w.x_m[0]).max(m::fabs(a[0] - w.x_m[1]));
        let dy = m::fabs(a[1] - w.y_m[0]).max(m::fabs(a[1] - w.y_m[1]));
        m::sqrt(dx * dx + dy * dy)
    };
    (near(p) + near(q), far(p) + far(q))
}

/// Per-worker scratch of one row pass: the interpolation fraction, the table index and the
/// gathered table entry of every column.
#[derive(Default)]
struct Scratch {
    t: Vec<f32>,
    idx: Vec<u32>,
    e: Vec<[f32; 4]>,
}

impl Scratch {
    fn resize(&mut self, n: usize) {
        self.t.resize(n, 0.0);
        self.idx.resize(n, 0);
        self.e.resize(n, [0.0; 4]);
    }
}

/// 1.5 * 2^23: adding it to an f32 in [-2^22, 2^22) lands in [2^23, 2^24), where f32 steps by
/// one, so the sum is rounded to the nearest integer and its low mantissa bits hold that integer.
const ROUND_MAGIC: f32 = 12_582_912.0;

/// Largest table for the f32 fast path: positions below 2^22 round exactly through [`ROUND_MAGIC`].
const TABLE_MAX: usize = 1 << 22;

/// Delay-to-table constants of one chirp: samples per metre of path, the table's first sample
/// and the largest position inside the table.
#[derive(Clone, Copy)]
struct Scale {
    inv: f32,
    base: f32,
    umax: f32,
}

/// One image row for one chirp, added into (`re`, `im`): delays, then gathers, then interpolation
/// times carrier, three loops over the columns. `N` is the carrier series' length.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn row_pass<const N: usize>(
    re: &mut [f32],
    im: &mut [f32],
    look: &Look,
    y: f64,
    k: Scale,
    tab: &[[f32; 4]],
    theta: f32,
    sc: &mut Scratch,
) {
    sc.resize(look.dxp.len());
    let dyp = ((look.p[1] - y) * (look.p[1] - y)) as f32;
    // v = position in the table, clamped to it; i = v - 1/2 rounded to the nearest integer (by
    // the 2^23 trick, so the loop vectorises), which is floor(v) or, at an integer v, possibly
    // v - 1: then t = 1, which reads the same value (a + d is the next entry's a).
    let to_index = |u: f32, t: &mut f32, i: &mut u32| {
        let v = (u * k.inv - k.base).max(0.0).min(k.umax);
        let r = (v - 0.5) + ROUND_MAGIC;
        *i = r.to_bits().wrapping_sub(ROUND_MAGIC.to_bits());
        *t = v - (r - ROUND_MAGIC);
    };
    let ti = sc.t.iter_mut().zip(sc.idx.iter_mut());
    match &look.dxq {
        None => {
            for ((t, i), &dx) in ti.zip(&look.dxp) {
                let d = sqrtf(dx + dyp);
                to_index(d + d, t, i);
            }
        }
        Some(dxq) => {
            let dyq = ((look.q[1] - y) * (look.q[1] - y)) as f32;
            for ((t, i), (&dx, &dq)) in ti.zip(look.dxp.iter().zip(dxq)) {
                to_index(sqrtf(dx + dyp) + sqrtf(dq + dyq), t, i);
            }
        }
    }
    let last = tab.len() - 1;
    for (e, &i) in sc.e.iter_mut().zip(&sc.idx) {
        *e = tab[(i as usize).min(last)];
    }
    for (((o_re, o_im), &t), &[ar, ai, dr, di]) in
        re.iter_mut().zip(im.iter_mut()).zip(&sc.t).zip(&sc.e)
    {
        let (vr, vi) = (ar + t * dr, ai + t * di);
        // e^{j theta t} = e^{j theta / 2} (in the table) e^{j theta (t - 1/2)} (the series).
        let (cr, ci) = cis_series::<N>(theta * (t - 0.5));
        *o_re += vr * cr - vi * ci;
        *o_im += vr * ci + vi * cr;
    }
}

/// The echo of every chirp oversampled to `n_fft` samples (spacing 1 / (n_fft df)), but only at
/// the samples the window's delays reach (`spans[n]` = first and last table sample of chirp n, in
/// [-1, n_fft]): one chirp-z transform per chirp instead of an `n_fft`-point inverse FFT. With
/// `carrier` the carrier e^{j theta i} and e^{j theta / 2} are folded in (see [`Table`]).
fn chirp_tables(
    s: &RangeSpectra,
    n_fft: usize,
    spans: &[(i64, i64)],
    theta: f64,
    carrier: bool,
    fft: &mut Fft,
) -> Vec<Table> {
    let kc = s.n_freq / 2;
    let top = n_fft as i64 - 2; // the last sample with a successor
    let l0 = spans.iter().map(|s| s.0).min().unwrap_or(0).max(0);
    let l1 = spans
        .iter()
        .map(|s| s.1 + 1)
        .max()
        .unwrap_or(0)
        .min(top + 1);
    let nf = n_fft as f64;
    let empty = |&(lo, hi): &(i64, i64)| Table {
        e: vec![[0.0; 4]; (hi - lo + 1) as usize],
        base: lo,
    };
    if l1 <= l0 {
        return spans.iter().map(empty).collect();
    }
    let (l0u, l1u) = (l0 as usize, l1 as usize);
    // g[i] = sum_k S_k e^{j 2 pi (k - kc) i / N} = e^{-j 2 pi kc i / N} czt_k(S)[i - l0].
    let czt = Czt::new(
        s.n_freq,
        l1u - l0u + 1,
        2.0 * PI * l0 as f64 / nf,
        2.0 * PI / nf,
        fft,
    );
    let factor: Vec<C64> = (l0u..=l1u)
        .map(|i| {
            let wrap = ((i as u128 * kc as u128) % n_fft as u128) as f64;
            let shift = crate::cis(-2.0 * PI * wrap / nf);
            if carrier {
                shift * crate::cis(theta * i as f64)
            } else {
                shift
            }
        })
        .collect();
    let (rot, e_minus) = if carrier {
        (crate::cis(0.5 * theta), crate::cis(-theta))
    } else {
        (C64::new(1.0, 0.0), C64::new(1.0, 0.0))
    };
    let mut work = Vec::new();
    spans
        .iter()
        .enumerate()
        .map(|(n, &(lo, hi))| {
            let g = czt.run(s.row(n), fft, &mut work);
            let h = |i: i64| g[(i - l0) as usize] * factor[(i - l0) as usize];
            let e = (lo..=hi)
                .map(|i| {
                    if (0..=top).contains(&i) && i >= l0 && i < l1 {
                        let a = h(i);
                        let a_rot = a * rot;
                        let d = (h(i + 1) * e_minus - a) * rot;
                        [a_rot.re as f32, a_rot.im as f32, d.re as f32, d.im as f32]
                    } else {
                        [0.0; 4]
                    }
                })
                .collect();
            Table { e, base: lo }
        })
        .collect()
}

/// Rows per parallel task: a block reuses each chirp's table from cache across its rows.
const ROW_BLOCK: usize = 4;

/// The oversampled mode: per chirp its table of the echo, then the rows in blocks (in parallel
/// with std), each block running every chirp and accumulating in f32 (the tables' precision: the
/// image is within about 1e-6 of the f64 form, see the tests).
fn oversampled(
    s: &RangeSpectra,
    positions: &[[f64; 2]],
    off: [f64; 2],
    sound_speed: f64,
    window: &Window,
    up: usize,
    fft: &mut Fft,
) -> Vec<C64> {
    let (rows, cols) = (window.rows, window.cols);
    let kc = s.n_freq / 2;
    let fc = s.freq(kc);
    let n_fft = (s.n_freq * up.max(2)).next_power_of_two().max(2);
    let dtau = 1.0 / (n_fft as f64 * s.df);
    let theta = 2.0 * PI * fc * dtau;
    // With the series the carrier's integer part is in the tables; without it (coarse
    // oversampling) the carrier is applied per pixel instead.
    let series = 0.5 * theta <= CIS_SMALL_MAX as f64 && n_fft < TABLE_MAX;
    let xs: Vec<f64> = (0..cols).map(|c| window.x(c)).collect();
    let inv = 1.0 / (sound_speed * dtau);
    let sq = |a: f64| xs.iter().map(|&x| ((a - x) * (a - x)) as f32).collect();
    let looks: Vec<Look> = positions
        .iter()
        .map(|&p| {
            let q = [p[0] + off[0], p[1] + off[1]];
            Look {
                p,
                q,
                dxp: sq(p[0]),
                dxq: (q != p).then(|| sq(q[0])),
            }
        })
        .collect();
    // Two samples of margin each side (the delays' f32 rounding is far below one), clamped to
    // [-1, n_fft] where the entries are zero (the echo's samples are 0 to n_fft - 1, and the
    // entry of n_fft - 1 is zero too, having no successor), so that a delay clamped to the table
    // reads zero whichever way it rounds.
    let edge = n_fft as i64;
    let spans: Vec<(i64, i64)> = looks
        .iter()
        .map(|l| {
            let (a, b) = path_span(l.p, l.q, window);
            let clampf = |v: f64| v.clamp(-2.0, edge as f64 + 2.0) as i64;
            let hi = (clampf(m::floor(b * inv)) + 2).min(edge);
            let lo = (clampf(m::floor(a * inv)) - 2).max(-1).min(hi);
            (lo, hi)
        })
        .collect();
    let tables = chirp_tables(s, n_fft, &spans, theta, series, fft);
    let mut data = vec![C64::new(0.0, 0.0); rows * cols];
    if !series {
        for (r, out) in data.chunks_mut(cols).enumerate() {
            for (l, tab) in looks.iter().zip(&tables) {
                for (c, o) in out.iter_mut().enumerate() {
                    let tau = two_way(l.p, off, [xs[c], window.y(r)]) / sound_speed;
                    let u = tau / dtau - tab.base as f64;
                    if u >= 0.0 && u <= (tab.e.len() - 1) as f64 {
                        let i = u as usize;
                        let t = u - i as f64;
                        let [ar, ai, dr, di] = tab.e[i].map(f64::from);
                        let v = C64::new(ar + t * dr, ai + t * di);
                        *o += v * crate::cis(2.0 * PI * fc * tau);
                    }
                }
            }
        }
        return data;
    }
    let short = 0.5 * theta <= CIS_SHORT_MAX as f64;
    let theta32 = theta as f32;
    let scales: Vec<Scale> = tables
        .iter()
        .map(|t| Scale {
            inv: inv as f32,
            base: t.base as f32,
            umax: (t.e.len() - 1) as f32,
        })
        .collect();
    let block = |(bi, out): (usize, &mut [C64]), acc: &mut (Vec<f32>, Vec<f32>, Scratch)| {
        let (re, im, sc) = acc;
        re.clear();
        re.resize(out.len(), 0.0);
        im.clear();
        im.resize(out.len(), 0.0);
        for ((l, tab), &k) in looks.iter().zip(&tables).zip(&scales) {
            let rows = re.chunks_mut(cols).zip(im.chunks_mut(cols));
            for (r, (re, im)) in rows.enumerate() {
                let y = window.y(bi * ROW_BLOCK + r);
                if short {
                    row_pass::<4>(re, im, l, y, k, &tab.e, theta32, sc)
                } else {
                    row_pass::<6>(re, im, l, y, k, &tab.e, theta32, sc)
                }
            }
        }
        for ((o, &r), &i) in out.iter_mut().zip(re.iter()).zip(im.iter()) {
            *o = C64::new(r as f64, i as f64);
        }
    };
    #[cfg(feature = "std")]
    {
        use rayon::prelude::*;
        data.par_chunks_mut(cols * ROW_BLOCK)
            .enumerate()
            .for_each_init(Default::default, |acc, bo| block(bo, acc));
    }
    #[cfg(not(feature = "std"))]
    {
        let mut acc = Default::default();
        for bo in data.chunks_mut(cols * ROW_BLOCK).enumerate() {
            block(bo, &mut acc);
        }
    }
    data
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interp::linear_c;

    /// The per-pixel form this module had before the fast path: sine and cosine at every pixel.
    fn naive(
        s: &RangeSpectra,
        pos: &[[f64; 2]],
        off: [f64; 2],
        c0: f64,
        w: &Window,
        up: usize,
    ) -> Vec<C64> {
        let mut fft = Fft::new();
        let mut data = vec![C64::new(0.0, 0.0); w.rows * w.cols];
        let kc = s.n_freq / 2;
        let fc = s.freq(kc);
        let n_fft = (s.n_freq * up.max(2)).next_power_of_two();
        let dtau = 1.0 / (n_fft as f64 * s.df);
        for (n, &p) in pos.iter().enumerate() {
            let mut g = vec![C64::new(0.0, 0.0); n_fft];
            for (k, &v) in s.row(n).iter().enumerate() {
                g[(k as i64 - kc as i64).rem_euclid(n_fft as i64) as usize] = v;
            }
            fft.inverse(&mut g);
            for r in 0..w.rows {
                for c in 0..w.cols {
                    let tau = two_way(p, off, [w.x(c), w.y(r)]) / c0;
                    let ph = 2.0 * PI * fc * tau;
                    data[r * w.cols + c] +=
                        linear_c(&g, 0.0, dtau, tau) * C64::new(ph.cos(), ph.sin());
                }
            }
        }
        data
    }

    /// Spectra of a few points seen from `n` positions (phase -2 pi f R / c, a taper over f).
    fn spectra(
        points: &[([f64; 2], f64)],
        pos: &[[f64; 2]],
        off: [f64; 2],
        c0: f64,
    ) -> RangeSpectra {
        let (n_freq, f_start, df) = (120, 10_000.0, 100.0);
        let mut data = Vec::new();
        for &p in pos {
            for k in 0..n_freq {
                let f = f_start + df * k as f64;
                let taper = 0.5 - 0.5 * (2.0 * PI * (k as f64 + 0.5) / n_freq as f64).cos();
                let mut v = C64::new(0.0, 0.0);
                for &(q, a) in points {
                    v += crate::cis(-2.0 * PI * f * two_way(p, off, q) / c0) * (a * taper);
                }
                data.push(v);
            }
        }
        RangeSpectra {
            n_chirps: pos.len(),
            n_freq,
            f_start,
            df,
            data,
        }
    }

    fn corr(a: &[C64], b: &[C64]) -> f64 {
        let dot: C64 = a.iter().zip(b).map(|(x, y)| x * y.conj()).sum();
        let na: f64 = a.iter().map(|x| x.norm_sqr()).sum();
        let nb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
        dot.norm() / (na * nb).sqrt()
    }

    /// A grid and the aperture that sees it: positions, points (position, amplitude), window.
    struct Grid {
        pos: Vec<[f64; 2]>,
        pts: Vec<([f64; 2], f64)>,
        w: Window,
    }

    /// A: a straight 24-chirp aperture, a 41 x 23 window from 0.3 to 0.5 m. B: a curved 30-chirp
    /// aperture (the hand's arc), a 57 x 31 window off to one side from 0.6 to 0.9 m. C: the
    /// window from 1.2 to 2.2 m, beyond the echo's unambiguous delay (1 / df = 3.43 m of path)
    /// in its far part, where both forms read zero.
    fn grids() -> [(&'static str, Grid); 3] {
        let a = Grid {
            pos: (0..24).map(|n| [-0.12 + 0.01 * n as f64, 0.0]).collect(),
            pts: vec![
                ([0.02, 0.41], 1.0),
                ([-0.07, 0.36], 0.6),
                ([0.11, 0.48], 0.3),
            ],
            w: Window {
                x_m: [-0.2, 0.2],
                y_m: [0.3, 0.5],
                cols: 41,
                rows: 23,
            },
        };
        let b = Grid {
            pos: (0..30)
                .map(|n| {
                    let s = n as f64 / 29.0 - 0.5;
                    [0.3 * s, 0.03 * (1.0 - 4.0 * s * s)]
                })
                .collect(),
            pts: vec![([0.2, 0.7], 1.0), ([0.05, 0.85], 0.5), ([0.3, 0.62], 0.8)],
            w: Window {
                x_m: [-0.05, 0.35],
                y_m: [0.6, 0.9],
                cols: 57,
                rows: 31,
            },
        };
        let c = Grid {
            pos: (0..20).map(|n| [-0.1 + 0.01 * n as f64, 0.0]).collect(),
            pts: vec![([0.0, 1.4], 1.0), ([0.1, 1.6], 0.7)],
            w: Window {
                x_m: [-0.3, 0.3],
                y_m: [1.2, 2.2],
                cols: 31,
                rows: 41,
            },
        };
        [("A", a), ("B", b), ("C", c)]
    }

    /// The fast path and the per-pixel form on one grid, offset and oversampling.
    fn case(g: &Grid, off: [f64; 2], up: usize) -> (Vec<C64>, Vec<C64>) {
        let s = spectra(&g.pts, &g.pos, off, 343.0);
        let fast = backproject(
            &s,
            &g.pos,
            off,
            343.0,
            &g.w,
            BpMode::Oversampled(up),
            &mut Fft::new(),
        )
        .unwrap();
        (fast.data, naive(&s, &g.pos, off, 343.0, &g.w, up))
    }

    /// The fast path against the per-pixel f64 form on three grids, the mic at the speaker and
    /// away from it (bistatic), and four oversamplings (x2 takes the per-pixel carrier path).
    /// The fast path runs in f32 (tables, delays, accumulation): its error is a few f32 roundings
    /// of each chirp's term plus the delay's rounding (2^-24 of up to n_fft samples, times the
    /// carrier's theta <= 2 rad per sample), summed over at most 30 chirps: 30 * 2^-24 * 4096 * 2
    /// = 1.5e-2 of one term in the worst case, 5e-4 of the peak; measured far below.
    #[test]
    fn fast_path_equals_the_per_pixel_form() {
        for (name, g) in grids() {
            for (off, up) in [
                ([0.0, 0.0], 16),
                ([0.3, 0.01], 16),
                ([-0.05, 0.02], 8),
                ([0.005, 0.0], 4),
                ([0.0, 0.0], 2),
            ] {
                let (a, b) = case(&g, off, up);
                let c = corr(&a, &b);
                let peak = b.iter().map(|v| v.norm()).fold(0.0, f64::max);
                let err = a
                    .iter()
                    .zip(&b)
                    .map(|(x, y)| (x - y).norm())
                    .fold(0.0, f64::max);
                std::println!(
                    "grid {name} offset {off:?} x{up}: corr {c:.12}, max error {:.2e} of the peak",
                    err / peak
                );
                assert!(
                    c >= 0.999_999,
                    "grid {name} offset {off:?} x{up}: correlation {c}"
                );
                assert!(
                    err <= 5e-4 * peak,
                    "grid {name} offset {off:?} x{up}: max error {err} of peak {peak}"
                );
            }
        }
    }

    #[test]
    fn series_carrier_matches_sin_cos() {
        for i in 0..=2000 {
            let x = -CIS_SMALL_MAX + 2.0 * CIS_SMALL_MAX * i as f32 / 2000.0;
            let x4 = x * CIS_SHORT_MAX / CIS_SMALL_MAX;
            let (c, s) = cis_series::<6>(x);
            let (c4, s4) = cis_series::<4>(x4);
            let (xd, x4d) = (f64::from(x), f64::from(x4));
            // f32 rounding: a few ulps of 1 (1.2e-7 each) on top of the series' 2e-9.
            let tol = 3.0 * f64::from(f32::EPSILON);
            assert!(
                (f64::from(c4) - x4d.cos()).abs() < tol && (f64::from(s4) - x4d.sin()).abs() < tol,
                "x = {x4}"
            );
            assert!(
                (f64::from(c) - xd.cos()).abs() < tol && (f64::from(s) - xd.sin()).abs() < tol,
                "x = {x}"
            );
        }
    }
}
