//! The one checked path (issue 33): every entry that images a recording (`aim process`, batch,
//! `--stream`, `aim capture --process`, the viewer, `eval`, `bench --trace`) gets its chain's
//! configuration from a [`Plan`]: the sidecar under the flags, validated, held to the limits, with
//! the same warnings; and the configuration it images with only from [`Plan::config`], which takes
//! the [`Checks`] of the recording (silence, band, noise, in-band share, the two-clock correction).
//! A chain may run ahead of the checks ([`Plan::config_ahead`]); its image stands only when the
//! checks changed nothing ([`Checks::reimage`] false: always so when the start is given).
use crate::app::recording_check::Checked;
use crate::cli::process::ProcessArgs;
use aim_audio::{AudioInfo, Sidecar};
use aim_dsp::geometry::Acquisition;
use aim_dsp::pipeline::Config;
use serde_json::{json, Value};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::Instant;

/// Clock offsets under this (ppm) are left alone: below a tenth of a sample over a swipe.
const CLOCK_MIN_PPM: f64 = 1.0;
/// Clock offsets over this (ppm) are refused: two audio clocks are within +-100 ppm or so.
const CLOCK_MAX_PPM: f64 = 1000.0;

/// A recording's acquisition and chain, before its checks.
pub struct Plan {
    trace: PathBuf,
    /// The acquisition as checked (sidecar or defaults under the flags, within the limits).
    pub acq: Acquisition,
    cfg: Config,
    /// The recording's sidecar, when it has one (its truth scores a simulated trace).
    pub sidecar: Option<Sidecar>,
    /// The warnings so far (encoder delay, the limits', no sidecar).
    pub warnings: Vec<String>,
}

/// What the checks of a recording said, for the report and the chain.
pub struct Checks {
    /// The report's `recording` object (codec, band, noise, room tail, the checks' own time).
    pub recording: Value,
    /// The report's `clock` object (ppm, corrected, the rate taken).
    pub clock: Value,
    /// Sync over the checked samples (None when it found no train), on their own time axis.
    pub sync: Option<aim_dsp::sync::SyncResult>,
    /// The checks' time, ms.
    pub check_ms: f64,
    /// The checks' warnings, in order.
    pub warnings: Vec<String>,
    /// True when the checks changed the chain's configuration (the clock correction): an image
    /// formed ahead of them ([`Plan::config_ahead`]) does not stand.
    pub reimage: bool,
}

/// What [`Plan::measure`] found (pure: it may run beside a chain), for [`Plan::apply`].
pub struct Measured {
    checked: Result<Checked, String>,
    warnings: Vec<String>,
    ms: f64,
}

/// The plan of `a.trace`: a recording at `fs` Hz of `frames` samples (`lossless`: not a lossy
/// codec's, whose priming delay moves the sidecar's start).
pub fn plan(a: &ProcessArgs, fs: f64, frames: usize, lossless: bool) -> Result<Plan, String> {
    let sidecar = Sidecar::load_for(&a.trace).map_err(|e| e.to_string())?;
    let mut warnings = Vec::new();
    let mut acq = sidecar
        .as_ref()
        .map(|s| s.acquisition.clone())
        .unwrap_or_default();
    acq.sample_rate = fs;
    if !lossless && a.acq.start_s.is_none() && acq.start_s.take().is_some() {
        // A codec's priming delay (AAC: 1024 to 2112 samples) is not always in the container:
        // the sidecar's start is the WAV's, so find it in the decoded samples instead.
        warnings.push(
            "encoder delay: the sidecar's start_s is the WAV's, ignored for lossy input; found by sync instead".into(),
        );
    }
    let no_sidecar = sidecar.is_none() && a.acq.start_s.is_none();
    // A capture's gaps (frames lost, silence in their place): the chain drops the chirps they touch.
    let lost = match &sidecar {
        Some(s) => s
            .gaps()
            .map_err(|e| format!("{}: {e}", a.trace.display()))?,
        None => Vec::new(),
    };
    // The chirps a capture found played off their slots: dropped as well.
    let off_slot = match &sidecar {
        Some(s) => s
            .off_slot()
            .map_err(|e| format!("{}: {e}", a.trace.display()))?,
        None => Vec::new(),
    };
    if let Some(e) = sidecar.as_ref().and_then(unmarked_off_slot) {
        // A capture from before the late chirps were listed: its direct path saw them, its
        // sidecar does not say which, and its start is given, so sync does not look.
        warnings.push(format!(
            "the capture found its chirps off their slots by up to {e:.0} samples (sidecar \
             extra.direct_path) but does not list which (no extra.off_slot): the chirps played \
             late are imaged at their nominal times, so the image may be wrong; capture again"
        ));
    }
    let mut p = plan_of(a, acq, frames, warnings)?;
    p.cfg.off_slot = off_slot;
    p.cfg.lost = lost
        .into_iter()
        .map(|(at, k)| {
            (
                usize::try_from(at).unwrap_or(usize::MAX),
                usize::try_from(k).unwrap_or(usize::MAX),
            )
        })
        .collect();
    if no_sidecar {
        p.warnings
            .push("no sidecar and no --start-s: acquisition defaults used".into());
    }
    p.sidecar = sidecar;
    Ok(p)
}

