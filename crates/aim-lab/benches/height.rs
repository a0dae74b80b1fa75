//! Cost of the height stage against the one-channel chain, in one run so that they compare: the
//! product chain on one channel of the flat two-mic scene (`pipeline::run`, its defaults), and that
//! plus the height map of the pair (`height::from_recordings` on the same 40 x 25 cm window).
//! Issue 27's bar: the two-channel processing at most 2x the one-channel time.
use aim_dsp::fft::Fft;
use aim_dsp::height::{from_recordings, HeightConfig};
use aim_dsp::pipeline::{run, Config};
use aim_sim::{parse_scene, simulate};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let p = format!("{}/fixtures/scenes/height_flat.toml", aim_lab::ROOT);
    let sim = simulate(&parse_scene(&std::fs::read_to_string(p).unwrap()).unwrap()).unwrap();
    let cfg = Config::new(sim.acq.clone());
    let one = || run(&sim.samples, &cfg).unwrap();
    let height = |fft: &mut Fft| {
        from_recordings(
            &sim.samples,
            &sim.more_channels[0],
            [sim.mics[0], sim.mics[1]],
            &sim.acq,
            sim.acq.start_s.unwrap(),
            &cfg.window,
            &HeightConfig::default(),
            fft,
        )
        .unwrap()
    };
    let mut g = c.benchmark_group("height");
    g.sample_size(10);
    g.bench_function("one_channel_chain", |b| b.iter(one));
    g.bench_function("one_channel_chain_plus_height_map", |b| {
        let mut fft = Fft::new();
        b.iter(|| (one(), height(&mut fft)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
