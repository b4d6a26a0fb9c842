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
use std::time::Duration;

use rayon::prelude::*;
use realfft::RealFftPlanner;

mod fft;
pub use fft::Fft3;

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
    /// Writes into `potential` the potential of `density` (both on the simulation grid,
    /// x-major), under the solver's boundary condition.
    fn solve(&mut self, density: &[f32], potential: &mut [f32]);
    /// Timings of the last solve.
    fn times(&self) -> PoissonTimes;
    /// Short name for logs.
    fn name(&self) -> &'static str;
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
        self.times = self
            .fft
            .convolve(input, self.extent, &self.table, output, self.extent);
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
        let fft = Fft3::padded(shape.cells);
        // The kernel is even in each axis (a cell separation i and 2n - i are the same
        // distance), so it is one octant of separations 0..=n and its transform one
        // octant of modes 0..=n, computed in f64 by even (cosine) line transforms.
        let m = shape.cells.map(|n| n + 1);
        let mut octant = vec![0.0f64; m[0] * m[1] * m[2]];
        octant
            .par_chunks_mut(m[1] * m[2])
            .enumerate()
            .for_each(|(i, slab)| {
                for j in 0..m[1] {
                    for k in 0..m[2] {
                        let r2 = (i * i + j * j + k * k) as f64;
                        let inv = if r2 == 0.0 {
                            CUBE_SELF_POTENTIAL
                        } else {
                            1.0 / r2.sqrt()
                        };
                        slab[j * m[2] + k] = -g * inv / h;
                    }
                }
            });
        let spectrum = even_transform(octant, m);
        // Fold in the cell volume (the density is a mass per h^3) and the 1/Ntot of the
        // unnormalised inverse.
        let scale = h * h * h / (px * py * pz) as f64;
        let table = fft
            .padded_table(|[mx, my, mz]| (spectrum[(mx * m[1] + my) * m[2] + mz] * scale) as f32);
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

/// The 3D discrete Fourier transform of a real sequence on a `2 (m - 1)` grid that is
/// even in each axis, given and returned as its octant `[0, m)` (x-major, both): along
/// each axis, every line is extended evenly to `2 (m - 1)` values and transformed by a
/// real FFT, whose output is real (up to round-off, dropped) and even. In f64, so the
/// table of the isolated solver carries one f32 rounding only.
fn even_transform(mut values: Vec<f64>, m: [usize; 3]) -> Vec<f64> {
    let mut planner = RealFftPlanner::<f64>::new();
    let mut dims = m;
    for _ in 0..3 {
        // Transform along the last axis, then rotate the axes (x, y, z) -> (y, z, x),
        // so that after three rounds every axis was transformed and the order is back.
        let len = dims[2];
        let r2c = planner.plan_fft_forward(2 * (len - 1));
        values.par_chunks_mut(len).for_each_init(
            || {
                (
                    r2c.make_input_vec(),
                    r2c.make_output_vec(),
                    r2c.make_scratch_vec(),
                )
            },
            |(line, spectrum, scratch), v| {
                // Separation i of the 2 (len - 1) ring is the octant's min(i, 2 (len - 1) - i).
                let n = line.len();
                for (i, l) in line.iter_mut().enumerate() {
                    *l = v[i.min(n - i)];
                }
                // Lengths match by construction; realfft fails only on a mismatch.
                let _ = r2c.process_with_scratch(line, spectrum, scratch);
                for (o, s) in v.iter_mut().zip(spectrum.iter()) {
                    *o = s.re;
                }
            },
        );
        let [a, b, c] = dims;
        let mut rotated = vec![0.0f64; values.len()];
        rotated
            .par_chunks_mut(c * a)
            .enumerate()
            .for_each(|(j, plane)| {
                for k in 0..c {
                    for i in 0..a {
                        plane[k * a + i] = values[(i * b + j) * c + k];
                    }
                }
            });
        values = rotated;
        dims = [b, c, a];
    }
    values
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
