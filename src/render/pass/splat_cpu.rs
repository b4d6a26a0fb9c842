//! The CPU path of the sprites: the footprints of `shaders/footprint.wgsl` computed and
//! summed on the CPU into the same 64-bit fixed-point sums the compute path makes
//! (`splat.wgsl`), which the same resolve turns into the HDR target.
//!
//! Why: on a software adapter (lavapipe, llvmpipe) the "GPU" is these same cores, and
//! its compute shaders run a scatter of atomic additions at ~10 ns a pixel, slower than
//! its rasteriser (docs/performance.md, "Sprites"). Plain Rust over bands of rows needs
//! no atomics: each band is one task that owns its rows, so the sums are the same
//! whatever the threads do, and the inner loop is a few multiply-adds a pixel.
//!
//! The footprint is the shader's, line for line (the projection twins of
//! [`crate::render::projection`]). Along each row only the span inside the ellipse is
//! visited, and the gaussian is stepped from pixel to pixel by ratios (two `exp` a row,
//! not one a pixel; the ratios' rounding grows by ~1e-7 a step, far below the HDR
//! format's precision).

use glam::{Mat4, Vec2, Vec3};
use rayon::prelude::*;

use crate::render::colormap::{LUT_SIZE, lut_rgba8};
use crate::render::particles::Instance;
use crate::render::projection::{fisheye_pixel_from_direction, fisheye_relative_pixel_solid_angle};
use crate::render::renderer::constants::{
    COLOUR_COLORMAP, Globals, LOOK_COLUMN_DENSITY, PROJECTION_FISHEYE,
};
use crate::render::settings::Colormap;

/// Sprites extend to this many sigmas (`EXTENT` of `footprint.wgsl`).
const EXTENT: f32 = 3.0;
/// `exp(-EXTENT² / 2)`.
const TAIL: f32 = 0.011_108_997;
/// `GAUSS_NORM` of `footprint.wgsl`.
const GAUSS_NORM: f32 = super::splat::GAUSS_NORM as f32;
/// `MAX_STRETCH` of `footprint.wgsl`.
const MAX_STRETCH: f32 = 16.0;
/// Rows of one band (one task).
const BAND_ROWS: u32 = 8;
/// Coarse levels of the sums below the target's resolution (half, quarter).
const COARSE_LEVELS: usize = 2;
/// A footprint whose narrower sigma is at least this many pixels of a coarse level is
/// summed there (docs/rendering.md, "Coarse sums"): its reduced sigma is then still
/// 1.96 pixels of that level, and the bilinear upsampling reproduces the gaussian to
/// within 1 % of its peak (at 1.5 pixels: 1.7 %).
const COARSE_FROM_SIGMAS: f32 = 2.0;

/// The variance (pixels² of the target) the upsampling from `level` adds along each
/// axis: a bilinear (tent) step from 2^j to 2^(j-1) pixels adds (2^j)² / 6 of the
/// target's pixels², for j = level down to 1.
fn upsampling_variance(level: u32) -> f32 {
    (1..=level).map(|j| (4u32.pow(j)) as f32 / 6.0).sum()
}

/// The level a footprint whose narrower sigma is `sigma_px` (target pixels) is summed
/// at: the coarsest with `sigma_px >= COARSE_FROM_SIGMAS * 2^level`.
fn level_for(sigma_px: f32) -> u32 {
    (1..=COARSE_LEVELS as u32)
        .rev()
        .find(|&l| sigma_px >= COARSE_FROM_SIGMAS * (1u32 << l) as f32)
        .unwrap_or(0)
}

