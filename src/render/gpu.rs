//! Opening a GPU device without a window (export, tests, benchmarks).

use super::RenderError;

/// An instance with its adapter, device and queue, torn down in dependency order.
///
/// The fields are declared (and so dropped) queue, device, adapter, instance; [`Drop`]
/// first waits for the device to finish its work. Everything GPU-side a command opened is
/// released before the command returns, never left to the process's exit handlers, where
/// Mesa's own teardown would race with it (issue 20). Drop every buffer, texture and
/// pipeline made with `device` before the context: they keep the device alive.
pub struct GpuContext {
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The device.
    pub device: wgpu::Device,
    /// The adapter (software lavapipe/llvmpipe on machines without a GPU).
    pub adapter: wgpu::Adapter,
    /// The instance the adapter came from.
    pub instance: wgpu::Instance,
}

impl GpuContext {
    /// Opens the default adapter without a surface (honours `WGPU_BACKEND`,
    /// `WGPU_ADAPTER_NAME`, `WGPU_POWER_PREF`). Fails with a message naming the software
    /// drivers to install when there is none.
    ///
    /// Requests the adapter's own limits (large textures and readback buffers for 8192²
    /// frames) and, where available, 16-bit normalised textures for 16-bit export.
    pub fn new_headless() -> Result<Self, RenderError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(
            &instance, None,
        ))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let wanted = wgpu::Features::TEXTURE_FORMAT_16BIT_NORM | wgpu::Features::FLOAT32_BLENDABLE;
        Self::open(instance, adapter, "vplanet headless device", wanted)
    }

    /// Opens a device on `adapter` (of `instance`) with the adapter's own limits and
    /// those of the `wanted` features it has (the headless context and the live show's
    /// window both open theirs this way).
    pub fn open(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
        label: &str,
        wanted: wgpu::Features,
    ) -> Result<Self, RenderError> {
        let (device, queue) =
            pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
                label: Some(label),
                required_features: adapter.features() & wanted,
                required_limits: adapter.limits(),
                ..Default::default()
            }))?;
        Ok(Self {
            queue,
            device,
            adapter,
            instance,
        })
    }

    /// One line naming the adapter and backend, for logs and benchmark reports.
    pub fn adapter_summary(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    }
}

impl Drop for GpuContext {
    fn drop(&mut self) {
        // Finish submitted work and run its callbacks before the device goes; the fields
        // then drop in declaration order (queue, device, adapter, instance).
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }
}
