//! The figures of docs/height.md: issue 27's height bars per seed (tilted plate, two squares, flat
//! object), the precision against SNR beside the Cramer-Rao bound, the second look (both mics'
//! magnitudes averaged) and the tilted plate's height map (PNG) and point cloud (PLY).
//! Usage: cargo run --release -p aim-lab --bin height_figures -- `[FIRST_SEED] [SEEDS] [TRIALS]`
//! (default 2 5 20: seeds 2 to 6). `AIM_HEIGHT_STRIPS=1` also prints the plate's error by range strip,
//! `AIM_HEIGHT_DUMP=DIR` writes the plate's map per seed (x y z truth coherence magnitude per pixel,
//! DIR/plateSEED.txt) to look at where the wrong wraps lie.
use aim_audio::ply::{write_ply, CloudPoint};
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Window;
use aim_dsp::height::{crb_height_m, from_recordings, HeightConfig, HeightMap};
use aim_dsp::image::colormap::{inferno, render_height};
use aim_dsp::image::Image;
use aim_sim::{parse_scene, simulate, Simulated};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use std::path::Path;

fn scene(name: &str, seed: u64) -> Simulated {
    let path = Path::new(aim_lab::ROOT).join(format!("fixtures/scenes/{name}.toml"));
    let mut s = parse_scene(&std::fs::read_to_string(path).unwrap()).unwrap();
    s.seed = seed;
    simulate(&s).unwrap()
}

