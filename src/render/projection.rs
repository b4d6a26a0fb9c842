//! The projection, written once on the CPU: direction -> pixel and back.
//!
//! NOTE: keep in sync with `shaders/projection.wgsl` (the test
//! `tests/gpu/render_projection.rs` runs the WGSL on sample points and compares).
//!
//! Frames:
//! - *world*: simulation coordinates, +z is "up" for the camera orbit.
//! - *view*: right-handed camera frame, x right, y up, z backwards (glam `camera::rh::view::look_at_mat4`).
//! - *dome*: x = the audience's right (image right), y = the front of the dome (image
//!   down), z = the dome axis (zenith, image centre). For perspective mode the same
//!   letters mean image right, image down and the optical axis.
//!
//! Pixel coordinates are continuous, origin at the top-left corner of the image, y down;
//! pixel `(i, j)` covers `[i, i+1) × [j, j+1)` and its centre is `(i + 0.5, j + 0.5)`.

use glam::{Mat4, Vec2, Vec3};

use super::camera::{CameraPose, CloudFrame, camera_pose};
use super::settings::{DomeSettings, Projection};

/// Angular fisheye (equidistant): `r = radius_px · θ / θ_max`, with the azimuth taken
/// from the dome x (right) and y (front = image down) components.
///
/// Returns the pixel and θ (radians from the dome axis). `dir` must be a unit vector.
pub fn fisheye_pixel_from_direction(
    dir: Vec3,
    centre_px: Vec2,
    radius_px: f32,
    theta_max_rad: f32,
) -> (Vec2, f32) {
    let s = Vec2::new(dir.x, dir.y).length();
    let theta = s.atan2(dir.z);
    // θ / s tends to 1 as s -> 0 (with z ≈ 1); for s == 0 the xy part is zero anyway.
    let k = if s > 1e-12 { theta / s } else { 1.0 };
    let pixel = centre_px + Vec2::new(dir.x, dir.y) * (k * radius_px / theta_max_rad);
    (pixel, theta)
}

/// Inverse of [`fisheye_pixel_from_direction`]: the unit direction seen at `pixel` and
/// its θ. Pixels beyond the circle give θ > θ_max (the caller decides).
pub fn fisheye_direction_from_pixel(
    pixel: Vec2,
    centre_px: Vec2,
    radius_px: f32,
    theta_max_rad: f32,
) -> (Vec3, f32) {
    let d = (pixel - centre_px) * (theta_max_rad / radius_px);
    let theta = d.length();
    if theta < 1e-12 {
        return (Vec3::Z, 0.0);
    }
    let (sin_t, cos_t) = theta.sin_cos();
    let xy = d * (sin_t / theta);
    (Vec3::new(xy.x, xy.y, cos_t), theta)
}

/// Rectilinear perspective: `pixel = centre + focal · (x, y) / z` for `z > 0`.
pub fn perspective_pixel_from_direction(dir: Vec3, centre_px: Vec2, focal_px: f32) -> Option<Vec2> {
    if dir.z <= 1e-6 {
        return None;
    }
    Some(centre_px + Vec2::new(dir.x, dir.y) * (focal_px / dir.z))
}

/// Inverse of [`perspective_pixel_from_direction`] (always defined).
pub fn perspective_direction_from_pixel(pixel: Vec2, centre_px: Vec2, focal_px: f32) -> Vec3 {
    let d = (pixel - centre_px) / focal_px;
    Vec3::new(d.x, d.y, 1.0).normalize_or_zero()
}

/// Solid angle of a fisheye pixel at θ relative to the pixel at the centre:
/// `sin θ / θ` (1 at the zenith, 0.64 at the horizon of a 180° dome). Clamped below at
/// 1e-3 so the antipode of a 360° fisheye stays finite.
pub fn fisheye_relative_pixel_solid_angle(theta_rad: f32) -> f32 {
    if theta_rad < 1e-4 {
        1.0
    } else {
        (theta_rad.sin() / theta_rad).max(1e-3)
    }
}

/// Solid angle of a perspective pixel at angle α off the axis, relative to the centre:
/// `cos³ α`.
pub fn perspective_relative_pixel_solid_angle(cos_off_axis: f32) -> f32 {
    cos_off_axis.powi(3).max(1e-3)
}

