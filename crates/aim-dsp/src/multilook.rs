//! Multi-look speckle reduction: split the band into overlapping sub-bands, image each, and average
//! the intensities. A rough object's image is speckle (random phases of many scatterers in one
//! cell); L independent looks cut its contrast by about sqrt(L), at the cost of range resolution
//! (each look has a fraction of the bandwidth).
use crate::m;
use crate::spectra::RangeSpectra;
use alloc::vec::Vec;

/// `looks` sub-bands of equal width covering the band, neighbours overlapping by `overlap` (0..1) of
/// a sub-band. One look returns the whole band.
pub fn sub_bands(s: &RangeSpectra, looks: usize, overlap: f64) -> Vec<RangeSpectra> {
    let looks = looks.max(1);
    if looks == 1 {
        return alloc::vec![s.clone()];
    }
    let ov = overlap.clamp(0.0, 0.9);
    let f_lo = s.freq(0);
    let f_hi = s.freq(s.n_freq.saturating_sub(1));
    let band = f_hi - f_lo;
    // looks * w - (looks - 1) * ov * w = band
    let w = band / (looks as f64 - (looks as f64 - 1.0) * ov);
    (0..looks)
        .map(|i| {
            let lo = f_lo + i as f64 * w * (1.0 - ov);
            s.sub_band(lo, lo + w)
        })
        .collect()
}

/// Incoherent sum: sqrt of the mean intensity of the looks, pixel by pixel.
pub fn combine(looks: &[Vec<f64>]) -> Vec<f64> {
    let n = looks.first().map_or(0, |l| l.len());
    let k = looks.len().max(1) as f64;
    (0..n)
        .map(|i| m::sqrt(looks.iter().map(|l| l[i] * l[i]).sum::<f64>() / k))
        .collect()
}

/// `looks` sub-apertures of equal length, overlapping by `overlap`, as (first chirp, chirp count).
pub fn sub_apertures(n_chirps: usize, looks: usize, overlap: f64) -> Vec<(usize, usize)> {
    let looks = looks.max(1).min(n_chirps / 2).max(1);
    if looks == 1 {
        return alloc::vec![(0, n_chirps)];
    }
    let ov = overlap.clamp(0.0, 0.9);
    let len = m::round(n_chirps as f64 / (looks as f64 - (looks as f64 - 1.0) * ov)) as usize;
    let len = len.clamp(2, n_chirps);
    (0..looks)
        .map(|i| {
            let start = m::round((n_chirps - len) as f64 * i as f64 / (looks - 1) as f64) as usize;
            (start, len)
        })
        .collect()
}

/// Separable Gaussian smoothing of an intensity grid (row-major), sigma in pixels per axis.
pub fn smooth(grid: &[f64], rows: usize, cols: usize, sigma_r: f64, sigma_c: f64) -> Vec<f64> {
    let kernel = |s: f64| -> Vec<f64> {
        if !(s > 0.0) {
            return alloc::vec![1.0];
        }
        let h = m::ceil(3.0 * s) as i64;
        let k: Vec<f64> = (-h..=h)
            .map(|i| m::exp(-0.5 * (i as f64 / s) * (i as f64 / s)))
            .collect();
        let sum: f64 = k.iter().sum();
        k.into_iter().map(|v| v / sum).collect()
    };
    let tmp = blur_axis(grid, rows, cols, &kernel(sigma_c), false);
    blur_axis(&tmp, rows, cols, &kernel(sigma_r), true)
}

/// One pass of a normalised 1-D kernel along rows (`down`) or columns, renormalised at the edges.
fn blur_axis(src: &[f64], rows: usize, cols: usize, k: &[f64], down: bool) -> Vec<f64> {
    let h = (k.len() / 2) as i64;
    let (len, at) = if down { (rows, cols) } else { (cols, 1) };
    let mut out = alloc::vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let (pos, base) = if down { (r, c) } else { (c, r * cols) };
            let (mut acc, mut wsum) = (0.0, 0.0);
            for (j, w) in k.iter().enumerate() {
                let q = pos as i64 + j as i64 - h;
                if q >= 0 && (q as usize) < len {
                    acc += w * src[base + q as usize * at];
                    wsum += w;
                }
            }
            out[r * cols + c] = acc / wsum;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_keeps_a_constant_and_spreads_an_impulse_symmetrically() {
        let (rows, cols) = (9, 11);
        let flat = alloc::vec![2.0; rows * cols];
        assert!(smooth(&flat, rows, cols, 1.5, 0.7)
            .iter()
            .all(|v| (v - 2.0).abs() < 1e-12));
        let mut imp = alloc::vec![0.0; rows * cols];
        imp[4 * cols + 5] = 1.0;
        let s = smooth(&imp, rows, cols, 1.0, 2.0);
        assert!((s[4 * cols + 4] - s[4 * cols + 6]).abs() < 1e-12);
        assert!((s[3 * cols + 5] - s[5 * cols + 5]).abs() < 1e-12);
        // Wider along columns (sigma_c = 2) than along rows (sigma_r = 1).
        assert!(s[4 * cols + 7] > s[6 * cols + 5]);
    }

    #[test]
    fn sub_bands_and_apertures_cover_the_data() {
        let ap = sub_apertures(50, 3, 0.5);
        assert_eq!(ap.first().unwrap().0, 0);
        let (s, l) = *ap.last().unwrap();
        assert_eq!(s + l, 50);
    }
}
