//! Criterion benchmark of sync + both cancellation stages on the paper's no-object scene
//! (`fixtures/scenes/interference_noobject.toml`: 50 chirps, 70 dB direct path, 20-chirp
//! calibration on a 20 ppm clock). Throughput is per chirp: the paper needed 45 ms per chirp on its
//! phone; the bar here is 1 ms.
use aim_dsp::cancel::{cancel, CancelMethod};
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Window;
use aim_dsp::sync::find_start;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn cancel_bench(c: &mut Criterion) {
    let text = include_str!("../fixtures/scenes/interference_noobject.toml");
    let scene = aim_sim::parse_scene(text).expect("scene");
    let sim = aim_sim::simulate(&scene).expect("simulate");
    let cal = sim.calibration.clone().expect("calibration");
    let mut acq = sim.acq.clone();
    acq.start_s = None;
    let win = Window::default_for(acq.range_m);
    let dd = 0.005 / acq.sound_speed;
    let mut fft = Fft::new();
    let mut g = c.benchmark_group("cancel");
    g.throughput(Throughput::Elements(acq.n_chirps as u64));
    g.sample_size(20);
    g.bench_function("sync", |b| {
        b.iter(|| find_start(&sim.samples, &acq, dd, &mut fft).unwrap())
    });
    for (name, m) in [("stage 1", CancelMethod::S1), ("stage 2", CancelMethod::Ce)] {
        g.bench_function(name, |b| {
            b.iter(|| cancel(&sim.samples, Some(&cal), &acq, 0.2, &win, m, &mut fft).unwrap())
        });
    }
    g.bench_function("sync + stage 1 + stage 2", |b| {
        b.iter(|| {
            let s = find_start(&sim.samples, &acq, dd, &mut fft).unwrap();
            cancel(
                &sim.samples,
                Some(&cal),
                &acq,
                s.start_s,
                &win,
                CancelMethod::S1S2,
                &mut fft,
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, cancel_bench);
criterion_main!(benches);
