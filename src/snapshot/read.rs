//! Reading snapshots: headers, particle types (one or several files per snapshot,
//! chunked and compressed datasets, any integer or float type, read on demand), the
//! deterministic subsample, and restart files.

use std::path::{Path, PathBuf};

use hdf5_pure::{Dataset, File, Group};

use super::{Header, NUM_TYPES, SnapshotError, Subsample};

mod files;
mod header;
mod restart;

pub use files::{find_snapshots, snapshot_files};
use header::Attrs;
use header::header_of;
pub use header::read_header;
pub use restart::{IC_GROUP, IcProvenance, RestartState, read_ic_provenance, read_restart};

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
    /// Read `Masses` (or the `MassTable` entry) and, for gas, `Density`,
    /// `InternalEnergy` and `SmoothingLength` where present.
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
    /// Gas `InternalEnergy` (specific, code units; empty unless read and present in
    /// every file: SWIFT and GADGET snapshots and initial conditions).
    pub internal_energy: Vec<f64>,
    /// Gas `SmoothingLength` (empty unless read and present in every file).
    pub smoothing_length: Vec<f64>,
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

/// Opens a snapshot for reading on demand: metadata and the rows asked for are read
/// from the file as needed, so a multi-GB file is never held in memory whole.
fn open(path: &Path) -> Result<File, SnapshotError> {
    let open_err = |source| SnapshotError::Open {
        file: path.to_path_buf(),
        source,
    };
    let file = File::open_streaming(path).map_err(open_err)?;
    // A file cut short (a copy in progress, a full disk) ends before the end-of-file
    // address its superblock records: refuse it here, before any dataset is read.
    let sb = file.superblock();
    let end = sb.base_address.get().saturating_add(sb.eof_address);
    let size = file.file_size();
    if end > size {
        return Err(open_err(hdf5_pure::Error::Format(
            hdf5_pure::FormatError::UnexpectedEof {
                expected: usize::try_from(end).unwrap_or(usize::MAX),
                available: usize::try_from(size).unwrap_or(usize::MAX),
            },
        )));
    }
    Ok(file)
}

