//! `vplanet ics`: a preset's initial conditions for SWIFT or GADGET-4, with the
//! parameter file(s) and a README (docs/big-runs.md).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};

use super::SimArgs;

/// The code to write for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Code {
    /// SWIFT: ics.hdf5 (with a Units group), swift.yml, README.txt.
    Swift,
    /// GADGET-4: ics.hdf5, param.txt, Config.sh, README.txt.
    Gadget4,
}

/// Arguments of `vplanet ics`.
#[derive(Debug, Args)]
pub struct IcsArgs {
    #[command(flatten)]
    sim: SimArgs,
    /// The code the initial conditions are for.
    #[arg(long = "for", value_enum, value_name = "CODE")]
    code: Code,
    /// Output directory (created; it must not already hold any of the files written).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Simulation time between the other code's snapshots (default: t_end / 60).
    #[arg(long, value_name = "SIM_TIME", allow_hyphen_values = true)]
    snapshot_every: Option<f64>,
    /// Length unit in cm (with --unit-mass-g; default 1 pc). The velocity unit is
    /// sqrt(G M / L), so that G = 1 as in vplanet.
    #[arg(long, value_name = "CM", allow_hyphen_values = true)]
    unit_length_cm: Option<f64>,
    /// Mass unit in g (with --unit-length-cm; default 1 Msun).
    #[arg(long, value_name = "G", allow_hyphen_values = true)]
    unit_mass_g: Option<f64>,
}

/// The command line as typed, quoted where a shell needs it (for the README).
#[cfg(feature = "snapshots")]
fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if !a.is_empty()
                && a.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
            {
                a
            } else {
                format!("'{}'", a.replace('\'', r"'\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(feature = "snapshots")]
pub fn run(a: &IcsArgs) -> Result<()> {
    use anyhow::Context;
    use vplanet::sim::Simulation;
    use vplanet::snapshot::{IcCode, IcOptions, Units, check_ics_preset, write_ics};

    // Everything is checked before anything is computed or written.
    let preset = a.sim.preset()?;
    let code = match a.code {
        Code::Swift => IcCode::Swift,
        Code::Gadget4 => IcCode::Gadget4,
    };
    check_ics_preset(&preset, code).with_context(|| format!("--for {}", code.name()))?;
    let t_end = preset.simulation.t_end;
    let snapshot_every = a.snapshot_every.unwrap_or(t_end / 60.0);
    if !(snapshot_every.is_finite() && snapshot_every > 0.0 && snapshot_every <= t_end) {
        bail!("--snapshot-every {snapshot_every}: allowed 0 < SIM_TIME <= t_end ({t_end})");
    }
    let positive = |flag: &str, v: f64| -> Result<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            bail!("{flag} {v}: allowed a finite number > 0")
        }
    };
    let units = match (a.unit_length_cm, a.unit_mass_g) {
        (None, None) => Units::default(),
        (Some(l), Some(m)) => Units::gravity_one(
            positive("--unit-length-cm", l)?,
            positive("--unit-mass-g", m)?,
        ),
        _ => bail!("--unit-length-cm, --unit-mass-g: give both or neither"),
    };
    if a.out.exists() && !a.out.is_dir() {
        bail!("--out {}: exists and is not a directory", a.out.display());
    }
    let taken: Vec<&str> = code
        .file_names()
        .iter()
        .copied()
        .filter(|f| a.out.join(f).exists())
        .collect();
    if !taken.is_empty() {
        bail!(
            "--out {}: already holds {}; choose another directory (nothing is overwritten)",
            a.out.display(),
            taken.join(", ")
        );
    }
    let pool = a.sim.pool()?;
    let sim = pool.install(|| Simulation::new(&preset))?;
    let opts = IcOptions {
        code,
        units,
        snapshot_every,
        command: command_line(),
    };
    let files =
        write_ics(&a.out, &sim, &opts).with_context(|| format!("--out {}", a.out.display()))?;
    eprintln!(
        "{}: {} particles of {} for {}",
        a.out.display(),
        sim.particles().len(),
        preset.source_name,
        code.name()
    );
    for f in &files.files {
        println!("{}", f.display());
    }
    Ok(())
}

#[cfg(not(feature = "snapshots"))]
pub fn run(_a: &IcsArgs) -> Result<()> {
    bail!("ics: this vplanet was built without the `snapshots` feature (HDF5)")
}
