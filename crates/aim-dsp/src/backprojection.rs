//! Time-domain back-projection: for every pixel and chirp, the range-compressed echo at that pixel's
//! two-way delay, summed coherently. Slow but exact, and it takes any per-chirp positions (autofocus
//! output, a laptop's speaker away from its mic), so it is the reference RMA is tested against.
//!
//! The fast mode carries no sine or cosine per pixel: the carrier e^{j 2 pi fc tau} is split into a
//! per-sample table folded into the oversampled echo (`h[i] = g[i] e^{j theta i}`) and the fractional
//! remainder e^{j theta t}, t in [0, 1), from a short even/odd polynomial. Each image row is three
//! tight loops over the columns (delays, gathers, interpolation and carrier), and with `std` the rows
//! run in parallel (rayon).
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

/// Largest |x| for which [`cis_small::<9>`] is accurate to rounding (its series stops at x^17).
const CIS_SMALL_MAX: f64 = 1.0;

/// Taylor coefficients of cos (k = 0..8: (-1)^k / (2k)!) and of sin / x ((-1)^k / (2k+1)!).
const CIS_COEF: ([f64; 9], [f64; 9]) = {
    let (mut c, mut s) = ([0.0; 9], [0.0; 9]);
    let (mut k, mut f) = (0, 1.0); // f = (2k)!
    while k < 9 {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        c[k] = sign / f;
        s[k] = sign / (f * (2 * k + 1) as f64);
        f *= ((2 * k + 1) * (2 * k + 2)) as f64;
        k += 1;
    }
    (c, s)
};

/// e^{j x} for |x| <= [`CIS_SMALL_MAX`] from the Taylor series of cos and sin to x^(2N-1)
/// (N = 9: error below 1 / 18! at |x| = 1; N = 6: below 0.3^12 / 12! = 1.2e-15 for |x| <= 0.3): no branches, no
/// table, so a loop over it vectorises.
#[inline(always)]
fn cis_small<const N: usize>(x: f64) -> (f64, f64) {
    let x2 = x * x;
    let (cc, sc) = &CIS_COEF;
    let (mut c, mut s) = (cc[N - 1], sc[N - 1]);
    for k in (0..N - 1).rev() {
        c = c * x2 + cc[k];
        s = s * x2 + sc[k];
    }
    (c, x * s)
}

/// Largest |x| for which six terms of the series ([`cis_small::<6>`]) stay within 1.2e-15.
const CIS_SHORT_MAX: f64 = 0.3;

/// Per-chirp tables for the fast mode: the echo with its carrier folded in, as interleaved pairs
/// (h[i], h[i+1] e^{-j theta}) so one gather reads both interpolation ends. Only the samples the
/// window's delays reach are kept: `pairs[j]` is sample `lo + j` of the `n` pairs of the echo.
struct Chirp {
    pairs: Vec<[C64; 2]>,
    lo: usize,
    n: usize,
}

