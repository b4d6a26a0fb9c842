//! `vplanet ics`: the initial conditions for SWIFT and GADGET-4 are the particles of
//! `vplanet run` at step 0 (read back through the snapshot reader), the parameter files
//! say what the preset says, and bad flags are refused before anything is written.
#![cfg(feature = "snapshots")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use vplanet::snapshot::{ReadOptions, Snapshot, read_header, read_snapshot};

fn vplanet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(args)
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("ics", name)
}

fn read(path: &Path) -> Snapshot {
    read_snapshot(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{}", e.chain()))
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

const SMALL: [&str; 6] = [
    "--preset",
    "paper-delta-0.5",
    "--particles",
    "3000",
    "--set",
    "simulation.grid=16",
];

#[test]
fn the_initial_conditions_are_the_particles_of_vplanet_run_at_step_0() {
    let dir = scratch("roundtrip");
    let run_dir = dir.join("run");
    // `vplanet run` writes its step-0 state as snap_000.hdf5.
    let mut args = vec!["run"];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(&[
        "--threads",
        "1",
        "--until",
        "0.05",
        "--snapshot-every",
        "0.05",
        "--snapshots",
        run_dir.to_str().unwrap(),
    ]);
    ok(&vplanet(&args));
    let run0 = read(&run_dir.join("snap_000.hdf5"));
    let run_gas = run0.part(0).unwrap();
    assert_eq!(run0.header.time, 0.0);

    for code in ["swift", "gadget4"] {
        let out = dir.join(code);
        let mut args = vec!["ics"];
        args.extend_from_slice(&SMALL);
        args.extend_from_slice(&["--for", code, "--out", out.to_str().unwrap()]);
        ok(&vplanet(&args));
        let ics = read(&out.join("ics.hdf5"));
        let gas = ics.part(0).unwrap();
        // The same particles, bit for bit, in the same order: positions, velocities,
        // masses and IDs (the reader widens f32 to f64 exactly).
        assert_eq!(gas.ids, run_gas.ids, "{code}");
        assert_eq!(gas.coordinates, run_gas.coordinates, "{code}");
        assert_eq!(gas.velocities, run_gas.velocities, "{code}");
        assert_eq!(gas.masses, run_gas.masses, "{code}");
        assert_eq!(ics.header.num_part_total, run0.header.num_part_total);
        assert_eq!(ics.header.box_size, run0.header.box_size);
        assert_eq!(ics.header.time, 0.0);
        // G = 1 units: 1 pc, 1 Msun (GADGET attributes in the header; SWIFT's Units
        // group as well, which gives the same velocity unit L / t).
        let u = ics.header.units.unwrap();
        let expected = vplanet::snapshot::Units::default();
        assert!(
            (u.length_cm / expected.length_cm - 1.0).abs() < 1e-15
                && (u.velocity_cm_per_s / expected.velocity_cm_per_s - 1.0).abs() < 1e-15,
            "{u:?}"
        );
        // Isothermal T = 0.1: SWIFT u = T / (5/3 - 1) = 0.15, GADGET-4 u = T.
        let want = if code == "swift" { 0.15f32 } else { 0.1f32 };
        assert_eq!(gas.internal_energy.len(), gas.len());
        assert!(
            gas.internal_energy.iter().all(|&x| x as f32 == want),
            "{code}"
        );
        assert_eq!(gas.smoothing_length.len(), gas.len());
        // Every file of the bundle is there; the README quotes the exact command.
        let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
        assert!(
            readme.contains(&format!("--for {code} --out {}", out.display())),
            "{readme}"
        );
        assert!(readme.contains("vplanet export --snapshots"), "{readme}");
        if code == "swift" {
            let yml = std::fs::read_to_string(out.join("swift.yml")).unwrap();
            for want in [
                "G: 1.0",
                "time_end:   6",
                "isothermal_internal_energy: 0.15",
                "mesh_side_length: 16",
                "max_physical_baryon_softening: 0.2",
                "file_name: ./ics.hdf5",
                "periodic:  1",
                "UnitLength_in_cgs:   3.085677581e18",
            ] {
                assert!(yml.contains(want), "swift.yml lacks {want:?}:\n{yml}");
            }
            assert!(readme.contains("--with-equation-of-state=isothermal-gas"));
        } else {
            let param = std::fs::read_to_string(out.join("param.txt")).unwrap();
            for want in [
                "ICFormat                           3",
                "InitCondFile                       ./ics ",
                "TimeMax                            6",
                "BoxSize                            3.2",
                "GravityConstantInternal            1.0",
                "SofteningComovingClass0            0.2",
                "TimeBetSnapshot                    0.1",
            ] {
                assert!(param.contains(want), "param.txt lacks {want:?}:\n{param}");
            }
            let config = std::fs::read_to_string(out.join("Config.sh")).unwrap();
            for want in [
                "SELFGRAVITY",
                "PERIODIC",
                "PMGRID=16",
                "ISOTHERM_EQS",
                "NTYPES=6",
            ] {
                assert!(config.contains(want), "Config.sh lacks {want}:\n{config}");
            }
        }
    }

    // An isolated preset: non-periodic gravity in both codes.
    let out = dir.join("isolated");
    let mut args = vec!["ics"];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(&[
        "--set",
        "simulation.boundary=isolated",
        "--for",
        "gadget4",
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&vplanet(&args));
    let config = std::fs::read_to_string(out.join("Config.sh")).unwrap();
    assert!(
        config.contains("SELFGRAVITY") && !config.contains("PERIODIC"),
        "{config}"
    );
    assert_eq!(
        read_header(&out.join("ics.hdf5")).unwrap().num_part_total[0],
        3000
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_flags_are_refused_before_anything_is_written() {
    let dir = scratch("refusals");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &[&str])> = vec![
        (
            vec!["--for", "nbody", "--out", o],
            &["--for", "nbody", "swift", "gadget4"],
        ),
        (
            vec!["--particles", "0", "--for", "swift", "--out", o],
            &["particles", "0"],
        ),
        (
            vec![
                "--set",
                "simulation.model=kinetic",
                "--for",
                "swift",
                "--out",
                o,
            ],
            &["kinetic", "allowed", "isothermal"],
        ),
        (
            vec![
                "--set",
                "simulation.model=adiabatic",
                "--set",
                "simulation.gamma=1.4",
                "--for",
                "gadget4",
                "--out",
                o,
            ],
            &["gamma = 1.4", "allowed: 5/3"],
        ),
        (
            vec![
                "--set",
                "simulation.grid=[16,16,8]",
                "--set",
                "initial.radius=0.5",
                "--for",
                "swift",
                "--out",
                o,
            ],
            &["grid", "cubic"],
        ),
        (
            vec!["--snapshot-every", "-1", "--for", "swift", "--out", o],
            &["--snapshot-every -1", "allowed"],
        ),
        (
            vec!["--snapshot-every", "100", "--for", "swift", "--out", o],
            &["--snapshot-every 100", "t_end"],
        ),
        (
            vec!["--unit-length-cm", "1e18", "--for", "swift", "--out", o],
            &["--unit-mass-g", "both"],
        ),
        (
            vec![
                "--unit-length-cm",
                "-1",
                "--unit-mass-g",
                "1e33",
                "--for",
                "swift",
                "--out",
                o,
            ],
            &["--unit-length-cm -1", "allowed"],
        ),
    ];
    for (flags, words) in cases {
        let mut args = vec!["ics", "--preset", "paper-delta-0.5"];
        args.extend_from_slice(&flags);
        let r = vplanet(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{flags:?} was accepted");
        for w in words {
            assert!(err.contains(w), "{flags:?}: {w:?} not in: {err}");
        }
        assert!(!out.exists(), "{flags:?}: {} was created", out.display());
    }
    // A directory that already holds a file of the bundle: refused, the file untouched.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("swift.yml"), b"mine").unwrap();
    let mut args = vec!["ics"];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(&["--for", "swift", "--out", o]);
    let r = vplanet(&args);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("already holds swift.yml"),
        "{err}"
    );
    assert_eq!(std::fs::read(out.join("swift.yml")).unwrap(), b"mine");
    assert!(!out.join("ics.hdf5").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The ideal gas: `InternalEnergy` is each particle's own u with the energy
/// variable (bit for bit), and `A rho^(gamma-1) / (gamma - 1)` at its cell density with
/// the entropy variable; the particles are those of step 0.
#[test]
fn ideal_gas_initial_conditions_carry_each_particles_internal_energy() {
    use vplanet::sim::Simulation;
    use vplanet::sim::config::IdealVariable;
    use vplanet::snapshot::{IcCode, IcOptions, Units, check_ics_preset, write_ics};
    let dir = scratch("ideal");
    for (name, sets) in [
        (
            "sedov-blast",
            &["simulation.grid=16", "simulation.particles=32768"][..],
        ),
        (
            "sod-shock",
            &["simulation.grid=[64,4,4]", "simulation.particles=8192"][..],
        ),
    ] {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let p = vplanet::sim::Preset::load(name, &sets).unwrap();
        // gamma 5/3 (Sedov) for both codes; 1.4 (Sod) for SWIFT only.
        let code = if name == "sod-shock" {
            IcCode::Swift
        } else {
            IcCode::Gadget4
        };
        check_ics_preset(&p, code).unwrap();
        let sim = Simulation::new(&p).unwrap();
        let out = dir.join(name);
        let opts = IcOptions {
            code,
            units: Units::default(),
            snapshot_every: 0.01,
            command: "test".into(),
        };
        write_ics(&out, &sim, &opts).unwrap();
        let ics = read(&out.join("ics.hdf5"));
        let gas = ics.part(0).unwrap();
        let q = sim.particles();
        let ids: Vec<u32> = gas.ids.iter().map(|&i| i as u32).collect();
        assert_eq!(ids, q.id, "{name}");
        let u: Vec<f32> = gas.internal_energy.iter().map(|&u| u as f32).collect();
        match p.simulation.ideal_variable {
            IdealVariable::Energy => assert_eq!(u, q.thermal, "{name}"),
            IdealVariable::Entropy => {
                let mut rho = Vec::new();
                sim.particle_cell_density(&mut rho);
                let g = p.simulation.gamma;
                for k in 0..q.len() {
                    let want = q.thermal[k] as f64 * (rho[k] as f64).powf(g - 1.0) / (g - 1.0);
                    // f64 arithmetic stored as f32: one f32 rounding.
                    assert!(
                        (u[k] as f64 - want).abs() <= 1e-6 * want,
                        "{name} particle {k}: {} against {want}",
                        u[k]
                    );
                }
            }
        }
        let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
        assert!(readme.contains("Ideal gas"), "{readme}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// An isolated cloud is written centred in a box that holds every particle's reach by
/// t_end (SWIFT drops particles that leave a non-periodic box): the positions are the
/// run's plus one offset, the file says it is not periodic, and this simulation's own
/// run of the same preset keeps every particle inside the reach the file records.
#[test]
fn isolated_initial_conditions_sit_centred_in_a_box_nothing_leaves() {
    let dir = scratch("isolated-box");
    let run_dir = dir.join("run");
    let preset = [
        "--preset",
        "two-arms",
        "--particles",
        "3000",
        "--set",
        "simulation.grid=16",
        "--set",
        "simulation.levels=2",
        "--set",
        "simulation.t_end=3",
    ];
    let mut args = vec!["run"];
    args.extend_from_slice(&preset);
    args.extend_from_slice(&[
        "--threads",
        "1",
        "--snapshot-every",
        "3",
        "--snapshots",
        run_dir.to_str().unwrap(),
    ]);
    ok(&vplanet(&args));
    let out = dir.join("swift");
    let mut args = vec!["ics"];
    args.extend_from_slice(&preset);
    args.extend_from_slice(&["--for", "swift", "--out", out.to_str().unwrap()]);
    ok(&vplanet(&args));

    let start = read(&run_dir.join("snap_000.hdf5"));
    let ics = read(&out.join("ics.hdf5"));
    let prov = vplanet::snapshot::read_ic_provenance(&out.join("ics.hdf5")).unwrap();
    let grid_box = 3.2;
    let side = ics.header.box_size[0];
    assert_eq!(ics.header.box_size, [side; 3]);
    assert_eq!(ics.header.periodic, Some(false));
    // A whole number of grid boxes, the grid's centre at the box's centre.
    let k = side / grid_box;
    assert!((k - k.round()).abs() < 1e-9 && k >= 2.0, "side {side}");
    assert_eq!(prov.offset, [0.5 * (side - grid_box); 3]);
    // Coordinates are the run's positions plus the offset, rounded once to f32 (half an
    // f32 ulp at the box's size: 2^-24 side).
    let (a, b) = (start.part(0).unwrap(), ics.part(0).unwrap());
    assert_eq!(a.ids, b.ids);
    let tol = side * 2f64.powi(-24);
    for (i, (x, y)) in a.coordinates.iter().zip(&b.coordinates).enumerate() {
        let want = x + prov.offset[i % 3];
        assert!((y - want).abs() <= tol, "{i}: {y} vs {want}");
    }
    // The reach: farthest initial radius + (fastest speed + sound speed) t_end, from the
    // run's own step-0 state; the box holds twice it.
    let c = 0.5 * grid_box;
    let r0 = a
        .coordinates
        .chunks_exact(3)
        .map(|p| ((p[0] - c).powi(2) + (p[1] - c).powi(2) + (p[2] - c).powi(2)).sqrt())
        .fold(0.0, f64::max);
    let v0 = a
        .velocities
        .chunks_exact(3)
        .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
        .fold(0.0, f64::max);
    let reach = r0 + (v0 + 0.1f64.sqrt()) * 3.0;
    assert!(side >= 2.0 * reach, "side {side}, reach {reach}");
    let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
    assert!(readme.contains("centred in a box of side"), "{readme}");
    // This simulation's run to t_end: every particle within the reach (the rule's
    // physics: gravity only slows the bound cloud; pressure pushes the edge at about the
    // sound speed).
    let end = read(&run_dir.join("snap_001.hdf5"));
    assert_eq!(end.header.time, 3.0);
    let r_end = end
        .part(0)
        .unwrap()
        .coordinates
        .chunks_exact(3)
        .map(|p| ((p[0] - c).powi(2) + (p[1] - c).powi(2) + (p[2] - c).powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(
        r_end < reach,
        "farthest particle {r_end} at t_end, reach {reach}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