/// The plan of a recording whose acquisition is known without a sidecar (a live capture's: it
/// writes the sidecar when it ends), under `a`'s flags, for `frames` samples.
pub fn plan_of(
    a: &ProcessArgs,
    acq: Acquisition,
    frames: usize,
    mut warnings: Vec<String>,
) -> Result<Plan, String> {
    let acq = crate::app::process::acquisition(a, acq, frames, &mut warnings)?;
    let cfg = crate::cli::hiargs::config(a, acq.clone())?;
    Ok(Plan {
        trace: a.trace.clone(),
        acq,
        cfg,
        sidecar: None,
        warnings,
    })
}

impl Plan {
    /// True when the start is given (flag or sidecar): the checks cannot change the chain then.
    pub fn start_given(&self) -> bool {
        self.cfg.acq.start_s.is_some()
    }

    /// The configuration a chain may run with before the checks end (a stream, or beside the
    /// checks on another core); its image stands only when [`Checks::reimage`] is false.
    pub fn config_ahead(&self) -> &Config {
        &self.cfg
    }

    /// The configuration the side files complete (`--direct`'s recording, `--response`).
    pub fn config_mut(&mut self) -> &mut Config {
        &mut self.cfg
    }

    /// The configuration to image with, once the recording is checked.
    pub fn config(&self, _checked: &Checks) -> &Config {
        &self.cfg
    }

    /// Measures `rec`, the recording's samples from sample `offset` on (a stream's checks see a
    /// bounded part of it: [`Tail`]); writes nothing to the plan, so it may run beside a chain.
    pub fn measure(&self, rec: &[f64], offset: usize, info: &AudioInfo) -> Measured {
        let t = Instant::now();
        let mut acq = self.acq.clone();
        acq.start_s = acq.start_s.map(|s| s - offset as f64 / acq.sample_rate);
        let mut warnings = Vec::new();
        let checked = crate::app::recording_check::check(rec, &acq, info, &mut warnings);
        Measured {
            checked,
            warnings,
            ms: t.elapsed().as_secs_f64() * 1e3,
        }
    }

    /// The measurement's verdict: its refusal, or its warnings and the two-clock correction
    /// (without a given start the recorder's clock against the player's, from the fitted chirp
    /// period: its true rate is then fs (1 + ppm), every time downstream in the player's seconds).
    pub fn apply(&mut self, m: Measured) -> Result<Checks, String> {
        let Measured {
            checked,
            mut warnings,
            ms,
        } = m;
        let Checked {
            report: mut recording,
            clock_ppm,
            sync,
        } = checked?;
        let mut clock = json!({"ppm": clock_ppm, "corrected": false});
        let mut reimage = false;
        if let Some(ppm) = clock_ppm {
            if !self.start_given() && ppm.abs() >= CLOCK_MIN_PPM {
                if ppm.abs() > CLOCK_MAX_PPM {
                    return Err(format!(
                        "{}: the chirps come {ppm:.0} ppm off their period: more than +-{CLOCK_MAX_PPM:.0} ppm is not a clock offset (wrong --period-ms?)",
                        self.trace.display()
                    ));
                }
                self.cfg.acq.sample_rate *= 1.0 + ppm * 1e-6;
                reimage = true;
                clock =
                    json!({"ppm": ppm, "corrected": true, "sample_rate": self.cfg.acq.sample_rate});
                warnings.push(format!(
                    "two clocks: the recording runs {ppm:+.1} ppm against the playback; corrected (its rate taken as {:.3} Hz)",
                    self.cfg.acq.sample_rate
                ));
            }
        }
        recording["check_ms"] = json!(ms);
        Ok(Checks {
            recording,
            clock,
            sync,
            check_ms: ms,
            warnings,
            reimage,
        })
    }

