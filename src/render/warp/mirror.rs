//! A warp mesh computed from the geometry of a spherical-mirror projection (after Paul
//! Bourke's method): a projector shines onto a convex spherical mirror near the edge of
//! the dome, and the reflection fills the dome.
//!
//! For each mesh node the projector ray is traced: projector -> first hit on the mirror
//! sphere -> reflection about the mirror's normal -> hit on the dome sphere. The dome
//! point, seen from the dome centre, gives the domemaster coordinates (u, v) of the
//! 180° angular fisheye. Nodes whose ray misses the mirror or lands below the dome's
//! spring line are not drawn (`i = -1`).
//!
//! Intensity: a projector pixel's light is spread over the dome patch it lands on, and a
//! matte dome seen from its centre looks as bright as its illuminance, power / area. So
//! for an evenly lit dome each pixel must carry power in proportion to its patch's area:
//! `i = (A / A_max)^intensity_exponent`, with A from the node's neighbours on the dome.
//!
//! Frame (metres, the renderer's dome frame): origin at the dome centre on the spring
//! line, x = the audience's right, y = the front of the dome, z = the zenith.

use glam::DVec3;

use super::mesh::{WarpMesh, WarpNode};

/// The physical set-up. Lengths in metres in the dome frame (see the module docs).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct MirrorSetup {
    /// Dome radius (default: 2.5, a 5 m dome).
    pub dome_radius_m: f64,
    /// Radius of the spherical mirror (default: 0.3).
    pub mirror_radius_m: f64,
    /// Centre of the mirror sphere (default: (0, -2.0, 0.3): at the back of the dome,
    /// behind the audience, just above the spring line).
    pub mirror_centre_m: [f64; 3],
    /// Projector lens position (default: (0, -0.8, 0.2), in front of the mirror,
    /// pointing back at it).
    pub projector_m: [f64; 3],
    /// Throw ratio: distance / image width (default: 1.9).
    pub throw_ratio: f64,
    /// Vertical lens shift: the optical axis (aimed at the mirror centre) meets the
    /// image at this normalised y (0 = image centre, -1 = bottom edge; default: -0.6, so
    /// the upper part of the mirror, which lights the dome, fills the frame).
    pub lens_shift_y: f64,
    /// Exponent of the area compensation `i = (A / A_max)^e` (default: 1, physical;
    /// 0 turns it off).
    pub intensity_exponent: f64,
}

impl Default for MirrorSetup {
    fn default() -> Self {
        Self {
            dome_radius_m: 2.5,
            mirror_radius_m: 0.3,
            mirror_centre_m: [0.0, -2.0, 0.3],
            projector_m: [0.0, -0.8, 0.2],
            throw_ratio: 1.9,
            lens_shift_y: -0.6,
            intensity_exponent: 1.0,
        }
    }
}

/// A set-up that cannot be traced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("mirror set-up: {field} = {value} is out of range; allowed {allowed}")]
pub struct MirrorSetupError {
    /// The parameter.
    pub field: &'static str,
    /// Its value, formatted.
    pub value: String,
    /// What is allowed.
    pub allowed: String,
}

impl MirrorSetup {
    /// Checks every parameter: positive sizes, the mirror inside the dome, the projector
    /// inside the dome and outside the mirror.
    pub fn validate(&self) -> Result<(), MirrorSetupError> {
        let bad = |field, value: String, allowed: String| {
            Err(MirrorSetupError {
                field,
                value,
                allowed,
            })
        };
        let r = self.dome_radius_m;
        if !(r.is_finite() && r > 0.0 && r <= 100.0) {
            return bad("dome_radius_m", r.to_string(), "(0, 100] m".into());
        }
        let m = self.mirror_radius_m;
        if !(m.is_finite() && m > 0.0 && m < 0.5 * r) {
            return bad(
                "mirror_radius_m",
                m.to_string(),
                format!("(0, {}) m (half the dome radius)", 0.5 * r),
            );
        }
        let c = DVec3::from_array(self.mirror_centre_m);
        if !c.is_finite() || c.length() + m >= r {
            return bad(
                "mirror_centre_m",
                format!("{:?}", self.mirror_centre_m),
                format!("the mirror inside the dome: |centre| + mirror radius < {r} m"),
            );
        }
        let p = DVec3::from_array(self.projector_m);
        if !p.is_finite() || p.length() >= r || (p - c).length() <= m {
            return bad(
                "projector_m",
                format!("{:?}", self.projector_m),
                format!("inside the dome (|p| < {r} m) and outside the mirror"),
            );
        }
        let t = self.throw_ratio;
        if !(t.is_finite() && (0.2..=10.0).contains(&t)) {
            return bad("throw_ratio", t.to_string(), "0.2..=10".into());
        }
        let s = self.lens_shift_y;
        if !(s.is_finite() && (-2.0..=2.0).contains(&s)) {
            return bad("lens_shift_y", s.to_string(), "-2..=2".into());
        }
        let e = self.intensity_exponent;
        if !(e.is_finite() && (0.0..=4.0).contains(&e)) {
            return bad("intensity_exponent", e.to_string(), "0..=4".into());
        }
        Ok(())
    }

