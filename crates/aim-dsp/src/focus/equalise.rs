//! Equalisation: the measured response divided out of the range spectra before image formation
//! (regularised), and what the user should know where it cannot be inverted.
use crate::response::Response;
use crate::spectra::RangeSpectra;
use crate::{m, DspError, C64};
use alloc::vec::Vec;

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
