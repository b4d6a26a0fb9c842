//! Mass assignment (particles -> grid) and force interpolation (grid -> particles)
//! with the NGP, CIC and TSC kernels.
//!
//! Interpolation always uses the same kernel as assignment: then the force a particle
//! exerts on itself through the grid cancels (no self-force) and total momentum is
//! conserved to round-off.
//!
//! The deposit is parallel, writes straight into the grid and is deterministic: each
//! particle belongs to a group of `B` x-slabs; a particle touches at most the slabs of
//! its group and a margin on either side, so all even groups can deposit at once without
//! touching the same cell, then all odd groups. Each cell therefore receives its
//! contributions in a fixed order (group, then particle index), whatever the number of
//! threads. When the particles were sorted by cell recently ([`Grouping::Sorted`]) the
//! groups are contiguous index ranges taken from the sort, valid while no particle has
//! moved more than `(B - 2) / 2` slabs since; otherwise the group index lists are built
//! by a counting sort on the group number. The kernels are monomorphised on their width
//! so the stencil loops unroll.

// Index loops over several parallel arrays (structure of arrays) read better than zips.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use super::config::KernelKind;
use super::grid::{GridShape, wrap};

pub(crate) mod block;
pub use block::{block_kernels_available, set_block_kernels};
mod lanes;
pub use lanes::prefetch_ahead;
pub(crate) use lanes::prefetch_stencil;
use lanes::{Lanes4, Stencil3, floor_exact, stencil3};

/// Particles per chunk when the group index lists are built.
const INDEX_CHUNK: usize = 1 << 16;

/// Per-axis stencil of a kernel of width `W`: first cell index (may be -1 or n) and
/// the weights (`W` of the three are used).
#[inline(always)]
fn stencil<const W: usize>(s: f32) -> (isize, [f32; 3]) {
    match W {
        1 => (s as isize, [1.0, 0.0, 0.0]),
        2 => {
            let t = s - 0.5;
            let f = floor_exact(t);
            let w = t - f;
            (f as isize, [1.0 - w, w, 0.0])
        }
        _ => {
            let f = floor_exact(s);
            let d = s - f - 0.5;
            let a = 0.5 - d;
            let b = 0.5 + d;
            (f as isize - 1, [0.5 * a * a, 0.75 - d * d, 0.5 * b * b])
        }
    }
}

/// The stencil of `kind` (for tests and callers that do not know the width statically).
pub fn stencil_of(kind: KernelKind, s: f32) -> (isize, [f32; 3]) {
    match kind {
        KernelKind::Ngp => stencil::<1>(s),
        KernelKind::Cic => stencil::<2>(s),
        KernelKind::Tsc => stencil::<3>(s),
    }
}

/// Number of cells per axis a kernel touches.
pub fn width(kind: KernelKind) -> usize {
    match kind {
        KernelKind::Ngp => 1,
        KernelKind::Cic => 2,
        KernelKind::Tsc => 3,
    }
}

/// Wrapped cell indices and weights of one particle along one axis.
#[inline(always)]
fn axis<const W: usize>(s: f32, n: usize) -> ([usize; W], [f32; W]) {
    let (first, w) = stencil::<W>(s);
    let idx = std::array::from_fn(|a| wrap(first + a as isize, n));
    let wt = std::array::from_fn(|a| w[a]);
    (idx, wt)
}

/// The scalar stencils of one particle along the three axes (`[axis][k]`): the path
/// for the coordinates the SSE form ([`stencil3`]) hands over (a damaged position,
/// never a run), whose indices the caller must check.
#[inline(always)]
fn scalar_axes<const W: usize>(shape: &GridShape, s: [f32; 3]) -> ([[usize; W]; 3], [[f32; W]; 3]) {
    let [nx, ny, nz] = shape.cells;
    let (ix, wx) = axis::<W>(s[0], nx);
    let (iy, wy) = axis::<W>(s[1], ny);
    let (iz, wz) = axis::<W>(s[2], nz);
    ([ix, iy, iz], [wx, wy, wz])
}

