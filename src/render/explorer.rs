//! Several clouds in one sky: the δ explorer's dome layout.
//!
//! Each cloud (one run of an ensemble, `sim::ensemble`) keeps its own simulation
//! coordinates; [`ExplorerView`] gives each a rigid transform `dome_from_cloud` into
//! the dome frame (x the audience's right, y the front, z the zenith; the viewer at the
//! origin) that puts it at its [`CloudPlacement`] on the dome. The transform is one
//! camera rule applied to every cloud alike: the settings' camera
//! ([`camera_pose`]: follow or box, orbit, face-on or edge-on) frames each cloud by its
//! own centre and disk axis, at one distance shared by all (the follow camera's distance
//! for the largest r90), and the camera's view is then turned to look from the dome
//! centre towards the cloud's place, its up towards the zenith. So every cloud is seen
//! the same way and at the same scale: differences on the dome are differences in the
//! physics.
//!
//! The placed clouds are drawn as one particle set through a [`FixedView`]
//! ([`DomeRenderer::set_fixed_view`]): one frame, one histogram, one column-density
//! range (exposure) for all clouds, so brightness compares across them. Each cloud gets
//! a caption below it naming its run ([`ExplorerView::captions`]).
//!
//! [`ExplorerView::cloud_centre_dome`] is the CPU twin of the placement: where each
//! cloud's centre lands, which `tests/gpu/explore.rs` compares with the rendered frame.

use glam::{Mat4, Vec3, Vec4};
use serde::{Deserialize, Serialize};

use super::RenderError;
use super::camera::{CloudFrame, camera_pose};
use super::caption::CaptionSpec;
use super::particles::ParticleSet;
use super::projection::{FixedView, Scene};
use super::renderer::DomeRenderer;
use super::settings::{CameraMode, DomeSettings};

/// How the clouds are arranged on the dome: a ring at one elevation, equally spaced in
/// azimuth and symmetric about the front (two clouds at ±90°, four at ±45° and ±135°,
/// ...), the first cloud leftmost behind, the others following towards the right.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ExplorerLayout {
    /// Elevation of every cloud's centre above the horizon, degrees, 10..=60 (default:
    /// 35, the middle of the fulldome safe-action area 10°-60°).
    pub elevation_deg: f32,
    /// Turns the whole ring, degrees towards the audience's right (default: 0).
    pub azimuth_offset_deg: f32,
    /// Gap between a cloud's framed edge (1.7 of the largest r90) and the top of its
    /// caption, degrees (default: 1).
    pub caption_gap_deg: f32,
}

impl Default for ExplorerLayout {
    fn default() -> Self {
        Self {
            elevation_deg: 35.0,
            azimuth_offset_deg: 0.0,
            caption_gap_deg: 1.0,
        }
    }
}

/// How far below a cloud's centre its caption starts, in units of the angular radius
/// of the largest r90: the flagship's disk at t = 6 reaches about 1.7 r90.
const CAPTION_DROP_R90: f32 = 1.7;

impl ExplorerLayout {
    /// Checks the values against their ranges.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |name, value: f32, allowed| {
            Err(RenderError::Settings(super::settings::SettingError {
                name,
                value: value.to_string(),
                allowed,
            }))
        };
        if !(10.0..=60.0).contains(&self.elevation_deg) {
            return bad("elevation_deg", self.elevation_deg, "10 ..= 60");
        }
        if !self.azimuth_offset_deg.is_finite() {
            return bad(
                "azimuth_offset_deg",
                self.azimuth_offset_deg,
                "a finite angle",
            );
        }
        if !(0.0..=20.0).contains(&self.caption_gap_deg) {
            return bad("caption_gap_deg", self.caption_gap_deg, "0 ..= 20");
        }
        Ok(())
    }

    /// The places of `count` clouds, in order.
    pub fn placements(&self, count: usize) -> Vec<CloudPlacement> {
        let step = 360.0 / count.max(1) as f32;
        (0..count)
            .map(|k| CloudPlacement {
                azimuth_deg: self.azimuth_offset_deg + (k as f32 + 0.5) * step - 180.0,
                elevation_deg: self.elevation_deg,
            })
            .collect()
    }
}

