//! Restart files: a snapshot written by vplanet read back into the preset and the
//! [`Checkpoint`] that continue the run bit-identically.

use std::path::{Path, PathBuf};

use super::{Attrs, ReadOptions, group, has_group, open, read_snapshot};
use crate::sim::config::{IdealVariable, Model};
use crate::sim::{Checkpoint, Particles, Preset, Simulation};
use crate::snapshot::{FORMAT_VERSION, Header, SnapshotError, Subsample, VPLANET_GROUP};

/// A restart file read back: the preset and the state to restore.
#[derive(Clone, Debug)]
pub struct RestartState {
    /// The file.
    pub file: PathBuf,
    /// The preset stored in the file.
    pub preset: Preset,
    /// The simulation state.
    pub checkpoint: Checkpoint,
    /// The file's header.
    pub header: Header,
}

impl RestartState {
    /// Builds the simulation; it continues bit-identically to the run that wrote the
    /// file.
    pub fn into_simulation(self) -> Result<Simulation, SnapshotError> {
        Simulation::restore(&self.preset, self.checkpoint).map_err(|source| {
            SnapshotError::Restore {
                file: self.file,
                source,
            }
        })
    }
}

/// Reads a snapshot written by [`super::write_snapshot`] as a restart file.
pub fn read_restart(path: &Path) -> Result<RestartState, SnapshotError> {
    let stored = read_run_group(path)?;
    let snap = read_snapshot(
        path,
        &ReadOptions {
            types: vec![0],
            subsample: Subsample::ALL,
            velocities: true,
            extras: false,
        },
    )?;
    let gas = snap.part(0).cloned().unwrap_or_default();
    let particles = restart_particles(path, &gas, &stored)?;
    let StoredRun {
        preset,
        slab_starts,
        time,
        step,
        last_time_step,
        drift_since_sort,
        max_speed,
        max_accel,
        ..
    } = stored;
    Ok(RestartState {
        file: path.to_path_buf(),
        preset,
        checkpoint: Checkpoint {
            particles,
            time,
            step,
            last_time_step,
            drift_since_sort,
            slab_starts,
            max_speed,
            max_accel,
        },
        header: snap.header,
    })
}

/// What the file's vplanet group stores beyond the particles.
struct StoredRun {
    preset: Preset,
    slab_starts: Vec<usize>,
    time: f64,
    step: u64,
    last_time_step: f64,
    drift_since_sort: f64,
    max_speed: f64,
    max_accel: f64,
    particle_mass: f32,
    /// The step's own positions (object name, values) where the snapshot's are predicted.
    step_coordinates: Option<(String, Vec<f32>)>,
    /// The ideal gas's per-particle thermal state (empty for the other models).
    thermal: Vec<f32>,
}

