//! Nested particle-mesh levels around the isolated fine grid (`simulation.levels`), so
//! that gas leaving the fine box keeps feeling gravity and keeps pulling on the cloud.
//!
//! Level 0 is the simulation grid (its cells, its pressure flux, its speed). Level k >= 1
//! is a cube of 2^k times the fine box's side, centred on it, with half the fine grid's
//! cells per axis (cell 2^(k+1) h), solved with isolated boundaries by the same
//! zero-padded FFT. A particle belongs to the finest level it is "on" (at least two cells
//! inside every face, as on the fine grid).
//!
//! The combination is the standard nested-PM one (as in zoom PM codes): the potential on
//! level k is the level's own solve of all the mass it holds, plus the potential of the
//! mass outside it, taken from the next coarser level and interpolated (trilinear) onto
//! level k's cells. Each coarse level k therefore solves twice: `all_k`, the mass on it
//! (what the particles that live there feel), and `out_k`, the mass on it that is not on
//! level k-1 (what level k-1 adds to its own solve). The finer level's mass reaches a
//! coarser level by restriction (block averages of its density), so nothing is counted
//! twice and nothing is left out. Beyond the outermost level a particle feels the
//! monopole and quadrupole of the outermost level's mass about its centre of mass
//! (a test particle: the grids do not feel it back).
//!
//! Pressure (`simulation.level_pressure = "flux"`, the default): each coarse level runs
//! the first-order acoustic flux of the fine grid on the density and momentum of all the
//! gas it holds (the finer levels' by restriction, so the gas just outside a finer level
//! is pushed by the pressure of the gas just inside it), with a vacuum surface; cells
//! holding less than `simulation.level_floor` particle masses are pressureless
//! (`docs/method.md`, "Nested grids").

use rayon::prelude::*;

mod gas;
mod multipole;
mod transfer;

pub(crate) use gas::LevelGas;
use multipole::Multipole;
use transfer::{prolong, restrict, restrict_momentum};

use super::config::{Limiter, Reconstruction, Surface};
use super::field::{self, Eos, GasGrid};
use super::grid::GridShape;
use super::kernel;
use super::particles::Particles;
use super::poisson::{IsolatedFftSolver, PoissonSolver};

/// The largest `simulation.levels`.
pub const MAX_LEVELS: usize = 5;

/// `NestedLevels::outside_level` of a particle off every level.
const BEYOND: u8 = u8::MAX;

/// Fixed runs of the off-grid particles in the levels' deposit (independent of the
/// thread count, so the sums are too).
const DEPOSIT_PARTS: usize = 4;

/// One coarse level.
struct Level {
    shape: GridShape,
    /// `1 / shape.cell_size` (the lookups run per particle).
    inv_cell: f32,
    /// Position of the level's corner in the simulation's coordinates (the fine box spans
    /// `[0, L)`).
    origin: [f32; 3],
    /// Cells of the next finer level per cell of this one, along each axis (4 for
    /// level 1, 2 beyond).
    block: usize,
    /// Index of the finer level's corner cell on this level.
    offset: [usize; 3],
    solver: IsolatedFftSolver,
    /// Density of the particles whose finest level this is.
    out: Vec<f32>,
    /// `out` plus the restriction of the finer level's `all`.
    all: Vec<f32>,
    /// Potential of `out`, plus the coarser levels' outside mass.
    potential_out: Vec<f32>,
    /// Potential of `all`, plus the coarser levels' outside mass.
    potential_all: Vec<f32>,
    /// `[a_x, a_y, a_z, Phi]` per cell: `-grad Phi` of `potential_all`, plus the
    /// pressure acceleration where the level has gas pressure.
    field: Vec<[f32; 4]>,
    /// Momentum density `rho u` of the particles whose finest level this is (empty
    /// without pressure).
    momentum_out: Vec<[f32; 3]>,
    /// `momentum_out` plus the restriction of the finer level's `momentum_all`.
    momentum_all: Vec<[f32; 3]>,
    /// `[rho, u_x, u_y, u_z]` of `all` and `momentum_all`, for the pressure flux.
    gas: Vec<[f32; 4]>,
    /// Pressure per cell (the adiabatic gas; the isothermal flux computes `T rho`).
    pressure: Vec<f32>,
}

