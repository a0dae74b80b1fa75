//! PGA, the classic Phase Gradient Algorithm (the paper's section 4.1), as the baseline: on the
//! range-compressed signals, per range bin the brightest azimuth component is shifted to zero
//! frequency and windowed, the phase-error gradient is eq. 3, and one phase e(n) per chirp is
//! removed from every frequency (the narrow-band assumption that fails at 10 to 22 kHz).
use super::shared::remove_poly;
use crate::dechirp::IfMatrix;
use crate::fft::Fft;
use crate::{m, DspError, C64};
use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;

/// What PGA found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PgaResult {
    /// Phase error per chirp at the centre frequency, rad (constant and linear removed).
    pub phase_rad: Vec<f64>,
    /// Rounds run.
    pub iterations: usize,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// Runs PGA on `ifm` in place (at most `max_iterations` rounds, the window halving each round).
pub fn pga(
    ifm: &mut IfMatrix,
    max_iterations: usize,
    fft: &mut Fft,
) -> Result<PgaResult, DspError> {
    let s = &ifm.spectra;
    let (nc, nf) = (s.n_chirps, s.n_freq);
    let mut out = PgaResult {
        phase_rad: vec![0.0; nc],
        ..Default::default()
    };
    crate::error::check_finite_c(&s.data)?;
    if nc < 4 || nf == 0 {
        out.warnings
            .push("fewer than 4 chirps: phase error not estimated".into());
        return Ok(out);
    }
    // Range compression: each row to delay bins.
    let nr = nf.next_power_of_two();
    let mut prof = vec![C64::new(0.0, 0.0); nc * nr];
    for n in 0..nc {
        let row = &mut prof[n * nr..(n + 1) * nr];
        row[..nf].copy_from_slice(s.row(n));
        fft.inverse(row);
    }
    // Bins that hold the scene: at least 1 % of the strongest bin's energy, at most 64.
    let energy: Vec<f64> = (0..nr)
        .map(|r| (0..nc).map(|n| prof[n * nr + r].norm_sqr()).sum())
        .collect();
    let top = energy.iter().cloned().fold(0.0, f64::max);
    if !(top > 0.0) {
        out.warnings
            .push("no echo energy: phase error not estimated".into());
        return Ok(out);
    }
    let mut bins: Vec<usize> = (0..nr).filter(|&r| energy[r] >= 0.01 * top).collect();
    bins.sort_by(|&a, &b| energy[b].total_cmp(&energy[a]));
    bins.truncate(64);
    let na = (2 * nc).next_power_of_two();
    let mut width = na / 2;
    let mut g = vec![C64::new(0.0, 0.0); na];
    let mut total = vec![0.0; nc];
    for it in 0..max_iterations.max(1) {
        let mut num = vec![0.0; nc];
        let mut den = vec![0.0; nc];
        for &r in &bins {
            g.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
            for n in 0..nc {
                g[n] = prof[n * nr + r];
            }
            fft.forward(&mut g);
            let peak = (0..na)
                .max_by(|&a, &b| g[a].norm_sqr().total_cmp(&g[b].norm_sqr()))
                .unwrap_or(0);
            // Circular shift of the peak to zero frequency, then a window around it.
            g.rotate_left(peak);
            for (j, v) in g.iter_mut().enumerate() {
                let d = j.min(na - j);
                if 2 * d > width {
                    *v = C64::new(0.0, 0.0);
                }
            }
            fft.inverse(&mut g);
            for n in 0..nc - 1 {
                num[n] += (g[n].conj() * g[n + 1]).im;
                den[n] += g[n].norm_sqr();
            }
        }
        let mut e = vec![0.0; nc];
        for n in 0..nc - 1 {
            let d = if den[n] > 0.0 { num[n] / den[n] } else { 0.0 };
            e[n + 1] = e[n] + d;
        }
        let e = remove_poly(&e, 1);
        for n in 0..nc {
            let w = C64::new(m::cos(-e[n]), m::sin(-e[n]));
            for r in 0..nr {
                prof[n * nr + r] *= w;
            }
            total[n] += e[n];
        }
        out.iterations = it + 1;
        let rms = m::sqrt(e.iter().map(|v| v * v).sum::<f64>() / nc as f64);
        width = (width / 2).max(8);
        if rms < 0.01 {
            break;
        }
    }
    for (n, t) in total.iter().enumerate() {
        let w = C64::new(m::cos(-t), m::sin(-t));
        ifm.spectra.row_mut(n).iter_mut().for_each(|v| *v *= w);
    }
    out.phase_rad = remove_poly(&total, 1);
    Ok(out)
}
