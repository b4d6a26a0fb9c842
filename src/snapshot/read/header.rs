//! A snapshot's `Header` (GADGET-4's and SWIFT's attributes, with or without `Time`),
//! its unit system and its periodicity, and the typed reading of a group's attributes
//! that the restart reader shares.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use hdf5_pure::{AttrValue, File, Group};

use super::{group, has_group, open};
use crate::snapshot::{Header, NUM_TYPES, SnapshotError, TimeSource, Units};

/// The attributes of a group (named `owner` in errors).
pub(super) struct Attrs<'a> {
    map: HashMap<String, AttrValue>,
    path: &'a Path,
    owner: &'a str,
}

impl<'a> Attrs<'a> {
    pub(super) fn of(g: &Group, path: &'a Path, owner: &'a str) -> Result<Self, SnapshotError> {
        let map = g.attrs().map_err(|source| SnapshotError::Read {
            file: path.to_path_buf(),
            object: owner.into(),
            source,
        })?;
        Ok(Self { map, path, owner })
    }

    pub(super) fn object(&self, name: &str) -> String {
        format!("{}/{name}", self.owner)
    }

    pub(super) fn invalid(&self, name: &str, v: &AttrValue, wanted: &str) -> SnapshotError {
        SnapshotError::Invalid {
            file: self.path.to_path_buf(),
            object: self.object(name),
            reason: format!("holds {}, expected {wanted}", v.type_name()),
        }
    }

    /// Numbers (floats, or integers converted); `None` if absent.
    pub(super) fn floats(&self, name: &str) -> Result<Option<Vec<f64>>, SnapshotError> {
        let Some(v) = self.map.get(name) else {
            return Ok(None);
        };
        let x = v
            .to_f64s()
            .or_else(|| {
                v.to_i64s()
                    .map(|x| x.into_iter().map(|i| i as f64).collect())
            })
            .or_else(|| {
                v.to_u64s()
                    .map(|x| x.into_iter().map(|i| i as f64).collect())
            });
        x.map(Some).ok_or_else(|| self.invalid(name, v, "numbers"))
    }

    /// Non-negative integers (or floats holding them); `None` if absent.
    pub(super) fn counts(&self, name: &str) -> Result<Option<Vec<u64>>, SnapshotError> {
        let Some(v) = self.map.get(name) else {
            return Ok(None);
        };
        let x = v.to_u64s().or_else(|| {
            let f = v.to_f64s()?;
            f.iter()
                .all(|&x| x >= 0.0 && x.fract() == 0.0 && x < u64::MAX as f64)
                .then(|| f.iter().map(|&x| x as u64).collect())
        });
        x.map(Some)
            .ok_or_else(|| self.invalid(name, v, "non-negative integers"))
    }

    pub(super) fn first_float(&self, name: &str) -> Result<Option<f64>, SnapshotError> {
        Ok(self.floats(name)?.and_then(|v| v.first().copied()))
    }

    pub(super) fn required<T>(
        &self,
        name: &str,
        v: Option<Vec<T>>,
    ) -> Result<Vec<T>, SnapshotError> {
        let v = v.ok_or_else(|| SnapshotError::Missing {
            file: self.path.to_path_buf(),
            object: self.object(name),
        })?;
        if v.is_empty() {
            return Err(SnapshotError::Invalid {
                file: self.path.to_path_buf(),
                object: self.object(name),
                reason: "empty".into(),
            });
        }
        Ok(v)
    }

    pub(super) fn required_counts(&self, name: &str) -> Result<Vec<u64>, SnapshotError> {
        let v = self.counts(name)?;
        self.required(name, v)
    }

    pub(super) fn required_float(&self, name: &str) -> Result<f64, SnapshotError> {
        let v = self.floats(name)?;
        Ok(self.required(name, v)?[0])
    }

    pub(super) fn required_count(&self, name: &str) -> Result<u64, SnapshotError> {
        Ok(self.required_counts(name)?[0])
    }

    pub(super) fn required_text(&self, name: &str) -> Result<String, SnapshotError> {
        let v = self.map.get(name).ok_or_else(|| SnapshotError::Missing {
            file: self.path.to_path_buf(),
            object: self.object(name),
        })?;
        v.as_str()
            .map(str::to_string)
            .ok_or_else(|| self.invalid(name, v, "one string"))
    }
}

fn per_type<T: Copy + Default>(v: &[T]) -> [T; NUM_TYPES] {
    let mut out = [T::default(); NUM_TYPES];
    for (o, x) in out.iter_mut().zip(v) {
        *o = *x;
    }
    out
}

