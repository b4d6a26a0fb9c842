//! Authoring a show live (docs/shows.md "Authoring"): "Add key here" (the
//! current camera and look at the current show time), editing a key's time (times stay
//! strictly increasing), recording the operator's camera as keys at a chosen rate, and
//! saving the file atomically as TOML that [`super::parse::parse`] reads back to the
//! same timeline.

use std::io::Write;
use std::path::Path;

use super::fields::Target;
use super::live::LiveShow;
use super::parse::{ExploreKey, Key, ShowFile, parse};
use super::timeline::{AngleArc, Ease};
use crate::render::DomeSettings;
use crate::render::settings::{ChoiceValue, DomeChoice, DomeNumber};

/// The camera fields a recording writes (the "camera" of "Add key here" too).
pub const CAMERA_FIELDS: [DomeNumber; 5] = [
    DomeNumber::OrbitYawDeg,
    DomeNumber::OrbitPitchDeg,
    DomeNumber::DistanceBoxSides,
    DomeNumber::HeadingDeg,
    DomeNumber::TiltDeg,
];

/// Recording rates offered, keys per show second.
pub const RECORD_RATES: std::ops::RangeInclusive<f64> = 1.0..=10.0;

/// Why an edit or a save was refused.
#[derive(Debug, thiserror::Error)]
pub enum AuthorError {
    /// A key time that would not keep the times strictly increasing (or is negative).
    #[error("key {index}: t = {t_s}: {reason} (allowed: {allowed})")]
    KeyTime {
        /// The key.
        index: usize,
        /// The time asked for.
        t_s: f64,
        /// What is wrong.
        reason: &'static str,
        /// The allowed range.
        allowed: String,
    },
    /// No such key.
    #[error("key {0}: no such key")]
    NoKey(usize),
    /// A recording rate out of range.
    #[error("recording rate {0} keys/s: out of range (allowed: 1..=10)")]
    Rate(f64),
    /// The text written would not read back (a value out of range).
    #[error("{path}: the show would not read back ({reason}); nothing written")]
    NotReadable {
        /// The file.
        path: String,
        /// The parser's message.
        reason: String,
    },
    /// Writing failed; the old file is intact.
    #[error("{path}: {source}; the old file is unchanged")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
}

/// A recording of the camera: one key every `1 / rate` show seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recording {
    /// Keys per show second (1..=10).
    pub rate_per_s: f64,
    /// The show time of the next key.
    pub next_s: f64,
}

fn empty_key(t_s: f64) -> Key {
    Key {
        t_s,
        line: 0,
        ease: Ease::Linear,
        arc: AngleArc::Auto,
        numbers: Vec::new(),
        discrete: Vec::new(),
        restart: false,
        preset: None,
        preset_line: 0,
        temperature: None,
        caption: None,
        explore: None,
        explore_line: 0,
    }
}

impl LiveShow {
    /// Sets `target` to `value` in the key at `t_s` (a new key where none is).
    fn set_at(&mut self, t_s: f64, values: &[(Target, f64)], discrete: &[ChoiceValue]) {
        let keys = &mut self.show.file.keys;
        let i = keys.partition_point(|k| k.t_s < t_s);
        if keys.get(i).is_none_or(|k| k.t_s != t_s) {
            keys.insert(i, empty_key(t_s));
            self.presets.keys.insert(i, None);
            self.presets.explores.insert(i, None);
        }
        let key = &mut keys[i];
        for &(target, v) in values {
            match key.numbers.iter_mut().find(|(t, _)| *t == target) {
                Some(slot) => slot.1 = v,
                None => key.numbers.push((target, v)),
            }
        }
        for &v in discrete {
            match key.discrete.iter_mut().find(|g| g.field() == v.field()) {
                Some(slot) => *slot = v,
                None => key.discrete.push(v),
            }
        }
        self.dirty = true;
        self.rebuild();
    }

