//! The viewer's window: a stage panel per configuration, the image (or two, to compare), the
//! recording, the motion estimate, the report, export, and the status line.
use crate::backend::Backend;
use crate::colour::{to_colour_image, Display};
use crate::live::{LiveEvent, LiveStatus};
use crate::plots;
use crate::settings::{Autofocus, Cancel, Dechirp, Focus, Former, Settings};
use crate::widgets::{image_panel, ViewState};
use crate::worker::{Output, Worker};
use eframe::egui::{self, Color32, RichText, TextureHandle, TextureOptions, Vec2};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// How the viewer starts.
#[derive(Debug, Clone)]
pub struct Options {
    /// Configuration A (the trace and its switches).
    pub settings: Settings,
    /// Configuration B of a compare, if any.
    pub compare: Option<Settings>,
    /// Window size, points.
    pub size: [f32; 2],
    /// How values are shown.
    pub display: Display,
    /// The live capture to follow (`aim capture --view`).
    pub live: Option<Arc<LiveStatus>>,
    /// Hide run times (they differ run to run), for snapshot tests and documentation pictures.
    pub stable: bool,
}

impl Options {
    /// A's settings alone at the default size.
    pub fn new(settings: Settings) -> Self {
        Options {
            settings,
            compare: None,
            size: [1280.0, 800.0],
            display: Display::default(),
            live: None,
            stable: false,
        }
    }
}

/// Which tab the central area shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tab {
    Image,
    Recording,
    Motion,
    Report,
}

/// One configuration: its switches, its worker, what it shows.
pub struct Side {
    /// What the panel edits.
    pub settings: Settings,
    /// Drafts of the text fields, applied on Enter or when the field loses focus.
    drafts: Drafts,
    /// The settings of the newest submission.
    submitted: Option<Settings>,
    worker: Worker,
    /// The last good result and its textures.
    shown: Option<Shown>,
    /// The newest run's error line (the last good image stays).
    pub error: Option<String>,
    /// When the newest submission was made, and how long the last run took (ms).
    started: Option<Instant>,
    /// Wall time from submission to result of the last run, ms.
    pub last_ms: Option<f64>,
    /// Results received so far.
    pub results: u64,
}

#[derive(Debug, Clone, Default)]
struct Drafts {
    trace: String,
    direct: String,
    response: String,
    looks: String,
    window: String,
    grid: String,
}

impl Drafts {
    fn of(s: &Settings) -> Self {
        Drafts {
            trace: s.trace.display().to_string(),
            direct: s.direct.clone(),
            response: s.response.clone(),
            looks: s.looks.clone(),
            window: s.window.clone(),
            grid: s.grid.clone(),
        }
    }
}

struct Shown {
    out: Arc<Output>,
    settings: Settings,
    image: Option<TextureHandle>,
    image_display: Option<Display>,
    spec: Option<TextureHandle>,
}

impl Side {
    fn new(settings: Settings, backend: Arc<dyn Backend>, ctx: &egui::Context) -> Self {
        let c = ctx.clone();
        Side {
            drafts: Drafts::of(&settings),
            settings,
            submitted: None,
            worker: Worker::new(backend, move || c.request_repaint()),
            shown: None,
            error: None,
            started: None,
            last_ms: None,
            results: 0,
        }
    }

    /// True while a submission has no result yet.
    pub fn busy(&self) -> bool {
        self.started.is_some()
    }

    /// The report of the image on screen.
    pub fn report(&self) -> Option<&serde_json::Value> {
        self.shown.as_ref().map(|s| &s.out.processed.report)
    }

    /// The image on screen.
    pub fn image(&self) -> Option<&aim_dsp::image::Image> {
        self.shown.as_ref().map(|s| &s.out.processed.image)
    }

    /// The height layer of the result on screen, or the line saying why there is none.
    pub fn height(&self) -> Result<&crate::backend::Height, String> {
        match self.height_offered()? {
            Some(h) => Ok(h),
            None => Err("computed when the Height switch is on".into()),
        }
    }

    /// The result on screen's layer: computed (`Some`), offered but not computed (`None`: the
    /// switch was off), or the line saying why the recording has none.
    pub fn height_offered(&self) -> Result<Option<&crate::backend::Height>, String> {
        match &self.shown {
            Some(sh) => sh
                .out
                .processed
                .height
                .as_ref()
                .map(Option::as_ref)
                .map_err(|e| e.clone()),
            None => Err("no result yet".into()),
        }
    }

