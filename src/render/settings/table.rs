//! The table of the dome settings' fields: show scripts (`show::fields`), OSC
//! (`/vplanet/dome/<field>`) and the console's dome panel read names, ranges and
//! allowed values here, and [`DomeSettings::validate`] checks the numbers by it, so each
//! range is written once, beside the field it belongs to. It lives beside
//! [`DomeSettings`] (not in `show`) because the renderer's own validation reads it and
//! `render` never depends on `show`.

use serde::Serialize;

use super::{
    CameraMode, ColorQuantity, Colormap, DomeSettings, Look, Projection, SettingError, ViewAxis,
};
/// The values a numeric dome field accepts (always finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Allowed {
    /// Any finite value: an angle that may wind.
    AnyAngle,
    /// `min..=max`.
    Between(f32, f32),
    /// Greater than 0.
    Positive,
    /// Greater than 0 and at most this.
    PositiveUpTo(f32),
}

impl Allowed {
    /// Whether `v` is allowed.
    pub fn contains(self, v: f32) -> bool {
        v.is_finite()
            && match self {
                Allowed::AnyAngle => true,
                Allowed::Between(min, max) => (min..=max).contains(&v),
                Allowed::Positive => v > 0.0,
                Allowed::PositiveUpTo(max) => v > 0.0 && v <= max,
            }
    }
}

/// The console's slider of a numeric field: the span it offers (inside the allowed
/// values; a show or OSC may set any allowed value, which the slider shows unclamped).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slider {
    /// Lowest value offered.
    pub min: f32,
    /// Highest value offered.
    pub max: f32,
    /// A logarithmic slider (for multiplicative quantities).
    pub logarithmic: bool,
}

/// One numeric field of [`DomeSettings`] in the table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumberSpec {
    /// Its name in [`DomeSettings`], in settings and show files and in OSC addresses.
    pub name: &'static str,
    /// An angle that may wind: a show interpolates it on the arc rule (docs/shows.md).
    pub angle: bool,
    /// The values it accepts.
    pub allowed: Allowed,
    /// The same in words, as messages give them ("-90..=90", "> 0"): a static string
    /// so that [`SettingError`] stays plain data (a test checks it says the numbers).
    pub words: &'static str,
    /// The console's slider (`None`: the console has none).
    pub slider: Option<Slider>,
}

const fn slider(min: f32, max: f32, logarithmic: bool) -> Option<Slider> {
    Some(Slider {
        min,
        max,
        logarithmic,
    })
}

macro_rules! dome_numbers {
    ($($variant:ident => $field:ident { angle: $angle:expr, allowed: $allowed:expr, words: $words:literal, slider: $slider:expr $(,)? })*) => {
        /// A numeric field of [`DomeSettings`] (every `f32` the show, OSC and the
        /// console may set), in the table's order.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum DomeNumber {
            $(
                #[doc = concat!("`", stringify!($field), "`.")]
                $variant,
            )*
        }

        /// The table's rows, in [`DomeNumber`]'s order.
        const NUMBER_SPECS: &[NumberSpec] = &[$(NumberSpec {
            name: stringify!($field),
            angle: $angle,
            allowed: $allowed,
            words: $words,
            slider: $slider,
        }),*];

        impl DomeNumber {
            /// Every numeric field, in the table's order.
            pub const ALL: &'static [DomeNumber] = &[$(DomeNumber::$variant),*];

            /// Reads the field of `s`.
            pub fn get(self, s: &DomeSettings) -> f32 {
                match self {
                    $(DomeNumber::$variant => s.$field,)*
                }
            }

            /// Writes the field of `s`.
            pub fn set(self, s: &mut DomeSettings, value: f32) {
                match self {
                    $(DomeNumber::$variant => s.$field = value,)*
                }
            }
        }
    };
}

