//! Mass assignment (particles -> grid) and force interpolation (grid -> particles)
//! with the NGP, CIC and TSC kernels.
//!
//! Interpolation always uses the same kernel as assignment: then the force a particle
//! exerts on itself through the grid cancels (no self-force) and total momentum is
//! conserved to round-off.
//!
//! The deposit is parallel and deterministic: particles are cut into groups of a fixed
//! size (independent of the thread count); each group deposits into a private window
//! of x-slabs just wide enough for its particles, and the windows are added into the
//! grid slab by slab in group order. With particles sorted by cell a window spans a
//! few slabs; unsorted particles still give the right answer, only slower.

use rayon::prelude::*;

use super::config::KernelKind;
use super::grid::{GridShape, wrap};

/// Particles per deposit group (fixed, so results do not depend on the thread count).
const GROUP_MIN: usize = 4096;
/// Upper bound on the number of deposit groups.
const GROUPS_MAX: usize = 64;

/// Per-axis stencil: first cell index (may be -1 or n) and up to three weights.
#[inline(always)]
pub(crate) fn stencil(kind: KernelKind, s: f32) -> (isize, [f32; 3]) {
    match kind {
        KernelKind::Ngp => (s.floor() as isize, [1.0, 0.0, 0.0]),
        KernelKind::Cic => {
            let t = s - 0.5;
            let f = t.floor();
            let w = t - f;
            (f as isize, [1.0 - w, w, 0.0])
        }
        KernelKind::Tsc => {
            let f = s.floor();
            let d = s - f - 0.5;
            let a = 0.5 - d;
            let b = 0.5 + d;
            (f as isize - 1, [0.5 * a * a, 0.75 - d * d, 0.5 * b * b])
        }
    }
}

/// Number of cells per axis a kernel touches.
pub(crate) fn width(kind: KernelKind) -> usize {
    match kind {
        KernelKind::Ngp => 1,
        KernelKind::Cic => 2,
        KernelKind::Tsc => 3,
    }
}

/// One group's private window of x-slabs.
#[derive(Default)]
struct Window<const C: usize> {
    /// First absolute slab.
    start: usize,
    /// Number of slabs (<= nx).
    slabs: usize,
    data: Vec<[f32; C]>,
}

/// Reusable buffers of the deterministic parallel deposit.
#[derive(Default)]
pub struct Depositor<const C: usize> {
    windows: Vec<Window<C>>,
}

