//! Cost of the ambient stage (issue 26's bar: at most 3 ms on a 5 s recording) against dechirp,
//! measured in one run: the rectangle at 0.4 m in the paper's sound budget with speech at 62 dBA
//! at 1 m (so the levers have cells to weight), 50 chirps, 5.3 s at 48 kHz.
//! Run: cargo bench -p aim-lab --bench ambient
use aim_dsp::ambient::{ambient, AmbientConfig};
use aim_dsp::dechirp::{dechirp_with, DechirpMode};
use aim_dsp::fft::Fft;
use aim_dsp::pipeline::Config;
use aim_sim::{parse_scene, simulate};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let p = format!("{}/fixtures/scenes/rectangle.toml", aim_lab::ROOT);
    let text = std::fs::read_to_string(p).unwrap()
        + "\n[budget]\npreset = \"paper\"\n[[budget.source]]\nclip = \"speech\"\ndba = 62.0\n";
    let sim = simulate(&parse_scene(&text).unwrap()).unwrap();
    let acq = sim.acq.clone();
    let cfg = Config::new(acq.clone());
    let start = acq.start_s.unwrap();
    let mut fft = Fft::new();
    let mut g = c.benchmark_group("ambient");
    for (name, amb) in [
        ("all levers", AmbientConfig::all()),
        (
            "weight",
            aim_dsp::ambient::AmbientConfig::parse("weight").unwrap(),
        ),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| ambient(&sim.samples, &acq, start, &cfg.window, &amb, &mut fft).unwrap())
        });
    }
    g.bench_function("dechirp (for scale)", |b| {
        b.iter(|| {
            dechirp_with(
                &sim.samples,
                &acq,
                start,
                &acq.nominal_positions(),
                &cfg.window,
                DechirpMode::Exact,
                &mut fft,
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
