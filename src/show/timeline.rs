//! The show's timeline as functions of show time: every field's value (held, eased
//! between the keys that set it, the base value before its first key), and the
//! simulation time reached, ∫ time_scale ds from the last restart.

use super::fields::Target;
use super::parse::ShowFile;
use crate::render::DomeSettings;
use crate::render::settings::{ChoiceValue, DomeNumber};

/// How a value moves over the segment that starts at a key.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantArray,
)]
#[strum(serialize_all = "snake_case")]
pub enum Ease {
    /// Constant rate.
    #[default]
    Linear,
    /// Smoothstep 3u² − 2u³: starts and stops at rest.
    Smooth,
    /// Holds the start value and jumps at the next key that sets the field.
    Step,
}

impl Ease {
    /// Eased fraction of a segment at `u` in [0, 1].
    pub fn apply(self, u: f64) -> f64 {
        match self {
            Ease::Linear => u,
            Ease::Smooth => u * u * (3.0 - 2.0 * u),
            Ease::Step => {
                if u >= 1.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// ∫₀ᵘ apply(s) ds (for the simulation time under an eased time scale).
    pub fn integral(self, u: f64) -> f64 {
        match self {
            Ease::Linear => 0.5 * u * u,
            Ease::Smooth => u * u * u - 0.5 * u * u * u * u,
            Ease::Step => 0.0,
        }
    }
}

/// How an angle segment from `a` to `b` is travelled (docs/shows.md, "Angles").
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantArray,
)]
#[strum(serialize_all = "snake_case")]
pub enum AngleArc {
    /// Literally when |b − a| >= 360 (the author wrote at least a whole turn: the
    /// values wind on purpose), else by the shortest arc.
    #[default]
    Auto,
    /// Always the shortest arc (a change of less than a half turn either way).
    Shortest,
    /// Always literally, b − a degrees (0 -> 270 is three quarters of a turn).
    Literal,
}

impl AngleArc {
    /// The signed change of an angle segment from `a` to `b`, degrees.
    pub fn delta(self, a: f64, b: f64) -> f64 {
        let d = b - a;
        let shortest = || {
            let r = d.rem_euclid(360.0);
            if r > 180.0 { r - 360.0 } else { r }
        };
        match self {
            AngleArc::Literal => d,
            AngleArc::Shortest => shortest(),
            AngleArc::Auto if d.abs() >= 360.0 => d,
            AngleArc::Auto => shortest(),
        }
    }
}

/// One key's value of a track.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Point {
    t_s: f64,
    value: f64,
    ease: Ease,
    arc: AngleArc,
}

/// The keys that set one numeric value, by time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Track {
    points: Vec<Point>,
    angle: bool,
}

impl Track {
    /// The value at show time `t_s`: `base` before the first key, held after the last,
    /// eased between two keys with the ease (and arc rule) of the earlier one.
    pub fn value(&self, base: f64, t_s: f64) -> f64 {
        let i = self.points.partition_point(|p| p.t_s <= t_s);
        if i == 0 {
            return base;
        }
        let p = self.points[i - 1];
        let Some(q) = self.points.get(i) else {
            return p.value;
        };
        let u = ((t_s - p.t_s) / (q.t_s - p.t_s)).clamp(0.0, 1.0);
        p.value + self.delta(p, *q) * p.ease.apply(u)
    }

    fn delta(&self, p: Point, q: Point) -> f64 {
        if self.angle {
            p.arc.delta(p.value, q.value)
        } else {
            q.value - p.value
        }
    }

    /// ∫₀^t value(s) ds, exact for the three eases.
    pub fn integral(&self, base: f64, t_s: f64) -> f64 {
        let mut sum = 0.0;
        let mut from = 0.0;
        let mut level = base;
        for (i, p) in self.points.iter().enumerate() {
            if t_s <= p.t_s {
                return sum + level * (t_s - from).max(0.0);
            }
            sum += level * (p.t_s - from).max(0.0);
            from = p.t_s;
            level = p.value;
            if let Some(q) = self.points.get(i + 1) {
                let span = q.t_s - p.t_s;
                let u = ((t_s - p.t_s) / span).min(1.0);
                let seg = p.value * u * span + self.delta(*p, *q) * span * p.ease.integral(u);
                sum += seg;
                if u < 1.0 {
                    return sum;
                }
                from = q.t_s;
                level = q.value;
            }
        }
        sum + level * (t_s - from).max(0.0)
    }
}

/// A caption on the dome at one show time.
#[derive(Clone, Debug, PartialEq)]
pub struct Caption {
    /// The text.
    pub text: String,
    /// Altitude of its centre above the dome's horizon, degrees.
    pub alt_deg: f64,
    /// Azimuth of its centre from the front towards the audience's right, degrees.
    pub az_deg: f64,
    /// Opacity, 0..=1 (also multiplied by the dome's `fade` when drawn).
    pub opacity: f64,
    /// Capital-letter height on the sky, degrees (`caption_size_deg`, default 3).
    pub size_deg: f64,
}

