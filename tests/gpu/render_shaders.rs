//! Validates every WGSL file in `shaders/` with naga (the version wgpu uses), after
//! resolving its `//!include` lines from disk, and reports all failures at once. Also
//! checks that the sources embedded in the binary are the files on disk.

use std::path::Path;

use wgpu::naga;

#[test]
fn every_wgsl_file_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).ok();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("shaders/ exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    names.sort();
    assert!(names.len() >= 4, "expected the shaders, found {names:?}");
    let mut failures = Vec::new();
    for name in &names {
        let src = match vplanet::render::shaders::compose_with(name, &read) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{name}: {e}"));
                continue;
            }
        };
        let module = match naga::front::wgsl::parse_str(&src) {
            Ok(m) => m,
            Err(e) => {
                failures.push(format!("{name}: parse: {}", e.emit_to_string(&src)));
                continue;
            }
        };
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        );
        if let Err(e) = validator.validate(&module) {
            failures.push(format!("{name}: validate: {}", e.emit_to_string(&src)));
        }
        let embedded = vplanet::render::shaders::source(name);
        let on_disk = read(name);
        if embedded.map(str::to_owned) != on_disk {
            failures.push(format!(
                "{name}: not embedded in render::shaders::SOURCES (or stale)"
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "WGSL failures:\n{}",
        failures.join("\n\n")
    );
}
