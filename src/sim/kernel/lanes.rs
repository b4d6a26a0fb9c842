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
pub(super) fn prefetch<T>(base: *const T, len: usize, index: usize) {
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

/// The stencil of one particle, as the lanes of the SSE registers that computed it:
/// `idx[k][d]` is the `k`-th cell along axis `d` (already wrapped, inside `[0, n_d)`),
/// `wt[k][d]` its weight; lane 3 is unused. Read in place by the kernels (copying the
/// lanes into per-axis arrays cost more instructions than computing them).
#[derive(Clone, Copy)]
pub(super) struct Stencil3<const W: usize> {
    pub(super) idx: [[u32; 4]; W],
    pub(super) wt: [[f32; 4]; W],
}

impl<const W: usize> Default for Stencil3<W> {
    fn default() -> Self {
        Self {
            idx: [[0; 4]; W],
            wt: [[0.0; 4]; W],
        }
    }
}

/// The stencils of the kernel of width `W` along the three axes at once: for each axis
/// the wrapped cell indices and the weights, written to `st`, bit for bit what the
/// scalar per-axis stencil gives (`kernel::axis`); `false` (and `st` meaningless) where
/// that scalar path must decide (a
/// coordinate whose stencil leaves `[0, n)` after one periodic wrap, is NaN or too large
/// for an `i32`: a damaged input, never a run). The same IEEE operations in the same
/// order per lane (multiply, subtract, the exact floor, the weight polynomials), so the
/// same roundings; SSE2 only (the x86-64 baseline). Computing the three axes in one
/// register instead of three scalar chains takes about a third of the instructions of a
/// CIC particle's stencil.
#[inline(always)]
pub(super) fn stencil3<const W: usize>(
    s: [f32; 3],
    cells: [usize; 3],
    st: &mut Stencil3<W>,
) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // A grid axis longer than i32::MAX / 2 cells would overflow the lane arithmetic.
        // (An axis of 0 cells needs no test: every lane is then out of range below.)
        if cells[0].max(cells[1]).max(cells[2]) > (i32::MAX / 4) as usize {
            return false;
        }
        // SAFETY: SSE2 is part of the x86-64 baseline; these intrinsics touch registers
        // only, and the stores write local arrays of the right size.
        unsafe {
            let sv = _mm_setr_ps(s[0], s[1], s[2], 0.0);
            let floor = |t: __m128| {
                // floor_exact, lane by lane: i = trunc(t); t if i == t, i - 1 if i > t.
                let i = _mm_cvtepi32_ps(_mm_cvttps_epi32(t));
                let eq = _mm_cmpeq_ps(i, t);
                let gt = _mm_cmpgt_ps(i, t);
                let below = _mm_sub_ps(i, _mm_set1_ps(1.0));
                let not_eq = _mm_or_ps(_mm_and_ps(gt, below), _mm_andnot_ps(gt, i));
                _mm_or_ps(_mm_and_ps(eq, t), _mm_andnot_ps(eq, not_eq))
            };
            // `trunc` is the integral start as an i32 (the last step of the scalar
            // `as isize` cast); `lower` is 1 for TSC, whose stencil starts one cell below.
            let (trunc, lower, weights): (__m128i, i32, [__m128; 3]) = match W {
                1 => (_mm_cvttps_epi32(sv), 0, [_mm_set1_ps(1.0); 3]),
                2 => {
                    let t = _mm_sub_ps(sv, _mm_set1_ps(0.5));
                    let f = floor(t);
                    let w = _mm_sub_ps(t, f);
                    (
                        _mm_cvttps_epi32(f),
                        0,
                        [_mm_sub_ps(_mm_set1_ps(1.0), w), w, _mm_setzero_ps()],
                    )
                }
                _ => {
                    let f = floor(sv);
                    let half = _mm_set1_ps(0.5);
                    let d = _mm_sub_ps(_mm_sub_ps(sv, f), half);
                    let a = _mm_sub_ps(half, d);
                    let b = _mm_add_ps(half, d);
                    (
                        _mm_cvttps_epi32(f),
                        1,
                        [
                            _mm_mul_ps(_mm_mul_ps(half, a), a),
                            _mm_sub_ps(_mm_set1_ps(0.75), _mm_mul_ps(d, d)),
                            _mm_mul_ps(_mm_mul_ps(half, b), b),
                        ],
                    )
                }
            };
            // The truncation gives i32::MIN for NaN and out-of-range values, where the
            // scalar cast saturates: refuse those lanes (the scalar path decides).
            let bad = _mm_cmpeq_epi32(trunc, _mm_set1_epi32(i32::MIN));
            let first = _mm_sub_epi32(trunc, _mm_set1_epi32(lower));
            let n = _mm_setr_epi32(cells[0] as i32, cells[1] as i32, cells[2] as i32, 1);
            let mut bad_mask = _mm_movemask_epi8(bad) & 0x0fff;
            let top = _mm_sub_epi32(n, _mm_set1_epi32(1));
            for k in 0..W {
                let i = _mm_add_epi32(first, _mm_set1_epi32(k as i32));
                // wrap: + n below 0, - n at or above n (one period, as `grid::wrap`).
                let neg = _mm_cmplt_epi32(i, _mm_setzero_si128());
                let over = _mm_cmpgt_epi32(i, top);
                let i = _mm_add_epi32(i, _mm_and_si128(neg, n));
                let i = _mm_sub_epi32(i, _mm_and_si128(over, n));
                // Still outside [0, n): the scalar wrap leaves it out of range too.
                let out = _mm_or_si128(
                    _mm_cmplt_epi32(i, _mm_setzero_si128()),
                    _mm_cmpgt_epi32(i, top),
                );
                bad_mask |= _mm_movemask_epi8(out) & 0x0fff;
                _mm_storeu_si128(st.idx[k].as_mut_ptr().cast(), i);
                _mm_storeu_ps(st.wt[k].as_mut_ptr(), weights[k]);
            }
            bad_mask == 0
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (s, cells, st);
        false
    }
}
