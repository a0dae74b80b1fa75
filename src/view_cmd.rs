//! `aim view [TRACE.wav | IMAGE.npy]`: the egui viewer (crates/aim-view) over the very code
//! `aim process` runs ([`crate::process_cmd::compute_in`]); `--screenshot` renders offscreen and exits.
//! Built only with the `viewer` feature (on by default); without it the command says so.
use std::path::PathBuf;

/// Flags of `aim view`.
#[derive(Debug, Clone, clap::Args)]
pub struct ViewArgs {
    /// The recording (WAV) to image, or an image (.npy) to show.
    pub input: Option<PathBuf>,
    /// `aim process` flags for the image, as one string, e.g. "--no-cancel --looks 1".
    #[arg(long, value_name = "FLAGS", allow_hyphen_values = true)]
    pub set: Option<String>,
    /// Compare: `aim process` flags of a second configuration on top of --set, shown beside the
    /// first at the same scale, e.g. --compare=--no-autofocus.
    #[arg(long, value_name = "FLAGS", allow_hyphen_values = true)]
    pub compare: Option<String>,
    /// Render the first complete frame (after processing) to this PNG offscreen and exit.
    #[arg(long, value_name = "PNG")]
    pub screenshot: Option<PathBuf>,
    /// Window (or screenshot) size in points, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x800")]
    pub size: String,
    /// With --screenshot: then toggle autofocus and print the time to the first image, the
    /// re-process time and the frame times.
    #[arg(long)]
    pub timings: bool,
    /// Show dB (20 log10) instead of linear magnitude.
    #[arg(long)]
    pub db: bool,
    /// The grayscale colour map.
    #[arg(long)]
    pub gray: bool,
}

/// `aim view` on a build without the viewer.
#[cfg(not(feature = "viewer"))]
pub fn run_view(_a: &ViewArgs) -> Result<(), String> {
    Err("this aim was built without the viewer; rebuild with the default features (cargo build --features viewer)".into())
}

/// `aim capture --view` on a build without the viewer.
#[cfg(not(feature = "viewer"))]
pub fn run_capture_view(_a: &crate::capture_cmd::CaptureArgs) -> Result<(), String> {
    run_view(&ViewArgs {
        input: None,
        set: None,
        compare: None,
        screenshot: None,
        size: String::new(),
        timings: false,
        db: false,
        gray: false,
    })
}

/// What a live capture tells the viewer (no-ops without the viewer or without `--view`).
#[cfg(not(feature = "viewer"))]
pub fn live_countdown(_n: u32) {}
#[cfg(not(feature = "viewer"))]
pub fn live_progress(_p: &aim_audio::capture::Progress) {}

#[cfg(feature = "viewer")]
pub use with_viewer::*;

#[cfg(feature = "viewer")]
mod with_viewer {
    use super::ViewArgs;
    use crate::process_cmd::{
        self, AutofocusArg, CancelArg, DechirpArg, FocusArg, FormerArg, ProcessArgs,
    };
    use aim_view::settings::{Autofocus, Cancel, Dechirp, Focus, Former, Settings};
    use aim_view::{Backend, LiveEvent, LiveStatus, Options, Processed};
    use std::path::{Path, PathBuf};
    use std::sync::atomic::AtomicBool;
    use std::sync::{Arc, OnceLock};

    /// The CLI's backend: `aim process`'s flags not in the stage panel (acquisition, channel)
    /// come from `base`; the panel's switches go on top; [`process_cmd::compute_in`] images.
    pub struct CliBackend {
        pub base: ProcessArgs,
        /// The pipeline context the viewer's runs share (FFT plans, tables); a run that finds it
        /// busy (a compare's second image) takes a fresh one rather than wait.
        pub ctx: std::sync::Mutex<aim_dsp::pipeline::Context>,
    }

    impl From<ProcessArgs> for CliBackend {
        fn from(base: ProcessArgs) -> Self {
            CliBackend {
                base,
                ctx: Default::default(),
            }
        }
    }

