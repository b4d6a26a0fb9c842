//!include footprint.wgsl
//
// The compute path of the sprites: each particle's footprint (footprint.wgsl) visited
// pixel by pixel by compute threads and added into a buffer of fixed-point sums, which
// splat_resolve.wgsl turns into the HDR target. Integer sums do not depend on the
// order the threads add in, so a frame is the same to the bit on every run.
//
// Each sum is 64 bits, two u32 words (low, high) per channel and pixel: a value is
// rounded to whole units of 1 / g.splat_scale and added atomically to the low word; a
// carry out of it adds one to the high word. The unit (src/render/pass/splat.rs) makes
// the largest value a particle can add to a pixel 2^31 units, so one atomic addition
// takes any value, and sums of fewer than 2^32 particles cannot wrap.
//
// A footprint whose pixel box is at most SMALL_BOX_PX pixels is drawn by LANES threads
// (cs_splat); a larger one (a particle near the camera, or stretched at a 360° fisheye's
// rim) is handed on to cs_splat_large, where a whole workgroup shares its pixels.

@group(0) @binding(3) var<storage, read> instances: array<f32>;
@group(0) @binding(4) var<storage, read_write> sums: array<atomic<u32>>;
// [0]: how many particles cs_splat handed on; then their indices.
@group(0) @binding(5) var<storage, read_write> large: array<atomic<u32>>;

// Floats per particle in the instance buffer: position, colour coordinate, size.
const INSTANCE_FLOATS: u32 = 5u;
// Threads per workgroup of both entry points (SPLAT_GROUP in splat.rs).
const SPLAT_GROUP: u32 = 64u;
// Threads per particle in cs_splat (LANES in splat.rs).
const LANES: u32 = 8u;
// Footprints with a bigger pixel box go to cs_splat_large.
const SMALL_BOX_PX: i32 = 256;

// Pixels from `lo` to `hi` (inclusive; empty when any hi < lo), inside the target.
struct PixelBox {
    lo: vec2<i32>,
    hi: vec2<i32>,
}

fn footprint_of(index: u32) -> Footprint {
    let o = index * INSTANCE_FLOATS;
    let particle = vec4<f32>(instances[o], instances[o + 1u], instances[o + 2u], instances[o + 3u]);
    return sprite_footprint(particle, instances[o + 4u]);
}

fn across(f: Footprint) -> vec2<f32> {
    return vec2<f32>(-f.e_r.y, f.e_r.x);
}

// The pixels whose centres (i + 0.5) lie in the footprint's bounding box (the ellipse
// of EXTENT sigmas), clipped to the target.
fn pixel_box(f: Footprint) -> PixelBox {
    let e_t = across(f);
    let a = f.e_r * f.s_r;
    let b = e_t * f.s_t;
    let half = EXTENT * sqrt(a * a + b * b);
    let limit = g.size_px;
    var out: PixelBox;
    out.lo = vec2<i32>(clamp(ceil(f.pixel - half - 0.5), vec2<f32>(0.0), limit));
    out.hi = vec2<i32>(clamp(floor(f.pixel + half - 0.5), vec2<f32>(-1.0), limit - 1.0));
    return out;
}

// Adds `value` (>= 0) to the 64-bit sum whose low word is sums[slot]. The unit makes
// every value less than 2^31 units, so it goes into the low word alone, and the high
// word is touched only when the low word carries. Adds even zero: a software adapter
// runs a branch around an atomic operation lane by lane, which costs more than adding
// nothing.
fn add_fixed(slot: u32, value: f32) {
    let units = u32(value * g.splat_scale + 0.5);
    let old = atomicAdd(&sums[slot], units);
    if (old > 0xffffffffu - units) {
        atomicAdd(&sums[slot + 1u], 1u);
    }
}

// Adds the footprint's share of pixel `px` (inside the target); `e_r` and `e_t` are its
// axes divided by their sigmas.
fn splat_pixel(f: Footprint, e_r: vec2<f32>, e_t: vec2<f32>, px: vec2<i32>) {
    let d = vec2<f32>(px) + 0.5 - f.pixel;
    let local = vec2<f32>(dot(d, e_r), dot(d, e_t));
    let value = f.peak * sprite_weight(dot(local, local));
    let index = u32(px.y) * u32(g.size_px.x) + u32(px.x);
    if (g.splat_channels == 1u) {
        add_fixed(index * 2u, value);
    } else {
        let slot = index * 6u;
        add_fixed(slot, value * f.colour.r);
        add_fixed(slot + 2u, value * f.colour.g);
        add_fixed(slot + 4u, value * f.colour.b);
    }
}

// The pixels of a footprint's box from `first` in steps of `step`, row by row.
fn splat_box(f: Footprint, b: PixelBox, first: u32, step: u32) {
    let width = u32(b.hi.x - b.lo.x + 1);
    let pixels = width * u32(b.hi.y - b.lo.y + 1);
    let inv_width = 1.0 / f32(width);
    let e_r = f.e_r / f.s_r;
    let e_t = across(f) / f.s_t;
    for (var t = first; t < pixels; t += step) {
        // Row and column without an integer division (which a CPU's vector unit lacks):
        // (t + 0.5) / width lies at least 0.5 / width from an integer.
        let row = u32((f32(t) + 0.5) * inv_width);
        let col = t - row * width;
        splat_pixel(f, e_r, e_t, b.lo + vec2<i32>(i32(col), i32(row)));
    }
}

// LANES threads per particle, a workgroup SPLAT_GROUP / LANES particles (a 2-D grid of
// workgroups, rows of num_workgroups.x): the threads of one particle share its pixels,
// so neighbouring threads (a CPU's vector lanes, a GPU's warp) do alike work whatever
// the footprints' sizes.
@compute @workgroup_size(64)
fn cs_splat(
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let index = (group.y * groups.x + group.x) * (SPLAT_GROUP / LANES) + local / LANES;
    if (index >= g.particle_count) {
        return;
    }
    let f = footprint_of(index);
    if (!f.visible) {
        return;
    }
    let b = pixel_box(f);
    let extent = b.hi - b.lo + vec2<i32>(1);
    if (extent.x <= 0 || extent.y <= 0) {
        return;
    }
    if (extent.x * extent.y > SMALL_BOX_PX) {
        if (local % LANES == 0u) {
            let k = atomicAdd(&large[0], 1u);
            atomicStore(&large[k + 1u], index);
        }
        return;
    }
    splat_box(f, b, local % LANES, LANES);
}

// The large footprints, one per workgroup at a time, their pixels shared by all its
// threads.
@compute @workgroup_size(64)
fn cs_splat_large(
    @builtin(workgroup_id) group: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let n = atomicLoad(&large[0]);
    for (var k = group.x; k < n; k += groups.x) {
        let f = footprint_of(atomicLoad(&large[k + 1u]));
        splat_box(f, pixel_box(f), local, SPLAT_GROUP);
    }
}
