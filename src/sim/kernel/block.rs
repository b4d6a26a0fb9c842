//! The particle kernels eight particles at a time (AVX2, chosen at run time): the
//! stencils of a block of eight particles are computed in 256-bit registers, one lane
//! per particle, and the per-cell work then reads them from a small table. Every lane
//! does the IEEE operations of the scalar stencil (`kernel::stencil`) in the same order
//! (`floor` is exact in both), the cell weights are rounded as `(w_x * w_y) * w_z`
//! as `kernel::visit_cells` does, and each particle still visits its cells in the same
//! order, so the results are the per-particle path's bit for bit: a run gives the same
//! bits with and without AVX2 (a unit test compares the two paths over every cell edge).
//!
//! A lane is *fast* when its stencil lies inside the grid without a periodic wrap (and,
//! with isolated boundaries, the particle is on the grid, `kernel::on_grid`); its cells
//! are then `base + a * ny * nz + b * nz + c`. Every other lane (the box's faces,
//! damaged positions) goes through the per-particle path, which wraps and checks.
//!
//! The fused interpolate-kick-drift pass also does its kick, drift and periodic wrap
//! eight lanes at a time ([`kick_drift_block`]), with the operations and the order of
//! `KickDriftChunk::run` and `initial::wrap_position`.

#![allow(clippy::needless_range_loop)]

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use super::lanes::Lanes4;
use crate::sim::initial::wrap_position;

/// Particles per block (the f32 lanes of an AVX register).
pub(crate) const LANES: usize = 8;

/// True when the block kernels run: the CPU has AVX2 and `VPLANET_BLOCK_KERNELS` is not
/// `0` (read once; `0` selects the per-particle path, for side-by-side measurements in
/// one binary; the results are the same bits either way).
pub(crate) fn enabled() -> bool {
    static ON: OnceLock<bool> = OnceLock::new();
    let on = *ON.get_or_init(|| {
        let wanted = std::env::var("VPLANET_BLOCK_KERNELS").map_or(true, |v| v.trim() != "0");
        wanted && detected()
    });
    on && !FORCED_OFF.load(Ordering::Relaxed)
}

/// Set by [`set_block_kernels`]`(false)`.
static FORCED_OFF: AtomicBool = AtomicBool::new(false);

/// Turns the block kernels off (`false`) or back on where the CPU has them (`true`),
/// for the whole process, from the next pass on. For tests that compare the two paths
/// (`tests/cpu/block_kernels.rs`): the results are the same bits either way, so a run that
/// happens to be stepping meanwhile is not changed.
#[doc(hidden)]
pub fn set_block_kernels(on: bool) {
    FORCED_OFF.store(!on, Ordering::Relaxed);
}

/// True when this CPU can run the block kernels (AVX2).
#[doc(hidden)]
pub fn block_kernels_available() -> bool {
    detected()
}

#[cfg(target_arch = "x86_64")]
fn detected() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(not(target_arch = "x86_64"))]
fn detected() -> bool {
    false
}

/// Distance in particles at which the block loops prefetch the particle arrays
/// (`VPLANET_STREAM_AHEAD`, read once; default 128; 0: off).
pub(crate) fn stream_ahead() -> usize {
    static AHEAD: OnceLock<usize> = OnceLock::new();
    *AHEAD.get_or_init(|| {
        std::env::var("VPLANET_STREAM_AHEAD")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(128)
    })
}

/// Hints the CPU to fetch the cache line of `a[i]` (`lanes::prefetch` on a slice).
#[inline(always)]
pub(crate) fn prefetch_line(a: &[f32], i: usize) {
    super::lanes::prefetch(a.as_ptr(), a.len(), i);
}

/// The stencils of a block of particles: `wt[lane][row * W' + c]` the weight of the
/// `c`-th cell along z of row `row = a * W + b` (x-major) of lane `lane`, with `W' = 4`
/// for TSC (lane 3 of each row zero, so a row is one 128-bit vector) and `W` otherwise;
/// `base[lane]` its first cell and `slab[lane]` its first x-slab (both meaningful for
/// fast lanes only), `fast` the bit mask of the fast lanes.
#[repr(C, align(32))]
pub(crate) struct BlockStencil {
    pub(crate) wt: [[f32; 36]; LANES],
    pub(crate) base: [u32; LANES],
    pub(crate) slab: [u32; LANES],
    pub(crate) fast: u32,
}