/// Calls `visit(cell, weight)` for the `W^3` cells of one stencil, x-major, with the
/// weight rounded as `(w_x * w_y) * w_z`; `idx(k, d)` and `wt(k, d)` give the `k`-th
/// index and weight along axis `d`. One order and one rounding for every caller, so the
/// SSE and the scalar stencils give the same sums.
#[inline(always)]
fn visit_cells<const W: usize>(
    [ny, nz]: [usize; 2],
    idx: impl Fn(usize, usize) -> usize,
    wt: impl Fn(usize, usize) -> f32,
    mut visit: impl FnMut(usize, f32),
) {
    for a in 0..W {
        for b in 0..W {
            let row = (idx(a, 0) * ny + idx(b, 1)) * nz;
            let wab = wt(a, 0) * wt(b, 1);
            for c in 0..W {
                visit(row + idx(c, 2), wab * wt(c, 2));
            }
        }
    }
}

/// True when a particle is on the grid with isolated boundaries: at least two cells
/// inside every face of the box. Then its stencil (up to TSC) never reaches the outer
/// layer of cells, so the outer layer stays empty and the central differences of the
/// cells that carry mass never reach across the box (which would break momentum
/// conservation). Particles outside that region are off the grid: they are not
/// deposited and feel no grid force (they move ballistically).
#[inline(always)]
pub fn on_grid(shape: &GridShape, x: f32, y: f32, z: f32) -> bool {
    let inv_h = 1.0 / shape.cell_size;
    let [nx, ny, nz] = shape.cells;
    let inside = |v: f32, n: usize| {
        let s = v * inv_h;
        s >= 2.0 && s < (n - 2) as f32
    };
    inside(x, nx) && inside(y, ny) && inside(z, nz)
}

/// A raw pointer to the grid, shared between the threads of one deposit phase.
#[derive(Clone, Copy)]
struct GridPtr<T>(*mut T);
// SAFETY: the pointer is only used inside `Depositor::deposit`, where the groups that
// run concurrently write disjoint sets of x-slabs (see there).
unsafe impl<T> Send for GridPtr<T> {}
unsafe impl<T> Sync for GridPtr<T> {}

impl<T> GridPtr<T> {
    /// The pointer (a method, so closures capture the `Sync` wrapper, not the field).
    #[inline(always)]
    fn get(self) -> *mut T {
        self.0
    }
}

/// How the particles are laid out, as far as the deposit is concerned.
#[derive(Clone, Copy, Debug)]
pub enum Grouping<'a> {
    /// Sorted by cell (x-major): `slab_starts[s]` is the index of the first particle whose
    /// NGP slab was `s` at sort time (`nx + 1` entries), and no particle has moved more
    /// than `drift_slabs` slabs since.
    Sorted {
        /// First particle of each slab at sort time.
        slab_starts: &'a [usize],
        /// Bound on the slabs any particle has crossed since the sort.
        drift_slabs: usize,
    },
    /// No usable order.
    Unsorted,
}

/// The group width in slabs usable with sorted particles that drifted `drift_slabs`
/// (a group of `b` slabs tolerates `(b - 2) / 2`), or `None`. Narrow groups balance the
/// threads better; wide ones let the sort wait longer.
pub fn sorted_group_slabs(nx: usize, drift_slabs: usize) -> Option<usize> {
    [4usize, 8, 16]
        .into_iter()
        .find(|&b| nx.is_multiple_of(2 * b) && nx / b >= 4 && drift_slabs <= (b - 2) / 2)
}

/// Reusable buffers of the deterministic parallel deposit.
#[derive(Default)]
pub struct Depositor<const C: usize> {
    /// Particle indices ordered by group (index-list mode only).
    order: Vec<u32>,
    /// Start of each group, in `order` (index-list mode) or in the particle arrays
    /// (sorted mode); groups + 1 entries.
    starts: Vec<usize>,
    /// Per index chunk, per group counts (then offsets).
    counts: Vec<usize>,
    /// Group of each particle.
    group_of: Vec<u16>,
}

