//! The exporter: file names and sizes, resume after a kill, and refusal of bad input
//! before any simulation work.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use vplanet::export::{
    ExportControl, ExportError, ExportOptions, FrameData, FrameRequest, FrameSource,
    SyntheticSource, run_export, run_export_with_source,
};

fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/test-export")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn options(dir: &Path, frames: u32) -> ExportOptions {
    ExportOptions {
        preset: "synthetic".into(),
        out_dir: dir.to_path_buf(),
        fps: 4.0,
        duration_s: f64::from(frames) / 4.0,
        time_scale: 0.5,
        size_px: 512,
        ..ExportOptions::default()
    }
}

fn png_info(path: &Path) -> (u32, u32, png::BitDepth, png::ColorType) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let reader = dec.read_info().unwrap();
    let info = reader.info();
    (info.width, info.height, info.bit_depth, info.color_type)
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Four frames at 512² 8-bit and two at 16-bit: exactly `frame_00001.png` ...
/// (five digits, from 1), no temporary files left, every file a 512×512 RGB PNG of the
/// requested depth, and not all black.
#[test]
fn short_export_names_and_sizes() {
    let dir = fresh_dir("names");
    let opts = options(&dir, 4);
    let summary = run_export_with_source(&opts, false, &ExportControl::new(), || {
        Ok(SyntheticSource::new(5_000, 1))
    })
    .unwrap();
    assert_eq!(summary.frames_written, 4);
    assert_eq!(
        listing(&dir),
        [
            "frame_00001.png",
            "frame_00002.png",
            "frame_00003.png",
            "frame_00004.png"
        ]
    );
    for name in listing(&dir) {
        assert_eq!(
            png_info(&dir.join(&name)),
            (512, 512, png::BitDepth::Eight, png::ColorType::Rgb)
        );
    }
    let mut dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.join("frame_00001.png")).unwrap(),
    ))
    .read_info()
    .unwrap();
    let mut buf = vec![0; dec.output_buffer_size().unwrap()];
    dec.next_frame(&mut buf).unwrap();
    assert!(
        buf.iter().filter(|&&b| b > 32).count() > 1000,
        "frame is nearly black"
    );

    let dir16 = fresh_dir("names16");
    let opts16 = ExportOptions {
        bit_depth: 16,
        prefix: "show".into(),
        ..options(&dir16, 2)
    };
    run_export_with_source(&opts16, false, &ExportControl::new(), || {
        Ok(SyntheticSource::new(5_000, 1))
    })
    .unwrap();
    assert_eq!(listing(&dir16), ["show_00001.png", "show_00002.png"]);
    assert_eq!(
        png_info(&dir16.join("show_00002.png")),
        (512, 512, png::BitDepth::Sixteen, png::ColorType::Rgb)
    );
}

/// A source that cancels the export (as a kill would stop it) once it reaches a frame,
/// after the frame before it is on disk (the stages are pipelined: without the wait, how
/// many frames were written before the stop would depend on the threads' timing).
struct KilledAt {
    inner: SyntheticSource,
    at_time: f64,
    written_before: std::path::PathBuf,
    control: ExportControl,
}

