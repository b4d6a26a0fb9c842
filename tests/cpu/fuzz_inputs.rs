//! Property tests of every file the program reads: presets, `--set` overrides,
//! show settings files, and HDF5 snapshots and restart files (byte flips and truncations of
//! real files). The properties: never a panic, never a hang (each case has a deadline),
//! and a refusal is an error that names what it refused (the file, or the flag).
//!
//! Case counts are sized for CI (a few seconds in all). A longer run:
//! `VPLANET_FUZZ_CASES=5000 cargo test --release --test cpu fuzz_inputs::` (see
//! docs/reliability.md).

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

use vplanet::protocol::ShowSettings;
use vplanet::sim::config::builtin;
use vplanet::sim::{Preset, Simulation};
use vplanet::snapshot::{ReadOptions, WriteOptions, read_restart, read_snapshot, write_snapshot};

/// Cases per property: `VPLANET_FUZZ_CASES` or `default`.
fn cases(default: u32) -> u32 {
    std::env::var("VPLANET_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn runner(default: u32) -> TestRunner {
    TestRunner::new(Config {
        cases: cases(default),
        failure_persistence: None,
        ..Config::default()
    })
}

/// Runs `f` on its own thread with a deadline: a hang fails the case (a panic too).
fn within<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("fuzz-case".into())
        .spawn(move || {
            let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)));
        })
        .expect("spawn");
    match rx.recv_timeout(Duration::from_secs(20)) {
        Ok(Ok(v)) => v,
        Ok(Err(_)) => panic!("{what}: panicked"),
        Err(_) => panic!("{what}: no answer within 20 s (a hang)"),
    }
}

/// One edit of a text or byte string.
#[derive(Clone, Debug)]
enum Edit {
    /// XOR the byte at (position mod length) with a non-zero mask.
    Flip(usize, u8),
    /// Cut the input at (position mod length).
    Truncate(usize),
    /// Insert a snippet at (position mod length).
    Insert(usize, String),
}

fn snippet() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("=".to_string()),
        Just("\n[simulation]\n".to_string()),
        Just("nan".to_string()),
        Just("-1e308".to_string()),
        Just("1e400".to_string()),
        Just("\"".to_string()),
        Just("[[".to_string()),
        Just("particles = 0\n".to_string()),
        Just("grid = 3\n".to_string()),
        Just("boundary = \"moebius\"\n".to_string()),
        "[ -~]{0,12}",
    ]
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(
        prop_oneof![
            (any::<usize>(), 1u8..=255).prop_map(|(p, m)| Edit::Flip(p, m)),
            any::<usize>().prop_map(Edit::Truncate),
            (any::<usize>(), snippet()).prop_map(|(p, s)| Edit::Insert(p, s)),
        ],
        1..6,
    )
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        if bytes.is_empty() {
            break;
        }
        match e {
            Edit::Flip(p, m) => {
                let i = p % bytes.len();
                bytes[i] ^= m;
            }
            Edit::Truncate(p) => bytes.truncate(p % bytes.len()),
            Edit::Insert(p, s) => {
                let i = p % bytes.len();
                bytes.splice(i..i, s.bytes());
            }
        }
    }
    bytes
}

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("fuzz", name)
}

#[test]
fn mutated_presets_are_accepted_or_refused_with_the_file_named() {
    let presets: Vec<(&str, &str)> = builtin().iter().map(|b| (b.name, b.text)).collect();
    let dir = scratch("preset");
    let counter = std::sync::atomic::AtomicU64::new(0);
    let refused = std::sync::atomic::AtomicU64::new(0);
    runner(1000)
        .run(&(0..presets.len(), edits()), |(k, edits)| {
            let case = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let (name, text) = presets[k];
            let bytes = apply(text.as_bytes().to_vec(), &edits);
            let path = dir.join(format!("case{case}-{name}.toml"));
            std::fs::write(&path, &bytes).expect("write");
            let shown = path.display().to_string();
            let arg = shown.clone();
            let result = within("Preset::load", move || {
                Preset::load(&arg, &[]).map_err(|e| e.to_string())
            });
            if let Err(message) = result {
                refused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                prop_assert!(
                    message.contains(&shown),
                    "the error must name the file {shown}: {message}"
                );
            }
            let _ = std::fs::remove_file(&path);
            Ok(())
        })
        .unwrap();
    report("presets", &counter, &refused);
}

