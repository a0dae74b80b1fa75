//! The motion error as the received signal carries it: each jittered chirp against the same
//! scene's chirp on the ideal trajectory, as one range per chirp.
//!
//! `motion::range_error` is the path change to one point (the scene centre). An extended scene
//! does not echo from its centre: a homogeneous surface echoes from its edges and corners, a rough
//! one from everywhere, and an along-track error changes each scatterer's path by a different
//! amount ((x_n - x_p) dx_n / R). The phase error of the *received signal*, which is what
//! autofocus sees and what one range correction per chirp can remove, is measured here directly:
//! r_n = argmax_r Re sum_k conj(ideal_n(k)) jittered_n(k) e^{+j K_R^k r}, K_R^k = 4 pi f_k / c
//! (the IF data carry e^{-j K_R R} for a longer path), both exact-dechirped on the nominal
//! positions, constant and linear trends removed as for `range_error`. For a point it is the path
//! change to that point.
use crate::{simulate, Scene, Simulated};
use aim_dsp::dechirp::{dechirp_with, DechirpMode};
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Window;
use aim_dsp::C64;
use core::f64::consts::PI;

/// Search half-width and grid step of the per-chirp fit, m (the paper's 2 mm sd is far inside).
const SPAN_M: f64 = 8e-3;
const STEP_M: f64 = 2e-5;

/// The received-signal range error per chirp, m (positive when the echo path was longer), for a
/// simulated `sim` of `scene`; the ideal trace is `scene` rendered again without motion effects.
pub fn received_range_error(scene: &Scene, sim: &Simulated) -> Result<Vec<f64>, String> {
    let mut ideal = scene.clone();
    ideal.motion = Default::default();
    let sim0 = simulate(&ideal)?;
    let acq = &sim.acq;
    let window = Window::default_for(acq.range_m);
    let pos = acq.nominal_positions();
    let start = acq.start_s.unwrap_or(0.2);
    let mut fft = Fft::new();
    let mut dc = |x: &[f64]| {
        dechirp_with(x, acq, start, &pos, &window, DechirpMode::Exact, &mut fft)
            .map(|m| m.spectra)
            .map_err(|e| e.to_string())
    };
    let (a, b) = (dc(&sim0.samples)?, dc(&sim.samples)?);
    let kr: Vec<f64> = (0..a.n_freq)
        .map(|k| 4.0 * PI * a.freq(k) / acq.sound_speed)
        .collect();
    let mut e: Vec<f64> = (0..a.n_chirps)
        .map(|n| best_shift(a.row(n), b.row(n), &kr))
        .collect();
    crate::motion::detrend(&mut e);
    Ok(e)
}

/// argmax_r Re sum_k conj(a_k) b_k e^{+j kr_k r} over +-SPAN_M: a grid, then a parabola through
/// the best three points. Zero when the rows hold no energy.
fn best_shift(a: &[C64], b: &[C64], kr: &[f64]) -> f64 {
    let cross: Vec<C64> = a.iter().zip(b).map(|(p, q)| p.conj() * q).collect();
    if cross.iter().all(|v| v.norm_sqr() == 0.0) {
        return 0.0;
    }
    let cost = |r: f64| {
        cross
            .iter()
            .zip(kr)
            .map(|(c, k)| (c * C64::from_polar(1.0, k * r)).re)
            .sum::<f64>()
    };
    let steps = (SPAN_M / STEP_M).round() as i64;
    let (mut best, mut arg) = (f64::MIN, 0.0);
    for i in -steps..=steps {
        let r = i as f64 * STEP_M;
        let c = cost(r);
        if c > best {
            (best, arg) = (c, r);
        }
    }
    let (cm, cp) = (cost(arg - STEP_M), cost(arg + STEP_M));
    let den = cm - 2.0 * best + cp;
    if den < 0.0 {
        arg + 0.5 * STEP_M * (cm - cp) / den
    } else {
        arg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::range_error;
    use crate::parse_scene;

    fn point_scene(jitter: &str) -> Scene {
        parse_scene(&format!(
            "seed = 3\n[output]\nformat = \"float32\"\n[[point]]\nx = 0.0\ny = 0.40\n{jitter}"
        ))
        .unwrap()
    }

    #[test]
    fn a_point_at_the_centre_gives_its_path_change() {
        let sc = point_scene("[motion.jitter]\nsd_m = [0.0, 0.002, 0.002]");
        let sim = simulate(&sc).unwrap();
        let got = received_range_error(&sc, &sim).unwrap();
        let want = range_error(&sim.positions, &sim.acq);
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let diff: Vec<f64> = got.iter().zip(&want).map(|(g, w)| g - w).collect();
        assert!(
            rms(&want) > 1e-3,
            "jitter too small to test: {}",
            rms(&want)
        );
        // 2 um is 0.006 rad at 16 kHz.
        assert!(rms(&diff) < 2e-6, "rms {} of {}", rms(&diff), rms(&want));
    }

    #[test]
    fn the_ideal_trajectory_gives_zero() {
        let sc = point_scene("");
        let sim = simulate(&sc).unwrap();
        let got = received_range_error(&sc, &sim).unwrap();
        assert!(got.iter().all(|v| v.abs() < 1e-9), "{got:?}");
    }
}
