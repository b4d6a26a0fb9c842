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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hdf5_pure::{AttrValue, FileBuilder};

use super::write::{
    HeaderValues, dataset_rows, interleave, write_atomically, write_file, write_header,
};
use super::{SnapshotError, Units};
use crate::sim::Simulation;
use crate::sim::config::{Boundary, IdealVariable, Model, SimulationConfig};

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
    let mut files = Vec::new();
    let ics = dir.join(IC_FILE_NAME);
    write_atomically(&ics, |tmp| write_ic_file(tmp, sim, opts))?;
    files.push(ics);
    let texts: Vec<(&str, String)> = match opts.code {
        IcCode::Swift => vec![("swift.yml", swift_yml(sim, opts))],
        IcCode::Gadget4 => vec![
            ("param.txt", gadget4_param(sim, opts)),
            ("Config.sh", gadget4_config(sim)),
        ],
    };
    for (name, text) in texts
        .into_iter()
        .chain([(README_NAME, readme(sim, opts, dir))])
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

fn write_ic_file(tmp: &Path, sim: &Simulation, opts: &IcOptions) -> Result<(), SnapshotError> {
    let p = sim.particles();
    let n = p.len();
    let (u, hsml) = gas_state(sim, opts.code);
    let frame = ic_frame(sim, &u);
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
    dataset_rows(&mut gas, "InternalEnergy", &u, 1, false);
    dataset_rows(&mut gas, "SmoothingLength", &hsml, 1, false);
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
fn softening(sim: &Simulation) -> f64 {
    let preset = sim.preset();
    preset.simulation.box_size / preset.grid_cells()[0] as f64
}

/// The largest time step given to the other code: a tenth of the snapshot interval.
fn max_time_step(opts: &IcOptions) -> f64 {
    opts.snapshot_every / 10.0
}

fn periodic(sim: &Simulation) -> bool {
    sim.preset().simulation.boundary == Boundary::Periodic
}

/// SWIFT's parameter file.
pub fn swift_yml(sim: &Simulation, opts: &IcOptions) -> String {
    let s = &sim.preset().simulation;
    let u = &opts.units;
    let eps = softening(sim);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# SWIFT parameters for {} ({} particles), written by:\n#   {}\n\
         # Units: G = 1 with 1 length unit = {:e} cm and 1 mass unit = {:e} g\n\
         # (velocity unit sqrt(G M / L) = {:e} cm/s, time unit {:e} s). See README.txt.\n",
        sim.preset().source_name,
        sim.particles().len(),
        opts.command,
        u.length_cm,
        u.mass_g,
        u.velocity_cm_per_s,
        u.time_s()
    );
    let _ = writeln!(
        t,
        "InternalUnitSystem:\n  UnitMass_in_cgs:     {:e}\n  UnitLength_in_cgs:   {:e}\n  \
         UnitVelocity_in_cgs: {:e}\n  UnitCurrent_in_cgs:  1\n  UnitTemp_in_cgs:     1\n",
        u.mass_g, u.length_cm, u.velocity_cm_per_s
    );
    let _ = writeln!(
        t,
        "PhysicalConstants:\n  G: 1.0   # exactly the G of vplanet's code units\n"
    );
    let _ = writeln!(
        t,
        "TimeIntegration:\n  time_begin: 0.\n  time_end:   {}\n  dt_min:     1e-10\n  \
         dt_max:     {}\n",
        s.t_end,
        max_time_step(opts)
    );
    let _ = writeln!(
        t,
        "Snapshots:\n  basename:   snap\n  subdir:     output\n  time_first: 0.\n  delta_time: {}\n",
        opts.snapshot_every
    );
    let _ = writeln!(
        t,
        "Statistics:\n  delta_time: {}\n",
        opts.snapshot_every / 10.0
    );
    let _ = writeln!(
        t,
        "SPH:\n  resolution_eta: {RESOLUTION_ETA}   # 48 neighbours (cubic spline)\n  \
         CFL_condition:  0.1\n"
    );
    match s.model {
        Model::Isothermal => {
            let _ = writeln!(
                t,
                "EoS:   # isothermal p = T rho with T = {}: u = T / (gamma - 1), gamma = 5/3\n  \
                 isothermal_internal_energy: {}\n",
                s.temperature,
                s.temperature / (SWIFT_ISOTHERMAL_GAMMA - 1.0)
            );
        }
        Model::Adiabatic | Model::Kinetic | Model::Ideal => {}
    }
    if s.gravity {
        let _ = writeln!(
            t,
            "Gravity:\n  eta:          0.025\n  MAC:          adaptive\n  theta_cr:     0.7\n  \
             epsilon_fmm:  0.001"
        );
        if periodic(sim) {
            let _ = writeln!(
                t,
                "  mesh_side_length: {}   # the PM mesh of the long-range force",
                sim.shape().cells[0]
            );
        }
        let _ = writeln!(
            t,
            "  # Softening: one vplanet grid cell, h = {eps}\n  comoving_DM_softening:         {eps}\n  \
             max_physical_DM_softening:     {eps}\n  comoving_baryon_softening:     {eps}\n  \
             max_physical_baryon_softening: {eps}\n"
        );
    }
    let _ = writeln!(
        t,
        "InitialConditions:\n  file_name: ./{IC_FILE_NAME}\n  periodic:  {}",
        u8::from(periodic(sim))
    );
    t
}