/// Floats per row of `BlockStencil::wt` for the kernel of width `W`.
#[inline(always)]
pub(crate) const fn row_len(w: usize) -> usize {
    if w == 3 { 4 } else { w }
}

impl Default for BlockStencil {
    fn default() -> Self {
        Self {
            wt: [[0.0; 36]; LANES],
            base: [0; LANES],
            slab: [0; LANES],
            fast: 0,
        }
    }
}

/// The grid facts the block stencil needs, checked once per pass.
#[derive(Clone, Copy)]
pub(crate) struct BlockGrid {
    pub(crate) inv_h: f32,
    pub(crate) cells: [usize; 3],
    pub(crate) isolated: bool,
}

impl BlockGrid {
    /// `None` when the flat cell index of the grid does not fit the 32-bit lanes (the
    /// per-particle path then does everything).
    pub(crate) fn new(shape: &crate::sim::grid::GridShape, isolated: bool) -> Option<Self> {
        let [nx, ny, nz] = shape.cells;
        let len = nx.checked_mul(ny)?.checked_mul(nz)?;
        (len > 0 && len <= i32::MAX as usize).then_some(Self {
            inv_h: 1.0 / shape.cell_size,
            cells: shape.cells,
            isolated,
        })
    }

    /// Cells between consecutive x-slabs and consecutive y-rows.
    #[inline(always)]
    pub(crate) fn strides(&self) -> [usize; 2] {
        [self.cells[1] * self.cells[2], self.cells[2]]
    }
}

/// Computes the stencils of the kernel of width `W` for the eight particles at
/// `pos[d][0..8]` into `out`.
///
/// # Safety
/// The CPU must have AVX2 ([`enabled`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn stencils<const W: usize>(
    grid: &BlockGrid,
    pos: [&[f32; LANES]; 3],
    out: &mut BlockStencil,
) {
    use std::arch::x86_64::*;
    let ih = _mm256_set1_ps(grid.inv_h);
    let one = _mm256_set1_ps(1.0);
    let half = _mm256_set1_ps(0.5);
    let zero = _mm256_setzero_ps();
    let mut ok = _mm256_set1_epi32(-1);
    let mut first = [_mm256_setzero_si256(); 3];
    let mut w = [[zero; 3]; 3];
    for d in 0..3 {
        // SAFETY (all the loads and stores below): `pos[d]` and the fields of `out` are
        // arrays of eight lanes; the unaligned forms are used throughout.
        let s = _mm256_mul_ps(unsafe { _mm256_loadu_ps(pos[d].as_ptr()) }, ih);
        let n = grid.cells[d] as i32;
        // `cvtt` gives i32::MIN for NaN and out-of-range lanes: never inside below.
        let (i, wd) = match W {
            1 => (_mm256_cvttps_epi32(s), [one, zero, zero]),
            2 => {
                let t = _mm256_sub_ps(s, half);
                let f = _mm256_floor_ps(t);
                let w1 = _mm256_sub_ps(t, f);
                (_mm256_cvttps_epi32(f), [_mm256_sub_ps(one, w1), w1, zero])
            }
            _ => {
                let f = _mm256_floor_ps(s);
                let dd = _mm256_sub_ps(_mm256_sub_ps(s, f), half);
                let a = _mm256_sub_ps(half, dd);
                let b = _mm256_add_ps(half, dd);
                let i = _mm256_sub_epi32(_mm256_cvttps_epi32(f), _mm256_set1_epi32(1));
                (
                    i,
                    [
                        _mm256_mul_ps(_mm256_mul_ps(half, a), a),
                        _mm256_sub_ps(_mm256_set1_ps(0.75), _mm256_mul_ps(dd, dd)),
                        _mm256_mul_ps(_mm256_mul_ps(half, b), b),
                    ],
                )
            }
        };
        // Inside without a wrap: 0 <= i and i + W - 1 <= n - 1 (i32::MIN - 1 for a
        // refused TSC lane wraps to i32::MAX, also outside).
        let lo = _mm256_cmpgt_epi32(i, _mm256_set1_epi32(-1));
        let hi = _mm256_cmpgt_epi32(_mm256_set1_epi32(n - W as i32 + 1), i);
        ok = _mm256_and_si256(ok, _mm256_and_si256(lo, hi));
        if grid.isolated {
            // `kernel::on_grid`, on the same `s`.
            let ge = _mm256_cmp_ps::<_CMP_GE_OQ>(s, _mm256_set1_ps(2.0));
            let lt = _mm256_cmp_ps::<_CMP_LT_OQ>(s, _mm256_set1_ps((n - 2) as f32));
            ok = _mm256_and_si256(ok, _mm256_castps_si256(_mm256_and_ps(ge, lt)));
        }
        first[d] = i;
        w[d] = wd;
    }
    let ny = _mm256_set1_epi32(grid.cells[1] as i32);
    let nz = _mm256_set1_epi32(grid.cells[2] as i32);
    // Fast lanes are inside the grid, whose cell count fits an i32: no overflow there
    // (the other lanes' bases are never used).
    let base = _mm256_add_epi32(
        _mm256_mullo_epi32(
            _mm256_add_epi32(_mm256_mullo_epi32(first[0], ny), first[1]),
            nz,
        ),
        first[2],
    );
    unsafe {
        _mm256_storeu_si256(out.base.as_mut_ptr().cast(), base);
        _mm256_storeu_si256(out.slab.as_mut_ptr().cast(), first[0]);
    }
    out.fast = _mm256_movemask_ps(_mm256_castsi256_ps(ok)) as u32;
    // SAFETY: this function's own AVX2 requirement.
    unsafe { store_cell_weights::<W>(&w, out) };
}

