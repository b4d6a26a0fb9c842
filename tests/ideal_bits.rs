//! Isothermal and adiabatic runs are unchanged, bit for bit, by the ideal-gas model
//! (issue 18): a hash of the particle state and the diagnostics after a short run of
//! each existing gas model, against hashes computed with the code before the ideal gas
//! was added (commit 14d31ac, the base of branch issue-18-ideal, with this same file).
//!
//! A hard-coded hash is justified here because it is not a result of the physics being
//! tested but a fingerprint of the exact bits the previous code produced: any change to
//! the isothermal or adiabatic code path, however small, changes it. If a deliberate
//! change to those models lands, recompute the hashes with `--nocapture` and say why in
//! the commit.

mod common;

use common::preset;
use vplanet::sim::Simulation;

/// FNV-1a over the bits of the state and the diagnostics after `steps` steps.
fn run_hash(name: &str, sets: &[&str], steps: usize) -> u64 {
    let p = preset(name, sets);
    let mut sim = Simulation::new(&p).unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |bits: u64| {
        for b in bits.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    let q = sim.particles();
    for a in [&q.x, &q.y, &q.z, &q.vx, &q.vy, &q.vz] {
        for v in a.iter() {
            eat(v.to_bits() as u64);
        }
    }
    for &id in &q.id {
        eat(id as u64);
    }
    eat(sim.time().to_bits());
    let d = sim.diagnostics();
    for v in [
        d.kinetic,
        d.potential,
        d.thermal,
        d.total_energy,
        d.max_density,
    ] {
        eat(v.to_bits());
    }
    h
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
