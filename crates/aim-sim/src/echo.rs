//! The scatterers' echoes of every chirp, shared by the renderer and the occluder (which filters
//! the echoes behind it): one function, so neither module imports the other.
use aim_dsp::geometry::Acquisition;

/// Adds every scatterer's echo of every chirp, each delayed exactly by its two-way path / c and
/// scaled by reflectivity / (R_tx R_rx); chirp n sweeps as the acquisition's waveform says.
/// Scatterers are (x, y, amplitude) in the z = 0 plane, the mic at the acquisition's offset.
pub(crate) fn render_echoes(
    out: &mut [f64],
    acq: &Acquisition,
    start_s: f64,
    positions: &[[f64; 3]],
    scat: &[[f64; 3]],
) {
    let mic = [acq.mic_offset_m[0], acq.mic_offset_m[1], 0.0];
    render_echoes_3d(out, acq, start_s, positions, mic, scat, None);
}

/// [`render_echoes`] in 3-D: the mic at speaker + `mic` (x, y, z) and scatterer i at height
/// `z[i]` (0 when `z` is None). The speaker of chirp n is `positions[n]`.
pub(crate) fn render_echoes_3d(
    out: &mut [f64],
    acq: &Acquisition,
    start_s: f64,
    positions: &[[f64; 3]],
    mic: [f64; 3],
    scat: &[[f64; 3]],
    z: Option<&[f64]>,
) {
    let fs = acq.sample_rate;
    let ch = acq.chirp;
    let dist = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    for (n, &p) in positions.iter().enumerate() {
        let t_emit = start_s + n as f64 * acq.period_s;
        let m = [p[0] + mic[0], p[1] + mic[1], p[2] + mic[2]];
        for (i, s) in scat.iter().enumerate() {
            let q = [s[0], s[1], z.map_or(0.0, |z| z[i])];
            let (rt, rr) = (dist(p, q), dist(m, q));
            let tau = (rt + rr) / acq.sound_speed;
            let amp = acq.sign(n) * s[2] / (rt * rr).max(1e-6);
            ch.add_delayed_as(acq.sweep(n), out, fs, t_emit + tau, amp);
        }
    }
}
