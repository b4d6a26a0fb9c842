//! Bad input is refused before any work starts, with a message naming the source, the
//! key, the value and the allowed range.

use std::process::Command;

use vplanet::sim::Preset;

fn load_err(sets: &[&str]) -> String {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Preset::load("paper-delta-0.5", &sets)
        .err()
        .unwrap_or_else(|| panic!("{sets:?} must be refused"))
        .to_string()
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} does not mention {p:?}");
    }
}

#[test]
fn unknown_key_is_refused() {
    let msg = load_err(&["simulation.kernal=cic"]);
    assert_mentions(&msg, &["kernal", "paper-delta-0.5"]);
}

#[test]
fn negative_particle_count_is_refused() {
    let msg = load_err(&["simulation.particles=-5"]);
    assert_mentions(&msg, &["simulation.particles", "-5", "1 ..= 100000000"]);
}

#[test]
fn cfl_of_one_or_more_is_refused() {
    for v in ["1", "1.5"] {
        let msg = load_err(&[&format!("simulation.cfl={v}")]);
        assert_mentions(&msg, &["simulation.cfl", v, "0 < cfl < 1"]);
    }
}

#[test]
fn grid_of_zero_or_above_1024_is_refused() {
    for v in ["0", "2048"] {
        let msg = load_err(&[&format!("simulation.grid={v}")]);
        assert_mentions(&msg, &["simulation.grid", v, "1024"]);
    }
    let msg = load_err(&["simulation.grid=[64, 0, 8]"]);
    assert_mentions(&msg, &["simulation.grid", "[64, 0, 8]"]);
}

#[test]
fn unknown_choice_is_refused_with_the_choices() {
    let msg = load_err(&["simulation.kernel=pcs"]);
    assert_mentions(&msg, &["pcs", "ngp", "cic", "tsc"]);
}

#[test]
fn malformed_toml_file_is_refused_naming_the_file() {
    let dir = std::env::temp_dir().join(format!("vplanet-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.toml");
    std::fs::write(&path, "[simulation]\ngrid = 64\nparticles = = 3\n").unwrap();
    let msg = Preset::load(path.to_str().unwrap(), &[])
        .expect_err("refused")
        .to_string();
    assert_mentions(&msg, &["broken.toml", "malformed TOML", "line 3"]);
    std::fs::write(&path, "[simulation]\ncfl = 2.0\n").unwrap();
    let msg = Preset::load(path.to_str().unwrap(), &[])
        .expect_err("refused")
        .to_string();
    assert_mentions(&msg, &["broken.toml", "simulation.cfl = 2"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plane_wave_needs_a_lattice_particle_count() {
    let msg = Preset::load("sound-wave", &["simulation.particles=1000".into()])
        .expect_err("refused")
        .to_string();
    assert_mentions(&msg, &["simulation.particles", "1000", "lattice"]);
}

#[test]
fn unknown_preset_lists_the_builtin_ones() {
    let msg = Preset::load("no-such-preset", &[])
        .expect_err("refused")
        .to_string();
    assert_mentions(
        &msg,
        &["no-such-preset", "paper-delta-0.5", "cold-collapse"],
    );
}

fn vplanet(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(args)
        .output()
        .expect("run vplanet");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_refuses_bad_flags_before_work_and_keeps_existing_files() {
    let dir = std::env::temp_dir().join(format!("vplanet-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("diag.csv");
    std::fs::write(&csv, "precious\n").unwrap();
    let csv_s = csv.to_str().unwrap();
    for (args, parts) in [
        (
            vec!["run", "--particles", "-5"],
            vec!["simulation.particles", "-5"],
        ),
        (
            vec!["run", "--set", "simulation.cfl=1.0"],
            vec!["simulation.cfl"],
        ),
        (
            vec!["run", "--threads", "0"],
            vec!["--threads", "0", "1 ..= 256"],
        ),
        (vec!["run", "--until", "-1"], vec!["--until", "-1"]),
        (
            vec!["run", "--set", "grid=64"],
            vec!["--set", "grid=64", "section"],
        ),
    ] {
        let mut all = args.clone();
        all.extend(["--diagnostics", csv_s]);
        let (ok, _, err) = vplanet(&all);
        assert!(!ok, "{args:?} must fail");
        assert_mentions(&err, &parts);
        assert_eq!(
            std::fs::read_to_string(&csv).unwrap(),
            "precious\n",
            "{args:?} touched the CSV"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_run_writes_the_diagnostics_csv_with_the_fixed_header() {
    let dir = std::env::temp_dir().join(format!("vplanet-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("diag.csv");
    let (ok, _, err) = vplanet(&[
        "run",
        "--preset",
        "paper-delta-0.5",
        "--set",
        "simulation.grid=16",
        "--particles",
        "2000",
        "--steps",
        "5",
        "--diagnostics",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "step,time,dt,kinetic,potential,thermal,total_energy,momentum_x,momentum_y,momentum_z,angular_momentum_z,max_density,r10,r50,r90,a2"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 6, "initial row + 5 steps");
    assert!(rows.iter().all(|r| r.split(',').count() == 16));
    assert!(!dir.join("diag.csv.partial").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_lists_presets() {
    let (ok, out, _) = vplanet(&["presets"]);
    assert!(ok);
    for name in [
        "paper-delta-0.1",
        "paper-delta-0.3",
        "paper-delta-0.5",
        "paper-delta-0.8",
        "cold-collapse",
        "sound-wave",
        "jeans-unstable",
    ] {
        assert!(out.contains(name), "{name} missing from {out}");
    }
}