/// GADGET-4's `BoxSize`: the box of [`ic_frame`].
fn gadget_box(sim: &Simulation) -> f64 {
    let (u, _) = gas_state(sim, IcCode::Gadget4);
    ic_frame(sim, &u).box_size[0]
}

/// GADGET-4's `param.txt`.
pub fn gadget4_param(sim: &Simulation, opts: &IcOptions) -> String {
    let s = &sim.preset().simulation;
    let u = &opts.units;
    let eps = softening(sim);
    let ic_base = IC_FILE_NAME.trim_end_matches(".hdf5");
    let mut t = String::new();
    let _ = writeln!(
        t,
        "% GADGET-4 parameters for {} ({} particles), written by:\n%   {}\n\
         % Build GADGET-4 with the options of Config.sh. See README.txt.\n",
        sim.preset().source_name,
        sim.particles().len(),
        opts.command
    );
    let rows: Vec<(&str, String)> = vec![
        (
            "InitCondFile",
            format!("./{ic_base}   % ICFormat 3 appends .hdf5"),
        ),
        ("OutputDir", "./output".into()),
        ("SnapshotFileBase", "snap".into()),
        (
            "OutputListFilename",
            "outputs.txt   % unused: OutputListOn 0".into(),
        ),
        ("ICFormat", "3".into()),
        ("SnapFormat", "3".into()),
        ("TimeLimitCPU", "86400".into()),
        ("CpuTimeBetRestartFile", "7200".into()),
        ("MaxMemSize", "4000".into()),
        ("TimeBegin", "0.0".into()),
        ("TimeMax", format!("{}", s.t_end)),
        ("ComovingIntegrationOn", "0".into()),
        ("Omega0", "0".into()),
        ("OmegaLambda", "0".into()),
        ("OmegaBaryon", "0".into()),
        ("HubbleParam", "1.0".into()),
        ("Hubble", "0".into()),
        ("BoxSize", format!("{}", gadget_box(sim))),
        ("OutputListOn", "0".into()),
        ("TimeBetSnapshot", format!("{}", opts.snapshot_every)),
        ("TimeOfFirstSnapshot", "0.0".into()),
        (
            "TimeBetStatistics",
            format!("{}", opts.snapshot_every / 10.0),
        ),
        ("NumFilesPerSnapshot", "1".into()),
        ("MaxFilesWithConcurrentIO", "1".into()),
        ("ErrTolIntAccuracy", "0.025".into()),
        ("CourantFac", "0.15".into()),
        ("MaxSizeTimestep", format!("{}", max_time_step(opts))),
        ("MinSizeTimestep", "0.0".into()),
        ("TypeOfOpeningCriterion", "1".into()),
        ("ErrTolTheta", "0.5".into()),
        ("ErrTolThetaMax", "0.9".into()),
        ("ErrTolForceAcc", "0.005".into()),
        ("TopNodeFactor", "2.5".into()),
        ("ActivePartFracForNewDomainDecomp", "0.01".into()),
        ("DesNumNgb", "64".into()),
        ("MaxNumNgbDeviation", "1".into()),
        ("UnitLength_in_cm", format!("{:e}", u.length_cm)),
        ("UnitMass_in_g", format!("{:e}", u.mass_g)),
        (
            "UnitVelocity_in_cm_per_s",
            format!("{:e}", u.velocity_cm_per_s),
        ),
        (
            "GravityConstantInternal",
            "1.0   % exactly vplanet's G = 1".into(),
        ),
        (
            "SofteningComovingClass0",
            format!("{eps}   % one vplanet grid cell"),
        ),
        ("SofteningMaxPhysClass0", format!("{eps}")),
        ("SofteningClassOfPartType0", "0".into()),
        ("SofteningClassOfPartType1", "0".into()),
        ("SofteningClassOfPartType2", "0".into()),
        ("SofteningClassOfPartType3", "0".into()),
        ("SofteningClassOfPartType4", "0".into()),
        ("SofteningClassOfPartType5", "0".into()),
        ("ArtBulkViscConst", "1.0".into()),
        ("MinEgySpec", "0".into()),
        ("InitGasTemp", "0   % the ICs carry InternalEnergy".into()),
    ];
    for (k, v) in rows {
        let _ = writeln!(t, "{k:<34} {v}");
    }
    t
}

