//!include globals.wgsl
//!include projection.wgsl
//!include caption.wgsl
//
// HDR accumulation -> surface brightness (divide by the pixel solid angle) -> exposure,
// tone curve, gamma, fade -> (sRGB) output. Black outside the fisheye circle. Then the
// caption (caption.wgsl) over it, in the encoded values. With OUTPUT_LINEAR (a float
// target) the linear values before the tone curve and Sigma, with no caption.

@group(0) @binding(0) var<storage, read> g: Globals;
@group(0) @binding(1) var hdr: texture_2d<f32>;
@group(0) @binding(2) var colormap_lut: texture_2d<f32>;
@group(0) @binding(3) var colormap_sampler: sampler;
// (lo, hi, valid, lit samples) from exposure.wgsl: the column-density range, log10.
@group(0) @binding(4) var<storage, read> range: array<f32, 4>;

// Column-density look: the lowest FADE_IN of the colormap also fades in from black, so
// gas near the floor melts into the background (for maps that do not start at black).
const FADE_IN: f32 = 0.12;

// Dynamic range of the logarithmic curve: 1 maps to 1/ln(1+LOG_RANGE) ... LOG_RANGE to 1.
const LOG_RANGE: f32 = 1000.0;

@vertex
fn vs_fullscreen(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    // One triangle covering the target.
    let uv = vec2<f32>(f32((vertex << 1u) & 2u), f32(vertex & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

fn srgb_from_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

fn linear_from_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

// Deterministic per-pixel noise in [0, 1) for dithering.
fn hash(p: vec2<u32>) -> f32 {
    var h = (p.x * 0x8da6b343u) ^ (p.y * 0xd8163841u);
    h = (h ^ (h >> 15u)) * 0x2c1b3c6du;
    h = (h ^ (h >> 12u)) * 0x297a2d39u;
    h = h ^ (h >> 15u);
    return f32(h >> 8u) / 16777216.0;
}

@fragment
fn fs_tonemap(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let pixel = pos.xy;
    let texel = vec2<i32>(pixel);
    let sum = textureLoad(hdr, texel, 0).rgb;
    let centre = g.centre_px;

    var omega = 1.0;
    var coverage = 1.0;
    var dir: vec3<f32>;
    if (g.projection == PROJECTION_FISHEYE) {
        let r = length(pixel - centre);
        let radius = g.radius_px;
        omega = fisheye_relative_pixel_solid_angle(r / radius * g.theta_max_rad);
        coverage = clamp(radius - r + 0.5, 0.0, 1.0);
        dir = fisheye_direction_from_pixel(pixel, centre, radius, g.theta_max_rad).xyz;
    } else {
        let d = length(pixel - centre);
        let f = g.focal_px;
        omega = perspective_relative_pixel_solid_angle(f / sqrt(f * f + d * d));
        dir = perspective_direction_from_pixel(pixel, centre, f);
    }

    var y: vec3<f32>;
    // Linear output: the emission before the tone curve (unbounded), or the column
    // density's colour as drawn and Sigma itself in alpha (in the emission look alpha
    // is the red sum's; the export takes Sigma from a column-density render).
    var linear = vec3<f32>(0.0);
    let sigma = sum.r / omega;
    if (g.look == LOOK_COLUMN_DENSITY) {
        // Column density: log10 Sigma through the colormap over the automatic range.
        let lo = range[0];
        let hi = range[1];
        var t = -1.0;
        if (sigma > 0.0) {
            t = (log2(sigma) * 0.30103 + g.log10_exposure - lo) / max(hi - lo, 1e-3);
        }
        let tc = clamp(t, 0.0, 1.0);
        let c = textureSampleLevel(colormap_lut, colormap_sampler, vec2<f32>(tc, 0.5), 0.0).rgb;
        y = c * smoothstep(0.0, FADE_IN, t);
        linear = y;
    } else {
        let x = max(sum / omega, vec3<f32>(0.0)) * g.exposure;
        linear = x;
        if (g.log_scaling != 0u) {
            y = log(vec3<f32>(1.0) + x) / log(1.0 + LOG_RANGE);
        } else {
            y = vec3<f32>(1.0) - exp(-x);
        }
        y = pow(clamp(y, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / g.gamma));
    }
    y = y * (g.fade * coverage);
    if (g.output_encoding == OUTPUT_LINEAR) {
        return vec4<f32>(linear * (g.fade * coverage), sigma * coverage);
    }

    // Dither in the encoded domain (where quantisation happens), never on black.
    var encoded = srgb_from_linear(y);
    let lit = select(0.0, 1.0, max(max(y.r, y.g), y.b) > 1e-5);
    let n = hash(vec2<u32>(texel)) - 0.5;
    encoded = clamp(encoded + vec3<f32>(n * g.dither * lit), vec3<f32>(0.0), vec3<f32>(1.0));
    var pixel_rad = 1.0 / g.focal_px;
    if (g.projection == PROJECTION_FISHEYE) {
        pixel_rad = g.theta_max_rad / g.radius_px;
    }
    encoded = caption_over(encoded, dir, coverage, pixel_rad);
    if (g.output_encoding != 0u) {
        return vec4<f32>(encoded, 1.0);
    }
    // sRGB render target: the hardware encodes, so hand it linear values.
    return vec4<f32>(linear_from_srgb(encoded), 1.0);
}
