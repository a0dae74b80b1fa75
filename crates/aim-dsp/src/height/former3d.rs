//! A 3-D bistatic back-projection into sub-band complex images: every pixel of the z = 0 plane,
//! every chirp, with the speaker and the mic at their own 3-D positions, summed exactly over each
//! sub-band's frequencies. The height stage needs each sub-band's complex image separately (their
//! phases give the coarse, unambiguous height); the full-band image is their sum.
//!
//! It shares the delay model of `backprojection.rs` (the two-way path over the speaker and the mic)
//! generalised to z; issue 30 generalises that file to 3-D positions, after which this former is its
//! exact mode split by sub-band.
use crate::geometry::Window;
use crate::image::ComplexImage;
use crate::spectra::RangeSpectra;
use crate::{m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// Distance between two 3-D points, m.
pub fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    m::sqrt(dx * dx + dy * dy + dz * dz)
}

/// Two-way path speaker -> `p` -> mic (mic at speaker + `mic`), m.
pub fn two_way3(spk: [f64; 3], mic: [f64; 3], p: [f64; 3]) -> f64 {
    dist3(spk, p) + dist3([spk[0] + mic[0], spk[1] + mic[1], spk[2] + mic[2]], p)
}

/// The spectra re-referenced to each chirp's delay to the window centre and averaged over `d`
/// neighbouring frequencies (a boxcar: its frequency is the group's mean, so no phase error; the
/// residual delays of the window, under 1 ms, lose under 1 % of amplitude at d = 4 and 25 Hz bins).
/// Returns the decimated spectra and each chirp's reference delay, s.
fn decimate(
    s: &RangeSpectra,
    speakers: &[[f64; 3]],
    mic: [f64; 3],
    c: f64,
    window: &Window,
    d: usize,
) -> (RangeSpectra, Vec<f64>) {
    let d = d.max(1);
    let centre = [
        0.5 * (window.x_m[0] + window.x_m[1]),
        0.5 * (window.y_m[0] + window.y_m[1]),
        0.0,
    ];
    let nf = s.n_freq / d;
    let mut data = Vec::with_capacity(s.n_chirps * nf);
    let mut refs = Vec::with_capacity(s.n_chirps);
    for (n, &spk) in speakers.iter().enumerate() {
        let tau = two_way3(spk, mic, centre) / c;
        refs.push(tau);
        let row = s.row(n);
        // The group's first phasor exactly, the rest by the step between frequencies (d - 1
        // products instead of d sines and cosines; the drift is a few f64 roundings).
        let step = crate::cis(2.0 * PI * s.df * tau);
        for (g, group) in row.chunks_exact(d).take(nf).enumerate() {
            let mut w = crate::cis(2.0 * PI * s.freq(g * d) * tau);
            let mut acc = C64::new(0.0, 0.0);
            for v in group {
                acc += v * w;
                w *= step;
            }
            data.push(acc / d as f64);
        }
    }
    let out = RangeSpectra {
        n_chirps: s.n_chirps,
        n_freq: nf,
        f_start: s.f_start + 0.5 * (d - 1) as f64 * s.df,
        df: s.df * d as f64,
        data,
    };
    (out, refs)
}

/// Sub-band edges: `bands` equal pieces of the columns in [lo, hi] Hz, as column ranges.
pub(crate) fn band_columns(
    s: &RangeSpectra,
    lo: f64,
    hi: f64,
    bands: usize,
) -> Vec<(usize, usize)> {
    let ks: Vec<usize> = (0..s.n_freq)
        .filter(|&k| s.freq(k) >= lo && s.freq(k) <= hi)
        .collect();
    let (k0, n) = (ks.first().copied().unwrap_or(0), ks.len());
    (0..bands)
        .map(|b| (k0 + b * n / bands, k0 + (b + 1) * n / bands))
        .collect()
}

/// Oversampling of the fast former's range profiles (the acoustic chain's back-projection default).
const FAST_UP: usize = 16;

