//! `[budget]`: the sound budget of a scene in dB, each term opt-in (issue 26).
//!
//! ```toml
//! [budget]
//! preset = "paper"        # fills every key left out with the paper's set-up (below)
//! speaker_dba = 49.0      # the chirp's A-weighted level at 0.5 m while it plays
//! surface_db = -5.0       # backscattering strength of a [[shape]]'s surface per m^2
//! mic_ein_dba = 31.0      # the microphone's self-noise (equivalent input noise), white
//! room_dba = 35.0         # the room's ambient noise, RC spectrum (-5 dB per octave band)
//! air = { temperature_c = 20.0, humidity_pct = 50.0 }   # ISO 9613-1 absorption
//! [[budget.source]]       # a noise source at its level, e.g. two people talking
//! clip = "speech"         # "speech" (built-in espeak-ng), "music" (synthetic) or a label
//! file = "x.ogg"          # a recording instead (see [`clip`]: aim decodes Vorbis, FLAC, WAV...)
//! dba = 62.0              # A-weighted level at at_m (default 1 m)
//! distance_m = 1.0        # from the device (default at_m)
//! ```
//!
//! Levels are what a sound meter reads, A-weighted (the paper's 49 dB of its chirp at 0.5 m and 35
//! dB of its lab were read by a phone's meter, whose weighting the paper does not state). Scale:
//! a unit scatterer of a scene is 1 cm^2 of a surface of backscattering strength `surface_db`
//! (default Lambert's law, 10 log10(1/pi) = -5.0 dB), so its echo at R is the speaker's level at
//! 1 m + surface_db - 40 dB - 40 log10(R); the simulator's unit echo 1 / R^2 fixes the rest.
//! `speaker_dba` and `surface_db` only set that scale (with no other term a budget changes
//! nothing but the level of `[room]` and `[[ambient]]`, which follow the speaker). The paper's
//! preset: speaker 49 dBA at 0.5 m, room 35 dBA (both the paper's, section 8.2), mic 31 dBA (ours:
//! the middle of MEMS microphones' 29-33 dBA), air 20 C, 50 % (ours), Lambert surface (ours).
pub mod air;
pub mod clip;
pub mod weighting;

use aim_dsp::geometry::Acquisition;
use air::AirSpec;
use rand::rngs::SmallRng;
use rand::SeedableRng;
use serde::Deserialize;
use weighting::{a_weight_power, a_weighted_fraction, shaped_noise, P_REF};

/// The `[budget]` table.
#[derive(Debug, Clone, Deserialize, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BudgetSpec {
    /// "paper": the keys left out take the paper's set-up (module doc).
    pub preset: Option<String>,
    /// The chirp's A-weighted level at 0.5 m while it plays (its RMS at full amplitude), dB.
    pub speaker_dba: Option<f64>,
    /// Backscattering strength of a shape's surface per m^2, dB (default Lambert, -5.0).
    pub surface_db: Option<f64>,
    /// The microphone's equivalent input noise, dBA (white; absent: none).
    pub mic_ein_dba: Option<f64>,
    /// The room's ambient noise, dBA (absent: none).
    pub room_dba: Option<f64>,
    /// Air absorption on every path (absent: none).
    pub air: Option<AirSpec>,
    /// Noise sources at their levels (`[[budget.source]]`).
    #[serde(rename = "source")]
    pub sources: Vec<SourceSpec>,
}

/// One `[[budget.source]]`.
#[derive(Debug, Clone, Deserialize, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SourceSpec {
    /// "speech" (the built-in espeak-ng clip) or "music" (the built-in synthetic piece); with
    /// `file`, a label.
    pub clip: String,
    /// A recording instead of the built-in clip: any format the caller's decoder reads
    /// ([`BudgetSpec::decode_files`]; aim's commands decode Ogg Vorbis, FLAC, MP3 and WAV of any
    /// depth), else a 16-bit PCM WAV.
    pub file: Option<String>,
    /// Its A-weighted level at `at_m`, dB.
    pub dba: f64,
    /// Where `dba` holds, m (default 1).
    pub at_m: Option<f64>,
    /// The source's distance from the device, m (default `at_m`).
    pub distance_m: Option<f64>,
    /// `file` decoded by [`BudgetSpec::decode_files`] (not a scene key).
    #[serde(skip)]
    pub decoded: Option<clip::Clip>,
}

/// Lambert's law: backscattering strength 10 log10(1 / pi) dB per m^2.
pub const LAMBERT_DB: f64 = -4.971_498_726_941_338;

/// A budget with every term resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Budget {
    /// The chirp's A-weighted level at 0.5 m, dB.
    pub speaker_dba: f64,
    /// Surface backscattering strength, dB per m^2.
    pub surface_db: f64,
    /// Mic self-noise, dBA.
    pub mic_ein_dba: Option<f64>,
    /// Room ambient, dBA.
    pub room_dba: Option<f64>,
    /// The atmosphere.
    pub air: Option<AirSpec>,
    /// Noise sources.
    pub sources: Vec<SourceSpec>,
}

