//! Opening a GPU device without a window (export, tests, benchmarks).

use crate::render::RenderError;
use crate::render::caps;

/// An instance with its adapter, device and queue, torn down in dependency order.
///
/// The fields are declared (and so dropped) queue, device, adapter, instance; [`Drop`]
/// first waits for the device to finish its work. Everything GPU-side a command opened is
/// released before the command returns, never left to the process's exit handlers, where
/// Mesa's own teardown would race with it (docs/shutdown.md). Drop every buffer, texture and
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

/// Which adapter to open: `--adapter NAME|INDEX` of `show` and `export` (an index in
/// the order `vplanet adapters` lists them, or a case-insensitive part of the name).
/// Without one, wgpu's default (honouring `WGPU_BACKEND`, `WGPU_ADAPTER_NAME`,
/// `WGPU_POWER_PREF`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AdapterChoice {
    /// The n-th adapter of [`enumerate_adapters`].
    Index(usize),
    /// The first adapter whose name contains this (lower case).
    Name(String),
}

impl AdapterChoice {
    /// Parses `--adapter`'s value: digits are an index, anything else part of a name.
    pub fn parse(text: &str) -> Self {
        match text.trim().parse::<usize>() {
            Ok(i) => AdapterChoice::Index(i),
            Err(_) => AdapterChoice::Name(text.trim().to_lowercase()),
        }
    }
}

static ADAPTER_CHOICE: std::sync::OnceLock<AdapterChoice> = std::sync::OnceLock::new();

/// Sets the adapter every later GPU context of this process opens (the command line
/// does, once, before any GPU work). A second call is ignored.
pub fn set_adapter_choice(choice: AdapterChoice) {
    let _ = ADAPTER_CHOICE.set(choice);
}

/// The adapter choice of this process, if any.
pub fn adapter_choice() -> Option<&'static AdapterChoice> {
    ADAPTER_CHOICE.get()
}

/// Every adapter `instance` finds (its backends follow `WGPU_BACKEND`), in a stable
/// order: by backend, then as the backend lists them.
pub fn enumerate_adapters(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    adapters.sort_by_key(|a| a.get_info().backend as u32);
    adapters
}

/// The adapter of `choice` among `instance`'s (and able to present to `surface` when
/// one is given), or an error listing the adapters there are.
pub fn select_adapter(
    instance: &wgpu::Instance,
    choice: &AdapterChoice,
    surface: Option<&wgpu::Surface<'_>>,
) -> Result<wgpu::Adapter, RenderError> {
    let adapters = enumerate_adapters(instance);
    let names: Vec<String> = adapters
        .iter()
        .enumerate()
        .map(|(i, a)| format!("{i}: {}", describe_adapter(a)))
        .collect();
    let found = match choice {
        AdapterChoice::Index(i) => adapters.into_iter().nth(*i),
        AdapterChoice::Name(n) => adapters
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(n.as_str())),
    };
    let Some(adapter) = found else {
        return Err(RenderError::NoSuchAdapter {
            choice: format!("{choice:?}"),
            found: if names.is_empty() {
                "none".into()
            } else {
                names.join("; ")
            },
        });
    };
    if let Some(s) = surface
        && !adapter.is_surface_supported(s)
    {
        return Err(RenderError::NoSuchAdapter {
            choice: format!("{choice:?} (it cannot present to this window)"),
            found: names.join("; "),
        });
    }
    Ok(adapter)
}

/// One line naming an adapter: name, backend, device type and driver.
pub fn describe_adapter(adapter: &wgpu::Adapter) -> String {
    let info = adapter.get_info();
    let driver = [info.driver.as_str(), info.driver_info.as_str()]
        .into_iter()
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    if driver.is_empty() {
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    } else {
        format!(
            "{} ({:?}, {:?}; driver {driver})",
            info.name, info.backend, info.device_type
        )
    }
}

