//! Synthetic IF matrices and seeded draws for the autofocus tests (test builds only; the subset of aim-dsp's autofocus fixtures the refinement's tests use).
use aim_dsp::autofocus::remove_poly;
use aim_dsp::dechirp::{DechirpMode, IfMatrix};
use aim_dsp::geometry::Acquisition;
use aim_dsp::spectra::RangeSpectra;
use aim_dsp::C64;
use std::f64::consts::PI;

const C: f64 = 343.0;

/// A smooth, zero-trend motion error of `n` chirps (a few cycles), m.
pub(crate) fn motion(n: usize, amp: f64) -> Vec<f64> {
    let r: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            amp * (f64::sin(2.0 * PI * 3.1 * t) + 0.6 * f64::cos(2.0 * PI * 5.3 * t + 0.4))
        })
        .collect();
    remove_poly(&r, 2)
}

/// The IF matrix of point scatterers (x, y, a) with range error `re` on the default geometry:
/// s(n, k) = sum a e^{-j 2 pi f_k (2 (R_i(n) - R_c(n)) / c)} e^{-j K_R^k re(n)}.
pub(crate) fn synthetic(points: &[(f64, f64, f64)], re: &[f64]) -> IfMatrix {
    let acq = Acquisition::default();
    let (nc, nf) = (acq.n_chirps, 481);
    let (f0, df) = (10_000.0, 25.0);
    let mut data = Vec::with_capacity(nc * nf);
    for (n, &ren) in re.iter().enumerate().take(nc) {
        let x = acq.nominal_x(n);
        let rc = f64::sqrt(x * x + acq.range_m * acq.range_m);
        for k in 0..nf {
            let f = f0 + df * k as f64;
            let mut v = C64::new(0.0, 0.0);
            for &(px, py, a) in points {
                let r = f64::sqrt((x - px) * (x - px) + py * py);
                let ph = -2.0 * PI * f * (2.0 * (r - rc + ren) / C);
                v += C64::new(f64::cos(ph), f64::sin(ph)) * a;
            }
            data.push(v);
        }
    }
    let zeros = vec![0.0; nc];
    IfMatrix {
        spectra: RangeSpectra {
            n_chirps: nc,
            n_freq: nf,
            f_start: f0,
            df,
            data,
        },
        shift_s: zeros.clone(),
        nominal_delay_s: zeros.clone(),
        sample_shift_s: zeros,
        mode: DechirpMode::Exact,
        lpf_hz: 0.0,
    }
}

pub(crate) fn rms(a: &[f64]) -> f64 {
    f64::sqrt(a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64)
}
