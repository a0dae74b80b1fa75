//! The focus and denoise stage (the paper's section 5) with a measured speaker+mic response.
//! Default ([`FocusMethod::Auto`]): [`equalise`] the range spectra always, then [`clean_stage`]
//! only when the image is point-like ([`point_like`]); the paper's Lasso ([`stage`]) and the
//! others stay selectable. Why, with the measurements: docs/focus.md.
//!
//! Point response, the paper's way: a point is simulated through the measured response and imaged
//! by the same former on the same window and frequency grid as the data. The point's range spectra
//! are written analytically (what the dechirp gives for one point, see `spectra`):
//! `S(n, f) = H(f) w(f) e^{-j 2 pi f (R_tx + R_rx) / c} / (R_tx R_rx)`, with `w` the chirp's own
//! raised-cosine envelope at the instant it sweeps through f. The point sits on the pixel centre
//! nearest the window centre, and the column through that pixel, centred on it, is the kernel
//! ([`kernel_of`]).
//!
//! Output: the Lasso solution X is a set of sparse spikes (a point becomes about one pixel). Shown
//! raw it looks like stars, so by default each column of X is *restored* with a Gaussian beam whose
//! -3 dB width is the flat-response range resolution of the band (0.886 c / 2B), as the CLEAN
//! algorithms the paper cites restore their components with a "clean beam": the image then shows
//! what a flat device would have shown, without the response's smear and with the noise the Lasso
//! removed. [`Restore::Sparse`] returns |X| as it is.
use crate::geometry::{Acquisition, Window};
use crate::image::ComplexImage;
use crate::lasso::{focus as lasso, focus_2d, Kernel2d, LassoOptions, LassoStats};
use crate::response::Response;
use crate::spectra::RangeSpectra;
pub mod clean;
use crate::{m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use clean::{Beam, CleanOptions};
use core::f64::consts::PI;

/// How the Lasso's sparse X becomes the output image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Restore {
    /// Every column of X convolved with a Gaussian of the flat-response -3 dB range width.
    #[default]
    Beam,
    /// X itself (spikes).
    Sparse,
}

/// Which point-response model R the Lasso uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum KernelMode {
    /// The column through the point image's peak; R a 1-D convolution along y per column (the
    /// default: measured better than 2-D on the point and the bar, see docs/focus.md).
    #[default]
    Column,
    /// The full 2-D complex point image around its peak; R a 2-D convolution by 2-D FFT.
    TwoD,
}

/// What the focus stage does with the response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FocusMethod {
    /// The default: always [`equalise`]; then, only when the equalised image is point-like
    /// ([`point_like`]), a Lasso refinement with the equalised point response. Designed from the
    /// measurements in docs/focus.md: equalising never made an image worse on any of the ten
    /// responses, the Lasso sharpens points but breaks extended, speckled targets.
    #[default]
    Auto,
    /// The paper's: the Lasso I = R X on the full-band complex image (sparse targets).
    Lasso,
    /// Ours, for extended targets: divide the response out of the range spectra (regularised,
    /// [`equalise`]) before image formation, so the multi-look image is kept.
    Equalise,
    /// Equalise, then CLEAN ([`clean`]) with the equalised 2-D point image, whatever the scene.
    Clean,
}

impl FocusMethod {
    /// Whether the range spectra are equalised before image formation.
    pub fn equalises(self) -> bool {
        matches!(
            self,
            FocusMethod::Auto | FocusMethod::Equalise | FocusMethod::Clean
        )
    }

    /// The name the report and `--focus` use.
    pub fn name(self) -> &'static str {
        match self {
            FocusMethod::Auto => "auto",
            FocusMethod::Lasso => "lasso",
            FocusMethod::Equalise => "equalise",
            FocusMethod::Clean => "clean",
        }
    }
}

/// A scene is point-like when at least this share of its full-band image's energy lies within
/// one resolution cell (c / 2B along y, lambda_c R / 2L along x) of its brightest pixel: an
/// isolated point puts 0.82 to 0.85 there (the equalised sinc's main lobe), the five shapes of
/// the paper's set 0.09 to 0.17 through all ten test responses (docs/focus.md). The half-maximum
/// area was tried first and failed: the triangle's single-look speckle lit only 3.2 cells.
pub const POINT_LIKE_SHARE: f64 = 0.5;

/// The share of `complex`'s energy within one resolution cell (band `band_hz`, `acq`'s centre
/// frequency, range and aperture) of its brightest pixel, and whether it makes the scene
/// point-like ([`POINT_LIKE_SHARE`]).
pub fn point_like(complex: &ComplexImage, band_hz: f64, acq: &Acquisition) -> (bool, f64) {
    let w = &complex.window;
    let e: Vec<f64> = complex.data.iter().map(|v| v.norm_sqr()).collect();
    let total: f64 = e.iter().sum();
    if !(total > 0.0) || e.len() != w.rows * w.cols {
        return (false, 0.0);
    }
    let p = (0..e.len()).fold(0, |b, i| if e[i] > e[b] { i } else { b });
    let (pr, pc) = (p / w.cols, p % w.cols);
    let c = acq.sound_speed;
    let fc = 0.5 * (acq.chirp.f0 + acq.chirp.f1);
    let cell_y = c / (2.0 * band_hz.max(1.0));
    let cell_x = (c / fc) * acq.range_m / (2.0 * acq.aperture_m.max(1e-6));
    let (hy, hx) = (
        m::ceil(cell_y / w.dy()) as usize,
        m::ceil(cell_x / w.dx()) as usize,
    );
    let mut near = 0.0;
    for r in pr.saturating_sub(hy)..(pr + hy + 1).min(w.rows) {
        for col in pc.saturating_sub(hx)..(pc + hx + 1).min(w.cols) {
            near += e[r * w.cols + col];
        }
    }
    let share = near / total;
    (share >= POINT_LIKE_SHARE, share)
}

/// A point response of either model, with its centre.
#[derive(Debug, Clone, PartialEq)]
pub enum PointKernel {
    /// 1-D: taps along y and the centre tap.
    Column(Vec<C64>, usize),
    /// 2-D.
    TwoD(Kernel2d),
}

