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

mod feedback;
mod link;
mod listener;
mod parse;
pub mod timecode;
pub use feedback::{
    FEEDBACK_PERIOD_MS, MAX_SUBSCRIBERS, SUBSCRIPTION_TTL_S, Subscribers, state_messages,
};
pub use link::OscLink;
pub use listener::{OscError, OscListener};
pub use parse::parse_message;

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
    /// `/vplanet/pause`, `/vplanet/pause 1`.
    Pause,
    /// `/vplanet/resume`, `/vplanet/pause 0`.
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
    /// `/vplanet/blackout`, `/vplanet/blackout 1`: fade 0 at once (`blackout 0` is a fade
    /// to 1 at once).
    Blackout,
    /// `/vplanet/show/go`.
    ShowGo,
    /// `/vplanet/show/pause`.
    ShowPause,
    /// `/vplanet/show/cue i`: jump to cue `i` (0-based).
    ShowCue(u32),
    /// `/vplanet/show/time t`: a sample of the chased clock (`vplanet show --chase osc`).
    ShowTime(f64),
    /// `/vplanet/dome/<field> f`: any numeric dome setting of the field table.
    Dome(DomeNumber, f32),
    /// `/vplanet/quit`: a clean exit, settings saved.
    Quit,
    /// `/vplanet/freeze_range 0|1`: release / freeze the automatic column-density range.
    FreezeRange(bool),
    /// `/vplanet/view s`: the camera view by name (`orbit`, `face-on`, `edge-on`).
    View(crate::render::settings::ViewAxis),
    /// `/vplanet/panels 0|1`: hide / show the console's panels.
    Panels(bool),
    /// `/vplanet/explore/...`: the δ explorer's runs (`vplanet explore`; docs/osc.md):
    /// `play`, `pause [1|0]`, `live`, `time f` (scrub), `delta i f` (run `i`, 0-based,
    /// restarts it at δ = f).
    Explore(crate::sim::ensemble::PlayerCommand),
    /// `/vplanet/compare [f f ...]`: the show's explorer, the console's Compare δ: the
    /// current parameters at these 2 ..= 6 δ (none: 0.1, 0.3, 0.5, 0.8) side by side;
    /// `/vplanet/restart` goes back to one run.
    Compare(Vec<f64>),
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
    /// A command of another mode: `/vplanet/explore/*` outside `vplanet explore`, or a
    /// show's command inside it.
    #[error("{address}: {reason}")]
    NotInThisMode {
        /// The address.
        address: String,
        /// Which commands this mode takes.
        reason: String,
    },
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
    subscriptions: AtomicU64,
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
    /// Well-formed commands refused because this mode has nothing to apply them to
    /// (not malformed): a show's commands while no show is loaded, the explorer's
    /// outside `vplanet explore`, and the show's inside it.
    pub no_show: u64,
    /// Commands dropped because the channel was full.
    pub dropped_full: u64,
    /// `/vplanet/subscribe` requests taken (new or renewed).
    pub subscriptions: u64,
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
            subscriptions: g(&self.subscriptions),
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
            OscRejection::NoShow(_) | OscRejection::NotInThisMode { .. } => &self.no_show,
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
    /// The current cue (the last key at or before the show time), if any.
    pub cue: Option<u32>,
    /// Its name: the key's caption, else `key N at T s` (empty without a cue).
    pub cue_name: String,
    /// Velocity dispersion δ of the run (`initial.dispersion`).
    pub delta: f64,
    /// Temperature T (or entropy S of an adiabatic run) of the run.
    pub temperature: f64,
    /// Frames per second of the render loop (smoothed).
    pub fps: f32,
    /// Whether the automatic column-density range is frozen.
    pub freeze_range: bool,
    /// The camera view: `orbit`, `face-on` or `edge-on`.
    pub view: String,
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
            cue: None,
            cue_name: String::new(),
            delta: 0.0,
            temperature: 0.0,
            fps: 0.0,
            freeze_range: false,
            view: "orbit".into(),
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

/// The address a `/vplanet/subscribe [port]` or `/vplanet/unsubscribe [port]` from
/// `from` names (the sender's address, at `port` when given), or `None` when `msg` is
/// neither; `Err` for a bad port.
pub fn subscription_request(
    msg: &OscMessage,
    from: SocketAddr,
) -> Option<Result<(bool, SocketAddr), OscRejection>> {
    let subscribe = match msg.addr.as_str() {
        "/vplanet/subscribe" => true,
        "/vplanet/unsubscribe" => false,
        _ => return None,
    };
    let address = msg.addr.clone();
    let port = match msg.args.as_slice() {
        [] => Ok(from.port()),
        [OscType::Int(p)] => {
            u16::try_from(*p)
                .ok()
                .filter(|&p| p > 0)
                .ok_or_else(|| OscRejection::OutOfRange {
                    address: address.clone(),
                    reason: format!("port {p}: allowed 1..=65535"),
                })
        }
        [other] => Err(OscRejection::WrongType {
            address: address.clone(),
            index: 1,
            found: format!("{other:?}"),
            expected: "i (a UDP port)",
        }),
        more => Err(OscRejection::Arguments {
            address: address.clone(),
            found: more.len(),
            expected: "none or a port",
        }),
    };
    Some(port.map(|p| (subscribe, SocketAddr::new(from.ip(), p))))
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
