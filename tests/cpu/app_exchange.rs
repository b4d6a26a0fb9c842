//! The state exchange between the simulation thread and the render loop: the triple
//! buffer never blocks, restarts take effect, interpolation is exact for straight-line
//! motion, and the render side's frames go on while the simulation is held inside a
//! step (logical time; the wall-clock figures are `benches/app_pacing.rs`).

use std::time::{Duration, Instant};

use vplanet::app::exchange::{SimState, state_exchange};
use vplanet::app::playback::{
    DisplayFrame, DisplayPlayback, Keyframe, PlaybackClock, interpolate, lerp_periodic,
    subsample_index,
};
use vplanet::app::sim_thread::{SimHandle, SimTestHooks, SimThreadOptions};
use vplanet::protocol::{SimCommand, SimEvent};
use vplanet::sim::Preset;

fn small_preset(particles: usize, seed: i64) -> Preset {
    Preset::load(
        "paper-delta-0.5",
        &[
            format!("simulation.particles={particles}"),
            "simulation.grid=16".into(),
            format!("simulation.seed={seed}"),
        ],
    )
    .expect("small preset")
}

fn state(generation: u64, time: f64, x: Vec<f32>) -> SimState {
    let n = x.len();
    SimState {
        generation,
        time,
        box_size: [1.0; 3],
        y: vec![0.5; n],
        z: vec![0.5; n],
        density: vec![1.0; n],
        speed: vec![0.0; n],
        x,
        ..Default::default()
    }
}

#[test]
fn reader_never_waits_for_a_writer_in_the_middle_of_publishing() {
    let (mut publisher, mut reader) = state_exchange();
    publisher
        .publish_with(|s| *s = state(1, 0.0, vec![0.1]))
        .expect("publish");
    assert!(reader.fetch(), "the first state must be fetched");
    // The writer stops inside its publish (slot taken, not yet released) until the test
    // lets it go: logical time, no sleeps. Every read made meanwhile must return.
    let (inside_tx, inside_rx) = std::sync::mpsc::channel::<()>();
    let (release_tx, release_rx) = std::sync::mpsc::channel::<()>();
    let writer = std::thread::Builder::new()
        .name("blocked-writer".into())
        .spawn(move || {
            publisher
                .publish_with(|s| {
                    inside_tx.send(()).expect("signal");
                    release_rx.recv().expect("release");
                    *s = state(1, 1.0, vec![0.2]);
                })
                .expect("publish");
            publisher
        })
        .expect("spawn");
    inside_rx.recv().expect("the writer entered its publish");
    // 1000 reads on another thread while the writer is provably mid-publish. A read that
    // waited for the writer could never finish (the writer waits for us): the bound
    // below only turns that deadlock into a failure, it times nothing.
    let (done_tx, done_rx) = std::sync::mpsc::channel();
    let reads = std::thread::Builder::new()
        .name("reader".into())
        .spawn(move || {
            for _ in 0..1000 {
                let fresh = reader.fetch();
                let x = reader.current().expect("slot").expect("state").x[0];
                assert!(!fresh, "nothing new was published yet");
                assert_eq!(x, 0.1, "the reader keeps the state it has");
            }
            done_tx.send(()).expect("done");
            reader
        })
        .expect("spawn");
    assert!(
        done_rx.recv_timeout(Duration::from_secs(120)).is_ok(),
        "reads blocked while the writer was inside its publish"
    );
    let mut reader = reads.join().expect("reader");
    release_tx.send(()).expect("release the writer");
    let _publisher = writer.join().expect("writer");
    assert!(reader.fetch(), "the held publish must arrive");
    let guard = reader.current().expect("slot").expect("state");
    assert_eq!((guard.time, guard.x[0]), (1.0, 0.2));
}

#[test]
fn reader_gets_the_newest_state_and_only_once() {
    let (mut publisher, mut reader) = state_exchange();
    assert!(!reader.fetch());
    assert!(reader.current().expect("slot").is_none());
    for k in 0..5 {
        publisher
            .publish_with(|s| *s = state(1, k as f64, vec![k as f32 * 0.1]))
            .expect("publish");
    }
    assert!(reader.fetch());
    assert_eq!(reader.current().expect("slot").expect("state").time, 4.0);
    assert!(!reader.fetch(), "no new state since the last fetch");
    assert_eq!(reader.current().expect("slot").expect("state").time, 4.0);
}

