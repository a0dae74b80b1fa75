//! Time of autofocus on the default acquisition (50 chirps x 481 frequencies): MPGA (the paper
//! needed 0.16 s on its phone; the bar here is 5 ms) and the PGA baseline.
use aim_dsp::autofocus::{autofocus_with, AutofocusMethod, AutofocusOptions};
use aim_dsp::dechirp::{dechirp_with, DechirpMode};
use aim_dsp::fft::Fft;
use aim_dsp::pipeline::Config;
use aim_sim::{parse_scene, simulate};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let p = format!(
        "{}/fixtures/scenes/rectangle_jitter.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let sim = simulate(&parse_scene(&std::fs::read_to_string(p).unwrap()).unwrap()).unwrap();
    let acq = sim.acq.clone();
    let cfg = Config::new(acq.clone());
    let mut fft = Fft::new();
    for (name, mode, method, sv) in [
        (
            "mpga_paper_dechirp",
            DechirpMode::Paper,
            AutofocusMethod::Mpga,
            0,
        ),
        (
            "mpga_exact_dechirp",
            DechirpMode::Exact,
            AutofocusMethod::Mpga,
            0,
        ),
        // MPGA followed by the space-variant stage over 3 sub-bands (docs/motion.md).
        (
            "mpga_exact_sv3",
            DechirpMode::Exact,
            AutofocusMethod::Mpga,
            3,
        ),
        ("pga", DechirpMode::Exact, AutofocusMethod::Pga, 0),
    ] {
        let ifm = dechirp_with(
            &sim.samples,
            &acq,
            acq.start_s.unwrap(),
            &acq.nominal_positions(),
            &cfg.window,
            mode,
            &mut fft,
        )
        .unwrap();
        let opts = AutofocusOptions {
            space_variant_bands: sv,
            ..AutofocusOptions::new(method)
        };
        c.bench_function(name, |b| {
            b.iter(|| {
                let mut m = ifm.clone();
                autofocus_with(&mut m, &acq, &cfg.window, &opts, &mut fft).unwrap()
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
