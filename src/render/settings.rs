//! View settings of the dome renderer: plain data, serialisable, with defaults.
//!
//! Angles are in degrees here because this struct is the UI / settings-file edge;
//! the renderer converts them to radians once, in [`crate::render::ViewGeometry`].

use serde::{Deserialize, Serialize};

/// How directions are mapped onto the image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Projection {
    /// Domemaster angular fisheye (equidistant, r ∝ θ from the dome axis), circle
    /// inscribed in the image, black outside. The bottom of the frame is the front of the
    /// dome.
    #[default]
    Fisheye,
    /// Ordinary rectilinear perspective for flat monitors; looks along the camera's
    /// forward direction (dome tilt and heading are ignored).
    Perspective,
}

/// Which per-particle quantity picks the colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ColorQuantity {
    /// Density of the particle's grid cell, mapped on a log10 scale.
    #[default]
    Density,
    /// Particle speed |v| (code velocity units), mapped linearly.
    Speed,
    /// Every particle has [`DomeSettings::fixed_color`].
    Fixed,
}

impl ColorQuantity {
    /// Maps a raw quantity value to the scale the colormap range is expressed in:
    /// log10 for density, identity for speed.
    pub fn scaled(self, raw: f32) -> f32 {
        match self {
            ColorQuantity::Density => raw.max(1e-30).log10(),
            ColorQuantity::Speed | ColorQuantity::Fixed => raw,
        }
    }
}

/// What the dome shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Look {
    /// Column density (default): mass per solid angle accumulated in the HDR target;
    /// the tone-map pass maps log10 Σ through the colormap over a range taken from the
    /// frame's own histogram (as SPLASH and the reproduction figures do). `gamma`,
    /// `log_scaling`, `color_quantity` and the inverse-square brightening do not apply.
    #[default]
    ColumnDensity,
    /// The additive emission look: each sprite coloured by its colour quantity, summed,
    /// exposure and tone curve.
    Emission,
}

/// How the sprites reach the HDR target. Both draw the same gaussian footprint
/// (`shaders/footprint.wgsl`) with the same normalisation; they differ in speed, and
/// in the last bits of the sums (docs/rendering.md, "Two sprite paths").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpritePath {
    /// The compute path on a GPU, the CPU path on a software adapter (lavapipe,
    /// llvmpipe), where the compute shaders measured slower than the rasteriser and the
    /// CPU path several times faster (docs/performance.md).
    #[default]
    Auto,
    /// Compute shaders visit each footprint's pixels and add into 64-bit fixed-point
    /// sums: the cost is the pixels covered, not triangles, and a frame is identical to
    /// the bit from run to run. Where the device cannot hold the sums for a frame the
    /// triangles draw it (`DomeRenderer::sprites_in_use` says why).
    Compute,
    /// The same footprints and fixed-point sums computed on the CPU (all cores, bands
    /// of rows), uploaded and resolved by the GPU: for adapters that are CPUs anyway.
    Cpu,
    /// Two triangles per particle through the rasteriser, blended additively in the
    /// HDR format: the reference the other paths are tested against.
    Triangles,
}

/// Where the camera points and how far it stands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraMode {
    /// Frames the cloud (default): orbits the cloud's centre at the distance where its
    /// r90 (radius holding 90 % of the particles) subtends `framing_radius_deg`,
    /// following the cloud as it contracts or spreads.
    #[default]
    Follow,
    /// Orbits the box centre at `distance_box_sides` (the fixed camera of earlier
    /// versions).
    Box,
}

/// Which axis the orbit angles are measured from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViewAxis {
    /// `orbit_yaw_deg` / `orbit_pitch_deg` about the world +z axis (default).
    #[default]
    Orbit,
    /// Looking down the disk axis (the cloud's flattening axis, which for these
    /// rotating clouds is the angular-momentum axis; world +z while the cloud is still
    /// round). `orbit_yaw_deg` turns the picture.
    FaceOn,
    /// In the disk plane, at azimuth `orbit_yaw_deg` about the disk axis.
    EdgeOn,
}

impl ViewAxis {
    /// The next view of the cycle orbit -> face-on -> edge-on -> orbit (the `V` key).
    pub fn next(self) -> Self {
        match self {
            ViewAxis::Orbit => ViewAxis::FaceOn,
            ViewAxis::FaceOn => ViewAxis::EdgeOn,
            ViewAxis::EdgeOn => ViewAxis::Orbit,
        }
    }
}

/// Colormaps baked into the renderer's lookup texture (from the `colorous` crate).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Colormap {
    /// Perceptually uniform blue-green-yellow.
    Viridis,
    /// Black-purple-orange-white.
    Magma,
    /// Black-purple-red-yellow (default: reads as glowing gas).
    #[default]
    Inferno,
}

