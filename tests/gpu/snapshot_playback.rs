//! Foreign snapshots: the h5py-written GADGET-4 fixture (two files per snapshot, chunked
//! gzip datasets), playback interpolation, the particle budget, damaged snapshots in a
//! sequence, and `vplanet export --snapshots`.
#![cfg(feature = "snapshots")]

use std::path::{Path, PathBuf};
use std::process::Command;

use vplanet::export::{FrameData, FrameRequest, FrameSource};
use vplanet::render::ColorQuantity;
use vplanet::snapshot::{
    Playback, PlaybackFrame, PlaybackOptions, ReadOptions, SnapshotSource, Subsample, Units,
    read_snapshot, splitmix64, type_color_coordinate,
};

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gadget4")
}

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("play", name)
}

/// The fixture's particles (tests/fixtures/make_gadget4_fixture.py): id, type, x0, v.
fn expected() -> Vec<(u64, u8, [f64; 3], [f64; 3])> {
    let mut out = Vec::new();
    for i in 0..120u64 {
        let f = i as f64;
        out.push((
            1_000_000 + i,
            0,
            [
                1.0 + (i % 10) as f64 * 0.5,
                1.0 + ((i / 10) % 12) as f64 * 0.5,
                2.0 + (i % 7) as f64 * 0.25,
            ],
            [
                0.25 * ((i % 5) as f64 - 2.0),
                0.125 * ((i % 3) as f64 - 1.0),
                0.5 + 0.0 * f,
            ],
        ));
    }
    for i in 0..100u64 {
        out.push((
            5_000_000_000 + i,
            1,
            [
                2.0 + (i % 10) as f64 * 0.5,
                2.0 + (i / 10) as f64 * 0.5,
                3.0,
            ],
            [-0.5, 0.25, 0.125 * (i % 4) as f64],
        ));
    }
    for i in 0..40u64 {
        out.push((
            2_000_000 + i,
            4,
            [
                4.0 + (i % 8) as f64 * 0.25,
                4.0 + (i / 8) as f64 * 0.25,
                1.0,
            ],
            [0.0, 0.0, 0.25],
        ));
    }
    out
}

fn at(x0: [f64; 3], v: [f64; 3], t: f64) -> [f64; 3] {
    [x0[0] + v[0] * t, x0[1] + v[1] * t, x0[2] + v[2] * t]
}

#[test]
fn the_h5py_gadget4_fixture_is_read_correctly() {
    // Any part names the whole snapshot.
    for part in ["snap_001.0.hdf5", "snap_001.1.hdf5"] {
        let s = read_snapshot(&fixture_dir().join(part), &ReadOptions::default()).unwrap();
        assert_eq!(s.files.len(), 2);
        let h = &s.header;
        assert_eq!(h.time, 1.0);
        assert_eq!(h.box_size, [10.0; 3]);
        assert_eq!(h.num_files_per_snapshot, 2);
        assert_eq!(h.num_part_total, [120, 100, 0, 0, 40, 0]);
        assert_eq!(h.num_part_this_file, [120, 100, 0, 0, 40, 0]);
        assert_eq!(h.mass_table[1], 0.001953125);
        assert_eq!(
            h.units,
            Some(Units {
                length_cm: 3.085678e21,
                mass_g: 1.989e43,
                velocity_cm_per_s: 1e5
            })
        );
        assert_eq!(
            s.parts.iter().map(|p| p.ptype).collect::<Vec<_>>(),
            [0, 1, 4]
        );
        let exp = expected();
        for p in &s.parts {
            let mine: Vec<_> = exp.iter().filter(|e| e.1 == p.ptype).collect();
            assert_eq!(p.len(), mine.len(), "type {}", p.ptype);
            for (k, e) in mine.iter().enumerate() {
                assert_eq!(p.ids[k], e.0);
                let want = at(e.2, e.3, 1.0);
                #[allow(clippy::needless_range_loop)]
                for d in 0..3 {
                    assert_eq!(
                        p.coordinates[3 * k + d],
                        want[d],
                        "type {} id {}",
                        p.ptype,
                        e.0
                    );
                    assert_eq!(p.velocities[3 * k + d], e.3[d]);
                }
                let mass = match p.ptype {
                    0 => 0.0078125,
                    1 => 0.001953125,
                    _ => 0.015625,
                };
                assert_eq!(p.masses[k], mass);
            }
            if p.ptype == 0 {
                let d: Vec<f64> = (0..120).map(|i| 1.0 + i as f64 * 0.5).collect();
                assert_eq!(p.density, d);
            } else {
                assert!(p.density.is_empty());
            }
        }
    }
}