/// Reads the vplanet group: the format version, the preset, the sort state, the clock
/// and the particles' mass, step positions and thermal state.
fn read_run_group(path: &Path) -> Result<StoredRun, SnapshotError> {
    let file = open(path)?;
    if !has_group(&file, path, VPLANET_GROUP)? {
        return Err(SnapshotError::Invalid {
            file: path.to_path_buf(),
            object: VPLANET_GROUP.into(),
            reason: "missing: not a restart file written by vplanet (snapshots of other \
                     codes can be played with `vplanet export --snapshots`, not restarted)"
                .into(),
        });
    }
    let g = group(&file, path, VPLANET_GROUP)?;
    let a = Attrs::of(&g, path, VPLANET_GROUP)?;
    if let Some(v) = a.counts("FormatVersion")?.and_then(|v| v.first().copied())
        && v > u64::from(FORMAT_VERSION)
    {
        return Err(SnapshotError::Invalid {
            file: path.to_path_buf(),
            object: format!("{VPLANET_GROUP}/FormatVersion"),
            reason: format!(
                "{v}: written by a newer vplanet; this one reads versions 1 ..= {FORMAT_VERSION}"
            ),
        });
    }
    let text = a.required_text("Preset")?;
    let name = format!("{} ({VPLANET_GROUP}/Preset)", path.display());
    let preset = Preset::from_toml(&text, &name, &[]).map_err(|source| SnapshotError::Preset {
        file: path.to_path_buf(),
        source,
    })?;
    let slab_object = format!("{VPLANET_GROUP}/SlabStarts");
    let names = g.datasets().map_err(|source| SnapshotError::Read {
        file: path.to_path_buf(),
        object: VPLANET_GROUP.into(),
        source,
    })?;
    if !names.iter().any(|n| n == "SlabStarts") {
        return Err(SnapshotError::Missing {
            file: path.to_path_buf(),
            object: slab_object,
        });
    }
    let slab_starts: Vec<usize> = g
        .dataset("SlabStarts")
        .and_then(|d| d.read_u64())
        .map_err(|source| SnapshotError::Read {
            file: path.to_path_buf(),
            object: slab_object.clone(),
            source,
        })?
        .into_iter()
        .map(|s| s as usize)
        .collect();
    // Exact: the attributes hold the values at their written widths (f64, u64, f32).
    let time = a.required_float("Time")?;
    let step = a.required_count("Step")?;
    let last_time_step = a.required_float("LastTimeStep")?;
    let drift_since_sort = a.required_float("DriftSinceSort")?;
    let max_speed = a.required_float("MaxSpeed")?;
    let max_accel = a.required_float("MaxAccel")?;
    let particle_mass = a.required_float("ParticleMass")? as f32;
    // Written when the snapshot's time is before the integrator's (a predicted output):
    // the step's own positions, which the restart continues from.
    let step_coordinates = if names.iter().any(|n| n == "StepCoordinates") {
        let object = format!("{VPLANET_GROUP}/StepCoordinates");
        let v = g
            .dataset("StepCoordinates")
            .and_then(|d| d.read_f32())
            .map_err(|source| SnapshotError::Read {
                file: path.to_path_buf(),
                object: object.clone(),
                source,
            })?;
        Some((object, v))
    } else {
        None
    };
    let thermal = read_thermal_state(path, &g, &a, &names, &preset)?;
    drop(g);
    drop(file);
    Ok(StoredRun {
        preset,
        slab_starts,
        time,
        step,
        last_time_step,
        drift_since_sort,
        max_speed,
        max_accel,
        particle_mass,
        step_coordinates,
        thermal,
    })
}

/// The gas particles of the snapshot as the simulation stores them: 32-bit IDs, the
/// step's positions where the file has them, the thermal state one per particle.
fn restart_particles(
    path: &Path,
    gas: &super::PartTypeData,
    stored: &StoredRun,
) -> Result<Particles, SnapshotError> {
    let n = gas.len();
    let mut ids = Vec::with_capacity(n);
    for &id in &gas.ids {
        ids.push(u32::try_from(id).map_err(|_| SnapshotError::Invalid {
            file: path.to_path_buf(),
            object: "PartType0/ParticleIDs".into(),
            reason: format!("{id} does not fit this simulation's 32-bit IDs"),
        })?);
    }
    let axis = |v: &[f64], k: usize| -> Vec<f32> { (0..n).map(|i| v[3 * i + k] as f32).collect() };
    let [x, y, z] = match &stored.step_coordinates {
        None => [0, 1, 2].map(|k| axis(&gas.coordinates, k)),
        Some((object, v)) => {
            if v.len() != 3 * n {
                return Err(SnapshotError::Invalid {
                    file: path.to_path_buf(),
                    object: object.clone(),
                    reason: format!(
                        "{} values, expected 3 x {n} (one row per particle of PartType0)",
                        v.len()
                    ),
                });
            }
            [0, 1, 2].map(|k| (0..n).map(|i| v[3 * i + k]).collect())
        }
    };
    let thermal = &stored.thermal;
    if !thermal.is_empty() && thermal.len() != n {
        return Err(SnapshotError::Invalid {
            file: path.to_path_buf(),
            object: format!("{VPLANET_GROUP}/ThermalState"),
            reason: format!(
                "{} values, expected {n} (one per particle of PartType0)",
                thermal.len()
            ),
        });
    }
    Ok(Particles {
        x,
        y,
        z,
        vx: axis(&gas.velocities, 0),
        vy: axis(&gas.velocities, 1),
        vz: axis(&gas.velocities, 2),
        id: ids,
        thermal: thermal.clone(),
        particle_mass: stored.particle_mass,
    })
}

