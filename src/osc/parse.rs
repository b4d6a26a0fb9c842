//! Parsing of OSC messages into range-checked [`OscCommand`]s (the address space is in
//! `docs/osc.md`).

use rosc::{OscMessage, OscType};

use super::{FADE_SECONDS_RANGE, OscCommand, OscRejection, PREFIX, SPEED_RANGE};
use crate::render::settings::{DomeNumber, ViewAxis};
use crate::sim::Preset;
use crate::sim::ensemble::{DISPERSION_RANGE, MAX_RUNS, PlayerCommand};

/// A float argument as a number. A 32-bit float is read as the shortest decimal that
/// is that float (`0.3f32` is δ = 0.3, not 0.30000001192092896): controllers send what
/// an operator typed or a fader stands at, and the preset, the console and the dome's
/// caption should show that number.
fn float_arg(address: &str, args: &[OscType], index: usize) -> Result<f64, OscRejection> {
    match args.get(index) {
        Some(OscType::Float(v)) => Ok(v.to_string().parse().unwrap_or(f64::from(*v))),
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
        // Explicit forms: `pause 1|0`, `blackout 1|0` (the bare forms are kept).
        "pause" if args.is_empty() => Ok(OscCommand::Pause),
        "pause" => Ok(if switch_arg(a, args)? {
            OscCommand::Pause
        } else {
            OscCommand::Resume
        }),
        "resume" => none(OscCommand::Resume),
        "restart" => none(OscCommand::Restart),
        "blackout" if args.is_empty() => Ok(OscCommand::Blackout),
        "blackout" => Ok(if switch_arg(a, args)? {
            OscCommand::Blackout
        } else {
            OscCommand::Fade {
                level: 1.0,
                seconds: 0.0,
            }
        }),
        "freeze_range" => switch_arg(a, args).map(OscCommand::FreezeRange),
        "panels" => switch_arg(a, args).map(OscCommand::Panels),
        "view" => parse_view(a, args),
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
        "compare" => parse_compare(a, args),
        "show/time" => {
            count(a, args, 1..=1, "one float")?;
            let t = float_arg(a, args, 0)?;
            if t.is_finite() && (0.0..=86_400.0).contains(&t) {
                Ok(OscCommand::ShowTime(t))
            } else {
                Err(out_of_range(
                    a,
                    format!("show time {t}: allowed 0..=86400 s"),
                ))
            }
        }
        _ => match (rest.strip_prefix("dome/"), rest.strip_prefix("explore/")) {
            (Some(field), _) => parse_dome(a, field, args),
            (_, Some(what)) => parse_explore(a, what, args).map(OscCommand::Explore),
            _ => Err(OscRejection::UnknownAddress(a.into())),
        },
    }
}

/// `/vplanet/compare [f f ...]`: none (the paper's four δ) or 2 ..= 6 δ, each in the
/// presets' range.
fn parse_compare(a: &str, args: &[OscType]) -> Result<OscCommand, OscRejection> {
    use crate::sim::ensemble::{DEFAULT_DELTAS, MIN_RUNS};
    if args.is_empty() {
        return Ok(OscCommand::Compare(DEFAULT_DELTAS.to_vec()));
    }
    count(
        a,
        args,
        MIN_RUNS..=MAX_RUNS,
        "none, or 2 ..= 6 floats (the δ of each run)",
    )?;
    let deltas = (0..args.len())
        .map(|i| float_arg(a, args, i))
        .collect::<Result<Vec<_>, _>>()?;
    match deltas
        .iter()
        .find(|d| !(d.is_finite() && DISPERSION_RANGE.contains(d)))
    {
        Some(bad) => Err(out_of_range(
            a,
            format!("delta {bad}: allowed 0 ..= 10 for each run"),
        )),
        None => Ok(OscCommand::Compare(deltas)),
    }
}

/// Longest simulation time `/vplanet/explore/time` takes.
pub const EXPLORE_TIME_MAX: f64 = 1.0e6;

