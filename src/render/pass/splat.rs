//! The compute path of the sprite pass (`shaders/splat.wgsl`,
//! `shaders/splat_resolve.wgsl`): every particle's footprint visited pixel by pixel by
//! compute threads, added into 64-bit fixed-point sums, then resolved into the HDR
//! target by one full-screen triangle.
//!
//! Why: two triangles per particle cost the rasteriser its set-up per triangle whatever
//! the footprint, and a software rasteriser spends nearly all of a frame there
//! (docs/performance.md, "Compute sprites"). Here the cost is the pixels the
//! footprints cover plus one clear and one resolve of the frame.
//!
//! Fixed point, not floats: integer additions give the same sum in any order, so the
//! frame is identical to the bit on every run however the threads interleave. Each sum
//! is two u32 words (low, high); [`FixedPoint::for_frame`] picks the unit so that no
//! pixel can reach 2^62 of them.

use super::frame::{Bindings, Frame, HdrTarget, Prepare};
use super::splat_cpu::CpuSplat;
use crate::render::RenderError;
use crate::render::gpu::Gpu;
use crate::render::gpu::layout::{self, bind_group, sequential};
use crate::render::gpu::pipeline::{
    ComputePipelineDesc, RenderPipelineDesc, begin_pass, compute_pipeline, render_pipeline,
};
use crate::render::particles::INSTANCE_STRIDE;
use crate::render::settings::{ColorQuantity, DomeSettings, Look, SpritePath};

/// Threads per workgroup of both splat entry points (`SPLAT_GROUP` of `splat.wgsl`).
pub const SPLAT_GROUP: u32 = 64;
/// Threads per particle of the small footprints (`LANES` of `splat.wgsl`).
pub const LANES: u32 = 8;
/// Workgroups of the large-footprint entry point: each takes every this-many-th large
/// footprint.
const LARGE_GROUPS: u32 = 512;
/// The splat's grid of workgroups is this wide (and as many rows as it takes): one
/// dimension holds at most 65,535.
const GROUPS_PER_ROW: u32 = 32_768;
/// Bytes of one channel's sum of one pixel: two u32 words.
const SUM_BYTES: u64 = 8;
/// The gaussian's integral over its disc in sigma² units (`GAUSS_NORM` of
/// `footprint.wgsl`): 2π (1 − t − t·9/2) / (1 − t) with t = e^(−9/2).
pub(super) const GAUSS_NORM: f64 = {
    let t = 0.011_108_996_538_242_3_f64;
    2.0 * std::f64::consts::PI * (1.0 - t - t * 4.5) / (1.0 - t)
};
/// The most units one particle adds to one pixel: a value fits the low word, and the
/// sum of 2^32 of them fits 64 bits.
const VALUE_CEILING: f64 = 2_147_483_648.0; // 2^31

/// Who makes the fixed-point sums.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SumsBy {
    /// Compute shaders (`splat.wgsl`).
    Compute,
    /// The CPU ([`super::splat_cpu`]).
    Cpu,
}

/// Who makes the sums for `path` on an adapter that is (`software`) or is not a CPU
/// (`None`: the triangles draw).
pub fn sums_by(path: SpritePath, software: bool) -> Option<SumsBy> {
    match path {
        SpritePath::Compute => Some(SumsBy::Compute),
        SpritePath::Cpu => Some(SumsBy::Cpu),
        SpritePath::Triangles => None,
        SpritePath::Auto if software => Some(SumsBy::Cpu),
        SpritePath::Auto => Some(SumsBy::Compute),
    }
}

/// Whether `device` runs on the CPU (lavapipe, llvmpipe, WARP).
pub fn is_software(device: &wgpu::Device) -> bool {
    device.adapter_info().device_type == wgpu::DeviceType::Cpu
}

/// Channels of the sums for `settings`: one where every particle has the frame's colour
/// (column density; a fixed emission colour), applied when resolved; else three.
pub fn channels(settings: &DomeSettings) -> u32 {
    if settings.look == Look::ColumnDensity || settings.color_quantity == ColorQuantity::Fixed {
        1
    } else {
        3
    }
}

/// The fixed-point unit of a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedPoint {
    /// Units per unit of accumulated flux.
    pub scale: f32,
    /// Its inverse.
    pub unscale: f32,
}

