//! The live soak: `vplanet show` under xvfb on lavapipe, the simulation
//! restarted every few seconds (the hidden `--soak-restart-every SECONDS`, which
//! restarts the current preset on the simulation thread exactly as the console's
//! Restart does), for a few minutes. What it checks:
//!
//! - resident memory stays flat after warm-up: the largest VmRSS (`/proc/PID/status`)
//!   sampled in the last third of the soak is at most the largest of the second third
//!   plus [`RSS_TOLERANCE_MIB`] and [`RSS_TOLERANCE_FRACTION`] (see there for why);
//! - the frame loop keeps running: the frame log gains frames in every three sampling
//!   intervals (15 s), its frame counter has no gap, and frames follow the last restart;
//! - the restarts happen: the simulation thread reports each on stderr and the render
//!   side sees each (the newest simulation time in the frame log falls back);
//! - the show exits 0 on SIGTERM at the end (its quit path).
//!
//! No wall-clock speed threshold: the soak's length is wall time, the checks count
//! frames and restarts; deadlines are failure guards only.
//!
//! Every soak reports its memory figures and asserts them.
//!
//! The soak writes its figures (VmRSS and frame time median / p99 per interval, CSV;
//! a summary; a PNG plot) to `VPLANET_SOAK_OUT` (default: a directory under the
//! system's temp dir, printed). The one-hour soak of docs/reliability.md:
//!
//!     VPLANET_SOAK_SECONDS=3600 VPLANET_SOAK_OUT=soak-1h \
//!       cargo test --release --test cpu -- --ignored live_soak::one_hour_soak --nocapture
//!
//! It fails, not skips, without xvfb-run (installed by `.ci/run`).

use crate::common;

use std::fmt::Write as _;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vplanet::analysis::plot::{LinePlot, Series, line_plot_grid, palette};

const BIN: &str = env!("CARGO_BIN_EXE_vplanet");

/// Length of the CI soak, seconds (the suite's budget is well under 20 minutes).
const CI_SOAK_S: f64 = 105.0;
/// Default length of the ignored long soak, seconds.
const LONG_SOAK_S: f64 = 3600.0;
/// Restart period, seconds: "every few seconds". About 35 restarts in the CI
/// soak, so each third holds about 12.
const RESTART_EVERY_S: f64 = 3.0;
/// Sampling interval of VmRSS and the frame log, seconds.
const SAMPLE_EVERY_S: f64 = 5.0;

/// The frame loop has stalled when this many consecutive sampling intervals (15 s)
/// gained no frame. Not one interval: the 20-minute soak on a loaded machine drew a
/// single frame in some 5 s intervals (frames up to 4.5 s); a frame loop that stops
/// draws none, however long the window.
const STALL_SAMPLES: usize = 3;

/// Absolute part of the RSS tolerance. The show's memory is mostly Mesa's (lavapipe
/// and LLVM's code caches, the swapchain images) and the allocator's: glibc malloc
/// keeps freed arenas of the worker threads and returns them lazily, so the RSS of a
/// run that does not leak still moves by a few MiB between samples. One run at this
/// size (20,000 particles: 7 arrays of 4 bytes on the simulation side, 8 per slot in
/// the three published slots, about 2.5 MiB; grid 32³, under 1 MiB) leaked per restart
/// would add about 15 × 2.5 ≈ 37 MiB between the second and the last third, well over
/// this tolerance.
const RSS_TOLERANCE_MIB: f64 = 16.0;
/// Relative part of the RSS tolerance (of the second third's maximum): allocator and
/// driver caches that scale with what is mapped.
const RSS_TOLERANCE_FRACTION: f64 = 0.03;

/// How long the show may take to draw its first frames (failure guard, a loaded
/// machine compiles lavapipe's shaders slowly).
const START_DEADLINE: Duration = Duration::from_secs(240);
/// How long the show may take to exit after SIGTERM (failure guard).
const EXIT_DEADLINE: Duration = Duration::from_secs(90);

/// The CI soak (150 s): frames, restarts, exit 0 and flat memory. The memory check
/// failed until the fix: Mesa 22.3's lavapipe recompiled (and never freed) the
/// renderer's shaders on every pipeline bind while their constants were uniform buffers,
/// 0.3 MiB per rendered frame (docs/reliability.md, "Live soak"). With the constants in
/// storage buffers the soak measured thirds of 147.7 / 147.8 / 148.2 MiB.
#[test]
fn resident_memory_stays_flat_through_restarts() {
    let seconds = env_f64("VPLANET_SOAK_SECONDS").unwrap_or(CI_SOAK_S);
    soak(seconds, "ci");
}

