//! The `updown` and `coded` schedules end to end: the same image as `up` in free field, and the
//! previous chirp's tail spread by the mismatched sweep as the theory says.
use super::*;
use crate::dechirp::{dechirp, two_way};
use crate::fft::Fft;
use crate::geometry::{Acquisition, Window};
use crate::pipeline::{run, Config};
use crate::C64;

/// A point at `q` (and a direct path `direct` times its echo, 5 mm away, when given) for every
/// chirp of `acq`, each with its own sweep.
fn point_trace(acq: &Acquisition, q: [f64; 2], start: f64, direct: Option<f64>) -> Vec<f64> {
    let fs = acq.sample_rate;
    let total = start + acq.n_chirps as f64 * acq.period_s + 0.1;
    let mut rec = vec![0.0; (total * fs) as usize];
    for n in 0..acq.n_chirps {
        let t = start + n as f64 * acq.period_s;
        let p = [acq.nominal_x(n), 0.0];
        let tau = two_way(p, acq.mic_offset_m, q) / acq.sound_speed;
        let a = acq.sign(n) * 1e-3;
        acq.chirp
            .add_delayed_as(acq.sweep(n), &mut rec, fs, t + tau, a);
        if let Some(d) = direct {
            let dd = 0.005 / acq.sound_speed;
            acq.chirp
                .add_delayed_as(acq.sweep(n), &mut rec, fs, t + dd, a * d);
        }
    }
    rec
}

fn image_of(acq: &Acquisition, rec: &[f64]) -> crate::image::Image {
    run(rec, &Config::new(acq.clone())).unwrap().image
}

#[test]
fn a_points_updown_and_coded_images_equal_its_up_image() {
    let q = [0.031, 0.412];
    for other in [Waveform::UpDown, Waveform::Coded] {
        points_image_equals_its_up_image(q, other);
    }
}

fn points_image_equals_its_up_image(q: [f64; 2], other: Waveform) {
    for (start, direct) in [(Some(0.2), None), (None, Some(1000.0))] {
        let mut img = Vec::new();
        for w in [Waveform::Up, other] {
            let acq = Acquisition {
                waveform: w,
                start_s: start,
                ..Acquisition::default()
            };
            let rec = point_trace(&acq, q, 0.2 + 0.3 / 48_000.0, direct);
            img.push(image_of(&acq, &rec));
        }
        let c = crate::metrics::correlation(&img[0].data, &img[1].data);
        assert!(c >= 0.99, "start {start:?}: correlation {c}");
        let at = |i: &crate::image::Image| {
            let (r, c) = i.argmax();
            [i.window.x(c), i.window.y(r)]
        };
        let (a, b) = (at(&img[0]), at(&img[1]));
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!(d <= 1e-3, "start {start:?}: peaks {a:?} and {b:?}");
    }
}

/// Peak over range of |DFT| of IF row `n`.
fn row_peak(acq: &Acquisition, rec: &[f64], n: usize) -> f64 {
    let mut fft = Fft::new();
    let w = Window::default_for(acq.range_m);
    let ifm = dechirp(rec, acq, 0.2, &acq.nominal_positions(), &w, &mut fft).unwrap();
    let s = &ifm.spectra;
    let mut row: Vec<C64> = s.data[n * s.n_freq..(n + 1) * s.n_freq].to_vec();
    row.resize(4 * s.n_freq.next_power_of_two(), C64::new(0.0, 0.0));
    fft.forward(&mut row);
    row.iter().fold(0.0f64, |a, v| a.max(v.norm()))
}

/// An echo of chirp n - 1 arriving one period late (a room's tail at P + tau) against an echo of
/// chirp n at tau: with `up` the same peak (the range ambiguity); with `updown` the mismatched
/// sweep leaves a linear FM of rate 2K in the IF row, |X|^2 = a^2 fs^2 / (2K) per bin against the
/// matched a^2 (T fs)^2: 10 log10(2 B T) = 23.8 dB lower.
#[test]
fn the_previous_chirps_tail_is_spread_by_two_b_t_under_updown() {
    let tau = 2.0 * 0.40 / 343.0;
    for w in [Waveform::Up, Waveform::UpDown] {
        let acq = Acquisition {
            waveform: w,
            start_s: Some(0.2),
            ..Acquisition::default()
        };
        let fs = acq.sample_rate;
        for n in [1usize, 2] {
            let len = ((0.2 + acq.n_chirps as f64 * acq.period_s + 0.1) * fs) as usize;
            let (mut now, mut late) = (vec![0.0; len], vec![0.0; len]);
            let t = 0.2 + n as f64 * acq.period_s;
            acq.chirp
                .add_delayed_as(acq.sweep(n), &mut now, fs, t + tau, 1.0);
            let prev = acq.sweep(n - 1);
            acq.chirp.add_delayed_as(prev, &mut late, fs, t + tau, 1.0);
            let db = 20.0 * (row_peak(&acq, &now, n) / row_peak(&acq, &late, n)).log10();
            let want = if w == Waveform::Up {
                0.0
            } else {
                10.0 * (2.0 * acq.chirp.bandwidth() * acq.chirp.duration_s).log10()
            };
            assert!(
                (db - want).abs() < 1.5,
                "{} row {n}: the late echo {db:.1} dB under, theory {want:.1}",
                w.name()
            );
        }
    }
}
