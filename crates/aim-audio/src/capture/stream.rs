//! cpal stream setup for a capture: choosing a rate both devices support (48 kHz preferred),
//! a configuration per device (the input with every channel it offers, the output with the
//! fewest; float preferred), a fixed buffer that holds under load, and the input/output callbacks
//! for whatever sample format the device speaks.
use crate::capture::devices::{clean, device_id, device_name, hint, CaptureError};
pub use crate::presets::Speaker;
use cpal::traits::DeviceTrait;
use cpal::{
    BufferSize, Device, FromSample, InputCallbackInfo, OutputCallbackInfo, SampleFormat,
    SizedSample, StreamConfig, StreamInstant, SupportedBufferSize, SupportedStreamConfigRange,
};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Rates tried when the caller has no preference: 48 kHz first (the paper's), then 44.1 kHz.
pub const RATE_PREFERENCE: [u32; 4] = [48_000, 44_100, 96_000, 88_200];

/// What the callbacks and error handlers report back to the capture loop.
#[derive(Debug, Default)]
pub struct StreamShared {
    /// Frames the input callback has received in total (including those past the end).
    pub frames_in: AtomicU64,
    /// Frames the output callback has produced.
    pub frames_out: AtomicU64,
    /// Frames received but lost because the writer fell behind (channel full); the recording
    /// holds silence in their place (see `gaps`).
    pub dropped: AtomicU64,
    /// Where frames were lost: (first frame of the recording lost, frames), merged when
    /// contiguous. The WAV holds zeros there, so every later chirp keeps its time.
    pub gaps: Mutex<Vec<(u64, u64)>>,
    /// `ErrorKind::Xrun` reports from the input stream.
    pub xruns_in: AtomicU64,
    /// `ErrorKind::Xrun` reports from the output stream.
    pub xruns_out: AtomicU64,
    /// Set on the first input callback.
    pub in_started: AtomicBool,
    /// Set on the first output callback.
    pub out_started: AtomicBool,
    /// Capture instant of the first input frame.
    pub in_t0: Mutex<Option<StreamInstant>>,
    /// Playback instant of the first output frame.
    pub out_t0: Mutex<Option<StreamInstant>>,
    /// The first fatal stream error, if any.
    pub fatal: Mutex<Option<String>>,
    /// Every input callback: (frames the input had delivered before it, capture instant of its
    /// first frame). Against the frame count these say where the device lost frames
    /// ([`crate::capture::timeline::locate`]).
    pub in_timeline: Mutex<Vec<(u64, StreamInstant)>>,
    /// Every output callback: (frames produced before it, playback instant of its first frame).
    pub out_timeline: Mutex<Vec<(u64, StreamInstant)>>,
}

impl StreamShared {
    /// The first fatal error a stream reported.
    pub fn fatal(&self) -> Option<String> {
        self.fatal.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// One negotiated direction.
#[derive(Debug, Clone)]
pub struct Chosen {
    /// The stream configuration (rate, channels, buffer).
    pub config: StreamConfig,
    /// Its sample format.
    pub format: SampleFormat,
    /// The device channels kept, in the recording's channel order (an input's; every channel
    /// for an output).
    pub keep: Vec<usize>,
    /// Where the imaging channel is among `keep` (what `aim capture --process` images).
    pub imaging: usize,
}

/// Input channels a capture opens when no preset names its mics: a phone's two, a laptop's
/// stereo pair. Not more: a sound server's plugin (ALSA `default` on PulseAudio or PipeWire)
/// offers up to 32 channels made by upmixing its source, which are not microphones.
pub const DEFAULT_INPUT_CHANNELS: u16 = 2;

/// Most input channels a capture opens (defined beside the presets, whose mic lists it bounds,
/// so that it exists without the `capture` feature).
pub use crate::presets::MAX_INPUT_CHANNELS;

/// Which of the input's channels a capture keeps (`aim capture --mono`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Keep {
    /// Every channel the device offers, up to [`InputChannels::want`]: one per mic.
    #[default]
    All,
    /// The imaging channel alone: a mono file, half the size or less.
    One,
}

/// The input channels a capture asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputChannels {
    /// The device channel imaged (`--channel`), 0-based.
    pub imaging: usize,
    /// Whether every channel is kept or the imaging one alone.
    pub keep: Keep,
    /// Channels opened at most with [`Keep::All`]: [`DEFAULT_INPUT_CHANNELS`], or the preset's
    /// mic count up to [`MAX_INPUT_CHANNELS`].
    pub want: u16,
}

impl Default for InputChannels {
    fn default() -> Self {
        InputChannels {
            imaging: 0,
            keep: Keep::default(),
            want: DEFAULT_INPUT_CHANNELS,
        }
    }
}

impl InputChannels {
    /// The input configuration at `rate` for these channels: with [`Keep::All`] the most
    /// channels up to `want` (the fewest above it when the device offers none at or under it),
    /// with [`Keep::One`] the fewest that hold the imaging channel; then the best format.
    fn pick(
        &self,
        ranges: &[SupportedStreamConfigRange],
        rate: u32,
        buffer_frames: u32,
    ) -> Option<Chosen> {
        let ok: Vec<_> = supported(ranges, rate)
            .into_iter()
            .filter(|r| usize::from(r.channels()) > self.imaging)
            .collect();
        let want = self.want.max(1);
        let best = match self.keep {
            Keep::One => ok
                .iter()
                .min_by_key(|r| (r.channels(), format_rank(r.sample_format()))),
            Keep::All => ok
                .iter()
                .filter(|r| r.channels() <= want)
                .min_by_key(|r| {
                    (
                        std::cmp::Reverse(r.channels()),
                        format_rank(r.sample_format()),
                    )
                })
                .or_else(|| {
                    ok.iter()
                        .min_by_key(|r| (r.channels(), format_rank(r.sample_format())))
                }),
        }?;
        let mut c = chosen(best, rate, buffer_frames);
        let n = usize::from(c.config.channels);
        (c.keep, c.imaging) = match self.keep {
            Keep::One => (vec![self.imaging], 0),
            Keep::All => ((0..n).collect(), self.imaging),
        };
        Some(c)
    }
}

fn format_rank(f: SampleFormat) -> u32 {
    match f {
        SampleFormat::F32 => 0,
        SampleFormat::I32 => 1,
        SampleFormat::F64 => 2,
        SampleFormat::I16 => 3,
        SampleFormat::U16 => 4,
        SampleFormat::I8 => 5,
        SampleFormat::U8 => 6,
        _ => 100,
    }
}

fn supported(ranges: &[SupportedStreamConfigRange], rate: u32) -> Vec<&SupportedStreamConfigRange> {
    ranges
        .iter()
        .filter(|r| r.contains_rate(rate) && format_rank(r.sample_format()) < 100)
        .collect()
}

/// The output's configuration at `rate`: fewest channels, then the best format.
fn pick(ranges: &[SupportedStreamConfigRange], rate: u32, buffer_frames: u32) -> Option<Chosen> {
    let best = supported(ranges, rate)
        .into_iter()
        .min_by_key(|r| (r.channels(), format_rank(r.sample_format())))?;
    Some(chosen(best, rate, buffer_frames))
}

/// `best` at `rate` with the buffer clamped to its range; every channel kept.
fn chosen(best: &SupportedStreamConfigRange, rate: u32, buffer_frames: u32) -> Chosen {
    let frames = match best.buffer_size() {
        SupportedBufferSize::Range { min, max } => buffer_frames.clamp(*min, (*max).max(*min)),
        SupportedBufferSize::Unknown => buffer_frames,
    };
    Chosen {
        config: StreamConfig {
            channels: best.channels(),
            sample_rate: rate,
            buffer_size: BufferSize::Fixed(frames),
        },
        format: best.sample_format(),
        keep: (0..usize::from(best.channels())).collect(),
        imaging: 0,
    }
}

/// Picks a rate both devices support (the preferred one first, then [`RATE_PREFERENCE`]) for
/// which `ok(rate)` holds (e.g. the chirp fits under Nyquist), and a configuration for each (the
/// input's with the channels `chans` asks for).
pub fn negotiate(
    input: &Device,
    output: &Device,
    preferred: Option<u32>,
    buffer_frames: u32,
    chans: InputChannels,
    ok: impl Fn(u32) -> bool,
) -> Result<(u32, Chosen, Chosen), CaptureError> {
    let ins: Vec<_> = input
        .supported_input_configs()
        .map_err(|e| {
            CaptureError(format!(
                "input {}: cannot query its formats: {}{}",
                device_id(input),
                clean(&e),
                hint()
            ))
        })?
        .collect();
    let outs: Vec<_> = output
        .supported_output_configs()
        .map_err(|e| {
            CaptureError(format!(
                "output {}: cannot query its formats: {}{}",
                device_id(output),
                clean(&e),
                hint()
            ))
        })?
        .collect();
    let most = ins.iter().map(|r| r.channels()).max().unwrap_or(0);
    if chans.imaging >= usize::from(most) {
        return Err(CaptureError(format!(
            "--channel {}: input {} ({}) offers {most} channel{} (0 to {})",
            chans.imaging,
            device_id(input),
            device_name(input),
            if most == 1 { "" } else { "s" },
            most.saturating_sub(1)
        )));
    }
    let mut order: Vec<u32> = preferred.into_iter().collect();
    order.extend(
        RATE_PREFERENCE
            .iter()
            .copied()
            .filter(|r| Some(*r) != preferred),
    );
    for rate in order {
        if !ok(rate) {
            continue;
        }
        if let (Some(i), Some(o)) = (
            chans.pick(&ins, rate, buffer_frames),
            pick(&outs, rate, buffer_frames),
        ) {
            return Ok((rate, i, o));
        }
    }
    Err(CaptureError(format!(
        "no common sample rate: input {} ({}) and output {} ({}) share none of {:?} Hz that the chirp fits in",
        device_id(input),
        device_name(input),
        device_id(output),
        device_name(output),
        preferred.into_iter().chain(RATE_PREFERENCE).collect::<Vec<_>>()
    )))
}

fn on_error(shared: Arc<StreamShared>, input: bool) -> impl FnMut(cpal::Error) + Send + 'static {
    move |e: cpal::Error| match e.kind() {
        cpal::ErrorKind::Xrun => {
            let c = if input {
                &shared.xruns_in
            } else {
                &shared.xruns_out
            };
            c.fetch_add(1, Ordering::SeqCst);
        }
        cpal::ErrorKind::RealtimeDenied | cpal::ErrorKind::DeviceChanged => {}
        _ => {
            let mut f = shared.fatal.lock().unwrap_or_else(|e| e.into_inner());
            if f.is_none() {
                *f = Some(format!(
                    "{} stream failed: {e}",
                    if input { "input" } else { "output" }
                ));
            }
        }
    }
}