dome_numbers! {
    ApertureDeg => aperture_deg {
        angle: false, allowed: Allowed::Between(90.0, 360.0),
        words: "90..=360", slider: slider(90.0, 360.0, false),
    }
    PerspectiveFovDeg => perspective_fov_deg {
        angle: false, allowed: Allowed::Between(10.0, 150.0),
        words: "10..=150", slider: slider(10.0, 150.0, false),
    }
    TiltDeg => tilt_deg {
        angle: false, allowed: Allowed::Between(-90.0, 90.0),
        words: "-90..=90", slider: slider(-90.0, 90.0, false),
    }
    HeadingDeg => heading_deg {
        angle: true, allowed: Allowed::AnyAngle,
        words: "any finite angle", slider: slider(-180.0, 180.0, false),
    }
    OrbitYawDeg => orbit_yaw_deg {
        angle: true, allowed: Allowed::AnyAngle,
        words: "any finite angle", slider: slider(0.0, 360.0, false),
    }
    OrbitPitchDeg => orbit_pitch_deg {
        angle: false, allowed: Allowed::Between(-89.0, 89.0),
        words: "-89..=89", slider: slider(-89.0, 89.0, false),
    }
    DistanceBoxSides => distance_box_sides {
        angle: false, allowed: Allowed::Positive,
        words: "> 0", slider: slider(0.05, 5.0, true),
    }
    Exposure => exposure {
        angle: false, allowed: Allowed::Positive,
        words: "> 0", slider: slider(0.05, 20.0, true),
    }
    RangeHighPercentile => range_high_percentile {
        angle: false, allowed: Allowed::Between(50.0, 100.0),
        words: "50..=100", slider: None,
    }
    RangeDecades => range_decades {
        angle: false, allowed: Allowed::Between(0.5, 8.0),
        words: "0.5..=8", slider: None,
    }
    FramingRadiusDeg => framing_radius_deg {
        angle: false, allowed: Allowed::Between(2.0, 80.0),
        words: "2..=80", slider: None,
    }
    Gamma => gamma {
        angle: false, allowed: Allowed::Positive,
        words: "> 0", slider: slider(0.3, 3.0, false),
    }
    SpriteSizeDeg => sprite_size_deg {
        angle: false, allowed: Allowed::PositiveUpTo(10.0),
        words: "(0, 10]", slider: slider(0.02, 2.0, true),
    }
    Fade => fade {
        angle: false, allowed: Allowed::Between(0.0, 1.0),
        words: "0..=1", slider: slider(0.0, 1.0, false),
    }
}

impl DomeNumber {
    /// The field's row of the table.
    pub fn spec(self) -> &'static NumberSpec {
        &NUMBER_SPECS[self as usize]
    }

    /// Its name (in [`DomeSettings`], files and OSC addresses).
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// The field called `name`.
    pub fn by_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|f| f.name() == name)
    }

    /// `value` checked against the field's allowed values, with the settings' own error
    /// (field, value and range).
    pub fn check(self, value: f32) -> Result<(), SettingError> {
        let allowed = self.spec().allowed;
        if allowed.contains(value) {
            Ok(())
        } else {
            Err(SettingError {
                name: self.name(),
                value: value.to_string(),
                allowed: self.spec().words,
            })
        }
    }
}

/// An enum of the dome settings whose variants a show may switch to: the variants
/// listed once here, their names taken from serde (the settings file's spelling).
pub trait Variants: Copy + PartialEq + Serialize + 'static {
    /// Every variant, in declaration order.
    const ALL: &'static [Self];

    /// The variant's name as settings and show files write it (`"face-on"`).
    fn file_name(self) -> String {
        match toml::Value::try_from(self) {
            Ok(toml::Value::String(s)) => s,
            _ => String::new(),
        }
    }

    /// The variant named `name`.
    fn by_file_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.file_name() == name)
    }

    /// The allowed names in words: `"a", "b" or "c"`.
    fn allowed_words() -> String {
        let names: Vec<String> = Self::ALL
            .iter()
            .map(|v| format!("\"{}\"", v.file_name()))
            .collect();
        crate::words::or_list(&names)
    }
}