/// The GADGET-4 `Config.sh` options these initial conditions need.
pub fn gadget4_config(sim: &Simulation) -> String {
    let s = &sim.preset().simulation;
    let mut t = String::from(
        "# GADGET-4 compile-time options for these initial conditions (written by vplanet ics).\n\
         # Build: make CONFIG=<this file> (see README.txt).\n\n\
         NTYPES=6                 # the header arrays hold six particle types\n\
         NSOFTCLASSES=1           # one softening class, one vplanet grid cell\n",
    );
    if s.gravity {
        t.push_str("SELFGRAVITY\n");
        if periodic(sim) {
            let _ = writeln!(
                t,
                "PERIODIC\nPMGRID={}               # the PM mesh: vplanet's grid",
                sim.shape().cells[0]
            );
        }
    }
    match s.model {
        Model::Isothermal => t.push_str(
            "ISOTHERM_EQS             # isothermal: GAMMA = 1, p = u rho, InternalEnergy = T\n",
        ),
        Model::Adiabatic | Model::Ideal => t.push_str("# adiabatic, GAMMA = 5/3 (the default)\n"),
        Model::Kinetic => {}
    }
    t.push_str("EVALPOTENTIAL            # potential energy in energy.txt\n");
    t
}

/// README.txt: what the files are, the exact commands, the unit mapping.
pub fn readme(sim: &Simulation, opts: &IcOptions, dir: &Path) -> String {
    let here = dir.display().to_string();
    let preset = sim.preset();
    let s = &preset.simulation;
    let u = &opts.units;
    let n = sim.particles().len();
    let mut t = String::new();
    let _ = writeln!(
        t,
        "Initial conditions of {} for {}\n\nWritten by:\n  {}\n",
        preset.source_name,
        match opts.code {
            IcCode::Swift => "SWIFT",
            IcCode::Gadget4 => "GADGET-4",
        },
        opts.command
    );
    let (u_gas, _) = gas_state(sim, opts.code);
    let frame = ic_frame(sim, &u_gas);
    let _ = writeln!(
        t,
        "{IC_FILE_NAME}: {n} gas particles (PartType0), the particles `vplanet run` starts \
         from with seed {}\n(same velocities, masses and IDs at step 0; positions + {:?}). \
         Box {:?}, {} gravity,\nmodel {:?}, t_end {}.",
        s.seed,
        frame.offset,
        frame.box_size,
        if !s.gravity {
            "no"
        } else if periodic(sim) {
            "periodic"
        } else {
            "isolated (non-periodic)"
        },
        s.model,
        s.t_end
    );
    match frame.reach {
        Some(reach) => {
            let _ = writeln!(
                t,
                "The isolated cloud is centred in a box of side {} >= 2 x {reach:.3}, its \
                 particles'\nfarthest reach by t_end (farthest initial radius + (fastest speed \
                 + sound speed) x t_end):\nnothing leaves it before t_end (SWIFT drops \
                 particles that leave a non-periodic box).\n",
                frame.box_size[0]
            );
        }
        None => t.push('\n'),
    }
    let _ = writeln!(
        t,
        "Units: G = 1. 1 length unit = {:e} cm, 1 mass unit = {:e} g,\n1 velocity unit = \
         sqrt(G M / L) = {:e} cm/s, 1 time unit = {:e} s.\n",
        u.length_cm,
        u.mass_g,
        u.velocity_cm_per_s,
        u.time_s()
    );
    t.push_str(&thermal_note(s, opts.code));
    let _ = writeln!(
        t,
        "The velocity dispersion delta is in the velocities themselves (no parameter).\n\
         Softening: one vplanet cell, {}. SmoothingLength: a first guess, the code iterates it.\n",
        softening(sim)
    );
    t.push_str(&run_commands(s, opts.code, &here));
    let out = format!("{here}/output");
    let _ = writeln!(
        t,
        "Bring the snapshots back (every {} time units):\n  vplanet show --snapshots {out}\n  \
         vplanet export --snapshots {out} --out frames/\n(ics.hdf5 itself plays too: it is a \
         snapshot at time 0.)",
        opts.snapshot_every
    );
    t
}