/// The long soak (one hour by default): the same checks, the memory one included, and
/// the figures.
#[test]
#[ignore = "an hour long: VPLANET_SOAK_SECONDS=3600 cargo test --release --test cpu -- --ignored live_soak::one_hour_soak"]
fn one_hour_soak() {
    let seconds = env_f64("VPLANET_SOAK_SECONDS").unwrap_or(LONG_SOAK_S);
    soak(seconds, "long");
}

/// Redraws `soak.png` from the `samples.csv` of an earlier soak, in the directory named
/// by `VPLANET_SOAK_REPLOT`, without running one: for the figures in docs/ after a
/// change to the plot code. Fails without the variable or on a malformed file.
#[test]
#[ignore = "a tool: VPLANET_SOAK_REPLOT=DIR cargo test --release --test cpu -- --ignored live_soak::replot"]
fn replot_soak_figure() {
    let dir = PathBuf::from(
        std::env::var_os("VPLANET_SOAK_REPLOT")
            .expect("VPLANET_SOAK_REPLOT=DIR (a soak's output, holding samples.csv)"),
    );
    let path = dir.join("samples.csv");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let samples: Vec<Sample> = text
        .lines()
        .enumerate()
        .skip(1)
        .map(|(i, line)| {
            let v: Vec<f64> = line
                .split(',')
                .map(|f| {
                    f.parse()
                        .unwrap_or_else(|_| panic!("{path:?}:{}: {f:?}", i + 1))
                })
                .collect();
            assert_eq!(v.len(), 7, "{path:?}:{}: 7 columns expected", i + 1);
            Sample {
                elapsed_s: v[0],
                rss_mib: v[1],
                frames: v[2] as usize,
                new_frames: v[3] as usize,
                frame_ms_median: v[4],
                frame_ms_p99: v[5],
                restarts: v[6] as usize,
            }
        })
        .collect();
    assert!(samples.len() >= 3, "{path:?}: {} samples", samples.len());
    draw_soak_png(&dir, &samples).expect("soak.png");
    println!(
        "{:?} redrawn from {} samples",
        dir.join("soak.png"),
        samples.len()
    );
}

fn env_f64(key: &str) -> Option<f64> {
    let v = std::env::var(key).ok()?;
    let s: f64 = v
        .parse()
        .unwrap_or_else(|_| panic!("{key}={v}: expected a number of seconds"));
    assert!(
        s.is_finite() && s >= 30.0,
        "{key}={v}: at least 30 s (three thirds of samples)"
    );
    Some(s)
}

/// One sample of the running show.
#[derive(Clone, Debug)]
struct Sample {
    /// Seconds since the first frame.
    elapsed_s: f64,
    rss_mib: f64,
    /// Frame log rows so far.
    frames: usize,
    /// Frames drawn in this interval.
    new_frames: usize,
    /// Median and 99th percentile of the wall time between frames in this interval, ms.
    frame_ms_median: f64,
    frame_ms_p99: f64,
    /// Restarts reported on stderr so far.
    restarts: usize,
}

/// A frame log row (the columns the soak uses).
#[derive(Clone, Copy, Debug)]
struct Row {
    frame: u64,
    wall_ms: f64,
    newest_sim_time: f64,
}

/// The complete rows of the frame log (a row being written is left out).
fn read_rows(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let complete = match text.rfind('\n') {
        Some(i) => &text[..=i],
        None => return Vec::new(),
    };
    let mut lines = complete.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("frame log {}: no column {name}", path.display()))
    };
    let (c_frame, c_wall, c_newest) = (col("frame"), col("wall_ms"), col("newest_sim_time"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |c: usize| -> f64 {
                f.get(c)
                    .and_then(|v| v.parse().ok())
                    .unwrap_or_else(|| panic!("frame log {}: bad row {l:?}", path.display()))
            };
            Row {
                frame: num(c_frame) as u64,
                wall_ms: num(c_wall),
                newest_sim_time: num(c_newest),
            }
        })
        .collect()
}

fn rss_mib(pid: u32) -> Option<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn restarts_reported(stderr: &Path) -> usize {
    std::fs::read_to_string(stderr)
        .unwrap_or_default()
        .lines()
        .filter(|l| l.starts_with("vplanet show: soak restart "))
        .count()
}

/// Quantile `q` of `v` (nearest rank; NaN when empty).
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

