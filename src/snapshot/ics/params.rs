//! The text files beside the initial conditions: SWIFT's `swift.yml`, GADGET-4's
//! `param.txt` and `Config.sh`, and the README that says what they are and how to run
//! them (the unit mapping, the thermal state, the box, the commands).

use std::fmt::Write as _;
use std::path::Path;

use super::{
    IC_FILE_NAME, IcCode, IcFrame, IcOptions, RESOLUTION_ETA, SWIFT_ISOTHERMAL_GAMMA,
    max_time_step, periodic, softening,
};
use crate::sim::Simulation;
use crate::sim::config::{IdealVariable, Model, SimulationConfig};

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

/// GADGET-4's `param.txt`; `frame` is the box of [`ic_frame`] (`BoxSize`).
pub fn gadget4_param(sim: &Simulation, opts: &IcOptions, frame: &IcFrame) -> String {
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
        ("BoxSize", format!("{}", frame.box_size[0])),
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

/// README.txt: what the files are, the exact commands, the unit mapping; `frame` is the
/// box the particles were written in ([`ic_frame`]).
pub fn readme(sim: &Simulation, opts: &IcOptions, frame: &IcFrame, dir: &Path) -> String {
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