impl<const C: usize> Depositor<C> {
    /// Deposits `payload(p)` times the kernel weight of every particle `p` onto `grid`
    /// (overwritten). Positions are in `[0, L)`.
    /// With `isolated`, particles off the grid ([`on_grid`]) are skipped.
    #[allow(clippy::too_many_arguments)]
    pub fn deposit<F>(
        &mut self,
        shape: &GridShape,
        kind: KernelKind,
        pos: [&[f32]; 3],
        grouping: Grouping<'_>,
        isolated: bool,
        payload: F,
        grid: &mut [[f32; C]],
    ) where
        F: Fn(usize) -> [f32; C] + Sync,
    {
        grid.par_chunks_mut(shape.slab_len())
            .for_each(|s| s.fill([0.0; C]));
        let sorted = match grouping {
            Grouping::Sorted {
                slab_starts,
                drift_slabs,
            } => sorted_group_slabs(shape.cells[0], drift_slabs).inspect(|&b| {
                self.starts.clear();
                self.starts.extend(slab_starts.iter().step_by(b).copied());
            }),
            Grouping::Unsorted => None,
        };
        let (b, indexed) = match sorted {
            Some(b) => (b, false),
            None => (self.build_index_lists(shape, pos), true),
        };
        let run = DepositRun {
            shape,
            pos,
            b,
            order: indexed.then_some(self.order.as_slice()),
            starts: &self.starts,
        };
        match (kind, isolated) {
            (KernelKind::Ngp, false) => run.deposit::<1, false, C, F>(payload, grid),
            (KernelKind::Cic, false) => run.deposit::<2, false, C, F>(payload, grid),
            (KernelKind::Tsc, false) => run.deposit::<3, false, C, F>(payload, grid),
            (KernelKind::Ngp, true) => run.deposit::<1, true, C, F>(payload, grid),
            (KernelKind::Cic, true) => run.deposit::<2, true, C, F>(payload, grid),
            (KernelKind::Tsc, true) => run.deposit::<3, true, C, F>(payload, grid),
        }
    }

    /// Builds `order` and `starts` by a counting sort on the group number (groups of
    /// `b` slabs by the current NGP slab); returns `b`.
    fn build_index_lists(&mut self, shape: &GridShape, pos: [&[f32]; 3]) -> usize {
        let n = pos[0].len();
        let nx = shape.cells[0];
        let inv_h = 1.0 / shape.cell_size;
        // With every particle in the group of its current slab a group of b >= 2 slabs
        // suffices (CIC and TSC reach one slab beyond their own), and an even number of
        // groups makes even and odd alternate around the periodic ring.
        let b = if nx.is_multiple_of(8) {
            4
        } else if nx.is_multiple_of(4) {
            2
        } else {
            nx
        };
        let groups = nx / b;
        self.group_of.resize(n, 0);
        let chunks = n.div_ceil(INDEX_CHUNK);
        self.counts.clear();
        self.counts.resize(chunks * groups, 0);
        self.group_of
            .par_chunks_mut(INDEX_CHUNK)
            .zip(self.counts.par_chunks_mut(groups))
            .enumerate()
            .for_each(|(c, (gs, counts))| {
                let x = &pos[0][c * INDEX_CHUNK..];
                for (i, g) in gs.iter_mut().enumerate() {
                    // Periodic positions are in [0, L) (a rounding may give nx); isolated
                    // ones may be anywhere, but those off the grid are skipped: clamp.
                    let mut slab = (x[i] * inv_h) as usize;
                    if slab >= nx {
                        slab = if slab == nx { 0 } else { nx - 1 };
                    }
                    let gi = slab / b;
                    *g = gi as u16;
                    counts[gi] += 1;
                }
            });
        self.starts.clear();
        self.starts.resize(groups + 1, 0);
        let mut offset = 0;
        for g in 0..groups {
            self.starts[g] = offset;
            for c in 0..chunks {
                let v = self.counts[c * groups + g];
                self.counts[c * groups + g] = offset;
                offset += v;
            }
        }
        self.starts[groups] = offset;
        self.order.resize(n, 0);
        let order = GridPtr(self.order.as_mut_ptr());
        let group_of = &self.group_of;
        self.counts
            .par_chunks_mut(groups)
            .enumerate()
            .for_each(|(c, offsets)| {
                let lo = c * INDEX_CHUNK;
                let hi = (lo + INDEX_CHUNK).min(n);
                for i in lo..hi {
                    let g = group_of[i] as usize;
                    // SAFETY: the offsets of each (chunk, group) pair are disjoint ranges
                    // of `order` (prefix sums of the counts), each written by one chunk.
                    unsafe { *order.get().add(offsets[g]) = i as u32 };
                    offsets[g] += 1;
                }
            });
        b
    }
}

