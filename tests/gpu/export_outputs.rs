//! Production outputs: a video through Debian's ffmpeg (FFV1 exactly the PNG frames'
//! pixels, H.264 within a stated PSNR), linear-light EXR frames read back with this
//! crate and with OpenImageIO's `oiiotool`, frame ranges byte-identical to the whole
//! export, the refusal without ffmpeg, a killed video export, and `export --check`.
//!
//! ffmpeg and oiiotool are the oracles: missing, these tests fail naming the package
//! (`.ci/run` installs `ffmpeg` and `openimageio-tools`); they never skip.

use std::path::{Path, PathBuf};
use std::process::Command;

use vplanet::export::exr_out::{ExrSamples, read_exr};
use vplanet::export::video::{VideoCodec, VideoSpec};
use vplanet::export::{
    ExportControl, ExportOptions, ExportSummary, FrameFormat, SyntheticSource,
    run_export_with_source,
};

fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/test-outputs")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `frames` frames of 512² at 4 fps of the synthetic cloud (it turns and breathes with
/// time, so every frame differs).
fn options(dir: &Path, frames: u32) -> ExportOptions {
    ExportOptions {
        preset: "synthetic".into(),
        out_dir: dir.join("frames"),
        fps: 4.0,
        duration_s: f64::from(frames) / 4.0,
        time_scale: 0.5,
        size_px: 512,
        orbit_deg_per_s: 20.0,
        ..ExportOptions::default()
    }
}

fn export(opts: &ExportOptions) -> ExportSummary {
    run_export_with_source(opts, false, &ExportControl::new(), || {
        Ok(SyntheticSource::new(6_000, 7))
    })
    .unwrap()
}

