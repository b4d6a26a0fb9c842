//! The rendering and export benchmark (`vplanet bench-render`).
//!
//! Measures, on whatever adapter `GpuContext::new_headless` opens (lavapipe here):
//! median ms per frame (render + readback) for N particles at each size, in the default
//! column-density look and in the earlier default (emission look, box camera), each drawn
//! by every sprite path (compute, CPU, triangles, interleaved so all see the same machine
//! load), PNG encode ms per frame at the largest size, the export pipeline's
//! frames/s end to end against the slowest stage (with the sprite path `auto` picks),
//! and ffmpeg's encode cost per frame for each video codec (the same rendered frames
//! fed to each, the render not counted).

use std::time::Instant;

use super::png_out::{Pixels, encode_png};
use super::video::{Ffmpeg, VideoCodec, VideoSpec, VideoWriter};
use super::{ExportControl, ExportError, ExportOptions, SyntheticSource, run_export_with_source};
use crate::render::synthetic::SyntheticCloud;
use crate::render::{
    CameraMode, DomeRenderer, DomeSettings, GpuContext, Look, OffscreenTarget, Scene, SpritePath,
};

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Particles (default 1,000,000).
    pub particles: usize,
    /// Frame sides to time (default 1024, 2048, 4096).
    pub sizes_px: Vec<u32>,
    /// Timed repetitions per size after one warm-up (default 5).
    pub repeats: usize,
    /// Frames of the end-to-end export (default 12).
    pub export_frames: u32,
    /// Frame side of the end-to-end export (default 2048).
    pub export_size_px: u32,
    /// Where the export writes (default `target/bench-export`; emptied first).
    pub export_dir: std::path::PathBuf,
    /// Frames fed to each video codec (default 8; 0 skips the video timing), of the
    /// export's size.
    pub video_frames: u32,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            particles: 1_000_000,
            sizes_px: vec![1024, 2048, 4096],
            repeats: 5,
            export_frames: 12,
            export_size_px: 2048,
            export_dir: "target/bench-export".into(),
            video_frames: 8,
        }
    }
}

/// Median render + readback times of one look by each sprite path, milliseconds.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct PathTiming {
    /// The compute path.
    pub compute_ms: f64,
    /// The CPU path (with its coarse sums, the default).
    pub cpu_ms: f64,
    /// The CPU path with every sprite summed at full resolution
    /// (`coarse_sprites = false`).
    pub cpu_full_ms: f64,
    /// The triangle path.
    pub triangles_ms: f64,
}

impl std::fmt::Display for PathTiming {
    /// `compute X ms (Nx), cpu Y ms (Mx), triangles Z ms`: each path's time and how many
    /// times faster than the triangles it is.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let speedup = |ms: f64| self.triangles_ms / ms.max(1e-9);
        write!(
            f,
            "compute {:.1} ms ({:.2}x), cpu {:.1} ms ({:.2}x; full resolution {:.1} ms, {:.2}x), \
             triangles {:.1} ms",
            self.compute_ms,
            speedup(self.compute_ms),
            self.cpu_ms,
            speedup(self.cpu_ms),
            self.cpu_full_ms,
            speedup(self.cpu_full_ms),
            self.triangles_ms
        )
    }
}

/// Timings of one size.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SizeTiming {
    /// Frame side, pixels.
    pub size_px: u32,
    /// The default column-density look.
    pub column: PathTiming,
    /// The earlier default view (emission look, box camera, tilt 0).
    pub emission: PathTiming,
    /// Median readback share, milliseconds.
    pub readback_median_ms: f64,
    /// The path `auto` picks here, and why.
    pub auto_path: String,
}

