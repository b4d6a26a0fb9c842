//!include globals.wgsl
//
// The compute splat's fixed-point sums (splat.wgsl) into the HDR target: one full-screen
// triangle, each pixel its sums times 1 / g.splat_scale. One channel carries the colour
// of the frame (white in the column-density look, the fixed colour in emission).

@group(0) @binding(0) var<storage, read> g: Globals;
@group(0) @binding(1) var<storage, read> sums: array<u32>;

const TWO_POW_32: f32 = 4294967296.0;

@vertex
fn vs_fullscreen(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    // One triangle covering the target.
    let uv = vec2<f32>(f32((vertex << 1u) & 2u), f32(vertex & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// The 64-bit sum whose low word is sums[slot], in flux units.
fn fixed_value(slot: u32) -> f32 {
    return (f32(sums[slot + 1u]) * TWO_POW_32 + f32(sums[slot])) * g.splat_unscale;
}

@fragment
fn fs_resolve(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<u32>(pos.xy);
    let index = p.y * u32(g.size_px.x) + p.x;
    if (g.splat_channels == 1u) {
        var colour = g.fixed_rgb;
        if (g.look == LOOK_COLUMN_DENSITY) {
            colour = vec3<f32>(1.0);
        }
        return vec4<f32>(colour * fixed_value(index * 2u), 0.0);
    }
    let slot = index * 6u;
    return vec4<f32>(fixed_value(slot), fixed_value(slot + 2u), fixed_value(slot + 4u), 0.0);
}