    /// Submits when the settings changed since the last submission. The Height switch alone
    /// re-runs only when it turns on and the result on screen has no map: turning it off keeps
    /// the image (its map is hidden), turning it back on shows the map already computed.
    fn sync(&mut self) {
        let Some(sub) = &self.submitted else {
            return self.submit();
        };
        if *sub == self.settings {
            return;
        }
        let layer_only = sub.same_image(&self.settings);
        let shown_has_it = !self.busy()
            && self
                .shown
                .as_ref()
                .is_some_and(|sh| sh.settings == self.settings);
        if layer_only && (!self.settings.height || shown_has_it) {
            self.submitted = Some(self.settings.clone());
        } else {
            self.submit();
        }
    }

    fn submit(&mut self) {
        self.worker.submit(self.settings.clone());
        self.submitted = Some(self.settings.clone());
        self.started = Some(Instant::now());
    }

    /// Takes a finished run.
    fn take(&mut self) {
        if let Some(done) = self.worker.poll() {
            self.last_ms = self.started.take().map(|t| t.elapsed().as_secs_f64() * 1e3);
            self.results += 1;
            match done.result {
                Ok(out) => {
                    self.error = None;
                    self.shown = Some(Shown {
                        out,
                        settings: done.settings,
                        image: None,
                        image_display: None,
                        spec: None,
                    });
                }
                Err(e) => self.error = Some(e),
            }
        }
    }
}

/// The whole viewer; the same value drives the window, the headless screenshot and the tests.
pub struct ViewerApp {
    backend: Arc<dyn Backend>,
    /// The backend's defaults of every switch (`aim process`'s, from its own parser).
    pub defaults: Settings,
    /// Configuration A, and B while comparing.
    pub a: Side,
    pub b: Option<Side>,
    /// Which configuration the stage panel edits (false = A).
    edit_b: bool,
    pub display: Display,
    pub view: ViewState,
    pub tab: Tab,
    readout: Option<String>,
    /// The export's file name stem and the last export's line.
    export_to: String,
    export_msg: Option<String>,
    live: Option<Arc<LiveStatus>>,
    live_seen: u64,
    /// Recent frame times (the UI code of a frame), ms.
    frame_ms: VecDeque<f64>,
    /// Hide run times (see [`Options::stable`]).
    stable: bool,
}

/// Frames kept for the frame-time figure.
const FRAME_WINDOW: usize = 120;

impl ViewerApp {
    /// A viewer on `opts`; processing starts at once in the background.
    pub fn new(ctx: &egui::Context, backend: Arc<dyn Backend>, opts: Options) -> Self {
        if let Some(l) = &opts.live {
            let c = ctx.clone();
            l.set_wake(move || c.request_repaint());
        }
        let export_to = opts
            .settings
            .trace
            .with_extension("view")
            .display()
            .to_string();
        let live = opts.live.clone();
        let a = Side::new(opts.settings, backend.clone(), ctx);
        let b = opts.compare.map(|s| Side::new(s, backend.clone(), ctx));
        let mut app = ViewerApp {
            defaults: backend.defaults(),
            backend,
            a,
            b,
            edit_b: false,
            display: opts.display,
            view: ViewState::default(),
            tab: Tab::Image,
            readout: None,
            export_to,
            export_msg: None,
            live,
            live_seen: 0,
            frame_ms: VecDeque::new(),
            stable: opts.stable,
        };
        if app.live.is_none() {
            app.submit_all();
        }
        app
    }

    /// Submits each side whose settings changed; the Height switch is a setting of both sides'
    /// runs (their map is computed only while it is on).
    fn submit_all(&mut self) {
        for side in std::iter::once(&mut self.a).chain(self.b.as_mut()) {
            side.settings.height = self.display.height;
            side.sync();
        }
    }

    /// True while any configuration waits for a result.
    pub fn busy(&self) -> bool {
        self.a.busy() || self.b.as_ref().is_some_and(|b| b.busy())
    }

