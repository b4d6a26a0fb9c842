//! `vplanet adapters`: every adapter wgpu finds, its backend and driver, and which
//! outputs run there (`vplanet::render::caps`).

use anyhow::Result;
use clap::Args;

use vplanet::render::caps::OutputSupport;
use vplanet::render::gpu::{describe_adapter, enumerate_adapters};

/// Arguments of `vplanet adapters`.
#[derive(Debug, Args)]
pub struct AdaptersArgs {}

/// Prints every adapter (the index `--adapter` takes, name, backend, device type,
/// driver) and, for each output, whether it runs there and how, or what it lacks.
/// Fails when wgpu finds no adapter at all.
pub fn run(_a: &AdaptersArgs) -> Result<()> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapters = enumerate_adapters(&instance);
    if adapters.is_empty() {
        anyhow::bail!(vplanet::render::RenderError::NoAdapter(
            "wgpu found none".into()
        ));
    }
    let default = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(
        &instance, None,
    ))
    .ok()
    .map(|a| a.get_info());
    for (i, adapter) in adapters.iter().enumerate() {
        let info = adapter.get_info();
        let mark = if default.as_ref() == Some(&info) {
            "  (default)"
        } else {
            ""
        };
        println!("adapter {i}: {}{mark}", describe_adapter(adapter));
        let downlevel = adapter.get_downlevel_capabilities();
        println!(
            "  WebGPU-compliant: {}; max texture side {}",
            if downlevel.is_webgpu_compliant() {
                "yes"
            } else {
                "no (downlevel)"
            },
            adapter.limits().max_texture_dimension_2d
        );
        for s in OutputSupport::of(adapter).outputs {
            match &s.result {
                Ok(note) => println!("  {:<14} runs      {note}", s.output.name()),
                Err(missing) => println!("  {:<14} CANNOT    needs {missing}", s.output.name()),
            }
        }
    }
    drop(adapters);
    drop(instance);
    Ok(())
}
