//! The 360° projections, written once on the CPU: equirectangular and cube-map frames.
//!
//! NOTE: keep in sync with `shaders/projection360.wgsl` (`tests/gpu/render_projection360.rs`
//! runs the WGSL on sample points and compares).
//!
//! Both work in the *camera frame* of the perspective mode: x = image right, y = image
//! down, z = the camera's forward direction (towards the orbit centre). With zero tilt
//! and heading this is also the fisheye's dome frame (z = zenith).
//!
//! - Equirectangular (2:1): longitude λ = atan2(x, z) ∈ [−π, π] (0 ahead, positive to
//!   the right) across, latitude φ = asin(−y) ∈ [−π/2, π/2] (up positive) down the
//!   image: `pixel = ((λ/2π + 1/2)·W, (1/2 − φ/π)·H)`.
//! - Cube map: six 90° perspective faces ([`CubeFace`]), laid out 3 × 2 in one image
//!   ([`CUBE_LAYOUT`]): top row left, front, right; bottom row back, up, down.
//!
//! Pixel coordinates as in [`crate::render::projection`]: origin top-left, y down.

use glam::{Mat3, Vec2, Vec3};

/// One face of the cube map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CubeFace {
    /// Looking ahead (+z); image up is the camera's up.
    Front = 0,
    /// Looking right (+x); image up is the camera's up.
    Right = 1,
    /// Looking back (−z); image up is the camera's up.
    Back = 2,
    /// Looking left (−x); image up is the camera's up.
    Left = 3,
    /// Looking up (−y); the bottom of the face is towards the front.
    Up = 4,
    /// Looking down (+y); the top of the face is towards the front.
    Down = 5,
}

/// All faces, by index.
pub const CUBE_FACES: [CubeFace; 6] = [
    CubeFace::Front,
    CubeFace::Right,
    CubeFace::Back,
    CubeFace::Left,
    CubeFace::Up,
    CubeFace::Down,
];

/// Where each face sits in the 3 × 2 cube-map image: `CUBE_LAYOUT[row][column]`.
pub const CUBE_LAYOUT: [[CubeFace; 3]; 2] = [
    [CubeFace::Left, CubeFace::Front, CubeFace::Right],
    [CubeFace::Back, CubeFace::Up, CubeFace::Down],
];

impl CubeFace {
    /// The face's (right, down, forward) axes in the camera frame.
    pub fn axes(self) -> (Vec3, Vec3, Vec3) {
        let down = Vec3::Y;
        match self {
            CubeFace::Front => (Vec3::X, down, Vec3::Z),
            CubeFace::Right => (-Vec3::Z, down, Vec3::X),
            CubeFace::Back => (-Vec3::X, down, -Vec3::Z),
            CubeFace::Left => (Vec3::Z, down, -Vec3::X),
            CubeFace::Up => (Vec3::X, Vec3::Z, -Vec3::Y),
            CubeFace::Down => (Vec3::X, -Vec3::Z, Vec3::Y),
        }
    }

    /// The rotation face_from_camera: camera-frame directions to the face's own
    /// perspective frame (x right, y down, z forward).
    pub fn face_from_camera(self) -> Mat3 {
        let (r, d, f) = self.axes();
        Mat3::from_cols(r, d, f).transpose()
    }

    /// The (column, row) of the face in [`CUBE_LAYOUT`].
    pub fn layout_cell(self) -> (u32, u32) {
        for (row, faces) in CUBE_LAYOUT.iter().enumerate() {
            for (col, f) in faces.iter().enumerate() {
                if *f == self {
                    return (col as u32, row as u32);
                }
            }
        }
        unreachable!("every face is in the layout")
    }
}

/// Equirectangular pixel of a unit camera-frame direction in a `size_px` image.
pub fn equirect_pixel_from_direction(dir: Vec3, size_px: Vec2) -> Vec2 {
    let lon = dir.x.atan2(dir.z);
    let lat = (-dir.y).clamp(-1.0, 1.0).asin();
    Vec2::new(
        (lon / std::f32::consts::TAU + 0.5) * size_px.x,
        (0.5 - lat / std::f32::consts::PI) * size_px.y,
    )
}

/// The unit camera-frame direction seen at an equirectangular pixel.
pub fn equirect_direction_from_pixel(pixel: Vec2, size_px: Vec2) -> Vec3 {
    let lon = (pixel.x / size_px.x - 0.5) * std::f32::consts::TAU;
    let lat = (0.5 - pixel.y / size_px.y) * std::f32::consts::PI;
    let (sl, cl) = lon.sin_cos();
    let (sp, cp) = lat.sin_cos();
    Vec3::new(cp * sl, -sp, cp * cl)
}

