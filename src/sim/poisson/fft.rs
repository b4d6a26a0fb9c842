//! [`Fft3`]: the parallel 3D real-to-complex transform of the Poisson solvers, and the
//! convolution with a real Green's function table that both solvers are.
//!
//! A convolution is three passes over memory (fewer passes than one per axis and
//! transform, whose transposes would scatter across whole arrays):
//! - A, per x-slab (in cache): real transform along z of the non-zero lines, blocked
//!   transpose of the slab to `[kz][y]`, transform along y. Writes `b = [x][kz][y]`.
//! - B, per kz-plane (in cache): gather the plane `[y][x]` from `b` (blocked), transform
//!   along x, multiply by the Green's function, inverse along x, scatter the rows x that
//!   are wanted to `d = [kz][x][y]`, inverse along y. The spectrum `[kz][ky][kx]` of
//!   the old layout exists only one plane at a time.
//! - C, per x-slab: blocked transpose of `d` to `[y][kz]`, inverse real transform along
//!   z of the wanted lines, copy of the wanted block into the output.
//!
//! Each line is transformed by one rustfft/realfft plan in one arithmetic, so a solve
//! gives the same bits on one thread or on any number of threads (the work per line does not depend on how the lines are shared out).
//!
//! The input may be a smaller block at the origin (zero elsewhere) and the output may be
//! restricted to such a block: the zero lines are not transformed and the unwanted rows
//! are not inverted. A [`Fft3::padded`] transform (the isolated solver) goes its own way
//! through the same pieces, `padded.rs`: pass A only along z, y and x per plane in pass
//! B by half-length lines, so its arrays between the passes keep the unpadded y axis.
//! Its full-length x and y plans are then unused (planned by `Fft3::new`, kept simple).
//! The element-wise complex products of both paths are in `cmul.rs`.

use std::f64::consts::PI;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

use super::PoissonTimes;

mod cmul;
mod padded;

const ZERO: Complex32 = Complex32::new(0.0, 0.0);

/// Side of the square blocks of the transposes: 8 complex f32 are one 64-byte cache line.
const BLOCK: usize = 8;

/// `dst[c * dst_stride + r] = src[r * src_stride + c]` for `r < rows`, `c < cols`.
///
/// On x86-64 with AVX, by 4x4 register transposes (a complex f32 is moved as one f64
/// bit pattern: loads, shuffles and stores only, so the bits are unchanged) in 16x16
/// tiles; elsewhere in 8x8 tiles of scalar copies. The scalar version took about 45 %
/// of a 128^3 solve (perf), mostly in instruction count, not memory.
fn transpose(
    src: &[Complex32],
    src_stride: usize,
    rows: usize,
    cols: usize,
    dst: &mut [Complex32],
    dst_stride: usize,
) {
    if rows == 0 || cols == 0 {
        return;
    }
    assert!(
        (rows - 1) * src_stride + cols <= src.len() && (cols - 1) * dst_stride + rows <= dst.len(),
        "transpose out of bounds"
    );
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above), and every element read is at
        // r * src_stride + c < src.len() and every one written at c * dst_stride + r <
        // dst.len() for r < rows, c < cols (the assert); `src` and `dst` do not overlap
        // (a shared and an exclusive borrow).
        unsafe {
            avx::transpose(
                src.as_ptr(),
                src_stride,
                rows,
                cols,
                dst.as_mut_ptr(),
                dst_stride,
            )
        };
        return;
    }
    transpose_scalar(src, src_stride, rows, cols, dst, dst_stride);
}