impl PointKernel {
    /// The column through the centre (the whole kernel in 1-D) and its centre tap.
    pub fn centre_column(&self) -> (Vec<C64>, usize) {
        match self {
            PointKernel::Column(k, c) => (k.clone(), *c),
            PointKernel::TwoD(k) => (
                (0..k.rows)
                    .map(|r| k.data[r * k.cols + k.centre_c])
                    .collect(),
                k.centre_r,
            ),
        }
    }
}

/// Settings of the focus stage.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FocusConfig {
    /// The measured combined speaker+mic response.
    pub response: Response,
    /// Lasso settings (lambda relative to the image's maximum, default the paper's 0.01).
    pub lasso: LassoOptions,
    /// Half length of the point response, in range cells c / 2B of the imaged band (default 5); in
    /// 2-D mode also its half width along x, in the same metres.
    pub half_cells: f64,
    /// Point-response model (default the 1-D column).
    pub kernel: KernelMode,
    /// Output form (default: restored with the clean beam).
    pub restore: Restore,
    /// Focus every speckle look before the incoherent mean (true) or the full-band single look
    /// only, which then replaces the multi-look image (false, the default: see docs/focus.md).
    pub per_look: bool,
    /// Lasso (the paper's) or spectral equalisation (ours, for extended targets).
    pub method: FocusMethod,
    /// Equalisation's regulariser, relative to the median |H|^2 over the band (default 1e-3: up
    /// to 25 dB of gain over the median level where the response is weakest, see [`equalise`]).
    pub equalise_rel: f64,
    /// CLEAN settings (the default's sparse refinement).
    pub clean: CleanOptions,
}

impl FocusConfig {
    /// Defaults for a response.
    pub fn new(response: Response) -> Self {
        FocusConfig {
            response,
            lasso: LassoOptions::default(),
            half_cells: 5.0,
            kernel: KernelMode::Column,
            restore: Restore::Beam,
            per_look: false,
            method: FocusMethod::Auto,
            equalise_rel: EQUALISE_REL,
            clean: CleanOptions::default(),
        }
    }
}

/// What the focus stage did.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FocusReport {
    /// Whether the stage ran.
    pub applied: bool,
    /// The method asked for: "auto" (default), "lasso" or "equalise".
    pub method: &'static str,
    /// What ran and why (for "auto": the measured energy share against [`POINT_LIKE_SHARE`]).
    pub reason: alloc::string::String,
    /// Share of the full-band image's energy within one resolution cell of its peak ("auto").
    pub point_share: f64,
    /// What ran: "equalise", "equalise+clean", "clean" or (the Lasso) "full_band" / "per_look".
    pub mode: &'static str,
    /// "beam", "sparse" or "none" (equalise).
    pub restore: &'static str,
    /// Images focused (1, or the number of looks).
    pub images: usize,
    /// "2d", "column" or "none" (equalise).
    pub kernel: &'static str,
    /// Point-response taps along y of the full-band kernel (odd; centre at taps / 2).
    pub taps: usize,
    /// Point-response taps along x (1 in column mode).
    pub kernel_cols: usize,
    /// lambda relative to each image's maximum.
    pub lambda_rel: f64,
    /// Iterations, summed over the images (per image, the most any column took).
    pub iterations: usize,
    /// Column iterations summed over columns and images: the work done.
    pub column_iterations: usize,
    /// Whether every solve stopped on the relative-change rule (false: one hit max_iter).
    pub converged: bool,
    /// Energy of the output over that of the input image (full-band mode; 0 per look).
    pub energy_kept: f64,
    /// ISLR along y of the point response itself (energy beyond one range cell over within), dB.
    pub kernel_islr_db: f64,
    /// Equalise mode: the largest gain applied, dB relative to the strongest frequency's.
    pub equalise_max_gain_db: f64,
}

/// A unit point's echo seen from a speaker at `spk`: two-way path R_tx + R_rx (speaker to point to
/// mic, the mic offset from `acq`), m, and amplitude 1 / (R_tx R_rx), as the simulator writes it.
fn echo_of(acq: &Acquisition, spk: [f64; 2], point: [f64; 2]) -> (f64, f64) {
    let d = |q: [f64; 2]| {
        let (dx, dy) = (q[0] - point[0], q[1] - point[1]);
        m::sqrt(dx * dx + dy * dy)
    };
    let rt = d(spk);
    let rr = d([spk[0] + acq.mic_offset_m[0], spk[1] + acq.mic_offset_m[1]]);
    (rt + rr, 1.0 / (rt * rr).max(1e-6))
}

/// Range spectra of one unit point at `point` (x, y), on the frequency grid of `like`, seen from the
/// nominal positions of `acq` through `resp` (the chirp's taper included).
pub fn point_spectra(
    resp: &Response,
    acq: &Acquisition,
    like: &RangeSpectra,
    point: [f64; 2],
) -> Result<RangeSpectra, DspError> {
    resp.validate()?;
    if like.n_chirps != acq.n_chirps || like.n_freq == 0 {
        return Err(DspError::InvalidParameter(
            "point spectra need the data's chirp count and a frequency grid".into(),
        ));
    }
    let ch = acq.chirp;
    let k_rate = ch.rate();
    let c = acq.sound_speed;
    let weights: Vec<C64> = (0..like.n_freq)
        .map(|k| {
            let f = like.freq(k);
            resp.h(f) * ch.envelope((f - ch.f0) / k_rate)
        })
        .collect();
    let pos = acq.nominal_positions();
    let mut data = vec![C64::new(0.0, 0.0); like.n_chirps * like.n_freq];
    for (n, p) in pos.iter().enumerate() {
        let (path, amp) = echo_of(acq, *p, point);
        for k in 0..like.n_freq {
            let ph = -2.0 * PI * like.freq(k) * path / c;
            data[n * like.n_freq + k] = weights[k] * C64::new(m::cos(ph), m::sin(ph)) * amp;
        }
    }
    Ok(RangeSpectra {
        data,
        ..like.clone()
    })
}

