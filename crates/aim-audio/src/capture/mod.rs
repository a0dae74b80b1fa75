//! Live capture: play the chirp train on an output device while recording an input device with
//! cpal, write the recording to a WAV as it arrives, then align it on the direct path and write the
//! sidecar (`source: "capture"`, `start_s` = measured emission time of the first chirp). Both are
//! written under temporary names and renamed into place when the capture ends (module `staged`).
//!
//! Two streams, because cpal 0.18 has no duplex stream with one clock: the input starts first, the
//! output once audio flows, and the correlation with the chirp tells afterwards how far apart they
//! ran. The capture stops on a frame count, never on wall-clock time (docs/architecture.md section 8).
pub mod align;
pub mod devices;
pub mod signal;
pub mod staged;
pub mod stream;
pub mod timeline;
pub mod writer;

use crate::capture::align::{align, Alignment};
use crate::capture::devices::{device_id, device_name, find_device, CaptureError, Direction};
use crate::capture::staged::{commit_all, Staged};
use crate::capture::stream::{
    input_stream, instant_diff_s, negotiate, output_stream, Chosen, StreamShared,
};
use crate::capture::writer::{spawn_writer, WriterState};
use crate::sidecar::{Sidecar, OFF_SLOT_SAMPLES};
use crate::wav::read_wav;
use aim_dsp::chirp::chirp_train_with;
use aim_dsp::geometry::Acquisition;
use cpal::traits::StreamTrait;
use serde_json::{json, Map, Value};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The nominal swipe speed at the default 100 ms period, m/s: 25 cm in 5 s, as in the paper.
/// With another period the hand moves the same 5 mm per chirp ([`CaptureConfig::speed_m_s`]).
pub const NOMINAL_SPEED_M_S: f64 = 0.05;

/// The period [`NOMINAL_SPEED_M_S`] is for, s.
const NOMINAL_PERIOD_S: f64 = 0.1;

/// Chirp periods a capture accepts, s: from 50 ms (a chirp and the echoes of a few metres) to 2 s.
pub const PERIOD_RANGE_S: (f64, f64) = (0.05, 2.0);

/// How to take a capture. [`CaptureConfig::new`] gives the paper's defaults.
#[derive(Debug, Clone)]
pub struct CaptureConfig {
    /// Where the WAV goes (the sidecar goes beside it).
    pub output_path: PathBuf,
    /// Chirp, period, number of chirps, aperture, range; `sample_rate` is set by negotiation.
    pub acquisition: Acquisition,
    /// Silence before the first chirp, s (lets the streams settle and the recording catch it).
    pub lead_in_s: f64,
    /// Recording after the last chirp, s (echoes, and the unknown delay between the streams).
    pub tail_s: f64,
    /// Input device (id or name); None = default.
    pub input: Option<String>,
    /// Output device (id or name); None = default.
    pub output: Option<String>,
    /// Sample rate to try first; None = 48 kHz, then 44.1 kHz, ...
    pub preferred_rate: Option<u32>,
    /// Requested frames per callback (docs/architecture.md section 8: 1024 underruns under load, about 4800 holds).
    pub buffer_frames: u32,
    /// Peak amplitude of the played chirps, full scale = 1.
    pub amplitude: f64,
    /// How long to wait for a stream to open and for its first callback.
    pub start_timeout: Duration,
    /// How long the input may deliver nothing before the capture fails as stalled.
    pub stall_timeout: Duration,
    /// The sidecar's `source` ("capture", "calibrate-direct", ...).
    pub source: String,
    /// Which loudspeaker plays (left, right or both; written to the sidecar).
    pub speaker: crate::capture::stream::Speaker,
    /// The input channels kept and the one imaged (every channel by default).
    pub channels: crate::capture::stream::InputChannels,
    /// Each input channel's mic in 3-D relative to the speaker, m (a preset's), for the sidecar.
    pub mics_m: Option<Vec<[f64; 3]>>,
    /// How the device is held, when `mics_m` came from a preset (for the sidecar).
    pub orientation: Option<crate::presets::Orientation>,
}

impl CaptureConfig {
    /// The default capture to `path`: 50 chirps over 5 s, 0.5 s lead-in, 1 s tail.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        CaptureConfig {
            output_path: path.into(),
            acquisition: Acquisition::default(),
            lead_in_s: 0.5,
            tail_s: 1.0,
            input: None,
            output: None,
            preferred_rate: None,
            buffer_frames: 4800,
            amplitude: 0.5,
            start_timeout: Duration::from_secs(5),
            stall_timeout: Duration::from_secs(3),
            source: "capture".into(),
            speaker: Default::default(),
            channels: Default::default(),
            mics_m: None,
            orientation: None,
        }
    }

    /// Sets the chirp period (before [`CaptureConfig::with_seconds`]): a longer one lets a
    /// reverberant room's tail die out between chirps (docs/room.md); the hand then moves slower,
    /// 5 mm per chirp as at 100 ms.
    pub fn with_period(mut self, period_s: f64) -> Result<Self, CaptureError> {
        let (lo, hi) = PERIOD_RANGE_S;
        if !(period_s.is_finite() && (lo..=hi).contains(&period_s)) {
            return Err(CaptureError(format!(
                "--period-ms must be in [{:.0}, {:.0}] (got {})",
                lo * 1e3,
                hi * 1e3,
                period_s * 1e3
            )));
        }
        self.acquisition.period_s = period_s;
        Ok(self)
    }

    /// The swipe speed the guide asks for, m/s: 5 mm per chirp period.
    pub fn speed_m_s(&self) -> f64 {
        NOMINAL_SPEED_M_S * (NOMINAL_PERIOD_S / self.acquisition.period_s)
    }

    /// Sets the swipe length in seconds: `seconds / period` chirps, aperture at [`Self::speed_m_s`].
    pub fn with_seconds(mut self, seconds: f64) -> Result<Self, CaptureError> {
        if !(seconds.is_finite() && seconds > 0.0 && seconds <= 600.0) {
            return Err(CaptureError(format!(
                "--seconds must be in (0, 600] (got {seconds})"
            )));
        }
        let n = (seconds / self.acquisition.period_s).round().max(1.0) as usize;
        self.acquisition.n_chirps = n;
        self.acquisition.aperture_m = self.speed_m_s() * n as f64 * self.acquisition.period_s;
        Ok(self)
    }

    /// Seconds of chirps (n_chirps x period).
    pub fn swipe_s(&self) -> f64 {
        self.acquisition.n_chirps as f64 * self.acquisition.period_s
    }

    /// Total recording length, s.
    pub fn total_s(&self) -> f64 {
        self.lead_in_s + self.swipe_s() + self.tail_s
    }
}

