//! `vplanet`: the command-line front end of Virtual Planetarium.

#![warn(clippy::too_many_lines)]

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    private_runtime_dir();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Gives the process a private `XDG_RUNTIME_DIR` when it has none: Mesa's drivers probe
/// for a Wayland display while wgpu opens its instance and otherwise print
/// "error: XDG_RUNTIME_DIR is invalid or not set" (several times) on headless machines,
/// which is not an error of vplanet's. The folder is `vplanet-runtime-UID` in the temp
/// folder, mode 0700, used only when it is this user's and private. Runs before any
/// thread is started, so changing the environment is sound.
fn private_runtime_dir() {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    let valid = |p: &std::path::Path| {
        std::fs::metadata(p).is_ok_and(|m| {
            // SAFETY: getuid has no preconditions and cannot fail.
            m.is_dir()
                && m.uid() == unsafe { libc::getuid() }
                && m.permissions().mode() & 0o077 == 0
        })
    };
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| valid(std::path::Path::new(&d))) {
        return;
    }
    // SAFETY: as above.
    let uid = unsafe { libc::getuid() };
    let dir = std::env::temp_dir().join(format!("vplanet-runtime-{uid}"));
    let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    if valid(&dir) {
        // SAFETY: no other thread exists yet (called first thing in `main`, before any
        // command starts threads), so nothing reads the environment concurrently.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}
