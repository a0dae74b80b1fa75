//! The room model against theory: image delays = path / c exactly, the thinned tail's energy, and
//! the decay against Eyring's formula.
use super::*;

fn acq() -> Acquisition {
    Acquisition {
        start_s: Some(0.2),
        ..Acquisition::default()
    }
}

fn spec(rt60: f64) -> RoomSpec {
    RoomSpec {
        size_m: [4.0, 5.0, 2.7],
        device_m: [2.0, 1.5, 1.2],
        rt60_s: Some(rt60),
        absorption: None,
        early_ms: None,
        length_s: None,
        density_per_s: None,
    }
}

#[test]
fn early_reflections_arrive_at_the_mirror_distances_over_c() {
    let a = acq();
    let c = a.sound_speed;
    // Up to 3.5 m of path only the floor (2.4 m), the ceiling (3.0 m) and the near wall behind the
    // device (3.0 m) reflect; the next arrival is the floor-and-back-wall path, 3.84 m.
    let mut s = spec(0.5);
    s.early_ms = Some(3.5 / c * 1e3);
    s.length_s = Some(3.6 / c);
    let room = resolve(&s, &a).unwrap();
    let pos = [[0.0, 0.0, 0.0]];
    let mut got = vec![0.0; 20_000];
    render(&room, &a, 0.1, &pos, 2.0, 1, &mut got);
    let beta = (1.0 - room.alpha).sqrt();
    let mut want = vec![0.0; 20_000];
    for path in [2.0 * 1.2, 2.0 * (2.7 - 1.2), 2.0 * 1.5] {
        a.chirp
            .add_delayed(&mut want, a.sample_rate, 0.1 + path / c, 2.0 * beta / path);
    }
    let err = got
        .iter()
        .zip(&want)
        .map(|(g, w)| (g - w).abs())
        .fold(0.0, f64::max);
    let peak = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak > 0.1 && err < 1e-12 * peak, "err {err} peak {peak}");
}

#[test]
fn eyring_inversion_round_trips_and_sabine_is_longer() {
    let a = acq();
    let room = resolve(&spec(0.5), &a).unwrap();
    assert!((room.rt60_eyring(a.sound_speed) - 0.5).abs() < 1e-12);
    assert!(room.rt60_sabine(a.sound_speed) > 0.5);
}

/// h band-passed to the chirp's band (FFT mask): the positive impulses of a rigid-walled model
/// carry a low-frequency excess that grows with the arrival density, outside any band we image.
fn in_band(h: &[f64], a: &Acquisition) -> Vec<f64> {
    let n = h.len().next_power_of_two() * 2;
    let mut b: Vec<C64> = h.iter().map(|&v| C64::new(v, 0.0)).collect();
    b.resize(n, C64::new(0.0, 0.0));
    let mut fft = Fft::new();
    fft.forward(&mut b);
    for (k, v) in b.iter_mut().enumerate() {
        let f = aim_dsp::fft::signed_bin(k, n).abs() * a.sample_rate / n as f64;
        if f < a.chirp.f0 || f > a.chirp.f1 {
            *v = C64::new(0.0, 0.0);
        }
    }
    fft.inverse(&mut b);
    b.iter().take(h.len()).map(|v| v.re / n as f64).collect()
}

/// Energy of h over [t0, t1) s.
fn energy(h: &[f64], fs: f64, t0: f64, t1: f64) -> f64 {
    h[(t0 * fs) as usize..(t1 * fs) as usize]
        .iter()
        .map(|v| v * v)
        .sum()
}

