//! The exact bistatic RMA against the monostatic one on the same 50-chirp rectangle trace (issue
//! 14): one look on the paper's 161 x 101 window, and the whole default chain (3 x 3 looks). The
//! figure is the ratio of the two medians of one run: `cargo bench --bench bistatic`.
use aim_dsp::dechirp::dechirp;
use aim_dsp::fft::Fft;
use aim_dsp::pipeline::{run, Config};
use aim_dsp::rma::{rma, RmaOptions};
use criterion::{criterion_group, criterion_main, Criterion};

fn formers(c: &mut Criterion) {
    let mut g = c.benchmark_group("bistatic");
    g.sample_size(20);
    for (name, off) in [("monostatic", None), ("bistatic 0.30 m", Some([0.30, 0.0]))] {
        let mut scene = aim_sim::default_scene();
        scene.acquisition.mic_offset_m = off;
        let sim = aim_sim::simulate(&scene).expect("default scene");
        let acq = sim.acq.clone();
        let mut cfg = Config::new(acq.clone());
        // The chain this bench was written for: 3 x 3 looks (the default until issue 25).
        cfg.looks = aim_dsp::pipeline::LooksConfig::new(3, 3);
        cfg.cancel.method = None;
        cfg.autofocus = None;
        let start = acq.start_s.unwrap_or(0.2);
        let pos = acq.nominal_positions();
        let mut fft = Fft::new();
        let ifm = dechirp(&sim.samples, &acq, start, &pos, &cfg.window, &mut fft).unwrap();
        let spectra = ifm.to_spectra();
        let opts = RmaOptions::default();
        g.bench_function(format!("rma one look, {name}"), |b| {
            b.iter(|| rma(&spectra, &acq, &cfg.window, &opts, &mut fft).unwrap())
        });
        g.bench_function(format!("pipeline 3x3 looks, {name}"), |b| {
            b.iter(|| run(&sim.samples, &cfg).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, formers);
criterion_main!(benches);
