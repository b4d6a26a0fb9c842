//!include globals.wgsl
//!include projection.wgsl
//
// A particle's sprite on the image: its centre through the projection, its gaussian's
// two axes in pixels (along the radius from the image centre and across it) and its
// flux per pixel at the centre. Both ways of drawing the sprites take their footprint
// from here: the triangle path (sprites.wgsl, two triangles per particle) and the compute
// path (splat.wgsl, pixels visited by a compute thread), so the two differ only in how
// the pixels are found.
//
// Declares the view constants and the colour table at group 0, bindings 0..2.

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

struct Footprint {
    // False: the particle is not drawn (too near, behind, outside the fisheye, or an
    // empty cell's particle in the column-density look).
    visible: bool,
    // Centre, pixels.
    pixel: vec2<f32>,
    // Unit vector from the image centre through the sprite centre (the radial axis).
    e_r: vec2<f32>,
    // Gaussian sigma along e_r and across it, pixels.
    s_r: f32,
    s_t: f32,
    // Flux per pixel at the centre.
    peak: f32,
    // Colour the flux carries (white in the column-density look).
    colour: vec3<f32>,
}

fn hidden() -> Footprint {
    var f: Footprint;
    f.visible = false;
    return f;
}

// The footprint of a particle at world position `particle.xyz` with colour coordinate
// `particle.w` and size factor `size` (negative: its cell is empty).
fn sprite_footprint(particle: vec4<f32>, size: f32) -> Footprint {
    let p = (g.dome_from_world * vec4<f32>(particle.xyz, 1.0)).xyz;
    let dist = length(p);
    if (dist < g.near_cull) {
        return hidden();
    }
    // Negative size: the particle's cell is empty (off the grid of an isolated run).
    // Column density leaves such gas out (it would pile up as sheets and specks far
    // from the cloud); emission draws it at |size|.
    if (size < 0.0 && g.look == LOOK_COLUMN_DENSITY) {
        return hidden();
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
            return hidden();
        }
        pixel = pt.xy;
        k_radial = g.radius_px / theta_max;
        let stretch = min(1.0 / fisheye_relative_pixel_solid_angle(pt.z), MAX_STRETCH);
        k_tangential = k_radial * stretch;
    } else {
        let pt = perspective_pixel_from_direction(dir, centre, g.focal_px);
        if (pt.z < 0.5 || dir.z < 0.02) {
            return hidden();
        }
        pixel = pt.xy;
        k_radial = g.focal_px / (dir.z * dir.z);
        k_tangential = g.focal_px / dir.z;
    }

    var f: Footprint;
    f.visible = true;
    f.pixel = pixel;
    var e_r = pixel - centre;
    let len = length(e_r);
    if (len > 1e-3) {
        e_r = e_r / len;
    } else {
        e_r = vec2<f32>(1.0, 0.0);
    }
    f.e_r = e_r;
    let min_px = g.min_sigma_px;
    f.s_r = max(k_radial * sigma, min_px);
    f.s_t = max(k_tangential * sigma, min_px);

    // Emission: inverse-square flux, relative to a particle at the orbit centre.
    // Column density: the particle's mass spread over its footprint (mass per steradian),
    // whatever its distance; the colour comes later, in the tone-map pass.
    let column = g.look == LOOK_COLUMN_DENSITY;
    var rel = g.reference_distance / max(dist, g.near_clamp);
    if (column) {
        rel = 1.0;
    }
    f.peak = g.flux * rel * rel / (GAUSS_NORM * f.s_r * f.s_t);

    var colour = g.fixed_rgb;
    if (column) {
        colour = vec3<f32>(1.0);
    } else if (g.colour_mode == COLOUR_COLORMAP) {
        let t = clamp((particle.w - g.colour_lo) / max(g.colour_hi - g.colour_lo, 1e-20), 0.0, 1.0);
        colour = textureSampleLevel(colormap_lut, colormap_sampler, vec2<f32>(t, 0.5), 0.0).rgb;
    }
    f.colour = colour;
    return f;
}

// The sprite's weight at `r2`, the squared distance from its centre in sigmas (0 from
// EXTENT sigmas on).
fn sprite_weight(r2: f32) -> f32 {
    if (r2 >= EXTENT * EXTENT) {
        return 0.0;
    }
    return (exp(-0.5 * r2) - TAIL) / (1.0 - TAIL);
}
