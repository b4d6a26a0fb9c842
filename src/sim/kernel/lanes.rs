//! The kernels' machine-level helpers: an exact `floor` without a libm call, four-lane
//! SSE accumulation with the scalar code's rounding, and cache prefetch hints. None of
//! them changes a result bit; they only change the time (`docs/performance.md`).

use crate::sim::grid::GridShape;

/// `t.floor()`, bit for bit, without a call: x86-64 without SSE4.1 (the baseline this
/// binary is built for) has no rounding instruction, and `floorf` from libm was 6 % of a
/// CIC step. The truncation `t as i32` is exact for |t| < 2^31 (every in-range stencil
/// coordinate); one below it when truncation rounded up (negative non-integers). An
/// integral `t` (the only case where `-0.0` and `0.0` could differ) is returned as is.
/// Out of range (|t| >= 2^31, NaN) the result differs from `floor` but the index built
/// from it is out of range or the weight is NaN either way: the deposit asserts and the
/// interpolation's bounds check panics, exactly as before.
#[inline(always)]
pub(super) fn floor_exact(t: f32) -> f32 {
    let i = t as i32 as f32;
    if i == t {
        t
    } else if i > t {
        i - 1.0
    } else {
        i
    }
}

/// Four f32 lanes: `acc + w * v` per lane, rounded as the scalar `acc += w * v` (a
/// multiply, then an add; never fused), so the SSE form gives the same bits as the
/// scalar one. Interpolation and the four-component deposit spend most of their time
/// here; LLVM did not vectorise the scalar form.
#[derive(Clone, Copy)]
pub(super) struct Lanes4(
    #[cfg(target_arch = "x86_64")] std::arch::x86_64::__m128,
    #[cfg(not(target_arch = "x86_64"))] [f32; 4],
);

impl Lanes4 {
    #[inline(always)]
    pub(super) fn new(v: [f32; 4]) -> Self {
        #[cfg(target_arch = "x86_64")]
        return Self(bytemuck::cast(v));
        #[cfg(not(target_arch = "x86_64"))]
        return Self(v);
    }

    #[inline(always)]
    pub(super) fn get(self) -> [f32; 4] {
        #[cfg(target_arch = "x86_64")]
        return bytemuck::cast(self.0);
        #[cfg(not(target_arch = "x86_64"))]
        return self.0;
    }

    /// `self + w * v` lane by lane (two roundings).
    #[inline(always)]
    pub(super) fn add_scaled(self, w: f32, v: [f32; 4]) -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_add_ps, _mm_mul_ps, _mm_set1_ps};
            // SAFETY: SSE is part of the x86-64 baseline (every x86-64 CPU has it); these
            // intrinsics touch registers only, no memory.
            unsafe {
                Self(_mm_add_ps(
                    self.0,
                    _mm_mul_ps(_mm_set1_ps(w), Self::new(v).0),
                ))
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let mut o = self.0;
            for (o, v) in o.iter_mut().zip(v) {
                *o += w * v;
            }
            Self(o)
        }
    }
}

/// Distance, in particles, at which the interpolation and the deposit prefetch the grid
/// cells of a coming particle; 0 (the default): no prefetch. Particles are sorted by grid
/// row, not by cell, so within a row the cells are visited in random z order, which the
/// hardware prefetcher cannot follow; software prefetch was meant to hide those misses,
/// but measured side by side on the loaded 2-core machine it made the deposit slower
/// (`docs/performance.md`), so it is off unless the environment variable
/// `VPLANET_PREFETCH_AHEAD` sets a distance (read once; for measurements on other
/// machines: prefetching changes no result, only the time).
pub fn prefetch_ahead() -> usize {
    static AHEAD: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *AHEAD.get_or_init(|| {
        std::env::var("VPLANET_PREFETCH_AHEAD")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(0)
    })
}

/// Hints the CPU to bring element `index` of the `len` elements at `base` into the
/// cache (clamped to the last one; a no-op when `len` is 0 and off x86-64). Changes no
/// value: results are bit for bit the same with or without it. A raw base, not a slice,
/// because the deposit's grid is being written by other threads (no shared reference to
/// it may exist); the address is only computed (`wrapping_add`), never dereferenced.
#[inline(always)]
fn prefetch<T>(base: *const T, len: usize, index: usize) {
    #[cfg(target_arch = "x86_64")]
    if len > 0 {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = base.wrapping_add(index.min(len - 1)) as *const i8;
        // SAFETY: a prefetch is a hint: it reads nothing into the program and never
        // faults, whatever the address. SSE is in the x86-64 baseline.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (base, len, index);
}

/// Prefetches the cells that the kernel of width `W` at `[x, y, z]` touches in the grid
/// of `len` cells at `base`: the first and the last cell of each of its `W x W`
/// grid-row segments. Approximate at the periodic edges (no wrap: a wrong guess only
/// costs a useless prefetch).
#[inline(always)]
pub(crate) fn prefetch_stencil<const W: usize, T>(
    shape: &GridShape,
    base: *const T,
    len: usize,
    [x, y, z]: [f32; 3],
) {
    let [_, ny, nz] = shape.cells;
    let inv_h = 1.0 / shape.cell_size;
    let back = (W as f32 - 1.0) * 0.5;
    // Saturating casts: NaN and negative give 0, huge gives usize::MAX (clamped by
    // `prefetch`).
    let first = |v: f32| (v * inv_h - back) as usize;
    let (ix, iy, iz) = (first(x), first(y), first(z));
    for a in 0..W {
        for b in 0..W {
            let row = (ix.saturating_add(a).saturating_mul(ny))
                .saturating_add(iy.saturating_add(b))
                .saturating_mul(nz);
            prefetch(base, len, row.saturating_add(iz));
            if W > 1 {
                prefetch(base, len, row.saturating_add(iz + W - 1));
            }
        }
    }
}
