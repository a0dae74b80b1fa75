use super::*;
use crate::parse_scene;

fn paper() -> Budget {
    BudgetSpec {
        preset: Some("paper".into()),
        ..Default::default()
    }
    .resolve()
    .unwrap()
}

/// A-weighted level of `x` (simulator units, `k` per pascal), dB.
fn dba(x: &[f64], fs: f64, k: f64) -> f64 {
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    20.0 * (rms * a_weighted_fraction(x, fs).sqrt() / k / P_REF).log10()
}

/// Each noise term, measured back from the rendered signal by an A-weighting of its spectrum,
/// is at its stated level (0.2 dB: the noise's own spread over 2 s); a source twice as far is
/// 6.0 dB weaker.
#[test]
fn every_term_is_at_its_level() {
    let acq = Acquisition::default();
    let fs = acq.sample_rate;
    let n = 96_000;
    let k = paper().units_per_pa(&acq);
    let only = |b: Budget| {
        let mut x = vec![0.0; n];
        b.add_acoustic(&acq, 7, &mut x).unwrap();
        b.add_mic(&acq, 7, &mut x);
        x
    };
    let none = Budget {
        mic_ein_dba: None,
        room_dba: None,
        air: None,
        ..paper()
    };
    let room = only(Budget {
        room_dba: Some(35.0),
        ..none.clone()
    });
    assert!(
        (dba(&room, fs, k) - 35.0).abs() < 0.2,
        "{}",
        dba(&room, fs, k)
    );
    let mic = only(Budget {
        mic_ein_dba: Some(31.0),
        ..none.clone()
    });
    assert!(
        (dba(&mic, fs, k) - 31.0).abs() < 0.2,
        "{}",
        dba(&mic, fs, k)
    );
    for (d, want) in [(1.0, 62.0), (2.0, 62.0 - 20.0 * 2f64.log10())] {
        let talk = only(Budget {
            sources: vec![SourceSpec {
                clip: "speech".into(),
                dba: 62.0,
                distance_m: Some(d),
                ..Default::default()
            }],
            ..none.clone()
        });
        assert!(
            (dba(&talk, fs, k) - want).abs() < 0.05,
            "{d} m: {}",
            dba(&talk, fs, k)
        );
    }
}

/// The speaker's chirp, rendered at 0.5 m in the simulator's units, reads `speaker_dba` on an
/// A-weighted meter while it plays.
#[test]
fn the_chirp_reads_its_level_at_half_a_metre() {
    let acq = Acquisition::default();
    let b = paper();
    let fs = acq.sample_rate;
    let mut x = vec![0.0; 4800];
    acq.chirp
        .add_delayed(&mut x, fs, 0.01, b.speaker_at_1m() / 0.5);
    // The whole chirp; the level is that of its full amplitude, so its tapers' share comes off.
    let on: Vec<f64> = x.iter().copied().filter(|v| *v != 0.0).collect();
    let n = on.len();
    let taper = (0..n)
        .map(|i| acq.chirp.envelope(i as f64 / fs).powi(2))
        .sum::<f64>()
        / n as f64;
    let got = dba(&on, fs, b.units_per_pa(&acq)) - 10.0 * taper.log10();
    assert!((got - 49.0).abs() < 0.1, "{got}");
}

/// Through the whole simulator: a unit point at 0.4 m and the mic's self-noise; their ratio in
/// the written trace (the output's gain cancels) is the budget's, from physics: the echo's flat
/// level is the speaker's at 1 m + surface - 40 dB - 40 log10(R). (A speaker at 79 dBA puts the
/// echo 16 dB over the noise, where its power is measured to 0.1 dB.)
#[test]
fn a_traces_echo_over_its_noise_follows_the_budget() {
    let scene = parse_scene(
        "seed = 3\noutput = { format = \"float32\", peak = 0.5 }\n[[point]]\nx = 0.0\ny = 0.4\n\
         [budget]\nspeaker_dba = 79.0\nmic_ein_dba = 31.0\n",
    )
    .unwrap();
    let sim = crate::simulate(&scene).unwrap();
    let acq = &sim.acq;
    let fs = acq.sample_rate;
    // Noise alone before the first chirp's echo (0.2 s + 2.3 ms): its RMS.
    let quiet = &sim.samples[..9000];
    let noise = (quiet.iter().map(|v| v * v).sum::<f64>() / quiet.len() as f64).sqrt();
    // The echoes' RMS over the chirps (total power minus the noise's).
    let (s0, len) = (
        ((0.2 + 0.8 / 343.0) * fs) as usize,
        acq.chirp.len_samples(fs),
    );
    let mut pw = 0.0;
    for c in 0..acq.n_chirps {
        let i = s0 + (c as f64 * acq.period_s * fs) as usize;
        pw += sim.samples[i + 50..i + len - 50]
            .iter()
            .map(|v| v * v)
            .sum::<f64>();
    }
    let echo = (pw / ((len - 100) * acq.n_chirps) as f64 - noise * noise).sqrt();
    // Theory. The chirp's flat level at 1 m: 49 dBA at 0.5 m, - 6.02 dB, + the A-weighting's
    // mean loss over 10-22 kHz; the mic's flat level: 31 dBA + its loss over 0-24 kHz.
    let loss = |lo: f64, hi: f64| {
        let n = 12_000;
        -10.0
            * ((0..n)
                .map(|i| a_weight_power(lo + (i as f64 + 0.5) * (hi - lo) / n as f64))
                .sum::<f64>()
                / n as f64)
                .log10()
    };
    let speaker_1m = 79.0 - 20.0 * 2f64.log10() + loss(10_000.0, 22_000.0);
    let echo_db = speaker_1m + LAMBERT_DB - 40.0 - 40.0 * 0.4f64.log10();
    let mic_db = 31.0 + loss(0.0, 24_000.0);
    let got = 20.0 * (echo / noise).log10();
    assert!(
        (got - (echo_db - mic_db)).abs() < 0.5,
        "echo over noise {got:.2} dB, theory {:.2} dB",
        echo_db - mic_db
    );
    assert!((b_echo(acq) - (echo_db - 30.0)).abs() < 0.01);
}

fn b_echo(acq: &Acquisition) -> f64 {
    BudgetSpec {
        speaker_dba: Some(49.0),
        ..Default::default()
    }
    .resolve()
    .unwrap()
    .unit_echo_db(acq, 0.4)
}

#[test]
fn bad_budgets_are_errors() {
    for t in [
        "[budget]\nmic_ein_dba = 30.0",
        "[budget]\npreset = \"lab\"",
        "[budget]\nspeaker_dba = 1e9",
        "[budget]\npreset = \"paper\"\nair = { temperature_c = 90.0, humidity_pct = 50.0 }",
        "[budget]\npreset = \"paper\"\n[[budget.source]]\nclip = \"drums\"\ndba = 60.0",
        "[budget]\npreset = \"paper\"\n[[budget.source]]\nclip = \"speech\"\ndba = 60.0\ndistance_m = 0.0",
    ] {
        let text = format!("[[point]]\nx = 0.0\ny = 0.4\n{t}");
        let e = match parse_scene(&text) {
            Err(e) => e,
            Ok(s) => crate::simulate(&s).unwrap_err(),
        };
        assert!(e.contains("budget"), "{t}: {e}");
    }
}