/// The recording a unit point at `point` would give: each chirp's echo delayed by its exact two-way
/// path and scaled by 1 / (R_tx R_rx), as the simulator renders an echo, then filtered through
/// `resp` as a real device filters everything it plays and records. Dechirped and imaged like the
/// data, it is the paper's "point simulated through the response". Unlike [`point_spectra`] (the
/// closed form) it carries the finite chirp's spectral ripple at the band edges, which the data
/// carry too: with it the focused point's sidelobes fall 9 dB further (docs/focus.md).
pub fn point_recording(
    resp: &Response,
    acq: &Acquisition,
    start_s: f64,
    positions: &[[f64; 2]],
    point: [f64; 2],
    len: usize,
) -> Result<Vec<f64>, DspError> {
    resp.validate()?;
    if !(start_s.is_finite() && point[0].is_finite() && point[1].is_finite()) {
        return Err(DspError::NonFinite);
    }
    let fs = acq.sample_rate;
    let c = acq.sound_speed;
    let mut out = vec![0.0; len];
    for (n, p) in positions.iter().enumerate() {
        let (path, amp) = echo_of(acq, *p, point);
        let t = start_s + n as f64 * acq.period_s + path / c;
        acq.chirp.add_delayed(&mut out, fs, t, amp);
    }
    crate::response::apply_response(resp, &out, fs)
}

/// Default regulariser of [`equalise`], relative to the median |H|^2 over the band: at most
/// 1 / (2 sqrt(1e-3)) = 24 dB of gain over the median level's. Relative to the median, not the
/// peak, so a strong shelf (S4 channel 1: +19 dB over 10-11.5 kHz) does not make the rest of the
/// band look weak; 1e-3 measured in docs/focus.md (1e-2 left the 20 and 30 dB notches and the
/// 30 dB-spread phones 2 to 5 dB short of a flat device's point).
pub const EQUALISE_REL: f64 = 1e-3;

/// Median of |H(f)|^2 over the grid of `spectra` (0 for an empty grid).
fn median_power(resp: &Response, spectra: &RangeSpectra) -> f64 {
    let mut p: Vec<f64> = (0..spectra.n_freq)
        .map(|k| resp.h(spectra.freq(k)).norm_sqr())
        .collect();
    if p.is_empty() {
        return 0.0;
    }
    p.sort_by(|a, b| a.total_cmp(b));
    p[p.len() / 2]
}

/// Divides the response out of range spectra: `S(n, f) conj(H) / (|H|^2 + eps)`, eps =
/// `rel * median |H|^2` over the grid's band (a Wiener-style inverse: exact where the response is
/// strong, bounded at 1 / (2 sqrt(eps)) where it is weak or zero). The point response becomes that
/// of a flat device, and every later stage (looks, autofocus, former) is unchanged. Returns the
/// largest gain applied relative to the median level's (1 / median |H|).
pub fn equalise(spectra: &mut RangeSpectra, resp: &Response, rel: f64) -> Result<f64, DspError> {
    resp.validate()?;
    if !(rel.is_finite() && rel > 0.0) {
        return Err(DspError::InvalidParameter(alloc::format!(
            "the equalisation regulariser must be > 0 (got {rel})"
        )));
    }
    let h: Vec<C64> = (0..spectra.n_freq)
        .map(|k| resp.h(spectra.freq(k)))
        .collect();
    let med = median_power(resp, spectra);
    if !(med > 0.0 && med.is_finite()) {
        return Err(DspError::NoSignal(
            "the response is zero over most of the band".into(),
        ));
    }
    let eps = rel * med;
    let g: Vec<C64> = h.iter().map(|v| v.conj() / (v.norm_sqr() + eps)).collect();
    let g_ref = 1.0 / m::sqrt(med);
    let most = g.iter().map(|v| v.norm()).fold(0.0, f64::max) / g_ref;
    for n in 0..spectra.n_chirps {
        for (v, gk) in spectra.row_mut(n).iter_mut().zip(&g) {
            *v *= gk;
        }
    }
    Ok(most)
}

/// What the user should know about inverting `resp` over the band of `spectra` with regulariser
/// `rel`: the frequencies where the response is weaker than sqrt(rel) of its peak (there the
/// inverse is capped, the band cannot be restored), and a response that does not cover the band
/// (held constant beyond its first and last rows).
pub fn inversion_warnings(
    resp: &Response,
    spectra: &RangeSpectra,
    rel: f64,
) -> Vec<alloc::string::String> {
    let mut out = Vec::new();
    if spectra.n_freq == 0 {
        return out;
    }
    let (lo, hi) = (spectra.freq(0), spectra.freq(spectra.n_freq - 1));
    let (f_first, f_last) = (resp.freq_hz[0], resp.freq_hz[resp.freq_hz.len() - 1]);
    if f_first > lo || f_last < hi {
        out.push(alloc::format!(
            "the response covers {:.2}-{:.2} kHz of the {:.2}-{:.2} kHz band: held constant beyond, focus there is a guess",
            f_first / 1e3, f_last / 1e3, lo / 1e3, hi / 1e3
        ));
    }
    let p: Vec<f64> = (0..spectra.n_freq)
        .map(|k| resp.h(spectra.freq(k)).norm_sqr())
        .collect();
    let med = median_power(resp, spectra);
    let weak: Vec<usize> = (0..p.len()).filter(|&k| p[k] < rel * med).collect();
    if let (Some(&a), Some(&b)) = (weak.first(), weak.last()) {
        out.push(alloc::format!(
            "the response is more than {:.0} dB below its median on {:.0} % of the band ({:.2}-{:.2} kHz): it cannot be inverted there, the gain is capped",
            -10.0 * m::log10(rel),
            100.0 * weak.len() as f64 / p.len() as f64,
            spectra.freq(a) / 1e3,
            spectra.freq(b) / 1e3
        ));
    }
    out
}

/// The pixel centre nearest the window centre, where the point for the point response is placed.
pub fn centre_pixel(w: &Window) -> (usize, usize, [f64; 2]) {
    let (r, c) = (w.rows / 2, w.cols / 2);
    (r, c, [w.x(c), w.y(r)])
}

/// Kernel taps for a band of `band_hz` on rows `dy` apart: 2 * half + 1, half = half_cells range
/// cells, at least 3 rows and at most rows - 1.
pub fn taps_for(band_hz: f64, c: f64, dy: f64, half_cells: f64, rows: usize) -> usize {
    let cell = c / (2.0 * band_hz.max(1.0));
    let half = m::ceil(half_cells.max(0.5) * cell / dy) as usize;
    let half = half.clamp(1, (rows.saturating_sub(1) / 2).max(1));
    2 * half + 1
}

