//! The JSON sidecar beside a trace (`trace.json` for `trace.wav`): acquisition parameters and,
//! for simulated traces, the ground truth. `aim process` reads it when present.
use crate::wav::AudioError;
use aim_dsp::geometry::{Acquisition, Window};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Everything a trace carries besides its samples.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Sidecar {
    /// How the trace was taken.
    pub acquisition: Acquisition,
    /// Where it came from ("simulate", "capture", ...).
    pub source: String,
    /// Ground truth of a simulated trace.
    pub truth: Option<Truth>,
    /// Each channel's microphone, (x, y, z) relative to the speaker, m (x along the swipe, y
    /// towards the object, z up), for a recording of several mics: what the two-mic height map
    /// (docs/height.md) is formed with when `--mic-positions` is not given.
    pub mics_m: Option<Vec<[f64; 3]>>,
    /// How the device was held when `mics_m` came from a preset (upright or landscape).
    pub orientation: Option<crate::presets::Orientation>,
    /// The channel `aim process` images when `--channel` is not given (a capture's `--channel`),
    /// 0-based; None is channel 0.
    pub channel: Option<usize>,
    /// Free-form extra fields (devices, stream delay, scene name, ...).
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// Ground truth of a simulated scene.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Truth {
    /// The window the mask covers.
    pub window: Option<Window>,
    /// File name (beside the sidecar) of the float32 .npy object mask over `window`.
    pub mask_npy: Option<String>,
    /// Named point targets or shape centres, (x, y) in m.
    pub points: Vec<[f64; 2]>,
    /// True speaker (x, y, z) of every chirp, m.
    pub positions: Vec<[f64; 3]>,
    /// The shape names in the scene.
    pub shapes: Vec<String>,
    /// Number of scatterers simulated.
    pub scatterers: usize,
}

/// The key of `extra` listing a recording's gaps ([`Sidecar::gaps`]).
pub const GAPS_KEY: &str = "gaps";

/// The key of `extra` listing the chirps a capture found off their slots ([`Sidecar::off_slot`]).
pub const OFF_SLOT_KEY: &str = "off_slot";

/// Largest offset of a chirp's direct path from its slot (samples) a capture takes as on it: one
/// capture's own clock gives 0, a starved output plays the chirps after it late (4.4 ms measured).
pub const OFF_SLOT_SAMPLES: f64 = 2.0;

/// The sidecar path for a trace: same stem, `.json`.
pub fn sidecar_path(trace: &Path) -> PathBuf {
    trace.with_extension("json")
}