fn tool(program: &str, package: &str, args: &[&str]) -> Vec<u8> {
    let out = Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{program} is needed ({e}): apt-get install {package}"));
    assert!(
        out.status.success(),
        "{program} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// Every frame of a video as raw `pix_fmt` samples, decoded by ffmpeg (accurate
/// rounding, chroma interpolated: the inverse of the export's conversion).
fn decode_video(path: &Path, pix_fmt: &str) -> Vec<u8> {
    tool(
        "ffmpeg",
        "ffmpeg",
        &[
            "-v",
            "error",
            "-i",
            path.to_str().unwrap(),
            "-vf",
            &format!("scale=flags=accurate_rnd+full_chroma_int,format={pix_fmt}"),
            "-f",
            "rawvideo",
            "-",
        ],
    )
}

/// The PNG frames of `opts`, in order, as raw RGB (8-bit bytes, or 16-bit samples as
/// little-endian bytes like ffmpeg's rgb48le).
fn png_frames(opts: &ExportOptions) -> Vec<u8> {
    let mut all = Vec::new();
    for k in opts.frames_to_write() {
        let file = std::fs::File::open(opts.frame_path(k)).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        if info.bit_depth == png::BitDepth::Sixteen {
            for s in buf.chunks_exact(2) {
                all.extend([s[1], s[0]]);
            }
        } else {
            all.extend(buf);
        }
    }
    all
}

/// FFV1 is lossless: the video decodes to exactly the PNG frames' pixels, 8-bit and
/// 16-bit, frame by frame, with duration × fps frames; and nothing but the video and
/// the frames is left in the folders.
#[test]
fn ffv1_video_is_the_png_frames_exactly() {
    for bit_depth in [8u8, 16] {
        let dir = fresh_dir(&format!("ffv1-{bit_depth}"));
        let video = dir.join("show.mkv");
        let opts = ExportOptions {
            bit_depth,
            video: Some(VideoSpec {
                path: video.clone(),
                codec: Some(VideoCodec::Ffv1),
                crf: None,
            }),
            ..options(&dir, 6)
        };
        let summary = export(&opts);
        assert_eq!(summary.frames_written, 6);
        assert!(summary.video_bytes > 0);
        let pix_fmt = if bit_depth == 8 { "rgb24" } else { "rgb48le" };
        let decoded = decode_video(&video, pix_fmt);
        let pngs = png_frames(&opts);
        let frame_bytes = 512 * 512 * 3 * usize::from(bit_depth / 8);
        assert_eq!(decoded.len(), 6 * frame_bytes, "decoded frame count");
        for (k, (v, p)) in decoded
            .chunks(frame_bytes)
            .zip(pngs.chunks(frame_bytes))
            .enumerate()
        {
            assert!(v == p, "{bit_depth}-bit frame {} differs", k + 1);
        }
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["frames", "show.mkv"]);
    }
}

/// PSNR of `a` against `b` (8-bit samples), dB.
fn psnr(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let se: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum();
    let mse = se / a.len() as f64;
    10.0 * (255.0f64 * 255.0 / mse).log10()
}

/// H.264 at the default quality (crf 18, 4:2:0): PSNR ≥ 40 dB against the PNG frames,
/// over all frames and in the worst frame, at 1024² (measured 41.5 and 41.0 dB; at
/// 512² this cloud's one-pixel sprites in saturated colours lose their chroma to the
/// 4:2:0 subsampling and measure 39.4 dB whatever the crf), with duration × fps
/// frames, frames on disk or not. Without `--out` no frame is written.
#[test]
fn h264_video_within_40_db_of_the_frames() {
    let dir = fresh_dir("h264");
    let opts = ExportOptions {
        video: Some(VideoSpec {
            path: dir.join("preview.mp4"),
            codec: None,
            crf: None,
        }),
        size_px: 1024,
        ..options(&dir, 8)
    };
    export(&opts);
    let decoded = decode_video(&dir.join("preview.mp4"), "rgb24");
    let pngs = png_frames(&opts);
    let frame_bytes = 1024 * 1024 * 3;
    assert_eq!(decoded.len(), 8 * frame_bytes, "decoded frame count");
    let all = psnr(&decoded, &pngs);
    let worst = decoded
        .chunks(frame_bytes)
        .zip(pngs.chunks(frame_bytes))
        .map(|(a, b)| psnr(a, b))
        .fold(f64::INFINITY, f64::min);
    eprintln!("h264: PSNR {all:.2} dB over all frames, worst frame {worst:.2} dB");
    assert!(all >= 40.0, "PSNR {all:.2} dB");
    assert!(worst >= 40.0, "worst frame {worst:.2} dB");

    // Only a video: no frame directory at all.
    let only = fresh_dir("h264-only");
    let opts = ExportOptions {
        write_frames: false,
        video: Some(VideoSpec {
            path: only.join("preview.mp4"),
            codec: Some(VideoCodec::H264),
            crf: Some(23),
        }),
        size_px: 1024,
        ..options(&only, 8)
    };
    let summary = export(&opts);
    assert_eq!(summary.frames_written, 8);
    assert!(!opts.out_dir.exists(), "frames written without --out");
    let decoded = decode_video(&only.join("preview.mp4"), "rgb24");
    assert_eq!(decoded.len(), 8 * frame_bytes);
}

/// A show exported as three ranges of frames writes byte-identical files to one
/// export of the whole show, PNG and EXR.
#[test]
fn three_ranges_equal_one_export() {
    for format in [FrameFormat::Png, FrameFormat::Exr(ExrSamples::Half)] {
        let dir = fresh_dir(&format!("ranges-{}", format.extension()));
        let whole = ExportOptions {
            frame_format: format,
            ..options(&dir.join("whole"), 7)
        };
        export(&whole);
        for [a, b] in [[1, 2], [3, 5], [6, 7]] {
            let part = ExportOptions {
                frame_numbers: Some([a, b]),
                ..ExportOptions {
                    frame_format: format,
                    ..options(&dir.join("parts"), 7)
                }
            };
            let s = export(&part);
            assert_eq!((s.first_frame, s.frames_written), (a - 1, b - a + 1));
        }
        let parts = options(&dir.join("parts"), 7).out_dir;
        for k in 0..7 {
            let name = whole.frame_name(k);
            let x = std::fs::read(whole.out_dir.join(&name)).unwrap();
            let y = std::fs::read(parts.join(&name)).unwrap();
            assert!(
                x == y,
                "{name} differs between the ranges and the whole export"
            );
        }
    }
}

/// EXR frames hold the renderer's linear values: read back with this crate they equal
/// a float render of the same frame (exactly for 32-bit floats; to half precision,
/// 2^-11 relative, for halves), and OpenImageIO (an independent reader) finds the same
/// per-channel means. Σ, the column density in mass per steradian, integrates over
/// the fisheye's solid angle to the cloud's mass 1 (every particle is in view; within
/// 2 %: sprite tails beyond the rim and the pixels' finite solid angle).
#[test]
fn exr_frames_hold_the_linear_values() {
    let dir = fresh_dir("exr");
    let float = ExportOptions {
        frame_format: FrameFormat::Exr(ExrSamples::Float),
        ..options(&dir.join("float"), 3)
    };
    export(&float);
    let half = ExportOptions {
        frame_format: FrameFormat::Exr(ExrSamples::Half),
        ..options(&dir.join("half"), 3)
    };
    export(&half);
    let reference = linear_render(&float, 2);
    let f = read_exr(&std::fs::read(float.frame_path(2)).unwrap()).unwrap();
    let h = read_exr(&std::fs::read(half.frame_path(2)).unwrap()).unwrap();
    assert_eq!((f.size_px, f.half, h.half), ([512, 512], false, true));
    assert!(
        f.rgb_sigma == reference,
        "32-bit EXR differs from the render"
    );
    for (i, (&hv, &rv)) in h.rgb_sigma.iter().zip(&reference).enumerate() {
        assert!(
            (hv - rv).abs() <= rv.abs() * 2f32.powi(-11) + 6e-8,
            "half sample {i}: {hv} against {rv}"
        );
    }

    // OpenImageIO's per-channel means against ours.
    let stats = tool(
        "oiiotool",
        "openimageio-tools",
        &[float.frame_path(2).to_str().unwrap(), "--printstats"],
    );
    let stats = String::from_utf8_lossy(&stats);
    let line = stats
        .lines()
        .find(|l| l.trim_start().starts_with("Stats Avg:"))
        .unwrap_or_else(|| panic!("no Stats Avg in oiiotool's output: {stats}"));
    let theirs: Vec<f64> = line
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let n = (512 * 512) as f64;
    assert_eq!(theirs.len(), 4, "{line}");
    for (c, &their) in theirs.iter().enumerate() {
        let ours: f64 = reference
            .iter()
            .skip(c)
            .step_by(4)
            .map(|&v| f64::from(v))
            .sum::<f64>()
            / n;
        assert!(
            // oiiotool prints six decimals.
            (their - ours).abs() <= 5e-7 + 1e-5 * ours.abs(),
            "channel {c}: oiiotool {their} against {ours}"
        );
    }

    // Σ over the fisheye's solid angle (equidistant: a pixel at angle θ from the zenith
    // subtends (θ_max / R)² sin θ / θ).
    let settings = float.frame_settings(2);
    let radius = 256.0f64;
    let theta_max = f64::from(settings.aperture_deg).to_radians() / 2.0;
    let mut mass = 0.0;
    for y in 0..512u32 {
        for x in 0..512u32 {
            let r = ((f64::from(x) + 0.5 - radius).powi(2) + (f64::from(y) + 0.5 - radius).powi(2))
                .sqrt();
            if r >= radius {
                continue;
            }
            let theta = r / radius * theta_max;
            let sinc = if theta > 0.0 {
                theta.sin() / theta
            } else {
                1.0
            };
            mass += f64::from(f.rgb_sigma[(y as usize * 512 + x as usize) * 4 + 3])
                * (theta_max / radius).powi(2)
                * sinc;
        }
    }
    assert!((mass - 1.0).abs() < 0.02, "Σ integrates to {mass}, not 1");
}

/// Frame `k` of `opts` drawn into a float target in linear output, read back.
fn linear_render(opts: &ExportOptions, k: u64) -> Vec<f32> {
    use vplanet::export::{FrameData, FrameRequest, FrameSource};
    use vplanet::render::{DomeRenderer, GpuContext, OffscreenTarget, ParticleSet, Scene};
    let gpu = GpuContext::new_headless().unwrap();
    let format = vplanet::render::caps::float_output_format(&gpu.adapter, gpu.device.features())
        .expect("a float render target");
    let mut renderer = DomeRenderer::new(&gpu.device, &gpu.queue, format).unwrap();
    renderer.set_settings(opts.frame_settings(k)).unwrap();
    renderer.set_linear_output(true).unwrap();
    let mut source = SyntheticSource::new(6_000, 7);
    let mut frame = FrameData::default();
    let request = FrameRequest {
        time: opts.frame_time(k),
        quantity: opts.settings.color_quantity,
    };
    source.fill(request, &mut frame).unwrap();
    renderer.set_scene(Scene::from_box_size(frame.box_size));
    renderer
        .upload_particles(
            &gpu.device,
            &gpu.queue,
            &ParticleSet {
                x: &frame.x,
                y: &frame.y,
                z: &frame.z,
                quantity: (!frame.quantity.is_empty()).then_some(frame.quantity.as_slice()),
                density: (!frame.density.is_empty()).then_some(frame.density.as_slice()),
                particle_type: None,
            },
        )
        .unwrap();
    let target = OffscreenTarget::new(&gpu.device, [512, 512], format).unwrap();
    renderer
        .render(&gpu.device, &gpu.queue, target.view(), [512, 512])
        .unwrap();
    target.read_rgba_f32(&gpu.device, &gpu.queue).unwrap()
}

fn vplanet() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vplanet"));
    c.env(
        "XDG_RUNTIME_DIR",
        std::env::var_os("XDG_RUNTIME_DIR").unwrap_or_else(|| "/tmp".into()),
    );
    c
}

