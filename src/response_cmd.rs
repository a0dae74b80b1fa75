//! `aim calibrate response`: measure the speaker + microphone frequency response, write it as CSV and
//! plot it as PNG.
//!
//! Two modes: `--with W.wav --without WO.wav` (the paper's plate procedure, section 5) and
//! `--played P.wav --recorded R.wav` (a device recording its own played sweep).
use aim_audio::wav::Wav;
use aim_dsp::chirp::Chirp;
use aim_dsp::response::{
    estimate_played_recorded, estimate_with_without, EstimateOptions, Response, WithWithout,
};
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};

/// Arguments of `aim calibrate response`.
#[derive(clap::Args, Debug, Clone)]
pub struct ResponseArgs {
    /// Recording of the chirp train with a small (2x2 cm) plate in front of the device.
    #[arg(long, value_name = "W.wav", requires = "without", conflicts_with_all = ["played", "recorded"])]
    pub with: Option<PathBuf>,
    /// Recording of the chirp train without the plate (same device, same place).
    #[arg(long, value_name = "WO.wav", requires = "with")]
    pub without: Option<PathBuf>,
    /// The signal the device played (a sweep; repeated back to back is best).
    #[arg(long, value_name = "P.wav", requires = "recorded")]
    pub played: Option<PathBuf>,
    /// What the device's microphone recorded while playing it.
    #[arg(long, value_name = "R.wav", requires = "played")]
    pub recorded: Option<PathBuf>,
    /// Channel of the recording(s) to use.
    #[arg(long, default_value_t = 0)]
    pub channel: usize,
    /// Output CSV (freq_hz,gain_db); the plot goes beside it with a .png extension.
    #[arg(short = 'o', long, default_value = "response.csv")]
    pub output: PathBuf,
    /// Lowest frequency (chirp start in --with mode), Hz.
    #[arg(long, default_value_t = 10_000.0)]
    pub f0: f64,
    /// Highest frequency (chirp end in --with mode), Hz.
    #[arg(long, default_value_t = 22_000.0)]
    pub f1: f64,
    /// Smoothing band: median gain per band of this width, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub band_hz: f64,
    /// Chirp length in --with mode, ms.
    #[arg(long, default_value_t = 10.0)]
    pub chirp_ms: f64,
    /// Chirp period in --with mode, ms.
    #[arg(long, default_value_t = 100.0)]
    pub period_ms: f64,
    /// Distance to the plate in --with mode, m.
    #[arg(long, default_value_t = 0.2)]
    pub plate_m: f64,
    /// Speed of sound, m/s.
    #[arg(long, default_value_t = 343.0)]
    pub sound_speed: f64,
}

/// Runs `aim calibrate response`: estimate, write CSV and PNG, print a one-line summary.
pub fn run_calibrate_response(a: &ResponseArgs) -> Result<(), String> {
    let (resp, mode) = estimate(a)?;
    let csv = std::fs::write(&a.output, resp.to_csv());
    csv.map_err(|e| format!("{}: cannot write ({e})", a.output.display()))?;
    let png = a.output.with_extension("png");
    plot_png(&[(&resp, [31, 119, 180])], a.f0, a.f1, &png)?;
    println!(
        "{}; wrote {} and {}",
        summary(&resp, mode, a),
        a.output.display(),
        png.display()
    );
    Ok(())
}

