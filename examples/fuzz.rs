//! A mutation fuzzer for aim's parsers, on stable Rust (no coverage feedback: cargo-fuzz's
//! libFuzzer would need every dependency rebuilt with nightly's sanitizer instrumentation).
//! Each input is a seed from fixtures/ mutated by random byte flips, interesting values
//! (0, 0xff, sizes near 2^31 and 2^32), insertions, deletions, duplicated and spliced runs; every
//! target must return Ok or Err, never panic, and inputs that panic are saved to fuzz/crashes/.
//!
//! `scripts/fuzz TARGET SECONDS` runs it (targets: wav, sidecar, response, scene, process, all);
//! it prints executions and crashes per target and exits 1 when any input crashed.
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// xorshift64*: fast, seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const INTERESTING: [u32; 10] = [
    0,
    1,
    0xff,
    0x7fff,
    0xffff,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_fffe,
    0xffff_ffff,
    44,
];

/// One random mutation (or a few) of `seed`, near the front more often (headers live there).
fn mutate(seed: &[u8], other: &[u8], r: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + r.below(4) {
        let len = b.len().max(1);
        let pos = if r.below(2) == 0 {
            r.below(len.min(128))
        } else {
            r.below(len)
        };
        match r.below(7) {
            0 if !b.is_empty() => {
                let i = pos.min(b.len() - 1);
                b[i] ^= 1 << r.below(8)
            }
            1 if !b.is_empty() => {
                let i = pos.min(b.len() - 1);
                b[i] = r.next() as u8
            }
            2 => {
                let v = INTERESTING[r.below(INTERESTING.len())].to_le_bytes();
                for (i, x) in v.iter().enumerate() {
                    if let Some(y) = b.get_mut(pos + i) {
                        *y = *x;
                    }
                }
            }
            3 => {
                let n = 1 + r.below(16);
                let at = pos.min(b.len());
                b.splice(at..at, (0..n).map(|_| r.next() as u8));
            }
            4 if !b.is_empty() => {
                let at = pos.min(b.len() - 1);
                let n = (1 + r.below(64)).min(b.len() - at);
                b.drain(at..at + n);
            }
            5 if !b.is_empty() => {
                let at = pos.min(b.len() - 1);
                let n = (1 + r.below(32)).min(b.len() - at);
                let run: Vec<u8> = b[at..at + n].to_vec();
                b.splice(at..at, run);
            }
            _ if !other.is_empty() => {
                let at = r.below(other.len());
                let n = (1 + r.below(64)).min(other.len() - at);
                let to = pos.min(b.len());
                b.splice(to..to, other[at..at + n].iter().copied());
            }
            _ => b.truncate(pos),
        }
    }
    b
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// Seed inputs of a target from fixtures/ (text seeds whole, WAV seeds cut to their first 64 KiB
/// so an execution stays fast).
fn seeds(target: &str) -> Vec<Vec<u8>> {
    let f = root().join("fixtures");
    let list = |dir: &str, ext: &str| -> Vec<Vec<u8>> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(f.join(dir))
            .map(|d| d.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        v.sort();
        v.into_iter()
            .filter(|p| p.extension().is_some_and(|e| e == ext))
            .filter_map(|p| std::fs::read(p).ok())
            .collect()
    };
    match target {
        "wav" | "process" => {
            let mut v: Vec<Vec<u8>> = list("phones", "wav")
                .into_iter()
                .map(|mut b| {
                    b.truncate(65_536);
                    b
                })
                .collect();
            v.push(small_trace());
            v
        }
        "sidecar" => vec![
            br#"{"acquisition":{"sample_rate":48000,"chirp":{"f0":10000,"f1":22000,"duration_s":0.01,"taper_s":0.0005},"period_s":0.1,"n_chirps":50,"aperture_m":0.25,"range_m":0.4,"sound_speed":343,"start_s":0.2,"mic_offset_m":[0,0]},"source":"simulate","truth":{"window":{"x_m":[-0.2,0.2],"y_m":[0.3,0.5],"cols":161,"rows":101},"mask_npy":"t.truth.npy","points":[[0.03,0.42]],"positions":[],"shapes":[],"scatterers":1},"extra":{}}"#.to_vec(),
        ],
        "response" => list("responses", "csv"),
        "scene" => list("scenes", "toml"),
        _ => Vec::new(),
    }
}

/// A short 16-bit trace (10 chirps at 8 kHz sampling... of the paper's band at 48 kHz) for the
/// process target: the real pipeline on every mutation, in well under a second.
fn small_trace() -> Vec<u8> {
    let mut scene = aim_sim::parse_scene(
        "name = \"fuzz\"\n[acquisition]\nn_chirps = 10\nstart_s = 0.05\ntail_s = 0.05\n[[point]]\nx = 0.0\ny = 0.4\n",
    )
    .expect("seed scene");
    scene.seed = 1;
    let sim = aim_sim::simulate(&scene).expect("seed scene renders");
    let p = std::env::temp_dir().join(format!("aim-fuzz-seed-{}.wav", std::process::id()));
    let w = aim_audio::Wav {
        sample_rate: 48_000,
        channels: vec![sim.samples],
    };
    aim_audio::write_wav(&p, &w, aim_audio::SampleFormat::Int16).expect("seed writes");
    let b = std::fs::read(&p).expect("seed reads");
    let _ = std::fs::remove_file(p);
    b
}

/// Runs one input through a target; Err(message) when it crashed.
fn exec(target: &str, input: &[u8], scratch: &Path) -> Result<(), String> {
    match target {
        "wav" => {
            let r = catch_unwind(|| {
                let _ = aim_audio::wav::read_wav_bytes(input, Path::new("fuzz.wav"));
            });
            r.map_err(panic_text)
        }
        "sidecar" => catch_unwind(|| {
            let p = scratch.join("s.wav");
            std::fs::write(p.with_extension("json"), input).ok();
            let _ = aim_audio::Sidecar::load_for(&p);
        })
        .map_err(panic_text),
        "response" => catch_unwind(|| {
            if let Ok(t) = std::str::from_utf8(input) {
                let _ = aim_dsp::response::Response::parse_csv(t);
            }
        })
        .map_err(panic_text),
        "scene" => catch_unwind(AssertUnwindSafe(|| {
            if let Ok(t) = std::str::from_utf8(input) {
                // Parsing validates every limit; a valid scene is rendered, so a hole in the
                // limits shows as a hang or an abort here.
                if let Ok(s) = aim_sim::parse_scene(t) {
                    let _ = aim_sim::simulate(&s);
                }
            }
        }))
        .map_err(panic_text),
        "process" => {
            let p = scratch.join("p.wav");
            std::fs::write(&p, input).map_err(|e| e.to_string())?;
            let out = std::process::Command::new(aim_bin())
                .args([
                    "process",
                    p.to_str().unwrap_or_default(),
                    "--looks",
                    "1",
                    "-q",
                ])
                .args(["--npy", scratch.join("p.npy").to_str().unwrap_or_default()])
                .args(["--chirps", "10", "--start-s", "0.05"])
                .output()
                .map_err(|e| format!("cannot run aim: {e}"))?;
            let err = String::from_utf8_lossy(&out.stderr);
            let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
            match out.status.code() {
                Some(0) => Ok(()),
                Some(1)
                    if lines.len() == 1
                        && lines[0].starts_with("error: ")
                        && !err.contains("internal error") =>
                {
                    Ok(())
                }
                c => Err(format!("exit {c:?}: {}", err.trim())),
            }
        }
        t => Err(format!("unknown target {t}")),
    }
}

fn aim_bin() -> PathBuf {
    std::env::var_os("AIM_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/release/aim"))
}