/// The cell weights (w_x * w_y) * w_z of the per-axis weights `w[d][0..W]`, one vector per
/// cell over the lanes, transposed to one row per lane into `out.wt`.
///
/// # Safety
/// The CPU must have AVX2 ([`enabled`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn store_cell_weights<const W: usize>(
    w: &[[std::arch::x86_64::__m256; 3]; 3],
    out: &mut BlockStencil,
) {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_ps();
    match W {
        1 => {
            for lane in 0..LANES {
                out.wt[lane][0] = 1.0;
            }
        }
        2 => {
            let mut r = [zero; 8];
            for a in 0..2 {
                for b in 0..2 {
                    let wab = _mm256_mul_ps(w[0][a], w[1][b]);
                    for c in 0..2 {
                        r[(a * 2 + b) * 2 + c] = _mm256_mul_ps(wab, w[2][c]);
                    }
                }
            }
            let o = transpose8(r);
            for lane in 0..LANES {
                unsafe { _mm256_storeu_ps(out.wt[lane].as_mut_ptr(), o[lane]) };
            }
        }
        _ => {
            for a in 0..3 {
                for b in 0..3 {
                    let wab = _mm256_mul_ps(w[0][a], w[1][b]);
                    let r0 = _mm256_mul_ps(wab, w[2][0]);
                    let r1 = _mm256_mul_ps(wab, w[2][1]);
                    let r2 = _mm256_mul_ps(wab, w[2][2]);
                    // 4 x 8 -> 8 x 4: t holds lanes (l, l + 4) of the rows.
                    let t0 = _mm256_unpacklo_ps(r0, r1);
                    let t1 = _mm256_unpackhi_ps(r0, r1);
                    let t2 = _mm256_unpacklo_ps(r2, zero);
                    let t3 = _mm256_unpackhi_ps(r2, zero);
                    let q = [
                        _mm256_shuffle_ps::<0x44>(t0, t2),
                        _mm256_shuffle_ps::<0xEE>(t0, t2),
                        _mm256_shuffle_ps::<0x44>(t1, t3),
                        _mm256_shuffle_ps::<0xEE>(t1, t3),
                    ];
                    let at = (a * 3 + b) * 4;
                    for l in 0..4 {
                        unsafe {
                            _mm_storeu_ps(
                                out.wt[l][at..].as_mut_ptr(),
                                _mm256_castps256_ps128(q[l]),
                            );
                            _mm_storeu_ps(
                                out.wt[l + 4][at..].as_mut_ptr(),
                                _mm256_extractf128_ps::<1>(q[l]),
                            );
                        }
                    }
                }
            }
        }
    }
}