/// Geometry of one chirp: speaker and mic, and where the window's delays fall in its table.
#[derive(Clone, Copy)]
struct Look {
    p: [f64; 2],
    q: [f64; 2],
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

/// One image row for one chirp, accumulated into `out`: delays, then gathers, then interpolation
/// times carrier. `N` is the carrier series' length (see [`cis_small`]).
#[allow(clippy::too_many_arguments)]
fn row_pass<const N: usize>(
    out: &mut [C64],
    xs: &[f64],
    y: f64,
    look: Look,
    inv_dtau_c: f64,
    ch: &Chirp,
    (theta, half_re, half_im): (f64, f64, f64),
    scratch: &mut Scratch,
) {
    let cols = xs.len();
    scratch.resize(cols);
    let (p, q) = (look.p, look.q);
    let (dy1, dy2) = ((p[1] - y) * (p[1] - y), (q[1] - y) * (q[1] - y));
    if p == q {
        // Speaker and mic together (the default): one root, the same sum bit for bit.
        for (u, &x) in scratch.u.iter_mut().zip(xs) {
            let d = m::sqrt((p[0] - x) * (p[0] - x) + dy1);
            *u = (d + d) * inv_dtau_c;
        }
    } else {
        for (u, &x) in scratch.u.iter_mut().zip(xs) {
            let d1 = m::sqrt((p[0] - x) * (p[0] - x) + dy1);
            let d2 = m::sqrt((q[0] - x) * (q[0] - x) + dy2);
            *u = (d1 + d2) * inv_dtau_c;
        }
    }
    // The pairs cover u in [0, n] (the echo has n + 1 samples); outside it reads zero, as the
    // plain linear interpolation does.
    let (last, hi) = (ch.n as f64, ch.lo + ch.pairs.len() - 1);
    for c in 0..cols {
        let u = scratch.u[c];
        let ok = u >= 0.0 && u <= last;
        let i = if ok {
            (u as usize).min(ch.n - 1)
        } else {
            ch.lo
        };
        let [h0, h1] = ch.pairs[i.clamp(ch.lo, hi) - ch.lo];
        let zero = C64::new(0.0, 0.0);
        scratch.t[c] = if ok { u - i as f64 } else { 0.0 };
        scratch.a[c] = if ok { h0 } else { zero };
        scratch.b[c] = if ok { h1 } else { zero };
    }
    let ends = scratch.t.iter().zip(&scratch.a).zip(&scratch.b);
    for (o, ((&t, &a), &b)) in out.iter_mut().zip(ends) {
        let re = a.re + t * (b.re - a.re);
        let im = a.im + t * (b.im - a.im);
        // e^{j theta t} = e^{j theta / 2} e^{j theta (t - 1/2)}, the second from the series.
        let (cr, ci) = cis_small::<N>(theta * (t - 0.5));
        let (er, ei) = (half_re * cr - half_im * ci, half_re * ci + half_im * cr);
        o.re += re * er - im * ei;
        o.im += re * ei + im * er;
    }
}

/// Per-worker scratch of one row.
#[derive(Default)]
struct Scratch {
    u: Vec<f64>,
    t: Vec<f64>,
    a: Vec<C64>,
    b: Vec<C64>,
}

impl Scratch {
    fn resize(&mut self, n: usize) {
        self.u.resize(n, 0.0);
        self.t.resize(n, 0.0);
        self.a.resize(n, C64::new(0.0, 0.0));
        self.b.resize(n, C64::new(0.0, 0.0));
    }
}

/// The echo of every chirp oversampled to `n_fft` samples (spacing 1 / (n_fft df)), but only at the
/// samples [lo, hi + 1] the window's delays reach (`spans[n]` = (lo, hi) of chirp n): one chirp-z
/// transform per chirp instead of an `n_fft`-point inverse FFT. The carrier e^{j theta i} is folded
/// in when `carrier` (then `e_minus` = e^{-j theta}), as interpolation pairs.
fn chirp_tables(
    s: &RangeSpectra,
    n_fft: usize,
    spans: &[(usize, usize)],
    theta: f64,
    carrier: bool,
    fft: &mut Fft,
) -> Vec<Chirp> {
    let kc = s.n_freq / 2;
    let l0 = spans.iter().map(|s| s.0).min().unwrap_or(0);
    let l1 = spans.iter().map(|s| s.1 + 1).max().unwrap_or(0).max(l0);
    let nf = n_fft as f64;
    // g[i] = sum_k S_k e^{j 2 pi (k - kc) i / N} = e^{-j 2 pi kc i / N} czt_k(S)[i - l0].
    let czt = Czt::new(
        s.n_freq,
        l1 - l0 + 1,
        2.0 * PI * l0 as f64 / nf,
        2.0 * PI / nf,
        fft,
    );
    let factor: Vec<C64> = (l0..=l1)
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
    let e_minus = if carrier {
        crate::cis(-theta)
    } else {
        C64::new(1.0, 0.0)
    };
    let mut work = Vec::new();
    spans
        .iter()
        .enumerate()
        .map(|(n, &(lo, hi))| {
            let g = czt.run(s.row(n), fft, &mut work);
            let h = |i: usize| g[i - l0] * factor[i - l0];
            Chirp {
                pairs: (lo..=hi).map(|i| [h(i), h(i + 1) * e_minus]).collect(),
                lo,
                n: n_fft - 1,
            }
        })
        .collect()
}

/// Rows per parallel task: a block reuses each chirp's table from cache across its rows.
const ROW_BLOCK: usize = 4;

/// The oversampled mode: per chirp an FFT to the delay domain, then the rows in blocks (in parallel
/// with std), each block running every chirp.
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
    let mut data = vec![C64::new(0.0, 0.0); rows * cols];
    let kc = s.n_freq / 2;
    let fc = s.freq(kc);
    let n_fft = (s.n_freq * up.max(2)).next_power_of_two().max(2);
    let dtau = 1.0 / (n_fft as f64 * s.df);
    let theta = 2.0 * PI * fc * dtau;
    let series = 0.5 * theta <= CIS_SMALL_MAX;
    // The carrier table, each entry direct (no recurrence: its error stays at rounding); without
    // the series (coarse oversampling) the carrier is applied per pixel instead.
    let xs: Vec<f64> = (0..cols).map(|c| window.x(c)).collect();
    let inv = 1.0 / (sound_speed * dtau);
    let looks: Vec<Look> = positions
        .iter()
        .map(|&p| Look {
            p,
            q: [p[0] + off[0], p[1] + off[1]],
        })
        .collect();
    let top = (n_fft - 2) as f64;
    let spans: Vec<(usize, usize)> = looks
        .iter()
        .map(|l| {
            let (a, b) = path_span(l.p, l.q, window);
            let lo = (m::floor(a * inv) - 1.0).clamp(0.0, top) as usize;
            let hi = (m::floor(b * inv) + 1.0).clamp(lo as f64, top) as usize;
            (lo, hi)
        })
        .collect();
    let tables = chirp_tables(s, n_fft, &spans, theta, series, fft);
    if !series {
        for (r, out) in data.chunks_mut(cols).enumerate() {
            for (l, ch) in looks.iter().zip(&tables) {
                for (c, o) in out.iter_mut().enumerate() {
                    let tau = two_way(l.p, off, [xs[c], window.y(r)]) / sound_speed;
                    let u = tau / dtau;
                    if u >= 0.0 && u <= ch.n as f64 {
                        let i = (u as usize).min(ch.n - 1);
                        let t = u - i as f64;
                        let [a, b] = ch.pairs[i.clamp(ch.lo, ch.lo + ch.pairs.len() - 1) - ch.lo];
                        *o += (a * (1.0 - t) + b * t) * crate::cis(2.0 * PI * fc * tau);
                    }
                }
            }
        }
        return data;
    }
    let half = (theta, m::cos(0.5 * theta), m::sin(0.5 * theta));
    let short = 0.5 * theta <= CIS_SHORT_MAX;
    let block = |(bi, out): (usize, &mut [C64]), sc: &mut Scratch| {
        for (l, ch) in looks.iter().zip(&tables) {
            for (k, o) in out.chunks_mut(cols).enumerate() {
                let y = window.y(bi * ROW_BLOCK + k);
                if short {
                    row_pass::<6>(o, &xs, y, *l, inv, ch, half, sc)
                } else {
                    row_pass::<9>(o, &xs, y, *l, inv, ch, half, sc)
                }
            }
        }
    };
    #[cfg(feature = "std")]
    {
        use rayon::prelude::*;
        data.par_chunks_mut(cols * ROW_BLOCK)
            .enumerate()
            .for_each_init(Scratch::default, |sc, bo| block(bo, sc));
    }
    #[cfg(not(feature = "std"))]
    {
        let mut sc = Scratch::default();
        for bo in data.chunks_mut(cols * ROW_BLOCK).enumerate() {
            block(bo, &mut sc);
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

    fn case(off: [f64; 2], up: usize) -> (Vec<C64>, Vec<C64>) {
        let pos: Vec<[f64; 2]> = (0..24).map(|n| [-0.12 + 0.01 * n as f64, 0.0]).collect();
        let pts = [
            ([0.02, 0.41], 1.0),
            ([-0.07, 0.36], 0.6),
            ([0.11, 0.48], 0.3),
        ];
        let s = spectra(&pts, &pos, off, 343.0);
        let w = Window {
            x_m: [-0.2, 0.2],
            y_m: [0.3, 0.5],
            cols: 41,
            rows: 23,
        };
        let fast = backproject(
            &s,
            &pos,
            off,
            343.0,
            &w,
            BpMode::Oversampled(up),
            &mut Fft::new(),
        )
        .unwrap();
        (fast.data, naive(&s, &pos, off, 343.0, &w, up))
    }

    #[test]
    fn fast_path_equals_the_per_pixel_form() {
        for (off, up) in [
            ([0.0, 0.0], 16),
            ([0.3, 0.01], 16),
            ([0.005, 0.0], 4),
            ([0.0, 0.0], 2),
        ] {
            let (a, b) = case(off, up);
            let c = corr(&a, &b);
            let peak = b.iter().map(|v| v.norm()).fold(0.0, f64::max);
            let err = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).norm())
                .fold(0.0, f64::max);
            assert!(c >= 0.999_999, "offset {off:?} x{up}: correlation {c}");
            assert!(
                err <= 1e-9 * peak,
                "offset {off:?} x{up}: max error {err} of peak {peak}"
            );
        }
    }

    #[test]
    fn series_carrier_matches_sin_cos() {
        for i in 0..=2000 {
            let x = -CIS_SMALL_MAX + 2.0 * CIS_SMALL_MAX * i as f64 / 2000.0;
            let (c, s) = cis_small::<9>(x);
            let (c6, s6) = cis_small::<6>(x * CIS_SHORT_MAX / CIS_SMALL_MAX);
            let x6 = x * CIS_SHORT_MAX / CIS_SMALL_MAX;
            assert!(
                (c6 - x6.cos()).abs() < 1.3e-15 && (s6 - x6.sin()).abs() < 1.3e-15,
                "x = {x6}"
            );
            assert!(
                (c - x.cos()).abs() < 4e-16 && (s - x.sin()).abs() < 4e-16,
                "x = {x}"
            );
        }
    }
}
