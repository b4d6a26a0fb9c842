#![allow(dead_code)]
//! The Poisson solvers as they were before issue 16 (a verbatim copy of
//! src/sim/poisson.rs at e2b155a), kept as the baseline of the bench.
//! Poisson solvers: Laplacian(Phi) = 4 pi G rho.
//!
//! [`PoissonSolver`] is the seam for boundary conditions:
//! - [`PeriodicFftSolver`]: the paper's periodic box, by real-to-complex FFT with the
//!   Green's function of eq. (6) (sign corrected, see `docs/method.md`) or the continuum
//!   -4 pi G / k^2. The mean density does not gravitate.
//! - [`IsolatedFftSolver`]: an isolated system in vacuum, by the zero-padding method of
//!   Hockney & Eastwood: the density is embedded in a doubled grid of zeros and
//!   convolved with the free-space Green's function -G/r sampled on the doubled grid.
//!
//! Both share [`Fft3`], the parallel 3D real-to-complex transform.

use std::f64::consts::PI;
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

use vplanet::sim::GridShape;
use vplanet::sim::PoissonSolver;
use vplanet::sim::config::GreenKind;
use vplanet::sim::poisson::PoissonTimes;

/// A 3D real-to-complex FFT of an `n[0] x n[1] x n[2]` grid (x-major), parallel over
/// slabs, with reusable buffers (no allocation per transform).
///
/// The input may be a smaller block at the origin (zero elsewhere) and the output may be
/// restricted to such a block: the zero lines are not transformed, which is what makes
/// the zero-padded isolated solver cost about 4x, not 8x, a periodic solve.
///
/// Spectrum layout: `[kz][ky][kx]` with `kz < n[2]/2 + 1` (kx fastest). Intermediate
/// layouts: `a = [x][y][kz]` (after the transform along z), `b = [x][kz][y]` (lines along
/// y contiguous), and on the way back `b = [kz][x][y]`. Every transpose is done per slab,
/// in cache.
pub struct Fft3 {
    n: [usize; 3],
    nzc: usize,
    r2c: Arc<dyn RealToComplex<f32>>,
    c2r: Arc<dyn ComplexToReal<f32>>,
    fft_x: Arc<dyn Fft<f32>>,
    fft_y: Arc<dyn Fft<f32>>,
    ifft_x: Arc<dyn Fft<f32>>,
    ifft_y: Arc<dyn Fft<f32>>,
    a: Vec<Complex32>,
    b: Vec<Complex32>,
    c: Vec<Complex32>,
}

impl Fft3 {
    /// Plans the transforms of an `n` grid.
    pub fn new(n: [usize; 3]) -> Self {
        let [nx, ny, nz] = n;
        let nzc = nz / 2 + 1;
        let mut rp = RealFftPlanner::<f32>::new();
        let mut cp = FftPlanner::<f32>::new();
        let zero = Complex32::new(0.0, 0.0);
        Self {
            n,
            nzc,
            r2c: rp.plan_fft_forward(nz),
            c2r: rp.plan_fft_inverse(nz),
            fft_x: cp.plan_fft_forward(nx),
            fft_y: cp.plan_fft_forward(ny),
            ifft_x: cp.plan_fft_inverse(nx),
            ifft_y: cp.plan_fft_inverse(ny),
            a: vec![zero; nx * ny * nzc],
            b: vec![zero; nx * ny * nzc],
            c: vec![zero; nx * ny * nzc],
        }
    }

    /// Number of complex modes in the spectrum.
    pub fn spectrum_len(&self) -> usize {
        self.c.len()
    }

    /// The spectrum of the last forward transform, `[kz][ky][kx]`.
    pub fn spectrum(&self) -> &[Complex32] {
        &self.c
    }

    /// Mutable spectrum (multiply by a Green's function between forward and inverse).
    pub fn spectrum_mut(&mut self) -> &mut [Complex32] {
        &mut self.c
    }

