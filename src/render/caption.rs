//! Captions on the dome: text drawn as a flat sign in the sky.
//!
//! Geometry (docs/rendering.md, "Captions"): the caption is a rectangle in the plane
//! tangent to the unit sphere at its centre direction (altitude, azimuth), with its
//! horizontal edge along the circle of constant altitude there and its vertical edge
//! towards the zenith. Points of the rectangle are directions. It is drawn per pixel in
//! the tone-map pass (`shaders/caption.wgsl`, included by `tonemap.wgsl`): each pixel's
//! direction, from the inverse of the particles' projection (`shaders/projection.wgsl`:
//! fisheye or perspective, and the 360° faces through their rotation), is intersected
//! with the plane, exactly, with no tessellation. In the domemaster the text is curved;
//! to a viewer at the dome centre it is a straight sign (lines of the plane are great
//! circles).
//!
//! Captions are fixed to the dome by default ([`CaptionFrame::Dome`]): altitude and
//! azimuth are the audience's (above the dome's horizon, from the front towards the
//! right), and `tilt_deg` / `heading_deg`, which move the sky, do not move the caption.
//! [`CaptionFrame::Sky`] moves it with the sky instead. Views that look along the
//! camera's forward direction (perspective, 360°) place a dome-fixed caption where the
//! fisheye would show it relative to the forward direction.
//!
//! The text is rasterised on the CPU ([`super::caption_text`]) only when it changes
//! (the GPU side, [`crate::render::pass::caption`]),
//! composited after the tone map and dither, in the sRGB-encoded output values (LDR,
//! white with a soft dark halo), alpha = opacity × fade: no blending of the output
//! target is needed, so every output format (16-bit ones too) gets the same caption.

use glam::{Mat3, Vec3};

#[cfg(doc)]
use super::projection::ViewGeometry;
use super::settings::{DomeSettings, Projection, SettingError};

/// Default capital-letter height on the sky, degrees (`caption_size_deg`).
pub const DEFAULT_CAPTION_SIZE_DEG: f32 = 3.0;
/// Largest half-width of the sign in the tangent plane: tan 70°, i.e. a sign at most
/// 140° wide seen from the dome centre; longer text is drawn with smaller letters.
pub const MAX_HALF_WIDTH: f32 = 2.747_477_4;

/// Which frame a caption's altitude and azimuth are measured in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CaptionFrame {
    /// The dome's (the audience's): tilt and heading do not move it (default).
    #[default]
    Dome,
    /// The sky's: placed as on an untilted dome at heading 0, then moved by `tilt_deg`
    /// and `heading_deg` with the picture.
    Sky,
}

/// A caption to draw: text and placement.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptionSpec {
    /// The text (`\n` separates centred lines).
    pub text: String,
    /// Altitude of the text block's centre above the horizon, degrees, -90..=90.
    pub alt_deg: f32,
    /// Azimuth of the centre from the front towards the audience's right, degrees.
    pub az_deg: f32,
    /// Capital-letter height at the centre, degrees on the sky, 0.2..=30.
    pub size_deg: f32,
    /// Opacity 0..=1 (multiplied by the dome's `fade`).
    pub opacity: f32,
    /// The frame of `alt_deg` / `az_deg`.
    pub frame: CaptionFrame,
}

impl CaptionSpec {
    /// A dome-fixed caption of the default size, fully opaque.
    pub fn new(text: impl Into<String>, alt_deg: f32, az_deg: f32) -> Self {
        Self {
            text: text.into(),
            alt_deg,
            az_deg,
            size_deg: DEFAULT_CAPTION_SIZE_DEG,
            opacity: 1.0,
            frame: CaptionFrame::Dome,
        }
    }