#[test]
fn interpolation_is_exact_for_straight_line_motion_across_the_periodic_box() {
    let box_side = 3.2f32;
    let n = 1000;
    let (t_a, t_b) = (2.0f64, 2.25f64);
    // Particles on straight lines x(t) = x0 + v t (wrapped), some crossing the boundary.
    let x0: Vec<f32> = (0..n).map(|i| (i as f32 * 0.731) % box_side).collect();
    let v: Vec<f32> = (0..n).map(|i| ((i % 21) as f32 - 10.0) * 0.37).collect();
    let at = |t: f64| -> Vec<f32> {
        x0.iter()
            .zip(&v)
            .map(|(&x, &v)| (x + v * t as f32).rem_euclid(box_side))
            .collect()
    };
    let key = |t: f64| Keyframe {
        generation: 3,
        time: t,
        box_size: [box_side; 3],
        x: at(t),
        y: vec![1.0; n],
        z: vec![1.0; n],
        density: vec![1.0; n],
        speed: vec![1.0; n],
        // No drift: the linear interpolation between states (snapshot playback).
        drift: Default::default(),
        particle_type: Vec::new(),
        ..Keyframe::default()
    };
    let (a, b) = (key(t_a), key(t_b));
    let crossing = (0..n)
        .filter(|&i| (a.x[i] - b.x[i]).abs() > box_side / 2.0)
        .count();
    assert!(
        crossing > 10,
        "the test must include boundary crossings ({crossing})"
    );
    let mut out = DisplayFrame::default();
    for s in [0.0, 0.1, 0.37, 0.5, 0.99, 1.0] {
        let t = t_a + s * (t_b - t_a);
        interpolate(&a, &b, t, &mut out);
        let expected = at(t);
        assert_eq!(out.x.len(), n);
        for (i, (&got, &want)) in out.x.iter().zip(&expected).enumerate() {
            // Distance on the periodic circle, so 3.1999 and 0.0001 count as close.
            let d = (got - want).abs();
            let d = d.min(box_side - d);
            assert!(
                d < 2e-5 * box_side,
                "particle {i} at s = {s}: {got} vs {want} (tolerance 2e-5 box)"
            );
            assert!((0.0..box_side).contains(&got));
        }
    }
    // Outside the span: the nearer keyframe.
    interpolate(&a, &b, t_b + 1.0, &mut out);
    assert_eq!(out.x, b.x);
    interpolate(&a, &b, t_a - 1.0, &mut out);
    assert_eq!(out.x, a.x);
    // Half way from 3.1 to 0.1 through the boundary is 3.2 ≡ 0, not 1.6.
    let mid = lerp_periodic(3.1, 0.1, 0.5, 3.2);
    assert!(mid.min(3.2 - mid) < 1e-5, "{mid}");
}

#[test]
fn subsample_is_deterministic_evenly_strided_and_complete_without_budget() {
    let n = 1_000_000;
    let budget = 200_000;
    let idx: Vec<usize> = (0..budget).map(|k| subsample_index(k, n, budget)).collect();
    assert_eq!(idx[0], 0);
    assert!(
        idx.windows(2).all(|w| w[1] == w[0] + 5),
        "stride 5 expected"
    );
    assert_eq!(subsample_index(7, 10, 0), 7);
    assert_eq!(subsample_index(7, 10, 50), 7);
}