    /// "Add key here": the current camera and look (every numeric dome field but the
    /// fade, every discrete one but the projection) at the current show time, merged
    /// into the key at that time if there is one. Returns the key's index.
    pub fn add_key_here(&mut self, dome: &DomeSettings) -> usize {
        let t = self.clock.time_s;
        let numbers: Vec<(Target, f64)> = DomeNumber::ALL
            .iter()
            .filter(|&&f| f != DomeNumber::Fade)
            .map(|&f| (Target::Dome(f), f64::from(f.get(dome))))
            .collect();
        let discrete: Vec<ChoiceValue> = DomeChoice::ALL
            .iter()
            .filter(|&&f| f != DomeChoice::Projection)
            .map(|f| f.get(dome))
            .collect();
        self.set_at(t, &numbers, &discrete);
        self.show.file.keys.partition_point(|k| k.t_s < t)
    }

    /// Moves key `index` to `t_s`, which must lie strictly between its neighbours'
    /// times (and be >= 0): the order of keys never changes.
    pub fn set_key_time(&mut self, index: usize, t_s: f64) -> Result<(), AuthorError> {
        let keys = &self.show.file.keys;
        if index >= keys.len() {
            return Err(AuthorError::NoKey(index));
        }
        let low = index.checked_sub(1).map(|i| keys[i].t_s);
        let high = keys.get(index + 1).map(|k| k.t_s);
        let allowed = match (low, high) {
            (None, None) => ">= 0".to_string(),
            (Some(l), None) => format!("> {l}"),
            (None, Some(h)) => format!("0 ..< {h}"),
            (Some(l), Some(h)) => format!("> {l} and < {h}"),
        };
        let bad = |reason| AuthorError::KeyTime {
            index,
            t_s,
            reason,
            allowed: allowed.clone(),
        };
        if !(t_s.is_finite() && t_s >= 0.0) {
            return Err(bad("a key's time is >= 0 seconds"));
        }
        if low.is_some_and(|l| t_s <= l) || high.is_some_and(|h| t_s >= h) {
            return Err(bad("times must increase strictly from key to key"));
        }
        self.show.file.keys[index].t_s = t_s;
        self.dirty = true;
        self.rebuild();
        Ok(())
    }

    /// Starts recording the camera at `rate_per_s` keys per show second, from now.
    pub fn start_recording(&mut self, rate_per_s: f64) -> Result<(), AuthorError> {
        if !(rate_per_s.is_finite() && RECORD_RATES.contains(&rate_per_s)) {
            return Err(AuthorError::Rate(rate_per_s));
        }
        self.recording = Some(Recording {
            rate_per_s,
            next_s: self.clock.time_s,
        });
        Ok(())
    }

    /// Stops recording.
    pub fn stop_recording(&mut self) {
        self.recording = None;
    }

    /// While recording: a camera key at the current show time when it has reached the
    /// next recording time (call once per frame, after the operator's input). Returns
    /// whether a key was written.
    pub fn record(&mut self, dome: &DomeSettings) -> bool {
        let Some(r) = self.recording else {
            return false;
        };
        let t = self.clock.time_s;
        if t < r.next_s {
            return false;
        }
        let values: Vec<(Target, f64)> = CAMERA_FIELDS
            .iter()
            .map(|&f| (Target::Dome(f), f64::from(f.get(dome))))
            .collect();
        self.set_at(t, &values, &[]);
        // The next key one period on (a slow frame never writes a burst).
        let period = 1.0 / r.rate_per_s;
        self.recording = Some(Recording {
            rate_per_s: r.rate_per_s,
            next_s: (r.next_s + period).max(t + 0.5 * period),
        });
        true
    }

