//! Issue 13: the output cadence never changes the trajectory. The run takes only its own
//! Courant steps; snapshots, diagnostics rows, export frames and the live show's states
//! are produced from the step that first reaches or passes their time (positions
//! predicted along the leapfrog drift), so the same preset and seed give bit-identical
//! states whatever is written out, and a restart continues bit-identically.
//!
//! Small N (3000 particles, 16^3 grid) so the whole file runs in seconds in release.
#![cfg(feature = "snapshots")]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use vplanet::app::SimThreadOptions;
use vplanet::app::playback::{DisplayFrame, Keyframe, interpolate};
use vplanet::app::sim_thread::SimHandle;
use vplanet::export::{ExportOptions, FrameData, FrameRequest, FrameSource, SimSource, run_export};
use vplanet::protocol::SimCommand;
use vplanet::render::ColorQuantity;
use vplanet::sim::{Checkpoint, Particles, Preset, Simulation};
use vplanet::snapshot::{
    ReadOptions, WriteOptions, read_header, read_restart, read_snapshot, write_snapshot_at,
};

const PRESET: &str = "paper-delta-0.5";
const SETS: [&str; 3] = [
    "simulation.grid=16",
    "simulation.particles=3000",
    "simulation.kernel=cic",
];

fn preset() -> Preset {
    let sets: Vec<String> = SETS.iter().map(|s| s.to_string()).collect();
    Preset::load(PRESET, &sets).unwrap_or_else(|e| panic!("{e}"))
}

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("cadence", name)
}

/// One rayon thread, as `vplanet run --threads 1` (the deposit's sums then have the
/// same order in both).
fn single_threaded<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(f)
}

fn vplanet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(args)
        .output()
        .unwrap()
}

