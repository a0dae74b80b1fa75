//! The image panel: the picture on centimetre axes with a colour bar (the height legend in cm
//! under the height layer), zoom (scroll) and pan (drag), a cursor read-out, and a simulated
//! trace's truth outline.
use crate::backend::{Backend, Height};
use crate::colour::{db, Display};
use aim_dsp::geometry::Window;
use aim_dsp::image::Image;
use eframe::egui::{
    self, Align2, Color32, FontId, Pos2, Rect, Sense, Stroke, StrokeKind, TextureHandle, Vec2,
};

/// Zoom and pan, shared by the two sides of a compare so both show the same region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewState {
    /// 1 = the whole window; larger = closer.
    pub zoom: f64,
    /// Centre of the shown region as a fraction of the window (0..1 in x, 0..1 in y).
    pub centre: [f64; 2],
}

impl Default for ViewState {
    fn default() -> Self {
        ViewState {
            zoom: 1.0,
            centre: [0.5, 0.5],
        }
    }
}

/// Margins around the picture, points: axis labels left and below, the colour bar right.
const LEFT: f32 = 46.0;
const BOTTOM: f32 = 34.0;
const RIGHT: f32 = 64.0;
const TOP: f32 = 18.0;
/// Zoom limits.
const MAX_ZOOM: f64 = 32.0;

/// The image's extent in m: pixel edges, [x left, x right, y near, y far].
fn extent(w: &Window) -> [f64; 4] {
    [
        w.x_m[0] - 0.5 * w.dx(),
        w.x_m[1] + 0.5 * w.dx(),
        w.y_m[0] - 0.5 * w.dy(),
        w.y_m[1] + 0.5 * w.dy(),
    ]
}

/// A tick step in m that gives about 4 to 10 ticks over `span` m (1, 2, 5 x 10^k cm).
pub fn tick_step(span: f64) -> f64 {
    let raw = span / 6.0;
    let p = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= raw {
            return m * p;
        }
    }
    10.0 * p
}

/// What the panel reports back to the app.
#[derive(Debug, Default, Clone)]
pub struct PanelOut {
    /// "x 1.2 cm  y 40.3 cm  -12.1 dB" under the cursor.
    pub readout: Option<String>,
    /// The region changed (zoom or pan).
    pub moved: bool,
}

