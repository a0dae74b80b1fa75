//! `aim calibrate response`: measure the speaker + microphone frequency response, write it as CSV and
//! plot it as PNG.
//!
//! Two modes: `--with W.wav --without WO.wav` (the paper's plate procedure, section 5) and
//! `--played P.wav --recorded R.wav` (a device recording its own played sweep).
use crate::plot::{line_plot, Axes, Curve};
use aim_audio::wav::Wav;
use aim_dsp::chirp::Chirp;
use aim_dsp::response::{
    estimate_played_recorded, estimate_with_without, EstimateOptions, Response, WithWithout,
};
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
    let png = a.output.with_extension("png");
    let mut outs = crate::outputs::Outputs::new();
    for i in [&a.with, &a.without, &a.played, &a.recorded]
        .into_iter()
        .flatten()
    {
        outs.input(i);
    }
    outs.plan_all([a.output.as_path(), png.as_path()])?;
    let (resp, mode) = estimate(a)?;
    outs.write_bytes(&a.output, resp.to_csv().as_bytes())?;
    let label = format!("measured ({mode})");
    outs.write(&png, |t| {
        plot_png(&[(&resp, &label, [31, 119, 180])], a.f0, a.f1, t)
    })?;
    outs.commit()?;
    println!(
        "{}; wrote {} and {}",
        summary(&resp, mode, a),
        a.output.display(),
        png.display()
    );
    Ok(())
}

/// Bands of the smoothed response at most (a `--band-hz` of 1e-6 would make billions).
const MAX_BANDS: f64 = 10_000.0;
/// The played signal must stand this far (dB) out of the cross-correlation's median for the
/// recording to count as containing it (white noise: about 12 dB; the phones: over 40 dB).
pub const MIN_PLAYED_SNR_DB: f64 = 25.0;

/// Checks the numeric flags before any file is read: finite, ordered, bounded work.
fn check_flags(a: &ResponseArgs) -> Result<(), String> {
    if !(a.f0.is_finite() && a.f1.is_finite() && a.f0 > 0.0 && a.f1 > a.f0 && a.f1 <= 200_000.0) {
        return Err(format!(
            "--f0 {} and --f1 {} must satisfy 0 < f0 < f1 <= 200000 Hz",
            a.f0, a.f1
        ));
    }
    let bands = (a.f1 - a.f0) / a.band_hz;
    if !(a.band_hz.is_finite() && a.band_hz > 0.0 && bands <= MAX_BANDS) {
        return Err(format!(
            "--band-hz {} makes {bands:.3e} bands over {}-{} Hz, over the limit of {MAX_BANDS}",
            a.band_hz, a.f0, a.f1
        ));
    }
    for (name, v, lo, hi) in [
        ("--chirp-ms", a.chirp_ms, 0.01, 10_000.0),
        ("--period-ms", a.period_ms, 0.01, 10_000.0),
        ("--plate-m", a.plate_m, 0.01, 50.0),
        ("--sound-speed", a.sound_speed, 100.0, 2000.0),
    ] {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(format!("{name} {v} is outside the accepted {lo} to {hi}"));
        }
    }
    Ok(())
}

/// How far (dB) the strongest cross-correlation of `played` with `recorded` stands out of its
/// median: a recording of the played signal shows a sharp peak, noise or another sound none.
pub fn played_snr_db(played: &[f64], recorded: &[f64]) -> f64 {
    use aim_dsp::fft::Fft;
    use aim_dsp::C64;
    let n = (played.len() + recorded.len()).next_power_of_two();
    let spec = |x: &[f64], fft: &mut Fft| {
        let mut b: Vec<C64> = x.iter().map(|&v| C64::new(v, 0.0)).collect();
        b.resize(n, C64::new(0.0, 0.0));
        fft.forward(&mut b);
        b
    };
    let mut fft = Fft::new();
    let p = spec(played, &mut fft);
    let mut r = spec(recorded, &mut fft);
    for (x, y) in r.iter_mut().zip(&p) {
        *x *= y.conj();
    }
    fft.inverse(&mut r);
    let mut mag: Vec<f64> = r.iter().map(|c| c.norm()).collect();
    let peak = mag.iter().cloned().fold(0.0, f64::max);
    let mid = mag.len() / 2;
    let median = *mag.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    20.0 * (peak / median.max(1e-300)).max(1e-30).log10()
}