impl Caption {
    /// The renderer's caption (dome-fixed; `render::caption`), for the export and the
    /// live show alike.
    pub fn spec(&self) -> crate::render::CaptionSpec {
        crate::render::CaptionSpec {
            text: self.text.clone(),
            alt_deg: self.alt_deg as f32,
            az_deg: self.az_deg as f32,
            size_deg: self.size_deg as f32,
            opacity: self.opacity as f32,
            frame: crate::render::CaptionFrame::Dome,
        }
    }
}

/// Everything the show decides at one show time.
#[derive(Clone, Debug, PartialEq)]
pub struct ShowFrame {
    /// Show time, seconds.
    pub show_time_s: f64,
    /// The dome settings (including `fade`).
    pub settings: DomeSettings,
    /// Simulation time per show second.
    pub time_scale: f64,
    /// The caption, where one is set and not cleared.
    pub caption: Option<Caption>,
    /// The restart epoch: 0 before the first restart, +1 at each.
    pub run: usize,
    /// Simulation time reached: ∫ time_scale ds since the last restart (or show start).
    pub sim_time: f64,
}

/// The defaults of the show's values before their first key.
#[derive(Clone, Debug, PartialEq)]
pub struct Base {
    /// Dome settings (the `--dome` file's, or the defaults).
    pub settings: DomeSettings,
    /// Simulation time per show second (`--time-scale`, default 1).
    pub time_scale: f64,
    /// Caption placement before a key sets it: altitude (default 30°).
    pub caption_alt_deg: f64,
    /// Caption azimuth (default 0, the front).
    pub caption_az_deg: f64,
    /// Caption opacity (default 1).
    pub caption_opacity: f64,
    /// Caption capital height, degrees (default
    /// [`crate::render::caption::DEFAULT_CAPTION_SIZE_DEG`]).
    pub caption_size_deg: f64,
}

impl Default for Base {
    fn default() -> Self {
        Self {
            settings: DomeSettings::default(),
            time_scale: 1.0,
            caption_alt_deg: 30.0,
            caption_az_deg: 0.0,
            caption_opacity: 1.0,
            caption_size_deg: f64::from(crate::render::caption::DEFAULT_CAPTION_SIZE_DEG),
        }
    }
}

/// A show ready to sample: the file's keys as tracks over a [`Base`].
#[derive(Clone, Debug, PartialEq)]
pub struct Show {
    /// The parsed file.
    pub file: ShowFile,
    /// Values before their first key.
    pub base: Base,
    tracks: Vec<(Target, Track)>,
    /// Every value a key gives a discrete field, as (key time, value) by time (each
    /// field's values in the order of its keys).
    discrete: Vec<(f64, ChoiceValue)>,
    captions: Vec<(f64, String)>,
    restarts: Vec<f64>,
}

impl Show {
    /// Builds the tracks of `file` over `base`.
    pub fn new(file: ShowFile, base: Base) -> Self {
        let mut tracks: Vec<(Target, Track)> = Vec::new();
        let mut discrete = Vec::new();
        let mut captions = Vec::new();
        let mut restarts = Vec::new();
        for key in &file.keys {
            for &(target, value) in &key.numbers {
                let point = Point {
                    t_s: key.t_s,
                    value,
                    ease: key.ease,
                    arc: key.arc,
                };
                match tracks.iter_mut().find(|(t, _)| *t == target) {
                    Some((_, track)) => track.points.push(point),
                    None => tracks.push((
                        target,
                        Track {
                            points: vec![point],
                            angle: target.is_angle(),
                        },
                    )),
                }
            }
            for &v in &key.discrete {
                discrete.push((key.t_s, v));
            }
            if let Some(c) = &key.caption {
                captions.push((key.t_s, c.clone()));
            }
            if key.restarts() {
                restarts.push(key.t_s);
            }
        }
        tracks.sort_by_key(|(t, _)| *t);
        Self {
            file,
            base,
            tracks,
            discrete,
            captions,
            restarts,
        }
    }

    /// The show's length: the last key's time, seconds.
    pub fn duration_s(&self) -> f64 {
        self.file.keys.last().map_or(0.0, |k| k.t_s)
    }

    fn track(&self, target: Target) -> Option<&Track> {
        self.tracks
            .iter()
            .find(|(t, _)| *t == target)
            .map(|(_, tr)| tr)
    }

    fn number(&self, target: Target, base: f64, t_s: f64) -> f64 {
        self.track(target).map_or(base, |tr| tr.value(base, t_s))
    }

