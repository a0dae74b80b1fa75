//! `[[ambient]]`: noise sources around the device, each opt-in: speech, music, in-band white noise.
//!
//! Levels. The device's speaker is calibrated as the interference module calibrates the direct
//! path: its chirp arrives at the mic, `d_d` away, `L_d` dB over E_ref (the echo of a unit point at
//! the scene centre, 1 / r0^2), so with spherical spreading its amplitude at 1 m is
//! A_1m = E_ref 10^(L_d / 20) d_d; (L_d, d_d) are the scene's `[interference.direct]` when it has
//! one, else 90 dB and 5 mm (the project's paper-setting scenes, about 63 dB over a 450-scatterer
//! object's echo). A `speech` or `music` source with `level_db = 0` is "as loud as the imaging
//! signal" (the paper's set-up): its RMS at 1 m is the chirp's, A_1m / sqrt(2); at `distance_m`
//! (default 1 m) it arrives 1/distance as strong. `white` is Gaussian noise limited to
//! the chirp band [f0, f1] at `snr_db` under the echoes' power (over the samples where the echo
//! render is non-zero). Speech is `crates/aim-sim/audio/speech.wav` (espeak-ng, CC0; a `file` of your own
//! works too: mono or first channel, 16-bit PCM WAV), resampled by windowed sinc and looped from a
//! seeded offset. Music is synthesised (see [`music`]). All are added before the speaker+mic
//! response, as the microphone hears them.
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Acquisition;
use aim_dsp::C64;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

/// The built-in speech clip (22.05 kHz, 16-bit mono).
const SPEECH_WAV: &[u8] = include_bytes!("../audio/speech.wav");

/// The direct path assumed when the scene has none: level over E_ref (dB) and distance (m).
pub(crate) const DEFAULT_DIRECT: (f64, f64) = (90.0, 0.005);

/// The speaker's chirp amplitude at 1 m in the units of the echoes (see the module doc).
pub(crate) fn speaker_at_1m(
    direct: Option<&crate::interference::DirectSpec>,
    acq: &Acquisition,
) -> f64 {
    let (l, d) = match direct {
        Some(ds) => (
            ds.level_db,
            ds.distance_m
                .unwrap_or((acq.mic_offset_m[0].powi(2) + acq.mic_offset_m[1].powi(2)).sqrt()),
        ),
        None => DEFAULT_DIRECT,
    };
    // A monostatic direct path (0 m) has no distance to scale from: take the default's 5 mm.
    let d = if d > 0.0 { d } else { DEFAULT_DIRECT.1 };
    10f64.powf(l / 20.0) * d / (acq.range_m * acq.range_m)
}

/// Highest harmonic of the synthetic music, Hz.
pub(crate) const MUSIC_MAX_HZ: f64 = 12_000.0;

/// One `[[ambient]]` table.
#[derive(Debug, Clone, Deserialize, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AmbientSpec {
    /// "speech", "music" or "white".
    pub source: String,
    /// speech, music: distance of the source from the device, m (default 1).
    pub distance_m: Option<f64>,
    /// speech, music: the source's level over the device speaker's, dB (default 0, as loud).
    pub level_db: Option<f64>,
    /// speech, music: a WAV clip instead of the built-in one.
    pub file: Option<String>,
    /// white: in-band signal-to-noise ratio over the echoes, dB.
    pub snr_db: Option<f64>,
}

/// Mean power of the samples that are not exactly zero (the echoes of a fresh render).
pub(crate) fn active_power(x: &[f64]) -> f64 {
    let (s, n) = x
        .iter()
        .filter(|v| **v != 0.0)
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    if n == 0 {
        0.0
    } else {
        s / n as f64
    }
}

