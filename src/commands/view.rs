//! `aim view [TRACE.wav | IMAGE.npy]`: the egui viewer over the very code `aim process` runs;
//! `--screenshot` renders offscreen and exits. Built only with the `viewer` feature; without it the
//! command says so.
#[cfg(feature = "viewer")]
use crate::app::viewer::setup;
use crate::cli::view::ViewArgs;

/// `aim view` on a build without the viewer.
#[cfg(not(feature = "viewer"))]
pub fn run(_a: &ViewArgs) -> Result<(), String> {
    Err(crate::app::viewer::NO_VIEWER.into())
}

/// `aim view`: a window, or with `--screenshot` one offscreen frame to a PNG.
#[cfg(feature = "viewer")]
pub fn run(a: &ViewArgs) -> Result<(), String> {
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

/// The viewer's UI tests (egui_kittest, wgpu offscreen) over the real backend: query by label,
/// toggle a stage and wait for the re-process, bad input, snapshots of the main states.
#[cfg(all(test, feature = "viewer"))]
mod tests {
    use super::ViewArgs;
    use crate::app::viewer::{parse_flags, settings_of, setup, CliBackend};
    use crate::cli::process::ProcessArgs;
    use aim_view::egui_kittest::kittest::{NodeT, Queryable};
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
            crate::app::trace::write_trace(&aim_sim::default_scene(), &wav, false).unwrap();
            wav
        })
        .clone()
    }

    /// A trace of the paper's hand motion (`fixtures/scenes/rectangle_jitter.toml`): motion the
    /// autofocus's motion test finds, so switching autofocus changes the image (on the still
    /// built-in scene it now leaves the image alone: docs/motion.md).
    fn jitter_trace() -> PathBuf {
        static T: OnceLock<PathBuf> = OnceLock::new();
        scene_trace(&T, "rectangle_jitter", "jitter.wav")
    }

    /// A two-mic trace of fixtures/scenes/height_squares.toml (8 x 8 cm squares at z = -5 and
    /// +5 cm, a 14 cm vertical baseline), made once per test run.
    fn squares_trace() -> PathBuf {
        static T: OnceLock<PathBuf> = OnceLock::new();
        scene_trace(&T, "height_squares", "squares.wav")
    }

    /// fixtures/scenes/SCENE.toml simulated once per test run into the tests' temp dir as `wav`.
    fn scene_trace(cell: &'static OnceLock<PathBuf>, scene: &str, wav: &str) -> PathBuf {
        cell.get_or_init(|| {
            let dir = std::env::temp_dir().join("aim-view-tests");
            std::fs::create_dir_all(&dir).unwrap();
            let wav = dir.join(wav);
            let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(format!("fixtures/scenes/{scene}.toml"));
            let scene = crate::app::trace::load_scene(&scene).unwrap();
            crate::app::trace::write_trace(&scene, &wav, false).unwrap();
            wav
        })
        .clone()
    }

    /// `aim view` of the two-mic squares trace, its mics given by `--mic-positions` (the
    /// bottom one at the speaker, the top one 14 cm above).
    fn squares_args() -> ViewArgs {
        let mut a = args(squares_trace());
        a.mic_positions = Some(crate::cli::process::parse_mic_positions("0,0,0;0,0,0.14").unwrap());
        a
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
            mic_positions: None,
            height: false,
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
        let mut h = open(&args(jitter_trace()));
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
        let b = CliBackend::default();
        let back = b.args(&settings_of(a)).unwrap();
        (norm(back), norm(a.clone()))
    }

    /// The same, with `norm` resolving the defaults, for flags given as text.
    fn norm_of(a: ProcessArgs) -> String {
        let (_, n) = round_trip(&a);
        n
    }

    /// Issue 33: `--compare`'s B is `--set` then `--compare` for every `aim process` flag, not
    /// only the panel's: before, B took the flags the panel has no switch for from A, so
    /// `--compare "--range-m 0.5"` imaged B at A's range.
    #[test]
    fn compare_is_set_then_compare_for_every_process_flag() {
        let t = std::path::Path::new("t.wav");
        for flags in [
            "--range-m 0.5",
            "--rma-midpoint",
            "--channel 1",
            "--mic-offset 0.02,0",
            "--sound-speed 340",
            "--start-s 0.2",
            "--f0 9000 --f1 21000 --chirp-ms 40 --period-ms 90",
            "--chirps 40 --aperture-m 0.3",
            "--speaker left",
            "--ambient all",
            "--denoise lee",
            "--no-autofocus --range-m 0.6",
        ] {
            let mut a = args(PathBuf::from("t.wav"));
            a.set = Some("--looks 1 --sound-speed 345".into());
            a.compare = Some(flags.into());
            let (b, o) = setup(&a).unwrap();
            let want = parse_flags(t, &["--looks 1 --sound-speed 345", flags]).unwrap();
            let got = b.args(o.compare.as_ref().unwrap()).unwrap();
            assert_eq!(norm_of(got), norm_of(want), "{flags}");
            // A keeps --set alone.
            let got_a = b.args(&o.settings).unwrap();
            let want_a = parse_flags(t, &["--looks 1 --sound-speed 345"]).unwrap();
            assert_eq!(norm_of(got_a), norm_of(want_a), "{flags}: A");
            // And the panel prints B's whole command.
            let d = settings_of(&ProcessArgs::defaults(PathBuf::new()));
            let cl = o.compare.as_ref().unwrap().command_line(&d);
            for w in flags.split_whitespace().filter(|w| w.starts_with("--")) {
                assert!(cl.contains(w), "{flags}: {cl}");
            }
        }
    }

    /// B's image and report follow a flag the panel has no switch for (the run, not only the
    /// arguments): `--compare "--range-m 0.5"` images B's window at 0.5 m.
    #[test]
    fn compare_range_changes_b_report() {
        let mut a = args(trace());
        a.set = Some("--looks 1".into());
        a.compare = Some("--range-m 0.55".into());
        let (b, o) = setup(&a).unwrap();
        let never = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let ra = aim_view::Backend::process(&*b, &o.settings, &never).unwrap();
        let rb = aim_view::Backend::process(&*b, o.compare.as_ref().unwrap(), &never).unwrap();
        assert_eq!(rb.report["acquisition"]["range_m"], 0.55);
        assert_ne!(ra.report["acquisition"]["range_m"], 0.55);
        assert_ne!(ra.report["image"]["y_m"], rb.report["image"]["y_m"]);
    }

    #[test]
    fn viewer_defaults_are_aim_process_defaults() {
        let d = ProcessArgs::defaults(PathBuf::from("t.wav"));
        let (back, d_norm) = round_trip(&d);
        assert_eq!(back, d_norm);
        let b = CliBackend::default();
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
        let mut pa = crate::cli::process::ProcessArgs::defaults(trace());
        pa.quiet = true;
        let cli =
            crate::app::process::compute_in(&pa, &mut aim_dsp::pipeline::Context::new()).unwrap();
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

    /// Issue 27: the height layer of a two-mic recording, its mics from `aim view
    /// --mic-positions`: `aim process --height-npy`'s very map (the same job), the squares at
    /// their heights, and a snapshot of the layer (intensity grey, confident pixels by height,
    /// the legend in cm).
    #[test]
    fn snapshot_height_layer_of_two_mics() {
        let mut a = squares_args();
        a.height = true;
        let mut h = open(&a);
        let cli = {
            let mut pa = ProcessArgs::defaults(squares_trace());
            pa.quiet = true;
            pa.height_npy = Some(PathBuf::from("unused.npy"));
            pa.mic_positions = a.mic_positions.clone();
            crate::app::process::compute_in(&pa, &mut aim_dsp::pipeline::Context::new())
                .unwrap()
                .height
                .unwrap()
        };
        let app = h.state_mut().app();
        assert!(app.a.error.is_none(), "{:?}", app.a.error);
        let layer = app.a.height().expect("a height layer");
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&layer.map.z_m),
            bits(&cli.z_m),
            "not aim process's map"
        );
        assert_eq!(layer.map.window, app.a.image().unwrap().window);
        // Each square's median height (x < 0: z = -5 cm, x > 0: +5 cm) within the 1.5 cm.
        let w = layer.map.window;
        let (mut left, mut right) = (Vec::new(), Vec::new());
        for (i, &z) in layer
            .map
            .z_m
            .iter()
            .enumerate()
            .filter(|(_, z)| z.is_finite())
        {
            if w.x(i % w.cols) < 0.0 {
                &mut left
            } else {
                &mut right
            }
            .push(f64::from(z));
        }
        for (v, want) in [(&mut left, -0.05), (&mut right, 0.05)] {
            assert!(v.len() > 20, "{} confident pixels", v.len());
            v.sort_by(f64::total_cmp);
            let m = v[v.len() / 2];
            assert!((m - want).abs() <= 0.015, "median {m} m, want {want}");
        }
        let rep = app.a.report().unwrap().clone();
        assert_eq!(rep["height"]["confident"], layer.map.confident);
        assert!(rep["timings_ms"]["height"].as_f64().is_some());
        assert!(!h.get_by_label("Height").accesskit_node().is_disabled());
        h.get_by_label_contains("px with a height");
        let mut results = egui_kittest::SnapshotResults::new();
        results.add(h.try_snapshot_options("view_height", &tolerant()));
        results.unwrap();
    }

    /// The height map is computed only while the layer is on (it costs about as much as the
    /// image): off, a two-mic run has none but offers the switch; turning it on runs once with
    /// the map, turning it off keeps the image (no run), turning it back on shows the map already
    /// computed (no run).
    #[test]
    fn height_is_computed_only_while_the_layer_is_on() {
        let a = squares_args();
        let mut h = open(&a);
        let (n0, img0) = {
            let app = h.state_mut().app();
            assert!(app.a.error.is_none(), "{:?}", app.a.error);
            assert!(
                matches!(app.a.height_offered(), Ok(None)),
                "computed with the layer off"
            );
            assert!(app.a.report().unwrap()["height"].is_null());
            (app.a.results, app.a.image().unwrap().data.clone())
        };
        h.get_by_label_contains("switch Height on");
        assert!(!h.get_by_label("Height").accesskit_node().is_disabled());
        h.get_by_label("Height").click();
        h.step();
        assert!(
            h.state_mut().app().busy(),
            "turning the layer on did not start a run"
        );
        run_until_complete(&mut h, WAIT).unwrap();
        let confident = {
            let app = h.state_mut().app();
            assert_eq!(app.a.results, n0 + 1);
            assert_eq!(app.a.image().unwrap().data, img0, "the image changed");
            let layer = app.a.height().expect("a height layer once on");
            assert!(layer.map.confident > 40, "{}", layer.map.confident);
            assert_eq!(
                app.a.report().unwrap()["height"]["confident"],
                layer.map.confident
            );
            layer.map.confident
        };
        h.get_by_label_contains("px with a height");
        for _ in 0..2 {
            h.get_by_label("Height").click();
            h.step();
            run_until_complete(&mut h, WAIT).unwrap();
            let app = h.state_mut().app();
            assert_eq!(app.a.results, n0 + 1, "the switch alone re-ran the image");
            assert_eq!(app.a.height().unwrap().map.confident, confident);
        }
        assert!(h.state_mut().app().display.height);
    }

    /// A one-channel recording has no height layer: the switch is disabled and one line says
    /// why; a two-channel one without any mic positions says that instead (never a panic).
    #[test]
    fn height_layer_is_refused_with_one_line_without_two_mics() {
        let mut a = args(trace());
        a.height = true;
        let mut h = open(&a);
        let app = h.state_mut().app();
        assert!(app.a.error.is_none(), "{:?}", app.a.error);
        let why = app.a.height().expect_err("a one-channel layer");
        assert!(!why.contains('\n'), "not one line: {why}");
        assert!(
            why.contains("two mics") && why.contains("1 channel"),
            "{why}"
        );
        h.get_by_label_contains(&format!("no height layer: {why}"));
        assert!(h.get_by_label("Height").accesskit_node().is_disabled());
        // Two channels, no positions anywhere (no sidecar, no flag, no device).
        let bare = trace().with_file_name("squares-bare.wav");
        std::fs::copy(squares_trace(), &bare).unwrap();
        let (b, o) = setup(&args(bare)).unwrap();
        let never = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let p = aim_view::Backend::process(&*b, &o.settings, &never).unwrap();
        let why = p.height.expect_err("a layer without mic positions");
        assert!(
            !why.contains('\n') && why.contains("each mic's position"),
            "{why}"
        );
    }

    /// `aim view --mic-positions` is `aim process --mic-positions` (the same parser; it reaches the
    /// backend's arguments, over a `--set` one), and `--height` starts with the layer on.
    #[test]
    fn view_takes_mic_positions_as_process_does() {
        use clap::Parser;
        let parse = |extra: &[&str]| {
            let mut argv = vec!["aim", "view", "t.wav"];
            argv.extend_from_slice(extra);
            crate::cli::Cli::try_parse_from(argv).map(|c| match c.cmd {
                crate::cli::Cmd::View(a) => a,
                _ => unreachable!("not the view command"),
            })
        };
        let a = parse(&[
            "--set",
            "--mic-positions 1,1,1;2,2,2",
            "--mic-positions",
            "0, 0, 0; 0, -0.01, 0.14",
            "--height",
        ])
        .unwrap();
        let (b, o) = setup(&a).unwrap();
        assert!(o.display.height);
        let got = b.args(&o.settings).unwrap().mic_positions.unwrap();
        assert_eq!(got.0, vec![[0.0, 0.0, 0.0], [0.0, -0.01, 0.14]]);
        let e = parse(&["--mic-positions", "0,0;1"])
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("--mic-positions must look like"), "{e}");
    }

    /// A 2 x 2 height layer: z NaN / +5 / -5 / NaN cm (row-major, row 0 = near range).
    fn layer() -> aim_view::Height {
        let mut w = aim_dsp::geometry::Window::default_for(0.4);
        w.rows = 2;
        w.cols = 2;
        aim_view::Height {
            map: aim_dsp::height::HeightMap {
                window: w,
                z_m: vec![f32::NAN, 0.05, -0.05, f32::NAN],
                coherence: vec![0.3, 0.9, 0.8, 0.2],
                magnitude: vec![0.0; 4],
                channel_magnitude: [vec![0.0; 4], vec![0.0; 4]],
                confident: 2,
                beyond: 0,
                unambiguous_m: 0.09,
                warnings: Vec::new(),
            },
            span_m: 0.05,
        }
    }

    /// The layer's pixels: confident ones in `--height-png`'s colours, the rest the grey
    /// intensity image; and its read-out: z in cm and the coherence.
    #[test]
    fn height_layer_colours_and_readout() {
        use aim_dsp::image::colormap::{colour, inferno};
        use aim_view::colour::{to_colour_image, Display};
        let b = CliBackend::default();
        let h = layer();
        let im = aim_dsp::image::Image {
            window: h.map.window,
            data: vec![0.2, 0.4, 0.6, 1.0],
        };
        let d = Display {
            height: true,
            ..Display::default()
        };
        let ci = to_colour_image(&im, &d, &b, Some(&h));
        let rgb = |ci: &aim_view::eframe::egui::ColorImage, i: usize| {
            let c = ci.pixels[i];
            [c.r(), c.g(), c.b()]
        };
        // Far row (1) first: (1,0) is -5 cm = -span: the map's bottom; (1,1) has no height: the
        // grey of 1.0.
        assert_eq!(rgb(&ci, 0), inferno(0.0));
        assert_eq!(rgb(&ci, 1), [255, 255, 255]);
        // Near row: (0,0) no height: grey of 0.2; (0,1) +5 cm = +span: the map's top.
        assert_eq!(rgb(&ci, 2), colour(0.2, true));
        assert_eq!(rgb(&ci, 3), inferno(1.0));
        assert_eq!(h.colour(-0.05), Some(inferno(0.0)));
        assert_eq!(h.colour(f64::NAN), None);
        // Without the layer the same image is the plain intensity map.
        let plain = to_colour_image(&im, &Display::default(), &b, None);
        assert_eq!(rgb(&plain, 3), colour(0.4, false));
        use aim_view::widgets::height_readout;
        assert_eq!(height_readout(&h, 1), "  z +5.0 cm  coherence 0.90");
        assert_eq!(height_readout(&h, 2), "  z -5.0 cm  coherence 0.80");
        assert_eq!(height_readout(&h, 0), "  z -  coherence 0.30");
        assert_eq!(height_readout(&h, 9), "");
    }
}
