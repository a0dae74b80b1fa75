//! Device presets for `--device NAME`: the speaker-to-mic geometry of typical phones and laptops,
//! from the built-in `crates/aim-audio/devices.toml` and a user file that adds to or overrides it.
use crate::wav::AudioError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The built-in table (each number cites its source in the file).
pub const BUILTIN: &str = include_str!("../devices.toml");

/// Most input channels a capture opens, when a preset names that many mics (a laptop's array,
/// a USB interface), and most mics a preset may name: 8, as many as a simulated scene's mics
/// (`aim_sim::limits::MAX_MICS`).
pub const MAX_INPUT_CHANNELS: u16 = 8;

/// One device's geometry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// What the device is.
    #[serde(default)]
    pub description: String,
    /// Mic relative to the default speaker (x along the swipe, y in range), m.
    pub mic_offset_m: [f64; 2],
    /// Mic relative to the left speaker, when the device has two.
    #[serde(default)]
    pub left: Option<[f64; 2]>,
    /// Mic relative to the right speaker.
    #[serde(default)]
    pub right: Option<[f64; 2]>,
    /// Where the numbers come from.
    pub source: String,
    /// Each mic in 3-D relative to the default speaker, (x, y, z) m (x along the swipe, y
    /// towards the object, z up), in the order the device gives its input channels, held
    /// upright (a phone's long side vertical; a laptop as it stands).
    #[serde(default)]
    pub mics_m: Option<Vec<[f64; 3]>>,
    /// The same with the device turned landscape (a phone's long side along the swipe).
    #[serde(default)]
    pub mics_landscape_m: Option<Vec<[f64; 3]>>,
    /// Where the 3-D numbers come from (published dimensions; an estimate says so).
    #[serde(default)]
    pub mics_source: Option<String>,
}

/// How the device is held, for its mics' 3-D positions (written to the sidecar).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Orientation {
    /// A phone's long side vertical: its top and bottom mics one above the other (a height
    /// baseline); a laptop as it stands.
    #[default]
    Upright,
    /// A phone's long side along the swipe: its mics side by side along x (no height baseline).
    Landscape,
}

impl Orientation {
    /// Its name as the flag and the sidecar spell it.
    pub fn name(self) -> &'static str {
        match self {
            Orientation::Upright => "upright",
            Orientation::Landscape => "landscape",
        }
    }
}

impl Preset {
    /// The offset for a speaker choice: left/right when the preset has them, else the default.
    pub fn offset(&self, speaker: Speaker) -> [f64; 2] {
        match speaker {
            Speaker::Left => self.left.unwrap_or(self.mic_offset_m),
            Speaker::Right => self.right.unwrap_or(self.mic_offset_m),
            Speaker::Both => self.mic_offset_m,
        }
    }

    /// Each mic's 3-D position relative to the speaker `speaker` with the device held
    /// `orientation`; None when the preset gives none for that orientation. Another speaker
    /// than the default moves every mic by the difference of the two offsets (in x and y; the
    /// speakers are taken at one height).
    pub fn mics(&self, orientation: Orientation, speaker: Speaker) -> Option<Vec<[f64; 3]>> {
        let list = match orientation {
            Orientation::Upright => self.mics_m.as_ref(),
            Orientation::Landscape => self.mics_landscape_m.as_ref(),
        }?;
        let (d, o) = (self.mic_offset_m, self.offset(speaker));
        Some(
            list.iter()
                .map(|m| [m[0] - d[0] + o[0], m[1] - d[1] + o[1], m[2]])
                .collect(),
        )
    }
}

#[derive(Debug, Deserialize)]
struct File {
    #[serde(default)]
    device: BTreeMap<String, Preset>,
}

fn parse(text: &str, what: &str) -> Result<BTreeMap<String, Preset>, AudioError> {
    let f: File = toml::from_str(text).map_err(|e| {
        AudioError(format!(
            "{what}: not a valid device table ({})",
            e.message()
        ))
    })?;
    for (name, p) in &f.device {
        let all = [Some(p.mic_offset_m), p.left, p.right];
        let mics = [&p.mics_m, &p.mics_landscape_m];
        if all
            .iter()
            .flatten()
            .flatten()
            .chain(mics.iter().copied().flatten().flatten().flatten())
            .any(|v| !v.is_finite() || v.abs() > 2.0)
        {
            return Err(AudioError(format!(
                "{what}: device '{name}': offsets must be finite metres within 2 m"
            )));
        }
        let most = usize::from(MAX_INPUT_CHANNELS);
        if mics
            .iter()
            .copied()
            .flatten()
            .any(|m| m.is_empty() || m.len() > most)
        {
            return Err(AudioError(format!(
                "{what}: device '{name}': mics_m lists 1 to {most} mics (one per input channel)"
            )));
        }
        if (p.mics_m.is_some() || p.mics_landscape_m.is_some()) && p.mics_source.is_none() {
            return Err(AudioError(format!(
                "{what}: device '{name}': mics_m needs mics_source (where the numbers come from)"
            )));
        }
    }
    Ok(f.device)
}

/// The user's file: `explicit`, else $AIM_DEVICES, else ~/.config/aim/devices.toml when it exists.
fn user_file(explicit: Option<&Path>) -> Option<PathBuf> {
    if let Some(p) = explicit {
        return Some(p.to_path_buf());
    }
    if let Some(p) = std::env::var_os("AIM_DEVICES") {
        return Some(PathBuf::from(p));
    }
    let home = std::env::var_os("HOME")?;
    let p = Path::new(&home).join(".config/aim/devices.toml");
    p.exists().then_some(p)
}

