//! The fields a show key may set: every numeric [`DomeSettings`] field by its own name
//! (checked by the settings' own `validate`, so the ranges are written once), the
//! show's own numbers (`time_scale`, caption placement, size and opacity), and the discrete
//! fields (enums and switches) that change at their key.

use serde::de::{DeserializeOwned, IntoDeserializer};

use crate::render::{CaptionSpec, DomeSettings};

/// Simulation time per show second: allowed range (0 freezes the simulation; the
/// upper bound keeps a typo from asking for days of simulation per frame).
pub const TIME_SCALE_RANGE: std::ops::RangeInclusive<f64> = 0.0..=1000.0;
/// The `temperature` action's range: `simulation.temperature`'s in `sim/config.rs`.
pub const TEMPERATURE_RANGE: std::ops::RangeInclusive<f64> = 0.0..=1e6;

/// Which value a numeric track drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    /// A numeric field of [`DomeSettings`] (index into [`DOME_FIELDS`]).
    Dome(usize),
    /// Simulation time per show second.
    TimeScale,
    /// Caption altitude above the dome's horizon, degrees.
    CaptionAlt,
    /// Caption azimuth from the front towards the audience's right, degrees.
    CaptionAz,
    /// Caption opacity, 0..=1.
    CaptionOpacity,
    /// Caption capital-letter height on the sky, degrees.
    CaptionSize,
}

/// A numeric field of [`DomeSettings`]: name, whether it is an angle (shortest arc),
/// and its accessors.
pub struct DomeField {
    /// The field's name in [`DomeSettings`] and in show files.
    pub name: &'static str,
    /// An angle that may wind: interpolated on the arc rule of docs/shows.md.
    pub angle: bool,
    /// Reads the field.
    pub get: fn(&DomeSettings) -> f32,
    /// Writes the field.
    pub set: fn(&mut DomeSettings, f32),
}

macro_rules! dome_fields {
    ($($name:ident: $angle:expr),* $(,)?) => {
        &[$(DomeField {
            name: stringify!($name),
            angle: $angle,
            get: |s| s.$name,
            set: |s, v| s.$name = v,
        }),*]
    };
}

/// Every numeric field of [`DomeSettings`].
pub const DOME_FIELDS: &[DomeField] = dome_fields!(
    aperture_deg: false,
    perspective_fov_deg: false,
    tilt_deg: false,
    heading_deg: true,
    orbit_yaw_deg: true,
    orbit_pitch_deg: false,
    distance_box_sides: false,
    exposure: false,
    range_high_percentile: false,
    range_decades: false,
    framing_radius_deg: false,
    gamma: false,
    sprite_size_deg: false,
    fade: false,
);

impl Target {
    /// The numeric target named `name` in a show file.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "time_scale" => Some(Target::TimeScale),
            "caption_alt_deg" => Some(Target::CaptionAlt),
            "caption_az_deg" => Some(Target::CaptionAz),
            "caption_opacity" => Some(Target::CaptionOpacity),
            "caption_size_deg" => Some(Target::CaptionSize),
            _ => DOME_FIELDS
                .iter()
                .position(|f| f.name == name)
                .map(Target::Dome),
        }
    }

    /// The name in show files.
    pub fn name(self) -> &'static str {
        match self {
            Target::Dome(i) => DOME_FIELDS[i].name,
            Target::TimeScale => "time_scale",
            Target::CaptionAlt => "caption_alt_deg",
            Target::CaptionAz => "caption_az_deg",
            Target::CaptionOpacity => "caption_opacity",
            Target::CaptionSize => "caption_size_deg",
        }
    }

    /// Whether the value is an angle interpolated on the arc rule.
    pub fn is_angle(self) -> bool {
        match self {
            Target::Dome(i) => DOME_FIELDS[i].angle,
            Target::CaptionAz => true,
            _ => false,
        }
    }

    /// `Err(allowed range in words)` when `value` is outside the target's range. Dome
    /// fields are checked by [`DomeSettings::validate`] itself.
    pub fn check(self, value: f64) -> Result<(), String> {
        let bad = |allowed: &str| Err(allowed.to_string());
        if !value.is_finite() {
            return bad(match self {
                Target::Dome(_) => "a finite number",
                _ => "a finite number",
            });
        }
        match self {
            Target::Dome(i) => {
                let mut s = DomeSettings::default();
                (DOME_FIELDS[i].set)(&mut s, value as f32);
                match s.validate() {
                    Ok(()) => Ok(()),
                    Err(e) => bad(e.allowed),
                }
            }
            Target::TimeScale if !TIME_SCALE_RANGE.contains(&value) => bad("0..=1000"),
            // The caption's ranges are the renderer's (`CaptionSpec::validate`).
            Target::CaptionAlt
            | Target::CaptionAz
            | Target::CaptionOpacity
            | Target::CaptionSize => {
                let mut spec = CaptionSpec::new("x", 0.0, 0.0);
                let v = value as f32;
                match self {
                    Target::CaptionAlt => spec.alt_deg = v,
                    Target::CaptionAz => spec.az_deg = v,
                    Target::CaptionOpacity => spec.opacity = v,
                    _ => spec.size_deg = v,
                }
                spec.validate().map_err(|e| e.allowed.to_string())
            }
            _ => Ok(()),
        }
    }
}

/// A field that switches at its key (enums and on/off switches of [`DomeSettings`]).
pub struct DiscreteField {
    /// The field's name.
    pub name: &'static str,
    /// The allowed values, in words.
    pub allowed: &'static str,
    /// Whether the value is a TOML boolean (otherwise a string).
    pub boolean: bool,
    /// Applies the value (`"true"`/`"false"` for booleans); `false` if it is not one of
    /// the allowed values.
    pub apply: fn(&mut DomeSettings, &str) -> bool,
}

