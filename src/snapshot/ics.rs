//! Initial conditions for SWIFT and GADGET-4: the particles a run of this simulation
//! starts from, in the HDF5 initial-conditions layout of the other code, with its
//! parameter file(s) and a README. See docs/big-runs.md.
//!
//! The particles are those of [`Simulation::new`] (the state `vplanet run` steps from,
//! same seed, same IDs); only their order is the simulation's cell order. What the
//! other code needs and this simulation does not carry is derived here:
//! - `InternalEnergy` (specific, code units): isothermal `p = T rho` is `u = T / (gamma
//!   - 1)` for SWIFT's isothermal equation of state (`p = (gamma - 1) u rho` with the
//!   compiled adiabatic index, 5/3 by default) and `u = T` for GADGET-4's `ISOTHERM_EQS`
//!   (which sets GAMMA = 1, `p = u rho`); adiabatic `p = S rho^gamma` is
//!   `u = S rho^(gamma-1) / (gamma - 1)` with rho the density of the particle's grid cell;
//!   the ideal gas writes each particle's own u (`ideal_variable = "energy"`) or
//!   `A rho^(gamma-1) / (gamma - 1)` (`"entropy"`).
//! - `SmoothingLength`: a first guess `eta (m / rho)^(1/3)`, eta = 1.2348 (48
//!   neighbours, the cubic spline); both codes iterate it to their neighbour number
//!   before the first step.
//! - The box ([`IcFrame`]): periodic presets keep their box. An isolated cloud is written
//!   centred in a larger cube that holds every particle's farthest reach by `t_end`
//!   (SWIFT removes particles that leave a non-periodic box; GADGET-4 ignores its size).

use std::path::{Path, PathBuf};

use hdf5_pure::{AttrValue, FileBuilder};

use super::write::{
    HeaderValues, dataset_rows, interleave, write_atomically, write_file, write_header,
};
use super::{SnapshotError, Units};

mod params;
use crate::sim::Simulation;
use crate::sim::config::{Boundary, IdealVariable, Model};
pub use params::{gadget4_config, gadget4_param, readme, swift_yml};

/// The code the initial conditions are for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IcCode {
    /// SWIFT (swift.strw.leidenuniv.nl): `swift.yml`.
    Swift,
    /// GADGET-4 (wwwmpa.mpa-garching.mpg.de/gadget4): `param.txt` and `Config.sh`.
    Gadget4,
}

impl IcCode {
    /// `swift` or `gadget4` (the `--for` value).
    pub fn name(self) -> &'static str {
        match self {
            Self::Swift => "swift",
            Self::Gadget4 => "gadget4",
        }
    }

    /// The files [`write_ics`] writes into its directory, the initial conditions first.
    pub fn file_names(self) -> &'static [&'static str] {
        match self {
            Self::Swift => &[IC_FILE_NAME, "swift.yml", README_NAME],
            Self::Gadget4 => &[IC_FILE_NAME, "param.txt", "Config.sh", README_NAME],
        }
    }
}

/// Name of the initial-conditions file in the output directory.
pub const IC_FILE_NAME: &str = "ics.hdf5";
/// Name of the README in the output directory.
pub const README_NAME: &str = "README.txt";
/// SPH smoothing length in units of the mean particle spacing (SWIFT's
/// `resolution_eta`; 1.2348 is 48 neighbours with the cubic spline).
pub const RESOLUTION_ETA: f64 = 1.2348;
/// The adiabatic index SWIFT is assumed to be compiled with for the isothermal
/// equation of state (its default, `--with-adiabatic-index=5/3`).
pub const SWIFT_ISOTHERMAL_GAMMA: f64 = 5.0 / 3.0;

/// Where the initial particles sit in the other code's box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcFrame {
    /// The box written to `Header/BoxSize`.
    pub box_size: [f64; 3],
    /// Added to every vplanet position (zero for periodic presets).
    pub offset: [f64; 3],
    /// Isolated presets: how far from the grid's centre a particle can get by `t_end`
    /// ([`ic_frame`]); `None` for periodic ones.
    pub reach: Option<f64>,
}