fn build_in<T>(
    dev: &Device,
    cfg: StreamConfig,
    keep: Vec<usize>,
    shared: Arc<StreamShared>,
    tx: SyncSender<Vec<f32>>,
    total: u64,
    timeout: Duration,
) -> Result<cpal::Stream, cpal::Error>
where
    T: SizedSample,
    f32: FromSample<T>,
{
    let ch = usize::from(cfg.channels.max(1));
    let mut feed = Feed {
        sent: 0,
        owed: 0,
        total,
        width: keep.len(),
    };
    let s2 = shared.clone();
    dev.build_input_stream::<T, _, _>(
        cfg,
        move |data: &[T], info: &InputCallbackInfo| {
            if !s2.in_started.load(Ordering::Relaxed) {
                if let Ok(mut t) = s2.in_t0.try_lock() {
                    *t = Some(info.timestamp().capture);
                }
                s2.in_started.store(true, Ordering::SeqCst);
            }
            let frames = data.len() / ch;
            let before = s2.frames_in.fetch_add(frames as u64, Ordering::Relaxed);
            // Never blocks the audio thread: the log is only read once the stream is dropped.
            if let Ok(mut t) = s2.in_timeline.try_lock() {
                t.push((before, info.timestamp().capture));
            }
            // The kept channels of each frame, interleaved (one per mic; the imaging channel is
            // one of them).
            let kept = data
                .chunks_exact(ch)
                .flat_map(|f| keep.iter().map(move |&k| f[k].to_sample::<f32>()));
            feed.push(kept, frames, |b| tx.try_send(b).is_ok(), &s2);
        },
        on_error(shared, true),
        Some(timeout),
    )
}