/// The coarse levels of an isolated run.
pub(crate) struct NestedLevels {
    fine: GridShape,
    levels: Vec<Level>,
    g: f64,
    multipole: Multipole,
    /// Indices of the particles off the fine grid at the last solve (in the particles'
    /// order then, which holds until the next drift).
    outside: Vec<u32>,
    /// The level (0-based) of each of `outside` at the last solve, [`BEYOND`] off every
    /// level: found once for the deposit and the kick (the positions do not change
    /// between them).
    outside_level: Vec<u8>,
    /// Gas pressure on the coarse levels (`None`: pressureless there).
    gas: Option<LevelGas>,
}

/// Which part of the hierarchy holds a particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Home {
    /// The fine grid.
    Fine,
    /// Coarse level `k` (1-based).
    Level(usize),
    /// Off every level.
    Beyond,
}

/// Whether `s` (cell units) is at least two cells inside `[0, n)`.
#[inline(always)]
fn inside(s: f32, n: usize) -> bool {
    s >= 2.0 && s < (n - 2) as f32
}

impl Level {
    fn cell_units(&self, p: [f32; 3]) -> [f32; 3] {
        std::array::from_fn(|d| (p[d] - self.origin[d]) * self.inv_cell)
    }

    fn holds(&self, p: [f32; 3]) -> bool {
        let s = self.cell_units(p);
        (0..3).all(|d| inside(s[d], self.shape.cells[d]))
    }

    /// CIC stencil of `p` (on the level: every index in range).
    fn cic(&self, p: [f32; 3]) -> ([usize; 3], [[f32; 2]; 3]) {
        let s = self.cell_units(p);
        let mut first = [0usize; 3];
        let mut w = [[0.0f32; 2]; 3];
        for d in 0..3 {
            let t = s[d] - 0.5;
            let f = t.floor();
            let frac = t - f;
            first[d] = f as usize;
            w[d] = [1.0 - frac, frac];
        }
        (first, w)
    }
}

impl NestedLevels {
    /// `count` coarse levels of `cells` cells per axis around the cubic fine grid
    /// `fine` (`cells` a multiple of 4 that divides twice the fine grid's; checked by the
    /// preset's validation).
    pub(crate) fn new(
        fine: GridShape,
        count: usize,
        cells: usize,
        g: f64,
        gas: Option<LevelGas>,
    ) -> Self {
        let lengths = fine.box_lengths();
        let levels = (1..=count)
            .map(|k| {
                let scale = (1usize << k) as f32;
                let shape = GridShape {
                    cells: [cells; 3],
                    cell_size: lengths[0] * scale / cells as f32,
                };
                let len = shape.len();
                let gas_len = if gas.is_some() { len } else { 0 };
                let adiabatic = matches!(
                    gas,
                    Some(LevelGas {
                        eos: Eos::Adiabatic { .. },
                        ..
                    })
                );
                Level {
                    shape,
                    inv_cell: 1.0 / shape.cell_size,
                    origin: std::array::from_fn(|d| -(scale - 1.0) * 0.5 * lengths[d]),
                    block: if k == 1 { 2 * fine.cells[0] / cells } else { 2 },
                    offset: [cells / 4; 3],
                    solver: IsolatedFftSolver::new(shape, g),
                    out: vec![0.0; len],
                    all: vec![0.0; len],
                    potential_out: vec![0.0; len],
                    potential_all: vec![0.0; len],
                    field: vec![[0.0; 4]; len],
                    momentum_out: vec![[0.0; 3]; gas_len],
                    momentum_all: vec![[0.0; 3]; gas_len],
                    gas: vec![[0.0; 4]; gas_len],
                    pressure: vec![0.0; if adiabatic { len } else { 0 }],
                }
            })
            .collect();
        Self {
            fine,
            levels,
            g,
            multipole: Multipole::default(),
            outside: Vec::new(),
            outside_level: Vec::new(),
            gas,
        }
    }

