//! The SSE stencils against the scalar ones (kernel.rs's `axis`), bit for bit.

use super::*;

/// The SSE stencils equal the scalar ones bit for bit wherever they decide, and
/// decide for every coordinate a run produces (inside `[0, n)`); out of range they
/// hand over to the scalar path.
fn check<const W: usize>(cells: [usize; 3]) {
    let mut values = vec![-0.0f32, 0.0, 1e-30, -1e-30, f32::NAN, 1e12, -1e12];
    for i in -4..=(cells[0] as i32 + 4) {
        let f = i as f32;
        for v in [f, f.next_up(), f.next_down(), f + 0.5, f + 0.25, f - 0.75] {
            values.push(v);
            values.push((v + 0.5).next_down());
            values.push((v - 0.5).next_up());
        }
    }
    let (mut decided, mut in_range) = (0, 0);
    for (k, &v) in values.iter().enumerate() {
        // Vary the axis the value is on; the other two are ordinary.
        let d = k % 3;
        let mut s = [1.3f32, 2.7, 0.6];
        s[d] = v;
        let scalar: Vec<([usize; W], [f32; W])> =
            (0..3).map(|a| axis::<W>(s[a], cells[a])).collect();
        let inside = |a: usize| scalar[a].0.iter().all(|&i| i < cells[a]);
        let mut st = Stencil3::<W>::default();
        if stencil3::<W>(s, cells, &mut st) {
            decided += 1;
            for a in 0..3 {
                let idx: [usize; W] = std::array::from_fn(|k| st.idx[k][a] as usize);
                let wt: [u32; W] = std::array::from_fn(|k| st.wt[k][a].to_bits());
                assert_eq!(idx, scalar[a].0, "W={W} s={s:?} axis {a}");
                assert_eq!(wt, scalar[a].1.map(f32::to_bits), "W={W} s={s:?}");
            }
        } else {
            // Only a stencil the scalar path leaves out of range (or NaN) is
            // handed over.
            let ok = (0..3).all(inside) && s.iter().all(|v| v.is_finite());
            assert!(!ok, "W={W} s={s:?} refused but in range");
        }
        if (0..3).all(inside) && s.iter().all(|v| v.is_finite()) {
            in_range += 1;
        }
    }
    // Every in-range stencil is decided by the SSE form (on x86-64), and the sweep
    // holds hundreds of them near every cell edge.
    if cfg!(target_arch = "x86_64") {
        assert_eq!(decided, in_range, "W={W}");
    }
    assert!(in_range > 100, "W={W}: {in_range} in range");
}

#[test]
fn sse_stencils_are_the_scalar_stencils_bit_for_bit() {
    for cells in [[16, 8, 12], [128, 128, 128], [32, 4, 4]] {
        check::<1>(cells);
        check::<2>(cells);
        check::<3>(cells);
    }
}