fn set_enum<T: DeserializeOwned>(slot: &mut T, value: &str) -> bool {
    let de: serde::de::value::StrDeserializer<'_, serde::de::value::Error> =
        value.into_deserializer();
    match T::deserialize(de) {
        Ok(v) => {
            *slot = v;
            true
        }
        Err(_) => false,
    }
}

fn set_bool(slot: &mut bool, value: &str) -> bool {
    match value {
        "true" => *slot = true,
        "false" => *slot = false,
        _ => return false,
    }
    true
}

/// Every discrete field of [`DomeSettings`] a key may switch.
pub const DISCRETE_FIELDS: &[DiscreteField] = &[
    DiscreteField {
        name: "projection",
        allowed: "\"fisheye\" or \"perspective\"",
        boolean: false,
        apply: |s, v| set_enum(&mut s.projection, v),
    },
    DiscreteField {
        name: "look",
        allowed: "\"column-density\" or \"emission\"",
        boolean: false,
        apply: |s, v| set_enum(&mut s.look, v),
    },
    DiscreteField {
        name: "camera",
        allowed: "\"follow\" or \"box\"",
        boolean: false,
        apply: |s, v| set_enum(&mut s.camera, v),
    },
    DiscreteField {
        name: "view_axis",
        allowed: "\"orbit\", \"face-on\" or \"edge-on\"",
        boolean: false,
        apply: |s, v| set_enum(&mut s.view_axis, v),
    },
    DiscreteField {
        name: "color_quantity",
        allowed: "\"density\", \"speed\" or \"fixed\"",
        boolean: false,
        apply: |s, v| set_enum(&mut s.color_quantity, v),
    },
    DiscreteField {
        name: "colormap",
        allowed: "\"viridis\", \"magma\" or \"inferno\"",
        boolean: false,
        apply: |s, v| set_enum(&mut s.colormap, v),
    },
    DiscreteField {
        name: "log_scaling",
        allowed: "true or false",
        boolean: true,
        apply: |s, v| set_bool(&mut s.log_scaling, v),
    },
    DiscreteField {
        name: "adaptive_sprites",
        allowed: "true or false",
        boolean: true,
        apply: |s, v| set_bool(&mut s.adaptive_sprites, v),
    },
];

/// The discrete field named `name`.
pub fn discrete_by_name(name: &str) -> Option<(usize, &'static DiscreteField)> {
    DISCRETE_FIELDS
        .iter()
        .enumerate()
        .find(|(_, f)| f.name == name)
}

/// Every name a key accepts, for "unknown field" errors.
pub fn known_key_fields() -> String {
    let mut names: Vec<&str> = vec![
        "t",
        "ease",
        "arc",
        "restart",
        "preset",
        "temperature",
        "caption",
        "time_scale",
        "caption_alt_deg",
        "caption_az_deg",
        "caption_opacity",
        "caption_size_deg",
    ];
    names.extend(DOME_FIELDS.iter().map(|f| f.name));
    names.extend(DISCRETE_FIELDS.iter().map(|f| f.name));
    names.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table reads and writes the field it names (a typo in the macro would write
    /// another field).
    #[test]
    fn dome_fields_round_trip_by_name() {
        for f in DOME_FIELDS {
            let mut s = DomeSettings::default();
            (f.set)(&mut s, 0.75);
            assert_eq!((f.get)(&s), 0.75, "{}", f.name);
            let text = toml::to_string(&s).unwrap();
            assert!(
                text.lines().any(|l| l == format!("{} = 0.75", f.name)),
                "{} not written by its own name",
                f.name
            );
        }
    }

    /// Ranges come from `DomeSettings::validate`: tilt 91 and fade 1.5 refused with
    /// its words, heading 720 accepted (any finite angle).
    #[test]
    fn ranges_are_the_settings_own() {
        let tilt = Target::by_name("tilt_deg").unwrap();
        assert_eq!(tilt.check(91.0), Err("-90..=90".into()));
        assert_eq!(tilt.check(90.0), Ok(()));
        let fade = Target::by_name("fade").unwrap();
        assert_eq!(fade.check(1.5), Err("0..=1".into()));
        assert_eq!(Target::by_name("heading_deg").unwrap().check(720.0), Ok(()));
        assert!(Target::TimeScale.check(-1.0).is_err());
        assert!(Target::TimeScale.check(0.0).is_ok());
        let size = Target::by_name("caption_size_deg").unwrap();
        assert_eq!(size.check(31.0), Err("0.2..=30".into()));
        assert_eq!(size.check(3.0), Ok(()));
        assert_eq!(Target::CaptionAlt.check(-91.0), Err("-90..=90".into()));
        assert_eq!(Target::CaptionOpacity.check(1.01), Err("0..=1".into()));
    }

    #[test]
    fn enums_parse_their_kebab_names() {
        let mut s = DomeSettings::default();
        let (_, f) = discrete_by_name("view_axis").unwrap();
        assert!((f.apply)(&mut s, "face-on"));
        assert_eq!(s.view_axis, crate::render::ViewAxis::FaceOn);
        assert!(!(f.apply)(&mut s, "sideways"));
        let (_, f) = discrete_by_name("colormap").unwrap();
        assert!((f.apply)(&mut s, "viridis"));
        assert_eq!(s.colormap, crate::render::Colormap::Viridis);
    }
}
