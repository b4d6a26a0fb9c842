//! Writing snapshots: one HDF5 file per snapshot, GADGET-4 layout plus the
//! [`VPLANET_GROUP`] restart group, written to a temporary name and renamed into place.

use std::io::Write;
use std::path::{Path, PathBuf};

use hdf5_pure::{AttrValue, FileBuilder, GroupBuilder, H5Element};

use super::{FORMAT_VERSION, NUM_TYPES, SnapshotError, Units, VPLANET_GROUP};
use crate::sim::config::{Boundary, IdealVariable, Model};
use crate::sim::{Checkpoint, OutputState, Simulation};

/// How snapshots are written (default: 1 pc / 1 Msun units, uncompressed).
#[derive(Clone, Debug, Default)]
pub struct WriteOptions {
    /// The unit system recorded in the header (the simulation itself is dimensionless
    /// with G = 1; default 1 pc and 1 Msun, see [`Units::gravity_one`]).
    pub units: Units,
    /// Chunked, shuffled, gzip-compressed particle datasets (smaller, slower to write).
    pub compress: bool,
}

/// `snap_000.hdf5`, `snap_001.hdf5`, ... (the GADGET naming).
pub fn snapshot_file_name(index: u64) -> String {
    format!("snap_{index:03}.hdf5")
}

/// Rows per chunk of compressed datasets.
const CHUNK_ROWS: usize = 65_536;

/// Writes the state of `sim` to `path` as a GADGET-4-style snapshot that is also a
/// complete restart file ([`super::read_restart`]). The file is written as
/// `.NAME.tmp` next to `path`, synced, and renamed, so a killed run never leaves a
/// torn snapshot under the final name.
pub fn write_snapshot(
    path: &Path,
    sim: &Simulation,
    opts: &WriteOptions,
) -> Result<(), SnapshotError> {
    write_snapshot_at(path, sim, sim.time(), opts)
}

/// Like [`write_snapshot`], at an output time `time` inside the last step
/// ([`Simulation::output_window`]): `Header/Time` is `time` and `PartType0/Coordinates`
/// the positions predicted at it ([`Simulation::predict`]); the run is not changed. The
/// restart group keeps the exact integrator state (its `Time`, the step's positions in
/// `VirtualPlanetarium/StepCoordinates` when they differ from `Coordinates`), so a
/// restart from the file continues bit-identically.
pub fn write_snapshot_at(
    path: &Path,
    sim: &Simulation,
    time: f64,
    opts: &WriteOptions,
) -> Result<(), SnapshotError> {
    let predicted = sim
        .predict(time)
        .map_err(|source| SnapshotError::OutputTime {
            file: path.to_path_buf(),
            source,
        })?;
    write_atomically(path, |tmp| write_contents(tmp, sim, &predicted, opts))
}

