//! Reading snapshots: headers, particle types (one or several files per snapshot,
//! chunked and compressed datasets, any integer or float type HDF5 can convert), the
//! deterministic subsample, and restart files.

use std::path::{Path, PathBuf};

use hdf5::types::{H5Type, VarLenUnicode};

use super::{Header, NUM_TYPES, SnapshotError, Subsample, Units, VPLANET_GROUP};
use crate::sim::{Checkpoint, Particles, Preset, Simulation};

/// Rows read at once from a big dataset (bounds memory while subsampling).
const BLOCK_ROWS: usize = 1 << 20;

/// What to read from a snapshot.
#[derive(Clone, Debug)]
pub struct ReadOptions {
    /// Particle types to read (others are skipped).
    pub types: Vec<u8>,
    /// Which particles to keep (by ID).
    pub subsample: Subsample,
    /// Read `Velocities` (required then).
    pub velocities: bool,
    /// Read `Masses` (or the `MassTable` entry) and, for gas, `Density` where present.
    pub extras: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            types: (0..NUM_TYPES as u8).collect(),
            subsample: Subsample::ALL,
            velocities: true,
            extras: true,
        }
    }
}

/// The particles of one type, in file order (files in order), after subsampling.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PartTypeData {
    /// GADGET particle type (0 ..= 5).
    pub ptype: u8,
    /// `ParticleIDs`.
    pub ids: Vec<u64>,
    /// `Coordinates`, `[x0, y0, z0, x1, ...]`.
    pub coordinates: Vec<f64>,
    /// `Velocities` (empty unless read).
    pub velocities: Vec<f64>,
    /// `Masses`, or the `MassTable` value for every particle (empty unless read).
    pub masses: Vec<f64>,
    /// Gas `Density` (empty unless read and present in every file).
    pub density: Vec<f64>,
}

impl PartTypeData {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
}

/// One snapshot (all its files).
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Its files, in order.
    pub files: Vec<PathBuf>,
    /// The header of the first file, with `num_part_this_file` summed over the files
    /// read.
    pub header: Header,
    /// The types read that have particles.
    pub parts: Vec<PartTypeData>,
}

impl Snapshot {
    /// The particles of type `t`, if read.
    pub fn part(&self, t: u8) -> Option<&PartTypeData> {
        self.parts.iter().find(|p| p.ptype == t)
    }
}

fn open(path: &Path) -> Result<hdf5::File, SnapshotError> {
    hdf5::File::with_options()
        .with_fapl(|fapl| fapl.file_locking(false))
        .open(path)
        .map_err(|source| SnapshotError::Open {
            file: path.to_path_buf(),
            source,
        })
}

fn group(file: &hdf5::File, path: &Path, name: &str) -> Result<hdf5::Group, SnapshotError> {
    if !file.link_exists(name) {
        return Err(SnapshotError::Missing {
            file: path.to_path_buf(),
            object: name.into(),
        });
    }
    file.group(name).map_err(|source| SnapshotError::Read {
        file: path.to_path_buf(),
        object: name.into(),
        source,
    })
}

/// Reads attribute `name` of `loc` (named `owner` in errors); `None` if absent.
fn attr<T: H5Type>(
    loc: &hdf5::Location,
    path: &Path,
    owner: &str,
    name: &str,
) -> Result<Option<Vec<T>>, SnapshotError> {
    let object = || format!("{owner}/{name}");
    let names = loc.attr_names().map_err(|source| SnapshotError::Read {
        file: path.to_path_buf(),
        object: owner.into(),
        source,
    })?;
    if !names.iter().any(|n| n == name) {
        return Ok(None);
    }
    loc.attr(name)
        .and_then(|a| a.read_raw::<T>())
        .map(Some)
        .map_err(|source| SnapshotError::Read {
            file: path.to_path_buf(),
            object: object(),
            source,
        })
}

fn required<T: H5Type>(
    loc: &hdf5::Location,
    path: &Path,
    owner: &str,
    name: &str,
) -> Result<Vec<T>, SnapshotError> {
    let v = attr::<T>(loc, path, owner, name)?.ok_or_else(|| SnapshotError::Missing {
        file: path.to_path_buf(),
        object: format!("{owner}/{name}"),
    })?;
    if v.is_empty() {
        return Err(SnapshotError::Invalid {
            file: path.to_path_buf(),
            object: format!("{owner}/{name}"),
            reason: "empty".into(),
        });
    }
    Ok(v)
}