    /// Saves the show to `path` atomically: the text is checked to read back first,
    /// then written to a temporary file in the same folder, flushed to disk and renamed
    /// over the old file. On any failure the old file is left as it was.
    pub fn save(&mut self, path: &Path) -> Result<(), AuthorError> {
        let text = to_toml(&self.show.file);
        let shown = path.display().to_string();
        parse(&text, &shown).map_err(|e| AuthorError::NotReadable {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        write_atomic(path, text.as_bytes()).map_err(|source| AuthorError::Io {
            path: shown,
            source,
        })?;
        self.path = Some(path.to_path_buf());
        self.dirty = false;
        Ok(())
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file name"))?
        .to_string_lossy()
        .into_owned();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn quote(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The show file as TOML (every key with its own `ease` and `arc`, so no default is
/// needed to read it back).
pub fn to_toml(file: &ShowFile) -> String {
    let mut out = String::new();
    if let Some(t) = &file.title {
        out.push_str(&format!("title = {}\n", quote(t)));
    }
    if let Some(p) = &file.preset {
        out.push_str(&format!("preset = {}\n", quote(p)));
    }
    if !file.sets.is_empty() {
        let items: Vec<String> = file.sets.iter().map(|s| quote(s)).collect();
        out.push_str(&format!("set = [{}]\n", items.join(", ")));
    }
    for k in &file.keys {
        out.push_str(&format!("\n[[key]]\nt = {:?}\n", k.t_s));
        let ease: &str = k.ease.into();
        out.push_str(&format!("ease = \"{ease}\"\n"));
        let arc: &str = k.arc.into();
        out.push_str(&format!("arc = \"{arc}\"\n"));
        for (target, v) in &k.numbers {
            out.push_str(&format!("{} = {v:?}\n", target.name()));
        }
        for v in &k.discrete {
            out.push_str(&format!("{} = {}\n", v.field().name(), v.to_toml()));
        }
        if k.restart {
            out.push_str("restart = true\n");
        }
        if let Some(p) = &k.preset {
            out.push_str(&format!("preset = {}\n", quote(p)));
        }
        if let Some(t) = k.temperature {
            out.push_str(&format!("temperature = {t:?}\n"));
        }
        if let Some(c) = &k.caption {
            out.push_str(&format!("caption = {}\n", quote(c)));
        }
        match &k.explore {
            Some(ExploreKey::Deltas(d)) => {
                let items: Vec<String> = d.iter().map(|v| format!("{v:?}")).collect();
                out.push_str(&format!("explore = [{}]\n", items.join(", ")));
            }
            Some(ExploreKey::Presets(p)) => {
                let items: Vec<String> = p.iter().map(|v| quote(v)).collect();
                out.push_str(&format!("explore = [{}]\n", items.join(", ")));
            }
            Some(ExploreKey::Off) => out.push_str("explore = false\n"),
            None => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::{Base, Show};
    use super::*;

    fn live(text: &str) -> LiveShow {
        super::super::live::test_live(text)
    }

    const SHOW: &str = "title = \"Tour \\\"δ\\\"\"\nset = [\"simulation.grid=16\"]\nease = \"smooth\"\n\
        [[key]]\nt = 0\nfade = 0\ntime_scale = 0.25\norbit_yaw_deg = 30\ncaption = \"δ = 0.1\"\n\
        [[key]]\nt = 1.5\nease = \"step\"\narc = \"literal\"\nfade = 1\nlog_scaling = true\n\
        view_axis = \"face-on\"\ntemperature = 0.3\ncaption_az_deg = 270\n\
        [[key]]\nt = 4.125\norbit_yaw_deg = 390\nrestart = true\npreset = \"cold-collapse\"\n\
        caption = \"\"\n";

    fn without_lines(f: &ShowFile) -> Vec<Key> {
        f.keys
            .iter()
            .map(|k| Key {
                line: 0,
                preset_line: 0,
                explore_line: 0,
                ..k.clone()
            })
            .collect()
    }

    /// The written TOML reads back to the same keys and the same timeline (every value
    /// sampled at many show times is identical, not merely close: f64 values are
    /// written in their shortest round-trip form).
    #[test]
    fn saved_toml_reads_back_to_the_same_timeline() {
        let a = parse(SHOW, "a.toml").unwrap();
        let text = to_toml(&a);
        let b = parse(&text, "b.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(a.title, b.title);
        assert_eq!(a.sets, b.sets);
        assert_eq!(without_lines(&a), without_lines(&b), "\n{text}");
        let (sa, sb) = (Show::new(a, Base::default()), Show::new(b, Base::default()));
        for i in 0..=100 {
            let t = f64::from(i) * 0.05;
            assert_eq!(sa.sample(t), sb.sample(t), "t = {t}");
        }
    }

    /// `explore` (δ values, presets, off) is written back as it was read.
    #[test]
    fn explore_keys_read_back() {
        let text = "[[key]]\nt = 0\nexplore = [0.1, 0.3, 0.5, 0.8]\n\
                    [[key]]\nt = 2\nexplore = [\"two-arms\", \"my cloud.toml\"]\n\
                    [[key]]\nt = 4\nexplore = false\n";
        let a = parse(text, "a.toml").unwrap();
        let back = to_toml(&a);
        let b = parse(&back, "b.toml").unwrap_or_else(|e| panic!("{e}\n{back}"));
        assert_eq!(without_lines(&a), without_lines(&b), "\n{back}");
    }

    /// Key times stay strictly increasing: a time at or past a neighbour is refused
    /// with the allowed range, and nothing changes.
    #[test]
    fn key_times_are_edited_only_between_their_neighbours() {
        let mut s = live(SHOW);
        let e = s.set_key_time(1, 4.125).unwrap_err().to_string();
        assert_eq!(
            e,
            "key 1: t = 4.125: times must increase strictly from key to key (allowed: > 0 and < 4.125)"
        );
        assert!(s.set_key_time(0, -1.0).is_err());
        assert!(s.set_key_time(9, 1.0).is_err());
        assert!(!s.dirty, "refused edits change nothing");
        s.set_key_time(1, 2.0).unwrap();
        assert_eq!(s.show.file.keys[1].t_s, 2.0);
        assert!(s.dirty);
        assert_eq!(
            s.show.sample(2.0).settings.fade,
            1.0,
            "the timeline follows"
        );
        s.set_key_time(2, 10.0).unwrap();
        assert_eq!(s.show.duration_s(), 10.0);
    }

    /// "Add key here" stores the camera and look at the show time (merged into a key
    /// there); recording writes camera keys at the chosen rate.
    #[test]
    fn add_key_here_and_record() {
        let mut s = live(SHOW);
        let mut dome = DomeSettings {
            orbit_pitch_deg: 42.0,
            colormap: crate::render::Colormap::Viridis,
            ..DomeSettings::default()
        };
        s.clock.time_s = 3.0;
        let i = s.add_key_here(&dome);
        assert_eq!(i, 2);
        assert_eq!(s.show.file.keys.len(), 4);
        assert_eq!(s.presets.keys.len(), 4, "presets stay aligned with keys");
        let f = s.show.sample(3.0);
        assert_eq!(f.settings.orbit_pitch_deg, 42.0);
        assert_eq!(f.settings.colormap, crate::render::Colormap::Viridis);
        s.clock.time_s = 0.0;
        assert_eq!(s.add_key_here(&dome), 0, "merged into the key at 0");
        assert_eq!(s.show.file.keys.len(), 4);
        assert_eq!(s.show.file.keys[0].caption.as_deref(), Some("δ = 0.1"));

        assert!(s.start_recording(20.0).is_err());
        s.clock.time_s = 5.0;
        s.start_recording(4.0).unwrap();
        let mut written = 0;
        for frame in 0..60 {
            // 60 frames of 1/30 s: two show seconds at 4 keys/s.
            s.clock.time_s = 5.0 + f64::from(frame) / 30.0;
            dome.orbit_yaw_deg = frame as f32;
            written += usize::from(s.record(&dome));
        }
        s.stop_recording();
        assert_eq!(written, 8, "4 keys per show second over 2 s");
        let recorded: Vec<f64> = s
            .show
            .file
            .keys
            .iter()
            .filter(|k| k.t_s >= 5.0)
            .map(|k| k.t_s)
            .collect();
        assert_eq!(recorded.len(), 8);
        assert!(recorded.windows(2).all(|w| w[1] > w[0]));
        let text = to_toml(&s.show.file);
        assert!(parse(&text, "r.toml").is_ok(), "{text}");
    }

    /// Saving writes through a temporary file and a rename; a failed save (a folder
    /// that does not exist) leaves nothing behind and reports the path.
    #[test]
    fn save_is_atomic_and_reads_back() {
        let dir = std::env::temp_dir().join(format!("vplanet-author-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("show.toml");
        std::fs::write(&path, "old").unwrap();
        let mut s = live(SHOW);
        s.dirty = true;
        s.save(&path).unwrap();
        assert!(!s.dirty);
        let back = parse(&std::fs::read_to_string(&path).unwrap(), "x").unwrap();
        assert_eq!(without_lines(&back), without_lines(&s.show.file));
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(names.len(), 1, "no temporary file left");
        let e = s.save(&dir.join("missing").join("show.toml")).unwrap_err();
        assert!(e.to_string().contains("the old file is unchanged"), "{e}");
        assert_eq!(
            parse(&std::fs::read_to_string(&path).unwrap(), "x")
                .unwrap()
                .keys
                .len(),
            3
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