/// The input side's bookkeeping: frames taken of the `total` wanted, and frames lost to a full
/// channel, which the next block carries as silence so the samples after a gap keep their times.
struct Feed {
    sent: u64,
    owed: u64,
    total: u64,
    /// Samples per frame (the channels kept).
    width: usize,
}

impl Feed {
    /// Takes the frames still wanted of `frames` (`count` frames of `width` interleaved samples)
    /// and sends them after any owed silence; when `send` refuses the block (the channel is
    /// full) its frames are lost: counted in `shared.dropped`, located in `shared.gaps`, and
    /// owed as silence.
    fn push(
        &mut self,
        frames: impl Iterator<Item = f32>,
        count: usize,
        send: impl FnOnce(Vec<f32>) -> bool,
        shared: &StreamShared,
    ) {
        let n = (count as u64).min(self.total - self.sent) as usize;
        if n == 0 && self.owed == 0 {
            return;
        }
        let w = self.width.max(1);
        let block: Vec<f32> = std::iter::repeat_n(0.0, self.owed as usize * w)
            .chain(frames.take(n * w))
            .collect();
        let at = self.sent;
        self.sent += n as u64;
        if send(block) {
            self.owed = 0;
        } else if n > 0 {
            self.owed += n as u64;
            shared.dropped.fetch_add(n as u64, Ordering::SeqCst);
            let mut g = shared.gaps.lock().unwrap_or_else(|e| e.into_inner());
            match g.last_mut() {
                Some((a, k)) if *a + *k == at => *k += n as u64,
                _ => g.push((at, n as u64)),
            }
        }
    }
}

