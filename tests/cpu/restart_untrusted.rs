//! A checkpoint (from a restart file) is untrusted input: every invariant the
//! step relies on is checked before the first step, and a contradiction is an error that
//! names the field. The parallel deposit also asserts its own write window, so a wrong sort
//! state handed to it directly panics instead of racing (undefined behaviour).

use vplanet::sim::kernel::{Depositor, Grouping};
use vplanet::sim::{Checkpoint, GridShape, KernelKind, Preset, Simulation};

const GRID: usize = 32;

fn preset() -> Preset {
    let sets = [
        format!("simulation.grid={GRID}"),
        "simulation.particles=4096".to_string(),
    ];
    Preset::load("paper-delta-0.5", &sets).expect("preset")
}

/// A real checkpoint taken after the first sort (a drift allowance of a few slabs, far
/// less than the GRID/2 slabs the tests below move particles by).
fn sorted_checkpoint() -> (Preset, Checkpoint) {
    let preset = preset();
    let mut sim = Simulation::new(&preset).expect("simulation");
    sim.step().expect("step"); // the first step sorts
    sim.step().expect("step");
    let c = sim.checkpoint();
    assert!(
        c.drift_since_sort.is_finite() && c.drift_since_sort < 4.0,
        "the test needs a recent sort (drift {})",
        c.drift_since_sort
    );
    (preset, c)
}

fn refused(preset: &Preset, c: Checkpoint) -> String {
    match Simulation::restore(preset, c) {
        Ok(_) => panic!("a contradictory checkpoint must be refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_consistent_checkpoint_restores_and_continues_bit_identically() {
    // The uninterrupted run is the reference: a restore of its checkpoint after two steps
    // must take the same next three steps, bit for bit.
    let preset = preset();
    let mut uninterrupted = Simulation::new(&preset).expect("simulation");
    uninterrupted.step().expect("step");
    uninterrupted.step().expect("step");
    let c = uninterrupted.checkpoint();
    let mut restored = Simulation::restore(&preset, c).expect("valid checkpoint");
    for _ in 0..3 {
        uninterrupted.step().expect("step");
        restored.step().expect("step");
    }
    assert_eq!(restored.checkpoint(), uninterrupted.checkpoint());
}

#[test]
fn particles_that_contradict_the_sort_state_are_refused() {
    let (preset, mut c) = sorted_checkpoint();
    // Swap the positions of a particle listed in slab GRID/4 and one listed in slab
    // 3 GRID/4 (both inside the cloud): each is now GRID/2 slabs from where the sort
    // state says it is.
    let (a, b) = (GRID / 4, 3 * GRID / 4);
    let i = c.slab_starts[a];
    let j = c.slab_starts[b];
    assert!(
        i < c.slab_starts[a + 1] && j < c.slab_starts[b + 1],
        "both slabs populated"
    );
    let p = &mut c.particles;
    p.x.swap(i, j);
    p.y.swap(i, j);
    p.z.swap(i, j);
    let e = refused(&preset, c);
    assert!(
        e.contains("slab_starts") && e.contains(&format!("particle {i}")),
        "the error must name the field and the particle: {e}"
    );
}

#[test]
fn non_finite_values_out_of_box_positions_and_bad_sort_tables_are_refused() {
    let (preset, c) = sorted_checkpoint();
    let mut bad = c.clone();
    bad.particles.vx[5] = f32::NAN;
    let e = refused(&preset, bad);
    assert!(e.contains("particles.vx[5]"), "{e}");

    let mut bad = c.clone();
    bad.particles.x[7] = -0.5;
    let e = refused(&preset, bad);
    assert!(
        e.contains("particles.x[7]") && e.contains("periodic"),
        "{e}"
    );

    // A finite but absurd velocity (what a flipped exponent bit gives): faster than the
    // recorded max_speed, which the next step and the sort state rely on.
    let mut bad = c.clone();
    bad.particles.vz[66] = -3.356e18;
    let e = refused(&preset, bad);
    assert!(
        e.contains("particles.v[66]") && e.contains("max_speed"),
        "{e}"
    );

    let mut bad = c.clone();
    bad.particles.z[3] = 1e9;
    let e = refused(&preset, bad);
    assert!(e.contains("particles.z[3]"), "{e}");

    let mut bad = c.clone();
    bad.slab_starts[0] = 1;
    let e = refused(&preset, bad);
    assert!(e.contains("slab_starts"), "{e}");

    let mut bad = c.clone();
    bad.slab_starts.pop();
    let e = refused(&preset, bad);
    assert!(e.contains("slab_starts"), "{e}");

    let mut bad = c.clone();
    bad.drift_since_sort = f64::NAN;
    let e = refused(&preset, bad);
    assert!(e.contains("drift_since_sort"), "{e}");

    let mut bad = c.clone();
    bad.last_time_step = -1.0;
    let e = refused(&preset, bad);
    assert!(e.contains("last_time_step"), "{e}");

    let mut bad = c.clone();
    bad.particles.id.pop();
    let e = refused(&preset, bad);
    assert!(e.contains("particles.id"), "{e}");

    // "Never sorted" is a valid state: the deposit then groups by the current positions.
    let mut unsorted = c;
    unsorted.drift_since_sort = f64::INFINITY;
    unsorted.slab_starts.clear();
    Simulation::restore(&preset, unsorted).expect("an unsorted checkpoint is valid");
}

#[test]
fn the_deposit_refuses_a_sort_state_that_lies_instead_of_racing() {
    let shape = GridShape {
        cells: [GRID; 3],
        cell_size: 0.1,
    };
    // Particles spread over all slabs, but the sort table claims all are in slab 0.
    let n = 2048;
    let x: Vec<f32> = (0..n).map(|i| (i as f32 + 0.5) * 3.2 / n as f32).collect();
    let y = vec![1.6f32; n];
    let z = vec![1.6f32; n];
    let mut starts = vec![n; GRID + 1];
    starts[0] = 0;
    let mut grid = vec![[0.0f32; 1]; GRID * GRID * GRID];
    let mut depositor = Depositor::<1>::default();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        depositor.deposit(
            &shape,
            KernelKind::Cic,
            [&x, &y, &z],
            Grouping::Sorted {
                slab_starts: &starts,
                drift_slabs: 0,
            },
            false,
            &[],
            |_| [1.0],
            &mut grid,
        );
    }));
    let message = match result {
        Ok(()) => panic!("a lying sort state must not be deposited"),
        Err(payload) => payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default(),
    };
    assert!(
        message.contains("outside the slabs of its group"),
        "the deposit must name the broken invariant: {message}"
    );
}
