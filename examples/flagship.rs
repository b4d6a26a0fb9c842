//! The flagship (`two-arms`) states and dome frames.
//!
//! `cargo run --release --example flagship -- simulate [OUT_DIR] [--set KEY=VALUE ...]`
//! runs the `two-arms` preset (1M particles, 128³, isolated gravity with nested grids,
//! relative delta = 0.5), with the preset overrides given, and writes the full states
//! at t = 0, 2, 4, 6, 8 to OUT_DIR (default `target/flagship`). Without overrides it
//! also writes a subsample (every 10th particle by id, 100k) of t = 6 to
//! `tests/fixtures/two_arms_t6.bin`, the fixture of `tests/render_flagship.rs`.
//!
//! `cargo run --release --example flagship -- render [OUT_DIR] [SIZE] [IMG_DIR]` renders
//! those states as dome frames (default framing and face-on, SIZE² pixels, default 1024)
//! into `IMG_DIR/flagship_<view>_t<T>.png` (default `docs/img`) and a 5 × 2 montage
//! `IMG_DIR/flagship_montage.png`.
//!
//! `simulate` also writes the diagnostics every 10 steps to OUT_DIR/diagnostics.csv.
//!
//! Particles are sorted by cell during the run, so the subsample picks by the stable id.

#[path = "../tests/common/flagship_fixture.rs"]
mod flagship_fixture;
#[path = "../tests/golden/support.rs"]
mod support;

use std::path::{Path, PathBuf};

use flagship_fixture::State;
use vplanet::sim::{Preset, Simulation};

/// The times of the states and frames.
const TIMES: [f64; 5] = [0.0, 2.0, 4.0, 6.0, 8.0];

/// Every this many particles (by id) go into the committed fixture.
const FIXTURE_EVERY: u32 = 10;

/// The state at `time` (inside the last step): positions predicted at it, the step's
/// half-step velocities and cell densities.
fn state_of(sim: &Simulation, time: f64, keep: impl Fn(u32) -> bool) -> anyhow::Result<State> {
    let predicted = sim.predict(time)?;
    let p = &predicted.particles;
    let mut density = Vec::new();
    sim.particle_cell_density(&mut density);
    let idx: Vec<usize> = (0..p.len()).filter(|&i| keep(p.id[i])).collect();
    let pick = |v: &[f32]| idx.iter().map(|&i| v[i]).collect::<Vec<f32>>();
    let mass = p.particle_mass * (p.len() as f32 / idx.len().max(1) as f32);
    Ok(State {
        time,
        box_side: sim.box_size()[0],
        particle_mass: mass,
        x: pick(&p.x),
        y: pick(&p.y),
        z: pick(&p.z),
        vx: pick(&p.vx),
        vy: pick(&p.vy),
        vz: pick(&p.vz),
        density: pick(&density),
    })
}

fn simulate(out: &Path, overrides: &[String]) -> anyhow::Result<()> {
    std::fs::create_dir_all(out)?;
    let preset = Preset::load("two-arms", overrides)?;
    let mut sim = Simulation::new(&preset)?;
    let mut csv = std::io::BufWriter::new(std::fs::File::create(out.join("diagnostics.csv"))?);
    {
        use std::io::Write;
        writeln!(csv, "{}", vplanet::sim::CSV_HEADER_NESTED)?;
        writeln!(csv, "{}", sim.diagnostics().csv_row_nested())?;
    }
    for t in TIMES {
        let began = std::time::Instant::now();
        while sim.time() < t {
            use std::io::Write;
            sim.step()?;
            if sim.step_count() % 10 == 0 {
                writeln!(csv, "{}", sim.diagnostics().csv_row_nested())?;
            }
        }
        let path = out.join(format!("state_t{t}.bin"));
        state_of(&sim, t, |_| true)?.write(&path)?;
        if t == 6.0 && overrides.is_empty() {
            let fixture = PathBuf::from("tests/fixtures/two_arms_t6.bin");
            state_of(&sim, 6.0, |id| id % FIXTURE_EVERY == 0)?.write(&fixture)?;
            println!("wrote {}", fixture.display());
        }
        println!(
            "t = {t}: {} steps, {:.0} s, wrote {}",
            sim.step_count(),
            began.elapsed().as_secs_f64(),
            path.display()
        );
    }
    Ok(())
}