/// The child group `name` of the root group.
fn group(file: &File, path: &Path, name: &str) -> Result<Group, SnapshotError> {
    if !has_group(file, path, name)? {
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

fn has_group(file: &File, path: &Path, name: &str) -> Result<bool, SnapshotError> {
    let names = file.root().groups().map_err(|source| SnapshotError::Read {
        file: path.to_path_buf(),
        object: "/ (the root group)".into(),
        source,
    })?;
    Ok(names.iter().any(|n| n == name))
}

/// Opens a dataset and checks its shape: `[rows]` (`cols == 0`) or `[rows, cols]`.
fn dataset(
    g: &Group,
    names: &[String],
    path: &Path,
    object: &str,
    name: &str,
    rows: usize,
    cols: usize,
) -> Result<Dataset, SnapshotError> {
    if !names.iter().any(|n| n == name) {
        return Err(SnapshotError::Missing {
            file: path.to_path_buf(),
            object: object.into(),
        });
    }
    let err = |source| SnapshotError::Read {
        file: path.to_path_buf(),
        object: object.into(),
        source,
    };
    let ds = g.dataset(name).map_err(err)?;
    let shape: Vec<usize> = ds
        .shape()
        .map_err(err)?
        .into_iter()
        .map(|d| usize::try_from(d).unwrap_or(usize::MAX))
        .collect();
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

/// Rows `a..b` of a dataset as a flat vector of `f64` (any stored number type).
fn rows_f64(
    ds: &Dataset,
    path: &Path,
    object: &str,
    a: usize,
    b: usize,
) -> Result<Vec<f64>, SnapshotError> {
    ds.read_f64_rows(a as u64, (b - a) as u64)
        .map_err(|source| SnapshotError::Read {
            file: path.to_path_buf(),
            object: object.into(),
            source,
        })
}

/// Rows `a..b` of an integer dataset as `u64`.
fn rows_u64(
    ds: &Dataset,
    path: &Path,
    object: &str,
    a: usize,
    b: usize,
) -> Result<Vec<u64>, SnapshotError> {
    ds.read_u64_rows(a as u64, (b - a) as u64)
        .map_err(|source| SnapshotError::Read {
            file: path.to_path_buf(),
            object: object.into(),
            source,
        })
}

/// Which optional gas datasets are present in every file read so far.
#[derive(Clone, Copy, Debug)]
struct GasExtras {
    density: bool,
    internal_energy: bool,
    smoothing_length: bool,
}

impl Default for GasExtras {
    fn default() -> Self {
        Self {
            density: true,
            internal_energy: true,
            smoothing_length: true,
        }
    }
}

fn read_type_from_file(
    file: &File,
    path: &Path,
    header: &Header,
    t: u8,
    opts: &ReadOptions,
    out: &mut PartTypeData,
    everywhere: &mut GasExtras,
) -> Result<(), SnapshotError> {
    let n = usize::try_from(header.num_part_this_file[usize::from(t)]).unwrap_or(usize::MAX);
    if n == 0 {
        return Ok(());
    }
    let gname = format!("PartType{t}");
    let g = group(file, path, &gname)?;
    let names = g.datasets().map_err(|source| SnapshotError::Read {
        file: path.to_path_buf(),
        object: gname.clone(),
        source,
    })?;
    let obj = |name: &str| format!("{gname}/{name}");
    let open = |name: &str, cols: usize| dataset(&g, &names, path, &obj(name), name, n, cols);
    let ids_ds = open("ParticleIDs", 0)?;
    let pos_ds = open("Coordinates", 3)?;
    let vel_ds = if opts.velocities {
        Some(open("Velocities", 3)?)
    } else {
        None
    };
    let table_mass = header.mass_table[usize::from(t)];
    let mass_ds = if opts.extras && table_mass == 0.0 {
        Some(open("Masses", 0)?)
    } else {
        None
    };
    // Optional gas datasets, by their initial-conditions name or the plural one
    // SWIFT writes in its snapshots.
    let optional = |alt: &[&str], flag: &mut bool| -> Result<Option<Dataset>, SnapshotError> {
        let found = alt.iter().find(|a| names.iter().any(|x| x == *a));
        match found {
            Some(name) if opts.extras && t == 0 => Ok(Some(open(name, 0)?)),
            _ => {
                *flag = false;
                Ok(None)
            }
        }
    };
    let dens_ds = optional(&["Density", "Densities"], &mut everywhere.density)?;
    let u_ds = optional(
        &["InternalEnergy", "InternalEnergies"],
        &mut everywhere.internal_energy,
    )?;
    let h_ds = optional(
        &["SmoothingLength", "SmoothingLengths"],
        &mut everywhere.smoothing_length,
    )?;
    let mut a = 0;
    while a < n {
        let b = (a + BLOCK_ROWS).min(n);
        let ids = rows_u64(&ids_ds, path, &obj("ParticleIDs"), a, b)?;
        let keep: Vec<usize> = if opts.subsample.keeps_all() {
            (0..ids.len()).collect()
        } else {
            (0..ids.len())
                .filter(|&i| opts.subsample.keeps(ids[i]))
                .collect()
        };
        if !keep.is_empty() {
            let all = keep.len() == ids.len();
            out.ids.extend(keep.iter().map(|&i| ids[i]));
            let triples = |ds: &Dataset, name: &str, to: &mut Vec<f64>| {
                let v = rows_f64(ds, path, &obj(name), a, b)?;
                if all {
                    to.extend_from_slice(&v);
                } else {
                    to.extend(
                        keep.iter()
                            .flat_map(|&i| v[3 * i..3 * i + 3].iter().copied()),
                    );
                }
                Ok::<(), SnapshotError>(())
            };
            let singles = |ds: &Dataset, name: &str, to: &mut Vec<f64>| {
                let v = rows_f64(ds, path, &obj(name), a, b)?;
                if all {
                    to.extend_from_slice(&v);
                } else {
                    to.extend(keep.iter().map(|&i| v[i]));
                }
                Ok::<(), SnapshotError>(())
            };
            triples(&pos_ds, "Coordinates", &mut out.coordinates)?;
            if let Some(ds) = &vel_ds {
                triples(ds, "Velocities", &mut out.velocities)?;
            }
            if opts.extras {
                match &mass_ds {
                    Some(ds) => singles(ds, "Masses", &mut out.masses)?,
                    None => out.masses.extend(keep.iter().map(|_| table_mass)),
                }
            }
            if let Some(ds) = &dens_ds {
                singles(ds, "Density", &mut out.density)?;
            }
            if let Some(ds) = &u_ds {
                singles(ds, "InternalEnergy", &mut out.internal_energy)?;
            }
            if let Some(ds) = &h_ds {
                singles(ds, "SmoothingLength", &mut out.smoothing_length)?;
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
    let mut everywhere = vec![GasExtras::default(); parts.len()];
    for f in &files {
        let file = open(f)?;
        let h = header_of(&file, f)?;
        for (p, e) in parts.iter_mut().zip(everywhere.iter_mut()) {
            read_type_from_file(&file, f, &h, p.ptype, opts, p, e)?;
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
    for (p, e) in parts.iter_mut().zip(everywhere) {
        if !e.density {
            p.density.clear();
        }
        if !e.internal_energy {
            p.internal_energy.clear();
        }
        if !e.smoothing_length {
            p.smoothing_length.clear();
        }
    }
    parts.retain(|p| !p.is_empty());
    Ok(Snapshot {
        files,
        header,
        parts,
    })
}