/// The played signal: the chirp train at `fs` after `lead_in_s` of silence, `amplitude` peak.
pub fn transmit_signal(acq: &Acquisition, fs: f64, lead_in_s: f64, amplitude: f64) -> Vec<f64> {
    let total = lead_in_s + acq.n_chirps as f64 * acq.period_s;
    let (ch, w) = (&acq.chirp, acq.waveform);
    chirp_train_with(ch, w, fs, acq.period_s, acq.n_chirps, lead_in_s, total)
        .into_iter()
        .map(|v| v * amplitude)
        .collect()
}

/// Where a running capture is, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Frames on disk.
    pub frames: u64,
    /// Frames the capture will have.
    pub total_frames: u64,
    /// Sample rate, Hz.
    pub sample_rate: u32,
    /// Seconds since the first chirp was played (negative during the lead-in).
    pub swipe_elapsed_s: f64,
    /// Length of the swipe (the chirps), s.
    pub swipe_s: f64,
    /// The swipe speed the guide asks for, m/s ([`CaptureConfig::speed_m_s`]).
    pub speed_m_s: f64,
}

impl Progress {
    /// Centimetres the hand should have moved by now at the guide's speed.
    pub fn guide_cm(&self) -> f64 {
        self.swipe_elapsed_s.clamp(0.0, self.swipe_s) * self.speed_m_s * 100.0
    }

    /// Centimetres of the whole swipe.
    pub fn swipe_cm(&self) -> f64 {
        self.swipe_s * self.speed_m_s * 100.0
    }
}

/// A chosen device, for the report and the sidecar.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceChoice {
    /// Host name (ALSA, ...).
    pub host: String,
    /// Full id.
    pub id: String,
    /// Name.
    pub name: String,
    /// Channels opened.
    pub channels: u16,
    /// Sample format opened.
    pub format: String,
    /// Frames per callback the stream reports.
    pub buffer_frames: Option<u32>,
}

/// What a capture did and measured.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureReport {
    /// The WAV written.
    pub wav: PathBuf,
    /// The sidecar written.
    pub sidecar: PathBuf,
    /// Negotiated sample rate, Hz.
    pub sample_rate: u32,
    /// Frames the capture asked for.
    pub frames_requested: u64,
    /// Frames in the WAV.
    pub frames_written: u64,
    /// Frames lost because the writer fell behind.
    pub frames_dropped: u64,
    /// Frames the input device lost (an xrun), located from the callback timestamps and put
    /// back as silence ([`timeline`]).
    pub frames_lost_input: u64,
    /// Frames the output device failed to play in time (its later chirps came late by as much).
    pub frames_lost_output: u64,
    /// Every gap of the recording (first frame, frames), silence in the WAV: the writer's and
    /// the input device's, as the sidecar's `extra.gaps` lists them.
    pub gaps: Vec<(u64, u64)>,
    /// The chirps the direct path found off their slots (chirp, samples late), as the
    /// sidecar's `extra.off_slot` lists them: imaging drops them ([`align::off_slot`]).
    pub off_slot: Vec<(usize, f64)>,
    /// The input timestamps' jitter about their line on this run, frames ([`timeline::Located`]).
    pub input_jitter_frames: f64,
    /// Xruns reported by the input and output streams.
    pub xruns_input: u64,
    /// See `xruns_input`.
    pub xruns_output: u64,
    /// Stopped by Ctrl-C (or the stop flag) before the frame count.
    pub interrupted: bool,
    /// Input and output devices.
    pub input: DeviceChoice,
    /// See `input`.
    pub output: DeviceChoice,
    /// Direct-path alignment; None when no chirp was found (with the reason in `warnings`).
    pub alignment: Option<Alignment>,
    /// Delay between the streams predicted from cpal's timestamps, samples (for comparison).
    pub timestamp_delay_samples: Option<f64>,
    /// Wall time from play() to the first input callback, s.
    pub first_input_s: f64,
    /// Chirps the capture played (planned).
    pub chirps_planned: usize,
    /// Things a user should know (missing chirps, xruns, ...).
    pub warnings: Vec<String>,
}

impl CaptureReport {
    /// Stream delay in seconds, if measured.
    pub fn delay_s(&self) -> Option<f64> {
        self.alignment
            .as_ref()
            .map(|a| a.delay_samples / f64::from(self.sample_rate))
    }
}

