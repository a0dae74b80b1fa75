//! `aim capture --period-ms auto` through the PulseAudio loopback with a simulated reverberant room
//! between the speaker and the microphone (issue 26): the test reads the loopback sink's monitor,
//! convolves it with aim-sim's room impulse response (RT60 0.4 and 0.8 s, the direct path at the
//! fixtures' level against the room) and writes it into a FIFO that a pipe source reads, which the
//! capture records (`PULSE_SOURCE`; a `pacat` into a second null sink put 2 s of delay in between). The period the room check picks is compared with what `aim
//! calibrate room` recommends for the same simulated room, and the shapes imaged at that period
//! (simulated swipes: the loopback has no object that moves) with the direct path alone.
use crate::stream::{loopback, server_or_skip};
use crate::util::{aim, fixture, pactl_load, process_report, scratch, simulate_to, PulseModules};
use aim_dsp::fft::Fft;
use aim_dsp::geometry::Acquisition;
use aim_dsp::C64;
use std::io::{Read, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Samples per block the room convolves at a time (100 ms at 48 kHz).
const BLOCK: usize = 4800;

/// The fixture room_rectangle_08.toml with `rt60` and, when given, a period and no room.
fn scene_text(rt60: f64, period_s: Option<f64>, room: bool) -> String {
    let t = std::fs::read_to_string(fixture("scenes/room_rectangle_08.toml")).unwrap();
    let mut t = t.replace("rt60_s = 0.8", &format!("rt60_s = {rt60}"));
    if let Some(p) = period_s {
        t = t.replace(
            "range_m = 0.40",
            &format!("range_m = 0.40\nperiod_ms = {}", p * 1e3),
        );
    }
    if !room {
        t = t[..t.find("[room]").unwrap()].to_string();
    }
    t
}

/// The speaker-to-mic response the loopback plays through: the direct path (1) and the room's
/// images at the fixtures' level (speaker at 1 m = the direct path x 5 mm, docs/room.md).
fn room_response(rt60: f64) -> Vec<f64> {
    let scene = aim_sim::scene::parse_scene(&scene_text(rt60, None, true)).unwrap();
    let acq = Acquisition {
        sample_rate: 48_000.0,
        ..Acquisition::default()
    };
    let room = aim_sim::room::resolve(scene.room.as_ref().unwrap(), &acq).unwrap();
    let mut h = aim_sim::room::impulse_response(&room, &acq, 0.005, scene.seed);
    h[0] += 1.0;
    h
}

/// A child process killed when dropped.
struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Runs the room: `parec` of the loopback sink's monitor, overlap-add convolution with `h`,
/// written to the FIFO `fifo`, until `stop`. Returns `parec` (killed on drop) and the thread.
fn run_room(
    h: Vec<f64>,
    fifo: &Path,
    stop: Arc<AtomicBool>,
) -> (Kill, std::thread::JoinHandle<()>) {
    let fmt = [
        "--raw",
        "--format=float32le",
        "--rate=48000",
        "--channels=1",
    ];
    let mut rec = Command::new("parec")
        .args(fmt)
        .args(["-d", "aim_sink.monitor", "--latency-msec=10"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("parec runs");
    let mut input = rec.stdout.take().unwrap();
    let mut output = std::fs::OpenOptions::new()
        .write(true)
        .open(fifo)
        .expect("the pipe source's FIFO opens");
    let n = (BLOCK + h.len()).next_power_of_two();
    let mut fft = Fft::new();
    let mut hf: Vec<C64> = h.iter().map(|&v| C64::new(v, 0.0)).collect();
    hf.resize(n, C64::new(0.0, 0.0));
    fft.forward(&mut hf);
    let t = std::thread::spawn(move || {
        let mut acc = vec![0.0f64; n];
        let mut bytes = vec![0u8; BLOCK * 4];
        let mut buf = vec![C64::new(0.0, 0.0); n];
        while !stop.load(Ordering::SeqCst) {
            if input.read_exact(&mut bytes).is_err() {
                return;
            }
            for (b, c) in buf.iter_mut().zip(bytes.chunks_exact(4)) {
                *b = C64::new(f64::from(f32::from_le_bytes(c.try_into().unwrap())), 0.0);
            }
            buf[BLOCK..].fill(C64::new(0.0, 0.0));
            fft.forward(&mut buf);
            for (b, g) in buf.iter_mut().zip(&hf) {
                *b *= g;
            }
            fft.inverse(&mut buf);
            for (a, b) in acc.iter_mut().zip(&buf) {
                *a += b.re / n as f64;
            }
            let out: Vec<u8> = acc[..BLOCK]
                .iter()
                .flat_map(|&v| (v as f32).to_le_bytes())
                .collect();
            acc.copy_within(BLOCK.., 0);
            let len = acc.len();
            acc[len - BLOCK..].fill(0.0);
            if output.write_all(&out).is_err() {
                return;
            }
        }
    });
    (Kill(rec), t)
}

/// The period `aim calibrate room --scene` recommends for the room (kept when it says keep), ms.
fn recommended_ms(scene: &Path) -> f64 {
    let o = aim(&["calibrate", "room", "--scene", scene.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let line = out
        .lines()
        .find(|l| l.starts_with("recommended:"))
        .unwrap_or_else(|| panic!("{out}"));
    match line.strip_prefix("recommended: a period of ") {
        Some(r) => r.split(' ').next().unwrap().parse().unwrap(),
        None => 100.0,
    }
}

/// The shape's similarity to its truth, imaged as `aim process` does from the scene's trace.
fn similarity(d: &Path, name: &str, text: &str) -> f64 {
    let s = d.join(format!("{name}.toml"));
    std::fs::write(&s, text).unwrap();
    let wav = simulate_to(&s, &d.join(format!("{name}.wav")));
    let r = process_report(&wav, &d.join(format!("{name}.report.json")), &[]);
    r["truth"]["similarity"].as_f64().unwrap()
}

#[test]
fn capture_period_auto_fits_a_reverberant_room_played_through_the_loopback() {
    let d = scratch("capture-auto");
    let _one = loopback();
    if !server_or_skip(&d) {
        return;
    }
    for rt60 in [0.4, 0.8] {
        let fifo = d.join(format!("room-{rt60}.fifo"));
        // The pipe source the room writes into, unloaded when dropped.
        let _source = PulseModules(vec![pactl_load(&[
            "module-pipe-source",
            "source_name=aim_room",
            &format!("file={}", fifo.display()),
            "format=float32le",
            "rate=48000",
            "channels=1",
        ])
        .unwrap()]);
        let stop = Arc::new(AtomicBool::new(false));
        let (rec, t) = run_room(room_response(rt60), &fifo, stop.clone());
        // The room's first output reaches the sink before the capture opens.
        std::thread::sleep(std::time::Duration::from_millis(500));
        let wav = d.join(format!("auto-{rt60}.wav"));
        let capture = || {
            Command::new(env!("CARGO_BIN_EXE_aim"))
                .args(["capture", "-o", wav.to_str().unwrap(), "--countdown", "0"])
                .args(["--seconds", "1", "--period-ms", "auto"])
                .env("PULSE_SOURCE", "aim_room")
                .output()
                .expect("aim runs")
        };
        let mut o = capture();
        // A device that fails under a loaded machine (ALSA's I/O error from the sound server) is
        // the test machine's, not the room check's: one more try, and the first error shown.
        if String::from_utf8_lossy(&o.stderr).contains("stream failed") {
            eprintln!(
                "RT60 {rt60}: retrying after: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            o = capture();
        }
        stop.store(true, Ordering::SeqCst);
        drop(rec);
        let _ = t.join();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "RT60 {rt60}: {err}");
        let check = err
            .lines()
            .find(|l| l.starts_with("room check: reverberation"))
            .unwrap_or_else(|| panic!("RT60 {rt60}: no room check: {err}"));
        eprintln!("RT60 {rt60}: {check}");
        let side: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(wav.with_extension("json")).unwrap())
                .unwrap();
        let period_ms = side["acquisition"]["period_s"].as_f64().unwrap() * 1e3;
        // The capture records at the period it announced, and finds every chirp at it.
        let said = [("a period of ", " ms"), ("keeping ", " ms")]
            .iter()
            .find_map(|(a, b)| {
                let r = &check[check.find(a)? + a.len()..];
                r[..r.find(b)?].parse::<f64>().ok()
            });
        assert_eq!(
            said,
            Some(period_ms),
            "RT60 {rt60}: {period_ms} ms in the sidecar: {check}"
        );
        let n = side["acquisition"]["n_chirps"].as_u64().unwrap();
        assert!(
            err.contains(&format!("{n}/{n} chirps")),
            "RT60 {rt60}: {err}"
        );
        // The check's short train agrees with the full train's measurement of the same room.
        let scene = d.join(format!("room-{rt60}.toml"));
        std::fs::write(&scene, scene_text(rt60, None, true)).unwrap();
        let want = recommended_ms(&scene);
        eprintln!("RT60 {rt60}: auto {period_ms} ms, calibrate room {want} ms");
        assert!(
            (period_ms - want).abs() <= 50.0 + 1e-9,
            "RT60 {rt60}: auto {period_ms} ms, calibrate room {want} ms"
        );
        // At that period the room images within 0.03 of the direct path alone (the bar).
        let p = Some(period_ms / 1e3);
        let room = similarity(&d, &format!("room-{rt60}-at"), &scene_text(rt60, p, true));
        let alone = similarity(&d, &format!("alone-{rt60}-at"), &scene_text(rt60, p, false));
        eprintln!("RT60 {rt60} at {period_ms} ms: room {room:.3}, direct path alone {alone:.3}");
        assert!(
            room >= alone - 0.03,
            "RT60 {rt60} at {period_ms} ms: room {room}, direct alone {alone}"
        );
    }
}