impl FixedPoint {
    /// The unit for particles none of which has more flux than `brightest`, drawn no
    /// narrower than `min_sigma_px`: a particle adds at most
    /// `brightest / (GAUSS_NORM min_sigma_px²)` to a pixel (its colour is at most 1 per
    /// channel), which is made 2^31 units. A pixel's sum of fewer than 2^32 particles
    /// then stays below 2^63. The rounding to whole units is at most half a unit per
    /// particle and pixel: 2^-32 of the brightest possible particle's peak.
    pub fn for_frame(brightest: f32, min_sigma_px: f32) -> Self {
        let peak = f64::from(brightest) / (GAUSS_NORM * f64::from(min_sigma_px).powi(2));
        if !(peak.is_finite() && peak > 0.0) {
            return Self {
                scale: 0.0,
                unscale: 0.0,
            };
        }
        // A smaller scale than asked (f32's range) only leaves more room.
        let scale = (VALUE_CEILING / peak).min(f64::from(f32::MAX) / 4.0);
        // f32 rounding of the scale must not take the peak over 2^31: one ulp less.
        let scale = (scale as f32).next_down();
        Self {
            scale,
            unscale: 1.0 / scale,
        }
    }
}

/// Why the compute path does not draw a frame (the triangles draw it).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SplatUnavailable {
    /// The sums do not fit one storage buffer of the device.
    #[error(
        "the fixed-point sums of a {width}x{height} frame with {channels} channel(s) take \
         {bytes} bytes, and the device allows {limit} in one storage buffer"
    )]
    SumsTooLarge {
        /// Frame width, pixels.
        width: u32,
        /// Frame height, pixels.
        height: u32,
        /// Channels summed.
        channels: u32,
        /// Bytes the sums take.
        bytes: u64,
        /// The device's limit.
        limit: u64,
    },
    /// The particles do not fit one storage buffer of the device.
    #[error(
        "{particles} particles take {bytes} bytes, and the device allows {limit} in one \
         storage buffer"
    )]
    ParticlesTooLarge {
        /// Particle capacity of the instance buffer.
        particles: u64,
        /// Its bytes.
        bytes: u64,
        /// The device's limit.
        limit: u64,
    },
    /// Too few storage buffers per compute shader.
    #[error("compute sprites need 4 storage buffers per shader stage; the device allows {0}")]
    StorageBuffers(u32),
}

/// The largest storage buffer binding of a device with `limits`.
fn binding_limit(limits: &wgpu::Limits) -> u64 {
    limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size)
}

/// Whether a device with `limits` can splat a frame of `size_px` with `channels` and an
/// instance buffer of `instance_bytes`.
pub fn check(
    limits: &wgpu::Limits,
    size_px: [u32; 2],
    channels: u32,
    instance_bytes: u64,
) -> Result<(), SplatUnavailable> {
    if limits.max_storage_buffers_per_shader_stage < 4 {
        return Err(SplatUnavailable::StorageBuffers(
            limits.max_storage_buffers_per_shader_stage,
        ));
    }
    let limit = binding_limit(limits);
    let [width, height] = size_px;
    let bytes = u64::from(width) * u64::from(height) * u64::from(channels) * SUM_BYTES;
    if bytes > limit {
        return Err(SplatUnavailable::SumsTooLarge {
            width,
            height,
            channels,
            bytes,
            limit,
        });
    }
    if instance_bytes > limit {
        return Err(SplatUnavailable::ParticlesTooLarge {
            particles: instance_bytes / INSTANCE_STRIDE,
            bytes: instance_bytes,
            limit,
        });
    }
    Ok(())
}

/// The buffers and bind groups of one target size, channel count and instance buffer.
struct Bound {
    size_px: [u32; 2],
    channels: u32,
    instances: wgpu::Buffer,
    sums: wgpu::Buffer,
    /// The large footprints' count and indices (one per particle the instance buffer
    /// holds, plus the count).
    large: wgpu::Buffer,
    splat_group: wgpu::BindGroup,
    resolve_group: wgpu::BindGroup,
}

/// The fixed-point sums of the compute and CPU paths: the compute pipelines, the
/// resolve, and, once bound, the buffers.
pub struct SplatSums {
    splat: wgpu::ComputePipeline,
    splat_large: wgpu::ComputePipeline,
    resolve: wgpu::RenderPipeline,
    splat_layout: wgpu::BindGroupLayout,
    resolve_layout: wgpu::BindGroupLayout,
    limits: wgpu::Limits,
    /// The device is a CPU (`SpritePath::Auto` makes the sums on the CPU there).
    software: bool,
    bound: Option<Bound>,
    /// The CPU path's buffers.
    cpu: CpuSplat,
}

