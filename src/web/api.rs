//! The actions of `POST /api/<action>`: each is an OSC address (`/vplanet/<action>`)
//! with its arguments named as JSON fields. A body is turned into the OSC arguments in
//! the order of [`action_args`] and parsed by [`crate::osc::parse_message`], which
//! holds the ranges (the preset's validation, the dome settings' table, the console's
//! speed slider); this module only names the fields and their JSON types.

use rosc::{OscMessage, OscType};
use serde_json::{Map, Value};

use crate::osc::{OscCommand, OscRejection, PREFIX, parse_message};
use crate::render::settings::DomeNumber;

/// The JSON type of a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A number.
    Number,
    /// `true` / `false` (or 1 / 0).
    Switch,
    /// A string.
    Text,
    /// A whole number >= 0.
    Whole,
}

impl Kind {
    fn words(self) -> &'static str {
        match self {
            Self::Number => "a number",
            Self::Switch => "true or false (or 1 or 0)",
            Self::Text => "a string",
            Self::Whole => "a whole number >= 0",
        }
    }
}

/// One field of an action's body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Arg {
    /// The field's name.
    pub name: &'static str,
    /// Its type.
    pub kind: Kind,
    /// Whether it may be left out (only trailing fields are optional).
    pub optional: bool,
}

const fn req(name: &'static str, kind: Kind) -> Arg {
    Arg {
        name,
        kind,
        optional: false,
    }
}

const fn opt(name: &'static str, kind: Kind) -> Arg {
    Arg {
        name,
        kind,
        optional: true,
    }
}

/// The actions and their fields (besides `dome/<field>`, whose one field is `value`).
/// Not offered: `quit` (a remote on the network does not end the show; the console,
/// a signal or OSC do) and `show/time` (a chased clock's samples come from a timecode
/// source, docs/show-control.md).
pub const ACTIONS: &[(&str, &[Arg])] = &[
    ("pause", &[opt("paused", Kind::Switch)]),
    ("resume", &[]),
    ("restart", &[]),
    ("preset", &[req("name", Kind::Text)]),
    ("delta", &[req("value", Kind::Number)]),
    ("temperature", &[req("value", Kind::Number)]),
    ("speed", &[req("value", Kind::Number)]),
    (
        "fade",
        &[req("level", Kind::Number), opt("seconds", Kind::Number)],
    ),
    ("blackout", &[opt("on", Kind::Switch)]),
    ("freeze_range", &[req("on", Kind::Switch)]),
    ("view", &[req("name", Kind::Text)]),
    ("panels", &[req("on", Kind::Switch)]),
    ("show/go", &[]),
    ("show/pause", &[]),
    ("show/cue", &[req("cue", Kind::Whole)]),
];

const DOME_ARGS: &[Arg] = &[req("value", Kind::Number)];

/// The fields of `action`, or `None` for an action not offered.
pub fn action_args(action: &str) -> Option<&'static [Arg]> {
    if let Some(field) = action.strip_prefix("dome/") {
        return DomeNumber::by_name(field).map(|_| DOME_ARGS);
    }
    ACTIONS.iter().find(|(a, _)| *a == action).map(|(_, f)| *f)
}

