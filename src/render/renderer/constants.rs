//! The view constants the sprite, exposure and tone-map passes share ([`Globals`],
//! `shaders/globals.wgsl`), computed from the settings, the scene, the framing and the
//! target for each view.

use bytemuck::{Pod, Zeroable};

use super::{BRIGHTNESS, DomeRenderer, MIN_SIGMA_PX};
use crate::render::RenderError;
use crate::render::gpu::format::output_encoding;
use crate::render::gpu::uniforms::Uniform;
use crate::render::pass::exposure::{HIST_BINS, histogram_stride};
use crate::render::pass::splat;
use crate::render::projection::ViewGeometry;
use crate::render::settings::{ColorQuantity, Look, Projection};

/// Particles nearer to the camera than this (in box sides) are not drawn.
const NEAR_CULL_BOX_SIDES: f32 = 1e-4;
/// Inverse-square brightening stops at this distance (in box sides).
const NEAR_CLAMP_BOX_SIDES: f32 = 0.05;

/// The view constants of the sprite, exposure and tone-map passes (`Globals` of
/// `shaders/globals.wgsl`, where each member is described; `tests/cpu/render_uniforms.rs`
/// holds the two to the same members, offsets and enum values).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Globals {
    pub(crate) dome_from_world: [[f32; 4]; 4],
    pub(crate) size_px: [f32; 2],
    pub(crate) centre_px: [f32; 2],
    pub(crate) projection: u32,
    pub(crate) radius_px: f32,
    pub(crate) theta_max_rad: f32,
    pub(crate) focal_px: f32,
    pub(crate) sprite_sigma_rad: f32,
    pub(crate) min_sigma_px: f32,
    pub(crate) flux: f32,
    pub(crate) reference_distance: f32,
    pub(crate) colour_mode: u32,
    pub(crate) colour_lo: f32,
    pub(crate) colour_hi: f32,
    pub(crate) near_cull: f32,
    pub(crate) fixed_rgb: [f32; 3],
    pub(crate) near_clamp: f32,
    pub(crate) exposure: f32,
    pub(crate) gamma: f32,
    pub(crate) log_scaling: u32,
    pub(crate) fade: f32,
    pub(crate) output_encoding: u32,
    pub(crate) dither: f32,
    pub(crate) look: u32,
    pub(crate) high_percentile: f32,
    pub(crate) range_decades: f32,
    pub(crate) histogram_stride: u32,
    pub(crate) range_weight: f32,
    pub(crate) log10_exposure: f32,
    pub(crate) cloud_dir: [f32; 3],
    pub(crate) cloud_cos: f32,
    pub(crate) particle_count: u32,
    pub(crate) splat_channels: u32,
    pub(crate) splat_scale: f32,
    pub(crate) splat_unscale: f32,
}

/// Values of [`Globals`]' enum members (the WGSL constants of the same names).
pub(crate) const PROJECTION_FISHEYE: u32 = 0;
const PROJECTION_PERSPECTIVE: u32 = 1;
pub(crate) const COLOUR_COLORMAP: u32 = 0;
const COLOUR_FIXED: u32 = 1;
const LOOK_EMISSION: u32 = 0;
pub(crate) const LOOK_COLUMN_DENSITY: u32 = 1;
/// `output_encoding`: the shader writes linear light and Σ (a float target; export's
/// EXR frames); 0 and 1 are [`crate::render::gpu::format::SrgbBy::shader_flag`]'s.
const OUTPUT_LINEAR: u32 = 2;

impl Uniform for Globals {
    const WGSL_STRUCT: &'static str = "Globals";
    const SHADER: &'static str = "globals.wgsl";
    const MEMBERS: &'static [(&'static str, usize)] = crate::uniform_members!(Globals {
        dome_from_world,
        size_px,
        centre_px,
        projection,
        radius_px,
        theta_max_rad,
        focal_px,
        sprite_sigma_rad,
        min_sigma_px,
        flux,
        reference_distance,
        colour_mode,
        colour_lo,
        colour_hi,
        near_cull,
        fixed_rgb,
        near_clamp,
        exposure,
        gamma,
        log_scaling,
        fade,
        output_encoding,
        dither,
        look,
        high_percentile,
        range_decades,
        histogram_stride,
        range_weight,
        log10_exposure,
        cloud_dir,
        cloud_cos,
        particle_count,
        splat_channels,
        splat_scale,
        splat_unscale,
    });
    const CONSTANTS: &'static [(&'static str, u32)] = &[
        ("PROJECTION_FISHEYE", PROJECTION_FISHEYE),
        ("PROJECTION_PERSPECTIVE", PROJECTION_PERSPECTIVE),
        ("COLOUR_COLORMAP", COLOUR_COLORMAP),
        ("COLOUR_FIXED", COLOUR_FIXED),
        ("LOOK_EMISSION", LOOK_EMISSION),
        ("LOOK_COLUMN_DENSITY", LOOK_COLUMN_DENSITY),
        ("HIST_BINS", HIST_BINS),
        ("OUTPUT_LINEAR", OUTPUT_LINEAR),
    ];
}

