//! WGSL sources, embedded, and the tiny `//!include NAME` composer.
//!
//! A shader file may start with lines `//!include other.wgsl`; [`compose`] replaces each
//! with that file's text (once per file, recursively). Library files (`globals.wgsl`,
//! `projection.wgsl`, `footprint.wgsl`) are valid WGSL modules on their own.

use super::RenderError;

/// Every file in `shaders/`, by name, embedded at compile time.
pub const SOURCES: &[(&str, &str)] = &[
    ("blit.wgsl", include_str!("../../shaders/blit.wgsl")),
    ("caption.wgsl", include_str!("../../shaders/caption.wgsl")),
    (
        "footprint.wgsl",
        include_str!("../../shaders/footprint.wgsl"),
    ),
    ("globals.wgsl", include_str!("../../shaders/globals.wgsl")),
    ("panorama.wgsl", include_str!("../../shaders/panorama.wgsl")),
    (
        "projection.wgsl",
        include_str!("../../shaders/projection.wgsl"),
    ),
    (
        "projection360.wgsl",
        include_str!("../../shaders/projection360.wgsl"),
    ),
    ("splat.wgsl", include_str!("../../shaders/splat.wgsl")),
    (
        "splat_resolve.wgsl",
        include_str!("../../shaders/splat_resolve.wgsl"),
    ),
    ("sprites.wgsl", include_str!("../../shaders/sprites.wgsl")),
    ("tonemap.wgsl", include_str!("../../shaders/tonemap.wgsl")),
    ("exposure.wgsl", include_str!("../../shaders/exposure.wgsl")),
    ("warp.wgsl", include_str!("../../shaders/warp.wgsl")),
];

/// The embedded source named `name`.
pub fn source(name: &str) -> Option<&'static str> {
    SOURCES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

/// Resolves `//!include` lines of the embedded shader `name`.
pub fn compose(name: &str) -> Result<String, RenderError> {
    if let Ok(dir) = std::env::var("XXX_SHADER_DIR") {
        return compose_with(name, &|n: &str| {
            std::fs::read_to_string(format!("{dir}/{n}")).ok()
        });
    }
    compose_with(name, &|n: &str| source(n).map(str::to_owned))
}

/// Resolves `//!include` lines of `name`, reading files through `read` (the naga test
/// reads them from disk).
pub fn compose_with(
    name: &str,
    read: &dyn Fn(&str) -> Option<String>,
) -> Result<String, RenderError> {
    let mut seen = Vec::new();
    let mut out = String::new();
    append(name, read, &mut seen, &mut out)?;
    Ok(out)
}

fn append(
    name: &str,
    read: &dyn Fn(&str) -> Option<String>,
    seen: &mut Vec<String>,
    out: &mut String,
) -> Result<(), RenderError> {
    if seen.iter().any(|s| s == name) {
        return Ok(());
    }
    seen.push(name.to_owned());
    let text = read(name).ok_or_else(|| RenderError::Shader(format!("no shader named {name}")))?;
    let mut body = String::new();
    for line in text.lines() {
        if let Some(inc) = line.trim().strip_prefix("//!include ") {
            append(inc.trim(), read, seen, out)?;
        } else {
            body.push_str(line);
            body.push('\n');
        }
    }
    out.push_str(&format!("// ---- {name} ----\n"));
    out.push_str(&body);
    Ok(())
}
