//! `aim simulate SCENE.toml -o trace.wav`: render a scene, write the WAV, its sidecar and truth mask.
use aim_audio::npy::write_npy_f32;
use aim_audio::sidecar::Truth;
use aim_audio::{write_wav, SampleFormat, Sidecar, Wav};
use aim_sim::{parse_scene, simulate, Scene};
use std::path::{Path, PathBuf};

/// Flags of `aim simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    /// Scene file (TOML; see fixtures/scenes/ and docs/scenes.md).
    pub scene: PathBuf,
    /// Output WAV; the sidecar (.json) and mask (.truth.npy) go beside it.
    #[arg(short, long, default_value = "trace.wav")]
    pub output: PathBuf,
    /// Write 32-bit float samples instead of the scene's format.
    #[arg(long)]
    pub float: bool,
}

/// Reads a scene file with a one-line error.
pub fn load_scene(path: &Path) -> Result<Scene, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse_scene(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Renders `scene` to `out` with sidecar and truth; returns the sidecar written.
pub fn write_trace(scene: &Scene, out: &Path, force_float: bool) -> Result<Sidecar, String> {
    let sim = simulate(scene)?;
    let format = match (force_float, scene.output.format.as_str()) {
        (true, _) | (_, "float32") => SampleFormat::Float32,
        (_, "int16") => SampleFormat::Int16,
        (_, other) => {
            return Err(format!(
                "unknown output format '{other}' (int16 or float32)"
            ))
        }
    };
    let wav = Wav {
        sample_rate: sim.acq.sample_rate.round() as u32,
        channels: vec![sim.samples.clone()],
    };
    write_wav(out, &wav, format).map_err(|e| e.to_string())?;
    let mask_npy = match &sim.mask {
        Some(mask) => {
            let p = out.with_extension("truth.npy");
            write_npy_f32(&p, sim.mask_window.rows, sim.mask_window.cols, mask)
                .map_err(|e| e.to_string())?;
            p.file_name().map(|n| n.to_string_lossy().into_owned())
        }
        None => None,
    };
    let mut extra = serde_json::Map::new();
    if let Some(cal) = &sim.calibration {
        let p = out.with_extension("direct.wav");
        let w = Wav {
            sample_rate: wav.sample_rate,
            channels: vec![cal.clone()],
        };
        write_wav(&p, &w, format).map_err(|e| e.to_string())?;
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
        extra,
    };
    sc.save_for(out).map_err(|e| e.to_string())?;
    Ok(sc)
}

/// Runs `aim simulate`.
pub fn run_simulate(a: &SimulateArgs) -> Result<(), String> {
    let scene = load_scene(&a.scene)?;
    let sc = write_trace(&scene, &a.output, a.float)?;
    let n = sc.truth.as_ref().map_or(0, |t| t.scatterers);
    eprintln!(
        "simulated '{}' ({} scatterers, {} chirps) to {} and {}",
        scene.name,
        n,
        sc.acquisition.n_chirps,
        a.output.display(),
        aim_audio::sidecar::sidecar_path(&a.output).display()
    );
    Ok(())
}
