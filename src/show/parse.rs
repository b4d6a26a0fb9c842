//! Reading a show file: TOML with every value's line kept, checked field by field before
//! anything else happens (unknown field, wrong type, out of range, times that do not
//! increase), each error naming file:line, the field, the value and what is allowed.

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::ShowError;
use super::fields::{TEMPERATURE_RANGE, Target, known_key_fields};
use super::timeline::{AngleArc, Ease};
use crate::render::settings::{ChoiceValue, DomeChoice};
use crate::words::quoted_variants;

/// One `[[key]]` of a show: what it sets at its time `t_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    /// Show time, seconds (strictly increasing from key to key, >= 0).
    pub t_s: f64,
    /// Line of the key's `t` in the file (for messages).
    pub line: usize,
    /// Ease of the segments that start at this key.
    pub ease: Ease,
    /// Arc rule of the angle segments that start at this key.
    pub arc: AngleArc,
    /// Numeric fields set by this key.
    pub numbers: Vec<(Target, f64)>,
    /// Discrete fields set by this key, each value typed (one per field).
    pub discrete: Vec<ChoiceValue>,
    /// `restart = true`: the simulation starts again (current preset).
    pub restart: bool,
    /// `preset = "..."`: restart with this preset (name or path), which stays current.
    pub preset: Option<String>,
    /// Line of `preset` (for messages).
    pub preset_line: usize,
    /// `temperature`: the simulation's temperature from this key on.
    pub temperature: Option<f64>,
    /// `caption = "..."`: the caption from this key on (`""` clears it).
    pub caption: Option<String>,
    /// `explore = [...]`: the δ explorer from this key on, or (`false`) one run again.
    pub explore: Option<ExploreKey>,
    /// Line of `explore` (for messages).
    pub explore_line: usize,
}

impl Key {
    /// Whether the simulation starts again at this key (`restart`, `preset` or
    /// `explore`): its simulation time goes back to 0.
    pub fn restarts(&self) -> bool {
        self.restart || self.preset.is_some() || self.explore.is_some()
    }
}

/// A key's `explore` (docs/shows.md, "The explorer in a show").
#[derive(Clone, Debug, PartialEq)]
pub enum ExploreKey {
    /// `explore = [0.1, 0.3, 0.5, 0.8]`: the current preset at each δ, side by side.
    Deltas(Vec<f64>),
    /// `explore = ["two-arms", "my-cloud.toml"]`: these presets side by side (names or
    /// paths, next to the show file first).
    Presets(Vec<String>),
    /// `explore = false`: back to one run of the current preset.
    Off,
}

/// What `explore` accepts, in words.
const EXPLORE_ALLOWED: &str = "2 ..= 6 δ values (each 0 ..= 10), 2 ..= 6 preset names, or false";

/// A parsed show file (see docs/shows.md).
#[derive(Clone, Debug, PartialEq)]
pub struct ShowFile {
    /// Where it came from (path or `show 'NAME'`), for messages.
    pub source_name: String,
    /// `title`.
    pub title: Option<String>,
    /// `preset`: name or path of the preset the show starts with.
    pub preset: Option<String>,
    /// Line of `preset` (for messages).
    pub preset_line: usize,
    /// The directory of the show file (relative preset paths are looked up there
    /// first); `None` for a built-in show.
    pub dir: Option<std::path::PathBuf>,
    /// `set`: `section.key=value` overrides applied to every preset of the show.
    pub sets: Vec<String>,
    /// The keys, by increasing time.
    pub keys: Vec<Key>,
}

/// 1-based line of byte offset `at` in `text`.
pub fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

struct Ctx<'a> {
    text: &'a str,
    file: &'a str,
}

impl Ctx<'_> {
    fn line<T>(&self, s: &Spanned<T>) -> usize {
        line_of(self.text, s.span().start)
    }

    fn field_error(
        &self,
        at: &Spanned<DeValue<'_>>,
        field: &str,
        reason: &'static str,
        allowed: impl Into<String>,
    ) -> ShowError {
        ShowError::Field {
            file: self.file.to_string(),
            line: self.line(at),
            field: field.to_string(),
            value: self.text[at.span()].to_string(),
            reason,
            allowed: allowed.into(),
        }
    }

    fn string(&self, v: &Spanned<DeValue<'_>>, field: &str) -> Result<String, ShowError> {
        v.get_ref()
            .as_str()
            .map(str::to_string)
            .ok_or_else(|| self.field_error(v, field, "wrong type", "a string"))
    }

    fn number(&self, v: &Spanned<DeValue<'_>>, field: &str) -> Result<f64, ShowError> {
        let n = match v.get_ref() {
            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|i| i as f64),
            _ => None,
        };
        n.ok_or_else(|| self.field_error(v, field, "wrong type", "a number"))
    }
}