/// The estimate in the mode the arguments ask for, and the mode's name.
pub fn estimate(a: &ResponseArgs) -> Result<(Response, &'static str), String> {
    let opts = EstimateOptions {
        f_lo: a.f0,
        f_hi: a.f1,
        band_hz: a.band_hz,
    };
    match (&a.with, &a.without, &a.played, &a.recorded) {
        (Some(w), Some(wo), None, None) => {
            let (fs, with) = load(w, a.channel)?;
            let (fs2, without) = load(wo, a.channel)?;
            same_rate(fs, fs2, w, wo)?;
            let chirp = Chirp {
                f0: a.f0,
                f1: a.f1,
                duration_s: a.chirp_ms / 1e3,
                ..Chirp::default()
            };
            let ww = WithWithout {
                chirp,
                period_s: a.period_ms / 1e3,
                plate_range_m: a.plate_m,
                sound_speed: a.sound_speed,
                estimate: opts,
            };
            let r = estimate_with_without(&with, &without, fs, &ww).map_err(|e| e.to_string())?;
            Ok((r, "with/without plate"))
        }
        (None, None, Some(p), Some(r)) => {
            let (fs, played) = load(p, 0)?;
            let (fs2, recorded) = load(r, a.channel)?;
            same_rate(fs, fs2, p, r)?;
            let resp = estimate_played_recorded(&played, &recorded, fs, &opts)
                .map_err(|e| e.to_string())?;
            Ok((resp, "played/recorded"))
        }
        _ => Err(
            "give either --with W.wav --without WO.wav or --played P.wav --recorded R.wav".into(),
        ),
    }
}

fn load(path: &Path, channel: usize) -> Result<(f64, Vec<f64>), String> {
    let wav: Wav = aim_audio::read_audio(path).map_err(|e| e.to_string())?.wav;
    let ch = wav
        .channel(channel)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((f64::from(wav.sample_rate), ch.to_vec()))
}

fn same_rate(a: f64, b: f64, pa: &Path, pb: &Path) -> Result<(), String> {
    if a == b {
        Ok(())
    } else {
        Err(format!(
            "{} is at {a} Hz but {} is at {b} Hz: they must match",
            pa.display(),
            pb.display()
        ))
    }
}

/// One line: band, smoothing, spread and deepest dip.
pub fn summary(r: &Response, mode: &str, a: &ResponseArgs) -> String {
    let (lo, hi) = (a.f0, a.f1);
    let dip = r.deepest_dip(lo, hi).map_or("none".into(), |(f, g)| {
        format!("{g:.1} dB at {:.2} kHz", f / 1e3)
    });
    format!(
        "response ({mode}): {:.1}-{:.1} kHz in {} Hz bands, spread {:.1} dB, deepest dip {dip}",
        lo / 1e3,
        hi / 1e3,
        a.band_hz,
        r.spread_db(lo, hi)
    )
}

const W: u32 = 900;
const H: u32 = 420;
const LEFT: u32 = 60;
const RIGHT: u32 = 20;
const TOP: u32 = 20;
const BOTTOM: u32 = 50;

/// Plots gain (dB) against frequency (kHz) over [lo, hi] Hz for one or more responses, as a PNG.
///
/// Grid lines every 1 kHz and 5 dB (the 0 dB line darker), numbers at the ticks, "kHz" under the
/// x axis and "dB" beside the y axis (a small built-in digit font: no font files needed).
pub fn plot_png(
    series: &[(&Response, [u8; 3])],
    lo: f64,
    hi: f64,
    path: &Path,
) -> Result<(), String> {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let (ymin, ymax) = y_range(series, lo, hi);
    let px = |f: f64| LEFT as f64 + (f - lo) / (hi - lo) * (W - LEFT - RIGHT) as f64;
    let py = |g: f64| TOP as f64 + (ymax - g) / (ymax - ymin) * (H - TOP - BOTTOM) as f64;
    draw_grid(&mut img, lo, hi, ymin, ymax, &px, &py);
    for (r, colour) in series {
        let pts: Vec<(f64, f64)> = (0..r.freq_hz.len())
            .filter(|&i| r.freq_hz[i] >= lo && r.freq_hz[i] <= hi)
            .map(|i| (px(r.freq_hz[i]), py(r.gain_db[i])))
            .collect();
        for w in pts.windows(2) {
            line(&mut img, w[0], w[1], Rgb(*colour), 2);
        }
    }
    img.save(path)
        .map_err(|e| format!("{}: cannot write the plot ({e})", path.display()))
}

