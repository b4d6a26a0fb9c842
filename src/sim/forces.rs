//! The force pipeline of one step: deposit (mass, and for gas momentum) -> equation of
//! state (cell velocities, pressure, sound speed) -> Poisson solve -> grid
//! accelerations (gravity gradient plus the pressure flux, `field.rs`).

use std::time::Instant;

use rayon::prelude::*;

use super::eos_pass::EosPass;
use super::integrator::deposit_grouping;
use super::kernel::DepositArgs;
use super::{Eos, Simulation, field, ideal};

impl Simulation {
    /// Deposit, potential, grid accelerations.
    pub(super) fn compute_forces(&mut self) -> Result<(), &'static str> {
        let t = Instant::now();
        let shape = self.shape;
        let p = &self.particles;
        let pos = [p.x.as_slice(), p.y.as_slice(), p.z.as_slice()];
        let to_density = p.particle_mass / shape.cell_volume();
        let grouping = deposit_grouping(&self.sorter, self.drift_since_sort);
        let cell_mass = p.particle_mass as f64;
        let ideal_gamma = match self.eos {
            Some(Eos::Ideal { gamma }) => Some(gamma),
            _ => None,
        };
        let (max_density, thermal, max_c2) = if let Some(gamma) = ideal_gamma {
            self.ideal_gas_grid(gamma)
        } else if let Some(eos) = self.eos {
            let (vx, vy, vz) = (&p.vx, &p.vy, &p.vz);
            // The rows the last EOS pass left non-zero (taken: while the deposit runs,
            // and if it panics, no mask claims anything about the grid).
            let rows = self.gas_rows.take();
            let args = DepositArgs {
                shape: &shape,
                kind: self.kernel,
                pos,
                grouping,
                isolated: self.isolated,
                streams: &[vx, vy, vz],
            };
            self.gas_depositor.deposit_rows(
                args,
                |i| [1.0, vx[i], vy[i], vz[i]],
                rows.as_deref(),
                &mut self.gas,
            );
            let pass = EosPass {
                eos,
                to_density,
                cell_mass,
                row_len: shape.cells[2],
            };
            let slab = shape.slab_len();
            let mut rows = rows.unwrap_or_default();
            rows.resize(shape.cells[0] * shape.cells[1], false);
            let parts: Vec<(f64, f64, f64)> = self
                .gas
                .par_chunks_mut(slab)
                .zip(self.density.par_chunks_mut(slab))
                .zip(self.pressure.par_chunks_mut(slab))
                .zip(rows.par_chunks_mut(shape.cells[1]))
                .map(|(((g, d), pr), r)| pass.slab(g, d, pr, r))
                .collect();
            self.gas_rows = Some(rows);
            fold_grid_stats(&parts)
        } else {
            // The kinetic model deposits straight into the density grid.
            let density: &mut [[f32; 1]] = bytemuck::cast_slice_mut(&mut self.density);
            self.mass_depositor.deposit(
                &shape,
                self.kernel,
                pos,
                grouping,
                self.isolated,
                &[],
                |_| [to_density],
                density,
            );
            // NaN positions are caught by the particle pass; the peak density is found
            // when diagnostics ask for it.
            (f64::NAN, 0.0, 0.0)
        };
        self.times.deposit = t.elapsed();
        if max_density.is_infinite()
            || (self.eos.is_some() && !max_density.is_finite())
            || !thermal.is_finite()
        {
            return Err("density grid");
        }
        self.stats.max_density = max_density;
        self.stats.thermal = thermal;
        self.stats.max_sound_speed = max_c2.sqrt();

        if self.preset.simulation.gravity {
            self.solver.solve(&self.density, &mut self.potential);
            let pt = self.solver.times();
            self.times.fft = pt.fft;
            self.times.green = pt.green;
            self.times.inverse_fft = pt.inverse_fft;
            self.solve_levels(ideal_gamma.is_some());
        } else {
            self.potential.fill(0.0);
        }
        let t = Instant::now();
        let gas = self.eos.map(|eos| field::GasGrid {
            eos,
            cells: &self.gas,
            pressure: &self.pressure,
            surface: self.preset.simulation.surface,
            reconstruction: self.preset.simulation.reconstruction,
            limiter: self.preset.simulation.limiter,
        });
        field::compute_field(&shape, &self.potential, &self.density, gas, &mut self.field);
        if let (Some(gamma), Some(gas), Some(grids)) = (ideal_gamma, gas, &mut self.ideal) {
            let variable = self.preset.simulation.ideal_variable;
            self.stats.heating_rate =
                ideal::compute_heating(&shape, &gas, gamma, variable, &mut grids.heat);
        }
        self.times.field = t.elapsed();
        Ok(())
    }
}

impl Simulation {
    /// With coarse levels: their solve, the fine potential's share of the mass off the
    /// grid, and (with level pressure) the fine grid's ghost shell.
    fn solve_levels(&mut self, ideal: bool) {
        let Some(nested) = &mut self.nested else {
            return;
        };
        let t = Instant::now();
        // The isothermal and adiabatic gas's cells ([rho, u]; empty for the kinetic
        // model, and the ideal gas is pressureless on the levels).
        let gas = (self.eos.is_some() && !ideal).then_some(self.gas.as_slice());
        nested.solve(&self.density, gas, &self.particles, &mut self.potential);
        if gas.is_some() {
            nested.fill_ghost_shell(
                &self.particles,
                &mut self.gas,
                &mut self.pressure,
                self.gas_rows.as_mut(),
            );
        }
        self.times.levels = t.elapsed();
    }
}

fn fold_grid_stats(parts: &[(f64, f64, f64)]) -> (f64, f64, f64) {
    let mut out = (0.0f64, 0.0f64, 0.0f64);
    for &(m, t, c) in parts {
        out.0 = if m.is_nan() || out.0.is_nan() {
            f64::NAN
        } else {
            out.0.max(m)
        };
        out.1 += t;
        out.2 = out.2.max(c);
    }
    out
}