/// The range of the (scaled) colour quantity that spans the colormap.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ColorRange {
    /// From the 1st to the 99.5th percentile of the uploaded particles (recomputed on
    /// every upload).
    #[default]
    Auto,
    /// A fixed range, in the scaled unit of the quantity (log10 density, or speed).
    Manual {
        /// Value mapped to the start of the colormap.
        min: f32,
        /// Value mapped to the end of the colormap.
        max: f32,
    },
}

/// Everything that decides how the particle cloud looks, apart from the particles.
///
/// Missing fields take their defaults when deserialised (`#[serde(default)]`), so old
/// settings files keep loading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DomeSettings {
    /// Fisheye (domemaster) or perspective (default: fisheye).
    pub projection: Projection,
    /// Full field of view of the fisheye, degrees, 90..=360 (default: 180, a hemisphere).
    pub aperture_deg: f32,
    /// Vertical field of view of the perspective mode, degrees, 10..=150 (default: 60).
    pub perspective_fov_deg: f32,
    /// Angle between the dome axis (zenith) and the camera's forward direction, degrees,
    /// -90..=90. Positive moves what the camera looks at towards the front of the dome
    /// (the bottom of the frame): 0 puts it at the zenith, 60 at 30° elevation in front
    /// (default: 55, the cloud centre at 35° elevation in front: the middle of the
    /// fulldome safe-action area of 10°-60°).
    pub tilt_deg: f32,
    /// Azimuth on the dome of the camera's forward direction, degrees, measured from the
    /// front towards the audience's right (default: 0).
    pub heading_deg: f32,
    /// Camera orbit around the cloud centre: longitude about the world +z axis, degrees
    /// (default: 30).
    pub orbit_yaw_deg: f32,
    /// Camera orbit latitude above the world x-y plane, degrees, -89..=89 (default: 40).
    pub orbit_pitch_deg: f32,
    /// Camera distance from the cloud centre, in units of the box side (largest side of
    /// the simulation box), > 0 (default: 0.4).
    pub distance_box_sides: f32,
    /// Brightness multiplier before the tone curve, > 0 (default: 1.2). In the
    /// column-density look it scales Σ before the log: 1 is the automatic range, 2
    /// shows everything 0.3 decades brighter.
    pub exposure: f32,
    /// Column density (default) or additive emission.
    pub look: Look,
    /// Column-density look: the top of the colormap sits at this percentile of log Σ
    /// over the lit pixels of the framed cloud (the cone of its r90 sphere), 50..=100
    /// (default: 99.5; 0.5 % of those pixels clip).
    pub range_high_percentile: f32,
    /// Column-density look: the colormap spans this many decades below its top,
    /// 0.5..=8 (default: 2): the Σ floor below which sparse gas fades to black.
    pub range_decades: f32,
    /// Follow the cloud (default) or the fixed box camera.
    pub camera: CameraMode,
    /// Follow camera: angular radius of the cloud's r90 sphere on the sky, degrees,
    /// 2..=80 (default: 12; the flagship's disk at t = 6 reaches about 1.8 r90, so with tilt
    /// 55 it spans about 13°-57° altitude, inside
    /// the fulldome safe-action area of 10°-60°).
    pub framing_radius_deg: f32,
    /// Orbit, face-on or edge-on (default: orbit).
    pub view_axis: ViewAxis,
    /// Column-density look: hold the automatic range where it is (the operator's
    /// freeze; not saved in settings files, default: false).
    #[serde(skip)]
    pub freeze_range: bool,
    /// Display gamma applied after the tone curve: output = tone^(1/gamma), on top of
    /// the sRGB encoding, > 0 (default: 1.2).
    pub gamma: f32,
    /// Logarithmic tone curve (shows faint and bright gas at once) instead of the soft
    /// exponential roll-off (default: false).
    pub log_scaling: bool,
    /// Sprite size: standard deviation of each particle's gaussian, as an angle on the
    /// sky, degrees, > 0 (default: 0.12). Never drawn narrower than 0.7 pixel.
    pub sprite_size_deg: f32,
    /// Density-adaptive sprites: each sprite is enlarged by (ρ_median / ρ)^(1/3), at
    /// most 6×, where the particle set carries densities, so sparse gas reads as smooth
    /// haze instead of dots while dense gas keeps its detail (default: true).
    pub adaptive_sprites: bool,
    /// Quantity that picks each particle's colour (default: density).
    pub color_quantity: ColorQuantity,
    /// Linear RGB colour used with [`ColorQuantity::Fixed`] (default: warm white).
    pub fixed_color: [f32; 3],
    /// Colormap for density or speed (default: inferno).
    pub colormap: Colormap,
    /// Range of the colour quantity (default: automatic).
    pub color_range: ColorRange,
    /// Brightness multiplier for fades, 0 (black) ..= 1 (default: 1).
    pub fade: f32,
    /// The CPU sprite path sums wide sprites (sigma of 3 pixels and more) at half or a
    /// quarter of the resolution and upsamples them (docs/rendering.md, "Coarse sums"):
    /// within 1 % of each sprite's peak, several times fewer pixel updates in sparse
    /// gas (default: true; false sums every sprite at full resolution).
    pub coarse_sprites: bool,
    /// How the sprites are drawn: `"auto"` (default), `"compute"`, `"cpu"` or
    /// `"triangles"`.
    pub sprites: SpritePath,
}

