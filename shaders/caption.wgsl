// Captions (src/render/caption.rs), included by tonemap.wgsl: a flat sign in
// the sky, the rectangle centre + u·right + v·up (u, v in -1..1) of the plane tangent to
// the unit sphere at `centre`. Per pixel, the pixel's direction (the inverse projection)
// is intersected with that plane; the sign's texture holds (text coverage, halo alpha).
// NOTE: keep `caption_texture_coordinates` in sync with
// `CaptionPlane::texture_coordinates` in src/render/caption.rs.

// `CaptionGlobals` and `CaptionSign` in src/render/pass/caption.rs are their Rust twins
// (tests/render_uniforms.rs compares them).
// The most signs one frame draws (several clouds, each with its caption).
const CAPTION_SIGNS: u32 = 6u;

struct CaptionSign {
    // unit direction of the sign's centre (projection frame), alpha (0: not drawn)
    centre: vec4<f32>,
    // unit direction along the text, 1 / half-width (tangent-plane units)
    right: vec4<f32>,
    // unit direction towards the top of the letters, 1 / half-height
    up: vec4<f32>,
    // where the sign's texels lie in the caption texture (the signs stacked
    // vertically): s scale, t offset, t scale, unused
    atlas: vec4<f32>,
}

struct CaptionGlobals {
    signs: array<CaptionSign, CAPTION_SIGNS>,
    // x: the number of signs (0: no caption)
    count: vec4<u32>,
}

// Read-only storage, not uniform: Mesa 22.3 lavapipe recompiles a shader that branches
// on uniform values at every bind (docs/rendering.md).
@group(0) @binding(5) var<storage, read> caption: CaptionGlobals;
@group(0) @binding(6) var caption_text: texture_2d<f32>;
@group(0) @binding(7) var caption_sampler: sampler;

// The halo's darkness where it is full (1: black).
const CAPTION_HALO_ALPHA: f32 = 0.75;

// (s, t, inside): texture coordinates of `sg` (s right, t down, 0..1) at the unit
// direction `dir`; inside 0 where `dir` misses the sign.
fn caption_texture_coordinates(sg: CaptionSign, dir: vec3<f32>) -> vec3<f32> {
    let n = dot(dir, sg.centre.xyz);
    if (n <= 1e-4) {
        return vec3<f32>(0.5, 0.5, 0.0);
    }
    let q = dir / n;
    let u = dot(q, sg.right.xyz) * sg.right.w;
    let v = dot(q, sg.up.xyz) * sg.up.w;
    let inside = select(0.0, 1.0, abs(u) <= 1.0 && abs(v) <= 1.0);
    return vec3<f32>((u + 1.0) * 0.5, (1.0 - v) * 0.5, inside);
}

// Composites the captions seen in direction `dir` over the sRGB-encoded colour
// `encoded`, with `coverage` (the fisheye rim) on top of each caption's own alpha.
// Premultiplied white text over a dark halo. `pixel_rad` is the angle one pixel spans
// at the image centre: the mip level comes from it and the sign's texel size (signs
// are small, so the tangent plane's units are angles there), never from screen-space
// derivatives (with them lavapipe drew a line of a coarse level through a sign lying
// on the image's diagonal).
fn caption_over(encoded: vec3<f32>, dir: vec3<f32>, coverage: f32, pixel_rad: f32) -> vec3<f32> {
    var out = encoded;
    let count = min(caption.count.x, CAPTION_SIGNS);
    let texture_px = vec2<f32>(textureDimensions(caption_text));
    for (var k = 0u; k < count; k = k + 1u) {
        let sg = caption.signs[k];
        let st = caption_texture_coordinates(sg, dir);
        let local = clamp(st.xy, vec2<f32>(0.0), vec2<f32>(1.0));
        let at = vec2<f32>(local.x * sg.atlas.x, sg.atlas.y + local.y * sg.atlas.z);
        // Texels per tangent-plane unit along the text: the sign's width in texels over
        // its width (2 / right.w).
        let texels_per_unit = sg.atlas.x * texture_px.x * sg.right.w * 0.5;
        let lod = max(log2(max(texels_per_unit * pixel_rad, 1e-6)), 0.0);
        let texel = textureSampleLevel(caption_text, caption_sampler, at, lod).rg;
        let alpha = sg.centre.w * st.z * coverage;
        let ink = texel.r;
        let cover = (ink + (1.0 - ink) * texel.g * CAPTION_HALO_ALPHA) * alpha;
        out = out * (1.0 - cover) + vec3<f32>(ink * alpha);
    }
    return out;
}
