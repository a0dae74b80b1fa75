//! Two microphones through a live capture (issue 27): a two-channel PulseAudio pipe source is the
//! capture's microphone (`PULSE_SOURCE`; its chirps go to a private null sink, `PULSE_SINK`). It
//! plays `aim chirp`'s train on channel 0 and the same train D samples later, at -0.5 times, on
//! channel 1; `aim capture --device galaxy-s7` must record both channels, each its own content,
//! channel 1 exactly D samples after channel 0, write the preset's two mics to the sidecar, and
//! `aim process --height-npy` must run on the recording with them. Skipped without a sound
//! server (.ci/pulse-setup.sh starts one); a failure with AIM_REQUIRE_LOOPBACK=1.
use crate::stream::server_or_skip;
use crate::util::{aim, pactl_load, scratch, PulseModules};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Sample rate of the pipe source and the capture, Hz.
const FS: usize = 48_000;

/// Channel 1's delay after channel 0, samples (not a multiple of anything the chain uses).
const DELAY: usize = 23;

/// Channel 1's gain against channel 0.
const GAIN: f32 = -0.5;

/// Index of the largest |a . b shifted by lag| over lags in `range` (b[n + lag] against a[n]).
fn best_lag(a: &[f64], b: &[f64], range: std::ops::Range<isize>) -> (isize, f64) {
    range
        .map(|lag| {
            let s: f64 = (0..a.len())
                .filter_map(|n| {
                    let m = n as isize + lag;
                    (m >= 0 && (m as usize) < b.len()).then(|| a[n] * b[m as usize])
                })
                .sum();
            (lag, s)
        })
        .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
        .unwrap()
}

#[test]
fn two_channels_are_recorded_apart_and_give_a_height_map() {
    // One capture at a time in this binary: a second one at once starves the first under load.
    let _one = crate::stream::loopback();
    let d = scratch("two-mic-loopback");
    if !server_or_skip(&d) {
        return;
    }
    let s = |p: &Path| p.to_str().unwrap().to_string();
    // The played train: 10 chirps after 0.3 s of silence.
    let train = d.join("train.wav");
    let o = aim(&[
        "chirp",
        "-o",
        &s(&train),
        "--seconds",
        "1",
        "--lead-in",
        "0.3",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let x: Vec<f32> = aim_audio::read_wav(&train).unwrap().channels[0]
        .iter()
        .map(|&v| v as f32)
        .collect();
    let id = std::process::id();
    let (source, sink) = (format!("aim_two_mic_{id}"), format!("aim_two_mic_out_{id}"));
    let fifo = d.join("mic.fifo");
    let mut mods = PulseModules(Vec::new());
    mods.0.push(
        pactl_load(&[
            "module-pipe-source",
            &format!("source_name={source}"),
            &format!("file={}", fifo.display()),
            "format=float32le",
            &format!("rate={FS}"),
            "channels=2",
            "channel_map=front-left,front-right",
        ])
        .unwrap(),
    );
    mods.0.push(
        pactl_load(&[
            "module-null-sink",
            &format!("sink_name={sink}"),
            &format!("rate={FS}"),
            "format=float32le",
            "channels=2",
        ])
        .unwrap(),
    );
    // Stereo frames: (x[n], GAIN x[n - DELAY]).
    let stereo: Vec<f32> = (0..x.len() + DELAY)
        .flat_map(|n| {
            let a = x.get(n).copied().unwrap_or(0.0);
            let b = n.checked_sub(DELAY).and_then(|m| x.get(m)).copied();
            [a, GAIN * b.unwrap_or(0.0)]
        })
        .collect();
    let mut w = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
    let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
    let stop = Arc::new(AtomicBool::new(false));
    let st = stop.clone();
    // 10 ms blocks at the wall clock's pace (20 ms ahead): silence until the capture names its
    // devices, then the two channels.
    let feeder = std::thread::spawn(move || {
        const BLOCK: usize = FS / 100;
        let t0 = Instant::now();
        let (mut written, mut at, mut playing) = (0usize, 0usize, false);
        while !st.load(Ordering::SeqCst) {
            playing |= go_rx.try_recv().is_ok();
            if (written as f64 / FS as f64) > t0.elapsed().as_secs_f64() + 0.02 {
                std::thread::sleep(Duration::from_millis(2));
                continue;
            }
            let mut block = [0f32; 2 * BLOCK];
            if playing {
                let k = (2 * BLOCK).min(stereo.len() - at);
                block[..k].copy_from_slice(&stereo[at..at + k]);
                at += k;
            }
            let bytes: Vec<u8> = block.iter().flat_map(|v| v.to_le_bytes()).collect();
            if w.write_all(&bytes).is_err() {
                return;
            }
            written += BLOCK;
        }
    });
    let rec = d.join("rec.wav");
    let mut child = Command::new(env!("CARGO_BIN_EXE_aim"))
        .args([
            "capture",
            "-o",
            &s(&rec),
            "--countdown",
            "0",
            "--seconds",
            "1",
        ])
        .args(["--device", "galaxy-s7"])
        .env("PULSE_SOURCE", &source)
        .env("PULSE_SINK", &sink)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = String::new();
    for line in BufReader::new(child.stderr.take().unwrap())
        .lines()
        .map_while(Result::ok)
    {
        if line.starts_with("input ") {
            let _ = go_tx.send(());
        }
        err.push_str(&line);
        err.push('\n');
    }
    let ok = child.wait().unwrap().success();
    stop.store(true, Ordering::SeqCst);
    drop(mods);
    let _ = feeder.join();
    assert!(ok, "{err}");
    // Both channels, each its own content: channel 0 holds the train, channel 1 the train
    // DELAY samples later at GAIN, to float precision.
    let wav = aim_audio::read_wav(&rec).unwrap();
    assert_eq!(wav.channels.len(), 2, "{err}");
    let (c0, c1) = (&wav.channels[0], &wav.channels[1]);
    let peak = c0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak > 0.1, "channel 0 holds the train (peak {peak}): {err}");
    let (lag, dot) = best_lag(c0, c1, -100..100);
    assert_eq!(lag, DELAY as isize, "channel 1's delay after channel 0");
    assert!(dot < 0.0, "channel 1 is the negated train");
    let resid = (0..c0.len() - DELAY)
        .map(|n| (c1[n + DELAY] - f64::from(GAIN) * c0[n]).abs())
        .fold(0.0f64, f64::max);
    assert!(
        resid < 1e-4 * peak,
        "channel 1 - GAIN x channel 0 up to {resid}"
    );
    // The sidecar: the preset's two mics upright, the imaging channel.
    let side = aim_audio::Sidecar::load_for(&rec).unwrap().unwrap();
    let preset = aim_audio::presets::find("galaxy-s7", None).unwrap();
    let up = aim_audio::presets::Orientation::Upright;
    assert_eq!(side.mics_m, preset.mics(up, aim_audio::Speaker::Both));
    assert_eq!(side.orientation, Some(up));
    assert_eq!(side.channel, Some(0));
    // The height map runs on the recording with the sidecar's mics, on the image's grid.
    let (h, im) = (d.join("h.npy"), d.join("i.npy"));
    let o = aim(&[
        "process",
        &s(&rec),
        "--npy",
        &s(&im),
        "--height-npy",
        &s(&h),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (r, c, _) = aim_audio::npy::read_npy_f32(&h).unwrap();
    let (ri, ci, _) = aim_audio::npy::read_npy_f32(&im).unwrap();
    assert_eq!((r, c), (ri, ci));
    let _ = std::fs::remove_dir_all(&d);
}