/// The ideal gas's per-particle thermal state (`ThermalState`, format version 3), empty
/// for the other models. Refused: missing for `model = "ideal"`, present for another
/// model, or a `ThermalVariable` other than the stored preset's `ideal_variable` (the
/// values would be read as the wrong quantity). The values themselves are checked with
/// the rest of the checkpoint (`restart_check.rs`: finite, >= 0).
fn read_thermal_state(
    path: &Path,
    g: &hdf5_pure::Group,
    a: &Attrs<'_>,
    names: &[String],
    preset: &Preset,
) -> Result<Vec<f32>, SnapshotError> {
    let object = format!("{VPLANET_GROUP}/ThermalState");
    let invalid = |object: String, reason: String| SnapshotError::Invalid {
        file: path.to_path_buf(),
        object,
        reason,
    };
    let present = names.iter().any(|n| n == "ThermalState");
    let ideal = preset.simulation.model == Model::Ideal;
    if !ideal {
        if present {
            return Err(invalid(
                object,
                format!(
                    "present, but the stored preset's simulation.model is {:?}: only \
                     model = \"ideal\" carries a per-particle thermal state",
                    preset.simulation.model
                ),
            ));
        }
        return Ok(Vec::new());
    }
    if !present {
        return Err(invalid(
            object,
            "missing: the stored preset has model = \"ideal\", whose restart needs each \
             particle's thermal state (written from format version 3 on; an older file of \
             an ideal-gas run cannot be restarted)"
                .into(),
        ));
    }
    let wanted = match preset.simulation.ideal_variable {
        IdealVariable::Energy => "energy",
        IdealVariable::Entropy => "entropy",
    };
    let variable = a.required_text("ThermalVariable")?;
    if variable != wanted {
        return Err(invalid(
            format!("{VPLANET_GROUP}/ThermalVariable"),
            format!(
                "\"{variable}\", but the stored preset has simulation.ideal_variable = \
                 \"{wanted}\": allowed \"{wanted}\" (the values would be read as the \
                 wrong quantity)"
            ),
        ));
    }
    g.dataset("ThermalState")
        .and_then(|d| d.read_f32())
        .map_err(|source| SnapshotError::Read {
            file: path.to_path_buf(),
            object,
            source,
        })
}

/// What `vplanet ics` recorded in the initial conditions it wrote (the group
/// `VirtualPlanetariumICs`).
#[derive(Clone, Debug)]
pub struct IcProvenance {
    /// The preset the particles were made from (with its overrides applied).
    pub preset: Preset,
    /// The code the files were written for (`swift` or `gadget4`).
    pub code: String,
    /// Added to vplanet's positions in `Coordinates` (zero in files without it).
    pub offset: [f64; 3],
}

/// The group `vplanet ics` writes into its initial conditions.
pub const IC_GROUP: &str = "VirtualPlanetariumICs";

/// Reads [`IcProvenance`] from initial conditions written by `vplanet ics`.
pub fn read_ic_provenance(path: &Path) -> Result<IcProvenance, SnapshotError> {
    let file = open(path)?;
    if !has_group(&file, path, IC_GROUP)? {
        return Err(SnapshotError::Invalid {
            file: path.to_path_buf(),
            object: IC_GROUP.into(),
            reason: "missing: not initial conditions written by `vplanet ics`".into(),
        });
    }
    let a = Attrs::of(&group(&file, path, IC_GROUP)?, path, IC_GROUP)?;
    let text = a.required_text("Preset")?;
    let name = format!("{} ({IC_GROUP}/Preset)", path.display());
    let preset = Preset::from_toml(&text, &name, &[]).map_err(|source| SnapshotError::Preset {
        file: path.to_path_buf(),
        source,
    })?;
    let code = a.required_text("Code")?;
    let offset = match a.floats("Offset")? {
        None => [0.0; 3],
        Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => [v[0], v[1], v[2]],
        Some(v) => {
            return Err(SnapshotError::Invalid {
                file: path.to_path_buf(),
                object: format!("{IC_GROUP}/Offset"),
                reason: format!("{v:?}: allowed three finite numbers"),
            });
        }
    };
    Ok(IcProvenance {
        preset,
        code,
        offset,
    })
}