    /// True once every configuration has shown a result (an image or an error), or the live
    /// capture failed (nothing to image then).
    pub fn complete(&self) -> bool {
        if let Some(LiveEvent::Failed(_)) = self.live.as_ref().map(|l| l.get().0) {
            return true;
        }
        !self.busy()
            && self.a.results > 0
            && self.b.as_ref().is_none_or(|b| b.results > 0)
            && self
                .live
                .as_ref()
                .is_none_or(|l| matches!(l.get().0, LiveEvent::Done(_) | LiveEvent::Failed(_)))
    }

    /// The live capture's failure, if it failed.
    pub fn live_failure(&self) -> Option<String> {
        match self.live.as_ref().map(|l| l.get().0) {
            Some(LiveEvent::Failed(e)) => Some(e),
            _ => None,
        }
    }

    /// Opens another trace or image in A (as the Trace field's Enter does).
    pub fn open(&mut self, path: impl Into<PathBuf>) {
        self.a.settings.trace = path.into();
        self.a.drafts.trace = self.a.settings.trace.display().to_string();
        self.a.sync();
    }

    /// Sets A's response CSV (as the Response field's Enter does).
    pub fn set_response(&mut self, path: &str) {
        self.a.settings.response = path.to_string();
        self.a.drafts.response = path.to_string();
        self.a.sync();
    }

    /// Median and maximum of the recent frame times, ms.
    pub fn frame_times(&self) -> Option<(f64, f64)> {
        if self.frame_ms.is_empty() {
            return None;
        }
        let mut v: Vec<f64> = self.frame_ms.iter().cloned().collect();
        v.sort_by(f64::total_cmp);
        Some((v[v.len() / 2], v[v.len() - 1]))
    }