fn panic_text(e: Box<dyn std::any::Any + Send>) -> String {
    e.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| e.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// Fuzzes one target for `secs`; returns (executions, crashes).
fn fuzz(target: &str, secs: f64, seed: u64) -> (u64, u64) {
    let corpus = seeds(target);
    assert!(!corpus.is_empty(), "no seeds for {target}");
    let scratch = std::env::temp_dir().join(format!("aim-fuzz-{target}-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).expect("scratch");
    let crashes_dir = root().join("fuzz/crashes").join(target);
    let mut r = Rng(seed | 1);
    let t0 = Instant::now();
    let (mut execs, mut crashes) = (0u64, 0u64);
    while t0.elapsed() < Duration::from_secs_f64(secs) {
        let a = &corpus[r.below(corpus.len())];
        let b = &corpus[r.below(corpus.len())];
        let input = if execs == 0 {
            a.clone()
        } else {
            mutate(a, b, &mut r)
        };
        if let Err(e) = exec(target, &input, &scratch) {
            crashes += 1;
            std::fs::create_dir_all(&crashes_dir).ok();
            let p = crashes_dir.join(format!("crash-{seed}-{execs}"));
            std::fs::write(&p, &input).ok();
            eprintln!("fuzz {target}: CRASH ({e}); input saved to {}", p.display());
        }
        execs += 1;
    }
    let _ = std::fs::remove_dir_all(&scratch);
    (execs, crashes)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let target = args.first().map_or("all", String::as_str).to_string();
    let secs: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    // Panics are caught and reported per input; the default hook's backtrace text is noise.
    std::panic::set_hook(Box::new(|_| {}));
    let targets: Vec<&str> = match target.as_str() {
        "all" => vec!["wav", "sidecar", "response", "scene", "process"],
        t => vec![t],
    };
    let mut any = false;
    for t in &targets {
        let (n, c) = fuzz(t, secs, seed);
        println!("fuzz {t}: {n} executions in {secs} s, {c} crashes");
        any |= c > 0;
    }
    std::process::exit(i32::from(any));
}
