//!include footprint.wgsl
//
// The triangle path: particles as camera-facing gaussian billboards, two triangles each
// over the footprint of footprint.wgsl. Additive into the HDR target: each particle adds
// its flux, spread over its footprint in pixels (the tone-map pass divides by the pixel
// solid angle). In the column-density look the flux is the particle's mass and every
// channel carries it.

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    // Offset from the sprite centre in units of sigma.
    @location(0) local: vec2<f32>,
    // Flux per pixel at the sprite centre, times colour.
    @location(1) radiance: vec3<f32>,
}

fn culled() -> VsOut {
    var out: VsOut;
    out.clip = vec4<f32>(2.0, 2.0, 2.0, 1.0);
    out.local = vec2<f32>(0.0);
    out.radiance = vec3<f32>(0.0);
    return out;
}

@vertex
fn vs_sprite(
    @builtin(vertex_index) vertex: u32,
    @location(0) particle: vec4<f32>,
    @location(1) size: f32,
) -> VsOut {
    let f = sprite_footprint(particle, size);
    if (!f.visible) {
        return culled();
    }
    let e_t = vec2<f32>(-f.e_r.y, f.e_r.x);
    // Two triangles: corners (-1,-1) (1,-1) (-1,1) / (-1,1) (1,-1) (1,1).
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(-1.0, 1.0),
        vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    );
    let corner = corners[vertex % 6u] * EXTENT;
    let at = f.pixel + f.e_r * (corner.x * f.s_r) + e_t * (corner.y * f.s_t);

    var out: VsOut;
    out.clip = vec4<f32>(at.x / g.size_px.x * 2.0 - 1.0, 1.0 - at.y / g.size_px.y * 2.0, 0.0, 1.0);
    out.local = corner;
    out.radiance = f.colour * f.peak;
    return out;
}

@fragment
fn fs_sprite(in: VsOut) -> @location(0) vec4<f32> {
    let r2 = dot(in.local, in.local);
    if (r2 >= EXTENT * EXTENT) {
        discard;
    }
    let w = sprite_weight(r2);
    return vec4<f32>(in.radiance * w, w);
}
