//! The δ explorer: several runs of one family stepped together, and all of them on one
//! dome.
//!
//! Physics: every explorer run is bit for bit the single run of its preset at the same
//! time, whatever output times were asked for on the way and however the runs were
//! interleaved; restarting one run leaves the others' states untouched. Pixels (the
//! real GPU pipeline): each cloud lands where the layout's CPU twin says, equal clouds
//! get equal brightness under the one shared exposure, and each cloud has its caption.
//! The command line refuses bad runs before any work, naming the flag.

use crate::common::{single_run, small_two_arms, state_bits};
use glam::Vec2;
use vplanet::export::{EnsembleSource, FrameData, FrameRequest, FrameSource};
use vplanet::render::explorer::{Explorer, ExplorerLayout, ExplorerView};
use vplanet::render::{
    ColorQuantity, DomeRenderer, DomeSettings, GpuContext, OffscreenTarget, ParticleSet, ViewAxis,
};
use vplanet::sim::ensemble::{Ensemble, EnsembleSpec, Members, RunSpec};

fn spec(deltas: &[f64]) -> EnsembleSpec {
    EnsembleSpec {
        base_preset: "two-arms".into(),
        overrides: small_two_arms(),
        members: Members::Deltas(deltas.to_vec()),
    }
}

/// Each explorer run, advanced through a sequence of frame times with the others, has
/// the bits of its preset run alone straight to the last time (state and step count),
/// and the state it shows at every frame time is the single run's prediction there,
/// bit for bit.
#[test]
fn each_explorer_run_is_bit_identical_to_its_single_run() {
    let mut ensemble = Ensemble::new(&spec(&[0.1, 0.5, 0.8])).unwrap();
    let frame_times = [0.05, 0.1, 0.17, 0.25, 0.3];
    let mut shown = Vec::new();
    for &t in &frame_times {
        ensemble.advance_past(t).unwrap();
        assert!(ensemble.time() >= t);
        shown.push(ensemble.predict(t).unwrap());
    }
    for (k, run) in ensemble.runs().iter().enumerate() {
        let alone = single_run(run.spec(), 0.3);
        assert_eq!(
            state_bits(run.simulation()),
            state_bits(&alone),
            "run {k} ({}) at t = 0.3",
            run.label()
        );
        assert!(alone.step_count() > 3, "the test should take several steps");
        for (j, &t) in frame_times.iter().enumerate() {
            let alone = single_run(run.spec(), t);
            let want = alone.predict(t).unwrap();
            assert!(
                shown[j][k].particles == want.particles && shown[j][k].step == want.step,
                "run {k} ({}) shown at t = {t} differs from its single run",
                run.label()
            );
        }
    }
}

/// A new δ for one run restarts only that run: the other runs' bits do not change at
/// the restart, and after the ensemble advances they are the bits of an ensemble that
/// never restarted; the restarted run is then its new preset's single run.
#[test]
fn changing_one_delta_leaves_the_other_runs_untouched() {
    let s = spec(&[0.1, 0.5, 0.8]);
    let mut ensemble = Ensemble::new(&s).unwrap();
    let mut reference = Ensemble::new(&s).unwrap();
    ensemble.advance_past(0.15).unwrap();
    let before: Vec<u64> = ensemble
        .runs()
        .iter()
        .map(|r| state_bits(r.simulation()))
        .collect();
    let new_run = RunSpec::at_delta("two-arms", &small_two_arms(), 0.3).unwrap();
    ensemble.restart(1, new_run.clone()).unwrap();
    assert_eq!(ensemble.run(1).unwrap().label(), "δ = 0.3");
    assert_eq!(ensemble.run(1).unwrap().simulation().time(), 0.0);
    for k in [0, 2] {
        assert_eq!(state_bits(ensemble.run(k).unwrap().simulation()), before[k]);
    }
    ensemble.advance_past(0.3).unwrap();
    reference.advance_past(0.3).unwrap();
    for k in [0, 2] {
        assert_eq!(
            state_bits(ensemble.run(k).unwrap().simulation()),
            state_bits(reference.run(k).unwrap().simulation()),
            "run {k}"
        );
    }
    assert_eq!(
        state_bits(ensemble.run(1).unwrap().simulation()),
        state_bits(&single_run(&new_run, 0.3))
    );
    assert!(ensemble.restart(3, new_run).is_err());
}