/// Adds every source to `out` (echo power `echo_power` sets the white noise's level, `a1` is the
/// speaker's chirp amplitude at 1 m, [`speaker_at_1m`] or the sound budget's).
pub(crate) fn add(
    specs: &[AmbientSpec],
    seed: u64,
    acq: &Acquisition,
    echo_power: f64,
    a1: f64,
    out: &mut [f64],
) -> Result<(), String> {
    for (i, s) in specs.iter().enumerate() {
        let mut rng = SmallRng::seed_from_u64(seed ^ 0x616d_6269_656e_7400 ^ i as u64);
        let noise = match s.source.as_str() {
            "speech" | "music" => {
                if s.snr_db.is_some() {
                    return Err("[[ambient]] snr_db is for source = \"white\"".into());
                }
                let d = s.distance_m.unwrap_or(1.0);
                let level = s.level_db.unwrap_or(0.0);
                if !(d.is_finite() && d > 0.0 && level.is_finite()) {
                    return Err("[[ambient]] distance_m must be > 0, level_db finite".into());
                }
                let mut x = clip(&s.source, s.file.as_deref(), acq, out.len(), &mut rng)
                    .map_err(|e| format!("[[ambient]] {e}"))?;
                let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
                if rms == 0.0 {
                    return Err("[[ambient]] the clip is silent".into());
                }
                let g =
                    a1 * core::f64::consts::FRAC_1_SQRT_2 * 10f64.powf(level / 20.0) / (d * rms);
                x.iter_mut().for_each(|v| *v *= g);
                x
            }
            "white" => {
                let snr = s
                    .snr_db
                    .ok_or("[[ambient]] source = \"white\" needs snr_db")?;
                if !snr.is_finite() || s.distance_m.is_some() || s.level_db.is_some() {
                    return Err("[[ambient]] white takes a finite snr_db only".into());
                }
                if echo_power <= 0.0 {
                    return Err("[[ambient]] white noise needs an echo to set its level".into());
                }
                let mut x = band_noise(
                    out.len(),
                    acq.chirp.f0,
                    acq.chirp.f1,
                    acq.sample_rate,
                    &mut rng,
                );
                let p = x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64;
                let g = (echo_power / 10f64.powf(snr / 10.0) / p).sqrt();
                x.iter_mut().for_each(|v| *v *= g);
                x
            }
            other => {
                return Err(format!(
                    "[[ambient]] source must be speech, music or white, got '{other}'"
                ))
            }
        };
        out.iter_mut().zip(&noise).for_each(|(o, v)| *o += v);
    }
    Ok(())
}

/// `n` samples of a source at the acquisition's rate: the built-in synthetic music
/// (`source = "music"` without a file), else the WAV `file` or the built-in speech clip,
/// resampled and looped from a seeded offset.
pub(crate) fn clip(
    source: &str,
    file: Option<&str>,
    acq: &Acquisition,
    n: usize,
    rng: &mut SmallRng,
) -> Result<Vec<f64>, String> {
    if source == "music" && file.is_none() {
        return Ok(music(acq.sample_rate, n, rng));
    }
    let (fs, clip) = match file {
        Some(p) => {
            let b = std::fs::read(p).map_err(|e| format!("{p}: {e}"))?;
            parse_wav16(&b).map_err(|e| format!("{p}: {e}"))?
        }
        None => parse_wav16(SPEECH_WAV)?,
    };
    looped_resampled(&clip, fs, acq.sample_rate, n, rng)
}

/// The first channel of a 16-bit PCM WAV as (rate, samples in -1..1).
pub(crate) fn parse_wav16(b: &[u8]) -> Result<(f64, Vec<f64>), String> {
    let bad = || "not a 16-bit PCM WAV".to_string();
    if b.len() < 12 || &b[0..4] != b"RIFF" || &b[8..12] != b"WAVE" {
        return Err(bad());
    }
    let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
    let u32_at = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    let (mut i, mut fmt) = (12usize, None);
    while i + 8 <= b.len() {
        let (id, len) = (&b[i..i + 4], u32_at(i + 4) as usize);
        let body = i + 8;
        let end = body.saturating_add(len).min(b.len());
        if id == b"fmt " && len >= 16 && body + 16 <= b.len() {
            fmt = Some((
                u16_at(body),
                u16_at(body + 2) as usize,
                u32_at(body + 4),
                u16_at(body + 14),
            ));
        } else if id == b"data" {
            let (tag, ch, rate, bits) = fmt.ok_or_else(bad)?;
            if tag != 1 || bits != 16 || ch == 0 || rate == 0 {
                return Err(bad());
            }
            let x = b[body..end]
                .chunks_exact(2 * ch)
                .map(|f| i16::from_le_bytes([f[0], f[1]]) as f64 / 32768.0)
                .collect();
            return Ok((rate as f64, x));
        }
        i = body + len + (len & 1);
    }
    Err(bad())
}

