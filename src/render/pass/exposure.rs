//! The exposure pass of the column-density look (`shaders/exposure.wgsl`): each view's
//! HDR target adds a sample of its log10 Σ to one histogram (accumulate phase); once
//! every view is in, the range is taken from it (resolve phase) into
//! [`Shared::column_range`], which the tone map reads. The range's meaning and its live
//! smoothing are in [`crate::render::exposure`]. Other looks skip this pass.

use super::frame::{Bindings, DomePass, Formats, Frame, Phase};
use crate::render::RenderError;
use crate::render::gpu::Gpu;
use crate::render::gpu::layout::{self, bind_group, sequential};
use crate::render::gpu::pipeline::{ComputePipelineDesc, compute_pipeline};
use crate::render::settings::Look;

/// Bins of the column-density histogram (`HIST_BINS` of `shaders/globals.wgsl`;
/// `tests/cpu/render_uniforms.rs` compares the two).
pub const HIST_BINS: u32 = 512;

/// About this many pixels per side are sampled for the histogram (every
/// [`histogram_stride`]-th pixel in x and y): 262,144 samples set a percentile to well
/// under one bin (1/32 decade).
const HISTOGRAM_SIDE: u32 = 512;

/// The histogram's sampling stride in both axes for targets of `size_px`.
pub fn histogram_stride(size_px: [u32; 2]) -> u32 {
    (size_px[0].min(size_px[1]) / HISTOGRAM_SIDE).max(1)
}

/// The histogram and the range taken from it.
pub struct ExposurePass {
    histogram_pipeline: wgpu::ComputePipeline,
    range_pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    histogram: wgpu::Buffer,
    /// One per HDR target.
    bind_groups: Vec<wgpu::BindGroup>,
}

impl ExposurePass {
    /// Both compute pipelines and the histogram buffer (compute passes: no format
    /// matters).
    pub fn new(gpu: &Gpu<'_>, _formats: Formats) -> Result<Self, RenderError> {
        // Constants, the HDR target, the histogram, the range.
        let layout = sequential(
            gpu.device,
            "exposure layout",
            wgpu::ShaderStages::COMPUTE,
            &[
                layout::constants(),
                layout::texture_2d(false),
                layout::storage_read_write(),
                layout::storage_read_write(),
            ],
        );
        let compute = |entry| {
            let desc = ComputePipelineDesc {
                shader: "exposure.wgsl",
                entry,
            };
            compute_pipeline(gpu.device, &desc, &layout)
        };
        let histogram_pipeline = compute("cs_histogram")?;
        let range_pipeline = compute("cs_range")?;
        let histogram = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("column-density histogram"),
            size: u64::from(HIST_BINS) * 4,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            histogram_pipeline,
            range_pipeline,
            layout,
            histogram,
            bind_groups: Vec::new(),
        })
    }

    /// Adds target `frame.slot`'s sample to the histogram (cleared first for slot 0).
    fn record_histogram(&self, encoder: &mut wgpu::CommandEncoder, frame: &Frame<'_>) {
        let Some(bind_group) = self.bind_groups.get(frame.slot) else {
            return;
        };
        if frame.slot == 0 {
            encoder.clear_buffer(&self.histogram, 0, None);
        }
        let stride = histogram_stride(frame.size_px);
        let (gx, gy) = (
            frame.size_px[0].div_ceil(stride).div_ceil(16),
            frame.size_px[1].div_ceil(stride).div_ceil(16),
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("column-density histogram"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, bind_group, &[]);
        pass.set_pipeline(&self.histogram_pipeline);
        pass.dispatch_workgroups(gx, gy, 1);
    }

    /// The range from the histogram (blended into the last one by the frame's range
    /// weight).
    fn record_range(&self, encoder: &mut wgpu::CommandEncoder) {
        let Some(bind_group) = self.bind_groups.first() else {
            return;
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("column-density range"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, bind_group, &[]);
        pass.set_pipeline(&self.range_pipeline);
        pass.dispatch_workgroups(1, 1, 1);
    }
}

impl DomePass for ExposurePass {
    fn bind(&mut self, gpu: &Gpu<'_>, b: &Bindings<'_>) -> Result<(), RenderError> {
        let shared = b.shared;
        self.bind_groups = b
            .targets
            .iter()
            .map(|t| {
                bind_group(
                    gpu.device,
                    "exposure bind group",
                    &self.layout,
                    &[
                        shared.constants.binding(),
                        wgpu::BindingResource::TextureView(&t.view),
                        self.histogram.as_entire_binding(),
                        shared.column_range.as_entire_binding(),
                    ],
                )
            })
            .collect();
        Ok(())
    }

    fn record(&self, encoder: &mut wgpu::CommandEncoder, phase: Phase, frame: &Frame<'_>) {
        if frame.settings.look != Look::ColumnDensity {
            return;
        }
        match phase {
            Phase::Accumulate => self.record_histogram(encoder, frame),
            Phase::Resolve => self.record_range(encoder),
            Phase::Output => {}
        }
    }
}
