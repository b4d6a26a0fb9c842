//! The live show player: `vplanet show --show` under `xvfb-run` (lavapipe)
//! applies each key on the first frame at or after its show time, in order, with the
//! key's values on that frame; a keyed fade to 0 leaves the dome black. A bad show is
//! refused with file:line before any window.
//!
//! Show times are the player's own logical clock, read from the hidden `--show-log`
//! (one line per key applied: the key's time, the frame's show time, the previous
//! frame's show time, the values drawn). Nothing here measures how long anything took;
//! the deadlines only bound a hang. The window tests need `xvfb-run` and fail, not
//! skip, without it.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_vplanet");
/// Bounds a hang of a start-up under xvfb on a loaded machine (seconds to tens).
const DEADLINE: Duration = Duration::from_secs(240);

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("showlive", name)
}

/// A small show: full brightness with heading 0 from t = 0 at time scale 0.5; the
/// heading steps to 90° at 0.6; a temperature change at 1.2 (fade held at 1 by a step);
/// the fade steps to 0 at 1.5. Every value on a key's frame is exact whatever the frame
/// rate (steps and constants), so the test can assert them.
const SHOW: &str = r#"title = "live test"
preset = "paper-delta-0.5"
set = ["simulation.grid=32", "simulation.particles=2000"]

[[key]]
t = 0
fade = 1
heading_deg = 0
time_scale = 0.5

[[key]]
t = 0.6
ease = "step"
heading_deg = 90

[[key]]
t = 1.2
ease = "step"
fade = 1
temperature = 0.01

[[key]]
t = 1.5
fade = 0
"#;

/// One `--show-log` line: `key I t_key=.. show_t=.. previous_show_t=.. jump=.. ...`.
#[derive(Debug)]
struct Applied {
    index: usize,
    key_t: f64,
    show_t: f64,
    previous_t: f64,
    jump: bool,
    fade: f64,
    heading_deg: f64,
    speed: f64,
}

fn field<'a>(line: &'a str, name: &str) -> &'a str {
    line.split_whitespace()
        .find_map(|w| w.strip_prefix(name).and_then(|r| r.strip_prefix('=')))
        .unwrap_or_else(|| panic!("no {name}= in {line:?}"))
}

fn num(line: &str, name: &str) -> f64 {
    field(line, name)
        .parse()
        .unwrap_or_else(|e| panic!("{name} in {line:?}: {e}"))
}

/// The keys applied, and the show time of the exit line.
type Log = (Vec<Applied>, Option<f64>);
/// A screenshot: channels per pixel and the pixels.
type Image = (usize, Vec<u8>);

fn read_log(path: &Path) -> Log {
    let text = std::fs::read_to_string(path).expect("the show log");
    let mut keys = Vec::new();
    let mut exit = None;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("key ") {
            keys.push(Applied {
                index: rest.split_whitespace().next().unwrap().parse().unwrap(),
                key_t: num(line, "t_key"),
                show_t: num(line, "show_t"),
                previous_t: num(line, "previous_show_t"),
                jump: field(line, "jump") == "true",
                fade: num(line, "fade"),
                heading_deg: num(line, "heading_deg"),
                speed: num(line, "speed"),
            });
        } else if line.starts_with("exit ") {
            exit = Some(num(line, "show_t"));
        }
    }
    (keys, exit)
}

/// Runs the show under xvfb until show time `exit_s`; returns the log and the dome
/// screenshot's RGB(A) pixels.
fn play(dir: &Path, text: &str, exit_s: f64) -> (Log, Image) {
    let show = dir.join("live.toml");
    std::fs::write(&show, text).unwrap();
    let log = dir.join("show.log");
    let shots = dir.join("shots");
    let mut cmd = common::xvfb_run("1280x1024x24");
    cmd.arg(BIN)
        .args(["show", "--windowed", "--no-config", "--go", "--show"]);
    cmd.arg(&show);
    cmd.args([
        "--dome-size",
        "192x192",
        "--console-size",
        "1000x800",
        "--exit-after-show-s",
        &exit_s.to_string(),
        "--show-log",
    ]);
    cmd.arg(&log).arg("--screenshot-dir").arg(&shots);
    let dir_env = dir.join("xdg");
    std::fs::create_dir_all(&dir_env).unwrap();
    cmd.env("XDG_RUNTIME_DIR", &dir_env);
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the show");
    let until = Instant::now() + DEADLINE;
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if Instant::now() > until {
            let _ = child.kill();
            panic!("the show did not reach show time {exit_s} within {DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let out = child.wait_with_output().expect("stderr");
    assert!(
        status.success(),
        "{status:?}:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(shots.join("dome.png")).expect("dome.png"),
    ));
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size().expect("png size")];
    let info = reader.next_frame(&mut buf).expect("png frame");
    buf.truncate(info.buffer_size());
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("RGB(A) screenshots, got {other:?}"),
    };
    (read_log(&log), (channels, buf))
}