/// One particle's footprint, ready to sum.
#[derive(Clone, Copy, Debug)]
struct Footprint {
    /// Centre, pixels.
    pixel: Vec2,
    /// The quadratic form r²(d) = a dx² + 2 b dx dy + c dy² of the offset d from the
    /// centre, in sigmas².
    a: f32,
    b: f32,
    c: f32,
    /// Flux per pixel at the centre, times each channel's colour.
    value: [f32; 3],
    /// The pixel box (inclusive, inside its level's target).
    lo: [i32; 2],
    hi: [i32; 2],
    /// The resolution it is summed at ([`COARSE_LEVELS`]): 0 the target's, L one
    /// 2^L times coarser (its centre, box and form in that level's pixels).
    level: u8,
}

/// The colour table as the GPU samples it: sRGB texels decoded, then filtered linearly
/// at `(t · LUT_SIZE − 0.5)`, clamped at the edges.
struct LinearLut(Vec<[f32; 3]>);

impl LinearLut {
    fn new(map: Colormap) -> Self {
        let decode = |c: u8| {
            let c = f32::from(c) / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        };
        Self(
            lut_rgba8(map)
                .chunks_exact(4)
                .map(|t| [decode(t[0]), decode(t[1]), decode(t[2])])
                .collect(),
        )
    }

    fn sample(&self, t: f32) -> [f32; 3] {
        let last = LUT_SIZE as usize - 1;
        let u = (t * LUT_SIZE as f32 - 0.5).clamp(0.0, last as f32);
        let i = (u as usize).min(last);
        let j = (i + 1).min(last);
        let f = u - i as f32;
        let (p, q) = (self.0[i], self.0[j]);
        [0, 1, 2].map(|c| p[c] + f * (q[c] - p[c]))
    }
}

/// The view constants the footprint needs, unpacked once.
struct View<'a> {
    g: &'a Globals,
    dome_from_world: Mat4,
    centre: Vec2,
    column: bool,
    lut: Option<LinearLut>,
    /// Wide footprints go to the coarse levels.
    coarse: bool,
}

impl Footprint {
    /// A footprint of no pixels (to fill a buffer before it is written).
    const NONE: Self = Self {
        pixel: Vec2::ZERO,
        a: 1.0,
        b: 0.0,
        c: 1.0,
        value: [0.0; 3],
        lo: [0, 0],
        hi: [-1, -1],
        level: 0,
    };
}

