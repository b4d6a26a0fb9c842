//! The GPU layer the passes are built on.
//!
//! - [`context`]: opening a device (headless, or for the show's window), `--adapter`'s
//!   choice, [`GpuErrorLog`].
//! - [`layout`]: bind-group layouts written as a sequence of binding types (bindings 0,
//!   1, 2, … in order), bind groups, samplers.
//! - [`pipeline`]: render and compute pipelines from hashable descriptions, shader
//!   modules, the clearing render pass.
//! - [`format`]: the one policy of how a texture format is encoded (who applies sRGB,
//!   how much dither).
//! - [`uniforms`]: pass constants as `bytemuck` structs in storage buffers, with their
//!   layout checked against the WGSL structs by a naga test.

pub mod context;
pub mod format;
pub mod layout;
pub mod pipeline;
pub mod uniforms;

pub use context::{
    AdapterChoice, GpuContext, GpuErrorLog, adapter_choice, describe_adapter, enumerate_adapters,
    provoke_validation_error, select_adapter, set_adapter_choice,
};

use crate::render::RenderError;

/// The device and queue a pass is built and run with (borrowed: the [`GpuContext`] or
/// the show's window owns them and drops them last).
#[derive(Clone, Copy)]
pub struct Gpu<'a> {
    /// The device.
    pub device: &'a wgpu::Device,
    /// Its queue.
    pub queue: &'a wgpu::Queue,
}

impl<'a> Gpu<'a> {
    /// Borrows `device` and `queue`.
    pub fn new(device: &'a wgpu::Device, queue: &'a wgpu::Queue) -> Self {
        Self { device, queue }
    }

    /// [`scoped`] on this device.
    pub fn scoped<T>(
        &self,
        filter: wgpu::ErrorFilter,
        work: impl FnOnce() -> Result<T, RenderError>,
    ) -> Result<T, RenderError> {
        scoped(self.device, filter, work)
    }

    /// Submits `encoder`'s commands.
    pub fn submit(&self, encoder: wgpu::CommandEncoder) {
        self.queue.submit([encoder.finish()]);
    }

    /// A command encoder labelled `label`.
    pub fn encoder(&self, label: &str) -> wgpu::CommandEncoder {
        self.device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
    }
}

/// Runs `work` inside an error scope of `filter` on `device` and turns what the scope
/// caught into a [`RenderError::Gpu`] (waits for the device to report). An error of
/// `work` itself comes first.
pub fn scoped<T>(
    device: &wgpu::Device,
    filter: wgpu::ErrorFilter,
    work: impl FnOnce() -> Result<T, RenderError>,
) -> Result<T, RenderError> {
    let scope = device.push_error_scope(filter);
    let value = work();
    let caught = pollster::block_on(scope.pop());
    let value = value?;
    match caught {
        None => Ok(value),
        Some(e) => Err(RenderError::Gpu(e.to_string())),
    }
}