/// Prints how many cases ran and were refused, and checks that the property was
/// exercised (a run in which no mutation was ever refused would test little).
fn report(
    what: &str,
    cases: &std::sync::atomic::AtomicU64,
    refused: &std::sync::atomic::AtomicU64,
) {
    let n = cases.load(std::sync::atomic::Ordering::Relaxed);
    let r = refused.load(std::sync::atomic::Ordering::Relaxed);
    eprintln!("{what}: {n} cases, {r} refused, {} accepted", n - r);
    assert!(n > 0 && r > 0, "{what}: no case was refused ({n} cases)");
}

#[test]
fn arbitrary_overrides_are_refused_with_the_flag_or_key_named() {
    let keys = prop_oneof![
        Just("simulation.grid"),
        Just("simulation.particles"),
        Just("simulation.kernel"),
        Just("simulation.boundary"),
        Just("simulation.temperature"),
        Just("simulation.cfl"),
        Just("initial.delta"),
        Just("initial.radius"),
        Just("simulation"),
        Just("nosuch.key"),
        Just(""),
    ];
    let values = prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-1".to_string()),
        Just("0".to_string()),
        Just("1e300".to_string()),
        Just("\"cic\"".to_string()),
        Just("[1, 2]".to_string()),
        "[ -~]{0,10}",
    ];
    let counter = std::sync::atomic::AtomicU64::new(0);
    let refused = std::sync::atomic::AtomicU64::new(0);
    runner(1000)
        .run(
            &(keys, values, any::<bool>()),
            |(key, value, with_equals)| {
                counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let set = if with_equals {
                    format!("{key}={value}")
                } else {
                    format!("{key}{value}")
                };
                let arg = set.clone();
                let result = within("Preset::load --set", move || {
                    Preset::load("cold-collapse", &[arg]).map_err(|e| e.to_string())
                });
                if let Err(message) = result {
                    refused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let leaf = key.rsplit('.').next().unwrap_or(key);
                    prop_assert!(
                        message.contains("--set") || (!leaf.is_empty() && message.contains(leaf)),
                        "the error must name the override or the key ({set}): {message}"
                    );
                }
                Ok(())
            },
        )
        .unwrap();
    report("--set overrides", &counter, &refused);
}

#[test]
fn mutated_settings_files_fall_back_to_defaults_with_the_file_named() {
    let dir = scratch("settings");
    let good = dir.join("good.toml");
    ShowSettings::default().save(&good).expect("save defaults");
    let text = std::fs::read(&good).expect("read");
    let counter = std::sync::atomic::AtomicU64::new(0);
    let refused = std::sync::atomic::AtomicU64::new(0);
    runner(1000)
        .run(&edits(), |edits| {
            let case = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let path = dir.join(format!("case{case}.toml"));
            std::fs::write(&path, apply(text.clone(), &edits)).expect("write");
            let p = path.clone();
            let (settings, error) = within("ShowSettings::load", move || ShowSettings::load(&p));
            // Whatever was read, the dome settings handed to the renderer are in range.
            prop_assert!(settings.dome.validate().is_ok());
            if let Some(e) = error {
                refused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let message = e.to_string();
                prop_assert!(
                    message.contains(&path.display().to_string()),
                    "the error must name the file: {message}"
                );
            }
            let _ = std::fs::remove_file(&path);
            let _ = std::fs::remove_file(path.with_extension("toml.bad"));
            Ok(())
        })
        .unwrap();
    report("settings files", &counter, &refused);
}