/// The 8 x 8 transpose of eight vectors (bit moves only).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn transpose8(r: [std::arch::x86_64::__m256; 8]) -> [std::arch::x86_64::__m256; 8] {
    use std::arch::x86_64::*;
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    [
        _mm256_permute2f128_ps::<0x20>(u0, u4),
        _mm256_permute2f128_ps::<0x20>(u1, u5),
        _mm256_permute2f128_ps::<0x20>(u2, u6),
        _mm256_permute2f128_ps::<0x20>(u3, u7),
        _mm256_permute2f128_ps::<0x31>(u0, u4),
        _mm256_permute2f128_ps::<0x31>(u1, u5),
        _mm256_permute2f128_ps::<0x31>(u2, u6),
        _mm256_permute2f128_ps::<0x31>(u3, u7),
    ]
}

/// Calls `visit(cell, weight)` for the `W^3` cells of fast lane `lane`, in the order of
/// `kernel::visit_cells`.
#[inline(always)]
pub(crate) fn visit_fast<const W: usize>(
    st: &BlockStencil,
    lane: usize,
    [sx, sy]: [usize; 2],
    mut visit: impl FnMut(usize, f32),
) {
    let base = st.base[lane] as usize;
    let wt = &st.wt[lane];
    for a in 0..W {
        for b in 0..W {
            let row = base + a * sx + b * sy;
            let at = (a * W + b) * row_len(W);
            for c in 0..W {
                visit(row + c, wt[at + c]);
            }
        }
    }
}

/// The one-component deposit of fast lane `lane` with payload `q`: every cell
/// `grid[cell] += w * q`, the z-neighbours of a row in one SSE operation (lanes are
/// independent: the same roundings as the per-cell form), cells in the same order.
///
/// # Safety
/// `lane` must be fast in `st`, `grid` must point to the `nx * ny * nz` cells of the
/// grid `st` was computed for, and no other thread may access the lane's cells.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) unsafe fn deposit_fast_1<const W: usize>(
    st: &BlockStencil,
    lane: usize,
    [sx, sy]: [usize; 2],
    grid: *mut f32,
    q: f32,
) {
    use std::arch::x86_64::*;
    let base = st.base[lane] as usize;
    let wt = &st.wt[lane];
    // SAFETY (the whole body): the cells `row + c` of a fast lane are inside the grid
    // (the caller's contract), and `wt` has 36 floats. SSE2 is the x86-64 baseline.
    unsafe {
        let qv = _mm_set1_ps(q);
        for a in 0..W {
            for b in 0..W {
                let row = grid.add(base + a * sx + b * sy);
                let at = (a * W + b) * row_len(W);
                match W {
                    1 => *row += wt[0] * q,
                    2 => {
                        let w = _mm_castpd_ps(_mm_load_sd(wt[at..].as_ptr().cast()));
                        let cells = _mm_castpd_ps(_mm_load_sd(row.cast()));
                        let sum = _mm_add_ps(cells, _mm_mul_ps(w, qv));
                        _mm_store_sd(row.cast(), _mm_castps_pd(sum));
                    }
                    _ => {
                        let w = _mm_loadu_ps(wt[at..].as_ptr());
                        let two = _mm_castpd_ps(_mm_load_sd(row.cast()));
                        let third = _mm_load_ss(row.add(2));
                        let cells = _mm_movelh_ps(two, third);
                        let sum = _mm_add_ps(cells, _mm_mul_ps(w, qv));
                        _mm_store_sd(row.cast(), _mm_castps_pd(sum));
                        _mm_store_ss(row.add(2), _mm_movehl_ps(sum, sum));
                    }
                }
            }
        }
    }
}

