//! `vplanet show --snapshots`: the playback thread (`vplanet-playback`) in the simulation
//! thread's place. It publishes states whose positions are exactly
//! `snapshot::Playback::frame_at` at the state's time (the GADGET-4 fixture, two
//! snapshots of two files each), lands on every snapshot time, colours by type, obeys
//! pause / step / restart / speed through the simulation's command channel, and reports
//! a damaged snapshot instead of stopping. Needs the `snapshots` feature (the default).
#![cfg(feature = "snapshots")]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use vplanet::app::exchange::SimState;
use vplanet::app::playback::{DisplayPlayback, lerp_periodic};
use vplanet::app::sim_thread::SimHandle;
use vplanet::app::snapshot_thread::{PUBLISH_EVERY_S, PlaybackThreadOptions, spawn_playback};
use vplanet::protocol::{PlaybackInfo, SimCommand, SimEvent};
use vplanet::sim::Preset;
use vplanet::snapshot::{Playback, PlaybackFrame, PlaybackOptions, type_color_coordinate};

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gadget4")
}

fn options(inputs: Vec<PathBuf>, speed: f64, free_run: bool) -> PlaybackThreadOptions {
    PlaybackThreadOptions {
        inputs,
        budget: 2_000_000,
        fallback_units: None,
        speed,
        free_run,
    }
}

/// The reference: `Playback::frame_at` on a sequence opened independently.
fn reference(inputs: &[PathBuf], t: f64) -> PlaybackFrame {
    let mut pb = Playback::open(inputs, &PlaybackOptions::default(), None).expect("open");
    let mut f = PlaybackFrame::default();
    pb.frame_at(t, &mut f).expect("frame_at");
    f
}

