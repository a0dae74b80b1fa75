//! The one fast back-projection every caller runs: the acoustic chain (`backproject`, f32 lanes) and
//! the wave-agnostic entry (`image_history`, f64 lanes). Per position, the range profile (the
//! spectra's inverse DFT, oversampled) only at the delays the grid reaches, by a chirp-z transform;
//! then every pixel reads it by linear interpolation at its delay and turns the carrier.
//!
//! No sine or cosine per pixel: the carrier e^{j 2 pi fc tau} is split into a per-sample table
//! folded into the oversampled profile (`h[i] = g[i] e^{j theta i}`) and the fractional remainder
//! e^{j theta t}, t in [0, 1), from a short even/odd polynomial (the table is made long enough that
//! theta <= 2). Each image row is three loops over the columns (delays, gathers, interpolation and
//! carrier) that vectorise (in AVX2's 256-bit lanes where the CPU has them, chosen at run time), and
//! with `std` the rows run in parallel (rayon). Positions are taken in
//! batches so that the tables of a long aperture never all live at once. Sub-bands over the same
//! geometry ([`form_bands`], the height stage's) share the delay loop: one per pixel and position,
//! then a gather and a carrier loop per band.
use crate::czt::Czt;
use crate::fft::Fft;
use crate::geometry::Window;
use crate::{m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;
use core::ops::{Add, Mul, Sub};

/// The number type of the per-pixel loops: f32 where it is measured accurate enough (the
/// acoustic chain: paths under a few metres), f64 for any wave and range (radar: kilometres).
pub(crate) trait Lane:
    Copy
    + Default
    + PartialOrd
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
{
    /// 1.5 * 2^(mantissa bits): adding it to a value of half that size rounds it to an integer
    /// whose low mantissa bits hold it (branch-free rounding that vectorises).
    const MAGIC: Self;
    /// Largest table for which [`Lane::MAGIC`] still rounds exactly.
    const TABLE_MAX: usize;
    /// Terms of the carrier series for |x| <= [`CIS_SHORT_MAX`] and for |x| <= [`CIS_SMALL_MAX`],
    /// enough to reach this type's rounding.
    const TERMS: (usize, usize);
    fn of(x: f64) -> Self;
    fn to64(self) -> f64;
    fn sqrt(self) -> Self;
    /// The integer held in the low bits of `r` = v + MAGIC.
    fn index(r: Self) -> usize;
}

impl Lane for f32 {
    const MAGIC: f32 = 12_582_912.0;
    const TABLE_MAX: usize = 1 << 22;
    const TERMS: (usize, usize) = (4, 6);
    #[inline(always)]
    fn of(x: f64) -> f32 {
        x as f32
    }
    #[inline(always)]
    fn to64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        #[cfg(feature = "std")]
        {
            f32::sqrt(self)
        }
        #[cfg(not(feature = "std"))]
        {
            libm::sqrtf(self)
        }
    }
    #[inline(always)]
    fn index(r: f32) -> usize {
        r.to_bits().wrapping_sub(Self::MAGIC.to_bits()) as usize
    }
}

impl Lane for f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    const TABLE_MAX: usize = 1 << 26;
    const TERMS: (usize, usize) = (6, 8);
    #[inline(always)]
    fn of(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn to64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        m::sqrt(self)
    }
    #[inline(always)]
    fn index(r: f64) -> usize {
        r.to_bits().wrapping_sub(Self::MAGIC.to_bits()) as usize
    }
}

/// Largest |x| for which the long carrier series is accurate to the lane's rounding (f32: to
/// x^11, first term left out 1 / 12! = 2.1e-9; f64: to x^15, 1 / 16! = 4.8e-14).
pub(crate) const CIS_SMALL_MAX: f64 = 1.0;

/// Largest |x| for the short series (f32: to x^7, 0.3^8 / 8! = 1.6e-9; f64: to x^11, 1.1e-15).
pub(crate) const CIS_SHORT_MAX: f64 = 0.3;

