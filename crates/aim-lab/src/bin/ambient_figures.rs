//! Issue 26's music and voice table: the five shapes at 0.4 m in the paper's sound budget
//! (`[budget] preset = "paper"`), under real music (three genres, decoded from Debian's packaged
//! game soundtracks, installed by `scripts/setup-system --music`), speech and in-band white noise,
//! processed with each lever of the ambient stage (none, each alone, all).
//! Usage: cargo run --release -p aim-lab --bin ambient_figures -- [seeds=1] [levels=0,10,20]
//!   [levers=none;weight;whiten;tones;excise;all] [chirp_ms=10] [shapes=5]
//! Music "at the paper's level" (its section 8: "the same volume as imaging signals", 1 m away):
//! the piece reads the chirp's A-weighted level at 0.5 m (49 dBA) at 0.5 m from its own speaker,
//! which stands 1 m from the device; speech: 62 dBA at 1 m (the paper's "human talking"), 1 m away;
//! white: in-band (10-22 kHz) Gaussian noise at 0 dB SNR over the echoes.
use aim_dsp::ambient::AmbientConfig;
use aim_dsp::metrics::shape_score;
use aim_dsp::pipeline::{run, Config};
use aim_sim::budget::{BudgetSpec, SourceSpec};
use aim_sim::{parse_scene, simulate, Scene};
use std::path::{Path, PathBuf};
use std::time::Instant;

const SHAPES: [&str; 5] = [
    "rectangle",
    "triangle",
    "diamond",
    "circle",
    "hollow_rectangle",
];

/// The pieces: (genre, file installed by the Debian package, excerpt start s).
const MUSIC: [(&str, &str, f64); 3] = [
    (
        "orchestral (Wesnoth, The Dangerous Symphony)",
        "/usr/share/games/wesnoth/1.16/data/core/music/the_dangerous_symphony.ogg",
        20.0,
    ),
    (
        "folk (Wesnoth, Traveling Minstrels)",
        "/usr/share/games/wesnoth/1.16/data/core/music/traveling_minstrels.ogg",
        20.0,
    ),
    (
        "electronic (Endgame: Singularity, By-Product)",
        "/usr/share/games/singularity/music/By-Product.ogg",
        20.0,
    ),
];

/// 30 s of a piece from `from_s`, mixed to mono, as a 16-bit WAV under target/ (decoded once).
fn excerpt(path: &str, from_s: f64) -> Result<(PathBuf, f64), String> {
    let dir = Path::new(aim_lab::ROOT).join("target/aim-lab-clips");
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let stem = Path::new(path)
        .file_stem()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    let out = dir.join(format!("{stem}.wav"));
    let d = aim_audio::decode::read_audio(Path::new(path))
        .map_err(|e| format!("{path}: {e} (install it: scripts/setup-system --music)"))?;
    let w = &d.wav;
    let fs = w.sample_rate as f64;
    let (a, n) = ((from_s * fs) as usize, (30.0 * fs) as usize);
    let chans = &w.channels;
    let len = chans[0].len();
    if len < a + n {
        return Err(format!("{path}: shorter than {} s", from_s + 30.0));
    }
    let mono: Vec<f64> = (a..a + n)
        .map(|i| chans.iter().map(|c| c[i]).sum::<f64>() / chans.len() as f64)
        .collect();
    let peak = mono.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-9);
    let wav = aim_audio::wav::Wav {
        sample_rate: w.sample_rate,
        channels: vec![mono.iter().map(|v| 0.9 * v / peak).collect()],
    };
    let tmp = out.with_extension("wav.tmp");
    aim_audio::wav::write_wav(&tmp, &wav, aim_audio::wav::SampleFormat::Int16)
        .map_err(|e| e.to_string())?;
    std::fs::rename(&tmp, &out).map_err(|e| e.to_string())?;
    Ok((out, in_band(&wav.channels[0], fs)))
}

/// Fraction of a clip's power in 10-22 kHz (a plain periodogram).
fn in_band(x: &[f64], fs: f64) -> f64 {
    let n = x.len().next_power_of_two();
    let mut buf: Vec<aim_dsp::C64> = (0..n)
        .map(|i| aim_dsp::C64::new(x.get(i).copied().unwrap_or(0.0), 0.0))
        .collect();
    aim_dsp::fft::Fft::new().forward(&mut buf);
    let (mut inb, mut all) = (0.0, 0.0);
    for (k, v) in buf.iter().enumerate().take(n / 2).skip(1) {
        let f = k as f64 * fs / n as f64;
        all += v.norm_sqr();
        if (10_000.0..=22_000.0).contains(&f) {
            inb += v.norm_sqr();
        }
    }
    inb / all
}

/// What a row adds to the quiet scene.
type Row = Box<dyn Fn(&mut Scene)>;

fn paper() -> BudgetSpec {
    BudgetSpec {
        preset: Some("paper".into()),
        ..Default::default()
    }
}