    /// Unnormalised forward transform of `input`, an `extent`-shaped x-major block placed
    /// at the origin of the grid (zero elsewhere).
    pub fn forward(&mut self, input: &[f32], extent: [usize; 3]) {
        let [nx, ny, nz] = self.n;
        let [ex, ey, ez] = extent;
        debug_assert!(ex <= nx && ey <= ny && ez <= nz && input.len() == ex * ey * ez);
        let nzc = self.nzc;
        let zero = Complex32::new(0.0, 0.0);

        // 1. Real transform along z of the non-zero lines, then per x-slab transpose to
        //    [kz][y] and transform along y. Slabs x >= ex are all zero: skipped.
        let r2c = &self.r2c;
        let fft_y = &self.fft_y;
        self.a
            .par_chunks_mut(ny * nzc)
            .zip(self.b.par_chunks_mut(ny * nzc))
            .take(ex)
            .enumerate()
            .for_each_init(
                || {
                    (
                        vec![0.0f32; nz],
                        vec![zero; r2c.get_scratch_len()],
                        vec![zero; fft_y.get_inplace_scratch_len()],
                    )
                },
                |(line, scratch, yscratch), (x, (a, b))| {
                    for (y, out) in a.chunks_mut(nzc).enumerate() {
                        if y >= ey {
                            out.fill(zero);
                            continue;
                        }
                        let row = (x * ey + y) * ez;
                        line[..ez].copy_from_slice(&input[row..row + ez]);
                        line[ez..].fill(0.0);
                        // Lengths match by construction; realfft fails only on a mismatch.
                        let _ = r2c.process_with_scratch(line, out, scratch);
                    }
                    for y in 0..ny {
                        for kz in 0..nzc {
                            b[kz * ny + y] = a[y * nzc + kz];
                        }
                    }
                    fft_y.process_with_scratch(b, yscratch);
                },
            );

        // 2. Gather lines along x per kz: c[kz][y][x] = b[x][kz][y]; transform x.
        let b = &self.b;
        let fft_x = &self.fft_x;
        self.c.par_chunks_mut(ny * nx).enumerate().for_each_init(
            || vec![zero; fft_x.get_inplace_scratch_len()],
            |scratch, (kz, c)| {
                for x in 0..ex {
                    let row = &b[(x * nzc + kz) * ny..(x * nzc + kz + 1) * ny];
                    for (y, v) in row.iter().enumerate() {
                        c[y * nx + x] = *v;
                    }
                }
                if ex < nx {
                    for line in c.chunks_mut(nx) {
                        line[ex..].fill(zero);
                    }
                }
                fft_x.process_with_scratch(c, scratch);
            },
        );
    }

    /// Unnormalised inverse transform of the spectrum (which it destroys); writes the
    /// `extent`-shaped block at the origin into `output` (x-major).
    pub fn inverse(&mut self, output: &mut [f32], extent: [usize; 3]) {
        let [nx, ny, nz] = self.n;
        let [ox, oy, oz] = extent;
        debug_assert!(ox <= nx && oy <= ny && oz <= nz && output.len() == ox * oy * oz);
        let nzc = self.nzc;
        let zero = Complex32::new(0.0, 0.0);

        // 3. Inverse along x, transpose per kz to [x][y] (rows x < ox only), inverse y.
        let ifft_x = &self.ifft_x;
        let ifft_y = &self.ifft_y;
        self.c
            .par_chunks_mut(ny * nx)
            .zip(self.b.par_chunks_mut(nx * ny))
            .for_each_init(
                || {
                    let len = ifft_x
                        .get_inplace_scratch_len()
                        .max(ifft_y.get_inplace_scratch_len());
                    vec![zero; len]
                },
                |scratch, (c, bt)| {
                    ifft_x.process_with_scratch(c, scratch);
                    for y in 0..ny {
                        for x in 0..ox {
                            bt[x * ny + y] = c[y * nx + x];
                        }
                    }
                    ifft_y.process_with_scratch(&mut bt[..ox * ny], scratch);
                },
            );

        // 4. a[x][y][kz] = b[kz][x][y]; inverse real transform along z (lines y < oy).
        let bt = &self.b;
        let c2r = &self.c2r;
        self.a
            .par_chunks_mut(ny * nzc)
            .zip(output.par_chunks_mut(oy * oz))
            .enumerate()
            .for_each_init(
                || (vec![zero; c2r.get_scratch_len()], vec![0.0f32; nz]),
                |(scratch, line), (x, (a, out))| {
                    for kz in 0..nzc {
                        let row = &bt[(kz * nx + x) * ny..(kz * nx + x) * ny + oy];
                        for (y, v) in row.iter().enumerate() {
                            a[y * nzc + kz] = *v;
                        }
                    }
                    for (y, spec) in a.chunks_mut(nzc).take(oy).enumerate() {
                        // The DC and Nyquist bins of a real signal's spectrum are real; the
                        // round-off imaginary parts would make realfft refuse the input.
                        spec[0].im = 0.0;
                        if nz % 2 == 0 {
                            spec[nzc - 1].im = 0.0;
                        }
                        let _ = c2r.process_with_scratch(spec, line, scratch);
                        out[y * oz..(y + 1) * oz].copy_from_slice(&line[..oz]);
                    }
                },
            );
    }