    /// One frame of the whole UI.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let t = Instant::now();
        self.follow_live();
        self.a.take();
        if let Some(b) = &mut self.b {
            b.take();
        }
        self.top_bar(ui);
        self.status_bar(ui);
        egui::Panel::left("stages")
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.stage_panel(ui));
            });
        egui::CentralPanel::default_margins().show(ui, |ui| match self.tab {
            Tab::Image => self.images(ui),
            Tab::Recording => self.recording(ui),
            Tab::Motion => self.motion(ui),
            Tab::Report => self.report_tab(ui),
        });
        // A live view images once the recording is written (never a failed capture's nothing).
        if self
            .live
            .as_ref()
            .is_none_or(|l| matches!(l.get().0, LiveEvent::Done(_)))
        {
            self.submit_all();
        }
        if self.busy() {
            // Keep the spinner turning; the worker also wakes the UI when it finishes.
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(100));
        }
        self.frame_ms.push_back(t.elapsed().as_secs_f64() * 1e3);
        if self.frame_ms.len() > FRAME_WINDOW {
            self.frame_ms.pop_front();
        }
    }

    fn follow_live(&mut self) {
        let Some(l) = &self.live else { return };
        let (ev, n) = l.get();
        if n != self.live_seen {
            self.live_seen = n;
            if let LiveEvent::Done(p) = ev {
                self.open(p);
            }
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        egui::Panel::top("top").show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                let l = ui.label("Trace");
                let r = ui
                    .add(egui::TextEdit::singleline(&mut self.a.drafts.trace).desired_width(260.0));
                let r = r.labelled_by(l.id);
                if r.lost_focus()
                    && self.a.drafts.trace.trim()
                        != self.a.settings.trace.to_str().unwrap_or_default()
                {
                    let p = self.a.drafts.trace.trim().to_string();
                    self.open(p);
                }
                ui.separator();
                for (t, name) in [
                    (Tab::Image, "Image"),
                    (Tab::Recording, "Recording"),
                    (Tab::Motion, "Motion"),
                    (Tab::Report, "Report"),
                ] {
                    ui.selectable_value(&mut self.tab, t, name);
                }
                ui.separator();
                ui.checkbox(&mut self.display.db, "dB");
                // The height layer: offered when a shown result has one, else the reason.
                let why = self
                    .sides()
                    .iter()
                    .map(|(s, _)| s.height_offered().map(|_| ()))
                    .find(|r| r.is_ok())
                    .unwrap_or_else(|| self.a.height_offered().map(|_| ()));
                let r = ui.add_enabled(
                    why.is_ok(),
                    egui::Checkbox::new(&mut self.display.height, "Height"),
                );
                if let Err(e) = why {
                    r.on_disabled_hover_text(e);
                }
                ui.add_enabled(
                    self.display.db,
                    egui::Slider::new(&mut self.display.floor_db, -80.0..=-6.0).text("floor dB"),
                );
                egui::ComboBox::from_label("Colour map")
                    .selected_text(if self.display.gray { "gray" } else { "inferno" })
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut self.display.gray, false, "inferno");
                        ui.selectable_value(&mut self.display.gray, true, "gray");
                    });
                ui.separator();
                let mut cmp = self.b.is_some();
                if ui.checkbox(&mut cmp, "Compare").changed() {
                    if cmp {
                        let mut s = self.a.settings.clone();
                        s.autofocus = flip_autofocus(s.autofocus, &self.defaults);
                        self.b = Some(Side::new(s, self.backend.clone(), ui.ctx()));
                    } else {
                        self.b = None;
                        self.edit_b = false;
                    }
                }
                ui.separator();
                let l = ui.label("Export to");
                ui.add(egui::TextEdit::singleline(&mut self.export_to).desired_width(180.0))
                    .labelled_by(l.id);
                if ui.button("Export PNG").clicked() {
                    self.export_msg = Some(self.export_png());
                }
                if ui.button("Export report").clicked() {
                    self.export_msg = Some(self.export_report());
                }
            });
        });
    }

    /// Writes the shown image(s) as `aim process --png` would: STEM.png (and STEM-b.png).
    pub fn export_png(&self) -> String {
        let mut wrote = Vec::new();
        for (side, suffix) in self.sides() {
            let Some(im) = side.image() else {
                return "error: no image to export yet".into();
            };
            let p = PathBuf::from(format!("{}{suffix}.png", self.export_to));
            let tmp = PathBuf::from(format!("{}{suffix}.tmp-aim-view.png", self.export_to));
            if let Err(e) = self.backend.write_png(&tmp, im, self.display.gray) {
                return format!("error: {e}");
            }
            if let Err(e) = std::fs::rename(&tmp, &p) {
                return format!("error: {}: {e}", p.display());
            }
            wrote.push(p.display().to_string());
        }
        format!("wrote {}", wrote.join(", "))
    }

    /// Writes the shown report(s) as `aim process --report` would: STEM.report.json.
    pub fn export_report(&self) -> String {
        let mut wrote = Vec::new();
        for (side, suffix) in self.sides() {
            let Some(r) = side.report() else {
                return "error: no report to export yet".into();
            };
            let p = PathBuf::from(format!("{}{suffix}.report.json", self.export_to));
            let text = serde_json::to_string_pretty(r).unwrap_or_default();
            if let Err(e) = write_atomic(&p, text.as_bytes()) {
                return format!("error: {}: {e}", p.display());
            }
            wrote.push(p.display().to_string());
        }
        format!("wrote {}", wrote.join(", "))
    }

    fn sides(&self) -> Vec<(&Side, &'static str)> {
        let mut v = vec![(&self.a, "")];
        if let Some(b) = &self.b {
            v.push((b, "-b"));
        }
        v
    }

    /// The one-line status: errors first, then processing, then the last run's time.
    pub fn status_line(&self) -> String {
        let mut parts = Vec::new();
        if let Some(l) = &self.live {
            if !matches!(l.get().0, LiveEvent::Done(_)) {
                parts.push(l.line());
            }
        }
        for (side, name) in [(Some(&self.a), "A"), (self.b.as_ref(), "B")] {
            let Some(s) = side else { continue };
            let tag = if self.b.is_some() {
                format!("{name}: ")
            } else {
                String::new()
            };
            if let Some(e) = &s.error {
                parts.push(format!("{tag}error: {e}"));
            } else if s.busy() {
                match self.backend.phase() {
                    Some(p) => parts.push(format!("{tag}{p}...")),
                    None => parts.push(format!("{tag}processing...")),
                }
            } else if let Some(ms) = s.last_ms {
                if self.stable {
                    parts.push(format!("{tag}imaged"));
                } else {
                    parts.push(format!("{tag}imaged in {ms:.0} ms"));
                }
            }
        }
        parts.join("  |  ")
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.horizontal(|ui| {
                if self.busy() {
                    ui.spinner();
                }
                let line = self.status_line();
                let err = line.contains("error:");
                ui.label(if err {
                    RichText::new(line).color(Color32::from_rgb(230, 60, 60))
                } else {
                    RichText::new(line)
                });
                if let Some(l) = &self.live {
                    if !matches!(l.get().0, LiveEvent::Done(_) | LiveEvent::Failed(_)) {
                        ui.add(egui::ProgressBar::new(l.fraction()).desired_width(200.0));
                    }
                }
                if let Some(m) = &self.export_msg {
                    ui.separator();
                    ui.label(m);
                }
                ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                    if let Some(r) = &self.readout {
                        ui.monospace(r);
                    }
                });
            });
        });
    }

    fn stage_panel(&mut self, ui: &mut egui::Ui) {
        if self.b.is_some() {
            ui.horizontal(|ui| {
                ui.label("Edit");
                ui.selectable_value(&mut self.edit_b, false, "A");
                ui.selectable_value(&mut self.edit_b, true, "B");
            });
        }
        let side = match (&mut self.b, self.edit_b) {
            (Some(b), true) => b,
            _ => &mut self.a,
        };
        if side.settings.is_image() {
            ui.label("An image file: shown as it is, no stages to switch.");
            return;
        }
        stages(ui, side, &self.defaults, self.stable);
    }

    fn ensure_textures(&mut self, ctx: &egui::Context) {
        let d = self.display;
        let backend = self.backend.clone();
        for side in std::iter::once(&mut self.a).chain(self.b.as_mut()) {
            if let Some(sh) = &mut side.shown {
                if sh.image.is_none() || sh.image_display != Some(d) {
                    let h = sh.out.processed.computed_height().filter(|_| d.height);
                    let ci = to_colour_image(&sh.out.processed.image, &d, backend.as_ref(), h);
                    match &mut sh.image {
                        Some(t) => t.set(ci, TextureOptions::NEAREST),
                        None => {
                            sh.image = Some(ctx.load_texture("image", ci, TextureOptions::NEAREST))
                        }
                    }
                    sh.image_display = Some(d);
                }
                if sh.spec.is_none() {
                    if let Some(s) = &sh.out.spectrogram {
                        let ci = plots::spectrogram_image(s, |v| backend.colour(v, false));
                        sh.spec = Some(ctx.load_texture("spectrogram", ci, TextureOptions::LINEAR));
                    }
                }
            }
        }
    }

    fn images(&mut self, ui: &mut egui::Ui) {
        self.ensure_textures(ui.ctx());
        let n = if self.b.is_some() { 2.0 } else { 1.0 };
        let avail = ui.available_size();
        let size = Vec2::new((avail.x / n - 4.0).max(50.0), avail.y.max(50.0));
        let mut readout = None;
        let backend = self.backend.clone();
        ui.horizontal(|ui| {
            for (side, name) in [(Some(&self.a), "A"), (self.b.as_ref(), "B")] {
                let Some(side) = side else { continue };
                match &side.shown {
                    Some(sh) => {
                        let title = title_of(
                            &sh.settings,
                            &self.defaults,
                            &sh.out.processed.report,
                            name,
                            n > 1.0,
                        );
                        let truth = sh.out.processed.truth_mask.as_ref();
                        let tex = sh.image.as_ref().expect("texture made above");
                        let o = image_panel(
                            ui,
                            size,
                            &title,
                            tex,
                            &sh.out.processed.image,
                            &self.display,
                            &mut self.view,
                            truth,
                            backend.as_ref(),
                            sh.out
                                .processed
                                .computed_height()
                                .filter(|_| self.display.height),
                        );
                        readout = readout.take().or(o.readout);
                    }
                    None => {
                        ui.allocate_ui(size, |ui| {
                            ui.centered_and_justified(|ui| {
                                if let Some(e) = &side.error {
                                    ui.colored_label(
                                        Color32::from_rgb(230, 60, 60),
                                        format!("error: {e}"),
                                    );
                                } else if let Some(l) = &self.live {
                                    ui.label(l.line());
                                } else {
                                    ui.spinner();
                                }
                            });
                        });
                    }
                }
            }
        });
        self.readout = readout;
    }

    fn recording(&mut self, ui: &mut egui::Ui) {
        self.ensure_textures(ui.ctx());
        let Some(sh) = &self.a.shown else {
            ui.label("no recording yet");
            return;
        };
        let p = &sh.out.processed;
        if p.samples.is_empty() {
            ui.label("an image file has no recording");
            return;
        }
        let dur = p.samples.len() as f64 / p.sample_rate.max(1.0);
        let marks = plots::chirp_marks(&p.report);
        let missing: Vec<String> = marks
            .iter()
            .filter(|m| m.2)
            .map(|m| m.0.to_string())
            .collect();
        ui.label(format!(
            "{:.2} s at {:.0} Hz; sync: {} of {} chirps found{}",
            dur,
            p.sample_rate,
            p.report["sync"]["chirps_found"]
                .as_u64()
                .map_or("-".into(), |v| v.to_string()),
            marks.len(),
            if missing.is_empty() {
                String::new()
            } else {
                format!("; dropouts at chirps {}", missing.join(", "))
            }
        ));
        let w = ui.available_width();
        let h = (ui.available_height() - 10.0) / 2.0;
        plots::waveform(ui, Vec2::new(w, h.max(60.0)), &sh.out.envelope, dur, &marks);
        if let (Some(s), Some(t)) = (&sh.out.spectrogram, &sh.spec) {
            plots::spectrogram(ui, Vec2::new(w, h.max(60.0)), t, s, dur, &marks);
        }
    }

    fn motion(&mut self, ui: &mut egui::Ui) {
        for (side, name) in self.sides() {
            let Some(r) = side.report() else { continue };
            let mm: Vec<f64> = r["autofocus"]["motion_m"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|v| v.as_f64())
                        .map(|v| v * 1e3)
                        .collect()
                })
                .unwrap_or_default();
            let title = format!(
                "{}autofocus motion estimate per chirp (autofocus.motion_m)",
                if self.b.is_some() {
                    if name.is_empty() {
                        "A: "
                    } else {
                        "B: "
                    }
                } else {
                    ""
                }
            );
            let h = if self.b.is_some() { 0.45 } else { 0.7 } * ui.available_height().max(120.0);
            plots::per_chirp(ui, Vec2::new(ui.available_width(), h), &title, &mm);
        }
        ui.separator();
        ui.label(RichText::new("Warnings").strong());
        for (side, _) in self.sides() {
            if let Some(r) = side.report() {
                for w in r["warnings"].as_array().into_iter().flatten() {
                    ui.label(format!("warning: {}", w.as_str().unwrap_or_default()));
                }
            }
        }
    }

    fn report_tab(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::both().show(ui, |ui| {
            for (side, name) in self.sides() {
                ui.label(
                    RichText::new(format!(
                        "report {}",
                        if name.is_empty() { "A" } else { "B" }
                    ))
                    .strong(),
                );
                ui.monospace(side.settings.command_line(&self.defaults));
                match side.report() {
                    Some(r) => {
                        ui.monospace(serde_json::to_string_pretty(r).unwrap_or_default());
                    }
                    None => {
                        ui.label("no report yet");
                    }
                }
            }
        });
    }
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        ViewerApp::ui(self, ui);
    }
}

