//!include globals.wgsl
//!include projection.wgsl
//
// Automatic range of the column-density look, from the frame's own histogram.
//
// cs_histogram: every `auto_range.x`-th pixel in x and y inside the picture and inside
// the cone of the framed cloud (its r90 sphere, `cloud_cone`) adds one
// count to the bin of log10(Sigma), Sigma = accumulated mass / pixel solid angle (lit
// pixels only: Sigma above 10^LOG_SIGMA_LO). Integer counts, so the result does not
// depend on the order the GPU runs the invocations in: deterministic.
// cs_range: one invocation turns the histogram into (lo, hi) in log10 Sigma:
// hi = the high percentile, lo = hi - decades, then blends them into
// the stored range with weight auto_range.y (1: this frame alone, as in export; 0:
// frozen). range = (lo, hi, valid 0|1, lit samples).

@group(0) @binding(0) var<storage, read> g: Globals;
@group(0) @binding(1) var hdr: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> hist: array<atomic<u32>, HIST_BINS>;
@group(0) @binding(3) var<storage, read_write> range: array<f32, 4>;

var<workgroup> local_hist: array<atomic<u32>, HIST_BINS>;

@compute @workgroup_size(16, 16)
fn cs_histogram(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    for (var i = li; i < HIST_BINS; i += 256u) {
        atomicStore(&local_hist[i], 0u);
    }
    workgroupBarrier();
    let stride = u32(g.auto_range.x);
    let texel = gid.xy * stride + vec2<u32>(stride / 2u);
    if (texel.x < u32(g.frame.x) && texel.y < u32(g.frame.y)) {
        let pixel = vec2<f32>(texel) + vec2<f32>(0.5);
        var inside = true;
        var dir: vec3<f32>;
        if (g.proj.x < 0.5) {
            inside = length(pixel - g.frame.zw) < g.proj.y;
            dir = fisheye_direction_from_pixel(pixel, g.frame.zw, g.proj.y, g.proj.z).xyz;
        } else {
            dir = perspective_direction_from_pixel(pixel, g.frame.zw, g.proj.w);
        }
        // Only the framed cloud sets the range: the envelope and ejecta around it may
        // cover more of the dome than the cloud does.
        inside = inside && dot(dir, g.cloud_cone.xyz) >= g.cloud_cone.w;
        let sigma = textureLoad(hdr, vec2<i32>(texel), 0).r / pixel_solid_angle(pixel, g.frame, g.proj);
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
    let hi = percentile(g.look.z, total);
    let lo_safe = hi - max(g.look.w, 0.05);
    var w = g.auto_range.y;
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
