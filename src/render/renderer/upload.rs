//! The particles on the GPU: packing a [`ParticleSet`] into sprite instances, the
//! automatic colour range, the cloud frame of the upload, and the instance buffer.

use super::DomeRenderer;
use crate::render::RenderError;
use crate::render::camera::CloudFrame;
use crate::render::gpu::scoped;
use crate::render::particles::{Instance, ParticleSet, auto_range, pack_instances};
use crate::render::pass::ParticleBuffer;
use crate::render::settings::{ColorQuantity, ColorRange};

/// The last upload.
#[derive(Default)]
pub(super) struct Particles {
    /// The instances on the GPU.
    pub(super) buffer: ParticleBuffer,
    /// The packed instances (kept to reuse the allocation; the CPU sprite path reads
    /// them).
    pub(super) staging: Vec<Instance>,
    /// The automatic colour range (scaled unit).
    auto_range: (f32, f32),
    /// Coloured by particle type (`ParticleSet::particle_type`).
    typed_colours: bool,
}

impl DomeRenderer {
    /// The colour range (in the scaled unit: log10 density or speed) the next render
    /// uses: the manual range, or the automatic one from the last upload.
    pub fn color_range_in_use(&self) -> (f32, f32) {
        if self.particles.typed_colours && self.settings.color_quantity != ColorQuantity::Fixed {
            // Colours by particle type: the coordinates are on 0..1 already.
            return (0.0, 1.0);
        }
        match self.settings.color_range {
            ColorRange::Manual { min, max } => (min, max),
            ColorRange::Auto => self.particles.auto_range,
        }
    }

    /// Number of particles uploaded.
    pub fn particle_count(&self) -> u32 {
        self.particles.buffer.count
    }

    /// Uploads particle positions and their colour quantity (raw: the renderer applies
    /// log10 for density). Recomputes the automatic colour range.
    pub fn upload_particles(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        particles: &ParticleSet<'_>,
    ) -> Result<(), RenderError> {
        let p = &mut self.particles;
        let n = pack_instances(particles, &self.settings, &mut p.staging)?;
        p.typed_colours = particles.particle_type.is_some();
        p.auto_range = auto_range(&p.staging);
        let framing = &mut self.framing;
        framing.cloud =
            CloudFrame::from_particles(particles.x, particles.y, particles.z, particles.density);
        if framing.smoothing.is_none() || framing.view_cloud.is_none() {
            framing.view_cloud = framing.cloud;
        }
        p.buffer.count = u32::try_from(n).map_err(|_| RenderError::ParticleLengths {
            x: n,
            y: n,
            z: n,
            quantity: None,
        })?;
        if n == 0 {
            return Ok(());
        }
        let bytes: &[u8] = bytemuck::cast_slice(&p.staging);
        let needed = bytes.len() as u64;
        let big_enough = p
            .buffer
            .instances
            .as_ref()
            .is_some_and(|b| b.size() >= needed);
        if !big_enough {
            p.buffer.instances = None;
            p.buffer.instances = Some(scoped(device, wgpu::ErrorFilter::OutOfMemory, || {
                Ok(device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("particle instances"),
                    size: needed.next_power_of_two().max(256),
                    usage: wgpu::BufferUsages::VERTEX
                        | wgpu::BufferUsages::STORAGE
                        | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }))
            })?);
            p.buffer.generation += 1;
        }
        if let Some(buffer) = &p.buffer.instances {
            queue.write_buffer(buffer, 0, bytes);
        }
        Ok(())
    }
}
