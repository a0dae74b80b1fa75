//! The speaker + microphone frequency response from recordings (`aim calibrate response`, and
//! `aim eval`'s measured phone responses): estimate, summarise, plot.
//!
//! Two modes: `--with W.wav --without WO.wav` (the paper's plate procedure, section 5) and
//! `--played P.wav --recorded R.wav` (a device recording its own played sweep).
use crate::app::plot::{line_plot, Axes, Curve};
use crate::cli::calibrate::ResponseArgs;
use aim_audio::wav::Wav;
use aim_dsp::chirp::Chirp;
use aim_dsp::response::{
    estimate_played_recorded, estimate_with_without, EstimateOptions, Response, WithWithout,
};
use std::path::Path;

/// Bands of the smoothed response at most (a `--band-hz` of 1e-6 would make billions).
const MAX_BANDS: f64 = 10_000.0;
/// The played signal must stand this far (dB) out of the cross-correlation's median for the
/// recording to count as containing it. Measured (module `played_snr_figures`, docs/hardening.md):
/// 28 recordings without it reach 18.4 dB at most (white and pink noise of several lengths, tones,
/// a click, another sweep), the real phones 75.9 to 85.6 dB, the played sweep under white noise
/// 34.4 dB at -20 dB and 23.9 dB at -30 dB per-sample SNR. 28 dB sits in that gap: 9.6 dB over
/// the highest without it, 6.4 dB under the -20 dB recording, 48 dB under the weakest phone.
pub const MIN_PLAYED_SNR_DB: f64 = 28.0;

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
/// The median is over the lags where the two overlap by at least half the shorter one, so it
/// neither counts the FFT's zero padding nor the tapering ends: otherwise a noise recording's
/// figure grows with how much padding its length happens to need (docs/hardening.md).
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
    // r[k] = sum_i recorded[i + k] played[i]: lag d = k for k < len(recorded), d = k - n for the
    // negative lags at the end; the overlap at lag d is min(lr, d + lp) - max(0, d).
    let (lp, lr) = (played.len() as i64, recorded.len() as i64);
    let half = (lp.min(lr) + 1) / 2;
    let mut peak = 0.0f64;
    let mut mag = Vec::new();
    for (k, c) in r.iter().enumerate() {
        let d = if (k as i64) < lr {
            k as i64
        } else {
            k as i64 - n as i64
        };
        let overlap = lr.min(d + lp) - d.max(0);
        if overlap <= 0 {
            continue; // the zero padding
        }
        peak = peak.max(c.norm());
        if overlap >= half {
            mag.push(c.norm());
        }
    }
    if mag.is_empty() {
        return f64::NAN;
    }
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
    use std::path::PathBuf;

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
        assert_eq!(img.dimensions(), crate::app::plot::SIZE);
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

/// The figure behind [`MIN_PLAYED_SNR_DB`]: `played_snr_db` on every real phone recording, on
/// simulated recordings of the played sweep (echoes, white noise at several SNRs, 16-bit, a deep
/// notch) and on recordings that do not hold it. `cargo test --bin aim played_snr -- --nocapture`
/// prints the table (docs/hardening.md).
#[cfg(test)]
mod played_snr_figures {
    use super::*;

    /// How far over the threshold the recordings of the played signal must stand (real phones;
    /// simulated down to -20 dB SNR), and how far under it the others (and the played signal 30 dB
    /// under white noise) must stay. From the measured figures (docs/hardening.md): phones 75.9 dB
    /// and over (47.9 over), simulated 34.4 dB and over (6.4 over), too weak 23.9 at most (4.1
    /// under), others 18.4 dB at most (9.6 under); each less about 1.5 dB for the seeds, offsets
    /// and lengths not measured.
    const MARGIN_REAL_DB: f64 = 46.0;
    const MARGIN_ABOVE_DB: f64 = 5.0;
    const MARGIN_BELOW_DB: f64 = 3.0;
    const MARGIN_OTHER_DB: f64 = 8.0;

    const FS: f64 = 48_000.0;
    /// 4 s, the phones' recording window.
    const N: usize = 192_000;

