//! Rendering a scene to a microphone signal with exact delays, plus its ground truth.
use crate::echo::render_echoes;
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
        for q in qs {
            scat.push([q[0], q[1], each]);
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
    let tail = scene.acquisition.tail_s.unwrap_or(0.1);
    let start = acq.start_s.unwrap_or(0.2);
    let total_s = start + acq.n_chirps as f64 * acq.period_s + tail;
    let mut samples = vec![0.0; (total_s * acq.sample_rate).ceil() as usize];
    crate::occluder::render(
        &scene.occluders,
        scene.seed,
        &acq,
        start,
        &positions,
        &scat,
        &mut samples,
    )?;
    let echo_power = crate::ambient::active_power(&samples);
    // The room's echoes of the device's own chirps (before the AGC and noise of `interference`).
    if let Some(spec) = &scene.room {
        let room = crate::room::resolve(spec, &acq)?;
        let a1 = crate::ambient::speaker_at_1m(scene.interference.direct.as_ref(), &acq);
        crate::room::render(&room, &acq, start, &positions, a1, scene.seed, &mut samples);
    }
    crate::interference::add(
        &scene.interference,
        &acq,
        &positions,
        &mut samples,
        &mut rng,
        |s, scat| render_echoes(s, &acq, start, &positions, scat),
    );
    crate::ambient::add(
        &scene.ambient,
        scene.seed,
        &acq,
        echo_power,
        scene.interference.direct.as_ref(),
        &mut samples,
    )?;
    let mut calibration = crate::interference::calibration(&scene.interference, &acq, &mut rng);
    // The speaker and mic shape everything they play and hear: echoes, direct path, calibration.
    crate::response_fx::apply(&scene.response, &acq, &mut samples)?;
    if let Some(c) = calibration.as_mut() {
        crate::response_fx::apply(&scene.response, &acq, c)?;
    }
    let peak = samples.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if peak > 0.0 {
        let g = scene.output.peak / peak;
        samples.iter_mut().for_each(|v| *v *= g);
    }
    // The calibration recording keeps the trace's gain so that levels compare.
    let calibration = calibration.map(|mut c| {
        let g = if peak > 0.0 {
            scene.output.peak / peak
        } else {
            1.0
        };
        c.iter_mut().for_each(|v| *v *= g);
        c
    });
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
        points,
        shapes,
        positions,
        mask,
        mask_window,
        calibration,
    })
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

            let out = run(&sim.samples, &cfg).unwrap();
            let c = out.report.cancel.unwrap();
            assert!(c.stage1, "{}: stage 1 did not run", w.name());
            assert!(
                c.agc_scale.iter().all(|v| (v - 1.0).abs() < 0.1),
                "{:?}",
                c.agc_scale
            );
            assert!((c.clock_offset_ppm.unwrap().abs() - 20.0).abs() < 2.0);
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
