//! Property tests (proptest) of the numerics over random but valid acquisitions (issue 17, item
//! 8): rates 8 to 192 kHz with the chirp band under Nyquist, ranges 0.1 to 3 m, apertures 0.05 to
//! 1 m, 3 to 500 chirps, two points up to 100 dB apart, f32 and 16-bit input. The image must be
//! finite and normalised (max 1, nothing negative), and f32 input must give the f64 image within
//! 1e-4 (f32 rounding is 6e-8 relative; 1e-4 leaves the stages three orders of amplification).
use aim_dsp::pipeline::{run, Config};
use proptest::prelude::*;

const RATES: [f64; 6] = [8_000.0, 16_000.0, 44_100.0, 48_000.0, 96_000.0, 192_000.0];

/// The chirp band for a rate: up to 22 kHz, under 0.45 fs, 12 kHz wide where it fits.
fn band(fs: f64) -> (f64, f64) {
    let f1 = (0.45 * fs).min(22_000.0);
    ((f1 - 12_000.0).max(0.1 * fs), f1)
}

#[derive(Debug, Clone)]
struct Acq {
    fs: f64,
    range: f64,
    aperture: f64,
    chirps: usize,
    dr_db: f64,
    x2: f64,
}

/// At most about 1.5 million samples a case, so the suite stays fast.
fn acq() -> impl Strategy<Value = Acq> {
    (
        0..RATES.len(),
        0.1f64..3.0,
        0.05f64..1.0,
        0.0f64..100.0,
        -0.1f64..0.1,
    )
        .prop_flat_map(|(ri, range, aperture, dr_db, x2)| {
            let fs = RATES[ri];
            let period = period_for(range);
            let max = ((1.5e6 / (fs * period)) as usize).clamp(3, 500);
            (3usize..=max).prop_map(move |chirps| Acq {
                fs,
                range,
                aperture,
                chirps,
                dr_db,
                x2,
            })
        })
}

/// A chirp period that holds the farthest echo of the window (range + 0.125 m) after a 10 ms chirp.
fn period_for(range: f64) -> f64 {
    (0.01 + 2.0 * (range + 0.2) / 343.0 + 0.005).max(0.03)
}

/// Renders two points (the second `dr_db` under the first) and returns (acquisition, samples).
fn render(a: &Acq) -> (aim_dsp::geometry::Acquisition, Vec<f64>) {
    let (f0, f1) = band(a.fs);
    let text = format!(
        "name = \"prop\"\nseed = 3\n[acquisition]\nsample_rate = {}\nf0 = {f0}\nf1 = {f1}\nperiod_ms = {}\nn_chirps = {}\naperture_m = {}\nrange_m = {}\nstart_s = 0.05\ntail_s = 0.05\n[output]\nformat = \"float32\"\n[[point]]\nx = 0.0\ny = {}\n[[point]]\nx = {}\ny = {}\nreflectivity = {}\n",
        a.fs,
        period_for(a.range) * 1e3,
        a.chirps,
        a.aperture,
        a.range,
        a.range,
        a.x2,
        a.range + 0.05,
        10f64.powf(-a.dr_db / 20.0)
    );
    let scene = aim_sim::parse_scene(&text).expect("valid scene");
    let sim = aim_sim::simulate(&scene).expect("renders");
    (sim.acq, sim.samples)
}

fn image(acq: &aim_dsp::geometry::Acquisition, x: &[f64]) -> aim_dsp::image::Image {
    let mut cfg = Config::new(acq.clone());
    cfg.window.cols = 41;
    cfg.window.rows = 31;
    run(x, &cfg).expect("a valid acquisition images").image
}

fn check_image(im: &aim_dsp::image::Image) -> Result<(), TestCaseError> {
    prop_assert!(
        im.data.iter().all(|v| v.is_finite() && *v >= 0.0),
        "non-finite or negative pixel"
    );
    let max = im.data.iter().cloned().fold(0.0, f64::max);
    prop_assert!((max - 1.0).abs() < 1e-12, "not normalised: max {max}");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn images_are_finite_normalised_and_f32_matches_f64(a in acq()) {
        let (acq, x) = render(&a);
        let ref64 = image(&acq, &x);
        check_image(&ref64)?;
        let x32: Vec<f64> = x.iter().map(|&v| v as f32 as f64).collect();
        let im32 = image(&acq, &x32);
        check_image(&im32)?;
        let diff = ref64.data.iter().zip(&im32.data).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        prop_assert!(diff <= 1e-4, "f32 input differs from f64 by {diff:.2e}");
    }

    #[test]
    fn sixteen_bit_input_images_finite_and_normalised(a in acq()) {
        let (acq, x) = render(&a);
        let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        // 16-bit quantisation at half full scale, as a recorder stores it.
        let q: Vec<f64> = x.iter().map(|v| (v / peak * 16384.0).round() / 32768.0).collect();
        check_image(&image(&acq, &q))?;
    }
}
