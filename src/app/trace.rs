//! Simulated traces: a scene file read with a one-line error, rendered to a WAV with its sidecar and truth mask (`aim simulate`, the demo, eval, bench).
use aim_audio::npy::write_npy_f32;
use aim_audio::sidecar::Truth;
use aim_audio::{write_wav, SampleFormat, Sidecar, Wav};
use aim_sim::{parse_scene, simulate, Scene};
use std::borrow::Cow;
use std::path::Path;

/// Reads a scene file with a one-line error.
pub fn load_scene(path: &Path) -> Result<Scene, String> {
    let text = aim_audio::limits::read_text(path, "scene").map_err(|e| e.0)?;
    parse_scene(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// `scene` with its `[[budget.source]]` files decoded by aim-audio (Ogg Vorbis, FLAC, MP3, WAV
/// of any depth or float; aim-sim reads no codec itself); borrowed when it names none.
pub fn with_recordings(scene: &Scene) -> Result<Cow<'_, Scene>, String> {
    let Some(b) = &scene.budget else {
        return Ok(Cow::Borrowed(scene));
    };
    if b.sources
        .iter()
        .all(|s| s.file.is_none() || s.decoded.is_some())
    {
        return Ok(Cow::Borrowed(scene));
    }
    let decode = |p: &Path| -> Result<(f64, Vec<Vec<f64>>), String> {
        let d = aim_audio::read_audio(p).map_err(|e| e.to_string())?;
        Ok((f64::from(d.wav.sample_rate), d.wav.channels))
    };
    let mut sc = scene.clone();
    if let Some(b) = &mut sc.budget {
        b.decode_files(&decode)?;
    }
    Ok(Cow::Owned(sc))
}

/// Renders `scene` to `out` with sidecar and truth; returns the sidecar written.
pub fn write_trace(scene: &Scene, out: &Path, force_float: bool) -> Result<Sidecar, String> {
    write_trace_from(scene, out, force_float, &[])
}

/// [`write_trace`], refusing outputs that would land on one of `inputs` (the scene file); all
/// files are committed together (crate::app::outputs).
pub fn write_trace_from(
    scene: &Scene,
    out: &Path,
    force_float: bool,
    inputs: &[&Path],
) -> Result<Sidecar, String> {
    let mut outs = crate::app::outputs::Outputs::new();
    for i in inputs {
        outs.input(i);
    }
    use crate::app::outputs::sibling;
    let side = sibling(out, "json");
    let (mask_p, direct_p) = (sibling(out, "truth.npy"), sibling(out, "direct.wav"));
    outs.plan(out)?;
    outs.plan(&side)?;
    let decoded = with_recordings(scene)?;
    let scene: &Scene = &decoded;
    let sim = simulate(scene)?;
    check_produced(&sim.samples)?;
    let format = match (force_float, scene.output.format.as_str()) {
        (true, _) | (_, "float32") => SampleFormat::Float32,
        (_, "int16") => SampleFormat::Int16,
        (_, other) => {
            return Err(format!(
                "unknown output format '{other}' (int16 or float32)"
            ))
        }
    };
    for ch in &sim.more_channels {
        check_produced(ch)?;
    }
    // One channel per mic of the scene (`acquisition.mics_m`), channel 0 the first.
    let wav = Wav {
        sample_rate: sim.acq.sample_rate.round() as u32,
        channels: std::iter::once(&sim.samples)
            .chain(&sim.more_channels)
            .cloned()
            .collect(),
    };
    if sim.mask.is_some() {
        outs.plan(&mask_p)?;
    }
    if sim.calibration.is_some() {
        outs.plan(&direct_p)?;
    }
    outs.write(out, |t| write_wav(t, &wav, format))?;
    let mask_npy = match &sim.mask {
        Some(mask) => {
            let (r, c) = (sim.mask_window.rows, sim.mask_window.cols);
            outs.write(&mask_p, |t| write_npy_f32(t, r, c, mask))?;
            mask_p.file_name().map(|n| n.to_string_lossy().into_owned())
        }
        None => None,
    };
    let mut extra = serde_json::Map::new();
    if let Some(cal) = &sim.calibration {
        let p = &direct_p;
        let w = Wav {
            sample_rate: wav.sample_rate,
            channels: vec![cal.clone()],
        };
        outs.write(p, |t| write_wav(t, &w, format))?;
        extra.insert(
            "direct_wav".into(),
            serde_json::json!(p.file_name().map(|n| n.to_string_lossy())),
        );
    }
    extra.insert("scene".into(), serde_json::json!(scene.name));
    extra.insert("seed".into(), serde_json::json!(scene.seed));
    extra.insert("format".into(), serde_json::json!(format!("{format:?}")));
    let sc = Sidecar {
        acquisition: sim.acq.clone(),
        source: "simulate".into(),
        truth: Some(Truth {
            window: Some(sim.mask_window),
            mask_npy,
            points: sim.points.clone(),
            positions: sim.positions.clone(),
            shapes: sim.shapes.clone(),
            scatterers: sim.scatterers.len(),
        }),
        mics_m: (sim.mics.len() > 1).then(|| sim.mics.clone()),
        orientation: None,
        channel: None,
        extra,
    };
    outs.write(&side, |t| sc.save(t))?;
    outs.commit()?;
    Ok(sc)
}

/// A rendered trace must hold something, and only finite samples: NaN or absurd scene values
/// (a zero peak, a sound speed that puts every echo past the recording) would write silence.
fn check_produced(samples: &[f64]) -> Result<(), String> {
    if let Some(i) = samples.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "the scene renders a non-finite sample (sample {i}): check its values"
        ));
    }
    if samples.iter().all(|&v| v == 0.0) {
        return Err(
            "the scene renders nothing but silence: no echo or effect reaches the recording (check ranges, sound_speed, reflectivity and output.peak)"
                .into(),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use aim_sim::budget::weighting::{a_weighted_fraction, P_REF};
    use aim_sim::budget::{BudgetSpec, SourceSpec};

    /// 1 s at 44.1 kHz of 0.3 sin(1 kHz) + 0.1 sin(14 kHz), Vorbis q4 (fixtures/audio/README.md).
    const OGG: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/audio/tones_1k_14k_44k1.ogg"
    );

    /// Amplitude of the tone at `f` Hz in `x` (Hann-windowed DFT bin).
    fn tone(x: &[f64], fs: f64, f: f64) -> f64 {
        let n = x.len() as f64;
        let (mut re, mut im, mut wsum) = (0.0, 0.0, 0.0);
        for (i, v) in x.iter().enumerate() {
            let w = 0.5 - 0.5 * (core::f64::consts::TAU * i as f64 / n).cos();
            let ph = core::f64::consts::TAU * f * i as f64 / fs;
            re += w * v * ph.cos();
            im -= w * v * ph.sin();
            wsum += w;
        }
        2.0 * (re * re + im * im).sqrt() / wsum
    }

    /// Power of `x` within 100 Hz of `f` (one periodogram).
    fn band_power(x: &[f64], fs: f64, f: f64) -> f64 {
        let m = x.len().next_power_of_two();
        let mut buf: Vec<aim_dsp::C64> = (0..m)
            .map(|i| aim_dsp::C64::new(x.get(i).copied().unwrap_or(0.0), 0.0))
            .collect();
        aim_dsp::fft::Fft::new().forward(&mut buf);
        (0..m / 2)
            .filter(|&k| (k as f64 * fs / m as f64 - f).abs() <= 100.0)
            .map(|k| buf[k].norm_sqr())
            .sum()
    }

    fn db(a: f64, b: f64) -> f64 {
        20.0 * (a / b).log10()
    }

    /// A scene with a budget of one source playing `file` at 60 dBA at 1 m, nothing else.
    fn one_source(file: &str) -> Scene {
        let mut sc = aim_sim::default_scene();
        sc.budget = Some(BudgetSpec {
            speaker_dba: Some(49.0),
            sources: vec![SourceSpec {
                clip: "tones".into(),
                file: Some(file.into()),
                dba: 60.0,
                ..Default::default()
            }],
            ..Default::default()
        });
        sc
    }

    /// The Vorbis clip decodes to its two tones (within 0.2 dB), and played by the budget at
    /// 60 dBA (resampled to 48 kHz, looped) it reads 60 dBA with the tones' ratio kept.
    #[test]
    fn a_vorbis_source_is_decoded_and_played_at_its_level_and_spectrum() {
        let d = aim_audio::read_audio(Path::new(OGG)).unwrap();
        assert_eq!((d.wav.sample_rate, d.wav.channels.len()), (44_100, 1));
        let x = &d.wav.channels[0];
        // Within one Vorbis block of 1 s (the encoder's padding is not all trimmed from an Ogg).
        assert!((x.len() as i64 - 44_100).abs() < 1024, "{}", x.len());
        let mid = &x[2_000..x.len() - 2_000];
        assert!(db(tone(mid, 44_100.0, 1_000.0), 0.3).abs() < 0.2);
        assert!(db(tone(mid, 44_100.0, 14_000.0), 0.1).abs() < 0.2);

        let sc = one_source(OGG);
        let decoded = with_recordings(&sc).unwrap();
        let b = decoded.budget.as_ref().unwrap();
        let clip = b.sources[0].decoded.as_ref().expect("decoded");
        assert_eq!(clip.rate, 44_100.0);
        let budget = b.resolve().unwrap();
        let acq = aim_dsp::geometry::Acquisition::default();
        let mut out = vec![0.0; 96_000];
        budget.add_acoustic(&acq, 7, &mut out).unwrap();
        let k = budget.units_per_pa(&acq);
        let pa: Vec<f64> = out.iter().map(|v| v / k).collect();
        let fs = acq.sample_rate;
        let p = pa.iter().map(|v| v * v).sum::<f64>() / pa.len() as f64;
        let dba = 10.0 * (p * a_weighted_fraction(&pa, fs) / (P_REF * P_REF)).log10();
        assert!((dba - 60.0).abs() < 0.1, "{dba} dBA");
        // The loop's seams jump the tones' phase: compare band powers, not coherent bins.
        let ratio = 10.0 * (band_power(&pa, fs, 14_000.0) / band_power(&pa, fs, 1_000.0)).log10();
        assert!((ratio - db(0.1, 0.3)).abs() < 0.3, "{ratio} dB");
    }

    /// A float WAV (which the simulator's own 16-bit reader refuses) plays through the decoder;
    /// a file that is not audio is one line naming it.
    #[test]
    fn float_wav_sources_decode_and_bad_files_are_one_line() {
        let dir = std::env::temp_dir().join(format!("aim-trace-src-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let wav = dir.join("tone.wav");
        let w = Wav {
            sample_rate: 48_000,
            channels: vec![(0..48_000)
                .map(|i| 0.5 * (core::f64::consts::TAU * 12_000.0 * i as f64 / 48_000.0).sin())
                .collect()],
        };
        write_wav(&wav, &w, SampleFormat::Float32).unwrap();
        let sc = one_source(wav.to_str().unwrap());
        assert!(
            aim_sim::simulate(&sc).is_err(),
            "the 16-bit reader refuses float"
        );
        let d = with_recordings(&sc).unwrap();
        let c = d.budget.as_ref().unwrap().sources[0]
            .decoded
            .clone()
            .unwrap();
        assert_eq!(c.samples.len(), 48_000);
        assert!(db(tone(&c.samples, 48_000.0, 12_000.0), 0.5).abs() < 0.01);
        assert!(aim_sim::simulate(&d).is_ok());

        let bad = dir.join("noise.ogg");
        std::fs::write(&bad, b"OggS but not really a Vorbis stream at all").unwrap();
        let missing = dir.join("absent.ogg");
        for f in [&bad, &missing] {
            let e = with_recordings(&one_source(f.to_str().unwrap())).unwrap_err();
            assert!(!e.contains('\n') && e.contains(f.to_str().unwrap()), "{e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