/// Writes `path` through `fill` on `.NAME.tmp` next to it, syncs it, and renames it into
/// place (then syncs the directory, best effort). On failure the temporary file is
/// removed and whatever was at `path` before is left untouched.
pub(super) fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), SnapshotError>,
) -> Result<(), SnapshotError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "snapshot.hdf5".into());
    let tmp = dir.join(format!(".{name}.tmp"));
    let _ = std::fs::remove_file(&tmp);
    let result = fill(&tmp).and_then(|()| {
        let io = |what| {
            let file = tmp.clone();
            move |source| SnapshotError::Io { file, what, source }
        };
        std::fs::File::open(&tmp)
            .and_then(|f| f.sync_all())
            .map_err(io("syncing the temporary file"))?;
        std::fs::rename(&tmp, path).map_err(|source| SnapshotError::Io {
            file: path.to_path_buf(),
            what: "renaming the temporary file into place",
            source,
        })?;
        // Make the rename durable (best effort: not every file system syncs directories).
        if let Ok(d) = std::fs::File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn write_contents(
    tmp: &Path,
    sim: &Simulation,
    out: &OutputState,
    opts: &WriteOptions,
) -> Result<(), SnapshotError> {
    let mut file = FileBuilder::new();

    // Header (GADGET-4 names and types).
    let mut header = file.create_group("Header");
    write_header(
        &mut header,
        &HeaderValues::of(sim, out.time, opts.units, None),
    );
    file.add_group(header.finish());
    let cp = sim.checkpoint();
    let mut density = Vec::new();
    sim.particle_cell_density(&mut density);
    gas_group(&mut file, sim, &cp, out, &density, opts);
    restart_group(&mut file, sim, &cp, out, opts);
    write_file(tmp, file)
}

/// `PartType0`: the gas particles under GADGET-4's names, in the simulation's current
/// order (the order is part of the state).
fn gas_group(
    file: &mut FileBuilder,
    sim: &Simulation,
    cp: &Checkpoint,
    out: &OutputState,
    density: &[f32],
    opts: &WriteOptions,
) {
    let preset = sim.preset();
    let p = &cp.particles;
    let q = &out.particles;
    let n = p.len();
    let mut gas = file.create_group("PartType0");
    let masses = vec![p.particle_mass; n];
    let c = opts.compress;
    dataset_rows(&mut gas, "Coordinates", &interleave(&q.x, &q.y, &q.z), 3, c);
    dataset_rows(
        &mut gas,
        "Velocities",
        &interleave(&p.vx, &p.vy, &p.vz),
        3,
        c,
    );
    dataset_rows(&mut gas, "Masses", &masses, 1, c);
    dataset_rows(&mut gas, "ParticleIDs", &p.id, 1, c);
    dataset_rows(&mut gas, "Density", density, 1, c);
    // The ideal gas: each particle's specific internal energy under GADGET's name, for
    // other codes (u itself with `ideal_variable = "energy"`; with "entropy",
    // `A rho^(gamma-1) / (gamma - 1)` at the cell density above). The restart reads the
    // exact state from the restart group instead.
    let ideal = preset.simulation.model == Model::Ideal;
    if ideal {
        let u: Vec<f32> = match preset.simulation.ideal_variable {
            IdealVariable::Energy => p.thermal.clone(),
            IdealVariable::Entropy => {
                let g = preset.simulation.gamma as f32;
                p.thermal
                    .iter()
                    .zip(density)
                    .map(|(&a, &rho)| a * rho.powf(g - 1.0) / (g - 1.0))
                    .collect()
            }
        };
        dataset_rows(&mut gas, "InternalEnergy", &u, 1, c);
    }
    file.add_group(gas.finish());
}

/// This project's restart group: the preset, the integrator's state and conventions,
/// and (ideal gas) each particle's exact thermal state.
fn restart_group(
    file: &mut FileBuilder,
    sim: &Simulation,
    cp: &Checkpoint,
    out: &OutputState,
    opts: &WriteOptions,
) {
    let preset = sim.preset();
    let p = &cp.particles;
    let q = &out.particles;
    let c = opts.compress;
    let ideal = preset.simulation.model == Model::Ideal;
    let variable = match preset.simulation.ideal_variable {
        IdealVariable::Energy => "energy",
        IdealVariable::Entropy => "entropy",
    };
    let mut vp = file.create_group(VPLANET_GROUP);
    let text = |s: &str| AttrValue::VarLenString(s.to_string());
    vp.set_attr("FormatVersion", AttrValue::U32(FORMAT_VERSION));
    vp.set_attr("Preset", text(&preset.to_toml()));
    vp.set_attr("PresetSource", text(&preset.source_name));
    vp.set_attr("Seed", AttrValue::I64(preset.simulation.seed));
    let boundary = match preset.simulation.boundary {
        Boundary::Isolated => "isolated",
        _ => "periodic",
    };
    vp.set_attr("Boundary", text(boundary));
    vp.set_attr("Time", AttrValue::F64(cp.time));
    vp.set_attr("OutputTime", AttrValue::F64(out.time));
    vp.set_attr("Step", AttrValue::U64(cp.step));
    vp.set_attr("LastTimeStep", AttrValue::F64(cp.last_time_step));
    vp.set_attr("DriftSinceSort", AttrValue::F64(cp.drift_since_sort));
    vp.set_attr("MaxSpeed", AttrValue::F64(cp.max_speed));
    vp.set_attr("MaxAccel", AttrValue::F64(cp.max_accel));
    vp.set_attr("ParticleMass", AttrValue::F32(p.particle_mass));
    vp.set_attr(
        "VelocityConvention",
        text(
            "PartType0/Coordinates are the positions at Header/Time (predicted along the \
             leapfrog drift of the step that reached it: x(t) = x_step - (Time - t) v); \
             PartType0/Velocities are that step's half-step (drift) velocities \
             v(Time - LastTimeStep/2), not synchronized, so that a restart continues \
             bit-identically; VirtualPlanetarium/Time is the integrator's time",
        ),
    );
    vp.set_attr(
        "DensityConvention",
        text("PartType0/Density is the density of the particle's grid cell (code units)"),
    );
    if q.x != p.x || q.y != p.y || q.z != p.z {
        dataset_rows(
            &mut vp,
            "StepCoordinates",
            &interleave(&p.x, &p.y, &p.z),
            3,
            c,
        );
    }
    if ideal {
        // The exact per-particle state a restart continues from (format version 3).
        vp.set_attr("ThermalVariable", text(variable));
        vp.set_attr(
            "ThermalConvention",
            text(
                "VirtualPlanetarium/ThermalState is each particle's thermal state in the \
                 order of PartType0, exactly as the integrator holds it: the specific \
                 internal energy u (ThermalVariable = \"energy\") or the entropy function \
                 A = p / rho^gamma (ThermalVariable = \"entropy\"), code units; \
                 PartType0/InternalEnergy is u, for other codes",
            ),
        );
        dataset_rows(&mut vp, "ThermalState", &p.thermal, 1, c);
    }
    let slabs: Vec<u64> = cp.slab_starts.iter().map(|&s| s as u64).collect();
    vp.create_dataset("SlabStarts").with_u64_data(&slabs);
    file.add_group(vp.finish());
}

/// Serialises `file` onto `path` (created or truncated) and flushes it to the OS; the
/// caller syncs and renames.
pub(super) fn write_file(path: &Path, file: FileBuilder) -> Result<(), SnapshotError> {
    let out = std::fs::File::create(path).map_err(|source| SnapshotError::Io {
        file: path.to_path_buf(),
        what: "creating the file",
        source,
    })?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, out);
    file.finish_to(&mut w)
        .map_err(|source| SnapshotError::Write {
            file: path.to_path_buf(),
            object: "the file".into(),
            source,
        })?;
    w.flush().map_err(|source| SnapshotError::Io {
        file: path.to_path_buf(),
        what: "writing the file",
        source,
    })
}

/// The values of a GADGET-4 `Header` with gas particles only.
pub(super) struct HeaderValues {
    /// Gas particles (this file and in total: one file).
    pub num_part: u64,
    /// `MassTable[0]` (0: per-particle `Masses`).
    pub mass_table_gas: f64,
    /// `Time`.
    pub time: f64,
    /// Box sides (a scalar `BoxSize` is written when they are equal).
    pub box_size: [f64; 3],
    /// The units (in the header, GADGET style).
    pub units: Units,
    /// `Flag_Entropy_ICs` (initial conditions only; `Some(0)`: `InternalEnergy` holds
    /// the specific internal energy).
    pub flag_entropy_ics: Option<u32>,
}

impl HeaderValues {
    /// The header of a file holding all of `sim`'s particles as gas, with per-particle
    /// `Masses`, at `time`.
    pub fn of(sim: &Simulation, time: f64, units: Units, flag_entropy_ics: Option<u32>) -> Self {
        Self {
            num_part: sim.particles().len() as u64,
            mass_table_gas: 0.0,
            time,
            box_size: sim.box_size().map(f64::from),
            units,
            flag_entropy_ics,
        }
    }
}

/// Writes the `Header` attributes (GADGET-4 names and types).
pub(super) fn write_header(header: &mut GroupBuilder, v: &HeaderValues) {
    let mut this_file = [0u64; NUM_TYPES];
    this_file[0] = v.num_part;
    let mut mass_table = [0f64; NUM_TYPES];
    mass_table[0] = v.mass_table_gas;
    let b = v.box_size;
    let cubic = b[0] == b[1] && b[1] == b[2];
    header.set_attr("NumPart_ThisFile", AttrValue::U64Array(this_file.to_vec()));
    header.set_attr("NumPart_Total", AttrValue::U64Array(this_file.to_vec()));
    header.set_attr(
        "NumPart_Total_HighWord",
        AttrValue::U32Array(vec![0; NUM_TYPES]),
    );
    // MassTable 0 means "see PartType0/Masses".
    header.set_attr("MassTable", AttrValue::F64Array(mass_table.to_vec()));
    header.set_attr("Time", AttrValue::F64(v.time));
    header.set_attr("Redshift", AttrValue::F64(0.0));
    if cubic {
        header.set_attr("BoxSize", AttrValue::F64(b[0]));
    } else {
        header.set_attr("BoxSize", AttrValue::F64Array(b.to_vec()));
    }
    header.set_attr("NumFilesPerSnapshot", AttrValue::U32(1));
    if let Some(flag) = v.flag_entropy_ics {
        header.set_attr("Flag_Entropy_ICs", AttrValue::U32(flag));
    }
    header.set_attr("Omega0", AttrValue::F64(0.0));
    header.set_attr("OmegaLambda", AttrValue::F64(0.0));
    header.set_attr("HubbleParam", AttrValue::F64(1.0));
    header.set_attr("UnitLength_in_cm", AttrValue::F64(v.units.length_cm));
    header.set_attr("UnitMass_in_g", AttrValue::F64(v.units.mass_g));
    header.set_attr(
        "UnitVelocity_in_cm_per_s",
        AttrValue::F64(v.units.velocity_cm_per_s),
    );
}

/// `[x0, y0, z0, x1, ...]` from three component arrays.
pub(super) fn interleave(a: &[f32], b: &[f32], c: &[f32]) -> Vec<f32> {
    let mut v = Vec::with_capacity(3 * a.len());
    for i in 0..a.len() {
        v.extend_from_slice(&[a[i], b[i], c[i]]);
    }
    v
}

/// A dataset of `data.len() / cols` rows of `cols` values (`cols == 1`:
/// one-dimensional); chunked, shuffled and gzip-compressed when `compress`.
pub(super) fn dataset_rows<T: H5Element>(
    group: &mut GroupBuilder,
    name: &str,
    data: &[T],
    cols: usize,
    compress: bool,
) {
    let rows = data.len() / cols.max(1);
    let ds = group.create_dataset(name);
    ds.with_data(data);
    let chunk = CHUNK_ROWS.min(rows) as u64;
    if cols == 1 {
        ds.with_shape(&[rows as u64]);
        if compress && rows > 0 {
            ds.with_chunks(&[chunk]).with_shuffle().with_deflate(4);
        }
    } else {
        ds.with_shape(&[rows as u64, cols as u64]);
        if compress && rows > 0 {
            ds.with_chunks(&[chunk, cols as u64])
                .with_shuffle()
                .with_deflate(4);
        }
    }
}