/// [`subband_images`] through the one fast back-projection engine (`backprojection::engine`:
/// each chirp's oversampled range profile per sub-band, read by linear interpolation at every
/// pixel's exact 3-D bistatic delay), instead of the exact per-pixel sum over frequencies: the
/// product path, about as fast per sub-band as the chain's own back-projection. Checked against
/// the exact former in `height::tests`.
#[allow(clippy::too_many_arguments)]
pub fn subband_images_fast(
    s: &RangeSpectra,
    speakers: &[[f64; 3]],
    mic: [f64; 3],
    c: f64,
    window: &Window,
    band_hz: [f64; 2],
    bands: usize,
    decimate_by: usize,
    fft: &mut crate::fft::Fft,
) -> Result<(Vec<ComplexImage>, Vec<f64>), DspError> {
    let d = Decimated::new(s, speakers, mic, c, window, decimate_by)?;
    d.subband_images(window, band_hz, bands, fft)
}

/// One channel's spectra ready for the fast former: checked, decimated and re-referenced
/// ([`decimate`]) once, then formed over any band (the height stage's refit forms the same
/// channel over other bands).
pub(crate) struct Decimated<'a> {
    sd: RangeSpectra,
    refs: Vec<f64>,
    speakers: &'a [[f64; 3]],
    mic: [f64; 3],
    c: f64,
}

impl<'a> Decimated<'a> {
    /// The checks of both formers and the decimation by `decimate_by`.
    pub(crate) fn new(
        s: &RangeSpectra,
        speakers: &'a [[f64; 3]],
        mic: [f64; 3],
        c: f64,
        window: &Window,
        decimate_by: usize,
    ) -> Result<Self, DspError> {
        check(s, speakers, mic, c, window, 1)?;
        let (sd, refs) = decimate(s, speakers, mic, c, window, decimate_by);
        Ok(Decimated {
            sd,
            refs,
            speakers,
            mic,
            c,
        })
    }

    /// The sub-band images over `band_hz` split into `bands` ([`subband_images_fast`]) on
    /// `window`: the decimation's or any other grid (the refit forms only a part of it), the
    /// spectra staying referenced to the decimation window's centre.
    pub(crate) fn subband_images(
        &self,
        window: &Window,
        band_hz: [f64; 2],
        bands: usize,
        fft: &mut crate::fft::Fft,
    ) -> Result<(Vec<ComplexImage>, Vec<f64>), DspError> {
        use crate::backprojection::engine::{form_bands, Job, Station};
        let (sd, mic, c) = (&self.sd, self.mic, self.c);
        check(sd, self.speakers, mic, c, window, bands)?;
        let (cols_of, centres) = columns(sd, band_hz, bands)?;
        // The decimated spectra are referenced to each chirp's delay to the window's centre: the
        // engine subtracts that path from every pixel's and reads the centred profile.
        let stations: Vec<Station> = self
            .speakers
            .iter()
            .zip(&self.refs)
            .map(|(&p, &tau)| Station {
                p,
                q: [p[0] + mic[0], p[1] + mic[1], p[2] + mic[2]],
                path_ref: tau * c,
            })
            .collect();
        // One engine call for every sub-band: they share the stations and the window, so each
        // pixel's delay is computed once per chirp for all of them.
        let datas: Vec<Vec<C64>> = cols_of
            .iter()
            .map(|&(k0, k1)| {
                (0..sd.n_chirps)
                    .flat_map(|n| sd.row(n)[k0..k1].iter().copied())
                    .collect()
            })
            .collect();
        let jobs: Vec<Job> = cols_of
            .iter()
            .zip(&datas)
            .map(|(&(k0, k1), data)| Job {
                data,
                n_freq: k1 - k0,
                f_start: sd.freq(k0),
                df: sd.df,
                stations: &stations,
                speed: c,
                window,
                z_m: &[0.0],
                up: FAST_UP,
                centred: true,
            })
            .collect();
        let images = form_bands::<f32>(&jobs, fft)?
            .into_iter()
            .map(|data| ComplexImage {
                window: *window,
                data,
            })
            .collect();
        Ok((images, centres))
    }
}

/// The checks of both formers: a valid window, one speaker per chirp, at least one frequency
/// and sub-band, a finite sound speed and mic.
fn check(
    s: &RangeSpectra,
    speakers: &[[f64; 3]],
    mic: [f64; 3],
    c: f64,
    window: &Window,
    bands: usize,
) -> Result<(), DspError> {
    window.validate()?;
    if speakers.len() != s.n_chirps || s.n_freq == 0 || bands == 0 {
        return Err(DspError::InvalidParameter(
            "one 3-D speaker position per chirp and at least one sub-band are needed".into(),
        ));
    }
    if !(c.is_finite() && c > 0.0) || mic.iter().any(|v| !v.is_finite()) {
        return Err(DspError::InvalidParameter(
            "the sound speed and the mic position must be finite".into(),
        ));
    }
    Ok(())
}

