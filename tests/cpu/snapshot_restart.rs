//! Snapshot files written by vplanet: round trip, restart bit-identity (library and
//! `vplanet run --restart`), and damaged files reported with file and dataset names.
#![cfg(feature = "snapshots")]

use std::path::{Path, PathBuf};
use std::process::Command;

use vplanet::sim::config::IdealVariable;
use vplanet::sim::{Preset, Simulation};
use vplanet::snapshot::{
    ReadOptions, SnapshotError, Units, WriteOptions, read_header, read_restart, read_snapshot,
    write_snapshot,
};

fn preset(sets: &[&str]) -> Preset {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Preset::load("paper-delta-0.5", &sets).unwrap_or_else(|e| panic!("{e}"))
}

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("snap", name)
}

const SMALL: &[&str] = &[
    "simulation.grid=16",
    "simulation.particles=3000",
    "simulation.kernel=cic",
];

#[test]
fn write_then_read_gives_identical_arrays_and_header() {
    let dir = scratch("roundtrip");
    let mut sim = Simulation::new(&preset(SMALL)).unwrap();
    for _ in 0..5 {
        sim.step().unwrap();
    }
    for compress in [false, true] {
        let path = dir.join(format!("snap_{compress}.hdf5"));
        let units = Units::gravity_one(2.0e18, 3.0e33);
        write_snapshot(&path, &sim, &WriteOptions { units, compress }).unwrap();
        // No temporary file is left behind.
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");

        let h = read_header(&path).unwrap();
        let n = sim.particles().len() as u64;
        assert_eq!(h.num_part_this_file, [n, 0, 0, 0, 0, 0]);
        assert_eq!(h.num_part_total, [n, 0, 0, 0, 0, 0]);
        assert_eq!(h.mass_table, [0.0; 6]);
        assert_eq!(h.time, sim.time());
        assert_eq!(h.box_size, sim.box_size().map(f64::from));
        assert_eq!(h.num_files_per_snapshot, 1);
        assert_eq!(h.units, Some(units));

        let snap = read_snapshot(&path, &ReadOptions::default()).unwrap();
        assert_eq!(snap.parts.len(), 1);
        let gas = &snap.parts[0];
        let p = sim.particles();
        let back =
            |v: &[f64], k: usize| -> Vec<f32> { v.chunks_exact(3).map(|c| c[k] as f32).collect() };
        assert_eq!(back(&gas.coordinates, 0), p.x);
        assert_eq!(back(&gas.coordinates, 1), p.y);
        assert_eq!(back(&gas.coordinates, 2), p.z);
        assert_eq!(back(&gas.velocities, 0), p.vx);
        assert_eq!(back(&gas.velocities, 1), p.vy);
        assert_eq!(back(&gas.velocities, 2), p.vz);
        let ids: Vec<u32> = gas.ids.iter().map(|&i| i as u32).collect();
        assert_eq!(ids, p.id);
        assert!(gas.masses.iter().all(|&m| m as f32 == p.particle_mass));
        let mut density = Vec::new();
        sim.particle_cell_density(&mut density);
        let d: Vec<f32> = gas.density.iter().map(|&d| d as f32).collect();
        assert_eq!(d, density);

        let r = read_restart(&path).unwrap();
        assert_eq!(r.checkpoint, sim.checkpoint());
        assert_eq!(r.preset.simulation, sim.preset().simulation);
        assert_eq!(r.preset.initial, sim.preset().initial);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_restarted_from_a_snapshot_file_continues_bit_identically() {
    let dir = scratch("restart");
    for sets in [
        SMALL,
        &[
            "simulation.grid=16",
            "simulation.particles=3000",
            "simulation.boundary=isolated",
            "simulation.model=kinetic",
        ][..],
    ] {
        let mut sim = Simulation::new(&preset(sets)).unwrap();
        for _ in 0..9 {
            sim.step().unwrap();
        }
        let path = dir.join("snap_k.hdf5");
        write_snapshot(&path, &sim, &WriteOptions::default()).unwrap();
        let mut restored = read_restart(&path).unwrap().into_simulation().unwrap();
        assert_eq!(restored.step_count(), 9);
        for _ in 0..12 {
            sim.step().unwrap();
            restored.step().unwrap();
            assert_eq!(sim.diagnostics(), restored.diagnostics(), "{sets:?}");
        }
        assert!(sim.particles() == restored.particles(), "{sets:?}");
        assert_eq!(sim.time().to_bits(), restored.time().to_bits());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn vplanet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(args)
        .output()
        .unwrap()
}

fn positions(path: &Path) -> Vec<f64> {
    let s = read_snapshot(path, &ReadOptions::default()).unwrap();
    s.parts[0].coordinates.clone()
}

#[test]
fn vplanet_run_restart_matches_the_uninterrupted_run() {
    let dir = scratch("cli-restart");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let common = [
        "--set",
        "simulation.grid=16",
        "--particles",
        "3000",
        "--threads",
        "1",
        "--snapshot-every",
        "0.05",
    ];
    let run = |extra: &[&str], out: &Path| {
        let mut args = vec!["run"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--snapshots", out.to_str().unwrap()]);
        let o = vplanet(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let mut full: Vec<&str> = common.to_vec();
    full.extend_from_slice(&["--until", "0.2"]);
    run(&full, &a);
    for k in 0..=4 {
        assert!(a.join(format!("snap_{k:03}.hdf5")).is_file(), "snap_{k:03}");
    }
    let restart = a.join("snap_002.hdf5");
    let o = vplanet(&[
        "run",
        "--restart",
        restart.to_str().unwrap(),
        "--threads",
        "1",
        "--snapshot-every",
        "0.05",
        "--snapshots",
        b.to_str().unwrap(),
        "--until",
        "0.2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for k in 3..=4 {
        let name = format!("snap_{k:03}.hdf5");
        assert_eq!(
            positions(&a.join(&name)),
            positions(&b.join(&name)),
            "{name}"
        );
        let (ra, rb) = (
            read_restart(&a.join(&name)).unwrap(),
            read_restart(&b.join(&name)).unwrap(),
        );
        assert_eq!(ra.checkpoint, rb.checkpoint, "{name}");
    }
    assert!(
        !b.join("snap_002.hdf5").exists(),
        "the restart file is not rewritten"
    );

    // Refusals name the flag, the value and the allowed range, before any work.
    let o = vplanet(&["run", "--snapshot-every", "0.1", "--until", "0.1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--snapshots"), "{err}");
    let o = vplanet(&[
        "run",
        "--snapshot-every",
        "-1",
        "--snapshots",
        dir.join("c").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--snapshot-every -1") && err.contains("allowed"),
        "{err}"
    );
    let o = vplanet(&[
        "run",
        "--restart",
        dir.join("missing.hdf5").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--restart") && err.contains("missing.hdf5"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_truncated_or_malformed_file_is_reported_with_file_and_dataset() {
    let dir = scratch("damaged");
    let sim = Simulation::new(&preset(SMALL)).unwrap();
    let good = dir.join("good.hdf5");
    write_snapshot(&good, &sim, &WriteOptions::default()).unwrap();

    // Truncated: cut in the middle of the particle data.
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.hdf5");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_snapshot(&cut, &ReadOptions::default()).unwrap_err();
    assert!(matches!(e, SnapshotError::Open { .. }), "{e:?}");
    let msg = e.chain();
    assert!(
        msg.contains("cut.hdf5") && msg.contains("truncated"),
        "{msg}"
    );
    assert!(read_restart(&cut).is_err());

    // Not HDF5 at all.
    let junk = dir.join("junk.hdf5");
    std::fs::write(&junk, b"not an hdf5 file").unwrap();
    let msg = read_header(&junk).unwrap_err().chain();
    assert!(msg.contains("junk.hdf5"), "{msg}");

    // Wrong shape and missing dataset: the message names file and dataset.
    let bad = dir.join("bad.hdf5");
    {
        use hdf5_pure::{AttrValue, FileBuilder};
        let mut f = FileBuilder::new();
        let mut h = f.create_group("Header");
        for name in ["NumPart_ThisFile", "NumPart_Total"] {
            h.set_attr(name, AttrValue::U64Array(vec![4, 0, 0, 0, 0, 0]));
        }
        h.set_attr("Time", AttrValue::F64(0.0));
        f.add_group(h.finish());
        let mut g = f.create_group("PartType0");
        g.create_dataset("ParticleIDs").with_u32_data(&[1, 2, 3, 4]);
        g.create_dataset("Coordinates")
            .with_f32_data(&[0.0; 8])
            .with_shape(&[4, 2]);
        f.add_group(g.finish());
        f.write(&bad).unwrap();
    }
    let e = read_snapshot(&bad, &ReadOptions::default()).unwrap_err();
    let msg = e.chain();
    assert!(
        matches!(e, SnapshotError::Shape { .. })
            && msg.contains("bad.hdf5")
            && msg.contains("PartType0/Coordinates")
            && msg.contains("[4, 2]"),
        "{msg}"
    );
    // A foreign file is not a restart file.
    let msg = read_restart(&bad).unwrap_err().chain();
    assert!(
        msg.contains("bad.hdf5") && msg.contains("VirtualPlanetarium"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The ideal gas: each particle's thermal state is in the restart group, so
/// a run restarted from the file continues bit-identically, with either variable,
/// periodic or isolated, with and without relaxation.
#[test]
fn an_ideal_gas_run_restarted_from_a_snapshot_file_continues_bit_identically() {
    let dir = scratch("restart-ideal");
    let cases: [(&str, &[&str]); 3] = [
        // `energy`, relaxation 1, periodic, no gravity.
        (
            "sedov-blast",
            &["simulation.grid=16", "simulation.particles=32768"],
        ),
        // `entropy`, TSC, the shock tube at a quarter of its length.
        (
            "sod-shock",
            &["simulation.grid=[64,4,4]", "simulation.particles=8192"],
        ),
        // `energy`, isolated, self-gravity.
        (
            "ideal-collapse",
            &["simulation.grid=16", "simulation.particles=3000"],
        ),
    ];
    for (name, sets) in cases {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let p = Preset::load(name, &sets).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(&p).unwrap();
        for _ in 0..7 {
            sim.step().unwrap();
        }
        let path = dir.join(format!("{name}.hdf5"));
        write_snapshot(&path, &sim, &WriteOptions::default()).unwrap();
        // The file holds u under GADGET's name (the entropy variable converts A).
        let snap = read_snapshot(&path, &ReadOptions::default()).unwrap();
        let gas = snap.part(0).unwrap();
        assert_eq!(gas.internal_energy.len(), sim.particles().len(), "{name}");
        if p.simulation.ideal_variable == IdealVariable::Energy {
            let u: Vec<f32> = gas.internal_energy.iter().map(|&u| u as f32).collect();
            assert_eq!(u, sim.particles().thermal, "{name}");
        }
        let state = read_restart(&path).unwrap();
        assert_eq!(state.checkpoint, sim.checkpoint(), "{name}");
        let mut restored = state.into_simulation().unwrap();
        for _ in 0..9 {
            sim.step().unwrap();
            restored.step().unwrap();
            assert_eq!(sim.diagnostics(), restored.diagnostics(), "{name}");
        }
        assert!(sim.particles() == restored.particles(), "{name}");
        assert_eq!(sim.time().to_bits(), restored.time().to_bits(), "{name}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Contradictions between the stored preset and the thermal state are refused with the
/// file and the object named, before anything runs.
#[test]
fn an_ideal_gas_restart_refuses_a_thermal_state_that_contradicts_the_preset() {
    let dir = scratch("restart-ideal-bad");
    let sets: Vec<String> = ["simulation.grid=16", "simulation.particles=32768"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let p = Preset::load("sedov-blast", &sets).unwrap();
    let mut sim = Simulation::new(&p).unwrap();
    sim.step().unwrap();
    let good = dir.join("good.hdf5");
    write_snapshot(&good, &sim, &WriteOptions::default()).unwrap();

    // The stored preset says "entropy" while the file's state is u: the preset text is
    // edited in place, same length (`ideal_variable ="entropy"` is valid TOML).
    let bytes = std::fs::read(&good).unwrap();
    let from = b"ideal_variable = \"energy\"";
    let to = b"ideal_variable =\"entropy\"";
    let at = bytes
        .windows(from.len())
        .position(|w| w == from)
        .expect("the preset text is stored verbatim");
    let mut edited = bytes.clone();
    edited[at..at + from.len()].copy_from_slice(to);
    let swapped = dir.join("swapped.hdf5");
    std::fs::write(&swapped, &edited).unwrap();
    let msg = read_restart(&swapped).unwrap_err().chain();
    assert!(
        msg.contains("swapped.hdf5")
            && msg.contains("VirtualPlanetarium/ThermalVariable")
            && msg.contains("\"energy\"")
            && msg.contains("ideal_variable = \"entropy\""),
        "{msg}"
    );

    // The checkpoint itself: a missing, a negative and a NaN state, and a state for a
    // model without one; each names `particles.thermal`.
    let cp = sim.checkpoint();
    let mut missing = cp.clone();
    missing.particles.thermal.clear();
    let mut negative = cp.clone();
    negative.particles.thermal[5] = -1.0;
    let mut nan = cp.clone();
    nan.particles.thermal[7] = f32::NAN;
    for (bad, want) in [
        (missing, "particles.thermal has 0 entries"),
        (negative, "particles.thermal[5] = -1"),
        (nan, "particles.thermal[7] = NaN"),
    ] {
        let e = Simulation::restore(&p, bad).err().expect("refused");
        let msg = format!("{e}");
        assert!(msg.contains(want) && msg.contains("allowed"), "{msg}");
    }
    let iso = preset(SMALL);
    let mut cp = Simulation::new(&iso).unwrap().checkpoint();
    cp.particles.thermal = vec![1.0; cp.particles.len()];
    let msg = format!("{}", Simulation::restore(&iso, cp).err().expect("refused"));
    assert!(
        msg.contains("particles.thermal") && msg.contains("only model = \"ideal\""),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