/// The dB axis range: whole 5 dB steps around the data, at least -10 to +5.
fn y_range(series: &[(&Response, [u8; 3])], lo: f64, hi: f64) -> (f64, f64) {
    let (mut mn, mut mx) = (-10.0f64, 5.0f64);
    for (r, _) in series {
        for i in 0..r.freq_hz.len() {
            if r.freq_hz[i] >= lo && r.freq_hz[i] <= hi {
                mn = mn.min(r.gain_db[i]);
                mx = mx.max(r.gain_db[i]);
            }
        }
    }
    ((mn / 5.0).floor() * 5.0, (mx / 5.0).ceil() * 5.0)
}

fn draw_grid(
    img: &mut RgbImage,
    lo: f64,
    hi: f64,
    ymin: f64,
    ymax: f64,
    px: &dyn Fn(f64) -> f64,
    py: &dyn Fn(f64) -> f64,
) {
    let grid = Rgb([225, 225, 225]);
    let axis = Rgb([0, 0, 0]);
    let (x0, x1, y0, y1) = (px(lo), px(hi), py(ymax), py(ymin));
    let mut k = (lo / 1000.0).ceil() as i64;
    while (k as f64) * 1000.0 <= hi {
        let x = px(k as f64 * 1000.0);
        line(img, (x, y0), (x, y1), grid, 1);
        line(img, (x, y1), (x, y1 + 5.0), axis, 1);
        let label = k.to_string();
        text(img, &label, x - 4.0 * label.len() as f64, y1 + 9.0, 2);
        k += 1;
    }
    let mut d = ymin;
    while d <= ymax + 1e-9 {
        let y = py(d);
        line(
            img,
            (x0, y),
            (x1, y),
            if d == 0.0 { Rgb([150, 150, 150]) } else { grid },
            1,
        );
        line(img, (x0 - 5.0, y), (x0, y), axis, 1);
        let label = format!("{d:.0}");
        text(img, &label, x0 - 9.0 - 8.0 * label.len() as f64, y - 5.0, 2);
        d += 5.0;
    }
    line(img, (x0, y0), (x0, y1), axis, 1);
    line(img, (x0, y1), (x1, y1), axis, 1);
    text(img, "kHz", 0.5 * (x0 + x1) - 12.0, y1 + 30.0, 2);
    text(img, "dB", 8.0, y0, 2);
}

