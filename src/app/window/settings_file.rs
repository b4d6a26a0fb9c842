//! The settings file as the show keeps it ([`SettingsFile`]): saved at most every
//! [`SAVE_EVERY`] and on exit, only when the operator's settings changed.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::protocol::ShowSettings;
use crate::ui::Console;

/// Settings are saved at most this often (and on exit).
const SAVE_EVERY: Duration = Duration::from_secs(10);

/// Where the settings go and what was last written there.
pub(super) struct SettingsFile {
    /// `None`: no settings file (`--no-settings`, or no config directory).
    path: Option<PathBuf>,
    /// The settings last saved (or loaded).
    saved: ShowSettings,
    last_save: Instant,
}

impl SettingsFile {
    /// The file at `path`, holding `loaded`.
    pub(super) fn new(path: Option<PathBuf>, loaded: ShowSettings) -> Self {
        Self {
            path,
            saved: loaded,
            last_save: Instant::now(),
        }
    }

    /// Saves the console's settings, without the values a show wrote (the operator's
    /// own settings are saved), if they changed; a failure is reported to the console.
    pub(super) fn save(&mut self, console: &mut Console) {
        let Some(path) = &self.path else {
            return;
        };
        let settings = console.settings_to_save();
        if settings == self.saved {
            return;
        }
        if let Err(e) = settings.save(path) {
            eprintln!("warning: {e}");
            console.notify(e.to_string());
        }
        // Saved, or failed and reported: either way, do not retry every frame.
        self.saved = settings;
    }

    /// [`SettingsFile::save`] once [`SAVE_EVERY`] has passed since the last time.
    pub(super) fn save_when_due(&mut self, console: &mut Console) {
        if self.last_save.elapsed() >= SAVE_EVERY {
            self.save(console);
            self.last_save = Instant::now();
        }
    }
}