    /// Checks every field against its range.
    pub fn validate(&self) -> Result<(), SettingError> {
        let check = |name, v: f32, ok: bool, allowed| {
            if ok && v.is_finite() {
                Ok(())
            } else {
                Err(SettingError {
                    name,
                    value: v.to_string(),
                    allowed,
                })
            }
        };
        let (a, s, o) = (self.alt_deg, self.size_deg, self.opacity);
        check(
            "caption_alt_deg",
            a,
            (-90.0..=90.0).contains(&a),
            "-90..=90",
        )?;
        check("caption_az_deg", self.az_deg, true, "a finite angle")?;
        check("caption_size_deg", s, (0.2..=30.0).contains(&s), "0.2..=30")?;
        check("caption_opacity", o, (0.0..=1.0).contains(&o), "0..=1")
    }
}

/// The sign in the frame the projection takes (the dome frame of the fisheye; the
/// camera frame of the perspective view): `centre + u·right + v·up` for u, v in
/// -1..=1 (u to the right, v up), a direction once normalised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptionPlane {
    /// Unit direction of the centre.
    pub centre: Vec3,
    /// Half the width along the text, tangent-plane units (a unit vector times it).
    pub right: Vec3,
    /// Half the height towards the top of the letters, tangent-plane units.
    pub up: Vec3,
}

impl CaptionPlane {
    /// The unit direction of the point (u, v) of the sign.
    pub fn direction(&self, u: f32, v: f32) -> Vec3 {
        (self.centre + u * self.right + v * self.up).normalize()
    }

    /// The sign's texture coordinates (s to the right, t down, both 0..=1 on the sign)
    /// of the unit direction `dir`, or `None` when `dir` misses the sign (or points away
    /// from its plane). The inverse of [`Self::direction`]: what the tone-map pass
    /// computes per pixel.
    pub fn texture_coordinates(&self, dir: Vec3) -> Option<[f32; 2]> {
        let n = dir.dot(self.centre);
        if n <= 1e-4 {
            return None;
        }
        let q = dir / n;
        let u = q.dot(self.right) / self.right.length_squared();
        let v = q.dot(self.up) / self.up.length_squared();
        (u.abs() <= 1.0 && v.abs() <= 1.0).then_some([(u + 1.0) * 0.5, (1.0 - v) * 0.5])
    }
}

/// The rotation the dome's tilt and heading give the sky (as in
/// [`ViewGeometry::from_pose`]).
fn sky_rotation(settings: &DomeSettings) -> Mat3 {
    Mat3::from_rotation_z(-settings.heading_deg.to_radians())
        * Mat3::from_rotation_x(-settings.tilt_deg.to_radians())
}

