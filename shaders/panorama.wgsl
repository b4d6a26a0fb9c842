//!include projection360.wgsl
//
// Resamples six 90° perspective faces (a 2D array texture, faces by index as in
// projection360.wgsl) into an equirectangular or 3 x 2 cube-map frame. The faces carry
// radiance per steradian already (the dome renderer's perspective mode divides by the
// pixel solid angle), so resampling keeps the brightness of the fisheye.
// See src/render/pass/panorama.rs.

// `PanoramaGlobals` in src/render/pass/panorama.rs is its Rust twin
// (tests/render_uniforms.rs compares the two and the constants below).
struct PanoramaGlobals {
    // Frame size, pixels.
    size_px: vec2<f32>,
    // PANORAMA_EQUIRECT or PANORAMA_CUBEMAP.
    kind: u32,
    // Side of a face, pixels.
    face_side_px: f32,
    // 1: decode sRGB after sampling (the faces hold sRGB-encoded values).
    decode_srgb: u32,
    // 1: encode sRGB before writing (a linear target).
    encode_srgb: u32,
}

const PANORAMA_EQUIRECT: u32 = 0u;
const PANORAMA_CUBEMAP: u32 = 1u;

@group(0) @binding(0) var<storage, read> p: PanoramaGlobals;
@group(0) @binding(1) var faces: texture_2d_array<f32>;
@group(0) @binding(2) var faces_sampler: sampler;

@vertex
fn vs_fullscreen(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    let x = f32((vertex << 1u) & 2u);
    let y = f32(vertex & 2u);
    return vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
}

fn srgb_to_linear_360(c: vec3<f32>) -> vec3<f32> {
    return select(pow((c + 0.055) / 1.055, vec3<f32>(2.4)), c / 12.92, c <= vec3<f32>(0.04045));
}

fn linear_to_srgb_360(c: vec3<f32>) -> vec3<f32> {
    return select(1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055, c * 12.92, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_panorama(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = p.size_px;
    var dir: vec3<f32>;
    if (p.kind == PANORAMA_EQUIRECT) {
        dir = equirect_direction_from_pixel(pos.xy, size);
    } else {
        dir = cubemap_direction_from_pixel(pos.xy, size);
    }
    let f = cube_face_from_direction(dir);
    // Keep the sample half a texel inside its face (faces are clamped separately).
    let half = 0.5 / p.face_side_px;
    let uv = clamp(f.xy, vec2<f32>(half), vec2<f32>(1.0 - half));
    var rgb = textureSampleLevel(faces, faces_sampler, uv, i32(f.z), 0.0).rgb;
    if (p.decode_srgb != 0u) {
        rgb = srgb_to_linear_360(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)));
    }
    if (p.encode_srgb != 0u) {
        rgb = linear_to_srgb_360(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)));
    }
    return vec4<f32>(rgb, 1.0);
}
