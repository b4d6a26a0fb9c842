//! h5py (the HDF5 C library) as the oracle: it reads the files vplanet writes (snapshots,
//! compressed and not, and `vplanet ics` initial conditions) and the values it sees are
//! compared with the simulation's. Needs Debian's python3-h5py (`.ci/run` installs it);
//! without it these tests FAIL with a message saying so, they do not skip.
#![cfg(feature = "snapshots")]

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use vplanet::sim::{Preset, Simulation};
use vplanet::snapshot::{IcCode, IcOptions, Units, WriteOptions, write_ics, write_snapshot};

/// Dumps every attribute and dataset of a file, one line each, tab-separated:
/// `PATH KIND DTYPE SHAPE VALUES` with floats as Python's repr (exact round trip),
/// strings as UTF-8 hex, and for datasets the storage (`chunks`, `compression`,
/// `shuffle`).
const DUMP: &str = r#"
import sys, h5py, numpy as np
def values(a):
    a = np.asarray(a)
    if a.dtype.kind == "f":
        return " ".join(repr(float(x)) for x in a.ravel())
    if a.dtype.kind in "iu":
        return " ".join(str(int(x)) for x in a.ravel())
    if a.dtype.kind in "OSU":
        x = a.ravel()[0]
        x = x.decode() if isinstance(x, bytes) else str(x)
        return x.encode().hex()
    raise SystemExit("unexpected dtype %s" % a.dtype)
def kind(a):
    a = np.asarray(a)
    return "text" if a.dtype.kind in "OSU" else a.dtype.str
with h5py.File(sys.argv[1], "r") as f:
    def visit(name, obj):
        for k in sorted(obj.attrs):
            v = obj.attrs[k]
            print("%s/%s\tattr\t%s\t%s\t%s" % (name, k, kind(v), ",".join(map(str, np.shape(v))), values(v)))
        if isinstance(obj, h5py.Dataset):
            print("%s\tdataset\t%s\t%s\t%s" % (name, obj.dtype.str, ",".join(map(str, obj.shape)), values(obj[...])))
            print("%s\tstorage\t-\t-\t%s %s %s" % (name, obj.chunks, obj.compression, obj.shuffle))
    f.visititems(visit)
    for k in sorted(f.keys()):
        print("group %s" % k)
"#;

/// One line of the dump.
#[derive(Debug, Clone)]
struct Item {
    dtype: String,
    shape: Vec<usize>,
    values: String,
}

impl Item {
    fn floats(&self) -> Vec<f64> {
        self.values
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect()
    }

    fn ints(&self) -> Vec<u64> {
        self.values
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect()
    }

    fn text(&self) -> String {
        let bytes: Vec<u8> = (0..self.values.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&self.values[i..i + 2], 16).unwrap())
            .collect();
        String::from_utf8(bytes).unwrap()
    }
}

/// What h5py saw in a file.
struct Dump {
    items: HashMap<String, Item>,
    groups: Vec<String>,
}

impl Dump {
    fn get(&self, key: &str) -> &Item {
        self.items
            .get(key)
            .unwrap_or_else(|| panic!("h5py does not see {key}"))
    }
}

