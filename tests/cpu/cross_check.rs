//! Another code's snapshots analysed as this study analyses its own runs
//! (`vplanet reproduce --from-snapshots`, docs/cross-check.md): the initial conditions
//! `vplanet ics` writes, read back as the other code's first snapshot, give the same
//! diagnostics as this simulation's own run at t = 0 once their offset is taken off; a
//! study time without a snapshot is refused before anything is written.
#![cfg(feature = "snapshots")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn vplanet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("xcheck", name)
}

/// The diagnostics CSV of a run directory: header names and rows.
fn diagnostics(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

/// The flagship's configuration at CI size: isolated, two coarse levels, 16^3, 3000
/// particles, relative delta = 0.5 (as `vplanet reproduce` builds it from
/// paper-delta-0.5).
const PRESET: [&str; 14] = [
    "--preset",
    "paper-delta-0.5",
    "--particles",
    "3000",
    "--set",
    "simulation.grid=16",
    "--set",
    "simulation.boundary=isolated",
    "--set",
    "simulation.levels=2",
    "--set",
    "initial.dispersion_mode=relative",
    "--set",
    "simulation.t_end=0.3",
];

#[test]
fn the_other_codes_first_snapshot_is_this_simulations_start() {
    let dir = scratch("start");
    let ics_dir = dir.join("swift");
    let mut args = vec!["ics"];
    args.extend_from_slice(&PRESET);
    args.extend_from_slice(&["--for", "swift", "--out", ics_dir.to_str().unwrap()]);
    ok(&vplanet(&args));
    let ics = ics_dir.join("ics.hdf5");

    // This simulation's own run of the same configuration, through the study.
    let ours = dir.join("ours");
    ok(&vplanet(&[
        "reproduce",
        "--out",
        ours.to_str().unwrap(),
        "--particles",
        "3000",
        "--grid",
        "16",
        "--until",
        "0.1",
        "--boundary",
        "isolated",
        "--levels",
        "2",
        "--deltas",
        "0.5",
        "--readings",
        "relative",
        "--snapshot-every",
        "0.1",
        "--threads",
        "1",
    ]));
    // The initial conditions as the other code's only snapshot (t = 0).
    let theirs = dir.join("theirs");
    let log = ok(&vplanet(&[
        "reproduce",
        "--from-snapshots",
        ics.to_str().unwrap(),
        "--ics",
        ics.to_str().unwrap(),
        "--code",
        "swift",
        "--out",
        theirs.to_str().unwrap(),
        "--snapshot-every",
        "0.1",
    ]));
    assert!(
        log.contains("3000 particles at the start and 3000 in the last"),
        "{log}"
    );
    let tag = "relative-d0.5-n3000-ngp-g16-iso-lv2";
    let (h0, ours_rows) = diagnostics(&ours.join("runs").join(tag));
    let (h1, their_rows) = diagnostics(&theirs.join("runs").join(format!("{tag}-swift")));
    assert_eq!(h0, h1);
    let col = |name: &str| h0.iter().position(|c| c == name).unwrap();
    let (a, b) = (&ours_rows[0], &their_rows[0]);
    assert_eq!((a[col("time")], b[col("time")]), (0.0, 0.0));
    // Velocities travel unchanged (f32 in both files): the kinetic energy is the same
    // to the CSV's 10 digits.
    assert_eq!(a[col("kinetic")], b[col("kinetic")]);
    // Positions come back as (x + offset) - offset, each within half an f32 ulp at the
    // box of the initial conditions (2e-6 here, 1e-5 of a cell): radii and L_z to 1e-5
    // relative; the potential on the grid to 1e-3 (a particle that close to a cell face
    // may fall into the neighbouring cell under nearest-grid-point assignment).
    for (name, tol) in [
        ("r50", 1e-5),
        ("r90", 1e-5),
        ("angular_momentum_z", 1e-5),
        ("potential", 1e-3),
        ("sigma_z", 1e-5),
    ] {
        let (x, y) = (a[col(name)], b[col(name)]);
        assert!(
            (x - y).abs() <= tol * x.abs(),
            "{name}: ours {x}, from the other code's files {y}"
        );
    }
    // The spectra and maps are there too, so `--compare` reads the run back.
    let compare = dir.join("compare");
    let arg = format!("{},{}", ours.display(), theirs.display());
    let out = ok(&vplanet(&[
        "reproduce",
        "--compare",
        &arg,
        "--out",
        compare.to_str().unwrap(),
    ]));
    let summary = std::fs::read_to_string(compare.join("compare_summary.csv")).unwrap();
    let codes: Vec<&str> = summary
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(codes, ["vplanet", "swift"], "{summary}");
    for fig in ["compare_a2_d0.5.png", "compare_r50_d0.5.png"] {
        assert!(compare.join("figures").join(fig).exists(), "{fig}: {out}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_study_time_without_a_snapshot_is_refused_before_any_file_is_written() {
    let dir = scratch("gap");
    let ics_dir = dir.join("swift");
    let mut args = vec!["ics"];
    args.extend_from_slice(&PRESET);
    args.extend_from_slice(&["--for", "swift", "--out", ics_dir.to_str().unwrap()]);
    ok(&vplanet(&args));
    // A run's snapshots at t = 0 and 0.3 only: 0.1 and 0.2 are missing at --snapshot-every 0.1.
    let run = dir.join("run");
    let mut args = vec!["run"];
    args.extend_from_slice(&PRESET);
    args.extend_from_slice(&[
        "--threads",
        "1",
        "--until",
        "0.3",
        "--snapshot-every",
        "0.3",
        "--snapshots",
        run.to_str().unwrap(),
    ]);
    ok(&vplanet(&args));
    let out = dir.join("out");
    let o = vplanet(&[
        "reproduce",
        "--from-snapshots",
        run.to_str().unwrap(),
        "--ics",
        ics_dir.join("ics.hdf5").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--snapshot-every",
        "0.1",
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("no snapshot within 0.01 of t = 0.1"), "{e}");
    assert!(!out.join("runs").exists(), "nothing written");
    // Not initial conditions of `vplanet ics`: refused, naming the group.
    let o = vplanet(&[
        "reproduce",
        "--from-snapshots",
        run.to_str().unwrap(),
        "--ics",
        run.join("snap_000.hdf5").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("VirtualPlanetariumICs") && e.contains("snap_000.hdf5"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
