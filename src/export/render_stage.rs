//! The export's render stage (thread `vplanet-export-render`): it owns the GPU, draws
//! every frame the simulation sends (the dome view, then the warp or the 360° resampling,
//! or the linear light of EXR frames) and hands the pixels to the frame encoders and the
//! video writer.

use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender};

use super::dome_output::DomeOutput;
use super::options::FrameFormat;
use super::pipeline::{ExportControl, StageResult};
use super::png_out::Pixels;
use super::source::FrameData;
use super::{ExportError, ExportOptions};
use crate::render::explorer::Explorer;
use crate::render::{DomeRenderer, GpuContext, OffscreenTarget, Scene, format_for_bit_depth};

/// Where the render stage sends each frame's pixels: the frame file encoders, the
/// video writer, or both.
pub(super) struct Sinks {
    pub(super) frames: Option<Sender<(u64, Arc<Pixels>)>>,
    pub(super) video: Option<Sender<(u64, Arc<Pixels>)>>,
}

impl Sinks {
    /// Sends frame `k` to every sink; false when one has stopped.
    pub(super) fn send(&self, k: u64, pixels: Pixels) -> bool {
        let pixels = Arc::new(pixels);
        [&self.frames, &self.video]
            .into_iter()
            .flatten()
            .all(|tx| tx.send((k, Arc::clone(&pixels))).is_ok())
    }
}

/// Stage 2's GPU state, owned by the render thread and dropped there.
pub(super) struct RenderStage {
    gpu: GpuContext,
    renderer: DomeRenderer,
    output: DomeOutput,
    target: OffscreenTarget,
    /// Frames of several clouds (the explorer) are placed by it.
    explorer: Explorer,
}

impl RenderStage {
    /// The GPU, the target of the frames' format, the dome renderer and what draws
    /// after it (warp, 360° resampling), and in words the adapter and the sprite path.
    pub(super) fn new(
        opts: &ExportOptions,
        progress: bool,
    ) -> Result<(Self, String, String), ExportError> {
        let gpu = GpuContext::new_headless()?;
        let adapter = gpu.adapter_summary();
        if progress {
            eprintln!("vplanet export: adapter {adapter}");
        }
        let linear = matches!(opts.frame_format, FrameFormat::Exr(_));
        let format = if linear {
            crate::render::caps::float_output_format(&gpu.adapter, gpu.device.features())
                .ok_or_else(|| crate::render::RenderError::Unsupported {
                    output: "EXR frames",
                    adapter: crate::render::gpu::describe_adapter(&gpu.adapter),
                    missing: "an Rgba32Float or Rgba16Float render target that can be copied out"
                        .into(),
                })?
        } else {
            format_for_bit_depth(&gpu.adapter, &gpu.device, opts.bit_depth)?
        };
        let size = opts.frame_size_px();
        let target = OffscreenTarget::new(&gpu.device, size, format)?;
        let (mut renderer, output) = DomeOutput::new(&gpu, opts, format)?;
        renderer.set_settings(opts.settings.clone())?;
        renderer.set_linear_output(linear)?;
        let sprites = renderer.sprites_in_use(&gpu.device, size).to_string();
        if progress {
            eprintln!("vplanet export: sprites {sprites}");
        }
        let stage = Self {
            gpu,
            renderer,
            output,
            target,
            explorer: Explorer::new(opts.explorer_layout),
        };
        Ok((stage, adapter, sprites))
    }

    /// Renders and reads back every frame the simulation sends, in order.
    pub(super) fn run(
        mut self,
        opts: &ExportOptions,
        frames: &Receiver<FrameData>,
        sinks: &Sinks,
        done: &Sender<StageResult>,
        stop: &ExportControl,
    ) -> Duration {
        let mut busy = Duration::ZERO;
        for frame in frames.iter() {
            if stop.is_cancelled() {
                break;
            }
            let t0 = Instant::now();
            let result = render_frame(
                &self.gpu,
                &mut self.renderer,
                &mut self.explorer,
                &mut self.output,
                &self.target,
                opts,
                &frame,
            );
            busy += t0.elapsed();
            match result {
                Ok(p) => {
                    if !sinks.send(frame.index, p) {
                        break;
                    }
                }
                Err(e) => {
                    let _ = done.send(Err(e));
                    break;
                }
            }
        }
        // GPU teardown on this thread, in dependency order, before it is joined:
        // resources first, then the context (device, adapter, instance).
        let Self {
            gpu,
            renderer,
            output,
            target,
            explorer: _,
        } = self;
        drop(output);
        drop(renderer);
        drop(target);
        drop(gpu);
        busy
    }
}

/// Uploads, renders and reads back one frame.
fn render_frame(
    gpu: &GpuContext,
    renderer: &mut DomeRenderer,
    explorer: &mut Explorer,
    output: &mut DomeOutput,
    target: &OffscreenTarget,
    opts: &ExportOptions,
    frame: &FrameData,
) -> Result<Pixels, ExportError> {
    renderer.set_settings(opts.frame_settings(frame.index))?;
    let particles = frame.particle_set();
    if frame.clouds.is_empty() {
        renderer.set_fixed_view(None);
        renderer.set_caption(opts.frame_caption(frame.index).as_ref())?;
        renderer.set_scene(Scene::from_box_size(frame.box_size));
        renderer.upload_particles(&gpu.device, &gpu.queue, &particles)?;
    } else {
        explorer.upload(
            renderer,
            &gpu.device,
            &gpu.queue,
            &particles,
            &frame.clouds,
            frame.box_size,
            opts.frame_caption(frame.index).as_ref(),
        )?;
    }
    output.render(gpu, renderer, target)?;
    if let FrameFormat::Exr(_) = opts.frame_format {
        return read_linear(gpu, renderer, output, target, opts, frame);
    }
    Ok(if opts.bit_depth == 8 {
        Pixels::Rgba8(target.read_rgba8(&gpu.device, &gpu.queue)?)
    } else {
        Pixels::Rgba16(target.read_rgba16(&gpu.device, &gpu.queue)?)
    })
}

/// The linear frame just drawn, read back, with the column density in its fourth
/// channel: drawn a second time in the column-density look when the frame's look is
/// the emission (whose fourth channel is no column density).
fn read_linear(
    gpu: &GpuContext,
    renderer: &mut DomeRenderer,
    output: &mut DomeOutput,
    target: &OffscreenTarget,
    opts: &ExportOptions,
    frame: &FrameData,
) -> Result<Pixels, ExportError> {
    use crate::render::Look;
    let mut rgb_sigma = target.read_rgba_f32(&gpu.device, &gpu.queue)?;
    let settings = opts.frame_settings(frame.index);
    if settings.look != Look::ColumnDensity {
        renderer.set_settings(crate::render::DomeSettings {
            look: Look::ColumnDensity,
            ..settings
        })?;
        output.render(gpu, renderer, target)?;
        let column = target.read_rgba_f32(&gpu.device, &gpu.queue)?;
        for (px, col) in rgb_sigma.chunks_exact_mut(4).zip(column.chunks_exact(4)) {
            px[3] = col[3];
        }
    }
    Ok(Pixels::Linear(rgb_sigma))
}
