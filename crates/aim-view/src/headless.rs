//! The viewer without a display: the same [`ViewerApp`] in an egui_kittest harness rendered with
//! wgpu offscreen (a software Vulkan driver such as Mesa's lavapipe does). `aim view --screenshot`
//! and `--timings`, and the UI tests, go through here.
use crate::app::{flip_autofocus, Options, ViewerApp};
use crate::backend::Backend;
use egui_kittest::Harness;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a headless run waits for processing before giving up.
pub const TIMEOUT: Duration = Duration::from_secs(300);

/// The harness's state: the app, made on the first frame (it needs the harness's context).
pub struct Lazy {
    make: Option<(Arc<dyn Backend>, Options)>,
    /// The viewer, from the first frame on.
    pub app: Option<ViewerApp>,
}

impl Lazy {
    /// The viewer (after the first frame).
    pub fn app(&mut self) -> &mut ViewerApp {
        self.app.as_mut().expect("the harness ran no frame yet")
    }
}

/// A harness with a wgpu renderer running the viewer at `opts.size`. Errors (instead of the
/// harness's panic) when no wgpu adapter is available.
pub fn harness<'a>(backend: Arc<dyn Backend>, opts: Options) -> Result<Harness<'a, Lazy>, String> {
    let dims = opts.size;
    let state = Lazy {
        make: Some((backend, opts)),
        app: None,
    };
    let build = move || {
        let mut h = Harness::builder()
            .with_size(eframe::egui::Vec2::new(dims[0], dims[1]))
            .wgpu()
            .build_ui_state(
                |ui, st: &mut Lazy| {
                    if st.app.is_none() {
                        if let Some((b, o)) = st.make.take() {
                            st.app = Some(ViewerApp::new(ui.ctx(), b, o));
                        }
                    }
                    if let Some(a) = st.app.as_mut() {
                        a.ui(ui);
                    }
                },
                state,
            );
        h.step();
        h
    };
    quiet_panics(build).map_err(|e| {
        let e = e.lines().next().unwrap_or_default().to_string();
        format!("cannot start the offscreen viewer ({e}); wgpu needs a Vulkan driver (Debian: mesa-vulkan-drivers)")
    })
}

/// Runs `f` with the panic hook silenced, turning a panic into its message.
fn quiet_panics<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    std::panic::set_hook(hook);
    r.map_err(|p| {
        p.downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into())
    })
}