/// The field at fast lane `lane`: `kernel::interpolate_w` for a particle whose stencil
/// does not wrap.
///
/// # Safety
/// `lane` must be fast in `st`, and `field` must have the `nx * ny * nz` cells of the
/// grid `st` was computed for.
#[inline(always)]
pub(crate) unsafe fn interpolate_fast<const W: usize>(
    st: &BlockStencil,
    lane: usize,
    strides: [usize; 2],
    field: &[[f32; 4]],
) -> [f32; 4] {
    let mut acc = Lanes4::new([0.0; 4]);
    visit_fast::<W>(st, lane, strides, |cell, w| {
        // SAFETY: a fast lane's cells are inside the grid (the caller's contract).
        acc = acc.add_scaled(w, unsafe { *field.get_unchecked(cell) });
    });
    acc.get()
}

/// One block's kick, drift and wrap: the eight particles' state in `x`, `v`, their
/// field in `f`; updates the running maxima of v^2 and a^2 and the finiteness flag as
/// `KickDriftChunk::run` does per particle.
pub(crate) struct KickDrift {
    pub(crate) kick: f32,
    pub(crate) drift: f32,
    pub(crate) lengths: [f32; 3],
    pub(crate) isolated: bool,
}

/// Running maxima of the fused pass, eight lanes.
#[derive(Clone, Copy)]
pub(crate) struct Maxima {
    v2: [f32; LANES],
    a2: [f32; LANES],
    finite: bool,
}

impl Default for Maxima {
    fn default() -> Self {
        Self {
            v2: [0.0; LANES],
            a2: [0.0; LANES],
            finite: true,
        }
    }
}

impl Maxima {
    /// (max v^2, max a^2, all finite) over the lanes; `max` is exact, so the order of
    /// the lanes does not matter.
    pub(crate) fn get(&self) -> (f32, f32, bool) {
        let v = self.v2.iter().fold(0.0f32, |m, &x| m.max(x));
        let a = self.a2.iter().fold(0.0f32, |m, &x| m.max(x));
        (v, a, self.finite)
    }
}

