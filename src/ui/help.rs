//! The keyboard help panel.

/// Keys of the show, as (key, what it does); the console and the dome window obey them.
pub const KEYS: [(&str, &str); 12] = [
    ("Space", "pause / resume"),
    ("R", "restart from the current parameters"),
    ("F", "dome fullscreen on / off"),
    ("H", "hide / show panels (single-window mode)"),
    (
        "1 – 4",
        "δ = 0.1, 0.3, 0.5, 0.8 in the running family (two-arms or paper)",
    ),
    ("V", "view: orbit / face-on / edge-on (disk axis)"),
    ("E", "freeze / release the automatic exposure"),
    ("← →", "orbit yaw"),
    ("↑ ↓", "orbit pitch"),
    ("drag", "orbit (on the preview)"),
    (
        "scroll",
        "zoom (camera distance; framed size when following)",
    ),
    ("close", "asks before quitting"),
];

/// Draws the key list.
pub fn keys_ui(ui: &mut egui::Ui) {
    ui.heading("Keys");
    ui.separator();
    egui::Grid::new("keys")
        .num_columns(2)
        .striped(true)
        .spacing([12.0, 2.0])
        .show(ui, |ui| {
            for (k, what) in KEYS {
                ui.monospace(k);
                ui.label(what);
                ui.end_row();
            }
        });
}
