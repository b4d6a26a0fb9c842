//! What an adapter can do, asked rather than assumed: the texture formats, usages and
//! downlevel capabilities each output needs, read from the adapter
//! (`Adapter::get_texture_format_features`, downlevel flags, limits), with the rule
//! wgpu itself validates against.
//!
//! [`OutputSupport::of`] says for every output (live dome, 8/16-bit export, warp,
//! equirect, cube map, captions) whether it runs on an adapter, and if not which
//! capability is missing. `vplanet adapters` prints it; `vplanet export` refuses an
//! output that cannot run before any frame is written (docs/rendering.md, "Adapters").

use super::panorama::FACE_FORMAT;

/// The optional device features vplanet asks for where the adapter has them:
/// 16-bit normalised targets (exact 16-bit export) and blendable 32-bit float targets
/// (the f32 HDR accumulation).
pub const WANTED_FEATURES: wgpu::Features =
    wgpu::Features::TEXTURE_FORMAT_16BIT_NORM.union(wgpu::Features::FLOAT32_BLENDABLE);

/// What a device opened on `adapter` with `device_features` may do with `format`.
///
/// Mirrors wgpu's own validation: an adapter that is not WebGPU-compliant (GL, or any
/// with downlevel restrictions), or a device with
/// `TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES`, gets what the adapter reports; any other
/// device gets the format's guaranteed features. On GL llvmpipe, for example, the
/// adapter reports `Rgba32Float` as not renderable although WebGPU guarantees it.
pub fn format_features(
    adapter: &wgpu::Adapter,
    device_features: wgpu::Features,
    format: wgpu::TextureFormat,
) -> wgpu::TextureFormatFeatures {
    let compliant = adapter.get_downlevel_capabilities().is_webgpu_compliant();
    let adapter_specific =
        device_features.contains(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES);
    if !device_features.contains(format.required_features()) {
        return wgpu::TextureFormatFeatures {
            allowed_usages: wgpu::TextureUsages::empty(),
            flags: wgpu::TextureFormatFeatureFlags::empty(),
        };
    }
    if adapter_specific || !compliant {
        adapter.get_texture_format_features(format)
    } else {
        format.guaranteed_format_features(device_features)
    }
}

/// Whether `format` can be drawn into and copied out of (an export target).
pub fn is_render_target(
    adapter: &wgpu::Adapter,
    device_features: wgpu::Features,
    format: wgpu::TextureFormat,
) -> bool {
    let usages = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
    format_features(adapter, device_features, format)
        .allowed_usages
        .contains(usages)
}

/// Whether `format` can be drawn into with additive blending and then sampled (the HDR
/// accumulation target).
pub fn is_blendable_target(
    adapter: &wgpu::Adapter,
    device_features: wgpu::Features,
    format: wgpu::TextureFormat,
) -> bool {
    is_sampled_target_with(
        adapter,
        device_features,
        format,
        wgpu::TextureFormatFeatureFlags::BLENDABLE,
    )
}

/// Whether `format` can be drawn into and sampled, with the feature flags `flags`.
fn is_sampled_target_with(
    adapter: &wgpu::Adapter,
    device_features: wgpu::Features,
    format: wgpu::TextureFormat,
    flags: wgpu::TextureFormatFeatureFlags,
) -> bool {
    let f = format_features(adapter, device_features, format);
    f.allowed_usages
        .contains(wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING)
        && f.flags.contains(flags)
}

/// Whether `format` can be drawn into and then sampled with a linear filter (the faces
/// of the warp and 360° outputs).
pub fn is_filterable_target(
    adapter: &wgpu::Adapter,
    device_features: wgpu::Features,
    format: wgpu::TextureFormat,
) -> bool {
    is_sampled_target_with(
        adapter,
        device_features,
        format,
        wgpu::TextureFormatFeatureFlags::FILTERABLE,
    )
}