impl<const C: usize> Depositor<C> {
    /// Deposits `payload(p)` times the kernel weight of every particle `p` onto `grid`
    /// (overwritten). `x, y, z` are positions in `[0, L)`.
    pub fn deposit<F>(
        &mut self,
        shape: &GridShape,
        kind: KernelKind,
        pos: [&[f32]; 3],
        payload: F,
        grid: &mut [[f32; C]],
    ) where
        F: Fn(usize) -> [f32; C] + Sync,
    {
        let n = pos[0].len();
        let [nx, ny, nz] = shape.cells;
        let slab = shape.slab_len();
        let inv_h = 1.0 / shape.cell_size;
        let w = width(kind);
        let group = n.div_ceil(GROUPS_MAX).max(GROUP_MIN);
        let groups = n.div_ceil(group);
        self.windows.resize_with(groups, Window::default);

        self.windows
            .par_iter_mut()
            .enumerate()
            .for_each(|(g, win)| {
                let range = g * group..((g + 1) * group).min(n);
                // Extent of the first touched slab, relative to the group's first particle.
                let first = |p: usize| stencil(kind, pos[0][p] * inv_h).0;
                let reference = first(range.start);
                let half = (nx / 2) as isize;
                let (mut lo, mut hi) = (0isize, 0isize);
                for p in range.clone() {
                    let mut rel = first(p) - reference;
                    if rel < -half {
                        rel += nx as isize;
                    } else if rel >= half {
                        rel -= nx as isize;
                    }
                    lo = lo.min(rel);
                    hi = hi.max(rel);
                }
                let span = (hi - lo) as usize + w;
                if span >= nx {
                    win.start = 0;
                    win.slabs = nx;
                } else {
                    win.start = wrap(reference + lo, nx);
                    win.slabs = span;
                }
                win.data.clear();
                win.data.resize(win.slabs * slab, [0.0; C]);
                let start = win.start;
                let data = &mut win.data;
                for p in range {
                    let (fx, wx) = stencil(kind, pos[0][p] * inv_h);
                    let (fy, wy) = stencil(kind, pos[1][p] * inv_h);
                    let (fz, wz) = stencil(kind, pos[2][p] * inv_h);
                    let q = payload(p);
                    for a in 0..w {
                        let i = wrap(fx + a as isize, nx);
                        let li = if i >= start {
                            i - start
                        } else {
                            i + nx - start
                        };
                        for b in 0..w {
                            let j = wrap(fy + b as isize, ny);
                            let wab = wx[a] * wy[b];
                            let row = (li * ny + j) * nz;
                            for c in 0..w {
                                let k = wrap(fz + c as isize, nz);
                                let wt = wab * wz[c];
                                let cell = &mut data[row + k];
                                for (v, qv) in cell.iter_mut().zip(q) {
                                    *v += wt * qv;
                                }
                            }
                        }
                    }
                }
            });

        let windows = &self.windows;
        grid.par_chunks_mut(slab).enumerate().for_each(|(i, out)| {
            out.fill([0.0; C]);
            for win in windows {
                let li = if i >= win.start {
                    i - win.start
                } else {
                    i + nx - win.start
                };
                if li < win.slabs {
                    let src = &win.data[li * slab..(li + 1) * slab];
                    for (o, s) in out.iter_mut().zip(src) {
                        for (ov, sv) in o.iter_mut().zip(s) {
                            *ov += sv;
                        }
                    }
                }
            }
        });
    }
}

/// Interpolates a 4-component grid field to the position `(x, y, z)` with the kernel.
#[inline(always)]
pub(crate) fn interpolate(
    shape: &GridShape,
    kind: KernelKind,
    field: &[[f32; 4]],
    x: f32,
    y: f32,
    z: f32,
) -> [f32; 4] {
    let [nx, ny, nz] = shape.cells;
    let inv_h = 1.0 / shape.cell_size;
    let w = width(kind);
    let (fx, wx) = stencil(kind, x * inv_h);
    let (fy, wy) = stencil(kind, y * inv_h);
    let (fz, wz) = stencil(kind, z * inv_h);
    let mut acc = [0.0f32; 4];
    for a in 0..w {
        let i = wrap(fx + a as isize, nx);
        for b in 0..w {
            let j = wrap(fy + b as isize, ny);
            let wab = wx[a] * wy[b];
            let row = (i * ny + j) * nz;
            for c in 0..w {
                let k = wrap(fz + c as isize, nz);
                let wt = wab * wz[c];
                let f = field[row + k];
                for (o, v) in acc.iter_mut().zip(f) {
                    *o += wt * v;
                }
            }
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_one() {
        for kind in [KernelKind::Ngp, KernelKind::Cic, KernelKind::Tsc] {
            for s in [0.0f32, 0.25, 0.5, 0.75, 0.999, 3.3, 7.9] {
                let (_, w) = stencil(kind, s);
                let sum: f32 = w.iter().sum();
                assert!((sum - 1.0).abs() < 1e-6, "{kind:?} at {s}: {sum}");
            }
        }
    }

    #[test]
    fn cic_first_moment_is_the_position() {
        // CIC and TSC place the centre of mass of the assigned weights at the particle.
        for kind in [KernelKind::Cic, KernelKind::Tsc] {
            for s in [2.1f32, 2.5, 2.9, 3.49] {
                let (f, w) = stencil(kind, s);
                let m: f32 = (0..width(kind))
                    .map(|a| w[a] * ((f + a as isize) as f32 + 0.5))
                    .sum();
                assert!((m - s).abs() < 1e-5, "{kind:?} {s}: {m}");
            }
        }
    }
}