impl View<'_> {
    /// `sprite_footprint` of `footprint.wgsl` (then its pixel box and quadratic form).
    fn footprint(&self, p: &Instance) -> Option<Footprint> {
        let g = self.g;
        let pos = self
            .dome_from_world
            .transform_point3(Vec3::from_array(p.position));
        let dist = pos.length();
        if dist < g.near_cull || (p.size < 0.0 && self.column) {
            return None;
        }
        let dir = pos / dist;
        let sigma = g.sprite_sigma_rad * p.size.abs();
        let (pixel, k_radial, k_tangential) = if g.projection == PROJECTION_FISHEYE {
            let theta_max = g.theta_max_rad;
            let (pixel, theta) =
                fisheye_pixel_from_direction(dir, self.centre, g.radius_px, theta_max);
            if theta > theta_max + EXTENT * sigma + 0.01 {
                return None;
            }
            let k = g.radius_px / theta_max;
            let stretch = (1.0 / fisheye_relative_pixel_solid_angle(theta)).min(MAX_STRETCH);
            (pixel, k, k * stretch)
        } else {
            if dir.z < 0.02 {
                return None;
            }
            let pixel = self.centre + Vec2::new(dir.x, dir.y) * (g.focal_px / dir.z);
            (pixel, g.focal_px / (dir.z * dir.z), g.focal_px / dir.z)
        };
        let from_centre = pixel - self.centre;
        let len = from_centre.length();
        let e_r = if len > 1e-3 {
            from_centre / len
        } else {
            Vec2::X
        };
        let e_t = Vec2::new(-e_r.y, e_r.x);
        let mut s_r = (k_radial * sigma).max(g.min_sigma_px);
        let mut s_t = (k_tangential * sigma).max(g.min_sigma_px);
        let level = if self.coarse {
            level_for(s_r.min(s_t))
        } else {
            0
        };
        if level > 0 {
            // What the upsampling will add is taken off first.
            let added = upsampling_variance(level);
            s_r = (s_r * s_r - added).sqrt();
            s_t = (s_t * s_t - added).sqrt();
        }
        let rel = if self.column {
            1.0
        } else {
            g.reference_distance / dist.max(g.near_clamp)
        };
        let peak = g.flux * rel * rel / (GAUSS_NORM * s_r * s_t);
        let colour = if self.column {
            [1.0; 3]
        } else if let Some(lut) = &self.lut {
            let span = (g.colour_hi - g.colour_lo).max(1e-20);
            lut.sample(((p.color - g.colour_lo) / span).clamp(0.0, 1.0))
        } else {
            // One channel: the fixed colour is applied when resolved.
            [1.0; 3]
        };
        // In the level's pixels from here (its pixel i covers the target's
        // [2^L i, 2^L (i + 1)), so a position p of the target is p / 2^L there); the
        // value stays per pixel of the target.
        let scale = (1u32 << level) as f32;
        let (pixel, s_r, s_t) = (pixel / scale, s_r / scale, s_t / scale);
        // The box of the ellipse of EXTENT sigmas (pixel centres at i + 0.5).
        let (ar, at) = (e_r * s_r, e_t * s_t);
        let spread = ar * ar + at * at;
        let half = EXTENT * Vec2::new(spread.x.sqrt(), spread.y.sqrt());
        let size = level_size(g.size_px, level).map(|v| v as f32);
        let size = Vec2::from_array(size);
        let lo = (pixel - half - 0.5).ceil().clamp(Vec2::ZERO, size);
        let hi = (pixel + half - 0.5)
            .floor()
            .clamp(Vec2::splat(-1.0), size - 1.0);
        // r² = (d·e_r / s_r)² + (d·e_t / s_t)².
        let (u, v) = (e_r / s_r, e_t / s_t);
        Some(Footprint {
            pixel,
            a: u.x * u.x + v.x * v.x,
            b: u.x * u.y + v.x * v.y,
            c: u.y * u.y + v.y * v.y,
            value: colour.map(|c| c * peak),
            lo: [lo.x as i32, lo.y as i32],
            hi: [hi.x as i32, hi.y as i32],
            level: level as u8,
        })
    }
}

/// Pixels of `level` (2^level times coarser than `size_px`, rounded up).
fn level_size(size_px: [f32; 2], level: u32) -> [u32; 2] {
    let k = 1u32 << level;
    size_px.map(|v| (v as u32).div_ceil(k))
}

/// The CPU path's buffers, kept from frame to frame (a 2048² frame of 1M particles
/// needs ~32 MiB of sums and ~100 MiB of footprints; made anew each frame they cost
/// page faults every frame).
#[derive(Default)]
pub struct CpuSplat {
    /// Per level (the target's, then the coarse ones): `channels` 64-bit sums per
    /// pixel, row-major.
    sums: [Vec<u64>; COARSE_LEVELS + 1],
    /// Every particle's footprint (of no pixels where hidden), in particle order.
    footprints: Vec<Footprint>,
    /// The footprints again, band after band, level after level.
    members: Vec<Footprint>,
    /// Where each band's members start (and, last, their count), the bands of level 0
    /// first.
    starts: Vec<u32>,
}

