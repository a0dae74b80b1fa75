//! The focus stage on points through flat, paper-like and notched responses.
use super::*;
use crate::fft::Fft;
use crate::geometry::Window;
use crate::metrics::islr_cell_db;
use crate::response::Parametric;
use crate::response::Response;
use crate::rma::{rma, RmaOptions};
use crate::spectra::RangeSpectra;
use crate::C64;
use alloc::vec;
use clean::{Beam, CleanOptions};
use core::f64::consts::PI;

fn grid(acq: &Acquisition) -> RangeSpectra {
    let n_freq = 240;
    RangeSpectra {
        n_chirps: acq.n_chirps,
        n_freq,
        f_start: acq.chirp.f0,
        df: acq.chirp.bandwidth() / n_freq as f64,
        data: vec![C64::new(0.0, 0.0); acq.n_chirps * n_freq],
    }
}

fn window() -> Window {
    Window {
        x_m: [-0.1, 0.1],
        y_m: [0.3, 0.5],
        cols: 41,
        rows: 81,
    }
}

fn point_image(resp: &Response, at: [f64; 2]) -> ComplexImage {
    let acq = Acquisition::default();
    let s = point_spectra(resp, &acq, &grid(&acq), at).unwrap();
    rma(&s, &acq, &window(), &RmaOptions::default(), &mut Fft::new()).unwrap()
}

fn col_islr(im: &ComplexImage, band: f64) -> f64 {
    let w = &im.window;
    let (r, c) = im.magnitude().argmax();
    let col: Vec<f64> = (0..w.rows)
        .map(|i| im.data[i * w.cols + c].norm())
        .collect();
    islr_cell_db(&col, r, 343.0 / (2.0 * band) / w.dy())
}

#[test]
fn point_spectra_image_at_the_point() {
    let (r, c, at) = centre_pixel(&window());
    let im = point_image(&Response::flat(), at).magnitude();
    assert_eq!(im.argmax(), (r, c));
}

#[test]
fn paper_like_response_smears_and_focus_cleans_a_point() {
    let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
    let (_, _, at) = centre_pixel(&window());
    let im = point_image(&resp, at);
    let taps = taps_for(12e3, 343.0, window().dy(), 5.0, 81);
    let (k, centre) = kernel_of(&im, taps).unwrap();
    // A second point elsewhere, through the same response: the model is position invariant.
    let other = point_image(&resp, [0.02, 0.37]);
    let cfg = FocusConfig::new(resp.clone());
    let f = focus_image(&other, &k, centre, 12e3, 343.0, &cfg).unwrap();
    let before = col_islr(&other, 12e3);
    let after = col_islr(&f.image, 12e3);
    assert!(after < before - 6.0 && after < -10.0, "{before} -> {after}");
    assert!(f
        .image
        .data
        .iter()
        .all(|v| v.re.is_finite() && v.im.is_finite()));
}

#[test]
fn two_d_kernel_is_the_point_image_around_its_peak_and_focuses() {
    let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
    let (_, _, at) = centre_pixel(&window());
    let im = point_image(&resp, at);
    let taps = taps_for(12e3, 343.0, window().dy(), 2.0, 81);
    let mut cfg = FocusConfig::new(resp.clone());
    cfg.research.kernel = KernelMode::TwoD;
    cfg.lasso.max_iter = 100;
    cfg.research.restore = Restore::Sparse;
    let pk = point_kernel(&im, taps, &cfg).unwrap();
    let PointKernel::TwoD(k2) = &pk else {
        panic!("not 2-D")
    };
    assert_eq!((k2.rows, k2.centre_r), (taps, taps / 2));
    assert!(k2.cols % 2 == 1 && k2.cols > 1);
    assert!((k2.data[k2.centre_r * k2.cols + k2.centre_c] - C64::new(1.0, 0.0)).norm() < 1e-12);
    // Its centre column is the 1-D kernel.
    let (k1, c1) = kernel_of(&im, taps).unwrap();
    let (kc, cc) = pk.centre_column();
    assert_eq!(c1, cc);
    assert!(k1.iter().zip(&kc).all(|(a, b)| (a - b).norm() < 1e-12));
    let f = focus_image_with(&im, &pk, 12e3, 343.0, &cfg).unwrap();
    assert!(f
        .image
        .data
        .iter()
        .all(|v| v.re.is_finite() && v.im.is_finite()));
    // On the point's own image (100 iterations, a +-2-cell kernel) its column ISLR drops.
    let (before, after) = (col_islr(&im, 12e3), col_islr(&f.image, 12e3));
    assert!(after < before - 1.0, "{before} -> {after}");
    assert!(kernel_2d_of(&im, taps + 1, 3).is_err());
}