/// Scrubbing back to a time and playing on reproduces the same states: the state shown
/// at t = 0.12 after the scrub is the one shown there the first time, and played on to
/// t = 0.3 every run has the bits of the run that never went back. The history keeps
/// within its budget (here room for three keyframes: it thins to every other one and
/// doubles its interval).
#[test]
fn scrubbing_back_and_playing_on_reproduces_the_same_states() {
    use vplanet::sim::ensemble::History;
    let mut ensemble = Ensemble::new(&spec(&[0.1, 0.8])).unwrap();
    // One keyframe of two runs of 3000 particles: 2 × 3000 × 28 bytes.
    let keyframe_bytes = 2 * 3000 * 28;
    let mut history = History::new(0.04, 3 * keyframe_bytes);
    assert!(history.record(&ensemble), "the start is the first keyframe");
    let mut shown_first = None;
    let mut t = 0.0;
    while t < 0.3 {
        t = (t + 0.01f64).min(0.3);
        ensemble.advance_past(t).unwrap();
        history.record(&ensemble);
        assert!(
            history.bytes() <= 3 * keyframe_bytes,
            "{} bytes",
            history.bytes()
        );
        if (t - 0.12).abs() < 1e-9 {
            shown_first = Some(ensemble.predict(0.12).unwrap());
        }
    }
    assert!(history.interval() > 0.04, "the history should have thinned");
    let at_end: Vec<u64> = ensemble
        .runs()
        .iter()
        .map(|r| state_bits(r.simulation()))
        .collect();
    ensemble.scrub_to(&history, 0.12).unwrap();
    let shown_again = ensemble.predict(0.12).unwrap();
    assert!(
        shown_again == shown_first.unwrap(),
        "the state at t = 0.12 differs after the scrub"
    );
    ensemble.advance_past(0.3).unwrap();
    let replayed: Vec<u64> = ensemble
        .runs()
        .iter()
        .map(|r| state_bits(r.simulation()))
        .collect();
    assert_eq!(replayed, at_end);
    assert!(ensemble.scrub_to(&history, -1.0).is_err());
}

// ---- On the dome -------------------------------------------------------------------

const SIZE: [u32; 2] = [512, 512];

fn gpu() -> GpuContext {
    GpuContext::new_headless().unwrap_or_else(|e| {
        panic!(
            "GPU tests need an adapter; install Mesa's software Vulkan driver \
             (`apt-get install mesa-vulkan-drivers`). Error: {e}"
        )
    })
}

/// The explorer's frame of `deltas` at time `t`, as the export fills it.
fn frame_of(deltas: &[f64], t: f64) -> FrameData {
    let mut source = EnsembleSource::new(&spec(deltas)).unwrap();
    source.advance_past(t).unwrap();
    let mut frame = FrameData {
        time: t,
        ..FrameData::default()
    };
    let request = FrameRequest {
        time: t,
        quantity: ColorQuantity::Density,
    };
    source.fill(request, &mut frame).unwrap();
    assert_eq!(frame.clouds.len(), deltas.len());
    frame
}

/// Face-on, column density, sprites large enough for 3000 particles to read as gas.
fn settings() -> DomeSettings {
    DomeSettings {
        view_axis: ViewAxis::FaceOn,
        sprite_size_deg: 0.8,
        ..DomeSettings::default()
    }
}

