//! Presets: what to simulate, read from TOML with every value range-checked.
//!
//! A preset is a TOML document with two sections, `[simulation]` and `[initial]`
//! (and an optional top-level `description`). Every key has a default (the paper's
//! test problem), unknown keys are refused, and [`Preset::validate`] checks every
//! value against its allowed range before any work starts. The built-in presets
//! (the files in `presets/`, embedded in the binary) are listed by [`builtin`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::ConfigError;

mod choices;
pub use choices::{
    Boundary, DispersionMode, GreenKind, IdealVariable, InitialKind, KernelKind, LevelPressure,
    Limiter, Model, Reconstruction, Rotation, Surface, WaveMode,
};

/// Largest grid side accepted (cells).
pub const MAX_GRID: i64 = 1024;
/// Largest particle count accepted.
pub const MAX_PARTICLES: i64 = 100_000_000;

/// Grid cells per side: one number for a cube, or `[nx, ny, nz]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum GridCells {
    /// N^3.
    Cube(i64),
    /// nx, ny, nz (one cell size h = box_size / nx for all axes).
    Cells([i64; 3]),
}

impl GridCells {
    /// The three sides (unchecked).
    pub fn sides(&self) -> [i64; 3] {
        match *self {
            GridCells::Cube(n) => [n; 3],
            GridCells::Cells(c) => c,
        }
    }
}

/// `[simulation]`: the numerical method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulationConfig {
    /// Physics (default: `isothermal`).
    pub model: Model,
    /// Cells per side, or `[nx, ny, nz]` (default: 128; allowed 2..=1024, even).
    pub grid: GridCells,
    /// Box side along x, L (code length; default: 3.2). Cell size h = L / nx; the other
    /// sides are ny h and nz h.
    pub box_size: f64,
    /// Number of particles D (default: 1,000,000; allowed 1..=100,000,000). For the
    /// plane wave it must be (cells) x m^3 for an integer m (a lattice).
    pub particles: i64,
    /// Mass assignment and force interpolation kernel (default: `ngp`, the paper's).
    pub kernel: KernelKind,
    /// Green's function (default: `paper27`).
    pub green: GreenKind,
    /// Gravity boundary (default: `periodic`, as in the paper; `isolated` for a cloud
    /// alone in vacuum; `green` then does not apply: the solver samples -G/r).
    pub boundary: Boundary,
    /// Gravity on or off (default: true; off for pure sound waves).
    pub gravity: bool,
    /// Isolated gravity only (ignored in a periodic box): coarser grids around the
    /// simulation grid, each twice the side of the one inside it, so that gas leaving the
    /// box keeps its gravity (default: 0 = none: a particle off the grid coasts; allowed
    /// 0 ..= 5, with a cubic grid; `docs/method.md`).
    pub levels: i64,
    /// Cells per side of each coarse level (default: 0 = automatic, a quarter of `grid`
    /// but at least 16: 32 for 128 cells; otherwise a multiple of 4, at least 16, that
    /// divides twice `grid`).
    pub level_grid: i64,
    /// Pressure of the gas on the coarse levels (default: `none`, pressureless off the
    /// simulation grid; `flux`: the acoustic flux on the levels too). Isothermal and
    /// adiabatic gas only; the ideal gas is pressureless there.
    pub level_pressure: LevelPressure,
    /// The density below which gas on the coarse levels is pressureless, in particle
    /// masses per coarse cell (default: 1; allowed 0 ..= 1e3): such a cell is a vacuum
    /// surface for its neighbours, so a few particles' CIC tails carry no pressure of
    /// their own (`docs/method.md`).
    pub level_floor: f64,
    /// Pressure at a face touching an empty cell (default: `vacuum`, zero; `literal`: the
    /// paper's eq. (14) with the empty side at rho = u = p = 0).
    pub surface: Surface,
    /// Face states of the pressure flux (default: `constant`, the paper's first-order
    /// flux; `linear`: limited piecewise-linear, second order).
    pub reconstruction: Reconstruction,
    /// Slope limiter of `reconstruction = "linear"` (default: `van_leer`).
    pub limiter: Limiter,
    /// Courant number (default: 0.5; allowed 0 < cfl < 1).
    pub cfl: f64,
    /// Largest allowed time step (default: 0 = no limit beyond Courant).
    pub max_time_step: f64,
    /// Isothermal temperature T = c^2 (default: 0.1; allowed 0..=1e6).
    pub temperature: f64,
    /// Adiabatic index gamma of the adiabatic and ideal models (default: 5/3; allowed
    /// 1 < gamma <= 5).
    pub gamma: f64,
    /// Adiabatic entropy constant S in p = S rho^gamma (default: 0.1; allowed 0..=1e6);
    /// the ideal model's initial A of every particle for the sphere and plane-wave
    /// set-ups.
    pub entropy: f64,
    /// End time of a run (default: 6; allowed 0 < t_end <= 1e6).
    pub t_end: f64,
    /// Seed of the PCG random stream (default: 1).
    pub seed: i64,
    /// Sort particles by cell at least every this many steps (default: 0 = only when
    /// needed: particles are also sorted whenever they have drifted too far for the
    /// deposit's slab groups, about every 3 cells of motion).
    pub sort_every: i64,
    /// Ideal gas only: rate of the relaxation of each particle's velocity towards the
    /// kernel-interpolated cell velocity, in units of `c / h` (default: 0 = off; allowed
    /// 0 ..= 100; 0 = off). The kinetic energy of the relaxed dispersion becomes the
    /// particle's heat (`docs/method.md`).
    pub relaxation: f64,
    /// Ideal gas only: what each particle carries (default: `energy`; `entropy`).
    pub ideal_variable: IdealVariable,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        Self {
            model: Model::Isothermal,
            grid: GridCells::Cube(128),
            box_size: 3.2,
            particles: 1_000_000,
            kernel: KernelKind::Ngp,
            green: GreenKind::Paper27,
            boundary: Boundary::Periodic,
            gravity: true,
            levels: 0,
            level_grid: 0,
            level_pressure: LevelPressure::None,
            level_floor: 1.0,
            surface: Surface::Vacuum,
            reconstruction: Reconstruction::Constant,
            limiter: Limiter::VanLeer,
            cfl: 0.5,
            max_time_step: 0.0,
            temperature: 0.1,
            gamma: 5.0 / 3.0,
            entropy: 0.1,
            t_end: 6.0,
            seed: 1,
            sort_every: 0,
            relaxation: 0.0,
            ideal_variable: IdealVariable::Energy,
        }
    }
}