/// Images of the rendered point (time domain, dechirped) and the analytic one.
fn rendered_and_analytic(resp: &Response, at: [f64; 2]) -> (ComplexImage, ComplexImage) {
    let acq = Acquisition::default();
    let pos = acq.nominal_positions();
    let start = 0.05;
    let len = ((start + acq.n_chirps as f64 * acq.period_s + 0.05) * acq.sample_rate) as usize;
    let rec = point_recording(resp, &acq, start, &pos, at, len).unwrap();
    let mut fft = Fft::new();
    let s = crate::dechirp::dechirp(&rec, &acq, start, &pos, &window(), &mut fft)
        .unwrap()
        .to_spectra();
    let opts = RmaOptions::default();
    let a = point_spectra(resp, &acq, &s, at).unwrap();
    (
        rma(&s, &acq, &window(), &opts, &mut fft).unwrap(),
        rma(&a, &acq, &window(), &opts, &mut fft).unwrap(),
    )
}

/// Error energy of b against a, after the best complex scale, dB relative to a.
fn misfit_db(a: &ComplexImage, b: &ComplexImage) -> f64 {
    let ab: C64 = a.data.iter().zip(&b.data).map(|(x, y)| x.conj() * y).sum();
    let bb: f64 = b.data.iter().map(|v| v.norm_sqr()).sum();
    let aa: f64 = a.data.iter().map(|v| v.norm_sqr()).sum();
    let g = ab.conj() / bb;
    let e: f64 = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (x - y * g).norm_sqr())
        .sum();
    10.0 * m::log10(e / aa)
}

#[test]
fn rendered_point_matches_the_analytic_one_through_a_flat_response() {
    // Two independent routes to one point's image: the recording rendered sample by sample and
    // dechirped, and the range spectra written from the dechirp's closed form.
    let (r, a) = rendered_and_analytic(&Response::flat(), [0.02, 0.41]);
    // They differ by the finite chirp's spectral ripple at the band edges (measured -24 dB),
    // which the closed form leaves out and the data carry: why the pipeline renders.
    let v = misfit_db(&r, &a);
    assert!(v < -20.0, "flat: rendered vs analytic {v} dB");
    assert_eq!(r.magnitude().argmax(), a.magnitude().argmax());
    let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
    let (r, a) = rendered_and_analytic(&resp, [0.02, 0.41]);
    let v = misfit_db(&r, &a);
    assert!(v < -20.0, "paper-like: rendered vs analytic {v} dB");
}

/// Dechirped spectra of a point rendered through `resp`.
fn rendered_spectra(resp: &Response, at: [f64; 2]) -> RangeSpectra {
    let acq = Acquisition::default();
    let pos = acq.nominal_positions();
    let start = 0.05;
    let len = ((start + acq.n_chirps as f64 * acq.period_s + 0.05) * acq.sample_rate) as usize;
    let rec = point_recording(resp, &acq, start, &pos, at, len).unwrap();
    crate::dechirp::dechirp(&rec, &acq, start, &pos, &window(), &mut Fft::new())
        .unwrap()
        .to_spectra()
}

