//! Poisson solvers: Laplacian(Phi) = 4 pi G (rho - mean rho).
//!
//! [`PoissonSolver`] is the seam for other boundary conditions; [`PeriodicFftSolver`]
//! is the paper's periodic solver by real-to-complex FFT with the Green's function of
//! eq. (6) (sign corrected, see `docs/method.md`) or the continuum -4 pi G / k^2.

use std::f64::consts::PI;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

use super::config::GreenKind;
use super::grid::GridShape;

/// Wall time of the parts of one solve.
#[derive(Clone, Copy, Debug, Default)]
pub struct PoissonTimes {
    /// Forward transform.
    pub fft: Duration,
    /// Multiplication by the Green's function.
    pub green: Duration,
    /// Inverse transform.
    pub inverse_fft: Duration,
}

/// A solver of the Poisson equation on the simulation grid.
pub trait PoissonSolver: Send {
    /// Writes into `potential` the solution of Laplacian(Phi) = 4 pi G (rho - mean rho) for
    /// `density` (both on the solver's grid, x-major).
    fn solve(&mut self, density: &[f32], potential: &mut [f32]);
    /// Timings of the last solve.
    fn times(&self) -> PoissonTimes;
    /// Short name for logs.
    fn name(&self) -> &'static str;
}

/// Periodic FFT solver.
///
/// Layout of the intermediate spectra (`nzc = nz/2 + 1`): `a` is `[x][y][kz]` (after the
/// real transform along z), `b` is `[x][kz][y]` (lines along y contiguous), `c` is
/// `[kz][y][x]` (lines along x contiguous). The inverse goes `c -> b' = [kz][x][y] -> a`.
/// Every transpose is done per slab, in cache, and every pass is parallel over slabs.
pub struct PeriodicFftSolver {
    shape: GridShape,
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
    /// Per-axis factors of the Green's function (see `green_at`).
    axis: [Vec<f64>; 3],
    green: GreenKind,
    /// -(2/3) pi G h^2 / Ntot (paper27) or -4 pi G / Ntot (continuous).
    scale: f64,
    /// The multiplier of every mode in the layout of `c` (`[kz][ky][kx]`), computed once.
    table: Vec<f32>,
    times: PoissonTimes,
}

impl PeriodicFftSolver {
    /// Plans the transforms for `shape` with gravitational constant `g`.
    pub fn new(shape: GridShape, green: GreenKind, g: f64) -> Self {
        let [nx, ny, nz] = shape.cells;
        let nzc = nz / 2 + 1;
        let mut rp = RealFftPlanner::<f32>::new();
        let mut cp = FftPlanner::<f32>::new();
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
        let zero = Complex32::new(0.0, 0.0);
        let mut solver = Self {
            shape,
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
            axis,
            green,
            scale,
            table: Vec::new(),
            times: PoissonTimes::default(),
        };
        let mut table = Vec::with_capacity(nzc * ny * nx);
        for kz in 0..nzc {
            for ky in 0..ny {
                for kx in 0..nx {
                    table.push(solver.green_at(kx, ky, kz) as f32);
                }
            }
        }
        solver.table = table;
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
        let [nx, ny, nz] = self.shape.cells;
        let nzc = self.nzc;
        let zero = Complex32::new(0.0, 0.0);
        let t0 = Instant::now();

        // 1. Real transform along z, then transpose each x-slab to [kz][y] and transform y.
        let r2c = &self.r2c;
        let fft_y = &self.fft_y;
        self.a
            .par_chunks_mut(ny * nzc)
            .zip(self.b.par_chunks_mut(ny * nzc))
            .zip(density.par_chunks(ny * nz))
            .for_each_init(
                || {
                    (
                        vec![0.0f32; nz],
                        vec![zero; r2c.get_scratch_len()],
                        vec![zero; fft_y.get_inplace_scratch_len()],
                    )
                },
                |(line, scratch, yscratch), ((a, b), rho)| {
                    for (y, out) in a.chunks_mut(nzc).enumerate() {
                        line.copy_from_slice(&rho[y * nz..(y + 1) * nz]);
                        // Lengths match by construction; realfft only fails on a length mismatch.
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
                for x in 0..nx {
                    let row = &b[(x * nzc + kz) * ny..(x * nzc + kz + 1) * ny];
                    for (y, v) in row.iter().enumerate() {
                        c[y * nx + x] = *v;
                    }
                }
                fft_x.process_with_scratch(c, scratch);
            },
        );
        let t1 = Instant::now();

        // 3. Multiply by the Green's function.
        self.c
            .par_chunks_mut(ny * nx)
            .zip(self.table.par_chunks(ny * nx))
            .for_each(|(plane, g)| {
                for (v, &m) in plane.iter_mut().zip(g) {
                    *v *= m;
                }
            });
        let t2 = Instant::now();

        // 4. Inverse along x, transpose per kz to [x][y], inverse along y (into b).
        let ifft_x = &self.ifft_x;
        let ifft_y = &self.ifft_y;
        self.c
            .par_chunks_mut(ny * nx)
            .zip(self.b.par_chunks_mut(nx * ny))
            .for_each_init(
                || {
                    vec![
                        zero;
                        ifft_x
                            .get_inplace_scratch_len()
                            .max(ifft_y.get_inplace_scratch_len())
                    ]
                },
                |scratch, (c, bt)| {
                    ifft_x.process_with_scratch(c, scratch);
                    for y in 0..ny {
                        for x in 0..nx {
                            bt[x * ny + y] = c[y * nx + x];
                        }
                    }
                    ifft_y.process_with_scratch(bt, scratch);
                },
            );

        // 5. a[x][y][kz] = b'[kz][x][y]; inverse real transform along z.
        let bt = &self.b;
        let c2r = &self.c2r;
        self.a
            .par_chunks_mut(ny * nzc)
            .zip(potential.par_chunks_mut(ny * nz))
            .enumerate()
            .for_each_init(
                || vec![zero; c2r.get_scratch_len()],
                |scratch, (x, (a, phi))| {
                    for kz in 0..nzc {
                        let row = &bt[(kz * nx + x) * ny..(kz * nx + x + 1) * ny];
                        for (y, v) in row.iter().enumerate() {
                            a[y * nzc + kz] = *v;
                        }
                    }
                    for (y, spec) in a.chunks_mut(nzc).enumerate() {
                        // The DC and Nyquist bins of a real signal's spectrum are real; the
                        // round-off imaginary parts would make realfft refuse the input.
                        spec[0].im = 0.0;
                        if nz % 2 == 0 {
                            spec[nzc - 1].im = 0.0;
                        }
                        let _ =
                            c2r.process_with_scratch(spec, &mut phi[y * nz..(y + 1) * nz], scratch);
                    }
                },
            );
        let t3 = Instant::now();
        self.times = PoissonTimes {
            fft: t1 - t0,
            green: t2 - t1,
            inverse_fft: t3 - t2,
        };
    }

    fn times(&self) -> PoissonTimes {
        self.times
    }

    fn name(&self) -> &'static str {
        "periodic FFT"
    }
}