impl CpuSplat {
    /// Sums `instances` as the view `g` sees them (`channels` 64-bit sums per pixel,
    /// row-major, `g.size_px` pixels), in units of `1 / g.splat_scale`, with the colour
    /// table of `colormap` where each particle has its own colour. With `coarse`, wide
    /// footprints are summed at half or a quarter of the resolution and upsampled into
    /// the sums (docs/rendering.md, "Coarse sums"). Returns the sums.
    pub fn splat(
        &mut self,
        g: &Globals,
        instances: &[Instance],
        colormap: Colormap,
        channels: u32,
        coarse: bool,
    ) -> &[u64] {
        let channels = channels as usize;
        let levels = if coarse { COARSE_LEVELS + 1 } else { 1 };
        let sizes: Vec<[u32; 2]> = (0..levels as u32)
            .map(|l| level_size(g.size_px, l))
            .collect();
        for (sums, [w, h]) in self.sums.iter_mut().zip(&sizes) {
            sums.clear();
            sums.resize(*w as usize * *h as usize * channels, 0);
        }
        let view = View {
            g,
            dome_from_world: Mat4::from_cols_array_2d(&g.dome_from_world),
            centre: Vec2::from_array(g.centre_px),
            column: g.look == LOOK_COLUMN_DENSITY,
            lut: (channels == 3 && g.colour_mode == COLOUR_COLORMAP)
                .then(|| LinearLut::new(colormap)),
            coarse,
        };
        // Indexed (a map, not a filter): collected straight into place; hidden
        // particles and empty boxes become footprints of no pixels, skipped below.
        instances
            .par_iter()
            .with_min_len(4096)
            .map(|p| {
                view.footprint(p)
                    .filter(|f| f.lo[0] <= f.hi[0] && f.lo[1] <= f.hi[1])
                    .unwrap_or(Footprint::NONE)
            })
            .collect_into_vec(&mut self.footprints);
        let first_band = self.sort_into_bands(&sizes);
        let (starts, members) = (&self.starts, &self.members);
        for (level, (sums, [width, _])) in self.sums.iter_mut().zip(&sizes).enumerate() {
            let row_len = *width as usize * channels;
            let first = first_band[level];
            sums.par_chunks_mut(row_len * BAND_ROWS as usize)
                .enumerate()
                .for_each(|(band, rows)| {
                    let first_row = band as i32 * BAND_ROWS as i32;
                    let range = starts[first + band] as usize..starts[first + band + 1] as usize;
                    for f in &members[range] {
                        sum_rows(f, g.splat_scale, channels, first_row, row_len, rows);
                    }
                });
        }
        // Coarsest first: each level upsampled into the next finer one.
        for level in (1..levels).rev() {
            let (fine, coarse) = self.sums.split_at_mut(level);
            upsample_into(
                &coarse[0],
                sizes[level],
                &mut fine[level - 1],
                sizes[level - 1],
                channels,
            );
        }
        &self.sums[0]
    }

    /// Each band's footprints into `members`, in particle order (a counting sort by
    /// level and band), the footprints themselves: each band then reads its own in
    /// order from memory instead of gathering them from all over the particle list.
    /// Returns the index of each level's first band in `starts`.
    fn sort_into_bands(&mut self, sizes: &[[u32; 2]]) -> Vec<usize> {
        let mut first_band = Vec::with_capacity(sizes.len() + 1);
        let mut bands = 0;
        for [_, h] in sizes {
            first_band.push(bands);
            bands += h.div_ceil(BAND_ROWS) as usize;
        }
        let band_of = |f: &Footprint, row: i32| {
            first_band[f.level as usize] + (row as u32 / BAND_ROWS) as usize
        };
        let drawn = || {
            self.footprints
                .iter()
                .filter(|f| f.lo[1] <= f.hi[1] && (f.level as usize) < sizes.len())
        };
        let starts = &mut self.starts;
        starts.clear();
        starts.resize(bands + 1, 0);
        for f in drawn() {
            for b in band_of(f, f.lo[1])..=band_of(f, f.hi[1]) {
                starts[b + 1] += 1;
            }
        }
        for b in 0..bands {
            starts[b + 1] += starts[b];
        }
        self.members.clear();
        self.members.resize(starts[bands] as usize, Footprint::NONE);
        let mut next = starts.clone();
        for f in drawn() {
            for slot in &mut next[band_of(f, f.lo[1])..=band_of(f, f.hi[1])] {
                self.members[*slot as usize] = *f;
                *slot += 1;
            }
        }
        first_band
    }
}