/// Taylor coefficients of cos (k = 0..7: (-1)^k / (2k)!) and of sin / x ((-1)^k / (2k+1)!).
const CIS_COEF: ([f64; 8], [f64; 8]) = {
    let (mut c, mut s) = ([0.0; 8], [0.0; 8]);
    let (mut k, mut f) = (0, 1.0f64); // f = (2k)!
    while k < 8 {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        c[k] = sign / f;
        s[k] = sign / (f * (2 * k + 1) as f64);
        f *= ((2 * k + 1) * (2 * k + 2)) as f64;
        k += 1;
    }
    (c, s)
};

/// The series' coefficients in the lane's type.
type Coef<T> = ([T; 8], [T; 8]);

fn coef<T: Lane>() -> Coef<T> {
    (CIS_COEF.0.map(T::of), CIS_COEF.1.map(T::of))
}

/// e^{j x} for small |x| from the Taylor series of cos and sin to x^(2N-1): no branches, no
/// table, so a loop over it vectorises.
#[inline(always)]
pub(crate) fn cis_series<T: Lane, const N: usize>(x: T, k: &Coef<T>) -> (T, T) {
    let x2 = x * x;
    let (cc, sc) = k;
    let (mut c, mut s) = (cc[N - 1], sc[N - 1]);
    for j in (0..N - 1).rev() {
        c = c * x2 + cc[j];
        s = s * x2 + sc[j];
    }
    (c, x * s)
}

/// One position: emitter `p`, receiver `q` (m, 3-D) and the reference path subtracted from every
/// pixel's path (m, emitter to pixel to receiver; 0 when the data carry absolute delays).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Station {
    pub(crate) p: [f64; 3],
    pub(crate) q: [f64; 3],
    pub(crate) path_ref: f64,
}

/// What the core images. `data` holds `stations.len()` rows of `n_freq` samples on the uniform
/// grid f_start + k df, each carrying e^{-j 2 pi f tau} for a scatterer at (differential) delay
/// tau. The grid is `window` at every height of `z_m`.
pub(crate) struct Job<'a> {
    pub(crate) data: &'a [C64],
    pub(crate) n_freq: usize,
    pub(crate) f_start: f64,
    pub(crate) df: f64,
    pub(crate) stations: &'a [Station],
    pub(crate) speed: f64,
    pub(crate) window: &'a Window,
    pub(crate) z_m: &'a [f64],
    /// Oversampling of the range profile (at least 2).
    pub(crate) up: usize,
    /// The profile's unambiguous delays: [-T/2, T/2) when true (referenced data, whose delays
    /// are differences), [0, T) otherwise; pixels outside read zero.
    pub(crate) centred: bool,
}

/// The oversampled profile's length for `n_freq` samples: `up` times, a power of two, and long
/// enough that the carrier turns at most 2 rad per sample (theta / 2 <= [`CIS_SMALL_MAX`]).
pub(crate) fn table_len(n_freq: usize, up: usize, fc: f64, df: f64, max: usize) -> Option<usize> {
    let mut n = (n_freq * up.max(2)).next_power_of_two().max(2);
    while PI * m::fabs(fc) / (n as f64 * df) > CIS_SMALL_MAX {
        n *= 2;
        if n > max {
            return None;
        }
    }
    (n <= max).then_some(n)
}

/// One position's profile around the grid's delays, as interpolation entries `[a.re, a.im, d.re,
/// d.im]`: `e[j]` is sample `i = base + j` with the carrier e^{j theta i} and e^{j theta / 2}
/// folded in (a) and the step to sample i + 1 (d). Entries outside the unambiguous delays are
/// zero, and so are the first and last whenever the profile ends inside the table, so a delay
/// clamped to the table reads zero there.
struct Table<T> {
    e: Vec<[T; 4]>,
    base: i64,
}

/// One position's geometry in lanes: the squared x distances from emitter and receiver to every
/// column, computed once per position and reused by every row.
struct Look<T> {
    p: [f64; 3],
    q: [f64; 3],
    dxp: Vec<T>,
    /// None when the receiver is at the emitter: one root per pixel.
    dxq: Option<Vec<T>>,
}

