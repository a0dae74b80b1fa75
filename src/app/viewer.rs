//! The egui viewer's backend (crates/aim-view) over the very code `aim process` runs
//! ([`crate::app::process::compute_in`]), for `aim view` and `aim capture --view`, and the live
//! hooks a capture reports to. The viewer is built only with the `viewer` feature; without it the
//! hooks are no-ops.

/// What a build without the viewer says to `aim view` and `aim capture --view`.
#[cfg_attr(feature = "viewer", allow(dead_code))]
pub const NO_VIEWER: &str =
    "this aim was built without the viewer; rebuild with it (cargo build --release --features viewer)";

/// What a live capture tells the viewer (no-ops without the viewer or without `--view`).
#[cfg(not(feature = "viewer"))]
pub fn live_countdown(_n: u32) {}
#[cfg(not(feature = "viewer"))]
pub fn live_progress(_p: &aim_audio::capture::Progress) {}

#[cfg(feature = "viewer")]
pub use with_viewer::*;

#[cfg(feature = "viewer")]
mod with_viewer {
    use crate::app::process;
    use crate::cli::process::{
        AutofocusArg, CancelArg, DechirpArg, FocusArg, FormerArg, ProcessArgs,
    };
    use crate::cli::view::ViewArgs;
    use aim_view::settings::{Autofocus, Cancel, Dechirp, Focus, Former, Settings};
    use aim_view::{Backend, LiveEvent, LiveStatus, Options, Processed};
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::{Arc, OnceLock};

    /// The CLI's backend: the settings' `flags` (every `aim process` flag the stage panel has no
    /// switch for) parsed by `aim process`'s own parser, the panel's switches on top;
    /// [`process::compute_in`] images.
    #[derive(Default)]
    pub struct CliBackend {
        /// The pipeline context the viewer's runs share (FFT plans, tables); a run that finds it
        /// busy (a compare's second image) takes a fresh one rather than wait.
        pub ctx: std::sync::Mutex<aim_dsp::pipeline::Context>,
        /// Runs computing their height layer now (the status line's "computing height").
        heights: AtomicUsize,
    }