/// One deposit: the groups and how to find their particles.
struct DepositRun<'a> {
    shape: &'a GridShape,
    pos: [&'a [f32]; 3],
    /// Slabs per group.
    b: usize,
    /// Index lists (`None`: groups are contiguous index ranges).
    order: Option<&'a [u32]>,
    /// Group starts (into `order` or into the particle arrays).
    starts: &'a [usize],
}

impl DepositRun<'_> {
    fn deposit<const W: usize, const ISOLATED: bool, const C: usize, F>(
        &self,
        payload: F,
        grid: &mut [[f32; C]],
    ) where
        F: Fn(usize) -> [f32; C] + Sync,
    {
        let [nx, ny, nz] = self.shape.cells;
        let inv_h = 1.0 / self.shape.cell_size;
        let groups = nx / self.b;
        let pos = self.pos;
        let len = grid.len();
        assert_eq!(
            len,
            nx * ny * nz,
            "deposit: grid of {len} cells for {nx}x{ny}x{nz}"
        );
        let ptr = GridPtr(grid.as_mut_ptr());
        let shape = self.shape;
        let b = self.b;
        let distance = prefetch_ahead();
        // The group's window: its own b slabs and b/2 on either side (periodically).
        // Same-parity groups are b slabs apart, so their windows are disjoint; this
        // check is what makes the unchecked writes below sound whatever the caller's
        // `Grouping` claims (a sort state from a damaged restart file included).
        // `span`: the slab `i` and the `span` after it must lie in the window;
        // `usize::MAX` for an index from the scalar path (maybe out of range: checked
        // alone, by the exact remainder).
        let in_window = |p: usize, g: usize, i: usize, span: usize| {
            if groups > 1 {
                let mut r = i.wrapping_add(nx + b / 2 - g * b);
                if span != usize::MAX {
                    // i < nx and g * b <= nx - b, so r < 2 nx + b / 2.
                    r = if r >= nx { r - nx } else { r };
                    r = if r >= nx { r - nx } else { r };
                } else {
                    r %= nx;
                }
                let last = if span == usize::MAX { r } else { r + span };
                assert!(
                    last < 2 * b,
                    "deposit: particle {p} reaches slab {i}, outside the slabs of its \
                     group {g} ({b} slabs wide): the particle order does not match the \
                     sort state"
                );
            }
        };
        let put = |cell: usize, wt: f32, q: [f32; C]| {
            // SAFETY: `cell < len` (the callers below: by construction or asserted);
            // groups running concurrently (same parity) touch disjoint sets of
            // slabs: the window check asserts that this particle's slabs lie in its
            // group's window (module docs), so no other thread reads or writes this
            // cell during this phase.
            let v = unsafe { &mut *ptr.get().add(cell) };
            if C == 4 {
                let v4: &mut [f32; 4] = bytemuck::cast_mut(v);
                let q4: [f32; 4] = bytemuck::cast(q);
                *v4 = Lanes4::new(*v4).add_scaled(wt, q4).get();
            } else {
                for (vv, qv) in v.iter_mut().zip(q) {
                    *vv += wt * qv;
                }
            }
        };
        let add = |p: usize, g: usize| {
            if ISOLATED && !on_grid(shape, pos[0][p], pos[1][p], pos[2][p]) {
                return;
            }
            let s = [pos[0][p] * inv_h, pos[1][p] * inv_h, pos[2][p] * inv_h];
            let q = payload(p);
            let mut st = Stencil3::<W>::default();
            if stencil3::<W>(s, shape.cells, &mut st) {
                // The SSE indices are consecutive modulo nx (`first + k`, wrapped
                // once), so the slabs are `r0, r0 + 1, ...` past the window's start:
                // inside it when the last is.
                in_window(p, g, st.idx[0][0] as usize, W - 1);
                // Every index is inside its axis, so `cell < nx * ny * nz == len`
                // (asserted before the phase).
                let at = |k: usize, d: usize| st.idx[k][d] as usize;
                visit_cells::<W>([ny, nz], at, |k, d| st.wt[k][d], |c, w| put(c, w, q));
            } else {
                let (idx, wt) = scalar_axes::<W>(shape, s);
                for k in 0..W {
                    in_window(p, g, idx[0][k], usize::MAX);
                }
                visit_cells::<W>(
                    [ny, nz],
                    |k, d| idx[d][k],
                    |k, d| wt[d][k],
                    |cell, w| {
                        assert!(cell < len);
                        put(cell, w, q)
                    },
                );
            }
        };
        // A fast lane of a block (`kernel::block`): on the grid, no wrap, its first
        // slab the unwrapped `slab`; the same window check, cells and order.
        let blocks = block::enabled()
            .then(|| block::BlockGrid::new(shape, ISOLATED))
            .flatten();
        let add_fast = |p: usize, g: usize, st: &block::BlockStencil, lane: usize| {
            in_window(p, g, st.slab[lane] as usize, W - 1);
            let q = payload(p);
            let strides = [ny * nz, nz];
            #[cfg(target_arch = "x86_64")]
            if C == 1 {
                // SAFETY: a fast lane (cells inside the grid of `len` cells, asserted
                // before the phase), in its group's window (checked above), so no other
                // thread touches its cells.
                unsafe { block::deposit_fast_1::<W>(st, lane, strides, ptr.get().cast(), q[0]) };
                return;
            }
            block::visit_fast::<W>(st, lane, strides, |c, w| put(c, w, q));
        };
        for parity in 0..2 {
            (0..groups)
                .into_par_iter()
                .filter(|g| g % 2 == parity || groups == 1)
                .for_each(|g| {
                    let range = self.starts[g]..self.starts[g + 1];
                    let ahead = |p: usize| {
                        let at = [pos[0][p], pos[1][p], pos[2][p]];
                        prefetch_stencil::<W, [f32; C]>(shape, ptr.get(), len, at);
                    };
                    #[cfg(target_arch = "x86_64")]
                    if let (Some(grid), 0) = (&blocks, distance) {
                        let slow = |p| add(p, g);
                        let fast = |p, st: &block::BlockStencil, lane| add_fast(p, g, st, lane);
                        // SAFETY: `blocks` is only `Some` where the CPU has AVX2.
                        unsafe {
                            match self.order {
                                Some(order) => block::deposit_blocks::<W>(
                                    grid,
                                    pos,
                                    range,
                                    |k| order[k] as usize,
                                    slow,
                                    fast,
                                ),
                                None => {
                                    block::deposit_blocks::<W>(grid, pos, range, |k| k, slow, fast)
                                }
                            }
                        }
                        return;
                    }
                    #[cfg(not(target_arch = "x86_64"))]
                    let _ = (&blocks, &add_fast);
                    match self.order {
                        Some(order) => {
                            let list = &order[range];
                            for (k, &p) in list.iter().enumerate() {
                                if distance > 0
                                    && let Some(&q) = list.get(k + distance)
                                {
                                    ahead(q as usize);
                                }
                                add(p as usize, g);
                            }
                        }
                        None => {
                            let end = range.end;
                            for p in range {
                                if distance > 0 && p + distance < end {
                                    ahead(p + distance);
                                }
                                add(p, g);
                            }
                        }
                    }
                });
            if groups == 1 {
                break;
            }
        }
    }
}

