// Captions (src/render/caption.rs), included by tonemap.wgsl: a flat sign in
// the sky, the rectangle centre + u·right + v·up (u, v in -1..1) of the plane tangent to
// the unit sphere at `centre`. Per pixel, the pixel's direction (the inverse projection)
// is intersected with that plane; the sign's texture holds (text coverage, halo alpha).
// NOTE: keep `caption_texture_coordinates` in sync with
// `CaptionPlane::texture_coordinates` in src/render/caption.rs.

// `CaptionGlobals` in src/render/pass/caption.rs is its Rust twin (the uniform layout
// test in src/render/gpu/uniforms.rs compares the two).
struct CaptionGlobals {
    // unit direction of the sign's centre (projection frame), alpha (0: no caption)
    centre: vec4<f32>,
    // unit direction along the text, 1 / half-width (tangent-plane units)
    right: vec4<f32>,
    // unit direction towards the top of the letters, 1 / half-height
    up: vec4<f32>,
}

// Read-only storage, not uniform: Mesa 22.3 lavapipe recompiles a shader that branches
// on uniform values at every bind (docs/rendering.md).
@group(0) @binding(5) var<storage, read> caption: CaptionGlobals;
@group(0) @binding(6) var caption_text: texture_2d<f32>;
@group(0) @binding(7) var caption_sampler: sampler;

// The halo's darkness where it is full (1: black).
const CAPTION_HALO_ALPHA: f32 = 0.75;

// (s, t, inside): texture coordinates of the sign (s right, t down, 0..1) at the unit
// direction `dir`; inside 0 where `dir` misses the sign.
fn caption_texture_coordinates(dir: vec3<f32>) -> vec3<f32> {
    let n = dot(dir, caption.centre.xyz);
    if (n <= 1e-4) {
        return vec3<f32>(0.5, 0.5, 0.0);
    }
    let q = dir / n;
    let u = dot(q, caption.right.xyz) * caption.right.w;
    let v = dot(q, caption.up.xyz) * caption.up.w;
    let inside = select(0.0, 1.0, abs(u) <= 1.0 && abs(v) <= 1.0);
    return vec3<f32>((u + 1.0) * 0.5, (1.0 - v) * 0.5, inside);
}

// Composites the caption seen in direction `dir` over the sRGB-encoded colour `encoded`,
// with `coverage` (the fisheye rim) on top of the caption's own alpha. Premultiplied
// white text over a dark halo. Call in uniform control flow (it samples with implicit
// derivatives; the early return depends on a uniform only).
fn caption_over(encoded: vec3<f32>, dir: vec3<f32>, coverage: f32) -> vec3<f32> {
    // No caption (or alpha 0): nothing to do; the branch is uniform (a uniform value).
    if (caption.centre.w <= 0.0) {
        return encoded;
    }
    let st = caption_texture_coordinates(dir);
    let texel = textureSample(caption_text, caption_sampler, clamp(st.xy, vec2<f32>(0.0), vec2<f32>(1.0))).rg;
    let alpha = caption.centre.w * st.z * coverage;
    let ink = texel.r;
    let cover = (ink + (1.0 - ink) * texel.g * CAPTION_HALO_ALPHA) * alpha;
    return encoded * (1.0 - cover) + vec3<f32>(ink * alpha);
}