impl BudgetSpec {
    /// The files the sources name, in order.
    pub fn files(&self) -> impl Iterator<Item = &str> {
        self.sources.iter().filter_map(|s| s.file.as_deref())
    }

    /// Decodes every source's `file` with `decode` (once per file of this budget) and keeps the
    /// samples in the source; the error names the source's file.
    pub fn decode_files(&mut self, decode: clip::Decoder) -> Result<(), String> {
        for i in 0..self.sources.len() {
            let Some(f) = self.sources[i].file.clone() else {
                continue;
            };
            if self.sources[i].decoded.is_some() {
                continue;
            }
            let same = self.sources[..i]
                .iter()
                .find(|s| s.file.as_deref() == Some(f.as_str()))
                .and_then(|s| s.decoded.clone());
            let c = match same {
                Some(c) => c,
                None => {
                    let (rate, ch) = decode(std::path::Path::new(&f))
                        .map_err(|e| format!("[[budget.source]] {e}"))?;
                    clip::Clip::mono(rate, &ch)
                        .map_err(|e| format!("[[budget.source]] {f}: {e}"))?
                }
            };
            self.sources[i].decoded = Some(c);
        }
        Ok(())
    }

    /// Fills the preset and checks every value; one line naming the key.
    pub fn resolve(&self) -> Result<Budget, String> {
        let paper = match self.preset.as_deref() {
            None => false,
            Some("paper") => true,
            Some(p) => return Err(format!("[budget] preset must be \"paper\", got \"{p}\"")),
        };
        let pick = |v: Option<f64>, p: f64| v.or(paper.then_some(p));
        let b = Budget {
            speaker_dba: pick(self.speaker_dba, 49.0)
                .ok_or("[budget] needs speaker_dba (or preset = \"paper\")")?,
            surface_db: self.surface_db.unwrap_or(LAMBERT_DB),
            mic_ein_dba: pick(self.mic_ein_dba, 31.0),
            room_dba: pick(self.room_dba, 35.0),
            air: self.air.or(paper.then_some(AirSpec {
                temperature_c: 20.0,
                humidity_pct: 50.0,
                pressure_kpa: 101.325,
            })),
            sources: self.sources.clone(),
        };
        let level = |k: &str, v: f64| {
            if v.is_finite() && (-50.0..=150.0).contains(&v) {
                Ok(())
            } else {
                Err(format!("[budget] {k} = {v}: must be within -50 to 150 dB"))
            }
        };
        level("speaker_dba", b.speaker_dba)?;
        level("surface_db", b.surface_db)?;
        b.mic_ein_dba.map_or(Ok(()), |v| level("mic_ein_dba", v))?;
        b.room_dba.map_or(Ok(()), |v| level("room_dba", v))?;
        if let Some(a) = &b.air {
            a.validate()?;
        }
        for s in &b.sources {
            level("source.dba", s.dba)?;
            if s.file.is_none() && !matches!(s.clip.as_str(), "speech" | "music") {
                return Err(format!(
                    "[[budget.source]] clip must be \"speech\" or \"music\" (or give a file), got \"{}\"",
                    s.clip
                ));
            }
            for (k, v) in [("at_m", s.at_m), ("distance_m", s.distance_m)] {
                if let Some(v) = v {
                    if !(v.is_finite() && v > 0.0 && v <= 50.0) {
                        return Err(format!(
                            "[[budget.source]] {k} = {v}: must be within 0 to 50 m"
                        ));
                    }
                }
            }
        }
        Ok(b)
    }
}

/// Mean A-weighting power gain over [f0, f1] (a chirp's flat spectrum), by a 1 Hz grid.
fn band_weight(f0: f64, f1: f64) -> f64 {
    let n = (f1 - f0).max(1.0).round() as usize;
    (0..n)
        .map(|i| a_weight_power(f0 + (i as f64 + 0.5) * (f1 - f0) / n as f64))
        .sum::<f64>()
        / n as f64
}

/// A-weighted fraction of noise with power spectral density `psd` sampled at `fs` (a 1 Hz grid
/// up to fs / 2).
fn psd_weight(psd: &dyn Fn(f64) -> f64, fs: f64) -> f64 {
    let n = (fs / 2.0).round() as usize;
    let (mut w, mut all) = (0.0, 0.0);
    for i in 0..n {
        let f = i as f64 + 0.5;
        let p = psd(f);
        w += p * a_weight_power(f);
        all += p;
    }
    w / all
}

/// The room's noise spectrum: the room criterion's (ANSI S12.2) neutral shape, octave-band levels
/// falling 5 dB per octave, i.e. a density proportional to f^-2.66; flat below 31.5 Hz, nothing
/// under 16 Hz.
pub fn room_psd(f: f64) -> f64 {
    if f < 16.0 {
        return 0.0;
    }
    let beta = -5.0 / (10.0 * 2f64.log10()) - 1.0;
    (f.max(31.5) / 1000.0).powf(beta)
}