impl Default for DomeSettings {
    fn default() -> Self {
        Self {
            projection: Projection::Fisheye,
            aperture_deg: 180.0,
            perspective_fov_deg: 60.0,
            tilt_deg: 55.0,
            heading_deg: 0.0,
            orbit_yaw_deg: 30.0,
            orbit_pitch_deg: 40.0,
            distance_box_sides: 0.4,
            exposure: 1.2,
            look: Look::ColumnDensity,
            range_high_percentile: 99.5,
            range_decades: 2.0,
            camera: CameraMode::Follow,
            framing_radius_deg: 12.0,
            view_axis: ViewAxis::Orbit,
            freeze_range: false,
            gamma: 1.2,
            log_scaling: false,
            sprite_size_deg: 0.12,
            adaptive_sprites: true,
            color_quantity: ColorQuantity::Density,
            fixed_color: [1.0, 0.85, 0.7],
            colormap: Colormap::Inferno,
            color_range: ColorRange::Auto,
            fade: 1.0,
            coarse_sprites: true,
            sprites: SpritePath::Auto,
        }
    }
}

/// A setting outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("render setting `{name}` = {value} is outside the allowed range {allowed}")]
pub struct SettingError {
    /// Field name.
    pub name: &'static str,
    /// The offending value, formatted.
    pub value: String,
    /// Allowed range, in words.
    pub allowed: &'static str,
}

impl DomeSettings {
    /// The keys a dome settings file may have (the serialised field names, in order).
    pub fn keys() -> Vec<String> {
        match toml::Table::try_from(Self::default()) {
            Ok(t) => t.keys().cloned().collect(),
            Err(_) => Vec::new(),
        }
    }

    /// Keys of the TOML table `text` that are not dome settings (none when `text` does
    /// not parse as a table: the typed parse then reports the error).
    pub fn unknown_keys(text: &str) -> Vec<String> {
        let allowed = Self::keys();
        match text.parse::<toml::Table>() {
            Ok(t) => t.keys().filter(|k| !allowed.contains(k)).cloned().collect(),
            Err(_) => Vec::new(),
        }
    }

    /// Parses a dome settings file (`--dome FILE.toml`) strictly: a key that is no dome
    /// setting (a misspelling such as `tilt_degg`) is refused with the allowed keys, as
    /// presets and show files are; missing keys take their defaults; values are range
    /// checked. The error names neither the file nor the flag (the caller adds them).
    pub fn from_toml_strict(text: &str) -> Result<Self, DomeFileError> {
        if let Some(key) = Self::unknown_keys(text).first() {
            return Err(DomeFileError::UnknownKey {
                key: key.clone(),
                allowed: Self::keys().join(", "),
            });
        }
        let settings: Self = toml::from_str(text).map_err(DomeFileError::Toml)?;
        settings.validate()?;
        Ok(settings)
    }

    /// Checks every field against its documented range: the numbers by the table
    /// ([`DomeNumber::spec`]), then the colour.
    pub fn validate(&self) -> Result<(), SettingError> {
        fn check(
            name: &'static str,
            value: f32,
            ok: bool,
            allowed: &'static str,
        ) -> Result<(), SettingError> {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(SettingError {
                    name,
                    value: value.to_string(),
                    allowed,
                })
            }
        }
        for &field in DomeNumber::ALL {
            let spec = field.spec();
            let v = field.get(self);
            check(spec.name, v, spec.allowed.contains(v), spec.words)?;
        }
        for c in self.fixed_color {
            check("fixed_color", c, c >= 0.0, ">= 0 per channel")?;
        }
        if let ColorRange::Manual { min, max } = self.color_range {
            check("color_range.min", min, min < max, "< color_range.max")?;
            check("color_range.max", max, true, "finite")?;
        }
        Ok(())
    }
}

/// Why a dome settings file (`--dome FILE.toml`) is refused.
#[derive(Debug, thiserror::Error)]
pub enum DomeFileError {
    /// A key that is no dome setting.
    #[error("unknown key `{key}`; allowed keys: {allowed}")]
    UnknownKey {
        /// The key as written.
        key: String,
        /// Every dome setting's key, comma-separated.
        allowed: String,
    },
    /// Not TOML, or a value of the wrong type.
    #[error("{}", .0.to_string().trim_end())]
    Toml(#[source] toml::de::Error),
    /// A value outside its range.
    #[error(transparent)]
    Range(#[from] SettingError),
}

mod table;
pub use table::{Allowed, ChoiceValue, DomeChoice, DomeNumber, NumberSpec, Slider, Variants};