/// `/vplanet/explore/<what>`: the explorer's play, pause, live, scrub and δ commands,
/// each argument checked (the run index against the most runs an explorer holds; the
/// explorer checks it against its own runs).
fn parse_explore(a: &str, what: &str, args: &[OscType]) -> Result<PlayerCommand, OscRejection> {
    let none = |cmd: PlayerCommand| count(a, args, 0..=0, "none").map(|_| cmd);
    match what {
        "play" => none(PlayerCommand::Play),
        "live" => none(PlayerCommand::Live),
        "pause" if args.is_empty() => Ok(PlayerCommand::Pause),
        "pause" => Ok(if switch_arg(a, args)? {
            PlayerCommand::Pause
        } else {
            PlayerCommand::Play
        }),
        "time" => {
            count(a, args, 1..=1, "one float")?;
            let t = float_arg(a, args, 0)?;
            if t.is_finite() && (0.0..=EXPLORE_TIME_MAX).contains(&t) {
                Ok(PlayerCommand::ScrubTo(t))
            } else {
                Err(out_of_range(
                    a,
                    format!("time {t}: allowed 0 ..= {EXPLORE_TIME_MAX} (simulation time)"),
                ))
            }
        }
        "delta" => {
            count(
                a,
                args,
                2..=2,
                "one int (the run, 0-based) and one float (δ)",
            )?;
            let run = whole_arg(a, args, 0)?;
            let last = (MAX_RUNS - 1) as i64;
            if !(0..=last).contains(&run) {
                return Err(out_of_range(
                    a,
                    format!("run {run}: allowed 0 ..= {last} (0-based, in ring order)"),
                ));
            }
            let delta = float_arg(a, args, 1)?;
            if !(delta.is_finite() && DISPERSION_RANGE.contains(&delta)) {
                return Err(out_of_range(
                    a,
                    format!(
                        "delta {delta}: allowed {} ..= {}",
                        DISPERSION_RANGE.start(),
                        DISPERSION_RANGE.end()
                    ),
                ));
            }
            Ok(PlayerCommand::SetDelta {
                run: run as usize,
                delta,
            })
        }
        _ => Err(OscRejection::UnknownAddress(a.into())),
    }
}

/// The one argument of an explicit on/off form: 1 or 0 as an int or a whole float,
/// or the OSC booleans `T` / `F`.
fn switch_arg(a: &str, args: &[OscType]) -> Result<bool, OscRejection> {
    count(a, args, 1..=1, "one int, 0 or 1")?;
    let v = match &args[0] {
        OscType::Bool(b) => return Ok(*b),
        OscType::Int(i) => f64::from(*i),
        OscType::Float(f) => f64::from(*f),
        OscType::Double(d) => *d,
        other => {
            return Err(OscRejection::WrongType {
                address: a.into(),
                index: 1,
                found: type_tag(other),
                expected: "i (or f, T, F)",
            });
        }
    };
    if v == 0.0 {
        Ok(false)
    } else if v == 1.0 {
        Ok(true)
    } else {
        Err(out_of_range(a, format!("{v}: allowed 0 (off) or 1 (on)")))
    }
}

/// `/vplanet/view s`: `orbit`, `face-on` or `edge-on`.
fn parse_view(a: &str, args: &[OscType]) -> Result<OscCommand, OscRejection> {
    count(a, args, 1..=1, "one string")?;
    match &args[0] {
        OscType::String(name) => match name.as_str() {
            "orbit" => Ok(OscCommand::View(ViewAxis::Orbit)),
            "face-on" => Ok(OscCommand::View(ViewAxis::FaceOn)),
            "edge-on" => Ok(OscCommand::View(ViewAxis::EdgeOn)),
            _ => Err(out_of_range(
                a,
                format!("view {name:?}; allowed: orbit, face-on, edge-on"),
            )),
        },
        other => Err(OscRejection::WrongType {
            address: a.into(),
            index: 1,
            found: type_tag(other),
            expected: "s",
        }),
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
    let cue = whole_arg(a, args, 0)?;
    u32::try_from(cue)
        .map(OscCommand::ShowCue)
        .map_err(|_| out_of_range(a, format!("cue {cue} must be >= 0")))
}

/// A whole-number argument: an int, or a float with no fraction (desks send floats).
fn whole_arg(a: &str, args: &[OscType], index: usize) -> Result<i64, OscRejection> {
    match &args[index] {
        OscType::Int(i) => Ok(i64::from(*i)),
        OscType::Float(f) if f.fract() == 0.0 && f.is_finite() => Ok(*f as i64),
        other => Err(OscRejection::WrongType {
            address: a.into(),
            index: index + 1,
            found: type_tag(other),
            expected: "i (or a whole f)",
        }),
    }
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