/// A capture with devices chosen, rate negotiated and both streams built (not yet started):
/// errors about devices come out here, before a countdown.
pub struct Capture {
    cfg: CaptureConfig,
    rate: u32,
    total: u64,
    shared: Arc<StreamShared>,
    writer: Arc<WriterState>,
    in_dev: cpal::Device,
    out_dev: cpal::Device,
    ci: Chosen,
    co: Chosen,
    signal: Vec<f32>,
    input: DeviceChoice,
    output: DeviceChoice,
}

fn choice(
    host: &cpal::Host,
    d: &cpal::Device,
    c: &crate::capture::stream::Chosen,
    s: &cpal::Stream,
) -> DeviceChoice {
    DeviceChoice {
        host: host.id().name().to_string(),
        id: device_id(d),
        name: device_name(d),
        channels: c.config.channels,
        format: c.format.to_string(),
        buffer_frames: s.buffer_size().ok(),
    }
}

impl Capture {
    /// Chooses the devices, negotiates the rate and builds both streams.
    pub fn open(cfg: CaptureConfig) -> Result<Capture, CaptureError> {
        // The chirp itself must be sound; whether it fits a rate is checked per rate below.
        cfg.acquisition
            .chirp
            .validate(f64::from(u32::MAX))
            .map_err(|e| CaptureError(e.to_string()))?;
        if !(cfg.lead_in_s >= 0.0
            && cfg.tail_s >= 0.0
            && cfg.amplitude > 0.0
            && cfg.amplitude <= 1.0)
        {
            return Err(CaptureError(
                "lead-in, tail and amplitude must be non-negative (amplitude in (0, 1])".into(),
            ));
        }
        let (in_host, in_dev) = find_device(cfg.input.as_deref(), Direction::Input)?;
        let (out_host, out_dev) = find_device(cfg.output.as_deref(), Direction::Output)?;
        let chirp = cfg.acquisition.chirp;
        let (rate, ci, co) = negotiate(
            &in_dev,
            &out_dev,
            cfg.preferred_rate,
            cfg.buffer_frames,
            cfg.channels,
            |r| chirp.validate(f64::from(r)).is_ok(),
        )?;
        let co = match cfg.speaker {
            crate::capture::stream::Speaker::Both => co,
            _ => crate::capture::stream::stereo_output(&out_dev, co, cfg.buffer_frames)?,
        };
        let fs = f64::from(rate);
        let total = (cfg.total_s() * fs).ceil() as u64;
        let signal: Vec<f32> = transmit_signal(&cfg.acquisition, fs, cfg.lead_in_s, cfg.amplitude)
            .into_iter()
            .map(|v| v as f32)
            .collect();
        // Build both streams once and drop them: device errors come out here, before a countdown.
        // They are built again in `run`, because an open capture stream (PulseAudio's ALSA plugin)
        // records from the moment it is built, and seconds of stale audio would shift the swipe.
        let probe = Arc::new(StreamShared::default());
        let (tx, _rx) = std::sync::mpsc::sync_channel::<Vec<f32>>(1);
        let ins = input_stream(&in_dev, &ci, probe.clone(), tx, 0, cfg.start_timeout)?;
        let outs = output_stream(
            &out_dev,
            &co,
            probe,
            Vec::new(),
            cfg.start_timeout,
            cfg.speaker,
        )?;
        let input = choice(&in_host, &in_dev, &ci, &ins);
        let output = choice(&out_host, &out_dev, &co, &outs);
        drop(ins);
        drop(outs);
        Ok(Capture {
            cfg,
            rate,
            total,
            shared: Arc::new(StreamShared::default()),
            writer: Arc::new(WriterState::default()),
            in_dev,
            out_dev,
            ci,
            co,
            signal,
            input,
            output,
        })
    }

    /// The negotiated sample rate, Hz.
    pub fn sample_rate(&self) -> u32 {
        self.rate
    }

    /// Frames the capture will record.
    pub fn total_frames(&self) -> u64 {
        self.total
    }

    /// The devices opened (input, output).
    pub fn devices(&self) -> (&DeviceChoice, &DeviceChoice) {
        (&self.input, &self.output)
    }

    /// What the streams report as they run (frames, xruns, and the gaps found so far, in the
    /// recording's frames), for a tap that images while recording.
    pub fn shared(&self) -> Arc<StreamShared> {
        self.shared.clone()
    }

    /// The configuration.
    pub fn config(&self) -> &CaptureConfig {
        &self.cfg
    }

