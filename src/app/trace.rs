//! Simulated traces: a scene file read with a one-line error, rendered to a WAV with its sidecar and truth mask (`aim simulate`, the demo, eval, bench).
use aim_audio::npy::write_npy_f32;
use aim_audio::sidecar::Truth;
use aim_audio::{write_wav, SampleFormat, Sidecar, Wav};
use aim_sim::{parse_scene, simulate, Scene};
use std::path::Path;

/// Reads a scene file with a one-line error.
pub fn load_scene(path: &Path) -> Result<Scene, String> {
    let text = aim_audio::limits::read_text(path, "scene").map_err(|e| e.0)?;
    parse_scene(&text).map_err(|e| format!("{}: {e}", path.display()))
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