/// Where one cloud's centre sits on the dome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudPlacement {
    /// Azimuth from the front towards the audience's right, degrees.
    pub azimuth_deg: f32,
    /// Elevation above the horizon, degrees.
    pub elevation_deg: f32,
}

impl CloudPlacement {
    /// The unit direction of the place, dome frame.
    pub fn direction(&self) -> Vec3 {
        let (az, el) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.to_radians(),
        );
        Vec3::new(el.cos() * az.sin(), el.cos() * az.cos(), el.sin())
    }

    /// The rotation `dome_from_view` of a camera at the dome centre looking at the
    /// place: view x (right) along the circle of constant elevation towards the
    /// audience's right, view y (up) towards the zenith, view z (backwards) towards the
    /// dome centre (the frame of `render::caption`'s signs).
    pub fn dome_from_view(&self) -> Mat4 {
        let d = self.direction();
        let az = self.azimuth_deg.to_radians();
        let right = Vec3::new(az.cos(), -az.sin(), 0.0);
        let up = right.cross(d);
        Mat4::from_cols(right.extend(0.0), up.extend(0.0), (-d).extend(0.0), Vec4::W)
    }
}

/// One cloud of the particles handed to [`ExplorerView::place`]: its label and the
/// range of its particles.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CloudSlice {
    /// What its caption says ("δ = 0.3").
    pub label: String,
    /// Its particles' indices in the combined arrays.
    pub range: std::ops::Range<usize>,
}

/// The clouds of one frame placed on the dome.
#[derive(Clone, Debug, PartialEq)]
pub struct ExplorerView {
    /// Each cloud's place, in order.
    pub placements: Vec<CloudPlacement>,
    /// Each cloud's frame (centre, r90, disk axis) in its own coordinates.
    pub frames: Vec<CloudFrame>,
    /// Each cloud's simulation coordinates -> the dome frame.
    pub dome_from_cloud: Vec<Mat4>,
    /// The distance every cloud is seen from, world units.
    pub distance: f32,
    /// Angular radius of the largest r90 at that distance, degrees.
    pub r90_angle_deg: f32,
    /// The layout.
    pub layout: ExplorerLayout,
}

impl ExplorerView {
    /// The view of clouds with the `frames` (`None`: an empty cloud, framed as a
    /// sphere of a quarter box side about the box centre) under the camera rule of
    /// `settings` in `scene` (one run's box), placed by `layout`.
    pub fn new(
        settings: &DomeSettings,
        layout: &ExplorerLayout,
        scene: &Scene,
        frames: &[Option<CloudFrame>],
    ) -> Self {
        let frames: Vec<CloudFrame> = frames
            .iter()
            .map(|f| {
                f.unwrap_or(CloudFrame {
                    centre: scene.centre,
                    r90: 0.25 * scene.box_side,
                    axis: Vec3::Z,
                    flattening: 0.0,
                })
            })
            .collect();
        let r90 = frames.iter().map(|f| f.r90).fold(1e-6, f32::max);
        let placements = layout.placements(frames.len());
        let mut distance = 0.0f32;
        let dome_from_cloud = frames
            .iter()
            .zip(&placements)
            .map(|(f, place)| {
                // The same rule for every cloud: its own centre and axis, the shared r90.
                let framed = CloudFrame { r90, ..*f };
                let pose = camera_pose(settings, scene, Some(&framed));
                distance = pose.distance().max(1e-6);
                let view_from_cloud =
                    glam::camera::rh::view::look_at_mat4(pose.eye, pose.target, pose.up);
                place.dome_from_view() * view_from_cloud
            })
            .collect();
        let r90_angle_deg = match settings.camera {
            CameraMode::Follow => settings.framing_radius_deg,
            CameraMode::Box => (r90 / distance.max(r90))
                .clamp(0.0, 1.0)
                .asin()
                .to_degrees(),
        };
        Self {
            placements,
            frames,
            dome_from_cloud,
            distance,
            r90_angle_deg,
            layout: *layout,
        }
    }

