//! The show's GPU and its window surfaces: opening an adapter and device that can
//! present to the first window, configuring a surface (format, present mode) and
//! acquiring its next texture.

use std::sync::Arc;

use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use super::AppError;
use crate::render::gpu::GpuErrorLog;
use crate::render::{GpuContext, RenderError};

/// Instance, adapter, device and queue of the show: a [`GpuContext`], so it is torn
/// down like every other GPU context (queue, device, adapter, instance, after waiting
/// for the device).
pub type Gpu = GpuContext;

/// What the console shows about the adapter.
pub struct AdapterSummary {
    /// Name and backend.
    pub name: String,
    /// A software rasteriser (lavapipe, llvmpipe).
    pub software: bool,
}

/// Opens an adapter that can present to `window` and its device (the adapter's own
/// limits; `FLOAT32_BLENDABLE` where available). Returns the window's surface with it,
/// not yet configured.
pub fn open_for_window(
    event_loop: &ActiveEventLoop,
    window: Arc<Window>,
) -> Result<(Gpu, wgpu::Surface<'static>, Arc<GpuErrorLog>), AppError> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
        Box::new(event_loop.owned_display_handle()),
    ));
    let surface = create_surface(&instance, window)?;
    let adapter = match crate::render::gpu::adapter_choice() {
        Some(choice) => crate::render::gpu::select_adapter(&instance, choice, Some(&surface))?,
        None => pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?,
    };
    let gpu = GpuContext::open(
        instance,
        adapter,
        "vplanet show device",
        crate::render::caps::WANTED_FEATURES,
    )?;
    // Validation errors are counted and shown, not panics: a show must keep running,
    // and the operator must be told (the console's banner, the exit status).
    let errors = GpuErrorLog::install(&gpu.device);
    Ok((gpu, surface, errors))
}

/// Adapter name, backend and whether it is a software rasteriser.
pub fn adapter_summary(gpu: &Gpu) -> AdapterSummary {
    let info = gpu.adapter.get_info();
    AdapterSummary {
        name: crate::render::gpu::describe_adapter(&gpu.adapter),
        software: info.device_type == wgpu::DeviceType::Cpu,
    }
}

fn create_surface(
    instance: &wgpu::Instance,
    window: Arc<Window>,
) -> Result<wgpu::Surface<'static>, AppError> {
    instance
        .create_surface(window)
        .map_err(|e| AppError::Window {
            context: "creating a surface",
            source: Box::new(e),
        })
}

/// A window with its configured surface.
pub struct WindowSurface {
    /// The window.
    pub window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    /// The surface configuration (format, size, present mode).
    pub config: wgpu::SurfaceConfiguration,
}

impl WindowSurface {
    /// A surface for `window`, sRGB or not as preferred.
    pub fn new(gpu: &Gpu, window: Arc<Window>, prefer_srgb: bool) -> Result<Self, AppError> {
        let surface = create_surface(&gpu.instance, window.clone())?;
        Self::with_surface(gpu, window, surface, prefer_srgb)
    }

    /// Configures `surface` of `window`: a `Bgra8`/`Rgba8` format (sRGB or not as
    /// preferred), mailbox presentation where offered, else FIFO.
    pub fn with_surface(
        gpu: &Gpu,
        window: Arc<Window>,
        surface: wgpu::Surface<'static>,
        prefer_srgb: bool,
    ) -> Result<Self, AppError> {
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| {
                f.is_srgb() == prefer_srgb
                    && matches!(
                        f.remove_srgb_suffix(),
                        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm
                    )
            })
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| AppError::Window {
                context: "configuring a surface",
                source: "the surface offers no format".into(),
            })?;
        let size = window.inner_size();
        let present_mode = if caps.present_modes.contains(&wgpu::PresentMode::Mailbox) {
            wgpu::PresentMode::Mailbox
        } else {
            wgpu::PresentMode::Fifo
        };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        Ok(Self {
            window,
            surface,
            config,
        })
    }

    /// Surface size, pixels.
    pub fn size_px(&self) -> [u32; 2] {
        [self.config.width, self.config.height]
    }

    /// Follows a window resize (ignores a zero size: minimised).
    pub fn resize(&mut self, gpu: &Gpu, size: PhysicalSize<u32>) {
        if size.width == 0 || size.height == 0 {
            return;
        }
        self.config.width = size.width;
        self.config.height = size.height;
        self.surface.configure(&gpu.device, &self.config);
    }

    /// The next surface texture, reconfiguring once when outdated or lost; `None` when
    /// the window cannot be drawn now (minimised, occluded, timeout).
    pub fn acquire(&mut self, gpu: &Gpu) -> Option<wgpu::SurfaceTexture> {
        for _ in 0..2 {
            match self.surface.get_current_texture() {
                wgpu::CurrentSurfaceTexture::Success(t) => return Some(t),
                wgpu::CurrentSurfaceTexture::Suboptimal(t) => {
                    self.surface.configure(&gpu.device, &self.config);
                    return Some(t);
                }
                wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                    let size = self.window.inner_size();
                    if size.width == 0 || size.height == 0 {
                        return None;
                    }
                    self.config.width = size.width;
                    self.config.height = size.height;
                    self.surface.configure(&gpu.device, &self.config);
                }
                _ => return None,
            }
        }
        None
    }
}