/// `[initial]`: the initial conditions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InitialConfig {
    /// Which set-up (default: `rotating_sphere`).
    pub kind: InitialKind,
    /// Sphere radius R (default: 1; must fit in the box).
    pub radius: f64,
    /// Sphere mass M (default: 1; allowed 0 < M <= 1e6).
    pub mass: f64,
    /// Rotation (default: `keplerian`).
    pub rotation: Rotation,
    /// Velocity dispersion delta (default: 0.5; allowed 0..=10).
    pub dispersion: f64,
    /// Reading of delta (default: `absolute`).
    pub dispersion_mode: DispersionMode,
    /// Plane wave: background density rho_0 (default: 1).
    pub density: f64,
    /// Plane wave: relative density amplitude A, rho = rho_0 (1 + A cos kx) (default: 1e-3;
    /// allowed 0..=0.5).
    pub amplitude: f64,
    /// Plane wave: wavelength (default: the box length along x; the box length must be an
    /// integer multiple of it).
    pub wavelength: f64,
    /// Plane wave: velocity field (default: `traveling`).
    pub wave_mode: WaveMode,
    /// Shock tube: density of the outer (right) state (default: 0.125; allowed
    /// 0 < value <= 1e9). The inner (left) state's is `density`.
    pub density_right: f64,
    /// Shock tube: pressure of the inner (left) state; Sedov: of the background
    /// (default: 1; allowed 0 < value <= 1e9).
    pub pressure: f64,
    /// Shock tube: pressure of the outer (right) state (default: 0.1; allowed
    /// 0 < value <= 1e9).
    pub pressure_right: f64,
    /// Sedov: the explosion's energy E (default: 1; allowed 0 < E <= 1e9).
    pub energy: f64,
}

impl Default for InitialConfig {
    fn default() -> Self {
        Self {
            kind: InitialKind::RotatingSphere,
            radius: 1.0,
            mass: 1.0,
            rotation: Rotation::Keplerian,
            dispersion: 0.5,
            dispersion_mode: DispersionMode::Absolute,
            density: 1.0,
            amplitude: 1e-3,
            wavelength: 0.0,
            wave_mode: WaveMode::Traveling,
            density_right: 0.125,
            pressure: 1.0,
            pressure_right: 0.1,
            energy: 1.0,
        }
    }
}