/// Band-limited resampling by a Hann-windowed sinc (32 taps of the slower rate), cut-off at the
/// lower of the two Nyquist frequencies.
#[cfg(test)]
pub(crate) fn resample(x: &[f64], fs_in: f64, fs_out: f64) -> Vec<f64> {
    if x.is_empty() || fs_in == fs_out {
        return x.to_vec();
    }
    let r = Resampler::new(x, fs_in, fs_out);
    (0..r.n_out).map(|m| r.at(m)).collect()
}

/// The windowed-sinc resampler of [`resample`], one output sample at a time.
struct Resampler<'a> {
    x: &'a [f64],
    ratio: f64,
    cut: f64,
    half: i64,
    n_out: usize,
}

impl<'a> Resampler<'a> {
    fn new(x: &'a [f64], fs_in: f64, fs_out: f64) -> Self {
        let ratio = fs_in / fs_out;
        let cut = ratio.min(1.0); // cut-off as a fraction of the input Nyquist
        Resampler {
            x,
            ratio,
            cut,
            half: (16.0 / cut).ceil() as i64,
            n_out: (x.len() as f64 / ratio).floor() as usize,
        }
    }

    /// Output sample `m` (the clip's edges see a truncated kernel).
    fn at(&self, m: usize) -> f64 {
        let (x, half, cut) = (self.x, self.half, self.cut);
        let t = m as f64 * self.ratio;
        let k0 = t.floor() as i64;
        let mut acc = 0.0;
        for k in (k0 - half + 1)..=(k0 + half) {
            if k < 0 || k as usize >= x.len() {
                continue;
            }
            let d = t - k as f64;
            let w = 0.5 + 0.5 * (core::f64::consts::PI * d / half as f64).cos();
            let a = core::f64::consts::PI * d * cut;
            let s = if a.abs() < 1e-12 { 1.0 } else { a.sin() / a };
            acc += x[k as usize] * cut * s * w;
        }
        acc
    }
}

/// `n` samples of `clip` (at `fs_in`) resampled to `fs_out` and played in a loop from a seeded
/// offset: the same samples as [`resample`] then [`looped`], but only the `n` played are
/// computed (a whole recorded track is minutes long, a scene seconds).
pub(crate) fn looped_resampled(
    clip: &[f64],
    fs_in: f64,
    fs_out: f64,
    n: usize,
    rng: &mut SmallRng,
) -> Result<Vec<f64>, String> {
    if clip.is_empty() || fs_in == fs_out {
        return looped(clip, n, rng);
    }
    let r = Resampler::new(clip, fs_in, fs_out);
    if r.n_out == 0 {
        return Err("the clip is empty".into());
    }
    let off = rng.gen_range(0..r.n_out);
    Ok((0..n).map(|i| r.at((off + i) % r.n_out)).collect())
}

/// `n` samples of `clip` played in a loop from a seeded offset.
fn looped(clip: &[f64], n: usize, rng: &mut SmallRng) -> Result<Vec<f64>, String> {
    if clip.is_empty() {
        return Err("the clip is empty".into());
    }
    let off = rng.gen_range(0..clip.len());
    Ok((0..n).map(|i| clip[(off + i) % clip.len()]).collect())
}