    /// Multiplies the spectrum by a real table of the same layout.
    pub fn multiply(&mut self, table: &[f32]) {
        let plane = self.n[0] * self.n[1];
        self.c
            .par_chunks_mut(plane)
            .zip(table.par_chunks(plane))
            .for_each(|(c, g)| {
                for (v, &m) in c.iter_mut().zip(g) {
                    *v *= m;
                }
            });
    }
}

/// The convolution both solvers are: forward FFT, multiply by a Green's function table
/// computed once (spectrum layout), inverse FFT; with the timings of the last run.
struct GreenConvolution {
    /// The simulation grid (the FFT grid may be larger: zero padding).
    extent: [usize; 3],
    fft: Fft3,
    table: Vec<f32>,
    times: PoissonTimes,
}

impl GreenConvolution {
    /// Forward, multiply, inverse; records the timings.
    fn run(&mut self, input: &[f32], output: &mut [f32]) {
        let t0 = Instant::now();
        self.fft.forward(input, self.extent);
        let t1 = Instant::now();
        self.fft.multiply(&self.table);
        let t2 = Instant::now();
        self.fft.inverse(output, self.extent);
        self.times = PoissonTimes {
            fft: t1 - t0,
            green: t2 - t1,
            inverse_fft: t2.elapsed(),
        };
    }
}

/// Periodic FFT solver: Laplacian(Phi) = 4 pi G (rho - mean rho) on the periodic grid.
pub struct PeriodicFftSolver {
    /// Per-axis factors of the Green's function (see `green_at`).
    axis: [Vec<f64>; 3],
    green: GreenKind,
    /// -(2/3) pi G h^2 / Ntot (paper27) or -4 pi G / Ntot (continuous).
    scale: f64,
    /// The transforms, with the multiplier of every mode (computed once).
    convolution: GreenConvolution,
}

impl PeriodicFftSolver {
    /// Plans the transforms for `shape` with gravitational constant `g`.
    pub fn new(shape: GridShape, green: GreenKind, g: f64) -> Self {
        let [nx, ny, nz] = shape.cells;
        let nzc = nz / 2 + 1;
        let h = shape.cell_size as f64;
        let ntot = shape.len() as f64;
        let axis = std::array::from_fn(|d| {
            let n = shape.cells[d];
            let len = if d == 2 { nzc } else { n };
            (0..len)
                .map(|p| match green {
                    GreenKind::Paper27 => {
                        let s = (PI * p as f64 / n as f64).sin().powi(2);
                        1.0 - 2.0 / 3.0 * s
                    }
                    GreenKind::Continuous => {
                        let signed = if p <= n / 2 {
                            p as f64
                        } else {
                            p as f64 - n as f64
                        };
                        let k = 2.0 * PI * signed / (n as f64 * h);
                        k * k
                    }
                })
                .collect()
        });
        let scale = match green {
            GreenKind::Paper27 => -(2.0 / 3.0) * PI * g * h * h / ntot,
            GreenKind::Continuous => -4.0 * PI * g / ntot,
        };
        let mut solver = Self {
            axis,
            green,
            scale,
            convolution: GreenConvolution {
                extent: shape.cells,
                fft: Fft3::new(shape.cells),
                table: Vec::new(),
                times: PoissonTimes::default(),
            },
        };
        let mut table = Vec::with_capacity(nzc * ny * nx);
        for kz in 0..nzc {
            for ky in 0..ny {
                for kx in 0..nx {
                    table.push(solver.green_at(kx, ky, kz) as f32);
                }
            }
        }
        solver.convolution.table = table;
        solver
    }