/// A complete simulation description.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Preset {
    /// One line shown by `vplanet presets`.
    pub description: String,
    /// The numerical method.
    pub simulation: SimulationConfig,
    /// The initial conditions.
    pub initial: InitialConfig,
    /// Where the preset came from (file path or built-in name); not part of the file.
    #[serde(skip)]
    pub source_name: String,
}

impl Default for Preset {
    fn default() -> Self {
        Self {
            description: String::new(),
            simulation: SimulationConfig::default(),
            initial: InitialConfig::default(),
            source_name: "defaults".into(),
        }
    }
}

/// One built-in preset: its name and TOML text (the file in `presets/`).
#[derive(Clone, Copy, Debug)]
pub struct BuiltinPreset {
    /// Name without `.toml`.
    pub name: &'static str,
    /// The file's text.
    pub text: &'static str,
}

macro_rules! builtin_presets {
    ($($name:literal),* $(,)?) => {
        &[$(BuiltinPreset { name: $name, text: include_str!(concat!("../../presets/", $name, ".toml")) }),*]
    };
}

/// The presets embedded in the binary, in display order.
pub fn builtin() -> &'static [BuiltinPreset] {
    builtin_presets!(
        "two-arms",
        "two-arms-delta-0.1",
        "two-arms-delta-0.3",
        "two-arms-delta-0.5",
        "two-arms-delta-0.8",
        "two-arms-linear",
        "paper-delta-0.1",
        "paper-delta-0.3",
        "paper-delta-0.5",
        "paper-delta-0.8",
        "cold-collapse",
        "sound-wave",
        "jeans-unstable",
        "jeans-stable",
        "sod-shock",
        "sedov-blast",
        "ideal-collapse",
    )
}

/// The default preset of the live show and of `vplanet`, `vplanet show` and
/// `vplanet export`: the flagship (relative delta = 0.5, isolated gravity; the two-armed
/// spiral of docs/reproduction.md section 7).
pub const DEFAULT_PRESET: &str = "two-arms";

impl Preset {
    /// Loads a preset by built-in name or file path, applying `section.key=value`
    /// overrides, and validates it.
    ///
    /// A path that exists wins over a built-in of the same name.
    pub fn load(name_or_path: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        let path = Path::new(name_or_path);
        let (text, source_name) = if path.is_file() {
            let text = std::fs::read_to_string(path).map_err(|e| ConfigError::NotFound {
                name: name_or_path.into(),
                known: builtin_names(),
                reason: e.to_string(),
            })?;
            (text, path.display().to_string())
        } else if let Some(b) = builtin()
            .iter()
            .find(|b| b.name == name_or_path.trim_end_matches(".toml"))
        {
            (b.text.to_string(), format!("preset '{}'", b.name))
        } else {
            let reason = match std::fs::metadata(path) {
                Ok(_) => "not a regular file".to_string(),
                Err(e) => e.to_string(),
            };
            return Err(ConfigError::NotFound {
                name: name_or_path.into(),
                known: builtin_names(),
                reason,
            });
        };
        Self::from_toml(&text, &source_name, overrides)
    }

    /// Parses TOML text (named `source_name` in errors), applies overrides, validates.
    pub fn from_toml(
        text: &str,
        source_name: &str,
        overrides: &[String],
    ) -> Result<Self, ConfigError> {
        let mut table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ConfigError::Syntax {
                    source_name: source_name.into(),
                    message: e.to_string().trim_end().to_string(),
                })?;
        for text in overrides {
            apply_override(&mut table, text)?;
        }
        let named = if overrides.is_empty() {
            source_name.to_string()
        } else {
            format!("{source_name} (with --set overrides)")
        };
        let mut preset: Preset =
            Preset::deserialize(toml::Value::Table(table)).map_err(|e| ConfigError::Schema {
                source_name: named.clone(),
                message: e.to_string().trim_end().to_string(),
            })?;
        preset.source_name = named;
        preset.validate()?;
        Ok(preset)
    }

    /// The preset as TOML text (all keys, defaults written out); [`Preset::from_toml`]
    /// reads it back to an equal preset.
    pub fn to_toml(&self) -> String {
        // Serialising plain data with string keys cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// The grid sides, validated.
    pub fn grid_cells(&self) -> [usize; 3] {
        let s = self.simulation.grid.sides();
        [s[0] as usize, s[1] as usize, s[2] as usize]
    }

    /// Whether the coarse levels apply: `levels > 0` with isolated gravity (they are
    /// ignored in a periodic box, as `green` is ignored with isolated gravity).
    pub fn uses_levels(&self) -> bool {
        let s = &self.simulation;
        s.levels > 0 && s.boundary == Boundary::Isolated && s.gravity
    }

    /// Cells per side of each coarse level: `simulation.level_grid`, or for 0 the
    /// smallest multiple of 4 of at least 16 and a quarter of the grid that divides twice
    /// the grid (32 for 128 cells, 16 for 16-64); 0 when none does.
    pub fn level_cells(&self) -> usize {
        let n = self.grid_cells()[0];
        match self.simulation.level_grid {
            0 => (16.max(n / 4)..=2 * n)
                .find(|c| c.is_multiple_of(4) && (2 * n).is_multiple_of(*c))
                .unwrap_or(0),
            c => c as usize,
        }
    }

    /// Cell size h = box_size / nx.
    pub fn cell_size(&self) -> f64 {
        self.simulation.box_size / self.grid_cells()[0] as f64
    }

    /// Box side lengths (nx h, ny h, nz h).
    pub fn box_lengths(&self) -> [f64; 3] {
        let h = self.cell_size();
        self.grid_cells().map(|n| n as f64 * h)
    }

    /// Wavelength of the plane wave (the box length along x when not set).
    pub fn wavelength(&self) -> f64 {
        if self.initial.wavelength > 0.0 {
            self.initial.wavelength
        } else {
            self.box_lengths()[0]
        }
    }
}