fn units_of(file: &File, path: &Path) -> Result<Option<Units>, SnapshotError> {
    // GADGET-4 / AREPO (Header or Parameters).
    for owner in ["Header", "Parameters"] {
        if !has_group(file, path, owner)? {
            continue;
        }
        let a = Attrs::of(&group(file, path, owner)?, path, owner)?;
        let l = a.first_float("UnitLength_in_cm")?;
        let m = a.first_float("UnitMass_in_g")?;
        let v = a.first_float("UnitVelocity_in_cm_per_s")?;
        if let (Some(l), Some(m), Some(v)) = (l, m, v) {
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
    if has_group(file, path, "Units")? {
        let a = Attrs::of(&group(file, path, "Units")?, path, "Units")?;
        let l = a.first_float("Unit length in cgs (U_L)")?;
        let m = a.first_float("Unit mass in cgs (U_M)")?;
        let t = a.first_float("Unit time in cgs (U_t)")?;
        if let (Some(l), Some(m), Some(t)) = (l, m, t) {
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

pub(super) fn header_of(file: &File, path: &Path) -> Result<Header, SnapshotError> {
    let a = Attrs::of(&group(file, path, "Header")?, path, "Header")?;
    let this_file = a.required_counts("NumPart_ThisFile")?;
    let total = a.required_counts("NumPart_Total")?;
    let high = a.counts("NumPart_Total_HighWord")?.unwrap_or_default();
    let mass_table = a.floats("MassTable")?.unwrap_or_default();
    let (time, time_source) = match a.first_float("Time")? {
        Some(t) => (t, TimeSource::Header),
        None => match start_time_beside(path) {
            Some((t, param)) => (t, TimeSource::ParameterFile(param)),
            None => (0.0, TimeSource::Zero),
        },
    };
    let redshift = a.first_float("Redshift")?.unwrap_or(0.0);
    let box_size = match a.floats("BoxSize")? {
        None => [0.0; 3],
        Some(v) if v.len() >= 3 => [v[0], v[1], v[2]],
        Some(v) => [v.first().copied().unwrap_or(0.0); 3],
    };
    let files = a
        .counts("NumFilesPerSnapshot")?
        .and_then(|v| v.first().copied())
        .unwrap_or(1)
        .clamp(1, u64::from(u32::MAX)) as u32;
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
        periodic: periodic_of(file, path)?,
        time_source,
    })
}

/// The periodicity a file states: SWIFT's `Parameters` attribute
/// `InitialConditions:periodic` (a string or a number), else
/// `VirtualPlanetariumICs/Periodic`.
fn periodic_of(file: &File, path: &Path) -> Result<Option<bool>, SnapshotError> {
    for (owner, name) in [
        ("Parameters", "InitialConditions:periodic"),
        ("VirtualPlanetariumICs", "Periodic"),
    ] {
        if !has_group(file, path, owner)? {
            continue;
        }
        let a = Attrs::of(&group(file, path, owner)?, path, owner)?;
        let Some(v) = a.map.get(name) else {
            continue;
        };
        let flag = match v.as_str() {
            Some(text) => text.trim().parse::<f64>().ok(),
            None => a.first_float(name)?,
        };
        return match flag {
            Some(f) if f == 0.0 || f == 1.0 => Ok(Some(f == 1.0)),
            _ => Err(SnapshotError::Invalid {
                file: path.to_path_buf(),
                object: a.object(name),
                reason: "allowed: 0 or 1".into(),
            }),
        };
    }
    Ok(None)
}

/// The start time in a parameter file next to `path` (initial conditions without
/// `Header/Time`): `time_begin:` in a `*.yml` (SWIFT), else `TimeBegin` in `param.txt`
/// (GADGET-4). Only the file's own directory is looked at, and only these names.
fn start_time_beside(path: &Path) -> Option<(f64, PathBuf)> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut ymls: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "yml" || x == "yaml"))
        .collect();
    ymls.sort();
    for yml in ymls {
        let Ok(text) = std::fs::read_to_string(&yml) else {
            continue;
        };
        if let Some(t) = find_value(&text, "time_begin:") {
            return Some((t, yml));
        }
    }
    let param = dir.join("param.txt");
    let text = std::fs::read_to_string(&param).ok()?;
    find_value(&text, "TimeBegin").map(|t| (t, param))
}

/// The finite number after `key` at the start of a line (comments after `#` or `%`
/// dropped).
fn find_value(text: &str, key: &str) -> Option<f64> {
    text.lines().find_map(|line| {
        let rest = line.trim_start().strip_prefix(key)?;
        let value = rest.split(['#', '%']).next()?.trim();
        value.parse::<f64>().ok().filter(|t| t.is_finite())
    })
}

/// Reads the `Header` of one snapshot file.
pub fn read_header(path: &Path) -> Result<Header, SnapshotError> {
    header_of(&open(path)?, path)
}