    /// The Green's function multiplier (including 1/Ntot) of mode (p, q, r), r < nzc.
    pub fn green_at(&self, p: usize, q: usize, r: usize) -> f64 {
        if p == 0 && q == 0 && r == 0 {
            return 0.0;
        }
        let [ax, ay, az] = &self.axis;
        match self.green {
            GreenKind::Paper27 => self.scale / (1.0 - ax[p] * ay[q] * az[r]),
            GreenKind::Continuous => self.scale / (ax[p] + ay[q] + az[r]),
        }
    }
}

impl PoissonSolver for PeriodicFftSolver {
    fn solve(&mut self, density: &[f32], potential: &mut [f32]) {
        self.convolution.run(density, potential);
    }

    fn times(&self) -> PoissonTimes {
        self.convolution.times
    }

    fn name(&self) -> &'static str {
        "periodic FFT"
    }
}

/// Mean of 1/r over a unit cube centred on the origin: the potential at the centre of a
/// uniform cube of side h and mass m is -G m * CUBE_SELF_POTENTIAL / h.
pub const CUBE_SELF_POTENTIAL: f64 = 2.380_077_3;

/// Isolated (vacuum) boundaries by zero padding (Hockney & Eastwood): the density is
/// embedded in a `2n` grid of zeros and convolved with G(r) = -G / r sampled at the cell
/// separations of the doubled grid (its periodic images are then never closer than the
/// far side of the box). At r = 0 the cell's own term is the potential at the centre of
/// a uniform cube, -G m 2.3801 / h. The transform of G is computed once per grid.
pub struct IsolatedFftSolver {
    /// The doubled-grid transforms, with the transformed Green's function times
    /// h^3 / (8 Ntot) as the table.
    convolution: GreenConvolution,
}

impl IsolatedFftSolver {
    /// Plans the doubled-grid transforms for `shape` and transforms the Green's function.
    pub fn new(shape: GridShape, g: f64) -> Self {
        let padded = shape.cells.map(|n| 2 * n);
        let [px, py, pz] = padded;
        let h = shape.cell_size as f64;
        let mut fft = Fft3::new(padded);
        let sep = |i: usize, n: usize| i.min(n - i) as f64;
        let mut kernel = vec![0.0f32; px * py * pz];
        kernel
            .par_chunks_mut(py * pz)
            .enumerate()
            .for_each(|(i, slab)| {
                let dx = sep(i, px);
                for j in 0..py {
                    let dy = sep(j, py);
                    for k in 0..pz {
                        let dz = sep(k, pz);
                        let r = (dx * dx + dy * dy + dz * dz).sqrt();
                        let inv = if r == 0.0 {
                            CUBE_SELF_POTENTIAL
                        } else {
                            1.0 / r
                        };
                        slab[j * pz + k] = (-g * inv / h) as f32;
                    }
                }
            });
        fft.forward(&kernel, padded);
        // G is real and even, so its transform is real; fold in the cell volume (the
        // density is a mass per h^3) and the 1/Ntot of the unnormalised inverse.
        let scale = h * h * h / (px * py * pz) as f64;
        let table = fft
            .spectrum()
            .par_iter()
            .map(|c| (c.re as f64 * scale) as f32)
            .collect();
        Self {
            convolution: GreenConvolution {
                extent: shape.cells,
                fft,
                table,
                times: PoissonTimes::default(),
            },
        }
    }
}

impl PoissonSolver for IsolatedFftSolver {
    fn solve(&mut self, density: &[f32], potential: &mut [f32]) {
        self.convolution.run(density, potential);
    }

    fn times(&self) -> PoissonTimes {
        self.convolution.times
    }

    fn name(&self) -> &'static str {
        "isolated FFT (zero padding)"
    }
}
