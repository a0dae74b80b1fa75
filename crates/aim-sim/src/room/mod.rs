//! A reverberant room (`[room]`, issue 18): the shoebox room's echoes of every chirp at the
//! microphone, only when a scene asks for it. Model and limits: docs/room.md.
//!
//! The early part is the image-source model, exact: every speaker image whose path is under
//! `early_ms` adds the chirp delayed by path / c (analytic chirp) at amplitude
//! A1 beta^k / path (A1 the speaker's amplitude at 1 m, k its reflections, beta = sqrt(1 - alpha)).
//! The later part is the same model thinned: images arrive at 4 pi c^3 t^2 / V per second, far more
//! than a band of 12 kHz resolves, so beyond `early_ms` each is kept with probability
//! q(t) = min(1, density / rate(t)) and weighted 1 / sqrt(q) (the energy decay is kept exactly in
//! expectation). Each kept image is a fixed point in space, so the tail changes with the device's
//! position as a real room's does. The late part is rasterised per chirp with a windowed sinc and
//! convolved with the sampled chirp by FFT.
pub mod images;

use aim_dsp::fft::Fft;
use aim_dsp::geometry::Acquisition;
use aim_dsp::C64;
use images::{enumerate, Image};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use serde::Deserialize;
use std::f64::consts::PI;

/// Sabine's constant 24 ln 10 (RT60 = 24 ln10 V / (c A)).
pub const SABINE: f64 = 55.262_042_231_857_1;
/// Default duration of the exact early part, ms.
pub const EARLY_MS: f64 = 20.0;
/// Default number of late image arrivals kept per second.
pub const DENSITY_PER_S: f64 = 40_000.0;
/// Longest response rendered, s.
pub const MAX_LENGTH_S: f64 = 2.0;
/// Late images are displaced by up to this along each axis, m (several wavelengths: their phases
/// become independent, as a diffuse field's).
pub const SCATTER_M: f64 = 0.1;
/// Half-width of the windowed sinc that rasterises the late arrivals, samples.
const SINC_HALF: i64 = 12;

/// The `[room]` table of a scene.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RoomSpec {
    /// Room size (x along the swipe, y towards the object, z up), m.
    pub size_m: [f64; 3],
    /// The aperture centre (the speaker at the middle of the swipe) in room coordinates, m.
    pub device_m: [f64; 3],
    /// Reverberation time, s: the walls' absorption follows by Eyring's formula, so the simulated
    /// room decays 60 dB in this time. Give this or `absorption`.
    pub rt60_s: Option<f64>,
    /// Energy absorption coefficient of every wall, (0, 1].
    pub absorption: Option<f64>,
    /// Exact image-source part, ms (default 20).
    pub early_ms: Option<f64>,
    /// Length of the response, s (default the Eyring reverberation time, at most 2 s).
    pub length_s: Option<f64>,
    /// Late arrivals kept per second (default 40000).
    pub density_per_s: Option<f64>,
}

/// A room with every default resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Room {
    /// Size, m.
    pub size: [f64; 3],
    /// Aperture centre, m.
    pub device: [f64; 3],
    /// Energy absorption of the walls.
    pub alpha: f64,
    /// End of the exact part, s.
    pub early_s: f64,
    /// Length of the response, s.
    pub length_s: f64,
    /// Late arrivals kept per second.
    pub density: f64,
}

impl Room {
    /// Volume, m^3.
    pub fn volume(&self) -> f64 {
        self.size.iter().product()
    }
    /// Wall area, m^2.
    pub fn surface(&self) -> f64 {
        let [a, b, c] = self.size;
        2.0 * (a * b + b * c + a * c)
    }
    /// Eyring's reverberation time at sound speed c, s.
    pub fn rt60_eyring(&self, c: f64) -> f64 {
        SABINE * self.volume() / (-c * self.surface() * (1.0 - self.alpha).ln())
    }
    /// Sabine's reverberation time at sound speed c, s.
    pub fn rt60_sabine(&self, c: f64) -> f64 {
        SABINE * self.volume() / (c * self.surface() * self.alpha)
    }
    /// Mean arrival rate of images at time t, per second.
    pub fn arrival_rate(&self, t: f64, c: f64) -> f64 {
        4.0 * PI * c.powi(3) * t * t / self.volume()
    }
}

