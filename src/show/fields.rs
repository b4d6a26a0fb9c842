//! The fields a show key may set: every numeric dome setting of the field table
//! ([`DomeNumber`], checked against the table's own ranges), the show's own numbers
//! (`time_scale`, caption placement, size and opacity), and the discrete fields
//! ([`DomeChoice`]: enums and switches) that change at their key.

use crate::render::CaptionSpec;
use crate::render::settings::{DomeChoice, DomeNumber};

/// Simulation time per show second: allowed range (0 freezes the simulation; the
/// upper bound keeps a typo from asking for days of simulation per frame).
pub const TIME_SCALE_RANGE: std::ops::RangeInclusive<f64> = 0.0..=1000.0;
/// The `temperature` action's range: `simulation.temperature`'s in `sim/config.rs`.
pub const TEMPERATURE_RANGE: std::ops::RangeInclusive<f64> = 0.0..=1e6;

/// Which value a numeric track drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    /// A numeric field of the dome settings.
    Dome(DomeNumber),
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

/// A value outside its target's allowed range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{field}` = {value} is outside the allowed range {allowed}")]
pub struct OutOfRange {
    /// The target's name in show files.
    pub field: &'static str,
    /// The value.
    pub value: f64,
    /// The allowed values, in words.
    pub allowed: &'static str,
}

impl Target {
    /// The numeric target named `name` in a show file.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "time_scale" => Some(Target::TimeScale),
            "caption_alt_deg" => Some(Target::CaptionAlt),
            "caption_az_deg" => Some(Target::CaptionAz),
            "caption_opacity" => Some(Target::CaptionOpacity),
            "caption_size_deg" => Some(Target::CaptionSize),
            _ => DomeNumber::by_name(name).map(Target::Dome),
        }
    }

    /// The name in show files.
    pub fn name(self) -> &'static str {
        match self {
            Target::Dome(f) => f.name(),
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
            Target::Dome(f) => f.spec().angle,
            Target::CaptionAz => true,
            _ => false,
        }
    }

    /// Checks `value` against the target's range: dome fields by the field table, the
    /// caption by the renderer's `CaptionSpec::validate`.
    pub fn check(self, value: f64) -> Result<(), OutOfRange> {
        let refuse = |allowed: &'static str| OutOfRange {
            field: self.name(),
            value,
            allowed,
        };
        if !value.is_finite() {
            return Err(refuse("a finite number"));
        }
        let v = value as f32;
        match self {
            Target::Dome(f) => f.check(v).map_err(|e| refuse(e.allowed)),
            Target::TimeScale if !TIME_SCALE_RANGE.contains(&value) => Err(refuse("0..=1000")),
            Target::TimeScale => Ok(()),
            Target::CaptionAlt
            | Target::CaptionAz
            | Target::CaptionOpacity
            | Target::CaptionSize => {
                let mut spec = CaptionSpec::new("x", 0.0, 0.0);
                match self {
                    Target::CaptionAlt => spec.alt_deg = v,
                    Target::CaptionAz => spec.az_deg = v,
                    Target::CaptionOpacity => spec.opacity = v,
                    _ => spec.size_deg = v,
                }
                spec.validate().map_err(|e| refuse(e.allowed))
            }
        }
    }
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
        "explore",
        "time_scale",
        "caption_alt_deg",
        "caption_az_deg",
        "caption_opacity",
        "caption_size_deg",
    ];
    names.extend(DomeNumber::ALL.iter().map(|f| f.name()));
    names.extend(DomeChoice::ALL.iter().map(|f| f.name()));
    names.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ranges come from the dome settings' field table: tilt 91 and fade 1.5 refused
    /// with its words, heading 720 accepted (any finite angle).
    #[test]
    fn ranges_are_the_settings_own() {
        let allowed = |t: Target, v: f64| t.check(v).map_err(|e| e.allowed.to_string());
        let tilt = Target::by_name("tilt_deg").unwrap();
        assert_eq!(allowed(tilt, 91.0), Err("-90..=90".into()));
        assert_eq!(allowed(tilt, 90.0), Ok(()));
        let fade = Target::by_name("fade").unwrap();
        assert_eq!(allowed(fade, 1.5), Err("0..=1".into()));
        assert_eq!(
            allowed(Target::by_name("heading_deg").unwrap(), 720.0),
            Ok(())
        );
        assert!(Target::TimeScale.check(-1.0).is_err());
        assert!(Target::TimeScale.check(0.0).is_ok());
        let size = Target::by_name("caption_size_deg").unwrap();
        assert_eq!(allowed(size, 31.0), Err("0.2..=30".into()));
        assert_eq!(allowed(size, 3.0), Ok(()));
        assert_eq!(allowed(Target::CaptionAlt, -91.0), Err("-90..=90".into()));
        assert_eq!(allowed(Target::CaptionOpacity, 1.01), Err("0..=1".into()));
    }

    #[test]
    fn enums_parse_their_kebab_names() {
        use crate::render::settings::ChoiceValue;
        let mut s = crate::render::DomeSettings::default();
        let f = DomeChoice::by_name("view_axis").unwrap();
        f.parse("face-on").unwrap().apply(&mut s);
        assert_eq!(s.view_axis, crate::render::ViewAxis::FaceOn);
        assert!(f.parse("sideways").is_none());
        let f = DomeChoice::by_name("colormap").unwrap();
        f.parse("viridis").unwrap().apply(&mut s);
        assert_eq!(s.colormap, crate::render::Colormap::Viridis);
        assert_eq!(
            DomeChoice::LogScaling.switch(true),
            Some(ChoiceValue::LogScaling(true))
        );
    }
}