/// Renders `state` with `settings` into SIZE² RGBA8 pixels.
fn render_state(
    gpu: &vplanet::render::GpuContext,
    state: &State,
    settings: vplanet::render::DomeSettings,
    size: u32,
) -> anyhow::Result<Vec<u8>> {
    use vplanet::render::{DomeRenderer, ParticleSet, Scene};
    let mut r = DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb)?;
    r.set_scene(Scene::from_box_size([state.box_side; 3]));
    r.set_settings(settings)?;
    r.upload_particles(
        &gpu.device,
        &gpu.queue,
        &ParticleSet {
            x: &state.x,
            y: &state.y,
            z: &state.z,
            quantity: Some(&state.density),
            density: Some(&state.density),
            particle_type: None,
        },
    )?;
    let px = support::render_rgba8(gpu, &mut r, [size, size]);
    let range = r.read_column_range(&gpu.device, &gpu.queue)?;
    println!(
        "  t = {}: r90 = {:.3}, flattening {:.2}, axis {:.3}, log10 Sigma {:.2} .. {:.2}",
        state.time,
        r.cloud_frame().map_or(0.0, |c| c.r90),
        r.cloud_frame().map_or(0.0, |c| c.flattening),
        r.cloud_frame().map_or(glam::Vec3::ZERO, |c| c.axis),
        range.log10_min,
        range.log10_max
    );
    Ok(px)
}

fn render(states: &Path, size: u32, img: &Path) -> anyhow::Result<()> {
    use vplanet::render::{DomeSettings, ViewAxis};
    let gpu = support::gpu();
    std::fs::create_dir_all(img)?;
    let times = TIMES;
    let columns = times.len() as u32;
    let views = [("default", ViewAxis::Orbit), ("face-on", ViewAxis::FaceOn)];
    let half = size / 2;
    let mut montage = vec![0u8; (columns * half * 2 * half * 4) as usize];
    for (col, t) in times.iter().enumerate() {
        let file = states.join(format!("state_t{t}.bin"));
        if !file.exists() {
            println!("skipped t = {t}: {} not written yet", file.display());
            continue;
        }
        let state = State::read(&file).map_err(anyhow::Error::msg)?;
        for (row, (name, axis)) in views.iter().enumerate() {
            let settings = DomeSettings {
                view_axis: *axis,
                ..DomeSettings::default()
            };
            let px = render_state(&gpu, &state, settings, size)?;
            let path = img.join(format!("flagship_{name}_t{t}.png"));
            support::save_rgba8(&path, [size, size], &px);
            println!("wrote {}", path.display());
            // 2×2 box-filtered into the montage (linear average of sRGB codes is fine
            // for a thumbnail).
            for j in 0..half {
                for i in 0..half {
                    let o = ((row as u32 * half + j) * columns * half + col as u32 * half + i)
                        as usize
                        * 4;
                    for c in 0..4 {
                        let at = |di: u32, dj: u32| {
                            u32::from(px[(((2 * j + dj) * size + 2 * i + di) * 4) as usize + c])
                        };
                        montage[o + c] =
                            ((at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1) + 2) / 4) as u8;
                    }
                }
            }
        }
    }
    let path = img.join("flagship_montage.png");
    support::save_rgba8(&path, [columns * half, 2 * half], &montage);
    println!("wrote {}", path.display());
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.get(1).map_or("target/flagship", String::as_str));
    match args.first().map(String::as_str) {
        Some("simulate") => {
            let mut overrides = Vec::new();
            let mut rest = args.iter().skip(2);
            while let Some(a) = rest.next() {
                match (a.as_str(), rest.next()) {
                    ("--set", Some(kv)) => overrides.push(kv.clone()),
                    _ => anyhow::bail!("simulate: expected --set KEY=VALUE, got {a:?}"),
                }
            }
            simulate(&out, &overrides)
        }
        Some("render") => {
            let size = args.get(2).map_or(Ok(1024), |s| s.parse())?;
            let img = PathBuf::from(args.get(3).map_or("docs/img", String::as_str));
            render(&out, size, &img)
        }
        _ => anyhow::bail!(
            "usage: flagship simulate [OUT_DIR] [--set KEY=VALUE ...] | render [OUT_DIR] [SIZE] [IMG_DIR]"
        ),
    }
}