/// Every preset: the built-in table, then the user's file on top.
pub fn load(explicit: Option<&Path>) -> Result<BTreeMap<String, Preset>, AudioError> {
    let mut all = parse(BUILTIN, "the built-in device table")?;
    if let Some(p) = user_file(explicit) {
        let text = crate::limits::read_text(&p, "device table")?;
        all.extend(parse(&text, &p.display().to_string())?);
    }
    Ok(all)
}

/// One preset by name, with the known names in the error.
pub fn find(name: &str, explicit: Option<&Path>) -> Result<Preset, AudioError> {
    let all = load(explicit)?;
    all.get(name).cloned().ok_or_else(|| {
        let names: Vec<&str> = all.keys().map(String::as_str).collect();
        AudioError(format!(
            "--device '{name}' is not a known device (known: {})",
            names.join(", ")
        ))
    })
}

/// Which loudspeaker plays the chirps. With both, the geometry is that of the one the mic offset
/// was measured from (docs/phone.md): two sources 20 to 30 cm apart smear the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Speaker {
    /// Every output channel plays (mono devices always do).
    #[default]
    Both,
    /// Channel 0 only.
    Left,
    /// Channel 1 only.
    Right,
}

impl Speaker {
    /// The one output channel that plays, None for all.
    pub fn channel(self) -> Option<usize> {
        match self {
            Speaker::Both => None,
            Speaker::Left => Some(0),
            Speaker::Right => Some(1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_table_parses_and_every_entry_cites_a_source() {
        let all = parse(BUILTIN, "builtin").unwrap();
        assert!(all.len() >= 4);
        for (n, p) in &all {
            assert!(p.source.len() > 10, "{n} has no source");
        }
        assert_eq!(all["galaxy-s7"].mic_offset_m, [0.005, 0.0]);
        assert_eq!(all["laptop-13"].offset(Speaker::Right), [-0.12, 0.0]);
        // Phones give both orientations with a source; the imaging mic (channel 0) upright is
        // the 2-D offset's mic, and upright the phone's mics are a height baseline.
        for n in ["galaxy-s7", "pixel-7"] {
            let p = &all[n];
            let up = p.mics(Orientation::Upright, Speaker::Both).unwrap();
            let land = p.mics(Orientation::Landscape, Speaker::Both).unwrap();
            assert!(p.mics_source.as_ref().is_some_and(|s| s.len() > 10), "{n}");
            assert_eq!(up.len(), 2, "{n}");
            assert_eq!([up[0][0], up[0][1]], p.mic_offset_m, "{n}");
            assert!(
                up[1][2] - up[0][2] > 0.1,
                "{n}: upright is a height baseline"
            );
            assert!(
                (land[1][2] - land[0][2]).abs() < 0.01,
                "{n}: landscape is not"
            );
        }
        // Another speaker moves every mic by the offsets' difference.
        let l = &all["laptop-13"];
        let both = l.mics(Orientation::Upright, Speaker::Both).unwrap();
        let right = l.mics(Orientation::Upright, Speaker::Right).unwrap();
        for (b, r) in both.iter().zip(&right) {
            assert!(
                (b[0] - r[0] - 0.24).abs() < 1e-12 && b[2] == r[2],
                "{b:?} {r:?}"
            );
        }
    }

    #[test]
    fn user_file_overrides_and_bad_files_are_errors() {
        let d = std::env::temp_dir().join(format!("aim-presets-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("mine.toml");
        std::fs::write(
            &f,
            "[device.mine]\nmic_offset_m = [0.2, 0.05]\nsource = \"ruler, 2026-12-15\"\n\
             [device.galaxy-s7]\nmic_offset_m = [0.006, 0.0]\nsource = \"my ruler\"\n",
        )
        .unwrap();
        assert_eq!(find("mine", Some(&f)).unwrap().mic_offset_m, [0.2, 0.05]);
        assert_eq!(
            find("galaxy-s7", Some(&f)).unwrap().mic_offset_m,
            [0.006, 0.0]
        );
        let e = find("nope", Some(&f)).unwrap_err().0;
        assert!(e.contains("known:") && e.contains("laptop-13"), "{e}");
        std::fs::write(&f, "[device.x]\nmic_offset_m = [9.0, 0]\nsource = \"s\"\n").unwrap();
        assert!(find("x", Some(&f)).unwrap_err().0.contains("within 2 m"));
        std::fs::write(
            &f,
            "[device.x]\nmic_offset_m = [0, 0]\nsource = \"s\"\nmics_m = [[0, 0, 0]]\n",
        )
        .unwrap();
        assert!(find("x", Some(&f)).unwrap_err().0.contains("mics_source"));
        std::fs::write(
            &f,
            "[device.x]\nmic_offset_m = [0, 0]\nsource = \"s\"\nmics_source = \"r\"\nmics_m = []\n",
        )
        .unwrap();
        assert!(find("x", Some(&f)).unwrap_err().0.contains("1 to 8 mics"));
        std::fs::write(&f, "not toml [").unwrap();
        assert!(find("x", Some(&f))
            .unwrap_err()
            .0
            .contains("not a valid device table"));
    }
}