    impl CliBackend {
        /// The `aim process` arguments of these settings.
        pub fn args(&self, s: &Settings) -> Result<ProcessArgs, String> {
            let mut a = self.base.clone();
            a.trace = s.trace.clone();
            a.no_cancel = s.cancel == Cancel::Off;
            a.cancel = match s.cancel {
                Cancel::Off => None,
                Cancel::Sub => Some(CancelArg::Sub),
                Cancel::Ce => Some(CancelArg::Ce),
                Cancel::S1 => Some(CancelArg::S1),
                Cancel::S1s2 => Some(CancelArg::S1s2),
            };
            a.direct = non_empty(&s.direct).map(PathBuf::from);
            a.dechirp = match s.dechirp {
                Dechirp::Exact => DechirpArg::Exact,
                Dechirp::Paper => DechirpArg::Paper,
            };
            a.no_quantisation_compensation = !s.quantisation_compensation;
            a.no_autofocus = s.autofocus == Autofocus::Off;
            a.autofocus = match s.autofocus {
                Autofocus::Off => None,
                Autofocus::Pga => Some(AutofocusArg::Pga),
                Autofocus::Mpga => Some(AutofocusArg::Mpga),
            };
            a.space_variant_bands = s.strips.min(4);
            a.former = match s.former {
                Former::Auto => FormerArg::Auto,
                Former::Rma => FormerArg::Rma,
                Former::Bp => FormerArg::Bp,
            };
            a.looks = s.looks.trim().to_string();
            a.no_focus = s.focus == Focus::Off;
            a.focus = match s.focus {
                Focus::Off | Focus::Auto => FocusArg::Auto,
                Focus::Lasso => FocusArg::Lasso,
                Focus::Equalise => FocusArg::Equalise,
                Focus::Clean => FocusArg::Clean,
            };
            a.response = non_empty(&s.response).map(PathBuf::from);
            a.window = match non_empty(&s.window) {
                None => None,
                Some(w) => Some(parse_window(w)?),
            };
            a.grid = non_empty(&s.grid).map(str::to_string);
            a.quiet = true;
            Ok(a)
        }
    }

    fn non_empty(s: &str) -> Option<&str> {
        Some(s.trim()).filter(|s| !s.is_empty())
    }

