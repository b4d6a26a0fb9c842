//! The show's keyboard: one table for the console (egui) and the dome window (winit).
//! Keys are named as `egui::Key::name` spells them ("Space", "R", "1", "ArrowLeft");
//! the dome window translates winit's keys to these names.

/// A keyboard (or dome-window) command, shared by the console and the dome window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KeyAction {
    /// Space.
    TogglePause,
    /// R.
    Restart,
    /// F.
    ToggleFullscreen,
    /// H.
    TogglePanels,
    /// 1-4: δ = 0.1 ... 0.8 in the running preset's family ([`super::family_presets`]).
    PaperPreset(usize),
    /// Arrows / drag: orbit by these angles, degrees.
    Orbit {
        /// Change of orbit yaw.
        yaw_deg: f32,
        /// Change of orbit pitch.
        pitch_deg: f32,
    },
    /// Scroll: camera distance × this factor.
    Zoom(f32),
    /// V: orbit -> face-on -> edge-on view of the disk.
    CycleView,
    /// E: freeze / release the automatic column-density range.
    ToggleRangeFreeze,
}

/// Keys that trigger an action once per press.
pub const KEY_BINDINGS: [(&str, KeyAction); 10] = [
    ("Space", KeyAction::TogglePause),
    ("R", KeyAction::Restart),
    ("F", KeyAction::ToggleFullscreen),
    ("H", KeyAction::TogglePanels),
    ("V", KeyAction::CycleView),
    ("E", KeyAction::ToggleRangeFreeze),
    ("1", KeyAction::PaperPreset(0)),
    ("2", KeyAction::PaperPreset(1)),
    ("3", KeyAction::PaperPreset(2)),
    ("4", KeyAction::PaperPreset(3)),
];

/// Orbit keys and their direction (yaw, pitch): held in the console they orbit at
/// [`ORBIT_DEG_PER_S`]; each press (or key repeat) in the dome window orbits by
/// [`ORBIT_STEP_DEG`].
pub const ORBIT_KEYS: [(&str, [f32; 2]); 4] = [
    ("ArrowLeft", [-1.0, 0.0]),
    ("ArrowRight", [1.0, 0.0]),
    ("ArrowUp", [0.0, 1.0]),
    ("ArrowDown", [0.0, -1.0]),
];

/// Orbit rate of a held arrow key in the console, degrees per second.
pub const ORBIT_DEG_PER_S: f32 = 60.0;
/// Orbit step of one arrow key press in the dome window, degrees.
pub const ORBIT_STEP_DEG: f32 = 3.0;

/// The action of one key press named `name` (letters in either case), as the dome
/// window applies it.
pub fn action_for(name: &str) -> Option<KeyAction> {
    let upper = name.to_ascii_uppercase();
    if let Some((_, a)) = KEY_BINDINGS
        .iter()
        .find(|(k, _)| k.eq_ignore_ascii_case(&upper))
    {
        return Some(*a);
    }
    ORBIT_KEYS
        .iter()
        .find(|(k, _)| *k == name)
        .map(|(_, [yaw, pitch])| KeyAction::Orbit {
            yaw_deg: yaw * ORBIT_STEP_DEG,
            pitch_deg: pitch * ORBIT_STEP_DEG,
        })
}

/// The console's keys this frame (none while a text field has focus), read with the
/// same table as the dome window ([`KEY_BINDINGS`]); held arrows orbit continuously at
/// [`ORBIT_DEG_PER_S`].
pub fn read_keys(ctx: &egui::Context) -> Vec<super::Intent> {
    if ctx.egui_wants_keyboard_input() {
        return Vec::new();
    }
    let (pressed, held, dt) = ctx.input(|i| {
        let down = |name: &str| egui::Key::from_name(name).is_some_and(|k| i.key_down(k));
        let pressed: Vec<KeyAction> = KEY_BINDINGS
            .iter()
            .filter(|(name, _)| egui::Key::from_name(name).is_some_and(|k| i.key_pressed(k)))
            .map(|(_, a)| *a)
            .collect();
        let mut held = [0.0f32; 2];
        for (name, dir) in ORBIT_KEYS {
            if down(name) {
                held[0] += dir[0];
                held[1] += dir[1];
            }
        }
        (pressed, held, i.stable_dt.min(0.1))
    });
    let mut intents: Vec<super::Intent> = pressed.into_iter().map(super::Intent::Key).collect();
    if held != [0.0, 0.0] {
        intents.push(super::Intent::Key(KeyAction::Orbit {
            yaw_deg: held[0] * ORBIT_DEG_PER_S * dt,
            pitch_deg: held[1] * ORBIT_DEG_PER_S * dt,
        }));
        ctx.request_repaint();
    }
    intents
}