    /// The finest part of the hierarchy that holds `p`.
    #[inline]
    pub(crate) fn home(&self, p: [f32; 3]) -> Home {
        if kernel::on_grid(&self.fine, p[0], p[1], p[2]) {
            return Home::Fine;
        }
        match self.levels.iter().position(|l| l.holds(p)) {
            Some(k) => Home::Level(k + 1),
            None => Home::Beyond,
        }
    }

    /// Solves every level for the fine density `fine_density` (the mass on the fine
    /// grid; `fine_gas` its `[rho, u]` cells where the levels have pressure) and the
    /// `particles` off it, and adds the potential of the mass off the fine grid to
    /// `fine_potential`.
    pub(crate) fn solve(
        &mut self,
        fine_density: &[f32],
        fine_gas: Option<&[[f32; 4]]>,
        particles: &Particles,
        fine_potential: &mut [f32],
    ) {
        let fine_gas = fine_gas.filter(|_| self.gas.is_some());
        self.deposit_outside(particles, fine_gas.is_some());
        self.restrict_all(fine_density, fine_gas);
        self.solve_levels();
        self.multipole = Multipole::of_level(self.levels.last());
        let floor = self.gas.map_or(0.0, |g| g.floor_particles) * particles.particle_mass;
        let eos = self.gas.map(|g| g.eos).filter(|_| fine_gas.is_some());
        for level in &mut self.levels {
            if let Some(eos) = eos {
                level.gas_cells(eos, floor / level.shape.cell_volume());
            }
            let gas = eos.map(|eos| GasGrid {
                eos,
                cells: &level.gas,
                pressure: &level.pressure,
                surface: Surface::Vacuum,
                reconstruction: Reconstruction::Constant,
                limiter: Limiter::VanLeer,
            });
            // The pass fills the cells that hold mass, which are every cell a particle
            // on the level reads (its own CIC deposit reaches them).
            field::compute_field(
                &level.shape,
                &level.potential_all,
                &level.all,
                gas,
                &mut level.field,
            );
        }
        // Nothing off the fine grid: no outside mass, nothing to add.
        if self.outside.is_empty() {
            return;
        }
        if let Some(first) = self.levels.first() {
            prolong(
                first,
                &first.potential_out,
                &self.fine,
                [0.0; 3],
                fine_potential,
            );
        }
    }

