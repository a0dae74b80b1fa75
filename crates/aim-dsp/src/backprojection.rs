//! Time-domain back-projection: for every pixel and chirp, the range-compressed echo at that pixel's
//! two-way delay, summed coherently. Slow but exact, and it takes any per-chirp positions (autofocus
//! output, a laptop's speaker away from its mic), so it is the reference RMA is tested against.
use crate::dechirp::two_way;
use crate::fft::Fft;
use crate::geometry::Window;
use crate::image::ComplexImage;
use crate::interp::linear_c;
use crate::spectra::RangeSpectra;
use crate::{m, DspError, C64};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::PI;

/// How echoes are read at a pixel's delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BpMode {
    /// Sum over every frequency: exact band-limited evaluation, O(pixels x chirps x freqs).
    Exact,
    /// Range-compress by an FFT oversampled this many times, then interpolate linearly (fast).
    Oversampled(usize),
}

/// Back-projects `s` (phase -2 pi f R / c) onto `window`; `positions[n]` is the speaker of chirp n,
/// the mic sits at speaker + `mic_offset`.
pub fn backproject(
    s: &RangeSpectra,
    positions: &[[f64; 2]],
    mic_offset: [f64; 2],
    sound_speed: f64,
    window: &Window,
    mode: BpMode,
    fft: &mut Fft,
) -> Result<ComplexImage, DspError> {
    window.validate()?;
    if positions.len() != s.n_chirps || s.n_freq == 0 {
        return Err(DspError::InvalidParameter(
            "one position per chirp is needed".into(),
        ));
    }
    let (rows, cols) = (window.rows, window.cols);
    let mut data = vec![C64::new(0.0, 0.0); rows * cols];
    let kc = s.n_freq / 2;
    let fc = s.freq(kc);
    let mut g: Vec<C64> = Vec::new();
    let mut n_fft = 0usize;
    for (n, &p) in positions.iter().enumerate() {
        let row = s.row(n);
        if let BpMode::Oversampled(up) = mode {
            n_fft = (s.n_freq * up.max(2)).next_power_of_two();
            g.clear();
            g.resize(n_fft, C64::new(0.0, 0.0));
            for (k, &v) in row.iter().enumerate() {
                let b = (k as i64 - kc as i64).rem_euclid(n_fft as i64) as usize;
                g[b] = v;
            }
            fft.inverse(&mut g);
        }
        let dtau = 1.0 / (n_fft.max(1) as f64 * s.df);
        for r in 0..rows {
            for c in 0..cols {
                let path = two_way(p, mic_offset, [window.x(c), window.y(r)]);
                let tau = path / sound_speed;
                let v = match mode {
                    BpMode::Exact => {
                        let w =
                            C64::new(m::cos(2.0 * PI * s.df * tau), m::sin(2.0 * PI * s.df * tau));
                        let mut acc = C64::new(0.0, 0.0);
                        for &x in row.iter().rev() {
                            acc = acc * w + x;
                        }
                        let ph = 2.0 * PI * s.f_start * tau;
                        acc * C64::new(m::cos(ph), m::sin(ph))
                    }
                    BpMode::Oversampled(_) => {
                        let base = linear_c(&g, 0.0, dtau, tau);
                        let ph = 2.0 * PI * fc * tau;
                        base * C64::new(m::cos(ph), m::sin(ph))
                    }
                };
                data[r * cols + c] += v;
            }
        }
    }
    Ok(ComplexImage {
        window: *window,
        data,
    })
}
