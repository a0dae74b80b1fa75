//! Criterion benchmarks of single-look back-projection against single-look RMA on the same range
//! spectra of the default 5 s, 50-chirp rectangle trace (issue 16's bar: BP at most 4x the RMA),
//! with the speaker and mic together and 5 cm apart (the bistatic path BP takes as `mic_offset`).
//! `aim bench` gives the same ratio in one process, wall and CPU time.
use aim_dsp::backprojection::{backproject, BpMode};
use aim_dsp::dechirp::dechirp;
use aim_dsp::fft::Fft;
use aim_dsp::pipeline::Config;
use aim_dsp::rma::{rma, RmaOptions};
use criterion::{criterion_group, criterion_main, Criterion};

fn bp(c: &mut Criterion) {
    let sim = aim_sim::simulate(&aim_sim::default_scene()).expect("default scene");
    let acq = sim.acq.clone();
    let cfg = Config::new(acq.clone());
    let start = acq.start_s.unwrap_or(0.2);
    let pos = acq.nominal_positions();
    let mut fft = Fft::new();
    let spectra = dechirp(&sim.samples, &acq, start, &pos, &cfg.window, &mut fft)
        .unwrap()
        .to_spectra();
    let mut g = c.benchmark_group("imaging one look 161x101");
    g.bench_function("rma", |b| {
        b.iter(|| {
            rma(
                &spectra,
                &acq,
                &cfg.window,
                &RmaOptions::default(),
                &mut fft,
            )
            .unwrap()
        })
    });
    for (name, off) in [
        ("bp x16", [0.0, 0.0]),
        ("bp x16 mic 5 cm away", [0.05, 0.0]),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                backproject(
                    &spectra,
                    &pos,
                    off,
                    acq.sound_speed,
                    &cfg.window,
                    BpMode::Oversampled(16),
                    &mut fft,
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bp);
criterion_main!(benches);
