//! How much of the earlier chirps' room tail a channel estimate from neighbouring positions could
//! remove (issue 18, mitigation (b)): the room's response over the object's delays one period
//! later, P + [0, W), as the device moves 5 mm a chirp, and how alike it is from one chirp to the
//! next. Usage: cargo run --release -p aim-lab --bin room_tail_motion [-- seed=1 device=1.8,1.4,1.0]
//!
//! For each chirp position n the tail's in-band spectrum H_n(f) = sum_i a_i e^{-j 2 pi f tau_i(n)}
//! over the images arriving in P + [0, W) (aim's room model, every image exact, 10 to 22 kHz). A
//! model that predicts chirp n - 1's tail from another chirp's view of it removes at best the
//! part they share: the figures are the coherence of neighbouring views, |<H_n, H_n+d>| /
//! (|H_n| |H_n+d|), the energy left after subtracting the neighbour's view (2 (1 - rho) for
//! equal energies: above 1 means subtracting adds), and the energy left after subtracting the
//! aperture mean (the part static over the swipe).
use aim_dsp::geometry::Acquisition;
use aim_sim::room::{image_sets, resolve, RoomSpec};
use std::f64::consts::PI;

type C = (f64, f64);

fn main() {
    let mut seed = 1u64;
    let mut device = [1.8, 1.4, 1.0];
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("key=value");
        match k {
            "seed" => seed = v.parse().expect("a seed"),
            "device" => {
                let d: Vec<f64> = v.split(',').map(|x| x.parse().expect("a number")).collect();
                device = d.try_into().expect("three coordinates");
            }
            _ => panic!("unknown key {k}"),
        }
    }
    let acq = Acquisition::default();
    let (p, w) = (acq.period_s, 4e-3);
    let freqs: Vec<f64> = (0..241).map(|k| 10e3 + 50.0 * k as f64).collect();
    println!("| RT60 s | lag | coherence d=1 | d=2 | d=5 | left after the neighbour's view | left after the swipe's mean |");
    println!("|---|---|---|---|---|---|---|");
    for rt60 in [0.3, 0.5, 0.8] {
        let spec = RoomSpec {
            size_m: [4.0, 5.0, 2.7],
            device_m: device,
            rt60_s: Some(rt60),
            absorption: None,
            early_ms: None,
            length_s: Some(2.0 * p + w + 0.01),
            density_per_s: None,
        };
        let room = resolve(&spec, &acq).unwrap_or_else(|e| panic!("{e}"));
        let (early, late) = image_sets(&room, &acq, seed);
        for lag in [p, 2.0 * p] {
            let views: Vec<Vec<C>> = (0..acq.n_chirps)
                .map(|n| {
                    let src = [device[0] + acq.nominal_x(n), device[1], device[2]];
                    let mut h = vec![(0.0, 0.0); freqs.len()];
                    for im in early.iter().chain(&late) {
                        let path = im.path(src, src, room.size);
                        let tau = path / acq.sound_speed;
                        if tau < lag || tau >= lag + w {
                            continue;
                        }
                        let a = im.weight / path;
                        for (v, f) in h.iter_mut().zip(&freqs) {
                            let ph = -2.0 * PI * f * tau;
                            v.0 += a * ph.cos();
                            v.1 += a * ph.sin();
                        }
                    }
                    h
                })
                .collect();
            let dot = |a: &[C], b: &[C]| {
                a.iter().zip(b).fold((0.0, 0.0), |s, (x, y)| {
                    (s.0 + x.0 * y.0 + x.1 * y.1, s.1 + x.1 * y.0 - x.0 * y.1)
                })
            };
            let en = |a: &[C]| dot(a, a).0;
            let coh = |d: usize| {
                let (mut s, mut ea, mut eb) = ((0.0, 0.0), 0.0, 0.0);
                for n in 0..views.len() - d {
                    let c = dot(&views[n], &views[n + d]);
                    s = (s.0 + c.0, s.1 + c.1);
                    ea += en(&views[n]);
                    eb += en(&views[n + d]);
                }
                (s.0 * s.0 + s.1 * s.1).sqrt() / (ea * eb).sqrt()
            };
            let total: f64 = views.iter().map(|v| en(v)).sum();
            let nb: f64 = (1..views.len())
                .map(|n| {
                    let d: Vec<C> = views[n]
                        .iter()
                        .zip(&views[n - 1])
                        .map(|(a, b)| (a.0 - b.0, a.1 - b.1))
                        .collect();
                    en(&d)
                })
                .sum::<f64>()
                / (total - en(&views[0]));
            let mean: Vec<C> = (0..freqs.len())
                .map(|k| {
                    let s = views
                        .iter()
                        .fold((0.0, 0.0), |s, v| (s.0 + v[k].0, s.1 + v[k].1));
                    (s.0 / views.len() as f64, s.1 / views.len() as f64)
                })
                .collect();
            let left_mean: f64 = views
                .iter()
                .map(|v| {
                    let d: Vec<C> = v
                        .iter()
                        .zip(&mean)
                        .map(|(a, b)| (a.0 - b.0, a.1 - b.1))
                        .collect();
                    en(&d)
                })
                .sum::<f64>()
                / total;
            println!(
                "| {rt60} | {:.0} ms + [0, {:.0}) ms | {:.3} | {:.3} | {:.3} | {:.2} ({:+.1} dB) | {:.2} ({:+.1} dB) |",
                lag * 1e3,
                w * 1e3,
                coh(1),
                coh(2),
                coh(5),
                nb,
                10.0 * nb.log10(),
                left_mean,
                10.0 * left_mean.log10()
            );
        }
    }
}
