//! Which files make up a snapshot sequence: directories expanded, multi-file snapshots
//! (`STEM.N.EXT`) gathered by their part 0.

use std::path::{Path, PathBuf};

use super::read_header;
use crate::snapshot::SnapshotError;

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
