//! Rendering a scene to a microphone signal with exact delays, plus its ground truth.
use crate::echo::{render_echoes, render_echoes_3d};
use crate::scene::Scene;
use crate::shapes::{parse_kind, Placed, Shape};
use aim_dsp::geometry::{Acquisition, Window};
use aim_dsp::metrics::metric_window;
use rand::rngs::SmallRng;
use rand::SeedableRng;

/// A rendered trace and everything known about how it was made.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The microphone signal, scaled so its peak is the scene's output peak.
    pub samples: Vec<f64>,
    /// Acquisition with `start_s` set.
    pub acq: Acquisition,
    /// Every scatterer: (x, y, amplitude).
    pub scatterers: Vec<[f64; 3]>,
    /// Every scatterer's height z, m (0 but for points and shapes placed at a height or tilted).
    pub scatterers_z: Vec<f64>,
    /// Each channel's mic relative to the speaker (x, y, z), m: one entry unless the scene gives
    /// `mics_m`. Channel 0 is `samples`, channel k >= 1 is `more_channels[k - 1]`.
    pub mics: Vec<[f64; 3]>,
    /// The channels after the first, at the same gain as `samples` (levels compare).
    pub more_channels: Vec<Vec<f64>>,
    /// Point targets and shape centres, (x, y).
    pub points: Vec<[f64; 2]>,
    /// Shape names.
    pub shapes: Vec<String>,
    /// True speaker position (x, y, z) of every chirp.
    pub positions: Vec<[f64; 3]>,
    /// Object mask over `mask_window` (1 inside a shape), when the scene has shapes.
    pub mask: Option<Vec<f32>>,
    /// The window of the mask: the paper's 160 x 120 metric grid.
    pub mask_window: Window,
    /// The clean-space direct-path recording, when the scene describes one (same gain as samples).
    pub calibration: Option<Vec<f64>>,
}