    /// The fixed view the placed clouds are drawn through (the dome frame itself).
    pub fn fixed_view(&self) -> FixedView {
        FixedView {
            dome_from_world: Mat4::IDENTITY,
            reference_distance: self.distance,
        }
    }

    /// Where cloud `k`'s centre lands, dome frame (at its placement's direction, the
    /// shared distance away).
    pub fn cloud_centre_dome(&self, k: usize) -> Option<Vec3> {
        let m = self.dome_from_cloud.get(k)?;
        Some(m.transform_point3(self.frames[k].centre))
    }

    /// One caption per cloud, centred below it, naming it by `labels[k]`.
    pub fn captions(&self, labels: &[&str]) -> Vec<CaptionSpec> {
        let drop = CAPTION_DROP_R90 * self.r90_angle_deg + self.layout.caption_gap_deg;
        self.placements
            .iter()
            .zip(labels)
            .map(|(p, label)| {
                let mut spec = CaptionSpec::new(*label, 0.0, p.azimuth_deg);
                let lines = label.split('\n').count() as f32;
                // The block's centre below its top: half its lines' height.
                let half_block = 0.5 * spec.size_deg * (1.6 * lines);
                spec.alt_deg = (p.elevation_deg - drop - half_block).clamp(-90.0, 90.0);
                spec
            })
            .collect()
    }

    /// Writes the positions of `particles` (the clouds' own coordinates; `clouds`
    /// says which particles are whose) placed on the dome into `x`, `y`, `z`
    /// (replacing their contents; particles in no cloud are left at the viewer, the
    /// origin, where the near cull drops them).
    pub fn place(
        &self,
        particles: &ParticleSet<'_>,
        clouds: &[CloudSlice],
        out: &mut [Vec<f32>; 3],
    ) {
        let n = particles.len();
        for axis in out.iter_mut() {
            axis.clear();
            axis.resize(n, 0.0);
        }
        let [ox, oy, oz] = out;
        for (m, c) in self.dome_from_cloud.iter().zip(clouds) {
            let range = c.range.start.min(n)..c.range.end.min(n);
            for i in range {
                let p =
                    m.transform_point3(Vec3::new(particles.x[i], particles.y[i], particles.z[i]));
                ox[i] = p.x;
                oy[i] = p.y;
                oz[i] = p.z;
            }
        }
    }
}

/// The explorer's state on the render side: its layout and the placed positions
/// (kept to reuse their allocation).
#[derive(Debug, Default)]
pub struct Explorer {
    /// Where the clouds go.
    pub layout: ExplorerLayout,
    placed: [Vec<f32>; 3],
}

impl Explorer {
    /// An explorer with `layout`.
    pub fn new(layout: ExplorerLayout) -> Self {
        Self {
            layout,
            placed: Default::default(),
        }
    }