impl Budget {
    /// The speaker's flat (unweighted) RMS pressure at 1 m during a chirp, Pa.
    pub fn speaker_pa_at_1m(&self, acq: &Acquisition) -> f64 {
        let a = P_REF * 10f64.powf(self.speaker_dba / 20.0);
        0.5 * a / band_weight(acq.chirp.f0, acq.chirp.f1).sqrt()
    }

    /// The amplitude of a unit scatterer's echo at 1 m over the speaker's level there: the
    /// reflection of 1 cm^2 of the surface.
    fn unit_reflection(&self) -> f64 {
        10f64.powf((self.surface_db - 40.0) / 20.0)
    }

    /// The speaker's chirp amplitude at 1 m in the simulator's units (a unit scatterer at R
    /// echoes 1 / R^2).
    pub fn speaker_at_1m(&self) -> f64 {
        1.0 / self.unit_reflection()
    }

    /// Simulator units per pascal (RMS to RMS).
    pub fn units_per_pa(&self, acq: &Acquisition) -> f64 {
        self.speaker_at_1m() / (core::f64::consts::SQRT_2 * self.speaker_pa_at_1m(acq))
    }

    /// The echo's flat level of a unit scatterer at `r` m, dB SPL (for reports and tests).
    pub fn unit_echo_db(&self, acq: &Acquisition, r: f64) -> f64 {
        20.0 * (self.speaker_pa_at_1m(acq) * self.unit_reflection() / (r * r) / P_REF).log10()
    }

    /// Applies the air absorption of the echoes' round trip to the echo render `echoes` (every
    /// echo filtered as if it travelled 2 r0: across the window's +-0.125 m, +-0.15 dB at 22 kHz).
    pub fn absorb_echoes(&self, acq: &Acquisition, echoes: &mut [f64]) {
        if let Some(a) = &self.air {
            a.apply(echoes, acq.sample_rate, 2.0 * acq.range_m);
        }
    }

    /// Adds the acoustic noise (room ambient and the sources) as the microphone hears it.
    pub fn add_acoustic(
        &self,
        acq: &Acquisition,
        seed: u64,
        out: &mut [f64],
    ) -> Result<(), String> {
        let k = self.units_per_pa(acq);
        let fs = acq.sample_rate;
        if let Some(l) = self.room_dba {
            let mut rng = SmallRng::seed_from_u64(seed ^ 0x726f_6f6d_6e6f_6973);
            let x = shaped_noise(out.len(), fs, room_psd, &mut rng);
            let g = k * P_REF * 10f64.powf(l / 20.0) / psd_weight(&room_psd, fs).sqrt();
            out.iter_mut().zip(&x).for_each(|(o, v)| *o += g * v);
        }
        for (i, s) in self.sources.iter().enumerate() {
            let mut rng = SmallRng::seed_from_u64(seed ^ 0x736f_7572_6365_0000 ^ i as u64);
            let mut x = match &s.decoded {
                Some(c) => {
                    crate::ambient::looped_resampled(&c.samples, c.rate, fs, out.len(), &mut rng)
                }
                // Not decoded by a caller: the simulator's own 16-bit WAV reader.
                None => crate::ambient::clip(&s.clip, s.file.as_deref(), acq, out.len(), &mut rng)
                    .map_err(|e| match &s.file {
                        Some(_) => format!("{e} (other formats: BudgetSpec::decode_files)"),
                        None => e,
                    }),
            }
            .map_err(|e| format!("[[budget.source]] {e}"))?;
            let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
            let q = a_weighted_fraction(&x, fs);
            if rms == 0.0 || q == 0.0 {
                return Err("[[budget.source]] the clip is silent".into());
            }
            let at = s.at_m.unwrap_or(1.0);
            let d = s.distance_m.unwrap_or(at);
            let g = k * P_REF * 10f64.powf(s.dba / 20.0) / q.sqrt() * at / d / rms;
            x.iter_mut().for_each(|v| *v *= g);
            if let Some(a) = &self.air {
                a.apply(&mut x, fs, d - at);
            }
            out.iter_mut().zip(&x).for_each(|(o, v)| *o += v);
        }
        Ok(())
    }

    /// Adds the microphone's self-noise (after the acoustic response: it is the mic's own).
    pub fn add_mic(&self, acq: &Acquisition, seed: u64, out: &mut [f64]) {
        if let Some(l) = self.mic_ein_dba {
            let fs = acq.sample_rate;
            let mut rng = SmallRng::seed_from_u64(seed ^ 0x6d69_6365_696e);
            let flat = |_: f64| 1.0;
            let x = shaped_noise(out.len(), fs, flat, &mut rng);
            let g = self.units_per_pa(acq) * P_REF * 10f64.powf(l / 20.0)
                / psd_weight(&flat, fs).sqrt();
            out.iter_mut().zip(&x).for_each(|(o, v)| *o += g * v);
        }
    }
}

#[cfg(test)]
mod tests;
