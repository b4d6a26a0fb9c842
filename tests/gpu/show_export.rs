//! Show scripts through the exporter: a fade to black, a frozen simulation,
//! a keyed heading where the CPU projection predicts it, a restart at a key, the same
//! show exported byte-identically and resumed, and bad files refused before anything
//! is written. Small clouds at 512² on Mesa's lavapipe.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use glam::Vec3;
use vplanet::export::{
    ExportControl, ExportError, ExportOptions, FrameData, FrameRequest, FrameSource, SimSource,
    SyntheticSource, run_export_with_source,
};
use vplanet::render::{CameraMode, ColorQuantity, DomeSettings, Look, Scene, ViewGeometry};
use vplanet::show::{Base, Show, SimAction, parse::parse};

const SIZE: u32 = 512;
/// A small simulation: 4096 particles on a 32³ grid (seconds per frame on two cores).
const SMALL: [&str; 2] = ["simulation.grid=32", "simulation.particles=4096"];

fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/test-show")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn small_sets() -> Vec<String> {
    SMALL.iter().map(|s| s.to_string()).collect()
}

/// Export options of `text` (a show) at `fps` for `frames` frames, over `base`.
fn show_options(dir: &Path, text: &str, base: Base, fps: f64, frames: u64) -> ExportOptions {
    let show = Show::new(parse(text, "test.toml").unwrap(), base);
    let presets = show.load_presets(Some("two-arms"), &small_sets()).unwrap();
    ExportOptions {
        preset: "two-arms".into(),
        overrides: small_sets(),
        out_dir: dir.to_path_buf(),
        fps,
        duration_s: frames as f64 / fps,
        size_px: SIZE,
        encoder_threads: 1,
        sim_threads: 1,
        plan: Some(Arc::new(show.plan(&presets, fps, frames))),
        ..ExportOptions::default()
    }
}

/// RGB bytes of frame `index` (0-based).
fn pixels(opts: &ExportOptions, index: u64) -> Vec<u8> {
    let file = std::fs::File::open(opts.frame_path(index)).unwrap();
    let mut dec = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0; dec.output_buffer_size().unwrap()];
    dec.next_frame(&mut buf).unwrap();
    buf
}

fn lit(rgb: &[u8]) -> usize {
    rgb.iter().filter(|&&b| b > 0).count()
}

/// `fade = 0` is a black frame (every byte 0: the fade multiplies the output, and the
/// tone map of 0 is 0), and the same cloud at `fade = 1` is not.
#[test]
fn fade_zero_is_black() {
    let dir = fresh_dir("fade");
    let text = "[[key]]\nt = 0\nfade = 0\n[[key]]\nt = 0.5\nfade = 0\nease = \"step\"\n\
                [[key]]\nt = 1\nfade = 1\n";
    let opts = show_options(&dir, text, Base::default(), 2.0, 3);
    run_export_with_source(&opts, false, &ExportControl::new(), || {
        Ok(SyntheticSource::new(20_000, 3))
    })
    .unwrap();
    assert_eq!(lit(&pixels(&opts, 0)), 0, "fade 0: black");
    assert_eq!(lit(&pixels(&opts, 1)), 0, "a step holds fade 0 until t = 1");
    assert!(lit(&pixels(&opts, 2)) > 1000, "fade 1 shows the cloud");
}

/// `time_scale = 0` freezes the simulation: consecutive frames are identical pixel
/// for pixel; once it runs again the picture changes.
#[test]
fn time_scale_zero_freezes_the_frames() {
    let dir = fresh_dir("freeze");
    let text = "[[key]]\nt = 0\ntime_scale = 0\nease = \"step\"\n[[key]]\nt = 1\ntime_scale = 1\n";
    let opts = show_options(&dir, text, Base::default(), 4.0, 6);
    let preset = vplanet::sim::Preset::load("two-arms", &small_sets()).unwrap();
    run_export_with_source(&opts, false, &ExportControl::new(), move || {
        SimSource::new(&preset)
    })
    .unwrap();
    let first = pixels(&opts, 0);
    assert!(lit(&first) > 1000);
    for k in 1..4 {
        assert!(pixels(&opts, k) == first, "frame {k} differs while frozen");
    }
    assert!(
        pixels(&opts, 5) != first,
        "the simulation runs again after t = 1"
    );
}

/// A tight clump of particles off the box centre, always the same.
struct Clump;