/// Where the scene is: needed to place the orbiting camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scene {
    /// Orbit centre, world units (the cloud centre, `box_size / 2`).
    pub centre: Vec3,
    /// Largest side of the simulation box, world units (the unit of
    /// [`DomeSettings::distance_box_sides`]).
    pub box_side: f32,
}

impl Scene {
    /// The scene of a simulation box `[0, box_size)`: centred, scaled by its largest side.
    pub fn from_box_size(box_size: [f32; 3]) -> Self {
        let b = Vec3::from_array(box_size);
        Self {
            centre: b * 0.5,
            box_side: b.max_element().max(f32::MIN_POSITIVE),
        }
    }
}

impl Default for Scene {
    fn default() -> Self {
        Self::from_box_size([1.0; 3])
    }
}

/// A view that no camera rule moves: the camera at the origin of the world, looking
/// through `dome_from_world` (the identity when the world is written in the dome frame:
/// x the audience's right, y the front, z the zenith).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedView {
    /// World -> dome frame (a rigid transform that keeps the camera at the origin).
    pub dome_from_world: Mat4,
    /// The distance at which a sprite of the emission look has its nominal brightness
    /// (the follow camera's distance to its target), world units.
    pub reference_distance: f32,
}

/// All geometry of one view: settings resolved to radians, pixels and one transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewGeometry {
    /// Fisheye or perspective.
    pub projection: Projection,
    /// World -> dome frame (rotation and translation; the camera is at the origin).
    pub dome_from_world: Mat4,
    /// Camera position, world units.
    pub camera_world: Vec3,
    /// Camera distance from the orbit centre, world units.
    pub camera_distance: f32,
    /// Target size in pixels (width, height).
    pub size_px: [u32; 2],
    /// Image centre, pixels.
    pub centre_px: Vec2,
    /// Fisheye circle radius, pixels (inscribed: half the smaller side).
    pub radius_px: f32,
    /// Half the fisheye aperture: θ at the circle, radians.
    pub theta_max_rad: f32,
    /// Perspective focal length, pixels.
    pub focal_px: f32,
}

impl ViewGeometry {
    /// Resolves `settings` for a target of `size_px` looking at `scene` (no cloud
    /// frame: the camera orbits the box centre, see [`Self::framed`]).
    pub fn new(settings: &DomeSettings, scene: &Scene, size_px: [u32; 2]) -> Self {
        Self::framed(settings, scene, None, size_px)
    }

    /// As [`Self::new`], with the camera framing `cloud` where the settings ask for it
    /// (follow camera, face-on and edge-on views; [`super::camera::camera_pose`]).
    pub fn framed(
        settings: &DomeSettings,
        scene: &Scene,
        cloud: Option<&CloudFrame>,
        size_px: [u32; 2],
    ) -> Self {
        Self::from_pose(settings, &camera_pose(settings, scene, cloud), size_px)
    }

    /// The geometry of an explicit camera pose (projection, tilt and heading from
    /// `settings`).
    pub fn from_pose(settings: &DomeSettings, pose: &CameraPose, size_px: [u32; 2]) -> Self {
        let camera_world = pose.eye;
        let camera_distance = pose.distance().max(1e-6);
        let view_from_world = glam::camera::rh::view::look_at_mat4(pose.eye, pose.target, pose.up);
        // view (x right, y up, z back) -> dome at zero tilt (x right, y front = down,
        // z zenith = forward): a half turn about x.
        let flip = Mat4::from_rotation_x(std::f32::consts::PI);
        let dome_from_view = match settings.projection {
            Projection::Fisheye => {
                Mat4::from_rotation_z(-settings.heading_deg.to_radians())
                    * Mat4::from_rotation_x(-settings.tilt_deg.to_radians())
                    * flip
            }
            Projection::Perspective => flip,
        };
        let [w, h] = size_px;
        let (wf, hf) = (w as f32, h as f32);
        let fov = settings.perspective_fov_deg.clamp(1.0, 179.0).to_radians();
        Self {
            projection: settings.projection,
            dome_from_world: dome_from_view * view_from_world,
            camera_world,
            camera_distance,
            size_px,
            centre_px: Vec2::new(wf * 0.5, hf * 0.5),
            radius_px: wf.min(hf) * 0.5,
            theta_max_rad: (settings.aperture_deg.clamp(1.0, 360.0) * 0.5).to_radians(),
            focal_px: hf * 0.5 / (fov * 0.5).tan(),
        }
    }