    /// Traces one projector point (normalised: x ∈ [−aspect, aspect], y ∈ [−1, 1]):
    /// the mirror hit, the reflected direction and the dome hit, or `None` when the ray
    /// misses the mirror or lands below the spring line.
    pub fn trace(&self, x: f64, y: f64, aspect: f64) -> Option<MirrorRay> {
        let p = DVec3::from_array(self.projector_m);
        let c = DVec3::from_array(self.mirror_centre_m);
        let forward = (c - p).normalize();
        let right = forward.cross(DVec3::Z).try_normalize()?;
        let up = right.cross(forward);
        // tan of the half-width is 1 / (2 · throw) at x = ±aspect; square pixels.
        let k = 1.0 / (2.0 * self.throw_ratio * aspect);
        let dir = (forward + right * (x * k) + up * ((y - self.lens_shift_y) * k)).normalize();
        let mirror = first_hit_from_outside(p, dir, c, self.mirror_radius_m)?;
        let normal = (mirror - c) / self.mirror_radius_m;
        let reflected = dir - 2.0 * dir.dot(normal) * normal;
        let dome = exit_from_inside(mirror, reflected, self.dome_radius_m)?;
        (dome.z >= 0.0).then_some(MirrorRay {
            mirror_point: mirror,
            reflected,
            dome_point: dome,
        })
    }

    /// The warp mesh of this set-up for a projector of `aspect` (width / height), with
    /// `nx × ny` nodes.
    pub fn mesh(&self, nx: usize, ny: usize, aspect: f64) -> Result<WarpMesh, MirrorSetupError> {
        self.validate()?;
        if !(aspect.is_finite() && (0.25..=4.0).contains(&aspect)) {
            return Err(MirrorSetupError {
                field: "aspect",
                value: aspect.to_string(),
                allowed: "0.25..=4 (projector width / height)".into(),
            });
        }
        if !super::mesh::NODES_PER_SIDE.contains(&nx) || !super::mesh::NODES_PER_SIDE.contains(&ny)
        {
            return Err(MirrorSetupError {
                field: "nodes",
                value: format!("{nx}x{ny}"),
                allowed: "2..=4096 per side".into(),
            });
        }
        let pos = |ix: usize, iy: usize| {
            (
                aspect * (2.0 * ix as f64 / (nx - 1) as f64 - 1.0),
                2.0 * iy as f64 / (ny - 1) as f64 - 1.0,
            )
        };
        let hits: Vec<Option<DVec3>> = (0..ny)
            .flat_map(|iy| (0..nx).map(move |ix| (ix, iy)))
            .map(|(ix, iy)| {
                let (x, y) = pos(ix, iy);
                self.trace(x, y, aspect).map(|r| r.dome_point)
            })
            .collect();
        let at = |ix: usize, iy: usize| hits[iy * nx + ix];
        // Dome area per node from the neighbours (central differences, one-sided at the
        // edges of the drawn region).
        let diff = |a: Option<DVec3>, here: DVec3, b: Option<DVec3>| match (a, b) {
            (Some(a), Some(b)) => Some((b - a) * 0.5),
            (None, Some(b)) => Some(b - here),
            (Some(a), None) => Some(here - a),
            (None, None) => None,
        };
        let mut areas = vec![0.0f64; nx * ny];
        for iy in 0..ny {
            for ix in 0..nx {
                let Some(h) = at(ix, iy) else { continue };
                let l = if ix > 0 { at(ix - 1, iy) } else { None };
                let r = if ix + 1 < nx { at(ix + 1, iy) } else { None };
                let d = if iy > 0 { at(ix, iy - 1) } else { None };
                let u = if iy + 1 < ny { at(ix, iy + 1) } else { None };
                if let (Some(dx), Some(dy)) = (diff(l, h, r), diff(d, h, u)) {
                    areas[iy * nx + ix] = dx.cross(dy).length();
                }
            }
        }
        let max_area = areas.iter().cloned().fold(0.0, f64::max);
        let nodes = (0..nx * ny)
            .map(|k| {
                let (x, y) = pos(k % nx, k / nx);
                match hits[k] {
                    Some(h) if max_area > 0.0 && areas[k] > 0.0 => {
                        let (u, v) = domemaster_uv(h);
                        WarpNode {
                            x: x as f32,
                            y: y as f32,
                            u: u as f32,
                            v: v as f32,
                            intensity: (areas[k] / max_area).powf(self.intensity_exponent) as f32,
                        }
                    }
                    _ => WarpNode {
                        x: x as f32,
                        y: y as f32,
                        u: -1.0,
                        v: -1.0,
                        intensity: -1.0,
                    },
                }
            })
            .collect();
        Ok(WarpMesh { nx, ny, nodes })
    }
}