#[test]
fn clean_with_the_centre_point_puts_an_off_centre_point_on_its_pixel() {
    let acq = Acquisition::default();
    let w = window();
    let img = |s: &RangeSpectra| rma(s, &acq, &w, &RmaOptions::default(), &mut Fft::new()).unwrap();
    let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
    let (r0, c0, at) = centre_pixel(&w);
    let beam = img(&rendered_spectra(&resp, at));
    let bm: Vec<f64> = beam.data.iter().map(|v| v.norm()).collect();
    let bmax = (0..bm.len()).fold(0, |b, i| if bm[i] > bm[b] { i } else { b });
    assert_eq!((bmax / w.cols, bmax % w.cols), (r0, c0), "beam peak");
    for (pr, pc) in [(r0, c0), (r0 + 8, c0 + 8), (10, 5), (70, 36)] {
        let data = img(&rendered_spectra(&resp, [w.x(pc), w.y(pr)]));
        let real = |v: &[C64]| -> Vec<C64> { v.iter().map(|z| C64::new(z.norm(), 0.0)).collect() };
        let bmag = real(&beam.data);
        let b = Beam {
            data: &bmag,
            r0,
            c0,
        };
        let (comp, _res, st) = clean::clean(
            &real(&data.data),
            w.rows,
            w.cols,
            &b,
            &CleanOptions::default(),
        )
        .unwrap();
        let cm: Vec<f64> = comp.iter().map(|v| v.norm()).collect();
        let best = (0..cm.len()).fold(0, |b, i| if cm[i] > cm[b] { i } else { b });
        assert!(st.converged, "({pr}, {pc}): {st:?}");
        assert_eq!((best / w.cols, best % w.cols), (pr, pc), "{st:?}");
    }
}

#[test]
fn equalise_turns_a_point_through_a_dip_into_the_flat_device_point() {
    let at = [0.02, 0.41];
    let acq = Acquisition::default();
    let img = |s: &RangeSpectra| {
        rma(s, &acq, &window(), &RmaOptions::default(), &mut Fft::new()).unwrap()
    };
    let flat = img(&rendered_spectra(&Response::flat(), at));
    let resp = Parametric::default().to_response(9e3, 23e3, 50.0).unwrap();
    let mut s = rendered_spectra(&resp, at);
    let before = misfit_db(&flat, &img(&s));
    let most = equalise(&mut s, &resp, 0.01).unwrap();
    let after = misfit_db(&flat, &img(&s));
    // The 12 dB dip needs about 12 dB of gain; the regulariser allows 20 dB at most.
    assert!((10.0..20.0).contains(&(20.0 * most.log10())), "{most}");
    assert!(before > -12.0 && after < -20.0, "{before} -> {after} dB");
    let band = 12e3;
    assert!(col_islr(&img(&s), band) < col_islr(&flat, band) + 1.0);
}

#[test]
fn equalise_is_bounded_where_the_response_is_zero() {
    // A response 300 dB down over 15-17 kHz: the gain there stays at most 1 / (2 sqrt(rel)).
    let f: Vec<f64> = (0..=150).map(|i| 8e3 + 100.0 * i as f64).collect();
    let g: Vec<f64> = f
        .iter()
        .map(|&v| {
            if (15e3..17e3).contains(&v) {
                -300.0
            } else {
                0.0
            }
        })
        .collect();
    let resp = Response::new(f, g, None).unwrap();
    let mut s = rendered_spectra(&resp, [0.0, 0.4]);
    let e0 = s.energy();
    let most = equalise(&mut s, &resp, 0.01).unwrap();
    assert!(most <= 1.0 / (2.0 * 0.1) + 1e-9, "{most}");
    assert!(s.data.iter().all(|v| v.re.is_finite() && v.im.is_finite()));
    // 0 dB outside the dead band is left as it is (gain 1/1.01), the dead band is not raised.
    assert!(
        s.energy() <= e0 && s.energy() > 0.5 * e0,
        "{} of {e0}",
        s.energy()
    );
    assert!(equalise(&mut s, &resp, 0.0).is_err());
    assert!(equalise(&mut s, &resp, f64::NAN).is_err());
}

#[test]
fn islr_cell_of_a_sinc_is_near_minus_ten() {
    // |sinc|^2 keeps 90.3 % of its energy within its first nulls: ISLR about -9.7 dB.
    let prof: Vec<f64> = (-400..=400)
        .map(|i| {
            let u = i as f64 / 20.0;
            if i == 0 {
                1.0
            } else {
                m::fabs(m::sin(PI * u) / (PI * u))
            }
        })
        .collect();
    let v = islr_cell_db(&prof, 400, 20.0);
    assert!((v + 9.7).abs() < 0.3, "{v}");
}

#[test]
fn clean_beam_has_its_width() {
    let b = clean_beam(0.0127, 0.0025);
    let c = b.len() / 2;
    let w = crate::metrics::width_at(&b, c, 1.0 / m::sqrt(2.0));
    assert!((w * 0.0025 - 0.0127).abs() < 0.001, "{w}");
}
