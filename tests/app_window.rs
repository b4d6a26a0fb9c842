//! The show's windows, run as the real binary. Without a display it must explain how to
//! export instead; under Xvfb (`xvfb-run`, installed by `.ci/run`) it runs N frames and
//! saves each window's own image. These tests never skip: a missing `xvfb-run` fails.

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

fn xvfb_run() -> Command {
    let found = Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        found,
        "xvfb-run is needed for the window smoke test: apt-get install xvfb xauth (.ci/run does)"
    );
    let mut c = Command::new("xvfb-run");
    c.args(["-a", "-s", "-screen 0 1280x800x24"]);
    c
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
        text.contains("vplanet export --preset paper-delta-0.5 --out frames"),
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
    let mut cmd = xvfb_run();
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
    let _ = std::fs::remove_dir_all(&dir);
}
