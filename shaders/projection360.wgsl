// The 360° projections: equirectangular and the 3 x 2 cube map.
// NOTE: keep in sync with src/render/projection360.rs (tests/render_projection360.rs
// compares the two on sample points).
//
// Camera frame: x = image right, y = image down, z = forward. Faces by index: 0 front,
// 1 right, 2 back, 3 left, 4 up, 5 down. Layout (column, row): left (0,0), front (1,0),
// right (2,0), back (0,1), up (1,1), down (2,1).

const PI_360: f32 = 3.14159265358979;
const TAU_360: f32 = 6.28318530717959;

fn equirect_direction_from_pixel(pixel: vec2<f32>, size_px: vec2<f32>) -> vec3<f32> {
    let lon = (pixel.x / size_px.x - 0.5) * TAU_360;
    let lat = (0.5 - pixel.y / size_px.y) * PI_360;
    return vec3<f32>(cos(lat) * sin(lon), -sin(lat), cos(lat) * cos(lon));
}

// Columns: right, down, forward of face `face`.
fn cube_face_axes(face: u32) -> mat3x3<f32> {
    let down = vec3<f32>(0.0, 1.0, 0.0);
    switch face {
        case 0u: { return mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), down, vec3<f32>(0.0, 0.0, 1.0)); }
        case 1u: { return mat3x3<f32>(vec3<f32>(0.0, 0.0, -1.0), down, vec3<f32>(1.0, 0.0, 0.0)); }
        case 2u: { return mat3x3<f32>(vec3<f32>(-1.0, 0.0, 0.0), down, vec3<f32>(0.0, 0.0, -1.0)); }
        case 3u: { return mat3x3<f32>(vec3<f32>(0.0, 0.0, 1.0), down, vec3<f32>(-1.0, 0.0, 0.0)); }
        case 4u: { return mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(0.0, -1.0, 0.0)); }
        default: { return mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 0.0, -1.0), vec3<f32>(0.0, 1.0, 0.0)); }
    }
}

// Returns (u, v, face) with (u, v) in [0, 1]^2, x right, y down within the face.
fn cube_face_from_direction(dir: vec3<f32>) -> vec3<f32> {
    var best = 0u;
    var best_dot = -2.0;
    for (var k = 0u; k < 6u; k = k + 1u) {
        let d = dot(dir, cube_face_axes(k)[2]);
        if (d > best_dot) {
            best_dot = d;
            best = k;
        }
    }
    let m = cube_face_axes(best);
    let z = dot(dir, m[2]);
    let a = dot(dir, m[0]) / z;
    let b = dot(dir, m[1]) / z;
    return vec3<f32>((a + 1.0) * 0.5, (b + 1.0) * 0.5, f32(best));
}

fn cube_direction_from_face(face: u32, uv: vec2<f32>) -> vec3<f32> {
    let m = cube_face_axes(face);
    return normalize(m[2] + m[0] * (2.0 * uv.x - 1.0) + m[1] * (2.0 * uv.y - 1.0));
}

fn cube_layout_face(col: u32, row: u32) -> u32 {
    var top = array<u32, 3>(3u, 0u, 1u);
    var bottom = array<u32, 3>(2u, 4u, 5u);
    if (row == 0u) {
        return top[col];
    }
    return bottom[col];
}

fn cubemap_direction_from_pixel(pixel: vec2<f32>, size_px: vec2<f32>) -> vec3<f32> {
    let face_px = size_px.y * 0.5;
    let col = u32(clamp(floor(pixel.x / face_px), 0.0, 2.0));
    let row = u32(clamp(floor(pixel.y / face_px), 0.0, 1.0));
    let uv = vec2<f32>(pixel.x / face_px - f32(col), pixel.y / face_px - f32(row));
    return cube_direction_from_face(cube_layout_face(col, row), uv);
}
