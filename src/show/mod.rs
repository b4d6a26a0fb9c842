//! Show scripts (docs/shows.md): keyframed TOML files that drive the dome
//! settings, a caption, and the simulation itself (time scale, restarts, temperature).
//!
//! - [`parse`]: the file, checked before any work (errors name file:line, the field,
//!   the value and what is allowed).
//! - [`timeline`]: [`Show::sample`], every value as a function of show time, and the
//!   simulation time reached (∫ time_scale ds since the last restart).
//! - [`plan`]: the frames of an export computed up front ([`FramePlan`]): settings,
//!   simulation target time and the simulation actions to apply before it.
//! - [`builtin`]: the shows in `assets/shows/`, embedded in the binary.
//! - [`live`]: the live player ([`LiveShow`]: show clock, actions as keys pass, jumps,
//!   blackout, the operator's take-over); [`author`]: editing keys live and saving the
//!   file atomically; [`chase`]: the clock following an external timecode.
//!
//! Plain data and arithmetic: no GPU, window or UI dependency.

pub mod author;
pub mod builtin;
pub mod chase;
pub mod fields;
pub mod live;
pub mod parse;
pub mod plan;
pub mod timeline;

use std::path::Path;

pub use author::{AuthorError, Recording};
pub use chase::{Chase, ChaseOptions, ChaseSource, ChaseState, OnLoss};
pub use live::{LiveField, LiveShow, LiveTick, NoSuchCue, PassedKey, ShowClock};
pub use parse::{ExploreKey, Key, ShowFile};
pub use plan::{FramePlan, ScheduledAction, ShowPresets, SimAction};
pub use timeline::{AngleArc, Base, Caption, Ease, Show, ShowFrame};

use crate::sim::ConfigError;

/// Everything that refuses a show.
#[derive(Debug, thiserror::Error)]
pub enum ShowError {
    /// Not TOML, or no keys.
    #[error("{file}:{line}: {message}")]
    Syntax {
        /// The show file.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A field that is unknown, of the wrong type or out of range.
    #[error("{file}:{line}: `{field}` = {value}: {reason} (allowed: {allowed})")]
    Field {
        /// The show file.
        file: String,
        /// 1-based line.
        line: usize,
        /// The field's name.
        field: String,
        /// The value as written.
        value: String,
        /// What is wrong.
        reason: &'static str,
        /// What is allowed.
        allowed: String,
    },
    /// A preset of the show does not load.
    #[error("{file}:{line}: preset {name}: {source}")]
    Preset {
        /// The show file.
        file: String,
        /// 1-based line.
        line: usize,
        /// The preset as written.
        name: String,
        /// Why it does not load.
        source: Box<ConfigError>,
    },
    /// The starting preset (`--preset`, or the default) does not load with the show's
    /// overrides.
    #[error("preset {name}: {source}")]
    StartPreset {
        /// The preset as given.
        name: String,
        /// Why it does not load.
        source: Box<ConfigError>,
    },
    /// Neither a file nor a built-in show.
    #[error("show {name}: {reason}; built-in shows: {known}")]
    NotFound {
        /// As given.
        name: String,
        /// Why.
        reason: String,
        /// The built-in names.
        known: String,
    },
}

/// Reads a show by file path or built-in name (a file that exists wins) and parses it.
pub fn load_file(name_or_path: &str) -> Result<ShowFile, ShowError> {
    let path = Path::new(name_or_path);
    if path.is_file() {
        let text = std::fs::read_to_string(path).map_err(|e| ShowError::NotFound {
            name: name_or_path.into(),
            reason: e.to_string(),
            known: builtin::names(),
        })?;
        let mut file = parse::parse(&text, &path.display().to_string())?;
        file.dir = path.parent().map(Path::to_path_buf);
        return Ok(file);
    }
    match builtin::find(name_or_path.trim_end_matches(".toml")) {
        Some(b) => parse::parse(b.text, &format!("show '{}'", b.name)),
        None => Err(ShowError::NotFound {
            name: name_or_path.into(),
            reason: match std::fs::metadata(path) {
                Ok(_) => "not a regular file".into(),
                Err(e) => e.to_string(),
            },
            known: builtin::names(),
        }),
    }
}

impl Show {
    /// [`load_file`], then the tracks over `base`.
    pub fn load(name_or_path: &str, base: Base) -> Result<Self, ShowError> {
        Ok(Self::new(load_file(name_or_path)?, base))
    }
}