/// The 16-bit export target for a device: the first of `Rgba16Unorm` (exact 16 bit),
/// `Rgba32Float` (24-bit mantissa) and `Rgba16Float` (11 significant bits, still above
/// 8) that can be drawn into and copied out of; `None` when none can.
pub fn sixteen_bit_format(
    adapter: &wgpu::Adapter,
    device_features: wgpu::Features,
) -> Option<wgpu::TextureFormat> {
    use wgpu::TextureFormat as F;
    [F::Rgba16Unorm, F::Rgba32Float, F::Rgba16Float]
        .into_iter()
        .find(|&f| is_render_target(adapter, device_features, f))
}

/// The float target of linear output (export's EXR frames): the first of
/// `Rgba32Float` and `Rgba16Float` the adapter can draw into and copy out.
pub fn float_output_format(
    adapter: &wgpu::Adapter,
    device_features: wgpu::Features,
) -> Option<wgpu::TextureFormat> {
    use wgpu::TextureFormat as F;
    [F::Rgba32Float, F::Rgba16Float]
        .into_iter()
        .find(|&f| is_render_target(adapter, device_features, f))
}

/// The HDR accumulation format for a device: `Rgba32Float` where it can be blended
/// (`FLOAT32_BLENDABLE` and a float32 render target), else `Rgba16Float` where that can;
/// `None` when neither can.
pub fn hdr_format(
    adapter: &wgpu::Adapter,
    device_features: wgpu::Features,
) -> Option<wgpu::TextureFormat> {
    use wgpu::TextureFormat as F;
    let f32_ok = device_features.contains(wgpu::Features::FLOAT32_BLENDABLE)
        && is_blendable_target(adapter, device_features, F::Rgba32Float);
    if f32_ok {
        Some(F::Rgba32Float)
    } else if is_blendable_target(adapter, device_features, F::Rgba16Float) {
        Some(F::Rgba16Float)
    } else {
        None
    }
}

/// One output of vplanet, as `vplanet adapters` lists them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// The live show's dome window (`vplanet show`).
    LiveDome,
    /// 8-bit PNG export.
    Export8,
    /// 16-bit PNG export.
    Export16,
    /// Spherical-mirror warp (`--warp`).
    Warp,
    /// Equirectangular 360° frames.
    Equirect,
    /// Cube-map 360° frames.
    Cubemap,
    /// Captions on the dome.
    Captions,
}

impl Output {
    /// Every output, in the order `vplanet adapters` prints them.
    pub const ALL: [Output; 7] = [
        Output::LiveDome,
        Output::Export8,
        Output::Export16,
        Output::Warp,
        Output::Equirect,
        Output::Cubemap,
        Output::Captions,
    ];

    /// Its name in `vplanet adapters` and in refusals.
    pub fn name(self) -> &'static str {
        match self {
            Output::LiveDome => "live dome",
            Output::Export8 => "8-bit export",
            Output::Export16 => "16-bit export",
            Output::Warp => "warp",
            Output::Equirect => "equirect",
            Output::Cubemap => "cube map",
            Output::Captions => "captions",
        }
    }
}

/// The capability an output needs and the adapter lacks, in words.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Missing(pub String);

/// Whether one output runs on an adapter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Support {
    /// The output.
    pub output: Output,
    /// `Ok(note)` when it runs (the note says how, e.g. the format used), `Err(missing)`
    /// naming the missing capability.
    pub result: Result<String, Missing>,
}

/// Whether every output runs on an adapter (computed from the adapter alone, for the
/// device vplanet would open on it: [`WANTED_FEATURES`] where the adapter has them).
#[derive(Clone, Debug)]
pub struct OutputSupport {
    /// One entry per [`Output::ALL`].
    pub outputs: Vec<Support>,
}

impl OutputSupport {
    /// What a device opened on `adapter` with [`WANTED_FEATURES`] can run.
    pub fn of(adapter: &wgpu::Adapter) -> Self {
        Self::for_device(adapter, adapter.features() & WANTED_FEATURES)
    }

