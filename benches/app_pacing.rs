//! `cargo bench --bench app_pacing`: the wall-clock figures that used to be test
//! thresholds (issue 13, "No flaky timing in tests"); the tests now assert the same
//! properties in logical time (tests/cpu/app_exchange.rs, tests/cpu/app_snapshot_playback.rs).
//!
//! - render-side work per frame (fetch, keyframe, clock, interpolation of a 20k-particle
//!   state) against a simulation whose every step sleeps 250 ms: median and p99;
//! - the shown time's real-time rate against the requested speed, playing the GADGET-4
//!   fixture (`snapshots` feature).
//!
//! Environment: `BENCH_PACING_SECONDS` (default 4), the length of each measurement.

use std::time::{Duration, Instant};

use vplanet::app::playback::{DisplayFrame, DisplayPlayback};
use vplanet::app::sim_thread::{SimHandle, SimThreadOptions};
use vplanet::protocol::SimCommand;
use vplanet::sim::Preset;

fn seconds() -> f64 {
    std::env::var("BENCH_PACING_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|s: &f64| s.is_finite() && *s > 0.0)
        .unwrap_or(4.0)
}

/// One render-loop "frame" without the GPU every 16 ms for `secs`, against `sim`;
/// returns each frame's work and the states seen.
fn drive(sim: &mut SimHandle, playback: &mut DisplayPlayback, secs: f64) -> (Vec<Duration>, usize) {
    let mut out = DisplayFrame::default();
    let (mut work, mut states) = (Vec::new(), 0);
    let mut last = Instant::now();
    let until = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < until {
        let t0 = Instant::now();
        if sim.reader.fetch()
            && let Some(s) = sim.reader.current().expect("slot")
        {
            playback.receive(&s, 0, t0);
            states += 1;
        }
        let t = playback.advance(t0.duration_since(last).as_secs_f64());
        last = t0;
        if let Some(k) = playback.newest() {
            sim.display.set(k.generation, t);
        }
        playback.frame(&mut out);
        work.push(t0.elapsed());
        std::thread::sleep(Duration::from_millis(16));
    }
    (work, states)
}

fn render_side_work(secs: f64) {
    let preset = Preset::load(
        "paper-delta-0.5",
        &[
            "simulation.particles=20000".into(),
            "simulation.grid=16".into(),
            "simulation.seed=3".into(),
        ],
    )
    .expect("preset");
    let mut sim = SimHandle::spawn(
        preset,
        SimThreadOptions {
            threads: 1,
            debug_step_sleep: Duration::from_millis(250),
            free_run: true,
            ..Default::default()
        },
    )
    .expect("spawn");
    let mut playback = DisplayPlayback::new(1.0);
    let (mut work, states) = drive(&mut sim, &mut playback, secs);
    sim.control.send(SimCommand::Shutdown);
    work.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "render-side work per frame, 20k particles, 250 ms steps: median {:.3} ms, p99 {:.3} ms \
         ({} frames, {states} states in {secs} s)",
        ms(work[work.len() / 2]),
        ms(work[work.len() * 99 / 100]),
        work.len()
    );
}

#[cfg(feature = "snapshots")]
fn playback_rate(secs: f64) {
    use vplanet::app::snapshot_thread::{PlaybackThreadOptions, spawn_playback};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gadget4");
    let speed = 0.25;
    let mut h = spawn_playback(PlaybackThreadOptions {
        inputs: vec![dir],
        budget: 2_000_000,
        fallback_units: None,
        speed,
        free_run: false,
    })
    .expect("spawn");
    let mut render = DisplayPlayback::new(speed);
    let mut start = None;
    let mut last = Instant::now();
    let until = Instant::now() + Duration::from_secs_f64(secs.min(3.0));
    while Instant::now() < until {
        let now = Instant::now();
        if h.reader.fetch()
            && let Some(s) = h.reader.current().expect("slot")
        {
            render.receive(&s, 0, now);
        }
        let t = render.advance(now.duration_since(last).as_secs_f64());
        last = now;
        if let Some(k) = render.newest() {
            h.display.set(k.generation, t);
            start.get_or_insert((now, t));
        }
        std::thread::sleep(Duration::from_millis(16));
    }
    let Some((t0, shown0)) = start else {
        println!("snapshot playback: no state arrived");
        return;
    };
    let rate = (render.clock.display_time - shown0) / t0.elapsed().as_secs_f64();
    println!(
        "snapshot playback: shown time advances at {:.3} x the requested speed {speed}",
        rate / speed
    );
}

#[cfg(not(feature = "snapshots"))]
fn playback_rate(_secs: f64) {
    println!("snapshot playback: needs the `snapshots` feature");
}

fn main() {
    let secs = seconds();
    println!("(wall-clock figures: they depend on the machine's load)");
    render_side_work(secs);
    playback_rate(secs);
}
