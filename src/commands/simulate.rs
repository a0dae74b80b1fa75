//! `aim simulate SCENE.toml -o trace.wav`: render a scene, write the WAV, its sidecar and truth mask.
use crate::app::trace::{load_scene, write_trace_from};
use crate::cli::simulate::SimulateArgs;

/// Runs `aim simulate`.
pub fn run(a: &SimulateArgs) -> Result<(), String> {
    let scene = load_scene(&a.scene)?;
    let sc = write_trace_from(&scene, &a.output, a.float, &[&a.scene])?;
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