/// The portable [`transpose`], in `BLOCK x BLOCK` tiles.
fn transpose_scalar(
    src: &[Complex32],
    src_stride: usize,
    rows: usize,
    cols: usize,
    dst: &mut [Complex32],
    dst_stride: usize,
) {
    for r0 in (0..rows).step_by(BLOCK) {
        let r1 = (r0 + BLOCK).min(rows);
        for c0 in (0..cols).step_by(BLOCK) {
            let c1 = (c0 + BLOCK).min(cols);
            for c in c0..c1 {
                let out = &mut dst[c * dst_stride + r0..c * dst_stride + r1];
                for (r, o) in (r0..r1).zip(out) {
                    *o = src[r * src_stride + c];
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::{
        _mm256_loadu_pd, _mm256_permute2f128_pd, _mm256_storeu_pd, _mm256_unpackhi_pd,
        _mm256_unpacklo_pd,
    };

    use rustfft::num_complex::Complex32;

    /// Side of the tiles (in elements) walked by 4x4 kernels: 16 rows of 16 complex
    /// f32 are 2 KiB on each side, well inside L1.
    const TILE: usize = 16;

    /// The transpose of `super::transpose`.
    ///
    /// # Safety
    /// The CPU has AVX; `src + r * src_stride + c` is readable and `dst + c *
    /// dst_stride + r` writable for all `r < rows`, `c < cols`; the two do not overlap.
    #[target_feature(enable = "avx")]
    pub unsafe fn transpose(
        src: *const Complex32,
        src_stride: usize,
        rows: usize,
        cols: usize,
        dst: *mut Complex32,
        dst_stride: usize,
    ) {
        let (sp, dp) = (src as *const f64, dst as *mut f64);
        let (rows4, cols4) = (rows & !3, cols & !3);
        // SAFETY: every offset below is r * src_stride + c (read) or c * dst_stride + r
        // (written) with r < rows and c < cols, which the caller guarantees valid.
        unsafe {
            for rt in (0..rows4).step_by(TILE) {
                let re = (rt + TILE).min(rows4);
                for ct in (0..cols4).step_by(TILE) {
                    let ce = (ct + TILE).min(cols4);
                    for r in (rt..re).step_by(4) {
                        for c in (ct..ce).step_by(4) {
                            let s = sp.add(r * src_stride + c);
                            let a = _mm256_loadu_pd(s);
                            let b = _mm256_loadu_pd(s.add(src_stride));
                            let e = _mm256_loadu_pd(s.add(2 * src_stride));
                            let f = _mm256_loadu_pd(s.add(3 * src_stride));
                            let ab_lo = _mm256_unpacklo_pd(a, b);
                            let ab_hi = _mm256_unpackhi_pd(a, b);
                            let ef_lo = _mm256_unpacklo_pd(e, f);
                            let ef_hi = _mm256_unpackhi_pd(e, f);
                            let d = dp.add(c * dst_stride + r);
                            _mm256_storeu_pd(d, _mm256_permute2f128_pd(ab_lo, ef_lo, 0x20));
                            _mm256_storeu_pd(
                                d.add(dst_stride),
                                _mm256_permute2f128_pd(ab_hi, ef_hi, 0x20),
                            );
                            _mm256_storeu_pd(
                                d.add(2 * dst_stride),
                                _mm256_permute2f128_pd(ab_lo, ef_lo, 0x31),
                            );
                            _mm256_storeu_pd(
                                d.add(3 * dst_stride),
                                _mm256_permute2f128_pd(ab_hi, ef_hi, 0x31),
                            );
                        }
                    }
                }
            }
            for r in 0..rows {
                let c_from = if r < rows4 { cols4 } else { 0 };
                for c in c_from..cols {
                    *dst.add(c * dst_stride + r) = *src.add(r * src_stride + c);
                }
            }
        }
    }
}

/// The transforms along one axis of even length `2h` of lines that are zero beyond `h`
/// and of which only the first `h` outputs are wanted (the zero-padded isolated solver,
/// x and y axes). The even modes `2k` are the length-h transform of the line, the odd
/// modes `2k + 1` that of the line times `w^j`, `w = exp(-i pi / h)`: a row of `2h` holds
/// them as `[even | odd]` ("parity order"). The inverse, wanted at `j < h` only, is the
/// even half's inverse plus `w^-j` times the odd half's. Two half-length transforms do
/// `log2(h) / (log2(h) + 1)` of the work of one full one (7/8 at h = 128).
struct HalfLine {
    h: usize,
    forward: Arc<dyn Fft<f32>>,
    inverse: Arc<dyn Fft<f32>>,
    twiddle: Vec<Complex32>,
}

impl HalfLine {
    fn new(n: usize, cp: &mut FftPlanner<f32>) -> Self {
        let h = n / 2;
        Self {
            h,
            forward: cp.plan_fft_forward(h),
            inverse: cp.plan_fft_inverse(h),
            twiddle: (0..h)
                .map(|j| {
                    let a = -PI * j as f64 / h as f64;
                    Complex32::new(a.cos() as f32, a.sin() as f32)
                })
                .collect(),
        }
    }

    fn scratch_len(&self) -> usize {
        self.forward
            .get_inplace_scratch_len()
            .max(self.inverse.get_inplace_scratch_len())
    }

    /// Writes into the odd half of every `2h` row its even half (the input) times `w^j`.
    fn split(&self, rows: &mut [Complex32]) {
        for row in rows.chunks_exact_mut(2 * self.h) {
            let (even, odd) = row.split_at_mut(self.h);
            cmul::twiddle(even, &self.twiddle, odd);
        }
    }

    /// Adds to the even half of every `2h` row (inverted) its odd half times `w^-j`.
    fn merge(&self, rows: &mut [Complex32]) {
        for row in rows.chunks_exact_mut(2 * self.h) {
            let (even, odd) = row.split_at_mut(self.h);
            cmul::add_twiddled_conj(even, odd, &self.twiddle);
        }
    }

    /// [`HalfLine::merge`] into `out` (`h` values per `2h` row), `rows` unchanged.
    fn merge_into(&self, rows: &[Complex32], out: &mut [Complex32]) {
        for (row, out) in rows
            .chunks_exact(2 * self.h)
            .zip(out.chunks_exact_mut(self.h))
        {
            let (even, odd) = row.split_at(self.h);
            cmul::sum_twiddled_conj(even, odd, &self.twiddle, out);
        }
    }
}

/// A zeroed buffer of `len` complex values on transparent huge pages where the kernel
/// grants them (Linux, `madvise` mode): passes B and C read `b` and `d` by rows spread
/// over the whole array (one 4 KiB page per row), which with small pages misses the TLB.
/// The advice is given before the first touch, so the pages are faulted in huge.
fn huge_zeroed(len: usize) -> Vec<Complex32> {
    let mut v: Vec<Complex32> = Vec::with_capacity(len);
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let spare = v.spare_capacity_mut();
        let start = spare.as_mut_ptr() as usize;
        let end = start + std::mem::size_of_val(spare);
        let aligned = start.next_multiple_of(HUGE);
        if end >= aligned + HUGE {
            // SAFETY: the range [aligned, aligned + len) lies inside this Vec's own,
            // not yet initialised allocation; MADV_HUGEPAGE is advice about how to back
            // those pages and changes no memory contents or mapping rights. A refusal
            // (return value) only leaves small pages.
            unsafe {
                libc::madvise(
                    aligned as *mut libc::c_void,
                    (end - aligned) / HUGE * HUGE,
                    libc::MADV_HUGEPAGE,
                )
            };
        }
    }
    v.resize(len, ZERO);
    v
}

/// Work buffers of one group of slabs or planes, kept between solves: allocating them
/// per rayon task made the kernel clear fresh pages, 16 % of a 128^3 solve (perf).
#[derive(Default)]
struct Work {
    /// A real line along z.
    line: Vec<f32>,
    /// A slab `[y][kz]`.
    a: Vec<Complex32>,
    /// A plane `[y][x]`.
    c: Vec<Complex32>,
    /// A padded transform's plane `[x][y]`, x below half the padded x (empty otherwise).
    e: Vec<Complex32>,
    scratch: Vec<Complex32>,
}

impl Work {
    /// Real transform along z of the `ey` lines of x-slab `x` of the x-major block
    /// `input` (`ey x ez` per slab, zero beyond `ez` up to the transform's length)
    /// into `a = [y][kz]`; returns that part of `a`.
    fn forward_z(
        &mut self,
        r2c: &dyn RealToComplex<f32>,
        input: &[f32],
        x: usize,
        [ey, ez]: [usize; 2],
        nzc: usize,
    ) -> &mut [Complex32] {
        let (line, scratch) = (&mut self.line, &mut self.scratch);
        let a = &mut self.a[..ey * nzc];
        for (y, out) in a.chunks_exact_mut(nzc).enumerate() {
            let row = (x * ey + y) * ez;
            line[..ez].copy_from_slice(&input[row..row + ez]);
            // realfft uses its input as scratch: the padding is reset per line.
            line[ez..].fill(0.0);
            // Lengths match by construction; realfft fails only on a mismatch.
            let _ = r2c.process_with_scratch(line, out, scratch);
        }
        a
    }
}

/// Groups per rayon thread: more than one, so that a thread that the machine's load
/// slows down leaves groups to the others.
const GROUPS_PER_THREAD: usize = 4;

/// Number of items (slabs or planes) per group.
fn group_len(items: usize) -> usize {
    items
        .div_ceil(rayon::current_num_threads() * GROUPS_PER_THREAD)
        .max(1)
}

/// Nanoseconds spent in the three parts of pass B, summed over the planes (all threads).
#[derive(Default)]
struct PassClock {
    forward: AtomicU64,
    multiply: AtomicU64,
    inverse: AtomicU64,
}

impl PassClock {
    /// Adds a plane's forward (`s[0]..s[1]`), multiply and inverse times.
    fn record(&self, s: [Instant; 4]) {
        for (slot, w) in [&self.forward, &self.multiply, &self.inverse]
            .iter()
            .zip(s.windows(2))
        {
            slot.fetch_add((w[1] - w[0]).as_nanos() as u64, Ordering::Relaxed);
        }
    }

    /// The phases of a convolution whose passes A, B and C ran from `t[0]` to `t[1]`,
    /// `t[2]` and `t[3]`: pass B's wall time is shared out among its three parts in
    /// proportion to the time its threads spent in each.
    fn times(&self, t: [Instant; 4]) -> PoissonTimes {
        let parts = [&self.forward, &self.multiply, &self.inverse]
            .map(|a| a.load(Ordering::Relaxed) as f64);
        let total = parts.iter().sum::<f64>().max(1.0);
        let pass_b = (t[2] - t[1]).as_secs_f64();
        let share = |i: usize| Duration::from_secs_f64(pass_b * parts[i] / total);
        PoissonTimes {
            fft: (t[1] - t[0]) + share(0),
            green: share(1),
            inverse_fft: share(2) + (t[3] - t[2]),
        }
    }
}

/// A 3D real-to-complex FFT of an `n[0] x n[1] x n[2]` grid (x-major), parallel over
/// slabs and planes, with reusable buffers (no allocation per transform after the first).
///
/// Spectrum layout (of the periodic Green's function table): `[kz][ky][kx]` with
/// `kz < n[2]/2 + 1` (kx fastest); a padded transform's table is that of
/// [`Fft3::padded_table`].
pub struct Fft3 {
    n: [usize; 3],
    nzc: usize,
    r2c: Arc<dyn RealToComplex<f32>>,
    c2r: Arc<dyn ComplexToReal<f32>>,
    fft_x: Arc<dyn Fft<f32>>,
    fft_y: Arc<dyn Fft<f32>>,
    ifft_x: Arc<dyn Fft<f32>>,
    ifft_y: Arc<dyn Fft<f32>>,
    /// Along x and y, for [`Fft3::padded`].
    half: Option<[HalfLine; 2]>,
    /// After pass A: `[x][kz][y]`, x below the input extent.
    b: Vec<Complex32>,
    /// After pass B: `[kz][x][y]`, x below the output extent.
    d: Vec<Complex32>,
    /// One per group of the last pass that ran.
    work: Vec<Work>,
}

impl Fft3 {
    /// Plans the transforms of an `n` grid (rustfft picks its AVX2/FMA kernels at run
    /// time where the CPU has them; see [`Fft3::uses_avx`]).
    pub fn new(n: [usize; 3]) -> Self {
        let [nx, ny, nz] = n;
        let mut rp = RealFftPlanner::<f32>::new();
        let mut cp = FftPlanner::<f32>::new();
        Self {
            n,
            nzc: nz / 2 + 1,
            r2c: rp.plan_fft_forward(nz),
            c2r: rp.plan_fft_inverse(nz),
            fft_x: cp.plan_fft_forward(nx),
            fft_y: cp.plan_fft_forward(ny),
            ifft_x: cp.plan_fft_inverse(nx),
            ifft_y: cp.plan_fft_inverse(ny),
            half: None,
            b: Vec::new(),
            d: Vec::new(),
            work: Vec::new(),
        }
    }

    /// Plans the transforms of the zero-padded grid `2 cells` whose convolutions take
    /// and give `cells` blocks at the origin: along x and y by pairs of half-length
    /// transforms (see `HalfLine`), so that [`Fft3::convolve`] wants its table in the
    /// layout of [`Fft3::padded_table`].
    pub fn padded(cells: [usize; 3]) -> Self {
        let mut fft = Self::new(cells.map(|c| 2 * c));
        let mut cp = FftPlanner::<f32>::new();
        fft.half = Some([0, 1].map(|d| HalfLine::new(2 * cells[d], &mut cp)));
        fft
    }

    /// The Green's function table of a padded transform (the layout its
    /// [`Fft3::convolve`] wants), from `green([mx, my, mz])`, the multiplier of the modes
    /// `±mx, ±my, ±mz` (`m_d <= n[d] / 2`: the kernels of the padded solver are even in
    /// each axis, so one octant of modes holds them all). Layout `[kz][my][x row]`: kz
    /// below `n[2]/2 + 1`, `my <= n[1]/2` (pass B picks row `|ky|`), and an x row of
    /// `h + 1` values (h = n[0] / 2): the even modes `0, 2, .., 2 floor(h/2)` then the
    /// odd modes `1, 3, .., 2 ceil(h/2) - 1`, which pass B reads forwards and backwards
    /// for the two halves of a parity-ordered line (see `fold_x`). A quarter of the
    /// size of a `[kz][ky][kx]` spectrum, so pass B streams a quarter as much.
    pub fn padded_table(&self, green: impl Fn([usize; 3]) -> f32 + Sync) -> Vec<f32> {
        let ny = self.n[1];
        let hx = self.half.as_ref().expect("a padded transform")[0].h;
        let even = hx / 2 + 1;
        let mut table = vec![0.0f32; self.nzc * (ny / 2 + 1) * (hx + 1)];
        table
            .par_chunks_mut(hx + 1)
            .enumerate()
            .for_each(|(row, out)| {
                let (kz, my) = (row / (ny / 2 + 1), row % (ny / 2 + 1));
                for (j, o) in out.iter_mut().enumerate() {
                    let mx = if j < even { 2 * j } else { 2 * (j - even) + 1 };
                    *o = green([mx, my, kz]);
                }
            });
        table
    }

    /// Length of the table [`Fft3::convolve`] wants.
    pub fn table_len(&self) -> usize {
        match &self.half {
            Some([hx, _]) => self.nzc * (self.n[1] / 2 + 1) * (hx.h + 1),
            None => self.spectrum_len(),
        }
    }

    /// Whether rustfft's planner chose its AVX kernels on this CPU (the planner
    /// `FftPlanner` uses `FftPlannerAvx` exactly when this succeeds).
    pub fn uses_avx() -> bool {
        rustfft::FftPlannerAvx::<f32>::new().is_ok()
    }

    /// Makes `groups` work buffers, each big enough for every pass.
    fn ensure_work(&mut self, groups: usize) {
        let [nx, ny, nz] = self.n;
        let mut scratch = [&self.fft_x, &self.fft_y, &self.ifft_x, &self.ifft_y]
            .iter()
            .map(|f| f.get_inplace_scratch_len())
            .chain([self.r2c.get_scratch_len(), self.c2r.get_scratch_len()])
            .max()
            .unwrap_or(0);
        if let Some([hx, hy]) = &self.half {
            scratch = scratch.max(hx.scratch_len()).max(hy.scratch_len());
        }
        if self.work.len() < groups {
            self.work.resize_with(groups, || Work {
                line: vec![0.0; nz],
                a: vec![ZERO; ny * self.nzc],
                c: vec![ZERO; nx * ny],
                e: vec![ZERO; if self.half.is_some() { nx / 2 * ny } else { 0 }],
                scratch: vec![ZERO; scratch],
            });
        }
    }

    /// Number of complex modes in the spectrum.
    pub fn spectrum_len(&self) -> usize {
        self.nzc * self.n[0] * self.n[1]
    }

    /// Pass A: real transform along z of the `extent`-shaped x-major block `input` at
    /// the origin (zero elsewhere), into `b = [x][kz][y]` with rows of `row` values
    /// (at least `extent[1]`); `along_y`: also the transform along y of every row (then
    /// `row = n[1]`, zero beyond `extent[1]`).
    fn forward_zy(&mut self, input: &[f32], extent: [usize; 3], row: usize, along_y: bool) {
        let [nx, ny, nz] = self.n;
        let [ex, ey, ez] = extent;
        assert!(ex <= nx && ey <= row && row <= ny && ez <= nz && input.len() == ex * ey * ez);
        assert!(!along_y || row == ny);
        let nzc = self.nzc;
        let slab = nzc * row;
        if self.b.len() < ex * slab {
            self.b = huge_zeroed(ex * slab);
        }
        let group = group_len(ex);
        self.ensure_work(ex.div_ceil(group));
        let r2c = &self.r2c;
        let fft_y = &self.fft_y;
        self.b[..ex * slab]
            .par_chunks_mut(group * slab)
            .zip(self.work.par_iter_mut())
            .enumerate()
            .for_each(|(g, (slabs, w))| {
                for (j, b) in slabs.chunks_exact_mut(slab).enumerate() {
                    let x = g * group + j;
                    let a = w.forward_z(r2c.as_ref(), input, x, [ey, ez], nzc);
                    transpose(a, nzc, ey, nzc, b, row);
                    if !along_y {
                        continue;
                    }
                    if ey < ny {
                        for kz in 0..nzc {
                            b[kz * ny + ey..(kz + 1) * ny].fill(ZERO);
                        }
                    }
                    fft_y.process_with_scratch(b, &mut w.scratch);
                }
            });
    }

    /// Gathers the plane `kz` of `b` (x below `ex`, zero beyond) into `c = [y][x]`.
    fn gather_plane(
        b: &[Complex32],
        [nx, ny, nzc]: [usize; 3],
        ex: usize,
        kz: usize,
        c: &mut [Complex32],
    ) {
        transpose(&b[kz * ny..], nzc * ny, ex, ny, c, nx);
        if ex < nx {
            for line in c.chunks_exact_mut(nx) {
                line[ex..].fill(ZERO);
            }
        }
    }

    /// The cyclic convolution of the `extent_in` block `input` (zero elsewhere) with the
    /// kernel whose unnormalised spectrum is the real `table` (`[kz][ky][kx]`, including
    /// the 1/Ntot of the inverse; for a padded transform that of `padded_table`): writes the
    /// `extent_out` block at the origin into `output` (x-major). Returns the time of each
    /// phase; pass B interleaves the x transforms with the multiplication, and its wall
    /// time is shared out among the phases in proportion to the time its threads spent
    /// in each.
    pub fn convolve(
        &mut self,
        input: &[f32],
        extent_in: [usize; 3],
        table: &[f32],
        output: &mut [f32],
        extent_out: [usize; 3],
    ) -> PoissonTimes {
        if self.half.is_some() {
            return self.convolve_padded(input, extent_in, table, output, extent_out);
        }
        let [nx, ny, nz] = self.n;
        let [ox, oy, oz] = extent_out;
        assert!(ox <= nx && oy <= ny && oz <= nz && output.len() == ox * oy * oz);
        assert_eq!(table.len(), self.spectrum_len());
        let nzc = self.nzc;
        let ex = extent_in[0];
        let t0 = Instant::now();
        self.forward_zy(input, extent_in, ny, true);
        let t1 = Instant::now();

        // Pass B, per kz-plane.
        if self.d.len() < nzc * ox * ny {
            self.d = huge_zeroed(nzc * ox * ny);
        }
        let clock = PassClock::default();
        let group = group_len(nzc);
        self.ensure_work(nzc.div_ceil(group));
        let b = &self.b;
        let (fft_x, ifft_x, ifft_y) = (&self.fft_x, &self.ifft_x, &self.ifft_y);
        self.d[..nzc * ox * ny]
            .par_chunks_mut(group * ox * ny)
            .zip(table.par_chunks(group * nx * ny))
            .zip(self.work.par_iter_mut())
            .enumerate()
            .for_each(|(g, ((planes, greens), w))| {
                let (c, scratch) = (&mut w.c, &mut w.scratch);
                let planes = planes.chunks_exact_mut(ox * ny);
                for (j, (d, green)) in planes.zip(greens.chunks_exact(nx * ny)).enumerate() {
                    let kz = g * group + j;
                    let s0 = Instant::now();
                    Self::gather_plane(b, [nx, ny, nzc], ex, kz, c);
                    fft_x.process_with_scratch(c, scratch);
                    let s1 = Instant::now();
                    cmul::scale(c, green);
                    let s2 = Instant::now();
                    ifft_x.process_with_scratch(c, scratch);
                    transpose(c, nx, ny, ox, d, ny);
                    ifft_y.process_with_scratch(d, scratch);
                    clock.record([s0, s1, s2, Instant::now()]);
                }
            });
        let t2 = Instant::now();
        self.inverse_z(ny, output, extent_out);
        clock.times([t0, t1, t2, Instant::now()])
    }

    /// Pass C, per x-slab of the output: blocked transpose of `d = [kz][x][y]` (rows of
    /// `row` values, x below `extent_out[0]`) to `[y][kz]`, inverse real transform along
    /// z of the wanted lines, copy of the wanted block into `output`.
    fn inverse_z(&mut self, row: usize, output: &mut [f32], extent_out: [usize; 3]) {
        let nz = self.n[2];
        let nzc = self.nzc;
        let [ox, oy, oz] = extent_out;
        let group = group_len(ox);
        self.ensure_work(ox.div_ceil(group));
        let d = &self.d;
        let c2r = &self.c2r;
        output
            .par_chunks_mut(group * oy * oz)
            .zip(self.work.par_iter_mut())
            .enumerate()
            .for_each(|(g, (slabs, w))| {
                for (j, out) in slabs.chunks_exact_mut(oy * oz).enumerate() {
                    let x = g * group + j;
                    let a = &mut w.a[..oy * nzc];
                    transpose(&d[x * row..], ox * row, nzc, oy, a, nzc);
                    for (spec, o) in a.chunks_exact_mut(nzc).zip(out.chunks_exact_mut(oz)) {
                        // The DC and Nyquist bins of a real signal's spectrum are real;
                        // the round-off imaginary parts would make realfft refuse them.
                        spec[0].im = 0.0;
                        if nz.is_multiple_of(2) {
                            spec[nzc - 1].im = 0.0;
                        }
                        let _ = c2r.process_with_scratch(spec, &mut w.line, &mut w.scratch);
                        o.copy_from_slice(&w.line[..oz]);
                    }
                }
            });
    }
}