/// Why a request was refused; [`ApiError::status`] is its HTTP status.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ApiError {
    /// No token, or a wrong one (401).
    #[error("a token is needed: Authorization: Bearer TOKEN, or ?token=TOKEN")]
    Unauthorized,
    /// A loopback remote asked by another host name (403).
    #[error("Host {0:?}: a remote without a token answers only 127.0.0.1, localhost and [::1]")]
    ForbiddenHost(String),
    /// A body over the limit (413).
    #[error("the body is longer than {limit} bytes: allowed at most {limit}")]
    TooLarge {
        /// The limit.
        limit: usize,
    },
    /// A POST without `Content-Type: application/json` (415).
    #[error("Content-Type {0:?}: allowed application/json")]
    ContentType(String),
    /// An action that is not offered (404).
    #[error("unknown action {0:?}; allowed: {allowed}", allowed = action_names())]
    UnknownAction(String),
    /// A body that is not a JSON object (400).
    #[error("{action}: the body is not a JSON object: {reason}")]
    NotJson {
        /// The action.
        action: String,
        /// Why.
        reason: String,
    },
    /// A field the action does not take (400).
    #[error("{action}: unknown field {field:?}; allowed: {allowed}")]
    UnknownField {
        /// The action.
        action: String,
        /// The field.
        field: String,
        /// The fields it takes.
        allowed: String,
    },
    /// A required field left out (400).
    #[error("{action}: field {field:?} is missing: {expected}")]
    Missing {
        /// The action.
        action: String,
        /// The field.
        field: String,
        /// Its type in words.
        expected: &'static str,
    },
    /// A field of the wrong JSON type (400).
    #[error("{action}: field {field:?} = {value}: expected {expected}")]
    WrongType {
        /// The action.
        action: String,
        /// The field.
        field: String,
        /// The value given.
        value: Value,
        /// Its type in words.
        expected: &'static str,
    },
    /// A value outside its range (422).
    #[error("{action}: field {field:?} = {value}: {reason}")]
    OutOfRange {
        /// The action.
        action: String,
        /// The field.
        field: String,
        /// The value given.
        value: Value,
        /// The check's words: the value and the allowed range.
        reason: String,
    },
    /// The show refused the command (409 without a show, else 422).
    #[error("{action}: {reason}")]
    Refused {
        /// The action.
        action: String,
        /// The show's words.
        reason: String,
        /// No show is loaded.
        no_show: bool,
    },
    /// The command channel is full (503).
    #[error("the show is busy: {depth} commands waiting; try again", depth = super::CHANNEL_DEPTH)]
    Full,
    /// Too many pages with an event stream (503).
    #[error("{max} pages are connected already", max = super::MAX_EVENT_CLIENTS)]
    TooManyClients,
    /// The show is ending (503).
    #[error("the show is ending")]
    Gone,
    /// No such page (404).
    #[error("no such page {0:?}: the remote is at /, the API under /api/ (docs/web.md)")]
    NotFound(String),
}

impl ApiError {
    /// The HTTP status.
    pub fn status(&self) -> u16 {
        match self {
            Self::Unauthorized => 401,
            Self::ForbiddenHost(_) => 403,
            Self::TooLarge { .. } => 413,
            Self::ContentType(_) => 415,
            Self::UnknownAction(_) | Self::NotFound(_) => 404,
            Self::NotJson { .. }
            | Self::UnknownField { .. }
            | Self::Missing { .. }
            | Self::WrongType { .. } => 400,
            Self::OutOfRange { .. } => 422,
            Self::Refused { no_show, .. } => {
                if *no_show {
                    409
                } else {
                    422
                }
            }
            Self::Full | Self::TooManyClients | Self::Gone => 503,
        }
    }

    /// The JSON body: `error` in words, and where there is one the `action`, the
    /// `field` and the `value` given.
    pub fn body(&self) -> Value {
        let mut m = Map::new();
        m.insert("error".into(), Value::String(self.to_string()));
        let (action, field, value) = match self {
            Self::UnknownAction(a) => (Some(a), None, None),
            Self::NotJson { action, .. } | Self::Refused { action, .. } => {
                (Some(action), None, None)
            }
            Self::UnknownField { action, field, .. } | Self::Missing { action, field, .. } => {
                (Some(action), Some(field), None)
            }
            Self::WrongType {
                action,
                field,
                value,
                ..
            }
            | Self::OutOfRange {
                action,
                field,
                value,
                ..
            } => (Some(action), Some(field), Some(value)),
            _ => (None, None, None),
        };
        if let Some(a) = action {
            m.insert("action".into(), Value::String(a.clone()));
        }
        if let Some(f) = field {
            m.insert("field".into(), Value::String(f.clone()));
        }
        if let Some(v) = value {
            m.insert("value".into(), v.clone());
        }
        Value::Object(m)
    }

    /// The show's refusal of `action`'s command (see `Console::apply_remote`).
    pub fn refused(action: &str, r: &OscRejection) -> Self {
        let reason = match r {
            OscRejection::OutOfRange { reason, .. } => reason.clone(),
            OscRejection::NoShow(_) => "no show loaded (vplanet show --show FILE|NAME)".into(),
            other => other.to_string(),
        };
        Self::Refused {
            action: action.into(),
            reason,
            no_show: matches!(r, OscRejection::NoShow(_)),
        }
    }
}

