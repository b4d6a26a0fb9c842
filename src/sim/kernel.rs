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

use super::config::KernelKind;
use super::grid::{GridShape, wrap};

pub(crate) mod block;
mod deposit;
pub use block::{block_kernels_available, set_block_kernels};
pub use deposit::{DepositArgs, Depositor, Grouping, sorted_group_slabs};
mod lanes;
pub use lanes::prefetch_ahead;
pub(crate) use lanes::prefetch_stencil;
use lanes::{Lanes4, Stencil3, floor_exact, stencil3};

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
/// deposited and feel no grid force (they move ballistically). The comparisons are
/// joined with `&`, not `&&`: the same answer without branches, so scans over many
/// particles stay straight runs of comparisons.
#[inline(always)]
pub fn on_grid(shape: &GridShape, x: f32, y: f32, z: f32) -> bool {
    let inv_h = 1.0 / shape.cell_size;
    let [nx, ny, nz] = shape.cells;
    let inside = |v: f32, n: usize| {
        let s = v * inv_h;
        (s >= 2.0) & (s < (n - 2) as f32)
    };
    inside(x, nx) & inside(y, ny) & inside(z, nz)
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

    /// The assignment function of `kind` for a particle at `s` (cell units) and a cell
    /// centred at `centre`: NGP the cell that holds the particle, CIC the tent
    /// 1 - |d|, TSC 3/4 - d^2 within half a cell and (3/2 - |d|)^2 / 2 out to 3/2.
    fn assignment_weight(kind: KernelKind, s: f64, centre: f64) -> f64 {
        let d = (s - centre).abs();
        match kind {
            KernelKind::Ngp => f64::from(s.floor() + 0.5 == centre),
            KernelKind::Cic => (1.0 - d).max(0.0),
            KernelKind::Tsc if d < 0.5 => 0.75 - d * d,
            KernelKind::Tsc if d < 1.5 => 0.5 * (1.5 - d) * (1.5 - d),
            KernelKind::Tsc => 0.0,
        }
    }

    #[test]
    fn stencil_weights_are_the_assignment_functions_with_their_moments() {
        // Against the definitions: each weight is the kernel at its cell centre, the
        // weights sum to 1, their first moment is the particle and their second moment
        // about it is the kernel's: NGP (s - centre)^2, CIC d (1 - d) for the fraction
        // d = s - 1/2 - floor(s - 1/2), TSC 1/4 for every position. f32 weights of
        // values O(1): 1e-6 is a few ulps.
        for kind in [KernelKind::Ngp, KernelKind::Cic, KernelKind::Tsc] {
            for k in 0..200 {
                let s = 3.0 + k as f32 * 0.005 + 0.0013;
                let (first, w) = stencil_of(kind, s);
                let sd = f64::from(s);
                let (mut sum, mut m1, mut m2) = (0.0f64, 0.0f64, 0.0f64);
                for a in 0..width(kind) {
                    let centre = (first + a as isize) as f64 + 0.5;
                    let wa = f64::from(w[a]);
                    let want = assignment_weight(kind, sd, centre);
                    assert!(
                        (wa - want).abs() < 1e-6,
                        "{kind:?} s={s} cell {a}: {wa} vs {want}"
                    );
                    sum += wa;
                    m1 += wa * centre;
                    m2 += wa * (centre - sd) * (centre - sd);
                }
                let second = match kind {
                    KernelKind::Ngp => (sd.floor() + 0.5 - sd).powi(2),
                    KernelKind::Cic => {
                        let d = sd - 0.5 - (sd - 0.5).floor();
                        d * (1.0 - d)
                    }
                    KernelKind::Tsc => 0.25,
                };
                assert!((sum - 1.0).abs() < 1e-6, "{kind:?} s={s}: sum {sum}");
                if kind != KernelKind::Ngp {
                    assert!((m1 - sd).abs() < 1e-5, "{kind:?} s={s}: first moment {m1}");
                }
                assert!(
                    (m2 - second).abs() < 1e-5,
                    "{kind:?} s={s}: second moment {m2} vs {second}"
                );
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
            // The reference weights come from the assignment functions' definitions
            // (Hockney & Eastwood), not from `stencil_of`: every cell within two cells of
            // the particle, weighted by the kernel at its centre's distance.
            let mut serial = vec![0.0f64; shape.len()];
            for i in 0..n {
                let s = [x[i], y[i], z[i]].map(|v| f64::from(v / shape.cell_size));
                for a in -2..=2isize {
                    for b in -2..=2isize {
                        for c in -2..=2isize {
                            let cell = [a, b, c];
                            let wt: f64 = (0..3)
                                .map(|d| {
                                    let centre = (s[d].floor() as isize + cell[d]) as f64 + 0.5;
                                    assignment_weight(kind, s[d], centre)
                                })
                                .product();
                            if wt == 0.0 {
                                continue;
                            }
                            let ci = wrap(s[0].floor() as isize + a, 16);
                            let cj = wrap(s[1].floor() as isize + b, 8);
                            let ck = wrap(s[2].floor() as isize + c, 12);
                            serial[shape.index(ci, cj, ck)] += wt;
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
                    &[],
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
