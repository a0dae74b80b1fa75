//! Spatially variant apodization (Stankwitz, Dallaire, Fienup 1995) of a complex single-look image:
//! each pixel, along each axis, takes the raised-cosine weighting 1 + 2w cos(2 pi f / B), w in
//! [0, 1/2] (uniform to Hanning), that brings it nearest zero. In the image domain that weighting is
//! the kernel [w, 1, w] at one Nyquist sample D = 1 / B: y = x + w (x(-D) + x(+D)), with
//! w = -x / (x(-D) + x(+D)) clamped to [0, 1/2], on the real and imaginary parts apart. A point's
//! main lobe keeps the uniform width (there w < 0: the pixel as formed), its side lobes go to zero
//! (there w lies inside the range).
//!
//! The generalised form for our grids (a resolution cell is several pixels, not one): the
//! neighbours lie one resolution cell away, `cell` pixels (not an integer), read by cubic
//! interpolation; and the kernel needs the signal at baseband, so each pixel's neighbours are first
//! demodulated by the local carrier along the axis (the phase of the lag-one autocorrelation over
//! a window of one cell each side: range carries 2 k_c, and an off-centre target a squint along x).
use crate::C64;
use alloc::vec;
use alloc::vec::Vec;

/// SVA of `img` (rows x cols, row-major) along y (rows, neighbours `cell.0` pixels away), then
/// along x (cols, `cell.1` pixels away). A cell under one pixel is left as it is along that axis.
pub fn sva(img: &[C64], rows: usize, cols: usize, cell: (f64, f64)) -> Vec<C64> {
    apodize(img, rows, cols, cell, sva_component)
}

/// [`sva`] with another per-component `rule` (x, the sum of its neighbours) -> output: a fixed
/// weighting is `x + w s` (w = 1/2: Hanning).
pub fn apodize(
    img: &[C64],
    rows: usize,
    cols: usize,
    cell: (f64, f64),
    rule: impl Fn(f64, f64) -> f64 + Copy,
) -> Vec<C64> {
    let mut out = img.to_vec();
    if img.len() != rows * cols || rows == 0 || cols == 0 {
        return out;
    }
    let h = (half(cell.0), half(cell.1));
    if cell.0 >= 1.0 && rows > 1 {
        out = along(&out, rows, cols, Axis::Rows, cell.0, h, rule);
    }
    if cell.1 >= 1.0 && cols > 1 {
        out = along(&out, rows, cols, Axis::Cols, cell.1, h, rule);
    }
    out
}

/// The SVA of one sample `x` from the sum `s` of its two neighbours (one real component): the
/// pixel where w < 0 (main lobe), zero where 0 <= w <= 1/2 (a side lobe the family can null),
/// x + s / 2 (Hanning) beyond.
pub fn sva_component(x: f64, s: f64) -> f64 {
    // NaN passes on as it came.
    if !(x * s < 0.0) {
        x
    } else if -x / s > 0.5 {
        x + 0.5 * s
    } else {
        0.0
    }
}

#[derive(Clone, Copy)]
enum Axis {
    Rows,
    Cols,
}

/// One pass along `axis` with the neighbours `d` pixels away and the carrier's window `h`
/// (rows, cols) pixels each side.
fn along(
    g: &[C64],
    rows: usize,
    cols: usize,
    axis: Axis,
    d: f64,
    h: (usize, usize),
    rule: impl Fn(f64, f64) -> f64,
) -> Vec<C64> {
    let at = |r: isize, c: isize| -> C64 {
        if r < 0 || c < 0 || r as usize >= rows || c as usize >= cols {
            C64::new(0.0, 0.0)
        } else {
            g[r as usize * cols + c as usize]
        }
    };
    let step = |r: usize, c: usize, k: isize| -> (isize, isize) {
        match axis {
            Axis::Rows => (r as isize + k, c as isize),
            Axis::Cols => (r as isize, c as isize + k),
        }
    };
    // Lag-one products along the axis, summed over the window (a summed-area table).
    let mut lag = vec![C64::new(0.0, 0.0); rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let (r1, c1) = step(r, c, 1);
            lag[r * cols + c] = at(r1, c1) * g[r * cols + c].conj();
        }
    }
    let sat = summed(&lag, rows, cols);
    let box_sum = |r: usize, c: usize| -> C64 {
        let (r0, r1) = (r.saturating_sub(h.0), (r + h.0 + 1).min(rows));
        let (c0, c1) = (c.saturating_sub(h.1), (c + h.1 + 1).min(cols));
        let w = cols + 1;
        sat[r1 * w + c1] - sat[r0 * w + c1] - sat[r1 * w + c0] + sat[r0 * w + c0]
    };
    let k0 = crate::m::floor(d) as isize;
    let f = d - k0 as f64;
    let taps = cubic(f);
    let mut out = vec![C64::new(0.0, 0.0); rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let x = g[r * cols + c];
            let rho = box_sum(r, c);
            let n = rho.norm();
            // exp(-j phi), phi the carrier per pixel (none where the window holds no signal).
            let e = if n > 0.0 {
                rho.conj() / n
            } else {
                C64::new(1.0, 0.0)
            };
            // Demodulated neighbours at +-d: the samples k0 - 1 ..= k0 + 2 pixels away, each times
            // exp(-j phi k) (and exp(+j phi k) on the other side), cubically interpolated.
            let mut s = C64::new(0.0, 0.0);
            let mut ek = pow(e, k0 - 1);
            for (i, &t) in taps.iter().enumerate() {
                let k = k0 - 1 + i as isize;
                let (ra, ca) = step(r, c, k);
                let (rb, cb) = step(r, c, -k);
                s += (at(ra, ca) * ek + at(rb, cb) * ek.conj()) * t;
                ek *= e;
            }
            out[r * cols + c] = C64::new(rule(x.re, s.re), rule(x.im, s.im));
        }
    }
    out
}

