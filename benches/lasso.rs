//! Lasso focus timings: FISTA against ISTA to a relative objective change of 1e-6 on a realistic
//! problem (161 x 101 image, 31-tap point response), complex (the paper-like response) and real
//! (the problem `scripts/lasso_sklearn.py` gives scikit-learn).
//!
//! `cargo bench --bench lasso` prints, once per problem and method, the iterations, the objective
//! and whether the stop rule fired, then criterion's timings.
use aim_dsp::fft::Fft;
use aim_dsp::focus::{centre_pixel, clean_stage, equalise, point_spectra, FocusConfig};
use aim_dsp::geometry::{Acquisition, Window};
use aim_dsp::lasso::{focus, LassoOptions, LinOp, Method, PointOperator};
use aim_dsp::response::{range_kernel, Parametric};
use aim_dsp::rma::{rma, RmaOptions};
use aim_dsp::RangeSpectra;
use aim_dsp::C64;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

const ROWS: usize = 161;
const COLS: usize = 101;

/// The 64-bit LCG that `scripts/lasso_sklearn.py` also implements, for the very same problem.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The real test kernel: a smeared, ringing point response of 31 taps (centre 15).
pub fn real_kernel() -> Vec<C64> {
    (0..31)
        .map(|t| {
            let m = t as f64 - 15.0;
            C64::new(
                (-(m / 6.0) * (m / 6.0)).exp() * (2.0 * std::f64::consts::PI * m / 9.0).cos(),
                0.0,
            )
        })
        .collect()
}

/// The complex kernel of a paper-like response (12 dB dip at 16 kHz) on 1.5625 mm rows.
fn paper_kernel() -> Vec<C64> {
    let resp = Parametric::default()
        .to_response(9_000.0, 23_000.0, 50.0)
        .unwrap();
    range_kernel(&resp, 10_000.0, 22_000.0, 0.25 / 160.0, 31, 343.0)
        .unwrap()
        .0
}

/// Sparse X (5 % of pixels, values in [-1, 1]), image = R X + uniform noise of 0.01.
fn problem(kernel: &[C64], complex: bool) -> Vec<C64> {
    let mut g = Lcg(2018);
    let mut x = vec![C64::new(0.0, 0.0); ROWS * COLS];
    for v in x.iter_mut() {
        if g.next() < 0.05 {
            let re = 2.0 * g.next() - 1.0;
            let im = if complex { 2.0 * g.next() - 1.0 } else { 0.0 };
            *v = C64::new(re, im);
        }
    }
    let mut img = vec![C64::new(0.0, 0.0); x.len()];
    PointOperator::new(ROWS, COLS, kernel, 15)
        .unwrap()
        .apply(&x, &mut img);
    for v in img.iter_mut() {
        v.re += 0.01 * (2.0 * g.next() - 1.0);
        if complex {
            v.im += 0.01 * (2.0 * g.next() - 1.0);
        }
    }
    img
}

fn bench(c: &mut Criterion) {
    let cases = [
        ("real", real_kernel(), false),
        ("paper-complex", paper_kernel(), true),
    ];
    for (name, kernel, complex) in cases {
        let img = problem(&kernel, complex);
        let sum: f64 = img.iter().map(|v| v.re + v.im).sum();
        let best = focus(
            &img,
            ROWS,
            COLS,
            &kernel,
            15,
            &LassoOptions {
                method: Method::Fista,
                max_iter: 100_000,
                tol: 1e-14,
                ..Default::default()
            },
        );
        let best = best.unwrap().1.objective;
        eprintln!("{name}: sum of image {sum:.9}, best objective {best:.9}");
        for method in [Method::Cd, Method::Fista, Method::Ista] {
            let opts = LassoOptions {
                method,
                max_iter: 100_000,
                tol: 1e-6,
                ..Default::default()
            };
            let st = focus(&img, ROWS, COLS, &kernel, 15, &opts).unwrap().1;
            eprintln!(
                "{name} {method:?}: {} iterations (most in a column), {} column iterations, objective {:.9} ({:.2e} above best), converged {}",
                st.iterations,
                st.column_iterations,
                st.objective,
                (st.objective - best) / best,
                st.converged
            );
            // Cd stops on KKT (default 1e-3 lambda), the others on a 1e-6 relative change.
            c.bench_function(&format!("lasso {name} {method:?} 161x101 tol 1e-6"), |b| {
                b.iter(|| focus(black_box(&img), ROWS, COLS, &kernel, 15, &opts).unwrap())
            });
        }
    }
}

/// The default focus stage on a point-like scene (what `aim process --response` runs there):
/// equalise the range spectra, then CLEAN with the closed-form point's image, restore. The data's
/// own image is formed outside the timed loop, as the pipeline forms it before the stage. A point
/// at (3, 42) cm through the paper-like response, 50 chirps, 240 frequencies, default window.
fn bench_stage(c: &mut Criterion) {
    let acq = Acquisition::default();
    let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
    let n_freq = 240;
    let grid = RangeSpectra {
        n_chirps: acq.n_chirps,
        n_freq,
        f_start: acq.chirp.f0,
        df: acq.chirp.bandwidth() / n_freq as f64,
        data: vec![C64::new(0.0, 0.0); acq.n_chirps * n_freq],
    };
    let raw = point_spectra(&resp, &acq, &grid, [0.03, 0.42]).unwrap();
    let fc = FocusConfig::new(resp.clone());
    for (cols, rows) in [(161, 101), (641, 401)] {
        let w = Window {
            x_m: [-0.2, 0.2],
            y_m: [0.275, 0.525],
            cols,
            rows,
        };
        let mut fft = Fft::new();
        let mut eq = raw.clone();
        equalise(&mut eq, &resp, fc.equalise_rel).unwrap();
        let complex = rma(&eq, &acq, &w, &RmaOptions::default(), &mut fft).unwrap();
        let run = |fft: &mut Fft| {
            let mut s = raw.clone();
            equalise(&mut s, &resp, fc.equalise_rel).unwrap();
            let form = |sp: &RangeSpectra, _| rma(sp, &acq, &w, &RmaOptions::default(), fft);
            let (_, _, at) = centre_pixel(&w);
            let point = point_spectra(&resp, &acq, &s, at).unwrap();
            clean_stage(&s, &acq, &complex, &fc, form, point).unwrap()
        };
        let (_, rep) = run(&mut fft);
        eprintln!(
            "focus stage {cols}x{rows}: {} CLEAN components, converged {}",
            rep.iterations, rep.converged
        );
        c.bench_function(&format!("focus stage equalise+clean {cols}x{rows}"), |b| {
            b.iter(|| black_box(run(&mut fft)))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench_stage, bench
}
criterion_main!(benches);
