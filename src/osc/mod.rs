//! OSC show control (UDP, the `rosc` crate): a listener thread that parses packets into
//! typed [`OscCommand`]s, range-checks them like the console, counts what it refuses and
//! answers `/vplanet/status` to the sender. The address space is in `docs/osc.md`.
//!
//! Depends on the simulation's and the renderer's settings types only (no window, no
//! UI): the app owns a [`OscListener`], drains its bounded command channel in its frame
//! loop, and keeps the [`StatusBoard`] up to date.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use rosc::{OscMessage, OscType};

use crate::render::settings::DomeNumber;
use crate::sim::Preset;

mod link;
mod listener;
pub use link::OscLink;
pub use listener::{OscError, OscListener};

/// The address prefix of every command.
pub const PREFIX: &str = "/vplanet";
/// Default bind address when `--osc PORT` names only a port.
pub const DEFAULT_ADDRESS: &str = "127.0.0.1";
/// Depth of the command channel; a full channel drops (and counts) the command rather
/// than stall the listener.
pub const CHANNEL_DEPTH: usize = 64;
/// Simulation speed range, simulation time per second of show: the console's speed
/// slider range (src/ui/simulation.rs, `0.01..=5.0`).
pub const SPEED_RANGE: std::ops::RangeInclusive<f32> = 0.01..=5.0;
/// Longest fade, seconds.
pub const FADE_SECONDS_RANGE: std::ops::RangeInclusive<f32> = 0.0..=600.0;
/// How often the listener looks at its stop flag while no packet comes, milliseconds.
const POLL_MS: u64 = 100;

/// One command, parsed and range-checked.
#[derive(Clone, Debug, PartialEq)]
pub enum OscCommand {
    /// `/vplanet/pause`.
    Pause,
    /// `/vplanet/resume`.
    Resume,
    /// `/vplanet/restart`: the current preset from its initial conditions.
    Restart,
    /// `/vplanet/preset s`: restart with a built-in preset.
    Preset(String),
    /// `/vplanet/delta f`: velocity dispersion (`initial.dispersion`); restarts.
    Delta(f64),
    /// `/vplanet/temperature f`: isothermal temperature, applied live.
    Temperature(f64),
    /// `/vplanet/speed f`: simulation time per second of show.
    Speed(f32),
    /// `/vplanet/fade f [seconds f]`: fade to `level` over `seconds` (0 = at once).
    Fade {
        /// Target level, 0..=1.
        level: f32,
        /// Duration, seconds.
        seconds: f32,
    },
    /// `/vplanet/blackout`: fade 0 at once.
    Blackout,
    /// `/vplanet/show/go`.
    ShowGo,
    /// `/vplanet/show/pause`.
    ShowPause,
    /// `/vplanet/show/cue i`: jump to cue `i` (0-based).
    ShowCue(u32),
    /// `/vplanet/dome/<field> f`: any numeric dome setting of the field table.
    Dome(DomeNumber, f32),
    /// `/vplanet/quit`: a clean exit, settings saved.
    Quit,
}

/// Why a packet or message was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OscRejection {
    /// Not an OSC packet at all.
    #[error("not OSC: {0}")]
    NotOsc(String),
    /// An address outside the address space.
    #[error("unknown address {0}")]
    UnknownAddress(String),
    /// An argument of the wrong type.
    #[error("{address}: argument {index} has type tag {found}, expected {expected}")]
    WrongType {
        /// The address.
        address: String,
        /// 1-based argument number.
        index: usize,
        /// The tag found.
        found: String,
        /// The tag(s) allowed.
        expected: &'static str,
    },
    /// Too few or too many arguments.
    #[error("{address}: {found} argument(s), expected {expected}")]
    Arguments {
        /// The address.
        address: String,
        /// How many came.
        found: usize,
        /// How many are allowed.
        expected: &'static str,
    },
    /// A value outside its range.
    #[error("{address}: {reason}")]
    OutOfRange {
        /// The address.
        address: String,
        /// The value and the allowed range, in words.
        reason: String,
    },
    /// A `/vplanet/show/*` command while no show script is loaded (`vplanet show
    /// --show` loads one).
    #[error("{0}: no show loaded")]
    NoShow(String),
}