/// Benchmark results (`vplanet bench-render --json` prints them as they are here).
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchReport {
    /// Adapter.
    pub adapter: String,
    /// Particles.
    pub particles: usize,
    /// Per size.
    pub sizes: Vec<SizeTiming>,
    /// Frame side used for the PNG timing (largest of `sizes_px`).
    pub png_size_px: u32,
    /// Median PNG encode time per frame (one thread), milliseconds.
    pub png_encode_median_ms: f64,
    /// Encoded bytes of that frame.
    pub png_bytes: usize,
    /// End-to-end export.
    pub export: super::ExportSummary,
    /// The same export with every sprite summed at full resolution
    /// (`coarse_sprites = false`), run just before it.
    pub export_full_resolution: super::ExportSummary,
    /// Frame side of the export.
    pub export_size_px: u32,
    /// ffmpeg's cost per codec at the export's size (empty when skipped).
    pub video: Vec<CodecTiming>,
    /// Why the video timing did not run (ffmpeg missing), if it did not.
    pub video_skipped: Option<String>,
}

/// One codec's encode cost.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CodecTiming {
    /// The codec (its default container).
    pub codec: String,
    /// Median wall-clock ms per frame from the first frame written to the file renamed
    /// (ffmpeg's own threads included).
    pub ms_per_frame: f64,
    /// Bytes per frame of the video.
    pub bytes_per_frame: f64,
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "adapter: {}", self.adapter)?;
        writeln!(f, "particles: {}", self.particles)?;
        for s in &self.sizes {
            writeln!(
                f,
                "render {0}x{0} (ms/frame with readback, {1:.1} ms of it readback; auto draws \
                 {2}):\n  column density: {3}\n  emission:       {4}",
                s.size_px, s.readback_median_ms, s.auto_path, s.column, s.emission
            )?;
        }
        writeln!(
            f,
            "PNG encode {0}x{0} 8-bit: median {1:.1} ms/frame ({2:.1} MiB)",
            self.png_size_px,
            self.png_encode_median_ms,
            self.png_bytes as f64 / 1048576.0
        )?;
        let e = &self.export;
        write!(
            f,
            "export {0}x{0}, {1} frames: {2:.2} frames/s end to end; stages: sim {3:.1} ms, \
             render {4:.1} ms, PNG {5:.1} ms x{6} threads per frame -> slowest stage allows \
             {7:.2} frames/s ({8:.0} % of it reached); sprites {9}",
            self.export_size_px,
            e.frames_written,
            e.frames_per_s,
            e.sim_ms_per_frame,
            e.render_ms_per_frame,
            e.encode_ms_per_frame,
            e.encoder_threads,
            e.slowest_stage_frames_per_s(),
            100.0 * e.frames_per_s / e.slowest_stage_frames_per_s().max(1e-9),
            e.sprites
        )?;
        write!(
            f,
            "\n  (every sprite at full resolution: {:.2} frames/s, render {:.1} ms)",
            self.export_full_resolution.frames_per_s,
            self.export_full_resolution.render_ms_per_frame
        )?;
        if let Some(why) = &self.video_skipped {
            write!(f, "\nvideo encode: not timed ({why})")?;
        }
        for c in &self.video {
            write!(
                f,
                "\nvideo encode {0}x{0} {1}: median {2:.1} ms/frame ({3:.0} KiB/frame)",
                self.export_size_px,
                c.codec,
                c.ms_per_frame,
                c.bytes_per_frame / 1024.0
            )?;
        }
        Ok(())
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the benchmark.
pub fn run(opts: &BenchOptions) -> Result<BenchReport, ExportError> {
    let gpu = GpuContext::new_headless()?;
    let cloud = SyntheticCloud::new(opts.particles, 11, 1.0, 3.2);
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let mut renderer = DomeRenderer::new(&gpu.device, &gpu.queue, format)?;
    renderer.set_scene(Scene::from_box_size([3.2; 3]));
    renderer.set_settings(DomeSettings::default())?;
    renderer.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())?;
    let emission_settings = DomeSettings {
        look: Look::Emission,
        camera: CameraMode::Box,
        tilt_deg: 0.0,
        ..DomeSettings::default()
    };
    let mut sizes = Vec::new();
    let mut last_pixels = None;
    let with_path = |base: &DomeSettings, sprites: SpritePath| DomeSettings {
        sprites,
        ..base.clone()
    };
    let full = |base: &DomeSettings| DomeSettings {
        sprites: SpritePath::Cpu,
        coarse_sprites: false,
        ..base.clone()
    };
    for &size in &opts.sizes_px {
        let target = OffscreenTarget::new(&gpu.device, [size, size], format)?;
        // Per (look, path): render + readback times; and the readback alone.
        let mut times: [Vec<f64>; 8] = Default::default();
        let mut readback = Vec::new();
        for rep in 0..=opts.repeats.max(1) {
            let column = DomeSettings::default();
            let runs = [
                with_path(&emission_settings, SpritePath::Compute),
                with_path(&emission_settings, SpritePath::Cpu),
                with_path(&emission_settings, SpritePath::Triangles),
                with_path(&column, SpritePath::Triangles),
                with_path(&column, SpritePath::Cpu),
                with_path(&column, SpritePath::Compute),
                full(&column),
                full(&emission_settings),
            ];
            for (k, settings) in runs.into_iter().enumerate() {
                renderer.set_settings(settings)?;
                let t0 = Instant::now();
                renderer.render(&gpu.device, &gpu.queue, target.view(), [size, size])?;
                // Wait for the GPU so the readback is timed on its own.
                let _ = gpu.device.poll(wgpu::PollType::wait_indefinitely());
                let t1 = Instant::now();
                let px = target.read_rgba8(&gpu.device, &gpu.queue)?;
                let t2 = Instant::now();
                if rep > 0 {
                    times[k].push((t2 - t0).as_secs_f64() * 1e3);
                    readback.push((t2 - t1).as_secs_f64() * 1e3);
                }
                last_pixels = Some((size, px));
            }
        }
        renderer.set_settings(DomeSettings::default())?;
        let [
            e_compute,
            e_cpu,
            e_triangles,
            c_triangles,
            c_cpu,
            c_compute,
            c_cpu_full,
            e_cpu_full,
        ] = times.map(median);
        sizes.push(SizeTiming {
            size_px: size,
            column: PathTiming {
                compute_ms: c_compute,
                cpu_ms: c_cpu,
                cpu_full_ms: c_cpu_full,
                triangles_ms: c_triangles,
            },
            emission: PathTiming {
                compute_ms: e_compute,
                cpu_ms: e_cpu,
                cpu_full_ms: e_cpu_full,
                triangles_ms: e_triangles,
            },
            readback_median_ms: median(readback),
            auto_path: renderer
                .sprites_in_use(&gpu.device, [size, size])
                .to_string(),
        });
    }
    let (png_size_px, png_encode_median_ms, png_bytes) = time_png(last_pixels, opts.repeats)?;
    drop(renderer);
    drop(gpu);

    let (export_full_resolution, export) = time_export(opts)?;
    let (video, video_skipped) = if opts.video_frames == 0 {
        (Vec::new(), Some("--video-frames 0".into()))
    } else {
        time_video(opts)?
    };
    let _ = std::fs::remove_dir_all(&opts.export_dir);
    Ok(BenchReport {
        adapter: export.adapter.clone(),
        particles: opts.particles,
        sizes,
        png_size_px,
        png_encode_median_ms,
        png_bytes,
        export,
        export_full_resolution,
        export_size_px: opts.export_size_px,
        video,
        video_skipped,
    })
}