/// Band covered by a spectra grid, Hz.
pub fn band_of(s: &RangeSpectra) -> f64 {
    s.df * s.n_freq as f64
}

/// Integrated sidelobe ratio of a magnitude profile, "beyond one range cell": energy farther than
/// `cell_px` samples from `peak` over the energy within, dB.
pub fn islr_cell_db(profile: &[f64], peak: usize, cell_px: f64) -> f64 {
    let (mut inside, mut outside) = (0.0, 0.0);
    for (i, v) in profile.iter().enumerate() {
        let d = m::fabs(i as f64 - peak as f64);
        if d <= cell_px {
            inside += v * v;
        } else {
            outside += v * v;
        }
    }
    10.0 * m::log10((outside / inside.max(1e-300)).max(1e-12))
}

/// Gaussian clean beam along y whose magnitude is -3 dB (1/sqrt 2) `width_m` apart, on rows `dy`
/// apart, peak 1, cut where it is 2^-12.5 (2.5 widths each side).
pub fn clean_beam(width_m: f64, dy: f64) -> Vec<f64> {
    let s = width_m / dy; // in rows
    let half = m::ceil(2.5 * s).max(1.0) as i64;
    (-half..=half)
        .map(|t| {
            let u = t as f64 / s;
            m::exp(-2.0 * core::f64::consts::LN_2 * u * u)
        })
        .collect()
}

/// Convolves every column of a row-major complex image with a real, centred, odd-length kernel.
fn convolve_columns(x: &[C64], rows: usize, cols: usize, k: &[f64]) -> Vec<C64> {
    let half = (k.len() / 2) as i64;
    let mut out = vec![C64::new(0.0, 0.0); x.len()];
    for r in 0..rows {
        for (t, &w) in k.iter().enumerate() {
            let rr = r as i64 + t as i64 - half;
            if rr < 0 || rr >= rows as i64 {
                continue;
            }
            let src = &x[rr as usize * cols..(rr as usize + 1) * cols];
            let dst = &mut out[r * cols..(r + 1) * cols];
            for (d, s) in dst.iter_mut().zip(src) {
                *d += s * w;
            }
        }
    }
    out
}

/// The point response for one look: `point_image` is the former's image of a unit point at
/// [`centre_pixel`]; returns (kernel, centre) with `taps` taps, the column through the point's
/// own pixel with the centre tap on it.
///
/// The centre is the pixel where the point *is*, not the brightest pixel of its image: the Lasso
/// puts a spike where the kernel's centre tap fits, so a kernel centred on a sidelobe or on one
/// half of a split main lobe (a notch splits it, and which half is brighter depends on the grid)
/// moves every focused point by that offset. Scaled to peak magnitude 1 with the centre's phase
/// (the paper's lambda assumes a kernel of peak 1); for a real-gain response the centre is the
/// peak, and this is the centre-tap-1 kernel.
pub fn kernel_of(point_image: &ComplexImage, taps: usize) -> Result<(Vec<C64>, usize), DspError> {
    let w = &point_image.window;
    let (r0, c0, _) = centre_pixel(w);
    kernel_at(point_image, r0, c0, taps)
}

/// [`kernel_of`] for a point at pixel (`r0`, `c0`).
pub fn kernel_at(
    point_image: &ComplexImage,
    r0: usize,
    c0: usize,
    taps: usize,
) -> Result<(Vec<C64>, usize), DspError> {
    let w = &point_image.window;
    let img = &point_image.data;
    if w.rows == 0 || w.cols == 0 || w.rows.checked_mul(w.cols) != Some(img.len()) {
        return Err(DspError::InvalidParameter(
            "point image size does not match rows x cols".into(),
        ));
    }
    if taps % 2 != 1 || r0 >= w.rows || c0 >= w.cols {
        return Err(DspError::InvalidParameter(alloc::format!(
            "kernel taps must be odd and the point inside the image (got {taps} at {r0}, {c0})"
        )));
    }
    if !img.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
        return Err(DspError::NonFinite);
    }
    let half = taps / 2;
    let k: Vec<C64> = (0..taps)
        .map(|t| {
            let r = r0 as isize + t as isize - half as isize;
            if (0..w.rows as isize).contains(&r) {
                img[r as usize * w.cols + c0]
            } else {
                C64::new(0.0, 0.0)
            }
        })
        .collect();
    let peak = k.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let centre = k[half];
    if !(peak > 0.0) || centre.norm() < 1e-6 * peak {
        return Err(DspError::NoSignal(
            "the point response is zero at the point".into(),
        ));
    }
    let scale = centre / centre.norm() * peak;
    Ok((k.into_iter().map(|v| v / scale).collect(), half))
}

/// The 2-D point response: `taps x taps_x` pixels of the point image centred on its brightest
/// pixel (zero beyond the image), scaled so the centre is 1 + 0i. Both counts must be odd.
pub fn kernel_2d_of(
    point_image: &ComplexImage,
    taps: usize,
    taps_x: usize,
) -> Result<Kernel2d, DspError> {
    let w = &point_image.window;
    let img = &point_image.data;
    if w.rows == 0 || w.cols == 0 || w.rows.checked_mul(w.cols) != Some(img.len()) {
        return Err(DspError::InvalidParameter(
            "point image size does not match rows x cols".into(),
        ));
    }
    if taps % 2 != 1 || taps_x % 2 != 1 {
        return Err(DspError::InvalidParameter(alloc::format!(
            "kernel taps must be odd (got {taps} x {taps_x})"
        )));
    }
    if !img.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
        return Err(DspError::NonFinite);
    }
    let peak = (0..img.len()).fold(0, |b, i| if img[i].norm() > img[b].norm() { i } else { b });
    let (r0, c0) = ((peak / w.cols) as isize, (peak % w.cols) as isize);
    let c_val = img[peak];
    if c_val.norm() == 0.0 {
        return Err(DspError::NoSignal(
            "the point response is zero at its centre".into(),
        ));
    }
    let (hr, hc) = ((taps / 2) as isize, (taps_x / 2) as isize);
    let mut data = Vec::with_capacity(taps * taps_x);
    for a in 0..taps as isize {
        for b in 0..taps_x as isize {
            let (r, c) = (r0 + a - hr, c0 + b - hc);
            data.push(
                if (0..w.rows as isize).contains(&r) && (0..w.cols as isize).contains(&c) {
                    img[r as usize * w.cols + c as usize] / c_val
                } else {
                    C64::new(0.0, 0.0)
                },
            );
        }
    }
    Ok(Kernel2d {
        data,
        rows: taps,
        cols: taps_x,
        centre_r: hr as usize,
        centre_c: hc as usize,
    })
}