    /// xorshift64* with Box-Muller: reproducible Gaussian noise without a dependency.
    struct Noise(u64);
    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn gauss(&mut self) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
        fn white(&mut self, n: usize, rms: f64) -> Vec<f64> {
            (0..n).map(|_| rms * self.gauss()).collect()
        }
    }

    fn phones() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/phones")
    }

    fn rms(x: &[f64]) -> f64 {
        (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
    }

    /// 4 s of the played sweep from `offset` s, through a direct path and two echoes, peak 0.5.
    fn echoed(p: &[f64], offset: f64) -> Vec<f64> {
        let o = (offset * FS) as usize;
        let mut y = vec![0.0; N];
        for (d, g) in [(0usize, 1.0), (37, 0.5), (211, -0.3)] {
            for (i, v) in y.iter_mut().enumerate().skip(d) {
                *v += g * p[o + i - d];
            }
        }
        let pk = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        y.iter().map(|v| 0.5 * v / pk).collect()
    }

    fn add_noise(x: &[f64], snr_db: f64, seed: u64) -> Vec<f64> {
        let n = Noise(seed).white(x.len(), rms(x) / 10f64.powf(snr_db / 20.0));
        x.iter().zip(n).map(|(a, b)| a + b).collect()
    }

    fn int16(x: &[f64]) -> Vec<f64> {
        x.iter()
            .map(|v| (v * 32767.0).round().clamp(-32768.0, 32767.0) / 32767.0)
            .collect()
    }

    /// `x` with the band lo..hi Hz removed (a notch deeper than any filter: zeroed bins).
    fn notched(x: &[f64], lo: f64, hi: f64) -> Vec<f64> {
        use aim_dsp::fft::Fft;
        use aim_dsp::C64;
        let n = x.len().next_power_of_two();
        let mut b: Vec<C64> = x.iter().map(|&v| C64::new(v, 0.0)).collect();
        b.resize(n, C64::new(0.0, 0.0));
        let mut fft = Fft::new();
        fft.forward(&mut b);
        for (k, c) in b.iter_mut().enumerate() {
            let f = k.min(n - k) as f64 * FS / n as f64;
            if (lo..hi).contains(&f) {
                *c = C64::new(0.0, 0.0);
            }
        }
        fft.inverse(&mut b);
        b[..x.len()].iter().map(|c| c.re).collect()
    }

    /// Pink noise: white noise through Paul Kellet's economy 1/f filter.
    fn pink(seed: u64) -> Vec<f64> {
        let mut w = Noise(seed);
        let (mut b0, mut b1, mut b2) = (0.0, 0.0, 0.0);
        (0..N)
            .map(|_| {
                let x = w.gauss();
                b0 = 0.99765 * b0 + x * 0.0990460;
                b1 = 0.96300 * b1 + x * 0.2965164;
                b2 = 0.57000 * b2 + x * 1.0526913;
                0.05 * (b0 + b1 + b2 + x * 0.1848)
            })
            .collect()
    }

    /// Notes of a few harmonics each, a quarter second apiece (a stand-in for music).
    fn tones() -> Vec<f64> {
        let notes = [220.0, 261.63, 329.63, 392.0, 440.0, 523.25, 659.25, 783.99];
        (0..N)
            .map(|i| {
                let t = i as f64 / FS;
                let f = notes[(t / 0.25) as usize % notes.len()];
                let env = (-(t % 0.25) * 6.0).exp();
                (1..=5)
                    .map(|h| 0.3 / h as f64 * (std::f64::consts::TAU * f * h as f64 * t).sin())
                    .sum::<f64>()
                    * env
            })
            .collect()
    }

    /// What a recording is, for the test's expectation.
    #[derive(Clone, Copy, PartialEq, Debug)]
    enum Kind {
        /// A real phone's recording of the played sweep: accepted by a wide margin.
        Real,
        /// A simulated recording of it, with a usable SNR: accepted.
        Holds,
        /// The played sweep 30 dB under white noise: refused (too weak to estimate from).
        TooWeak,
        /// No played signal in it: refused.
        Other,
    }

    /// The recordings and their figures: (name, kind, dB).
    fn figures() -> Vec<(String, Kind, f64)> {
        let p = load(&phones().join("played_sweep.wav"), 0).unwrap().1;
        let mut v = Vec::new();
        let mut add = |name: String, kind: Kind, rec: &[f64]| {
            v.push((name, kind, played_snr_db(&p, rec)));
        };
        for file in [
            "s4_mic_onhand.wav",
            "s5_mic_onhand.wav",
            "nexus6p_mic_onhand.wav",
        ] {
            for ch in 0..2 {
                let (_, r) = load(&phones().join(file), ch).unwrap();
                add(format!("real {file} ch{ch}"), Kind::Real, &r);
            }
        }
        for (i, offset) in [1.3, 4.9].into_iter().enumerate() {
            let e = echoed(&p, offset);
            add(format!("sim offset {offset} s, clean"), Kind::Holds, &e);
            for snr in [20.0, 0.0, -10.0, -20.0, -30.0] {
                let kind = if snr < -25.0 {
                    Kind::TooWeak
                } else {
                    Kind::Holds
                };
                let r = int16(&add_noise(&e, snr, 11 + i as u64));
                add(
                    format!("sim offset {offset} s, SNR {snr} dB, 16-bit"),
                    kind,
                    &r,
                );
            }
            let r = int16(&add_noise(
                &notched(&e, 9_000.0, 17_000.0),
                0.0,
                21 + i as u64,
            ));
            let name = format!("sim offset {offset} s, 9-17 kHz notch, SNR 0 dB, 16-bit");
            add(name, Kind::Holds, &r);
        }
        for seed in 1..=10 {
            let r = int16(&Noise(seed).white(N, 0.2));
            add(format!("white noise seed {seed}"), Kind::Other, &r);
            add(
                format!("pink noise seed {seed}"),
                Kind::Other,
                &int16(&pink(seed)),
            );
        }
        // Other lengths: longer than the played file (more lags for noise's maximum), and one
        // whose correlation is just over a power of two long (half of the FFT is padding).
        for (secs, len) in [
            ("16", 4 * N),
            ("60", 15 * N),
            ("9.4", (1 << 20) + 1000 - p.len()),
        ] {
            let r = int16(&Noise(99).white(len, 0.2));
            add(format!("white noise {secs} s"), Kind::Other, &r);
        }
        // A different sweep: aim's 10-22 kHz chirp train (the file a user would mix up), and the
        // played sweep run downwards.
        let acq = aim_dsp::geometry::Acquisition::default();
        let train =
            aim_dsp::chirp::chirp_train(&acq.chirp, FS, acq.period_s, 40, 0.0, N as f64 / FS);
        add(
            "aim chirp train 10-22 kHz".into(),
            Kind::Other,
            &int16(&train),
        );
        let down: Vec<f64> = echoed(&p, 1.3).into_iter().rev().collect();
        add("played sweep reversed".into(), Kind::Other, &int16(&down));
        let mut click = Noise(7).white(N, 1e-4);
        click[N / 3] += 0.9;
        add("silence + a click".into(), Kind::Other, &int16(&click));
        add("tones (music-like)".into(), Kind::Other, &int16(&tones()));
        let r = int16(&add_noise(&tones(), 10.0, 9));
        add("tones + white noise 10 dB".into(), Kind::Other, &r);
        v
    }

    #[test]
    fn played_snr_separates_recordings_of_the_signal_from_others() {
        let v = figures();
        for (name, kind, db) in &v {
            eprintln!("played_snr {db:7.1} dB  {kind:?}  {name}");
        }
        for k in [Kind::Real, Kind::Holds, Kind::TooWeak, Kind::Other] {
            let f: Vec<f64> = v.iter().filter(|x| x.1 == k).map(|x| x.2).collect();
            let lo = f.iter().cloned().fold(f64::MAX, f64::min);
            let hi = f.iter().cloned().fold(f64::MIN, f64::max);
            eprintln!(
                "played_snr {k:?}: {lo:.1} to {hi:.1} dB over {} recordings",
                f.len()
            );
        }
        let t = MIN_PLAYED_SNR_DB;
        for (name, kind, db) in &v {
            let ok = match kind {
                Kind::Real => *db >= t + MARGIN_REAL_DB,
                Kind::Holds => *db >= t + MARGIN_ABOVE_DB,
                Kind::TooWeak => *db <= t - MARGIN_BELOW_DB,
                Kind::Other => *db <= t - MARGIN_OTHER_DB,
            };
            assert!(
                ok,
                "{name} ({kind:?}): {db:.1} dB against the threshold {t}"
            );
        }
    }
}
