//! The two-mic height map of `aim process` (issue 27, docs/height.md): channels 0 and 1 of the
//! recording, each dechirped with its own mic's 3-D position, give z per pixel on the image's grid
//! (`aim_dsp::height`); written as float32 metres (`--height-npy`), a picture coloured by height
//! (`--height-png`) and a point cloud (`--ply`).
use crate::app::outputs::Outputs;
use crate::cli::process::ProcessArgs;
use aim_audio::ply::{ply_text, CloudPoint};
use aim_dsp::geometry::{Acquisition, Window};
use aim_dsp::height::{from_recordings, HeightConfig, HeightMap};
use aim_dsp::image::colormap::{inferno, render_height};
use aim_dsp::image::Image;
use serde_json::{json, Value};
use std::time::Instant;

/// Largest |coordinate| of a mic relative to the speaker, m: a phone or a laptop is under a metre
/// across (the scene's `mics_m` bound is the same).
const MAX_MIC_M: f64 = 2.0;

/// Whether any height output is asked for (the stage runs only then).
pub fn wanted(a: &ProcessArgs) -> bool {
    a.height_npy.is_some() || a.height_png.is_some() || a.ply.is_some()
}

/// What needs the mics, for messages: the flags that ask for the map, or the viewer's layer.
const FLAGS: &str = "--height-npy, --height-png and --ply need";
const LAYER: &str = "the height layer needs";

/// Who makes the height map: `aim process` when an output asks for it (refused without two mics
/// and their positions), or the viewer's layer whenever the recording allows it (else the reason).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(not(feature = "viewer"), allow(dead_code))]
pub enum Want {
    /// No height map.
    No,
    /// `--height-npy`, `--height-png` or `--ply`: computed, or the run is refused.
    Outputs,
    /// `aim view`'s height layer: a [`Job`] to run after the image, or the one line saying why not.
    Layer,
}

/// What `aim process`'s flags ask for.
pub fn want(a: &ProcessArgs) -> Want {
    if wanted(a) {
        Want::Outputs
    } else {
        Want::No
    }
}

/// Both mics' channels and positions, resolved before any imaging: None when not wanted;
/// `Err` refuses the run (`Want::Outputs`); `Ok(Some(Err(why)))` is the layer's reason to be absent.
/// Channels 0 and 1 move out of `channels`, except `imaged` (the chain's), which is copied.
#[allow(clippy::type_complexity)]
pub fn prepare(
    a: &ProcessArgs,
    channels: &mut [Vec<f64>],
    imaged: usize,
    want: Want,
) -> Result<Option<Result<([Vec<f64>; 2], [[f64; 3]; 2]), String>>, String> {
    let who = match want {
        Want::No => return Ok(None),
        Want::Outputs => FLAGS,
        Want::Layer => LAYER,
    };
    let resolved = (|| {
        if channels.len() < 2 {
            return Err(format!(
                "{}: {} a recording of two mics; this one has {} channel",
                a.trace.display(),
                if want == Want::Layer {
                    LAYER
                } else {
                    "a height map needs"
                },
                channels.len()
            ));
        }
        let side = aim_audio::Sidecar::load_for(&a.trace).map_err(|e| e.to_string())?;
        let mics = mics(a, side.as_ref().and_then(|s| s.mics_m.as_deref()), who)?;
        let mut pick = |k: usize| {
            if k == imaged {
                channels[k].clone()
            } else {
                std::mem::take(&mut channels[k])
            }
        };
        Ok(([pick(0), pick(1)], mics))
    })();
    match (want, resolved) {
        (Want::Outputs, Err(e)) => Err(e),
        (_, r) => Ok(Some(r)),
    }
}

/// A height job's result: the map and the report's `height` entry, or the run's error.
pub type Outcome = Result<(HeightMap, Value), String>;

/// Runs `chain` and, beside it on the other core, the map an output asks for: its job taken out
/// of `inputs` with the chain's configuration `cfg` and start `start_s` (the map and the job it
/// was made by, to check against the chain's image). Only `chain` for the viewer's layer (made
/// after the image), without inputs, or with no start yet.
#[allow(clippy::type_complexity)]
pub fn beside<R: Send>(
    inputs: &mut Option<Result<([Vec<f64>; 2], [[f64; 3]; 2]), String>>,
    want: Want,
    cfg: &aim_dsp::pipeline::Config,
    start_s: Option<f64>,
    chain: impl FnOnce() -> R + Send,
) -> (R, Option<(Job, Outcome)>) {
    let job = start_s.and_then(|s| early_job(inputs, want, cfg, s));
    let (out, map) = rayon::join(chain, || job.as_ref().map(Job::run));
    (out, job.zip(map))
}

/// [`beside`]'s job: None for the viewer's layer and when there are no inputs.
#[allow(clippy::type_complexity)]
fn early_job(
    inputs: &mut Option<Result<([Vec<f64>; 2], [[f64; 3]; 2]), String>>,
    want: Want,
    cfg: &aim_dsp::pipeline::Config,
    start_s: f64,
) -> Option<Job> {
    if want != Want::Outputs {
        return None;
    }
    match inputs.take() {
        Some(Ok((pair, mics))) => Some(Job {
            pair,
            mics,
            acq: cfg.acq.clone(),
            start_s,
            window: cfg.window,
        }),
        other => {
            *inputs = other;
            None
        }
    }
}

/// The height map's inputs once the image is formed: both channels, both mics, the chain's
/// acquisition and start, the image's grid. `aim process` runs it at once; the viewer after
/// showing the image's stages (its "computing height").
#[derive(Debug, Clone)]
pub struct Job {
    pub pair: [Vec<f64>; 2],
    pub mics: [[f64; 3]; 2],
    pub acq: Acquisition,
    pub start_s: f64,
    pub window: Window,
}