/// The point response of `cfg.kernel`'s model from a point image (`taps` along y; in 2-D the
/// width along x covers the same metres as `taps` does along y, at most the image's width).
pub fn point_kernel(
    point_image: &ComplexImage,
    taps: usize,
    cfg: &FocusConfig,
) -> Result<PointKernel, DspError> {
    match cfg.kernel {
        KernelMode::Column => {
            let (k, c) = kernel_of(point_image, taps)?;
            Ok(PointKernel::Column(k, c))
        }
        KernelMode::TwoD => {
            let w = &point_image.window;
            let half_m = (taps / 2) as f64 * w.dy();
            let half = (m::ceil(half_m / w.dx().max(1e-12)) as usize)
                .clamp(1, (w.cols.saturating_sub(1) / 2).max(1));
            Ok(PointKernel::TwoD(kernel_2d_of(
                point_image,
                taps,
                2 * half + 1,
            )?))
        }
    }
}

/// The sparse refinement of the default (and of `--focus clean`): CLEAN with the 2-D image of a
/// unit point at [`centre_pixel`] (`point`: its spectra on the data's grid, equalised like the
/// data when `cfg.method` equalises), restored with a Gaussian clean beam of the flat-response
/// range width (0.886 c / 2B) and of the dirty beam's own -3 dB width along x, plus the residual.
/// Returns the magnitude (not normalised) and the report.
pub fn clean_stage<F>(
    spectra: &RangeSpectra,
    acq: &Acquisition,
    complex: &ComplexImage,
    cfg: &FocusConfig,
    mut form: F,
    point: RangeSpectra,
) -> Result<(Vec<f64>, FocusReport), DspError>
where
    F: FnMut(&RangeSpectra, usize) -> Result<ComplexImage, DspError>,
{
    let w = complex.window;
    let c = acq.sound_speed;
    let (r0, c0, _) = centre_pixel(&w);
    let mut pt = point;
    if pt.n_chirps != spectra.n_chirps || pt.n_freq != spectra.n_freq {
        return Err(DspError::InvalidParameter(
            "the point's spectra are not on the data's grid".into(),
        ));
    }
    if cfg.method.equalises() {
        equalise(&mut pt, &cfg.response, cfg.equalise_rel)?;
    }
    let beam_img = form(&pt, 0)?;
    let band = band_of(spectra);
    // On magnitudes: the complex point image is not shift-invariant along x (a point off the
    // aperture's axis is seen squinted, its image carries a linear phase along x of about 0.7 rad
    // over the main lobe at 3 cm off axis, which a shifted complex beam cannot subtract: measured,
    // complex CLEAN diverged on the (3, 42) cm point), while its magnitude is (docs/focus.md).
    let real = |v: &[C64]| -> Vec<C64> { v.iter().map(|z| C64::new(z.norm(), 0.0)).collect() };
    // Scaled to 1 at the point, so components are in the image's units (as the residual is).
    let b0 = beam_img.data[r0 * w.cols + c0].norm();
    if !(b0 > 0.0) {
        return Err(DspError::NoSignal(
            "the point response is zero at the point".into(),
        ));
    }
    let beam_mag: Vec<C64> = beam_img
        .data
        .iter()
        .map(|z| C64::new(z.norm() / b0, 0.0))
        .collect();
    let beam = Beam {
        data: &beam_mag,
        r0,
        c0,
    };
    let (comp, res, st) = clean::clean(&real(&complex.data), w.rows, w.cols, &beam, &cfg.clean)?;
    let row: Vec<f64> = (0..w.cols)
        .map(|j| beam_img.data[r0 * w.cols + j].norm())
        .collect();
    let width_x = crate::metrics::width_at(&row, c0, 1.0 / m::sqrt(2.0)) * w.dx();
    let fwhm_y = 0.886 * c / (2.0 * band.max(1.0));
    let out = clean::restore(
        &comp,
        &res,
        w.rows,
        w.cols,
        &clean_beam(fwhm_y, w.dy()),
        &clean_beam(width_x.max(w.dx()), w.dx()),
    );
    let taps = taps_for(band, c, w.dy(), cfg.half_cells, w.rows);
    let (k, kc) = kernel_of(&beam_img, taps)?;
    let e_in: f64 = complex.data.iter().map(|v| v.norm_sqr()).sum();
    let e_out: f64 = out.iter().map(|v| v.norm_sqr()).sum();
    let report = FocusReport {
        applied: true,
        method: cfg.method.name(),
        mode: "clean",
        restore: "beam",
        images: 1,
        kernel: "2d",
        taps: w.rows,
        kernel_cols: w.cols,
        iterations: st.iterations,
        column_iterations: st.iterations,
        converged: st.converged,
        energy_kept: if e_in > 0.0 { e_out / e_in } else { 0.0 },
        kernel_islr_db: kernel_islr_db(&k, kc, band, c, w.dy()),
        ..Default::default()
    };
    Ok((out.iter().map(|v| v.norm()).collect(), report))
}

/// Result of focusing one complex image.
#[derive(Debug, Clone)]
pub struct Focused {
    /// The output (restored or sparse), same window.
    pub image: ComplexImage,
    /// The solver's figures.
    pub stats: LassoStats,
}

/// Focuses one complex image with its point response and restores it (`band_hz` sets the beam).
pub fn focus_image(
    image: &ComplexImage,
    kernel: &[C64],
    centre: usize,
    band_hz: f64,
    c: f64,
    cfg: &FocusConfig,
) -> Result<Focused, DspError> {
    focus_image_with(
        image,
        &PointKernel::Column(kernel.to_vec(), centre),
        band_hz,
        c,
        cfg,
    )
}

