//! [`Fft3`]: the parallel 3D real-to-complex transform of the Poisson solvers, and the
//! convolution with a real Green's function table that both solvers are.
//!
//! A convolution is three passes over memory (issue 16; before it was five, with the
//! transposes scattering across whole arrays):
//! - A, per x-slab (in cache): real transform along z of the non-zero lines, blocked
//!   transpose of the slab to `[kz][y]`, transform along y. Writes `b = [x][kz][y]`.
//! - B, per kz-plane (in cache): gather the plane `[y][x]` from `b` (blocked), transform
//!   along x, multiply by the Green's function, inverse along x, scatter the rows x that
//!   are wanted to `d = [kz][x][y]`, inverse along y. The spectrum `[kz][ky][kx]` of
//!   the old layout exists only one plane at a time.
//! - C, per x-slab: blocked transpose of `d` to `[y][kz]`, inverse real transform along
//!   z of the wanted lines, copy of the wanted block into the output.
//!
//! Each line is transformed by the same rustfft/realfft plan as before, in the same
//! arithmetic, so a periodic solve gives the same bits as the old code, on any number of
//! threads (the work per line does not depend on how the lines are shared out).
//!
//! The input may be a smaller block at the origin (zero elsewhere) and the output may be
//! restricted to such a block: the zero lines are not transformed and the unwanted rows
//! are not inverted, which is what makes the zero-padded isolated solver cost about 4x,
//! not 8x, a periodic solve.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

use super::PoissonTimes;

const ZERO: Complex32 = Complex32::new(0.0, 0.0);

/// Side of the square blocks of the transposes: 8 complex f32 are one 64-byte cache line.
const BLOCK: usize = 8;