impl FrameSource for KilledAt {
    fn advance_past(&mut self, time: f64) -> Result<(), ExportError> {
        if time >= self.at_time && !self.control.is_cancelled() {
            let until = std::time::Instant::now() + std::time::Duration::from_secs(120);
            while !self.written_before.is_file() {
                assert!(
                    std::time::Instant::now() < until,
                    "{} was never written",
                    self.written_before.display()
                );
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            self.control.cancel();
        }
        self.inner.advance_past(time)
    }
    fn fill(&mut self, request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError> {
        self.inner.fill(request, frame)
    }
}

/// Eight frames uninterrupted versus: stopped at frame 5, a torn temporary file planted
/// for the next frame (what a kill during a write leaves), then `--resume`. Every file
/// of the resumed export is byte-identical to the uninterrupted one, the resumed run
/// starts at the first missing frame, and no temporary file is left.
#[test]
fn killed_export_resumes_byte_identical() {
    let a = fresh_dir("resume-a");
    let b = fresh_dir("resume-b");
    let n = 8;
    let source = || Ok(SyntheticSource::new(8_000, 42));
    run_export_with_source(&options(&a, n), false, &ExportControl::new(), source).unwrap();

    let control = ExportControl::new();
    let c2 = control.clone();
    let opts_b = options(&b, n);
    let kill_time = opts_b.frame_time(5);
    let written_before = opts_b.frame_path(4);
    let first = run_export_with_source(&opts_b, false, &control, move || {
        Ok(KilledAt {
            inner: SyntheticSource::new(8_000, 42),
            at_time: kill_time,
            written_before,
            control: c2,
        })
    })
    .unwrap();
    assert!(first.cancelled, "the first run should have been stopped");
    // Frames 0-4 were on disk before the stop, and frame 5 was cancelled before its render.
    let complete = vplanet::export::first_missing_frame(&opts_b);
    assert_eq!(complete, 5, "the stopped run wrote frames 0..{complete}");
    std::fs::write(opts_b.temp_path(complete), b"\x89PNG torn").unwrap();

    // Without --resume existing frames are refused.
    let refused = run_export_with_source(&opts_b, false, &ExportControl::new(), source);
    assert!(
        matches!(refused, Err(ExportError::FramesExist { .. })),
        "{refused:?}"
    );
    let resumed = run_export_with_source(
        &ExportOptions {
            resume: true,
            ..opts_b.clone()
        },
        false,
        &ExportControl::new(),
        source,
    )
    .unwrap();
    assert_eq!(resumed.first_frame, complete);
    assert_eq!(resumed.frames_written, u64::from(n) - complete);
    assert_eq!(listing(&a), listing(&b));
    for name in listing(&a) {
        let (x, y) = (
            std::fs::read(a.join(&name)).unwrap(),
            std::fs::read(b.join(&name)).unwrap(),
        );
        assert!(x == y, "{name} differs after resume");
    }
}

fn refused(opts: &ExportOptions, flag: &str, mentions: &[&str]) {
    let called = Arc::new(AtomicBool::new(false));
    let c = called.clone();
    let r = run_export_with_source(opts, false, &ExportControl::new(), move || {
        c.store(true, Ordering::SeqCst);
        Ok(SyntheticSource::new(10, 0))
    });
    let e = r.expect_err("bad input must be refused");
    let msg = e.to_string();
    assert!(msg.contains(flag), "error should name {flag}: {msg}");
    for m in mentions {
        assert!(msg.contains(m), "error should mention {m}: {msg}");
    }
    assert!(
        !called.load(Ordering::SeqCst),
        "the simulation was started before refusing: {msg}"
    );
}

/// Each bad flag is refused before the simulation is built, naming the flag, the value
/// and the allowed range; an unwritable directory and a too-small disk likewise.
#[test]
fn bad_input_refused_before_simulating() {
    let dir = fresh_dir("refused");
    let ok = options(&dir, 2);
    refused(
        &ExportOptions {
            size_px: 256,
            ..ok.clone()
        },
        "--size",
        &["256", "512..=8192"],
    );
    refused(
        &ExportOptions {
            size_px: 9000,
            ..ok.clone()
        },
        "--size",
        &["9000"],
    );
    refused(
        &ExportOptions {
            fps: 0.0,
            ..ok.clone()
        },
        "--fps",
        &["1..=240"],
    );
    refused(
        &ExportOptions {
            duration_s: -1.0,
            ..ok.clone()
        },
        "--duration",
        &["-1", "> 0"],
    );
    refused(
        &ExportOptions {
            fps: 240.0,
            duration_s: 1000.0,
            ..ok.clone()
        },
        "--duration",
        &["99999"],
    );
    refused(
        &ExportOptions {
            bit_depth: 12,
            ..ok.clone()
        },
        "--bit-depth",
        &["12", "8 or 16"],
    );
    refused(
        &ExportOptions {
            time_scale: 0.0,
            ..ok.clone()
        },
        "--time-scale",
        &["> 0"],
    );
    // A directory below a regular file cannot be created, even by root.
    std::fs::create_dir_all(dir.parent().unwrap()).unwrap();
    let file = dir.parent().unwrap().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    refused(
        &ExportOptions {
            out_dir: file.join("sub"),
            ..ok.clone()
        },
        "--out",
        &["cannot write"],
    );
    // 8192² for an hour at 25 fps is terabytes.
    refused(
        &ExportOptions {
            size_px: 8192,
            fps: 25.0,
            duration_s: 3600.0,
            ..ok.clone()
        },
        "--out",
        &["not enough disk space", "MiB"],
    );
}

/// Written against the simulation API: a two-frame export of a real preset produces
/// correctly named, correctly sized frames.
#[test]
fn export_through_the_simulation_api() {
    let dir = fresh_dir("sim");
    let opts = ExportOptions {
        preset: "paper-delta-0.5".into(),
        overrides: vec!["simulation.particles=20000".into()],
        time_scale: 0.01,
        ..options(&dir, 2)
    };
    let s = run_export(&opts, false).unwrap();
    assert_eq!(s.frames_written, 2);
    assert_eq!(listing(&dir), ["frame_00001.png", "frame_00002.png"]);
    assert_eq!(
        png_info(&dir.join("frame_00002.png")),
        (512, 512, png::BitDepth::Eight, png::ColorType::Rgb)
    );
}