/// The face a unit direction falls on, and its face coordinates in `[0, 1]²` (x right,
/// y down within the face).
pub fn cube_face_from_direction(dir: Vec3) -> (CubeFace, Vec2) {
    let mut best = CubeFace::Front;
    let mut best_dot = f32::NEG_INFINITY;
    for face in CUBE_FACES {
        let d = dir.dot(face.axes().2);
        if d > best_dot {
            best_dot = d;
            best = face;
        }
    }
    let (r, dn, f) = best.axes();
    let z = dir.dot(f);
    let a = dir.dot(r) / z;
    let b = dir.dot(dn) / z;
    (best, Vec2::new((a + 1.0) * 0.5, (b + 1.0) * 0.5))
}

/// The unit camera-frame direction through face coordinates `uv ∈ [0, 1]²` of `face`.
pub fn cube_direction_from_face(face: CubeFace, uv: Vec2) -> Vec3 {
    let (r, dn, f) = face.axes();
    (f + r * (2.0 * uv.x - 1.0) + dn * (2.0 * uv.y - 1.0)).normalize_or_zero()
}

/// The unit camera-frame direction seen at a pixel of the 3 × 2 cube-map image of
/// `size_px` (faces `size_px.y / 2` square).
pub fn cubemap_direction_from_pixel(pixel: Vec2, size_px: Vec2) -> Vec3 {
    let face_px = size_px.y * 0.5;
    let col = (pixel.x / face_px).floor().clamp(0.0, 2.0) as usize;
    let row = (pixel.y / face_px).floor().clamp(0.0, 1.0) as usize;
    let uv = Vec2::new(
        pixel.x / face_px - col as f32,
        pixel.y / face_px - row as f32,
    );
    cube_direction_from_face(CUBE_LAYOUT[row][col], uv)
}

/// The 3 × 2 cube-map pixel of a unit camera-frame direction.
pub fn cubemap_pixel_from_direction(dir: Vec3, size_px: Vec2) -> Vec2 {
    let face_px = size_px.y * 0.5;
    let (face, uv) = cube_face_from_direction(dir);
    let (col, row) = face.layout_cell();
    Vec2::new((col as f32 + uv.x) * face_px, (row as f32 + uv.y) * face_px)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equirect_round_trips_and_is_oriented() {
        let size = Vec2::new(2048.0, 1024.0);
        // Ahead at the centre, right to the right, up at the top.
        let c = equirect_pixel_from_direction(Vec3::Z, size);
        assert!((c - Vec2::new(1024.0, 512.0)).length() < 1e-3);
        assert!(equirect_pixel_from_direction(Vec3::X, size).x > 1500.0);
        assert!(equirect_pixel_from_direction(-Vec3::Y, size).y < 1.0);
        for i in 0..50 {
            let p = Vec2::new(7.3 + 40.1 * i as f32, 3.7 + 20.3 * i as f32);
            let back = equirect_pixel_from_direction(equirect_direction_from_pixel(p, size), size);
            assert!((back - p).length() < 0.05, "{p} -> {back}");
        }
    }

    #[test]
    fn cube_faces_are_rotations_and_round_trip() {
        for face in CUBE_FACES {
            let m = face.face_from_camera();
            assert!(
                (m.determinant() - 1.0).abs() < 1e-6,
                "{face:?} is a proper rotation"
            );
            assert!((m * face.axes().2 - Vec3::Z).length() < 1e-6);
        }
        let size = Vec2::new(1536.0, 1024.0);
        for j in 0..40 {
            for i in 0..60 {
                let p = Vec2::new((i as f32 + 0.5) * 25.6, (j as f32 + 0.5) * 25.6);
                let d = cubemap_direction_from_pixel(p, size);
                let back = cubemap_pixel_from_direction(d, size);
                assert!((back - p).length() < 0.05, "{p} -> {d} -> {back}");
            }
        }
        // Faces meet: just across the right edge of the front face is the right face.
        let (f, _) = cube_face_from_direction(Vec3::new(1.01, 0.0, 1.0).normalize());
        assert_eq!(f, CubeFace::Right);
        let (f, _) = cube_face_from_direction(Vec3::new(0.0, -1.01, 1.0).normalize());
        assert_eq!(f, CubeFace::Up);
    }
}