    /// Simulation time per show second at `t_s`.
    pub fn time_scale(&self, t_s: f64) -> f64 {
        self.number(Target::TimeScale, self.base.time_scale, t_s)
    }

    /// ∫₀^t time_scale ds (across restarts).
    fn cumulative_sim_time(&self, t_s: f64) -> f64 {
        match self.track(Target::TimeScale) {
            Some(tr) => tr.integral(self.base.time_scale, t_s),
            None => self.base.time_scale * t_s,
        }
    }

    /// The restart epoch at `t_s` and the show time it began (0 for the first).
    pub fn run_at(&self, t_s: f64) -> (usize, f64) {
        let n = self.restarts.partition_point(|&r| r <= t_s);
        (n, if n == 0 { 0.0 } else { self.restarts[n - 1] })
    }

    /// Simulation time reached at show time `t_s`: ∫ time_scale ds from the last
    /// restart at or before `t_s` (from 0 without one).
    pub fn sim_time(&self, t_s: f64) -> f64 {
        let (_, since) = self.run_at(t_s);
        (self.cumulative_sim_time(t_s) - self.cumulative_sim_time(since)).max(0.0)
    }

    /// Everything the show decides at show time `t_s`.
    pub fn sample(&self, t_s: f64) -> ShowFrame {
        let mut settings = self.base.settings.clone();
        for &f in DomeNumber::ALL {
            let base = f64::from(f.get(&settings));
            let v = self.number(Target::Dome(f), base, t_s);
            f.set(&mut settings, v as f32);
        }
        // Keys are by time, so the last value at or before `t_s` is written last.
        let n = self.discrete.partition_point(|(t, _)| *t <= t_s);
        for (_, v) in &self.discrete[..n] {
            v.apply(&mut settings);
        }
        let n = self.captions.partition_point(|(t, _)| *t <= t_s);
        let caption = (n > 0 && !self.captions[n - 1].1.is_empty()).then(|| Caption {
            text: self.captions[n - 1].1.clone(),
            alt_deg: self.number(Target::CaptionAlt, self.base.caption_alt_deg, t_s),
            az_deg: self.number(Target::CaptionAz, self.base.caption_az_deg, t_s),
            opacity: self.number(Target::CaptionOpacity, self.base.caption_opacity, t_s),
            size_deg: self.number(Target::CaptionSize, self.base.caption_size_deg, t_s),
        });
        let (run, _) = self.run_at(t_s);
        ShowFrame {
            show_time_s: t_s,
            settings,
            time_scale: self.time_scale(t_s),
            caption,
            run,
            sim_time: self.sim_time(t_s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::parse::parse;
    use super::*;

    fn show(text: &str) -> Show {
        Show::new(parse(text, "t.toml").unwrap(), Base::default())
    }

    const EPS: f64 = 1e-9; // f64 arithmetic on a handful of operations

    /// Before its first key a field has the base value; it is eased between the keys
    /// that set it (keys setting other fields in between do not matter); after its last
    /// key it holds.
    #[test]
    fn base_before_eased_between_held_after() {
        let s = show(
            "[[key]]\nt = 0\nfade = 0\n[[key]]\nt = 1\nexposure = 2\n\
             [[key]]\nt = 2\nfade = 1\n[[key]]\nt = 4\nexposure = 4\n",
        );
        let f = |t: f64| s.sample(t).settings.fade;
        assert_eq!(f(0.0), 0.0);
        assert!(
            (f(0.5) - 0.25).abs() < 1e-6,
            "linear from 0 at t 0 to 1 at t 2"
        );
        assert_eq!(f(3.0), 1.0);
        let e = |t: f64| s.sample(t).settings.exposure;
        assert_eq!(
            e(0.5),
            DomeSettings::default().exposure,
            "base before its first key"
        );
        assert!((e(2.5) - 3.0).abs() < 1e-6);
        assert_eq!(e(9.0), 4.0, "holds after the last");
    }

    #[test]
    fn eases_smooth_and_step() {
        let s = show(
            "[[key]]\nt = 0\nease = \"smooth\"\ntilt_deg = 0\n[[key]]\nt = 1\nease = \"step\"\ntilt_deg = 80\n\
             [[key]]\nt = 3\ntilt_deg = 20\n",
        );
        let tilt = |t: f64| f64::from(s.sample(t).settings.tilt_deg);
        assert!(
            (tilt(0.25) - 80.0 * 0.15625).abs() < 1e-4,
            "smoothstep(1/4) = 5/32"
        );
        assert!((tilt(0.5) - 40.0).abs() < 1e-4);
        assert_eq!(tilt(2.99), 80.0, "a step holds to the next key");
        assert_eq!(tilt(3.0), 20.0);
    }

    /// Shortest arc by default; a whole turn or more winds; `arc` overrides.
    #[test]
    fn angles_shortest_unless_they_wind() {
        let s = show(
            "[[key]]\nt = 0\nheading_deg = 350\norbit_yaw_deg = 0\n\
             [[key]]\nt = 1\nheading_deg = 10\norbit_yaw_deg = 720\narc = \"literal\"\ncaption_az_deg = 0\n\
             [[key]]\nt = 2\ncaption_az_deg = 270\n",
        );
        let fr = s.sample(0.5);
        assert!(
            (f64::from(fr.settings.heading_deg) - 360.0).abs() < 1e-4,
            "350 -> 10 via 0"
        );
        assert!(
            (f64::from(fr.settings.orbit_yaw_deg) - 360.0).abs() < 1e-3,
            "two turns"
        );
        let s2 = show(
            "[[key]]\nt = 0\ncaption = \"x\"\ncaption_az_deg = 0\narc = \"literal\"\n[[key]]\nt = 1\ncaption_az_deg = 270\n",
        );
        let az = s2.sample(0.5).caption.unwrap().az_deg;
        assert!(
            (az - 135.0).abs() < EPS,
            "literal: three quarters of a turn"
        );
        let az = s.sample(0.5).caption;
        assert!(az.is_none(), "no caption text yet");
        assert_eq!(AngleArc::Auto.delta(0.0, 270.0), -90.0);
        assert_eq!(AngleArc::Auto.delta(0.0, 720.0), 720.0);
        assert_eq!(AngleArc::Auto.delta(0.0, 180.0), 180.0);
        assert_eq!(AngleArc::Auto.delta(0.0, -180.0), 180.0);
        assert_eq!(AngleArc::Shortest.delta(0.0, 720.0), 0.0);
    }

    /// Simulation time is ∫ time_scale ds: 1 per second before the first key, a
    /// linear ramp 1 -> 3 over [2, 4] adds 4, then 3 per second; reset at a restart.
    #[test]
    fn simulation_time_integrates_the_time_scale() {
        let s = show(
            "[[key]]\nt = 2\ntime_scale = 1\n[[key]]\nt = 4\ntime_scale = 3\n\
             [[key]]\nt = 6\n[[key]]\nt = 7\nrestart = true\n",
        );
        assert!((s.sim_time(1.0) - 1.0).abs() < EPS);
        assert!((s.sim_time(3.0) - (2.0 + 1.0 + 0.25 * 2.0)).abs() < EPS);
        assert!((s.sim_time(4.0) - 6.0).abs() < EPS);
        assert!((s.sim_time(6.5) - 13.5).abs() < EPS);
        assert_eq!(s.sim_time(7.0), 0.0, "the restart starts from 0");
        assert!((s.sim_time(8.0) - 3.0).abs() < EPS);
        assert_eq!(s.sample(8.0).run, 1);
        // Smooth ramp 0 -> 2 over [0, 1]: ∫ = 2 · (1 − 1/2) = 1; a freeze adds nothing.
        let s = show(
            "[[key]]\nt = 0\nease = \"smooth\"\ntime_scale = 0\n[[key]]\nt = 1\ntime_scale = 2\nease = \"step\"\n\
             [[key]]\nt = 2\ntime_scale = 0\nease = \"step\"\n[[key]]\nt = 3\ntime_scale = 5\n",
        );
        assert!((s.sim_time(1.0) - 1.0).abs() < EPS);
        assert!((s.sim_time(0.5) - 2.0 * (0.125 - 0.03125)).abs() < EPS);
        assert!(
            (s.sim_time(2.0) - 3.0).abs() < EPS,
            "step: 2 per second over [1, 2)"
        );
        assert!(
            (s.sim_time(3.0) - 3.0).abs() < EPS,
            "step: frozen until t = 3"
        );
        assert!((s.sim_time(3.5) - 5.5).abs() < EPS);
    }

    #[test]
    fn discrete_fields_and_captions_switch_at_their_key() {
        let s = show(
            "[[key]]\nt = 0\ncaption = \"one\"\ncaption_opacity = 0\n\
             [[key]]\nt = 1\nview_axis = \"face-on\"\ncaption_opacity = 1\n\
             [[key]]\nt = 2\ncaption = \"\"\n",
        );
        assert_eq!(
            s.sample(0.99).settings.view_axis,
            crate::render::ViewAxis::Orbit
        );
        assert_eq!(
            s.sample(1.0).settings.view_axis,
            crate::render::ViewAxis::FaceOn
        );
        let c = s.sample(0.5).caption.unwrap();
        assert_eq!(c.text, "one");
        assert!((c.opacity - 0.5).abs() < EPS, "fades with its keys");
        assert!(
            s.sample(2.0).caption.is_none(),
            "an empty caption clears it"
        );
    }
}