    /// The geometry of a fixed view: the camera at the world origin, the world already
    /// in the dome frame up to `view.dome_from_world` (projection and sizes from
    /// `settings`; its tilt, heading and camera are not used). Several clouds placed on
    /// one dome (`render::explorer`) are drawn through it.
    pub fn fixed(settings: &DomeSettings, view: &FixedView, size_px: [u32; 2]) -> Self {
        // Any valid pose: only the projection's sizes are kept from it.
        let pose = CameraPose {
            eye: Vec3::ZERO,
            target: Vec3::Z,
            up: Vec3::NEG_Y,
        };
        let mut geo = Self::from_pose(settings, &pose, size_px);
        geo.dome_from_world = view.dome_from_world;
        geo.camera_world = view.dome_from_world.inverse().transform_point3(Vec3::ZERO);
        geo.camera_distance = view.reference_distance.max(1e-6);
        geo
    }

    /// The pixel a unit dome-frame direction lands on, or `None` when it is outside the
    /// fisheye circle or behind the perspective camera.
    pub fn pixel_from_direction(&self, dir_dome: Vec3) -> Option<Vec2> {
        match self.projection {
            Projection::Fisheye => {
                let (p, theta) = fisheye_pixel_from_direction(
                    dir_dome,
                    self.centre_px,
                    self.radius_px,
                    self.theta_max_rad,
                );
                (theta <= self.theta_max_rad).then_some(p)
            }
            Projection::Perspective => {
                perspective_pixel_from_direction(dir_dome, self.centre_px, self.focal_px)
            }
        }
    }

    /// The unit dome-frame direction seen at `pixel`, or `None` outside the fisheye
    /// circle.
    pub fn direction_from_pixel(&self, pixel: Vec2) -> Option<Vec3> {
        match self.projection {
            Projection::Fisheye => {
                let (d, theta) = fisheye_direction_from_pixel(
                    pixel,
                    self.centre_px,
                    self.radius_px,
                    self.theta_max_rad,
                );
                (theta <= self.theta_max_rad).then_some(d)
            }
            Projection::Perspective => Some(perspective_direction_from_pixel(
                pixel,
                self.centre_px,
                self.focal_px,
            )),
        }
    }

    /// The dome-frame direction of a world point (unit vector), or `None` at the camera.
    pub fn direction_from_world(&self, world: Vec3) -> Option<Vec3> {
        self.dome_from_world.transform_point3(world).try_normalize()
    }

    /// The pixel a world point lands on (see [`Self::pixel_from_direction`]).
    pub fn pixel_from_world(&self, world: Vec3) -> Option<Vec2> {
        self.direction_from_world(world)
            .and_then(|d| self.pixel_from_direction(d))
    }

    /// The world-space direction (unit vector) that a dome-frame direction points to.
    pub fn world_direction_from_dome(&self, dir_dome: Vec3) -> Vec3 {
        self.dome_from_world
            .inverse()
            .transform_vector3(dir_dome)
            .normalize_or_zero()
    }

    /// Solid angle seen by `pixel` relative to the centre pixel (the tone-map pass
    /// divides by this).
    pub fn relative_pixel_solid_angle(&self, pixel: Vec2) -> f32 {
        match self.projection {
            Projection::Fisheye => {
                let theta = (pixel - self.centre_px).length() / self.radius_px * self.theta_max_rad;
                fisheye_relative_pixel_solid_angle(theta)
            }
            Projection::Perspective => {
                let d = (pixel - self.centre_px).length();
                let cos = self.focal_px / (self.focal_px * self.focal_px + d * d).sqrt();
                perspective_relative_pixel_solid_angle(cos)
            }
        }
    }
}
