// Uniforms shared by sprites.wgsl and tonemap.wgsl.
// NOTE: keep in sync with `Globals` in src/render/renderer.rs (same field order, all f32).
struct Globals {
    // World -> dome frame (camera at the origin).
    dome_from_world: mat4x4<f32>,
    // width px, height px, centre x px, centre y px
    frame: vec4<f32>,
    // projection (0 fisheye, 1 perspective), fisheye radius px, theta_max rad, focal px
    proj: vec4<f32>,
    // sprite sigma rad, minimum sigma px, flux per particle, reference distance (world)
    sprite: vec4<f32>,
    // colour mode (0 colormap, 1 fixed), range lo, range hi, near distance (world)
    color: vec4<f32>,
    // linear rgb of the fixed colour, distance (world) below which brightness stops growing
    fixed_color: vec4<f32>,
    // exposure, gamma, log scaling (0|1), fade
    tone: vec4<f32>,
    // encode sRGB in the shader (0|1), dither amplitude (output units), unused, unused
    encode: vec4<f32>,
    // look (0 emission, 1 column density), unused, high percentile (fraction), decades
    // shown below the top
    look: vec4<f32>,
    // histogram sample stride (px), smoothing weight of the new range (1: this frame
    // only, 0: frozen), log10 exposure, unused
    auto_range: vec4<f32>,
    // direction (dome frame) of the framed cloud's centre, cosine of its angular radius
    // (-2: no cloud, every pixel counts in the histogram)
    cloud_cone: vec4<f32>,
}

// Column-density histogram: log10 of the mass per steradian in bins of 1/BINS_PER_DEX
// decades from LOG_SIGMA_LO.
const HIST_BINS: u32 = 512u;
const BINS_PER_DEX: f32 = 32.0;
const LOG_SIGMA_LO: f32 = -8.0;
