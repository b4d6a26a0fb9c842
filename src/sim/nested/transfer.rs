//! Moving fields between levels: block averages of a finer level's density and
//! momentum onto a coarser one (restriction), trilinear interpolation of a coarser
//! level's potential onto a finer one (prolongation).

use rayon::prelude::*;

use super::Level;
use crate::sim::grid::GridShape;

/// Adds to `coarse.all` the block averages of the finer level's density `source`
/// (shape `source_shape`), at `coarse.offset`.
pub(super) fn restrict(source_shape: &GridShape, source: &[f32], coarse: &mut Level) {
    let (block, offset, shape) = (coarse.block, coarse.offset, coarse.shape);
    let dest: &mut [[f32; 1]] = bytemuck::cast_slice_mut(&mut coarse.all);
    restrict_into(source_shape, |c| [source[c]], block, offset, &shape, dest);
}

/// Adds to `coarse.momentum_all` the block averages of the finer level's momentum
/// density (`momentum` of each of its cells, shape `source_shape`), at `coarse.offset`.
pub(super) fn restrict_momentum(
    source_shape: &GridShape,
    momentum: impl Fn(usize) -> [f32; 3] + Sync,
    coarse: &mut Level,
) {
    let (block, offset, shape) = (coarse.block, coarse.offset, coarse.shape);
    restrict_into(
        source_shape,
        momentum,
        block,
        offset,
        &shape,
        &mut coarse.momentum_all,
    );
}

/// Adds to `dest` (a level of shape `shape`) the block averages of `C` values per cell
/// of the finer grid `source_shape` (`value` of each of its cells), each block of
/// `block` cells per axis landing on the coarse cell at `offset` plus its block index.
/// Each row of a block is summed first, then the rows in order.
fn restrict_into<const C: usize>(
    source_shape: &GridShape,
    value: impl Fn(usize) -> [f32; C] + Sync,
    block: usize,
    offset: [usize; 3],
    shape: &GridShape,
    dest: &mut [[f32; C]],
) {
    let b = block;
    let inv = 1.0 / (b * b * b) as f32;
    let [sx, sy, sz] = source_shape.cells;
    let [_, ny, nz] = shape.cells;
    let o = offset;
    dest.par_chunks_mut(ny * nz)
        .enumerate()
        .filter(|(i, _)| *i >= o[0] && *i < o[0] + sx / b)
        .for_each(|(i, plane)| {
            let fi = (i - o[0]) * b;
            for j in 0..sy / b {
                for k in 0..sz / b {
                    let mut sum = [0.0f32; C];
                    for a in 0..b {
                        for c in 0..b {
                            let row = ((fi + a) * sy + j * b + c) * sz + k * b;
                            let mut row_sum = [0.0f32; C];
                            for cell in row..row + b {
                                let v = value(cell);
                                for d in 0..C {
                                    row_sum[d] += v[d];
                                }
                            }
                            for d in 0..C {
                                sum[d] += row_sum[d];
                            }
                        }
                    }
                    let q = &mut plane[(o[1] + j) * nz + o[2] + k];
                    for d in 0..C {
                        q[d] += sum[d] * inv;
                    }
                }
            }
        });
}

/// Adds to `out` (cells of `target`, whose corner is at `origin`) the trilinear
/// interpolation of `potential` (on `coarse`) at the target's cell centres: per target
/// x-plane, the two coarse planes are blended first, then each target cell reads four
/// values of that plane.
pub(super) fn prolong(
    coarse: &Level,
    potential: &[f32],
    target: &GridShape,
    origin: [f32; 3],
    out: &mut [f32],
) {
    let [_, ty, tz] = target.cells;
    let [_, cy, cz] = coarse.shape.cells;
    let inv = 1.0 / coarse.shape.cell_size;
    let h = target.cell_size;
    let axis = |n: usize, d: usize| -> Vec<(usize, f32)> {
        (0..n)
            .map(|i| {
                let x = origin[d] + (i as f32 + 0.5) * h;
                let t = (x - coarse.origin[d]) * inv - 0.5;
                let f = t.floor();
                (f as usize, t - f)
            })
            .collect()
    };
    let (ax, ay, az) = (axis(target.cells[0], 0), axis(ty, 1), axis(tz, 2));
    let coarse_slab = cy * cz;
    out.par_chunks_mut(ty * tz)
        .zip(ax.par_iter())
        .for_each_init(
            || vec![0.0f32; coarse_slab],
            |plane, (row, &(ci, fx))| {
                let (p0, p1) = (
                    &potential[ci * coarse_slab..(ci + 1) * coarse_slab],
                    &potential[(ci + 1) * coarse_slab..(ci + 2) * coarse_slab],
                );
                for ((q, a), b) in plane.iter_mut().zip(p0).zip(p1) {
                    *q = a + (b - a) * fx;
                }
                for (j, &(cj, fy)) in ay.iter().enumerate() {
                    let (r0, r1) = (&plane[cj * cz..], &plane[(cj + 1) * cz..]);
                    for (k, &(ck, fz)) in az.iter().enumerate() {
                        let z0 = r0[ck] + (r0[ck + 1] - r0[ck]) * fz;
                        let z1 = r1[ck] + (r1[ck + 1] - r1[ck]) * fz;
                        row[j * tz + k] += z0 + (z1 - z0) * fy;
                    }
                }
            },
        );
}