/// Parses and checks the text of a show file named `file` in messages.
pub fn parse(text: &str, file: &str) -> Result<ShowFile, ShowError> {
    let ctx = Ctx { text, file };
    let root = DeTable::parse(text).map_err(|e| ShowError::Syntax {
        file: file.to_string(),
        line: e.span().map_or(1, |s| line_of(text, s.start)),
        message: e.message().trim_end().to_string(),
    })?;
    let mut show = ShowFile {
        source_name: file.to_string(),
        title: None,
        preset: None,
        preset_line: 1,
        dir: None,
        sets: Vec::new(),
        keys: Vec::new(),
    };
    let mut default_ease = Ease::Linear;
    let mut key_tables = Vec::new();
    // `ease` first: it is the default of every key, wherever it stands in the file.
    if let Some(v) = root.get_ref().get("ease") {
        default_ease = parse_ease(&ctx, v)?;
    }
    for (name, value) in root.get_ref().iter() {
        match name.get_ref().as_ref() {
            "title" => show.title = Some(ctx.string(value, "title")?),
            "preset" => {
                show.preset = Some(ctx.string(value, "preset")?);
                show.preset_line = ctx.line(value);
            }
            "ease" => {}
            "set" => {
                let items = value.get_ref().as_array().ok_or_else(|| {
                    ctx.field_error(
                        value,
                        "set",
                        "wrong type",
                        "an array of \"section.key=value\"",
                    )
                })?;
                for item in items.iter() {
                    show.sets.push(ctx.string(item, "set")?);
                }
            }
            "key" => {
                let items = value
                    .get_ref()
                    .as_array()
                    .ok_or_else(|| ctx.field_error(value, "key", "wrong type", "[[key]] tables"))?;
                for item in items.iter() {
                    let table = item.get_ref().as_table().ok_or_else(|| {
                        ctx.field_error(item, "key", "wrong type", "[[key]] tables")
                    })?;
                    key_tables.push((ctx.line(item), table));
                }
            }
            other => {
                return Err(ShowError::Field {
                    file: file.to_string(),
                    line: ctx.line(name),
                    field: other.to_string(),
                    value: ctx.text[value.span()].to_string(),
                    reason: "unknown field",
                    allowed: "title, preset, set, ease, [[key]]".into(),
                });
            }
        }
    }
    if key_tables.is_empty() {
        return Err(ShowError::Syntax {
            file: file.to_string(),
            line: 1,
            message: "a show needs at least one [[key]] with a time `t`".into(),
        });
    }
    let mut previous: Option<f64> = None;
    for (line, table) in key_tables {
        let key = parse_key(&ctx, line, table, default_ease)?;
        if let Some(p) = previous
            && key.t_s <= p
        {
            return Err(ShowError::Field {
                file: file.to_string(),
                line: key.line,
                field: "t".into(),
                value: key.t_s.to_string(),
                reason: "times must increase strictly from key to key",
                allowed: format!("> {p} (the previous key's t)"),
            });
        }
        previous = Some(key.t_s);
        show.keys.push(key);
    }
    Ok(show)
}

fn parse_ease(ctx: &Ctx<'_>, v: &Spanned<DeValue<'_>>) -> Result<Ease, ShowError> {
    ctx.string(v, "ease")?
        .parse()
        .map_err(|_| ctx.field_error(v, "ease", "unknown ease", quoted_variants::<Ease>()))
}