/// Adds the bilinear upsampling of `coarse` (pixels twice as large) into `fine`, in
/// integers (so the result is the same whatever the threads do): a fine pixel centre
/// sits a quarter of a coarse pixel from its two nearest coarse centres along each
/// axis, weights 3/4 and 1/4 (clamped at the edges), rounded once per pixel.
fn upsample_into(
    coarse: &[u64],
    [cw, ch]: [u32; 2],
    fine: &mut [u64],
    [fw, _]: [u32; 2],
    channels: usize,
) {
    let (cw, ch) = (cw as usize, ch as usize);
    let fw = fw as usize;
    // The two coarse neighbours of fine index i and the weight (of 4) of the first.
    let taps = |i: usize, n: usize| -> (usize, usize, u64) {
        let c = i / 2;
        if i.is_multiple_of(2) {
            // Centre at c - 1/4: 3/4 of c, 1/4 of c - 1.
            (c, c.saturating_sub(1), 3)
        } else {
            (c, (c + 1).min(n - 1), 3)
        }
    };
    fine.par_chunks_mut(fw * channels)
        .enumerate()
        .for_each(|(y, row)| {
            let (y0, y1, wy) = taps(y, ch);
            let (r0, r1) = (&coarse[y0 * cw * channels..], &coarse[y1 * cw * channels..]);
            for x in 0..fw {
                let (x0, x1, wx) = taps(x, cw);
                for k in 0..channels {
                    let v = wy * (wx * r0[x0 * channels + k] + (4 - wx) * r0[x1 * channels + k])
                        + (4 - wy)
                            * (wx * r1[x0 * channels + k] + (4 - wx) * r1[x1 * channels + k]);
                    row[x * channels + k] += (v + 8) >> 4;
                }
            }
        });
}

