//! The recording and the motion estimate: the waveform with the chirps sync found marked and the
//! dropouts flagged, the spectrogram, and `autofocus.motion_m` per chirp.
use crate::spectrogram::Spectrogram;
use eframe::egui::{
    self, Align2, Color32, ColorImage, FontId, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2,
};

/// The chirps' emission times from a report: (index, time s, missing?).
pub fn chirp_marks(report: &serde_json::Value) -> Vec<(usize, f64, bool)> {
    let sync = &report["sync"];
    let (Some(start), Some(n)) = (
        sync["start_s"].as_f64(),
        report["acquisition"]["n_chirps"].as_u64(),
    ) else {
        return Vec::new();
    };
    let period = sync["period_s"]
        .as_f64()
        .or_else(|| report["acquisition"]["period_s"].as_f64())
        .unwrap_or(0.1);
    let missing: Vec<u64> = sync["missing"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_u64()).collect())
        .unwrap_or_default();
    (0..n as usize)
        .map(|k| (k, start + k as f64 * period, missing.contains(&(k as u64))))
        .collect()
}

/// The waveform's envelope over `duration_s` with the chirp marks.
pub fn waveform(
    ui: &mut egui::Ui,
    size: Vec2,
    env: &[(f32, f32)],
    duration_s: f64,
    marks: &[(usize, f64, bool)],
) {
    let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
    let painter = ui.painter_at(rect);
    let text_col = ui.visuals().text_color();
    let plot = Rect::from_min_max(
        rect.min + Vec2::new(40.0, 16.0),
        rect.max - Vec2::new(8.0, 20.0),
    );
    painter.rect_stroke(plot, 0.0, Stroke::new(1.0, text_col), StrokeKind::Outside);
    painter.text(
        rect.min + Vec2::new(40.0, 0.0),
        Align2::LEFT_TOP,
        "waveform (chirps sync found: green; dropouts: red)",
        FontId::proportional(12.0),
        text_col,
    );
    let peak = env
        .iter()
        .map(|(a, b)| a.abs().max(b.abs()))
        .fold(0.0f32, f32::max)
        .max(1e-12);
    let n = env.len().max(1) as f32;
    let wave = Color32::from_rgb(90, 140, 220);
    for (i, (lo, hi)) in env.iter().enumerate() {
        let x = plot.left() + (i as f32 + 0.5) / n * plot.width();
        let y = |v: f32| plot.center().y - v / peak * plot.height() / 2.0;
        painter.line_segment(
            [Pos2::new(x, y(*hi)), Pos2::new(x, y(*lo))],
            Stroke::new(1.0, wave),
        );
    }
    if duration_s > 0.0 {
        for &(_, t, missing) in marks {
            let x = plot.left() + (t / duration_s) as f32 * plot.width();
            if x < plot.left() || x > plot.right() {
                continue;
            }
            let (col, len) = if missing {
                (Color32::from_rgb(230, 40, 40), plot.height())
            } else {
                (Color32::from_rgb(40, 180, 60), 8.0)
            };
            painter.line_segment(
                [Pos2::new(x, plot.top()), Pos2::new(x, plot.top() + len)],
                Stroke::new(if missing { 2.0 } else { 1.0 }, col),
            );
        }
        time_axis(&painter, plot, duration_s, text_col);
    }
}

fn time_axis(painter: &egui::Painter, plot: Rect, duration_s: f64, text_col: Color32) {
    let step = crate::widgets::tick_step(duration_s);
    let mut k = 0;
    while k as f64 * step <= duration_s + 1e-9 {
        let t = k as f64 * step;
        let x = plot.left() + (t / duration_s) as f32 * plot.width();
        painter.text(
            Pos2::new(x, plot.bottom() + 2.0),
            Align2::CENTER_TOP,
            format!("{t:.1} s"),
            FontId::proportional(11.0),
            text_col,
        );
        k += 1;
    }
}

/// The spectrogram as an image, high frequencies at the top, 60 dB of range below its peak.
pub fn spectrogram_image(s: &Spectrogram, colour: impl Fn(f64) -> [u8; 3]) -> ColorImage {
    let top = s.db.iter().cloned().fold(f32::MIN, f32::max) as f64;
    let mut px = Vec::with_capacity(s.frames * s.bins);
    for b in (0..s.bins).rev() {
        for f in 0..s.frames {
            let v = s.db[f * s.bins + b] as f64;
            let [r, g, bl] = colour(((v - top + 60.0) / 60.0).clamp(0.0, 1.0));
            px.push(Color32::from_rgb(r, g, bl));
        }
    }
    ColorImage::new([s.frames, s.bins], px)
}

