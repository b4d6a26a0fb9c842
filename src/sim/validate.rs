//! Range checks of a preset: every value against its allowed range, before any work
//! starts.

use super::config::{GridCells, InitialKind, MAX_GRID, MAX_PARTICLES, Model, Preset};
use super::error::ConfigError;
use super::initial_ideal::TUBE_CROSS;

impl Preset {
    /// Checks every value against its allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_grid()?;
        self.validate_simulation_values()?;
        self.validate_levels()?;
        self.validate_initial()
    }

    /// The error naming `key`, its `value` and what is `allowed`.
    fn range_error(&self, key: &str, value: String, allowed: &str) -> ConfigError {
        ConfigError::Range {
            source_name: self.source_name.clone(),
            key: key.into(),
            value,
            allowed: allowed.into(),
        }
    }

    /// `Ok` where `ok` holds and `v` is finite, else [`Self::range_error`].
    fn check_value(&self, key: &str, v: f64, ok: bool, allowed: &str) -> Result<(), ConfigError> {
        if ok && v.is_finite() {
            Ok(())
        } else {
            Err(self.range_error(key, v.to_string(), allowed))
        }
    }

    /// `simulation.grid`: even cell counts, 2 ..= [`MAX_GRID`].
    fn validate_grid(&self) -> Result<(), ConfigError> {
        match self.simulation.grid {
            GridCells::Cube(n) => {
                if !(2..=MAX_GRID).contains(&n) || n % 2 != 0 {
                    return Err(self.range_error(
                        "simulation.grid",
                        n.to_string(),
                        "an even number of cells per side, 2 ..= 1024",
                    ));
                }
            }
            GridCells::Cells(c) => {
                if c.iter()
                    .any(|&n| !(2..=MAX_GRID).contains(&n) || n % 2 != 0)
                {
                    return Err(self.range_error(
                        "simulation.grid",
                        format!("{c:?}"),
                        "even numbers of cells, 2 ..= 1024 on each side",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The `[simulation]` numbers other than the grid and the levels.
    fn validate_simulation_values(&self) -> Result<(), ConfigError> {
        let s = &self.simulation;
        let check =
            |key: &str, v: f64, ok: bool, allowed: &str| self.check_value(key, v, ok, allowed);
        if !(1..=MAX_PARTICLES).contains(&s.particles) {
            return Err(self.range_error(
                "simulation.particles",
                s.particles.to_string(),
                "1 ..= 100000000",
            ));
        }
        check(
            "simulation.box_size",
            s.box_size,
            s.box_size > 0.0 && s.box_size <= 1e6,
            "0 < box_size <= 1e6",
        )?;
        check(
            "simulation.cfl",
            s.cfl,
            s.cfl > 0.0 && s.cfl < 1.0,
            "0 < cfl < 1",
        )?;
        check(
            "simulation.max_time_step",
            s.max_time_step,
            s.max_time_step >= 0.0,
            ">= 0 (0 = no limit)",
        )?;
        check(
            "simulation.temperature",
            s.temperature,
            (0.0..=1e6).contains(&s.temperature),
            "0 ..= 1e6",
        )?;
        check(
            "simulation.gamma",
            s.gamma,
            s.gamma > 1.0 && s.gamma <= 5.0,
            "1 < gamma <= 5",
        )?;
        check(
            "simulation.entropy",
            s.entropy,
            (0.0..=1e6).contains(&s.entropy),
            "0 ..= 1e6",
        )?;
        check(
            "simulation.t_end",
            s.t_end,
            s.t_end > 0.0 && s.t_end <= 1e6,
            "0 < t_end <= 1e6",
        )?;
        check(
            "simulation.relaxation",
            s.relaxation,
            (0.0..=100.0).contains(&s.relaxation),
            "0 ..= 100 (0 = off)",
        )?;
        if s.seed < 0 {
            return Err(self.range_error("simulation.seed", s.seed.to_string(), ">= 0"));
        }
        if !(0..=1_000_000).contains(&s.sort_every) {
            return Err(self.range_error(
                "simulation.sort_every",
                s.sort_every.to_string(),
                "0 ..= 1000000 (0 = only when needed)",
            ));
        }
        Ok(())
    }

    /// The `[initial]` values, by kind of initial condition.
    fn validate_initial(&self) -> Result<(), ConfigError> {
        let i = &self.initial;
        let check =
            |key: &str, v: f64, ok: bool, allowed: &str| self.check_value(key, v, ok, allowed);
        check(
            "initial.mass",
            i.mass,
            i.mass > 0.0 && i.mass <= 1e6,
            "0 < mass <= 1e6",
        )?;
        check(
            "initial.dispersion",
            i.dispersion,
            (0.0..=10.0).contains(&i.dispersion),
            "0 ..= 10",
        )?;
        match i.kind {
            InitialKind::RotatingSphere | InitialKind::ColdSphere => {
                let fit = self.half_smallest_side();
                check(
                    "initial.radius",
                    i.radius,
                    i.radius > 0.0 && i.radius < fit,
                    &format!("0 < radius < {fit} (half the smallest box side)"),
                )
            }
            InitialKind::PlaneWave => self.validate_plane_wave(),
            InitialKind::ShockTube | InitialKind::Sedov => self.validate_ideal_initial(),
        }
    }

    /// Half the smallest box side: the largest sphere that fits.
    fn half_smallest_side(&self) -> f64 {
        self.box_lengths()
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
            / 2.0
    }

    /// A particle count that fills `cells` as a lattice of m^3 per cell, else the error
    /// naming `what` (the initial condition that needs it).
    fn check_lattice(&self, what: &str) -> Result<(), ConfigError> {
        let particles = self.simulation.particles;
        let cells: i64 = self.simulation.grid.sides().iter().product();
        let m = (particles as f64 / cells as f64).cbrt().round() as i64;
        if m < 1 || m * m * m * cells != particles {
            return Err(self.range_error(
                "simulation.particles",
                particles.to_string(),
                &format!(
                    "for {what}, a lattice: cells ({cells}) x m^3 for an integer m >= 1, e.g. {}",
                    cells * 8
                ),
            ));
        }
        Ok(())
    }

    /// A plane wave: density, amplitude, a whole number of wavelengths along x and a
    /// lattice of particles.
    fn validate_plane_wave(&self) -> Result<(), ConfigError> {
        let i = &self.initial;
        let check =
            |key: &str, v: f64, ok: bool, allowed: &str| self.check_value(key, v, ok, allowed);
        check(
            "initial.density",
            i.density,
            i.density > 0.0 && i.density <= 1e9,
            "0 < density <= 1e9",
        )?;
        check(
            "initial.amplitude",
            i.amplitude,
            (0.0..=0.5).contains(&i.amplitude),
            "0 ..= 0.5",
        )?;
        let lx = self.box_lengths()[0];
        let waves = lx / self.wavelength();
        check(
            "initial.wavelength",
            i.wavelength,
            i.wavelength >= 0.0
                && (waves - waves.round()).abs() < 1e-9 * waves.max(1.0)
                && waves.round() >= 1.0,
            &format!(
                "box length along x ({lx}) divided by an integer >= 1, or 0 for the box length"
            ),
        )?;
        self.check_lattice("a plane wave")
    }

    /// The shock tube and the Sedov blast: the ideal gas, positive states, and their
    /// particle layouts.
    fn validate_ideal_initial(&self) -> Result<(), ConfigError> {
        let (s, i) = (&self.simulation, &self.initial);
        if s.model != Model::Ideal {
            return Err(self.range_error(
                "simulation.model",
                format!("{:?}", s.model).to_lowercase(),
                &format!(
                    "\"ideal\" for initial.kind = \"{}\" (it needs each particle's entropy)",
                    if i.kind == InitialKind::Sedov {
                        "sedov"
                    } else {
                        "shock_tube"
                    }
                ),
            ));
        }
        let positive =
            |key: &str, v: f64| self.check_value(key, v, v > 0.0 && v <= 1e9, "0 < value <= 1e9");
        positive("initial.density", i.density)?;
        positive("initial.pressure", i.pressure)?;
        if i.kind == InitialKind::ShockTube {
            positive("initial.density_right", i.density_right)?;
            positive("initial.pressure_right", i.pressure_right)?;
            let [_, ny, nz] = self.grid_cells();
            let cross = (ny * nz * TUBE_CROSS * TUBE_CROSS) as i64;
            if s.particles % cross != 0 || s.particles < 8 * cross {
                return Err(self.range_error(
                    "simulation.particles",
                    s.particles.to_string(),
                    &format!(
                        "for a shock tube, layers of {TUBE_CROSS} x {TUBE_CROSS} per cell \
                         cross-section: a multiple of {cross} (ny nz {}), at least {}",
                        TUBE_CROSS * TUBE_CROSS,
                        8 * cross
                    ),
                ));
            }
            return Ok(());
        }
        positive("initial.energy", i.energy)?;
        let fit = self.half_smallest_side();
        self.check_value(
            "initial.radius",
            i.radius,
            i.radius >= self.cell_size() && i.radius < fit,
            &format!(
                "one cell ({}) <= radius < {fit} (half the smallest box side)",
                self.cell_size()
            ),
        )?;
        self.check_lattice("the Sedov blast")
    }

    /// `simulation.levels`: 0 ..= 5; with isolated gravity (where the levels apply) a
    /// cubic grid and a valid `level_grid` ([`Preset::level_cells`]).
    fn validate_levels(&self) -> Result<(), ConfigError> {
        let s = &self.simulation;
        let refuse =
            |key: &str, value: String, allowed: String| self.range_error(key, value, &allowed);
        let max = super::nested::MAX_LEVELS as i64;
        if !(0..=max).contains(&s.levels) {
            return Err(refuse(
                "simulation.levels",
                s.levels.to_string(),
                format!("0 ..= {max} (0 = no coarse levels)"),
            ));
        }
        if !(0.0..=1e3).contains(&s.level_floor) {
            return Err(refuse(
                "simulation.level_floor",
                s.level_floor.to_string(),
                "0 ..= 1000 (particle masses per coarse cell)".into(),
            ));
        }
        if !self.uses_levels() {
            return Ok(());
        }
        let cells = self.grid_cells();
        let n = cells[0] as i64;
        if cells[0] != cells[1] || cells[0] != cells[2] {
            return Err(refuse(
                "simulation.levels",
                s.levels.to_string(),
                format!("0 for the grid {cells:?}: coarse levels need a cubic grid"),
            ));
        }
        let c = s.level_grid;
        let valid = |c: i64| c >= 16 && c % 4 == 0 && c <= 2 * n && (2 * n) % c == 0;
        if c != 0 && !valid(c) {
            return Err(refuse(
                "simulation.level_grid",
                c.to_string(),
                format!(
                    "0 (automatic) or a multiple of 4 in 16 ..= {} that divides {}",
                    2 * n,
                    2 * n
                ),
            ));
        }
        if c == 0 && self.level_cells() == 0 {
            return Err(refuse(
                "simulation.levels",
                s.levels.to_string(),
                format!(
                    "0 for grid = {n}: no level_grid fits (a multiple of 4, at least 16, dividing {})",
                    2 * n
                ),
            ));
        }
        Ok(())
    }
}
