//! The capture class (issue 33): `aim capture --process` held to `aim process`'s promises on the
//! recordings a microphone could deliver. A PulseAudio pipe source plays each recording as the
//! capture's microphone (`PULSE_SOURCE`; its chirps go to a private null sink, `PULSE_SINK`), so
//! the capture records it as it would a room; the expectation is the one `aim process` meets on
//! the same recording (the honest class runs `aim process` on each with the capture's
//! acquisition, [`MIC_FLAGS`]), and `aim process` on the WAV the capture wrote is held to it too.
//! Every process case of the other classes is listed: run here (by its counterpart's name) or
//! not applicable, with the reason, and counted. Skipped without a sound server; a failure
//! with AIM_REQUIRE_LOOPBACK=1.
use crate::pulse::{pactl_load, PulseModules};
use crate::{
    bin, check_cases, formats_cases, honest_cases, parser_cases, s, scratch, sizes_cases, snapshot,
    wavgen, Case, Expect,
};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Sender};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// The swipe of every capture here, s: 20 chirps over 10 cm, a 3.5 s recording with the lead-in
/// and the tail (short, so the class adds about a minute and a half).
const SECONDS: &str = "2";

/// The flags that give `aim process` a `--seconds 2` capture's acquisition (20 chirps, 10 cm).
pub const MIC_FLAGS: [&str; 4] = ["--chirps", "20", "--aperture-m", "0.1"];

/// A simulated scene's acquisition for the microphone's recordings: the capture's train and half
/// a second of the room's decay after it.
const MIC_ACQ: &str = "n_chirps = 20\naperture_m = 0.1\ntail_s = 0.5\n";

/// Sample rate of the recordings and of the pipe source, Hz.
const FS: usize = 48_000;

/// Silence the pipe source plays before a recording, s: the capture's first blocks (its streams
/// start a little after it says which devices it opened).
const LEAD_S: f64 = 0.3;

/// One recording a microphone could deliver, and what `aim process` says of it.
pub struct Recording {
    pub name: &'static str,
    pub samples: Vec<f64>,
    pub expect: Expect,
}