/// [`focus_image`] with a point response of either model.
pub fn focus_image_with(
    image: &ComplexImage,
    kernel: &PointKernel,
    band_hz: f64,
    c: f64,
    cfg: &FocusConfig,
) -> Result<Focused, DspError> {
    let w = &image.window;
    let (x, stats) = match kernel {
        PointKernel::Column(k, centre) => {
            lasso(&image.data, w.rows, w.cols, k, *centre, &cfg.lasso)?
        }
        PointKernel::TwoD(k) => focus_2d(&image.data, w.rows, w.cols, k, &cfg.lasso)?,
    };
    let data = match cfg.restore {
        Restore::Sparse => x,
        Restore::Beam => {
            let fwhm = 0.886 * c / (2.0 * band_hz.max(1.0));
            convolve_columns(&x, w.rows, w.cols, &clean_beam(fwhm, w.dy()))
        }
    };
    Ok(Focused {
        image: ComplexImage { window: *w, data },
        stats,
    })
}

/// ISLR (beyond one range cell) of a kernel, dB.
pub fn kernel_islr_db(kernel: &[C64], centre: usize, band_hz: f64, c: f64, dy: f64) -> f64 {
    let mag: Vec<f64> = kernel.iter().map(|v| v.norm()).collect();
    islr_cell_db(&mag, centre, c / (2.0 * band_hz.max(1.0)) / dy)
}