fn build_out<T>(
    dev: &Device,
    cfg: StreamConfig,
    shared: Arc<StreamShared>,
    signal: Vec<f32>,
    timeout: Duration,
    only: Option<usize>,
) -> Result<cpal::Stream, cpal::Error>
where
    T: SizedSample + FromSample<f32>,
{
    let ch = usize::from(cfg.channels.max(1));
    let mut pos = 0usize;
    let s2 = shared.clone();
    dev.build_output_stream::<T, _, _>(
        cfg,
        move |data: &mut [T], info: &OutputCallbackInfo| {
            if !s2.out_started.load(Ordering::Relaxed) {
                if let Ok(mut t) = s2.out_t0.try_lock() {
                    *t = Some(info.timestamp().playback);
                }
                s2.out_started.store(true, Ordering::SeqCst);
            }
            for frame in data.chunks_exact_mut(ch) {
                let v = signal.get(pos).copied().unwrap_or(0.0);
                for (i, s) in frame.iter_mut().enumerate() {
                    let on = only.is_none_or(|c| c == i);
                    *s = T::from_sample(if on { v } else { 0.0 });
                }
                pos += 1;
            }
            let before = s2
                .frames_out
                .fetch_add((data.len() / ch) as u64, Ordering::Relaxed);
            if let Ok(mut t) = s2.out_timeline.try_lock() {
                t.push((before, info.timestamp().playback));
            }
        },
        on_error(shared, false),
        Some(timeout),
    )
}

fn build_error(dir: &str, dev: &Device, e: cpal::Error) -> CaptureError {
    CaptureError(format!(
        "cannot open {dir} {} ({}): {}{}",
        device_id(dev),
        device_name(dev),
        clean(&e),
        hint()
    ))
}