/// Steps the harness until every configuration has a result (an image or an error), then a few
/// frames more so the textures are up and the layout settled. Errors after `timeout`.
pub fn run_until_complete(h: &mut Harness<'_, Lazy>, timeout: Duration) -> Result<(), String> {
    let t = Instant::now();
    loop {
        h.step();
        if h.state_mut().app().complete() {
            break;
        }
        if t.elapsed() > timeout {
            return Err(format!(
                "processing did not finish within {} s",
                timeout.as_secs()
            ));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    for _ in 0..3 {
        h.step();
    }
    Ok(())
}

/// Figures of a headless run (`aim view --timings`).
#[derive(Debug, Clone, Default)]
pub struct ScreenshotTimings {
    /// From opening the trace (harness made, processing submitted) to the first complete frame.
    pub first_image_ms: f64,
    /// Extra figures when measured: re-process after toggling autofocus, frame times.
    pub toggle: Option<ToggleTimings>,
}

/// Re-processing and frame times around one toggle of the autofocus switch.
#[derive(Debug, Clone, Default)]
pub struct ToggleTimings {
    /// From the toggle to the new image on screen, ms.
    pub reprocess_ms: f64,
    /// UI frame (egui pass, no rendering) while idle: median and max, ms, over `idle_frames`.
    pub idle_ui_ms: [f64; 2],
    /// The same while the worker re-processes.
    pub busy_ui_ms: [f64; 2],
    /// Offscreen render of one frame (software rasteriser): median and max, ms, idle.
    pub idle_render_ms: [f64; 2],
    /// The same while re-processing (every tenth frame is rendered).
    pub busy_render_ms: [f64; 2],
    pub idle_frames: usize,
    pub busy_frames: usize,
}

fn med_max(mut v: Vec<f64>) -> [f64; 2] {
    if v.is_empty() {
        return [f64::NAN, f64::NAN];
    }
    v.sort_by(f64::total_cmp);
    [v[v.len() / 2], v[v.len() - 1]]
}

/// Renders the first complete frame (after processing) to `out` as PNG (a temporary name, then
/// renamed); with `measure`, also toggles autofocus and times the re-process and the frames.
pub fn screenshot(
    backend: Arc<dyn Backend>,
    opts: Options,
    out: &Path,
    measure: bool,
) -> Result<ScreenshotTimings, String> {
    let t0 = Instant::now();
    let mut h = harness(backend, opts)?;
    run_until_complete(&mut h, TIMEOUT)?;
    let first_image_ms = t0.elapsed().as_secs_f64() * 1e3;
    {
        let app = h.state_mut().app();
        if let Some(e) = app.live_failure() {
            return Err(e);
        }
        for side in std::iter::once(&app.a).chain(app.b.as_ref()) {
            if let Some(e) = &side.error {
                return Err(e.clone());
            }
        }
    }
    let img = h.render()?;
    let tmp = out.with_extension("tmp-aim-view.png");
    img.save(&tmp)
        .map_err(|e| format!("{}: cannot write PNG ({e})", out.display()))?;
    std::fs::rename(&tmp, out).map_err(|e| format!("{}: {e}", out.display()))?;
    let toggle = if measure {
        Some(measure_toggle(&mut h)?)
    } else {
        None
    };
    Ok(ScreenshotTimings {
        first_image_ms,
        toggle,
    })
}

/// One frame: the egui pass and, separately, its offscreen render; (ui ms, render ms).
fn timed_frame(h: &mut Harness<'_, Lazy>) -> Result<(f64, f64), String> {
    let t = Instant::now();
    h.step();
    let ui = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    h.render()?;
    Ok((ui, t.elapsed().as_secs_f64() * 1e3))
}

fn measure_toggle(h: &mut Harness<'_, Lazy>) -> Result<ToggleTimings, String> {
    const IDLE: usize = 60;
    let (mut iu, mut ir) = (Vec::new(), Vec::new());
    for _ in 0..IDLE {
        let (u, r) = timed_frame(h)?;
        iu.push(u);
        ir.push(r);
    }
    let before = h.state_mut().app().a.results;
    let t = Instant::now();
    {
        let app = h.state_mut().app();
        app.a.settings.autofocus = flip_autofocus(app.a.settings.autofocus, &app.defaults);
    }
    let (mut bu, mut br) = (Vec::new(), Vec::new());
    loop {
        // The egui pass every frame; the software render (far slower than a GPU's) only every
        // tenth, so the UI's own frames while the worker images are many, not one per render.
        let (u, r) = if bu.len() % 10 == 9 {
            timed_frame(h)?
        } else {
            let t = Instant::now();
            h.step();
            (t.elapsed().as_secs_f64() * 1e3, 0.0)
        };
        let app = h.state_mut().app();
        if app.a.results > before && !app.busy() {
            break;
        }
        bu.push(u);
        if r > 0.0 {
            br.push(r);
        }
        if t.elapsed() > TIMEOUT {
            return Err("re-processing did not finish".into());
        }
        // About 60 frames a second, as a window would ask for.
        std::thread::sleep(
            Duration::from_millis(16).saturating_sub(Duration::from_secs_f64((u + r) / 1e3)),
        );
    }
    let reprocess_ms = t.elapsed().as_secs_f64() * 1e3;
    Ok(ToggleTimings {
        reprocess_ms,
        idle_ui_ms: med_max(iu),
        busy_ui_ms: med_max(bu.clone()),
        idle_render_ms: med_max(ir),
        busy_render_ms: med_max(br),
        idle_frames: IDLE,
        busy_frames: bu.len(),
    })
}