/// Draws one image panel of `size` with a title; zoom and pan update `view`. `height`: the height
/// layer is shown (its legend and read-out).
#[allow(clippy::too_many_arguments)]
pub fn image_panel(
    ui: &mut egui::Ui,
    size: Vec2,
    title: &str,
    tex: &TextureHandle,
    im: &Image,
    d: &Display,
    view: &mut ViewState,
    truth: Option<&(Window, Vec<f32>)>,
    backend: &dyn Backend,
    height: Option<&Height>,
) -> PanelOut {
    let (outer, resp) = ui.allocate_exact_size(size, Sense::click_and_drag());
    let mut out = PanelOut::default();
    let w = im.window;
    let e = extent(&w);
    let (full_w, full_h) = (e[1] - e[0], e[3] - e[2]);
    // Fit the picture to the space with square pixels in metres.
    let avail = Vec2::new(
        (outer.width() - LEFT - RIGHT).max(10.0),
        (outer.height() - TOP - BOTTOM).max(10.0),
    );
    let scale = (avail.x as f64 / full_w).min(avail.y as f64 / full_h);
    let pic_size = Vec2::new((full_w * scale) as f32, (full_h * scale) as f32);
    let pic = Rect::from_min_size(
        Pos2::new(
            outer.left() + LEFT + (avail.x - pic_size.x) / 2.0,
            outer.top() + TOP + (avail.y - pic_size.y) / 2.0,
        ),
        pic_size,
    );
    // Zoom about the cursor with the wheel or a pinch; pan with a drag; double-click resets.
    if resp.hovered() {
        let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        let factor = (scroll as f64 * 0.003).exp() * pinch as f64;
        if (factor - 1.0).abs() > 1e-6 {
            let new_zoom = (view.zoom * factor).clamp(1.0, MAX_ZOOM);
            if let Some(p) = resp.hover_pos() {
                // Keep the point under the cursor in place.
                let fx = ((p.x - pic.center().x) / pic.width()) as f64;
                let fy = ((p.y - pic.center().y) / pic.height()) as f64;
                view.centre[0] += fx * (1.0 / view.zoom - 1.0 / new_zoom);
                view.centre[1] -= fy * (1.0 / view.zoom - 1.0 / new_zoom);
            }
            view.zoom = new_zoom;
            out.moved = true;
        }
    }
    if resp.dragged() {
        let dlt = resp.drag_delta();
        view.centre[0] -= (dlt.x / pic.width()) as f64 / view.zoom;
        view.centre[1] += (dlt.y / pic.height()) as f64 / view.zoom;
        out.moved = true;
    }
    if resp.double_clicked() {
        *view = ViewState::default();
        out.moved = true;
    }
    let half = 0.5 / view.zoom;
    view.centre[0] = view.centre[0].clamp(half, 1.0 - half);
    view.centre[1] = view.centre[1].clamp(half, 1.0 - half);
    // The shown region in m.
    let vx = [
        e[0] + (view.centre[0] - half) * full_w,
        e[0] + (view.centre[0] + half) * full_w,
    ];
    let vy = [
        e[2] + (view.centre[1] - half) * full_h,
        e[2] + (view.centre[1] + half) * full_h,
    ];
    let to_screen = |x: f64, y: f64| {
        Pos2::new(
            pic.left() + ((x - vx[0]) / (vx[1] - vx[0])) as f32 * pic.width(),
            pic.bottom() - ((y - vy[0]) / (vy[1] - vy[0])) as f32 * pic.height(),
        )
    };
    let painter = ui.painter_at(outer);
    let text_col = ui.visuals().text_color();
    let font = FontId::proportional(12.0);
    painter.text(
        Pos2::new(pic.center().x, outer.top() + 2.0),
        Align2::CENTER_TOP,
        title,
        FontId::proportional(13.0),
        text_col,
    );
    // The picture: uv of the shown region (texture row 0 = far range).
    let uv = Rect::from_min_max(
        Pos2::new(
            (vx[0] - e[0]) as f32 / full_w as f32,
            (e[3] - vy[1]) as f32 / full_h as f32,
        ),
        Pos2::new(
            (vx[1] - e[0]) as f32 / full_w as f32,
            (e[3] - vy[0]) as f32 / full_h as f32,
        ),
    );
    painter.image(tex.id(), pic, uv, Color32::WHITE);
    painter.rect_stroke(pic, 0.0, Stroke::new(1.0, text_col), StrokeKind::Outside);
    // Ticks and labels in cm.
    let step_x = tick_step(vx[1] - vx[0]);
    let mut k = (vx[0] / step_x).ceil() as i64;
    while (k as f64) * step_x <= vx[1] + 1e-12 {
        let x = k as f64 * step_x;
        let p = to_screen(x, vy[0]);
        painter.line_segment([p, p + Vec2::new(0.0, 5.0)], Stroke::new(1.0, text_col));
        painter.text(
            p + Vec2::new(0.0, 6.0),
            Align2::CENTER_TOP,
            fmt_cm(x),
            font.clone(),
            text_col,
        );
        k += 1;
    }
    let step_y = tick_step(vy[1] - vy[0]);
    let mut k = (vy[0] / step_y).ceil() as i64;
    while (k as f64) * step_y <= vy[1] + 1e-12 {
        let y = k as f64 * step_y;
        let p = to_screen(vx[0], y);
        painter.line_segment([p, p - Vec2::new(5.0, 0.0)], Stroke::new(1.0, text_col));
        painter.text(
            p - Vec2::new(7.0, 0.0),
            Align2::RIGHT_CENTER,
            fmt_cm(y),
            font.clone(),
            text_col,
        );
        k += 1;
    }
    painter.text(
        Pos2::new(pic.center().x, pic.bottom() + 20.0),
        Align2::CENTER_TOP,
        "x (cm)",
        font.clone(),
        text_col,
    );
    painter.text(
        Pos2::new(outer.left() + 2.0, pic.top() - 14.0),
        Align2::LEFT_TOP,
        "y (cm)",
        font.clone(),
        text_col,
    );
    // Truth outline: the edges between mask pixels inside and outside the object.
    if let Some((mw, mask)) = truth {
        let clip = painter.with_clip_rect(pic);
        let me = extent(mw);
        let stroke = Stroke::new(1.5, Color32::from_rgb(80, 220, 255));
        let inside = |r: usize, c: usize| mask[r * mw.cols + c] > 0.5;
        let ex = |c: usize| me[0] + c as f64 * mw.dx();
        let ey = |r: usize| me[2] + r as f64 * mw.dy();
        for r in 0..mw.rows {
            for c in 0..mw.cols {
                if c + 1 < mw.cols && inside(r, c) != inside(r, c + 1) {
                    clip.line_segment(
                        [to_screen(ex(c + 1), ey(r)), to_screen(ex(c + 1), ey(r + 1))],
                        stroke,
                    );
                }
                if r + 1 < mw.rows && inside(r, c) != inside(r + 1, c) {
                    clip.line_segment(
                        [to_screen(ex(c), ey(r + 1)), to_screen(ex(c + 1), ey(r + 1))],
                        stroke,
                    );
                }
            }
        }
    }
    match height {
        Some(h) => height_legend(&painter, pic, h, text_col),
        None => colour_bar(&painter, pic, d, backend, text_col),
    }
    // The cursor read-out.
    if let Some(p) = resp.hover_pos().filter(|p| pic.contains(*p)) {
        let x = vx[0] + ((p.x - pic.left()) / pic.width()) as f64 * (vx[1] - vx[0]);
        let y = vy[0] + ((pic.bottom() - p.y) / pic.height()) as f64 * (vy[1] - vy[0]);
        let c = ((x - w.x_m[0]) / w.dx()).round();
        let r = ((y - w.y_m[0]) / w.dy()).round();
        if c >= 0.0 && r >= 0.0 && (c as usize) < w.cols && (r as usize) < w.rows {
            let v = im.at(r as usize, c as usize);
            let mut line = format!(
                "x {:.1} cm  y {:.1} cm  {:.1} dB ({:.3})",
                x * 100.0,
                y * 100.0,
                db(v),
                v
            );
            if let Some(h) = height {
                line += &height_readout(h, r as usize * w.cols + c as usize);
            }
            out.readout = Some(line);
        }
    }
    out
}

