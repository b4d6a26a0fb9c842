// The spherical-mirror warp: the domemaster drawn through a Bourke mesh (two triangles
// per cell, the node intensity as vertex colour). See src/render/pass/warp.rs.
//
// Vertex input: projector position (x in [-aspect, aspect], y in [-1, 1], y up),
// domemaster texture coordinates (u, v with v = 0 at the image bottom), intensity.

// `WarpGlobals` in src/render/pass/warp.rs is its Rust twin (tests/render_uniforms.rs
// compares the two).
struct WarpGlobals {
    // 1 / aspect (width / height) of the target: mesh x is divided by the aspect.
    inv_aspect: f32,
    // 1: decode sRGB after sampling (the source holds sRGB-encoded values in a linear
    // format).
    decode_srgb: u32,
    // 1: encode sRGB before writing (the target is a linear format).
    encode_srgb: u32,
}

@group(0) @binding(0) var<storage, read> w: WarpGlobals;
@group(0) @binding(1) var domemaster: texture_2d<f32>;
@group(0) @binding(2) var domemaster_sampler: sampler;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) intensity: f32,
}

@vertex
fn vs_warp(@location(0) xy: vec2<f32>, @location(1) uvi: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.clip = vec4<f32>(xy.x * w.inv_aspect, xy.y, 0.0, 1.0);
    // Texture rows run top-down: v = 0 (bottom) is texture y = 1.
    out.uv = vec2<f32>(uvi.x, 1.0 - uvi.y);
    out.intensity = uvi.z;
    return out;
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_warp(in: VsOut) -> @location(0) vec4<f32> {
    var rgb = textureSampleLevel(domemaster, domemaster_sampler, in.uv, 0.0).rgb;
    if (w.decode_srgb != 0u) {
        rgb = srgb_to_linear(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)));
    }
    rgb = rgb * max(in.intensity, 0.0);
    if (w.encode_srgb != 0u) {
        rgb = linear_to_srgb(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)));
    }
    return vec4<f32>(rgb, 1.0);
}