/// Path range [min, max] from `p` via any point of the box (window x heights) to `q`, m.
fn path_span(p: [f64; 3], q: [f64; 3], w: &Window, z: [f64; 2]) -> (f64, f64) {
    let lo = [w.x_m[0], w.y_m[0], z[0]];
    let hi = [w.x_m[1], w.y_m[1], z[1]];
    let near = |a: [f64; 3]| {
        let d2: f64 = (0..3)
            .map(|i| {
                let d = a[i] - a[i].clamp(lo[i], hi[i]);
                d * d
            })
            .sum();
        m::sqrt(d2)
    };
    let far = |a: [f64; 3]| {
        let d2: f64 = (0..3)
            .map(|i| {
                let d = m::fabs(a[i] - lo[i]).max(m::fabs(a[i] - hi[i]));
                d * d
            })
            .sum();
        m::sqrt(d2)
    };
    (near(p) + near(q), far(p) + far(q))
}

/// Per-worker scratch of one row pass: fraction, table index and gathered entry per column.
struct Scratch<T> {
    t: Vec<T>,
    idx: Vec<usize>,
    e: Vec<[T; 4]>,
}

impl<T: Lane> Default for Scratch<T> {
    fn default() -> Self {
        Scratch {
            t: Vec::new(),
            idx: Vec::new(),
            e: Vec::new(),
        }
    }
}

/// Delay-to-table constants of one position: samples per metre of path, the table's first
/// sample (with the reference path folded in) and the largest position inside the table.
#[derive(Clone, Copy)]
struct Scale<T> {
    inv: T,
    base: T,
    umax: T,
}

/// One image row's delays (height `z`, range `y`) for one position: every column's table index
/// and fraction into `sc`. The bands of a [`form_bands`] call share them (same geometry, same
/// table spacing and span), so the square roots are taken once per pixel, not once per band.
#[inline(always)]
fn row_delays<T: Lane>(look: &Look<T>, yz: (f64, f64), k: Scale<T>, sc: &mut Scratch<T>) {
    let n = look.dxp.len();
    sc.t.resize(n, T::default());
    sc.idx.resize(n, 0);
    sc.e.resize(n, [T::default(); 4]);
    let (y, z) = yz;
    let perp = |a: [f64; 3]| T::of((a[1] - y) * (a[1] - y) + (a[2] - z) * (a[2] - z));
    let dyp = perp(look.p);
    let (zero, half) = (T::default(), T::of(0.5));
    // v = position in the table, clamped to it; i = v - 1/2 rounded to the nearest integer (by
    // the MAGIC trick, so the loop vectorises), which is floor(v) or, at an integer v, possibly
    // v - 1: then t = 1, which reads the same value (a + d is the next entry's a).
    let to_index = |u: T, t: &mut T, i: &mut usize| {
        let mut v = u * k.inv - k.base;
        if v < zero {
            v = zero;
        }
        if v > k.umax {
            v = k.umax;
        }
        let r = (v - half) + T::MAGIC;
        *i = T::index(r);
        *t = v - (r - T::MAGIC);
    };
    let ti = sc.t.iter_mut().zip(sc.idx.iter_mut());
    match &look.dxq {
        None => {
            for ((t, i), &dx) in ti.zip(&look.dxp) {
                let d = (dx + dyp).sqrt();
                to_index(d + d, t, i);
            }
        }
        Some(dxq) => {
            let dyq = perp(look.q);
            for ((t, i), (&dx, &dq)) in ti.zip(look.dxp.iter().zip(dxq)) {
                to_index((dx + dyp).sqrt() + (dq + dyq).sqrt(), t, i);
            }
        }
    }
}

