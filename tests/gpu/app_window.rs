//! The show's windows, run as the real binary. Without a display it must explain how to
//! export instead; under Xvfb (`xvfb-run`, installed by `.ci/run`) it runs N frames and
//! saves each window's own image. These tests never skip: a missing `xvfb-run` fails.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_vplanet");

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vplanet-window-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `cmd` with a deadline; returns (success, stdout+stderr).
fn run_with_deadline(name: &str, mut cmd: Command, deadline: Duration) -> (bool, String) {
    let dir = out_dir(&format!("log-{name}"));
    std::fs::create_dir_all(&dir).expect("log dir");
    let log = dir.join("output.txt");
    let file = std::fs::File::create(&log).expect("log file");
    let err = file.try_clone().expect("log file");
    let mut child = cmd
        .stdout(Stdio::from(file))
        .stderr(Stdio::from(err))
        .spawn()
        .expect("start the command");
    let until = Instant::now() + deadline;
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break Some(s);
        }
        if Instant::now() > until {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    let _ = std::fs::remove_dir_all(&dir);
    match status {
        Some(s) => (s.success(), text),
        None => panic!("timed out after {deadline:?}:\n{text}"),
    }
}

fn read_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    ));
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("png data");
    let channels = info.color_type.samples();
    let px = buf[..info.buffer_size()]
        .chunks_exact(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, px)
}

fn luminance(p: [u8; 3]) -> f32 {
    0.2126 * p[0] as f32 + 0.7152 * p[1] as f32 + 0.0722 * p[2] as f32
}