#[test]
fn the_tails_energy_is_the_diffuse_fields() {
    // Theory: arrivals at 4 pi c^3 t^2 / V per second, each (a1 / ct)^2 (1 - alpha)^(ct / mfp):
    // 4 pi c a1^2 / V (1 - alpha)^(ct / mfp) per second (a band-limited impulse has unit energy).
    let a = acq();
    let fs = a.sample_rate;
    let s = spec(0.3);
    let room = resolve(&s, &a).unwrap();
    for seed in 1..=4 {
        let h = in_band(&impulse_response(&room, &a, 1.0, seed), &a);
        let band = (a.chirp.f1 - a.chirp.f0) / (0.5 * fs);
        for (t0, t1) in [(0.05, 0.1), (0.1, 0.2), (0.2, 0.3)] {
            let want: f64 = (0..100)
                .map(|i| {
                    let t = t0 + (t1 - t0) * (i as f64 + 0.5) / 100.0;
                    band * tail_energy_rate(&room, a.sound_speed, 1.0, t) * (t1 - t0) / 100.0
                })
                .sum();
            // A random signal's energy over T seconds and B Hz spreads by 1 / sqrt(T B): the decay
            // (20 dB per 0.1 s at 0.3 s) leaves an effective T of about 20 ms, so 1 / sqrt(240),
            // 6.5 %; 3 sigma.
            let r = energy(&h, fs, t0, t1) / want;
            assert!((r - 1.0).abs() < 0.2, "seed {seed} [{t0}, {t1}]: ratio {r}");
        }
    }
}

#[test]
fn the_tail_decays_at_eyrings_rate() {
    let a = acq();
    let fs = a.sample_rate;
    for (rt, seed) in [(0.3, 1), (0.5, 2), (0.8, 3)] {
        let room = resolve(&spec(rt), &a).unwrap();
        let h = in_band(&impulse_response(&room, &a, 1.0, seed), &a);
        // T20 over the Schroeder curve of the response cut at 1.5 T (the integral's truncation
        // bends the curve only near its end).
        let edc = schroeder_db(&h);
        let t = rt60_from_edc(&edc, fs, -5.0, -25.0).unwrap();
        assert!((t / rt - 1.0).abs() < TOL, "RT60 {rt}: T20 {t}");
    }
}

/// The diffuse tail decays at Eyring's rate by construction; the early specular part (20 ms) and the
/// Schroeder fit over a random tail bend the estimate by a few per cent; 10 %.
const TOL: f64 = 0.10;

#[test]
fn bad_rooms_are_errors() {
    let a = acq();
    let mut s = spec(0.5);
    s.device_m = [0.05, 1.5, 1.2];
    assert!(resolve(&s, &a).unwrap_err().contains("device_m"));
    let mut s = spec(0.5);
    s.absorption = Some(0.3);
    assert!(resolve(&s, &a).unwrap_err().contains("exactly one"));
    let mut s = spec(-1.0);
    s.rt60_s = Some(-1.0);
    assert!(resolve(&s, &a).is_err());
    let mut s = spec(0.5);
    s.size_m = [4.0, f64::NAN, 2.7];
    assert!(resolve(&s, &a).is_err());
    let mut s = spec(0.5);
    s.length_s = Some(0.001);
    assert!(resolve(&s, &a).is_err());
}

/// A short train in a room, a second recorded after it.
fn room_trace(rt60: f64, seed: u64) -> crate::Simulated {
    let text = format!(
        "seed = {seed}\n[acquisition]\nn_chirps = 10\ntail_s = 1.0\n[[point]]\nx = 0.0\ny = 0.4\n\
         [interference.direct]\nlevel_db = 90.0\ndistance_m = 0.005\n\
         [room]\nsize_m = [4.0, 5.0, 2.7]\ndevice_m = [1.8, 1.4, 1.0]\nrt60_s = {rt60}\n"
    );
    crate::simulate(&crate::parse_scene(&text).unwrap()).unwrap()
}

#[test]
fn the_recordings_decay_gives_the_rooms_reverberation_time() {
    use aim_dsp::cancel::tails::measure;
    use aim_dsp::geometry::Window;
    let mut fft = Fft::new();
    for (rt, seed) in [(0.3, 1), (0.5, 2), (0.8, 3)] {
        let sim = room_trace(rt, seed);
        let w = Window::default_for(sim.acq.range_m);
        let est = measure(
            &sim.samples,
            &sim.acq,
            sim.acq.start_s.unwrap(),
            &w,
            &mut fft,
        )
        .unwrap();
        let t = est.rt60_s.unwrap();
        // The diffuse tail's randomness and its early specular start bend a fit over 30 dB by a
        // few per cent (the model test above holds it to 10 %); 15 % here, 16-bit quantised.
        assert!((t / rt - 1.0).abs() < 0.15, "RT60 {rt}: estimated {t}");
        // One period later the tail is still there, and weaker in a drier room.
        assert!(est.tail_db.unwrap() < 0.0, "{est:?}");
    }
}