impl GpuContext {
    /// Opens the adapter of [`adapter_choice`], or the default adapter (honours
    /// `WGPU_BACKEND`, `WGPU_ADAPTER_NAME`, `WGPU_POWER_PREF`), without a surface. Fails
    /// with a message naming the software drivers to install when there is none.
    ///
    /// Requests the adapter's own limits (large textures and readback buffers for 8192²
    /// frames) and those of [`caps::WANTED_FEATURES`] it has.
    pub fn new_headless() -> Result<Self, RenderError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = match adapter_choice() {
            Some(choice) => select_adapter(&instance, choice, None)?,
            None => pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(
                &instance, None,
            ))
            .map_err(|e| RenderError::NoAdapter(e.to_string()))?,
        };
        Self::open(
            instance,
            adapter,
            "vplanet headless device",
            caps::WANTED_FEATURES,
        )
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

    /// The device and queue, borrowed, as the passes take them.
    pub fn gpu(&self) -> super::Gpu<'_> {
        super::Gpu::new(&self.device, &self.queue)
    }

    /// One line naming the adapter and backend, for logs and benchmark reports.
    pub fn adapter_summary(&self) -> String {
        describe_adapter(&self.adapter)
    }

    /// What the outputs need that this device lacks (see [`caps`]).
    pub fn output_support(&self) -> caps::OutputSupport {
        caps::OutputSupport::for_device(&self.adapter, self.device.features())
    }

    /// `Ok` when `output` runs on this device, else [`RenderError::Unsupported`]
    /// naming the adapter, the missing capability and what to do instead.
    pub fn require(&self, output: caps::Output) -> Result<(), RenderError> {
        match self.output_support().get(output).map(|s| &s.result) {
            Some(Err(missing)) => Err(RenderError::Unsupported {
                output: output.name(),
                adapter: self.adapter_summary(),
                missing: missing.to_string(),
            }),
            _ => Ok(()),
        }
    }
}

impl Drop for GpuContext {
    fn drop(&mut self) {
        // Finish submitted work and run its callbacks before the device goes; the fields
        // then drop in declaration order (queue, device, adapter, instance).
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }
}

/// Every uncaptured wgpu error (validation, out of memory, internal) of a device,
/// counted and kept: the live show installs it so that a GPU error is never only a
/// line on stderr (the console shows a banner, `show` exits non-zero).
#[derive(Debug, Default)]
pub struct GpuErrorLog {
    count: std::sync::atomic::AtomicU64,
    last: std::sync::Mutex<Option<String>>,
}

impl GpuErrorLog {
    /// Installs a log as `device`'s uncaptured-error handler (replacing wgpu's default,
    /// which panics) and returns it. Each error is also written to stderr as
    /// `GPU error: ...`.
    pub fn install(device: &wgpu::Device) -> std::sync::Arc<Self> {
        let log = std::sync::Arc::new(Self::default());
        let sink = log.clone();
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
            eprintln!("GPU error: {e}");
            sink.record(e.to_string());
        }));
        log
    }

    /// Counts one error with its message.
    pub fn record(&self, message: String) {
        self.count
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if let Ok(mut last) = self.last.lock() {
            *last = Some(message);
        }
    }

    /// Errors so far.
    pub fn count(&self) -> u64 {
        self.count.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The last error's message on one line (wgpu's "Caused by" chain joined with
    /// ": ", at most 300 characters), if any.
    pub fn last(&self) -> Option<String> {
        let message = self.last.lock().ok().and_then(|l| l.clone())?;
        let line = message
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && *l != "Caused by:")
            .collect::<Vec<_>>()
            .join(": ");
        Some(line.chars().take(300).collect())
    }
}

/// Creates a texture of zero width: a validation error, for checking that GPU errors
/// reach the operator (the show's hidden `--debug-gpu-error-at-frame`, and the tests).
pub fn provoke_validation_error(device: &wgpu::Device) {
    let _ = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("deliberately invalid (zero width)"),
        size: wgpu::Extent3d {
            width: 0,
            height: 1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
}
