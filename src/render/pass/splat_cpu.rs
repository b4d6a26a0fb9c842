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
    /// The pixel box (inclusive, inside the target).
    lo: [i32; 2],
    hi: [i32; 2],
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
        let s_r = (k_radial * sigma).max(g.min_sigma_px);
        let s_t = (k_tangential * sigma).max(g.min_sigma_px);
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
        // The box of the ellipse of EXTENT sigmas (pixel centres at i + 0.5).
        let (ar, at) = (e_r * s_r, e_t * s_t);
        let spread = ar * ar + at * at;
        let half = EXTENT * Vec2::new(spread.x.sqrt(), spread.y.sqrt());
        let size = Vec2::from_array(g.size_px);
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
        })
    }
}

/// The CPU path's buffers, kept from frame to frame (a 2048² frame of 1M particles
/// needs ~32 MiB of sums and ~100 MiB of footprints; made anew each frame they cost
/// page faults every frame).
#[derive(Default)]
pub struct CpuSplat {
    /// `channels` 64-bit sums per pixel, row-major.
    sums: Vec<u64>,
    /// Every particle's footprint (of no pixels where hidden), in particle order.
    footprints: Vec<Footprint>,
    /// The footprints again, band after band.
    members: Vec<Footprint>,
    /// Where each band's members start (and, last, their count).
    starts: Vec<u32>,
}

impl CpuSplat {
    /// Sums `instances` as the view `g` sees them (`channels` 64-bit sums per pixel,
    /// row-major, `g.size_px` pixels), in units of `1 / g.splat_scale`, with the colour
    /// table of `colormap` where each particle has its own colour. Returns the sums.
    pub fn splat(
        &mut self,
        g: &Globals,
        instances: &[Instance],
        colormap: Colormap,
        channels: u32,
    ) -> &[u64] {
        let [width, height] = [g.size_px[0] as u32, g.size_px[1] as u32];
        let channels = channels as usize;
        self.sums.clear();
        self.sums
            .resize(width as usize * height as usize * channels, 0);
        let view = View {
            g,
            dome_from_world: Mat4::from_cols_array_2d(&g.dome_from_world),
            centre: Vec2::from_array(g.centre_px),
            column: g.look == LOOK_COLUMN_DENSITY,
            lut: (channels == 3 && g.colour_mode == COLOUR_COLORMAP)
                .then(|| LinearLut::new(colormap)),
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
        self.sort_into_bands(height);
        let (starts, members) = (&self.starts, &self.members);
        let row_len = width as usize * channels;
        self.sums
            .par_chunks_mut(row_len * BAND_ROWS as usize)
            .enumerate()
            .for_each(|(band, rows)| {
                let first_row = band as i32 * BAND_ROWS as i32;
                let range = starts[band] as usize..starts[band + 1] as usize;
                for f in &members[range] {
                    sum_rows(f, g.splat_scale, channels, first_row, row_len, rows);
                }
            });
        &self.sums
    }

    /// Each band's footprints into `members`, in particle order (a counting sort by
    /// band), the footprints themselves: each band then reads its own in order from
    /// memory instead of gathering them from all over the particle list.
    fn sort_into_bands(&mut self, height: u32) {
        let bands = height.div_ceil(BAND_ROWS) as usize;
        let band_of = |row: i32| (row as u32 / BAND_ROWS) as usize;
        let drawn = || self.footprints.iter().filter(|f| f.lo[1] <= f.hi[1]);
        let starts = &mut self.starts;
        starts.clear();
        starts.resize(bands + 1, 0);
        for f in drawn() {
            for b in band_of(f.lo[1])..=band_of(f.hi[1]) {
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
            for slot in &mut next[band_of(f.lo[1])..=band_of(f.hi[1])] {
                self.members[*slot as usize] = *f;
                *slot += 1;
            }
        }
    }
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
