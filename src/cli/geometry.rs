//! The speaker-to-mic geometry flags every geometry-taking command shares: `--mic-offset X,Y`,
//! `--device NAME` (a preset of crates/aim-audio/devices.toml or a user file), `--speaker left|right|both`.
use aim_audio::presets::Orientation;
use aim_audio::Speaker;
use std::path::PathBuf;

/// Which loudspeaker plays, on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum SpeakerArg {
    /// Every output channel (a mono device always).
    #[default]
    Both,
    /// Output channel 0 only.
    Left,
    /// Output channel 1 only.
    Right,
}

impl From<SpeakerArg> for Speaker {
    fn from(s: SpeakerArg) -> Speaker {
        match s {
            SpeakerArg::Both => Speaker::Both,
            SpeakerArg::Left => Speaker::Left,
            SpeakerArg::Right => Speaker::Right,
        }
    }
}

/// Geometry flags: an explicit offset wins over a device preset, which wins over the sidecar.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct GeometryArgs {
    /// Mic position relative to the speaker, X,Y in m (X along the swipe, Y towards the object),
    /// e.g. 0.30,0 for a laptop [default: the sidecar's, else 0,0].
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    pub mic_offset: Option<String>,
    /// Device preset for the mic offset (docs/phone.md; e.g. galaxy-s7, laptop-13).
    #[arg(long, value_name = "NAME")]
    pub device: Option<String>,
    /// Device table that adds to the built-in presets [default: $AIM_DEVICES, else
    /// ~/.config/aim/devices.toml when present].
    #[arg(long, value_name = "FILE")]
    pub devices: Option<PathBuf>,
    /// Which loudspeaker plays (capture), or played (the preset's left/right geometry).
    #[arg(long, value_enum, default_value_t = SpeakerArg::Both)]
    pub speaker: SpeakerArg,
    /// How the --device was held, for its mics' 3-D positions (the sidecar's mics_m; the
    /// height map): upright (a phone's long side vertical) or landscape.
    #[arg(long, value_enum, default_value_t = OrientationArg::Upright)]
    pub orientation: OrientationArg,
}

/// A preset's mics (x, y, z per input channel, m) and how the device is held.
pub type PresetMics = (Vec<[f64; 3]>, Orientation);

/// `--orientation` on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum OrientationArg {
    /// A phone's long side vertical: its two mics one above the other.
    #[default]
    Upright,
    /// A phone's long side along the swipe.
    Landscape,
}

impl From<OrientationArg> for Orientation {
    fn from(o: OrientationArg) -> Orientation {
        match o {
            OrientationArg::Upright => Orientation::Upright,
            OrientationArg::Landscape => Orientation::Landscape,
        }
    }
}

impl GeometryArgs {
    /// The mic offset these flags name, None when they name none.
    pub fn mic_offset(&self) -> Result<Option<[f64; 2]>, String> {
        if let Some(s) = &self.mic_offset {
            return aim_dsp::geometry::parse_mic_offset(s)
                .map(Some)
                .map_err(|e| e.to_string());
        }
        match &self.device {
            Some(name) => aim_audio::presets::find(name, self.devices.as_deref())
                .map(|p| Some(p.offset(self.speaker.into())))
                .map_err(|e| e.to_string()),
            None => Ok(None),
        }
    }

    /// The --device preset's 3-D mics for the chosen orientation and speaker; None without a
    /// --device or when the preset gives none for that orientation (a user's table may not).
    pub fn mics(&self) -> Result<Option<PresetMics>, String> {
        let Some(name) = &self.device else {
            return Ok(None);
        };
        let p = aim_audio::presets::find(name, self.devices.as_deref()).map_err(|e| e.0)?;
        let o: Orientation = self.orientation.into();
        Ok(p.mics(o, self.speaker.into()).map(|m| (m, o)))
    }
}