fn parse_key(
    ctx: &Ctx<'_>,
    line: usize,
    table: &DeTable<'_>,
    ease: Ease,
) -> Result<Key, ShowError> {
    let mut key = Key {
        t_s: f64::NAN,
        line,
        ease,
        arc: AngleArc::Auto,
        numbers: Vec::new(),
        discrete: Vec::new(),
        restart: false,
        preset: None,
        preset_line: line,
        temperature: None,
        caption: None,
        explore: None,
        explore_line: line,
    };
    let mut has_t = false;
    for (name, v) in table.iter() {
        let field = name.get_ref().as_ref();
        match field {
            "t" => {
                let t = ctx.number(v, "t")?;
                if !(t.is_finite() && t >= 0.0) {
                    return Err(ctx.field_error(v, "t", "out of range", ">= 0 seconds"));
                }
                key.t_s = t;
                key.line = ctx.line(v);
                has_t = true;
            }
            "ease" => key.ease = parse_ease(ctx, v)?,
            "arc" => {
                key.arc = ctx.string(v, "arc")?.parse().map_err(|_| {
                    ctx.field_error(v, "arc", "unknown arc rule", quoted_variants::<AngleArc>())
                })?;
            }
            "restart" => match v.get_ref().as_bool() {
                Some(true) => key.restart = true,
                Some(false) => {}
                None => return Err(ctx.field_error(v, "restart", "wrong type", "true")),
            },
            "preset" => {
                key.preset = Some(ctx.string(v, "preset")?);
                key.preset_line = ctx.line(v);
            }
            "caption" => key.caption = Some(ctx.string(v, "caption")?),
            "explore" => {
                key.explore = Some(parse_explore(ctx, v)?);
                key.explore_line = ctx.line(v);
            }
            "temperature" => {
                let t = ctx.number(v, "temperature")?;
                if !(t.is_finite() && TEMPERATURE_RANGE.contains(&t)) {
                    return Err(ctx.field_error(v, "temperature", "out of range", "0..=1e6"));
                }
                key.temperature = Some(t);
            }
            _ => {
                if let Some(target) = Target::by_name(field) {
                    let x = ctx.number(v, field)?;
                    if let Err(e) = target.check(x) {
                        return Err(ctx.field_error(v, field, "out of range", e.allowed));
                    }
                    key.numbers.push((target, x));
                } else if let Some(choice) = DomeChoice::by_name(field) {
                    key.discrete.push(parse_choice(ctx, v, choice)?);
                } else {
                    return Err(ShowError::Field {
                        file: ctx.file.to_string(),
                        line: ctx.line(name),
                        field: field.to_string(),
                        value: ctx.text[v.span()].to_string(),
                        reason: "unknown field in [[key]]",
                        allowed: known_key_fields(),
                    });
                }
            }
        }
    }
    if !has_t {
        return Err(ShowError::Field {
            file: ctx.file.to_string(),
            line,
            field: "t".into(),
            value: "(missing)".into(),
            reason: "every [[key]] needs its show time",
            allowed: ">= 0 seconds".into(),
        });
    }
    Ok(key)
}

/// `explore`: an array of 2 ..= 6 numbers (δ) or of 2 ..= 6 strings (presets), or
/// `false`.
fn parse_explore(ctx: &Ctx<'_>, v: &Spanned<DeValue<'_>>) -> Result<ExploreKey, ShowError> {
    use crate::sim::ensemble::{MAX_RUNS, MIN_RUNS, check_delta};
    if v.get_ref().as_bool() == Some(false) {
        return Ok(ExploreKey::Off);
    }
    let wrong = |reason| ctx.field_error(v, "explore", reason, EXPLORE_ALLOWED);
    let items = v.get_ref().as_array().ok_or_else(|| wrong("wrong type"))?;
    if !(MIN_RUNS..=MAX_RUNS).contains(&items.len()) {
        return Err(wrong("the explorer compares 2 ..= 6 runs"));
    }
    if items.iter().all(|i| i.get_ref().as_str().is_some()) {
        let names = items
            .iter()
            .map(|i| ctx.string(i, "explore"))
            .collect::<Result<_, _>>()?;
        return Ok(ExploreKey::Presets(names));
    }
    let mut deltas = Vec::with_capacity(items.len());
    for item in items.iter() {
        let d = ctx
            .number(item, "explore")
            .map_err(|_| wrong("mixed or wrong types"))?;
        if check_delta(d).is_err() {
            return Err(ctx.field_error(item, "explore", "δ out of range", EXPLORE_ALLOWED));
        }
        deltas.push(d);
    }
    Ok(ExploreKey::Deltas(deltas))
}