/// Kills the show if the test fails before it exits.
struct Show {
    child: Child,
    pid: Option<u32>,
}

impl Drop for Show {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            if let Some(pid) = self.pid {
                let _ = Command::new("kill")
                    .args(["-KILL", &pid.to_string()])
                    .status();
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn out_dir(kind: &str) -> PathBuf {
    let d = match std::env::var_os("VPLANET_SOAK_OUT") {
        Some(d) => PathBuf::from(d),
        None => std::env::temp_dir().join(format!("vplanet-soak-{kind}-{}", std::process::id())),
    };
    std::fs::create_dir_all(&d).expect("soak output dir");
    d
}

fn soak(soak_s: f64, kind: &str) {
    let dir = out_dir(kind);
    let frame_log = dir.join("frames.csv");
    let stderr_path = dir.join("stderr.txt");
    let pid_file = dir.join("pid");
    for f in [&frame_log, &pid_file] {
        let _ = std::fs::remove_file(f);
    }
    // A shell that records its pid and becomes vplanet, so the samples and the signal
    // reach the show itself, not xvfb-run.
    let args = [
        "show",
        "--windowed",
        "--no-config",
        "--preset",
        "paper-delta-0.5",
        "--set",
        "simulation.grid=32",
        "--particles",
        "20000",
        "--dome-size",
        "256x256",
        "--console-size",
        "800x600",
    ];
    let mut script = format!("echo $$ > '{}'; exec '{BIN}'", pid_file.display());
    for a in args {
        script.push_str(&format!(" '{a}'"));
    }
    script.push_str(&format!(
        " --soak-restart-every {RESTART_EVERY_S} --frame-log '{}'",
        frame_log.display()
    ));
    let mut cmd = common::xvfb_run("1024x768x24");
    cmd.args(["sh", "-c", &script]);
    // stderr to a file: a pipe nobody reads during an hour would fill and stall the show.
    let stderr = File::create(&stderr_path).expect("stderr file");
    let child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::from(stderr))
        .spawn()
        .expect("start the show under xvfb-run");
    let mut show = Show { child, pid: None };
    let show_stderr = || std::fs::read_to_string(&stderr_path).unwrap_or_default();