/// A synthetic piece: three voices of notes on an A-minor pentatonic scale (110 to 880 Hz), four
/// notes a second each, every note a sum of its harmonics up to [`MUSIC_MAX_HZ`] at 1/k amplitude
/// (a bright, sawtooth-like timbre), 10 ms linear attack and release, exponential decay (0.25 s),
/// seeded.
pub(crate) fn music(fs: f64, n: usize, rng: &mut SmallRng) -> Vec<f64> {
    const SCALE: [f64; 5] = [0.0, 3.0, 5.0, 7.0, 10.0]; // semitones over A
    let note_s = 0.25;
    let note_len = (note_s * fs).round() as usize;
    let mut out = vec![0.0; n];
    for _voice in 0..3 {
        let mut start = 0usize;
        while start < n {
            let octave = rng.gen_range(0..4) as f64;
            let semi = SCALE[rng.gen_range(0..SCALE.len())];
            let f0 = 110.0 * 2f64.powf(octave + semi / 12.0);
            let phase0: f64 = rng.gen::<f64>() * core::f64::consts::TAU;
            let harmonics = (MUSIC_MAX_HZ / f0).floor() as usize;
            let end = (start + note_len).min(n);
            for (i, o) in out[start..end].iter_mut().enumerate() {
                let t = i as f64 / fs;
                let left = (end - start - i) as f64 / fs;
                let env = (t / 0.01).min(1.0) * (left / 0.01).min(1.0) * (-t / 0.25).exp();
                let mut v = 0.0;
                for k in 1..=harmonics {
                    v += (core::f64::consts::TAU * k as f64 * f0 * t + k as f64 * phase0).sin()
                        / k as f64;
                }
                *o += env * v;
            }
            start = end;
        }
    }
    out
}