    /// Counts a run in [`CliBackend::heights`] while it lives (a panic included).
    struct Counting<'a>(&'a AtomicUsize);

    impl<'a> Counting<'a> {
        fn new(n: &'a AtomicUsize) -> Self {
            n.fetch_add(1, Ordering::SeqCst);
            Counting(n)
        }
    }

    impl Drop for Counting<'_> {
        fn drop(&mut self) {
            self.0.fetch_sub(1, Ordering::SeqCst);
        }
    }

    impl CliBackend {
        /// The `aim process` arguments of these settings.
        pub fn args(&self, s: &Settings) -> Result<ProcessArgs, String> {
            let mut a = parse_flags(&s.trace, &[&s.flags])?;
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
    /// its next step (the viewer throws the result away then). `want`: the height map as
    /// [`process::height::Want`] says (the viewer's layer leaves it as a job).
    pub fn run_job(
        ctx: &std::sync::Mutex<aim_dsp::pipeline::Context>,
        cfg: &ProcessArgs,
        cancel: &Arc<AtomicBool>,
        want: process::height::Want,
    ) -> Result<process::Processed, String> {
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
        process::compute_with(cfg, ctx, want)
    }

    impl CliBackend {
        /// The height layer of an imaged run: its job run (in the worker, after the image) when
        /// `run` (the Height switch is on), the report's `height` entry, time and warnings
        /// added; `None` when the recording has one but it was not asked for; or the line saying
        /// why there is none.
        fn height_layer(
            &self,
            p: &mut process::Processed,
            run: bool,
            cancel: &AtomicBool,
        ) -> Result<Option<aim_view::Height>, String> {
            let job = match p.height_job.take() {
                Some(Ok(job)) => job,
                Some(Err(why)) => return Err(why),
                None => return Err("no height map was asked for".into()),
            };
            if !run {
                return Ok(None);
            }
            if cancel.load(Ordering::SeqCst) {
                return Err("superseded by a newer change".into());
            }
            let (map, r) = {
                let _n = Counting::new(&self.heights);
                job.run()?
            };
            let rep = &mut p.report;
            if let Some(t) = rep["timings_ms"].as_object_mut() {
                t.insert("height".into(), r["ms"].clone());
            }
            if let Some(w) = rep["warnings"].as_array_mut() {
                w.extend(map.warnings.iter().map(|m| format!("height: {m}").into()));
            }
            rep["height"] = r;
            Ok(Some(aim_view::Height {
                span_m: process::height::colour_span(&map),
                map,
            }))
        }
    }

    impl Backend for CliBackend {
        fn process(&self, s: &Settings, cancel: &Arc<AtomicBool>) -> Result<Processed, String> {
            if s.is_image() {
                return self.read_image(&s.trace, s);
            }
            let want = process::height::Want::Layer;
            let mut p = run_job(&self.ctx, &self.args(s)?, cancel, want)?;
            let height = self.height_layer(&mut p, s.height, cancel);
            Ok(Processed {
                image: p.image,
                report: p.report,
                samples: p.samples,
                sample_rate: p.sample_rate,
                truth_mask: p.truth_mask,
                height,
            })
        }

        fn write_png(
            &self,
            path: &Path,
            image: &aim_dsp::image::Image,
            gray: bool,
        ) -> Result<(), String> {
            let mut outs = crate::app::outputs::Outputs::new();
            outs.plan(path)?;
            outs.write(path, |t| crate::app::picture::write_png(t, image, gray))?;
            outs.commit().map(|_| ())
        }

        fn colour(&self, v: f64, gray: bool) -> [u8; 3] {
            aim_dsp::image::colormap::colour(v, gray)
        }

        fn defaults(&self) -> Settings {
            settings_of(&ProcessArgs::defaults(PathBuf::new()))
        }

        fn phase(&self) -> Option<&'static str> {
            (self.heights.load(Ordering::SeqCst) > 0).then_some("computing height")
        }
    }

    impl CliBackend {
        /// An image .npy (as `aim process --npy` writes it) on the window of --window, else the
        /// default window at --range-m.
        fn read_image(&self, path: &Path, s: &Settings) -> Result<Processed, String> {
            let (rows, cols, data) =
                aim_audio::npy::read_npy_f32(path).map_err(|e| e.to_string())?;
            let range = parse_flags(path, &[&s.flags])?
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
                height: Err("an image file has no recording to take heights from".into()),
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
            flags: String::new(),
            height: false,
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
                // The viewer offers PGA and MPGA; the other methods open there as MPGA.
                AutofocusArg::Mpga
                | AutofocusArg::Entropy
                | AutofocusArg::MapDrift
                | AutofocusArg::MpgaEntropy => Autofocus::Mpga,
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

    /// The stage panel's own flags (ids of [`ProcessArgs`]): [`settings_of`] holds them in its
    /// switches; every other flag goes in the settings' `flags`. `quiet` is the viewer's own.
    const PANEL: [&str; 16] = [
        "trace",
        "cancel",
        "no_cancel",
        "direct",
        "dechirp",
        "no_quantisation_compensation",
        "autofocus",
        "no_autofocus",
        "space_variant_bands",
        "former",
        "looks",
        "focus",
        "no_focus",
        "response",
        "window",
        "grid",
    ];

    /// The viewer's settings of `aim process` flags: the panel's switches of the parsed
    /// arguments, and every other flag given (acquisition, channel, `--rma-midpoint`...) in
    /// `flags`, so that the backend runs exactly what `aim process` would with them.
    pub fn settings_of_flags(trace: &Path, flags: &[&str]) -> Result<Settings, String> {
        use clap::Args;
        let a = parse_flags(trace, flags)?;
        let cmd = ProcessArgs::augment_args(clap::Command::new("process").no_binary_name(true))
            .args_override_self(true);
        let mut argv: Vec<String> = vec![trace.display().to_string()];
        for f in flags {
            argv.extend(f.split_whitespace().map(str::to_string));
        }
        let m = cmd
            .clone()
            .try_get_matches_from(argv)
            .map_err(|e| first_line(&e.to_string()))?;
        let mut rest: Vec<String> = Vec::new();
        for arg in cmd.get_arguments() {
            let id = arg.get_id().as_str();
            if PANEL.contains(&id) || id == "quiet" {
                continue;
            }
            if m.value_source(id) != Some(clap::parser::ValueSource::CommandLine) {
                continue;
            }
            let Some(long) = arg.get_long() else { continue };
            if !arg.get_action().takes_values() {
                rest.push(format!("--{long}"));
                continue;
            }
            // Only the last occurrence counts (args_override_self), as in `parse_flags`.
            if let Some(last) = m.get_raw_occurrences(id).and_then(|mut o| o.next_back()) {
                rest.push(format!("--{long}"));
                rest.extend(last.map(|v| v.to_string_lossy().into_owned()));
            }
        }
        let mut s = settings_of(&a);
        s.flags = rest.join(" ");
        Ok(s)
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
        // --mic-positions goes to `aim process`'s parser with the other flags, in a form with no
        // spaces (the flags string splits at them).
        let mics = a.mic_positions.as_ref().map(|m| {
            let t: Vec<String> =
                m.0.iter()
                    .map(|p| format!("{},{},{}", p[0], p[1], p[2]))
                    .collect();
            format!("--mic-positions {}", t.join(";"))
        });
        let set: Vec<&str> = a
            .set
            .as_deref()
            .into_iter()
            .chain(mics.as_deref())
            .collect();
        let mut opts = Options::new(settings_of_flags(&input, &set)?);
        if let Some(c) = &a.compare {
            // B = --set then --compare, every flag of both (not only the panel's).
            let both = [
                a.set.as_deref().unwrap_or(""),
                mics.as_deref().unwrap_or(""),
                c,
            ];
            opts.compare = Some(settings_of_flags(&input, &both)?);
        }
        opts.size = parse_size(&a.size)?;
        opts.display.db = a.db;
        opts.display.gray = a.gray;
        opts.display.height = a.height;
        Ok((Arc::new(CliBackend::default()), opts))
    }

    /// The live view a capture reports to, when `aim capture --view` runs.
    static LIVE: OnceLock<Arc<LiveStatus>> = OnceLock::new();

    /// The live view of `aim capture --view` (made on the first call); the capture's hooks below
    /// publish to it.
    pub fn live_status() -> Arc<LiveStatus> {
        LIVE.get_or_init(|| Arc::new(LiveStatus::default())).clone()
    }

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
}