/// The Python interpreter with h5py: `VPLANET_H5PY_PYTHON`, else Debian's
/// /usr/bin/python3 (where python3-h5py installs), else `python3` on PATH. Panics,
/// naming what was tried, when none imports h5py.
fn h5py_python() -> String {
    let mut tried = Vec::new();
    let candidates: Vec<String> = match std::env::var("VPLANET_H5PY_PYTHON") {
        Ok(p) => vec![p],
        Err(_) => vec!["/usr/bin/python3".into(), "python3".into()],
    };
    for c in candidates {
        match Command::new(&c).args(["-c", "import h5py, numpy"]).output() {
            Ok(o) if o.status.success() => return c,
            Ok(o) => tried.push(format!(
                "{c}: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            )),
            Err(e) => tried.push(format!("{c}: {e}")),
        }
    }
    panic!(
        "h5py is required for this test (it is the HDF5 C library's view of the files): \
         install Debian's python3-h5py (`apt-get install python3-h5py`; .ci/run does) or \
         set VPLANET_H5PY_PYTHON to a python with h5py. Tried: {}",
        tried.join("; ")
    );
}

fn h5py_dump(path: &Path) -> Dump {
    let o = Command::new(h5py_python())
        .args(["-c", DUMP])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "h5py cannot read {}: {}",
        path.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    let mut items = HashMap::new();
    let mut groups = Vec::new();
    for line in String::from_utf8(o.stdout).unwrap().lines() {
        if let Some(g) = line.strip_prefix("group ") {
            groups.push(g.to_string());
            continue;
        }
        let mut h = line.split('\t');
        let mut field = || h.next().unwrap_or_else(|| panic!("h5py dump line: {line}"));
        let (name, what, dtype, shape, values) = (field(), field(), field(), field(), field());
        let key = match what {
            "storage" => format!("{name}#storage"),
            _ => name.to_string(),
        };
        let shape = shape
            .split(',')
            .filter(|s| !s.is_empty() && *s != "-")
            .map(|s| s.parse().unwrap())
            .collect();
        items.insert(
            key,
            Item {
                dtype: dtype.to_string(),
                shape,
                values: values.to_string(),
            },
        );
    }
    Dump { items, groups }
}

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("h5py", name)
}

fn sim(sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let preset = Preset::load("paper-delta-0.5", &sets).unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(&preset).unwrap()
}

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn axis(v: &[f64], k: usize) -> Vec<f32> {
    v.chunks_exact(3).map(|c| c[k] as f32).collect()
}

#[test]
fn h5py_reads_the_snapshots_vplanet_writes() {
    let dir = scratch("snap");
    let mut s = sim(&[
        "simulation.grid=16",
        "simulation.particles=2000",
        "simulation.kernel=cic",
    ]);
    for _ in 0..3 {
        s.step().unwrap();
    }
    let p = s.particles().clone();
    let n = p.len();
    for compress in [false, true] {
        let path = dir.join(format!("snap_{compress}.hdf5"));
        let units = Units::gravity_one(2.0e18, 3.0e33);
        write_snapshot(&path, &s, &WriteOptions { units, compress }).unwrap();
        let d = h5py_dump(&path);
        for g in ["Header", "PartType0", "VirtualPlanetarium"] {
            assert!(d.groups.iter().any(|x| x == g), "{g}: {:?}", d.groups);
        }
        // Header: GADGET-4 names, types and values.
        let h = |k: &str| d.get(&format!("Header/{k}"));
        assert_eq!(h("NumPart_ThisFile").ints(), [n as u64, 0, 0, 0, 0, 0]);
        assert_eq!(h("NumPart_ThisFile").dtype, "<u8");
        assert_eq!(h("NumPart_Total").ints(), [n as u64, 0, 0, 0, 0, 0]);
        assert_eq!(h("NumPart_Total_HighWord").ints(), [0; 6]);
        assert_eq!(h("MassTable").floats(), [0.0; 6]);
        assert_eq!(h("Time").floats(), [s.time()]);
        assert_eq!(h("BoxSize").floats(), [f64::from(s.box_size()[0])]);
        assert_eq!(h("NumFilesPerSnapshot").ints(), [1]);
        assert_eq!(h("UnitLength_in_cm").floats(), [units.length_cm]);
        assert_eq!(h("UnitMass_in_g").floats(), [units.mass_g]);
        assert_eq!(
            h("UnitVelocity_in_cm_per_s").floats(),
            [units.velocity_cm_per_s]
        );
        // Particle data, exactly (f32 values are exact in Python floats).
        let ds = |k: &str| d.get(&format!("PartType0/{k}"));
        let c = ds("Coordinates");
        assert_eq!((c.dtype.as_str(), c.shape.as_slice()), ("<f4", &[n, 3][..]));
        assert_eq!(axis(&c.floats(), 0), p.x);
        assert_eq!(axis(&c.floats(), 1), p.y);
        assert_eq!(axis(&c.floats(), 2), p.z);
        let v = ds("Velocities").floats();
        assert_eq!(axis(&v, 0), p.vx);
        assert_eq!(axis(&v, 1), p.vy);
        assert_eq!(axis(&v, 2), p.vz);
        let ids = ds("ParticleIDs");
        assert_eq!(ids.dtype, "<u4");
        let ids: Vec<u32> = ids.ints().iter().map(|&i| i as u32).collect();
        assert_eq!(ids, p.id);
        assert_eq!(f32s(&ds("Masses").floats()), vec![p.particle_mass; n]);
        let mut density = Vec::new();
        s.particle_cell_density(&mut density);
        assert_eq!(f32s(&ds("Density").floats()), density);
        // Storage: chunked + shuffle + gzip when asked, contiguous otherwise.
        let st = d.get("PartType0/Coordinates#storage").values.clone();
        if compress {
            assert!(
                st.contains("gzip") && st.ends_with("True") && st.starts_with('('),
                "{st}"
            );
        } else {
            assert_eq!(st, "None None False");
        }
        // The restart group: the preset text and the scalars, as h5py sees them.
        let vp = |k: &str| d.get(&format!("VirtualPlanetarium/{k}"));
        assert_eq!(vp("Preset").dtype, "text");
        assert_eq!(vp("Preset").text(), s.preset().to_toml());
        assert_eq!(vp("Step").ints(), [3]);
        assert_eq!(vp("Time").floats(), [s.time()]);
        assert_eq!(
            vp("SlabStarts").ints().len(),
            s.checkpoint().slab_starts.len()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn h5py_reads_the_initial_conditions_for_swift_and_gadget4() {
    let dir = scratch("ics");
    let s = sim(&["simulation.grid=16", "simulation.particles=1500"]);
    let p = s.particles();
    let n = p.len();
    let t = s.preset().simulation.temperature;
    for code in [IcCode::Swift, IcCode::Gadget4] {
        let out = dir.join(code.name());
        let units = Units::default();
        let opts = IcOptions {
            code,
            units,
            snapshot_every: 0.1,
            command: "vplanet ics (test)".into(),
        };
        write_ics(&out, &s, &opts).unwrap();
        let d = h5py_dump(&out.join("ics.hdf5"));
        let h = |k: &str| d.get(&format!("Header/{k}"));
        assert_eq!(h("NumPart_ThisFile").ints(), [n as u64, 0, 0, 0, 0, 0]);
        assert_eq!(h("NumPart_Total").ints(), [n as u64, 0, 0, 0, 0, 0]);
        assert_eq!(h("NumPart_Total_HighWord").ints(), [0; 6]);
        assert_eq!(h("MassTable").floats(), [0.0; 6]);
        assert_eq!(h("Flag_Entropy_ICs").ints(), [0]);
        assert_eq!(h("NumFilesPerSnapshot").ints(), [1]);
        assert_eq!(h("Time").floats(), [0.0]);
        let side = f64::from(s.box_size()[0]);
        let ds = |k: &str| d.get(&format!("PartType0/{k}"));
        let c = ds("Coordinates");
        assert_eq!(c.shape, [n, 3]);
        assert_eq!(axis(&c.floats(), 0), p.x);
        assert_eq!(axis(&c.floats(), 2), p.z);
        let v = ds("Velocities").floats();
        assert_eq!(axis(&v, 1), p.vy);
        assert_eq!(f32s(&ds("Masses").floats()), vec![p.particle_mass; n]);
        let ids: Vec<u32> = ds("ParticleIDs").ints().iter().map(|&i| i as u32).collect();
        assert_eq!(ids, p.id);
        let u = ds("InternalEnergy").floats();
        let hsml = ds("SmoothingLength").floats();
        assert_eq!((u.len(), hsml.len()), (n, n));
        // Smoothing lengths eta (m / rho)^(1/3): with NGP every particle's own cell holds
        // at least its mass, so rho >= m / cell^3 and h <= eta cell (f32 rounding aside).
        let cell = side / 16.0;
        assert!(
            hsml.iter().all(|&x| x > 0.0 && x <= 1.2348 * cell * 1.0001),
            "{:?}",
            &hsml[..5]
        );
        match code {
            IcCode::Swift => {
                // SWIFT: three box sides, 64-bit IDs, the Units group (cgs; time unit
                // L / V), u = T / (gamma - 1) for its isothermal EoS with gamma = 5/3.
                assert_eq!(h("BoxSize").floats(), [side; 3]);
                assert_eq!(h("Dimension").ints(), [3]);
                assert_eq!(ds("ParticleIDs").dtype, "<u8");
                let un = |k: &str| d.get(&format!("Units/{k}")).floats()[0];
                assert_eq!(un("Unit length in cgs (U_L)"), units.length_cm);
                assert_eq!(un("Unit mass in cgs (U_M)"), units.mass_g);
                assert_eq!(un("Unit time in cgs (U_t)"), units.time_s());
                assert_eq!(un("Unit current in cgs (U_I)"), 1.0);
                assert_eq!(un("Unit temperature in cgs (U_T)"), 1.0);
                // f32 storage: one rounding of 1.5 T.
                assert!(
                    u.iter().all(|&x| x == f64::from((1.5 * t) as f32)),
                    "{}",
                    u[0]
                );
            }
            IcCode::Gadget4 => {
                // GADGET-4: a scalar BoxSize, 32-bit IDs (its default MyIDType),
                // u = T for ISOTHERM_EQS (p = u rho); the units are in param.txt.
                assert_eq!(h("BoxSize").floats(), [side]);
                assert_eq!(ds("ParticleIDs").dtype, "<u4");
                assert!(!d.groups.iter().any(|g| g == "Units"));
                assert!(u.iter().all(|&x| x == f64::from(t as f32)), "{}", u[0]);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Initial conditions written by other tools: SWIFT takes its start time from the
/// parameter file, so ICs need no `Header/Time`. Such a file reads as the start time of
/// the parameter file beside it, else t = 0, and says which; SWIFT's own statement of a
/// non-periodic box (its `Parameters` group's `InitialConditions:periodic`, a string)
/// makes its box a display box, not a periodic one.
#[test]
fn initial_conditions_without_a_time_read_as_their_parameter_files_start() {
    use vplanet::snapshot::{Playback, PlaybackOptions, TimeSource, read_header};
    let dir = scratch("no-time");
    let s = sim(&[
        "simulation.grid=16",
        "simulation.particles=1500",
        "simulation.boundary=isolated",
    ]);
    let opts = IcOptions {
        code: IcCode::Swift,
        units: Units::default(),
        snapshot_every: 0.1,
        command: "vplanet ics (test)".into(),
    };
    let written = dir.join("written");
    write_ics(&written, &s, &opts).unwrap();
    // Another tool's file: no Header/Time, no vplanet group, SWIFT's Parameters group.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let file = other.join("ics.hdf5");
    std::fs::copy(written.join("ics.hdf5"), &file).unwrap();
    let edit = "import sys, h5py, numpy\n\
                f = h5py.File(sys.argv[1], 'r+')\n\
                del f['Header'].attrs['Time']\n\
                del f['VirtualPlanetariumICs']\n\
                p = f.create_group('Parameters')\n\
                p.attrs['InitialConditions:periodic'] = numpy.bytes_(b'0')\n\
                f.close()\n";
    let o = Command::new(h5py_python())
        .args(["-c", edit])
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(h5py_dump(&file).items.get("Header/Time").map(|_| ()), None);

    // No parameter file beside it: t = 0, said so.
    let h = read_header(&file).unwrap_or_else(|e| panic!("{}", e.chain()));
    assert_eq!((h.time, &h.time_source), (0.0, &TimeSource::Zero));
    assert_eq!(h.periodic, Some(false));
    // SWIFT's parameter file beside it: its time_begin.
    let yml = other.join("swift.yml");
    std::fs::write(
        &yml,
        "TimeIntegration:\n  time_begin: 0.25   # start\n  time_end: 1\n",
    )
    .unwrap();
    let h = read_header(&file).unwrap();
    assert_eq!(h.time, 0.25);
    assert_eq!(h.time_source, TimeSource::ParameterFile(yml.clone()));
    let pb = Playback::open(
        std::slice::from_ref(&file),
        &PlaybackOptions::default(),
        None,
    )
    .unwrap_or_else(|e| panic!("{}", e.chain()));
    assert_eq!(pb.times(), [0.25]);
    assert!(!pb.is_periodic(), "SWIFT said periodic 0");
    assert!(
        pb.notes()
            .iter()
            .any(|n| n.contains("no Header/Time") && n.contains("swift.yml")),
        "{:?}",
        pb.notes()
    );
    // The display box fits the cloud (a few radii), not SWIFT's large box.
    let side = pb.box_size()[0];
    let big = read_header(&file).unwrap().box_size[0];
    assert!(
        side < 0.25 * big as f32,
        "display box {side} in a box of {big}"
    );
    // A value other than 0 or 1 is refused, naming the attribute.
    let bad = "import sys, h5py, numpy\n\
               f = h5py.File(sys.argv[1], 'r+')\n\
               f['Parameters'].attrs['InitialConditions:periodic'] = numpy.bytes_(b'yes')\n\
               f.close()\n";
    let o = Command::new(h5py_python())
        .args(["-c", bad])
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e = read_header(&file).unwrap_err().chain();
    assert!(
        e.contains("InitialConditions:periodic") && e.contains("0 or 1"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