/// Renders the scene. Fails with one line when the scene is inconsistent.
pub fn simulate(scene: &Scene) -> Result<Simulated, String> {
    scene.validate().map_err(|e| e.to_string())?;
    let nominal = scene.acquisition();
    nominal.validate().map_err(|e| e.to_string())?;
    let ppm = scene.acquisition.clock_ppm.unwrap_or(0.0);
    if !(ppm.is_finite() && ppm.abs() <= 1000.0) {
        return Err(format!("clock_ppm must be within +-1000 (got {ppm})"));
    }
    // A recorder on its own clock samples true time at fs (1 + ppm): render on that grid (every
    // time and delay stays exact), label the samples with the nominal rate.
    let rho = 1.0 + ppm * 1e-6;
    let acq = Acquisition {
        sample_rate: nominal.sample_rate * rho,
        ..nominal.clone()
    };
    crate::interference::validate(&scene.interference, &acq)?;
    let mut rng = SmallRng::seed_from_u64(scene.seed);
    let mut scat: Vec<[f64; 3]> = Vec::new();
    let mut scat_z: Vec<f64> = Vec::new();
    let mut points = Vec::new();
    let mut shapes = Vec::new();
    let mut placed = Vec::new();
    for p in &scene.points {
        if !(p.x.is_finite() && p.y.is_finite() && p.y > 0.0 && p.reflectivity.is_finite()) {
            return Err(format!(
                "point ({}, {}) must be finite and in front of the device (y > 0)",
                p.x, p.y
            ));
        }
        scat.push([p.x, p.y, p.reflectivity]);
        scat_z.push(p.z);
        points.push([p.x, p.y]);
    }
    for s in &scene.shapes {
        let (shape, w0, h0) = match s.kind.as_str() {
            "polygon" => {
                let (vertices, w, h) =
                    crate::polygon::centred(s.vertices.as_deref(), s.width, s.height)?;
                (Shape::Polygon { vertices }, w, h)
            }
            kind => parse_kind(kind, s.thickness)?,
        };
        let pl = Placed {
            shape,
            center: s.center.unwrap_or([0.0, acq.range_m]),
            width: s.width.unwrap_or(w0),
            height: s.height.unwrap_or(h0),
        };
        if !(pl.width > 0.0 && pl.height > 0.0 && pl.center[1] - 0.5 * pl.height > 0.0) {
            return Err(format!(
                "shape '{}' must have positive size and lie in front of the device",
                s.kind
            ));
        }
        let density = s.density_per_cm2.unwrap_or(1.0);
        if !(density.is_finite() && density > 0.0) {
            return Err("density_per_cm2 must be positive".into());
        }
        let qs = match s.surface.as_deref().unwrap_or("rough") {
            "rough" => {
                let count = ((pl.area() * 1e4 * density).round() as usize).max(1);
                pl.sample(count, &mut rng)
            }
            "array" => {
                let pitch = s.pitch_m.unwrap_or(0.0025);
                if !(pitch.is_finite() && pitch > 0.0 && pitch <= pl.width.min(pl.height)) {
                    return Err(format!(
                        "pitch_m must be positive and at most the shape's size, got {pitch}"
                    ));
                }
                pl.lattice(pitch)
            }
            other => {
                return Err(format!(
                    "surface must be \"rough\" or \"array\", got \"{other}\""
                ))
            }
        };
        if qs.is_empty() {
            return Err(format!("shape '{}' holds no scatterers", s.kind));
        }
        // Same reflectivity per area for both surfaces unless the scene sets the total.
        let each = match (s.reflectivity, s.surface.as_deref()) {
            (Some(r), _) => r / qs.len() as f64,
            (None, Some("array")) => pl.area() * 1e4 * density / qs.len() as f64,
            (None, _) => 1.0,
        };
        let slope = s.tilt_deg.unwrap_or(0.0).to_radians().tan();
        let z0 = s.z.unwrap_or(0.0);
        for q in qs {
            scat.push([q[0], q[1], each]);
            scat_z.push(z0 + (q[1] - pl.center[1]) * slope);
        }
        points.push(pl.center);
        shapes.push(s.kind.clone());
        placed.push(pl);
    }
    if scat.is_empty() {
        return Err("the scene has no targets (add [[point]] or [[shape]])".into());
    }
    // Motion has its own random stream, so jitter does not move the scatterers.
    let mut motion_rng = SmallRng::seed_from_u64(scene.seed ^ 0x6d6f_7469_6f6e);
    let positions = crate::motion::trajectory(&scene.motion, &acq, &mut motion_rng);
    let start = acq.start_s.unwrap_or(0.2);
    let mics: Vec<[f64; 3]> = match &scene.acquisition.mics_m {
        Some(m) if !m.is_empty() => m.clone(),
        _ => vec![[acq.mic_offset_m[0], acq.mic_offset_m[1], 0.0]],
    };
    let flat = scat_z.iter().all(|z| *z == 0.0) && mics.iter().all(|m| m[2] == 0.0);
    if !flat && !scene.occluders.is_empty() {
        return Err("occluders are modelled in the z = 0 plane only: no heights, no mic z".into());
    }
    let geo = Geometry {
        start,
        positions: &positions,
        scat: &scat,
        scat_z: (!flat).then_some(&scat_z[..]),
    };
    let mut rendered = Vec::with_capacity(mics.len());
    for (k, &mic) in mics.iter().enumerate() {
        let acq_k = Acquisition {
            mic_offset_m: [mic[0], mic[1]],
            ..acq.clone()
        };
        // Channel 0 keeps the scene's stream (a one-mic scene renders as before); each further
        // channel has its own, so its noise is independent.
        let mut own = SmallRng::seed_from_u64(scene.seed ^ (0x6368_616e_0000 + k as u64));
        let r = if k == 0 { &mut rng } else { &mut own };
        let mic_seed = if k == 0 {
            scene.seed
        } else {
            scene.seed ^ (0x6d69_6300_0000 + k as u64)
        };
        rendered.push(render_channel(scene, &acq_k, mic, &geo, r, mic_seed)?);
    }
    // One gain for every channel: the loudest channel's peak is the scene's output peak.
    let peak = rendered
        .iter()
        .flat_map(|(s, _)| s.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let g = if peak > 0.0 {
        scene.output.peak / peak
    } else {
        1.0
    };
    let mut channels = rendered.into_iter().map(|(mut s, c)| {
        s.iter_mut().for_each(|v| *v *= g);
        (
            s,
            c.map(|mut c| {
                c.iter_mut().for_each(|v| *v *= g);
                c
            }),
        )
    });
    let (samples, calibration) = channels.next().expect("at least one mic");
    let more_channels = channels.map(|(s, _)| s).collect();
    let mask_window = metric_window(acq.range_m);
    let mask = (!placed.is_empty()).then(|| {
        let mut m = Vec::with_capacity(mask_window.rows * mask_window.cols);
        for r in 0..mask_window.rows {
            for c in 0..mask_window.cols {
                let (x, y) = (mask_window.x(c), mask_window.y(r));
                m.push(if placed.iter().any(|p| p.contains(x, y)) {
                    1.0
                } else {
                    0.0
                });
            }
        }
        m
    });
    // In the recorder's own seconds (samples / nominal fs) the first chirp comes at start * rho.
    let acq = Acquisition {
        start_s: Some(start * rho),
        ..nominal
    };
    Ok(Simulated {
        samples,
        acq,
        scatterers: scat,
        scatterers_z: scat_z,
        mics,
        more_channels,
        points,
        shapes,
        positions,
        mask,
        mask_window,
        calibration,
    })
}

/// What every channel shares: the first chirp's emission time, the speaker positions and the
/// scatterers (heights only for a 3-D scene).
struct Geometry<'a> {
    start: f64,
    positions: &'a [[f64; 3]],
    scat: &'a [[f64; 3]],
    scat_z: Option<&'a [f64]>,
}

