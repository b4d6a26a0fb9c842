//! The block stencils against the per-particle ones, and the eight-lane wrap against
//! `initial::wrap_position`, bit for bit.

use super::block::{self, BlockGrid, BlockStencil, LANES};
use super::*;
use crate::sim::initial::wrap_position;

/// Coordinates (in cells) around every cell edge of an axis of `n` cells, the signed
/// zeros and the damaged values.
fn coordinates(n: usize) -> Vec<f32> {
    let mut v = vec![
        -0.0f32,
        0.0,
        1e-30,
        -1e-30,
        f32::NAN,
        f32::INFINITY,
        1e12,
        -1e12,
    ];
    for i in -3..=(n as i32 + 3) {
        let f = i as f32;
        v.extend([f, f.next_up(), f.next_down(), f + 0.5, f + 0.25, f - 0.75]);
        v.extend([(f + 0.5).next_down(), (f - 0.5).next_up()]);
    }
    v
}

/// For every lane: the block decides "fast" exactly where the scalar stencil stays
/// inside the grid without a wrap (and, isolated, the particle is on the grid), and
/// there its cells and weights, in visiting order, are the scalar ones bit for bit.
fn check<const W: usize>(isolated: bool) {
    let shape = GridShape {
        cells: [16, 8, 12],
        cell_size: 0.5,
    };
    let grid = BlockGrid::new(&shape, isolated).unwrap();
    let vals: Vec<Vec<f32>> = shape.cells.iter().map(|&n| coordinates(n)).collect();
    // Every lane takes each coordinate from its axis's list, by a fixed pseudo-random
    // index (an LCG), so edges meet ordinary values on the other axes.
    let mut seed = 12345u64;
    let mut pick = |n: usize| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 33) as usize % n
    };
    let (mut fast, mut slow) = (0, 0);
    for _ in 0..2000 {
        // Positions (not cells): the block and the scalar path both scale by 1 / h.
        let mut pos = [[0.0f32; LANES]; 3];
        for lane in 0..LANES {
            for d in 0..3 {
                let v = &vals[d];
                pos[d][lane] = v[pick(v.len())] * shape.cell_size;
            }
        }
        let mut st = BlockStencil::default();
        unsafe { block::stencils::<W>(&grid, [&pos[0], &pos[1], &pos[2]], &mut st) };
        for lane in 0..LANES {
            let p = [pos[0][lane], pos[1][lane], pos[2][lane]];
            let s = [
                p[0] * (1.0 / shape.cell_size),
                p[1] * (1.0 / shape.cell_size),
                p[2] * (1.0 / shape.cell_size),
            ];
            let unwrapped = (0..3).all(|d| {
                let (first, _) = stencil::<W>(s[d]);
                s[d].is_finite()
                    && s[d].abs() < 2e9
                    && first >= 0
                    && first + W as isize <= shape.cells[d] as isize
            });
            let want_fast = unwrapped && (!isolated || on_grid(&shape, p[0], p[1], p[2]));
            let is_fast = st.fast & (1 << lane) != 0;
            assert_eq!(is_fast, want_fast, "W={W} isolated={isolated} s={s:?}");
            if !is_fast {
                slow += 1;
                continue;
            }
            fast += 1;
            let (idx, wt) = scalar_axes::<W>(&shape, s);
            let mut want = Vec::new();
            let [_, ny, nz] = shape.cells;
            visit_cells::<W>(
                [ny, nz],
                |k, d| idx[d][k],
                |k, d| wt[d][k],
                |c, w| want.push((c, w.to_bits())),
            );
            let mut got = Vec::new();
            block::visit_fast::<W>(&st, lane, grid.strides(), |c, w| got.push((c, w.to_bits())));
            assert_eq!(got, want, "W={W} s={s:?}");
        }
    }
    assert!(
        fast > 500 && slow > 1000,
        "W={W}: {fast} fast, {slow} slow lanes"
    );
}

#[test]
fn block_stencils_are_the_scalar_stencils() {
    if !block::block_kernels_available() {
        panic!("this CPU has no AVX2: the block kernels cannot be tested here");
    }
    for isolated in [false, true] {
        check::<1>(isolated);
        check::<2>(isolated);
        check::<3>(isolated);
    }
}

#[test]
fn eight_lane_wrap_is_wrap_position() {
    if !block::block_kernels_available() {
        panic!("this CPU has no AVX2: the block kernels cannot be tested here");
    }
    let len = 3.2f32;
    let mut v = vec![
        -0.0f32,
        0.0,
        f32::NAN,
        f32::INFINITY,
        -f32::INFINITY,
        1e-30,
        -1e-30,
    ];
    for base in [-2.0 * len, -len, 0.0, len, 2.0 * len, 3.0 * len] {
        for x in [
            base,
            base.next_up(),
            base.next_down(),
            base + 1e-7,
            base - 1e-7,
        ] {
            v.push(x);
        }
    }
    for i in -100..200 {
        v.push(i as f32 * 0.0371);
    }
    while v.len() % LANES != 0 {
        v.push(1.0);
    }
    for chunk in v.chunks(LANES) {
        let mut x: [f32; LANES] = chunk.try_into().unwrap();
        let (mut y, mut z) = ([0.0f32; LANES], [0.0f32; LANES]);
        let (mut vx, mut vy, mut vz) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
        // No field, no velocity: the drift adds 0 * 0 and the wrap alone acts.
        let k = block::KickDrift {
            kick: 0.0,
            drift: 0.0,
            lengths: [len; 3],
            isolated: false,
        };
        let f = [[0.0f32; 4]; LANES];
        let mut max = block::Maxima::default();
        let before = x;
        unsafe {
            block::kick_drift_block(
                &k,
                [&mut x, &mut y, &mut z],
                [&mut vx, &mut vy, &mut vz],
                &f,
                &mut max,
            )
        };
        for lane in 0..LANES {
            let want = wrap_position(before[lane] + 0.0 * 0.0, len);
            assert_eq!(x[lane].to_bits(), want.to_bits(), "{:e}", before[lane]);
        }
    }
}