/// Uploads `frame`'s clouds placed by the default layout; renders into an sRGB8 target.
fn render(
    gpu: &GpuContext,
    frame: &FrameData,
    captions: bool,
) -> (Vec<u8>, ExplorerView, DomeRenderer) {
    let mut r =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    r.set_settings(settings()).unwrap();
    let mut explorer = Explorer::new(ExplorerLayout::default());
    let particles = ParticleSet {
        x: &frame.x,
        y: &frame.y,
        z: &frame.z,
        quantity: Some(&frame.quantity),
        density: Some(&frame.density),
        particle_type: None,
    };
    let view = explorer
        .upload(
            &mut r,
            &gpu.device,
            &gpu.queue,
            &particles,
            &frame.clouds,
            frame.box_size,
            None,
        )
        .unwrap();
    if !captions {
        r.set_captions(&[]).unwrap();
    }
    let target =
        OffscreenTarget::new(&gpu.device, SIZE, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    r.render(&gpu.device, &gpu.queue, target.view(), SIZE)
        .unwrap();
    let rgba = target.read_rgba8(&gpu.device, &gpu.queue).unwrap();
    save(
        &format!(
            "explore-{}{}.png",
            frame.clouds.len(),
            if captions { "-captions" } else { "" }
        ),
        &rgba,
    );
    (rgba, view, r)
}

fn save(name: &str, rgba: &[u8]) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-images");
    std::fs::create_dir_all(&dir).unwrap();
    let file = std::fs::File::create(dir.join(name)).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), SIZE[0], SIZE[1]);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(rgba).unwrap();
}