impl SplatSums {
    /// The pipelines, resolving into HDR targets of `hdr`.
    pub fn new(gpu: &Gpu<'_>, hdr: wgpu::TextureFormat) -> Result<Self, RenderError> {
        // Constants, colour table, its sampler, instances, sums, large footprints.
        let splat_layout = sequential(
            gpu.device,
            "splat layout",
            wgpu::ShaderStages::COMPUTE,
            &[
                layout::constants(),
                layout::texture_2d(true),
                layout::sampler(),
                layout::constants(),
                layout::storage_read_write(),
                layout::storage_read_write(),
            ],
        );
        // Constants, sums.
        let resolve_layout = sequential(
            gpu.device,
            "splat resolve layout",
            wgpu::ShaderStages::FRAGMENT,
            &[layout::constants(), layout::constants()],
        );
        let compute = |entry| {
            let desc = ComputePipelineDesc {
                shader: "splat.wgsl",
                entry,
            };
            compute_pipeline(gpu.device, &desc, &splat_layout)
        };
        let splat = compute("cs_splat")?;
        let splat_large = compute("cs_splat_large")?;
        let resolve = render_pipeline(
            gpu.device,
            &RenderPipelineDesc {
                label: "splat resolve pipeline",
                shader: "splat_resolve.wgsl",
                vertex: "vs_fullscreen",
                fragment: "fs_resolve",
                buffers: &[],
                format: hdr,
                blend: None,
            },
            &resolve_layout,
        )?;
        Ok(Self {
            splat,
            splat_large,
            resolve,
            splat_layout,
            resolve_layout,
            limits: gpu.device.limits(),
            software: is_software(gpu.device),
            bound: None,
            cpu: CpuSplat::default(),
        })
    }

    /// Makes the sums for the targets' size and the settings' channels (kept while
    /// neither changes) and the bind groups over `b`. Binds nothing where the sums
    /// cannot be used for these frames; makes nothing while `b.settings` ask for the
    /// triangles.
    pub fn bind(&mut self, gpu: &Gpu<'_>, b: &Bindings<'_>) -> Result<(), RenderError> {
        let (Some(target), Some(instances)) = (b.targets.first(), &b.particles.instances) else {
            self.bound = None;
            return Ok(());
        };
        let size_px = target.size_px;
        let channels = channels(b.settings);
        if check(&self.limits, size_px, channels, instances.size()).is_err() {
            self.bound = None;
            return Ok(());
        }
        // The triangles asked for: keep what is bound (switching back costs nothing),
        // make nothing new.
        if sums_by(b.settings.sprites, self.software).is_none() && self.bound.is_none() {
            return Ok(());
        }
        let device = gpu.device;
        let reuse = self.bound.take().filter(|old| {
            old.size_px == size_px && old.channels == channels && old.instances == *instances
        });
        let (sums, large) = match reuse {
            Some(old) => (old.sums, old.large),
            None => gpu.scoped(wgpu::ErrorFilter::OutOfMemory, || {
                let [w, h] = size_px;
                let sums = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("splat sums"),
                    size: u64::from(w) * u64::from(h) * u64::from(channels) * SUM_BYTES,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let large = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("splat large footprints"),
                    size: (instances.size() / INSTANCE_STRIDE + 1) * 4,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                Ok((sums, large))
            })?,
        };
        let splat_group = bind_group(
            device,
            "splat bind group",
            &self.splat_layout,
            &[
                b.shared.constants.binding(),
                wgpu::BindingResource::TextureView(&b.shared.lut.view),
                wgpu::BindingResource::Sampler(&b.shared.lut.sampler),
                instances.as_entire_binding(),
                sums.as_entire_binding(),
                large.as_entire_binding(),
            ],
        );
        let resolve_group = bind_group(
            device,
            "splat resolve bind group",
            &self.resolve_layout,
            &[b.shared.constants.binding(), sums.as_entire_binding()],
        );
        self.bound = Some(Bound {
            size_px,
            channels,
            instances: instances.clone(),
            sums,
            large,
            splat_group,
            resolve_group,
        });
        Ok(())
    }

    /// Who makes the sums of a frame of `size_px` with `settings` over `instances`
    /// (`None`: the bound buffers do not serve it, and the triangles draw it).
    fn serving(
        &self,
        settings: &DomeSettings,
        size_px: [u32; 2],
        instances: Option<&wgpu::Buffer>,
    ) -> Option<SumsBy> {
        let b = self.bound.as_ref()?;
        let fits = b.size_px == size_px
            && b.channels == channels(settings)
            && instances == Some(&b.instances);
        sums_by(settings.sprites, self.software).filter(|_| fits)
    }

