//! A camera that frames the cloud: its centre, size (r90) and disk axis from the
//! particles, and the camera pose the settings ask for.
//!
//! Everything here is computed from the particle positions alone (a strided sample of at
//! most [`SAMPLE`] particles, in index order), so a frame's view depends only on that
//! frame's content: exports stay deterministic and `--resume` byte-identical.

use glam::{DVec3, Vec3};

use super::projection::Scene;
use super::settings::{CameraMode, DomeSettings, ViewAxis};

/// Largest number of particles sampled (evenly strided) for the cloud frame.
pub const SAMPLE: usize = 131_072;

/// Below this flattening (1 − smallest / largest second moment, 0 for a sphere) the
/// disk axis is not trusted and blends towards world +z (the presets' rotation axis).
/// Measured: the flagship's sphere at t = 0 has 0.01 (shot noise of the sample); its
/// disk at t = 2 already 0.5.
const ROUND_FLATTENING: f64 = 0.05;
/// Above this flattening the disk axis is used alone.
const FLAT_FLATTENING: f64 = 0.2;

/// Where the cloud is, how big, and how it is oriented.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudFrame {
    /// Centre: mean position of the particles within r90 of the per-axis median.
    pub centre: Vec3,
    /// Radius about `centre` holding 90 % of the sampled particles (of the denser half
    /// where densities are given).
    pub r90: f32,
    /// Disk axis (unit; z component ≥ 0): the axis of least second moment of the
    /// particles within r90, blended towards +z while the cloud is round.
    pub axis: Vec3,
    /// 1 − (smallest / largest eigenvalue of the second-moment tensor): 0 for a sphere,
    /// 1 for an infinitely thin disk.
    pub flattening: f32,
}

impl CloudFrame {
    /// The frame of the particles `x`, `y`, `z`; `None` when there are none.
    pub fn from_positions(x: &[f32], y: &[f32], z: &[f32]) -> Option<Self> {
        Self::from_particles(x, y, z, None)
    }