fn check_frame(frame: &PlaybackFrame, t: f64) {
    let exp = expected();
    assert_eq!(frame.ids.len(), exp.len(), "t = {t}");
    for (k, &id) in frame.ids.iter().enumerate() {
        let e = exp.iter().find(|e| e.0 == id).unwrap();
        let want = at(e.2, e.3, t);
        let got = [frame.x[k], frame.y[k], frame.z[k]];
        for d in 0..3 {
            // Exact up to the final rounding to f32.
            assert!(
                (f64::from(got[d]) - want[d]).abs() <= 1e-6,
                "t = {t} id {id}: {got:?} vs {want:?}"
            );
        }
        assert_eq!(frame.ptype[k], e.1);
    }
}

#[test]
fn playback_interpolation_is_exact_for_straight_line_motion() {
    let mut pb = Playback::open(&[fixture_dir()], &PlaybackOptions::default(), None).unwrap();
    assert_eq!(pb.times(), [0.5, 1.0]);
    assert!(pb.skipped().is_empty(), "{:?}", pb.skipped());
    assert!(pb.is_periodic());
    assert_eq!(pb.box_size(), [10.0; 3]);
    let mut frame = PlaybackFrame::default();
    for t in [0.5, 0.5625, 0.7, 0.75, 0.9, 1.0] {
        pb.frame_at(t, &mut frame).unwrap();
        check_frame(&frame, t);
    }
    // Outside the sequence: clamped to the ends.
    pb.frame_at(3.0, &mut frame).unwrap();
    check_frame(&frame, 1.0);

    // The exporter's source: time 0 is the first snapshot; colours by type.
    let pb = Playback::open(&[fixture_dir()], &PlaybackOptions::default(), None).unwrap();
    let mut source = SnapshotSource::new(pb);
    source.advance_past(0.25).unwrap();
    let mut fd = FrameData::default();
    let request = FrameRequest {
        time: 0.25,
        quantity: ColorQuantity::Speed,
    };
    source.fill(request, &mut fd).unwrap();
    assert_eq!(fd.box_size, [10.0; 3]);
    assert_eq!(fd.x.len(), 260);
    // Each particle's type by name, not smuggled through the colour quantity;
    // the renderer puts each type at its own colormap coordinate.
    assert!(fd.quantity.is_empty(), "no type coordinate in the quantity");
    assert_eq!(fd.particle_type.len(), 260);
    let mut types: Vec<f32> = fd
        .particle_type
        .iter()
        .map(|&t| type_color_coordinate(t))
        .collect();
    types.sort_by(f32::total_cmp);
    types.dedup();
    assert_eq!(
        types,
        [
            type_color_coordinate(1),
            type_color_coordinate(0),
            type_color_coordinate(4)
        ]
    );
}

#[test]
fn the_particle_budget_keeps_the_same_particles_in_every_snapshot() {
    let opts = PlaybackOptions {
        budget: 65,
        ..PlaybackOptions::default()
    };
    let mut pb = Playback::open(&[fixture_dir()], &opts, None).unwrap();
    assert_eq!(pb.subsample(), Subsample::for_budget(65, 260));
    let (mut a, mut b) = (PlaybackFrame::default(), PlaybackFrame::default());
    pb.frame_at(0.5, &mut a).unwrap();
    pb.frame_at(1.0, &mut b).unwrap();
    assert_eq!(a.ids, b.ids);
    assert!((30..=110).contains(&a.ids.len()), "{}", a.ids.len());
    let keep = pb.subsample();
    assert!(a.ids.iter().all(|&id| splitmix64(id) < keep.keep_below));
}

#[test]
fn a_damaged_snapshot_in_a_sequence_is_reported_and_skipped() {
    let dir = scratch("damaged");
    for f in std::fs::read_dir(fixture_dir()).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, dir.join(f.file_name().unwrap())).unwrap();
    }
    // A truncated file: found when the headers are read.
    let bytes = std::fs::read(fixture_dir().join("snap_000.0.hdf5")).unwrap();
    std::fs::write(dir.join("snap_0003.hdf5"), &bytes[..bytes.len() / 3]).unwrap();
    // A good header whose particle data is missing: found when it is loaded.
    {
        use hdf5_pure::{AttrValue, FileBuilder};
        let mut f = FileBuilder::new();
        let mut h = f.create_group("Header");
        for name in ["NumPart_ThisFile", "NumPart_Total"] {
            h.set_attr(name, AttrValue::U32Array(vec![120, 0, 0, 0, 0, 0]));
        }
        h.set_attr("Time", AttrValue::F64(1.5));
        h.set_attr("BoxSize", AttrValue::F64(10.0));
        f.add_group(h.finish());
        f.write(dir.join("snap_0002.hdf5")).unwrap();
    }
    let reports = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let sink = reports.clone();
    let mut pb = Playback::open(
        std::slice::from_ref(&dir),
        &PlaybackOptions::default(),
        Some(Box::new(move |e| {
            if let Ok(mut r) = sink.lock() {
                r.push(e.chain());
            }
        })),
    )
    .unwrap();
    // The truncated file is skipped at once; the one at 1.5 when it is first loaded,
    // during playback.
    assert_eq!(pb.times(), [0.5, 1.0, 1.5]);
    assert_eq!(reports.lock().unwrap().len(), 1);
    let mut frame = PlaybackFrame::default();
    for t in [0.5, 0.6, 0.8, 1.0] {
        pb.frame_at(t, &mut frame).unwrap();
        check_frame(&frame, t);
    }
    assert_eq!(pb.times(), [0.5, 1.0]);
    pb.frame_at(1.2, &mut frame).unwrap();
    check_frame(&frame, 1.0);
    let r = reports.lock().unwrap().clone();
    assert_eq!(r.len(), 2, "{r:?}");
    assert!(
        r[0].contains("snap_0003.hdf5") && r[0].contains("truncated"),
        "{r:?}"
    );
    assert!(
        r[1].contains("snap_0002.hdf5") && r[1].contains("PartType0"),
        "{r:?}"
    );
    assert_eq!(pb.skipped(), &r[..]);

    // Nothing usable at all: an error, not a panic.
    let bad = scratch("all-bad");
    std::fs::write(bad.join("snap_000.hdf5"), b"junk").unwrap();
    let e = Playback::open(
        std::slice::from_ref(&bad),
        &PlaybackOptions::default(),
        None,
    )
    .err()
    .unwrap();
    assert!(
        e.chain().contains("none of the 1 snapshots"),
        "{}",
        e.chain()
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&bad);
}