/// Without ffmpeg the export is refused before any work, naming the install command;
/// no folder, frame or video is created.
#[test]
fn video_without_ffmpeg_is_refused() {
    let dir = fresh_dir("no-ffmpeg");
    let out = vplanet()
        .env("VPLANET_FFMPEG", dir.join("no-such-ffmpeg"))
        .args([
            "export",
            "--particles",
            "2000",
            "--size",
            "512",
            "--duration",
            "1",
        ])
        .arg("--out")
        .arg(dir.join("frames"))
        .arg("--video")
        .arg(dir.join("v.mp4"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "accepted: {stderr}");
    assert!(
        stderr.contains("apt-get install ffmpeg") && stderr.contains("--video"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "{stderr}");
}

/// A video export killed (SIGKILL) while encoding leaves nothing under the video's
/// name; the same export run again makes the whole video.
#[test]
fn killed_video_export_leaves_no_video() {
    let dir = fresh_dir("killed-video");
    let video = dir.join("show.mp4");
    let args = |c: &mut Command| {
        c.args(["export", "--particles", "3000", "--size", "512"])
            .args(["--fps", "8", "--duration", "3", "--video"])
            .arg(&video);
    };
    let mut cmd = vplanet();
    args(&mut cmd);
    let mut child = cmd.stderr(std::process::Stdio::null()).spawn().unwrap();
    let part = dir.join(".show.mp4.part");
    let until = std::time::Instant::now() + std::time::Duration::from_secs(300);
    while !part.is_file() {
        assert!(std::time::Instant::now() < until, "ffmpeg never started");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the export ended early"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!video.exists(), "a killed export left {}", video.display());

    let mut again = vplanet();
    args(&mut again);
    let out = again.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoded = decode_video(&video, "rgb24");
    assert_eq!(decoded.len(), 24 * 512 * 512 * 3, "decoded frame count");
}

/// `export --check` passes a complete export and fails, naming them, a deleted
/// frame, a truncated frame and a temporary file a killed export left.
#[test]
fn check_finds_missing_and_torn_frames() {
    let dir = fresh_dir("check");
    let opts = options(&dir, 6);
    export(&opts);
    let check = |extra: &[&str]| {
        let out = vplanet()
            .arg("export")
            .arg("--check")
            .arg(&opts.out_dir)
            .args(extra)
            .output()
            .unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
        )
    };
    let (ok, report) = check(&[]);
    assert!(ok, "{report}");
    assert!(report.contains("6 frames found, expected 1..6"), "{report}");
    // Seven expected: the last one is missing.
    let (ok, report) = check(&["--fps", "4", "--duration", "1.75"]);
    assert!(!ok && report.contains("missing 1: 7"), "{report}");

    std::fs::remove_file(opts.frame_path(2)).unwrap();
    let torn = opts.frame_path(4);
    let bytes = std::fs::read(&torn).unwrap();
    std::fs::write(&torn, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(opts.temp_path(5), b"half a frame").unwrap();
    let (ok, report) = check(&[]);
    assert!(!ok, "{report}");
    assert!(report.contains("missing 1: 3"), "{report}");
    assert!(report.contains("damaged frame_00005.png"), "{report}");
    assert!(report.contains(".frame_00006.png.tmp"), "{report}");
    assert!(report.trim_end().ends_with("FAILED"), "{report}");
}

/// A range exported from a restart file (`vplanet run --snapshot-every` wrote it) is
/// byte-identical to the same frames of the export from t = 0; a range starting
/// before the file's time is refused before any work, naming the first frame allowed.
#[test]
fn range_from_a_restart_file_equals_the_whole_export() {
    let dir = fresh_dir("restart-range");
    let run = |c: &mut Command| {
        let out = c.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    run(vplanet()
        .args(["run", "--particles", "20000", "--until", "0.3"])
        .args(["--snapshot-every", "0.25", "--snapshots"])
        .arg(dir.join("snaps")));
    let export = ["--fps", "8", "--duration", "0.75", "--size", "512"];
    run(vplanet()
        .args(["export", "--particles", "20000"])
        .args(export)
        .arg("--out")
        .arg(dir.join("whole")));
    let restart = dir.join("snaps/snap_001.hdf5");
    run(vplanet()
        .arg("export")
        .arg("--restart")
        .arg(&restart)
        .args(export)
        .args(["--frames", "3..6", "--out"])
        .arg(dir.join("part")));
    for k in 3..=6 {
        let name = format!("frame_{k:05}.png");
        let x = std::fs::read(dir.join("whole").join(&name)).unwrap();
        let y = std::fs::read(dir.join("part").join(&name)).unwrap();
        assert!(x == y, "{name} from the restart differs");
    }
    let out = vplanet()
        .arg("export")
        .arg("--restart")
        .arg(&restart)
        .args(export)
        .args(["--frames", "2..6", "--out"])
        .arg(dir.join("early"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("t = 0.25") && stderr.contains("starting at frame 3"),
        "{stderr}"
    );
    assert!(!dir.join("early").exists());
}