fn fixture_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    vec![
        root.join("gadget4/snap_000.0.hdf5"),
        root.join("swift/swift_ics.hdf5"),
    ]
}

/// A restart file written by this code, from a small run that has sorted its particles.
fn restart_file(dir: &Path) -> PathBuf {
    let sets = [
        "simulation.grid=16".to_string(),
        "simulation.particles=2000".to_string(),
    ];
    let preset = Preset::load("paper-delta-0.5", &sets).expect("preset");
    let mut sim = Simulation::new(&preset).expect("sim");
    sim.step().expect("step");
    sim.step().expect("step");
    let path = dir.join("restart.hdf5");
    write_snapshot(&path, &sim, &WriteOptions::default()).expect("write restart");
    path
}

#[test]
fn damaged_snapshots_are_refused_with_the_file_named_never_a_panic_or_hang() {
    let dir = scratch("hdf5");
    let mut originals: Vec<(String, Vec<u8>)> = fixture_files()
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (p.file_name().unwrap().to_string_lossy().into_owned(), bytes)
        })
        .collect();
    let restart = restart_file(&dir);
    originals.push((
        "restart.hdf5".into(),
        std::fs::read(&restart).expect("read restart"),
    ));
    let counter = std::sync::atomic::AtomicU64::new(0);
    let refused = std::sync::atomic::AtomicU64::new(0);
    runner(500)
        .run(&(0..originals.len(), edits()), |(k, edits)| {
            let case = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let (name, bytes) = &originals[k];
            // Single-file names, so the reader does not look for the other parts.
            let path = dir.join(format!("case{case}_{}", name.replace(".0.", ".")));
            std::fs::write(&path, apply(bytes.clone(), &edits)).expect("write");
            let shown = path.display().to_string();
            let p = path.clone();
            let snapshot = within("read_snapshot", move || {
                read_snapshot(&p, &ReadOptions::default())
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            });
            if let Err(message) = snapshot {
                refused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                prop_assert!(
                    message.contains(&shown),
                    "the error must name the file: {message}"
                );
            }
            let p = path.clone();
            let restart = within("read_restart + restore", move || {
                read_restart(&p)
                    .map_err(|e| e.to_string())
                    .and_then(|r| r.into_simulation().map_err(|e| e.to_string()))
                    .map(|mut sim| {
                        // A restored run must be able to step without panicking.
                        let _ = sim.step();
                    })
            });
            if let Err(message) = restart {
                prop_assert!(
                    message.contains(&shown),
                    "the error must name the file: {message}"
                );
            }
            let _ = std::fs::remove_file(&path);
            Ok(())
        })
        .unwrap();
    report("snapshot files", &counter, &refused);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Warp meshes (`.data`, Paul Bourke's format): the shipped mirror mesh, mutated and
/// read back from a file (so non-UTF-8 bytes reach the reader too). Refusals name the
/// file (and the line, for content errors); an accepted mesh satisfies every range the
/// warp pass relies on.
#[test]
fn mutated_warp_meshes_are_accepted_or_refused_with_the_file_named() {
    use vplanet::render::warp::mesh::{MAX_ABS_X, MAX_ABS_Y, MAX_INTENSITY, NODES_PER_SIDE};
    use vplanet::render::warp::{MeshError, STANDARD_16X9, WarpMesh};
    let dir = scratch("warp");
    let counter = std::sync::atomic::AtomicU64::new(0);
    let refused = std::sync::atomic::AtomicU64::new(0);
    runner(500)
        .run(&edits(), |edits| {
            let case = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let bytes = apply(STANDARD_16X9.as_bytes().to_vec(), &edits);
            let path = dir.join(format!("case{case}.data"));
            std::fs::write(&path, &bytes).expect("write");
            let shown = path.display().to_string();
            let p = path.clone();
            let result = within("WarpMesh::load", move || {
                WarpMesh::load(&p).map_err(|e| {
                    let line = matches!(e, MeshError::Line { .. });
                    (e.to_string(), line)
                })
            });
            match result {
                Err((message, line)) => {
                    refused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    prop_assert!(
                        message.contains(&shown),
                        "the error must name the file {shown}: {message}"
                    );
                    if line {
                        prop_assert!(
                            message.contains(&format!("{shown}:")),
                            "a content error names the line: {message}"
                        );
                    }
                }
                Ok(mesh) => {
                    prop_assert!(NODES_PER_SIDE.contains(&mesh.nx));
                    prop_assert!(NODES_PER_SIDE.contains(&mesh.ny));
                    prop_assert_eq!(mesh.nodes.len(), mesh.nx * mesh.ny);
                    for n in &mesh.nodes {
                        prop_assert!(
                            [n.x, n.y, n.u, n.v, n.intensity]
                                .iter()
                                .all(|v| v.is_finite())
                                && n.x.abs() <= MAX_ABS_X
                                && n.y.abs() <= MAX_ABS_Y
                                && n.intensity <= MAX_INTENSITY,
                            "accepted node out of range: {n:?}"
                        );
                    }
                }
            }
            let _ = std::fs::remove_file(&path);
            Ok(())
        })
        .unwrap();
    report("warp meshes", &counter, &refused);
    let _ = std::fs::remove_dir_all(&dir);
}

/// OSC packets as the listener sees them: valid messages and bundles for the whole
/// address space (and some outside it) with arguments of every type, encoded with rosc,
/// then byte-flipped, truncated or extended. Decoding and parsing never panic; a
/// refused message's error names its address (or says the packet is not OSC); an
/// accepted command carries finite values.
#[test]
fn mutated_osc_packets_are_refused_with_the_address_named() {
    use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};
    use vplanet::osc::{is_status_request, parse_message};
    let addresses = prop_oneof![
        Just("/vplanet/pause"),
        Just("/vplanet/resume"),
        Just("/vplanet/restart"),
        Just("/vplanet/preset"),
        Just("/vplanet/delta"),
        Just("/vplanet/temperature"),
        Just("/vplanet/speed"),
        Just("/vplanet/fade"),
        Just("/vplanet/blackout"),
        Just("/vplanet/show/go"),
        Just("/vplanet/show/pause"),
        Just("/vplanet/show/cue"),
        Just("/vplanet/dome/tilt_deg"),
        Just("/vplanet/dome/exposure"),
        Just("/vplanet/status"),
        Just("/vplanet/quit"),
        Just("/vplanet"),
        Just("/other/pause"),
        Just(""),
    ];
    let arg = prop_oneof![
        any::<f32>().prop_map(OscType::Float),
        any::<i32>().prop_map(OscType::Int),
        any::<f64>().prop_map(OscType::Double),
        "[ -~]{0,16}".prop_map(OscType::String),
        Just(OscType::String("paper-delta-0.8".into())),
        any::<bool>().prop_map(OscType::Bool),
        Just(OscType::Nil),
    ];
    let message = (addresses, prop::collection::vec(arg, 0..4)).prop_map(|(a, args)| OscMessage {
        addr: a.to_string(),
        args,
    });
    let packet = (prop::collection::vec(message, 1..4), any::<bool>()).prop_map(|(mut m, b)| {
        if b {
            OscPacket::Bundle(OscBundle {
                timetag: OscTime::from((0, 1)),
                content: m.into_iter().map(OscPacket::Message).collect(),
            })
        } else {
            OscPacket::Message(m.remove(0))
        }
    });
    fn flatten(p: OscPacket, out: &mut Vec<OscMessage>) {
        match p {
            OscPacket::Message(m) => out.push(m),
            OscPacket::Bundle(b) => b.content.into_iter().for_each(|p| flatten(p, out)),
        }
    }
    let counter = std::sync::atomic::AtomicU64::new(0);
    let refused = std::sync::atomic::AtomicU64::new(0);
    runner(2000)
        .run(
            &(packet, edits(), any::<bool>()),
            |(packet, edits, mutate)| {
                counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let bytes = rosc::encoder::encode(&packet).expect("encode");
                let bytes = if mutate { apply(bytes, &edits) } else { bytes };
                // (address, Err(message) or Ok(finite values)) per message, or the decoder's
                // refusal.
                type Outcome = Result<Vec<(String, Result<bool, String>)>, String>;
                let outcome: Outcome = within("OSC decode + parse", move || {
                    let (_, p) = rosc::decoder::decode_udp(&bytes).map_err(|e| format!("{e:?}"))?;
                    let mut messages = Vec::new();
                    flatten(p, &mut messages);
                    Ok(messages
                        .iter()
                        .filter(|m| !is_status_request(m))
                        .map(|m| {
                            let r = parse_message(m).map_err(|e| e.to_string()).map(|cmd| {
                                let text = format!("{cmd:?}");
                                !(text.contains("NaN") || text.contains("inf"))
                            });
                            (m.addr.clone(), r)
                        })
                        .collect())
                });
                match outcome {
                    Err(_) => {
                        // The listener counts it as "not OSC" (OscRejection::NotOsc).
                        refused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                    Ok(results) => {
                        // A packet counts as refused when any of its messages is.
                        if results.iter().any(|(_, r)| r.is_err()) {
                            refused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        }
                        for (address, r) in results {
                            match r {
                                Err(message) => {
                                    prop_assert!(
                                        message.contains(&address),
                                        "the error must name the address {address:?}: {message}"
                                    );
                                }
                                Ok(finite) => prop_assert!(finite, "{address}: a non-finite value"),
                            }
                        }
                    }
                }
                Ok(())
            },
        )
        .unwrap();
    report("OSC packets", &counter, &refused);
}

/// Mutated shipped shows are accepted or refused with the file named (and,
/// where the text is TOML, `file:line`); an accepted show samples to valid dome
/// settings everywhere (each key's values are range-checked and the eases stay between
/// them), with a finite, non-negative simulation time.
#[test]
fn mutated_shows_are_accepted_or_refused_with_the_file_and_line_named() {
    let shows: Vec<(&str, &str)> = vplanet::show::builtin::builtin()
        .iter()
        .map(|b| (b.name, b.text))
        .collect();
    let dir = scratch("show");
    let counter = std::sync::atomic::AtomicU64::new(0);
    let refused = std::sync::atomic::AtomicU64::new(0);
    runner(1000)
        .run(&(0..shows.len(), edits()), |(k, edits)| {
            let case = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let (name, text) = shows[k];
            let bytes = apply(text.as_bytes().to_vec(), &edits);
            let utf8 = std::str::from_utf8(&bytes).is_ok();
            let path = dir.join(format!("case{case}-{name}.toml"));
            std::fs::write(&path, &bytes).expect("write");
            let shown = path.display().to_string();
            let arg = shown.clone();
            let result = within("Show::load", move || {
                let show = vplanet::show::Show::load(&arg, vplanet::show::Base::default())
                    .map_err(|e| e.to_string())?;
                let d = show.duration_s();
                for i in 0..=16 {
                    let f = show.sample(d * f64::from(i) / 16.0);
                    f.settings
                        .validate()
                        .map_err(|e| format!("ACCEPTED but sampled invalid: {e}"))?;
                    if !(f.sim_time.is_finite() && f.sim_time >= 0.0) {
                        return Err(format!("ACCEPTED but sim time {}", f.sim_time));
                    }
                }
                Ok(())
            });
            if let Err(message) = result {
                refused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                prop_assert!(!message.starts_with("ACCEPTED"), "{shown}: {message}");
                let with_line = format!("{shown}:");
                prop_assert!(
                    if utf8 {
                        message.contains(&with_line)
                    } else {
                        message.contains(&shown)
                    },
                    "the error must name {shown} (with its line): {message}"
                );
            }
            let _ = std::fs::remove_file(&path);
            Ok(())
        })
        .unwrap();
    report("shows", &counter, &refused);
}