    /// Places the `clouds` of `particles` (each in its own simulation coordinates, in
    /// a box of `box_size`) by the renderer's settings and this layout, uploads them as
    /// one particle set, and sets the renderer's fixed view and captions (the clouds',
    /// then `extra_caption`, a show's own caption). Returns the view (the placement's
    /// CPU twin).
    #[allow(clippy::too_many_arguments)] // one upload: the GPU, the particles, where they go
    pub fn upload(
        &mut self,
        renderer: &mut DomeRenderer,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        particles: &ParticleSet<'_>,
        clouds: &[CloudSlice],
        box_size: [f32; 3],
        extra_caption: Option<&CaptionSpec>,
    ) -> Result<ExplorerView, RenderError> {
        self.layout.validate()?;
        let scene = Scene::from_box_size(box_size);
        let frames: Vec<Option<CloudFrame>> = clouds
            .iter()
            .map(|c| {
                let r = c.range.start.min(particles.len())..c.range.end.min(particles.len());
                CloudFrame::from_particles(
                    &particles.x[r.clone()],
                    &particles.y[r.clone()],
                    &particles.z[r.clone()],
                    particles.density.map(|d| &d[r.clone()]),
                )
            })
            .collect();
        let view = ExplorerView::new(renderer.settings(), &self.layout, &scene, &frames);
        view.place(particles, clouds, &mut self.placed);
        let labels: Vec<&str> = clouds.iter().map(|c| c.label.as_str()).collect();
        let mut captions = view.captions(&labels);
        captions.extend(extra_caption.cloned());
        renderer.set_captions(&captions)?;
        renderer.set_scene(scene);
        renderer.set_fixed_view(Some(view.fixed_view()));
        let [x, y, z] = &self.placed;
        renderer.upload_particles(
            device,
            queue,
            &ParticleSet {
                x,
                y,
                z,
                ..*particles
            },
        )?;
        Ok(view)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::settings::ViewAxis;

    fn frame(centre: Vec3, r90: f32, axis: Vec3) -> Option<CloudFrame> {
        Some(CloudFrame {
            centre,
            r90,
            axis,
            flattening: 0.5,
        })
    }

    /// Every cloud's centre lands at its place, the shared distance away, and the
    /// face-on rule turns each cloud's own disk axis towards the viewer.
    #[test]
    fn each_centre_lands_at_its_place_and_each_disk_faces_the_viewer() {
        let settings = DomeSettings {
            view_axis: ViewAxis::FaceOn,
            ..DomeSettings::default()
        };
        let scene = Scene::from_box_size([3.2; 3]);
        let axes = [
            Vec3::Z,
            Vec3::new(0.3, 0.1, 0.9).normalize(),
            Vec3::X,
            Vec3::Y,
        ];
        let frames: Vec<_> = axes
            .iter()
            .enumerate()
            .map(|(k, a)| {
                frame(
                    Vec3::splat(1.6) + 0.1 * k as f32 * Vec3::X,
                    0.5 + 0.1 * k as f32,
                    *a,
                )
            })
            .collect();
        let layout = ExplorerLayout::default();
        let v = ExplorerView::new(&settings, &layout, &scene, &frames);
        let places = layout.placements(4);
        for k in 0..4 {
            let c = v.cloud_centre_dome(k).unwrap();
            assert!(
                (c.length() - v.distance).abs() < 1e-4 * v.distance,
                "{k}: {c}"
            );
            assert!(
                c.normalize().dot(places[k].direction()) > 1.0 - 1e-6,
                "{k}: {c}"
            );
            let axis_dome = v.dome_from_cloud[k].transform_vector3(axes[k]);
            assert!(
                axis_dome.dot(-places[k].direction()).abs() > 1.0 - 1e-5,
                "{k}: {axis_dome}"
            );
        }
        // Azimuths -135, -45, 45, 135 at 35° elevation.
        let az: Vec<f32> = places.iter().map(|p| p.azimuth_deg).collect();
        assert_eq!(az, vec![-135.0, -45.0, 45.0, 135.0]);
        // The shared distance frames the largest r90 (0.8) at the framing radius.
        let want = crate::render::camera::framing_distance(0.8, settings.framing_radius_deg);
        assert!((v.distance - want).abs() < 1e-4, "{} vs {want}", v.distance);
    }

    #[test]
    fn captions_sit_below_their_clouds() {
        let scene = Scene::from_box_size([3.2; 3]);
        let frames = vec![frame(Vec3::splat(1.6), 0.5, Vec3::Z); 3];
        let v = ExplorerView::new(
            &DomeSettings::default(),
            &ExplorerLayout::default(),
            &scene,
            &frames,
        );
        let caps = v.captions(&["δ = 0.1", "δ = 0.3", "δ = 0.5"]);
        for (c, p) in caps.iter().zip(&v.placements) {
            assert_eq!(c.az_deg, p.azimuth_deg);
            assert!(c.alt_deg < p.elevation_deg - 1.7 * 12.0, "{c:?}");
            c.validate().unwrap();
        }
    }
}
