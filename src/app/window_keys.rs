//! The dome window's key presses, by the console's key table ([`keys::KEY_BINDINGS`],
//! [`keys::ORBIT_KEYS`]).

use winit::event::{ElementState, KeyEvent};
use winit::keyboard::{Key, NamedKey};

use crate::ui::{KeyAction, keys};

/// The key action of a dome-window key press, by the console's table
/// ([`keys::KEY_BINDINGS`], [`keys::ORBIT_KEYS`]).
pub fn key_action(event: &KeyEvent) -> Option<KeyAction> {
    if event.state != ElementState::Pressed {
        return None;
    }
    match &event.logical_key {
        Key::Named(NamedKey::Space) => keys::action_for("Space"),
        Key::Named(NamedKey::ArrowLeft) => keys::action_for("ArrowLeft"),
        Key::Named(NamedKey::ArrowRight) => keys::action_for("ArrowRight"),
        Key::Named(NamedKey::ArrowUp) => keys::action_for("ArrowUp"),
        Key::Named(NamedKey::ArrowDown) => keys::action_for("ArrowDown"),
        Key::Character(c) => keys::action_for(c.as_str()),
        _ => None,
    }
}
