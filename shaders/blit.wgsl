// Copies the dome image onto a window surface (full-screen triangle, 1:1 texels).
@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var src_sampler: sampler;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VsOut {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: VsOut;
    out.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(textureSample(src, src_sampler, in.uv).rgb, 1.0);
}

// For a non-sRGB target when the raw view is missing (no view formats, GL): `src` is
// the sRGB view, so the sample is linear; encode it back to the image's sRGB bytes.
fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(max(c, vec3<f32>(0.0031308)), vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_encode(in: VsOut) -> @location(0) vec4<f32> {
    let c = clamp(textureSample(src, src_sampler, in.uv).rgb, vec3<f32>(0.0), vec3<f32>(1.0));
    return vec4<f32>(srgb_encode(c), 1.0);
}
