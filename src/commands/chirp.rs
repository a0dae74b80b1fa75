//! `aim chirp`: the chirp train as a WAV with its sidecar, to play from any player while any
//! recorder records; then `aim process` the recording.
use crate::app::capture::check_out;
use crate::cli::capture::{swipe_seconds, ChirpArgs};
use aim_audio::capture::{transmit_signal, CaptureConfig};
use aim_audio::{write_wav, SampleFormat, Sidecar, Wav};
use aim_dsp::geometry::Acquisition;
use std::path::{Path, PathBuf};

/// `aim chirp`: writes the train (16-bit, `lead_in` of silence first and 0.5 s after) and a sidecar.
pub fn run(a: &ChirpArgs) -> Result<PathBuf, String> {
    let inputs: Vec<&Path> = a.geometry.devices.iter().map(PathBuf::as_path).collect();
    check_out(&a.output, &inputs, &[])?;
    if !(a.volume > 0.0 && a.volume <= 1.0) {
        return Err(format!("--volume must be in (0, 1] (got {})", a.volume));
    }
    if !(a.lead_in.is_finite() && (0.0..=60.0).contains(&a.lead_in)) {
        return Err(format!(
            "--lead-in must be in [0, 60] s (got {})",
            a.lead_in
        ));
    }
    let mut c = CaptureConfig::new(&a.output)
        .with_period(a.period_ms / 1e3)
        .and_then(|c| c.with_seconds(swipe_seconds(a.seconds, a.period_ms)))
        .map_err(|e| e.0)?;
    c.acquisition.waveform = a.waveform;
    let fs = f64::from(a.rate);
    c.acquisition
        .chirp
        .validate(fs)
        .map_err(|e| format!("--rate {}: {e}", a.rate))?;
    let mut s = transmit_signal(&c.acquisition, fs, a.lead_in, a.volume);
    s.resize(s.len() + (0.5 * fs) as usize, 0.0);
    let n = s.len();
    let mut outs = crate::app::outputs::Outputs::new();
    let sp = crate::app::outputs::sibling(&a.output, "json");
    outs.plan_all([a.output.as_path(), sp.as_path()])?;
    let train = Wav {
        sample_rate: a.rate,
        channels: vec![s],
    };
    outs.write(&a.output, |t| write_wav(t, &train, SampleFormat::Int16))?;
    let acq = Acquisition {
        sample_rate: fs,
        start_s: Some(a.lead_in),
        mic_offset_m: a.geometry.mic_offset()?.unwrap_or([0.0, 0.0]),
        ..c.acquisition.clone()
    };
    let mut extra = serde_json::Map::new();
    extra.insert("lead_in_s".into(), serde_json::json!(a.lead_in));
    extra.insert("amplitude".into(), serde_json::json!(a.volume));
    extra.insert(
        "note".into(),
        serde_json::json!("the transmitted train; start_s is the first chirp's time in this file, not in a recording of it"),
    );
    let side = Sidecar {
        acquisition: acq,
        source: "chirp".into(),
        truth: None,
        mics_m: None,
        orientation: None,
        channel: None,
        extra,
    };
    outs.write(&sp, |t| side.save(t))?;
    outs.commit()?;
    eprintln!(
        "wrote {} ({} chirps ({}) over {:.1} s, {:.2} s in all at {} Hz, 16-bit) and {}",
        a.output.display(),
        c.acquisition.n_chirps,
        a.waveform.name(),
        c.swipe_s(),
        n as f64 / fs,
        a.rate,
        sp.display()
    );
    eprintln!(
        "play it on the phone while recording, swipe as it plays, then `aim process` the recording"
    );
    Ok(a.output.clone())
}