/// One traced projector ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirrorRay {
    /// Where it hits the mirror, metres.
    pub mirror_point: DVec3,
    /// Its direction after the reflection (unit).
    pub reflected: DVec3,
    /// Where it hits the dome, metres.
    pub dome_point: DVec3,
}

/// Domemaster texture coordinates (v = 0 at the bottom = the front) of a point on the
/// dome seen from the centre: the 180° angular fisheye, r = θ / (π/2) in half-images.
pub fn domemaster_uv(point: DVec3) -> (f64, f64) {
    let d = point.normalize();
    let s = (d.x * d.x + d.y * d.y).sqrt();
    let theta = s.atan2(d.z);
    let r = theta / std::f64::consts::FRAC_PI_2;
    if s < 1e-15 {
        return (0.5, 0.5);
    }
    // Image right = dome x; image down = dome y (front), so v (up) falls with y.
    (0.5 + 0.5 * r * d.x / s, 0.5 - 0.5 * r * d.y / s)
}

/// The inverse of [`domemaster_uv`]: the unit direction from the dome centre.
pub fn direction_from_domemaster_uv(u: f64, v: f64) -> DVec3 {
    let (dx, dy) = (2.0 * u - 1.0, -(2.0 * v - 1.0));
    let r = (dx * dx + dy * dy).sqrt();
    if r < 1e-15 {
        return DVec3::Z;
    }
    let theta = r * std::f64::consts::FRAC_PI_2;
    DVec3::new(dx / r * theta.sin(), dy / r * theta.sin(), theta.cos())
}

fn first_hit_from_outside(origin: DVec3, dir: DVec3, centre: DVec3, radius: f64) -> Option<DVec3> {
    let oc = origin - centre;
    let b = dir.dot(oc);
    let c = oc.length_squared() - radius * radius;
    let disc = b * b - c;
    if c <= 0.0 || disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then(|| origin + dir * t)
}