/// Eyring's absorption for a reverberation time: alpha = 1 - exp(-24 ln10 V / (c S T)).
pub fn eyring_absorption(size: [f64; 3], rt60: f64, c: f64) -> f64 {
    let [a, b, h] = size;
    let (v, s) = (a * b * h, 2.0 * (a * b + b * h + a * h));
    1.0 - (-SABINE * v / (c * s * rt60)).exp()
}

/// Checks the table against the acquisition (the whole swipe inside the room); resolves defaults.
pub fn resolve(spec: &RoomSpec, acq: &Acquisition) -> Result<Room, String> {
    let c = acq.sound_speed;
    if !spec.size_m.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err("[room] size_m must be three positive lengths".into());
    }
    let half = 0.5 * acq.aperture_m + 0.05;
    let d = spec.device_m;
    let inside = d
        .iter()
        .zip(&spec.size_m)
        .all(|(p, l)| p.is_finite() && *p > 0.0 && p < l)
        && d[0] - half > 0.0
        && d[0] + half < spec.size_m[0]
        && d[1] + acq.range_m < spec.size_m[1];
    if !inside {
        return Err(
            "[room] device_m must put the swipe (aperture + 5 cm) and the object inside the room"
                .into(),
        );
    }
    let alpha = match (spec.rt60_s, spec.absorption) {
        (Some(t), None) if t.is_finite() && t > 0.0 => eyring_absorption(spec.size_m, t, c),
        (None, Some(a)) if a.is_finite() && a > 0.0 && a <= 1.0 => a,
        _ => return Err("[room] needs exactly one of rt60_s > 0 or absorption in (0, 1]".into()),
    };
    let early_s = spec.early_ms.unwrap_or(EARLY_MS) * 1e-3;
    let density = spec.density_per_s.unwrap_or(DENSITY_PER_S);
    let mut room = Room {
        size: spec.size_m,
        device: d,
        alpha,
        early_s,
        length_s: 0.0,
        density,
    };
    room.length_s = spec
        .length_s
        .unwrap_or_else(|| room.rt60_eyring(c).min(MAX_LENGTH_S));
    let valid = early_s.is_finite()
        && early_s >= 0.0
        && density.is_finite()
        && density >= 100.0
        && room.length_s.is_finite()
        && room.length_s > early_s
        && room.length_s <= 10.0;
    if !valid {
        return Err(
            "[room] needs early_ms >= 0, length_s in (early_ms, 10 s] and density_per_s >= 100"
                .into(),
        );
    }
    Ok(room)
}

/// The room's image sets, chosen once at the aperture centre, each image's `weight` its amplitude
/// factor over 1 / path: the early images (every one, beta^k: specular) and the late images,
/// thinned (seeded), displaced by up to [`SCATTER_M`] and diffuse: weight (1 - alpha)^(c t / 2 mfp) / sqrt(q), the reflections a
/// path of length c t meets on average (mfp = 4 V / S), so the tail decays at Eyring's rate.
pub fn image_sets(room: &Room, acq: &Acquisition, seed: u64) -> (Vec<Image>, Vec<Image>) {
    let c = acq.sound_speed;
    let src = room.device;
    let mic = add2(src, acq.mic_offset_m);
    let mfp = 4.0 * room.volume() / room.surface();
    let mut rng = SmallRng::seed_from_u64(seed ^ 0x726f_6f6d);
    let (mut early, mut late) = (Vec::new(), Vec::new());
    for mut im in enumerate(src, mic, room.size, room.length_s * c) {
        let t = im.path(src, mic, room.size) / c;
        if t < room.early_s {
            im.weight = beta_pow(room.alpha, im.order);
            early.push(im);
            continue;
        }
        let q = (room.density / room.arrival_rate(t, c)).min(1.0);
        if q >= 1.0 || rng.gen::<f64>() < q {
            im.weight = (1.0 - room.alpha).powf(0.5 * c * t / mfp) / q.sqrt();
            im.offset = core::array::from_fn(|_| SCATTER_M * (2.0 * rng.gen::<f64>() - 1.0));
            late.push(im);
        }
    }
    (early, late)
}