/// The value of a discrete field: a TOML boolean for a switch, else one of the enum's
/// names.
fn parse_choice(
    ctx: &Ctx<'_>,
    v: &Spanned<DeValue<'_>>,
    choice: DomeChoice,
) -> Result<ChoiceValue, ShowError> {
    let field = choice.name();
    let wrong = |reason| ctx.field_error(v, field, reason, choice.allowed_words());
    if choice.is_switch() {
        let on = v.get_ref().as_bool().ok_or_else(|| wrong("wrong type"))?;
        choice.switch(on).ok_or_else(|| wrong("wrong type"))
    } else {
        let name = ctx.string(v, field)?;
        choice.parse(&name).ok_or_else(|| wrong("unknown value"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse(text, "test.toml").unwrap_err().to_string()
    }

    #[test]
    fn errors_name_file_line_field_value_and_range() {
        let e = err("[[key]]\nt = 0\n\n[[key]]\nt = 2\ntilt_deg = 95\n");
        assert_eq!(
            e,
            "test.toml:6: `tilt_deg` = 95: out of range (allowed: -90..=90)"
        );
        let e = err("[[key]]\nt = 1\n[[key]]\nt = 1\n");
        assert!(
            e.starts_with("test.toml:4: `t` = 1: times must increase"),
            "{e}"
        );
        let e = err("[[key]]\nt = 0\nheadng_deg = 3\n");
        assert!(
            e.starts_with("test.toml:3: `headng_deg` = 3: unknown field"),
            "{e}"
        );
        assert!(e.contains("heading_deg"), "lists the known fields: {e}");
        let e = err("[[key]]\nt = 0\nexposure = \"bright\"\n");
        assert!(
            e.starts_with("test.toml:3: `exposure` = \"bright\": wrong type"),
            "{e}"
        );
        let e = err("title = \"x\"\nspeed = 3\n[[key]]\nt = 0\n");
        assert!(
            e.starts_with("test.toml:2: `speed` = 3: unknown field"),
            "{e}"
        );
        let e = err("[[key]]\nt = 0\ncolormap = \"jet\"\n");
        assert!(e.contains("`colormap` = \"jet\": unknown value"), "{e}");
        let e = err("[[key]]\nt = 0\n[[key]]\nfade = 0\n");
        assert!(e.starts_with("test.toml:3: `t` = (missing)"), "{e}");
        let e = err("[[key]]\nt = 0\ntime_scale = -1\n");
        assert!(e.contains("(allowed: 0..=1000)"), "{e}");
        let e = err("[[key]\nt = 0\n");
        assert!(e.starts_with("test.toml:1:"), "{e}");
    }

    #[test]
    fn a_full_key_parses() {
        let s = parse(
            "title = \"T\"\npreset = \"two-arms\"\nset = [\"simulation.grid=32\"]\nease = \"smooth\"\n\
             [[key]]\nt = 0\nfade = 0\nview_axis = \"face-on\"\nlog_scaling = true\n\
             [[key]]\nt = 2.5\nease = \"step\"\nrestart = true\ntemperature = 0.2\ncaption = \"hi\"\n",
            "f",
        )
        .unwrap();
        assert_eq!(s.title.as_deref(), Some("T"));
        assert_eq!(s.sets, ["simulation.grid=32"]);
        assert_eq!(s.keys.len(), 2);
        assert_eq!(s.keys[0].ease, Ease::Smooth);
        assert_eq!(s.keys[1].ease, Ease::Step);
        assert_eq!(s.keys[1].line, 11);
        assert!(s.keys[1].restart);
        assert_eq!(s.keys[1].temperature, Some(0.2));
        assert_eq!(s.keys[0].discrete.len(), 2);
    }

    /// `explore` takes 2 ..= 6 δ or presets, or false; anything else is refused with
    /// its line, value and what is allowed.
    #[test]
    fn explore_keys_parse_and_bad_ones_are_refused() {
        let s = parse(
            "[[key]]\nt = 0\nexplore = [0.1, 0.5]\n[[key]]\nt = 1\nexplore = [\"a\", \"b\", \"c\"]\n\
             [[key]]\nt = 2\nexplore = false\n",
            "f",
        )
        .unwrap();
        assert_eq!(s.keys[0].explore, Some(ExploreKey::Deltas(vec![0.1, 0.5])));
        assert_eq!(s.keys[0].explore_line, 3);
        assert_eq!(
            s.keys[1].explore,
            Some(ExploreKey::Presets(vec![
                "a".into(),
                "b".into(),
                "c".into()
            ]))
        );
        assert_eq!(s.keys[2].explore, Some(ExploreKey::Off));
        assert!(s.keys.iter().all(Key::restarts));
        let e = err("[[key]]\nt = 0\nexplore = [0.1]\n");
        assert_eq!(
            e,
            "test.toml:3: `explore` = [0.1]: the explorer compares 2 ..= 6 runs \
             (allowed: 2 ..= 6 δ values (each 0 ..= 10), 2 ..= 6 preset names, or false)"
        );
        let e = err("[[key]]\nt = 0\nexplore = [0.1, 11]\n");
        assert!(
            e.starts_with("test.toml:3: `explore` = 11: δ out of range"),
            "{e}"
        );
        let e = err("[[key]]\nt = 0\nexplore = [0.1, \"two-arms\"]\n");
        assert!(e.contains("mixed or wrong types"), "{e}");
        let e = err("[[key]]\nt = 0\nexplore = true\n");
        assert!(e.contains("`explore` = true: wrong type"), "{e}");
        let e = err("[[key]]\nt = 0\nexplore = [1, 2, 3, 4, 5, 6, 7]\n");
        assert!(e.contains("compares 2 ..= 6 runs"), "{e}");
    }
}