/// One band's row for one position at the delays of [`row_delays`], added into (`re`, `im`):
/// gathers, then interpolation times carrier, two loops over the columns. `N` is the carrier
/// series' length.
#[inline(always)]
fn band_pass<T: Lane, const N: usize>(
    re: &mut [T],
    im: &mut [T],
    tab: &[[T; 4]],
    theta: T,
    cf: &Coef<T>,
    sc: &mut Scratch<T>,
) {
    let half = T::of(0.5);
    let last = tab.len() - 1;
    for (e, &i) in sc.e.iter_mut().zip(&sc.idx) {
        *e = tab[i.min(last)];
    }
    for (((o_re, o_im), &t), &[ar, ai, dr, di]) in
        re.iter_mut().zip(im.iter_mut()).zip(&sc.t).zip(&sc.e)
    {
        let (vr, vi) = (ar + t * dr, ai + t * di);
        // e^{j theta t} = e^{j theta / 2} (in the table) e^{j theta (t - 1/2)} (the series).
        let (cr, ci) = cis_series::<T, N>(theta * (t - half), cf);
        *o_re = *o_re + (vr * cr - vi * ci);
        *o_im = *o_im + (vr * ci + vi * cr);
    }
}

/// The delays a table may hold: the first and last sample with a successor inside the profile's
/// unambiguous span.
fn valid(n_fft: usize, centred: bool) -> (i64, i64) {
    let n = n_fft as i64;
    if centred {
        (-n / 2, n / 2 - 2)
    } else {
        (0, n - 2)
    }
}

/// The profile of every position of a batch, oversampled to `n_fft` samples (spacing 1 / (n_fft
/// df)), but only at the samples the grid's delays reach (`spans[n]` = first and last table
/// sample): one chirp-z transform per position instead of an `n_fft`-point inverse FFT.
#[allow(clippy::too_many_arguments)]
fn tables<T: Lane>(
    data: &[C64],
    n_freq: usize,
    n_fft: usize,
    spans: &[(i64, i64)],
    theta: f64,
    (vlo, top): (i64, i64),
    fft: &mut Fft,
) -> Vec<Table<T>> {
    let kc = n_freq / 2;
    let l0 = spans.iter().map(|s| s.0).min().unwrap_or(0).max(vlo);
    let l1 = spans
        .iter()
        .map(|s| s.1 + 1)
        .max()
        .unwrap_or(0)
        .min(top + 1);
    let nf = n_fft as f64;
    let zero = [T::default(); 4];
    if l1 <= l0 {
        return spans
            .iter()
            .map(|&(lo, hi)| Table {
                e: vec![zero; (hi - lo + 1) as usize],
                base: lo,
            })
            .collect();
    }
    let count = (l1 - l0 + 1) as usize;
    // g[i] = sum_k S_k e^{j 2 pi (k - kc) i / N} = e^{-j 2 pi kc i / N} czt_k(S)[i - l0].
    let czt = Czt::new(n_freq, count, 2.0 * PI * l0 as f64 / nf, 2.0 * PI / nf, fft);
    let factor: Vec<C64> = (l0..=l1)
        .map(|i| {
            let wrap = (i128::from(i) * kc as i128).rem_euclid(n_fft as i128) as f64;
            crate::cis(-2.0 * PI * wrap / nf) * crate::cis(theta * i as f64)
        })
        .collect();
    let (rot, e_minus) = (crate::cis(0.5 * theta), crate::cis(-theta));
    let mut work = Vec::new();
    spans
        .iter()
        .enumerate()
        .map(|(n, &(lo, hi))| {
            let g = czt.run(&data[n * n_freq..(n + 1) * n_freq], fft, &mut work);
            let h = |i: i64| g[(i - l0) as usize] * factor[(i - l0) as usize];
            let e = (lo..=hi)
                .map(|i| {
                    if i >= l0 && i < l1 {
                        let a = h(i);
                        let a_rot = a * rot;
                        let d = (h(i + 1) * e_minus - a) * rot;
                        [a_rot.re, a_rot.im, d.re, d.im].map(T::of)
                    } else {
                        zero
                    }
                })
                .collect();
            Table { e, base: lo }
        })
        .collect()
}

/// Rows per parallel task: a block reuses each position's table from cache across its rows.
const ROW_BLOCK: usize = 4;

/// Table entries held at once (the tables of one batch of positions): 2^22, 64 MB in f32 lanes.
const BATCH_ENTRIES: usize = 1 << 22;