/// A straight line of the given thickness (simple DDA).
fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>, thick: i64) {
    let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as i64;
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        for dx in 0..thick {
            for dy in 0..thick {
                put(img, x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// 3x5 bitmaps (rows top to bottom, 3 bits each) of the characters the plot needs.
fn glyph(ch: char) -> [u8; 5] {
    match ch {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '-' => [0, 0, 7, 0, 0],
        'k' => [4, 5, 6, 5, 5],
        'H' => [5, 5, 7, 5, 5],
        'z' => [0, 7, 1, 2, 7],
        'd' => [1, 1, 7, 5, 7],
        'B' => [6, 5, 6, 5, 6],
        _ => [0; 5],
    }
}

/// Draws text at (x, y) (top left) with the glyphs scaled by `s`.
fn text(img: &mut RgbImage, s: &str, x: f64, y: f64, scale: i64) {
    let (x, y) = (x.round() as i64, y.round() as i64);
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dx in 0..scale {
                        for dy in 0..scale {
                            let px = x + i as i64 * 4 * scale + col * scale + dx;
                            put(img, px, y + row as i64 * scale + dy, Rgb([0, 0, 0]));
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phones() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/phones")
    }

    fn args(recorded: &str, channel: usize) -> ResponseArgs {
        ResponseArgs {
            with: None,
            without: None,
            played: Some(phones().join("played_sweep.wav")),
            recorded: Some(phones().join(recorded)),
            channel,
            output: PathBuf::from("unused.csv"),
            f0: 10_000.0,
            f1: 22_000.0,
            band_hz: 100.0,
            chirp_ms: 10.0,
            period_ms: 100.0,
            plate_m: 0.2,
            sound_speed: 343.0,
        }
    }

    fn max_in(r: &Response, lo: f64, hi: f64) -> f64 {
        (0..r.freq_hz.len())
            .filter(|&i| r.freq_hz[i] >= lo && r.freq_hz[i] <= hi)
            .map(|i| r.gain_db[i])
            .fold(f64::MIN, f64::max)
    }

    #[test]
    fn nexus_6p_channel_0_shows_its_dip_near_16_1_khz() {
        let (r, _) = estimate(&args("nexus6p_mic_onhand.wav", 0)).unwrap();
        let (f, g) = r.deepest_dip(15_600.0, 16_600.0).unwrap();
        // A local minimum: at least 3 dB below the highest gain within 1 kHz on each side.
        let left = max_in(&r, f - 1000.0, f - 1.0);
        let right = max_in(&r, f + 1.0, f + 1000.0);
        assert!(
            left - g >= 3.0 && right - g >= 3.0,
            "dip {g:.1} dB at {f} Hz, sides {left:.1} / {right:.1}"
        );
        assert!((r.median_db(10e3, 22e3).unwrap()).abs() < 1e-9);
    }

    #[test]
    fn real_phones_give_finite_responses_with_the_readme_spread() {
        for (file, ch) in [
            ("s4_mic_onhand.wav", 0),
            ("s4_mic_onhand.wav", 1),
            ("s5_mic_onhand.wav", 0),
            ("s5_mic_onhand.wav", 1),
            ("nexus6p_mic_onhand.wav", 1),
        ] {
            let a = args(file, ch);
            let (r, mode) = estimate(&a).unwrap();
            eprintln!("{file} ch{ch}: {}", summary(&r, mode, &a));
            assert_eq!(r.freq_hz.len(), 120);
            let spread = r.spread_db(10e3, 22e3);
            assert!(
                (5.0..40.0).contains(&spread),
                "{file} ch{ch}: spread {spread}"
            );
        }
    }

    #[test]
    fn bad_arguments_give_one_clear_line() {
        let mut a = args("nexus6p_mic_onhand.wav", 7);
        let e = estimate(&a).unwrap_err();
        assert!(e.contains("channel 7") && !e.contains('\n'), "{e}");
        a.channel = 0;
        a.recorded = Some(phones().join("missing.wav"));
        assert!(estimate(&a).unwrap_err().contains("no such file"));
        a.played = None;
        assert!(estimate(&a).unwrap_err().contains("--played"));
    }

    #[test]
    fn plot_writes_a_png() {
        let r = aim_dsp::response::Parametric::default()
            .to_response(10e3, 22e3, 100.0)
            .unwrap();
        let path = std::env::temp_dir().join(format!("aim-plot-test-{}.png", std::process::id()));
        plot_png(&[(&r, [200, 0, 0])], 10e3, 22e3, &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (W, H));
        assert!(img.pixels().any(|p| *p == Rgb([200, 0, 0])));
        std::fs::remove_file(&path).ok();
    }

    /// Writes docs/img/phone-responses.png: `cargo test --bin aim phone_plot -- --ignored`.
    #[test]
    #[ignore]
    fn phone_plot() {
        let colours = [
            ([31, 119, 180], [158, 202, 225]),
            ([214, 39, 40], [250, 160, 160]),
            ([44, 160, 44], [160, 220, 160]),
        ];
        let files = [
            "nexus6p_mic_onhand.wav",
            "s4_mic_onhand.wav",
            "s5_mic_onhand.wav",
        ];
        let mut rs = Vec::new();
        for (file, (c0, c1)) in files.iter().zip(colours) {
            rs.push((estimate(&args(file, 1)).unwrap().0, c1));
            rs.push((estimate(&args(file, 0)).unwrap().0, c0));
        }
        let series: Vec<(&Response, [u8; 3])> = rs.iter().map(|(r, c)| (r, *c)).collect();
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/img/phone-responses.png");
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        plot_png(&series, 10e3, 22e3, &out).unwrap();
    }
}