fn exit_from_inside(origin: DVec3, dir: DVec3, radius: f64) -> Option<DVec3> {
    let b = dir.dot(origin);
    let c = origin.length_squared() - radius * radius;
    let disc = b * b - c;
    if c >= 0.0 || disc < 0.0 {
        return None;
    }
    Some(origin + dir * (-b + disc.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domemaster_uv_round_trips_and_is_oriented() {
        // Zenith at the centre, the front at the bottom (v -> 0), the right at u -> 1.
        assert_eq!(domemaster_uv(DVec3::Z), (0.5, 0.5));
        let (u, v) = domemaster_uv(DVec3::Y);
        assert!((u - 0.5).abs() < 1e-12 && v.abs() < 1e-12);
        let (u, v) = domemaster_uv(DVec3::X);
        assert!((u - 1.0).abs() < 1e-12 && (v - 0.5).abs() < 1e-12);
        for &(u, v) in &[(0.3, 0.7), (0.9, 0.5), (0.5, 0.01), (0.2, 0.25)] {
            let (u2, v2) = domemaster_uv(direction_from_domemaster_uv(u, v));
            assert!((u - u2).abs() < 1e-12 && (v - v2).abs() < 1e-12);
        }
    }

    /// Checks the mesh from its (u, v) alone, without the tracer: the dome point read
    /// back from (u, v) must be reachable by a mirror reflection that obeys the law of
    /// reflection (incoming and outgoing rays at equal angles to the normal, in one plane).
    #[test]
    fn default_mesh_obeys_the_law_of_reflection() {
        let setup = MirrorSetup::default();
        let aspect = 16.0 / 9.0;
        let mesh = setup.mesh(41, 23, aspect).unwrap();
        let p = DVec3::from_array(setup.projector_m);
        let c = DVec3::from_array(setup.mirror_centre_m);
        let mut drawn = 0;
        for node in mesh.nodes.iter().filter(|n| n.is_drawn()) {
            drawn += 1;
            let ray = setup
                .trace(f64::from(node.x), f64::from(node.y), aspect)
                .expect("drawn nodes trace");
            let m = ray.mirror_point;
            assert!(((m - c).length() - setup.mirror_radius_m).abs() < 1e-9);
            let n = (m - c).normalize();
            let incoming = (m - p).normalize();
            // The dome point from the file's (u, v) (f32 in the mesh: 1e-6 of a
            // half-image is 1.6e-6 rad; the angle tolerance 1e-4 rad covers it with the
            // geometry's lever arm of a few metres).
            let dome = direction_from_domemaster_uv(f64::from(node.u), f64::from(node.v))
                * setup.dome_radius_m;
            let outgoing = (dome - m).normalize();
            let cos_in = -incoming.dot(n);
            let cos_out = outgoing.dot(n);
            assert!(cos_in > 0.0, "front side of the mirror");
            assert!(
                (cos_in - cos_out).abs() < 1e-4,
                "equal angles: {cos_in} vs {cos_out}"
            );
            let coplanar = incoming.cross(n).dot(outgoing);
            assert!(coplanar.abs() < 1e-4, "coplanar: {coplanar}");
            assert!(node.intensity > 0.0 && node.intensity <= 1.0);
        }
        // The mirror is round and the frame 16:9: a good share of the nodes are drawn,
        // not all.
        let share = drawn as f64 / mesh.nodes.len() as f64;
        assert!((0.2..0.95).contains(&share), "drawn share {share}");
        assert!(
            mesh.nodes.iter().any(|n| n.intensity == 1.0),
            "normalised to a maximum of 1"
        );
    }

    #[test]
    fn default_mesh_is_symmetric_and_reaches_the_zenith_and_the_front() {
        let mesh = MirrorSetup::default().mesh(41, 23, 16.0 / 9.0).unwrap();
        // Mirror and projector on the y-z plane: node (ix, iy) and (nx-1-ix, iy) map to
        // u and 1-u (f32 rounding of the written values: 1e-5).
        for iy in 0..mesh.ny {
            for ix in 0..mesh.nx {
                let a = mesh.node(ix, iy);
                let b = mesh.node(mesh.nx - 1 - ix, iy);
                assert_eq!(a.is_drawn(), b.is_drawn());
                if a.is_drawn() {
                    assert!((a.u + b.u - 1.0).abs() < 1e-5 && (a.v - b.v).abs() < 1e-5);
                }
            }
        }
        let drawn: Vec<_> = mesh.nodes.iter().filter(|n| n.is_drawn()).collect();
        let near = |u: f32, v: f32| drawn.iter().any(|n| (n.u - u).hypot(n.v - v) < 0.05);
        assert!(near(0.5, 0.5), "the zenith is covered");
        assert!(near(0.5, 0.02), "the front of the dome is covered");
        assert!(near(0.02, 0.5) && near(0.98, 0.5), "the sides are covered");
    }

    #[test]
    fn impossible_setups_are_refused() {
        let mut s = MirrorSetup {
            mirror_centre_m: [0.0, -2.4, 0.3],
            ..Default::default()
        };
        let e = s.validate().unwrap_err().to_string();
        assert!(
            e.contains("mirror_centre_m") && e.contains("inside the dome"),
            "{e}"
        );
        s = MirrorSetup {
            projector_m: [0.0, -2.0, 0.35],
            ..Default::default()
        };
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("projector_m")
        );
        s = MirrorSetup {
            throw_ratio: 0.0,
            ..Default::default()
        };
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("throw_ratio")
        );
        assert!(MirrorSetup::default().mesh(1, 10, 1.0).is_err());
        assert!(MirrorSetup::default().mesh(10, 10, 0.0).is_err());
    }
}