/// Builds the (stopped) input stream: the kept channels (`c.keep`, interleaved) of the first
/// `total` frames go to `tx`.
pub fn input_stream(
    dev: &Device,
    c: &Chosen,
    shared: Arc<StreamShared>,
    tx: SyncSender<Vec<f32>>,
    total: u64,
    timeout: Duration,
) -> Result<cpal::Stream, CaptureError> {
    let (cfg, keep) = (c.config, c.keep.clone());
    let r = match c.format {
        SampleFormat::F32 => build_in::<f32>(dev, cfg, keep, shared, tx, total, timeout),
        SampleFormat::I32 => build_in::<i32>(dev, cfg, keep, shared, tx, total, timeout),
        SampleFormat::F64 => build_in::<f64>(dev, cfg, keep, shared, tx, total, timeout),
        SampleFormat::I16 => build_in::<i16>(dev, cfg, keep, shared, tx, total, timeout),
        SampleFormat::U16 => build_in::<u16>(dev, cfg, keep, shared, tx, total, timeout),
        SampleFormat::I8 => build_in::<i8>(dev, cfg, keep, shared, tx, total, timeout),
        SampleFormat::U8 => build_in::<u8>(dev, cfg, keep, shared, tx, total, timeout),
        f => {
            return Err(CaptureError(format!(
                "input sample format {f} is not supported"
            )))
        }
    };
    r.map_err(|e| build_error("input", dev, e))
}

/// Builds the (stopped) output stream playing `signal` on every channel, then silence.
pub fn output_stream(
    dev: &Device,
    c: &Chosen,
    shared: Arc<StreamShared>,
    signal: Vec<f32>,
    timeout: Duration,
    speaker: Speaker,
) -> Result<cpal::Stream, CaptureError> {
    let cfg = c.config;
    let only = speaker.channel().filter(|_| cfg.channels >= 2);
    let r = match c.format {
        SampleFormat::F32 => build_out::<f32>(dev, cfg, shared, signal, timeout, only),
        SampleFormat::I32 => build_out::<i32>(dev, cfg, shared, signal, timeout, only),
        SampleFormat::F64 => build_out::<f64>(dev, cfg, shared, signal, timeout, only),
        SampleFormat::I16 => build_out::<i16>(dev, cfg, shared, signal, timeout, only),
        SampleFormat::U16 => build_out::<u16>(dev, cfg, shared, signal, timeout, only),
        SampleFormat::I8 => build_out::<i8>(dev, cfg, shared, signal, timeout, only),
        SampleFormat::U8 => build_out::<u8>(dev, cfg, shared, signal, timeout, only),
        f => {
            return Err(CaptureError(format!(
                "output sample format {f} is not supported"
            )))
        }
    };
    r.map_err(|e| build_error("output", dev, e))
}

/// With one speaker chosen, the same rate and format with at least two output channels.
pub fn stereo_output(
    output: &Device,
    co: Chosen,
    buffer_frames: u32,
) -> Result<Chosen, CaptureError> {
    if co.config.channels >= 2 {
        return Ok(co);
    }
    let outs: Vec<_> = output
        .supported_output_configs()
        .map_err(|e| {
            CaptureError(format!(
                "output {}: cannot query its formats: {}",
                device_id(output),
                clean(&e)
            ))
        })?
        .filter(|r| r.channels() >= 2)
        .collect();
    pick(&outs, co.config.sample_rate, buffer_frames).ok_or_else(|| {
        CaptureError(format!(
            "--speaker left/right needs a stereo output, but {} ({}) offers only one channel at {} Hz",
            device_id(output),
            device_name(output),
            co.config.sample_rate
        ))
    })
}