/// The sub-bands' columns of the decimated spectra and their centre frequencies.
#[allow(clippy::type_complexity)]
fn columns(
    sd: &RangeSpectra,
    band_hz: [f64; 2],
    bands: usize,
) -> Result<(Vec<(usize, usize)>, Vec<f64>), DspError> {
    let cols_of = band_columns(sd, band_hz[0], band_hz[1], bands);
    if cols_of.iter().any(|&(a, b)| b <= a) {
        return Err(DspError::InvalidParameter(
            "a sub-band holds no frequency: fewer sub-bands or a wider band are needed".into(),
        ));
    }
    let centres: Vec<f64> = cols_of
        .iter()
        .map(|&(a, b)| 0.5 * (sd.freq(a) + sd.freq(b - 1)))
        .collect();
    Ok((cols_of, centres))
}

/// The checks and the common preparation of the exact former: the decimated, re-referenced
/// spectra, each chirp's reference delay, the sub-bands' columns and their centre frequencies.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn prepare(
    s: &RangeSpectra,
    speakers: &[[f64; 3]],
    mic: [f64; 3],
    c: f64,
    window: &Window,
    band_hz: [f64; 2],
    bands: usize,
    decimate_by: usize,
) -> Result<(RangeSpectra, Vec<f64>, Vec<(usize, usize)>, Vec<f64>), DspError> {
    check(s, speakers, mic, c, window, bands)?;
    let (sd, refs) = decimate(s, speakers, mic, c, window, decimate_by);
    let (cols_of, centres) = columns(&sd, band_hz, bands)?;
    Ok((sd, refs, cols_of, centres))
}

/// Sub-band complex images on `window` (z = 0) and each band's centre frequency, Hz: the exact
/// sum over each sub-band's frequencies at every pixel (Horner's rule), the reference.
///
/// `s` has phase -2 pi f R / c referenced to zero delay; `speakers[n]` is the speaker of chirp n in
/// 3-D, `mic` the mic's position relative to the speaker. The band [lo, hi] is split into `bands`
/// equal sub-bands after decimating the frequencies by `decimate`.
#[allow(clippy::too_many_arguments)]
pub fn subband_images(
    s: &RangeSpectra,
    speakers: &[[f64; 3]],
    mic: [f64; 3],
    c: f64,
    window: &Window,
    band_hz: [f64; 2],
    bands: usize,
    decimate_by: usize,
) -> Result<(Vec<ComplexImage>, Vec<f64>), DspError> {
    let (sd, refs, cols_of, centres) =
        prepare(s, speakers, mic, c, window, band_hz, bands, decimate_by)?;
    let (rows, cols) = (window.rows, window.cols);
    let per_row = |r: usize, out: &mut [C64]| {
        // out holds bands x cols values of image row r.
        let y = window.y(r);
        for (n, &spk) in speakers.iter().enumerate() {
            let row = sd.row(n);
            for c_ in 0..cols {
                let p = [window.x(c_), y, 0.0];
                let t = two_way3(spk, mic, p) / c - refs[n];
                let w = C64::new(m::cos(2.0 * PI * sd.df * t), m::sin(2.0 * PI * sd.df * t));
                for (b, &(k0, k1)) in cols_of.iter().enumerate() {
                    let mut acc = C64::new(0.0, 0.0);
                    for &x in row[k0..k1].iter().rev() {
                        acc = acc * w + x;
                    }
                    let ph = 2.0 * PI * sd.freq(k0) * t;
                    out[b * cols + c_] += acc * C64::new(m::cos(ph), m::sin(ph));
                }
            }
        }
    };
    let mut buf = vec![C64::new(0.0, 0.0); rows * bands * cols];
    #[cfg(feature = "std")]
    {
        use rayon::prelude::*;
        buf.par_chunks_mut(bands * cols)
            .enumerate()
            .for_each(|(r, out)| per_row(r, out));
    }
    #[cfg(not(feature = "std"))]
    for (r, out) in buf.chunks_mut(bands * cols).enumerate() {
        per_row(r, out);
    }
    let images = (0..bands)
        .map(|b| ComplexImage {
            window: *window,
            data: (0..rows * cols)
                .map(|i| buf[(i / cols) * bands * cols + b * cols + i % cols])
                .collect(),
        })
        .collect();
    Ok((images, centres))
}