#[test]
fn show_without_a_display_says_how_to_export_and_fails() {
    let mut cmd = Command::new(BIN);
    cmd.args(["show", "--no-config"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET");
    let (ok, text) = run_with_deadline("nodisplay-show", cmd, Duration::from_secs(60));
    assert!(!ok, "must exit non-zero without a display:\n{text}");
    assert!(
        text.contains("vplanet export --preset two-arms --out frames"),
        "must say how to export instead:\n{text}"
    );
    assert!(!text.contains("panicked"), "no panic:\n{text}");

    // `vplanet` alone is the same show.
    let mut cmd = Command::new(BIN);
    cmd.env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET");
    let (ok, text) = run_with_deadline("nodisplay-bare", cmd, Duration::from_secs(60));
    assert!(!ok && text.contains("vplanet export"), "{text}");
}

#[test]
fn show_smoke_under_xvfb_saves_a_fisheye_dome_and_the_console() {
    let dir = out_dir("smoke");
    let mut cmd = common::xvfb_run("1280x800x24");
    cmd.arg(BIN).args([
        "show",
        "--windowed",
        "--no-config",
        "--particles",
        "20000",
        "--dome-size",
        "512x512",
        "--console-size",
        "1280x800",
        "--exit-after-frames",
        "15",
        "--screenshot-dir",
    ]);
    cmd.arg(&dir);
    let (ok, text) = run_with_deadline("smoke", cmd, Duration::from_secs(300));
    assert!(ok, "vplanet show failed:\n{text}");
    assert!(!text.contains("GPU error"), "{text}");
    // The show names its adapter, on the backend WGPU_BACKEND asks for (CI runs this
    // on Vulkan and on GL).
    let adapter = text
        .lines()
        .find(|l| l.starts_with("vplanet show: adapter "))
        .unwrap_or_else(|| panic!("no adapter line:\n{text}"));
    match std::env::var("WGPU_BACKEND").as_deref() {
        Ok("gl") => assert!(adapter.contains("(Gl, "), "{adapter}"),
        Ok("vulkan") => assert!(adapter.contains("(Vulkan, "), "{adapter}"),
        _ => {}
    }

    // Dome: a domemaster fisheye, particles inside the circle, black outside.
    let (w, h, dome) = read_png(&dir.join("dome.png"));
    assert_eq!((w, h), (512, 512));
    let (cx, cy, r) = (w as f32 / 2.0, h as f32 / 2.0, w.min(h) as f32 / 2.0);
    let mut outside_max = 0u8;
    let mut inside_lit = 0usize;
    for (i, p) in dome.iter().enumerate() {
        let (x, y) = ((i as u32 % w) as f32 + 0.5, (i as u32 / w) as f32 + 0.5);
        let d = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
        if d > r + 1.0 {
            outside_max = outside_max.max(p[0].max(p[1]).max(p[2]));
        } else if d < r - 1.0 && luminance(*p) > 40.0 {
            inside_lit += 1;
        }
    }
    assert_eq!(outside_max, 0, "outside the fisheye circle must be black");
    assert!(
        inside_lit > 500,
        "particles inside the circle: {inside_lit} lit pixels (> 500 expected)"
    );

    // Console: its own image, with panels (text on dark panels) and the dome preview.
    let (w, h, console) = read_png(&dir.join("console.png"));
    assert_eq!((w, h), (1280, 800));
    let region_lit = |x0: u32, x1: u32, y0: u32, y1: u32, level: f32| {
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                if luminance(console[(y * w + x) as usize]) > level {
                    n += 1;
                }
            }
        }
        n
    };
    let left_text = region_lit(0, 300, 40, 700, 150.0);
    let right_text = region_lit(980, 1280, 40, 700, 150.0);
    let dark_left = 300 * 660 - region_lit(0, 300, 40, 700, 60.0);
    assert!(
        left_text > 1000,
        "simulation panel text: {left_text} bright pixels"
    );
    assert!(
        right_text > 1000,
        "dome panel text: {right_text} bright pixels"
    );
    assert!(dark_left > 300 * 660 / 2, "panels are dark with light text");
    let preview_lit = region_lit(340, 960, 40, 480, 40.0);
    assert!(
        preview_lit > 200,
        "the preview shows the dome image: {preview_lit} lit pixels"
    );
    // No GPU error, no red banner.
    assert_eq!(
        banner_pixels(&console),
        0,
        "a GPU error banner without an error"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A show whose first key opens the explorer (`explore = [0.1, 0.8]`), played live
/// under xvfb: the simulation thread runs the two runs and the dome window shows them
/// side by side at the layout's places, azimuths -90° and 90° at 35° elevation (left
/// and right of the centre, 156 px out at 512²). Each half's brightness centroid is
/// within 12 px of its place (the offline twin of this picture, tests/gpu/show_export.rs,
/// holds 8 px; the live frame is interpolated between published states and drawn at
/// the software adapter's particle budget), and the middle of the dome stays dark.
#[test]
fn a_show_key_opens_the_explorer_live() {
    let dir = out_dir("explore-live");
    std::fs::create_dir_all(&dir).unwrap();
    let show = dir.join("explore.toml");
    std::fs::write(
        &show,
        "[[key]]\nt = 0\nexplore = [0.1, 0.8]\nview_axis = \"face-on\"\nsprite_size_deg = 0.8\n\
         [[key]]\nt = 600\n",
    )
    .unwrap();
    let mut cmd = common::xvfb_run("1280x800x24");
    cmd.arg(BIN).args([
        "show",
        "--windowed",
        "--no-config",
        "--go",
        "--particles",
        "8000",
        "--set",
        "simulation.grid=32",
        "--dome-size",
        "512x512",
        "--console-size",
        "1280x800",
        "--exit-after-frames",
        "30",
        "--show",
    ]);
    cmd.arg(&show).arg("--screenshot-dir").arg(&dir);
    let (ok, text) = run_with_deadline("explore-live", cmd, Duration::from_secs(300));
    assert!(ok, "vplanet show failed:\n{text}");
    let (w, _, dome) = read_png(&dir.join("dome.png"));
    let half = w as f32 / 2.0;
    let place = (90.0 - 35.0) / 90.0 * half;
    let mut sums = [(0.0f64, 0.0f64, 0.0f64); 2];
    let mut middle = 0usize;
    for (i, p) in dome.iter().enumerate() {
        let (x, y) = ((i as u32 % w) as f32 + 0.5, (i as u32 / w) as f32 + 0.5);
        let l = f64::from(luminance(*p));
        if (x - half).hypot(y - half) < 0.3 * half && l > 40.0 {
            middle += 1;
        }
        let s = &mut sums[usize::from(x >= half)];
        *s = (s.0 + l, s.1 + l * f64::from(x), s.2 + l * f64::from(y));
    }
    assert_eq!(middle, 0, "the dome's middle holds no cloud");
    for (side, want_x) in [(0, half - place), (1, half + place)] {
        let (l, lx, ly) = sums[side];
        assert!(l > 1e4, "half {side} is dark ({l}):\n{text}");
        let (cx, cy) = ((lx / l) as f32, (ly / l) as f32);
        assert!(
            (cx - want_x).abs() < 12.0 && (cy - half).abs() < 12.0,
            "half {side}: centroid ({cx}, {cy}) vs ({want_x}, {half})"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Pixels of the GPU error banner's red (170, 30, 30), give or take the rounding of
/// the console's rendering.
fn banner_pixels(image: &[[u8; 3]]) -> usize {
    image
        .iter()
        .filter(|p| p[0].abs_diff(170) <= 6 && p[1].abs_diff(30) <= 6 && p[2].abs_diff(30) <= 6)
        .count()
}

/// A GPU error in the live show reaches the operator: a deliberate validation error
/// (hidden `--debug-gpu-error-at-frame`) puts the red banner in the console and makes
/// the show exit non-zero, naming the count and the error.
#[test]
fn a_gpu_error_shows_a_banner_and_fails_the_show() {
    let dir = out_dir("gpu-error");
    let mut cmd = common::xvfb_run("1280x800x24");
    cmd.arg(BIN).args([
        "show",
        "--windowed",
        "--no-config",
        "--particles",
        "5000",
        "--dome-size",
        "256x256",
        "--console-size",
        "1280x800",
        "--exit-after-frames",
        "10",
        "--debug-gpu-error-at-frame",
        "3",
        "--screenshot-dir",
    ]);
    cmd.arg(&dir);
    let (ok, text) = run_with_deadline("gpu-error", cmd, Duration::from_secs(300));
    assert!(!ok, "the show exited 0 after a GPU error:\n{text}");
    assert!(text.contains("GPU error: "), "{text}");
    assert!(text.contains("the GPU reported 1 error(s)"), "{text}");
    let (w, h, console) = read_png(&dir.join("console.png"));
    assert_eq!((w, h), (1280, 800));
    let red = banner_pixels(&console);
    assert!(
        red > 2000,
        "no GPU error banner in the console: {red} red pixels"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Lit pixels inside the fisheye circle and the brightest channel outside it.
fn fisheye_stats(w: u32, h: u32, dome: &[[u8; 3]], level: f32) -> (usize, u8) {
    let (cx, cy, r) = (w as f32 / 2.0, h as f32 / 2.0, w.min(h) as f32 / 2.0);
    let mut outside_max = 0u8;
    let mut inside_lit = 0usize;
    for (i, p) in dome.iter().enumerate() {
        let (x, y) = ((i as u32 % w) as f32 + 0.5, (i as u32 / w) as f32 + 0.5);
        let d = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
        if d > r + 1.0 {
            outside_max = outside_max.max(p[0].max(p[1]).max(p[2]));
        } else if d < r - 1.0 && luminance(*p) > level {
            inside_lit += 1;
        }
    }
    (inside_lit, outside_max)
}

#[test]
fn show_plays_a_snapshot_sequence_under_xvfb() {
    let dir = out_dir("snapshots");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gadget4");
    let mut cmd = common::xvfb_run("1280x800x24");
    cmd.arg(BIN)
        .args(["show", "--windowed", "--no-config", "--snapshots"]);
    cmd.arg(&fixture).args([
        "--dome-size",
        "512x512",
        "--exit-after-frames",
        "15",
        "--screenshot-dir",
    ]);
    cmd.arg(&dir);
    let (ok, text) = run_with_deadline("snapshots", cmd, Duration::from_secs(300));
    assert!(ok, "vplanet show --snapshots failed:\n{text}");
    assert!(!text.contains("GPU error"), "{text}");
    assert!(
        !text.contains("warning"),
        "the fixture is not damaged:\n{text}"
    );

    // The fixture's 260 particles on the fisheye, black outside the circle.
    let (w, h, dome) = read_png(&dir.join("dome.png"));
    assert_eq!((w, h), (512, 512));
    let (inside_lit, outside_max) = fisheye_stats(w, h, &dome, 20.0);
    assert_eq!(outside_max, 0, "outside the fisheye circle must be black");
    assert!(
        inside_lit > 200,
        "snapshot particles inside the circle: {inside_lit} lit pixels (> 200 expected)"
    );
    // Colour by type (inferno): violet dark matter, pale-yellow stars.
    let violet = dome
        .iter()
        .filter(|p| p[2] as i32 > p[1] as i32 + 30 && p[0] as i32 > p[1] as i32 + 30)
        .count();
    let pale_yellow = dome
        .iter()
        .filter(|p| p[0] > 200 && p[1] > 200 && (p[2] as i32) < p[1] as i32 - 20)
        .count();
    assert!(
        violet > 200 && pale_yellow > 100,
        "each type its own colour: {violet} violet, {pale_yellow} pale-yellow pixels"
    );

    // The console says it is playing snapshots (its panel has text) and shows the dome.
    let (w, _, console) = read_png(&dir.join("console.png"));
    let lit = |x0: u32, x1: u32, y0: u32, y1: u32, level: f32| {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| luminance(console[(y * w + x) as usize]) > level)
            .count()
    };
    // The whole height of the simulation panel (its rows grew with the flux pickers,
    // which pushed the bright "Export" heading below y = 700).
    assert!(lit(0, 300, 40, 790, 150.0) > 1000, "simulation panel text");
    assert!(
        lit(340, 960, 40, 480, 40.0) > 50,
        "the preview shows the dome image"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn show_snapshot_flags_are_checked_before_any_window_opens() {
    // No display: a flag error must come first (not the "no display" hint).
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gadget4");
    let fixture = fixture.to_str().expect("utf-8 path");
    let cases: [(&[&str], &str); 6] = [
        (
            &["--snapshots", "/no/such/dir"],
            "--snapshots /no/such/dir: no such file or directory",
        ),
        (
            &["--snapshots", fixture, "--max-particles", "0"],
            "--max-particles 0: allowed 1 ..= 100000000",
        ),
        (
            &["--snapshots", fixture, "--max-particles", "200000000"],
            "--max-particles 200000000: allowed 1 ..= 100000000",
        ),
        (
            &["--snapshots", fixture, "--preset", "paper-delta-0.8"],
            "--snapshots: --preset paper-delta-0.8 does not apply",
        ),
        (
            &["--max-particles", "1000"],
            "--max-particles 1000: only with --snapshots",
        ),
        (
            &["--snapshots", fixture, "--unit-length-cm", "-1"],
            "--unit-length-cm -1: allowed a finite number > 0",
        ),
    ];
    for (args, expected) in cases {
        let mut cmd = Command::new(BIN);
        cmd.args(["show", "--no-config"])
            .args(args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .env_remove("WAYLAND_SOCKET");
        let (ok, text) = run_with_deadline("snapshot-flags", cmd, Duration::from_secs(60));
        assert!(!ok, "{args:?} must fail:\n{text}");
        assert!(
            text.contains(expected),
            "{args:?}: expected {expected:?} in:\n{text}"
        );
        assert!(
            !text.contains("no display"),
            "{args:?}: checked before any window"
        );
        assert!(!text.contains("panicked"), "{text}");
    }
    // Valid flags but no display: the hint says how to export the same sequence.
    let mut cmd = Command::new(BIN);
    cmd.args(["show", "--no-config", "--snapshots", fixture])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET");
    let (ok, text) = run_with_deadline("snapshot-nodisplay", cmd, Duration::from_secs(60));
    assert!(!ok);
    assert!(
        text.contains(&format!(
            "vplanet export --snapshots {fixture} --out frames"
        )),
        "{text}"
    );
}