fn lit_pixels((channels, px): &Image) -> usize {
    px.chunks(*channels)
        .filter(|p| p[..3].iter().any(|&c| c > 0))
        .count()
}

#[test]
fn live_playback_applies_keys_at_their_show_times_under_xvfb() {
    let dir = scratch("play");
    let ((keys, exit), dome) = play(&dir, SHOW, 1.8);
    let order: Vec<usize> = keys.iter().map(|k| k.index).collect();
    assert_eq!(order, [0, 1, 2, 3], "every key once, in order: {keys:?}");
    let times = [0.0, 0.6, 1.2, 1.5];
    for (k, t) in keys.iter().zip(times) {
        assert_eq!(k.key_t, t, "{k:?}");
        assert!(!k.jump, "{k:?}");
        // The first frame at or after the key: its show time has reached the key's,
        // the frame before had not (key 0 applies on the first frame, at 0).
        assert!(k.show_t >= k.key_t, "applied before its time: {k:?}");
        if k.index > 0 {
            assert!(k.previous_t < k.key_t, "applied a frame late: {k:?}");
        } else {
            assert_eq!(k.show_t, 0.0, "standing by at 0 until the first state");
        }
        // The time scale is the simulation's speed from the first key on.
        assert_eq!(k.speed, 0.5, "{k:?}");
    }
    // The values drawn on each key's own frame (steps and constants: exact).
    assert_eq!((keys[0].fade, keys[0].heading_deg), (1.0, 0.0));
    assert_eq!(keys[1].heading_deg, 90.0, "the heading steps at 0.6");
    assert_eq!(keys[2].fade, 1.0, "the fade holds at 1 up to 1.5 (a step)");
    assert_eq!(keys[3].fade, 0.0, "the fade steps to 0 at 1.5");
    let exit = exit.expect("the exit line");
    assert!(exit >= 1.8, "quit at show time {exit}");
    assert_eq!(
        lit_pixels(&dome),
        0,
        "after the fade key the dome is black (every pixel)"
    );
    let _ = std::fs::remove_dir_all(&dir);

    // The control: the same show with its fade key moved to t = 100, stopped at 1.8,
    // shows the cloud (so the black above is the key's doing).
    let dir = scratch("lit");
    let late_fade = SHOW.replace("t = 1.5\nfade = 0", "t = 100\nfade = 0");
    assert_ne!(late_fade, SHOW);
    let ((keys, _), dome) = play(&dir, &late_fade, 1.8);
    let order: Vec<usize> = keys.iter().map(|k| k.index).collect();
    assert_eq!(order, [0, 1, 2], "{keys:?}");
    let lit = lit_pixels(&dome);
    assert!(
        lit > 50,
        "before the fade key the cloud is drawn: {lit} lit pixels"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bad show is refused by the command line with file:line, the field, the value and
/// the range, before the display is looked for (no DISPLAY: a later check would report
/// that instead), and the hidden hooks need --show.
#[test]
fn a_bad_show_is_refused_before_any_window() {
    let dir = scratch("bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[[key]]\nt = 0\n\n[[key]]\nt = 1\ntilt_deg = 95\n").unwrap();
    let run = |args: &[&str]| {
        let out = Command::new(BIN)
            .args(["show", "--windowed", "--no-config"])
            .args(args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .env_remove("WAYLAND_SOCKET")
            .output()
            .expect("run vplanet");
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = run(&["--show", bad.to_str().unwrap()]);
    assert!(
        e.contains("bad.toml:6: `tilt_deg` = 95: out of range (allowed: -90..=90)"),
        "{e}"
    );
    assert!(!e.contains("no display"), "refused before the display: {e}");
    let e = run(&["--show", "no-such-show"]);
    assert!(e.contains("built-in shows"), "{e}");
    let e = run(&["--go"]);
    assert!(e.contains("--go: only with --show"), "{e}");
    let e = run(&["--show", "two-arms", "--preset", "no-such-preset"]);
    assert!(e.contains("no-such-preset"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