/// Where `spec`, rasterised `size_px` texels with capitals `cap_px` high, lies for
/// `settings` (before any 360° face rotation).
pub fn caption_plane(
    spec: &CaptionSpec,
    size_px: [u32; 2],
    cap_px: f32,
    settings: &DomeSettings,
) -> CaptionPlane {
    let (alt, az) = (spec.alt_deg.to_radians(), spec.az_deg.to_radians());
    // Dome frame: x right, y front, z zenith; azimuth from the front towards the right.
    let centre = Vec3::new(alt.cos() * az.sin(), alt.cos() * az.cos(), alt.sin());
    let right = Vec3::new(az.cos(), -az.sin(), 0.0);
    let up = right.cross(centre);
    // Tangent-plane units per texel: the capitals subtend size_deg at the centre.
    let mut per_texel = 2.0 * (spec.size_deg.to_radians() * 0.5).tan() / cap_px.max(1.0);
    let half_w = 0.5 * size_px[0] as f32 * per_texel;
    if half_w > MAX_HALF_WIDTH {
        per_texel *= MAX_HALF_WIDTH / half_w;
    }
    let (hw, hh) = (
        0.5 * size_px[0] as f32 * per_texel,
        0.5 * size_px[1] as f32 * per_texel,
    );
    let r = sky_rotation(settings);
    let to_view = match (settings.projection, spec.frame) {
        (Projection::Fisheye, CaptionFrame::Dome) => Mat3::IDENTITY,
        (Projection::Fisheye, CaptionFrame::Sky) => r,
        (Projection::Perspective, CaptionFrame::Dome) => r.transpose(),
        (Projection::Perspective, CaptionFrame::Sky) => Mat3::IDENTITY,
    };
    CaptionPlane {
        centre: to_view * centre,
        right: to_view * right * hw,
        up: to_view * up * hh,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sign's centre is at (alt, az) in the dome frame, its right edge towards the
    /// audience's right along the horizon, its top towards the zenith; tilt and heading
    /// move a dome-fixed caption not at all, a sky-fixed one with the sky.
    #[test]
    fn plane_follows_the_convention() {
        let s = DomeSettings {
            tilt_deg: 0.0,
            heading_deg: 0.0,
            ..DomeSettings::default()
        };
        let spec = CaptionSpec::new("x", 0.0, 90.0);
        let p = caption_plane(&spec, [100, 50], 50.0, &s);
        assert!((p.centre - Vec3::X).length() < 1e-6, "{p:?}");
        assert!(p.right.normalize().dot(-Vec3::Y) > 0.999999, "{p:?}");
        assert!(p.up.normalize().dot(Vec3::Z) > 0.999999, "{p:?}");
        // 50 texels of capital = 3°: tangent-plane half-height of 50 texels.
        let hh = (1.5f32).to_radians().tan();
        assert!((p.up.length() - hh).abs() < 1e-6);
        assert!((p.right.length() - 2.0 * hh).abs() < 1e-6);
        let tilted = DomeSettings {
            tilt_deg: 40.0,
            heading_deg: 30.0,
            ..s.clone()
        };
        assert_eq!(caption_plane(&spec, [100, 50], 50.0, &tilted), p);
        let sky = CaptionSpec {
            frame: CaptionFrame::Sky,
            ..CaptionSpec::new("x", 90.0, 0.0)
        };
        let q = caption_plane(&sky, [100, 50], 50.0, &tilted);
        // At tilt 40 the untilted zenith is 40° from the zenith, at azimuth 30.
        assert!(
            (q.centre.z - 40f32.to_radians().cos()).abs() < 1e-6,
            "{q:?}"
        );
        let az = q.centre.x.atan2(q.centre.y).to_degrees();
        assert!((az - 30.0).abs() < 1e-3, "{az}");
    }

    /// The per-pixel lookup inverts the sign's parametrisation, and directions off the
    /// sign or behind its plane miss it.
    #[test]
    fn texture_coordinates_invert_direction() {
        let spec = CaptionSpec::new("x", 25.0, -70.0);
        let p = caption_plane(&spec, [300, 80], 60.0, &DomeSettings::default());
        for (u, v) in [(0.0, 0.0), (0.9, -0.5), (-0.99, 0.99), (0.3, 0.1)] {
            let st = p.texture_coordinates(p.direction(u, v)).unwrap();
            assert!((st[0] - (u + 1.0) * 0.5).abs() < 1e-5, "{u} {v} {st:?}");
            assert!((st[1] - (1.0 - v) * 0.5).abs() < 1e-5, "{u} {v} {st:?}");
        }
        assert!(p.texture_coordinates(p.direction(1.05, 0.0)).is_none());
        assert!(p.texture_coordinates(-p.centre).is_none());
    }

    #[test]
    fn out_of_range_values_are_refused() {
        let bad = |f: fn(&mut CaptionSpec)| {
            let mut s = CaptionSpec::new("x", 30.0, 0.0);
            f(&mut s);
            s.validate().unwrap_err().name
        };
        assert_eq!(bad(|s| s.alt_deg = 91.0), "caption_alt_deg");
        assert_eq!(bad(|s| s.size_deg = 0.0), "caption_size_deg");
        assert_eq!(bad(|s| s.opacity = f32::NAN), "caption_opacity");
        assert_eq!(bad(|s| s.az_deg = f32::INFINITY), "caption_az_deg");
        CaptionSpec::new("x", -90.0, 1e4).validate().unwrap();
    }
}