fn per_type<T: Copy + Default>(v: &[T]) -> [T; NUM_TYPES] {
    let mut out = [T::default(); NUM_TYPES];
    for (o, x) in out.iter_mut().zip(v) {
        *o = *x;
    }
    out
}

fn units_of(file: &hdf5::File, path: &Path) -> Result<Option<Units>, SnapshotError> {
    // GADGET-4 / AREPO (Header or Parameters).
    for owner in ["Header", "Parameters"] {
        if !file.link_exists(owner) {
            continue;
        }
        let g = group(file, path, owner)?;
        let l = attr::<f64>(&g, path, owner, "UnitLength_in_cm")?;
        let m = attr::<f64>(&g, path, owner, "UnitMass_in_g")?;
        let v = attr::<f64>(&g, path, owner, "UnitVelocity_in_cm_per_s")?;
        if let (Some(l), Some(m), Some(v)) = (l, m, v)
            && let (Some(&l), Some(&m), Some(&v)) = (l.first(), m.first(), v.first())
        {
            let u = Units {
                length_cm: l,
                mass_g: m,
                velocity_cm_per_s: v,
            };
            if u.is_valid() {
                return Ok(Some(u));
            }
        }
    }
    // SWIFT.
    if file.link_exists("Units") {
        let g = group(file, path, "Units")?;
        let l = attr::<f64>(&g, path, "Units", "Unit length in cgs (U_L)")?;
        let m = attr::<f64>(&g, path, "Units", "Unit mass in cgs (U_M)")?;
        let t = attr::<f64>(&g, path, "Units", "Unit time in cgs (U_t)")?;
        if let (Some(l), Some(m), Some(t)) = (l, m, t)
            && let (Some(&l), Some(&m), Some(&t)) = (l.first(), m.first(), t.first())
        {
            let u = Units {
                length_cm: l,
                mass_g: m,
                velocity_cm_per_s: l / t,
            };
            if u.is_valid() {
                return Ok(Some(u));
            }
        }
    }
    Ok(None)
}

fn header_of(file: &hdf5::File, path: &Path) -> Result<Header, SnapshotError> {
    let g = group(file, path, "Header")?;
    let o = "Header";
    let this_file = required::<u64>(&g, path, o, "NumPart_ThisFile")?;
    let total = required::<u64>(&g, path, o, "NumPart_Total")?;
    let high = attr::<u64>(&g, path, o, "NumPart_Total_HighWord")?.unwrap_or_default();
    let mass_table = attr::<f64>(&g, path, o, "MassTable")?.unwrap_or_default();
    let time = required::<f64>(&g, path, o, "Time")?[0];
    let redshift = attr::<f64>(&g, path, o, "Redshift")?
        .and_then(|v| v.first().copied())
        .unwrap_or(0.0);
    let box_size = match attr::<f64>(&g, path, o, "BoxSize")? {
        None => [0.0; 3],
        Some(v) if v.len() >= 3 => [v[0], v[1], v[2]],
        Some(v) => [v.first().copied().unwrap_or(0.0); 3],
    };
    let files = attr::<u32>(&g, path, o, "NumFilesPerSnapshot")?
        .and_then(|v| v.first().copied())
        .unwrap_or(1)
        .max(1);
    let mut num_part_total = per_type(&total);
    for (t, h) in num_part_total.iter_mut().zip(per_type(&high)) {
        *t += h << 32;
    }
    if !time.is_finite() {
        return Err(SnapshotError::Invalid {
            file: path.to_path_buf(),
            object: "Header/Time".into(),
            reason: format!("{time} is not finite"),
        });
    }
    Ok(Header {
        num_part_this_file: per_type(&this_file),
        num_part_total,
        mass_table: per_type(&mass_table),
        time,
        redshift,
        box_size,
        num_files_per_snapshot: files,
        units: units_of(file, path)?,
    })
}