/// Adds footprint `f`'s pixels in the rows of `rows` (which start at row `first_row`).
///
/// Each row visits only its span inside the ellipse r² < EXTENT², and steps the
/// gaussian along it by ratios (g(dx + 1) = g(dx) q, q(dx + 1) = q e^(−a)): two
/// exponentials per row instead of one per pixel.
fn sum_rows(
    f: &Footprint,
    scale: f32,
    channels: usize,
    first_row: i32,
    row_len: usize,
    rows: &mut [u64],
) {
    let last_row = first_row + (rows.len() / row_len) as i32 - 1;
    let limit = EXTENT * EXTENT;
    let step = (-f.a).exp();
    let value = f.value.map(|v| v * scale / (1.0 - TAIL));
    let tail = TAIL;
    for y in f.lo[1].max(first_row)..=f.hi[1].min(last_row) {
        let dy = y as f32 + 0.5 - f.pixel.y;
        // r²(dx) = a dx² + 2 b' dx + c' on this row; where it is below EXTENT².
        let (b, c) = (f.b * dy, f.c * dy * dy);
        let disc = b * b - f.a * (c - limit);
        if disc <= 0.0 {
            continue;
        }
        let root = disc.sqrt();
        let from = ((-b - root) / f.a + f.pixel.x - 0.5)
            .ceil()
            .max(f.lo[0] as f32) as i32;
        let to = ((-b + root) / f.a + f.pixel.x - 0.5)
            .floor()
            .min(f.hi[0] as f32) as i32;
        if to < from {
            continue;
        }
        let dx = from as f32 + 0.5 - f.pixel.x;
        let mut g = (-0.5 * (f.a * dx * dx + 2.0 * b * dx + c)).exp();
        let mut q = (-0.5 * (f.a * (2.0 * dx + 1.0) + 2.0 * b)).exp();
        let start = (y - first_row) as usize * row_len;
        let span =
            &mut rows[start + from as usize * channels..start + (to as usize + 1) * channels];
        if channels == 1 {
            for sum in span.iter_mut() {
                let w = (g - tail).max(0.0);
                *sum += u64::from((value[0] * w + 0.5) as u32);
                g *= q;
                q *= step;
            }
        } else {
            for px in span.chunks_exact_mut(3) {
                let w = (g - tail).max(0.0);
                for (sum, v) in px.iter_mut().zip(value) {
                    *sum += u64::from((v * w + 0.5) as u32);
                }
                g *= q;
                q *= step;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;

    /// A perspective view of 256² pixels, focal length 256 px, column density, sprites
    /// of `sigma_px` pixels at the centre (one particle 1 unit in front).
    fn view(sigma_px: f32) -> Globals {
        let mut g = Globals::zeroed();
        g.dome_from_world = Mat4::IDENTITY.to_cols_array_2d();
        g.size_px = [256.0, 256.0];
        g.centre_px = [128.0, 128.0];
        g.projection = PROJECTION_FISHEYE + 1;
        g.focal_px = 256.0;
        g.sprite_sigma_rad = sigma_px / 256.0;
        g.min_sigma_px = 0.7;
        g.flux = 1.0;
        g.reference_distance = 1.0;
        g.near_cull = 1e-3;
        g.near_clamp = 1e-3;
        g.look = LOOK_COLUMN_DENSITY;
        g.splat_scale = 1e9;
        g
    }

    /// One sprite summed with and without the coarse levels, at σ on either side of
    /// each level's threshold and at sub-pixel offsets: the flux is the same to 0.1 %
    /// and every pixel within 1 % of the full-resolution peak (docs/rendering.md,
    /// "Coarse sums"; the fixed point's rounding is 1e-9 of it).
    #[test]
    fn coarse_sums_keep_the_gaussian_and_its_flux() {
        for sigma_px in [3.9, 4.0, 6.0, 8.0, 12.0, 25.0] {
            for (dx, dy) in [(0.0, 0.0), (0.3, -0.45), (0.71, 0.2)] {
                let g = view(sigma_px);
                let p = Instance {
                    position: [dx / 256.0, dy / 256.0, 1.0],
                    color: 0.0,
                    size: 1.0,
                };
                let mut splat = CpuSplat::default();
                let full = splat.splat(&g, &[p], Colormap::Inferno, 1, false).to_vec();
                let coarse = splat.splat(&g, &[p], Colormap::Inferno, 1, true).to_vec();
                let (total_full, total_coarse) = (
                    full.iter().sum::<u64>() as f64,
                    coarse.iter().sum::<u64>() as f64,
                );
                assert!(
                    (total_coarse / total_full - 1.0).abs() < 1e-3,
                    "σ {sigma_px}: flux {total_coarse} vs {total_full}"
                );
                let peak = *full.iter().max().unwrap() as f64;
                let worst = full
                    .iter()
                    .zip(&coarse)
                    .map(|(&a, &b)| (a as f64 - b as f64).abs())
                    .fold(0.0, f64::max);
                eprintln!(
                    "σ {sigma_px} at ({dx}, {dy}): {:.3} % of the peak",
                    100.0 * worst / peak
                );
                assert!(
                    worst <= 0.01 * peak,
                    "σ {sigma_px} at ({dx}, {dy}): {:.3} % of the peak",
                    100.0 * worst / peak
                );
            }
        }
    }

    #[test]
    fn levels_follow_the_thresholds() {
        assert_eq!(level_for(3.99), 0);
        assert_eq!(level_for(4.0), 1);
        assert_eq!(level_for(7.99), 1);
        assert_eq!(level_for(8.0), 2);
        assert_eq!(level_for(100.0), 2);
        assert!((upsampling_variance(1) - 4.0 / 6.0).abs() < 1e-6);
        assert!((upsampling_variance(2) - 20.0 / 6.0).abs() < 1e-6);
    }
}
