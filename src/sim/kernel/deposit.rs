//! The deterministic parallel deposit (module docs of `kernel`): groups of x-slabs in
//! two parities, the group index lists when the particles are not sorted, and the
//! per-particle and block paths of one particle's contribution.

// Index loops over several parallel arrays (structure of arrays) read better than zips.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use super::lanes::{Lanes4, Stencil3, stencil3};
use super::{block, on_grid, prefetch_ahead, prefetch_stencil, scalar_axes, visit_cells};
use crate::sim::config::KernelKind;
use crate::sim::grid::GridShape;

/// Particles per chunk when the group index lists are built.
const INDEX_CHUNK: usize = 1 << 16;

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

/// What a deposit deposits, besides the payload and the grid (see
/// [`Depositor::deposit`]).
#[derive(Clone, Copy)]
pub struct DepositArgs<'a> {
    /// The grid.
    pub shape: &'a GridShape,
    /// The assignment kernel.
    pub kind: KernelKind,
    /// Particle positions, in `[0, L)`.
    pub pos: [&'a [f32]; 3],
    /// The particle order.
    pub grouping: Grouping<'a>,
    /// Skip the particles off the grid.
    pub isolated: bool,
    /// Per-particle arrays the payload reads (prefetch hints).
    pub streams: &'a [&'a [f32]],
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
    /// With `isolated`, particles off the grid ([`on_grid`]) are skipped. `streams`: the
    /// per-particle arrays `payload(p)` reads at `p` (prefetched with the positions by
    /// the block path; a hint, no result depends on it).
    #[allow(clippy::too_many_arguments)]
    pub fn deposit<F>(
        &mut self,
        shape: &GridShape,
        kind: KernelKind,
        pos: [&[f32]; 3],
        grouping: Grouping<'_>,
        isolated: bool,
        streams: &[&[f32]],
        payload: F,
        grid: &mut [[f32; C]],
    ) where
        F: Fn(usize) -> [f32; C] + Sync,
    {
        let input = DepositArgs {
            shape,
            kind,
            pos,
            grouping,
            isolated,
            streams,
        };
        self.deposit_rows(input, payload, None, grid);
    }

    /// [`Depositor::deposit`], where the caller knows that `grid` is zero outside the
    /// rows `nonzero_rows[x * ny + y]` (`None`: anything may be anywhere): only those
    /// rows are zeroed before the deposit. A wrong mask gives wrong sums, never unsound
    /// code; a mask of the wrong length is ignored (the whole grid is zeroed).
    pub fn deposit_rows<F>(
        &mut self,
        args: DepositArgs<'_>,
        payload: F,
        nonzero_rows: Option<&[bool]>,
        grid: &mut [[f32; C]],
    ) where
        F: Fn(usize) -> [f32; C] + Sync,
    {
        let DepositArgs {
            shape,
            kind,
            pos,
            grouping,
            isolated,
            streams,
        } = args;
        let [_, ny, nz] = shape.cells;
        match nonzero_rows {
            Some(rows) if rows.len() * nz == grid.len() && ny > 0 => grid
                .par_chunks_mut(shape.slab_len())
                .zip(rows.par_chunks(ny))
                .for_each(|(slab, rows)| {
                    for (row, _) in slab.chunks_mut(nz).zip(rows).filter(|(_, r)| **r) {
                        row.fill([0.0; C]);
                    }
                }),
            _ => grid
                .par_chunks_mut(shape.slab_len())
                .for_each(|s| s.fill([0.0; C])),
        }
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
            streams,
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
    /// Arrays the payload reads (prefetch hints).
    streams: &'a [&'a [f32]],
}

impl DepositRun<'_> {
    /// Deposits `payload(p)` of every particle with the kernel of width `W`, group by
    /// group, same-parity groups in parallel.
    ///
    /// One function on purpose: the soundness of the unchecked writes in `put` rests on
    /// the window check in `in_window`, the parity schedule of the loop at the end and
    /// the block path's own window (`block::Window`), all over the same `ptr`; keeping
    /// them in one body keeps that argument in one place.
    #[expect(clippy::too_many_lines, reason = "one safety argument; see the doc")]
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
        // A fast lane of a block (`kernel::block`): on the grid, no wrap, its slabs
        // inside its group's window (`block::deposit_blocks` checks that, with the
        // `block::Window` below, for all eight lanes at once; the others take `add`,
        // which checks again and panics); the same cells and order.
        let blocks = block::enabled()
            .then(|| block::BlockGrid::new(shape, ISOLATED))
            .flatten();
        let add_fast = |p: usize, st: &block::BlockStencil, lane: usize| {
            let q = payload(p);
            let strides = [ny * nz, nz];
            #[cfg(target_arch = "x86_64")]
            if C == 1 {
                // SAFETY: a fast lane (cells inside the grid of `len` cells, asserted
                // before the phase), in its group's window (checked by
                // `deposit_blocks`), so no other thread touches its cells.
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
                        let fast = |p, st: &block::BlockStencil, lane| add_fast(p, st, lane);
                        // `in_window` as eight lanes; with one group there is no window.
                        let window = (groups > 1).then(|| block::Window {
                            offset: (nx + b / 2 - g * b) as i32,
                            nx: nx as i32,
                            last: (2 * b - W + 1) as i32,
                        });
                        let input = block::DepositInput {
                            grid,
                            pos,
                            streams: self.streams,
                            window,
                        };
                        // SAFETY: `blocks` is only `Some` where the CPU has AVX2.
                        unsafe {
                            match self.order {
                                Some(order) => block::deposit_blocks::<W>(
                                    &input,
                                    range,
                                    |k| order[k] as usize,
                                    slow,
                                    fast,
                                ),
                                None => {
                                    block::deposit_blocks::<W>(&input, range, |k| k, slow, fast)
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
