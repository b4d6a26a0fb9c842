//! The flagship (`two-arms`) states and dome frames.
//!
//! `cargo run --release --example flagship -- simulate [OUT_DIR]` runs the `two-arms`
//! preset (1M particles, 128³, isolated gravity, relative delta = 0.5) and writes the
//! full states at t = 0, 2, 4, 6 to OUT_DIR (default `target/flagship`) and a
//! subsample (every 10th particle by id, 100k) of t = 6 to
//! `tests/fixtures/two_arms_t6.bin`, the fixture of `tests/render_flagship.rs`.
//!
//! Particles are sorted by cell during the run, so the subsample picks by the stable id.

#[path = "../tests/common/flagship_fixture.rs"]
mod flagship_fixture;

use std::path::{Path, PathBuf};

use flagship_fixture::State;
use vplanet::sim::{Preset, Simulation};

/// Every this many particles (by id) go into the committed fixture.
const FIXTURE_EVERY: u32 = 10;

fn state_of(sim: &Simulation, keep: impl Fn(u32) -> bool) -> State {
    let p = sim.particles();
    let mut density = Vec::new();
    sim.particle_cell_density(&mut density);
    let idx: Vec<usize> = (0..p.len()).filter(|&i| keep(p.id[i])).collect();
    let pick = |v: &[f32]| idx.iter().map(|&i| v[i]).collect::<Vec<f32>>();
    let mass = p.particle_mass * (p.len() as f32 / idx.len().max(1) as f32);
    State {
        time: sim.time(),
        box_side: sim.box_size()[0],
        particle_mass: mass,
        x: pick(&p.x),
        y: pick(&p.y),
        z: pick(&p.z),
        vx: pick(&p.vx),
        vy: pick(&p.vy),
        vz: pick(&p.vz),
        density: pick(&density),
    }
}

fn simulate(out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out)?;
    let preset = Preset::load("two-arms", &[])?;
    let mut sim = Simulation::new(&preset)?;
    for t in [0.0, 2.0, 4.0, 6.0] {
        let began = std::time::Instant::now();
        sim.advance_to(t)?;
        let path = out.join(format!("state_t{t}.bin"));
        state_of(&sim, |_| true).write(&path)?;
        println!(
            "t = {t}: {} steps, {:.0} s, wrote {}",
            sim.step_count(),
            began.elapsed().as_secs_f64(),
            path.display()
        );
    }
    let fixture = PathBuf::from("tests/fixtures/two_arms_t6.bin");
    state_of(&sim, |id| id % FIXTURE_EVERY == 0).write(&fixture)?;
    println!("wrote {}", fixture.display());
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.get(1).map_or("target/flagship", String::as_str));
    match args.first().map(String::as_str) {
        Some("simulate") => simulate(&out),
        _ => anyhow::bail!("usage: flagship simulate [OUT_DIR]"),
    }
}