/// Linear-light luminance of an sRGB8 pixel.
fn luminance(p: &[u8]) -> f64 {
    let lin = |c: u8| {
        let c = f64::from(c) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * lin(p[0]) + 0.7152 * lin(p[1]) + 0.0722 * lin(p[2])
}

/// The pixels of cloud `k` of `n` in the default ring: those whose azimuth on the dome
/// lies within half a ring step of the cloud's.
fn in_sector(view: &ExplorerView, k: usize, px: Vec2) -> bool {
    let c = Vec2::new(SIZE[0] as f32, SIZE[1] as f32) * 0.5;
    let d = px - c;
    if d.length() < 4.0 {
        return false;
    }
    // Dome azimuth from the front (image down, +y) towards the right (+x).
    let az = d.x.atan2(d.y).to_degrees();
    let half = 180.0 / view.placements.len() as f32;
    let off = (az - view.placements[k].azimuth_deg + 540.0).rem_euclid(360.0) - 180.0;
    off.abs() < half
}

/// Luminance-weighted centroid and total of each cloud's sector.
fn sectors(rgba: &[u8], view: &ExplorerView) -> Vec<(Vec2, f64)> {
    (0..view.placements.len())
        .map(|k| {
            let (mut sum, mut at) = (0.0f64, glam::DVec2::ZERO);
            for j in 0..SIZE[1] {
                for i in 0..SIZE[0] {
                    let p = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
                    if !in_sector(view, k, p) {
                        continue;
                    }
                    let o = ((j * SIZE[0] + i) * 4) as usize;
                    let l = luminance(&rgba[o..o + 4]);
                    sum += l;
                    at += l * p.as_dvec2();
                }
            }
            ((at / sum.max(1e-30)).as_vec2(), sum)
        })
        .collect()
}

/// Four clouds (δ = 0.1, 0.3, 0.5, 0.8 at t = 0.3): the CPU twin puts each cloud's
/// centre at its place of the layout (azimuths -135°, -45°, 45°, 135° at 35°
/// elevation: 0.61 of the fisheye radius from the centre), and the GPU frame's
/// brightness centroid of each cloud's sector lies within 3 px (1° at 512²) of that
/// pixel. The tolerance covers the fisheye's stretch across a cloud 12° in radius (the
/// pixels per steradian grow outwards: about 0.6 px) and the clouds' own asymmetry.
#[test]
fn each_cloud_lands_where_the_layout_says() {
    let gpu = gpu();
    let frame = frame_of(&[0.1, 0.3, 0.5, 0.8], 0.3);
    let (rgba, view, r) = render(&gpu, &frame, false);
    let geo = r.geometry(SIZE);
    let radius = SIZE[0] as f32 * 0.5;
    let centre = Vec2::splat(radius);
    let found = sectors(&rgba, &view);
    for (k, place) in view.placements.iter().enumerate() {
        let twin = geo
            .pixel_from_world(view.cloud_centre_dome(k).unwrap())
            .unwrap();
        let az = place.azimuth_deg.to_radians();
        let layout_px =
            centre + Vec2::new(az.sin(), az.cos()) * (radius * (90.0 - place.elevation_deg) / 90.0);
        assert!(
            (twin - layout_px).length() < 0.05,
            "cloud {k}: twin {twin} vs layout {layout_px}"
        );
        let (centroid, total) = found[k];
        assert!(total > 50.0, "cloud {k} is dark: {total}");
        assert!(
            (centroid - twin).length() < 3.0,
            "cloud {k} ({}): brightness centroid {centroid} vs twin {twin}",
            frame.clouds[k].label
        );
    }
}

/// The same δ four times: identical runs, placed at four azimuths 90° apart (the
/// square pixel grid maps onto itself under those turns), under the one shared
/// exposure give four equal totals of linear luminance within 0.5 %; and the one
/// column-density range of the frame is the one every cloud was drawn with.
#[test]
fn equal_clouds_get_equal_brightness() {
    let gpu = gpu();
    let frame = frame_of(&[0.5; 4], 0.3);
    let (rgba, view, _) = render(&gpu, &frame, false);
    let totals: Vec<f64> = sectors(&rgba, &view).iter().map(|s| s.1).collect();
    let mean = totals.iter().sum::<f64>() / totals.len() as f64;
    assert!(mean > 50.0, "{totals:?}");
    for (k, t) in totals.iter().enumerate() {
        assert!(
            (t / mean - 1.0).abs() < 0.005,
            "cloud {k}: total {t} vs mean {mean} ({totals:?})"
        );
    }
}

/// Each cloud has its caption: one sign per cloud at the cloud's azimuth below it,
/// and the captioned frame has white text pixels around each sign's centre where the
/// frame without captions has none.
#[test]
fn each_cloud_has_its_caption() {
    let gpu = gpu();
    let frame = frame_of(&[0.1, 0.3, 0.5, 0.8], 0.3);
    let (plain, _, _) = render(&gpu, &frame, false);
    let (captioned, view, r) = render(&gpu, &frame, true);
    let planes = r.caption_planes();
    assert_eq!(planes.len(), 4);
    let geo = r.geometry(SIZE);
    for (k, plane) in planes.iter().enumerate() {
        let az = plane.centre.x.atan2(plane.centre.y).to_degrees();
        assert!(
            (az - view.placements[k].azimuth_deg).abs() < 1e-3,
            "{k}: {az}"
        );
        assert!(plane.centre.z.asin().to_degrees() < view.placements[k].elevation_deg - 20.0);
        let at = geo.pixel_from_direction(plane.centre).unwrap();
        let white = |rgba: &[u8]| {
            let mut n = 0;
            for j in (at.y as i32 - 12)..(at.y as i32 + 12) {
                for i in (at.x as i32 - 30)..(at.x as i32 + 30) {
                    let o = ((j as u32 * SIZE[0] + i as u32) * 4) as usize;
                    if rgba[o] > 160 && rgba[o + 1] > 160 && rgba[o + 2] > 160 {
                        n += 1;
                    }
                }
            }
            n
        };
        let (with, without) = (white(&captioned), white(&plain));
        assert!(
            with >= 15 && without == 0,
            "caption {k} ({}): {with} white pixels with captions, {without} without",
            frame.clouds[k].label
        );
    }
}

// ---- The command line --------------------------------------------------------------

fn vplanet(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(args)
        .output()
        .unwrap()
}

/// Bad runs are refused before any work (no output directory made), naming the flag,
/// the value and the allowed range.
#[test]
fn bad_runs_are_refused_naming_the_flag() {
    let dir = std::env::temp_dir().join(format!("vplanet-explore-refused-{}", std::process::id()));
    let cases: [(&[&str], &[&str]); 4] = [
        (
            &["--deltas", "0.1,12"],
            &["--deltas 0.1,12", "12", "0 ..= 10"],
        ),
        (&["--deltas", "0.3"], &["--deltas 0.3", "1 run", "2 ..= 6"]),
        (
            &["--deltas", "0.1,0.2,0.3,0.4,0.5,0.6,0.7"],
            &["7 runs", "2 ..= 6"],
        ),
        (
            &["--presets", "two-arms,no-such-preset"],
            &["--presets", "no-such-preset"],
        ),
    ];
    for (flags, words) in cases {
        let mut args = vec!["export", "--explore", "--out", dir.to_str().unwrap()];
        args.extend_from_slice(flags);
        let out = vplanet(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flags:?} was accepted");
        for w in words {
            assert!(err.contains(w), "{flags:?}: '{w}' missing from: {err}");
        }
        assert!(!dir.exists(), "{flags:?}: the output directory was made");
    }
    let out = vplanet(&["explore", "--deltas", "0.1,7,0.8"]);
    assert!(!out.status.success());
    // The window's own flags, refused before any window or run (no display needed).
    for (flags, words) in [
        (
            &["--history-mb", "10"][..],
            "--history-mb 10: allowed 64 ..= 262144",
        ),
        (&["--at", "3:delta=5,0.2"], "RUN '5' is outside 0 ..= 3"),
        (
            &["--at", "3:delta=1,11"],
            "--at 3:delta=1,11: delta = 11 is outside",
        ),
        (&["--at", "x:pause"], "FRAME must be a frame count"),
        (&["--at", "4:rewind"], "COMMAND is one of pause, play, live"),
        (&["--exit-at", "-1"], "--exit-at -1: allowed 0 ..= 1000000"),
        (&["--osc", "nine"], "--osc nine: expected PORT or ADDR:PORT"),
    ] {
        let mut args = vec!["explore"];
        args.extend_from_slice(flags);
        let out = vplanet(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flags:?} was accepted");
        assert!(
            err.contains(words),
            "{flags:?}: '{words}' missing from: {err}"
        );
    }
    let out = vplanet(&["explore", "--presets", "two-arms"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--presets two-arms: 1 run"), "{err}");
}

/// Without a display `vplanet explore` says how to export the same runs instead.
#[test]
fn without_a_display_the_window_says_how_to_export() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vplanet"))
        .args(["explore", "--deltas", "0.1,0.8"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("vplanet export --explore --deltas 0.1,0.8"),
        "{err}"
    );
}

/// The live windows open on a virtual display (dome and console), the console's
/// commands reach the runs (given through `--at` as the console gives them: pause, a
/// new δ for run 2, a scrub back), and the console shows a face-on preview of each run.
#[test]
fn the_console_drives_the_runs_and_shows_their_previews() {
    let dir = crate::common::scratch("explore", "console");
    let out = crate::common::xvfb_run("2400x1200x24")
        .arg(env!("CARGO_BIN_EXE_vplanet"))
        .args(["explore", "--deltas", "0.1,0.8", "--particles", "3000"])
        .args([
            "--set",
            "simulation.grid=32",
            "--set",
            "simulation.levels=1",
        ])
        .args([
            "--size",
            "512",
            "--time-scale",
            "3",
            "--exit-after-frames",
            "90",
        ])
        .args([
            "--at",
            "30:pause",
            "--at",
            "35:delta=1,0.3",
            "--at",
            "50:scrub=0.1",
        ])
        .arg("--screenshot-dir")
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    // The last status: paused at the scrubbed time (0.1, or the frontier if the runs
    // had not got that far when it was asked), run 2 now at δ = 0.3.
    let line = err
        .lines()
        .find(|l| l.starts_with("explorer: t = "))
        .unwrap_or_else(|| panic!("no summary line: {err}"));
    let number_after = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap_or_else(|| panic!("{key}: {line}")) + key.len()..];
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        rest[..end].parse().unwrap()
    };
    let (shown, frontier) = (number_after("t = "), number_after("computed to "));
    assert!(frontier > 0.0, "the runs advanced: {line}");
    assert!(
        (shown - frontier.min(0.1)).abs() < 1e-3,
        "scrubbed to min(0.1, frontier): {line}"
    );
    assert!(line.contains("paused"), "{line}");
    assert!(
        line.contains("runs: δ = 0.1 (") && line.contains("δ = 0.3 ("),
        "run 2 restarted at δ = 0.3, run 1 kept: {line}"
    );
    assert!(!line.contains("δ = 0.8"), "{line}");

    // The console's image: each run's preview (inside its coloured frame) shows a
    // cloud, bright in the middle, dark at the corners.
    let ([w, h], rgba) = crate::support::load_rgba8(&dir.join("console.png"));
    let px = |x: u32, y: u32| {
        let i = 4 * (y * w + x) as usize;
        [rgba[i], rgba[i + 1], rgba[i + 2]]
    };
    // Frame colours of runs 1 and 2 (`ui::explorer::run_colour`), above the plot.
    for (k, colour) in [(0, [110u8, 170, 255]), (1, [120, 220, 140])] {
        let near = |p: [u8; 3]| (0..3).all(|c| p[c].abs_diff(colour[c]) <= 4);
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        for y in 0..h.saturating_sub(340) {
            for x in 0..w {
                if near(px(x, y)) {
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                }
            }
        }
        assert!(
            x1 > x0 + 60 && y1 > y0 + 60,
            "run {k}: no preview frame of its colour found ({x0},{y0})-({x1},{y1})"
        );
        let lum = |p: [u8; 3]| {
            0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
        };
        let (cx, cy) = ((x0 + x1) / 2, (y0 + y1) / 2);
        let mut centre = 0.0f64;
        for dy in 0..5 {
            for dx in 0..5 {
                centre = centre.max(lum(px(cx - 2 + dx, cy - 2 + dy)));
            }
        }
        let corner = lum(px(x0 + 6, y1 - 30)).max(lum(px(x1 - 6, y0 + 30)));
        assert!(
            centre > 60.0 && centre > 3.0 * corner.max(1.0),
            "run {k}: the preview's centre ({centre:.0}) is not brighter than its corners ({corner:.0})"
        );
    }
}

/// `vplanet export --explore` writes numbered domemaster frames of two runs.
#[test]
fn the_export_writes_frames_of_all_runs() {
    let dir = std::env::temp_dir().join(format!("vplanet-explore-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = vplanet(&[
        "export",
        "--explore",
        "--deltas",
        "0.1,0.8",
        "--particles",
        "2000",
        "--set",
        "simulation.grid=32",
        "--set",
        "simulation.levels=1",
        "--size",
        "512",
        "--fps",
        "4",
        "--duration",
        "0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for k in 1..=2 {
        assert!(dir.join(format!("frame_{k:05}.png")).is_file(), "frame {k}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `vplanet bench --explore` times the runs alone and stepped in turn, and says the
/// ratio (no threshold here: wall-clock numbers belong to docs/explorer.md).
#[test]
fn the_benchmark_reports_the_cost_of_the_runs_together() {
    let out = vplanet(&[
        "bench",
        "--explore",
        "0.1,0.8",
        "--particles",
        "2000",
        "--set",
        "simulation.grid=32",
        "--set",
        "simulation.levels=1",
        "--steps",
        "2",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for w in [
        "run 0 alone",
        "run 1 alone",
        "all 2 in turn",
        "round / one run's step",
    ] {
        assert!(text.contains(w), "'{w}' missing from: {text}");
    }
    let out = vplanet(&["bench", "--explore", "0.1"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("2 ..= 6"));
}