/// The panel title: the switches that differ from the defaults, and the similarity to the truth.
fn title_of(
    s: &Settings,
    defaults: &Settings,
    report: &serde_json::Value,
    name: &str,
    compare: bool,
) -> String {
    let cmd = s.command_line(defaults);
    let flags = cmd.split_once(".wav").map_or("", |(_, f)| f).trim();
    let mut t = if compare {
        format!(
            "{name}: {}",
            if flags.is_empty() { "defaults" } else { flags }
        )
    } else {
        s.trace
            .file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    if let Some(sim) = report["truth"]["similarity"].as_f64() {
        t += &format!("  similarity {sim:.3}");
    }
    t
}

/// The stage panel of one configuration: every switch of `aim process`, each stage's time and
/// figures from the report under it.
fn stages(ui: &mut egui::Ui, side: &mut Side, defaults: &Settings, stable: bool) {
    let report = side.shown.as_ref().map(|s| s.out.processed.report.clone());
    let r = report.as_ref();
    let time = |key: &str| -> String {
        r.filter(|_| !stable)
            .and_then(|r| r["timings_ms"][key].as_f64())
            .map_or(String::new(), |v| format!("{v:.1} ms"))
    };
    let s = &mut side.settings;
    let d = &mut side.drafts;

    ui.heading("Stages");
    stage_head(ui, "1 Sync", &time("sync"));
    if let Some(r) = r {
        let sy = &r["sync"];
        ui.label(format!(
            "start {:.4} s ({}), peak ratio {}, {} found, missing {}",
            sy["start_s"].as_f64().unwrap_or(f64::NAN),
            sy["source"].as_str().unwrap_or("-"),
            num(&sy["peak_ratio"], 1),
            sy["chirps_found"]
                .as_u64()
                .map_or("-".into(), |v| v.to_string()),
            sy["missing"].as_array().map_or(0, |a| a.len()),
        ));
    }

    ui.separator();
    stage_head(ui, "2 Interference cancellation", &time("cancel"));
    let mut on = s.cancel != Cancel::Off;
    if ui.checkbox(&mut on, "Cancel interference").changed() {
        s.cancel = if on {
            Settings::on_or(defaults.cancel, Cancel::Off, Cancel::S1s2)
        } else {
            Cancel::Off
        };
    }
    ui.add_enabled_ui(on, |ui| {
        egui::ComboBox::from_label("Cancel method")
            .selected_text(format!("{:?}", s.cancel).to_lowercase())
            .show_ui(ui, |ui| {
                for m in [Cancel::Sub, Cancel::Ce, Cancel::S1, Cancel::S1s2] {
                    ui.selectable_value(&mut s.cancel, m, format!("{m:?}").to_lowercase());
                }
            });
        text_field(ui, "Direct path WAV", &mut d.direct, &mut s.direct);
    });
    if let Some(c) = r.map(|r| &r["cancel"]).filter(|c| !c.is_null()) {
        ui.label(format!(
            "{}: cancellation {} dB, clock offset {} ppm",
            c["method"].as_str().unwrap_or("-"),
            num(&c["cancellation_db"], 1),
            num(&c["clock_offset_ppm"], 2)
        ));
    }

    ui.separator();
    stage_head(ui, "3 Dechirp", &time("dechirp"));
    egui::ComboBox::from_label("Dechirp mode")
        .selected_text(format!("{:?}", s.dechirp).to_lowercase())
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut s.dechirp, Dechirp::Exact, "exact");
            ui.selectable_value(&mut s.dechirp, Dechirp::Paper, "paper");
        });
    ui.add_enabled(
        s.dechirp == Dechirp::Paper,
        egui::Checkbox::new(
            &mut s.quantisation_compensation,
            "Quantisation compensation",
        ),
    );
    if let Some(r) = r {
        ui.label(format!("low-pass {} Hz", num(&r["dechirp"]["lpf_hz"], 0)));
    }

    ui.separator();
    stage_head(ui, "4 Autofocus", &time("autofocus"));
    let mut af = s.autofocus != Autofocus::Off;
    if ui.checkbox(&mut af, "Autofocus").changed() {
        s.autofocus = if af {
            Settings::on_or(defaults.autofocus, Autofocus::Off, Autofocus::Mpga)
        } else {
            Autofocus::Off
        };
    }
    ui.add_enabled_ui(af, |ui| {
        egui::ComboBox::from_label("Autofocus method")
            .selected_text(format!("{:?}", s.autofocus).to_lowercase())
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut s.autofocus, Autofocus::Pga, "pga");
                ui.selectable_value(&mut s.autofocus, Autofocus::Mpga, "mpga");
            });
        ui.add(egui::Slider::new(&mut s.strips, 0..=4).text("Strips"));
    });
    if let Some(a) = r.map(|r| &r["autofocus"]).filter(|a| !a.is_null()) {
        let m: Vec<f64> = a["motion_m"]
            .as_array()
            .map(|v| v.iter().filter_map(|x| x.as_f64()).collect())
            .unwrap_or_default();
        let rms = (m.iter().map(|v| v * v).sum::<f64>() / m.len().max(1) as f64).sqrt();
        ui.label(format!(
            "{}: {} iterations, motion rms {:.2} mm",
            a["method"].as_str().unwrap_or("-"),
            a["iterations"].as_u64().unwrap_or(0),
            rms * 1e3
        ));
    }

    ui.separator();
    stage_head(ui, "5 Image formation", &time("image"));
    egui::ComboBox::from_label("Former")
        .selected_text(match s.former {
            Former::Auto => "auto",
            Former::Rma => "rma",
            Former::Bp => "bp",
        })
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut s.former, Former::Auto, "auto");
            ui.selectable_value(&mut s.former, Former::Rma, "rma");
            ui.selectable_value(&mut s.former, Former::Bp, "bp");
        });
    text_field(ui, "Looks", &mut d.looks, &mut s.looks);
    text_field(ui, "Window x0,x1,y0,y1 (m)", &mut d.window, &mut s.window);
    text_field(ui, "Grid COLSxROWS", &mut d.grid, &mut s.grid);
    if let Some(r) = r {
        let im = &r["image"];
        ui.label(format!(
            "{} x {} px, {} looks",
            im["cols"], im["rows"], im["looks"]["total"]
        ));
    }

    ui.separator();
    stage_head(ui, "6 Focus", &time("focus"));
    let mut fo = s.focus != Focus::Off;
    if ui.checkbox(&mut fo, "Focus and denoise").changed() {
        s.focus = if fo {
            Settings::on_or(defaults.focus, Focus::Off, Focus::Auto)
        } else {
            Focus::Off
        };
    }
    ui.add_enabled_ui(fo, |ui| {
        egui::ComboBox::from_label("Focus method")
            .selected_text(format!("{:?}", s.focus).to_lowercase())
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut s.focus, Focus::Auto, "auto");
                ui.selectable_value(&mut s.focus, Focus::Equalise, "equalise");
                ui.selectable_value(&mut s.focus, Focus::Clean, "clean");
                ui.selectable_value(&mut s.focus, Focus::Lasso, "lasso");
            });
        text_field(ui, "Response CSV", &mut d.response, &mut s.response);
    });
    if let Some(f) = r.map(|r| &r["focus"]) {
        if f["applied"].as_bool() == Some(true) {
            ui.label(format!(
                "{}: {} iterations, energy kept {}",
                f["mode"].as_str().unwrap_or("-"),
                f["iterations"],
                num(&f["energy_kept"], 3)
            ));
        }
    }

    ui.separator();
    stage_head(ui, "7 Height (two mics)", &time("height"));
    match side.shown.as_ref().map(|s| &s.out.processed.height) {
        Some(Ok(Some(h))) => {
            let hr = &report
                .as_ref()
                .map_or(serde_json::Value::Null, |r| r["height"].clone());
            let cm = |k: &str| {
                hr[k]
                    .as_f64()
                    .map_or("-".into(), |z| format!("{:+.1}", z * 100.0))
            };
            ui.label(format!(
                "{} px with a height, z {} to {} cm, unambiguous +-{:.1} cm",
                h.map.confident,
                cm("z_min_m"),
                cm("z_max_m"),
                h.map.unambiguous_m * 100.0
            ));
        }
        Some(Ok(None)) => {
            ui.weak("two mics: switch Height on to compute the layer");
        }
        Some(Err(e)) => {
            ui.weak(format!("no height layer: {e}"));
        }
        None => {}
    }

    ui.separator();
    if let Some(r) = r.filter(|_| !stable) {
        ui.label(format!("total {} ms", num(&r["timings_ms"]["total"], 0)));
        for (k, v) in r["timings_ms"].as_object().into_iter().flatten() {
            ui.label(format!("  {k}: {} ms", num(v, 1)));
        }
    }
    ui.small(side.settings.command_line(defaults));
}

/// Autofocus flipped: off when on, else the default method (compare's B, the `--timings` toggle).
pub fn flip_autofocus(a: Autofocus, defaults: &Settings) -> Autofocus {
    match a {
        Autofocus::Off => Settings::on_or(defaults.autofocus, Autofocus::Off, Autofocus::Mpga),
        _ => Autofocus::Off,
    }
}

fn stage_head(ui: &mut egui::Ui, name: &str, time: &str) {
    ui.horizontal(|ui| {
        ui.label(RichText::new(name).strong());
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            ui.weak(time);
        });
    });
}

/// A labelled text field whose value applies on Enter or when it loses focus.
fn text_field(ui: &mut egui::Ui, label: &str, draft: &mut String, value: &mut String) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        let r = ui
            .add(egui::TextEdit::singleline(draft).desired_width(150.0))
            .labelled_by(l.id);
        if r.lost_focus() && draft != value {
            *value = draft.trim().to_string();
        }
    });
}

fn num(v: &serde_json::Value, digits: usize) -> String {
    v.as_f64().map_or("-".into(), |x| format!("{x:.digits$}"))
}

/// Writes to a temporary name beside `path`, then renames (never a half-written file).
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp-aim-view");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}
