//! Denoise timings at the default grid (161 x 101): the floor, the capped cut, the guarded floor, Lee and TV on a
//! rough rectangle's image as the pipeline forms it at 3 x 3 looks (simulated, no denoise); the
//! full-resolution despecklers (log-TV, enhanced Lee) on its single-look image (the default
//! `--looks 1`), and `sva`, `morph`, `deblur-morph`, `contrast` and `sides` whole: the apodization of the
//! complex single look along range, its magnitudes, then the method.
//!
//! `cargo bench --bench denoise` (issue 25's bar: the default at most 10 ms, median).
use aim_dsp::denoise::{denoise, sva, DenoiseConfig, DenoiseMethod};
use aim_dsp::pipeline::{resolution_cell, run, Config, LooksConfig};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let scene =
        aim_sim::parse_scene(include_str!("../fixtures/scenes/rectangle.toml")).expect("scene");
    let sim = aim_sim::simulate(&scene).expect("simulate");
    let mut cfg = Config::new(scene.acquisition());
    cfg.denoise = DenoiseConfig::with(DenoiseMethod::None);
    cfg.looks = LooksConfig::new(3, 3);
    let image = run(&sim.samples, &cfg).expect("pipeline").image;
    let looks = cfg.looks.sub_bands * cfg.looks.sub_apertures;
    cfg.looks = LooksConfig::new(1, 1);
    cfg.complex = true;
    let out = run(&sim.samples, &cfg).expect("pipeline");
    let (single, complex) = (out.image, out.complex.expect("complex image"));
    let cell = resolution_cell(&cfg.acq, &cfg.window);
    println!(
        "image {} x {} (cols x rows), cell {:.1} x {:.1} px",
        image.window.cols, image.window.rows, cell.cols, cell.rows
    );
    for m in [
        DenoiseMethod::Floor,
        DenoiseMethod::Cut,
        DenoiseMethod::Guard,
        DenoiseMethod::Lee,
        DenoiseMethod::Tv,
        DenoiseMethod::LogTv,
        DenoiseMethod::Elee,
    ] {
        let d = DenoiseConfig::with(m);
        let (im0, l) = if matches!(m, DenoiseMethod::LogTv | DenoiseMethod::Elee) {
            (&single, 1)
        } else {
            (&image, looks)
        };
        c.bench_function(&format!("denoise {} 161x101", m.name()), |b| {
            b.iter(|| {
                let mut im = im0.clone();
                black_box(denoise(&mut im, cell, l, &d))
            })
        });
    }
    let (rows, cols) = (complex.window.rows, complex.window.cols);
    for m in [
        DenoiseMethod::Sva,
        DenoiseMethod::Morph,
        DenoiseMethod::DeblurMorph,
        DenoiseMethod::Contrast,
        DenoiseMethod::Sides,
    ] {
        let d = DenoiseConfig::with(m);
        c.bench_function(&format!("denoise {} 161x101", m.name()), |b| {
            b.iter(|| {
                let data = sva(&complex.data, rows, cols, (cell.rows, 0.0))
                    .iter()
                    .map(|v| v.norm())
                    .collect();
                let mut im = aim_dsp::Image {
                    window: complex.window,
                    data,
                };
                black_box(denoise(&mut im, cell, 1, &d))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
