//! The stream processor against the offline chain on the same samples.
use super::*;
use crate::metrics::correlation;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

/// A recording of the default acquisition: a direct path 1000 times an echo, two point echoes,
/// a wall far behind, white noise, 16-bit quantisation; `lead_s` of noise before the first chirp.
fn trace(lead_s: f64, tail_s: f64, seed: u64) -> (Acquisition, Vec<f64>, f64) {
    trace_with(crate::chirp::Waveform::Up, lead_s, tail_s, seed)
}

/// [`trace`] with every chirp sweeping as `waveform` says.
fn trace_with(
    waveform: crate::chirp::Waveform,
    lead_s: f64,
    tail_s: f64,
    seed: u64,
) -> (Acquisition, Vec<f64>, f64) {
    let acq = Acquisition {
        start_s: None,
        waveform,
        ..Acquisition::default()
    };
    let fs = acq.sample_rate;
    let total = lead_s + acq.n_chirps as f64 * acq.period_s + tail_s;
    let mut rec = vec![0.0; (total * fs) as usize];
    let mut rng = SmallRng::seed_from_u64(seed);
    let start = lead_s + rng.gen_range(0.0..1.0) / fs;
    let c = acq.sound_speed;
    for n in 0..acq.n_chirps {
        let t = start + n as f64 * acq.period_s;
        let p = [acq.nominal_x(n), 0.0];
        let sw = acq.sweep(n);
        acq.chirp.add_delayed_as(sw, &mut rec, fs, t, 0.5);
        for (q, a) in [
            ([0.02, 0.40], 2e-3),
            ([-0.05, 0.45], 1e-3),
            ([0.3, 2.0], 5e-3),
        ] {
            let tau = two_way(p, acq.mic_offset_m, q) / c;
            acq.chirp.add_delayed_as(sw, &mut rec, fs, t + tau, a);
        }
    }
    for v in rec.iter_mut() {
        *v += 1e-4 * (rng.gen::<f64>() - 0.5);
        *v = m::round(*v * 32767.0) / 32767.0;
    }
    (acq, rec, start)
}

fn stream(cfg: &Config, rec: &[f64], block: usize) -> (Output, usize) {
    let mut s = StreamProcessor::new(cfg.clone(), StreamOptions::default()).unwrap();
    for b in rec.chunks(block) {
        s.push(b).unwrap();
    }
    assert!(s.is_complete() || s.start_s().is_some());
    let kept = s.peak_samples_kept();
    (s.finish().unwrap(), kept)
}

fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / peak
}

#[test]
fn given_start_equals_offline_for_any_block_size() {
    let (mut acq, rec, start) = trace(0.3, 0.3, 1);
    acq.start_s = Some(start);
    let cfg = Config::new(acq);
    let off = crate::pipeline::run(&rec, &cfg).unwrap();
    for block in [rec.len(), 4800, 1000, 333] {
        let (out, _) = stream(&cfg, &rec, block);
        // Same rows, same chain: equal to rounding (the pieces' sums run in another order only
        // in the cancellation report).
        let d = max_rel_diff(&off.image.data, &out.image.data);
        assert!(d < 1e-9, "block {block}: max difference {d:e}");
        assert_eq!(out.report.sync.source, "given");
        let (a, b) = (
            off.report.cancel.as_ref().unwrap().cancellation_db.unwrap(),
            out.report.cancel.as_ref().unwrap().cancellation_db.unwrap(),
        );
        assert!((a - b).abs() < 1e-6, "cancellation {a} vs {b} dB");
    }
}