/// Expected energy of the late response per second at time t (sum of squared arrivals), for the
/// speaker amplitude `a1` at 1 m: 4 pi c a1^2 / V (1 - alpha)^(c t / mfp).
pub fn tail_energy_rate(room: &Room, c: f64, a1: f64, t: f64) -> f64 {
    let mfp = 4.0 * room.volume() / room.surface();
    4.0 * PI * c * a1 * a1 / room.volume() * (1.0 - room.alpha).powf(c * t / mfp)
}

fn add2(p: [f64; 3], off: [f64; 2]) -> [f64; 3] {
    [p[0] + off[0], p[1] + off[1], p[2]]
}

/// Reflection amplitude factor beta^k for k reflections.
fn beta_pow(alpha: f64, k: u32) -> f64 {
    (1.0 - alpha).sqrt().powi(k as i32)
}

/// Adds the room's echoes of every chirp to `out`: speaker at `room.device + positions[n]`, chirp
/// n emitted at start_s + n period, speaker amplitude `a1` at 1 m.
pub fn render(
    room: &Room,
    acq: &Acquisition,
    start_s: f64,
    positions: &[[f64; 3]],
    a1: f64,
    seed: u64,
    out: &mut [f64],
) {
    let (fs, c) = (acq.sample_rate, acq.sound_speed);
    let (early, late) = image_sets(room, acq, seed);
    let lh = ((room.length_s - room.early_s) * fs).ceil() as usize + 2 * SINC_HALF as usize + 2;
    let nfft = (lh + acq.chirp.len_samples(fs)).next_power_of_two();
    let mut fft = Fft::new();
    // One spectrum per sweep of the schedule; chirp n is convolved with its own.
    let sweeps = acq.waveform.sweeps();
    let spectra: Vec<Vec<C64>> = sweeps
        .iter()
        .map(|&sw| {
            let mut cf: Vec<C64> = acq
                .chirp
                .samples_as(sw, fs)
                .iter()
                .map(|&v| C64::new(v, 0.0))
                .collect();
            cf.resize(nfft, C64::new(0.0, 0.0));
            fft.forward(&mut cf);
            cf
        })
        .collect();
    let mut h = vec![C64::new(0.0, 0.0); nfft];
    for (n, p) in positions.iter().enumerate() {
        let src = [
            room.device[0] + p[0],
            room.device[1] + p[1],
            room.device[2] + p[2],
        ];
        let mic = add2(src, acq.mic_offset_m);
        let t_emit = start_s + n as f64 * acq.period_s;
        for im in &early {
            let path = im.path(src, mic, room.size);
            let a = acq.sign(n) * a1 * im.weight / path;
            acq.chirp
                .add_delayed_as(acq.sweep(n), out, fs, t_emit + path / c, a);
        }
        if late.is_empty() {
            continue;
        }
        // Late part: h on the grid i_base + j, band-limited impulses, then h * chirp by FFT.
        let i_base = ((t_emit + room.early_s) * fs).floor() as i64 - SINC_HALF - 1;
        h.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
        for im in &late {
            let path = im.path(src, mic, room.size);
            let a = a1 * im.weight / path;
            let u = (t_emit + path / c) * fs - i_base as f64;
            add_sinc(&mut h[..lh], u, a);
        }
        fft.forward(&mut h);
        let cf = &spectra[acq.waveform.sweep_index(n)];
        for (v, w) in h.iter_mut().zip(cf) {
            *v *= w;
        }
        fft.inverse(&mut h);
        let norm = acq.sign(n) / nfft as f64;
        for (j, v) in h.iter().enumerate() {
            let i = i_base + j as i64;
            if i >= 0 && (i as usize) < out.len() {
                out[i as usize] += v.re * norm;
            }
        }
    }
}