/// The box of the initial conditions.
///
/// A periodic preset keeps its own box and positions. An isolated one is centred in a
/// cube of side `k L` (L the grid box's largest side, k the smallest integer with
/// `k L >= 2 reach`), where
/// `reach = r_max + (v_max + c_max) t_end`: the farthest initial particle from the grid's
/// centre, plus the distance the fastest one covers at its initial speed plus the
/// largest sound speed for the whole run. Gravity only slows the cloud's particles (it
/// is bound); the sound speed stands for the pressure's push on the outer gas, which an
/// isothermal rarefaction accelerates to a few sound speeds at most where particles
/// still resolve it. `u` is the specific internal energy of [`gas_state`].
pub fn ic_frame(sim: &Simulation, u: &[f32]) -> IcFrame {
    if periodic(sim) {
        // The box of the snapshots this simulation writes (its f32 sides, widened).
        return IcFrame {
            box_size: sim.box_size().map(f64::from),
            offset: [0.0; 3],
            reach: None,
        };
    }
    let preset = sim.preset();
    let cell = preset.cell_size();
    let box_size = preset.grid_cells().map(|n| n as f64 * cell);
    let s = &sim.preset().simulation;
    let p = sim.particles();
    let centre = box_size.map(|l| 0.5 * l);
    let mut r2_max = 0.0f64;
    let mut v2_max = 0.0f64;
    for i in 0..p.len() {
        let d = [
            f64::from(p.x[i]) - centre[0],
            f64::from(p.y[i]) - centre[1],
            f64::from(p.z[i]) - centre[2],
        ];
        r2_max = r2_max.max(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        let v = [f64::from(p.vx[i]), f64::from(p.vy[i]), f64::from(p.vz[i])];
        v2_max = v2_max.max(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    }
    let c_max = match s.model {
        Model::Isothermal => s.temperature.max(0.0).sqrt(),
        Model::Kinetic => 0.0,
        Model::Adiabatic | Model::Ideal => u
            .iter()
            .map(|&u| (s.gamma * (s.gamma - 1.0) * f64::from(u).max(0.0)).sqrt())
            .fold(0.0, f64::max),
    };
    let reach = r2_max.sqrt() + (v2_max.sqrt() + c_max) * s.t_end;
    let side0 = box_size.iter().copied().fold(0.0, f64::max);
    let k = (2.0 * reach / side0).ceil().max(1.0);
    let side = k * side0;
    IcFrame {
        box_size: [side; 3],
        offset: box_size.map(|l| 0.5 * (side - l)),
        reach: Some(reach),
    }
}

/// How the initial conditions are written.
#[derive(Clone, Debug)]
pub struct IcOptions {
    /// The target code.
    pub code: IcCode,
    /// The unit system (G = 1; default 1 pc, 1 Msun).
    pub units: Units,
    /// Simulation time between the other code's snapshots.
    pub snapshot_every: f64,
    /// The exact command that wrote the files (quoted in the README).
    pub command: String,
}

/// What [`write_ics`] wrote.
#[derive(Clone, Debug)]
pub struct IcFiles {
    /// All files, in the order written (the initial conditions first, the README last).
    pub files: Vec<PathBuf>,
}

/// The GADGET/SWIFT adiabatic indices a preset's model needs, or why it cannot be
/// written for `code`: the message names the preset value and the allowed range.
/// Called before anything is computed or written.
pub fn check_ics_preset(preset: &crate::sim::Preset, code: IcCode) -> Result<(), SnapshotError> {
    let s = &preset.simulation;
    let unsupported = |setting: &str, reason: String| SnapshotError::Unsupported {
        setting: setting.to_string(),
        reason,
    };
    match s.model {
        Model::Kinetic => {
            return Err(unsupported(
                "simulation.model = \"kinetic\"",
                "pressureless particles are not SPH gas; allowed for `vplanet ics`: \
                 \"isothermal\", \"adiabatic\" or \"ideal\""
                    .into(),
            ));
        }
        Model::Isothermal => {}
        Model::Adiabatic | Model::Ideal => {
            let gamma = s.gamma;
            let ok: &[(f64, &str)] = match code {
                IcCode::Swift => &[
                    (5.0 / 3.0, "5/3"),
                    (7.0 / 5.0, "7/5"),
                    (4.0 / 3.0, "4/3"),
                    (2.0, "2"),
                ],
                IcCode::Gadget4 => &[(5.0 / 3.0, "5/3")],
            };
            if !ok.iter().any(|(g, _)| (g - gamma).abs() < 1e-9) {
                let list: Vec<&str> = ok.iter().map(|(_, n)| *n).collect();
                return Err(unsupported(
                    &format!("simulation.gamma = {gamma}"),
                    format!(
                        "{} is compiled with one adiabatic index; allowed: {}",
                        code.name(),
                        list.join(", ")
                    ),
                ));
            }
        }
    }
    let cells = preset.grid_cells();
    if s.gravity
        && s.boundary == Boundary::Periodic
        && !(cells[0] == cells[1] && cells[1] == cells[2])
    {
        return Err(unsupported(
            &format!("simulation.grid = {cells:?}"),
            "periodic self-gravity in SWIFT and GADGET-4 needs a cubic box; allowed: \
             a cubic grid (grid = N)"
                .into(),
        ));
    }
    Ok(())
}

/// Per-particle specific internal energy and smoothing length (see the module docs).
pub fn gas_state(sim: &Simulation, code: IcCode) -> (Vec<f32>, Vec<f32>) {
    let s = &sim.preset().simulation;
    let p = sim.particles();
    let mut density = Vec::new();
    sim.particle_cell_density(&mut density);
    let h = f64::from(sim.shape().cell_size);
    let m = f64::from(p.particle_mass);
    // A particle outside the isolated grid is not deposited (density 0): count it as
    // alone in one cell.
    let rho = |d: f32| {
        if d > 0.0 {
            f64::from(d)
        } else {
            m / (h * h * h)
        }
    };
    let u: Vec<f32> = density
        .iter()
        .enumerate()
        .map(|(i, &d)| match s.model {
            Model::Isothermal => match code {
                IcCode::Swift => s.temperature / (SWIFT_ISOTHERMAL_GAMMA - 1.0),
                IcCode::Gadget4 => s.temperature,
            },
            Model::Adiabatic => s.entropy * rho(d).powf(s.gamma - 1.0) / (s.gamma - 1.0),
            // The ideal gas: each particle's own state (u, or A at its cell density).
            Model::Ideal => match s.ideal_variable {
                IdealVariable::Energy => f64::from(p.thermal[i]),
                IdealVariable::Entropy => {
                    f64::from(p.thermal[i]) * rho(d).powf(s.gamma - 1.0) / (s.gamma - 1.0)
                }
            },
            Model::Kinetic => 0.0,
        } as f32)
        .collect();
    let hsml: Vec<f32> = density
        .iter()
        .map(|&d| (RESOLUTION_ETA * (m / rho(d)).cbrt()) as f32)
        .collect();
    (u, hsml)
}

/// Writes the initial conditions of `sim` (at step 0) for `opts.code` into `dir`
/// (created if needed): `ics.hdf5`, the parameter file(s) and `README.txt`
/// ([`IcCode::file_names`]), each written to a temporary name and renamed.
pub fn write_ics(dir: &Path, sim: &Simulation, opts: &IcOptions) -> Result<IcFiles, SnapshotError> {
    std::fs::create_dir_all(dir).map_err(|source| SnapshotError::Io {
        file: dir.to_path_buf(),
        what: "creating the output directory",
        source,
    })?;
    let (u, hsml) = gas_state(sim, opts.code);
    let frame = ic_frame(sim, &u);
    let mut files = Vec::new();
    let ics = dir.join(IC_FILE_NAME);
    write_atomically(&ics, |tmp| {
        write_ic_file(tmp, sim, opts, (&u, &hsml), &frame)
    })?;
    files.push(ics);
    let texts: Vec<(&str, String)> = match opts.code {
        IcCode::Swift => vec![("swift.yml", swift_yml(sim, opts))],
        IcCode::Gadget4 => vec![
            ("param.txt", gadget4_param(sim, opts, &frame)),
            ("Config.sh", gadget4_config(sim)),
        ],
    };
    for (name, text) in texts
        .into_iter()
        .chain([(README_NAME, readme(sim, opts, &frame, dir))])
    {
        let path = dir.join(name);
        write_atomically(&path, |tmp| {
            std::fs::write(tmp, text.as_bytes()).map_err(|source| SnapshotError::Io {
                file: tmp.to_path_buf(),
                what: "writing the file",
                source,
            })
        })?;
        files.push(path);
    }
    Ok(IcFiles { files })
}

/// `ics.hdf5` into `tmp`: the particles moved into `frame`, with their specific internal
/// energy and smoothing length (`gas`, from [`gas_state`]).
fn write_ic_file(
    tmp: &Path,
    sim: &Simulation,
    opts: &IcOptions,
    (u, hsml): (&[f32], &[f32]),
    frame: &IcFrame,
) -> Result<(), SnapshotError> {
    let p = sim.particles();
    let n = p.len();
    let mut file = FileBuilder::new();
    let mut header = file.create_group("Header");
    let mut values = HeaderValues::of(sim, 0.0, opts.units, Some(0));
    values.box_size = frame.box_size;
    write_header(&mut header, &values);
    if opts.code == IcCode::Swift {
        // SWIFT reads three sides (a scalar leaves the other two undefined) and the
        // dimension.
        header.set_attr("BoxSize", AttrValue::F64Array(frame.box_size.to_vec()));
        header.set_attr("Dimension", AttrValue::I32(3));
    }
    file.add_group(header.finish());
    if opts.code == IcCode::Swift {
        let u = &opts.units;
        let mut g = file.create_group("Units");
        g.set_attr("Unit length in cgs (U_L)", AttrValue::F64(u.length_cm));
        g.set_attr("Unit mass in cgs (U_M)", AttrValue::F64(u.mass_g));
        g.set_attr("Unit time in cgs (U_t)", AttrValue::F64(u.time_s()));
        g.set_attr("Unit current in cgs (U_I)", AttrValue::F64(1.0));
        g.set_attr("Unit temperature in cgs (U_T)", AttrValue::F64(1.0));
        file.add_group(g.finish());
    }
    let mut gas = file.create_group("PartType0");
    let shift = |v: &[f32], k: usize| -> Vec<f32> {
        v.iter()
            .map(|&x| (f64::from(x) + frame.offset[k]) as f32)
            .collect()
    };
    dataset_rows(
        &mut gas,
        "Coordinates",
        &interleave(&shift(&p.x, 0), &shift(&p.y, 1), &shift(&p.z, 2)),
        3,
        false,
    );
    dataset_rows(
        &mut gas,
        "Velocities",
        &interleave(&p.vx, &p.vy, &p.vz),
        3,
        false,
    );
    dataset_rows(&mut gas, "Masses", &vec![p.particle_mass; n], 1, false);
    match opts.code {
        // SWIFT's IDs are 64-bit; GADGET-4's default MyIDType is 32-bit.
        IcCode::Swift => {
            let ids: Vec<u64> = p.id.iter().map(|&i| u64::from(i)).collect();
            dataset_rows(&mut gas, "ParticleIDs", &ids, 1, false);
        }
        IcCode::Gadget4 => dataset_rows(&mut gas, "ParticleIDs", &p.id, 1, false),
    }
    dataset_rows(&mut gas, "InternalEnergy", u, 1, false);
    dataset_rows(&mut gas, "SmoothingLength", hsml, 1, false);
    file.add_group(gas.finish());
    // Where the file came from (ignored by both codes).
    let preset = sim.preset();
    let mut vp = file.create_group(super::IC_GROUP);
    vp.set_attr("Preset", AttrValue::VarLenString(preset.to_toml()));
    vp.set_attr(
        "PresetSource",
        AttrValue::VarLenString(preset.source_name.clone()),
    );
    vp.set_attr("Seed", AttrValue::I64(preset.simulation.seed));
    vp.set_attr("Code", AttrValue::VarLenString(opts.code.name().into()));
    vp.set_attr("Command", AttrValue::VarLenString(opts.command.clone()));
    // Coordinates = vplanet's positions + Offset; playback and `reproduce --from-snapshots`
    // read it (and Periodic) back.
    vp.set_attr("Offset", AttrValue::F64Array(frame.offset.to_vec()));
    vp.set_attr("Periodic", AttrValue::I32(i32::from(periodic(sim))));
    if let Some(reach) = frame.reach {
        vp.set_attr("Reach", AttrValue::F64(reach));
    }
    file.add_group(vp.finish());
    write_file(tmp, file)
}

/// Plummer-equivalent softening: one grid cell of this simulation.
pub(super) fn softening(sim: &Simulation) -> f64 {
    let preset = sim.preset();
    preset.simulation.box_size / preset.grid_cells()[0] as f64
}

/// The largest time step given to the other code: a tenth of the snapshot interval.
pub(super) fn max_time_step(opts: &IcOptions) -> f64 {
    opts.snapshot_every / 10.0
}

pub(super) fn periodic(sim: &Simulation) -> bool {
    sim.preset().simulation.boundary == Boundary::Periodic
}