fn fmt_cm(m: f64) -> String {
    let cm = m * 100.0;
    if (cm - cm.round()).abs() < 1e-6 {
        format!("{}", cm.round() as i64)
    } else {
        format!("{cm:.1}")
    }
}

/// A vertical bar right of the picture painted in 64 strips, strip t in [0, 1] (bottom to top)
/// coloured `colour(t)` at its middle, outlined: the image's and the height layer's legends.
fn paint_bar(
    painter: &egui::Painter,
    pic: Rect,
    text_col: Color32,
    colour: impl Fn(f64) -> [u8; 3],
) -> Rect {
    let bar = Rect::from_min_max(
        Pos2::new(pic.right() + 10.0, pic.top()),
        Pos2::new(pic.right() + 22.0, pic.bottom()),
    );
    const STRIPS: usize = 64;
    for i in 0..STRIPS {
        let t0 = i as f32 / STRIPS as f32;
        let t1 = (i + 1) as f32 / STRIPS as f32;
        let [r, g, b] = colour(f64::from(t0 + t1) / 2.0);
        painter.rect_filled(
            Rect::from_min_max(
                Pos2::new(bar.left(), bar.bottom() - t1 * bar.height()),
                Pos2::new(bar.right(), bar.bottom() - t0 * bar.height() + 0.5),
            ),
            0.0,
            Color32::from_rgb(r, g, b),
        );
    }
    painter.rect_stroke(bar, 0.0, Stroke::new(1.0, text_col), StrokeKind::Outside);
    bar
}

/// The colour bar right of the picture with its scale (dB or linear).
fn colour_bar(
    painter: &egui::Painter,
    pic: Rect,
    d: &Display,
    backend: &dyn Backend,
    text_col: Color32,
) {
    let bar = paint_bar(painter, pic, text_col, |t| backend.colour(t, d.gray));
    for t in [0.0, 0.5, 1.0] {
        let v = d.value_at(t);
        let label = if d.db {
            format!("{v:.0} dB")
        } else {
            format!("{v:.1}")
        };
        painter.text(
            Pos2::new(bar.right() + 4.0, bar.bottom() - t as f32 * bar.height()),
            Align2::LEFT_CENTER,
            label,
            FontId::proportional(11.0),
            text_col,
        );
    }
}

/// The height layer's part of the read-out at pixel `i`: z (cm, "-" where not confident) and
/// the two-mic coherence.
pub fn height_readout(h: &Height, i: usize) -> String {
    let (Some(&z), Some(&coh)) = (h.map.z_m.get(i), h.map.coherence.get(i)) else {
        return String::new();
    };
    let z = if z.is_finite() {
        format!("{:+.1} cm", z * 100.0)
    } else {
        "-".into()
    };
    format!("  z {z}  coherence {coh:.2}")
}

/// The height layer's legend right of the picture: `--height-png`'s colours from -span (bottom)
/// to +span (top), labelled in cm.
fn height_legend(painter: &egui::Painter, pic: Rect, h: &Height, text_col: Color32) {
    let bar = paint_bar(painter, pic, text_col, |t| {
        h.colour(h.span_m * (2.0 * t - 1.0))
            .unwrap_or(aim_dsp::image::colormap::NO_HEIGHT)
    });
    for t in [0.0f32, 0.5, 1.0] {
        let cm = h.span_m * 100.0 * (2.0 * f64::from(t) - 1.0);
        painter.text(
            Pos2::new(bar.right() + 4.0, bar.bottom() - t * bar.height()),
            Align2::LEFT_CENTER,
            format!("{cm:+.0} cm"),
            FontId::proportional(11.0),
            text_col,
        );
    }
    painter.text(
        Pos2::new(bar.left(), pic.top() - 14.0),
        Align2::LEFT_TOP,
        "z",
        FontId::proportional(12.0),
        text_col,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_centimetres() {
        assert!((tick_step(0.40) - 0.1).abs() < 1e-12);
        assert!((tick_step(0.25) - 0.05).abs() < 1e-12);
        assert!((tick_step(0.05) - 0.01).abs() < 1e-12);
        assert!((tick_step(0.013) - 0.005).abs() < 1e-12);
    }
}
