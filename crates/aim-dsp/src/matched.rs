//! Matched filtering: per chirp period, the recording's spectrum times the conjugate spectrum of the
//! transmitted chirp. An independent route to the range spectra (no shift, no deskew), used by
//! back-projection as the exact reference and by sync.
use crate::chirp::Chirp;
use crate::fft::Fft;
use crate::geometry::Acquisition;
use crate::spectra::RangeSpectra;
use crate::{m, DspError, C64};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

/// Spectrum (n bins of an FFT of length n at rate fs) of the chirp emitted at time `t0` after sample 0,
/// evaluated analytically at the sample times so that a fractional start is exact.
pub fn chirp_spectrum(chirp: &Chirp, fs: f64, t0: f64, n: usize, fft: &mut Fft) -> Vec<C64> {
    let mut buf: Vec<C64> = (0..n)
        .map(|i| C64::new(chirp.value(i as f64 / fs - t0), 0.0))
        .collect();
    fft.forward(&mut buf);
    buf
}

/// Range spectra of every chirp by matched filtering one whole period each, keeping the bins in
/// [f0, f1]. Phase is referenced to each chirp's emission time.
pub fn matched_spectra(
    rec: &[f64],
    acq: &Acquisition,
    start_s: f64,
    fft: &mut Fft,
) -> Result<RangeSpectra, DspError> {
    acq.validate()?;
    crate::error::check_finite(rec)?;
    let fs = acq.sample_rate;
    let n_seg = m::round(acq.period_s * fs) as usize;
    let ch = &acq.chirp;
    let b_lo = m::ceil(ch.f0 * n_seg as f64 / fs) as usize;
    let b_hi = m::floor(ch.f1 * n_seg as f64 / fs) as usize;
    let need = start_s + (acq.n_chirps - 1) as f64 * acq.period_s + ch.duration_s;
    if (rec.len() as f64) < need * fs {
        return Err(DspError::TooShort(format!(
            "the recording is shorter than {:.2} s of chirps",
            need
        )));
    }
    let mut data = Vec::with_capacity(acq.n_chirps * (b_hi - b_lo + 1));
    let mut seg = vec![C64::new(0.0, 0.0); n_seg];
    for n in 0..acq.n_chirps {
        let t_emit = start_s + n as f64 * acq.period_s;
        let i0 = m::floor(t_emit * fs) as i64;
        // Sub-sample part of the emission time inside the segment.
        let frac = t_emit - i0 as f64 / fs;
        let c = chirp_spectrum(ch, fs, frac, n_seg, fft);
        for (i, v) in seg.iter_mut().enumerate() {
            let j = i0 + i as i64;
            *v = C64::new(
                if j >= 0 && (j as usize) < rec.len() {
                    rec[j as usize]
                } else {
                    0.0
                },
                0.0,
            );
        }
        fft.forward(&mut seg);
        // The reference chirp sits at the same sub-sample offset, so the product's phase is
        // -2 pi f tau for an echo delayed by tau after emission.
        for b in b_lo..=b_hi {
            data.push(seg[b] * c[b].conj() / n_seg as f64);
        }
    }
    Ok(RangeSpectra {
        n_chirps: acq.n_chirps,
        n_freq: b_hi - b_lo + 1,
        f_start: b_lo as f64 * fs / n_seg as f64,
        df: fs / n_seg as f64,
        data,
    })
}