    /// [`Plan::measure`] then [`Plan::apply`].
    pub fn check(
        &mut self,
        rec: &[f64],
        offset: usize,
        info: &AudioInfo,
    ) -> Result<Checks, String> {
        let m = self.measure(rec, offset, info);
        self.apply(m)
    }
}

/// The direct path's largest spacing error (samples) of a capture whose sidecar shows its chirps
/// off their slots without listing them: None when
/// they are listed (`extra.off_slot`), on their slots, or the sidecar is not a capture's.
/// Over [`aim_audio::sidecar::OFF_SLOT_SAMPLES`], the capture's own limit.
fn unmarked_off_slot(s: &Sidecar) -> Option<f64> {
    if s.extra.contains_key(aim_audio::sidecar::OFF_SLOT_KEY) {
        return None;
    }
    s.extra
        .get("direct_path")?
        .get("spacing_error_max_samples")?
        .as_f64()
        .filter(|&e| e > aim_audio::sidecar::OFF_SLOT_SAMPLES)
}

/// `lost` (the recording's lost samples) on the time axis of a part of it that starts at its
/// sample `offset`: what lay before the part is gone, what straddles its start is cut there.
pub fn shift_lost(lost: &[(usize, usize)], offset: usize) -> Vec<(usize, usize)> {
    lost.iter()
        .filter_map(|&(at, k)| {
            let end = at.saturating_add(k);
            (end > offset).then(|| (at.saturating_sub(offset), end - at.max(offset)))
        })
        .collect()
}

/// What a WAV read in chunks is, for the checks (the codec line of their report).
pub fn pcm_info(bytes: u64, frames: usize, fs: f64) -> AudioInfo {
    AudioInfo {
        codec: "pcm".into(),
        lossless: true,
        bit_rate: bytes as f64 * 8.0 / (frames as f64 / fs.max(1.0)).max(1e-9),
        skipped_packets: 0,
    }
}

/// The part of a stream the checks run on: the last samples up to a little after the train's
/// rows are complete (the train, the periods before it that sync searched, and two periods after
/// for the room's tail), so they hold whatever the recording's length: bounded by the acquisition.
pub struct Tail {
    buf: VecDeque<f64>,
    cap: usize,
    /// Samples dropped from the front (the first held one is the recording's sample `dropped`).
    dropped: usize,
    /// Samples taken after the rows are complete.
    after_len: usize,
    /// Samples still to take once the rows are complete (None before).
    after: Option<usize>,
}

impl Tail {
    /// Periods held before the train (the stream's sync looks back 12).
    const LEAD_PERIODS: usize = 16;
    /// Periods taken after the rows are complete (the room-tail check reads the one after the train).
    const AFTER_PERIODS: usize = 2;

    /// An empty tail for a train of this acquisition.
    pub fn new(acq: &Acquisition) -> Self {
        let period = (acq.period_s * acq.sample_rate).ceil() as usize;
        let after_len = Self::AFTER_PERIODS * period;
        Tail {
            buf: VecDeque::new(),
            cap: (acq.n_chirps + Self::LEAD_PERIODS) * period + after_len,
            dropped: 0,
            after_len,
            after: None,
        }
    }

    /// Takes a block; `complete`: the train's rows are in (the tail then takes two more periods
    /// and stops, so it keeps the train).
    pub fn push(&mut self, block: &[f64], complete: bool) {
        let take = self.after.map_or(block.len(), |n| n.min(block.len()));
        self.buf.extend(&block[..take]);
        match &mut self.after {
            Some(n) => *n -= take,
            None if complete => self.after = Some(self.after_len),
            None => {}
        }
        if self.buf.len() > self.cap {
            let d = self.buf.len() - self.cap;
            self.buf.drain(..d);
            self.dropped += d;
        }
    }

    /// Samples taken after the rows were complete (up to the two periods).
    pub fn taken_after(&self) -> usize {
        self.after.map_or(0, |n| self.after_len - n)
    }

    /// True once the tail holds what the checks need (the rows and the periods after them).
    pub fn full(&self) -> bool {
        self.after == Some(0)
    }

    /// The held samples and the recording's index of the first.
    pub fn samples(&mut self) -> (&[f64], usize) {
        (self.buf.make_contiguous(), self.dropped)
    }
}