/// Adds a band-limited impulse of amplitude `a` at fractional position `u` (Hann-windowed sinc).
fn add_sinc(h: &mut [C64], u: f64, a: f64) {
    let k0 = u.floor() as i64;
    for k in (k0 - SINC_HALF + 1)..=(k0 + SINC_HALF) {
        if k < 0 || k as usize >= h.len() {
            continue;
        }
        let x = k as f64 - u;
        let s = if x.abs() < 1e-12 {
            1.0
        } else {
            (PI * x).sin() / (PI * x)
        };
        let w = 0.5 * (1.0 + (PI * x / SINC_HALF as f64).cos());
        h[k as usize].re += a * s * w;
    }
}

/// The room's impulse response from the speaker at the aperture centre to its mic (no direct
/// path), sampled at `fs` over `room.length_s`, speaker amplitude `a1` at 1 m: every image as a
/// band-limited impulse (for comparison with other room models, `scripts/room/check_pra.py`).
pub fn impulse_response(room: &Room, acq: &Acquisition, a1: f64, seed: u64) -> Vec<f64> {
    let (fs, c) = (acq.sample_rate, acq.sound_speed);
    let (early, late) = image_sets(room, acq, seed);
    let src = room.device;
    let mic = add2(src, acq.mic_offset_m);
    let n = (room.length_s * fs).ceil() as usize + SINC_HALF as usize;
    let mut h = vec![C64::new(0.0, 0.0); n];
    for im in early.iter().chain(&late) {
        let path = im.path(src, mic, room.size);
        let a = a1 * im.weight / path;
        add_sinc(&mut h, path / c * fs, a);
    }
    h.into_iter().map(|v| v.re).collect()
}

/// The early arrivals at the aperture centre, sorted: (delay s, amplitude, reflections).
pub fn early_arrivals(room: &Room, acq: &Acquisition, a1: f64) -> Vec<(f64, f64, u32)> {
    let c = acq.sound_speed;
    let src = room.device;
    let mic = add2(src, acq.mic_offset_m);
    let mut v: Vec<(f64, f64, u32)> = enumerate(src, mic, room.size, room.early_s * c)
        .into_iter()
        .map(|im| {
            let p = im.path(src, mic, room.size);
            (p / c, a1 * beta_pow(room.alpha, im.order) / p, im.order)
        })
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// Schroeder's backward integral of h^2 in dB (0 at the start).
pub fn schroeder_db(h: &[f64]) -> Vec<f64> {
    let mut acc = 0.0;
    let mut e: Vec<f64> = h
        .iter()
        .rev()
        .map(|v| {
            acc += v * v;
            acc
        })
        .collect();
    e.reverse();
    let e0 = e.first().copied().unwrap_or(0.0).max(f64::MIN_POSITIVE);
    e.iter()
        .map(|v| 10.0 * (v.max(f64::MIN_POSITIVE) / e0).log10())
        .collect()
}

/// The reverberation time from a Schroeder curve (dB per sample at `fs`): a least-squares line
/// through the curve between `hi_db` and `lo_db` (e.g. -5 and -25, T20), extrapolated to 60 dB.
pub fn rt60_from_edc(edc: &[f64], fs: f64, hi_db: f64, lo_db: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = edc
        .iter()
        .enumerate()
        .filter(|(_, &d)| d <= hi_db && d >= lo_db)
        .map(|(i, &d)| (i as f64 / fs, d))
        .collect();
    if pts.len() < 10 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    (slope < 0.0).then(|| -60.0 / slope)
}

#[cfg(test)]
mod tests;