/// README.txt's line on the thermal state: how vplanet's temperature or entropy maps to
/// the code's InternalEnergy (empty for the pressureless model).
fn thermal_note(s: &SimulationConfig, code: IcCode) -> String {
    let mut t = String::new();
    match s.model {
        Model::Isothermal => {
            let _ = writeln!(
                t,
                "Temperature: vplanet's T = c^2 = {} (p = T rho). InternalEnergy = {} here: {}.",
                s.temperature,
                match code {
                    IcCode::Swift => s.temperature / (SWIFT_ISOTHERMAL_GAMMA - 1.0),
                    IcCode::Gadget4 => s.temperature,
                },
                match code {
                    IcCode::Swift =>
                        "SWIFT's isothermal EoS has p = (gamma - 1) u rho, gamma = 5/3",
                    IcCode::Gadget4 => "GADGET-4's ISOTHERM_EQS has p = u rho",
                }
            );
        }
        Model::Adiabatic => {
            let _ = writeln!(
                t,
                "Adiabatic: p = S rho^gamma, S = {}, gamma = {}; InternalEnergy = S rho^(gamma-1) \
                 / (gamma-1) with rho the particle's vplanet cell density.",
                s.entropy, s.gamma
            );
        }
        Model::Ideal => {
            let _ = writeln!(
                t,
                "Ideal gas: gamma = {}, each particle's own state; InternalEnergy is its u{}.",
                s.gamma,
                match s.ideal_variable {
                    IdealVariable::Energy => "",
                    IdealVariable::Entropy =>
                        " = A rho^(gamma-1) / (gamma-1) with rho the particle's vplanet cell \
                         density (it carries the entropy function A)",
                }
            );
        }
        Model::Kinetic => {}
    }
    t
}

/// README.txt's build and run commands for `code` in the directory `here`.
fn run_commands(s: &SimulationConfig, code: IcCode, here: &str) -> String {
    let mut t = String::new();
    match code {
        IcCode::Swift => {
            let eos = match s.model {
                Model::Isothermal => " --with-equation-of-state=isothermal-gas",
                _ => "",
            };
            let gamma = match s.model {
                Model::Adiabatic | Model::Ideal if (s.gamma - 5.0 / 3.0).abs() > 1e-9 => format!(
                    " --with-adiabatic-index={}",
                    if (s.gamma - 1.4).abs() < 1e-9 {
                        "7/5"
                    } else if (s.gamma - 4.0 / 3.0).abs() < 1e-9 {
                        "4/3"
                    } else {
                        "2"
                    }
                ),
                _ => String::new(),
            };
            let gravity = if s.gravity { " --self-gravity" } else { "" };
            let _ = writeln!(
                t,
                "Run (SWIFT source tree):\n  ./configure{eos}{gamma} && make -j\n  \
                 cd {here} && /path/to/swift/swift --hydro{gravity} --threads=16 swift.yml\n\
                 On a cluster (MPI):\n  mpirun -np NODES /path/to/swift/swift_mpi --hydro{gravity} \
                 --threads=CORES_PER_NODE swift.yml\n"
            );
        }
        IcCode::Gadget4 => {
            let _ = writeln!(
                t,
                "Run (GADGET-4 source tree):\n  make CONFIG={here}/Config.sh \
                 BUILD_DIR=build-vplanet -j\n  cd {here} && mpirun -np 16 \
                 /path/to/gadget4/Gadget4 param.txt\n"
            );
        }
    }
    t
}