    /// As [`Self::from_positions`], from the denser half of the particles by cell
    /// `density` (at or above the median of the positive densities). Particles in empty
    /// cells (off the grid of an isolated run without nested grids: they coast away
    /// ballistically) never count.
    pub fn from_particles(
        x: &[f32],
        y: &[f32],
        z: &[f32],
        density: Option<&[f32]>,
    ) -> Option<Self> {
        let n = x.len().min(y.len()).min(z.len());
        if n == 0 {
            return None;
        }
        let stride = n.div_ceil(SAMPLE).max(1);
        let sampled: Vec<usize> = (0..n).step_by(stride).collect();
        // With densities: the denser half of the on-grid particles (cell density at or
        // above their median) is "the cloud"; the expanding envelope that fills the box
        // by t = 4 would otherwise set r90 (measured on the flagship at t = 4: r90 of all
        // on-grid particles 1.19, of the denser half 0.6).
        let threshold = density.and_then(|d| {
            let mut v: Vec<f32> = sampled
                .iter()
                .filter_map(|&i| d.get(i).copied())
                .filter(|v| *v > 0.0 && v.is_finite())
                .collect();
            if v.is_empty() {
                return None;
            }
            let mid = v.len() / 2;
            Some(*v.select_nth_unstable_by(mid, f32::total_cmp).1)
        });
        let pts: Vec<DVec3> = sampled
            .iter()
            .copied()
            .filter(|&i| match (density, threshold) {
                (Some(d), Some(t)) => d.get(i).is_some_and(|&v| v >= t),
                (Some(_), None) => false,
                (None, _) => true,
            })
            .map(|i| DVec3::new(x[i].into(), y[i].into(), z[i].into()))
            .filter(|p| p.is_finite())
            .collect();
        if pts.is_empty() {
            return None;
        }
        let median = |f: fn(&DVec3) -> f64| {
            let mut v: Vec<f64> = pts.iter().map(f).collect();
            let mid = v.len() / 2;
            *v.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let c0 = DVec3::new(median(|p| p.x), median(|p| p.y), median(|p| p.z));
        let r90_about = |c: DVec3| {
            let mut r: Vec<f64> = pts.iter().map(|p| (*p - c).length()).collect();
            let k = ((r.len() - 1) as f64 * 0.9).round() as usize;
            *r.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let r0 = r90_about(c0);
        let inner: Vec<DVec3> = pts
            .iter()
            .copied()
            .filter(|p| (*p - c0).length() <= r0)
            .collect();
        let centre = if inner.is_empty() {
            c0
        } else {
            inner.iter().copied().sum::<DVec3>() / inner.len() as f64
        };
        let r90 = r90_about(centre).max(1e-6);
        let mut m = [[0.0f64; 3]; 3];
        let mut count = 0usize;
        for p in &pts {
            let d = *p - centre;
            if d.length() <= r90 {
                let a = d.to_array();
                for (i, row) in m.iter_mut().enumerate() {
                    for (j, v) in row.iter_mut().enumerate() {
                        *v += a[i] * a[j];
                    }
                }
                count += 1;
            }
        }
        let (values, vectors) = symmetric_eigen(m);
        let (imin, imax) = (0..3).fold((0, 0), |(lo, hi), i| {
            (
                if values[i] < values[lo] { i } else { lo },
                if values[i] > values[hi] { i } else { hi },
            )
        });
        let flattening = if count > 2 && values[imax] > 0.0 {
            (1.0 - values[imin] / values[imax]).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let mut disk = DVec3::from_array(vectors[imin]).normalize_or(DVec3::Z);
        if disk.z < 0.0 {
            disk = -disk;
        }
        let w = smoothstep(ROUND_FLATTENING, FLAT_FLATTENING, flattening);
        let axis = (disk * w + DVec3::Z * (1.0 - w)).normalize_or(DVec3::Z);
        Some(Self {
            centre: centre.as_vec3(),
            r90: r90 as f32,
            axis: axis.as_vec3(),
            flattening: flattening as f32,
        })
    }
}

/// The angular-momentum axis Σ r × v about `centre` (unit; for callers that have
/// velocities, and to check [`CloudFrame::axis`]).
pub fn angular_momentum_axis(centre: Vec3, pos: [&[f32]; 3], vel: [&[f32]; 3]) -> Option<Vec3> {
    let n = pos.iter().chain(&vel).map(|s| s.len()).min()?;
    let mut l = DVec3::ZERO;
    for i in 0..n {
        let r =
            DVec3::new(pos[0][i].into(), pos[1][i].into(), pos[2][i].into()) - centre.as_dvec3();
        let v = DVec3::new(vel[0][i].into(), vel[1][i].into(), vel[2][i].into());
        l += r.cross(v);
    }
    l.try_normalize().map(|a| a.as_vec3())
}

fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Eigenvalues and unit eigenvectors of a symmetric 3×3 matrix (cyclic Jacobi).
fn symmetric_eigen(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..50 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let scale = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= 1e-24 * scale.max(1e-300) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() < 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A' = Jᵀ A J with the rotation J in the (p, q) plane.
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            // Rows p and q change together: indexing is clearer than splitting borrows.
            #[allow(clippy::needless_range_loop)]
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let values = [a[0][0], a[1][1], a[2][2]];
    // Column k of v is the eigenvector of values[k].
    let vectors = [0, 1, 2].map(|k| [v[0][k], v[1][k], v[2][k]]);
    (values, vectors)
}

/// Where the camera stands and looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    /// Eye position, world units.
    pub eye: Vec3,
    /// The point at the camera's forward direction, world units.
    pub target: Vec3,
    /// Up hint for the view (never parallel to `target - eye`).
    pub up: Vec3,
}

impl CameraPose {
    /// Distance from the eye to the target.
    pub fn distance(&self) -> f32 {
        (self.target - self.eye).length()
    }
}

/// The camera distance at which a sphere of radius `r90` subtends the angular radius
/// `framing_radius_deg`: r90 / sin(angle).
pub fn framing_distance(r90: f32, framing_radius_deg: f32) -> f32 {
    r90 / framing_radius_deg.to_radians().sin().max(1e-3)
}

/// The camera pose of `settings` for `scene`, framing `cloud` where the settings ask
/// for it (follow camera; face-on and edge-on views). Without a cloud frame the camera
/// orbits the box centre at `distance_box_sides` about world +z.
pub fn camera_pose(
    settings: &DomeSettings,
    scene: &Scene,
    cloud: Option<&CloudFrame>,
) -> CameraPose {
    let (target, distance) = match (settings.camera, cloud) {
        (CameraMode::Follow, Some(c)) => (
            c.centre,
            framing_distance(c.r90, settings.framing_radius_deg),
        ),
        _ => (scene.centre, settings.distance_box_sides * scene.box_side),
    };
    let distance = distance.max(1e-6);
    let (axis, pitch_deg) = match settings.view_axis {
        ViewAxis::Orbit => (Vec3::Z, settings.orbit_pitch_deg.clamp(-89.0, 89.0)),
        ViewAxis::FaceOn => (cloud.map_or(Vec3::Z, |c| c.axis), 90.0),
        ViewAxis::EdgeOn => (cloud.map_or(Vec3::Z, |c| c.axis), 0.0),
    };
    // In-plane basis: e1 = world x projected into the plane (world y if x is the axis).
    let e1 = (Vec3::X - axis * axis.dot(Vec3::X))
        .try_normalize()
        .unwrap_or_else(|| (Vec3::Y - axis * axis.dot(Vec3::Y)).normalize());
    let e2 = axis.cross(e1);
    let (yaw, pitch) = (settings.orbit_yaw_deg.to_radians(), pitch_deg.to_radians());
    let radial = e1 * yaw.cos() + e2 * yaw.sin();
    let offset = radial * pitch.cos() + axis * pitch.sin();
    // Face-on looks straight down the axis: "up" on the picture is then the in-plane
    // direction away from the camera's azimuth (the limit of the orbit's up as the
    // pitch goes to 90°).
    let up = if pitch_deg.abs() > 89.5 {
        -radial
    } else {
        axis
    };
    CameraPose {
        eye: target + offset * distance,
        target,
        up,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_of_a_rotated_diagonal_matrix() {
        // diag(1, 4, 9) rotated: eigenvalues come back, the smallest's vector too.
        let r = glam::DMat3::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1);
        let m = r * glam::DMat3::from_diagonal(DVec3::new(4.0, 1.0, 9.0)) * r.transpose();
        let a = [0, 1, 2].map(|i| [0, 1, 2].map(|j| m.col(j)[i]));
        let (vals, vecs) = symmetric_eigen(a);
        let mut sorted = vals;
        sorted.sort_by(f64::total_cmp);
        for (got, want) in sorted.iter().zip([1.0, 4.0, 9.0]) {
            assert!((got - want).abs() < 1e-9, "{vals:?}");
        }
        let imin = (0..3).min_by(|&i, &j| vals[i].total_cmp(&vals[j])).unwrap();
        let want = r.col(1);
        let got = DVec3::from_array(vecs[imin]);
        assert!(got.dot(want).abs() > 1.0 - 1e-9, "{got} vs {want}");
    }

    #[test]
    fn a_tilted_disk_gives_its_axis_and_a_sphere_gives_z() {
        // A thin disk of radius 1 about (1, 2, 3), normal n; deterministic lattice.
        let n = Vec3::new(0.3, -0.2, 0.93).normalize();
        let e1 = n.any_orthonormal_vector();
        let e2 = n.cross(e1);
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        for i in 0..200 {
            for j in 0..200 {
                let (u, v) = (i as f32 / 100.0 - 1.0, j as f32 / 100.0 - 1.0);
                if u * u + v * v <= 1.0 {
                    let p = Vec3::new(1.0, 2.0, 3.0)
                        + e1 * u
                        + e2 * v
                        + n * (0.01 * ((i + j) % 3) as f32);
                    x.push(p.x);
                    y.push(p.y);
                    z.push(p.z);
                }
            }
        }
        let f = CloudFrame::from_positions(&x, &y, &z).unwrap();
        assert!(f.axis.dot(n) > 0.9999, "axis {} vs {n}", f.axis);
        // The layers 0, 0.01, 0.02 along n put the mean 0.01 n above (1, 2, 3).
        let want = Vec3::new(1.0, 2.0, 3.0) + n * 0.01;
        assert!((f.centre - want).length() < 1e-3, "centre {}", f.centre);
        // r90 of a uniform disk: sqrt(0.9).
        assert!((f.r90 - 0.9f32.sqrt()).abs() < 0.01, "r90 {}", f.r90);
        // A cube lattice is round in its second moments: the axis falls back to +z.
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        for i in 0..30 {
            for j in 0..30 {
                for k in 0..30 {
                    x.push(i as f32);
                    y.push(j as f32);
                    z.push(k as f32);
                }
            }
        }
        let f = CloudFrame::from_positions(&x, &y, &z).unwrap();
        assert!(f.flattening < ROUND_FLATTENING as f32);
        assert_eq!(f.axis, Vec3::Z);
    }

    #[test]
    fn follow_camera_keeps_the_angular_size() {
        let s = DomeSettings::default();
        let scene = Scene::from_box_size([3.2; 3]);
        for r90 in [1.0f32, 0.4] {
            let c = CloudFrame {
                centre: Vec3::splat(1.6),
                r90,
                axis: Vec3::Z,
                flattening: 0.5,
            };
            let pose = camera_pose(&s, &scene, Some(&c));
            // The angular radius of the sphere of radius r90 as the eye sees it, from the
            // eye's position and the cloud's centre (not from the pose's own distance).
            let angle = (r90 / (c.centre - pose.eye).length()).asin().to_degrees();
            assert!((angle - s.framing_radius_deg).abs() < 1e-3, "{angle}");
            // And the camera looks at the cloud: its centre lies on the forward axis.
            let forward = (pose.target - pose.eye).normalize();
            let to_cloud = (c.centre - pose.eye).normalize();
            assert!(
                forward.dot(to_cloud) > 1.0 - 1e-6,
                "{forward} vs {to_cloud}"
            );
        }
    }
}