/// The estimate in the mode the arguments ask for, and the mode's name.
pub fn estimate(a: &ResponseArgs) -> Result<(Response, &'static str), String> {
    check_flags(a)?;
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
            let snr = played_snr_db(&played, &recorded);
            if snr.is_nan() || snr < MIN_PLAYED_SNR_DB {
                return Err(format!(
                    "{}: the played signal is not in this recording: its cross-correlation peak stands {snr:.1} dB over the median, under the {MIN_PLAYED_SNR_DB} dB a recording of it shows",
                    r.display()
                ));
            }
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

/// Plots gain (dB) against frequency (kHz) over [lo, hi] Hz for one or more labelled responses, as a
/// PNG with axes labels, units and a legend (`crate::plot`).
pub fn plot_png(
    series: &[(&Response, &str, [u8; 3])],
    lo: f64,
    hi: f64,
    path: &Path,
) -> Result<(), String> {
    let curves: Vec<Curve> = series
        .iter()
        .map(|(r, label, colour)| Curve {
            label,
            colour: *colour,
            points: (0..r.freq_hz.len())
                .filter(|&i| r.freq_hz[i] >= lo && r.freq_hz[i] <= hi)
                .map(|i| (r.freq_hz[i] / 1e3, r.gain_db[i]))
                .collect(),
        })
        .collect();
    let axes = Axes {
        title: "speaker + microphone response",
        x_label: "frequency (kHz)",
        y_label: "gain (dB)",
        x: (lo / 1e3, hi / 1e3),
        y: y_range(series, lo, hi),
    };
    line_plot(path, &axes, &curves)
}

/// The dB axis range: whole 5 dB steps around the data, at least -10 to +5.
fn y_range(series: &[(&Response, &str, [u8; 3])], lo: f64, hi: f64) -> (f64, f64) {
    let (mut mn, mut mx) = (-10.0f64, 5.0f64);
    for (r, _, _) in series {
        for i in 0..r.freq_hz.len() {
            if r.freq_hz[i] >= lo && r.freq_hz[i] <= hi {
                mn = mn.min(r.gain_db[i]);
                mx = mx.max(r.gain_db[i]);
            }
        }
    }
    ((mn / 5.0).floor() * 5.0, (mx / 5.0).ceil() * 5.0)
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
        plot_png(&[(&r, "paper-like", [200, 0, 0])], 10e3, 22e3, &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), crate::plot::SIZE);
        assert!(
            img.pixels().any(|p| p.0 == [200, 0, 0]),
            "the curve is drawn"
        );
        // Text (title, axis labels, tick numbers, legend) is anti-aliased grey on white: a plot
        // without its font would have none of these pixels.
        let grey = |p: &image::Rgb<u8>| {
            let [a, b, c] = p.0;
            a == b && b == c && (60..200).contains(&a)
        };
        assert!(
            img.pixels().filter(|p| grey(p)).count() > 500,
            "text is drawn"
        );
        assert!(!path.with_extension("png.tmp").exists());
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
        let names = ["Nexus 6P", "Galaxy S4", "Galaxy S5"];
        let mut rs = Vec::new();
        for ((file, name), (c0, c1)) in files.iter().zip(names).zip(colours) {
            rs.push((
                estimate(&args(file, 1)).unwrap().0,
                format!("{name}, mic 1"),
                c1,
            ));
            rs.push((
                estimate(&args(file, 0)).unwrap().0,
                format!("{name}, mic 0"),
                c0,
            ));
        }
        let series: Vec<(&Response, &str, [u8; 3])> =
            rs.iter().map(|(r, l, c)| (r, l.as_str(), *c)).collect();
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/img/phone-responses.png");
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        plot_png(&series, 10e3, 22e3, &out).unwrap();
    }
}