/// Counts of what the listener received. Read with [`OscCounters::snapshot`].
#[derive(Debug, Default)]
pub struct OscCounters {
    accepted: AtomicU64,
    status_replies: AtomicU64,
    not_osc: AtomicU64,
    unknown_address: AtomicU64,
    wrong_type: AtomicU64,
    arguments: AtomicU64,
    out_of_range: AtomicU64,
    no_show: AtomicU64,
    dropped_full: AtomicU64,
    last_error: Mutex<Option<String>>,
}

/// A copy of the counters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OscCounts {
    /// Commands delivered.
    pub accepted: u64,
    /// `/vplanet/status` answered.
    pub status_replies: u64,
    /// Packets that were not OSC.
    pub not_osc: u64,
    /// Messages to unknown addresses.
    pub unknown_address: u64,
    /// Messages with wrong type tags.
    pub wrong_type: u64,
    /// Messages with missing or extra arguments.
    pub arguments: u64,
    /// Messages with values out of range.
    pub out_of_range: u64,
    /// Show commands refused because no show is loaded (not malformed).
    pub no_show: u64,
    /// Commands dropped because the channel was full.
    pub dropped_full: u64,
    /// The last refusal, in words.
    pub last_error: Option<String>,
}

impl OscCounts {
    /// Everything refused (malformed input of any kind).
    pub fn malformed(&self) -> u64 {
        self.not_osc + self.unknown_address + self.wrong_type + self.arguments + self.out_of_range
    }
}

impl OscCounters {
    /// A copy of the counts.
    pub fn snapshot(&self) -> OscCounts {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        OscCounts {
            accepted: g(&self.accepted),
            status_replies: g(&self.status_replies),
            not_osc: g(&self.not_osc),
            unknown_address: g(&self.unknown_address),
            wrong_type: g(&self.wrong_type),
            arguments: g(&self.arguments),
            out_of_range: g(&self.out_of_range),
            no_show: g(&self.no_show),
            dropped_full: g(&self.dropped_full),
            last_error: self.last_error.lock().ok().and_then(|e| e.clone()),
        }
    }

    /// Counts a refusal (by its kind) and keeps it as the last error.
    pub fn refuse(&self, r: &OscRejection) {
        let c = match r {
            OscRejection::NotOsc(_) => &self.not_osc,
            OscRejection::UnknownAddress(_) => &self.unknown_address,
            OscRejection::WrongType { .. } => &self.wrong_type,
            OscRejection::Arguments { .. } => &self.arguments,
            OscRejection::OutOfRange { .. } => &self.out_of_range,
            OscRejection::NoShow(_) => &self.no_show,
        };
        c.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut e) = self.last_error.lock() {
            *e = Some(r.to_string());
        }
    }
}

/// What `/vplanet/status` answers, kept current by the app.
#[derive(Clone, Debug, PartialEq)]
pub struct OscStatus {
    /// Simulation time shown.
    pub sim_time: f32,
    /// Whether the simulation is paused.
    pub paused: bool,
    /// Preset name.
    pub preset: String,
    /// Current fade level, 0..=1.
    pub fade: f32,
    /// Show time, seconds, or `None` without a show.
    pub show_time_s: Option<f32>,
    /// Commands the app had carried out (or refused) when it published this status:
    /// the reply sets it beside the listener's delivered count, so a client knows
    /// whether the reply reflects every command it sent before asking.
    pub commands_applied: u64,
}

impl Default for OscStatus {
    fn default() -> Self {
        Self {
            sim_time: 0.0,
            paused: false,
            preset: String::new(),
            fade: 1.0,
            show_time_s: None,
            commands_applied: 0,
        }
    }
}

/// The status snapshot shared between the app (writer) and the listener (reader).
pub type StatusBoard = Arc<Mutex<OscStatus>>;

/// An `--osc` argument that is neither `PORT` nor `ADDR:PORT`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("--osc {given}: expected PORT or ADDR:PORT (e.g. 9000 or 0.0.0.0:9000, [::1]:9000)")]
pub struct BindAddressError {
    /// The argument as given (trimmed).
    pub given: String,
}

/// Parses `[ADDR:]PORT`: a bare port binds [`DEFAULT_ADDRESS`].
pub fn parse_bind_address(s: &str) -> Result<SocketAddr, BindAddressError> {
    let s = s.trim();
    let full = if s.parse::<u16>().is_ok() {
        format!("{DEFAULT_ADDRESS}:{s}")
    } else {
        s.to_owned()
    };
    full.parse::<SocketAddr>()
        .map_err(|_| BindAddressError { given: s.into() })
}