fn main() {
    let (mut seeds, mut levels, mut chirp_ms, mut n_shapes) =
        (1u64, vec![0.0, 10.0, 20.0], 10.0, 5);
    let mut levers: Vec<(String, AmbientConfig)> =
        ["none", "weight", "whiten", "tones", "excise", "all"]
            .iter()
            .map(|k| {
                (
                    k.to_string(),
                    aim_dsp::ambient::AmbientConfig::parse(k).unwrap(),
                )
            })
            .collect();
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("key=value");
        match k {
            "seeds" => seeds = v.parse().expect("a count"),
            "levels" => levels = v.split(',').map(|x| x.parse().expect("dB")).collect(),
            "chirp_ms" => chirp_ms = v.parse().expect("ms"),
            "shapes" => n_shapes = v.parse::<usize>().expect("a count").clamp(1, 5),
            "levers" => {
                levers = v
                    .split(';')
                    .map(|k| {
                        (
                            k.to_string(),
                            aim_dsp::ambient::AmbientConfig::parse(k).unwrap(),
                        )
                    })
                    .collect()
            }
            _ => panic!("unknown key {k}"),
        }
    }
    let t0 = Instant::now();
    // Rows: (label, what the scene gets).
    let mut rows: Vec<(String, Row)> = Vec::new();
    rows.push(("quiet room (paper budget)".into(), Box::new(|_| {})));
    for (genre, path, from) in MUSIC {
        let (wav, frac) = match excerpt(path, from) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        };
        println!("{genre}: {:.2} % of its power in 10-22 kHz", 100.0 * frac);
        for &l in &levels {
            let file = wav.to_string_lossy().into_owned();
            rows.push((
                format!("{genre} +{l} dB"),
                Box::new(move |sc: &mut Scene| {
                    sc.budget.as_mut().unwrap().sources.push(SourceSpec {
                        clip: "music".into(),
                        file: Some(file.clone()),
                        dba: 49.0 + l,
                        at_m: Some(0.5),
                        distance_m: Some(1.0),
                        ..Default::default()
                    })
                }),
            ));
        }
    }
    rows.push((
        "speech 62 dBA at 1 m".into(),
        Box::new(|sc: &mut Scene| {
            sc.budget.as_mut().unwrap().sources.push(SourceSpec {
                clip: "speech".into(),
                dba: 62.0,
                ..Default::default()
            })
        }),
    ));
    rows.push((
        "in-band white, 0 dB SNR".into(),
        Box::new(|sc: &mut Scene| {
            // (The `[[ambient]]` table's type is the simulator's own: taken from a parsed scene.)
            let white =
                "[[point]]\nx = 0.0\ny = 0.4\n[[ambient]]\nsource = \"white\"\nsnr_db = 0.0";
            sc.ambient.extend(parse_scene(white).unwrap().ambient)
        }),
    ));
    let root = Path::new(aim_lab::ROOT).join("fixtures/scenes");
    println!(
        "\nmean similarity of {n_shapes} shapes at 0.4 m, seeds 1..={seeds}, chirp {chirp_ms} ms\n"
    );
    let names: Vec<&str> = levers.iter().map(|(k, _)| k.as_str()).collect();
    println!("| condition | {} |", names.join(" | "));
    println!("|---|{}", "---|".repeat(levers.len()));
    // The quiet row's images against the stage off: the lowest correlation over the shapes.
    let mut quiet_corr = vec![1.0f64; levers.len()];
    for (label, add) in &rows {
        let mut sums = vec![0.0; levers.len()];
        for shape in &SHAPES[..n_shapes] {
            let text = std::fs::read_to_string(root.join(format!("{shape}.toml"))).unwrap();
            for seed in 1..=seeds {
                let mut sc = parse_scene(&text).unwrap();
                sc.seed = seed;
                sc.acquisition.chirp_ms = Some(chirp_ms);
                sc.budget = Some(paper());
                add(&mut sc);
                let sim = simulate(&sc).unwrap_or_else(|e| panic!("{e}"));
                let mut off: Option<Vec<f64>> = None;
                for (j, (_, amb)) in levers.iter().enumerate() {
                    let mut cfg = Config::new(sim.acq.clone());
                    cfg.ambient = *amb;
                    let out = run(&sim.samples, &cfg).unwrap_or_else(|e| panic!("{e}"));
                    if label.starts_with("quiet") {
                        if !amb.any() {
                            off = Some(out.image.data.clone());
                        } else if let Some(o) = &off {
                            let r = aim_dsp::metrics::correlation(o, &out.image.data);
                            quiet_corr[j] = quiet_corr[j].min(r);
                        }
                    }
                    sums[j] += shape_score(
                        &out.image,
                        sim.mask.as_ref().unwrap(),
                        &sim.mask_window,
                        0.3,
                    )
                    .similarity;
                }
            }
        }
        let cells: Vec<String> = sums
            .iter()
            .map(|s| format!("{:.3}", s / (n_shapes as u64 * seeds) as f64))
            .collect();
        println!("| {label} | {} |", cells.join(" | "));
    }
    let cells: Vec<String> = quiet_corr.iter().map(|r| format!("{r:.4}")).collect();
    println!(
        "| quiet: image correlation with the stage off (lowest shape) | {} |",
        cells.join(" | ")
    );
    eprintln!("{:.1} s", t0.elapsed().as_secs_f64());
}
