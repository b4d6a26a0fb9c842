// The view constants of the sprite (sprites.wgsl, splat.wgsl), exposure and tone-map
// shaders.
// `Globals` in src/render/renderer/constants.rs is its Rust twin: tests/render_uniforms.rs
// compares the two (size, members, offsets) and the enum constants below.
struct Globals {
    // World -> dome frame (camera at the origin).
    dome_from_world: mat4x4<f32>,
    // Target size, pixels.
    size_px: vec2<f32>,
    // Image centre, pixels.
    centre_px: vec2<f32>,
    // PROJECTION_FISHEYE or PROJECTION_PERSPECTIVE.
    projection: u32,
    // Fisheye circle radius, pixels.
    radius_px: f32,
    // Fisheye half angle at the rim, radians.
    theta_max_rad: f32,
    // Perspective focal length, pixels.
    focal_px: f32,
    // Sprite gaussian sigma, radians.
    sprite_sigma_rad: f32,
    // Narrowest sprite sigma, pixels.
    min_sigma_px: f32,
    // Flux per particle.
    flux: f32,
    // Distance (world) at which a particle has its reference brightness.
    reference_distance: f32,
    // COLOUR_COLORMAP or COLOUR_FIXED.
    colour_mode: u32,
    // Colour quantity range mapped onto the colormap.
    colour_lo: f32,
    colour_hi: f32,
    // Particles nearer than this (world) are not drawn.
    near_cull: f32,
    // Linear rgb of the fixed colour.
    fixed_rgb: vec3<f32>,
    // Distance (world) below which the brightness stops growing.
    near_clamp: f32,
    exposure: f32,
    gamma: f32,
    // 1: logarithmic tone curve, 0: 1 - exp(-x).
    log_scaling: u32,
    fade: f32,
    // 1: the shader encodes sRGB (a linear target), 0: the hardware does, OUTPUT_LINEAR:
    // linear light in rgb and the column density in alpha, no dither, no caption (a
    // float target: export's EXR frames).
    output_encoding: u32,
    // Dither amplitude, output units.
    dither: f32,
    // LOOK_EMISSION or LOOK_COLUMN_DENSITY.
    look: u32,
    // The column-density range's top, as a fraction of the lit samples.
    high_percentile: f32,
    // Decades shown below the top.
    range_decades: f32,
    // Histogram sample stride, pixels.
    histogram_stride: u32,
    // Smoothing weight of the new range (1: this frame only, 0: frozen).
    range_weight: f32,
    log10_exposure: f32,
    // Direction (dome frame) of the framed cloud's centre.
    cloud_dir: vec3<f32>,
    // Cosine of the framed cloud's angular radius (-2: no cloud, every pixel counts in
    // the histogram).
    cloud_cos: f32,
    // Particles uploaded (the compute splat's thread count).
    particle_count: u32,
    // Channels of the compute splat's fixed-point sums: 1 (column density, fixed colour:
    // the colour is applied when resolved) or 3 (a colour per particle).
    splat_channels: u32,
    // Fixed-point units per unit of accumulated flux, and its inverse
    // (src/render/pass/splat.rs: no pixel's sum can reach 2^62 units).
    splat_scale: f32,
    splat_unscale: f32,
}

const PROJECTION_FISHEYE: u32 = 0u;
const PROJECTION_PERSPECTIVE: u32 = 1u;
const COLOUR_COLORMAP: u32 = 0u;
const COLOUR_FIXED: u32 = 1u;
const LOOK_EMISSION: u32 = 0u;
const LOOK_COLUMN_DENSITY: u32 = 1u;
const OUTPUT_LINEAR: u32 = 2u;

// Column-density histogram: log10 of the mass per steradian in bins of 1/BINS_PER_DEX
// decades from LOG_SIGMA_LO. HIST_BINS sizes the histogram buffer
// (src/render/pass/exposure.rs; tests/render_uniforms.rs compares the two).
const HIST_BINS: u32 = 512u;
const BINS_PER_DEX: f32 = 32.0;
const LOG_SIGMA_LO: f32 = -8.0;
