//! Criterion benchmarks of the imaging stages on the default 5 s, 50-chirp rectangle trace.
//! The whole-process figure (read WAV, image, write npy/PNG/report) is `aim bench`. The focus
//! group runs the rectangle as it is (flat), so it times the stage's work, not its effect.
use aim_dsp::dechirp::dechirp;
use aim_dsp::fft::Fft;
use aim_dsp::focus::{FocusConfig, FocusMethod};
use aim_dsp::pipeline::{run, Config};
use aim_dsp::response::Parametric;
use aim_dsp::rma::{rma, RmaOptions};
use criterion::{criterion_group, criterion_main, Criterion};

fn stages(c: &mut Criterion) {
    let sim = aim_sim::simulate(&aim_sim::default_scene()).expect("default scene");
    let acq = sim.acq.clone();
    let mut cfg = Config::new(acq.clone());
    cfg.cancel.method = None;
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
    let mut nine = cfg.clone();
    nine.looks = aim_dsp::pipeline::LooksConfig::new(3, 3);
    c.bench_function("pipeline 3x3 looks", |b| {
        b.iter(|| run(&sim.samples, &nine).unwrap())
    });
    let mut one = cfg.clone();
    one.looks = aim_dsp::pipeline::LooksConfig::new(1, 1);
    c.bench_function("pipeline single look", |b| {
        b.iter(|| run(&sim.samples, &one).unwrap())
    });
    // Focus on the rectangle through the paper-like response, against the same single look
    // without it: the Lasso (with its rendered point) and the spectral equalisation.
    let resp = Parametric::default()
        .to_response(0.0, 30_000.0, 10.0)
        .unwrap();
    let mut g = c.benchmark_group("focus");
    g.sample_size(10);
    for (name, method) in [
        ("pipeline single look + focus lasso", FocusMethod::Lasso),
        (
            "pipeline single look + focus equalise",
            FocusMethod::Equalise,
        ),
    ] {
        let mut f = one.clone();
        let mut fc = FocusConfig::new(resp.clone());
        fc.method = method;
        f.focus = Some(fc);
        g.bench_function(name, |b| b.iter(|| run(&sim.samples, &f).unwrap()));
    }
    g.finish();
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