/// The cone of the framed cloud as the shaders take it: the direction of its centre
/// (dome frame) and the cosine of its angular radius.
struct CloudCone {
    dir: [f32; 3],
    cos: f32,
}

impl DomeRenderer {
    /// The constants of a view of `size_px` with the current settings and rotation;
    /// `range_weight` is the weight of this frame's column-density range.
    pub(super) fn globals(
        &self,
        size_px: [u32; 2],
        range_weight: f32,
    ) -> Result<Globals, RenderError> {
        let s = &self.settings;
        let geo = self.geometry(size_px);
        let encoding = output_encoding(self.formats.output)?;
        let (lo, hi) = self.color_range_in_use();
        let n = self.particles.buffer.count.max(1) as f32;
        // Pixels per radian at the image centre: the flux is scaled by this squared so
        // the accumulated value is flux per steradian, independent of resolution.
        let px_per_rad = match geo.projection {
            Projection::Fisheye => geo.radius_px / geo.theta_max_rad,
            Projection::Perspective => geo.focal_px,
        };
        let column = s.look == Look::ColumnDensity;
        // Emission: the flux of an isotropic sky of surface brightness BRIGHTNESS.
        // Column density: mass 1/n per particle, so the accumulated value divided by the
        // pixel solid angle is the mass per steradian (total mass 1).
        let flux = if column {
            px_per_rad * px_per_rad / n
        } else {
            4.0 * std::f32::consts::PI / n * BRIGHTNESS * px_per_rad * px_per_rad
        };
        let box_side = self.scene.box_side;
        let near_clamp = NEAR_CLAMP_BOX_SIDES * box_side;
        let cone = self.cloud_cone(&geo);
        let count = self.particles.buffer.count;
        // The brightest a particle can be: at the near clamp (emission), with the
        // narrowest sprite.
        let brightest = if column {
            flux
        } else {
            flux * (geo.camera_distance / near_clamp).powi(2)
        };
        let channels = splat::channels(s);
        let fixed = splat::FixedPoint::for_frame(brightest, MIN_SIGMA_PX);
        Ok(Globals {
            dome_from_world: (self.view_rotation.unwrap_or(glam::Mat4::IDENTITY)
                * geo.dome_from_world)
                .to_cols_array_2d(),
            size_px: [size_px[0] as f32, size_px[1] as f32],
            centre_px: geo.centre_px.to_array(),
            projection: match geo.projection {
                Projection::Fisheye => PROJECTION_FISHEYE,
                Projection::Perspective => PROJECTION_PERSPECTIVE,
            },
            radius_px: geo.radius_px,
            theta_max_rad: geo.theta_max_rad,
            focal_px: geo.focal_px,
            sprite_sigma_rad: s.sprite_size_deg.to_radians(),
            min_sigma_px: MIN_SIGMA_PX,
            flux,
            reference_distance: geo.camera_distance,
            colour_mode: if s.color_quantity == ColorQuantity::Fixed {
                COLOUR_FIXED
            } else {
                COLOUR_COLORMAP
            },
            colour_lo: lo,
            colour_hi: hi,
            near_cull: NEAR_CULL_BOX_SIDES * box_side,
            fixed_rgb: s.fixed_color,
            near_clamp,
            exposure: s.exposure,
            gamma: s.gamma,
            log_scaling: u32::from(s.log_scaling),
            fade: s.fade.clamp(0.0, 1.0),
            output_encoding: if self.linear_output {
                OUTPUT_LINEAR
            } else {
                encoding.srgb.shader_flag()
            },
            dither: if self.linear_output {
                0.0
            } else {
                encoding.dither
            },
            look: if column {
                LOOK_COLUMN_DENSITY
            } else {
                LOOK_EMISSION
            },
            high_percentile: s.range_high_percentile / 100.0,
            range_decades: s.range_decades,
            histogram_stride: histogram_stride(size_px),
            range_weight,
            log10_exposure: s.exposure.log10(),
            cloud_dir: cone.dir,
            cloud_cos: cone.cos,
            particle_count: count,
            splat_channels: channels,
            splat_scale: fixed.scale,
            splat_unscale: fixed.unscale,
        })
    }

    /// The cone of the framed cloud's r90 sphere as seen from the camera: (dome-frame
    /// direction of its centre, cosine of its angular radius); everything when there is
    /// no cloud frame or the camera is inside the sphere.
    fn cloud_cone(&self, geo: &ViewGeometry) -> CloudCone {
        let all = CloudCone {
            dir: [0.0, 0.0, 1.0],
            cos: -2.0,
        };
        if self.fixed_view.is_some() {
            return all;
        }
        let Some(c) = self.framing.view_cloud else {
            return all;
        };
        let Some(dir) = geo.direction_from_world(c.centre) else {
            return all;
        };
        let d = (c.centre - geo.camera_world).length();
        if d <= c.r90 {
            return all;
        }
        let cos = (1.0 - (c.r90 / d).powi(2)).max(0.0).sqrt();
        CloudCone {
            dir: dir.to_array(),
            cos,
        }
    }
}