    // Wait (bounded) for the first frames.
    let until = Instant::now() + START_DEADLINE;
    loop {
        if let Some(status) = show.child.try_wait().expect("wait") {
            panic!(
                "the show ended ({status:?}) before drawing frames:\n{}",
                show_stderr()
            );
        }
        if show.pid.is_none() {
            show.pid = std::fs::read_to_string(&pid_file)
                .ok()
                .and_then(|p| p.trim().parse().ok());
        }
        if show.pid.is_some() && read_rows(&frame_log).len() > 3 {
            break;
        }
        assert!(
            Instant::now() < until,
            "no frames within {START_DEADLINE:?}:\n{}",
            show_stderr()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let pid = show.pid.expect("pid");
    println!(
        "soak ({kind}): {soak_s} s, restart every {RESTART_EVERY_S} s, figures in {}",
        dir.display()
    );

    // The soak: sample VmRSS and the frame log every interval.
    let start = Instant::now();
    let mut samples: Vec<Sample> = Vec::new();
    let mut seen = read_rows(&frame_log).len();
    let mut next = SAMPLE_EVERY_S;
    while next <= soak_s + 1e-9 {
        let wake = start + Duration::from_secs_f64(next);
        while Instant::now() < wake {
            if let Some(status) = show.child.try_wait().expect("wait") {
                panic!(
                    "the show ended ({status:?}) {:.0} s into the soak:\n{}",
                    start.elapsed().as_secs_f64(),
                    show_stderr()
                );
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        let rss = rss_mib(pid).unwrap_or_else(|| panic!("no VmRSS for pid {pid}"));
        let rows = read_rows(&frame_log);
        let mut wall: Vec<f64> = rows[seen.min(rows.len())..]
            .iter()
            .map(|r| r.wall_ms)
            .collect();
        let s = Sample {
            elapsed_s: start.elapsed().as_secs_f64(),
            rss_mib: rss,
            frames: rows.len(),
            new_frames: rows.len().saturating_sub(seen),
            frame_ms_median: quantile(&mut wall, 0.5),
            frame_ms_p99: quantile(&mut wall, 0.99),
            restarts: restarts_reported(&stderr_path),
        };
        seen = rows.len();
        if kind == "long" {
            println!("{s:?}");
        }
        samples.push(s);
        next += SAMPLE_EVERY_S;
    }

    // End through the quit path.
    let killed = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status()
        .expect("kill");
    assert!(killed.success(), "kill -TERM {pid}");
    let until = Instant::now() + EXIT_DEADLINE;
    let status = loop {
        if let Some(status) = show.child.try_wait().expect("wait") {
            break status;
        }
        assert!(
            Instant::now() < until,
            "the show did not exit within {EXIT_DEADLINE:?} of SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let stderr = show_stderr();

    // The figures, before the checks (a failed soak is worth its figures too).
    let rows = read_rows(&frame_log);
    let restarts = restarts_reported(&stderr_path);
    let falls = rows
        .windows(2)
        .filter(|w| w[1].newest_sim_time < w[0].newest_sim_time)
        .count();
    let summary = write_figures(&dir, kind, soak_s, &samples, &rows, restarts, falls);
    println!("{summary}");

    assert!(
        status.success(),
        "the show must exit 0 on SIGTERM: {status:?}\n{stderr}"
    );
    assert!(
        stderr.contains("quit signal received"),
        "SIGTERM must go through the quit path:\n{stderr}"
    );

    // The frame loop kept running: frames in every window of STALL_SAMPLES intervals,
    // no gap in the counter, frames after the last restart.
    for w in samples.windows(STALL_SAMPLES) {
        let frames: usize = w.iter().map(|s| s.new_frames).sum();
        assert!(
            frames > 0,
            "no frame drawn between {:.0} s and {:.0} s into the soak ({w:?})\n{stderr}",
            w[0].elapsed_s - SAMPLE_EVERY_S,
            w[STALL_SAMPLES - 1].elapsed_s,
        );
    }
    for (i, w) in rows.windows(2).enumerate() {
        assert_eq!(
            w[1].frame,
            w[0].frame + 1,
            "frame log row {}: the frame counter jumps",
            i + 2
        );
    }
    let last_fall = rows
        .windows(2)
        .rposition(|w| w[1].newest_sim_time < w[0].newest_sim_time)
        .map_or(0, |i| i + 1);
    assert!(
        rows.len() > last_fall + 1,
        "no frame after the last restart"
    );

    // The restarts happened, and the render side saw them. A restart is due every
    // RESTART_EVERY_S after the previous run was built, so about soak_s / RESTART_EVERY_S
    // happen; a quarter of that is a generous floor for a loaded machine (building a
    // run of 20,000 particles takes milliseconds, but the scheduler may hold the
    // thread). A restart makes the newest simulation time in the frame log fall back on
    // the first frame that shows the new run; it is missed only when the next restart
    // comes before such a frame (a frame slower than the restart period: the 20-minute
    // soak on a loaded machine, frames up to 4.5 s, saw 380 of 396), or for the last one
    // before SIGTERM. So at least half must be seen (a render side that stopped
    // following restarts sees none), and never more falls than restarts (a fall without
    // a restart would be a run going back in time).
    let expected = soak_s / RESTART_EVERY_S;
    assert!(
        restarts as f64 >= expected / 4.0,
        "only {restarts} soak restarts in {soak_s} s (about {expected:.0} due)\n{stderr}"
    );
    assert!(
        falls <= restarts && 2 * falls >= restarts,
        "{restarts} restarts reported, but the frame log's newest simulation time fell back \
         {falls} times"
    );

    // Memory stays flat after warm-up (the first third).
    let third = samples.len() / 3;
    assert!(third >= 2, "too few samples ({}) for thirds", samples.len());
    let max = |s: &[Sample]| s.iter().map(|s| s.rss_mib).fold(f64::MIN, f64::max);
    let second = max(&samples[third..2 * third]);
    let last = max(&samples[2 * third..]);
    let allowed = second * (1.0 + RSS_TOLERANCE_FRACTION) + RSS_TOLERANCE_MIB;
    assert!(
        last <= allowed,
        "resident memory grows: max VmRSS {last:.1} MiB in the last third, {second:.1} MiB \
         in the second (allowed {allowed:.1} MiB)\n{summary}"
    );
}

/// Writes `samples.csv`, `summary.txt` and `soak.png` into `dir`; returns the summary.
fn write_figures(
    dir: &Path,
    kind: &str,
    soak_s: f64,
    samples: &[Sample],
    rows: &[Row],
    restarts: usize,
    falls: usize,
) -> String {
    let mut csv =
        String::from("elapsed_s,rss_mib,frames,new_frames,frame_ms_median,frame_ms_p99,restarts\n");
    for s in samples {
        let _ = writeln!(
            csv,
            "{:.1},{:.1},{},{},{:.2},{:.2},{}",
            s.elapsed_s,
            s.rss_mib,
            s.frames,
            s.new_frames,
            s.frame_ms_median,
            s.frame_ms_p99,
            s.restarts
        );
    }
    std::fs::write(dir.join("samples.csv"), csv).expect("samples.csv");
    let mut wall: Vec<f64> = rows.iter().map(|r| r.wall_ms).collect();
    let rss: Vec<f64> = samples.iter().map(|s| s.rss_mib).collect();
    let third = samples.len() / 3;
    let max = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::max);
    // Least-squares slope of VmRSS against frames drawn after warm-up (the last two
    // thirds): the growth per frame, if any.
    let fit = &samples[third..];
    let n = fit.len() as f64;
    let (mx, my) = (
        fit.iter().map(|s| s.frames as f64).sum::<f64>() / n,
        fit.iter().map(|s| s.rss_mib).sum::<f64>() / n,
    );
    let sxy: f64 = fit
        .iter()
        .map(|s| (s.frames as f64 - mx) * (s.rss_mib - my))
        .sum();
    let sxx: f64 = fit.iter().map(|s| (s.frames as f64 - mx).powi(2)).sum();
    let per_frame = sxy / sxx;
    let summary = format!(
        "soak ({kind}): {soak_s:.0} s, {} samples every {SAMPLE_EVERY_S} s, {} frames, \
         {restarts} restarts (every {RESTART_EVERY_S} s; {falls} seen in the frame log)\n\
         VmRSS MiB: first {:.1}, max of thirds {:.1} / {:.1} / {:.1}, last {:.1}; \
         {per_frame:.3} MiB per frame drawn after warm-up (least squares)\n\
         frame time ms: median {:.2}, p99 {:.2}, max {:.2}\n",
        samples.len(),
        rows.len(),
        rss.first().copied().unwrap_or(f64::NAN),
        max(&rss[..third]),
        max(&rss[third..2 * third]),
        max(&rss[2 * third..]),
        rss.last().copied().unwrap_or(f64::NAN),
        quantile(&mut wall.clone(), 0.5),
        quantile(&mut wall.clone(), 0.99),
        quantile(&mut wall, 1.0),
    );
    std::fs::write(dir.join("summary.txt"), &summary).expect("summary.txt");
    if let Err(e) = draw_soak_png(dir, samples) {
        println!("soak.png not written: {e}");
    }
    summary
}

/// Draws `soak.png` (VmRSS over time, frame time per interval, VmRSS against frames)
/// from the samples into `dir`.
fn draw_soak_png(dir: &Path, samples: &[Sample]) -> Result<(), String> {
    let minutes = |f: fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        samples.iter().map(|s| (s.elapsed_s / 60.0, f(s))).collect()
    };
    let plots = [
        LinePlot {
            title: "resident memory (VmRSS)".into(),
            x_label: "minutes".into(),
            y_label: "MiB".into(),
            log_y: false,
            series: vec![Series {
                label: String::new(),
                points: minutes(|s| s.rss_mib),
                colour: palette(0),
                dashed: false,
            }],
        },
        LinePlot {
            title: format!("frame time per {SAMPLE_EVERY_S} s interval"),
            x_label: "minutes".into(),
            y_label: "ms".into(),
            log_y: false,
            series: vec![
                Series {
                    label: "median".into(),
                    points: minutes(|s| s.frame_ms_median),
                    colour: palette(0),
                    dashed: false,
                },
                Series {
                    label: "p99".into(),
                    points: minutes(|s| s.frame_ms_p99),
                    colour: palette(1),
                    dashed: false,
                },
            ],
        },
        LinePlot {
            title: "VmRSS against frames drawn".into(),
            x_label: "frames drawn".into(),
            y_label: "MiB".into(),
            log_y: false,
            series: vec![Series {
                label: String::new(),
                points: samples
                    .iter()
                    .map(|s| (s.frames as f64, s.rss_mib))
                    .collect(),
                colour: palette(2),
                dashed: false,
            }],
        },
    ];
    let title = format!(
        "vplanet show soak: 20,000 particles, grid 32, restart every {RESTART_EVERY_S} s, \
         lavapipe under xvfb"
    );
    line_plot_grid(&plots, 1, 3, &title, &dir.join("soak.png")).map_err(|e| e.to_string())
}
