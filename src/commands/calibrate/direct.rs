//! `aim calibrate direct -o direct.wav [--scene S.toml]`: the clean-space recording of the direct
//! speaker-to-mic path that stage 1 of the cancellation subtracts (`aim process --direct`).
//!
//! With `--scene` it is simulated (the scene's `[interference.calibration]`, or 20 chirps on the
//! trace's clock when the scene names only `[interference.direct]`), at the gain `aim simulate`
//! gives the trace of the same scene; without it the device records live.
use crate::cli::calibrate::DirectArgs;
use aim_audio::{write_wav, SampleFormat, Wav};
use aim_sim::interference::CalibrationSpec;
use aim_sim::simulate;

/// Runs `aim calibrate direct`.
pub fn run(a: &DirectArgs) -> Result<(), String> {
    let Some(scene_path) = &a.scene else {
        if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 60.0) {
            return Err(format!("--seconds must be in (0, 60] (got {})", a.seconds));
        }
        let p = crate::app::capture::record_direct(
            &a.output,
            a.seconds,
            a.input.as_deref(),
            a.output_device.as_deref(),
            &a.geometry,
        )?;
        eprintln!("wrote the direct path to {}", p.display());
        return Ok(());
    };
    let mut outs = crate::app::outputs::Outputs::new();
    outs.input(scene_path);
    outs.plan(&a.output)?;
    let mut scene = crate::app::trace::load_scene(scene_path)?;
    if scene.interference.direct.is_none() {
        return Err(format!(
            "{}: the scene has no [interference.direct]: there is no direct path to calibrate",
            scene_path.display()
        ));
    }
    if scene.interference.calibration.is_none() {
        scene.interference.calibration = Some(CalibrationSpec {
            chirps: 20,
            clock_ppm: 0.0,
            start_offset_samples: 0.0,
        });
    }
    let sim = simulate(&scene)?;
    let cal = sim
        .calibration
        .ok_or_else(|| "the scene describes no calibration recording".to_string())?;
    let format = match (a.float, scene.output.format.as_str()) {
        (true, _) | (_, "float32") => SampleFormat::Float32,
        _ => SampleFormat::Int16,
    };
    let w = Wav {
        sample_rate: sim.acq.sample_rate.round() as u32,
        channels: vec![cal],
    };
    outs.write(&a.output, |t| write_wav(t, &w, format))?;
    outs.commit()?;
    eprintln!(
        "simulated the clean-space direct path of '{}' to {}",
        scene.name,
        a.output.display()
    );
    Ok(())
}
