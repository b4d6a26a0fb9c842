//! Isothermal and adiabatic runs are unchanged, bit for bit, by the ideal-gas model:
//! a hash of the particle state and the diagnostics after a short run of
//! each existing gas model, against hashes computed with the code before the ideal gas
//! was added (commit 14d31ac, with this same file).
//!
//! A hard-coded hash is justified here because it is not a result of the physics being
//! tested but a fingerprint of the exact bits the previous code produced: any change to
//! the isothermal or adiabatic code path, however small, changes it. If a deliberate
//! change to those models lands, recompute the hashes with `--nocapture` and say why in
//! the commit.

use crate::common::{preset, state_hash};
use vplanet::sim::Simulation;

/// [`state_hash`] after `steps` steps of a built-in preset with overrides.
fn run_hash(name: &str, sets: &[&str], steps: usize) -> u64 {
    let p = preset(name, sets);
    let mut sim = Simulation::new(&p).unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    state_hash(&mut sim)
}

const SPHERE: [&str; 3] = [
    "simulation.grid=16",
    "simulation.particles=3000",
    "simulation.box_size=3.2",
];

#[test]
fn isothermal_and_adiabatic_runs_are_bit_identical_to_the_code_before_the_ideal_gas() {
    let cases: Vec<(&str, Vec<&str>, u64)> = vec![
        (
            "sound-wave",
            vec!["simulation.grid=[32, 4, 4]", "simulation.particles=4096"],
            0xf311a5ba8ce575e4,
        ),
        (
            "sound-wave",
            vec![
                "simulation.grid=[32, 4, 4]",
                "simulation.particles=4096",
                "simulation.reconstruction=linear",
            ],
            0x833341d97a85367d,
        ),
        ("paper-delta-0.5", SPHERE.to_vec(), 0x9663fa671f2aa465),
        (
            "paper-delta-0.5",
            [
                &SPHERE[..],
                &["simulation.model=adiabatic", "simulation.kernel=cic"],
            ]
            .concat(),
            0x0695581100566f00,
        ),
        (
            "paper-delta-0.5",
            [
                &SPHERE[..],
                &[
                    "simulation.model=adiabatic",
                    "simulation.kernel=tsc",
                    "simulation.reconstruction=linear",
                    "simulation.surface=literal",
                ],
            ]
            .concat(),
            0x8e5eea562d2b5d18,
        ),
    ];
    let mut bad = Vec::new();
    for (name, sets, want) in &cases {
        let got = run_hash(name, sets, 25);
        println!("{name} {sets:?}: {got:#018x}");
        if got != *want {
            bad.push(format!("{name} {sets:?}: {got:#018x} != {want:#018x}"));
        }
    }
    assert!(bad.is_empty(), "changed bits:\n{}", bad.join("\n"));
}