    /// What a device of `device_features` opened on `adapter` can run.
    pub fn for_device(adapter: &wgpu::Adapter, device_features: wgpu::Features) -> Self {
        use wgpu::TextureFormat as F;
        let downlevel = adapter.get_downlevel_capabilities();
        let limits = adapter.limits();
        // What every dome frame needs: the histogram's compute pass, the pass constants
        // as storage buffers read in the vertex and fragment stages, an HDR target.
        let mut base: Result<String, Missing> = Ok(String::new());
        let flags = [
            (wgpu::DownlevelFlags::COMPUTE_SHADERS, "compute shaders"),
            (
                wgpu::DownlevelFlags::VERTEX_STORAGE,
                "storage buffers in vertex shaders",
            ),
            (
                wgpu::DownlevelFlags::FRAGMENT_STORAGE,
                "storage buffers in fragment shaders",
            ),
        ];
        for (flag, name) in flags {
            if base.is_ok() && !downlevel.flags.contains(flag) {
                base = Err(Missing(format!("downlevel capability {name} ({flag:?})")));
            }
        }
        if base.is_ok() && limits.max_storage_buffers_per_shader_stage < 3 {
            base = Err(Missing(format!(
                "3 storage buffers per shader stage (the adapter allows {})",
                limits.max_storage_buffers_per_shader_stage
            )));
        }
        let hdr = hdr_format(adapter, device_features);
        if base.is_ok() {
            base = match hdr {
                Some(f) => Ok(format!("HDR {f:?}")),
                None => Err(Missing(
                    "a blendable Rgba16Float or Rgba32Float render target".into(),
                )),
            };
        }
        let with = |extra: Result<String, Missing>| match (&base, extra) {
            (Err(e), _) => Err(e.clone()),
            (Ok(_), Err(e)) => Err(e),
            (Ok(b), Ok(x)) if x.is_empty() => Ok(b.clone()),
            (Ok(b), Ok(x)) => Ok(format!("{b}, {x}")),
        };
        let target = |f: F| {
            if is_render_target(adapter, device_features, f) {
                Ok(format!("{f:?} target"))
            } else {
                Err(Missing(format!(
                    "{f:?} as a render target that can be copied out"
                )))
            }
        };
        let faces = || {
            if is_filterable_target(adapter, device_features, FACE_FORMAT) {
                Ok(format!("{FACE_FORMAT:?} faces"))
            } else {
                Err(Missing(format!(
                    "{FACE_FORMAT:?} as a render target that is sampled with a linear filter"
                )))
            }
        };
        let outputs =
            Output::ALL
                .iter()
                .map(|&output| {
                    let result = match output {
                    Output::LiveDome => with(target(F::Rgba8UnormSrgb).map(|_| {
                        if downlevel.flags.contains(wgpu::DownlevelFlags::VIEW_FORMATS) {
                            String::new()
                        } else {
                            "no view formats: the blit encodes sRGB itself".into()
                        }
                    })),
                    Output::Export8 => with(target(F::Rgba8UnormSrgb)),
                    Output::Export16 => with(match sixteen_bit_format(adapter, device_features) {
                        Some(f) => Ok(format!("{f:?} target")),
                        None => Err(Missing(
                            "a 16-bit render target (Rgba16Unorm, Rgba32Float or Rgba16Float)"
                                .into(),
                        )),
                    }),
                    Output::Warp | Output::Equirect | Output::Cubemap => with(faces()),
                    Output::Captions => {
                        let f = format_features(adapter, device_features, F::Rg8Unorm);
                        with(
                            if f.flags.contains(wgpu::TextureFormatFeatureFlags::FILTERABLE) {
                                Ok(String::new())
                            } else {
                                Err(Missing("a filterable Rg8Unorm texture".into()))
                            },
                        )
                    }
                };
                    Support { output, result }
                })
                .collect();
        Self { outputs }
    }

    /// The entry of `output`.
    pub fn get(&self, output: Output) -> Option<&Support> {
        self.outputs.iter().find(|s| s.output == output)
    }
}