/// Interpolates a 4-component grid field to the position `(x, y, z)` with the kernel
/// of width `W`.
#[inline(always)]
pub(crate) fn interpolate_w<const W: usize>(
    shape: &GridShape,
    field: &[[f32; 4]],
    x: f32,
    y: f32,
    z: f32,
) -> [f32; 4] {
    let [nx, ny, nz] = shape.cells;
    let inv_h = 1.0 / shape.cell_size;
    let s = [x * inv_h, y * inv_h, z * inv_h];
    let mut acc = Lanes4::new([0.0; 4]);
    let mut st = Stencil3::<W>::default();
    if stencil3::<W>(s, shape.cells, &mut st) && field.len() == nx * ny * nz {
        let at = |k: usize, d: usize| st.idx[k][d] as usize;
        visit_cells::<W>(
            [ny, nz],
            at,
            |k, d| st.wt[k][d],
            |cell, w| {
                // SAFETY: every index is inside its axis (stencil3's run-time check),
                // so cell <= nx * ny * nz - 1 < field.len().
                acc = acc.add_scaled(w, unsafe { *field.get_unchecked(cell) });
            },
        );
    } else {
        let (idx, wt) = scalar_axes::<W>(shape, s);
        visit_cells::<W>(
            [ny, nz],
            |k, d| idx[d][k],
            |k, d| wt[d][k],
            |cell, w| {
                acc = acc.add_scaled(w, field[cell]);
            },
        );
    }
    acc.get()
}

