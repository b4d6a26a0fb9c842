//! The block kernels (`sim::kernel::block`: eight particles at a time with AVX2, chosen
//! at run time) give the per-particle path's results bit for bit, for every kernel,
//! model and boundary: a run's bits do not depend on whether its CPU has AVX2.
//!
//! Each case runs twice in this process, block kernels on and off
//! (`set_block_kernels`), and compares [`state_hash`] of the two end states. The
//! cases fill the periodic box (the sound wave and the Jeans runs: particles at every
//! face, where the block path hands over to the per-particle one), and the sphere with
//! isolated and periodic boundaries; 12 steps each, so the runs pass through the
//! deposit's index-list mode (before the first sort) and its sorted mode.

use crate::common::{preset, state_hash};
use vplanet::sim::Simulation;
use vplanet::sim::kernel::{block_kernels_available, set_block_kernels};

fn run(name: &str, sets: &[&str], blocks: bool) -> u64 {
    set_block_kernels(blocks);
    let p = preset(name, sets);
    let mut sim = Simulation::new(&p).unwrap();
    for _ in 0..12 {
        sim.step().unwrap();
    }
    set_block_kernels(true);
    state_hash(&mut sim)
}

#[test]
fn block_kernels_give_the_per_particle_bits() {
    // Without AVX2 there is nothing to compare, and a pass here would be a skip counted
    // as a pass: the CI machine has it, so this is an error there.
    assert!(
        block_kernels_available(),
        "this CPU has no AVX2: the block kernels cannot run here"
    );
    let sphere = ["simulation.grid=16", "simulation.particles=6000"];
    let mut cases: Vec<(&str, Vec<String>)> = Vec::new();
    for kernel in ["ngp", "cic", "tsc"] {
        let k = format!("simulation.kernel={kernel}");
        for model in ["kinetic", "isothermal", "ideal"] {
            for boundary in ["periodic", "isolated"] {
                let mut sets: Vec<String> = sphere.iter().map(|s| s.to_string()).collect();
                sets.push(k.clone());
                sets.push(format!("simulation.model={model}"));
                sets.push(format!("simulation.boundary={boundary}"));
                cases.push(("two-arms", sets));
            }
        }
        let wave = ["simulation.grid=[32, 4, 4]", "simulation.particles=4096"];
        let mut sets: Vec<String> = wave.iter().map(|s| s.to_string()).collect();
        sets.push(k.clone());
        cases.push(("sound-wave", sets));
        let jeans = ["simulation.grid=16", "simulation.particles=4096"];
        let mut sets: Vec<String> = jeans.iter().map(|s| s.to_string()).collect();
        sets.push(k.clone());
        cases.push(("jeans-unstable", sets));
    }
    let mut bad = Vec::new();
    for (name, sets) in &cases {
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let on = run(name, &sets, true);
        let off = run(name, &sets, false);
        if on != off {
            bad.push(format!(
                "{name} {sets:?}: blocks {on:#018x}, per particle {off:#018x}"
            ));
        }
    }
    assert!(bad.is_empty(), "the two paths differ:\n{}", bad.join("\n"));
}