#[test]
fn display_clock_never_passes_the_newest_state_and_follows_a_slow_simulation() {
    let mut clock = PlaybackClock::new(1.0);
    let t0 = Instant::now();
    clock.on_state(t0, 0.0, 1);
    // The simulation delivers 0.1 sim time per real second (10x slower than asked).
    clock.on_state(t0 + Duration::from_secs(1), 0.1, 1);
    assert!((clock.sim_rate().unwrap_or(0.0) - 0.1).abs() < 1e-9);
    let t = clock.advance(0.5, 0.0, 0.1);
    // 0.97 × measured rate × 0.5 s.
    assert!((t - 0.0485).abs() < 1e-9, "display time {t}");
    let t = clock.advance(10.0, 0.0, 0.1);
    assert_eq!(t, 0.1, "never past the newest state");
    clock.paused = true;
    assert_eq!(
        clock.advance(0.1, 0.0, 0.3),
        0.3,
        "paused shows the newest state"
    );
}

#[test]
fn playback_interpolates_between_the_keyframes_that_bracket_the_display_time() {
    let mut p = DisplayPlayback::new(1.0);
    let now = Instant::now();
    for (k, t) in [0.0, 0.1, 0.2].into_iter().enumerate() {
        let mut s = state(1, t, vec![0.25 + t as f32]);
        s.step = k as u64;
        // Arrivals 50 ms apart: the simulation runs faster than the display asks.
        p.receive(&s, 0, now + Duration::from_millis(50 * k as u64));
    }
    assert_eq!(p.keyframe_count(), 3);
    // Advancing 0.15 s at speed 1 shows t = 0.15.
    let t = p.advance(0.15);
    assert!((t - 0.15).abs() < 1e-9, "{t}");
    let mut out = DisplayFrame::default();
    assert!(p.frame(&mut out));
    assert!((out.x[0] - 0.40).abs() < 1e-6, "{}", out.x[0]);
    // A new run replaces the keyframes and restarts the clock at its first state.
    p.receive(&state(2, 0.0, vec![0.9]), 0, now + Duration::from_secs(1));
    assert_eq!(p.keyframe_count(), 1);
    assert_eq!(p.advance(0.5), 0.0);
    assert!(p.frame(&mut out));
    assert_eq!(out.x[0], 0.9);
}

fn wait_for<T>(
    handle: &SimHandle,
    timeout: Duration,
    mut pick: impl FnMut(&SimEvent) -> Option<T>,
) -> Option<T> {
    let until = Instant::now() + timeout;
    while Instant::now() < until {
        if let Ok(e) = handle.events.recv_timeout(Duration::from_millis(20))
            && let Some(v) = pick(&e)
        {
            return Some(v);
        }
    }
    None
}