impl Job {
    /// The map and the report's `height` entry (with its time).
    pub fn run(&self) -> Outcome {
        let t0 = Instant::now();
        let [c0, c1] = &self.pair;
        let map = compute(c0, c1, self.mics, &self.acq, self.start_s, &self.window)?;
        let r = report(&map, self.mics, t0.elapsed().as_secs_f64() * 1e3);
        Ok((map, r))
    }
}

/// The two mics (channels 0 and 1), from `--mic-positions`, else the `--device` preset's (held
/// `--orientation`), else the sidecar's `mics_m`: as the 2-D offset, a flag over a preset over
/// the sidecar. `who` names what needs them ("... need"), for the messages.
pub fn mics(
    a: &ProcessArgs,
    sidecar: Option<&[[f64; 3]]>,
    who: &str,
) -> Result<[[f64; 3]; 2], String> {
    let preset = match &a.mic_positions {
        Some(_) => None,
        None => a.geometry.mics()?.map(|m| m.0),
    };
    let given = a.mic_positions.as_ref().map(|m| m.0.as_slice());
    let list = given.or(preset.as_deref()).or(sidecar).ok_or_else(|| {
        format!("{who} each mic's position: give --mic-positions \"X,Y,Z;X,Y,Z\" (m, relative to the speaker), a --device with mics_m, or a sidecar with mics_m")
    })?;
    if list.len() < 2 {
        return Err(format!(
            "{who} two mic positions (channels 0 and 1); {} given",
            list.len()
        ));
    }
    for m in &list[..2] {
        if m.iter().any(|v| !v.is_finite() || v.abs() > MAX_MIC_M) {
            return Err(format!(
                "mic position {m:?} is out of range: each coordinate within +-{MAX_MIC_M} m of the speaker"
            ));
        }
    }
    Ok([list[0], list[1]])
}

/// The height map of channels `ch0` and `ch1` on `window`, the chain's acquisition and start.
pub fn compute(
    ch0: &[f64],
    ch1: &[f64],
    mics: [[f64; 3]; 2],
    acq: &Acquisition,
    start_s: f64,
    window: &Window,
) -> Result<HeightMap, String> {
    from_recordings(
        ch0,
        ch1,
        mics,
        acq,
        start_s,
        window,
        &HeightConfig::default(),
        &mut aim_dsp::fft::Fft::new(),
    )
    .map_err(|e| format!("height: {e}"))
}

/// The report's `height` entry.
pub fn report(map: &HeightMap, mics: [[f64; 3]; 2], ms: f64) -> Value {
    let mut z: Vec<f64> = map
        .z_m
        .iter()
        .filter(|v| v.is_finite())
        .map(|&v| v as f64)
        .collect();
    z.sort_by(f64::total_cmp);
    json!({
        "mics_m": mics,
        "confident": map.confident,
        "beyond": map.beyond,
        "unambiguous_m": map.unambiguous_m,
        "z_median_m": z.get(z.len() / 2),
        "z_min_m": z.first(),
        "z_max_m": z.last(),
        "ms": ms,
    })
}

/// The colour range of the picture: the confident heights' extent in whole centimetres, at least
/// +-1 cm, symmetric about zero (z = 0 is the device's plane). The viewer's layer uses it too.
pub fn colour_span(map: &HeightMap) -> f64 {
    let top = map
        .z_m
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, &v| m.max((v as f64).abs()));
    ((top * 100.0).ceil() / 100.0).max(0.01)
}

/// The confident pixels as points: x, the range in the ground plane sqrt(y'^2 - z^2) (the image's
/// y' is the slant range at z = 0), z; coloured as the picture, with the coherence.
pub fn cloud(map: &HeightMap) -> Vec<CloudPoint> {
    let w = &map.window;
    let span = colour_span(map);
    (0..map.z_m.len())
        .filter(|&i| map.z_m[i].is_finite())
        .map(|i| {
            let (x, yp, z) = (w.x(i % w.cols), w.y(i / w.cols), map.z_m[i] as f64);
            CloudPoint {
                xyz: [x as f32, (yp * yp - z * z).max(0.0).sqrt() as f32, z as f32],
                rgb: inferno((z + span) / (2.0 * span)),
                confidence: map.coherence[i],
            }
        })
        .collect()
}

/// Plans the height outputs beside the others (before anything is computed).
pub fn outputs(a: &ProcessArgs) -> impl Iterator<Item = &std::path::Path> {
    [&a.height_npy, &a.height_png, &a.ply]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
}

/// Writes the requested height outputs through `outs` (temporary names, renamed at commit).
pub fn write(outs: &mut Outputs, a: &ProcessArgs, map: &HeightMap) -> Result<(), String> {
    let w = &map.window;
    if let Some(p) = &a.height_npy {
        outs.write(p, |t| {
            aim_audio::npy::write_npy_f32(t, w.rows, w.cols, &map.z_m)
        })?;
    }
    if let Some(p) = &a.height_png {
        let z = Image {
            window: *w,
            data: map.z_m.iter().map(|&v| v as f64).collect(),
        };
        let span = colour_span(map);
        let pic = render_height(&z, -span, span);
        outs.write(p, |t| {
            aim_audio::png::write_picture(t, &pic)
                .map_err(|e| format!("{}: cannot write PNG ({e})", p.display()))
        })?;
    }
    if let Some(p) = &a.ply {
        outs.write_bytes(p, ply_text(&cloud(map)).as_bytes())?;
    }
    Ok(())
}