/// The next fresh state (a copy), waiting at most `within`.
fn next_state(h: &mut SimHandle, within: Duration) -> Option<SimState> {
    let until = Instant::now() + within;
    while Instant::now() < until {
        if h.reader.fetch() {
            return h.reader.current().expect("slot").map(|s| s.clone());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    None
}

/// The first event `pick` accepts, waiting at most `within` (other events are dropped).
fn wait_event<T>(
    h: &SimHandle,
    within: Duration,
    mut pick: impl FnMut(&SimEvent) -> Option<T>,
) -> Option<T> {
    let until = Instant::now() + within;
    while Instant::now() < until {
        if let Ok(e) = h.events.recv_timeout(Duration::from_millis(10))
            && let Some(v) = pick(&e)
        {
            return Some(v);
        }
    }
    None
}

fn playback_info(h: &SimHandle, generation: u64) -> PlaybackInfo {
    wait_event(h, Duration::from_secs(30), |e| match e {
        SimEvent::Playback {
            generation: g,
            info,
        } if *g == generation => Some((**info).clone()),
        _ => None,
    })
    .unwrap_or_else(|| panic!("a Playback event for run {generation} within 30 s"))
}

fn assert_matches_frame_at(s: &SimState, inputs: &[PathBuf]) {
    let r = reference(inputs, s.time);
    assert_eq!(s.len(), r.x.len(), "particle count at t = {}", s.time);
    assert_eq!(s.x, r.x, "x at t = {}", s.time);
    assert_eq!(s.y, r.y, "y at t = {}", s.time);
    assert_eq!(s.z, r.z, "z at t = {}", s.time);
    // The type is published by name (no colour coordinate in the speed channel).
    assert_eq!(s.particle_type, r.ptype, "particle types at t = {}", s.time);
    let colour: Vec<f32> = r.ptype.iter().map(|&t| type_color_coordinate(t)).collect();
    let published: Vec<f32> = s
        .particle_type
        .iter()
        .map(|&t| type_color_coordinate(t))
        .collect();
    assert_eq!(
        published, colour,
        "per-type colour coordinate at t = {}",
        s.time
    );
    assert!(s.speed.is_empty(), "nothing smuggled through speed");
    assert!(
        s.density.is_empty(),
        "no densities: sprites keep their size"
    );
    assert_eq!(s.box_size, [10.0; 3]);
}

#[test]
fn playback_thread_publishes_exactly_what_frame_at_gives() {
    let inputs = vec![fixture_dir()];
    let mut h = spawn_playback(options(inputs.clone(), 0.5, true)).expect("spawn");

    let info = playback_info(&h, 1);
    #[cfg(target_os = "linux")]
    {
        // The thread carries its name (the kernel keeps 15 characters). Looked for
        // after its first reply: std names a thread from inside it, so right after the
        // spawn it may not be named yet (a race seen in CI under load).
        let names: Vec<String> = std::fs::read_dir("/proc/self/task")
            .expect("tasks")
            .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
            .map(|s| s.trim().to_string())
            .collect();
        assert!(
            names.iter().any(|n| n == "vplanet-playbac"),
            "a thread named vplanet-playback: {names:?}"
        );
    }

    assert_eq!(info.times, [0.5, 1.0]);
    assert_eq!(info.files.len(), 2, "{:?}", info.files);
    assert_eq!(
        info.counts,
        [120, 100, 40, 0],
        "gas, dark matter, stars, other"
    );
    assert!(info.periodic && !info.subsampled && info.skipped.is_empty());

    let mut times = Vec::new();
    while let Some(s) = next_state(&mut h, Duration::from_secs(30)) {
        assert_eq!(s.generation, 1);
        assert_matches_frame_at(&s, &inputs);
        assert_eq!(s.stats.time_step, 0.5 * PUBLISH_EVERY_S);
        times.push(s.time);
        if s.time >= 1.0 {
            break;
        }
    }
    assert!(
        times.windows(2).all(|w| w[1] > w[0]),
        "times increase: {times:?}"
    );
    // (Free-running, the reader sees only some states; the start is checked, paced, in
    // the pause test below.)
    assert!(times[0] >= 0.5, "{times:?}");
    assert_eq!(
        times.last(),
        Some(&1.0),
        "lands exactly on the last snapshot"
    );
    // At the end nothing more is published.
    assert!(next_state(&mut h, Duration::from_millis(300)).is_none());
}

#[test]
fn pause_stops_time_step_goes_to_the_next_snapshot_and_restart_returns_to_the_start() {
    let inputs = vec![fixture_dir()];
    let mut h = spawn_playback(options(inputs.clone(), 0.5, false)).expect("spawn");
    let first = next_state(&mut h, Duration::from_secs(30)).expect("first state");
    assert_eq!((first.generation, first.time), (1, 0.5));
    assert_matches_frame_at(&first, &inputs);
    // Paced by the displayed time: with the display at 0.5 the thread stays a lead
    // ahead (0.5 × (0.1 s + 2 publish times)).
    h.display.set(1, 0.5);
    let mut newest = first.time;
    while let Some(s) = next_state(&mut h, Duration::from_millis(400)) {
        newest = s.time;
    }
    assert!(
        newest > 0.5 && newest < 0.5 + 0.5 * 0.5,
        "stays a lead ahead of the display: {newest}"
    );

    // Pause: no new state however far the display asks.
    h.control.send(SimCommand::Pause(true));
    assert_eq!(
        wait_event(&h, Duration::from_secs(10), |e| match e {
            SimEvent::Paused(p) => Some(*p),
            _ => None,
        }),
        Some(true)
    );
    while let Some(s) = next_state(&mut h, Duration::from_millis(50)) {
        newest = s.time;
    }
    h.display.set(1, 0.9);
    assert!(
        next_state(&mut h, Duration::from_millis(500)).is_none(),
        "paused: time stands still at {newest}"
    );

    // Step: to the next snapshot, exactly.
    h.control.send(SimCommand::Step);
    let s = next_state(&mut h, Duration::from_secs(10)).expect("a stepped state");
    assert_eq!(s.time, 1.0, "one step goes to the next snapshot time");
    assert_matches_frame_at(&s, &inputs);
    assert!(next_state(&mut h, Duration::from_millis(300)).is_none());

    // Restart: back to the first snapshot, as a new run (generation 2), still paused.
    let preset = Preset::load("paper-delta-0.5", &[]).expect("preset");
    h.control.send(SimCommand::Restart(Box::new(preset)));
    let s = next_state(&mut h, Duration::from_secs(10)).expect("the restarted run");
    assert_eq!(
        (s.generation, s.time),
        (2, 0.5),
        "restart = the first snapshot"
    );
    assert_matches_frame_at(&s, &inputs);
    assert_eq!(playback_info(&h, 2).times, [0.5, 1.0]);
    assert!(next_state(&mut h, Duration::from_millis(300)).is_none());

    // Resume: time moves again.
    h.control.send(SimCommand::Pause(false));
    h.display.set(2, 0.6);
    let s = next_state(&mut h, Duration::from_secs(10)).expect("resumed");
    assert!(
        s.generation == 2 && s.time > 0.5,
        "{} {}",
        s.generation,
        s.time
    );
}

/// In logical time: the render side exactly as the window drives it (fetch, receive,
/// advance the clock, tell the thread the shown time) at 60 frames per logical second.
/// Before a frame that needs a newer state, the test waits for the thread to publish
/// it (a liveness bound only), so the machine's load cannot change the outcome: the
/// shown time never runs faster than the requested speed, never passes the newest
/// state, never goes back, and keeps up to within the clock's smoothing (> 0.6 x). The
/// real-time rate is a benchmark (`cargo bench --bench app_pacing`).
#[test]
fn the_shown_time_advances_at_the_requested_speed() {
    let inputs = vec![fixture_dir()];
    let speed = 0.25;
    let frame_dt = 1.0 / 60.0;
    let frames = 60;
    let mut h = spawn_playback(options(inputs, speed, false)).expect("spawn");
    let mut render = DisplayPlayback::new(speed);
    let mut now = Instant::now();
    let first = next_state(&mut h, Duration::from_secs(30)).expect("a state arrived");
    render.receive(&first, 0, now);
    let generation = first.generation;
    let t_first = render.clock.display_time;
    h.display.set(generation, t_first);
    let mut last_shown = t_first;
    for frame in 0..frames {
        let need = last_shown + speed * frame_dt;
        let until = Instant::now() + Duration::from_secs(30);
        loop {
            if h.reader.fetch()
                && let Some(s) = h.reader.current().expect("slot")
            {
                render.receive(&s, 0, now);
            }
            if render.newest_time().expect("a state") >= need {
                break;
            }
            assert!(Instant::now() < until, "frame {frame}: no state at {need}");
            std::thread::sleep(Duration::from_millis(1));
        }
        now += Duration::from_secs_f64(frame_dt);
        let t = render.advance(frame_dt);
        assert!(t >= last_shown, "frame {frame}: shown time went back");
        assert!(
            t <= render.newest_time().expect("a state"),
            "past the newest"
        );
        h.display.set(generation, t);
        last_shown = t;
    }
    let logical_s = frames as f64 * frame_dt;
    let rate = (last_shown - t_first) / logical_s;
    eprintln!(
        "shown time rate {:.4} x the requested speed (logical time)",
        rate / speed
    );
    assert!(
        rate > 0.6 * speed && rate <= speed * (1.0 + 1e-9),
        "shown time advanced {:.4} in {logical_s:.3} logical s: {rate:.4}/s, asked {speed}",
        last_shown - t_first
    );
}

#[test]
fn a_damaged_snapshot_is_reported_and_playback_goes_on() {
    let dir = std::env::temp_dir().join(format!("vplanet-showsnap-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    for f in std::fs::read_dir(fixture_dir()).expect("fixture") {
        let f = f.expect("entry").path();
        std::fs::copy(&f, dir.join(f.file_name().expect("name"))).expect("copy");
    }
    // Not HDF5 at all: a truncated download, say.
    std::fs::write(
        dir.join("snap_002.hdf5"),
        b"\x89HDF\r\n\x1a\nthis is not a snapshot",
    )
    .expect("write");
    let mut h = spawn_playback(options(vec![dir.clone()], 0.5, true)).expect("spawn");
    let warning = wait_event(&h, Duration::from_secs(30), |e| match e {
        SimEvent::Warning(m) => Some(m.clone()),
        _ => None,
    })
    .expect("a warning for the damaged snapshot");
    assert!(
        warning.contains("snap_002.hdf5"),
        "names the file: {warning}"
    );
    let info = playback_info(&h, 1);
    assert_eq!(info.times, [0.5, 1.0]);
    assert_eq!(info.skipped.len(), 1, "{:?}", info.skipped);
    let s = next_state(&mut h, Duration::from_secs(30)).expect("playback goes on");
    assert_eq!(s.len(), 260);
    drop(h);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_usable_snapshot_is_an_error_event_not_a_crash() {
    let dir = std::env::temp_dir().join(format!("vplanet-showsnap-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("snap_000.hdf5"), b"garbage").expect("write");
    let h = spawn_playback(options(vec![dir.clone()], 0.5, true)).expect("spawn");
    let message = wait_event(&h, Duration::from_secs(30), |e| match e {
        SimEvent::Error { message, .. } => Some(message.clone()),
        _ => None,
    })
    .expect("an error event");
    assert!(message.starts_with("--snapshots"), "{message}");
    assert!(
        h.is_running(),
        "the thread keeps running (the console says why)"
    );
    drop(h);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn interpolation_does_not_wrap_coordinates_outside_the_box() {
    // Periodic coordinates (both ends inside the box) take the nearest image...
    assert!((lerp_periodic(0.9, 0.1, 0.5, 1.0) - 0.0).abs() < 1e-6);
    // ...a non-periodic one (an end outside the display box) moves in a straight line.
    assert!((lerp_periodic(1.1, 1.3, 0.5, 1.0) - 1.2).abs() < 1e-6);
    assert!((lerp_periodic(-0.2, 0.2, 0.25, 1.0) + 0.1).abs() < 1e-6);
}