/// Every action's name, for the error of an unknown one.
fn action_names() -> String {
    let mut names: Vec<String> = ACTIONS.iter().map(|(a, _)| (*a).to_owned()).collect();
    names.push("dome/<field> (".to_owned() + &dome_fields() + ")");
    names.join(", ")
}

fn dome_fields() -> String {
    DomeNumber::ALL
        .iter()
        .map(|f| f.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Parses `POST /api/<action>` with `body` (empty: no fields) into a range-checked
/// command.
pub fn parse_action(action: &str, body: &[u8]) -> Result<OscCommand, ApiError> {
    let args = action_args(action).ok_or_else(|| ApiError::UnknownAction(action.into()))?;
    let fields = body_fields(action, body)?;
    if let Some(k) = fields.keys().find(|k| !args.iter().any(|a| a.name == *k)) {
        let names: Vec<&str> = args.iter().map(|a| a.name).collect();
        return Err(ApiError::UnknownField {
            action: action.into(),
            field: k.clone(),
            allowed: if names.is_empty() {
                "none".into()
            } else {
                names.join(", ")
            },
        });
    }
    let mut osc = Vec::new();
    let mut given = Vec::new();
    for a in args {
        match fields.get(a.name) {
            Some(v) => {
                osc.push(osc_arg(action, a, v)?);
                given.push((a, v));
            }
            None if a.optional => break,
            None => {
                return Err(ApiError::Missing {
                    action: action.into(),
                    field: a.name.into(),
                    expected: a.kind.words(),
                });
            }
        }
    }
    let address = format!("{PREFIX}/{action}");
    parse_message(&OscMessage {
        addr: address.clone(),
        args: osc.clone(),
    })
    .map_err(|r| {
        // The field at fault: the first whose arguments so far are refused.
        let at = (1..osc.len())
            .find(|&n| {
                parse_message(&OscMessage {
                    addr: address.clone(),
                    args: osc[..n].to_vec(),
                })
                .is_err()
            })
            .map_or(osc.len().saturating_sub(1), |n| n - 1);
        let (arg, value) = given
            .get(at)
            .map_or(("", Value::Null), |(a, v)| (a.name, (*v).clone()));
        let reason = match r {
            OscRejection::OutOfRange { reason, .. } => reason,
            other => other.to_string(),
        };
        ApiError::OutOfRange {
            action: action.into(),
            field: arg.into(),
            value,
            reason,
        }
    })
}

/// The body as a JSON object (an empty body is an empty object).
fn body_fields(action: &str, body: &[u8]) -> Result<Map<String, Value>, ApiError> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Ok(Map::new());
    }
    match serde_json::from_slice::<Value>(body) {
        Ok(Value::Object(m)) => Ok(m),
        Ok(other) => Err(ApiError::NotJson {
            action: action.into(),
            reason: format!("got {other}"),
        }),
        Err(e) => Err(ApiError::NotJson {
            action: action.into(),
            reason: e.to_string(),
        }),
    }
}

/// One field's value as its OSC argument.
fn osc_arg(action: &str, a: &Arg, v: &Value) -> Result<OscType, ApiError> {
    let wrong = || ApiError::WrongType {
        action: action.into(),
        field: a.name.into(),
        value: v.clone(),
        expected: a.kind.words(),
    };
    match (a.kind, v) {
        (Kind::Number, Value::Number(n)) => n.as_f64().map(OscType::Double).ok_or_else(wrong),
        (Kind::Switch, Value::Bool(b)) => Ok(OscType::Bool(*b)),
        (Kind::Switch, Value::Number(n)) => n.as_f64().map(OscType::Double).ok_or_else(wrong),
        (Kind::Text, Value::String(s)) => Ok(OscType::String(s.clone())),
        (Kind::Whole, Value::Number(n)) => match n.as_i64() {
            Some(i) if i < 0 => Err(ApiError::OutOfRange {
                action: action.into(),
                field: a.name.into(),
                value: v.clone(),
                reason: format!("{i}: allowed a whole number >= 0"),
            }),
            Some(i) => i32::try_from(i).map(OscType::Int).map_err(|_| wrong()),
            None => Err(wrong()),
        },
        _ => Err(wrong()),
    }
}