fn float_arg(address: &str, args: &[OscType], index: usize) -> Result<f64, OscRejection> {
    match args.get(index) {
        Some(OscType::Float(v)) => Ok(f64::from(*v)),
        Some(OscType::Double(v)) => Ok(*v),
        Some(OscType::Int(v)) => Ok(f64::from(*v)),
        Some(other) => Err(OscRejection::WrongType {
            address: address.into(),
            index: index + 1,
            found: type_tag(other),
            expected: "f (or i, d)",
        }),
        None => Err(OscRejection::Arguments {
            address: address.into(),
            found: args.len(),
            expected: "a float",
        }),
    }
}

fn type_tag(t: &OscType) -> String {
    match t {
        OscType::Int(_) => "i",
        OscType::Float(_) => "f",
        OscType::String(_) => "s",
        OscType::Blob(_) => "b",
        OscType::Time(_) => "t",
        OscType::Long(_) => "h",
        OscType::Double(_) => "d",
        OscType::Char(_) => "c",
        OscType::Color(_) => "r",
        OscType::Midi(_) => "m",
        OscType::Bool(true) => "T",
        OscType::Bool(false) => "F",
        OscType::Array(_) => "[",
        OscType::Nil => "N",
        OscType::Inf => "I",
    }
    .into()
}

fn count(
    address: &str,
    args: &[OscType],
    allowed: std::ops::RangeInclusive<usize>,
    expected: &'static str,
) -> Result<(), OscRejection> {
    if allowed.contains(&args.len()) {
        Ok(())
    } else {
        Err(OscRejection::Arguments {
            address: address.into(),
            found: args.len(),
            expected,
        })
    }
}

fn out_of_range(address: &str, reason: impl Into<String>) -> OscRejection {
    OscRejection::OutOfRange {
        address: address.into(),
        reason: reason.into(),
    }
}

/// Checks a preset value with the preset's own validation (the ranges of
/// `--set` and the console).
fn check_preset(address: &str, edit: impl FnOnce(&mut Preset)) -> Result<(), OscRejection> {
    let mut p = Preset::default();
    edit(&mut p);
    p.validate()
        .map_err(|e| out_of_range(address, e.to_string()))
}

/// Parses one message. `/vplanet/status` is not a command: see [`is_status_request`].
pub fn parse_message(msg: &OscMessage) -> Result<OscCommand, OscRejection> {
    let a = msg.addr.as_str();
    let args = &msg.args;
    let rest = a
        .strip_prefix(PREFIX)
        .and_then(|r| r.strip_prefix('/'))
        .ok_or_else(|| OscRejection::UnknownAddress(a.into()))?;
    let none = |cmd: OscCommand| count(a, args, 0..=0, "none").map(|_| cmd);
    match rest {
        "pause" => none(OscCommand::Pause),
        "resume" => none(OscCommand::Resume),
        "restart" => none(OscCommand::Restart),
        "blackout" => none(OscCommand::Blackout),
        "quit" => none(OscCommand::Quit),
        "show/go" => none(OscCommand::ShowGo),
        "show/pause" => none(OscCommand::ShowPause),
        "preset" => parse_preset(a, args),
        "delta" => {
            count(a, args, 1..=1, "one float")?;
            let v = float_arg(a, args, 0)?;
            check_preset(a, |p| p.initial.dispersion = v)?;
            Ok(OscCommand::Delta(v))
        }
        "temperature" => {
            count(a, args, 1..=1, "one float")?;
            let v = float_arg(a, args, 0)?;
            check_preset(a, |p| p.simulation.temperature = v)?;
            Ok(OscCommand::Temperature(v))
        }
        "speed" => parse_speed(a, args),
        "fade" => parse_fade(a, args),
        "show/cue" => parse_cue(a, args),
        _ => match rest.strip_prefix("dome/") {
            Some(field) => parse_dome(a, field, args),
            None => Err(OscRejection::UnknownAddress(a.into())),
        },
    }
}

/// `/vplanet/preset s`: a built-in preset's name.
fn parse_preset(a: &str, args: &[OscType]) -> Result<OscCommand, OscRejection> {
    count(a, args, 1..=1, "one string")?;
    let builtin = crate::sim::config::builtin();
    match &args[0] {
        OscType::String(name) if builtin.iter().any(|b| b.name == name) => {
            Ok(OscCommand::Preset(name.clone()))
        }
        OscType::String(name) => {
            let names: Vec<&str> = builtin.iter().map(|b| b.name).collect();
            Err(out_of_range(
                a,
                format!("no built-in preset {name:?}; allowed: {}", names.join(", ")),
            ))
        }
        other => Err(OscRejection::WrongType {
            address: a.into(),
            index: 1,
            found: type_tag(other),
            expected: "s",
        }),
    }
}