    /// "x0,x1,y0,y1" in m, as `--window` takes it.
    fn parse_window(s: &str) -> Result<Vec<f64>, String> {
        let v: Vec<f64> = s
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("--window must be x0,x1,y0,y1 in m (got '{s}')"))?;
        if v.len() != 4 {
            return Err(format!("--window must be x0,x1,y0,y1 in m (got '{s}')"));
        }
        Ok(v)
    }

    /// One imaging run of the viewer: `aim process`'s own computation in the backend's shared
    /// context (a fresh one when a compare's second image finds it busy). `cancel` rises when a
    /// newer change supersedes the run: it becomes the context's flag, so the pipeline stops at
    /// its next step (the viewer throws the result away then).
    pub fn run_job(
        ctx: &std::sync::Mutex<aim_dsp::pipeline::Context>,
        cfg: &ProcessArgs,
        cancel: &Arc<AtomicBool>,
    ) -> Result<process_cmd::Processed, String> {
        let mut fresh;
        let mut guard = ctx.try_lock();
        let ctx = match guard.as_deref_mut() {
            Ok(ctx) => ctx,
            Err(_) => {
                fresh = aim_dsp::pipeline::Context::new();
                &mut fresh
            }
        };
        ctx.set_cancel_flag(Arc::clone(cancel));
        process_cmd::compute_in(cfg, ctx)
    }

    impl Backend for CliBackend {
        fn process(&self, s: &Settings, cancel: &Arc<AtomicBool>) -> Result<Processed, String> {
            if s.is_image() {
                return self.read_image(&s.trace, s);
            }
            let p = run_job(&self.ctx, &self.args(s)?, cancel)?;
            Ok(Processed {
                image: p.image,
                report: p.report,
                samples: p.samples,
                sample_rate: p.sample_rate,
                truth_mask: p.truth_mask,
            })
        }

        fn write_png(
            &self,
            path: &Path,
            image: &aim_dsp::image::Image,
            gray: bool,
        ) -> Result<(), String> {
            let mut outs = crate::outputs::Outputs::new();
            outs.plan(path)?;
            outs.write(path, |t| crate::picture::write_png(t, image, gray))?;
            outs.commit().map(|_| ())
        }

        fn colour(&self, v: f64, gray: bool) -> [u8; 3] {
            aim_dsp::image::colormap::colour(v, gray)
        }

        fn defaults(&self) -> Settings {
            settings_of(&ProcessArgs::defaults(PathBuf::new()))
        }
    }

    impl CliBackend {
        /// An image .npy (as `aim process --npy` writes it) on the window of --window, else the
        /// default window at --range-m.
        fn read_image(&self, path: &Path, s: &Settings) -> Result<Processed, String> {
            let (rows, cols, data) =
                aim_audio::npy::read_npy_f32(path).map_err(|e| e.to_string())?;
            let range = self
                .base
                .acq
                .range_m
                .unwrap_or(aim_dsp::geometry::Acquisition::default().range_m);
            let mut w = aim_dsp::geometry::Window::default_for(range);
            if let Some(v) = non_empty(&s.window) {
                let v = parse_window(v)?;
                w.x_m = [v[0], v[1]];
                w.y_m = [v[2], v[3]];
            }
            w.rows = rows;
            w.cols = cols;
            w.validate()
                .map_err(|e| format!("{}: {e}", path.display()))?;
            let mut image = aim_dsp::image::Image {
                window: w,
                data: data.iter().map(|&v| f64::from(v)).collect(),
            };
            image.normalise();
            let report = serde_json::json!({
                "trace": path.display().to_string(),
                "image": {"x_m": w.x_m, "y_m": w.y_m, "rows": rows, "cols": cols},
                "warnings": [],
            });
            Ok(Processed {
                image,
                report,
                samples: Vec::new(),
                sample_rate: 0.0,
                truth_mask: None,
            })
        }
    }

    /// `aim process` flags from one string, parsed by `aim process`'s own parser.
    pub fn parse_flags(trace: &Path, flags: &[&str]) -> Result<ProcessArgs, String> {
        use clap::{Args, FromArgMatches};
        let cmd = ProcessArgs::augment_args(clap::Command::new("process").no_binary_name(true))
            .args_override_self(true);
        let mut argv: Vec<String> = vec![trace.display().to_string()];
        for f in flags {
            argv.extend(f.split_whitespace().map(str::to_string));
        }
        let m = cmd
            .try_get_matches_from(argv)
            .map_err(|e| first_line(&e.to_string()))?;
        ProcessArgs::from_arg_matches(&m).map_err(|e| first_line(&e.to_string()))
    }

    fn first_line(s: &str) -> String {
        s.lines()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("bad flags")
            .trim_start_matches("error: ")
            .to_string()
    }

    /// The viewer's settings of `aim process` arguments (of its defaults: the viewer's defaults).
    pub fn settings_of(a: &ProcessArgs) -> Settings {
        let mut s = Settings {
            trace: a.trace.clone(),
            cancel: Cancel::Off,
            direct: String::new(),
            dechirp: Dechirp::Exact,
            quantisation_compensation: true,
            autofocus: Autofocus::Off,
            strips: 0,
            former: Former::Rma,
            looks: String::new(),
            focus: Focus::Off,
            response: String::new(),
            window: String::new(),
            grid: String::new(),
        };
        // Every field below comes from the parsed flags (the placeholders above never survive).
        s.cancel = if a.no_cancel {
            Cancel::Off
        } else {
            match a.cancel.unwrap_or_default() {
                CancelArg::Sub => Cancel::Sub,
                CancelArg::Ce => Cancel::Ce,
                CancelArg::S1 => Cancel::S1,
                CancelArg::S1s2 => Cancel::S1s2,
            }
        };
        s.direct = a
            .direct
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        s.dechirp = match a.dechirp {
            DechirpArg::Exact => Dechirp::Exact,
            DechirpArg::Paper => Dechirp::Paper,
        };
        s.quantisation_compensation = !a.no_quantisation_compensation;
        s.autofocus = if a.no_autofocus {
            Autofocus::Off
        } else {
            match a.autofocus.unwrap_or_default() {
                AutofocusArg::Pga => Autofocus::Pga,
                AutofocusArg::Mpga => Autofocus::Mpga,
            }
        };
        s.strips = a.space_variant_bands;
        s.former = match a.former {
            FormerArg::Auto => Former::Auto,
            FormerArg::Rma => Former::Rma,
            FormerArg::Bp => Former::Bp,
        };
        s.looks = a.looks.clone();
        s.focus = if a.no_focus {
            Focus::Off
        } else {
            match a.focus {
                FocusArg::Auto => Focus::Auto,
                FocusArg::Lasso => Focus::Lasso,
                FocusArg::Equalise => Focus::Equalise,
                FocusArg::Clean => Focus::Clean,
            }
        };
        s.response = a
            .response
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        s.window = a
            .window
            .as_ref()
            .map(|w| {
                w.iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .unwrap_or_default();
        s.grid = a.grid.clone().unwrap_or_default();
        s
    }

    fn parse_size(s: &str) -> Result<[f32; 2], String> {
        let bad = || format!("--size must be WIDTHxHEIGHT, e.g. 1280x800 (got '{s}')");
        let (w, h) = s.split_once('x').ok_or_else(bad)?;
        let w: f32 = w.trim().parse().map_err(|_| bad())?;
        let h: f32 = h.trim().parse().map_err(|_| bad())?;
        if !(200.0..=8192.0).contains(&w) || !(150.0..=8192.0).contains(&h) {
            return Err(bad());
        }
        Ok([w, h])
    }

    /// The backend and the viewer's options of `aim view`'s flags.
    pub fn setup(a: &ViewArgs) -> Result<(Arc<CliBackend>, Options), String> {
        let input = a.input.clone().unwrap_or_default();
        let set: Vec<&str> = a.set.as_deref().into_iter().collect();
        let base = parse_flags(&input, &set)?;
        let mut opts = Options::new(settings_of(&base));
        if let Some(c) = &a.compare {
            let b = parse_flags(&input, &[a.set.as_deref().unwrap_or(""), c])?;
            opts.compare = Some(settings_of(&b));
        }
        opts.size = parse_size(&a.size)?;
        opts.display.db = a.db;
        opts.display.gray = a.gray;
        Ok((Arc::new(CliBackend::from(base)), opts))
    }

    /// `aim view`.
    pub fn run_view(a: &ViewArgs) -> Result<(), String> {
        let (backend, opts) = setup(a)?;
        if a.timings && a.screenshot.is_none() {
            return Err("--timings needs --screenshot (it measures the headless render)".into());
        }
        if let Some(out) = &a.screenshot {
            if a.input.is_none() {
                return Err("--screenshot needs a TRACE.wav or IMAGE.npy to show".into());
            }
            if Some(out) == a.input.as_ref() {
                return Err(format!(
                    "{}: writing there would overwrite the input",
                    out.display()
                ));
            }
            let t = aim_view::screenshot(backend, opts, out, a.timings)?;
            eprintln!("wrote {}", out.display());
            if let Some(tt) = &t.toggle {
                println!(
                    "first image: {:.0} ms (open to first complete frame)",
                    t.first_image_ms
                );
                println!(
                    "re-process after toggling autofocus: {:.0} ms",
                    tt.reprocess_ms
                );
                println!(
                    "frame, idle ({} frames): ui {:.2} ms median / {:.2} max; offscreen render {:.2} / {:.2}",
                    tt.idle_frames, tt.idle_ui_ms[0], tt.idle_ui_ms[1], tt.idle_render_ms[0], tt.idle_render_ms[1]
                );
                println!(
                    "frame, re-processing ({} frames): ui {:.2} ms median / {:.2} max; offscreen render {:.2} / {:.2}",
                    tt.busy_frames, tt.busy_ui_ms[0], tt.busy_ui_ms[1], tt.busy_render_ms[0], tt.busy_render_ms[1]
                );
            }
            return Ok(());
        }
        aim_view::run_window(backend, opts)
    }

    /// The live view a capture reports to, when `aim capture --view` runs.
    static LIVE: OnceLock<Arc<LiveStatus>> = OnceLock::new();

    /// Seconds left in the capture's countdown.
    pub fn live_countdown(n: u32) {
        if let Some(l) = LIVE.get() {
            l.publish(LiveEvent::Countdown(n));
        }
    }

    /// The capture's progress.
    pub fn live_progress(p: &aim_audio::capture::Progress) {
        if let Some(l) = LIVE.get() {
            let fs = f64::from(p.sample_rate.max(1));
            l.publish(LiveEvent::Recording {
                t_s: p.frames as f64 / fs,
                total_s: p.total_frames as f64 / fs,
                swipe_elapsed_s: p.swipe_elapsed_s,
                swipe_s: p.swipe_s,
                guide_cm: p.guide_cm(),
            });
        }
    }

    /// `aim capture --view`: the capture in a thread, the viewer following it, then the image.
    pub fn run_capture_view(a: &crate::capture_cmd::CaptureArgs) -> Result<(), String> {
        // The recording, its sidecar and the screenshot: alias-checked before anything starts.
        let inputs: Vec<&std::path::Path> =
            a.geometry.devices.iter().map(|p| p.as_path()).collect();
        let shot: Vec<PathBuf> = a.screenshot.iter().cloned().collect();
        crate::capture_cmd::check_out(&a.output, &inputs, &shot)?;
        let status = LIVE.get_or_init(|| Arc::new(LiveStatus::default())).clone();
        let cap = a.clone();
        let st = status.clone();
        std::thread::spawn(move || {
            st.publish(match crate::capture_cmd::run_capture(&cap) {
                Ok(wav) => LiveEvent::Done(wav),
                Err(e) => LiveEvent::Failed(e),
            })
        });
        let base = ProcessArgs::defaults(a.output.clone());
        let mut opts = Options::new(settings_of(&base));
        opts.live = Some(status);
        let backend = Arc::new(CliBackend::from(base));
        match &a.screenshot {
            Some(out) => {
                let mut outs = crate::outputs::Outputs::new();
                outs.plan(out)?;
                outs.write(out, |t| {
                    aim_view::screenshot(backend, opts, t, false).map(|_| ())
                })?;
                outs.commit()?;
                eprintln!("wrote {}", out.display());
                Ok(())
            }
            None => aim_view::run_window(backend, opts),
        }
    }
}

/// The viewer's UI tests (egui_kittest, wgpu offscreen) over the real backend: query by label,
/// toggle a stage and wait for the re-process, bad input, snapshots of the main states.
#[cfg(all(test, feature = "viewer"))]
mod tests {
    use super::with_viewer::{parse_flags, settings_of, setup, CliBackend};
    use super::ViewArgs;
    use crate::process_cmd::ProcessArgs;
    use aim_view::egui_kittest::kittest::Queryable;
    use aim_view::egui_kittest::{self, Harness, SnapshotOptions};
    use aim_view::headless::{harness, run_until_complete, Lazy};
    use aim_view::Options;
    use std::path::PathBuf;
    use std::sync::{Arc, OnceLock};
    use std::time::Duration;

    const WAIT: Duration = Duration::from_secs(240);

    /// A simulated 5 s trace of the built-in scene (with its truth), made once per test run.
    fn trace() -> PathBuf {
        static T: OnceLock<PathBuf> = OnceLock::new();
        T.get_or_init(|| {
            // A fixed name: the path is on screen, and the snapshots must not change with it.
            let dir = std::env::temp_dir().join("aim-view-tests");
            std::fs::create_dir_all(&dir).unwrap();
            let wav = dir.join("scene.wav");
            crate::simulate_cmd::write_trace(&aim_sim::default_scene(), &wav, false).unwrap();
            wav
        })
        .clone()
    }

    fn args(input: PathBuf) -> ViewArgs {
        ViewArgs {
            input: Some(input),
            set: None,
            compare: None,
            screenshot: None,
            size: "1280x800".into(),
            timings: false,
            db: false,
            gray: false,
        }
    }

    fn open(a: &ViewArgs) -> Harness<'static, Lazy> {
        let (b, mut o): (Arc<CliBackend>, Options) = setup(a).unwrap();
        o.stable = true;
        let mut h = harness(b, o).unwrap();
        run_until_complete(&mut h, WAIT).unwrap();
        h
    }

    /// Tolerant enough for another Mesa or wgpu (antialiasing, text hinting), strict enough that a
    /// moved panel, a missing image or another colour map fails.
    fn tolerant() -> SnapshotOptions {
        SnapshotOptions::new()
            .threshold(4.0)
            .max_failed_pixels(4000)
            .output_path("crates/aim-view/tests/snapshots")
    }

    #[test]
    fn toggling_autofocus_reprocesses_and_changes_image_and_report() {
        let mut h = open(&args(trace()));
        let (img0, rep0, n0) = {
            let app = h.state_mut().app();
            assert!(app.a.error.is_none(), "{:?}", app.a.error);
            (
                app.a.image().unwrap().clone(),
                app.a.report().unwrap().clone(),
                app.a.results,
            )
        };
        assert_eq!(rep0["autofocus"]["method"], "mpga");
        h.get_by_label("Autofocus").click();
        h.step();
        assert!(h.state_mut().app().busy(), "the toggle did not start a run");
        run_until_complete(&mut h, WAIT).unwrap();
        let app = h.state_mut().app();
        assert_eq!(app.a.results, n0 + 1);
        let img1 = app.a.image().unwrap();
        let rep1 = app.a.report().unwrap();
        assert!(
            rep1["autofocus"].is_null(),
            "autofocus still ran: {}",
            rep1["autofocus"]
        );
        let diff: f64 = img0
            .data
            .iter()
            .zip(&img1.data)
            .map(|(a, b)| (a - b).abs())
            .sum();
        assert!(diff > 1.0, "the image did not change (sum |diff| {diff})");
        // Toggling back gives the first image again: the same code path, deterministic.
        h.get_by_label("Autofocus").click();
        h.step();
        run_until_complete(&mut h, WAIT).unwrap();
        let app = h.state_mut().app();
        assert_eq!(app.a.image().unwrap().data, img0.data);
        assert_eq!(app.a.report().unwrap()["autofocus"], rep0["autofocus"]);
    }

    /// `aim process` flags through the viewer and back, with the defaults resolved (what
    /// `aim process` runs when --cancel or --autofocus is absent) and `quiet` (the viewer's own).
    fn round_trip(a: &ProcessArgs) -> (String, String) {
        fn norm(mut a: ProcessArgs) -> String {
            if !a.no_cancel {
                a.cancel = Some(a.cancel.unwrap_or_default());
            }
            if !a.no_autofocus {
                a.autofocus = Some(a.autofocus.unwrap_or_default());
            }
            a.quiet = false;
            format!("{a:?}")
        }
        let b = CliBackend::from(a.clone());
        let back = b.args(&settings_of(a)).unwrap();
        (norm(back), norm(a.clone()))
    }

    #[test]
    fn viewer_defaults_are_aim_process_defaults() {
        let d = ProcessArgs::defaults(PathBuf::from("t.wav"));
        let (back, d_norm) = round_trip(&d);
        assert_eq!(back, d_norm);
        let b = CliBackend::from(d.clone());
        let vd = aim_view::Backend::defaults(&b);
        assert_eq!(vd, settings_of(&d).with_trace(""));
        assert_eq!(
            vd.with_trace("t.wav").command_line(&vd),
            "aim process t.wav"
        );
        // The app starts from them and prints them as the plain command.
        let (_, o) = setup(&args(PathBuf::from("t.wav"))).unwrap();
        assert_eq!(o.settings, vd.with_trace("t.wav"));
    }

    /// Whatever `aim process`'s defaults become, the viewer holds them: every switch's other
    /// values (a changed default) map to the viewer's settings and back unchanged.
    #[test]
    fn viewer_follows_any_default_of_aim_process() {
        for flags in [
            "--no-cancel",
            "--cancel sub",
            "--cancel ce",
            "--cancel s1",
            "--direct d.wav",
            "--dechirp paper",
            "--dechirp paper --no-quantisation-compensation",
            "--no-autofocus",
            "--autofocus pga",
            "--space-variant-bands 0",
            "--former bp",
            "--looks 1",
            "--looks 3",
            "--no-focus",
            "--focus lasso --response r.csv",
            "--focus equalise",
            "--focus clean",
            "--window -0.1 0.1 0.3 0.5",
            "--grid 81x51",
        ] {
            let a = parse_flags(std::path::Path::new("t.wav"), &[flags]).unwrap();
            let (back, a_norm) = round_trip(&a);
            assert_eq!(back, a_norm, "{flags}");
            // The command line names exactly the switches that differ from the defaults.
            let d = settings_of(&ProcessArgs::defaults(PathBuf::new()));
            let cl = settings_of(&a).command_line(&d);
            let want = format!("aim process t.wav {flags}");
            assert_eq!(cl, want, "{flags}");
        }
    }

    #[test]
    fn viewer_image_is_aim_process_image() {
        let mut h = open(&args(trace()));
        let mut pa = crate::process_cmd::ProcessArgs::defaults(trace());
        pa.quiet = true;
        let cli =
            crate::process_cmd::compute_in(&pa, &mut aim_dsp::pipeline::Context::new()).unwrap();
        let app = h.state_mut().app();
        assert_eq!(app.a.image().unwrap().data, cli.image.data);
        assert_eq!(app.a.report().unwrap()["truth"], cli.report["truth"]);
    }

    #[test]
    fn bad_input_shows_one_line_and_keeps_the_last_image() {
        let mut h = open(&args(trace()));
        let good = h.state_mut().app().a.image().unwrap().clone();
        let dir = trace().parent().unwrap().to_path_buf();
        let not_wav = dir.join("not-a.wav");
        std::fs::write(&not_wav, "this is text, not RIFF").unwrap();
        let bad_csv = dir.join("bad-response.csv");
        std::fs::write(&bad_csv, "freq,gain\nten,eleven\n").unwrap();
        type Act<'a> = Box<dyn Fn(&mut aim_view::ViewerApp) + 'a>;
        let cases: Vec<(Act<'_>, &str)> = vec![
            (Box::new(|a| a.open(dir.join("missing.wav"))), "missing.wav"),
            (Box::new(move |a| a.open(not_wav.clone())), "not-a.wav"),
            (
                Box::new(move |a| {
                    a.open(trace());
                    a.set_response(bad_csv.to_str().unwrap())
                }),
                "bad-response.csv",
            ),
        ];
        for (act, what) in cases {
            act(h.state_mut().app());
            run_until_complete(&mut h, WAIT).unwrap();
            let app = h.state_mut().app();
            let e = app
                .a
                .error
                .clone()
                .unwrap_or_else(|| panic!("{what}: no error"));
            assert!(!e.contains('\n'), "{what}: not one line: {e}");
            assert!(
                e.contains(what),
                "{what}: error does not name the file: {e}"
            );
            assert_eq!(
                app.a.image().unwrap().data,
                good.data,
                "{what}: last image lost"
            );
            // The line is in the window.
            h.get_by_label_contains(&format!("error: {}", &e[..e.len().min(20)]));
        }
    }

    #[test]
    fn snapshot_main_states() {
        let mut results = egui_kittest::SnapshotResults::new();
        let mut h = open(&args(trace()));
        results.add(h.try_snapshot_options("view_default", &tolerant()));
        h.get_by_label("dB").click();
        h.run_steps(3);
        results.add(h.try_snapshot_options("view_db", &tolerant()));
        h.get_by_label("Recording").click();
        h.run_steps(3);
        results.add(h.try_snapshot_options("view_recording", &tolerant()));
        drop(h);
        let mut a = args(trace());
        a.compare = Some("--no-autofocus".into());
        let mut h = open(&a);
        results.add(h.try_snapshot_options("view_compare", &tolerant()));
        results.unwrap();
    }
}
