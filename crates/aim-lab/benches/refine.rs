//! Cost of the re-projection refinement (research, not in the product): MPGA on the exact dechirp
//! alone and followed by 3 refinement rounds (table cached), in one run so that they compare.
use aim_dsp::autofocus::{AutofocusMethod, AutofocusOptions};
use aim_dsp::dechirp::{dechirp_with, DechirpMode};
use aim_dsp::fft::Fft;
use aim_dsp::pipeline::Config;
use aim_lab::autofocus_refined;
use aim_sim::{parse_scene, simulate};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let p = format!("{}/fixtures/scenes/rectangle_jitter.toml", aim_lab::ROOT);
    let sim = simulate(&parse_scene(&std::fs::read_to_string(p).unwrap()).unwrap()).unwrap();
    let acq = sim.acq.clone();
    let cfg = Config::new(acq.clone());
    let mut fft = Fft::new();
    let ifm = dechirp_with(
        &sim.samples,
        &acq,
        acq.start_s.unwrap(),
        &acq.nominal_positions(),
        &cfg.window,
        DechirpMode::Exact,
        &mut fft,
    )
    .unwrap();
    let opts = AutofocusOptions {
        space_variant_bands: 0,
        ..AutofocusOptions::new(AutofocusMethod::Mpga)
    };
    for (name, rounds) in [("mpga_exact_dechirp", 0), ("mpga_exact_refine3", 3)] {
        c.bench_function(name, |b| {
            b.iter(|| {
                let mut m = ifm.clone();
                autofocus_refined(&mut m, &acq, &cfg.window, &opts, rounds, &mut fft).unwrap()
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
