//! Range spectra S(n, f): per chirp, the echo as a function of frequency on a uniform grid, with phase
//! referenced to zero delay (a point at two-way path R gives S = A e^{-j 2 pi f R / c}).
//!
//! Both the dechirp path (the paper's) and the matched filter produce this; RMA and back-projection
//! consume it.
use crate::C64;
use alloc::vec::Vec;

/// S(n, f_k) for n chirps and f_k = f_start + k df, row-major (one row per chirp).
#[derive(Debug, Clone, PartialEq)]
pub struct RangeSpectra {
    /// Number of chirps (rows).
    pub n_chirps: usize,
    /// Number of frequencies (columns).
    pub n_freq: usize,
    /// First frequency, Hz.
    pub f_start: f64,
    /// Frequency step, Hz.
    pub df: f64,
    /// n_chirps * n_freq samples.
    pub data: Vec<C64>,
}

impl RangeSpectra {
    /// Frequency of column k, Hz.
    pub fn freq(&self, k: usize) -> f64 {
        self.f_start + self.df * k as f64
    }

    /// Row of chirp n.
    pub fn row(&self, n: usize) -> &[C64] {
        &self.data[n * self.n_freq..(n + 1) * self.n_freq]
    }

    /// Mutable row of chirp n.
    pub fn row_mut(&mut self, n: usize) -> &mut [C64] {
        &mut self.data[n * self.n_freq..(n + 1) * self.n_freq]
    }

    /// Total energy, used to refuse silent input.
    pub fn energy(&self) -> f64 {
        self.data.iter().map(|v| v.norm_sqr()).sum()
    }

    /// The columns whose frequency lies in [lo, hi], as a new set of spectra (a sub-band).
    pub fn sub_band(&self, lo: f64, hi: f64) -> RangeSpectra {
        let ks: Vec<usize> = (0..self.n_freq)
            .filter(|&k| self.freq(k) >= lo && self.freq(k) <= hi)
            .collect();
        let k0 = ks.first().copied().unwrap_or(0);
        let nk = ks.len();
        let mut data = Vec::with_capacity(self.n_chirps * nk);
        for n in 0..self.n_chirps {
            data.extend_from_slice(&self.row(n)[k0..k0 + nk]);
        }
        RangeSpectra {
            n_chirps: self.n_chirps,
            n_freq: nk,
            f_start: self.freq(k0),
            df: self.df,
            data,
        }
    }

    /// The chirps in [n0, n1), as a new set of spectra (a sub-aperture).
    pub fn sub_aperture(&self, n0: usize, n1: usize) -> RangeSpectra {
        let n1 = n1.min(self.n_chirps);
        let n0 = n0.min(n1);
        RangeSpectra {
            n_chirps: n1 - n0,
            n_freq: self.n_freq,
            f_start: self.f_start,
            df: self.df,
            data: self.data[n0 * self.n_freq..n1 * self.n_freq].to_vec(),
        }
    }
}
