//! Writing snapshots: one HDF5 file per snapshot, GADGET-4 layout plus the
//! [`VPLANET_GROUP`] restart group, written to a temporary name and renamed into place.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use hdf5::types::{H5Type, VarLenUnicode};

use super::{FORMAT_VERSION, NUM_TYPES, SnapshotError, Units, VPLANET_GROUP};
use crate::sim::Simulation;
use crate::sim::config::Boundary;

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
    let result = write_contents(&tmp, sim, opts).and_then(|()| {
        let io = |what| {
            let file = tmp.clone();
            move |source| SnapshotError::Io { file, what, source }
        };
        std::fs::File::open(&tmp)
            .and_then(|f| f.sync_all())
            .map_err(io("syncing the temporary snapshot"))?;
        std::fs::rename(&tmp, path).map_err(|source| SnapshotError::Io {
            file: path.to_path_buf(),
            what: "renaming the temporary snapshot into place",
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

fn write_contents(tmp: &Path, sim: &Simulation, opts: &WriteOptions) -> Result<(), SnapshotError> {
    let fail = |object: &str| {
        let file = tmp.to_path_buf();
        let object = object.to_string();
        move |source| SnapshotError::Write {
            file,
            object,
            source,
        }
    };
    let cp = sim.checkpoint();
    let preset = sim.preset();
    let p = &cp.particles;
    let n = p.len();
    // No HDF5 file locking (here and when reading): HDF5 takes flock() locks on
    // descriptors opened without O_CLOEXEC, so a child process spawned meanwhile inherits
    // the lock and later opens fail with EAGAIN. Snapshots never need it: each is written
    // once, under a temporary name, and renamed into place.
    let file = hdf5::File::with_options()
        .with_fapl(|fapl| fapl.file_locking(false))
        .create(tmp)
        .map_err(fail("the file"))?;

    // Header (GADGET-4 names and types).
    let header = file.create_group("Header").map_err(fail("Header"))?;
    let mut this_file = [0u64; NUM_TYPES];
    this_file[0] = n as u64;
    let box_size = sim.box_size().map(f64::from);
    let cubic = box_size[0] == box_size[1] && box_size[1] == box_size[2];
    let h = |name: &str| format!("Header/{name}");
    attr_slice(&header, "NumPart_ThisFile", &this_file).map_err(fail(&h("NumPart_ThisFile")))?;
    attr_slice(&header, "NumPart_Total", &this_file).map_err(fail(&h("NumPart_Total")))?;
    attr_slice(&header, "NumPart_Total_HighWord", &[0u32; NUM_TYPES])
        .map_err(fail(&h("NumPart_Total_HighWord")))?;
    // Per-particle masses are in PartType0/Masses (MassTable 0 means "see Masses").
    attr_slice(&header, "MassTable", &[0f64; NUM_TYPES]).map_err(fail(&h("MassTable")))?;
    attr_scalar(&header, "Time", &cp.time).map_err(fail(&h("Time")))?;
    attr_scalar(&header, "Redshift", &0f64).map_err(fail(&h("Redshift")))?;
    if cubic {
        attr_scalar(&header, "BoxSize", &box_size[0]).map_err(fail(&h("BoxSize")))?;
    } else {
        attr_slice(&header, "BoxSize", &box_size).map_err(fail(&h("BoxSize")))?;
    }
    attr_scalar(&header, "NumFilesPerSnapshot", &1u32).map_err(fail(&h("NumFilesPerSnapshot")))?;
    attr_scalar(&header, "Omega0", &0f64).map_err(fail(&h("Omega0")))?;
    attr_scalar(&header, "OmegaLambda", &0f64).map_err(fail(&h("OmegaLambda")))?;
    attr_scalar(&header, "HubbleParam", &1f64).map_err(fail(&h("HubbleParam")))?;
    attr_scalar(&header, "UnitLength_in_cm", &opts.units.length_cm)
        .map_err(fail(&h("UnitLength_in_cm")))?;
    attr_scalar(&header, "UnitMass_in_g", &opts.units.mass_g).map_err(fail(&h("UnitMass_in_g")))?;
    attr_scalar(
        &header,
        "UnitVelocity_in_cm_per_s",
        &opts.units.velocity_cm_per_s,
    )
    .map_err(fail(&h("UnitVelocity_in_cm_per_s")))?;

    // Gas particles, in the simulation's current order (the order is part of the state).
    let gas = file.create_group("PartType0").map_err(fail("PartType0"))?;
    let interleave = |a: &[f32], b: &[f32], c: &[f32]| -> Vec<f32> {
        let mut v = Vec::with_capacity(3 * a.len());
        for i in 0..a.len() {
            v.extend_from_slice(&[a[i], b[i], c[i]]);
        }
        v
    };
    let mut density = Vec::new();
    sim.particle_cell_density(&mut density);
    let masses = vec![p.particle_mass; n];
    let c = opts.compress;
    dataset_rows(&gas, "Coordinates", &interleave(&p.x, &p.y, &p.z), n, 3, c)
        .map_err(fail("PartType0/Coordinates"))?;
    dataset_rows(
        &gas,
        "Velocities",
        &interleave(&p.vx, &p.vy, &p.vz),
        n,
        3,
        c,
    )
    .map_err(fail("PartType0/Velocities"))?;
    dataset_rows(&gas, "Masses", &masses, n, 1, c).map_err(fail("PartType0/Masses"))?;
    dataset_rows(&gas, "ParticleIDs", &p.id, n, 1, c).map_err(fail("PartType0/ParticleIDs"))?;
    dataset_rows(&gas, "Density", &density, n, 1, c).map_err(fail("PartType0/Density"))?;

    // This project's restart data.
    let vp = file
        .create_group(VPLANET_GROUP)
        .map_err(fail(VPLANET_GROUP))?;
    let v = |name: &str| format!("{VPLANET_GROUP}/{name}");
    let text = |s: &str| VarLenUnicode::from_str(s).unwrap_or_default();
    attr_scalar(&vp, "FormatVersion", &FORMAT_VERSION).map_err(fail(&v("FormatVersion")))?;
    attr_scalar(&vp, "Preset", &text(&preset.to_toml())).map_err(fail(&v("Preset")))?;
    attr_scalar(&vp, "PresetSource", &text(&preset.source_name))
        .map_err(fail(&v("PresetSource")))?;
    attr_scalar(&vp, "Seed", &preset.simulation.seed).map_err(fail(&v("Seed")))?;
    let boundary = match preset.simulation.boundary {
        Boundary::Isolated => "isolated",
        _ => "periodic",
    };
    attr_scalar(&vp, "Boundary", &text(boundary)).map_err(fail(&v("Boundary")))?;
    attr_scalar(&vp, "Time", &cp.time).map_err(fail(&v("Time")))?;
    attr_scalar(&vp, "Step", &cp.step).map_err(fail(&v("Step")))?;
    attr_scalar(&vp, "LastTimeStep", &cp.last_time_step).map_err(fail(&v("LastTimeStep")))?;
    attr_scalar(&vp, "DriftSinceSort", &cp.drift_since_sort).map_err(fail(&v("DriftSinceSort")))?;
    attr_scalar(&vp, "MaxSpeed", &cp.max_speed).map_err(fail(&v("MaxSpeed")))?;
    attr_scalar(&vp, "MaxAccel", &cp.max_accel).map_err(fail(&v("MaxAccel")))?;
    attr_scalar(&vp, "ParticleMass", &p.particle_mass).map_err(fail(&v("ParticleMass")))?;
    attr_scalar(
        &vp,
        "VelocityConvention",
        &text(
            "PartType0/Velocities are the leapfrog half-step velocities v(Time - LastTimeStep/2) \
             (not synchronized), so that a restart continues bit-identically",
        ),
    )
    .map_err(fail(&v("VelocityConvention")))?;
    attr_scalar(
        &vp,
        "DensityConvention",
        &text("PartType0/Density is the density of the particle's grid cell (code units)"),
    )
    .map_err(fail(&v("DensityConvention")))?;
    let slabs: Vec<u64> = cp.slab_starts.iter().map(|&s| s as u64).collect();
    vp.new_dataset::<u64>()
        .shape(slabs.len())
        .create("SlabStarts")
        .and_then(|d| d.write_raw(&slabs))
        .map_err(fail(&v("SlabStarts")))?;
    drop((header, gas, vp));
    file.close().map_err(fail("the file (closing)"))
}

fn attr_scalar<T: H5Type>(loc: &hdf5::Location, name: &str, value: &T) -> hdf5::Result<()> {
    loc.new_attr::<T>()
        .shape(())
        .create(name)?
        .write_scalar(value)
}

fn attr_slice<T: H5Type>(loc: &hdf5::Location, name: &str, values: &[T]) -> hdf5::Result<()> {
    loc.new_attr::<T>()
        .shape(values.len())
        .create(name)?
        .write_raw(values)
}

/// A dataset of `rows` rows of `cols` values (`cols == 1`: one-dimensional).
fn dataset_rows<T: H5Type>(
    group: &hdf5::Group,
    name: &str,
    data: &[T],
    rows: usize,
    cols: usize,
    compress: bool,
) -> hdf5::Result<()> {
    let builder = group.new_dataset::<T>();
    let chunk = CHUNK_ROWS.min(rows);
    let ds = match (cols, compress && rows > 0) {
        (1, false) => builder.shape(rows).create(name)?,
        (1, true) => builder
            .shape(rows)
            .chunk(chunk)
            .shuffle()
            .deflate(4)
            .create(name)?,
        (_, false) => builder.shape((rows, cols)).create(name)?,
        (_, true) => builder
            .shape((rows, cols))
            .chunk((chunk, cols))
            .shuffle()
            .deflate(4)
            .create(name)?,
    };
    ds.write_raw(data)
}