impl Sidecar {
    /// Reads the sidecar beside `trace` if there is one.
    pub fn load_for(trace: &Path) -> Result<Option<Sidecar>, AudioError> {
        let p = sidecar_path(trace);
        if !p.exists() {
            return Ok(None);
        }
        let text = crate::limits::read_text(&p, "sidecar")?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| AudioError(format!("{}: not a valid sidecar ({e})", p.display())))
    }

    /// Writes the sidecar beside `trace`.
    pub fn save_for(&self, trace: &Path) -> Result<PathBuf, AudioError> {
        let p = sidecar_path(trace);
        self.save(&p)?;
        Ok(p)
    }

    /// The recording's gaps (`extra.gaps`, written by a capture): (first frame lost, frames),
    /// each held as silence in the WAV. None listed is no gap; a list that is not one of
    /// `{"at_frame": whole number, "frames": whole number}` is an error (its message names the key).
    pub fn gaps(&self) -> Result<Vec<(u64, u64)>, String> {
        let Some(v) = self.extra.get(GAPS_KEY) else {
            return Ok(Vec::new());
        };
        let bad = || {
            format!(
                "sidecar extra.{GAPS_KEY}: must list {{\"at_frame\": N, \"frames\": N}} with whole numbers (got {})",
                v.to_string().chars().take(60).collect::<String>()
            )
        };
        let list = v.as_array().ok_or_else(bad)?;
        list.iter()
            .map(|g| {
                let at = g.get("at_frame").and_then(|x| x.as_u64());
                let k = g.get("frames").and_then(|x| x.as_u64());
                match (at, k) {
                    (Some(a), Some(k)) => Ok((a, k)),
                    _ => Err(bad()),
                }
            })
            .collect()
    }

    /// The chirps played off their slots (`extra.off_slot`, written by a capture whose output ran
    /// late): their numbers, counted from the sidecar's `start_s`. None listed is none; a list
    /// that is not one of `{"chirp": whole number, "samples": number}` is an error naming the key.
    pub fn off_slot(&self) -> Result<Vec<usize>, String> {
        let Some(v) = self.extra.get(OFF_SLOT_KEY) else {
            return Ok(Vec::new());
        };
        let bad = || {
            format!(
                "sidecar extra.{OFF_SLOT_KEY}: must list {{\"chirp\": N, \"samples\": X}} with whole chirp numbers (got {})",
                v.to_string().chars().take(60).collect::<String>()
            )
        };
        let list = v.as_array().ok_or_else(bad)?;
        list.iter()
            .map(|g| {
                let c = g.get("chirp").and_then(|x| x.as_u64());
                let d = g.get("samples").and_then(|x| x.as_f64());
                match (c, d) {
                    (Some(c), Some(d)) if d.is_finite() => {
                        Ok(usize::try_from(c).unwrap_or(usize::MAX))
                    }
                    _ => Err(bad()),
                }
            })
            .collect()
    }

    /// Writes the sidecar to `path` itself.
    pub fn save(&self, path: &Path) -> Result<(), AudioError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| AudioError(e.to_string()))?;
        std::fs::write(path, text).map_err(|e| AudioError(format!("{}: {e}", path.display())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aim_dsp::chirp::Waveform;

    /// A sidecar gives back the very numbers written: the capture's start and stream delay are
    /// compared with the alignment's to the bit (3309.2410640793278 came back one ulp off before
    /// serde_json parsed floats exactly).
    #[test]
    fn numbers_round_trip_to_the_bit() {
        let dir = std::env::temp_dir().join(format!("aim_sidecar_f64_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let trace = dir.join("t.wav");
        let mut x: u64 = 12345;
        for v in [3309.2410640793278, 0.2 + 1234.5 / 44_100.0]
            .into_iter()
            .chain((0..2000).map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (x >> 11) as f64 / (1u64 << 53) as f64 * 48_000.0
            }))
        {
            let mut s = Sidecar::default();
            s.acquisition.start_s = Some(v);
            s.extra.insert("delay".into(), serde_json::json!(v));
            s.save_for(&trace).unwrap();
            let back = Sidecar::load_for(&trace).unwrap().unwrap();
            assert_eq!(back.acquisition.start_s, Some(v));
            assert_eq!(back.extra["delay"], v, "{v:e}");
        }
    }

    #[test]
    fn the_waveform_round_trips_and_an_old_sidecar_means_up() {
        let dir = std::env::temp_dir().join(format!("aim_sidecar_wf_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let trace = dir.join("t.wav");
        let mut s = Sidecar::default();
        s.acquisition.waveform = Waveform::UpDown;
        let p = s.save_for(&trace).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains("\"waveform\": \"updown\""), "{text}");
        let back = Sidecar::load_for(&trace).unwrap().unwrap();
        assert_eq!(back.acquisition.waveform, Waveform::UpDown);
        // A sidecar written before the field existed.
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["acquisition"].as_object_mut().unwrap().remove("waveform");
        let old = serde_json::to_string_pretty(&v).unwrap();
        assert!(!old.contains("waveform"), "{old}");
        std::fs::write(&p, old).unwrap();
        let back = Sidecar::load_for(&trace).unwrap().unwrap();
        assert_eq!(back.acquisition.waveform, Waveform::Up);
        // An unknown schedule is an error naming the file, not a panic.
        std::fs::write(&p, text.replace("updown", "sideways")).unwrap();
        let e = Sidecar::load_for(&trace).unwrap_err();
        assert!(e.0.contains("not a valid sidecar"), "{}", e.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `extra.off_slot` gives back its chirp numbers; none listed is none; a malformed entry (a
    /// negative or fractional chirp, no offset) is an error naming the key.
    #[test]
    fn off_slot_chirps_are_read_or_refused() {
        let mut s = Sidecar::default();
        assert_eq!(s.off_slot(), Ok(vec![]));
        s.extra.insert(
            OFF_SLOT_KEY.into(),
            serde_json::json!([{"chirp": 21, "samples": 210.0}, {"chirp": 22, "samples": 209.6}]),
        );
        assert_eq!(s.off_slot(), Ok(vec![21, 22]));
        for bad in [
            serde_json::json!([{"chirp": -1, "samples": 3.0}]),
            serde_json::json!([{"chirp": 2.5, "samples": 3.0}]),
            serde_json::json!([{"chirp": 2}]),
            serde_json::json!({"chirp": 2, "samples": 3.0}),
        ] {
            s.extra.insert(OFF_SLOT_KEY.into(), bad.clone());
            let e = s.off_slot().unwrap_err();
            assert!(e.contains("extra.off_slot"), "{bad}: {e}");
        }
    }
}