/// Reads the `Header` of one snapshot file.
pub fn read_header(path: &Path) -> Result<Header, SnapshotError> {
    header_of(&open(path)?, path)
}

/// Splits `snap_000.3.hdf5` into (`snap_000`, 3, `hdf5`).
fn multi_file_parts(path: &Path) -> Option<(String, u32, String)> {
    let name = path.file_name()?.to_str()?;
    let (rest, ext) = name.rsplit_once('.')?;
    let (stem, index) = rest.rsplit_once('.')?;
    if stem.is_empty() || index.is_empty() || !index.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((stem.to_string(), index.parse().ok()?, ext.to_string()))
}

/// The files of the snapshot that `path` belongs to: `[path]` for a single file, or
/// `STEM.0.EXT ..= STEM.(N-1).EXT` for a multi-file snapshot (N =
/// `NumFilesPerSnapshot` of part 0).
pub fn snapshot_files(path: &Path) -> Result<Vec<PathBuf>, SnapshotError> {
    let Some((stem, _, ext)) = multi_file_parts(path) else {
        return Ok(vec![path.to_path_buf()]);
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let part = |i: u32| dir.join(format!("{stem}.{i}.{ext}"));
    let first = part(0);
    let header = read_header(&first)?;
    Ok((0..header.num_files_per_snapshot).map(part).collect())
}

fn is_snapshot_name(p: &Path) -> bool {
    let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
    !name.starts_with('.') && (name.ends_with(".hdf5") || name.ends_with(".h5"))
}

/// Expands directories and files into one path per snapshot (part 0 for multi-file
/// snapshots), sorted by name within each directory, in the order given, without
/// duplicates. Files need not exist yet (they are reported when read).
pub fn find_snapshots(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, SnapshotError> {
    let mut out: Vec<PathBuf> = Vec::new();
    let mut push = |p: PathBuf| {
        let p = match multi_file_parts(&p) {
            Some((stem, _, ext)) => p
                .parent()
                .unwrap_or(Path::new(""))
                .join(format!("{stem}.0.{ext}")),
            None => p,
        };
        if !out.contains(&p) {
            out.push(p);
        }
    };
    for input in inputs {
        if input.is_dir() {
            let entries = std::fs::read_dir(input).map_err(|source| SnapshotError::Io {
                file: input.clone(),
                what: "listing the snapshot directory",
                source,
            })?;
            let mut files: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && is_snapshot_name(p))
                .collect();
            if files.is_empty() {
                return Err(SnapshotError::NoSnapshots {
                    path: input.clone(),
                });
            }
            files.sort();
            files.into_iter().for_each(&mut push);
        } else {
            push(input.clone());
        }
    }
    if out.is_empty() {
        return Err(SnapshotError::NoSnapshots {
            path: PathBuf::from("(no --snapshots given)"),
        });
    }
    Ok(out)
}

/// Opens a dataset and checks its shape: `[rows]` (`cols == 0`) or `[rows, cols]`.
fn dataset(
    g: &hdf5::Group,
    path: &Path,
    object: &str,
    name: &str,
    rows: usize,
    cols: usize,
) -> Result<hdf5::Dataset, SnapshotError> {
    if !g.link_exists(name) {
        return Err(SnapshotError::Missing {
            file: path.to_path_buf(),
            object: object.into(),
        });
    }
    let ds = g.dataset(name).map_err(|source| SnapshotError::Read {
        file: path.to_path_buf(),
        object: object.into(),
        source,
    })?;
    let shape = ds.shape();
    let ok = if cols == 0 {
        // GADGET also accepts [rows, 1] for scalars.
        shape == [rows] || shape == [rows, 1]
    } else {
        shape == [rows, cols]
    };
    if !ok {
        return Err(SnapshotError::Shape {
            file: path.to_path_buf(),
            object: object.into(),
            found: shape,
            expected: if cols == 0 {
                format!("[{rows}] (NumPart_ThisFile)")
            } else {
                format!("[{rows}, {cols}] (NumPart_ThisFile)")
            },
        });
    }
    Ok(ds)
}

/// Reads rows `a..b` of a dataset as a flat vector.
fn rows<T: H5Type + Copy>(
    ds: &hdf5::Dataset,
    path: &Path,
    object: &str,
    a: usize,
    b: usize,
) -> Result<Vec<T>, SnapshotError> {
    let err = |source| SnapshotError::Read {
        file: path.to_path_buf(),
        object: object.into(),
        source,
    };
    if ds.ndim() == 1 {
        Ok(ds
            .read_slice_1d::<T, _>(a..b)
            .map_err(err)?
            .iter()
            .copied()
            .collect())
    } else {
        Ok(ds
            .read_slice_2d::<T, _>((a..b, ..))
            .map_err(err)?
            .iter()
            .copied()
            .collect())
    }
}

fn read_type_from_file(
    file: &hdf5::File,
    path: &Path,
    header: &Header,
    t: u8,
    opts: &ReadOptions,
    out: &mut PartTypeData,
    density_everywhere: &mut bool,
) -> Result<(), SnapshotError> {
    let n = usize::try_from(header.num_part_this_file[usize::from(t)]).unwrap_or(usize::MAX);
    if n == 0 {
        return Ok(());
    }
    let gname = format!("PartType{t}");
    let g = group(file, path, &gname)?;
    let obj = |name: &str| format!("{gname}/{name}");
    let ids_ds = dataset(&g, path, &obj("ParticleIDs"), "ParticleIDs", n, 0)?;
    let pos_ds = dataset(&g, path, &obj("Coordinates"), "Coordinates", n, 3)?;
    let vel_ds = if opts.velocities {
        Some(dataset(&g, path, &obj("Velocities"), "Velocities", n, 3)?)
    } else {
        None
    };
    let table_mass = header.mass_table[usize::from(t)];
    let mass_ds = if opts.extras && table_mass == 0.0 {
        Some(dataset(&g, path, &obj("Masses"), "Masses", n, 0)?)
    } else {
        None
    };
    let dens_ds = if opts.extras && t == 0 && g.link_exists("Density") {
        Some(dataset(&g, path, &obj("Density"), "Density", n, 0)?)
    } else {
        *density_everywhere = false;
        None
    };
    let mut a = 0;
    while a < n {
        let b = (a + BLOCK_ROWS).min(n);
        let ids: Vec<u64> = rows(&ids_ds, path, &obj("ParticleIDs"), a, b)?;
        let keep: Vec<usize> = (0..ids.len())
            .filter(|&i| opts.subsample.keeps(ids[i]))
            .collect();
        if !keep.is_empty() {
            out.ids.extend(keep.iter().map(|&i| ids[i]));
            let pos: Vec<f64> = rows(&pos_ds, path, &obj("Coordinates"), a, b)?;
            out.coordinates.extend(
                keep.iter()
                    .flat_map(|&i| pos[3 * i..3 * i + 3].iter().copied()),
            );
            if let Some(ds) = &vel_ds {
                let v: Vec<f64> = rows(ds, path, &obj("Velocities"), a, b)?;
                out.velocities.extend(
                    keep.iter()
                        .flat_map(|&i| v[3 * i..3 * i + 3].iter().copied()),
                );
            }
            if opts.extras {
                match &mass_ds {
                    Some(ds) => {
                        let m: Vec<f64> = rows(ds, path, &obj("Masses"), a, b)?;
                        out.masses.extend(keep.iter().map(|&i| m[i]));
                    }
                    None => out.masses.extend(keep.iter().map(|_| table_mass)),
                }
            }
            if let Some(ds) = &dens_ds {
                let d: Vec<f64> = rows(ds, path, &obj("Density"), a, b)?;
                out.density.extend(keep.iter().map(|&i| d[i]));
            }
        }
        a = b;
    }
    Ok(())
}

/// Reads the snapshot that `path` belongs to (all its files, see [`snapshot_files`]).
/// Checks that the files add up to `NumPart_Total` for every type read.
pub fn read_snapshot(path: &Path, opts: &ReadOptions) -> Result<Snapshot, SnapshotError> {
    let files = snapshot_files(path)?;
    let mut header: Option<Header> = None;
    let mut parts: Vec<PartTypeData> = opts
        .types
        .iter()
        .filter(|&&t| usize::from(t) < NUM_TYPES)
        .map(|&t| PartTypeData {
            ptype: t,
            ..PartTypeData::default()
        })
        .collect();
    let mut sums = [0u64; NUM_TYPES];
    let mut density_everywhere = vec![true; parts.len()];
    for f in &files {
        let file = open(f)?;
        let h = header_of(&file, f)?;
        for (p, dens) in parts.iter_mut().zip(density_everywhere.iter_mut()) {
            read_type_from_file(&file, f, &h, p.ptype, opts, p, dens)?;
        }
        for (s, n) in sums.iter_mut().zip(h.num_part_this_file) {
            *s += n;
        }
        if header.is_none() {
            header = Some(h);
        }
    }
    let Some(mut header) = header else {
        return Err(SnapshotError::NoSnapshots {
            path: path.to_path_buf(),
        });
    };
    for p in &parts {
        let t = usize::from(p.ptype);
        if sums[t] != header.num_part_total[t] {
            return Err(SnapshotError::Invalid {
                file: files[0].clone(),
                object: "Header/NumPart_Total".into(),
                reason: format!(
                    "type {t}: {} particles in total, but the {} file(s) hold {}",
                    header.num_part_total[t],
                    files.len(),
                    sums[t]
                ),
            });
        }
    }
    header.num_part_this_file = sums;
    for (p, dens) in parts.iter_mut().zip(density_everywhere) {
        if !dens {
            p.density.clear();
        }
    }
    parts.retain(|p| !p.is_empty());
    Ok(Snapshot {
        files,
        header,
        parts,
    })
}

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

fn scalar<T: H5Type>(g: &hdf5::Group, path: &Path, name: &str) -> Result<T, SnapshotError> {
    let mut v = required::<T>(g, path, VPLANET_GROUP, name)?;
    Ok(v.swap_remove(0))
}

/// Reads a snapshot written by [`super::write_snapshot`] as a restart file.
pub fn read_restart(path: &Path) -> Result<RestartState, SnapshotError> {
    let file = open(path)?;
    if !file.link_exists(VPLANET_GROUP) {
        return Err(SnapshotError::Invalid {
            file: path.to_path_buf(),
            object: VPLANET_GROUP.into(),
            reason: "missing: not a restart file written by vplanet (snapshots of other \
                     codes can be played with `vplanet export --snapshots`, not restarted)"
                .into(),
        });
    }
    let g = group(&file, path, VPLANET_GROUP)?;
    let text = scalar::<VarLenUnicode>(&g, path, "Preset")?;
    let name = format!("{} ({VPLANET_GROUP}/Preset)", path.display());
    let preset =
        Preset::from_toml(text.as_str(), &name, &[]).map_err(|source| SnapshotError::Preset {
            file: path.to_path_buf(),
            source,
        })?;
    let slab_object = format!("{VPLANET_GROUP}/SlabStarts");
    let slab_starts: Vec<usize> = if g.link_exists("SlabStarts") {
        g.dataset("SlabStarts")
            .and_then(|d| d.read_raw::<u64>())
            .map_err(|source| SnapshotError::Read {
                file: path.to_path_buf(),
                object: slab_object.clone(),
                source,
            })?
            .into_iter()
            .map(|s| s as usize)
            .collect()
    } else {
        return Err(SnapshotError::Missing {
            file: path.to_path_buf(),
            object: slab_object,
        });
    };
    let time = scalar::<f64>(&g, path, "Time")?;
    let step = scalar::<u64>(&g, path, "Step")?;
    let last_time_step = scalar::<f64>(&g, path, "LastTimeStep")?;
    let drift_since_sort = scalar::<f64>(&g, path, "DriftSinceSort")?;
    let max_speed = scalar::<f64>(&g, path, "MaxSpeed")?;
    let max_accel = scalar::<f64>(&g, path, "MaxAccel")?;
    let particle_mass = scalar::<f32>(&g, path, "ParticleMass")?;
    drop(g);
    drop(file);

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
    let particles = Particles {
        x: axis(&gas.coordinates, 0),
        y: axis(&gas.coordinates, 1),
        z: axis(&gas.coordinates, 2),
        vx: axis(&gas.velocities, 0),
        vy: axis(&gas.velocities, 1),
        vz: axis(&gas.velocities, 2),
        id: ids,
        particle_mass,
    };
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