/// PNG encode time of the last frame drawn (its side, the median ms, its bytes).
fn time_png(
    last_pixels: Option<(u32, Vec<u8>)>,
    repeats: usize,
) -> Result<(u32, f64, usize), ExportError> {
    Ok(match last_pixels {
        Some((size, px)) => {
            let pixels = Pixels::Rgba8(px);
            let mut t = Vec::new();
            let mut bytes = 0;
            for _ in 0..repeats.max(1) {
                let t0 = Instant::now();
                bytes = encode_png(1, [size, size], &pixels)?.len();
                t.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            (size, median(t), bytes)
        }
        None => (0, 0.0, 0),
    })
}

/// The end-to-end export of the synthetic cloud, first with every sprite at full
/// resolution (`coarse_sprites = false`), then with the default settings.
fn time_export(
    opts: &BenchOptions,
) -> Result<(super::ExportSummary, super::ExportSummary), ExportError> {
    let _ = std::fs::remove_dir_all(&opts.export_dir);
    let export_opts = ExportOptions {
        preset: "synthetic".into(),
        out_dir: opts.export_dir.clone(),
        fps: 30.0,
        duration_s: f64::from(opts.export_frames.max(1)) / 30.0,
        size_px: opts.export_size_px,
        ..ExportOptions::default()
    };
    let n = opts.particles;
    let full_opts = ExportOptions {
        settings: DomeSettings {
            coarse_sprites: false,
            ..export_opts.settings.clone()
        },
        ..export_opts.clone()
    };
    let export_full_resolution =
        run_export_with_source(&full_opts, false, &ExportControl::new(), move || {
            Ok(SyntheticSource::new(n, 11))
        })?;
    let _ = std::fs::remove_dir_all(&opts.export_dir);
    let export = run_export_with_source(&export_opts, false, &ExportControl::new(), move || {
        Ok(SyntheticSource::new(n, 11))
    })?;
    Ok((export_full_resolution, export))
}

/// ffmpeg's encode cost per frame for each codec: `video_frames` frames of the
/// synthetic cloud turning, rendered once at the export's size, fed to each codec
/// (interleaved over up to three repetitions), the median of the wall time per frame.
fn time_video(opts: &BenchOptions) -> Result<(Vec<CodecTiming>, Option<String>), ExportError> {
    let probe = opts.export_dir.join("bench.mp4");
    let ffmpeg = match Ffmpeg::find(&probe) {
        Ok(f) => f,
        Err(e) => return Ok((Vec::new(), Some(e.to_string()))),
    };
    let size = opts.export_size_px;
    let frames = {
        let gpu = GpuContext::new_headless()?;
        let cloud = SyntheticCloud::new(opts.particles, 11, 1.0, 3.2);
        let format = wgpu::TextureFormat::Rgba8UnormSrgb;
        let mut renderer = DomeRenderer::new(&gpu.device, &gpu.queue, format)?;
        renderer.set_scene(Scene::from_box_size([3.2; 3]));
        renderer.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())?;
        let target = OffscreenTarget::new(&gpu.device, [size, size], format)?;
        let mut frames = Vec::new();
        for k in 0..opts.video_frames {
            renderer.set_settings(DomeSettings {
                orbit_yaw_deg: 3.0 * k as f32,
                ..DomeSettings::default()
            })?;
            renderer.render(&gpu.device, &gpu.queue, target.view(), [size, size])?;
            frames.push(Pixels::Rgba8(target.read_rgba8(&gpu.device, &gpu.queue)?));
        }
        frames
    };
    let codecs = [
        (VideoCodec::H264, "mp4"),
        (VideoCodec::Hevc, "mp4"),
        (VideoCodec::Prores, "mov"),
        (VideoCodec::Ffv1, "mkv"),
    ];
    std::fs::create_dir_all(&opts.export_dir).map_err(|source| ExportError::Io {
        path: opts.export_dir.clone(),
        source,
    })?;
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); codecs.len()];
    let mut bytes = vec![0u64; codecs.len()];
    for _ in 0..opts.repeats.clamp(1, 3) {
        for (i, &(codec, ext)) in codecs.iter().enumerate() {
            if ffmpeg.require_encoder(codec).is_err() {
                continue;
            }
            let spec = VideoSpec {
                path: opts.export_dir.join(format!("bench-{codec}.{ext}")),
                codec: Some(codec),
                crf: None,
            };
            let _ = std::fs::remove_file(&spec.path);
            let t0 = Instant::now();
            let mut writer = VideoWriter::start(&ffmpeg, &spec, [size, size], 30.0, 8)?;
            for p in &frames {
                writer.write_frame(p)?;
            }
            bytes[i] = writer.finish()?;
            times[i].push(t0.elapsed().as_secs_f64() * 1e3 / frames.len() as f64);
        }
    }
    let timings = codecs
        .iter()
        .zip(times)
        .zip(bytes)
        .filter(|((_, t), _)| !t.is_empty())
        .map(|(((codec, ext), t), b)| CodecTiming {
            codec: format!("{codec} (.{ext})"),
            ms_per_frame: median(t),
            bytes_per_frame: b as f64 / frames.len() as f64,
        })
        .collect();
    Ok((timings, None))
}
