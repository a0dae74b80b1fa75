//! Synthetic IF matrices and seeded draws for the autofocus tests (test builds, and crates/aim-lab
//! through the `experimental` feature: one copy of the fixtures).
#![cfg_attr(not(feature = "experimental"), allow(unreachable_pub))]
use super::shared::remove_poly;
use crate::dechirp::{DechirpMode, IfMatrix};
use crate::geometry::Acquisition;
use crate::spectra::RangeSpectra;
use crate::{m, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

const C: f64 = 343.0;

/// A smooth, zero-trend motion error of `n` chirps (a few cycles), m.
pub fn motion(n: usize, amp: f64) -> Vec<f64> {
    let r: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            amp * (m::sin(2.0 * PI * 3.1 * t) + 0.6 * m::cos(2.0 * PI * 5.3 * t + 0.4))
        })
        .collect();
    remove_poly(&r, 2)
}

/// The IF matrix of point scatterers (x, y, a) with range error `re` on the default geometry:
/// s(n, k) = sum a e^{-j 2 pi f_k (2 (R_i(n) - R_c(n)) / c)} e^{-j K_R^k re(n)}.
pub fn synthetic(points: &[(f64, f64, f64)], re: &[f64]) -> IfMatrix {
    let acq = Acquisition::default();
    let (nc, nf) = (acq.n_chirps, 481);
    let (f0, df) = (10_000.0, 25.0);
    let mut data = Vec::with_capacity(nc * nf);
    for (n, &ren) in re.iter().enumerate().take(nc) {
        let x = acq.nominal_x(n);
        let rc = m::sqrt(x * x + acq.range_m * acq.range_m);
        for k in 0..nf {
            let f = f0 + df * k as f64;
            let mut v = C64::new(0.0, 0.0);
            for &(px, py, a) in points {
                let r = m::sqrt((x - px) * (x - px) + py * py);
                let ph = -2.0 * PI * f * (2.0 * (r - rc + ren) / C);
                v += C64::new(m::cos(ph), m::sin(ph)) * a;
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

/// A seeded uniform value in [0, 1) (64-bit LCG, top 53 bits), advancing `state`.
pub fn uniform(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// Root mean square of a slice.
pub fn rms(a: &[f64]) -> f64 {
    m::sqrt(a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64)
}

/// The default acquisition's chirp spacing times the window half-width over the range.
pub const SPAN: f64 = 0.2 * (0.25 / 49.0) / 0.4;

/// IF data of points (x, y) seen from x_n + dx_n (dechirped on the nominal positions).
pub fn along_track(points: &[(f64, f64)], dx: &[f64]) -> IfMatrix {
    let mut ifm = synthetic(&[], &[0.0; 50]);
    let acq = crate::geometry::Acquisition::default();
    let s = &mut ifm.spectra;
    for (n, &dxn) in dx.iter().enumerate().take(s.n_chirps) {
        let x = acq.nominal_x(n);
        let rc = m::sqrt(x * x + acq.range_m * acq.range_m);
        for k in 0..s.n_freq {
            let f = s.f_start + s.df * k as f64;
            let mut v = C64::new(0.0, 0.0);
            for &(px, py) in points {
                let r = m::sqrt((x + dxn - px).powi(2) + py * py);
                let ph = -2.0 * PI * f * (2.0 * (r - rc) / C);
                v += C64::new(m::cos(ph), m::sin(ph));
            }
            s.data[n * s.n_freq + k] = v;
        }
    }
    ifm
}

/// How well the data focus on a point: |sum_n c_n| / sum_n |c_n|, c_n the chirp's match with
/// the point's ideal echo (1 when every chirp's echo is in phase with the ideal one).
pub fn focus_on(ifm: &IfMatrix, p: (f64, f64)) -> f64 {
    let ideal = along_track(&[p], &[0.0; 50]);
    let (mut sum, mut mag) = (C64::new(0.0, 0.0), 0.0);
    for n in 0..50 {
        let c: C64 = ideal
            .spectra
            .row(n)
            .iter()
            .zip(ifm.spectra.row(n))
            .map(|(a, b)| a.conj() * b)
            .sum();
        sum += c;
        mag += c.norm();
    }
    sum.norm() / mag
}
