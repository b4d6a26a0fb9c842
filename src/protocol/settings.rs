//! Settings of the console and the dome that persist between runs: a TOML file in the
//! user's config directory (`~/.config/vplanet/show.toml` on Linux).
//!
//! Every struct is `#[serde(default)]`, so files from older versions keep loading. A
//! malformed file is reported (the caller shows the message), set aside as
//! `show.toml.bad` and replaced by defaults; it never stops the show. Writes are atomic:
//! a temporary file in the same directory, then a rename.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::render::DomeSettings;
use crate::sim::config::DEFAULT_PRESET;

/// File name inside the config directory.
pub const FILE_NAME: &str = "show.toml";

/// Console settings (everything that is not how the dome looks).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ConsoleSettings {
    /// Preset the show starts with (name or path; default: `paper-delta-0.5`).
    pub preset: String,
    /// Rendered particles: a deterministic subsample of at most this many is drawn
    /// (0 = all). Default 0 on a GPU; the show lowers it to 200,000 on a software
    /// adapter the first time it runs there (see [`Self::budget_set_for_software`]).
    pub particle_budget: usize,
    /// Whether the software-adapter budget default has been applied (default: false).
    pub budget_set_for_software: bool,
    /// Simulation (or snapshot) time per real second of show (default: 0.5). Saved as
    /// `sim_seconds_per_second`; files written before the rename say `speed`, which
    /// still loads.
    #[serde(alias = "speed")]
    pub sim_seconds_per_second: f64,
    /// Monitor index of the fullscreen dome output (default: none = windowed).
    pub dome_monitor: Option<usize>,
    /// Panels visible in single-window mode (default: true).
    pub panels_visible: bool,
    /// Export panel: output directory (default: `frames`).
    pub export_dir: PathBuf,
    /// Export panel: frame side, pixels (default: 2048).
    pub export_size_px: u32,
    /// Export panel: frames per second (default: 30).
    pub export_fps: f64,
    /// Export panel: length, seconds (default: 10).
    pub export_duration_s: f64,
    /// Export panel: re-simulate from t = 0 instead of recording from now (default:
    /// false).
    pub export_from_start: bool,
}

impl Default for ConsoleSettings {
    fn default() -> Self {
        Self {
            preset: DEFAULT_PRESET.into(),
            particle_budget: 0,
            budget_set_for_software: false,
            sim_seconds_per_second: 0.5,
            dome_monitor: None,
            panels_visible: true,
            export_dir: PathBuf::from("frames"),
            export_size_px: 2048,
            export_fps: 30.0,
            export_duration_s: 10.0,
            export_from_start: false,
        }
    }
}

/// Everything saved between runs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ShowSettings {
    /// The operator console.
    pub console: ConsoleSettings,
    /// How the dome looks.
    pub dome: DomeSettings,
}

/// A settings file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// Reading or writing failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS message.
        message: String,
    },
    /// The file is not valid settings TOML (or a value is out of range).
    #[error("{path}: malformed settings ({message}); using defaults")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The parser's or validator's message.
        message: String,
    },
}

/// The default settings path: `<config dir>/vplanet/show.toml` (`None` when the system
/// has no config directory).
pub fn default_path() -> Option<PathBuf> {
    dirs::config_dir().map(|d| d.join("vplanet").join(FILE_NAME))
}

impl ShowSettings {
    /// Loads `path`. A missing file gives defaults silently; a malformed one gives
    /// defaults and the error to report (the file is renamed to `*.bad` so the next save
    /// does not destroy what the operator may want to fix by hand).
    pub fn load(path: &Path) -> (Self, Option<SettingsError>) {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return (Self::default(), None),
            Err(e) => {
                return (
                    Self::default(),
                    Some(SettingsError::Io {
                        path: path.into(),
                        message: e.to_string(),
                    }),
                );
            }
        };
        let parsed = toml::from_str::<Self>(&text)
            .map_err(|e| e.to_string())
            .and_then(|s| s.dome.validate().map(|()| s).map_err(|e| e.to_string()));
        match parsed {
            Ok(s) => (s, None),
            Err(message) => {
                let _ = std::fs::rename(path, path.with_extension("toml.bad"));
                (
                    Self::default(),
                    Some(SettingsError::Malformed {
                        path: path.into(),
                        message,
                    }),
                )
            }
        }
    }

    /// Keys of the `[dome]` table of the settings file at `path` that are no dome
    /// setting (a file saved by another version): loading ignores them, and the show
    /// says which (a `--dome` file with such a key is refused instead).
    pub fn unknown_dome_keys(path: &Path) -> Vec<String> {
        let Ok(text) = std::fs::read_to_string(path) else {
            return Vec::new();
        };
        let Ok(table) = text.parse::<toml::Table>() else {
            return Vec::new();
        };
        match table.get("dome").and_then(|d| d.as_table()) {
            Some(dome) => {
                let allowed = DomeSettings::keys();
                dome.keys()
                    .filter(|k| !allowed.contains(k))
                    .cloned()
                    .collect()
            }
            None => Vec::new(),
        }
    }

    /// Writes `path` atomically (temporary file in the same directory, then rename),
    /// creating the directory.
    pub fn save(&self, path: &Path) -> Result<(), SettingsError> {
        let io = |e: std::io::Error| SettingsError::Io {
            path: path.into(),
            message: e.to_string(),
        };
        let text = toml::to_string_pretty(self).map_err(|e| SettingsError::Io {
            path: path.into(),
            message: e.to_string(),
        })?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| FILE_NAME.into());
        let temp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        std::fs::write(&temp, text.as_bytes()).map_err(io)?;
        std::fs::rename(&temp, path).map_err(|e| {
            let _ = std::fs::remove_file(&temp);
            io(e)
        })
    }
}