/// `vplanet run` of the test preset until 0.6 with `extra` flags.
fn run_cli(extra: &[&str]) {
    let mut args = vec![
        "run",
        "--preset",
        PRESET,
        "--threads",
        "1",
        "--until",
        "0.6",
    ];
    for s in SETS {
        args.extend_from_slice(&["--set", s]);
    }
    args.extend_from_slice(extra);
    let o = vplanet(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn coordinates(path: &Path) -> Vec<f64> {
    read_snapshot(path, &ReadOptions::default()).unwrap().parts[0]
        .coordinates
        .clone()
}

/// The positions and velocities, time and step, compared bit for bit (f32 equality
/// would let -0.0 == 0.0 through).
fn assert_same_state(a: &Checkpoint, b: &Checkpoint, what: &str) {
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
    let (p, q) = (&a.particles, &b.particles);
    for (name, x, y) in [
        ("x", &p.x, &q.x),
        ("y", &p.y, &q.y),
        ("z", &p.z, &q.z),
        ("vx", &p.vx, &q.vx),
        ("vy", &p.vy, &q.vy),
        ("vz", &p.vz, &q.vz),
    ] {
        assert!(bits(x) == bits(y), "{what}: {name} differs");
    }
    assert_eq!(p.id, q.id, "{what}: order");
    assert_eq!(a.time.to_bits(), b.time.to_bits(), "{what}: time");
    assert_eq!(a.step, b.step, "{what}: step");
    assert_eq!(a, b, "{what}: integrator state");
}

/// Same preset and seed: the run with no output at all, with snapshots every 0.1 (and a
/// diagnostics CSV), every 0.3, and every 0.6 end in the bit-identical state; the
/// snapshots at the common time 0.3 are identical, and their `Coordinates` are the
/// positions at `Time` = 0.3, not at a landed step.
#[test]
fn snapshots_and_diagnostics_do_not_change_the_run() {
    let dir = scratch("cli");
    let (a, b, c) = (
        dir.join("every-0.1"),
        dir.join("every-0.3"),
        dir.join("every-0.6"),
    );
    let csv = dir.join("diag.csv");
    run_cli(&[
        "--snapshot-every",
        "0.1",
        "--snapshots",
        a.to_str().unwrap(),
        "--diagnostics",
        csv.to_str().unwrap(),
    ]);
    run_cli(&[
        "--snapshot-every",
        "0.3",
        "--snapshots",
        b.to_str().unwrap(),
    ]);
    run_cli(&[
        "--snapshot-every",
        "0.6",
        "--snapshots",
        c.to_str().unwrap(),
    ]);

    // The reference: the library with no outputs at all. Snapshot k is at k x every:
    // 3 x 0.1 = 0.30000000000000004, 1 x 0.3 = 0.3 (the files say which, in Time).
    let (t_a, t_b): (f64, f64) = (3.0 * 0.1, 0.3);
    let (end, at_a, at_b) = single_threaded(|| {
        let mut sim = Simulation::new(&preset()).unwrap();
        sim.advance_past(t_a.max(t_b)).unwrap();
        let (at_a, at_b) = (sim.predict(t_a).unwrap(), sim.predict(t_b).unwrap());
        sim.advance_past(0.6).unwrap();
        (sim.checkpoint(), at_a, at_b)
    });
    assert!(end.time >= 0.6 && end.time - end.last_time_step < 0.6);
    // Prediction only: the outputs' times are not step times.
    assert!(at_b.step_time > 0.3, "0.3 happened to be a step time");

    // The final snapshot (t = 0.6) of each run holds the run's exact final state.
    for (name, file, t) in [
        (
            "every 0.1 + diagnostics",
            a.join("snap_006.hdf5"),
            6.0 * 0.1,
        ),
        ("every 0.3", b.join("snap_002.hdf5"), 2.0 * 0.3),
        ("every 0.6", c.join("snap_001.hdf5"), 0.6),
    ] {
        let r = read_restart(&file).unwrap();
        assert_eq!(r.header.time, t, "{name}");
        assert_same_state(&r.checkpoint, &end, name);
    }
    // t = 0.3: Coordinates are the positions at the file's Time (predicted from the
    // same step in both runs), and the restart groups are identical.
    let flat = |p: &Particles| -> Vec<f64> {
        (0..p.len())
            .flat_map(|i| [p.x[i], p.y[i], p.z[i]].map(f64::from))
            .collect()
    };
    let (a3, b3) = (a.join("snap_003.hdf5"), b.join("snap_001.hdf5"));
    for (file, t, at) in [(&a3, t_a, &at_a), (&b3, t_b, &at_b)] {
        assert_eq!(read_header(file).unwrap().time, t);
        assert!(
            coordinates(file) == flat(&at.particles),
            "{}: Coordinates are not the positions predicted at Time",
            file.display()
        );
    }
    assert_same_state(
        &read_restart(&a3).unwrap().checkpoint,
        &read_restart(&b3).unwrap().checkpoint,
        "t = 0.3 restart group",
    );
    // One diagnostics row per step (and the initial state): the step count of the run.
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() as u64;
    assert_eq!(rows, 1 + 1 + end.step, "header + t = 0 + one row per step");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The predicted positions lie on the leapfrog's own drift path: at the step's time
/// they are the state bit for bit; at the start of the step they are the previous
/// step's positions up to f32 rounding; outside the step prediction is refused.
#[test]
fn prediction_is_exact_on_the_drift_path() {
    let mut sim = Simulation::new(&preset()).unwrap();
    for _ in 0..4 {
        sim.step().unwrap();
    }
    let before = sim.particles().clone();
    let t_before = sim.time();
    sim.step().unwrap();
    let at_end = sim.predict(sim.time()).unwrap();
    assert!(at_end.particles == *sim.particles());
    let (from, to) = sim.output_window();
    assert_eq!(to, sim.time());
    let at_start = sim.predict(from.max(t_before)).unwrap();
    let box_side = sim.box_size()[0];
    let mut worst = 0.0f32;
    for (a, b) in [
        (&at_start.particles.x, &before.x),
        (&at_start.particles.y, &before.y),
        (&at_start.particles.z, &before.z),
    ] {
        for (&p, &q) in a.iter().zip(b) {
            // Periodic distance: a particle that wrapped during the step is back across
            // the boundary at the start.
            let d = (p - q).abs();
            worst = worst.max(d.min(box_side - d));
        }
    }
    // x_n + dt v - dt v in f32: two roundings of a position of size ~box_side
    // (ulp 2.4e-7 at 3.2) plus dt v's own rounding: a few ulps.
    assert!(worst < 4.0 * f32::EPSILON * box_side, "worst {worst:e}");
    // The same particles, the same velocities (the step's half-step velocities).
    assert_eq!(at_start.particles.id, sim.particles().id);
    assert_eq!(at_start.particles.vx, sim.particles().vx);
    for t in [from - 0.5 * sim.last_time_step(), to + 1e-6, f64::NAN] {
        let e = sim.predict(t).unwrap_err().to_string();
        assert!(e.contains("outside the last step"), "{e}");
    }
    // Diagnostics at a time inside the step: no change to the run.
    let state = sim.checkpoint();
    let mid = 0.5 * (from + to);
    let d = sim.diagnostics_at(mid).unwrap();
    assert_eq!(d.time, mid);
    assert_eq!(d.step, sim.step_count());
    assert!(d.total_energy.is_finite() && d.r50 > 0.0);
    assert_eq!(sim.checkpoint(), state, "diagnostics_at changed the run");
    // At the step's own time it is the step's diagnostics.
    assert_eq!(sim.diagnostics_at(to).unwrap(), sim.diagnostics());
}

/// A snapshot written at an output time inside a step: a restart from it continues
/// bit-identically (the restart group keeps the step's positions), and its
/// `Coordinates` are the predicted positions.
#[test]
fn restart_from_a_predicted_snapshot_is_bit_identical() {
    let dir = scratch("restart");
    let mut sim = Simulation::new(&preset()).unwrap();
    sim.advance_past(0.1).unwrap();
    assert!(sim.time() > 0.1);
    let path = dir.join("snap.hdf5");
    write_snapshot_at(&path, &sim, 0.1, &WriteOptions::default()).unwrap();
    let r = read_restart(&path).unwrap();
    assert_eq!(r.header.time, 0.1);
    assert_same_state(&r.checkpoint, &sim.checkpoint(), "restart group");
    let p = sim.predict(0.1).unwrap().particles;
    let back = coordinates(&path);
    assert!(
        back.chunks_exact(3)
            .zip(0..)
            .all(|(c, i)| c == [p.x[i], p.y[i], p.z[i]].map(f64::from)),
        "Coordinates are not the positions at Header/Time"
    );
    let mut restored = r.into_simulation().unwrap();
    for _ in 0..15 {
        sim.step().unwrap();
        restored.step().unwrap();
    }
    assert_same_state(&restored.checkpoint(), &sim.checkpoint(), "after 15 steps");
    // Outside the last step: refused, naming the file and the time.
    let e = write_snapshot_at(&dir.join("bad.hdf5"), &sim, 0.05, &WriteOptions::default())
        .unwrap_err()
        .chain();
    assert!(e.contains("bad.hdf5") && e.contains("0.05"), "{e}");
    assert!(!dir.join("bad.hdf5").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The frames a source hands the renderer at `fps` (time scale 0.1 sim time per second,
/// 6 s of show: frame times up to 0.5 or more).
fn frames_at(fps: f64) -> Vec<FrameData> {
    let opts = ExportOptions {
        fps,
        duration_s: 6.0,
        time_scale: 0.1,
        ..ExportOptions::default()
    };
    let mut source = SimSource::new(&preset()).unwrap();
    let frames = (opts.duration_s * fps).round() as u64;
    (0..frames)
        .map(|k| {
            let t = opts.frame_time(k);
            source.advance_past(t).unwrap();
            let mut f = FrameData {
                index: k,
                time: t,
                ..FrameData::default()
            };
            let request = FrameRequest {
                time: t,
                quantity: ColorQuantity::Density,
            };
            source.fill(request, &mut f).unwrap();
            f
        })
        .collect()
}

/// Export at 1 fps and at 2 fps: the particle arrays that feed the renderer at the
/// common times are bit-identical (positions predicted at the frame time; the colour
/// quantity, the cell density, from the step state).
#[test]
fn export_frames_are_identical_at_any_frame_rate() {
    let (one, two) = (frames_at(1.0), frames_at(2.0));
    assert_eq!((one.len(), two.len()), (6, 12));
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
    for (k, f) in one.iter().enumerate() {
        let g = &two[2 * k];
        assert_eq!(f.time.to_bits(), g.time.to_bits(), "frame {k}");
        for (name, a, b) in [
            ("x", &f.x, &g.x),
            ("y", &f.y, &g.y),
            ("z", &f.z, &g.z),
            ("quantity", &f.quantity, &g.quantity),
            ("density", &f.density, &g.density),
        ] {
            assert!(!a.is_empty(), "frame {k}: {name} is empty");
            assert!(bits(a) == bits(b), "frame {k} (t = {}): {name}", f.time);
        }
    }
    // The frames move: a comparison of frozen frames would test little.
    assert!(bits(&one[0].x) != bits(&one[5].x));
}

/// The PNGs of `vplanet export`'s engine at 1 fps and 2 fps: frame k at 1 fps is byte
/// for byte frame 2k at 2 fps.
#[test]
fn exported_pngs_are_identical_at_any_frame_rate() {
    let dir = scratch("png");
    let export = |fps: f64, out: &Path| {
        let opts = ExportOptions {
            preset: PRESET.into(),
            overrides: SETS.iter().map(|s| s.to_string()).collect(),
            out_dir: out.to_path_buf(),
            fps,
            duration_s: 3.0,
            time_scale: 0.1,
            size_px: 512,
            ..ExportOptions::default()
        };
        run_export(&opts, false).unwrap();
    };
    let (a, b) = (dir.join("fps1"), dir.join("fps2"));
    export(1.0, &a);
    export(2.0, &b);
    for k in 0..3u64 {
        let pa = a.join(format!("frame_{:05}.png", k + 1));
        let pb = b.join(format!("frame_{:05}.png", 2 * k + 1));
        let (x, y) = (std::fs::read(&pa).unwrap(), std::fs::read(&pb).unwrap());
        assert!(x == y, "{} != {}", pa.display(), pb.display());
    }
    // And the frames do change over time (the comparison is not of blank images).
    let first = std::fs::read(a.join("frame_00001.png")).unwrap();
    let last = std::fs::read(a.join("frame_00003.png")).unwrap();
    assert!(first != last);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Positions by particle id.
fn by_id(p: &Particles) -> [Vec<f32>; 3] {
    let n = p.len();
    let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for i in 0..n {
        let id = p.id[i] as usize;
        out[0][id] = p.x[i];
        out[1][id] = p.y[i];
        out[2][id] = p.z[i];
    }
    out
}

/// The live show's simulation thread, driven without a window (paused, one `Step` at a
/// time): every published state is the headless run's state at the same step, bit for
/// bit (time, positions by id), and the render side's positions at a time inside a
/// step are the headless run's predicted positions there.
#[test]
fn the_live_show_publishes_the_headless_run() {
    const STEPS: u64 = 12;
    // Per step: the time, the positions, and a time inside the step with the positions
    // predicted there (what a snapshot or an export frame at that time holds).
    type Expected = (f64, [Vec<f32>; 3], f64, [Vec<f32>; 3]);
    let expected: Vec<Expected> = single_threaded(|| {
        let mut sim = Simulation::new(&preset()).unwrap();
        let start = by_id(sim.particles());
        let mut v = vec![(sim.time(), start.clone(), sim.time(), start)];
        for _ in 0..STEPS + 2 {
            sim.step().unwrap();
            let mid = sim.time() - 0.3 * sim.last_time_step();
            let at = sim.predict(mid).unwrap();
            v.push((
                sim.time(),
                by_id(sim.particles()),
                mid,
                by_id(&at.particles),
            ));
        }
        v
    });
    let mut keyframe = Keyframe::default();
    let mut shown = DisplayFrame::default();
    // A tiny speed: unpaced by a display, the thread would step at most once (at
    // t = 0, inside its lead) before it sees the pause.
    let mut handle = SimHandle::spawn(
        preset(),
        SimThreadOptions {
            threads: 1,
            speed: 1e-9,
            ..SimThreadOptions::default()
        },
    )
    .unwrap();
    handle.control.send(SimCommand::Pause(true));
    let mut checked = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    loop {
        assert!(
            std::time::Instant::now() < deadline,
            "no state after step {checked:?}"
        );
        if !handle.reader.fetch() {
            std::thread::sleep(Duration::from_millis(1));
            continue;
        }
        let s = handle.reader.current().unwrap().unwrap().clone();
        if checked.last().is_some_and(|&l| s.step <= l) {
            continue;
        }
        let (t, pos, mid, at_mid) = &expected[s.step as usize];
        assert_eq!(s.time.to_bits(), t.to_bits(), "step {}: time", s.step);
        assert!(
            s.x == pos[0] && s.y == pos[1] && s.z == pos[2],
            "step {}: positions differ from the headless run",
            s.step
        );
        // The render side shows a time inside the step at the predicted positions, the
        // very ones the headless run's outputs hold at that time.
        keyframe.copy_from(&s, 0);
        if s.step > 0 {
            assert!(keyframe.spans(*mid), "step {}", s.step);
            interpolate(&keyframe, &keyframe, *mid, &mut shown);
            assert!(
                shown.x == at_mid[0] && shown.y == at_mid[1] && shown.z == at_mid[2],
                "step {}: displayed positions at t = {mid} are not the predicted ones",
                s.step
            );
        }
        checked.push(s.step);
        if s.step >= STEPS {
            break;
        }
        handle.control.send(SimCommand::Step);
    }
    // Paused and stepped one at a time, every step was seen (the first perhaps
    // skipped if the thread stepped once before the pause).
    assert!(checked.len() as u64 >= STEPS, "{checked:?}");
}

/// `--until` ends on the step that passes it, but no snapshot is written after it: with
/// snapshots every 0.01 and steps of a few hundredths, the last step passes several
/// snapshot times beyond `--until 0.05`.
#[test]
fn no_snapshot_is_written_after_until() {
    let dir = scratch("until");
    let out = dir.join("snaps");
    let mut args = vec![
        "run",
        "--preset",
        PRESET,
        "--threads",
        "1",
        "--until",
        "0.05",
    ];
    for s in SETS {
        args.extend_from_slice(&["--set", s]);
    }
    args.extend_from_slice(&[
        "--snapshot-every",
        "0.01",
        "--snapshots",
        out.to_str().unwrap(),
    ]);
    let o = vplanet(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let last = read_restart(&out.join("snap_005.hdf5")).unwrap();
    assert_eq!(last.header.time, 5.0 * 0.01);
    // The property is only exercised when the last step passed the next snapshot time.
    assert!(
        last.checkpoint.time > 0.06,
        "the last step ended at {}: the test needs a step past 0.06",
        last.checkpoint.time
    );
    assert!(
        !out.join("snap_006.hdf5").exists(),
        "a snapshot after --until"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