impl Variants for Projection {
    const ALL: &'static [Self] = &[Projection::Fisheye, Projection::Perspective];
}
impl Variants for Look {
    const ALL: &'static [Self] = &[Look::ColumnDensity, Look::Emission];
}
impl Variants for CameraMode {
    const ALL: &'static [Self] = &[CameraMode::Follow, CameraMode::Box];
}
impl Variants for ViewAxis {
    const ALL: &'static [Self] = &[ViewAxis::Orbit, ViewAxis::FaceOn, ViewAxis::EdgeOn];
}
impl Variants for ColorQuantity {
    const ALL: &'static [Self] = &[
        ColorQuantity::Density,
        ColorQuantity::Speed,
        ColorQuantity::Fixed,
    ];
}
impl Variants for Colormap {
    const ALL: &'static [Self] = &[Colormap::Viridis, Colormap::Magma, Colormap::Inferno];
}

macro_rules! dome_choices {
    ($($variant:ident => $field:ident: $ty:ty,)* ; $($switch:ident => $sfield:ident,)*) => {
        /// A discrete field of [`DomeSettings`] (an enum or an on/off switch) that a show
        /// key may switch.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum DomeChoice {
            $(
                #[doc = concat!("`", stringify!($field), "`.")]
                $variant,
            )*
            $(
                #[doc = concat!("`", stringify!($sfield), "` (on/off).")]
                $switch,
            )*
        }

        /// A value of a discrete dome field, typed.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub enum ChoiceValue {
            $(
                #[doc = concat!("`", stringify!($field), "`.")]
                $variant($ty),
            )*
            $(
                #[doc = concat!("`", stringify!($sfield), "`.")]
                $switch(bool),
            )*
        }

        impl DomeChoice {
            /// Every discrete field, in the table's order.
            pub const ALL: &'static [DomeChoice] =
                &[$(DomeChoice::$variant,)* $(DomeChoice::$switch,)*];

            /// Its name (in [`DomeSettings`] and show files).
            pub fn name(self) -> &'static str {
                match self {
                    $(DomeChoice::$variant => stringify!($field),)*
                    $(DomeChoice::$switch => stringify!($sfield),)*
                }
            }

            /// An on/off switch (a TOML boolean), not an enum (a string).
            pub fn is_switch(self) -> bool {
                match self {
                    $(DomeChoice::$variant => false,)*
                    $(DomeChoice::$switch => true,)*
                }
            }

            /// The allowed values in words (from the enum's own variants).
            pub fn allowed_words(self) -> String {
                match self {
                    $(DomeChoice::$variant => <$ty as Variants>::allowed_words(),)*
                    $(DomeChoice::$switch => "true or false".into(),)*
                }
            }

            /// The enum value named `name` (`None` for a switch or an unknown name).
            pub fn parse(self, name: &str) -> Option<ChoiceValue> {
                match self {
                    $(DomeChoice::$variant => <$ty>::by_file_name(name).map(ChoiceValue::$variant),)*
                    $(DomeChoice::$switch => None,)*
                }
            }

            /// The switch set to `on` (`None` for an enum).
            pub fn switch(self, on: bool) -> Option<ChoiceValue> {
                match self {
                    $(DomeChoice::$switch => Some(ChoiceValue::$switch(on)),)*
                    _ => None,
                }
            }

            /// The field's value in `s`.
            pub fn get(self, s: &DomeSettings) -> ChoiceValue {
                match self {
                    $(DomeChoice::$variant => ChoiceValue::$variant(s.$field),)*
                    $(DomeChoice::$switch => ChoiceValue::$switch(s.$sfield),)*
                }
            }
        }

        impl ChoiceValue {
            /// The field it is a value of.
            pub fn field(self) -> DomeChoice {
                match self {
                    $(ChoiceValue::$variant(_) => DomeChoice::$variant,)*
                    $(ChoiceValue::$switch(_) => DomeChoice::$switch,)*
                }
            }

            /// Writes it into `s`.
            pub fn apply(self, s: &mut DomeSettings) {
                match self {
                    $(ChoiceValue::$variant(v) => s.$field = v,)*
                    $(ChoiceValue::$switch(v) => s.$sfield = v,)*
                }
            }

            /// As a TOML value in a settings or show file: `"face-on"` (quoted) or `true`.
            pub fn to_toml(self) -> String {
                match self {
                    $(ChoiceValue::$variant(v) => format!("\"{}\"", v.file_name()),)*
                    $(ChoiceValue::$switch(v) => v.to_string(),)*
                }
            }
        }

        impl std::fmt::Display for ChoiceValue {
            /// The value as a show file spells it, unquoted (`face-on`, `true`).
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                match *self {
                    $(ChoiceValue::$variant(v) => f.write_str(&v.file_name()),)*
                    $(ChoiceValue::$switch(v) => write!(f, "{v}"),)*
                }
            }
        }
    };
}