    /// Runs the capture until its frame count, `stop` or a stream failure. `progress` is called
    /// about 20 times a second. An interrupted capture still finalises the WAV and writes the
    /// sidecar, and returns `Ok` with `interrupted` set.
    pub fn run(
        self,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<CaptureReport, CaptureError> {
        self.run_tapped(stop, progress, None)
    }

    /// [`Capture::run`], also sending every recorded block, as it arrives, to `tap` (the channel
    /// closes when the recording ends): what `aim capture --process` images while recording.
    pub fn run_tapped(
        mut self,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(&Progress),
        tap: Option<std::sync::mpsc::Sender<Vec<f32>>>,
    ) -> Result<CaptureReport, CaptureError> {
        // The WAV is read back to align it and renamed into place: a device or FIFO cannot be
        // staged beside itself (its temporary would land among the devices, the rename replace it).
        let out = &self.cfg.output_path;
        if crate::temp::is_special(out) {
            return Err(CaptureError(format!(
                "{}: not a regular file: a capture writes a WAV it reads back, name a file",
                out.display()
            )));
        }
        // About 20 s of callbacks: far more than the writer ever lags, small in memory.
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<f32>>(4096);
        let t = self.cfg.start_timeout;
        let ins = input_stream(
            &self.in_dev,
            &self.ci,
            self.shared.clone(),
            tx,
            self.total,
            t,
        )?;
        let signal = std::mem::take(&mut self.signal);
        let outs = output_stream(
            &self.out_dev,
            &self.co,
            self.shared.clone(),
            signal,
            t,
            self.cfg.speaker,
        )?;
        // Both files under temporary names until the capture ends: an error drops (removes) them
        // and leaves any previous file of that name as it was.
        let wav = Staged::new(&self.cfg.output_path);
        let side = Staged::new(&crate::sidecar::sidecar_path(&self.cfg.output_path));
        let writer = spawn_writer(
            wav.tmp(),
            wav.dest(),
            self.rate,
            crate::capture::writer::Layout {
                channels: self.ci.keep.len() as u16,
                imaging: self.ci.imaging,
            },
            rx,
            self.total,
            self.writer.clone(),
            tap,
        )?;
        let result = self.stream_loop(&ins, &outs, stop, progress);
        // Stop the input first: its callback holds the channel's sender, so the writer then
        // drains what is queued and finalises.
        drop(ins);
        self.writer.stop.store(true, Ordering::SeqCst);
        let written = writer
            .join()
            .map_err(|_| CaptureError("the writer thread panicked".into()))?;
        drop(outs);
        // A write error first: it is why the capture loop stopped.
        let written = written?;
        let (first_input_s, interrupted) = result?;
        self.finish(written, interrupted, first_input_s, wav, side)
    }

    fn wait_for(
        &self,
        flag: &AtomicBool,
        what: &str,
        stop: &AtomicBool,
    ) -> Result<bool, CaptureError> {
        let t0 = Instant::now();
        while !flag.load(Ordering::SeqCst) {
            if let Some(e) = self.shared.fatal() {
                return Err(CaptureError(e));
            }
            if stop.load(Ordering::SeqCst) {
                return Ok(false);
            }
            if t0.elapsed() > self.cfg.start_timeout {
                return Err(CaptureError(format!(
                    "no audio from the {what} within {:.0} s (is the sound server running and the device free?)",
                    self.cfg.start_timeout.as_secs_f64()
                )));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(true)
    }

    /// Starts the streams and waits for the frame count; returns (first input delay, interrupted).
    fn stream_loop(
        &self,
        ins: &cpal::Stream,
        outs: &cpal::Stream,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<(f64, bool), CaptureError> {
        let t_play = Instant::now();
        ins.play()
            .map_err(|e| CaptureError(format!("cannot start the input {}: {e}", self.input.id)))?;
        if !self.wait_for(
            &self.shared.in_started,
            &format!("input {}", self.input.id),
            stop,
        )? {
            return Ok((t_play.elapsed().as_secs_f64(), true));
        }
        let first_input_s = t_play.elapsed().as_secs_f64();
        outs.play().map_err(|e| {
            CaptureError(format!("cannot start the output {}: {e}", self.output.id))
        })?;
        if !self.wait_for(
            &self.shared.out_started,
            &format!("output {}", self.output.id),
            stop,
        )? {
            return Ok((first_input_s, true));
        }
        let fs = f64::from(self.rate);
        let out_frame0 = self.shared.frames_in.load(Ordering::SeqCst) as f64;
        let mut last = 0u64;
        let mut last_change = Instant::now();
        loop {
            let frames = self.writer.frames_written.load(Ordering::SeqCst);
            progress(&Progress {
                frames,
                total_frames: self.total,
                sample_rate: self.rate,
                swipe_elapsed_s: (frames as f64 - out_frame0) / fs - self.cfg.lead_in_s,
                swipe_s: self.cfg.swipe_s(),
                speed_m_s: self.cfg.speed_m_s(),
            });
            if frames >= self.total {
                return Ok((first_input_s, false));
            }
            if let Some(e) = self.shared.fatal() {
                return Err(CaptureError(e));
            }
            if self.writer.failed.load(Ordering::SeqCst) {
                return Err(CaptureError("the recording could not be written".into()));
            }
            if stop.load(Ordering::SeqCst) {
                return Ok((first_input_s, true));
            }
            if frames != last {
                last = frames;
                last_change = Instant::now();
            } else if last_change.elapsed() > self.cfg.stall_timeout {
                return Err(CaptureError(format!(
                    "the input {} stopped delivering audio after {frames} of {} frames",
                    self.input.id, self.total
                )));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Each recorded channel's mic (the configuration's, one per device channel kept): None
    /// without positions, and a warning when the device gave more channels than mics are known.
    fn recorded_mics(&self, warnings: &mut Vec<String>) -> Option<Vec<[f64; 3]>> {
        let mics = self.cfg.mics_m.as_ref()?;
        let got: Vec<[f64; 3]> = self
            .ci
            .keep
            .iter()
            .map_while(|&k| mics.get(k).copied())
            .collect();
        if got.len() < self.ci.keep.len() {
            warnings.push(format!(
                "the input gave {} channels but the device's positions name {} mics: the sidecar's \
                 mics_m lists {} (give --mic-positions to `aim process` for the others)",
                self.ci.keep.len(),
                mics.len(),
                got.len()
            ));
        }
        (!got.is_empty()).then_some(got)
    }

    /// Aligns the WAV on the direct path, writes the sidecar, and renames both into place.
    fn finish(
        self,
        written: u64,
        interrupted: bool,
        first_input_s: f64,
        wav: Staged,
        side_file: Staged,
    ) -> Result<CaptureReport, CaptureError> {
        let fs = f64::from(self.rate);
        let acq0 = &self.cfg.acquisition;
        let mut warnings = Vec::new();
        let sh = &self.shared;
        let (xi, xo) = (
            sh.xruns_in.load(Ordering::SeqCst),
            sh.xruns_out.load(Ordering::SeqCst),
        );
        let dropped = sh.dropped.load(Ordering::SeqCst);
        if xi + xo > 0 {
            warnings.push(format!(
                "{xi} input and {xo} output xruns: samples may be missing or repeated"
            ));
        }
        let writer_gaps = sh.gaps.lock().unwrap_or_else(|e| e.into_inner()).clone();
        // The devices' own losses, from their callbacks' timestamps against the frame count.
        let lin = timeline::locate(
            &sh.in_timeline.lock().unwrap_or_else(|e| e.into_inner()),
            fs,
            timeline::MIN_LOSS_S,
        );
        let mut lout = timeline::locate(
            &sh.out_timeline.lock().unwrap_or_else(|e| e.into_inner()),
            fs,
            timeline::MIN_LOSS_S,
        );
        // Late during the lead-in delays only silence (the alignment finds where the chirps
        // came); every capture here showed one step there as the output started (1606 frames
        // at 0.2 s under load, 3137 under SCHED_IDLE).
        let lead = (self.cfg.lead_in_s * fs) as u64;
        lout.losses.retain(|&(f, _)| f >= lead);
        if written == 0 {
            // Keep any previous file rather than replace it with an empty recording.
            return Err(CaptureError(format!(
                "nothing was recorded{}: {} not written",
                if interrupted {
                    " (stopped before audio arrived)"
                } else {
                    ""
                },
                self.cfg.output_path.display()
            )));
        }
        let named = |e: crate::AudioError| {
            let m = e.to_string();
            CaptureError(m.replace(
                &wav.tmp().display().to_string(),
                &wav.dest().display().to_string(),
            ))
        };
        let all = read_wav(wav.tmp()).map_err(named)?;
        // Aligned on the imaging channel's direct path; every channel is repaired alike.
        let rec = all.channel(self.ci.imaging).map_err(named)?;
        // With several sweeps (updown) the first sweep's chirps are timed (every k-th).
        let k = acq0.waveform.sweeps().len();
        let aligned = |x: &[f64]| {
            align(
                x,
                fs,
                &acq0.chirp,
                acq0.period_s * k as f64,
                acq0.n_chirps.div_ceil(k),
                self.cfg.lead_in_s,
                0.3,
            )
        };
        // The device's losses put back as silence (the timestamps' sizes, then each one's size
        // corrected by the direct path of the chirps either side of it), so every later chirp
        // is back at its time; the WAV rewritten so.
        let mut losses = lin.losses.clone();
        let mut alignment = aligned(rec);
        // The timestamps alone are no proof: through a sound server their steps can be its delay
        // estimate moving (the loopback at load 2: steps of 800 to 1200 frames every 0.6 s with
        // every chirp on its slot, so silence was put where nothing was lost and a chirp lost).
        // A loss between the first and the last chirp moves every chirp after it by its size:
        // when the direct path finds the chirps on their slots, nothing that matters was lost.
        if alignment
            .as_ref()
            .is_ok_and(|a| a.spacing_error_max <= OFF_SLOT_SAMPLES)
        {
            losses.clear();
        }
        if !losses.is_empty() {
            let period = acq0.period_s * k as f64 * fs;
            for _ in 0..2 {
                let (_, device) = merge_gaps(&writer_gaps, &losses, written);
                let x = inserted(rec, &device, written);
                let Ok(a) = aligned(&x) else { break };
                let fixed = refine(&losses, &device, &a, period, acq0.chirp.len_samples(fs));
                if fixed == losses {
                    break;
                }
                losses = fixed;
            }
            let (_, device) = merge_gaps(&writer_gaps, &losses, written);
            let x = inserted(rec, &device, written);
            alignment = aligned(&x);
            let w = crate::wav::Wav {
                sample_rate: self.rate,
                channels: all
                    .channels
                    .iter()
                    .enumerate()
                    .map(|(c, ch)| {
                        if c == self.ci.imaging {
                            x.clone()
                        } else {
                            inserted(ch, &device, written)
                        }
                    })
                    .collect(),
            };
            crate::wav::write_wav(wav.tmp(), &w, crate::wav::SampleFormat::Float32)
                .map_err(named)?;
        }
        let alignment = match alignment {
            Ok(a) => Some(a),
            Err(e) => {
                warnings.push(format!("no direct path found: {e}"));
                None
            }
        };
        // Measured under SCHED_IDLE: the output ran 4.4 ms late mid-swipe, under what its
        // timestamps can tell (their jitter is about 2 ms), so the chirps after it came late.
        // Each one's offset is measured here and the late ones are listed in the sidecar
        // (extra.off_slot), which every imaging entry drops (`Config::off_slot`).
        let off_slot = alignment.as_ref().map_or_else(Vec::new, |a| {
            align::off_slot(
                a,
                acq0.period_s * k as f64 * fs,
                k,
                acq0.n_chirps,
                OFF_SLOT_SAMPLES,
            )
        });
        if !off_slot.is_empty() {
            let worst = off_slot.iter().fold(0.0f64, |m, o| m.max(o.1.abs()));
            warnings.push(format!(
                "chirps off their slots: {} of {} played up to {worst:.0} samples ({:.1} ms) late \
                 (a starved output plays the chirps after it late), chirps {}; listed in the \
                 sidecar (extra.off_slot) and dropped from imaging; capture again for the whole swipe",
                off_slot.len(),
                acq0.n_chirps,
                worst / fs * 1e3,
                chirp_runs(&off_slot)
            ));
        } else if let Some(a) = alignment
            .as_ref()
            .filter(|a| a.spacing_error_max_fine > OFF_SLOT_SAMPLES)
        {
            // Off at most spacings, or peaks that are no chirp: no train to time late chirps by.
            warnings.push(format!(
                "chirps off their slots by up to {:.0} samples, but not as a train of direct \
                 paths (off at most spacings, or the weakest peak correlating {:.2} with the \
                 chirp: no chirps, or an echo?), so none is listed as late",
                a.spacing_error_max_fine, a.ncc_min
            ));
        }
        let (gaps, device) = merge_gaps(&writer_gaps, &losses, written);
        let lost_in: u64 = device.iter().map(|g| g.1).sum();
        let lost_out: u64 = lout.losses.iter().map(|g| g.1).sum();
        if lost_in > 0 {
            let at: Vec<String> = device
                .iter()
                .map(|(a, k)| format!("{k} at {:.3} s", *a as f64 / fs))
                .collect();
            warnings.push(format!(
                "the input lost {lost_in} frames (the audio thread was starved: located from the \
                 callback timestamps): {}; silence in their place (sidecar extra.gaps), so later \
                 chirps keep their times",
                at.join(", ")
            ));
        }
        if lost_out > 0 {
            let at: Vec<String> = lout
                .losses
                .iter()
                .map(|(a, k)| format!("{k} at {:.3} s", *a as f64 / fs))
                .collect();
            warnings.push(format!(
                "the output played {lost_out} frames late (the audio thread was starved): {}; \
                 the chirps after that came late by as much (sidecar extra.playback_gaps)",
                at.join(", ")
            ));
        }
        if dropped > 0 {
            let at: Vec<String> = writer_gaps
                .iter()
                .map(|(a, k)| format!("{k} at {:.3} s", *a as f64 / fs))
                .collect();
            warnings.push(format!(
                "{dropped} frames lost (the disk could not keep up): {}; silence in their place \
                 (sidecar extra.gaps), so later chirps keep their times",
                at.join(", ")
            ));
        }
        let mut acq = acq0.clone();
        acq.sample_rate = fs;
        if let Some(a) = &alignment {
            // The direct path arrives |mic offset| / c after the emission (0 when monostatic).
            let [ox, oy] = acq0.mic_offset_m;
            acq.start_s = Some(a.start_s - ox.hypot(oy) / acq0.sound_speed);
            let got = a.indices.last().map_or(0, |i| i + 1);
            if got < acq0.n_chirps {
                warnings.push(format!(
                    "{} of {} chirps in the recording",
                    a.chirps_found, acq0.n_chirps
                ));
                if interrupted && got >= 1 {
                    // A partial swipe: the chirps it holds, over the distance they span.
                    acq.n_chirps = got;
                    acq.aperture_m = acq0.aperture_m * got as f64 / acq0.n_chirps as f64;
                }
            }
            if a.chirps_found < got {
                warnings.push(format!(
                    "{} chirps missing inside the recording",
                    got - a.chirps_found
                ));
            }
        }
        let ts_delay = match (
            *sh.in_t0.lock().unwrap_or_else(|e| e.into_inner()),
            *sh.out_t0.lock().unwrap_or_else(|e| e.into_inner()),
        ) {
            (Some(a), Some(b)) => Some(instant_diff_s(a, b) * fs),
            _ => None,
        };
        let mut extra = Map::new();
        let dev = |d: &DeviceChoice| {
            json!({"host": d.host, "id": d.id, "name": d.name, "channels": d.channels,
                   "format": d.format, "buffer_frames": d.buffer_frames})
        };
        extra.insert(
            "devices".into(),
            json!({"input": dev(&self.input), "output": dev(&self.output)}),
        );
        extra.insert(
            "stream_delay".into(),
            match &alignment {
                Some(a) => json!({"samples": a.delay_samples, "seconds": a.delay_samples / fs,
                                  "timestamp_samples": ts_delay}),
                None => Value::Null,
            },
        );
        if let Some(a) = &alignment {
            extra.insert(
                "direct_path".into(),
                json!({"chirps_found": a.chirps_found, "spacing_error_max_samples": a.spacing_error_max,
                       "spacing_error_max_fine_samples": a.spacing_error_max_fine, "ncc_min": a.ncc_min}),
            );
        }
        extra.insert("xruns".into(), json!({"input": xi, "output": xo}));
        extra.insert("frames_requested".into(), json!(self.total));
        extra.insert("frames_written".into(), json!(written));
        extra.insert("frames_dropped".into(), json!(dropped));
        extra.insert(
            crate::sidecar::GAPS_KEY.into(),
            json!(gaps
                .iter()
                .map(|(a, k)| json!({"at_frame": a, "frames": k}))
                .collect::<Vec<_>>()),
        );
        extra.insert(
            crate::sidecar::OFF_SLOT_KEY.into(),
            json!(off_slot
                .iter()
                .map(|(c, d)| json!({"chirp": c, "samples": d}))
                .collect::<Vec<_>>()),
        );
        extra.insert(
            "playback_gaps".into(),
            json!(lout
                .losses
                .iter()
                .map(|(a, k)| json!({"at_frame": a, "frames": k}))
                .collect::<Vec<_>>()),
        );
        extra.insert(
            "timestamps".into(),
            json!({"input_callbacks": lin.callbacks, "input_jitter_frames": lin.jitter_frames,
                   "output_callbacks": lout.callbacks, "output_jitter_frames": lout.jitter_frames,
                   "frames_lost_input": lost_in, "frames_lost_output": lost_out}),
        );
        extra.insert("interrupted".into(), json!(interrupted));
        extra.insert("lead_in_s".into(), json!(self.cfg.lead_in_s));
        extra.insert("amplitude".into(), json!(self.cfg.amplitude));
        extra.insert(
            "speaker".into(),
            json!(format!("{:?}", self.cfg.speaker).to_lowercase()),
        );
        extra.insert("chirps_planned".into(), json!(acq0.n_chirps));
        let mics_m = self.recorded_mics(&mut warnings);
        extra.insert("warnings".into(), json!(warnings));
        let side = Sidecar {
            acquisition: acq,
            source: self.cfg.source.clone(),
            truth: None,
            mics_m,
            orientation: self.cfg.orientation,
            channel: Some(self.ci.imaging),
            extra,
        };
        side.save(side_file.tmp()).map_err(|e| {
            CaptureError(e.to_string().replace(
                &side_file.tmp().display().to_string(),
                &side_file.dest().display().to_string(),
            ))
        })?;
        let sidecar = side_file.dest().to_path_buf();
        commit_all(vec![wav, side_file])?;
        Ok(CaptureReport {
            wav: self.cfg.output_path.clone(),
            sidecar,
            sample_rate: self.rate,
            frames_requested: self.total,
            frames_written: written,
            frames_dropped: dropped,
            frames_lost_input: lost_in,
            frames_lost_output: lost_out,
            gaps,
            off_slot,
            input_jitter_frames: lin.jitter_frames,
            xruns_input: xi,
            xruns_output: xo,
            interrupted,
            input: self.input.clone(),
            output: self.output.clone(),
            alignment,
            timestamp_delay_samples: ts_delay,
            first_input_s,
            chirps_planned: acq0.n_chirps,
            warnings,
        })
    }
}

/// The chirp numbers of `off` as runs ("21-49", "3, 7-9"), for a warning.
fn chirp_runs(off: &[(usize, f64)]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < off.len() {
        let mut j = i;
        while j + 1 < off.len() && off[j + 1].0 == off[j].0 + 1 {
            j += 1;
        }
        out.push(if i == j {
            off[i].0.to_string()
        } else {
            format!("{}-{}", off[i].0, off[j].0)
        });
        i = j + 1;
    }
    out.join(", ")
}

/// The recording's gaps: the writer's (already silence in the WAV, at their recording frames)
/// and the input device's `losses` (at input frames: each one moves every later frame by its
/// size), on the repaired recording's frames and in order; and the device's alone, for
/// [`inserted`]. Gaps from `written` on are past the end and left out.
fn merge_gaps(
    writer: &[(u64, u64)],
    losses: &[(u64, u64)],
    written: u64,
) -> (timeline::Losses, timeline::Losses) {
    let mut device = Vec::new();
    let mut shift = 0u64;
    for &(f, k) in losses {
        let at = f + shift;
        if at < written && k > 0 {
            device.push((at, k.min(written - at)));
        }
        shift += k;
    }
    // A writer gap at input frame a sits after every device loss at or before it.
    let moved = |a: u64| a + losses.iter().filter(|l| l.0 <= a).map(|l| l.1).sum::<u64>();
    let mut all: Vec<(u64, u64)> = writer
        .iter()
        .map(|&(a, k)| (moved(a), k))
        .filter(|&(a, _)| a < written)
        .map(|(a, k)| (a, k.min(written - a)))
        .chain(device.iter().copied())
        .collect();
    all.sort_unstable();
    (all, device)
}

/// `x` (`written` frames) with silence inserted at each of `device`'s gaps (on the repaired
/// axis), keeping its length: the last frames of the tail go.
fn inserted(x: &[f64], device: &[(u64, u64)], written: u64) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(written as usize);
    let mut src = 0usize;
    for &(at, k) in device {
        // Copy the source up to the gap, then the silence.
        let upto = (src + (at as usize).saturating_sub(out.len())).min(x.len());
        out.extend_from_slice(&x[src..upto]);
        src = upto;
        out.extend(std::iter::repeat_n(0.0, k as usize));
    }
    out.extend_from_slice(&x[src..]);
    out.truncate(written as usize);
    out
}

/// The device's `losses` (input frames, sizes from the timestamps) with each size corrected by
/// the direct path of the repaired recording `a`: a loss put back `e` samples too large moves
/// every chirp after it `e` samples late against the chirps before it. `device` holds the same
/// losses on the repaired axis; chirps within a chirp's length of a gap are not used, and a loss
/// without timed chirps on both sides keeps its size.
fn refine(
    losses: &[(u64, u64)],
    device: &[(u64, u64)],
    a: &Alignment,
    period: f64,
    chirp_len: usize,
) -> Vec<(u64, u64)> {
    let Some(&p0) = a.positions.first() else {
        return losses.to_vec();
    };
    // Each found chirp's offset from the line through the first at the nominal period.
    let off: Vec<(f64, f64)> = a
        .positions
        .iter()
        .zip(&a.indices)
        .map(|(&p, &i)| (p, p - p0 - i as f64 * period))
        .collect();
    let mut out = losses.to_vec();
    for (j, &(at, k)) in device.iter().enumerate() {
        if j >= out.len() {
            break;
        }
        let (g0, g1) = (at as f64, (at + k) as f64);
        let next = device.get(j + 1).map_or(f64::INFINITY, |g| g.0 as f64);
        let prev = if j == 0 {
            f64::NEG_INFINITY
        } else {
            (device[j - 1].0 + device[j - 1].1) as f64
        };
        let side = |lo: f64, hi: f64| -> Option<f64> {
            let mut v: Vec<f64> = off
                .iter()
                .filter(|(p, _)| *p > lo && *p + (chirp_len as f64) < hi)
                .map(|(_, o)| *o)
                .collect();
            v.sort_by(f64::total_cmp);
            (!v.is_empty()).then(|| v[v.len() / 2])
        };
        if let (Some(b), Some(c)) = (
            side(prev, g0 - chirp_len as f64),
            side(g1 + chirp_len as f64, next),
        ) {
            // The chirps after the gap against those before it: the size put back too large.
            out[j].1 = (k as f64 - (c - b).round()).max(0.0) as u64;
        }
    }
    out
}

/// Opens and runs a capture in one call (no countdown), with a stop flag and a progress callback.
pub fn capture(
    cfg: CaptureConfig,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(&Progress),
) -> Result<CaptureReport, CaptureError> {
    Capture::open(cfg)?.run(stop, progress)
}

#[cfg(test)]
mod period_tests {
    use super::CaptureConfig;

    /// The default swipe is the paper's (50 chirps, 25 cm, 5 cm/s); a longer period keeps 5 mm a
    /// chirp (the hand slows down); periods outside the range are one clear error.
    #[test]
    fn the_period_keeps_five_millimetres_a_chirp() {
        let d = CaptureConfig::new("t.wav").with_seconds(5.0).unwrap();
        assert_eq!(d.acquisition.n_chirps, 50);
        assert_eq!(d.acquisition.aperture_m, 0.05 * 50.0 * 0.1);
        assert_eq!(d.speed_m_s(), 0.05);
        let c = CaptureConfig::new("t.wav")
            .with_period(0.3)
            .unwrap()
            .with_seconds(15.0)
            .unwrap();
        assert_eq!(c.acquisition.period_s, 0.3);
        assert_eq!(c.acquisition.n_chirps, 50);
        assert!((c.acquisition.aperture_m - 0.25).abs() < 1e-12);
        assert!((c.speed_m_s() * c.acquisition.period_s - 0.005).abs() < 1e-15);
        for bad in [0.01, 3.0, f64::NAN, -0.1] {
            let e = CaptureConfig::new("t.wav").with_period(bad).unwrap_err();
            assert!(e.0.contains("--period-ms"), "{}", e.0);
        }
    }
}

#[cfg(test)]
mod gap_tests {
    use super::{align::Alignment, inserted, merge_gaps, refine};

    /// The device's losses move every later frame (the writer's gaps with them); the repaired
    /// recording holds silence there, the samples after it where they were played, and its length.
    #[test]
    fn device_losses_are_put_back_as_silence_at_their_place() {
        // Input frames: a writer gap at 50 (5 frames), device losses at 20 (10) and 70 (3).
        let (all, device) = merge_gaps(&[(50, 5)], &[(20, 10), (70, 3)], 100);
        assert_eq!(device, [(20, 10), (80, 3)]);
        assert_eq!(all, [(20, 10), (60, 5), (80, 3)]);
        let x: Vec<f64> = (0..100).map(|i| 1.0 + i as f64).collect();
        let y = inserted(&x, &device, 100);
        assert_eq!(y.len(), 100);
        assert_eq!(y[19], 20.0);
        assert!(y[20..30].iter().all(|&v| v == 0.0));
        assert_eq!(y[30], 21.0, "the frame after the loss, 10 frames later");
        assert_eq!(y[79], 70.0);
        assert!(y[80..83].iter().all(|&v| v == 0.0));
        assert_eq!(y[83], 71.0);
    }

    /// A loss put back 10 samples too large leaves the chirps after it 10 samples late: the
    /// direct path corrects its size; one without chirps on both sides keeps its size.
    #[test]
    fn the_direct_path_corrects_a_loss_size() {
        let period = 4800.0;
        // Chirps 0-4, then a gap at 23 000 of 1010 frames (1000 lost), chirps 6-9 late by 10.
        let idx: Vec<usize> = vec![0, 1, 2, 3, 4, 6, 7, 8, 9];
        let pos: Vec<f64> = idx
            .iter()
            .map(|&i| 1000.0 + i as f64 * period + if i > 4 { 10.0 } else { 0.0 })
            .collect();
        let a = Alignment {
            chirps_found: idx.len(),
            indices: idx,
            positions: pos,
            spacing_error_max: 0.0,
            spacing_error_max_fine: 0.0,
            start_s: 0.0,
            delay_samples: 0.0,
            ncc_min: 1.0,
        };
        let fixed = refine(
            &[(23_000, 1010), (60_000, 7)],
            &[(23_000, 1010), (61_010, 7)],
            &a,
            period,
            480,
        );
        assert_eq!(fixed, [(23_000, 1000), (60_000, 7)]);
    }
}
