//! Stage 1 (and the SUB baseline): subtract the clean-space recording of the direct path after
//! aligning it to every chirp of the trace.
//!
//! Alignment as the paper's reference \[45\]: the chirps of both recordings are timed to a fraction of
//! a sample from the direct path itself (cross-spectrum phase slope); the two fitted periods give the
//! clock offset between the recordings, the calibration chirps are resampled onto the trace's clock
//! (band-limited, exact) and averaged into one template, which is shifted by each chirp's fractional
//! delay in the frequency domain and subtracted scaled by c_n = argmin ||S_n - c S_d|| (the AGC).
use crate::cancel::align::{
    band_bins, full_bins, phase_delay, resample, robust_line_fit, shifted, spectrum,
};
use crate::fft::Fft;
use crate::geometry::Acquisition;
use crate::{m, DspError, C64};
use alloc::format;
use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;

/// Guard around a chirp in the template, samples.
const G: usize = 48;

/// What stage 1 measured.
#[derive(Debug, Clone, Default)]
pub struct Stage1Report {
    /// Per-chirp scale c_n (1 for every chirp with SUB: one global scale).
    pub agc_scale: Vec<f64>,
    /// Clock offset of the calibration recording relative to the trace, ppm.
    pub clock_ppm: f64,
    /// Chirps of the calibration recording used for the template.
    pub calibration_chirps: usize,
    /// RMS of the per-chirp delays about their line fit, samples.
    pub residual_rms_samples: f64,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// Arrivals (sample positions, fractional) of every chirp in a recording holding direct paths only
/// (or dominated by them), with the match strength: for the calibration recording.
pub fn calibration_arrivals(
    cal: &[f64],
    acq: &Acquisition,
    fft: &mut Fft,
) -> Result<Vec<f64>, DspError> {
    crate::error::check_finite(cal)?;
    if !cal.iter().any(|&v| v != 0.0) {
        return Err(DspError::NoSignal(
            "the direct-path recording is silent".into(),
        ));
    }
    let env = crate::sync::correlation_envelope(cal, acq, fft);
    let peak = env.iter().fold(0.0f64, |a, &v| a.max(v));
    let fs = acq.sample_rate;
    let sep = (0.5 * acq.period_s * fs) as usize;
    let mut out = Vec::new();
    let mut i = 0;
    while i < env.len() {
        if env[i] > 0.3 * peak {
            // Strongest sample within half a period from here.
            let end = (i + sep).min(env.len());
            let (j, _) =
                env[i..end]
                    .iter()
                    .enumerate()
                    .fold((0, 0.0), |b, (k, &v)| if v > b.1 { (k, v) } else { b });
            out.push((i + j) as f64);
            i += j + sep;
        } else {
            i += 1;
        }
    }
    if out.is_empty() {
        return Err(DspError::NoSignal(
            "no chirps found in the direct-path recording".into(),
        ));
    }
    Ok(out)
}

/// Subtracts the direct path from `rec` in place. `plain` = the SUB baseline: one calibration chirp
/// as recorded (no clock correction), aligned to the trace by one line fit, one global scale.
pub fn stage1(
    rec: &mut [f64],
    cal: &[f64],
    acq: &Acquisition,
    start_s: f64,
    plain: bool,
    fft: &mut Fft,
) -> Result<Stage1Report, DspError> {
    let fs = acq.sample_rate;
    let mut rep = Stage1Report::default();
    let p_nom = acq.period_s * fs;
    let lc = acq.chirp.len_samples(fs);
    let lt = lc + 2 * G;
    let n1 = (2 * lt).next_power_of_two();
    let band = band_bins(acq, n1);
    // Calibration chirps: integer peaks, then fractional delays against the strongest one.
    let peaks = calibration_arrivals(cal, acq, fft)?;
    let seg_n = |x: &[f64], i0: i64, len: usize| -> Vec<f64> {
        (0..len as i64)
            .map(|j| {
                let k = i0 + j;
                if k >= 0 && (k as usize) < x.len() {
                    x[k as usize]
                } else {
                    0.0
                }
            })
            .collect()
    };
    let seg = |x: &[f64], i0: i64| seg_n(x, i0, lt);
    let ref_i = peaks[peaks.len() / 2] as i64 - G as i64;
    let t0 = spectrum(&seg(cal, ref_i), n1, fft);
    let mut ca = Vec::new();
    let mut ck = Vec::new();
    for &pk in &peaks {
        let i0 = pk as i64 - G as i64;
        let (d, q) = phase_delay(&spectrum(&seg(cal, i0), n1, fft), &t0, band);
        if q > 0.5 {
            ca.push(i0 as f64 + d);
            ck.push(m::round((pk - peaks[0]) / p_nom));
        }
    }
    let keep = vec![true; ca.len()];
    let (ca0, p_cal, _) = robust_line_fit(&ck, &ca, &keep, 0.5);
    rep.calibration_chirps = ca.len();
    // Trace chirps: delay of each against the calibration chirp, then a line fit.
    let dd = m::sqrt(
        acq.mic_offset_m[0] * acq.mic_offset_m[0] + acq.mic_offset_m[1] * acq.mic_offset_m[1],
    ) / acq.sound_speed;
    let n_ch = acq.n_chirps;
    let mut b = vec![0.0; n_ch];
    let mut ok = vec![false; n_ch];
    let mut specs = Vec::with_capacity(n_ch);
    let mut bases = Vec::with_capacity(n_ch);
    for n in 0..n_ch {
        // The reference segment starts G before the chirp's arrival.
        let arr = (start_s + n as f64 * acq.period_s + dd) * fs;
        let base = m::round(arr) as i64 - G as i64;
        let sp = spectrum(&seg(rec, base), n1, fft);
        let (d, q) = phase_delay(&sp, &t0, band);
        if q > 0.3 && m::fabs(d) < G as f64 {
            b[n] = base as f64 + d;
            ok[n] = true;
        }
        specs.push(sp);
        bases.push(base);
    }
    let found = ok.iter().filter(|&&v| v).count();
    if found < 2 {
        return Err(DspError::NoSignal(
            "the direct path of the calibration recording is not found in the trace".into(),
        ));
    }
    if found < n_ch {
        rep.warnings.push(format!(
            "stage 1: the direct path of {} of {} chirps not found (dropout?); subtracted at their fitted positions",
            n_ch - found,
            n_ch
        ));
    }
    let idx: Vec<f64> = (0..n_ch).map(|n| n as f64).collect();
    let (b0, p_tr, kept) = robust_line_fit(&idx, &b, &ok, 0.5);
    let res: Vec<f64> = (0..n_ch)
        .filter(|&n| kept[n])
        .map(|n| b[n] - b0 - p_tr * n as f64)
        .collect();
    rep.residual_rms_samples = m::sqrt(res.iter().map(|v| v * v).sum::<f64>() / res.len() as f64);
    let rho = if ca.len() >= 2 && p_tr > 0.0 {
        p_cal / p_tr
    } else {
        1.0
    };
    rep.clock_ppm = (rho - 1.0) * 1e6;
    if ca.len() < 2 && !plain {
        rep.warnings.push(
            "stage 1: the direct-path recording holds one chirp: clock offset not corrected".into(),
        );
    }
    // Template on the trace's clock, its start at index 0 = position ca0 + k p_cal in the recording.
    let template: Vec<f64> = if plain {
        seg(cal, ref_i)
    } else {
        let mut acc = vec![0.0; lt];
        let mut first: Option<Vec<f64>> = None;
        for &kk in &ck {
            let u0 = ca0 + kk * p_cal;
            let i0 = m::floor(u0) as i64 - G as i64;
            let x = seg_n(cal, i0, lt + 2 * G);
            let y = resample(&x, u0 - i0 as f64, rho, lt, acq, fft);
            // A `coded` recording's chirps come with their own signs: each joins the template
            // with the sign that matches the first (under any other schedule they all match).
            let s = match &first {
                Some(f) if f.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>() < 0.0 => -1.0,
                _ => 1.0,
            };
            for (a, v) in acc.iter_mut().zip(&y) {
                *a += s * v;
            }
            first.get_or_insert(y);
        }
        acc.iter().map(|v| v / ck.len() as f64).collect()
    };
    let tspec = spectrum(&template, n1, fft);
    // Every chirp's delay against the template itself (no offset between what was timed and what is
    // subtracted), then the line through them.
    let (b0, p_tr) = if plain {
        (b0, p_tr)
    } else {
        for n in 0..n_ch {
            if ok[n] {
                let (d, _) = phase_delay(&specs[n], &tspec, band);
                b[n] = bases[n] as f64 + d;
            }
        }
        let (a, s, _) = robust_line_fit(&idx, &b, &ok, 0.5);
        (a, s)
    };
    let mut buf: Vec<C64> = Vec::new();
    let bins = full_bins(n1);
    let mut pos = vec![0i64; n_ch];
    let mut num_all = 0.0;
    let mut den_all = 0.0;
    let mut shifted_t: Vec<Vec<f64>> = Vec::with_capacity(n_ch);
    for (n, pn) in pos.iter_mut().enumerate() {
        // Where the template's start lands for chirp n (the line through the timed chirps).
        let start = b0 + p_tr * n as f64;
        let i0 = m::floor(start) as i64;
        shifted(&tspec, start - i0 as f64, bins, fft, &mut buf);
        let t: Vec<f64> = buf.iter().take(lt + 4).map(|v| v.re).collect();
        let (mut num, mut den) = (0.0, 0.0);
        for (j, &tv) in t.iter().enumerate() {
            let k = i0 + j as i64;
            if k >= 0 && (k as usize) < rec.len() {
                num += rec[k as usize] * tv;
                den += tv * tv;
            }
        }
        // The trace's chirp n is played with its sign (`coded`); the global scale is that of the
        // sign-corrected chirps.
        num_all += acq.sign(n) * num;
        den_all += den;
        rep.agc_scale.push(if den > 0.0 { num / den } else { 0.0 });
        *pn = i0;
        shifted_t.push(t);
    }
    let global = if den_all > 0.0 {
        num_all / den_all
    } else {
        0.0
    };
    for n in 0..n_ch {
        let c = if plain {
            acq.sign(n) * global
        } else {
            rep.agc_scale[n]
        };
        let i0 = pos[n];
        for (j, &tv) in shifted_t[n].iter().enumerate() {
            let k = i0 + j as i64;
            if k >= 0 && (k as usize) < rec.len() {
                rec[k as usize] -= c * tv;
            }
        }
    }
    if plain {
        rep.agc_scale = vec![global; n_ch];
    } else {
        // Reported as the level of each chirp, its sign (`coded`, and the template's own) taken out.
        let g = if global < 0.0 { -1.0 } else { 1.0 };
        for (n, c) in rep.agc_scale.iter_mut().enumerate() {
            *c *= g * acq.sign(n);
        }
    }
    Ok(rep)
}
