#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]

pub mod app;
pub mod backend;
pub mod colour;
pub mod headless;
pub mod live;
#[cfg(test)]
mod live_tests;
pub mod plots;
pub mod settings;
pub mod spectrogram;
pub mod widgets;
pub mod worker;

pub use app::{Options, ViewerApp};
pub use backend::{Backend, Height, Processed};
pub use headless::{screenshot, ScreenshotTimings};
pub use live::{LiveEvent, LiveStatus};
pub use settings::Settings;
/// The egui stack the viewer is built on, for the CLI's tests (one version everywhere).
pub use {eframe, egui_kittest};

/// Opens the viewer window and runs until it is closed.
pub fn run_window(backend: std::sync::Arc<dyn Backend>, opts: Options) -> Result<(), String> {
    let native = eframe::NativeOptions {
        viewport: eframe::egui::ViewportBuilder::default()
            .with_inner_size([opts.size[0], opts.size[1]])
            .with_title("aim view"),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "aim view",
        native,
        Box::new(move |cc| Ok(Box::new(ViewerApp::new(&cc.egui_ctx, backend, opts)))),
    )
    .map_err(|e| {
        format!("cannot open the viewer window ({e}); try --screenshot for a headless render")
    })
}