/// The whole stage as the pipeline runs it. `form(spectra, first_chirp)` is the pipeline's image
/// former and `point` the range spectra of a unit point at [`centre_pixel`] on the data's grid,
/// computed once beforehand (the pipeline dechirps [`point_recording`]; [`point_spectra`] is the
/// analytic shortcut), so the point
/// goes through the same chain as the data; `complex` is the data's full-band image from
/// `spectra`. Returns the focused magnitude (not normalised) and the report.
///
/// Full band (default): one kernel from the full-band point image, one Lasso, and the result replaces
/// the multi-look image. Per look: every sub-band x sub-aperture look of `looks` (as
/// `multilook::sub_bands` / `sub_apertures` cut them, with `overlap`) is formed again, for the data
/// and for the point, focused with its own kernel and beam, and the magnitudes are averaged
/// incoherently (`multilook::combine`).
#[allow(clippy::too_many_arguments)]
pub fn stage<F>(
    spectra: &RangeSpectra,
    acq: &Acquisition,
    complex: &ComplexImage,
    looks: (usize, usize),
    overlap: f64,
    cfg: &FocusConfig,
    mut form: F,
    point: RangeSpectra,
) -> Result<(Vec<f64>, FocusReport), DspError>
where
    F: FnMut(&RangeSpectra, usize) -> Result<ComplexImage, DspError>,
{
    use crate::multilook::{combine, sub_apertures, sub_bands};
    let w = complex.window;
    let c = acq.sound_speed;
    let mut point = point;
    if cfg.method.equalises() {
        // The data were equalised before forming: so is the point that models them.
        equalise(&mut point, &cfg.response, cfg.equalise_rel)?;
    }
    if point.n_chirps != spectra.n_chirps || point.n_freq != spectra.n_freq {
        return Err(DspError::InvalidParameter(
            "the point's spectra are not on the data's grid".into(),
        ));
    }
    let band = band_of(spectra);
    let taps = taps_for(band, c, w.dy(), cfg.half_cells, w.rows);
    let full_point = form(&point, 0)?;
    let pk = point_kernel(&full_point, taps, cfg)?;
    let (k, centre) = pk.centre_column();
    let mut report = FocusReport {
        applied: true,
        method: cfg.method.name(),
        mode: if cfg.per_look {
            "per_look"
        } else {
            "full_band"
        },
        restore: match cfg.restore {
            Restore::Beam => "beam",
            Restore::Sparse => "sparse",
        },
        kernel: match cfg.kernel {
            KernelMode::TwoD => "2d",
            KernelMode::Column => "column",
        },
        taps,
        kernel_cols: match &pk {
            PointKernel::Column(..) => 1,
            PointKernel::TwoD(k2) => k2.cols,
        },
        lambda_rel: cfg.lasso.lambda_rel,
        converged: true,
        kernel_islr_db: kernel_islr_db(&k, centre, band, c, w.dy()),
        ..Default::default()
    };
    let note = |st: &LassoStats, r: &mut FocusReport| {
        r.images += 1;
        r.iterations += st.iterations;
        r.column_iterations += st.column_iterations;
        r.converged &= st.converged;
    };
    if !cfg.per_look || looks.0 * looks.1 <= 1 {
        let full = focus_image_with(complex, &pk, band, c, cfg)?;
        note(&full.stats, &mut report);
        let e_in: f64 = complex.data.iter().map(|v| v.norm_sqr()).sum();
        let e_out: f64 = full.image.data.iter().map(|v| v.norm_sqr()).sum();
        report.energy_kept = if e_in > 0.0 { e_out / e_in } else { 0.0 };
        return Ok((full.image.data.iter().map(|v| v.norm()).collect(), report));
    }
    let mut mags = Vec::new();
    for (n0, len) in sub_apertures(spectra.n_chirps, looks.1, overlap) {
        let (sa, pa) = (
            spectra.sub_aperture(n0, n0 + len),
            point.sub_aperture(n0, n0 + len),
        );
        for (sb, pb) in sub_bands(&sa, looks.0, overlap)
            .iter()
            .zip(sub_bands(&pa, looks.0, overlap).iter())
        {
            let b = band_of(sb);
            let t = taps_for(b, c, w.dy(), cfg.half_cells, w.rows);
            let kl = point_kernel(&form(pb, n0)?, t, cfg)?;
            let f = focus_image_with(&form(sb, n0)?, &kl, b, c, cfg)?;
            note(&f.stats, &mut report);
            mags.push(f.image.data.iter().map(|v| v.norm()).collect::<Vec<f64>>());
        }
    }
    Ok((combine(&mags), report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fft::Fft;
    use crate::response::Parametric;
    use crate::rma::{rma, RmaOptions};

    fn grid(acq: &Acquisition) -> RangeSpectra {
        let n_freq = 240;
        RangeSpectra {
            n_chirps: acq.n_chirps,
            n_freq,
            f_start: acq.chirp.f0,
            df: acq.chirp.bandwidth() / n_freq as f64,
            data: vec![C64::new(0.0, 0.0); acq.n_chirps * n_freq],
        }
    }

    fn window() -> Window {
        Window {
            x_m: [-0.1, 0.1],
            y_m: [0.3, 0.5],
            cols: 41,
            rows: 81,
        }
    }

    fn point_image(resp: &Response, at: [f64; 2]) -> ComplexImage {
        let acq = Acquisition::default();
        let s = point_spectra(resp, &acq, &grid(&acq), at).unwrap();
        rma(&s, &acq, &window(), &RmaOptions::default(), &mut Fft::new()).unwrap()
    }

    fn col_islr(im: &ComplexImage, band: f64) -> f64 {
        let w = &im.window;
        let (r, c) = im.magnitude().argmax();
        let col: Vec<f64> = (0..w.rows)
            .map(|i| im.data[i * w.cols + c].norm())
            .collect();
        islr_cell_db(&col, r, 343.0 / (2.0 * band) / w.dy())
    }

    #[test]
    fn point_spectra_image_at_the_point() {
        let (r, c, at) = centre_pixel(&window());
        let im = point_image(&Response::flat(), at).magnitude();
        assert_eq!(im.argmax(), (r, c));
    }

    #[test]
    fn paper_like_response_smears_and_focus_cleans_a_point() {
        let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
        let (_, _, at) = centre_pixel(&window());
        let im = point_image(&resp, at);
        let taps = taps_for(12e3, 343.0, window().dy(), 5.0, 81);
        let (k, centre) = kernel_of(&im, taps).unwrap();
        // A second point elsewhere, through the same response: the model is position invariant.
        let other = point_image(&resp, [0.02, 0.37]);
        let cfg = FocusConfig::new(resp.clone());
        let f = focus_image(&other, &k, centre, 12e3, 343.0, &cfg).unwrap();
        let before = col_islr(&other, 12e3);
        let after = col_islr(&f.image, 12e3);
        assert!(after < before - 6.0 && after < -10.0, "{before} -> {after}");
        assert!(f
            .image
            .data
            .iter()
            .all(|v| v.re.is_finite() && v.im.is_finite()));
    }

    #[test]
    fn two_d_kernel_is_the_point_image_around_its_peak_and_focuses() {
        let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
        let (_, _, at) = centre_pixel(&window());
        let im = point_image(&resp, at);
        let taps = taps_for(12e3, 343.0, window().dy(), 2.0, 81);
        let mut cfg = FocusConfig::new(resp.clone());
        cfg.kernel = KernelMode::TwoD;
        cfg.lasso.max_iter = 100;
        cfg.restore = Restore::Sparse;
        let pk = point_kernel(&im, taps, &cfg).unwrap();
        let PointKernel::TwoD(k2) = &pk else {
            panic!("not 2-D")
        };
        assert_eq!((k2.rows, k2.centre_r), (taps, taps / 2));
        assert!(k2.cols % 2 == 1 && k2.cols > 1);
        assert!((k2.data[k2.centre_r * k2.cols + k2.centre_c] - C64::new(1.0, 0.0)).norm() < 1e-12);
        // Its centre column is the 1-D kernel.
        let (k1, c1) = kernel_of(&im, taps).unwrap();
        let (kc, cc) = pk.centre_column();
        assert_eq!(c1, cc);
        assert!(k1.iter().zip(&kc).all(|(a, b)| (a - b).norm() < 1e-12));
        let f = focus_image_with(&im, &pk, 12e3, 343.0, &cfg).unwrap();
        assert!(f
            .image
            .data
            .iter()
            .all(|v| v.re.is_finite() && v.im.is_finite()));
        // On the point's own image (100 iterations, a +-2-cell kernel) its column ISLR drops.
        let (before, after) = (col_islr(&im, 12e3), col_islr(&f.image, 12e3));
        assert!(after < before - 1.0, "{before} -> {after}");
        assert!(kernel_2d_of(&im, taps + 1, 3).is_err());
    }

    /// Images of the rendered point (time domain, dechirped) and the analytic one.
    fn rendered_and_analytic(resp: &Response, at: [f64; 2]) -> (ComplexImage, ComplexImage) {
        let acq = Acquisition::default();
        let pos = acq.nominal_positions();
        let start = 0.05;
        let len = ((start + acq.n_chirps as f64 * acq.period_s + 0.05) * acq.sample_rate) as usize;
        let rec = point_recording(resp, &acq, start, &pos, at, len).unwrap();
        let mut fft = Fft::new();
        let s = crate::dechirp::dechirp(&rec, &acq, start, &pos, &window(), &mut fft)
            .unwrap()
            .to_spectra();
        let opts = RmaOptions::default();
        let a = point_spectra(resp, &acq, &s, at).unwrap();
        (
            rma(&s, &acq, &window(), &opts, &mut fft).unwrap(),
            rma(&a, &acq, &window(), &opts, &mut fft).unwrap(),
        )
    }

    /// Error energy of b against a, after the best complex scale, dB relative to a.
    fn misfit_db(a: &ComplexImage, b: &ComplexImage) -> f64 {
        let ab: C64 = a.data.iter().zip(&b.data).map(|(x, y)| x.conj() * y).sum();
        let bb: f64 = b.data.iter().map(|v| v.norm_sqr()).sum();
        let aa: f64 = a.data.iter().map(|v| v.norm_sqr()).sum();
        let g = ab.conj() / bb;
        let e: f64 = a
            .data
            .iter()
            .zip(&b.data)
            .map(|(x, y)| (x - y * g).norm_sqr())
            .sum();
        10.0 * m::log10(e / aa)
    }

    #[test]
    fn rendered_point_matches_the_analytic_one_through_a_flat_response() {
        // Two independent routes to one point's image: the recording rendered sample by sample and
        // dechirped, and the range spectra written from the dechirp's closed form.
        let (r, a) = rendered_and_analytic(&Response::flat(), [0.02, 0.41]);
        // They differ by the finite chirp's spectral ripple at the band edges (measured -24 dB),
        // which the closed form leaves out and the data carry: why the pipeline renders.
        let v = misfit_db(&r, &a);
        assert!(v < -20.0, "flat: rendered vs analytic {v} dB");
        assert_eq!(r.magnitude().argmax(), a.magnitude().argmax());
        let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
        let (r, a) = rendered_and_analytic(&resp, [0.02, 0.41]);
        let v = misfit_db(&r, &a);
        assert!(v < -20.0, "paper-like: rendered vs analytic {v} dB");
    }

    /// Dechirped spectra of a point rendered through `resp`.
    fn rendered_spectra(resp: &Response, at: [f64; 2]) -> RangeSpectra {
        let acq = Acquisition::default();
        let pos = acq.nominal_positions();
        let start = 0.05;
        let len = ((start + acq.n_chirps as f64 * acq.period_s + 0.05) * acq.sample_rate) as usize;
        let rec = point_recording(resp, &acq, start, &pos, at, len).unwrap();
        crate::dechirp::dechirp(&rec, &acq, start, &pos, &window(), &mut Fft::new())
            .unwrap()
            .to_spectra()
    }

    #[test]
    fn clean_with_the_centre_point_puts_an_off_centre_point_on_its_pixel() {
        let acq = Acquisition::default();
        let w = window();
        let img =
            |s: &RangeSpectra| rma(s, &acq, &w, &RmaOptions::default(), &mut Fft::new()).unwrap();
        let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
        let (r0, c0, at) = centre_pixel(&w);
        let beam = img(&rendered_spectra(&resp, at));
        let bm: Vec<f64> = beam.data.iter().map(|v| v.norm()).collect();
        let bmax = (0..bm.len()).fold(0, |b, i| if bm[i] > bm[b] { i } else { b });
        assert_eq!((bmax / w.cols, bmax % w.cols), (r0, c0), "beam peak");
        for (pr, pc) in [(r0, c0), (r0 + 8, c0 + 8), (10, 5), (70, 36)] {
            let data = img(&rendered_spectra(&resp, [w.x(pc), w.y(pr)]));
            let real =
                |v: &[C64]| -> Vec<C64> { v.iter().map(|z| C64::new(z.norm(), 0.0)).collect() };
            let bmag = real(&beam.data);
            let b = Beam {
                data: &bmag,
                r0,
                c0,
            };
            let (comp, _res, st) = clean::clean(
                &real(&data.data),
                w.rows,
                w.cols,
                &b,
                &CleanOptions::default(),
            )
            .unwrap();
            let cm: Vec<f64> = comp.iter().map(|v| v.norm()).collect();
            let best = (0..cm.len()).fold(0, |b, i| if cm[i] > cm[b] { i } else { b });
            assert!(st.converged, "({pr}, {pc}): {st:?}");
            assert_eq!((best / w.cols, best % w.cols), (pr, pc), "{st:?}");
        }
    }

    #[test]
    fn equalise_turns_a_point_through_a_dip_into_the_flat_device_point() {
        let at = [0.02, 0.41];
        let acq = Acquisition::default();
        let img = |s: &RangeSpectra| {
            rma(s, &acq, &window(), &RmaOptions::default(), &mut Fft::new()).unwrap()
        };
        let flat = img(&rendered_spectra(&Response::flat(), at));
        let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
        let mut s = rendered_spectra(&resp, at);
        let before = misfit_db(&flat, &img(&s));
        let most = equalise(&mut s, &resp, 0.01).unwrap();
        let after = misfit_db(&flat, &img(&s));
        // The 12 dB dip needs about 12 dB of gain; the regulariser allows 20 dB at most.
        assert!((10.0..20.0).contains(&(20.0 * most.log10())), "{most}");
        assert!(before > -12.0 && after < -20.0, "{before} -> {after} dB");
        let band = 12e3;
        assert!(col_islr(&img(&s), band) < col_islr(&flat, band) + 1.0);
    }

    #[test]
    fn equalise_is_bounded_where_the_response_is_zero() {
        // A response 300 dB down over 15-17 kHz: the gain there stays at most 1 / (2 sqrt(rel)).
        let f: Vec<f64> = (0..=150).map(|i| 8e3 + 100.0 * i as f64).collect();
        let g: Vec<f64> = f
            .iter()
            .map(|&v| {
                if (15e3..17e3).contains(&v) {
                    -300.0
                } else {
                    0.0
                }
            })
            .collect();
        let resp = Response::new(f, g, None).unwrap();
        let mut s = rendered_spectra(&resp, [0.0, 0.4]);
        let e0 = s.energy();
        let most = equalise(&mut s, &resp, 0.01).unwrap();
        assert!(most <= 1.0 / (2.0 * 0.1) + 1e-9, "{most}");
        assert!(s.data.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
        // 0 dB outside the dead band is left as it is (gain 1/1.01), the dead band is not raised.
        assert!(
            s.energy() <= e0 && s.energy() > 0.5 * e0,
            "{} of {e0}",
            s.energy()
        );
        assert!(equalise(&mut s, &resp, 0.0).is_err());
        assert!(equalise(&mut s, &resp, f64::NAN).is_err());
    }

    #[test]
    fn islr_cell_of_a_sinc_is_near_minus_ten() {
        // |sinc|^2 keeps 90.3 % of its energy within its first nulls: ISLR about -9.7 dB.
        let prof: Vec<f64> = (-400..=400)
            .map(|i| {
                let u = i as f64 / 20.0;
                if i == 0 {
                    1.0
                } else {
                    m::fabs(m::sin(PI * u) / (PI * u))
                }
            })
            .collect();
        let v = islr_cell_db(&prof, 400, 20.0);
        assert!((v + 9.7).abs() < 0.3, "{v}");
    }

    #[test]
    fn clean_beam_has_its_width() {
        let b = clean_beam(0.0127, 0.0025);
        let c = b.len() / 2;
        let w = crate::metrics::width_at(&b, c, 1.0 / m::sqrt(2.0));
        assert!((w * 0.0025 - 0.0127).abs() < 0.001, "{w}");
    }
}