#[test]
fn synced_start_matches_offline_sync() {
    for (seed, lead) in [(2, 0.5), (3, 1.27), (4, 0.05)] {
        let (acq, rec, truth) = trace(lead, 0.5, seed);
        let mut cfg = Config::new(acq);
        cfg.looks = crate::pipeline::LooksConfig::new(1, 1);
        let off = crate::pipeline::run(&rec, &cfg).unwrap();
        for block in [4800, 1024, 7919] {
            let (out, _) = stream(&cfg, &rec, block);
            assert_eq!(out.report.sync.source, "sync");
            let ds = (out.report.sync.start_s - off.report.sync.start_s).abs() * acq_fs();
            assert!(ds < 0.05, "seed {seed}: start differs by {ds} samples");
            assert!((out.report.sync.start_s - truth).abs() * acq_fs() < 0.1);
            let c = correlation(&off.image.data, &out.image.data);
            assert!(c >= 0.999, "seed {seed} block {block}: correlation {c}");
        }
    }
}

/// `updown`: the stream's sync, stage 2 and rows follow the schedule as the offline chain does.
#[test]
fn an_updown_stream_equals_the_offline_chain() {
    let (acq, rec, truth) = trace_with(crate::chirp::Waveform::UpDown, 0.7, 0.5, 11);
    let mut cfg = Config::new(acq);
    cfg.looks = crate::pipeline::LooksConfig::new(1, 1);
    let off = crate::pipeline::run(&rec, &cfg).unwrap();
    assert!((off.report.sync.start_s - truth).abs() * acq_fs() < 0.1);
    assert_eq!(off.report.sync.chirps_found, Some(50));
    let (out, _) = stream(&cfg, &rec, 4800);
    assert_eq!(out.report.sync.source, "sync");
    assert!((out.report.sync.start_s - truth).abs() * acq_fs() < 0.1);
    let c = correlation(&off.image.data, &out.image.data);
    assert!(c >= 0.999, "correlation {c}");
}

fn acq_fs() -> f64 {
    Acquisition::default().sample_rate
}

#[test]
fn memory_is_flat_in_the_recording_length() {
    // The same swipe after 2 s and after 60 s of noise: the processor holds the same samples.
    let (acq, short, _) = trace(2.0, 1.0, 5);
    let (_, long, _) = trace(60.0, 1.0, 5);
    let cfg = Config::new(acq);
    let (_, k_short) = stream(&cfg, &short, 4800);
    let (_, k_long) = stream(&cfg, &long, 4800);
    let p = 4800;
    assert!(k_long <= k_short + p, "kept {k_long} vs {k_short} samples");
    assert!(
        k_long < 16 * p,
        "kept {k_long} samples, more than 16 periods"
    );
}

#[test]
fn silence_noise_and_short_input_are_errors() {
    let acq = Acquisition::default();
    let fs = acq.sample_rate;
    let cfg = Config::new(Acquisition {
        start_s: None,
        ..acq.clone()
    });
    let mut s = StreamProcessor::new(cfg.clone(), StreamOptions::default()).unwrap();
    s.push(&vec![0.0; (6.0 * fs) as usize]).unwrap();
    assert!(matches!(s.finish(), Err(DspError::NoSignal(_))));
    let mut rng = SmallRng::seed_from_u64(9);
    let noise: Vec<f64> = (0..(6.0 * fs) as usize)
        .map(|_| rng.gen::<f64>() - 0.5)
        .collect();
    let mut s = StreamProcessor::new(cfg.clone(), StreamOptions::default()).unwrap();
    s.push(&noise).unwrap();
    assert!(s.finish().is_err());
    let (_, rec, _) = trace(0.2, 0.0, 6);
    let mut s = StreamProcessor::new(cfg.clone(), StreamOptions::default()).unwrap();
    s.push(&rec[..rec.len() / 2]).unwrap();
    assert!(matches!(s.finish(), Err(DspError::TooShort(_))));
    let mut s = StreamProcessor::new(cfg.clone(), StreamOptions::default()).unwrap();
    assert!(s.push(&[0.0, f64::NAN]).is_err());
    let mut with_direct = cfg;
    with_direct.cancel.direct = Some(vec![0.0; 10]);
    assert!(StreamProcessor::new(with_direct, StreamOptions::default()).is_err());
}