/// `/vplanet/speed f`, inside [`SPEED_RANGE`].
fn parse_speed(a: &str, args: &[OscType]) -> Result<OscCommand, OscRejection> {
    count(a, args, 1..=1, "one float")?;
    let v = float_arg(a, args, 0)? as f32;
    if v.is_finite() && SPEED_RANGE.contains(&v) {
        Ok(OscCommand::Speed(v))
    } else {
        Err(out_of_range(
            a,
            format!(
                "speed {v} outside {}..={}",
                SPEED_RANGE.start(),
                SPEED_RANGE.end()
            ),
        ))
    }
}

/// `/vplanet/fade f [seconds f]`: the level checked as the `fade` field, the seconds
/// inside [`FADE_SECONDS_RANGE`].
fn parse_fade(a: &str, args: &[OscType]) -> Result<OscCommand, OscRejection> {
    count(a, args, 1..=2, "a level and optionally seconds")?;
    let level = float_arg(a, args, 0)? as f32;
    let seconds = if args.len() == 2 {
        float_arg(a, args, 1)? as f32
    } else {
        0.0
    };
    DomeNumber::Fade
        .check(level)
        .map_err(|e| out_of_range(a, e.to_string()))?;
    if !(seconds.is_finite() && FADE_SECONDS_RANGE.contains(&seconds)) {
        return Err(out_of_range(
            a,
            format!(
                "fade seconds {seconds} outside {}..={}",
                FADE_SECONDS_RANGE.start(),
                FADE_SECONDS_RANGE.end()
            ),
        ));
    }
    Ok(OscCommand::Fade { level, seconds })
}

/// `/vplanet/show/cue i`: a cue number >= 0 (an int, or a whole float).
fn parse_cue(a: &str, args: &[OscType]) -> Result<OscCommand, OscRejection> {
    count(a, args, 1..=1, "one int")?;
    let cue = match &args[0] {
        OscType::Int(i) => i64::from(*i),
        OscType::Float(f) if f.fract() == 0.0 && f.is_finite() => *f as i64,
        other => {
            return Err(OscRejection::WrongType {
                address: a.into(),
                index: 1,
                found: type_tag(other),
                expected: "i (or a whole f)",
            });
        }
    };
    u32::try_from(cue)
        .map(OscCommand::ShowCue)
        .map_err(|_| out_of_range(a, format!("cue {cue} must be >= 0")))
}

/// `/vplanet/dome/<field> f`: a numeric field of the dome settings' table, checked
/// against its allowed values.
fn parse_dome(a: &str, field: &str, args: &[OscType]) -> Result<OscCommand, OscRejection> {
    let f = DomeNumber::by_name(field).ok_or_else(|| OscRejection::UnknownAddress(a.into()))?;
    count(a, args, 1..=1, "one float")?;
    let v = float_arg(a, args, 0)? as f32;
    f.check(v).map_err(|e| out_of_range(a, e.to_string()))?;
    Ok(OscCommand::Dome(f, v))
}

/// Whether `msg` asks for the status (`/vplanet/status`, no arguments).
pub fn is_status_request(msg: &OscMessage) -> bool {
    msg.addr == "/vplanet/status"
}

/// The status reply message. `delivered` is the listener's count of commands handed to
/// the app when the request arrived (every command in an earlier packet from the same
/// client is in it, as one thread reads the socket in order): the reply reflects all of
/// them once `commands_applied >= delivered`.
pub fn status_message(s: &OscStatus, delivered: u64) -> OscMessage {
    let count = |n: u64| OscType::Int(i32::try_from(n).unwrap_or(i32::MAX));
    OscMessage {
        addr: "/vplanet/status".into(),
        args: vec![
            OscType::Float(s.sim_time),
            OscType::Int(i32::from(s.paused)),
            OscType::String(s.preset.clone()),
            OscType::Float(s.fade),
            OscType::Float(s.show_time_s.unwrap_or(-1.0)),
            count(delivered),
            count(s.commands_applied),
        ],
    }
}

#[cfg(test)]
mod tests;