const CLUMP_AT: Vec3 = Vec3::new(1.9, 1.75, 1.65);
const BOX: f32 = 3.2;

impl FrameSource for Clump {
    fn advance_past(&mut self, _time: f64) -> Result<(), ExportError> {
        Ok(())
    }
    fn fill(&mut self, _request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError> {
        // 64 particles within ±0.002 world units: under a pixel from 1.3 units away.
        let n = 64;
        let jitter = |i: usize, k: usize| ((i * 7 + k * 13) % 9) as f32 / 8.0 * 0.004 - 0.002;
        frame.box_size = [BOX; 3];
        frame.x = (0..n).map(|i| CLUMP_AT.x + jitter(i, 0)).collect();
        frame.y = (0..n).map(|i| CLUMP_AT.y + jitter(i, 1)).collect();
        frame.z = (0..n).map(|i| CLUMP_AT.z + jitter(i, 2)).collect();
        frame.density = vec![1.0; n];
        frame.quantity.clear();
        Ok(())
    }
}

/// Luminance-weighted centroid (pixel centres at +0.5) of the pixels at least half as
/// bright as the brightest.
fn bright_centroid(rgb: &[u8]) -> [f32; 2] {
    let lum: Vec<u32> = rgb
        .chunks_exact(3)
        .map(|p| u32::from(p[0]) + u32::from(p[1]) + u32::from(p[2]))
        .collect();
    let max = *lum.iter().max().unwrap();
    assert!(max > 0, "the clump is not drawn");
    let (mut sx, mut sy, mut sw) = (0.0f64, 0.0f64, 0.0f64);
    for (i, &l) in lum.iter().enumerate() {
        if 2 * l >= max {
            let (x, y) = ((i as u32 % SIZE) as f64, (i as u32 / SIZE) as f64);
            sx += (x + 0.5) * f64::from(l);
            sy += (y + 0.5) * f64::from(l);
            sw += f64::from(l);
        }
    }
    [(sx / sw) as f32, (sy / sw) as f32]
}

/// A heading keyed from 0° to 90° over one second turns the picture about the zenith:
/// at each frame the clump is where the CPU projection (`ViewGeometry`, the shader's
/// twin) puts it for heading 90° × t. Tolerance 1.5 px: the clump and its sprites are
/// a few pixels wide, and the centroid of the half-maximum pixels is within a pixel of
/// the projected centre; the clump moves about 100 px between frames, so a wrong
/// heading (or none) fails by far.
#[test]
fn keyed_heading_turns_the_picture_where_the_projection_predicts() {
    let dir = fresh_dir("heading");
    let settings = DomeSettings {
        camera: CameraMode::Box,
        look: Look::Emission,
        color_quantity: ColorQuantity::Fixed,
        adaptive_sprites: false,
        ..DomeSettings::default()
    };
    let base = Base {
        settings: settings.clone(),
        ..Base::default()
    };
    let text = "[[key]]\nt = 0\nheading_deg = 0\n[[key]]\nt = 1\nheading_deg = 90\n";
    let opts = show_options(&dir, text, base, 4.0, 5);
    run_export_with_source(&opts, false, &ExportControl::new(), || Ok(Clump)).unwrap();
    let mut previous: Option<[f32; 2]> = None;
    for k in 0..5u64 {
        let heading = 90.0 * k as f32 / 4.0;
        let expected = ViewGeometry::new(
            &DomeSettings {
                heading_deg: heading,
                ..settings.clone()
            },
            &Scene::from_box_size([BOX; 3]),
            [SIZE; 2],
        )
        .pixel_from_world(CLUMP_AT)
        .expect("the clump is on the dome");
        let got = bright_centroid(&pixels(&opts, k));
        let err = (glam::Vec2::from(got) - expected).length();
        assert!(
            err < 1.5,
            "frame {k} (heading {heading}°): clump at {got:?}, projection predicts {expected}"
        );
        if let Some(p) = previous {
            assert!((glam::Vec2::from(got) - glam::Vec2::from(p)).length() > 20.0);
        }
        previous = Some(got);
    }
}

/// A source that records the simulation time it shows at each frame.
struct Recorder {
    inner: SimSource,
    restarts: Arc<std::sync::Mutex<Vec<f64>>>,
}

impl FrameSource for Recorder {
    fn advance_past(&mut self, time: f64) -> Result<(), ExportError> {
        self.inner.advance_past(time)
    }
    fn fill(&mut self, request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError> {
        self.inner.fill(request, frame)
    }
    fn act(&mut self, action: &SimAction) -> Result<(), ExportError> {
        if matches!(action, SimAction::Restart(_)) {
            self.restarts.lock().unwrap().push(self.inner.time());
        }
        self.inner.act(action)
    }
}

/// `restart = true` at t = 0.5: the simulation time goes back to 0 (it was 0.5), and
/// the frames after the restart repeat the first ones pixel for pixel (the same
/// preset, seed and time steps), while the cloud does change between frames.
#[test]
fn restart_at_a_key_goes_back_in_simulation_time() {
    let dir = fresh_dir("restart");
    let text = "[[key]]\nt = 0\n[[key]]\nt = 0.5\nrestart = true\n";
    let opts = show_options(&dir, text, Base::default(), 4.0, 4);
    let plan = opts.plan.clone().unwrap();
    let times: Vec<f64> = plan.iter().map(|p| p.frame.sim_time).collect();
    assert_eq!(times, [0.0, 0.25, 0.0, 0.25]);
    let preset = vplanet::sim::Preset::load("two-arms", &small_sets()).unwrap();
    let restarts = Arc::new(std::sync::Mutex::new(Vec::new()));
    let r = restarts.clone();
    run_export_with_source(&opts, false, &ExportControl::new(), move || {
        Ok(Recorder {
            inner: SimSource::new(&preset)?,
            restarts: r,
        })
    })
    .unwrap();
    // One restart, from the step that reached frame 1's t = 0.25: the run takes its own
    // Courant steps, so the restart comes at or just past 0.25, before the
    // t = 0.5 a third frame would have shown.
    let at = restarts.lock().unwrap().clone();
    assert!(
        at.len() == 1 && at[0] >= 0.25 && at[0] < 0.5,
        "one restart, from t = 0.25 (or the step just past it): {at:?}"
    );
    assert!(pixels(&opts, 1) != pixels(&opts, 0), "the cloud evolves");
    assert!(
        pixels(&opts, 2) == pixels(&opts, 0),
        "after the restart: t = 0 again"
    );
    assert!(pixels(&opts, 3) == pixels(&opts, 1));
}

fn vplanet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(args)
        .output()
        .unwrap()
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

const CLI_SHOW: &str = "# a small show for the CLI test\n\
    set = [\"simulation.grid=32\"]\n\
    [[key]]\nt = 0\nfade = 0.2\ntime_scale = 0.5\n\
    [[key]]\nt = 1\nfade = 1\nheading_deg = 40\ntemperature = 0.2\n\
    [[key]]\nt = 1.5\nrestart = true\ncaption = \"again\"\n\
    [[key]]\nt = 2\nheading_deg = 80\n";

/// `vplanet export --show FILE`: the duration is the last key's (2 s at 4 fps: 8
/// frames), the same show exports byte-identically, and a resumed export (frames 5-8
/// deleted, `--resume`) reproduces the deleted frames byte for byte, re-simulating
/// through the temperature change and the restart.
#[test]
fn cli_show_export_is_byte_identical_and_resumes() {
    let root = fresh_dir("cli");
    std::fs::create_dir_all(&root).unwrap();
    let show = root.join("small.toml");
    std::fs::write(&show, CLI_SHOW).unwrap();
    let export = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "export",
            "--show",
            show.to_str().unwrap(),
            "--preset",
            "two-arms",
            "--particles",
            "4096",
            "--size",
            "512",
            "--fps",
            "4",
            "--threads",
            "1",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = vplanet(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (a, b) = (root.join("a"), root.join("b"));
    export(&a, &[]);
    export(&b, &[]);
    let names = listing(&a);
    assert_eq!(names.len(), 8, "{names:?}");
    assert_eq!(names, listing(&b));
    for n in &names {
        assert!(
            std::fs::read(a.join(n)).unwrap() == std::fs::read(b.join(n)).unwrap(),
            "{n} differs between two exports of the same show"
        );
    }
    for n in &names[4..] {
        std::fs::remove_file(b.join(n)).unwrap();
    }
    export(&b, &["--resume"]);
    for n in &names {
        assert!(
            std::fs::read(a.join(n)).unwrap() == std::fs::read(b.join(n)).unwrap(),
            "{n} differs after --resume"
        );
    }
}

/// Bad show files are refused with file:line, the field, the value and the allowed
/// range, before anything is written: the output directory is not even created.
#[test]
fn bad_show_files_are_refused_before_anything_is_written() {
    let root = fresh_dir("bad");
    std::fs::create_dir_all(&root).unwrap();
    let cases: [(&str, &str, &[&str]); 5] = [
        (
            "[[key]]\nt = 0\n\n[[key]]\nt = 2\ntilt_deg = 95\n",
            ":6:",
            &["tilt_deg", "95", "-90..=90"],
        ),
        (
            "[[key]]\nt = 0\nfade = 1\n[[key]]\nt = 0\n",
            ":5:",
            &["`t`", "increase"],
        ),
        (
            "[[key]]\nt = 0\nexposur = 2\n",
            ":3:",
            &["exposur", "unknown field", "exposure"],
        ),
        (
            "[[key]]\nt = 0\nfade = \"half\"\n",
            ":3:",
            &["fade", "\"half\"", "wrong type", "a number"],
        ),
        (
            "[[key]]\nt = 0\n[[key]]\nt = 1\npreset = \"no-such\"\n",
            ":5:",
            &["preset no-such"],
        ),
    ];
    for (i, (text, line, words)) in cases.iter().enumerate() {
        let file = root.join(format!("bad{i}.toml"));
        std::fs::write(&file, text).unwrap();
        let out = root.join(format!("out{i}"));
        let o = vplanet(&[
            "export",
            "--show",
            file.to_str().unwrap(),
            "--size",
            "512",
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "case {i} accepted");
        let at = format!("bad{i}.toml{line}");
        assert!(err.contains(&at), "case {i}: no {at} in: {err}");
        for w in *words {
            assert!(err.contains(w), "case {i}: no {w:?} in: {err}");
        }
        assert!(!out.exists(), "case {i}: the output directory was created");
    }
}

/// An `explore` key turns the one cloud into the explorer's runs side by side: from
/// that key on every frame holds the two runs (δ = 0.1 and 0.8 of the show's preset)
/// at the layout's places, azimuths -90° and 90° at 35° elevation, i.e. left and right
/// of the image centre at 0.61 of the fisheye radius (156 px at 512²). Each half's
/// brightness centroid lies within 8 px of its place: the clouds' own asymmetry
/// (4096 particles, about 12° across) and the fisheye's stretch, against a 156 px
/// offset a one-cloud frame would not show.
#[test]
fn an_explore_key_puts_the_runs_side_by_side() {
    let dir = fresh_dir("explore");
    let text = "[[key]]\nt = 0\nview_axis = \"face-on\"\nsprite_size_deg = 0.8\n\
                [[key]]\nt = 0.5\nexplore = [0.1, 0.8]\n";
    let opts = show_options(&dir, text, Base::default(), 2.0, 3);
    let preset = vplanet::sim::Preset::load("two-arms", &small_sets()).unwrap();
    run_export_with_source(&opts, false, &ExportControl::new(), move || {
        SimSource::new(&preset)
    })
    .unwrap();
    assert!(lit(&pixels(&opts, 0)) > 1000, "one cloud before the key");
    let half = SIZE as f32 / 2.0;
    let place = (90.0 - 35.0) / 90.0 * half;
    for k in [1, 2] {
        let rgb = pixels(&opts, k);
        // Luminance-weighted centroids of the left and right halves.
        let mut sums = [(0.0f64, 0.0f64, 0.0f64); 2];
        for (i, p) in rgb.chunks_exact(3).enumerate() {
            let (x, y) = (
                (i as u32 % SIZE) as f64 + 0.5,
                (i as u32 / SIZE) as f64 + 0.5,
            );
            let w = f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2]);
            let s = &mut sums[usize::from(x >= f64::from(half))];
            *s = (s.0 + w, s.1 + w * x, s.2 + w * y);
        }
        for (side, want_x) in [(0, half - place), (1, half + place)] {
            let (w, wx, wy) = sums[side];
            assert!(w > 1e4, "frame {k}: the {side} half is dark ({w})");
            let (cx, cy) = ((wx / w) as f32, (wy / w) as f32);
            assert!(
                (cx - want_x).abs() < 8.0 && (cy - half).abs() < 8.0,
                "frame {k}, half {side}: centroid ({cx}, {cy}) vs ({want_x}, {half})"
            );
        }
    }
}