/// Kick, drift and wrap of eight particles (see [`KickDrift`]).
///
/// # Safety
/// The CPU must have AVX2 ([`enabled`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn kick_drift_block(
    k: &KickDrift,
    pos: [&mut [f32; LANES]; 3],
    vel: [&mut [f32; LANES]; 3],
    f: &[[f32; 4]; LANES],
    max: &mut Maxima,
) {
    use std::arch::x86_64::*;
    let kick = _mm256_set1_ps(k.kick);
    let drift = _mm256_set1_ps(k.drift);
    // The field's components over the lanes: two 4 x 4 transposes (bit moves).
    let fa: [__m256; 3] = {
        // SAFETY: `f` is eight [f32; 4].
        let row = |l: usize| unsafe { _mm_loadu_ps(f[l].as_ptr()) };
        let (mut a0, mut a1, mut a2, mut a3) = (row(0), row(1), row(2), row(3));
        let (mut b0, mut b1, mut b2, mut b3) = (row(4), row(5), row(6), row(7));
        _MM_TRANSPOSE4_PS(&mut a0, &mut a1, &mut a2, &mut a3);
        _MM_TRANSPOSE4_PS(&mut b0, &mut b1, &mut b2, &mut b3);
        [
            _mm256_set_m128(b0, a0),
            _mm256_set_m128(b1, a1),
            _mm256_set_m128(b2, a2),
        ]
    };
    let [px, py, pz] = pos;
    let [vx, vy, vz] = vel;
    let mut v2 = _mm256_setzero_ps();
    let mut a2 = _mm256_setzero_ps();
    for (d, (p, v)) in [px, py, pz].into_iter().zip([vx, vy, vz]).enumerate() {
        // SAFETY (loads and stores): arrays of eight lanes.
        let fd = fa[d];
        let u = _mm256_add_ps(
            unsafe { _mm256_loadu_ps(v.as_ptr()) },
            _mm256_mul_ps(kick, fd),
        );
        unsafe { _mm256_storeu_ps(v.as_mut_ptr(), u) };
        let moved = _mm256_add_ps(
            unsafe { _mm256_loadu_ps(p.as_ptr()) },
            _mm256_mul_ps(drift, u),
        );
        if k.isolated {
            unsafe { _mm256_storeu_ps(p.as_mut_ptr(), moved) };
        } else {
            let len = k.lengths[d];
            let (w, far) = wrap8(moved, len);
            unsafe { _mm256_storeu_ps(p.as_mut_ptr(), w) };
            if far != 0 {
                // Far outside the box (a damaged input, never a drift): the scalar wrap.
                let mut m = [0.0f32; LANES];
                unsafe { _mm256_storeu_ps(m.as_mut_ptr(), moved) };
                for lane in 0..LANES {
                    if far & (1 << lane) != 0 {
                        p[lane] = wrap_position(m[lane], len);
                    }
                }
            }
        }
        // (u_x^2 + u_y^2) + u_z^2, as the scalar sum.
        v2 = if d == 0 {
            _mm256_mul_ps(u, u)
        } else {
            _mm256_add_ps(v2, _mm256_mul_ps(u, u))
        };
        a2 = if d == 0 {
            _mm256_mul_ps(fd, fd)
        } else {
            _mm256_add_ps(a2, _mm256_mul_ps(fd, fd))
        };
    }
    // finite(v^2 + a^2): |sum| < inf is false for NaN and infinities.
    let sum = _mm256_add_ps(v2, a2);
    let abs = _mm256_andnot_ps(_mm256_set1_ps(-0.0), sum);
    let fin = _mm256_cmp_ps::<_CMP_LT_OQ>(abs, _mm256_set1_ps(f32::INFINITY));
    max.finite &= _mm256_movemask_ps(fin) == 0xff;
    // The running maxima, lane by lane. `maxps` and `f32::max` differ only where a lane
    // is NaN, and then `finite` is false and the maxima are not used; on finite values
    // (squares: never -0) both are exact.
    // SAFETY: arrays of eight lanes.
    unsafe {
        let m = _mm256_max_ps(_mm256_loadu_ps(max.v2.as_ptr()), v2);
        _mm256_storeu_ps(max.v2.as_mut_ptr(), m);
        let m = _mm256_max_ps(_mm256_loadu_ps(max.a2.as_ptr()), a2);
        _mm256_storeu_ps(max.a2.as_mut_ptr(), m);
    }
}

/// `initial::wrap_position` on eight lanes for the cases a drift produces (inside, or
/// less than one box length out); returns the wrapped lanes and the mask of the lanes
/// farther out (or NaN), which the caller wraps with the scalar function.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn wrap8(v: std::arch::x86_64::__m256, len: f32) -> (std::arch::x86_64::__m256, u32) {
    use std::arch::x86_64::*;
    let l = _mm256_set1_ps(len);
    let zero = _mm256_setzero_ps();
    let below = _mm256_cmp_ps::<_CMP_LT_OQ>(v, zero);
    let neg = _mm256_and_ps(below, _mm256_cmp_ps::<_CMP_GE_OQ>(v, _mm256_set1_ps(-len)));
    let at_or_above = _mm256_cmp_ps::<_CMP_GE_OQ>(v, l);
    let over = _mm256_and_ps(
        at_or_above,
        _mm256_cmp_ps::<_CMP_LT_OQ>(v, _mm256_set1_ps(2.0 * len)),
    );
    let inside = _mm256_andnot_ps(
        _mm256_or_ps(below, at_or_above),
        _mm256_cmp_ps::<_CMP_ORD_Q>(v, v),
    );
    let far = !(_mm256_movemask_ps(_mm256_or_ps(inside, _mm256_or_ps(neg, over))) as u32) & 0xff;
    // The shifted lanes, then the two corrections of the scalar form; the inside lanes
    // are kept as they are (-0.0 included), as the scalar early return does.
    let shifted = _mm256_blendv_ps(_mm256_sub_ps(v, l), _mm256_add_ps(v, l), neg);
    let shifted = _mm256_blendv_ps(
        shifted,
        _mm256_sub_ps(shifted, l),
        _mm256_cmp_ps::<_CMP_GE_OQ>(shifted, l),
    );
    let shifted = _mm256_blendv_ps(shifted, zero, _mm256_cmp_ps::<_CMP_LT_OQ>(shifted, zero));
    (_mm256_blendv_ps(shifted, v, inside), far)
}