/// Signed difference b - a between two stream instants, s.
pub fn instant_diff_s(a: StreamInstant, b: StreamInstant) -> f64 {
    match b.checked_duration_since(a) {
        Some(d) => d.as_secs_f64(),
        None => -a.checked_duration_since(b).map_or(0.0, |d| d.as_secs_f64()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block the channel refuses is lost, counted and located, and the next block that gets
    /// through carries silence in its place: the stream keeps its length and every later sample
    /// its time. Past the total, owed silence is still delivered.
    #[test]
    fn lost_frames_are_located_and_filled_with_silence() {
        let shared = StreamShared::default();
        let mut f = Feed {
            sent: 0,
            owed: 0,
            total: 10,
            width: 1,
        };
        let mut out: Vec<f32> = Vec::new();
        fn deliver(ok: bool, out: &mut Vec<f32>) -> impl FnOnce(Vec<f32>) -> bool + '_ {
            move |b| {
                if ok {
                    out.extend(b);
                }
                ok
            }
        }
        f.push(
            [1.0, 2.0, 3.0].into_iter(),
            3,
            deliver(true, &mut out),
            &shared,
        );
        f.push([4.0, 5.0].into_iter(), 2, deliver(false, &mut out), &shared);
        f.push([6.0].into_iter(), 1, deliver(false, &mut out), &shared);
        f.push([7.0, 8.0].into_iter(), 2, deliver(true, &mut out), &shared);
        f.push(
            [9.0, 10.0].into_iter(),
            2,
            deliver(false, &mut out),
            &shared,
        );
        // The total is reached; the owed silence goes with the next callback.
        f.push([11.0].into_iter(), 1, deliver(true, &mut out), &shared);
        assert_eq!(out, [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 7.0, 8.0, 0.0, 0.0]);
        assert_eq!(shared.dropped.load(Ordering::SeqCst), 5);
        assert_eq!(*shared.gaps.lock().unwrap(), vec![(3, 3), (8, 2)]);
    }

    /// With several channels kept, a lost block is owed as that many samples a frame: the next
    /// block's silence is whole frames, and the frame count (not the sample count) ends it.
    #[test]
    fn several_channels_are_owed_whole_frames() {
        let shared = StreamShared::default();
        let mut f = Feed {
            sent: 0,
            owed: 0,
            total: 3,
            width: 2,
        };
        let mut out: Vec<f32> = Vec::new();
        f.push([1.0, -1.0].into_iter(), 1, |_| false, &shared);
        f.push(
            [2.0, -2.0, 3.0, -3.0, 4.0, -4.0].into_iter(),
            3,
            |b| {
                out.extend(b);
                true
            },
            &shared,
        );
        assert_eq!(out, [0.0, 0.0, 2.0, -2.0, 3.0, -3.0]);
        assert_eq!(*shared.gaps.lock().unwrap(), vec![(0, 1)]);
    }

    /// The input keeps every channel it offers up to `want` (a sound server's 1..32 gives
    /// `want`: 2 by default, 8 for a preset of 8 mics), or the fewest above it; `--mono` the
    /// fewest that hold the imaging channel, that channel alone; the output the fewest.
    #[test]
    fn the_input_opens_every_channel_and_mono_keeps_one() {
        let r = |ch: u16, f: SampleFormat| {
            SupportedStreamConfigRange::new(ch, 8_000, 96_000, SupportedBufferSize::Unknown, f)
        };
        let server: Vec<_> = (1..=32).map(|c| r(c, SampleFormat::F32)).collect();
        let all = InputChannels::default();
        let c = all.pick(&server, 48_000, 4800).unwrap();
        assert_eq!(c.config.channels, DEFAULT_INPUT_CHANNELS);
        let eight = InputChannels {
            want: MAX_INPUT_CHANNELS,
            ..all
        };
        let c = eight.pick(&server, 48_000, 4800).unwrap();
        assert_eq!(c.keep, (0..8).collect::<Vec<_>>());
        let two = InputChannels {
            want: 2,
            imaging: 1,
            ..all
        };
        let c = two.pick(&server, 48_000, 4800).unwrap();
        assert_eq!((c.config.channels, c.imaging), (2, 1));
        // A 4-channel-only array with a 2-mic preset: all four.
        let quad = [r(4, SampleFormat::I16)];
        assert_eq!(two.pick(&quad, 48_000, 4800).unwrap().keep.len(), 4);
        let one = InputChannels {
            keep: Keep::One,
            imaging: 1,
            ..all
        };
        let c = one.pick(&server, 48_000, 4800).unwrap();
        assert_eq!(
            (c.config.channels, c.keep.clone(), c.imaging),
            (2, vec![1], 0)
        );
        // Float before integer at the same count; nothing at a rate outside the ranges.
        let mixed = [
            r(2, SampleFormat::I16),
            r(2, SampleFormat::F32),
            r(1, SampleFormat::F32),
        ];
        let c = all.pick(&mixed, 48_000, 4800).unwrap();
        assert_eq!((c.config.channels, c.format), (2, SampleFormat::F32));
        assert!(all.pick(&mixed, 192_000, 4800).is_none());
        let out = pick(&mixed, 48_000, 4800).unwrap();
        assert_eq!(out.config.channels, 1);
    }
}