/// Back-projects `job` in lanes of `T`; the image is z-major, then rows (y), then columns (x).
pub(crate) fn form<T: Lane>(job: &Job, fft: &mut Fft) -> Result<Vec<C64>, DspError> {
    Ok(form_bands::<T>(core::slice::from_ref(job), fft)?
        .pop()
        .unwrap_or_default())
}

/// One band's carrier constants: the turn per table sample and the series' length.
#[derive(Clone, Copy)]
struct Carrier<T> {
    theta: T,
    terms: usize,
}

/// One batch of positions ready to be summed into blocks of image rows: their geometry, delay
/// scales, every band's tables and carriers.
struct Pass<'a, T> {
    looks: &'a [Look<T>],
    scales: &'a [Scale<T>],
    tabs: &'a [Vec<Table<T>>],
    carriers: &'a [Carrier<T>],
    cf: &'a Coef<T>,
    window: &'a Window,
    z_m: &'a [f64],
    /// Whether the loops run in 256-bit lanes ([`wide_lanes`]).
    #[cfg_attr(not(all(feature = "std", target_arch = "x86_64")), allow(dead_code))]
    wide: bool,
}

/// Whether this CPU runs the engine's loops in AVX2's 256-bit lanes (with `std` on x86-64,
/// detected at run time as rustfft does); otherwise the target's own lanes.
fn wide_lanes() -> bool {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    let wide = std::is_x86_feature_detected!("avx2");
    #[cfg(not(all(feature = "std", target_arch = "x86_64")))]
    let wide = false;
    wide
}

impl<T: Lane> Pass<'_, T> {
    /// Adds the batch into block `bi` of [`ROW_BLOCK`] rows (`re`, `im`: every band's rows side
    /// by side). In wide lanes the same loops run compiled for AVX2: the same operations in the
    /// same order (no fused multiply-add), so the image is bit for bit the plain one's.
    #[allow(unsafe_code)]
    fn block(&self, bi: usize, re: &mut [T], im: &mut [T], sc: &mut Scratch<T>) {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if self.wide {
            // SAFETY: `wide` is set only when the CPU has AVX2 (`wide_lanes`).
            unsafe { self.block_avx2(bi, re, im, sc) };
            return;
        }
        self.block_lanes(bi, re, im, sc);
    }

    /// [`Self::block`] compiled for AVX2.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2")]
    fn block_avx2(&self, bi: usize, re: &mut [T], im: &mut [T], sc: &mut Scratch<T>) {
        self.block_lanes(bi, re, im, sc);
    }

    /// [`Self::block`]'s loops: per position, per row, the delays once, then each band's pass.
    #[inline(always)]
    fn block_lanes(&self, bi: usize, re: &mut [T], im: &mut [T], sc: &mut Scratch<T>) {
        let (w, nb) = (self.window, self.tabs.len());
        let (rows, cols) = (w.rows, w.cols);
        let rows_in = re.len() / (nb * cols);
        for (s, (l, &k)) in self.looks.iter().zip(self.scales).enumerate() {
            for r in 0..rows_in {
                let g = bi * ROW_BLOCK + r;
                row_delays(l, (w.y(g % rows), self.z_m[g / rows]), k, sc);
                for (b, (tab, c)) in self.tabs.iter().zip(self.carriers).enumerate() {
                    let seg = (r * nb + b) * cols..(r * nb + b + 1) * cols;
                    let (re, im, tab) = (&mut re[seg.clone()], &mut im[seg], &tab[s].e);
                    match c.terms {
                        4 => band_pass::<T, 4>(re, im, tab, c.theta, self.cf, sc),
                        6 => band_pass::<T, 6>(re, im, tab, c.theta, self.cf, sc),
                        _ => band_pass::<T, 8>(re, im, tab, c.theta, self.cf, sc),
                    }
                }
            }
        }
    }
}