dome_choices! {
    Projection => projection: Projection,
    Look => look: Look,
    Camera => camera: CameraMode,
    ViewAxis => view_axis: ViewAxis,
    ColorQuantity => color_quantity: ColorQuantity,
    Colormap => colormap: Colormap,
    ;
    LogScaling => log_scaling,
    AdaptiveSprites => adaptive_sprites,
}

impl DomeChoice {
    /// The field called `name`.
    pub fn by_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|f| f.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each range's words say its numbers (the words are static strings).
    #[test]
    fn allowed_words_match_their_ranges() {
        for &f in DomeNumber::ALL {
            let a = f.spec().allowed;
            let expected = match a {
                Allowed::AnyAngle => "any finite angle".to_string(),
                Allowed::Between(min, max) => format!("{min}..={max}"),
                Allowed::Positive => "> 0".to_string(),
                Allowed::PositiveUpTo(max) => format!("(0, {max}]"),
            };
            assert_eq!(f.spec().words, expected, "{}", f.name());
        }
    }

    /// The table reads and writes the field it names, which the settings file writes
    /// under that name; every slider lies inside its field's allowed values.
    #[test]
    fn numbers_round_trip_by_name() {
        for &f in DomeNumber::ALL {
            let mut s = DomeSettings::default();
            f.set(&mut s, 0.75);
            assert_eq!(f.get(&s), 0.75, "{}", f.name());
            let text = toml::to_string(&s).unwrap();
            assert!(
                text.lines().any(|l| l == format!("{} = 0.75", f.name())),
                "{} not written by its own name",
                f.name()
            );
            if let Some(sl) = f.spec().slider {
                let a = f.spec().allowed;
                assert!(a.contains(sl.min) && a.contains(sl.max), "{}", f.name());
            }
            assert_eq!(DomeNumber::by_name(f.name()), Some(f));
        }
    }

    /// Every enum of the settings lists all its variants; names are serde's; a discrete
    /// field's value written and read back through its name is itself.
    #[test]
    fn choices_round_trip_through_their_names() {
        assert_eq!(ViewAxis::FaceOn.file_name(), "face-on");
        assert_eq!(
            Colormap::allowed_words(),
            "\"viridis\", \"magma\" or \"inferno\""
        );
        assert_eq!(
            DomeChoice::Projection.allowed_words(),
            "\"fisheye\" or \"perspective\""
        );
        for &c in DomeChoice::ALL {
            let s = DomeSettings::default();
            let v = c.get(&s);
            assert_eq!(v.field(), c);
            let back = if c.is_switch() {
                c.switch(v.to_string() == "true")
            } else {
                c.parse(&v.to_string())
            };
            assert_eq!(back, Some(v), "{}", c.name());
            let text = toml::to_string(&s).unwrap();
            assert!(
                text.lines()
                    .any(|l| l == format!("{} = {}", c.name(), v.to_toml())),
                "{} not written as the settings file does",
                c.name()
            );
        }
        // Every variant counted: the number of names equals the serde enum's.
        assert_eq!(<ViewAxis as Variants>::ALL.len(), 3);
    }
}