/// A deposit group's window of x-slabs (`kernel/deposit.rs`): a lane whose first slab
/// is `i` lies in it when `(i + offset) mod nx < last` (`offset = nx + b/2 - g b`,
/// `last = 2 b - W + 1`: its `W` slabs inside the group's `2 b`).
#[derive(Clone, Copy)]
pub(crate) struct Window {
    pub(crate) offset: i32,
    pub(crate) nx: i32,
    pub(crate) last: i32,
}

/// The mask of the lanes of `st` whose slabs lie in `w`, meaningful for the fast lanes
/// (their first slab is in `[0, nx - W]`, so `i + offset < 3 nx` and two conditional
/// subtractions give the remainder).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn in_window(st: &BlockStencil, w: &Window) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: `slab` is eight u32.
    let i = unsafe { _mm256_loadu_si256(st.slab.as_ptr().cast()) };
    let nx = _mm256_set1_epi32(w.nx);
    let top = _mm256_set1_epi32(w.nx - 1);
    let mut r = _mm256_add_epi32(i, _mm256_set1_epi32(w.offset));
    r = _mm256_sub_epi32(r, _mm256_and_si256(_mm256_cmpgt_epi32(r, top), nx));
    r = _mm256_sub_epi32(r, _mm256_and_si256(_mm256_cmpgt_epi32(r, top), nx));
    let inside = _mm256_cmpgt_epi32(_mm256_set1_epi32(w.last), r);
    _mm256_movemask_ps(_mm256_castsi256_ps(inside)) as u32
}

/// What [`deposit_blocks`] reads: the grid facts, the positions, the arrays the payload
/// reads (prefetch hints) and the group's window (none with one group).
#[derive(Clone, Copy)]
pub(crate) struct DepositInput<'a> {
    pub(crate) grid: &'a BlockGrid,
    pub(crate) pos: [&'a [f32]; 3],
    pub(crate) streams: &'a [&'a [f32]],
    pub(crate) window: Option<Window>,
}

/// Deposits the particles `at(k)` for `k` in `range` (k: a position in the group's
/// order; `at(k)` the particle) in that order: the fast lanes of each block of eight
/// through `fast(p, stencil, lane)` (only lanes whose slabs lie in `window`, when one
/// is given), every other particle (and the last, partial block) through `slow(p)`,
/// which checks the window itself.
///
/// # Safety
/// The CPU must have AVX2 ([`enabled`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn deposit_blocks<const W: usize>(
    input: &DepositInput<'_>,
    range: std::ops::Range<usize>,
    at: impl Fn(usize) -> usize,
    mut slow: impl FnMut(usize),
    mut fast: impl FnMut(usize, &BlockStencil, usize),
) {
    let DepositInput {
        grid,
        pos,
        streams,
        window,
    } = *input;
    let mut st = BlockStencil::default();
    let mut k = range.start;
    let mut lanes = [[0.0f32; LANES]; 3];
    let mut ids = [0usize; LANES];
    let ahead = stream_ahead();
    while k + LANES <= range.end {
        if ahead > 0 && k + ahead < range.end {
            let p = at(k + ahead);
            for a in pos.iter().chain(streams) {
                prefetch_line(a, p);
            }
        }
        for lane in 0..LANES {
            let p = at(k + lane);
            ids[lane] = p;
            for d in 0..3 {
                lanes[d][lane] = pos[d][p];
            }
        }
        // SAFETY: AVX2 is present (this function's own contract).
        unsafe { stencils::<W>(grid, [&lanes[0], &lanes[1], &lanes[2]], &mut st) };
        let fast_lanes = match &window {
            Some(w) => st.fast & in_window(&st, w),
            None => st.fast,
        };
        for lane in 0..LANES {
            if fast_lanes & (1 << lane) != 0 {
                fast(ids[lane], &st, lane);
            } else {
                slow(ids[lane]);
            }
        }
        k += LANES;
    }
    for k in k..range.end {
        slow(at(k));
    }
}
