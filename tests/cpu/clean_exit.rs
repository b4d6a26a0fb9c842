//! Every command that opens the GPU exits with status 0, every time.
//!
//! Before the fix, about 1 short export in 30-50 died *after* writing all its frames
//! (`double free or corruption`, status 134, or a segmentation fault, 139): the simulation
//! pool's workers, one of which had opened the GPU and so held Mesa's thread-specific data,
//! were still tearing down while `main`'s exit handlers unloaded Mesa. Measured on this
//! machine with the old binary: 4 failures in 900 runs of the export below, 3 of them in 150
//! runs under heavy load (the race depends on scheduling). The loop here runs it 60
//! times: at 2 % a regression survives all 60 runs
//! with probability (1 - 0.02)^60 ≈ 0.3, so one CI run is not proof, but any failure is a
//! real one: a non-zero status is never expected.
//!
//! These tests run the real binary; the window tests run under `xvfb-run` (installed by
//! `.ci/run`) and fail, not skip, without it.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_vplanet");

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("exit", name)
}

/// Runs `cmd` to completion with a deadline (a hang is a failure too).
fn run(mut cmd: Command, deadline: Duration) -> Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the command");
    let until = Instant::now() + deadline;
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if Instant::now() > until {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!(
                "no exit within {deadline:?}:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn describe(out: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// The export, on a small grid so that 60 runs fit in CI (the teardown race does
/// not depend on the grid: it is in the exit path).
fn short_export(out: &Path) -> Command {
    let mut cmd = Command::new(BIN);
    cmd.args([
        "export",
        "--preset",
        "paper-delta-0.5",
        "--set",
        "simulation.grid=32",
        "--particles",
        "2000",
        "--size",
        "512",
        "--time-scale",
        "0.3",
        "--fps",
        "1",
        "--duration",
        "2",
        "--out",
    ]);
    cmd.arg(out);
    cmd
}

#[test]
fn a_short_export_exits_zero_sixty_times_in_a_row() {
    let dir = scratch("export");
    for run_index in 0..60 {
        let out_dir = dir.join(format!("run{run_index}"));
        let out = run(short_export(&out_dir), Duration::from_secs(120));
        assert!(
            out.status.success(),
            "run {run_index} of 60 did not exit 0:\n{}",
            describe(&out)
        );
        for frame in ["frame_00001.png", "frame_00002.png"] {
            assert!(
                out_dir.join(frame).is_file(),
                "run {run_index}: {frame} missing"
            );
        }
        let _ = std::fs::remove_dir_all(&out_dir);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bench_render_exits_zero() {
    for run_index in 0..5 {
        let mut cmd = Command::new(BIN);
        cmd.args([
            "bench-render",
            "--particles",
            "2000",
            "--sizes",
            "512",
            "--repeats",
            "1",
            "--export-frames",
            "2",
            "--export-size",
            "512",
        ]);
        let out = run(cmd, Duration::from_secs(120));
        assert!(
            out.status.success(),
            "bench-render run {run_index} did not exit 0:\n{}",
            describe(&out)
        );
    }
}

#[test]
fn the_show_exits_zero_after_its_frames_every_time_under_xvfb() {
    let dir = scratch("show");
    for run_index in 0..6 {
        let mut cmd = common::xvfb_run("1024x768x24");
        cmd.arg(BIN);
        common::small_show_args(&mut cmd, &dir.join("show.toml"), "256x256");
        cmd.args(["--exit-after-frames", "3"]);
        let out = run(cmd, Duration::from_secs(180));
        assert!(
            out.status.success(),
            "show run {run_index} did not exit 0:\n{}",
            describe(&out)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// SIGTERM and SIGINT end the show through its quit path: the settings file is written
/// (a fresh settings file always changes on a software adapter, whose rendered-particle
/// budget is set at start) and the status is 0.
#[test]
fn a_quit_signal_saves_settings_and_exits_zero_under_xvfb() {
    for signal in ["TERM", "INT"] {
        let dir = scratch(&format!("signal-{signal}"));
        let config = dir.join("show.toml");
        let frame_log = dir.join("frames.csv");
        let pid_file = dir.join("pid");
        // A shell that records its pid and becomes vplanet, so the signal reaches the
        // show itself, not xvfb-run.
        let mut inner = Command::new(BIN);
        common::small_show_args(&mut inner, &config, "256x256");
        let mut script = format!("echo $$ > '{}'; exec '{BIN}'", pid_file.display());
        for a in inner.get_args() {
            script.push_str(&format!(" '{}'", a.to_string_lossy()));
        }
        script.push_str(&format!(" --frame-log '{}'", frame_log.display()));
        let mut cmd = common::xvfb_run("1024x768x24");
        cmd.args(["sh", "-c", &script]);
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the show");
        // Wait (bounded) until the show has drawn a few frames.
        let until = Instant::now() + Duration::from_secs(180);
        loop {
            let lines = std::fs::read_to_string(&frame_log)
                .map(|t| t.lines().count())
                .unwrap_or(0);
            if lines > 3 {
                break;
            }
            if let Some(status) = child.try_wait().expect("wait") {
                let out = child.wait_with_output().expect("output");
                panic!(
                    "the show ended ({status:?}) before drawing frames:\n{}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            assert!(Instant::now() < until, "no frames within 180 s");
            std::thread::sleep(Duration::from_millis(100));
        }
        let pid = std::fs::read_to_string(&pid_file).expect("pid file");
        let killed = Command::new("kill")
            .args([format!("-{signal}"), pid.trim().to_owned()])
            .status()
            .expect("kill");
        assert!(killed.success(), "kill -{signal} {pid}");
        let until = Instant::now() + Duration::from_secs(60);
        while child.try_wait().expect("wait").is_none() {
            if Instant::now() > until {
                let _ = child.kill();
                panic!("the show did not exit within 60 s of SIG{signal}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let out = child.wait_with_output().expect("output");
        assert!(
            out.status.success(),
            "SIG{signal}: the show must exit 0:\n{}",
            describe(&out)
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("quit signal received"),
            "SIG{signal} must go through the quit path:\n{stderr}"
        );
        let saved = std::fs::read_to_string(&config)
            .unwrap_or_else(|e| panic!("SIG{signal}: settings not saved ({e}):\n{stderr}"));
        let parsed: Result<toml::Table, _> = saved.parse();
        assert!(
            parsed.is_ok(),
            "SIG{signal}: the saved settings must be a complete TOML file:\n{saved}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
