//!include globals.wgsl
//!include projection.wgsl
//
// Particles as camera-facing gaussian billboards whose centres go through the projection
// and whose size is an angle. Additive into the HDR target: each particle adds its flux,
// spread over its footprint in pixels (the tone-map pass divides by the pixel solid angle).
// In the column-density look the flux is the particle's mass and every channel carries it.

@group(0) @binding(0) var<storage, read> g: Globals;
@group(0) @binding(1) var colormap_lut: texture_2d<f32>;
@group(0) @binding(2) var colormap_sampler: sampler;

// Sprites extend to EXTENT sigmas; the gaussian minus its value there, renormalised.
const EXTENT: f32 = 3.0;
const TAIL: f32 = 0.011108997; // exp(-EXTENT^2 / 2)
// Integral over the disc of (exp(-r^2/2) - TAIL) / (1 - TAIL), in sigma^2 units:
// 2 pi (1 - TAIL - TAIL * EXTENT^2 / 2) / (1 - TAIL).
const GAUSS_NORM: f32 = 5.9655573;
// Largest tangential stretch (theta / sin theta) near the antipode of a 360° fisheye.
const MAX_STRETCH: f32 = 16.0;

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
    let p = (g.dome_from_world * vec4<f32>(particle.xyz, 1.0)).xyz;
    let dist = length(p);
    let near = g.near_cull;
    if (dist < near) {
        return culled();
    }
    // Negative size: the particle's cell is empty (off the grid of an isolated run).
    // Column density leaves such gas out (it would pile up as sheets and specks far
    // from the cloud); emission draws it at |size|.
    if (size < 0.0 && g.look == LOOK_COLUMN_DENSITY) {
        return culled();
    }
    let dir = p / dist;
    let centre = g.centre_px;
    let sigma = g.sprite_sigma_rad * abs(size);

    var pixel: vec2<f32>;
    var k_radial: f32;     // pixels per radian along the radial direction
    var k_tangential: f32; // pixels per radian across it
    if (g.projection == PROJECTION_FISHEYE) {
        let theta_max = g.theta_max_rad;
        let pt = fisheye_pixel_from_direction(dir, centre, g.radius_px, theta_max);
        if (pt.z > theta_max + EXTENT * sigma + 0.01) {
            return culled();
        }
        pixel = pt.xy;
        k_radial = g.radius_px / theta_max;
        let stretch = min(1.0 / fisheye_relative_pixel_solid_angle(pt.z), MAX_STRETCH);
        k_tangential = k_radial * stretch;
    } else {
        let pt = perspective_pixel_from_direction(dir, centre, g.focal_px);
        if (pt.z < 0.5 || dir.z < 0.02) {
            return culled();
        }
        pixel = pt.xy;
        k_radial = g.focal_px / (dir.z * dir.z);
        k_tangential = g.focal_px / dir.z;
    }

    var e_r = pixel - centre;
    let len = length(e_r);
    if (len > 1e-3) {
        e_r = e_r / len;
    } else {
        e_r = vec2<f32>(1.0, 0.0);
    }
    let e_t = vec2<f32>(-e_r.y, e_r.x);
    let min_px = g.min_sigma_px;
    let s_r = max(k_radial * sigma, min_px);
    let s_t = max(k_tangential * sigma, min_px);

    // Two triangles: corners (-1,-1) (1,-1) (-1,1) / (-1,1) (1,-1) (1,1).
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(-1.0, 1.0),
        vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    );
    let corner = corners[vertex % 6u] * EXTENT;
    let at = pixel + e_r * (corner.x * s_r) + e_t * (corner.y * s_t);

    // Emission: inverse-square flux, relative to a particle at the orbit centre.
    // Column density: the particle's mass spread over its footprint (mass per steradian),
    // whatever its distance; the colour comes later, in the tone-map pass.
    let column = g.look == LOOK_COLUMN_DENSITY;
    var rel = g.reference_distance / max(dist, g.near_clamp);
    if (column) {
        rel = 1.0;
    }
    let flux = g.flux * rel * rel;
    let peak = flux / (GAUSS_NORM * s_r * s_t);

    var colour = g.fixed_rgb;
    if (column) {
        colour = vec3<f32>(1.0);
    } else if (g.colour_mode == COLOUR_COLORMAP) {
        let t = clamp((particle.w - g.colour_lo) / max(g.colour_hi - g.colour_lo, 1e-20), 0.0, 1.0);
        colour = textureSampleLevel(colormap_lut, colormap_sampler, vec2<f32>(t, 0.5), 0.0).rgb;
    }

    var out: VsOut;
    out.clip = vec4<f32>(at.x / g.size_px.x * 2.0 - 1.0, 1.0 - at.y / g.size_px.y * 2.0, 0.0, 1.0);
    out.local = corner;
    out.radiance = colour * peak;
    return out;
}

@fragment
fn fs_sprite(in: VsOut) -> @location(0) vec4<f32> {
    let r2 = dot(in.local, in.local);
    if (r2 >= EXTENT * EXTENT) {
        discard;
    }
    let w = (exp(-0.5 * r2) - TAIL) / (1.0 - TAIL);
    return vec4<f32>(in.radiance * w, w);
}
