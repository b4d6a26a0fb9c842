//! `vplanet adapters`, `--adapter`, the adapter named on `export`'s first line, the
//! capability refusals, `--dome` files with unknown keys, and headless commands that
//! print no "error" that is not one.
//!
//! These run on whatever adapter the machine has (`WGPU_BACKEND` picks one: `.ci/run`
//! runs them on Vulkan and on GL); they fail, never skip, when there is none.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use vplanet::render::caps::Output as RenderOutput;

fn vplanet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(args)
        .output()
        .expect("run vplanet")
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/test-cli-adapters")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A quarter-second export of 1000 particles at 512 px into `out`, with `flags` added.
fn tiny_export(flags: &[&str], out: &std::path::Path) -> Output {
    let mut args = vec!["export"];
    args.extend_from_slice(flags);
    args.extend_from_slice(&[
        "--particles",
        "1000",
        "--size",
        "512",
        "--duration",
        "0.25",
        "--fps",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    vplanet(&args)
}

/// The backend `WGPU_BACKEND` asks for, as wgpu's `Debug` names it.
fn wanted_backend() -> Option<&'static str> {
    match std::env::var("WGPU_BACKEND").ok()?.to_lowercase().as_str() {
        "gl" | "gles" | "opengl" => Some("Gl"),
        "vulkan" | "vk" => Some("Vulkan"),
        _ => None,
    }
}

/// Every adapter is listed with its backend, and every output with "runs" or
/// "CANNOT ... needs"; on this machine's adapters (software Vulkan and GL) every output
/// runs. With `WGPU_BACKEND` set, only adapters of that backend are listed.
#[test]
fn adapters_lists_every_output_of_every_adapter() {
    let o = vplanet(&["adapters"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let adapters: Vec<&str> = out.lines().filter(|l| l.starts_with("adapter ")).collect();
    assert!(!adapters.is_empty(), "no adapter listed:\n{out}");
    if let Some(b) = wanted_backend() {
        for a in &adapters {
            assert!(
                a.contains(&format!("({b}, ")),
                "WGPU_BACKEND={b}, listed {a}"
            );
        }
    }
    for output in RenderOutput::ALL {
        let lines: Vec<&str> = out
            .lines()
            .filter(|l| l.trim_start().starts_with(output.name()))
            .collect();
        assert_eq!(lines.len(), adapters.len(), "{}:\n{out}", output.name());
        for l in lines {
            assert!(l.contains(" runs "), "{l}\n{out}");
        }
    }
    assert!(!err.contains("error"), "stderr says error:\n{err}");
}

/// `--adapter` with an index or a name that matches nothing is refused, naming the
/// adapters there are, before any output directory is made.
#[test]
fn unknown_adapter_is_refused_with_the_list() {
    let root = fresh_dir("unknown");
    let out = root.join("frames");
    for choice in ["99", "no-such-gpu"] {
        let o = tiny_export(&["--adapter", choice], &out);
        let (_, err) = text(&o);
        assert!(!o.status.success(), "--adapter {choice} accepted: {err}");
        assert!(err.contains("no adapter matches --adapter"), "{err}");
        assert!(err.contains("0: "), "the adapters are not listed: {err}");
        let frames = std::fs::read_dir(&out).map_or(0, |d| d.count());
        assert_eq!(frames, 0, "frames written after a refusal");
    }
}

/// `export` names the adapter it picked on its first line; `--adapter 0` picks the
/// first listed one, and its stderr has no "error" (Mesa's XDG_RUNTIME_DIR complaint
/// included: the command gives itself a private runtime folder when there is none).
#[test]
fn export_names_its_adapter_first_and_says_no_error() {
    let list = vplanet(&["adapters"]);
    let (list_out, _) = text(&list);
    let first = list_out
        .lines()
        .find_map(|l| l.strip_prefix("adapter 0: "))
        .expect("adapter 0 listed")
        .trim_end_matches("  (default)")
        .to_string();
    let root = fresh_dir("first-line");
    let out = root.join("frames");
    let o = Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args([
            "export",
            "--adapter",
            "0",
            "--particles",
            "2000",
            "--threads",
            "1",
            "--size",
            "512",
            "--duration",
            "0.5",
            "--fps",
            "4",
            "--out",
            out.to_str().unwrap(),
        ])
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let (_, err) = text(&o);
    assert!(o.status.success(), "{err}");
    let line = err.lines().next().unwrap_or_default();
    assert_eq!(line, format!("vplanet export: adapter {first}"), "{err}");
    assert!(!err.to_lowercase().contains("error"), "{err}");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 2);
}

/// A `--dome` file with a misspelt key is refused naming the file, the key and the
/// allowed keys, before any frame; a correct one is accepted.
#[test]
fn dome_file_with_unknown_key_is_refused() {
    let root = fresh_dir("dome");
    let out = root.join("frames");
    for (name, body, key) in [
        ("tilt.toml", "tilt_degg = 30\n", "tilt_degg"),
        ("camera.toml", "camera_mode = \"follow\"\n", "camera_mode"),
    ] {
        let file = root.join(name);
        std::fs::write(&file, body).unwrap();
        let o = tiny_export(&["--dome", file.to_str().unwrap()], &out);
        let (_, err) = text(&o);
        assert!(!o.status.success(), "{name} accepted");
        assert!(err.contains(file.to_str().unwrap()), "no file named: {err}");
        assert!(err.contains(&format!("`{key}`")), "no key named: {err}");
        assert!(
            err.contains("allowed keys:") && err.contains("tilt_deg") && err.contains("camera"),
            "no allowed keys: {err}"
        );
        assert!(!out.exists(), "output directory made before the refusal");
    }
    let good = root.join("good.toml");
    std::fs::write(&good, "tilt_deg = 30\ncamera = \"follow\"\n").unwrap();
    let settings =
        vplanet::render::DomeSettings::from_toml_strict(&std::fs::read_to_string(&good).unwrap())
            .expect("a correct dome file");
    assert_eq!(settings.tilt_deg, 30.0);
}