/// `dst[c * dst_stride + r] = src[r * src_stride + c]` for `r < rows`, `c < cols`, in
/// `BLOCK x BLOCK` tiles so that both sides touch whole cache lines.
fn transpose(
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

/// Nanoseconds spent in the three parts of pass B, summed over the planes (all threads).
#[derive(Default)]
struct PassClock {
    forward: AtomicU64,
    multiply: AtomicU64,
    inverse: AtomicU64,
}

impl PassClock {
    fn add(slot: &AtomicU64, from: Instant, to: Instant) {
        slot.fetch_add((to - from).as_nanos() as u64, Ordering::Relaxed);
    }
}

/// A 3D real-to-complex FFT of an `n[0] x n[1] x n[2]` grid (x-major), parallel over
/// slabs and planes, with reusable buffers (no allocation per transform after the first).
///
/// Spectrum layout (of [`Fft3::spectrum`] and of the Green's function tables):
/// `[kz][ky][kx]` with `kz < n[2]/2 + 1` (kx fastest).
pub struct Fft3 {
    n: [usize; 3],
    nzc: usize,
    r2c: Arc<dyn RealToComplex<f32>>,
    c2r: Arc<dyn ComplexToReal<f32>>,
    fft_x: Arc<dyn Fft<f32>>,
    fft_y: Arc<dyn Fft<f32>>,
    ifft_x: Arc<dyn Fft<f32>>,
    ifft_y: Arc<dyn Fft<f32>>,
    /// After pass A: `[x][kz][y]`, x below the input extent.
    b: Vec<Complex32>,
    /// After pass B: `[kz][x][y]`, x below the output extent.
    d: Vec<Complex32>,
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
            b: Vec::new(),
            d: Vec::new(),
        }
    }

    /// Whether rustfft's planner chose its AVX kernels on this CPU (the planner
    /// `FftPlanner` uses `FftPlannerAvx` exactly when this succeeds).
    pub fn uses_avx() -> bool {
        rustfft::FftPlannerAvx::<f32>::new().is_ok()
    }

    /// Number of complex modes in the spectrum.
    pub fn spectrum_len(&self) -> usize {
        self.nzc * self.n[0] * self.n[1]
    }

    /// Pass A: real transform along z and transform along y of the `extent`-shaped
    /// x-major block `input` at the origin (zero elsewhere), into `b = [x][kz][y]`.
    fn forward_zy(&mut self, input: &[f32], extent: [usize; 3]) {
        let [nx, ny, nz] = self.n;
        let [ex, ey, ez] = extent;
        assert!(ex <= nx && ey <= ny && ez <= nz && input.len() == ex * ey * ez);
        let nzc = self.nzc;
        let slab = nzc * ny;
        if self.b.len() < ex * slab {
            self.b.resize(ex * slab, ZERO);
        }
        let r2c = &self.r2c;
        let fft_y = &self.fft_y;
        self.b[..ex * slab]
            .par_chunks_mut(slab)
            .enumerate()
            .for_each_init(
                || {
                    (
                        vec![0.0f32; nz],
                        vec![ZERO; ey * nzc],
                        vec![ZERO; r2c.get_scratch_len()],
                        vec![ZERO; fft_y.get_inplace_scratch_len()],
                    )
                },
                |(line, a, scratch, yscratch), (x, b)| {
                    for (y, out) in a.chunks_exact_mut(nzc).enumerate() {
                        let row = (x * ey + y) * ez;
                        line[..ez].copy_from_slice(&input[row..row + ez]);
                        // realfft uses its input as scratch: the padding is reset per line.
                        line[ez..].fill(0.0);
                        // Lengths match by construction; realfft fails only on a mismatch.
                        let _ = r2c.process_with_scratch(line, out, scratch);
                    }
                    transpose(a, nzc, ey, nzc, b, ny);
                    if ey < ny {
                        for kz in 0..nzc {
                            b[kz * ny + ey..(kz + 1) * ny].fill(ZERO);
                        }
                    }
                    fft_y.process_with_scratch(b, yscratch);
                },
            );
    }

    /// Gathers the plane `kz` of `b` (x below `ex`, zero beyond) into `c = [y][x]`.
    fn gather_plane(b: &[Complex32], [nx, ny, nzc]: [usize; 3], ex: usize, kz: usize, c: &mut [Complex32]) {
        transpose(&b[kz * ny..], nzc * ny, ex, ny, c, nx);
        if ex < nx {
            for line in c.chunks_exact_mut(nx) {
                line[ex..].fill(ZERO);
            }
        }
    }

    /// The unnormalised spectrum (`[kz][ky][kx]`) of the `extent`-shaped x-major block
    /// `input` at the origin (zero elsewhere). Used once per grid, for Green's functions
    /// given in real space; the work buffer is released afterwards.
    pub fn spectrum(&mut self, input: &[f32], extent: [usize; 3]) -> Vec<Complex32> {
        let [nx, ny, _] = self.n;
        let nzc = self.nzc;
        self.forward_zy(input, extent);
        let mut spectrum = vec![ZERO; self.spectrum_len()];
        let b = &self.b;
        let fft_x = &self.fft_x;
        spectrum.par_chunks_mut(nx * ny).enumerate().for_each_init(
            || vec![ZERO; fft_x.get_inplace_scratch_len()],
            |scratch, (kz, c)| {
                Self::gather_plane(b, [nx, ny, nzc], extent[0], kz, c);
                fft_x.process_with_scratch(c, scratch);
            },
        );
        self.b = Vec::new();
        spectrum
    }

    /// The cyclic convolution of the `extent_in` block `input` (zero elsewhere) with the
    /// kernel whose unnormalised spectrum is the real `table` (`[kz][ky][kx]`, including
    /// the 1/Ntot of the inverse): writes the `extent_out` block at the origin into
    /// `output` (x-major). Returns the time of each phase; pass B interleaves the x
    /// transforms with the multiplication, and its wall time is shared out among the
    /// phases in proportion to the time its threads spent in each.
    pub fn convolve(
        &mut self,
        input: &[f32],
        extent_in: [usize; 3],
        table: &[f32],
        output: &mut [f32],
        extent_out: [usize; 3],
    ) -> PoissonTimes {
        let [nx, ny, nz] = self.n;
        let [ox, oy, oz] = extent_out;
        assert!(ox <= nx && oy <= ny && oz <= nz && output.len() == ox * oy * oz);
        assert_eq!(table.len(), self.spectrum_len());
        let nzc = self.nzc;
        let ex = extent_in[0];
        let t0 = Instant::now();
        self.forward_zy(input, extent_in);
        let t1 = Instant::now();

        // Pass B, per kz-plane.
        if self.d.len() < nzc * ox * ny {
            self.d.resize(nzc * ox * ny, ZERO);
        }
        let clock = PassClock::default();
        let b = &self.b;
        let (fft_x, ifft_x, ifft_y) = (&self.fft_x, &self.ifft_x, &self.ifft_y);
        self.d[..nzc * ox * ny]
            .par_chunks_mut(ox * ny)
            .zip(table.par_chunks(nx * ny))
            .enumerate()
            .for_each_init(
                || {
                    let len = fft_x
                        .get_inplace_scratch_len()
                        .max(ifft_x.get_inplace_scratch_len())
                        .max(ifft_y.get_inplace_scratch_len());
                    (vec![ZERO; nx * ny], vec![ZERO; len])
                },
                |(c, scratch), (kz, (d, green))| {
                    let s0 = Instant::now();
                    Self::gather_plane(b, [nx, ny, nzc], ex, kz, c);
                    fft_x.process_with_scratch(c, scratch);
                    let s1 = Instant::now();
                    for (v, &m) in c.iter_mut().zip(green) {
                        *v *= m;
                    }
                    let s2 = Instant::now();
                    ifft_x.process_with_scratch(c, scratch);
                    transpose(c, nx, ny, ox, d, ny);
                    ifft_y.process_with_scratch(d, scratch);
                    let s3 = Instant::now();
                    PassClock::add(&clock.forward, s0, s1);
                    PassClock::add(&clock.multiply, s1, s2);
                    PassClock::add(&clock.inverse, s2, s3);
                },
            );
        let t2 = Instant::now();

        // Pass C, per x-slab of the output.
        let d = &self.d;
        let c2r = &self.c2r;
        output.par_chunks_mut(oy * oz).enumerate().for_each_init(
            || {
                (
                    vec![ZERO; oy * nzc],
                    vec![ZERO; c2r.get_scratch_len()],
                    vec![0.0f32; nz],
                )
            },
            |(a, scratch, line), (x, out)| {
                transpose(&d[x * ny..], ox * ny, nzc, oy, a, nzc);
                for (spec, o) in a.chunks_exact_mut(nzc).zip(out.chunks_exact_mut(oz)) {
                    // The DC and Nyquist bins of a real signal's spectrum are real; the
                    // round-off imaginary parts would make realfft refuse the input.
                    spec[0].im = 0.0;
                    if nz % 2 == 0 {
                        spec[nzc - 1].im = 0.0;
                    }
                    let _ = c2r.process_with_scratch(spec, line, scratch);
                    o.copy_from_slice(&line[..oz]);
                }
            },
        );
        let t3 = Instant::now();

        let parts = [&clock.forward, &clock.multiply, &clock.inverse]
            .map(|a| a.load(Ordering::Relaxed) as f64);
        let total = parts.iter().sum::<f64>().max(1.0);
        let pass_b = (t2 - t1).as_secs_f64();
        let share = |i: usize| Duration::from_secs_f64(pass_b * parts[i] / total);
        PoissonTimes {
            fft: (t1 - t0) + share(0),
            green: share(1),
            inverse_fft: share(2) + (t3 - t2),
        }
    }
}
