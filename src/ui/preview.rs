//! The dome preview (the dome window's own image) with drag to orbit and scroll to
//! zoom; in single-window mode only the orbit area, over the dome image itself.

use egui::Color32;

use super::{Intent, KeyAction, View};

/// Draws the preview at the dome image's aspect ratio.
pub fn preview_ui(ui: &mut egui::Ui, view: &View) -> Vec<Intent> {
    let avail = ui.available_size();
    let [w, h] = view.window.frame.dome_size_px;
    let aspect = if w > 0 && h > 0 {
        w as f32 / h as f32
    } else {
        1.0
    };
    let mut size = egui::vec2(avail.x, avail.x / aspect);
    if size.y > avail.y {
        size = egui::vec2(avail.y * aspect, avail.y);
    }
    ui.vertical_centered(|ui| {
        let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
        let painter = ui.painter();
        painter.rect_filled(rect, 0.0, Color32::BLACK);
        if let Some(id) = view.window.preview {
            painter.image(
                id,
                rect,
                egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                Color32::WHITE,
            );
        } else {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "no dome image",
                egui::FontId::proportional(14.0),
                Color32::GRAY,
            );
        }
        if view.status.generating {
            painter.text(
                rect.left_top() + egui::vec2(8.0, 8.0),
                egui::Align2::LEFT_TOP,
                if view.snapshot_mode {
                    "loading snapshots…"
                } else {
                    "generating initial conditions…"
                },
                egui::FontId::proportional(14.0),
                Color32::from_rgb(240, 190, 60),
            );
        }
        orbit_area_ui(ui, rect)
    })
    .inner
}

/// Drag over `rect` orbits, scroll zooms (the keys' own commands).
pub fn orbit_area_ui(ui: &mut egui::Ui, rect: egui::Rect) -> Vec<Intent> {
    let mut intents = Vec::new();
    let r = ui.interact(rect, ui.scope_id().with("orbit area"), egui::Sense::drag());
    if r.dragged() {
        let d = r.drag_delta();
        intents.push(Intent::Key(KeyAction::Orbit {
            yaw_deg: -d.x * 0.3,
            pitch_deg: d.y * 0.3,
        }));
    }
    if r.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            intents.push(Intent::Key(KeyAction::Zoom((-scroll * 0.002).exp())));
        }
    }
    intents
}