#[test]
fn vplanet_export_plays_a_snapshot_sequence() {
    let out = scratch("export");
    let o = Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(["export", "--snapshots"])
        .arg(fixture_dir())
        .args(["--out"])
        .arg(&out)
        .args([
            "--size",
            "512",
            "--fps",
            "4",
            "--duration",
            "0.5",
            "--time-scale",
            "1",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("2 snapshot(s)") && err.contains("from the files"),
        "{err}"
    );
    for k in 1..=2 {
        assert!(out.join(format!("frame_{k:05}.png")).is_file(), "{err}");
    }
    // Bad flags are refused naming flag, value and range, before any work.
    let o = Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(["export", "--snapshots"])
        .arg(fixture_dir())
        .args(["--out"])
        .arg(out.join("x"))
        .args(["--max-particles", "0"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--max-particles 0") && err.contains("allowed"),
        "{err}"
    );
    assert!(!out.join("x").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_h5py_swift_fixture_is_read_correctly() {
    // tests/fixtures/make_swift_fixture.py: SWIFT's initial-conditions layout.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/swift/swift_ics.hdf5");
    let snap = read_snapshot(&path, &ReadOptions::default()).unwrap();
    let h = &snap.header;
    assert_eq!(h.box_size, [4.0, 4.0, 2.0]);
    assert_eq!(h.num_part_total, [48, 0, 0, 0, 0, 0]);
    assert_eq!(h.time, 0.0);
    // Units from the SWIFT `Units` group: 1 pc, 1 Msun, and the time unit of G = 1, so
    // the velocity unit L / t is vplanet's default to rounding (a few ulp).
    let u = h.units.expect("units from the Units group");
    let d = Units::default();
    assert_eq!((u.length_cm, u.mass_g), (d.length_cm, d.mass_g));
    assert!(
        (u.velocity_cm_per_s / d.velocity_cm_per_s - 1.0).abs() < 1e-14,
        "{u:?}"
    );
    assert_eq!(snap.parts.len(), 1);
    let gas = &snap.parts[0];
    assert_eq!(gas.len(), 48);
    for i in 0..48usize {
        let f = |x: usize| x as f64;
        assert_eq!(gas.ids[i], 1 + 7 * i as u64);
        assert_eq!(
            gas.coordinates[3 * i..3 * i + 3],
            [
                0.25 + f(i % 8) * 0.5,
                0.25 + f(i / 8) * 0.5,
                0.5 + f(i % 3) * 0.5
            ]
        );
        assert_eq!(
            gas.velocities[3 * i..3 * i + 3],
            [0.125 * (f(i % 4) - 1.5), -0.25, 0.0625 * f(i % 2)]
        );
        assert_eq!(gas.masses[i], 1.0 / 64.0);
        assert_eq!(gas.internal_energy[i], 0.1484375);
        assert_eq!(gas.smoothing_length[i], 0.5 + f(i % 4) * 0.125);
    }
    assert!(gas.density.is_empty(), "the fixture has no Density");
    // It plays: a periodic, non-cubic box, the same positions at its one time.
    let mut pb = Playback::open(&[path], &PlaybackOptions::default(), None).unwrap();
    assert!(pb.is_periodic());
    assert_eq!(pb.box_size(), [4.0, 4.0, 2.0]);
    let mut frame = PlaybackFrame::default();
    pb.frame_at(0.0, &mut frame).unwrap();
    assert_eq!(frame.ids.len(), 48);
    let k = frame.ids.iter().position(|&id| id == 1 + 7 * 9).unwrap();
    assert_eq!([frame.x[k], frame.y[k], frame.z[k]], [0.75, 0.75, 0.5]);
}