#[test]
fn restart_command_takes_effect_with_the_new_parameters() {
    let mut sim = SimHandle::spawn(
        small_preset(1500, 1),
        SimThreadOptions {
            threads: 1,
            // Paced by the displayed time, which stays 0 here: the run stays near t = 0.
            speed: 1.0,
            ..Default::default()
        },
    )
    .expect("spawn");
    let first = wait_for(&sim, Duration::from_secs(30), |e| match e {
        SimEvent::Started {
            generation,
            particles,
            ..
        } => Some((*generation, *particles)),
        _ => None,
    });
    assert_eq!(first, Some((1, 1500)));
    let mut preset = small_preset(2500, 7);
    preset.initial.dispersion = 0.2;
    sim.control.send(SimCommand::Restart(Box::new(preset)));
    let generating = wait_for(&sim, Duration::from_secs(30), |e| match e {
        SimEvent::Generating {
            generation, preset, ..
        } => Some((
            *generation,
            preset.initial.dispersion,
            preset.simulation.seed,
        )),
        _ => None,
    });
    assert_eq!(generating, Some((2, 0.2, 7)));
    // The published state switches to the new run: generation 2, 2500 particles,
    // starting again from (near) t = 0.
    let until = Instant::now() + Duration::from_secs(30);
    let mut seen = None;
    while Instant::now() < until && seen.is_none() {
        if sim.reader.fetch()
            && let Some(s) = sim.reader.current().expect("slot")
            && s.generation == 2
        {
            seen = Some((s.len(), s.time));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let (n, t) = seen.expect("a state of the restarted run within 30 s");
    assert_eq!(n, 2500);
    assert!(
        t < 0.5,
        "the restarted run starts from its initial conditions (t = {t})"
    );
    let started = wait_for(&sim, Duration::from_secs(30), |e| match e {
        SimEvent::Started {
            generation: 2,
            particles,
            ..
        } => Some(*particles),
        _ => None,
    });
    assert_eq!(started, Some(2500));
}

/// Waits (a liveness bound only, not a threshold) for the state of step `step` and
/// hands it to `playback` as arrived at the logical time `now`.
fn wait_for_step(sim: &mut SimHandle, playback: &mut DisplayPlayback, now: Instant, step: u64) {
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        assert!(Instant::now() < until, "no state for step {step}");
        if sim.reader.fetch()
            && let Some(s) = sim.reader.current().expect("slot")
        {
            assert!(s.step <= step, "step {} before its gate opened", s.step);
            if s.step == step {
                playback.receive(&s, 0, now);
                return;
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The render side never waits for the simulation, in logical time: the simulation
/// thread is held before each step (a step that lasts as long as the test wants, a
/// gate instead of a sleep), and the render loop's frames (fetch, keyframe, clock,
/// interpolation, exactly as the window runs them) all complete while it is held. The
/// states arrive in step order, each only after its step was let through, and the
/// display never shows a time past the newest state. The wall-clock cost of a frame is
/// a benchmark (`cargo bench --bench app_pacing`), not a test threshold.
#[test]
fn render_side_work_per_frame_does_not_depend_on_a_slow_simulation() {
    const FRAMES_PER_STEP: usize = 200;
    let (gate, step_gate) = crossbeam_channel::bounded::<()>(1);
    let mut sim = SimHandle::spawn_with_hooks(
        small_preset(20_000, 3),
        SimThreadOptions {
            threads: 1,
            free_run: true,
            ..Default::default()
        },
        SimTestHooks {
            step_gate: Some(step_gate),
            ..Default::default()
        },
    )
    .expect("spawn");
    let mut playback = DisplayPlayback::new(1.0);
    let mut out = DisplayFrame::default();
    let frame_dt = 1.0 / 60.0;
    let t0 = Instant::now();
    let mut logical_now = t0;
    wait_for_step(&mut sim, &mut playback, logical_now, 0);
    for step in 1..=3u64 {
        // The simulation is held before step `step`: the render loop runs on.
        for _ in 0..FRAMES_PER_STEP {
            logical_now += Duration::from_secs_f64(frame_dt);
            let fetched = sim.reader.fetch();
            if fetched && let Some(s) = sim.reader.current().expect("slot") {
                assert!(s.step < step, "a state of step {} while held", s.step);
            }
            let t = playback.advance(frame_dt);
            assert!(
                t <= playback.newest_time().expect("a state"),
                "past the newest"
            );
            if let Some(k) = playback.newest() {
                sim.display.set(k.generation, t);
            }
            assert!(playback.frame(&mut out), "every frame has positions");
            assert_eq!(out.x.len(), 20_000);
        }
        gate.send(()).expect("the simulation thread takes the step");
        wait_for_step(&mut sim, &mut playback, logical_now, step);
    }
    drop(gate);
    sim.control.send(SimCommand::Shutdown);
}

/// The live show's explorer (`SimCommand::Explore`, what a show's `explore` key and
/// the console's Compare δ send): the event names the runs; the published state holds
/// one labelled cloud per run, each run's particles in id order at the common time,
/// bit for bit its preset's single run predicted at that time; a restart goes back to
/// one run with no clouds.
#[test]
fn the_explorer_publishes_each_run_as_its_single_run() {
    use vplanet::sim::ensemble::RunSpec;
    use vplanet::sim::{Particles, Simulation};
    let mut sim = SimHandle::spawn(
        small_preset(1500, 1),
        SimThreadOptions {
            threads: 1,
            free_run: true,
            ..Default::default()
        },
    )
    .expect("spawn");
    let runs = vec![
        RunSpec::with_dispersion(&small_preset(1200, 3), 0.1).unwrap(),
        RunSpec::with_dispersion(&small_preset(1500, 4), 0.8).unwrap(),
    ];
    sim.control
        .send(SimCommand::Explore(Box::new(runs.clone())));
    let named = wait_for(&sim, Duration::from_secs(30), |e| match e {
        SimEvent::Generating {
            generation, runs, ..
        } if !runs.is_empty() => Some((*generation, runs.clone())),
        _ => None,
    });
    // (The spawn's own first restart and this one may be carried out in one round:
    // the last wins, so the explorer is run 1 or 2.)
    let (generation, labels) = named.expect("the explorer's Generating event");
    assert_eq!(labels, ["δ = 0.1", "δ = 0.8"]);
    // A state some rounds in (liveness bound only).
    let until = Instant::now() + Duration::from_secs(60);
    let mut seen: Option<SimState> = None;
    while Instant::now() < until && seen.is_none() {
        if sim.reader.fetch()
            && let Some(s) = sim.reader.current().expect("slot")
            && s.generation == generation
            && s.time > 0.05
        {
            seen = Some(s.clone());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let s = seen.expect("an explorer state past t = 0.05 within 60 s");
    let labels: Vec<&str> = s.clouds.iter().map(|c| c.label.as_str()).collect();
    assert_eq!(labels, ["δ = 0.1", "δ = 0.8"]);
    assert_eq!(s.clouds[0].range, 0..1200);
    assert_eq!(s.clouds[1].range, 1200..2700);
    assert_eq!(s.len(), 2700);
    for (run, cloud) in runs.iter().zip(&s.clouds) {
        let mut single = Simulation::new(&run.preset).unwrap();
        single.advance_past(s.time).unwrap();
        let mut p = Particles::default();
        single.predicted_particles(s.time, &mut p).unwrap();
        let n = p.len();
        let mut by_id = [vec![0f32; n], vec![0f32; n], vec![0f32; n]];
        for i in 0..n {
            let id = p.id[i] as usize;
            by_id[0][id] = p.x[i];
            by_id[1][id] = p.y[i];
            by_id[2][id] = p.z[i];
        }
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (axis, (mine, want)) in [&s.x, &s.y, &s.z].into_iter().zip(&by_id).enumerate() {
            assert_eq!(
                bits(&mine[cloud.range.clone()]),
                bits(want),
                "{} axis {axis} at t = {}",
                cloud.label,
                s.time
            );
        }
    }
    // Restart: one run again, no clouds.
    sim.control
        .send(SimCommand::Restart(Box::new(small_preset(1000, 5))));
    let until = Instant::now() + Duration::from_secs(30);
    let mut back = None;
    while Instant::now() < until && back.is_none() {
        if sim.reader.fetch()
            && let Some(s) = sim.reader.current().expect("slot")
            && s.generation == generation + 1
        {
            back = Some((s.len(), s.clouds.len()));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(back, Some((1000, 0)));
}

/// The render side's subsample keeps each cloud's particles together: every particle
/// a keyframe's cloud range holds came from that cloud, and the ranges tile the
/// subsample.
#[test]
fn a_subsample_keeps_each_cloud_its_own_particles() {
    use vplanet::render::explorer::CloudSlice;
    let n = 2700;
    let mut s = state(1, 0.5, (0..n).map(|i| i as f32 / n as f32).collect());
    s.clouds = vec![
        CloudSlice {
            label: "a".into(),
            range: 0..1200,
        },
        CloudSlice {
            label: "b".into(),
            range: 1200..1201,
        },
        CloudSlice {
            label: "c".into(),
            range: 1201..2700,
        },
    ];
    for budget in [0, 7, 500, 1000, 2699, 5000] {
        let mut k = Keyframe::default();
        k.copy_from(&s, budget);
        let mut next = 0;
        for (mine, theirs) in k.clouds.iter().zip(&s.clouds) {
            assert_eq!(mine.range.start, next, "budget {budget}: tiles");
            for j in mine.range.clone() {
                let from = subsample_index(j, n, budget);
                assert!(
                    theirs.range.contains(&from),
                    "budget {budget}: {j} <- {from}"
                );
            }
            next = mine.range.end;
        }
        assert_eq!(next, k.len(), "budget {budget}");
    }
}