/// Draws the spectrogram texture with its frequency axis (kHz) and the chirp marks.
pub fn spectrogram(
    ui: &mut egui::Ui,
    size: Vec2,
    tex: &egui::TextureHandle,
    s: &Spectrogram,
    duration_s: f64,
    marks: &[(usize, f64, bool)],
) {
    let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
    let painter = ui.painter_at(rect);
    let text_col = ui.visuals().text_color();
    let plot = Rect::from_min_max(
        rect.min + Vec2::new(40.0, 16.0),
        rect.max - Vec2::new(8.0, 20.0),
    );
    painter.text(
        rect.min + Vec2::new(40.0, 0.0),
        Align2::LEFT_TOP,
        "spectrogram (60 dB)",
        FontId::proportional(12.0),
        text_col,
    );
    let covered = (s.frames as f64 * s.dt_s / duration_s.max(1e-9)).min(1.0) as f32;
    let img = Rect::from_min_size(plot.min, Vec2::new(plot.width() * covered, plot.height()));
    painter.image(
        tex.id(),
        img,
        Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
        Color32::WHITE,
    );
    painter.rect_stroke(plot, 0.0, Stroke::new(1.0, text_col), StrokeKind::Outside);
    let f_max = s.bins as f64 * s.df_hz;
    let mut k = 0;
    while (k as f64) * 5000.0 <= f_max {
        let y = plot.bottom() - (k as f64 * 5000.0 / f_max) as f32 * plot.height();
        painter.text(
            Pos2::new(plot.left() - 4.0, y),
            Align2::RIGHT_CENTER,
            format!("{} k", k * 5),
            FontId::proportional(11.0),
            text_col,
        );
        k += 1;
    }
    for &(_, t, missing) in marks {
        if missing {
            let x = plot.left() + (t / duration_s.max(1e-9)) as f32 * plot.width();
            painter.line_segment(
                [Pos2::new(x, plot.top()), Pos2::new(x, plot.bottom())],
                Stroke::new(2.0, Color32::from_rgb(230, 40, 40)),
            );
        }
    }
    time_axis(&painter, plot, duration_s, text_col);
}

/// A per-chirp curve (the motion estimate, in mm) with its range labelled.
pub fn per_chirp(ui: &mut egui::Ui, size: Vec2, title: &str, values_mm: &[f64]) {
    let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
    let painter = ui.painter_at(rect);
    let text_col = ui.visuals().text_color();
    let plot = Rect::from_min_max(
        rect.min + Vec2::new(56.0, 18.0),
        rect.max - Vec2::new(8.0, 22.0),
    );
    painter.text(
        rect.min + Vec2::new(56.0, 0.0),
        Align2::LEFT_TOP,
        title,
        FontId::proportional(12.0),
        text_col,
    );
    painter.rect_stroke(plot, 0.0, Stroke::new(1.0, text_col), StrokeKind::Outside);
    if values_mm.len() < 2 {
        painter.text(
            plot.center(),
            Align2::CENTER_CENTER,
            "no estimate (autofocus off)",
            FontId::proportional(12.0),
            text_col,
        );
        return;
    }
    let lo = values_mm.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = values_mm.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let span = (hi - lo).max(1e-6);
    let n = values_mm.len();
    let pts: Vec<Pos2> = values_mm
        .iter()
        .enumerate()
        .map(|(i, v)| {
            Pos2::new(
                plot.left() + i as f32 / (n - 1) as f32 * plot.width(),
                plot.bottom() - ((v - lo) / span) as f32 * plot.height(),
            )
        })
        .collect();
    painter.add(egui::Shape::line(
        pts,
        Stroke::new(1.5, Color32::from_rgb(230, 140, 30)),
    ));
    for (v, y) in [(hi, plot.top()), (lo, plot.bottom())] {
        painter.text(
            Pos2::new(plot.left() - 4.0, y),
            Align2::RIGHT_CENTER,
            format!("{v:.2} mm"),
            FontId::proportional(11.0),
            text_col,
        );
    }
    for (i, x) in [(0, plot.left()), (n - 1, plot.right())] {
        painter.text(
            Pos2::new(x, plot.bottom() + 2.0),
            Align2::CENTER_TOP,
            format!("chirp {i}"),
            FontId::proportional(11.0),
            text_col,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn marks_follow_sync_and_flag_dropouts() {
        let r = json!({"sync": {"start_s": 0.5, "period_s": 0.1, "missing": [2]},
                       "acquisition": {"n_chirps": 4, "period_s": 0.1}});
        let m = chirp_marks(&r);
        assert_eq!(m.len(), 4);
        assert!((m[3].1 - 0.8).abs() < 1e-12);
        assert!(m[2].2 && !m[1].2);
        assert!(chirp_marks(&json!({})).is_empty());
    }
}
