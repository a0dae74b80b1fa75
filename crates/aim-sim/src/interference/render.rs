//! Rendering helpers of the interference effects: the band-limited direct path, mirror paths of
//! specular planes, scatterers of a board, Gaussian draws.
use aim_dsp::cancel::align::resample;
use aim_dsp::chirp::Sweep;
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Acquisition;
use rand::rngs::SmallRng;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// One standard normal draw.
pub fn gauss(rng: &mut SmallRng) -> f64 {
    StandardNormal.sample(rng)
}

/// Adds `amp` times the chirp (as `sweep`) arriving at true time `t_arr` to `out`, whose sample i is taken at
/// true time i / (fs rho); band-limited (exact DFT interpolation of the chirp sampled at fs).
pub fn direct_chirp(
    out: &mut [f64],
    acq: &Acquisition,
    sweep: Sweep,
    t_arr: f64,
    rho: f64,
    amp: f64,
) {
    let fs = acq.sample_rate;
    let g = 64usize;
    let lc = acq.chirp.len_samples(fs);
    let mut base = vec![0.0; lc + 2 * g];
    acq.chirp
        .add_delayed_as(sweep, &mut base, fs, g as f64 / fs, 1.0);
    // Output sample i sits at base position (i / rho - t_arr fs) + g.
    let i0 = ((t_arr * fs - g as f64 / 2.0) * rho).floor().max(0.0) as usize;
    let len = ((lc + g) as f64 * rho) as usize;
    if i0 >= out.len() {
        return;
    }
    let u0 = i0 as f64 / rho - t_arr * fs + g as f64;
    let mut fft = Fft::new();
    let y = resample(&base, u0, 1.0 / rho, len, acq, &mut fft);
    for (o, v) in out[i0..].iter_mut().zip(&y) {
        *o += amp * v;
    }
}

/// Speaker-to-plane-to-mic path length for a plane with normal `axis` at `d` from the aperture
/// centre (mirror-image source), speaker at `p`, mic at p + off.
pub fn specular_path(axis: &str, d: f64, p: [f64; 3], off: [f64; 2]) -> f64 {
    let mic = [p[0] + off[0], p[1] + off[1], p[2]];
    let img = match axis {
        "x" => [2.0 * d - p[0], p[1], p[2]],
        "y" => [p[0], 2.0 * d - p[1], p[2]],
        _ => [p[0], p[1], -2.0 * d - p[2]],
    };
    ((img[0] - mic[0]).powi(2) + (img[1] - mic[1]).powi(2) + (img[2] - mic[2]).powi(2)).sqrt()
}

/// Scatterers of a board from (x0, y0) to (x1, y1): random positions along it (seeded),
/// `density_per_cm` of them per cm, each of reflectivity `refl`.
pub fn board_points(
    [x0, y0, x1, y1]: [f64; 4],
    density_per_cm: f64,
    refl: f64,
    rng: &mut SmallRng,
) -> Vec<[f64; 3]> {
    let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
    let n = ((len * 100.0 * density_per_cm).round() as usize).max(1);
    (0..n)
        .map(|_| {
            let u: f64 = rng.gen();
            [x0 + u * (x1 - x0), y0 + u * (y1 - y0), refl]
        })
        .collect()
}