    /// Deposits (CIC) each particle off the fine grid on its finest level (its mass,
    /// and with `momentum` its momentum), and keeps their indices and levels. The
    /// particles are split into [`DEPOSIT_PARTS`] fixed runs, each deposited in order
    /// into its own grids (in parallel), which are then added in run order: the same
    /// sums in the same order on any number of threads.
    fn deposit_outside(&mut self, particles: &Particles, momentum: bool) {
        let p = particles;
        let pos = [p.x.as_slice(), p.y.as_slice(), p.z.as_slice()];
        let fine = self.fine;
        const CHUNK: usize = 16384;
        let levels = &self.levels;
        let parts: Vec<Vec<(u32, u8)>> = (0..pos[0].len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let r = c * CHUNK..((c + 1) * CHUNK).min(pos[0].len());
                let mut off = Vec::new();
                let (x, y, z) = (&pos[0][r.clone()], &pos[1][r.clone()], &pos[2][r.clone()]);
                for i in 0..x.len() {
                    if !kernel::on_grid(&fine, x[i], y[i], z[i]) {
                        let at = [x[i], y[i], z[i]];
                        let k = levels.iter().position(|l| l.holds(at));
                        off.push(((r.start + i) as u32, k.map_or(BEYOND, |k| k as u8)));
                    }
                }
                off
            })
            .collect();
        self.outside.clear();
        self.outside_level.clear();
        for part in parts {
            for (i, k) in part {
                self.outside.push(i);
                self.outside_level.push(k);
            }
        }
        if momentum {
            self.deposit_runs::<4>(p);
        } else {
            self.deposit_runs::<1>(p);
        }
    }

    /// The deposit of [`NestedLevels::deposit_outside`] with `C` values per cell: the
    /// density (`C = 1`), or the density and the momentum density (`C = 4`).
    fn deposit_runs<const C: usize>(&mut self, p: &Particles) {
        let run = self.outside.len().div_ceil(DEPOSIT_PARTS).max(1);
        let (outside, outside_level) = (&self.outside, &self.outside_level);
        let levels = &self.levels;
        let particle_mass = p.particle_mass;
        // Per run, per level, per cell: [rho] or [rho, rho u].
        let grids: Vec<Vec<Vec<[f32; C]>>> = outside
            .par_chunks(run)
            .zip(outside_level.par_chunks(run))
            .map(|(idx, lvl)| {
                let mut g: Vec<Vec<[f32; C]>> = levels
                    .iter()
                    .map(|l| vec![[0.0; C]; l.shape.len()])
                    .collect();
                for (&i, &k) in idx.iter().zip(lvl) {
                    if k == BEYOND {
                        continue;
                    }
                    let (i, k) = (i as usize, k as usize);
                    let level = &levels[k];
                    let grid = &mut g[k];
                    let to_density = particle_mass / level.shape.cell_volume();
                    let (first, w) = level.cic([p.x[i], p.y[i], p.z[i]]);
                    let [_, ny, nz] = level.shape.cells;
                    let v = [p.vx[i], p.vy[i], p.vz[i]];
                    for a in 0..2 {
                        for b in 0..2 {
                            for c in 0..2 {
                                let cell = ((first[0] + a) * ny + first[1] + b) * nz + first[2] + c;
                                let rho = to_density * w[0][a] * w[1][b] * w[2][c];
                                let q = &mut grid[cell];
                                q[0] += rho;
                                for d in 1..C {
                                    q[d] += rho * v[d - 1];
                                }
                            }
                        }
                    }
                }
                g
            })
            .collect();
        self.levels
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, level)| {
                level.out.fill(0.0);
                level.momentum_out.fill([0.0; 3]);
                for g in &grids {
                    for (o, q) in level.out.iter_mut().zip(&g[k]) {
                        *o += q[0];
                    }
                    if C == 4 {
                        for (m, q) in level.momentum_out.iter_mut().zip(&g[k]) {
                            for d in 0..3 {
                                m[d] += q[1 + d];
                            }
                        }
                    }
                }
            });
    }

    /// The particles off the fine grid at the last [`NestedLevels::solve`].
    pub(crate) fn outside(&self) -> &[u32] {
        &self.outside
    }

    /// `all_k = out_k + restriction of all_(k-1)` (the fine density for level 1), and
    /// with `fine_gas` the same for the momentum.
    fn restrict_all(&mut self, fine_density: &[f32], fine_gas: Option<&[[f32; 4]]>) {
        for k in 0..self.levels.len() {
            let (finer, rest) = self.levels.split_at_mut(k);
            let level = &mut rest[0];
            let (source, source_shape) = match finer.last() {
                Some(f) => (f.all.as_slice(), f.shape),
                None => (fine_density, self.fine),
            };
            level.all.copy_from_slice(&level.out);
            restrict(&source_shape, source, level);
            let Some(fine_gas) = fine_gas else {
                continue;
            };
            level.momentum_all.copy_from_slice(&level.momentum_out);
            match finer.last() {
                Some(f) => restrict_momentum(&f.shape, |c| f.momentum_all[c], level),
                None => restrict_momentum(
                    &self.fine,
                    |c| {
                        let g = fine_gas[c];
                        [g[0] * g[1], g[0] * g[2], g[0] * g[3]]
                    },
                    level,
                ),
            }
        }
    }

    /// Top down: each level's two solves, plus the potential of the mass outside it
    /// (from the coarser level's `potential_out`).
    fn solve_levels(&mut self) {
        for k in (0..self.levels.len()).rev() {
            let (head, coarser) = self.levels.split_at_mut(k + 1);
            let level = &mut head[k];
            level.solver.solve(&level.all, &mut level.potential_all);
            if level.out.iter().any(|&v| v != 0.0) {
                level.solver.solve(&level.out, &mut level.potential_out);
            } else {
                level.potential_out.fill(0.0);
            }
            if let Some(c) = coarser.first() {
                for potential in [&mut level.potential_all, &mut level.potential_out] {
                    prolong(c, &c.potential_out, &level.shape, level.origin, potential);
                }
            }
        }
    }

    /// `[a_x, a_y, a_z, Phi]` at `p` for a particle off the fine grid: CIC from its
    /// level's field, or the multipole beyond every level. Zero on the fine grid (the
    /// fine field applies there).
    pub(crate) fn field_at(&self, p: [f32; 3]) -> [f32; 4] {
        self.kick_at(p).0
    }

    /// [`NestedLevels::field_at`], and the squared acceleration the time step's
    /// acceleration condition reads, in fine cells: `|a|^2 (h / h_level)^2`, so that the
    /// condition `dt <= cfl sqrt(h / |a|)` becomes `cfl sqrt(h_level / |a|)` for a
    /// particle on a coarse level (beyond every level: the outermost level's cell). A
    /// particle moves on its own level's cells, so that is the length its kick is
    /// measured against.
    pub(crate) fn kick_at(&self, p: [f32; 3]) -> ([f32; 4], f32) {
        self.kick_in(self.home(p), p)
    }

    /// [`NestedLevels::kick_at`] for the `n`-th particle off the grid at the last solve
    /// (at `p`, its position then), from the level the deposit found for it.
    pub(crate) fn kick_of(&self, n: usize, p: [f32; 3]) -> ([f32; 4], f32) {
        let home = match self.outside_level[n] {
            BEYOND => Home::Beyond,
            k => Home::Level(k as usize + 1),
        };
        self.kick_in(home, p)
    }

    fn kick_in(&self, home: Home, p: [f32; 3]) -> ([f32; 4], f32) {
        let scaled = |f: [f32; 4], level: &Level| {
            let s = self.fine.cell_size / level.shape.cell_size;
            (f, (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) * s * s)
        };
        match home {
            Home::Fine => ([0.0; 4], 0.0),
            Home::Beyond => match self.levels.last() {
                Some(outermost) => scaled(self.multipole.field_at(self.g, p), outermost),
                None => ([0.0; 4], 0.0),
            },
            Home::Level(k) => {
                let level = &self.levels[k - 1];
                let (first, w) = level.cic(p);
                let [_, ny, nz] = level.shape.cells;
                let mut f = [0.0f32; 4];
                for a in 0..2 {
                    for b in 0..2 {
                        for c in 0..2 {
                            let cell = ((first[0] + a) * ny + first[1] + b) * nz + first[2] + c;
                            let wt = w[0][a] * w[1][b] * w[2][c];
                            for (q, v) in f.iter_mut().zip(level.field[cell]) {
                                *q += wt * v;
                            }
                        }
                    }
                }
                scaled(f, level)
            }
        }
    }

    /// The density of the cell that holds `p` on its level; beyond every level, that of
    /// one particle of mass `particle_mass` in an outermost level's cell (the least it
    /// would put there: it is drawn, as a faint particle); 0 on the fine grid, whose own
    /// density applies.
    pub(crate) fn density_at(&self, p: [f32; 3], particle_mass: f32) -> f32 {
        match self.home(p) {
            Home::Level(k) => {
                let level = &self.levels[k - 1];
                let s = level.cell_units(p);
                let [i, j, k] = std::array::from_fn(|d| s[d] as usize);
                level.all[level.shape.index(i, j, k)]
            }
            Home::Beyond => self
                .levels
                .last()
                .map_or(0.0, |l| particle_mass / l.shape.cell_volume()),
            Home::Fine => 0.0,
        }
    }
}
