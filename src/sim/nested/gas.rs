//! Gas pressure on the coarse levels (`simulation.level_pressure = "flux"`): each
//! level's `[rho, u]` cells for the acoustic flux, and the fine grid's ghost shell.

use super::{Level, NestedLevels};
use crate::sim::field::Eos;
use crate::sim::particles::Particles;

/// The pressure of the gas on the coarse levels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LevelGas {
    /// The simulation's equation of state (isothermal or adiabatic).
    pub eos: Eos,
    /// The density below which the levels' gas is pressureless, in particle masses per
    /// coarse cell.
    pub floor_particles: f32,
}

impl Level {
    /// `gas` (and for the adiabatic gas `pressure`) from `all` and `momentum_all`; a
    /// cell of density below `floor` is left empty (pressureless, and a vacuum surface
    /// for its neighbours).
    pub(super) fn gas_cells(&mut self, eos: Eos, floor: f32) {
        let adiabatic = !self.pressure.is_empty();
        for (c, (g, (&rho, m))) in self
            .gas
            .iter_mut()
            .zip(self.all.iter().zip(&self.momentum_all))
            .enumerate()
        {
            *g = if rho > 0.0 && rho >= floor {
                [rho, m[0] / rho, m[1] / rho, m[2] / rho]
            } else {
                [0.0; 4]
            };
            if adiabatic {
                self.pressure[c] = eos.pressure(rho);
            }
        }
    }
}

impl NestedLevels {
    /// With level pressure, fills the fine grid's ghost shell for its pressure flux
    /// (after [`NestedLevels::solve`], before the fine field pass). The shell is the
    /// cells one inside the fine grid's outer layer (index 1 or n-2 along some axis,
    /// every index in 1 ..= n-2): the neighbours of the outermost cells of the grid's
    /// own gas. Each gets the mass and mean velocity of the particles off the grid that
    /// sit in it (nearest cell), added to what the fine deposit put there (the tails of
    /// CIC and TSC particles on the grid). So the face between the grid's gas and the
    /// gas just outside carries the pressure of both sides instead of being a vacuum
    /// surface. The fine density, and so its gravity, is left alone (that mass is on
    /// level 1), and a shell cell whose density is zero gets no field: its particles
    /// are kicked from level 1. `rows` (the EOS pass's mask of rows `x * ny + y` that
    /// may hold gas) gets the shell's rows.
    pub(crate) fn fill_ghost_shell(
        &self,
        particles: &Particles,
        gas: &mut [[f32; 4]],
        pressure: &mut [f32],
        rows: Option<&mut Vec<bool>>,
    ) {
        let Some(LevelGas { eos, .. }) = self.gas else {
            return;
        };
        let p = particles;
        let [nx, ny, nz] = self.fine.cells;
        let inv_h = 1.0 / self.fine.cell_size;
        let to_density = p.particle_mass / self.fine.cell_volume();
        // (cell, [mass density, momentum density]) of each particle in the shell, in
        // the particles' order; sorted stably by cell, so the sums have one order.
        let mut shell: Vec<(usize, [f32; 4])> = self
            .outside
            .iter()
            .filter_map(|&i| {
                let i = i as usize;
                let x = [p.x[i], p.y[i], p.z[i]];
                let s: [f32; 3] = std::array::from_fn(|d| (x[d] * inv_h).floor());
                let n = [nx, ny, nz];
                let within = (0..3).all(|d| s[d] >= 1.0 && s[d] <= (n[d] - 2) as f32);
                let on_shell = (0..3).any(|d| s[d] == 1.0 || s[d] == (n[d] - 2) as f32);
                (within && on_shell).then(|| {
                    let cell = self.fine.index(s[0] as usize, s[1] as usize, s[2] as usize);
                    let r = to_density;
                    (cell, [r, r * p.vx[i], r * p.vy[i], r * p.vz[i]])
                })
            })
            .collect();
        shell.sort_by_key(|&(cell, _)| cell);
        let mut rows = rows;
        for run in shell.chunk_by(|a, b| a.0 == b.0) {
            let cell = run[0].0;
            let g = gas[cell];
            let mut sum = [g[0], g[0] * g[1], g[0] * g[2], g[0] * g[3]];
            for (_, q) in run {
                for d in 0..4 {
                    sum[d] += q[d];
                }
            }
            let rho = sum[0];
            gas[cell] = [rho, sum[1] / rho, sum[2] / rho, sum[3] / rho];
            if matches!(eos, Eos::Adiabatic { .. }) {
                pressure[cell] = eos.pressure(rho);
            }
            if let Some(rows) = rows.as_deref_mut() {
                rows[cell / nz] = true;
            }
        }
    }
}
