//! `vplanet bench --json` prints one JSON object with the configuration, the machine and
//! the median of every phase. No timing threshold: timings depend on the
//! machine; what is asserted is the shape of the report and the order relations any
//! honest timing satisfies.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_vplanet");

#[test]
fn bench_json_parses_and_has_every_phase() {
    let out = Command::new(BIN)
        .args([
            "bench",
            "--json",
            "--steps",
            "5",
            "--repeat",
            "3",
            "--threads",
            "2",
            "--set",
            "simulation.particles=4000",
            "--set",
            "simulation.grid=16",
            "--set",
            "simulation.model=kinetic",
            "--set",
            "simulation.kernel=cic",
            "--set",
            "simulation.boundary=periodic",
        ])
        .output()
        .expect("run vplanet bench");
    assert!(
        out.status.success(),
        "bench failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is one JSON object");
    assert_eq!(v["model"], "kinetic");
    assert_eq!(v["kernel"], "cic");
    assert_eq!(v["boundary"], "periodic");
    assert_eq!(v["particles"], 4000);
    assert_eq!(v["grid"], serde_json::json!([16, 16, 16]));
    assert_eq!(v["threads"], 2);
    assert_eq!(v["steps"], 5);
    assert_eq!(v["repeat"], 3);
    assert!(v["machine"]["cores"].as_u64().unwrap() >= 1);
    assert_eq!(v["runs"].as_array().unwrap().len(), 3);
    let phases = [
        "interp+kick+drift",
        "sort",
        "deposit",
        "FFT",
        "Green",
        "inverse FFT",
        "gradient+pressure",
        "total",
    ];
    for report in std::iter::once(&v).chain(v["runs"].as_array().unwrap()) {
        let p = &report["phases_ms"];
        for name in phases {
            let ms = p[name]
                .as_f64()
                .unwrap_or_else(|| panic!("phase {name:?} missing in {p}"));
            assert!(ms.is_finite() && ms >= 0.0, "{name}: {ms}");
        }
        // Every step's total includes each of its phases, so the median total is at least
        // the median of each phase (the sort is the median over the sorting steps only,
        // so it is left out).
        let total = p["total"].as_f64().unwrap();
        for name in phases.iter().filter(|&&n| n != "sort" && n != "total") {
            assert!(p[*name].as_f64().unwrap() <= total, "{name} > total in {p}");
        }
        assert!(total > 0.0);
        assert!(report["cpu_ms_per_step"].as_f64().unwrap() >= 0.0);
    }
    // The top-level figure is the median of the runs' medians: between their extremes.
    let runs: Vec<f64> = v["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["phases_ms"]["total"].as_f64().unwrap())
        .collect();
    let top = v["phases_ms"]["total"].as_f64().unwrap();
    let (lo, hi) = runs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(lo <= top && top <= hi, "{top} outside {runs:?}");
}

#[test]
fn bench_rejects_a_zero_repeat_naming_the_flag_and_range() {
    let out = Command::new(BIN)
        .args(["bench", "--repeat", "0", "--set", "simulation.grid=16"])
        .output()
        .expect("run vplanet bench");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--repeat 0") && err.contains("1 ..= 1000"),
        "{err}"
    );
}

/// `vplanet bench-render --json`: one JSON object with every size's medians by look and
/// sprite path, the path `auto` picked, the end-to-end export and each video codec's
/// cost. No timing threshold; asserted are the shape and that every median is a
/// positive, finite time.
#[test]
fn bench_render_json_has_every_path() {
    let out = Command::new(BIN)
        .args([
            "bench-render",
            "--json",
            "--particles",
            "2000",
            "--sizes",
            "64,96",
            "--repeats",
            "1",
            "--export-frames",
            "1",
            "--export-size",
            "512",
            "--video-frames",
            "2",
        ])
        .output()
        .expect("run vplanet bench-render");
    assert!(
        out.status.success(),
        "bench-render failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is one JSON object");
    assert_eq!(v["particles"], 2000);
    let sizes = v["sizes"].as_array().expect("sizes");
    assert_eq!(sizes.len(), 2);
    for (s, side) in sizes.iter().zip([64, 96]) {
        assert_eq!(s["size_px"], side);
        assert!(s["readback_median_ms"].as_f64().unwrap() >= 0.0);
        for look in ["column", "emission"] {
            for path in ["compute_ms", "cpu_ms", "cpu_full_ms", "triangles_ms"] {
                let ms = s[look][path]
                    .as_f64()
                    .unwrap_or_else(|| panic!("{look}.{path} missing in {s}"));
                assert!(ms.is_finite() && ms > 0.0, "{look}.{path}: {ms}");
            }
        }
        let auto = s["auto_path"].as_str().unwrap();
        assert!(auto.contains("auto: a "), "{auto}");
    }
    assert_eq!(v["export"]["frames_written"], 1);
    assert!(v["export"]["sprites"].as_str().unwrap().contains("auto"));
    // Every codec timed through ffmpeg (the suite's oracle, installed by .ci/run).
    assert!(v["video_skipped"].is_null(), "{}", v["video_skipped"]);
    let video = v["video"].as_array().expect("video");
    let codecs: Vec<&str> = video.iter().map(|c| c["codec"].as_str().unwrap()).collect();
    assert_eq!(
        codecs,
        ["h264 (.mp4)", "hevc (.mp4)", "prores (.mov)", "ffv1 (.mkv)"]
    );
    for c in video {
        let ms = c["ms_per_frame"].as_f64().unwrap();
        let bytes = c["bytes_per_frame"].as_f64().unwrap();
        assert!(ms.is_finite() && ms > 0.0 && bytes > 0.0, "{c}");
    }
}