/// Back-projects several jobs, one image each as [`form`] would (bit for bit). Jobs over the same
/// geometry (stations, window, heights, speed, frequency step, table length: the sub-bands of one
/// channel) share each pixel's delay and table index per position, so a band costs its gather
/// and carrier only; jobs that differ are formed one by one.
pub(crate) fn form_bands<T: Lane>(jobs: &[Job], fft: &mut Fft) -> Result<Vec<Vec<C64>>, DspError> {
    form_bands_in::<T>(jobs, fft, wide_lanes())
}

/// [`form_bands`] in wide lanes or not (`wide` only where [`wide_lanes`] holds).
fn form_bands_in<T: Lane>(
    jobs: &[Job],
    fft: &mut Fft,
    wide: bool,
) -> Result<Vec<Vec<C64>>, DspError> {
    let Some(j0) = jobs.first() else {
        return Ok(Vec::new());
    };
    // Each band's centre frequency: its table's length and its carrier's turn.
    let fcs: Vec<f64> = jobs
        .iter()
        .map(|j| j.f_start + j.df * (j.n_freq / 2) as f64)
        .collect();
    let n_ffts = jobs
        .iter()
        .zip(&fcs)
        .map(|(j, &fc)| {
            table_len(j.n_freq, j.up, fc, j.df, T::TABLE_MAX).ok_or_else(|| {
                DspError::InvalidParameter(
                    "the centre frequency is too many frequency steps high for the profile table"
                        .into(),
                )
            })
        })
        .collect::<Result<Vec<usize>, DspError>>()?;
    let n_fft = n_ffts[0];
    let shared = jobs.iter().zip(&n_ffts).all(|(j, &n)| {
        n == n_fft
            && j.df == j0.df
            && j.speed == j0.speed
            && j.centred == j0.centred
            && j.window == j0.window
            && j.z_m == j0.z_m
            && j.stations == j0.stations
    });
    if !shared {
        return jobs
            .iter()
            .map(|j| {
                form_bands_in::<T>(core::slice::from_ref(j), fft, wide).map(|mut v| v.remove(0))
            })
            .collect();
    }
    let w = j0.window;
    let (rows, cols, nb) = (w.rows, w.cols, jobs.len());
    let dtau = 1.0 / (n_fft as f64 * j0.df);
    let inv = 1.0 / (j0.speed * dtau);
    let (vlo, top) = valid(n_fft, j0.centred);
    let zr = j0
        .z_m
        .iter()
        .fold([f64::INFINITY, f64::NEG_INFINITY], |a, &z| {
            [a[0].min(z), a[1].max(z)]
        });
    let xs: Vec<f64> = (0..cols).map(|c| w.x(c)).collect();
    let sq = |a: f64| xs.iter().map(|&x| T::of((a - x) * (a - x))).collect();
    let n_px = j0.z_m.len() * rows * cols;
    // Every image row holds the bands' rows side by side (band-major within the row), so that a
    // parallel block of rows carries all bands.
    let (mut re, mut im) = (vec![T::default(); nb * n_px], vec![T::default(); nb * n_px]);
    let thetas: Vec<f64> = fcs.iter().map(|&fc| 2.0 * PI * fc * dtau).collect();
    let carriers: Vec<Carrier<T>> = thetas
        .iter()
        .map(|&theta| Carrier {
            theta: T::of(theta),
            terms: if 0.5 * m::fabs(theta) <= CIS_SHORT_MAX {
                T::TERMS.0
            } else {
                T::TERMS.1
            },
        })
        .collect();
    let cf = coef::<T>();
    let per_batch = (BATCH_ENTRIES / (n_fft * nb)).max(1);
    for (bi, batch) in j0.stations.chunks(per_batch).enumerate() {
        let first = bi * per_batch;
        let looks: Vec<Look<T>> = batch
            .iter()
            .map(|s| Look {
                p: s.p,
                q: s.q,
                dxp: sq(s.p[0]),
                dxq: (s.q != s.p).then(|| sq(s.q[0])),
            })
            .collect();
        // Two samples of margin each side (the delays' rounding is far below one), clamped to
        // one past the unambiguous span, where the entries are zero.
        let spans: Vec<(i64, i64)> = batch
            .iter()
            .map(|s| {
                let (a, b) = path_span(s.p, s.q, w, zr);
                let (a, b) = ((a - s.path_ref) * inv, (b - s.path_ref) * inv);
                let lim = |v: f64| v.clamp((vlo - 2) as f64, (top + 4) as f64) as i64;
                let hi = (lim(m::floor(b)) + 2).min(top + 2);
                let lo = (lim(m::floor(a)) - 2).max(vlo - 1).min(hi);
                (lo, hi)
            })
            .collect();
        // Each band's tables over the same spans: the same base and length for every band.
        let tabs: Vec<Vec<Table<T>>> = jobs
            .iter()
            .zip(&thetas)
            .map(|(j, &theta)| {
                let data = &j.data[first * j.n_freq..(first + batch.len()) * j.n_freq];
                tables::<T>(data, j.n_freq, n_fft, &spans, theta, (vlo, top), fft)
            })
            .collect();
        let scales: Vec<Scale<T>> = tabs[0]
            .iter()
            .zip(batch)
            .map(|(t, s)| Scale {
                inv: T::of(inv),
                base: T::of(t.base as f64 + s.path_ref * inv),
                umax: T::of((t.e.len() - 1) as f64),
            })
            .collect();
        let pass = Pass {
            looks: &looks,
            scales: &scales,
            tabs: &tabs,
            carriers: &carriers,
            cf: &cf,
            window: w,
            z_m: j0.z_m,
            wide,
        };
        let chunk = nb * cols * ROW_BLOCK;
        #[cfg(feature = "std")]
        {
            use rayon::prelude::*;
            re.par_chunks_mut(chunk)
                .zip(im.par_chunks_mut(chunk))
                .enumerate()
                .for_each_init(Scratch::default, |sc, (bi, (re, im))| {
                    pass.block(bi, re, im, sc)
                });
        }
        #[cfg(not(feature = "std"))]
        {
            let mut sc = Scratch::default();
            let blocks = re.chunks_mut(chunk).zip(im.chunks_mut(chunk));
            for (bi, (re, im)) in blocks.enumerate() {
                pass.block(bi, re, im, &mut sc);
            }
        }
    }
    Ok((0..nb)
        .map(|b| {
            re.chunks(nb * cols)
                .zip(im.chunks(nb * cols))
                .flat_map(|(re, im)| {
                    let seg = b * cols..(b + 1) * cols;
                    re[seg.clone()]
                        .iter()
                        .zip(&im[seg])
                        .map(|(&r, &i)| C64::new(r.to64(), i.to64()))
                })
                .collect()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_carrier_matches_sin_cos() {
        fn check<T: Lane, const S: usize, const L: usize>(tol: f64) {
            let cf = coef::<T>();
            for i in 0..=2000 {
                let x = -CIS_SMALL_MAX + 2.0 * CIS_SMALL_MAX * i as f64 / 2000.0;
                let x4 = x * CIS_SHORT_MAX / CIS_SMALL_MAX;
                let (c, s) = cis_series::<T, L>(T::of(x), &cf);
                let (c4, s4) = cis_series::<T, S>(T::of(x4), &cf);
                let (xd, x4d) = (T::of(x).to64(), T::of(x4).to64());
                assert!(
                    (c4.to64() - x4d.cos()).abs() < tol && (s4.to64() - x4d.sin()).abs() < tol,
                    "x = {x4}"
                );
                assert!(
                    (c.to64() - xd.cos()).abs() < tol && (s.to64() - xd.sin()).abs() < tol,
                    "x = {x}"
                );
            }
        }
        // A few ulps of 1 on top of the series' own error (2e-9 in f32, 5e-14 in f64).
        check::<f32, 4, 6>(3.0 * f64::from(f32::EPSILON));
        check::<f64, 6, 8>(1e-13);
    }

    #[test]
    fn table_is_long_enough_for_the_series() {
        // 9.6 GHz in 1.5 MHz steps (the Gotcha sample): pi fc / df = 20 500 samples at least.
        let n = table_len(424, 16, 9.6e9, 1.47e6, f64::TABLE_MAX).unwrap();
        assert!(n >= 20_500 && n.is_power_of_two() && n >= 424 * 16);
        assert_eq!(table_len(480, 16, 16e3, 100.0, f32::TABLE_MAX), Some(8192));
        assert_eq!(table_len(10, 2, 1e12, 1.0, f64::TABLE_MAX), None);
    }

    /// Sub-bands formed together (shared delays) are the images formed one by one, bit for bit,
    /// in both lanes; a band over other stations is formed on its own; AVX2's wide lanes give
    /// the plain ones' images bit for bit.
    #[test]
    fn bands_formed_together_equal_bands_formed_alone() {
        let w = Window {
            x_m: [-0.05, 0.05],
            y_m: [0.30, 0.42],
            cols: 13,
            rows: 9,
        };
        let stations: Vec<Station> = (0..24)
            .map(|n| {
                let x = -0.1 + 0.2 * n as f64 / 23.0;
                Station {
                    p: [x, 0.0, 0.0],
                    q: [x, 0.0, 0.14],
                    path_ref: 0.7,
                }
            })
            .collect();
        let moved: Vec<Station> = stations
            .iter()
            .map(|s| Station {
                path_ref: 0.71,
                ..*s
            })
            .collect();
        // Two sub-bands of unequal length (60 and 61 samples, 100 Hz apart) of pseudo-random data.
        let data = |n_freq: usize, seed: u64| -> Vec<C64> {
            let mut v = seed;
            (0..stations.len() * n_freq)
                .map(|_| {
                    v = v
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let (a, b) = ((v >> 40) as f64 / 16777216.0, (v >> 16 & 0xffffff) as f64);
                    C64::new(a - 0.5, b / 16777216.0 - 0.5)
                })
                .collect()
        };
        let (d0, d1) = (data(60, 1), data(61, 2));
        fn job<'a>(d: &'a [C64], f_start: f64, st: &'a [Station], w: &'a Window) -> Job<'a> {
            Job {
                data: d,
                n_freq: d.len() / st.len(),
                f_start,
                df: 100.0,
                stations: st,
                speed: 343.0,
                window: w,
                z_m: &[0.0, 0.02],
                up: 16,
                centred: true,
            }
        }
        let jobs = [
            job(&d0, 10_000.0, &stations, &w),
            job(&d1, 16_000.0, &stations, &w),
            job(&d1, 16_000.0, &moved, &w),
        ];
        let mut fft = Fft::new();
        // The first two share their geometry (the shared delays); all three do not (each
        // formed on its own).
        let together32 = form_bands::<f32>(&jobs[..2], &mut fft).unwrap();
        let shared64 = form_bands::<f64>(&jobs[..2], &mut fft).unwrap();
        let together64 = form_bands::<f64>(&jobs, &mut fft).unwrap();
        for (k, j) in jobs.iter().enumerate() {
            let alone64 = form::<f64>(j, &mut fft).unwrap();
            assert!(alone64.iter().any(|v| v.norm() > 0.0));
            assert_eq!(together64[k], alone64, "band {k}, f64");
            if k < 2 {
                assert_eq!(shared64[k], alone64, "band {k}, f64 shared");
                assert_eq!(
                    together32[k],
                    form::<f32>(j, &mut fft).unwrap(),
                    "band {k}, f32"
                );
            }
        }
        assert_ne!(together64[1], together64[2]);
        // Wide lanes (AVX2, where this CPU has it) give the plain lanes' images bit for bit.
        let wide = wide_lanes();
        for shared in [&jobs[..2], &jobs[..]] {
            assert_eq!(
                form_bands_in::<f32>(shared, &mut fft, false).unwrap(),
                form_bands_in::<f32>(shared, &mut fft, wide).unwrap()
            );
            assert_eq!(
                form_bands_in::<f64>(shared, &mut fft, false).unwrap(),
                form_bands_in::<f64>(shared, &mut fft, wide).unwrap()
            );
        }
    }
}