/// Keys' cubic convolution weights (a = -1/2) of the samples at -1, 0, 1, 2 for a point `f` in [0, 1).
fn cubic(f: f64) -> [f64; 4] {
    let w = |t: f64| {
        let t = crate::m::fabs(t);
        if t < 1.0 {
            (1.5 * t - 2.5) * t * t + 1.0
        } else if t < 2.0 {
            ((-0.5 * t + 2.5) * t - 4.0) * t + 2.0
        } else {
            0.0
        }
    };
    [w(f + 1.0), w(f), w(1.0 - f), w(2.0 - f)]
}

/// e^k for a unit phasor e (k may be negative).
fn pow(e: C64, k: isize) -> C64 {
    let b = if k < 0 { e.conj() } else { e };
    let mut p = C64::new(1.0, 0.0);
    for _ in 0..k.unsigned_abs() {
        p *= b;
    }
    p
}

/// Summed-area table of `v` (rows x cols): (rows + 1) x (cols + 1), zero first row and column.
fn summed(v: &[C64], rows: usize, cols: usize) -> Vec<C64> {
    let w = cols + 1;
    let mut s = vec![C64::new(0.0, 0.0); (rows + 1) * w];
    for r in 0..rows {
        let mut acc = C64::new(0.0, 0.0);
        for c in 0..cols {
            acc += v[r * cols + c];
            s[(r + 1) * w + c + 1] = s[r * w + c + 1] + acc;
        }
    }
    s
}

