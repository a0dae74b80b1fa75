//! Criterion benchmarks of the imaging stages on the default 5 s, 50-chirp rectangle trace.
//! The whole-process figure (read WAV, image, write npy/PNG/report) is `aim bench`.
use aim_dsp::dechirp::dechirp;
use aim_dsp::fft::Fft;
use aim_dsp::pipeline::{run, Config};
use aim_dsp::rma::{rma, RmaOptions};
use criterion::{criterion_group, criterion_main, Criterion};

fn stages(c: &mut Criterion) {
    let sim = aim_sim::simulate(&aim_sim::default_scene()).expect("default scene");
    let acq = sim.acq.clone();
    let mut cfg = Config::new(acq.clone());
    cfg.cancel = None;
    cfg.autofocus = None;
    let start = acq.start_s.unwrap_or(0.2);
    let pos = acq.nominal_positions();
    let mut fft = Fft::new();
    let ifm = dechirp(&sim.samples, &acq, start, &pos, &cfg.window, &mut fft).unwrap();
    let spectra = ifm.to_spectra();
    c.bench_function("dechirp 50 chirps", |b| {
        b.iter(|| dechirp(&sim.samples, &acq, start, &pos, &cfg.window, &mut fft).unwrap())
    });
    c.bench_function("rma one look 161x101", |b| {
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
    c.bench_function("pipeline 3x3 looks", |b| {
        b.iter(|| run(&sim.samples, &cfg).unwrap())
    });
    let mut one = cfg.clone();
    one.looks = 1;
    one.aperture_looks = 1;
    c.bench_function("pipeline single look", |b| {
        b.iter(|| run(&sim.samples, &one).unwrap())
    });
    let big = {
        let mut s = aim_sim::default_scene();
        s.shapes[0].density_per_cm2 = Some(1000.0 / 450.0);
        s
    };
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10);
    g.bench_function("1000 scatterers x 50 chirps", |b| {
        b.iter(|| aim_sim::simulate(&big).unwrap())
    });
    g.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
