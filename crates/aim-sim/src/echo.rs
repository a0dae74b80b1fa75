//! The scatterers' echoes of every chirp, shared by the renderer and the occluder (which filters
//! the echoes behind it): one function, so neither module imports the other.
use aim_dsp::geometry::Acquisition;

/// Adds every scatterer's echo of every chirp, each delayed exactly by its two-way path / c and
/// scaled by reflectivity / (R_tx R_rx); chirp n sweeps as the acquisition's waveform says.
pub(crate) fn render_echoes(
    out: &mut [f64],
    acq: &Acquisition,
    start_s: f64,
    positions: &[[f64; 3]],
    scat: &[[f64; 3]],
) {
    let fs = acq.sample_rate;
    let ch = acq.chirp;
    let dist = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    for (n, &p) in positions.iter().enumerate() {
        let t_emit = start_s + n as f64 * acq.period_s;
        let mic = [p[0] + acq.mic_offset_m[0], p[1] + acq.mic_offset_m[1], p[2]];
        for s in scat {
            let q = [s[0], s[1], 0.0];
            let (rt, rr) = (dist(p, q), dist(mic, q));
            let tau = (rt + rr) / acq.sound_speed;
            let amp = acq.sign(n) * s[2] / (rt * rr).max(1e-6);
            ch.add_delayed_as(acq.sweep(n), out, fs, t_emit + tau, amp);
        }
    }
}