/// The carrier window's half-size: one cell, at least one pixel.
fn half(cell: f64) -> usize {
    (crate::m::ceil(cell) as usize).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    /// A unit point at (r0, c0) band-limited to a uniform spectrum one cell (`n` pixels) wide along
    /// each axis, on carriers `fc` (cycles per pixel): a sum of K phasors per axis (the exact
    /// band-limited point, not a sampled sinc).
    fn point(rows: usize, cols: usize, p: (f64, f64), n: (f64, f64), fc: (f64, f64)) -> Vec<C64> {
        let line = |len: usize, p0: f64, n: f64, fc: f64| -> Vec<C64> {
            let k = 400;
            (0..len)
                .map(|i| {
                    let t = i as f64 - p0;
                    (0..k)
                        .map(|j| {
                            let f = fc + ((j as f64 + 0.5) / k as f64 - 0.5) / n;
                            crate::cis(2.0 * PI * f * t)
                        })
                        .sum::<C64>()
                        / k as f64
                })
                .collect()
        };
        let a = line(rows, p.0, n.0, fc.0);
        let b = line(cols, p.1, n.1, fc.1);
        let mut g = vec![C64::new(0.0, 0.0); rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                g[r * cols + c] = a[r] * b[c];
            }
        }
        g
    }

    /// -3 dB width (pixels, linear interpolation of the power), PSLR and ISLR (dB; main lobe
    /// within `n` pixels of the peak: its first nulls) of the cut `v` through the peak.
    fn figures(v: &[f64], n: f64) -> (f64, f64, f64) {
        let p: Vec<f64> = v.iter().map(|x| x * x).collect();
        let (i0, &top) = p
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        let cross = |dir: isize| -> f64 {
            let mut i = i0 as isize;
            while p[(i + dir) as usize] > 0.5 * top {
                i += dir;
            }
            let (a, b) = (p[i as usize], p[(i + dir) as usize]);
            (i - i0 as isize).abs() as f64 + (a - 0.5 * top) / (a - b)
        };
        let width = cross(-1) + cross(1);
        let (mut main, mut side, mut peak_side) = (0.0, 0.0, 0.0f64);
        for (i, &q) in p.iter().enumerate() {
            if ((i as f64) - i0 as f64).abs() < n {
                main += q;
            } else {
                side += q;
                peak_side = peak_side.max(q);
            }
        }
        let db = |x: f64| 10.0 * x.log10();
        (width, db(peak_side / top), db(side / main))
    }

    fn cuts(g: &[C64], rows: usize, cols: usize) -> (Vec<f64>, Vec<f64>) {
        let (i, _) = g
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
            .unwrap();
        let (r0, c0) = (i / cols, i % cols);
        let col = (0..rows).map(|r| g[r * cols + c0].norm()).collect();
        let row = (0..cols).map(|c| g[r0 * cols + c].norm()).collect();
        (col, row)
    }

    /// Theory: a uniform-spectrum point's cut has a -3 dB width of 0.886 cells, PSLR -13.3 dB and
    /// ISLR -9.7 dB; Hanning (the fixed w = 1/2 kernel) 1.44 cells and PSLR -31.5 dB; SVA keeps the
    /// uniform width and nulls the side lobes (ideally exactly). Off-grid point, non-integer cells
    /// (4.3 and 5.7 pixels) and carriers on both axes, so the interpolation and the demodulation
    /// are exercised.
    #[test]
    fn sva_keeps_the_uniform_main_lobe_and_nulls_the_side_lobes() {
        let (rows, cols) = (121, 139);
        let n = (4.3, 5.7);
        let g = point(rows, cols, (60.3, 68.6), n, (0.21, -0.13));
        let (uy, ux) = cuts(&g, rows, cols);
        let (wy, py, iy) = figures(&uy, n.0);
        let (wx, px, ix) = figures(&ux, n.1);
        // The theory's figures on the formed point (the test's own check of its input).
        // (The power's linear interpolation between pixels reads the width 1-2 % wide.)
        assert!(
            (wy / n.0 - 0.886).abs() < 0.02 && (wx / n.1 - 0.886).abs() < 0.02,
            "{wy} {wx}"
        );
        let uniform = (wy, wx);
        assert!(
            (py + 13.26).abs() < 0.2 && (px + 13.26).abs() < 0.2,
            "{py} {px}"
        );
        assert!(
            (iy + 9.7).abs() < 0.4 && (ix + 9.7).abs() < 0.4,
            "{iy} {ix}"
        );

        let hann = apodize(&g, rows, cols, n, |x, s| x + 0.5 * s);
        let (hy, hx) = cuts(&hann, rows, cols);
        // Hanning's first nulls lie two cells out.
        let (wy, py, _) = figures(&hy, 2.0 * n.0);
        let (wx, px, _) = figures(&hx, 2.0 * n.1);
        // Measured: 1.447 x 1.449 cells, PSLR -31.8 / -31.5 dB.
        assert!(
            (wy / n.0 - 1.44).abs() < 0.03 && (wx / n.1 - 1.44).abs() < 0.03,
            "{wy} {wx}"
        );
        assert!(py < -30.0 && px < -30.0, "{py} {px}");

        let s = sva(&g, rows, cols, n);
        let (sy, sx) = cuts(&s, rows, cols);
        let (wy, py, iy) = figures(&sy, n.0);
        let (wx, px, ix) = figures(&sx, n.1);
        // Measured: 0.901 x 0.897 cells (the formed point's), PSLR -39.3 / -34.9, ISLR -38.8 / -36.3 dB.
        assert!(
            (wy / uniform.0 - 1.0).abs() < 0.02 && (wx / uniform.1 - 1.0).abs() < 0.02,
            "{wy} {wx}"
        );
        assert!(
            py < -30.0 && px < -30.0 && iy < -25.0 && ix < -25.0,
            "{py} {px} {iy} {ix}"
        );
    }

    /// The naive reference: the fixed w = 1/2 kernel on the demodulated, interpolated neighbours
    /// is the Hanning-weighted spectrum synthesised directly, pixel for pixel.
    #[test]
    fn the_hanning_kernel_is_the_hanning_weighted_spectrum() {
        let (rows, cols, n, fc, p0) = (1, 97, 5.3, 0.17, 48.4);
        let g = point(rows, cols, (0.0, p0), (1.0, n), (0.0, fc));
        let hann = apodize(&g, rows, cols, (0.5, n), |x, s| x + 0.5 * s);
        let k = 400;
        let mut worst = 0.0f64;
        for (c, h) in hann.iter().enumerate() {
            let t = c as f64 - p0;
            let want = (0..k)
                .map(|j| {
                    let u = (j as f64 + 0.5) / k as f64 - 0.5;
                    crate::cis(2.0 * PI * (fc + u / n) * t) * (1.0 + (2.0 * PI * u).cos())
                })
                .sum::<C64>()
                / k as f64;
            // Within reach of the image's edge the neighbours are zero, not the point's tail.
            if c >= 8 && c + 8 < cols {
                worst = worst.max((h - want).norm());
            }
        }
        // Measured: 6.7e-4 of the unit peak.
        assert!(worst < 0.01, "{worst}");
    }

    #[test]
    fn components_follow_stankwitz() {
        // Main lobe (neighbours of the same sign): as formed.
        assert_eq!(sva_component(1.0, 0.3), 1.0);
        // w = 0.25 in range: nulled.
        assert_eq!(sva_component(-0.5, 2.0), 0.0);
        // w = 2 > 1/2: Hanning.
        assert_eq!(sva_component(1.0, -0.5), 0.75);
        assert_eq!(sva_component(0.4, 0.0), 0.4);
        assert!(sva_component(f64::NAN, 1.0).is_nan());
    }
}