/// Calls `visit(i, field_at_particle_i)` for the particles of `pos`, with the field
/// interpolated by `kind` (zero for particles off the grid when `isolated`). The kernel
/// is chosen once per call, not per particle.
pub fn for_each_interpolated(
    shape: &GridShape,
    kind: KernelKind,
    isolated: bool,
    field: &[[f32; 4]],
    pos: [&[f32]; 3],
    mut visit: impl FnMut(usize, [f32; 4]),
) {
    fn run<const W: usize>(
        shape: &GridShape,
        isolated: bool,
        field: &[[f32; 4]],
        pos: [&[f32]; 3],
        visit: &mut impl FnMut(usize, [f32; 4]),
    ) {
        for i in 0..pos[0].len() {
            let (x, y, z) = (pos[0][i], pos[1][i], pos[2][i]);
            let f = if isolated && !on_grid(shape, x, y, z) {
                [0.0; 4]
            } else {
                interpolate_w::<W>(shape, field, x, y, z)
            };
            visit(i, f);
        }
    }
    match kind {
        KernelKind::Ngp => run::<1>(shape, isolated, field, pos, &mut visit),
        KernelKind::Cic => run::<2>(shape, isolated, field, pos, &mut visit),
        KernelKind::Tsc => run::<3>(shape, isolated, field, pos, &mut visit),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_exact_is_floor_bit_for_bit() {
        // Every stencil coordinate a run can produce lies in [-1, 2^13] cells; the sweep
        // covers it at every representable step near the integers and the signed zeros.
        let mut values = vec![-0.0f32, 0.0, -0.5, 0.5, -1.0, 1.0, 1e-30, -1e-30];
        for i in -4..=8200i32 {
            let f = i as f32;
            values.extend([f, f.next_up(), f.next_down(), f + 0.5, f + 0.25, f - 0.75]);
        }
        values.extend([8388607.5f32, 8388608.0, -8388607.5, 1.0e9, -1.0e9]);
        for v in values {
            assert_eq!(floor_exact(v).to_bits(), v.floor().to_bits(), "{v:e}");
        }
    }

    #[test]
    fn weights_sum_to_one() {
        for kind in [KernelKind::Ngp, KernelKind::Cic, KernelKind::Tsc] {
            for s in [0.0f32, 0.25, 0.5, 0.75, 0.999, 3.3, 7.9] {
                let (_, w) = stencil_of(kind, s);
                let sum: f32 = w.iter().sum();
                assert!((sum - 1.0).abs() < 1e-6, "{kind:?} at {s}: {sum}");
            }
        }
    }

    #[test]
    fn cic_and_tsc_weights_centre_on_the_particle() {
        // The first moment of the assigned weights is the particle position.
        for kind in [KernelKind::Cic, KernelKind::Tsc] {
            for s in [2.1f32, 2.5, 2.9, 3.49] {
                let (f, w) = stencil_of(kind, s);
                let m: f32 = w
                    .iter()
                    .take(width(kind))
                    .enumerate()
                    .map(|(a, wa)| wa * ((f + a as isize) as f32 + 0.5))
                    .sum();
                assert!((m - s).abs() < 1e-5, "{kind:?} {s}: {m}");
            }
        }
    }

    #[test]
    fn parallel_deposit_matches_a_serial_sum() {
        let shape = GridShape {
            cells: [16, 8, 12],
            cell_size: 0.25,
        };
        let l = shape.box_lengths();
        let n = 5000;
        // A deterministic scatter over the whole box, including the periodic edges,
        // then ordered by x-slab as the cell sort would leave it.
        let coord = |i: usize, d: usize| ((i * (7 + 13 * d) + d * 3) % 997) as f32 / 997.0 * l[d];
        let mut pts: Vec<[f32; 3]> = (0..n)
            .map(|i| [coord(i, 0), coord(i, 1), coord(i, 2)])
            .collect();
        pts.sort_by_key(|p| (p[0] / shape.cell_size) as usize);
        let x: Vec<f32> = pts.iter().map(|p| p[0]).collect();
        let y: Vec<f32> = pts.iter().map(|p| p[1]).collect();
        let z: Vec<f32> = pts.iter().map(|p| p[2]).collect();
        let slab_starts: Vec<usize> = (0..=16)
            .map(|s| {
                x.iter()
                    .take_while(|&&v| ((v / shape.cell_size) as usize) < s)
                    .count()
            })
            .collect();
        for kind in [KernelKind::Ngp, KernelKind::Cic, KernelKind::Tsc] {
            let mut serial = vec![0.0f64; shape.len()];
            let w = width(kind);
            for i in 0..n {
                let st: Vec<(isize, [f32; 3])> = [x[i], y[i], z[i]]
                    .iter()
                    .map(|&v| stencil_of(kind, v / shape.cell_size))
                    .collect();
                for a in 0..w {
                    for b in 0..w {
                        for c in 0..w {
                            let ci = wrap(st[0].0 + a as isize, 16);
                            let cj = wrap(st[1].0 + b as isize, 8);
                            let ck = wrap(st[2].0 + c as isize, 12);
                            serial[shape.index(ci, cj, ck)] +=
                                (st[0].1[a] * st[1].1[b] * st[2].1[c]) as f64;
                        }
                    }
                }
            }
            for grouping in [
                Grouping::Unsorted,
                Grouping::Sorted {
                    slab_starts: &slab_starts,
                    drift_slabs: 0,
                },
            ] {
                let mut grid = vec![[0.0f32; 1]; shape.len()];
                Depositor::<1>::default().deposit(
                    &shape,
                    kind,
                    [&x, &y, &z],
                    grouping,
                    false,
                    |_| [1.0],
                    &mut grid,
                );
                let worst = grid
                    .iter()
                    .zip(&serial)
                    .map(|(g, s)| (g[0] as f64 - s).abs())
                    .fold(0.0, f64::max);
                // f32 accumulation of at most ~100 weights per cell: 1e-4 absolute.
                assert!(worst < 1e-4, "{kind:?} {grouping:?}: {worst}");
            }
        }
    }
}

#[cfg(test)]
mod block_tests;
#[cfg(test)]
mod stencil3_tests;
