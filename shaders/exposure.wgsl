//!include globals.wgsl
//!include projection.wgsl
//
// Automatic range of the column-density look, from the frame's own histogram.
//
// cs_histogram: every `histogram_stride`-th pixel in x and y inside the picture and inside
// the cone of the framed cloud (its r90 sphere, `cloud_dir`, `cloud_cos`) adds one
// count to the bin of log10(Sigma), Sigma = accumulated mass / pixel solid angle (lit
// pixels only: Sigma above 10^LOG_SIGMA_LO). Integer counts, so the result does not
// depend on the order the GPU runs the invocations in: deterministic.
// cs_range: one invocation turns the histogram into (lo, hi) in log10 Sigma:
// hi = the high percentile, lo = hi - decades, then blends them into
// the stored range with weight range_weight (1: this frame alone, as in export; 0:
// frozen). range = (lo, hi, valid 0|1, lit samples).

@group(0) @binding(0) var<storage, read> g: Globals;
@group(0) @binding(1) var hdr: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> hist: array<atomic<u32>, HIST_BINS>;
@group(0) @binding(3) var<storage, read_write> range: array<f32, 4>;

var<workgroup> local_hist: array<atomic<u32>, HIST_BINS>;

// Solid angle of the pixel centred at `pixel` relative to the centre pixel.
fn pixel_solid_angle(pixel: vec2<f32>) -> f32 {
    let d = length(pixel - g.centre_px);
    if (g.projection == PROJECTION_FISHEYE) {
        return fisheye_relative_pixel_solid_angle(d / g.radius_px * g.theta_max_rad);
    }
    let f = g.focal_px;
    return perspective_relative_pixel_solid_angle(f / sqrt(f * f + d * d));
}

@compute @workgroup_size(16, 16)
fn cs_histogram(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    for (var i = li; i < HIST_BINS; i += 256u) {
        atomicStore(&local_hist[i], 0u);
    }
    workgroupBarrier();
    let stride = g.histogram_stride;
    let texel = gid.xy * stride + vec2<u32>(stride / 2u);
    if (texel.x < u32(g.size_px.x) && texel.y < u32(g.size_px.y)) {
        let pixel = vec2<f32>(texel) + vec2<f32>(0.5);
        var inside = true;
        var dir: vec3<f32>;
        if (g.projection == PROJECTION_FISHEYE) {
            inside = length(pixel - g.centre_px) < g.radius_px;
            dir = fisheye_direction_from_pixel(pixel, g.centre_px, g.radius_px, g.theta_max_rad).xyz;
        } else {
            dir = perspective_direction_from_pixel(pixel, g.centre_px, g.focal_px);
        }
        // Only the framed cloud sets the range: the envelope and ejecta around it may
        // cover more of the dome than the cloud does.
        inside = inside && dot(dir, g.cloud_dir) >= g.cloud_cos;
        let sigma = textureLoad(hdr, vec2<i32>(texel), 0).r / pixel_solid_angle(pixel);
        let lsig = log2(max(sigma, 1e-30)) * 0.30103;
        if (inside && lsig > LOG_SIGMA_LO) {
            let b = min(u32((lsig - LOG_SIGMA_LO) * BINS_PER_DEX), HIST_BINS - 1u);
            atomicAdd(&local_hist[b], 1u);
        }
    }
    workgroupBarrier();
    for (var i = li; i < HIST_BINS; i += 256u) {
        let c = atomicLoad(&local_hist[i]);
        if (c > 0u) {
            atomicAdd(&hist[i], c);
        }
    }
}

// log10 Sigma below which a fraction `p` of the `total` counts lie (linear within a bin).
fn percentile(p: f32, total: u32) -> f32 {
    let goal = p * f32(total);
    var cum = 0.0;
    for (var b = 0u; b < HIST_BINS; b++) {
        let c = f32(atomicLoad(&hist[b]));
        if (c > 0.0 && cum + c >= goal) {
            let within = clamp((goal - cum) / c, 0.0, 1.0);
            return LOG_SIGMA_LO + (f32(b) + within) / BINS_PER_DEX;
        }
        cum += c;
    }
    return LOG_SIGMA_LO + f32(HIST_BINS) / BINS_PER_DEX;
}

@compute @workgroup_size(1)
fn cs_range() {
    var total = 0u;
    for (var b = 0u; b < HIST_BINS; b++) {
        total += atomicLoad(&hist[b]);
    }
    if (total == 0u) {
        // Nothing lit: keep the last range (or a default one).
        if (range[2] < 0.5) {
            range[0] = -1.0;
            range[1] = 1.0;
        }
        range[3] = 0.0;
        return;
    }
    let hi = percentile(g.high_percentile, total);
    let lo_safe = hi - max(g.range_decades, 0.05);
    var w = g.range_weight;
    if (range[2] < 0.5) {
        w = 1.0;
    }
    if (w >= 1.0) {
        // Exactly this frame's range (export: independent of earlier frames' bits).
        range[0] = lo_safe;
        range[1] = hi;
    } else {
        range[0] = mix(range[0], lo_safe, w);
        range[1] = mix(range[1], hi, w);
    }
    range[2] = 1.0;
    range[3] = f32(total);
}