fn map_of(sim: &Simulated, a: &[f64], b: &[f64], w: &Window) -> HeightMap {
    from_recordings(
        a,
        b,
        [sim.mics[0], sim.mics[1]],
        &sim.acq,
        sim.acq.start_s.unwrap(),
        w,
        &HeightConfig::default(),
        &mut Fft::new(),
    )
    .unwrap()
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The confident pixels: (x, y of the image, z).
fn confident(map: &HeightMap) -> Vec<(f64, f64, f64)> {
    let w = &map.window;
    (0..map.z_m.len())
        .filter(|&i| map.z_m[i].is_finite())
        .map(|i| (w.x(i % w.cols), w.y(i / w.cols), map.z_m[i] as f64))
        .collect()
}

/// The plate's true height at an image pixel of range y': the plate point (y, (y - 0.4) tan 30)
/// whose slant range sqrt(y^2 + z^2) is y'.
fn plate_truth(yp: f64) -> f64 {
    let t = 30f64.to_radians().tan();
    let (a, b, c) = (1.0 + t * t, -0.8 * t * t, 0.16 * t * t - yp * yp);
    let y = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    (y - 0.4) * t
}

/// The plate's error by range strip (4 cm): pixels, mean error, RMS, share off by over 2 cm.
fn plate_strips(map: &HeightMap) -> String {
    let px = confident(map);
    let mut out = String::new();
    for k in 0..6 {
        let (lo, hi) = (0.28 + 0.04 * k as f64, 0.32 + 0.04 * k as f64);
        let e: Vec<f64> = px
            .iter()
            .filter(|p| (lo..hi).contains(&p.1))
            .map(|p| p.2 - plate_truth(p.1))
            .collect();
        let n = e.len().max(1) as f64;
        let mean = e.iter().sum::<f64>() / n;
        let rms = (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        let off = e.iter().filter(|v| v.abs() > 0.02).count();
        out += &format!(
            "{:.2}-{:.2} m: {} px, mean {:+.2} cm, rms {:.2} cm, {} off >2 cm; ",
            lo,
            hi,
            e.len(),
            mean * 100.0,
            rms * 100.0,
            off
        );
    }
    out
}

fn plate_figures(map: &HeightMap, sim: &Simulated, out: Option<&Path>) -> (f64, usize, f64) {
    let px = confident(map);
    let rms = (px
        .iter()
        .map(|p| (p.2 - plate_truth(p.1)).powi(2))
        .sum::<f64>()
        / px.len().max(1) as f64)
        .sqrt();
    // Share of the plate's footprint (image pixels inside it) with a height.
    let w = &map.window;
    let inside = |x: f64, y: f64| x.abs() <= 0.08 && (0.30..=0.50).contains(&y);
    let foot = (0..map.z_m.len())
        .filter(|&i| inside(w.x(i % w.cols), w.y(i / w.cols)))
        .count();
    let got = (0..map.z_m.len())
        .filter(|&i| inside(w.x(i % w.cols), w.y(i / w.cols)) && map.z_m[i].is_finite())
        .count();
    if let Some(dir) = out {
        let (lo, hi) = (-0.06, 0.06);
        let z = Image {
            window: *w,
            data: map.z_m.iter().map(|&v| v as f64).collect(),
        };
        aim_audio::png::write_picture(&dir.join("height_plate.png"), &render_height(&z, lo, hi))
            .unwrap();
        let cloud: Vec<CloudPoint> = (0..map.z_m.len())
            .filter(|&i| map.z_m[i].is_finite())
            .map(|i| {
                let (x, yp, z) = (w.x(i % w.cols), w.y(i / w.cols), map.z_m[i] as f64);
                CloudPoint {
                    xyz: [x as f32, (yp * yp - z * z).max(0.0).sqrt() as f32, z as f32],
                    rgb: inferno((z - lo) / (hi - lo)),
                    confidence: map.coherence[i],
                }
            })
            .collect();
        write_ply(&dir.join("height_plate.ply"), &cloud).unwrap();
        let _ = sim;
    }
    (rms, px.len(), got as f64 / foot.max(1) as f64)
}

/// Speckle contrast (std / mean of the magnitude over the object's mask) and similarity.
fn look_figures(map: &HeightMap, sim: &Simulated, mags: &[f32]) -> (f64, f64) {
    let im = Image {
        window: map.window,
        data: mags.iter().map(|&v| v as f64).collect(),
    };
    let s = aim_dsp::metrics::shape_score(&im, sim.mask.as_ref().unwrap(), &sim.mask_window, 0.3);
    let r = im.resample(&sim.mask_window);
    let v: Vec<f64> = r
        .data
        .iter()
        .zip(sim.mask.as_ref().unwrap())
        .filter(|(_, &m)| m > 0.5)
        .map(|(&v, _)| v)
        .collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    (sd / mean, s.similarity)
}

fn gauss(rng: &mut SmallRng) -> f64 {
    let (u, w): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * w).cos()
}

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let (first, seeds, trials) = (
        args.first().copied().unwrap_or(2),
        args.get(1).copied().unwrap_or(5),
        args.get(2).copied().unwrap_or(20) as usize,
    );
    let img = Path::new(aim_lab::ROOT).join("docs/img");
    let full = Window::default_for(0.40);
    println!(
        "Bars (window 40 x 25 cm at 2.5 mm, default HeightConfig), seeds {first}..{}",
        first + seeds - 1
    );
    println!("| seed | plate RMS (cm) | plate pixels | plate footprint with a height | squares median z (cm, true -5 / +5) | flat median abs z (cm) | flat max abs z (cm) | flat pixels | warnings |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut looks = Vec::new();
    for seed in first..first + seeds {
        let p = scene("height_plate", seed);
        let mp = map_of(&p, &p.samples, &p.more_channels[0], &full);
        let out = (seed == first).then_some(img.as_path());
        let (rms, n, share) = plate_figures(&mp, &p, out);
        if let Some(dir) = std::env::var_os("AIM_HEIGHT_DUMP") {
            let w = &mp.window;
            let rows: Vec<String> = (0..mp.z_m.len())
                .map(|i| {
                    let (x, y) = (w.x(i % w.cols), w.y(i / w.cols));
                    format!(
                        "{x} {y} {} {} {} {}",
                        mp.z_m[i],
                        plate_truth(y),
                        mp.coherence[i],
                        mp.magnitude[i]
                    )
                })
                .collect();
            std::fs::write(
                Path::new(&dir).join(format!("plate{seed}.txt")),
                rows.join("\n"),
            )
            .unwrap();
        }
        if std::env::var_os("AIM_HEIGHT_STRIPS").is_some() {
            eprintln!("seed {seed} plate by range: {}", plate_strips(&mp));
        }
        let s = scene("height_squares", seed);
        let ms = map_of(&s, &s.samples, &s.more_channels[0], &full);
        let sq = confident(&ms);
        let left = median(sq.iter().filter(|q| q.0 < 0.0).map(|q| q.2).collect());
        let right = median(sq.iter().filter(|q| q.0 > 0.0).map(|q| q.2).collect());
        let f = scene("height_flat", seed);
        let mf = map_of(&f, &f.samples, &f.more_channels[0], &full);
        let fl = confident(&mf);
        let med = median(fl.iter().map(|q| q.2.abs()).collect());
        let max = fl.iter().map(|q| q.2.abs()).fold(0.0, f64::max);
        let warn: Vec<String> = [&mp, &ms, &mf]
            .iter()
            .flat_map(|m| m.warnings.clone())
            .collect();
        println!(
            "| {seed} | {:.2} | {n} | {:.0} % | {:.2} / {:.2} | {:.2} | {:.2} | {} | {} |",
            rms * 100.0,
            share * 100.0,
            left * 100.0,
            right * 100.0,
            med * 100.0,
            max * 100.0,
            fl.len(),
            if warn.is_empty() {
                "none".to_string()
            } else {
                warn.join("; ")
            }
        );
        let one = look_figures(&mf, &f, &mf.channel_magnitude[0]);
        let two = look_figures(&mf, &f, &mf.magnitude);
        looks.push((seed, one, two));
    }
    println!("\nSecond look (flat rectangle, metric grid 160 x 120, threshold 0.3)");
    println!("| seed | speckle contrast, bottom mic | both mics averaged | similarity, bottom mic | both averaged |");
    println!("|---|---|---|---|---|");
    for (seed, one, two) in &looks {
        println!(
            "| {seed} | {:.3} | {:.3} | {:.3} | {:.3} |",
            one.0, two.0, one.1, two.1
        );
    }

    // Precision against SNR: a point at (0, 0.40, 2 cm), white noise added to each channel.
    let pt = {
        let s = parse_scene("[acquisition]\nmics_m = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.14]]\n[[point]]\nx = 0.0\ny = 0.40\nz = 0.02\n").unwrap();
        simulate(&s).unwrap()
    };
    let z0 = 0.02;
    let yp = (0.4f64 * 0.4 + z0 * z0).sqrt();
    let w = Window {
        x_m: [-0.03, 0.03],
        y_m: [yp - 0.03, yp + 0.03],
        cols: 25,
        rows: 25,
    };
    let at = 12 * 25 + 12;
    // Echo power per sample where the trace is not silent, for the trace SNR.
    let active: Vec<f64> = pt
        .samples
        .iter()
        .copied()
        .filter(|v| v.abs() > 0.0)
        .collect();
    let p_sig = active.iter().map(|v| v * v).sum::<f64>() / active.len() as f64;
    println!("\nPrecision against SNR (point at 0.40 m, z = 2 cm, B = 14 cm; {trials} noise draws each; bound at 16 kHz, one look, at the measured mean coherence)");
    println!("| trace SNR (dB) | mean coherence at the point | confident | z std (mm) | z bias (mm) | bound (mm) |");
    println!("|---|---|---|---|---|---|");
    for snr_db in [-30.0, -25.0, -20.0, -15.0, -10.0, 0.0] {
        let sigma = (p_sig / 10f64.powf(snr_db / 10.0)).sqrt();
        let (mut errs, mut coh) = (Vec::new(), 0.0);
        for t in 0..trials {
            let mut rng = SmallRng::seed_from_u64(1000 + t as u64);
            let a: Vec<f64> = pt
                .samples
                .iter()
                .map(|v| v + sigma * gauss(&mut rng))
                .collect();
            let b: Vec<f64> = pt.more_channels[0]
                .iter()
                .map(|v| v + sigma * gauss(&mut rng))
                .collect();
            let m = map_of(&pt, &a, &b, &w);
            coh += m.coherence[at] as f64 / trials as f64;
            if m.z_m[at].is_finite() {
                errs.push(m.z_m[at] as f64 - z0);
            }
        }
        let mean = errs.iter().sum::<f64>() / errs.len().max(1) as f64;
        let sd = (errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / errs.len().max(1) as f64)
            .sqrt();
        let bound = crb_height_m(coh.min(0.999_999), 1.0, 16_000.0, 343.0, 0.4, 0.14);
        println!(
            "| {snr_db:.0} | {coh:.3} | {}/{trials} | {:.2} | {:.2} | {:.2} |",
            errs.len(),
            sd * 1e3,
            mean * 1e3,
            bound * 1e3
        );
    }
}