/// Renders `scene` (TOML) with this build's `aim simulate`; channel 0 of the trace.
fn simulated(d: &Path, name: &str, scene: &str) -> Vec<f64> {
    let sc = d.join(format!("{name}.toml"));
    std::fs::write(&sc, scene).unwrap();
    let out = d.join(format!("{name}.wav"));
    let o = Command::new(bin())
        .args(["simulate", &s(&sc), "-o", &s(&out)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let w = aim_audio::read_wav(&out).unwrap();
    assert_eq!(w.sample_rate as usize, FS);
    w.channels[0].clone()
}

/// `x` with everything above `hz` removed (a microphone's or codec's low-pass): brick wall.
fn low_pass(x: &[f64], hz: f64) -> Vec<f64> {
    use aim_dsp::C64;
    let n = x.len().next_power_of_two();
    let mut b: Vec<C64> = x.iter().map(|&v| C64::new(v, 0.0)).collect();
    b.resize(n, C64::new(0.0, 0.0));
    let mut fft = aim_dsp::fft::Fft::new();
    fft.forward(&mut b);
    let cut = (hz / FS as f64 * n as f64) as usize;
    for (k, v) in b.iter_mut().enumerate() {
        if k.min(n - k) > cut {
            *v = C64::new(0.0, 0.0);
        }
    }
    fft.inverse(&mut b);
    b[..x.len()].iter().map(|v| v.re / n as f64).collect()
}

/// The microphone's recordings (made once for the suite): what a phone or laptop microphone
/// could hand a capture, each with `aim process`'s verdict on it under [`MIC_FLAGS`].
pub fn recordings() -> &'static [Recording] {
    static R: OnceLock<Vec<Recording>> = OnceLock::new();
    R.get_or_init(|| {
        let d = scratch("mic");
        // A point with the speaker heard directly, as every phone's or laptop's microphone
        // hears it (the level of the room fixtures, docs/room.md); without it sync times the
        // echo, whose delay drifts along the swipe, and takes the drift for two clocks.
        let point = |extra: &str| {
            format!("name = \"mic\"\nseed = 1\n[acquisition]\nrange_m = 0.40\n{MIC_ACQ}{extra}[[point]]\nx = 0.03\ny = 0.42\n[interference.direct]\nlevel_db = 90.0\ndistance_m = 0.005\n")
        };
        let p = simulated(&d, "point", &point(""));
        let n = p.len();
        let peak = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let low = point("f0 = 3000.0\nf1 = 6000.0\n");
        let room = std::fs::read_to_string(crate::fixture("scenes/room_rectangle_08.toml"))
            .unwrap()
            .replacen("[acquisition]\n", &format!("[acquisition]\n{MIC_ACQ}"), 1);
        let r = |name, samples, expect| Recording {
            name,
            samples,
            expect,
        };
        vec![
            r("mic-point", p.clone(), Expect::Ok),
            r("mic-silence", vec![0.0; n], Expect::Fail("silent")),
            r("mic-denormal", vec![1e-40; n], Expect::Fail("silent")),
            r(
                "mic-white-noise",
                wavgen::noise(n, 0.2, 7),
                Expect::Fail("no chirps found"),
            ),
            r("mic-dc", vec![0.3; n], Expect::Fail("no chirps found")),
            r(
                "mic-hum",
                (0..n)
                    .map(|i| 0.3 * (2.0 * std::f64::consts::PI * 50.0 * i as f64 / FS as f64).sin())
                    .collect(),
                Expect::Fail("no chirps found"),
            ),
            r(
                "mic-wrong-band",
                simulated(&d, "low", &low),
                Expect::Fail("no chirps found"),
            ),
            r(
                "mic-two-clocks",
                simulated(&d, "clock", &point("clock_ppm = 100.0\n")),
                Expect::Warn("two clocks"),
            ),
            r("mic-band-cut", low_pass(&p, 16_000.0), Expect::Warn("band cut")),
            r(
                "mic-low-passed",
                low_pass(&p, 12_000.0),
                Expect::Fail("band stops"),
            ),
            // Clipped at an eighth of the peak (the mic's gain too high): `aim process` has no
            // clipping check, so both image it without a word.
            r(
                "mic-clipped",
                p.iter().map(|v| v.clamp(-peak / 8.0, peak / 8.0)).collect(),
                Expect::Ok,
            ),
            // The room's reverberation over the echoes at this period: seen only with the decay
            // after the last chirp (the capture's checks before issue 33's last mend stopped at
            // the rows, so this warning never came).
            r(
                "mic-room",
                simulated(&d, "room", &room),
                Expect::Warn("room: the earlier chirps' reverberation"),
            ),
        ]
    })
}

/// A PulseAudio pipe source playing silence, and a recording when asked; its FIFO is written at
/// the recording's pace by a thread. Unloaded (with the private output sink) when dropped.
struct Mic {
    source: String,
    sink: String,
    modules: PulseModules,
    play: Sender<Vec<f32>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Mic {
    fn open(d: &Path) -> Result<Mic, String> {
        let id = std::process::id();
        let source = format!("aim_hostile_mic_{id}");
        let sink = format!("aim_hostile_out_{id}");
        let fifo = d.join("mic.fifo");
        let modules = PulseModules(vec![pactl_load(&[
            "module-pipe-source",
            &format!("source_name={source}"),
            &format!("file={}", fifo.display()),
            "format=float32le",
            &format!("rate={FS}"),
            "channels=1",
        ])?]);
        let out = pactl_load(&[
            "module-null-sink",
            &format!("sink_name={sink}"),
            &format!("rate={FS}"),
            "format=float32le",
            "channels=2",
        ]);
        let (play, rx) = channel::<Vec<f32>>();
        let stop = Arc::new(AtomicBool::new(false));
        // Built before the sink's result is looked at, so a failure unloads the source.
        let mut mic = Mic {
            source,
            sink,
            modules,
            play,
            stop: stop.clone(),
            thread: None,
        };
        mic.modules.0.push(out?);
        let mut w = std::fs::OpenOptions::new()
            .write(true)
            .open(&fifo)
            .map_err(|e| format!("{}: {e}", fifo.display()))?;
        // 10 ms blocks, written when the wall clock reaches them (20 ms ahead), so the source
        // delivers the recording at its own pace, and silence between recordings.
        mic.thread = Some(std::thread::spawn(move || {
            const BLOCK: usize = FS / 100;
            let t0 = Instant::now();
            let mut written = 0usize;
            let mut now_playing: Vec<f32> = Vec::new();
            let mut at = 0usize;
            while !stop.load(Ordering::SeqCst) {
                if let Ok(x) = rx.try_recv() {
                    now_playing = x;
                    at = 0;
                }
                let due = t0.elapsed().as_secs_f64() + 0.02;
                if (written as f64 / FS as f64) > due {
                    std::thread::sleep(Duration::from_millis(2));
                    continue;
                }
                let mut block = [0f32; BLOCK];
                let k = BLOCK.min(now_playing.len() - at);
                block[..k].copy_from_slice(&now_playing[at..at + k]);
                at += k;
                let bytes: Vec<u8> = block.iter().flat_map(|v| v.to_le_bytes()).collect();
                if w.write_all(&bytes).is_err() {
                    return;
                }
                written += BLOCK;
            }
        }));
        Ok(mic)
    }
}

impl Drop for Mic {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // The source first: an idle one stops reading its FIFO, and the writer's blocked write
        // then ends (a broken pipe) instead of waiting for it.
        self.modules.unload();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// What a capture through [`Mic`] ended in.
struct Captured {
    code: Option<i32>,
    stderr: String,
}

/// `aim capture -o WAV --countdown 0 --seconds 2 --process` with `mic` as its microphone, `x`
/// played from the moment the capture names its devices (after [`LEAD_S`] of silence).
fn capture_through(mic: &Mic, wav: &Path, x: &[f64]) -> Captured {
    let mut child = Command::new(bin())
        .args([
            "capture",
            "-o",
            &s(wav),
            "--countdown",
            "0",
            "--seconds",
            SECONDS,
        ])
        .arg("--process")
        .env("PULSE_SOURCE", &mic.source)
        .env("PULSE_SINK", &mic.sink)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lead = vec![0f32; (LEAD_S * FS as f64) as usize];
    lead.extend(x.iter().map(|&v| v as f32));
    let mut lead = Some(lead);
    let mut stderr = String::new();
    for line in BufReader::new(child.stderr.take().unwrap())
        .lines()
        .map_while(Result::ok)
    {
        if line.starts_with("input ") {
            if let Some(l) = lead.take() {
                let _ = mic.play.send(l);
            }
        }
        stderr.push_str(&line);
        stderr.push('\n');
    }
    let code = child.wait().unwrap().code();
    Captured { code, stderr }
}

/// Checks a capture of a recording against `aim process`'s expectation on it: a refusal is exit 1
/// and one `error:` line (the last) with process's words, the WAV and sidecar kept and no image;
/// a warning is exit 0 and a `warning:` line with them; a success exit 0; never a panic or a
/// temporary left. Returns why not (empty: held).
fn judge(c: &Captured, expect: &Expect, dir: &Path, wav: &Path) -> Vec<String> {
    let lines: Vec<&str> = c.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    let errors: Vec<&&str> = lines.iter().filter(|l| l.starts_with("error:")).collect();
    let mut why = Vec::new();
    if c.stderr.contains("panicked") || c.code.is_none() {
        why.push("panic or signal".to_string());
    }
    let images: Vec<PathBuf> = crate_outputs(wav)
        .into_iter()
        .filter(|p| p.exists())
        .collect();
    if snapshot(dir)
        .keys()
        .any(|p| p.to_string_lossy().contains(".aim-tmp"))
    {
        why.push("temporary left".into());
    }
    let warned = |w: &str| {
        lines
            .iter()
            .any(|l| l.starts_with("warning:") && l.to_lowercase().contains(&w.to_lowercase()))
    };
    if let Expect::Fail(w) = expect {
        if c.code != Some(1) {
            why.push(format!("exit {:?}, not 1", c.code));
        }
        let last_is_error = lines.last().is_some_and(|l| l.starts_with("error:"));
        if errors.len() != 1 || !last_is_error {
            why.push("not one error: line, last".into());
        } else if !errors[0].to_lowercase().contains(&w.to_lowercase()) {
            why.push(format!("'{w}' not in the error"));
        }
        if !images.is_empty() {
            why.push(format!("images of a refused recording: {images:?}"));
        }
        if !wav.exists() || !aim_audio::sidecar::sidecar_path(wav).exists() {
            why.push("the recording or its sidecar was not kept".into());
        }
        return why;
    }
    if c.code != Some(0) || !errors.is_empty() {
        why.push(format!(
            "exit {:?} with {} error lines",
            c.code,
            errors.len()
        ));
    }
    if images.len() != 3 {
        why.push(format!("images written: {images:?}"));
    }
    if let Expect::Warn(w) = expect {
        if !warned(w) {
            why.push(format!("no warning with '{w}'"));
        }
    }
    why
}

/// The PNG, npy and report `capture --process` writes beside its WAV.
fn crate_outputs(wav: &Path) -> Vec<PathBuf> {
    ["png", "npy", "report.json"]
        .iter()
        .map(|e| wav.with_extension(e))
        .collect()
}

/// Where a process case of another class stands for the capture: the capture case that runs it
/// (`Ok`), or why none can (`Err`). Every process case must be one or the other.
fn for_capture(class: &str, c: &Case) -> Result<String, String> {
    let rest = &c.args[4..];
    if class == "formats" {
        return Err("the WAV's container or codec: capture writes its own WAV".into());
    }
    if c.name.starts_with("side-") {
        return Err("a crafted sidecar: capture writes its own".into());
    }
    if c.name.starts_with("mic-") {
        return Ok(c.name.clone());
    }
    // The flags capture shares with process (its --process images under them).
    const SHARED: [&str; 3] = ["--range-m", "--mic-offset", "--period-ms"];
    for f in rest.iter().filter(|x| x.starts_with("--")) {
        let f = f.split('=').next().unwrap_or_default();
        match f {
            // The capture images at process's default looks; the case is not about them.
            "--looks" if rest.len() > 2 => {}
            "--start-s" => {
                return Err(
                    "--start-s: capture has none (its stream finds the start; the same recording without one is a mic- case)"
                        .into(),
                )
            }
            "--chirps" => {
                return Err(
                    "--chirps: capture's train is --seconds long, never longer than its recording (--seconds out of range: seconds-huge)"
                        .into(),
                )
            }
            f if SHARED.contains(&f) => {}
            f => {
                return Err(format!(
                    "{f}: capture has no such flag (--process images with process's default)"
                ))
            }
        }
    }
    match c.name.as_str() {
        "silence" | "denormal" | "white-noise" => Ok(format!("mic-{}", c.name)),
        "range-8m" | "range-huge" | "mic-offset-nan" | "period-tiny" => Ok(c.name.clone()),
        other => panic!("{class}/{other}: process case with no capture counterpart or reason"),
    }
}

#[test]
fn capture_process_through_the_loopback() {
    let d = scratch("capture");
    if let Err(e) = aim_audio::Capture::open(aim_audio::CaptureConfig::new(d.join("probe.wav"))) {
        if std::env::var("AIM_REQUIRE_LOOPBACK").is_ok_and(|v| v == "1") {
            panic!("AIM_REQUIRE_LOOPBACK=1 but no loopback capture can be opened: {e}");
        }
        eprintln!("skipped: no sound server ({e})");
        return;
    }
    let _ = std::fs::remove_file(d.join("probe.wav"));
    // 1. The other classes' process cases: which the capture runs, which cannot apply and why.
    let mut ran: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    let mut counts = Vec::new();
    for (class, cases) in [
        ("sizes", sizes_cases as fn(&Path) -> Vec<Case>),
        ("formats", formats_cases),
        ("honest", honest_cases),
        ("parser", parser_cases),
    ] {
        let cd = scratch(&format!("capture-list-{class}"));
        let (mut yes, mut no) = (0, 0);
        for c in cases(&cd)
            .iter()
            .filter(|c| c.args.len() >= 4 && c.args[0] == "process" && c.args[2] == "--npy")
        {
            match for_capture(class, c) {
                Ok(n) => {
                    yes += 1;
                    ran.entry(n)
                        .or_default()
                        .push(format!("{class}/{}", c.name));
                }
                Err(r) => {
                    no += 1;
                    *reasons.entry(r).or_default() += 1;
                }
            }
        }
        counts.push(format!("{class} {yes} run / {no} not applicable"));
        let _ = std::fs::remove_dir_all(&cd);
    }
    eprintln!(
        "hostile class capture --process: of the process cases, {}",
        counts.join(", ")
    );
    for (r, n) in &reasons {
        eprintln!("  not applicable ({n}): {r}");
    }
    let mut bad = Vec::new();
    // 2. The microphone's recordings, each captured, then `aim process` on the WAV it wrote.
    let mic = Mic::open(&d).unwrap_or_else(|e| panic!("the pipe source: {e}"));
    let pd = d.join("process");
    std::fs::create_dir_all(&pd).unwrap();
    let mut again = Vec::new();
    let mut held = 0;
    let recs = recordings();
    for r in recs {
        let cd = d.join(r.name);
        std::fs::create_dir_all(&cd).unwrap();
        let wav = cd.join("cap.wav");
        let mut c = capture_through(&mic, &wav, &r.samples);
        // A device that fails under a loaded machine is the machine's: one more try.
        if c.stderr.contains("stream failed") {
            eprintln!("{}: retrying after: {}", r.name, c.stderr.trim());
            c = capture_through(&mic, &wav, &r.samples);
        }
        let why = judge(&c, &r.expect, &cd, &wav);
        if why.is_empty() {
            held += 1;
        } else {
            bad.push(format!(
                "capture --process/{}: {} -- stderr: {}",
                r.name,
                why.join("; "),
                c.stderr.trim()
            ));
        }
        if r.name == "mic-room" && why.is_empty() {
            // The checks saw the room's tail after the train (null before the mend).
            let rep: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(wav.with_extension("report.json")).unwrap(),
            )
            .unwrap();
            if rep["recording"]["room_tail_db"].as_f64().is_none() {
                bad.push(format!("mic-room: room_tail_db null: {}", rep["recording"]));
            }
        }
        // The same recording through `aim process`, finding its start as the capture's stream
        // does (the sidecar's start is the capture's own chirps', which this microphone lacks).
        if wav.exists() {
            let p = pd.join(format!("{}.wav", r.name));
            std::fs::copy(&wav, &p).unwrap();
            let side = aim_audio::sidecar::sidecar_path(&wav);
            let mut sc: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&side).unwrap()).unwrap();
            sc["acquisition"]["start_s"] = serde_json::Value::Null;
            std::fs::write(p.with_extension("json"), sc.to_string()).unwrap();
            again.push(crate::process(&p, &[], r.expect.clone(), r.name));
        }
    }
    drop(mic);
    eprintln!(
        "hostile class capture --process (microphone): {held} of {} cases held",
        recs.len()
    );
    bad.extend(check_cases("process on the captured WAV", &pd, &again));
    // 3. The flags (the limits' warnings, wrong values) and an output onto an input, through
    // the loopback's own room.
    let cap = s(&d.join("cap.wav"));
    let devices = d.join("devices.toml");
    std::fs::write(&devices, "# no presets\n").unwrap();
    let with = |extra: &[&str]| -> Vec<String> {
        [
            "capture",
            "-o",
            &cap,
            "--countdown",
            "0",
            "--seconds",
            SECONDS,
            "--process",
        ]
        .iter()
        .chain(extra)
        .map(|x| x.to_string())
        .collect()
    };
    let case = |name: &str, extra: &[&str], expect| Case {
        name: name.into(),
        args: with(extra),
        expect,
        shell: None,
    };
    let mut cases = vec![
        case("plain", &[], Expect::Ok),
        case(
            "range-8m",
            &["--range-m", "8"],
            Expect::Warn("implausible range"),
        ),
        case(
            "range-huge",
            &["--range-m", "1e300"],
            Expect::Fail("--range-m"),
        ),
        case(
            "mic-offset-nan",
            &["--mic-offset", "nan,0"],
            Expect::Fail("mic-offset"),
        ),
        case(
            "period-tiny",
            &["--period-ms", "1e-9"],
            Expect::Fail("period"),
        ),
        case(
            "seconds-huge",
            &["--seconds", "1e9"],
            Expect::Fail("--seconds"),
        ),
        case("volume-2", &["--volume", "2"], Expect::Fail("--volume")),
        case(
            "buffer-frames-1",
            &["--buffer-frames", "1"],
            Expect::Fail("--buffer-frames"),
        ),
    ];
    cases.push(Case {
        name: "output-onto-devices".into(),
        args: vec![
            "capture".into(),
            "-o".into(),
            s(&devices),
            "--devices".into(),
            s(&devices),
            "--countdown".into(),
            "0".into(),
            "--process".into(),
        ],
        expect: Expect::Fail("devices.toml"),
        shell: None,
    });
    bad.extend(check_cases("capture --process (flags)", &d, &cases));
    // Every process case said to run here did.
    let names: Vec<&str> = cases
        .iter()
        .map(|c| c.name.as_str())
        .chain(recs.iter().map(|r| r.name))
        .collect();
    for (n, from) in &ran {
        if !names.contains(&n.as_str()) {
            bad.push(format!(
                "{from:?} map to capture case {n}, which does not run"
            ));
        }
    }
    let total: usize = ran.values().map(Vec::len).sum();
    eprintln!(
        "hostile class capture --process: {} capture cases ({} recordings, {} flags and outputs) stand for {total} process cases; {} process cases not applicable",
        recs.len() + cases.len(),
        recs.len(),
        cases.len(),
        reasons.values().sum::<usize>()
    );
    assert!(bad.is_empty(), "{} failed:\n{}", bad.len(), bad.join("\n"));
}