/// One channel before the output gain: the echoes for a mic at speaker + `mic`, then the room,
/// interference, ambient noise and response; also the calibration recording when described.
fn render_channel(
    scene: &Scene,
    acq: &Acquisition,
    mic: [f64; 3],
    geo: &Geometry,
    rng: &mut SmallRng,
    mic_seed: u64,
) -> Result<(Vec<f64>, Option<Vec<f64>>), String> {
    let tail = scene.acquisition.tail_s.unwrap_or(0.1);
    let total_s = geo.start + acq.n_chirps as f64 * acq.period_s + tail;
    let mut samples = vec![0.0; (total_s * acq.sample_rate).ceil() as usize];
    match geo.scat_z {
        None => crate::occluder::render(
            &scene.occluders,
            scene.seed,
            acq,
            geo.start,
            geo.positions,
            geo.scat,
            &mut samples,
        )?,
        Some(z) => render_echoes_3d(
            &mut samples,
            acq,
            geo.start,
            geo.positions,
            mic,
            geo.scat,
            Some(z),
        ),
    }
    let budget = scene.budget.as_ref().map(|b| b.resolve()).transpose()?;
    let mut echo_power = crate::ambient::active_power(&samples);
    if let Some(b) = &budget {
        // The filter spreads the echoes' zeros: their power over the same samples, scaled.
        let energy = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
        let before = energy(&samples);
        b.absorb_echoes(acq, &mut samples);
        if before > 0.0 {
            echo_power *= energy(&samples) / before;
        }
    }
    // The speaker's level: the budget's, else from the direct path (`ambient::speaker_at_1m`).
    let a1 = budget.as_ref().map_or_else(
        || crate::ambient::speaker_at_1m(scene.interference.direct.as_ref(), acq),
        |b| b.speaker_at_1m(),
    );
    // The room's echoes of the device's own chirps (before the AGC and noise of `interference`).
    if let Some(spec) = &scene.room {
        let room = crate::room::resolve(spec, acq)?;
        crate::room::render(
            &room,
            acq,
            geo.start,
            geo.positions,
            a1,
            scene.seed,
            &mut samples,
        );
    }
    crate::interference::add(
        &scene.interference,
        acq,
        geo.positions,
        &mut samples,
        rng,
        |s, scat| render_echoes(s, acq, geo.start, geo.positions, scat),
    );
    crate::ambient::add(
        &scene.ambient,
        scene.seed,
        acq,
        echo_power,
        a1,
        &mut samples,
    )?;
    // The room's sound field is one for every mic (the scene's seed); each mic's self-noise is its own.
    if let Some(b) = &budget {
        b.add_acoustic(acq, scene.seed, &mut samples)?;
    }
    let mut calibration = crate::interference::calibration(&scene.interference, acq, rng);
    // The speaker and mic shape everything they play and hear: echoes, direct path, calibration.
    crate::response_fx::apply(&scene.response, acq, &mut samples)?;
    if let Some(b) = &budget {
        b.add_mic(acq, mic_seed, &mut samples);
    }
    if let Some(c) = calibration.as_mut() {
        crate::response_fx::apply(&scene.response, acq, c)?;
    }
    Ok((samples, calibration))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse_scene;

    fn shape_scene(extra: &str, seed: u64) -> Scene {
        parse_scene(&format!(
            "seed = {seed}\n[[shape]]\nkind = \"rectangle\"\nwidth = 0.1\nheight = 0.05\n{extra}"
        ))
        .unwrap()
    }

    #[test]
    fn array_surface_is_a_seed_free_lattice_with_the_rough_surfaces_reflectivity() {
        let a = simulate(&shape_scene("surface = \"array\"\npitch_m = 0.005", 1)).unwrap();
        let b = simulate(&shape_scene("surface = \"array\"\npitch_m = 0.005", 2)).unwrap();
        let r = simulate(&shape_scene("", 1)).unwrap();
        // 0.1 x 0.05 m at 5 mm: 21 x 11 lattice points (the edges lie exactly on the boundary,
        // inside or out by rounding), the same for every seed.
        assert_eq!(a.scatterers, b.scatterers);
        assert!((19 * 9..=21 * 11).contains(&a.scatterers.len()));
        // Neighbours 5 mm apart along x.
        let (p, q) = (a.scatterers[0], a.scatterers[1]);
        assert!(((q[0] - p[0]) - 0.005).abs() < 1e-12 && q[1] == p[1]);
        // Same reflectivity per area as the rough surface (50 cm^2 at 1 per cm^2).
        let total = |s: &Simulated| s.scatterers.iter().map(|v| v[2]).sum::<f64>();
        assert!((total(&a) - total(&r)).abs() < 1e-9 * total(&r));
        assert!((total(&r) - 50.0).abs() < 1e-9);
    }

    /// Stage 1 under `updown` and `coded`: the direct-path recording (made with the same
    /// schedule, 20 chirps, its own clock 20 ppm off) is split by sweep (`updown`) or averaged
    /// with each chirp's sign (`coded`) and subtracted as under `up`: the same cancellation within
    /// 1 dB, levels near 1 and the same image.
    #[test]
    fn stage1_follows_the_updown_schedule() {
        use aim_dsp::cancel::CancelMethod;
        use aim_dsp::chirp::Waveform;
        use aim_dsp::pipeline::{run, Config};
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fixtures/scenes/circle_interference.toml"
        ))
        .unwrap();
        let mut got = Vec::new();
        for w in [Waveform::Up, Waveform::UpDown, Waveform::Coded] {
            let mut scene = parse_scene(&text).unwrap();
            scene.acquisition.waveform = Some(w);
            let sim = simulate(&scene).unwrap();
            let mut cfg = Config::new(sim.acq.clone());
            cfg.cancel.method = Some(CancelMethod::S1);
            cfg.cancel.direct = sim.calibration.clone();
            // The images compared are the cancellation's: no denoise floor on top (issue 25's
            // default zeroes each image's background at its own floor).
            cfg.denoise =
                aim_dsp::denoise::DenoiseConfig::with(aim_dsp::denoise::DenoiseMethod::None);
            // And at 3 x 3 looks, as when the test was written: a single look's speckle moves
            // with the sweep's direction (up against updown: correlation 0.81 at one look, the
            // cancellation within 1 dB all the same), which is the waveform's doing, not stage 1's.
            cfg.looks = aim_dsp::pipeline::LooksConfig::new(3, 3);

            let out = run(&sim.samples, &cfg).unwrap();
            let c = out.report.cancel.unwrap();
            assert!(c.stage1, "{}: stage 1 did not run", w.name());
            assert!(
                c.agc_scale.iter().all(|v| (v - 1.0).abs() < 0.1),
                "{:?}",
                c.agc_scale
            );
            // The calibration is rendered at fs (1 + 20 ppm) (interference/mod.rs): its period
            // in samples is 20 ppm longer than the trace's, so stage 1 reads +20 ppm. The sign is
            // asserted (the former `abs()` let a sign error pass; issue 33, item 8).
            let ppm = c.clock_offset_ppm.unwrap();
            assert!((ppm - 20.0).abs() < 2.0, "{}: clock {ppm} ppm", w.name());
            got.push((c.cancellation_db.unwrap(), out.image.data));
        }
        for (w, other) in [("updown", &got[1]), ("coded", &got[2])] {
            let (a, b) = (got[0].0, other.0);
            assert!(
                a > 20.0 && (a - b).abs() < 1.0,
                "up {a:.1} dB, {w} {b:.1} dB"
            );
            let r = aim_dsp::metrics::correlation(&got[0].1, &other.1);
            assert!(r > 0.95, "{w}: image correlation {r}");
        }
    }

    #[test]
    fn bad_surface_settings_are_errors() {
        let e = simulate(&shape_scene("surface = \"smooth\"", 1)).unwrap_err();
        assert!(e.contains("surface must be"), "{e}");
        // A zero pitch is refused when the scene is parsed (Scene::validate), before rendering.
        let e = parse_scene("[[shape]]\nkind = \"rectangle\"\nsurface = \"array\"\npitch_m = 0.0")
            .unwrap_err();
        assert!(e.contains("pitch_m"), "{e}");
    }
}