    /// Whether the sums serve `frame` (else the triangles draw it).
    pub fn serves(&self, frame: &Frame<'_>) -> bool {
        let instances = frame.particles.instances.as_ref();
        self.serving(frame.settings, frame.size_px, instances)
            .is_some()
    }

    /// The CPU path's work before a view's commands: the sums made here and queued for
    /// upload (nothing for the other paths).
    pub fn prepare(&mut self, gpu: &Gpu<'_>, p: &Prepare<'_>) {
        let by = self.serving(p.settings, p.size_px, p.particles.instances.as_ref());
        let (Some(SumsBy::Cpu), Some(b)) = (by, &self.bound) else {
            return;
        };
        let count = (p.particles.count as usize).min(p.instances.len());
        let sums = self.cpu.splat(
            p.globals,
            &p.instances[..count],
            p.settings.colormap,
            b.channels,
            p.settings.coarse_sprites,
        );
        gpu.queue
            .write_buffer(&b.sums, 0, bytemuck::cast_slice(sums));
    }

    /// Makes the sums (the compute path; the CPU path's are uploaded already) and
    /// resolves them into `hdr` (which needs no clearing: every pixel is written).
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, frame: &Frame<'_>, hdr: &HdrTarget) {
        let instances = frame.particles.instances.as_ref();
        let by = self.serving(frame.settings, frame.size_px, instances);
        let (Some(by), Some(b)) = (by, &self.bound) else {
            return;
        };
        let count = frame.particles.count;
        if by == SumsBy::Compute {
            encoder.clear_buffer(&b.sums, 0, None);
            encoder.clear_buffer(&b.large, 0, Some(4));
        }
        if by == SumsBy::Compute && count > 0 {
            let groups = count.div_ceil(SPLAT_GROUP / LANES);
            let (x, y) = (groups.min(GROUPS_PER_ROW), groups.div_ceil(GROUPS_PER_ROW));
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("splat"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, &b.splat_group, &[]);
            pass.set_pipeline(&self.splat);
            pass.dispatch_workgroups(x, y, 1);
            pass.set_pipeline(&self.splat_large);
            pass.dispatch_workgroups(LARGE_GROUPS, 1, 1);
        }
        let mut pass = begin_pass(
            encoder,
            "splat resolve",
            &hdr.view,
            wgpu::Color::TRANSPARENT,
        );
        pass.set_pipeline(&self.resolve);
        pass.set_bind_group(0, &b.resolve_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Rust normalisation is the shader's constant.
    #[test]
    fn gauss_norm_is_the_shaders() {
        assert!((GAUSS_NORM - 5.965_557_3).abs() < 1e-6, "{GAUSS_NORM}");
    }

    /// The brightest particle's peak is just under 2^31 units (one atomic addition, no
    /// wrap for 2^32 particles), rounded in f32 as the shader does it.
    #[test]
    fn fixed_point_fits_one_word() {
        for flux in [1e-9_f32, 2.5e-2, 3.0, 7.7e5] {
            let f = FixedPoint::for_frame(flux, 0.7);
            let peak = flux / (GAUSS_NORM as f32 * 0.49);
            let units = (peak * f.scale + 0.5).floor();
            assert!(units <= 2_147_483_648.0, "{flux}: {units}");
            assert!(units > 2.1e9, "{flux}: {units}");
            assert!((f.scale * f.unscale - 1.0).abs() < 1e-6);
        }
        assert_eq!(FixedPoint::for_frame(0.0, 0.7).scale, 0.0);
        assert_eq!(FixedPoint::for_frame(f32::NAN, 0.7).scale, 0.0);
    }

    /// The sums' size is checked against the device's storage-buffer limit.
    #[test]
    fn check_names_what_does_not_fit() {
        let limits = wgpu::Limits::default();
        assert_eq!(check(&limits, [2048, 2048], 1, 1 << 20), Ok(()));
        let e = check(&limits, [4096, 4096], 3, 1 << 20).unwrap_err();
        assert!(
            matches!(e, SplatUnavailable::SumsTooLarge { bytes, .. } if bytes == 4096 * 4096 * 24)
        );
        assert!(e.to_string().contains("4096x4096"), "{e}");
        let e = check(&limits, [256, 256], 3, 1 << 40).unwrap_err();
        assert!(
            matches!(e, SplatUnavailable::ParticlesTooLarge { .. }),
            "{e}"
        );
    }
}