/// Gaussian white noise limited to [f0, f1] Hz (zeroed outside in one FFT).
fn band_noise(n: usize, f0: f64, f1: f64, fs: f64, rng: &mut SmallRng) -> Vec<f64> {
    let m = n.next_power_of_two().max(2);
    let mut buf: Vec<C64> = (0..m)
        .map(|_| C64::new(StandardNormal.sample(rng), 0.0))
        .collect();
    let mut fft = Fft::new();
    fft.forward(&mut buf);
    for (k, v) in buf.iter_mut().enumerate() {
        let f = k.min(m - k) as f64 * fs / m as f64;
        if f < f0 || f > f1 {
            *v = C64::new(0.0, 0.0);
        }
    }
    fft.inverse(&mut buf);
    buf[..n].iter().map(|v| v.re / m as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fraction of the power of `x` between lo and hi Hz (a plain DFT via the crate's FFT).
    fn band_fraction(x: &[f64], fs: f64, lo: f64, hi: f64) -> f64 {
        let m = x.len().next_power_of_two();
        let mut buf: Vec<C64> = (0..m)
            .map(|i| C64::new(x.get(i).copied().unwrap_or(0.0), 0.0))
            .collect();
        Fft::new().forward(&mut buf);
        let (mut inb, mut all) = (0.0, 0.0);
        for (k, v) in buf.iter().enumerate().take(m / 2) {
            let f = k as f64 * fs / m as f64;
            all += v.norm_sqr();
            if (lo..=hi).contains(&f) {
                inb += v.norm_sqr();
            }
        }
        inb / all
    }

    #[test]
    fn white_noise_sits_in_band_at_the_stated_snr() {
        let acq = Acquisition::default();
        let mut out = vec![0.0; 96_000];
        add(
            &[AmbientSpec {
                source: "white".into(),
                snr_db: Some(10.0),
                ..Default::default()
            }],
            1,
            &acq,
            4.0,
            1.0,
            &mut out,
        )
        .unwrap();
        let p = out.iter().map(|v| v * v).sum::<f64>() / out.len() as f64;
        assert!((10.0 * (4.0 / p).log10() - 10.0).abs() < 0.01);
        assert!(band_fraction(&out, acq.sample_rate, 9_990.0, 22_010.0) > 0.999);
    }

    #[test]
    fn speech_and_music_are_mostly_below_the_chirp_band_and_as_loud_as_the_chirp() {
        let acq = Acquisition::default();
        for src in ["speech", "music"] {
            let mut out = vec![0.0; 96_000];
            let spec = AmbientSpec {
                source: src.into(),
                distance_m: Some(2.0),
                ..Default::default()
            };
            add(&[spec], 3, &acq, 0.0, speaker_at_1m(None, &acq), &mut out).unwrap();
            let rms = (out.iter().map(|v| v * v).sum::<f64>() / out.len() as f64).sqrt();
            // The speaker 90 dB over a unit echo at 5 mm: at 1 m, 10^4.5 * 0.005 / 0.4^2; half at 2 m.
            let a1 = 10f64.powf(4.5) * 0.005 / 0.16;
            let want = 0.5 * a1 * core::f64::consts::FRAC_1_SQRT_2;
            assert!((rms / want - 1.0).abs() < 1e-9, "{src} {rms}");
            let inb = band_fraction(&out, acq.sample_rate, 10_000.0, 22_000.0);
            assert!(inb < 0.05, "{src}: {inb} of its power in the chirp band");
            // Music reaches up to 12 kHz and no further (beyond its last harmonic: nothing).
            if src == "music" {
                assert!(band_fraction(&out, acq.sample_rate, 12_100.0, 24_000.0) < 1e-5);
                assert!(band_fraction(&out, acq.sample_rate, 8_000.0, 12_000.0) > 1e-4);
            }
        }
    }

    #[test]
    fn resampling_only_the_played_samples_equals_resampling_the_whole_clip() {
        let x: Vec<f64> = (0..4_410)
            .map(|i| ((i * 7919) % 1000) as f64 / 500.0 - 1.0)
            .collect();
        for (fs_in, fs_out) in [(44_100.0, 48_000.0), (96_000.0, 48_000.0)] {
            let whole = resample(&x, fs_in, fs_out);
            let mut r1 = SmallRng::seed_from_u64(9);
            let mut r2 = SmallRng::seed_from_u64(9);
            let want = looped(&whole, 12_000, &mut r1).unwrap();
            let got = looped_resampled(&x, fs_in, fs_out, 12_000, &mut r2).unwrap();
            assert_eq!(want, got, "{fs_in} -> {fs_out}");
        }
    }

    #[test]
    fn resampling_keeps_a_tone() {
        // A 1 kHz tone at 22.05 kHz to 48 kHz: the same tone, amplitude within 0.5 %.
        let x: Vec<f64> = (0..22_050)
            .map(|i| (core::f64::consts::TAU * 1000.0 * i as f64 / 22_050.0).sin())
            .collect();
        let y = resample(&x, 22_050.0, 48_000.0);
        let worst = y[1000..47_000]
            .iter()
            .enumerate()
            .map(|(i, v)| {
                (v - (core::f64::consts::TAU * 1000.0 * (i + 1000) as f64 / 48_000.0).sin()).abs()
            })
            .fold(0.0, f64::max);
        assert!(worst < 5e-3, "{worst}");
    }

    #[test]
    fn bad_ambient_specs_are_errors() {
        let acq = Acquisition::default();
        let mut out = vec![0.0; 1000];
        for s in [
            AmbientSpec {
                source: "jackhammer".into(),
                ..Default::default()
            },
            AmbientSpec {
                source: "white".into(),
                ..Default::default()
            },
            AmbientSpec {
                source: "speech".into(),
                distance_m: Some(0.0),
                ..Default::default()
            },
            AmbientSpec {
                source: "speech".into(),
                file: Some("/nonexistent.wav".into()),
                ..Default::default()
            },
        ] {
            assert!(add(&[s], 1, &acq, 1.0, 1.0, &mut out).is_err());
        }
        assert!(parse_wav16(b"RIFF0000WAVEjunk").is_err());
    }
}
