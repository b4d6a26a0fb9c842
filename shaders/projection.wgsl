// Projection functions shared by the sprite and tone-map shaders.
// NOTE: keep in sync with src/render/projection.rs (tests/render_projection.rs compares
// the two on sample points).
//
// Dome frame: x = right (image right), y = front (image down), z = dome axis (zenith).
// Pixel coordinates: origin at the top-left corner, y down, pixel centres at i + 0.5.

// Fisheye (equidistant): returns (pixel.x, pixel.y, theta). `dir` is a unit vector.
fn fisheye_pixel_from_direction(dir: vec3<f32>, centre_px: vec2<f32>, radius_px: f32, theta_max: f32) -> vec3<f32> {
    let s = length(dir.xy);
    let theta = atan2(s, dir.z);
    var k = 1.0;
    if (s > 1e-12) {
        k = theta / s;
    }
    let pixel = centre_px + dir.xy * (k * radius_px / theta_max);
    return vec3<f32>(pixel, theta);
}

// Inverse fisheye: returns (direction, theta).
fn fisheye_direction_from_pixel(pixel: vec2<f32>, centre_px: vec2<f32>, radius_px: f32, theta_max: f32) -> vec4<f32> {
    let d = (pixel - centre_px) * (theta_max / radius_px);
    let theta = length(d);
    if (theta < 1e-12) {
        return vec4<f32>(0.0, 0.0, 1.0, 0.0);
    }
    let xy = d * (sin(theta) / theta);
    return vec4<f32>(xy, cos(theta), theta);
}

// Perspective: returns (pixel.x, pixel.y, visible 0|1).
fn perspective_pixel_from_direction(dir: vec3<f32>, centre_px: vec2<f32>, focal_px: f32) -> vec3<f32> {
    if (dir.z <= 1e-6) {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    return vec3<f32>(centre_px + dir.xy * (focal_px / dir.z), 1.0);
}

fn perspective_direction_from_pixel(pixel: vec2<f32>, centre_px: vec2<f32>, focal_px: f32) -> vec3<f32> {
    let d = (pixel - centre_px) / focal_px;
    return normalize(vec3<f32>(d, 1.0));
}

// Solid angle of a fisheye pixel at theta relative to the centre pixel: sin(theta)/theta.
fn fisheye_relative_pixel_solid_angle(theta: f32) -> f32 {
    if (theta < 1e-4) {
        return 1.0;
    }
    return max(sin(theta) / theta, 1e-3);
}

// Solid angle of a perspective pixel relative to the centre: cos^3 of the off-axis angle.
fn perspective_relative_pixel_solid_angle(cos_off_axis: f32) -> f32 {
    return max(cos_off_axis * cos_off_axis * cos_off_axis, 1e-3);
}