fn builtin_names() -> String {
    builtin()
        .iter()
        .map(|b| b.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Applies one `section.key=value` override to a parsed preset table.
///
/// The value is read as a TOML value (`0.3`, `true`, `[64, 8, 8]`); when it is not
/// one, as a bare string (`cic`).
fn apply_override(table: &mut toml::Table, text: &str) -> Result<(), ConfigError> {
    let err = |reason: &str| ConfigError::Override {
        text: text.into(),
        reason: reason.into(),
    };
    let (key, value) = text
        .split_once('=')
        .ok_or_else(|| err("expected section.key=value"))?;
    let (section, field) = key
        .trim()
        .split_once('.')
        .ok_or_else(|| err("the key must name its section, e.g. simulation.kernel"))?;
    let (section, field, value) = (section.trim(), field.trim(), value.trim());
    if !matches!(section, "simulation" | "initial") {
        return Err(err("unknown section: allowed 'simulation' or 'initial'"));
    }
    if field.is_empty() || value.is_empty() {
        return Err(err("empty key or value"));
    }
    let parsed: toml::Value = match format!("v = {value}").parse::<toml::Table>() {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(value.into())),
        Err(_) => toml::Value::String(value.into()),
    };
    let entry = table
        .entry(section.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    match entry {
        toml::Value::Table(t) => {
            t.insert(field.to_string(), parsed);
            Ok(())
        }
        _ => Err(err("that section is not a table in the preset")),
    }
}

#[cfg(test)]
mod tests {
    use strum::VariantArray;

    use super::*;

    /// The names strum gives (run tags, CSV columns, CLI flags) are serde's (presets).
    fn names_agree<T>()
    where
        T: VariantArray + Copy + Into<&'static str> + Serialize + std::str::FromStr,
    {
        for &v in T::VARIANTS {
            let serde_name = serde_json::to_string(&v).unwrap();
            let strum_name: &'static str = v.into();
            assert_eq!(serde_name, format!("\"{strum_name}\""));
            let parsed: T = strum_name.to_ascii_uppercase().parse::<T>().ok().unwrap();
            assert_eq!(serde_json::to_string(&parsed).unwrap(), serde_name);
        }
    }

    #[test]
    fn enum_names_are_serdes() {
        names_agree::<KernelKind>();
        names_agree::<Surface>();
        names_agree::<LevelPressure>();
        names_agree::<Reconstruction>();
        names_agree::<DispersionMode>();
    }

    #[test]
    fn every_builtin_preset_parses_and_validates() {
        for b in builtin() {
            Preset::load(b.name, &[]).unwrap_or_else(|e| panic!("{}: {e}", b.name));
        }
    }

    #[test]
    fn override_sets_a_value() {
        let p = Preset::load("paper-delta-0.5", &["simulation.kernel=cic".into()]).unwrap();
        assert_eq!(p.simulation.kernel, KernelKind::Cic);
        let p = Preset::load(
            "sound-wave",
            &[
                "simulation.grid=[32, 4, 4]".into(),
                "simulation.particles=4096".into(),
            ],
        )
        .unwrap();
        assert_eq!(p.grid_cells(), [32, 4, 4]);
    }
}
