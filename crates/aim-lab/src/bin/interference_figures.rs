//! Figures of the interference note: cancellation of SUB, CE, S1 and S1+S2 on the no-object scene.
//! `cargo run --release -p aim-lab --bin interference_figures [SCENE.toml]`; with `shapes`: the five
//! shapes with and without interference (similarity) and the whiteboard of Figure 24.
//! AIM_MPGA_SV=0 images with the paper's MPGA alone (before the space-variant stage).
use aim_dsp::cancel::{cancel, echo_window_energy, CancelMethod};
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Window;
use aim_sim::{parse_scene, simulate};

fn q16(x: &[f64]) -> Vec<f64> {
    x.iter()
        .map(|v| (v * 32767.0).round().clamp(-32768.0, 32767.0) / 32767.0)
        .collect()
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("shapes") {
        shapes_and_whiteboard();
        return;
    }
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        format!(
            "{}/fixtures/scenes/interference_noobject.toml",
            aim_lab::ROOT
        )
    });
    let text = std::fs::read_to_string(path).unwrap();
    let scene = parse_scene(&text).unwrap();
    let sim = simulate(&scene).unwrap();
    let rec = q16(&sim.samples);
    let cal = q16(sim.calibration.as_ref().unwrap());
    let acq = sim.acq.clone();
    let start = acq.start_s.unwrap();
    let win = Window::default_for(acq.range_m);
    let mut fft = Fft::new();
    // Noise floor: energy per sample in the quiet part of each period (40-90 ms after the chirp).
    let fs = acq.sample_rate;
    let (mut e, mut cnt) = (0.0, 0usize);
    for n in 0..acq.n_chirps {
        let t = start + n as f64 * acq.period_s;
        let (a, b) = (((t + 0.04) * fs) as usize, ((t + 0.09) * fs) as usize);
        e += rec[a..b].iter().map(|v| v * v).sum::<f64>();
        cnt += b - a;
    }
    let before = echo_window_energy(&rec, &acq, start, &win);
    let ones = vec![1.0; rec.len()];
    let nwin = echo_window_energy(&ones, &acq, start, &win);
    let allowed = 10.0 * (before / (e / cnt as f64 * nwin)).log10();
    if std::env::var("PROFILE").is_ok() {
        profile(&rec, &cal, &acq, start);
    }
    println!("noise floor allows {allowed:.1} dB of cancellation");
    for m in [
        CancelMethod::Sub,
        CancelMethod::Ce,
        CancelMethod::S1,
        CancelMethod::S1S2,
    ] {
        let t = std::time::Instant::now();
        let (_, r) = cancel(&rec, Some(&cal), &acq, start, &win, m, &mut fft).unwrap();
        println!(
            "{:5} {:6.1} dB  clock {:?} ppm  resid {:?}  {:.1} ms  {:?}",
            r.method,
            r.cancellation_db.unwrap_or(f64::NAN),
            r.clock_offset_ppm,
            r.timing_residual_rms_samples,
            t.elapsed().as_secs_f64() * 1e3,
            r.warnings
        );
    }
}

#[allow(dead_code)]
fn profile(rec: &[f64], cal: &[f64], acq: &aim_dsp::geometry::Acquisition, start: f64) {
    let mut fft = Fft::new();
    let t = std::time::Instant::now();
    let _ = aim_dsp::cancel::stage1::calibration_arrivals(cal, acq, &mut fft);
    println!("cal arrivals {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    let t = std::time::Instant::now();
    let _ = aim_dsp::sync::correlation_envelope(rec, acq, &mut fft);
    println!("rec envelope {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    let t = std::time::Instant::now();
    let mut r = rec.to_vec();
    let _ = aim_dsp::cancel::stage1::stage1(&mut r, cal, acq, start, true, &mut fft);
    println!("stage1 plain {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    let t = std::time::Instant::now();
    let _ = aim_dsp::sync::find_start(rec, acq, 0.005 / 343.0, &mut fft);
    println!("sync {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
}

/// Images a simulated scene as `aim process` would a plain 16-bit WAV: sync from the recording
/// (no start given) and the calibration as `--direct` when the scene has one; clean scenes get the
/// sidecar's start. Returns (similarity, outside fraction above 0.1).
fn image_scene(path: &str) -> (f64, f64) {
    let scene = parse_scene(&std::fs::read_to_string(path).unwrap()).unwrap();
    image(&scene)
}

fn image(scene: &aim_sim::Scene) -> (f64, f64) {
    use aim_dsp::metrics::{outside_fraction, shape_score};
    use aim_dsp::pipeline::{run, Config};
    let sim = simulate(scene).unwrap();
    let rec = q16(&sim.samples);
    let mut acq = sim.acq.clone();
    if sim.calibration.is_some() {
        acq.start_s = None;
    }
    let mut cfg = Config::new(acq);
    // AIM_MPGA_SV=b sets MPGA's space-variant strips (0 = the paper's MPGA alone).
    if let Some(b) = std::env::var("AIM_MPGA_SV")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        if let Some(o) = cfg.autofocus.as_mut() {
            o.space_variant_bands = b;
        }
    }
    cfg.cancel.direct = sim.calibration.as_ref().map(|c| q16(c));
    let out = run(&rec, &cfg).unwrap();
    let mask = sim.mask.as_ref().unwrap();
    let s = shape_score(&out.image, mask, &sim.mask_window, 0.3).similarity;
    let o = outside_fraction(&out.image, mask, &sim.mask_window, 0.1);
    (s, o)
}

fn shapes_and_whiteboard() {
    let shapes = [
        "rectangle",
        "triangle",
        "diamond",
        "circle",
        "hollow_rectangle",
    ];
    let (mut a, mut b) = (0.0, 0.0);
    println!("shape             clean   interference (sync + --direct, S1+S2)");
    for s in shapes {
        let (c, _) = image_scene(&format!("{}/fixtures/scenes/{s}.toml", aim_lab::ROOT));
        let (i, _) = image_scene(&format!(
            "{}/fixtures/scenes/{s}_interference.toml",
            aim_lab::ROOT
        ));
        println!("{s:17} {c:.3}   {i:.3}");
        a += c / shapes.len() as f64;
        b += i / shapes.len() as f64;
    }
    println!(
        "mean              {a:.3}   {b:.3}   (difference {:.3})",
        b - a
    );
    let mut bar = parse_scene(include_str!(
        "../../../../fixtures/scenes/whiteboard_none.toml"
    ))
    .unwrap();
    bar.interference = Default::default();
    let (_, o) = image(&bar);
    println!(
        "bar, no interference pixels above 0.1 outside the bar: {:.1} %",
        o * 100.0
    );
    for w in ["whiteboard_none", "whiteboard_05", "whiteboard_06"] {
        let (_, o) = image_scene(&format!("{}/fixtures/scenes/{w}.toml", aim_lab::ROOT));
        println!(
            "{w:17} pixels above 0.1 outside the bar: {:.1} %",
            o * 100.0
        );
    }
}
