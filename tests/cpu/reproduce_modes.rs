//! Reduced version of the delta-sweep study (docs/reproduction.md), fast enough
//! for CI: the paper's rotating sphere with relative delta = 0.5 at half the paper's
//! resolution in every direction (64^3, 125 000 particles: the same ~3.7 particles per
//! cell inside the sphere as 1M particles on 128^3), to t = 6.
//!
//! It checks the measured properties the report relies on:
//! 1. the structure that grows out of the particle noise by t = 6 is four-armed (m = 4,
//!    along the box axes), far above the noise, and not two-armed: the power excess Z_4
//!    is huge and Z_2 is small beside it;
//! 2. the numerical viscosity of the flux erases the initial dispersion quickly: the
//!    residual vertical dispersion sigma_z falls by a third within t = 0.5;
//! 3. the m = 2 amplitude A2 of the whole cloud stays within a few noise floors
//!    sqrt(pi / 4N) until t = 5 (no bar grows out of the noise);
//! 4. the figures and CSVs are written.

use std::path::PathBuf;

use vplanet::analysis::figures::{FigureOptions, write_all};
use vplanet::analysis::spectrum::mode_noise_floor;
use vplanet::analysis::study::{self, MIN_BIN_COUNT, RunCode, RunSpec};
use vplanet::analysis::summary::summarise;
use vplanet::sim::config::{DispersionMode, KernelKind, Reconstruction, Surface};

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vplanet-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn reduced_sweep_grows_four_arms_not_two_and_forgets_delta() {
    let spec = RunSpec {
        delta: 0.5,
        reading: DispersionMode::Relative,
        particles: 125_000,
        kernel: KernelKind::Ngp,
        grid: 64,
        box_size: 3.2,
        isolated: false,
        levels: 0,
        surface: Surface::Vacuum,
        reconstruction: Reconstruction::Constant,
        until: 6.0,
        snapshot_every: 1.0,
        diag_every: 10,
        seed: vplanet::analysis::study::DEFAULT_SEED,
        code: RunCode::Vplanet,
    };
    let out = out_dir("reproduce-modes");
    let cost = study::run(&spec, &out, |_, _| {}).expect("run");
    assert!(!cost.reused);
    let rec = study::load(&spec, &out).expect("load");
    assert_eq!(rec.maps.len(), 7, "snapshots at t = 0, 1, ..., 6");
    assert_eq!(rec.spectra.len(), 7);
    let s = summarise(&rec, 6.0);
    eprintln!("{}", s.csv_row());

    // 1. Four arms at t = 6. Z_m is 0 +- 1 for noise (unit variance by construction); the
    //    full-size runs measure Z_4 ~ 1e3 - 1e4 at t = 6 and this reduced run Z_4 ~ 1e3, so
    //    Z_4 > 100 leaves a factor ~10 of margin against run-to-run changes while a
    //    noise-only cloud (|Z| < 5) or a two-armed one fails.
    assert_eq!(s.dominant_m, 4, "dominant m at t = 6: {s:?}");
    assert!(s.z[3] > 100.0, "Z_4 = {} (noise: 0 +- 1)", s.z[3]);
    assert!(
        s.z[1] < 0.1 * s.z[3],
        "Z_2 = {} not small beside Z_4 = {}",
        s.z[1],
        s.z[3]
    );
    // The four arms are coherent across radii (noise: C = 0 +- 0.2 for 15 bins).
    assert!(s.coherence[3] > 0.5, "C_4 = {}", s.coherence[3]);
    let late = rec.spectrum_at(6.0).unwrap().summary(MIN_BIN_COUNT);
    assert!(late.significant_bins[3] >= 5, "{late:?}");

    // 2. The viscosity takes out the dispersion: sigma_z(0.5) / sigma_z(0) measured 0.66
    //    here (0.52 - 0.6 at 1M / 128^3); without the viscous term the collisionless
    //    particles would keep sigma_z (the homologous collapse flow is fitted out), so
    //    0.85 is a clear line between the two.
    let ratio = s.sigma_z05 / s.sigma_z0;
    assert!(
        (s.sigma_z0 - 0.5 * 0.635).abs() < 0.02,
        "relative delta 0.5: sigma_z(0) = delta <R> ~ 0.32, got {}",
        s.sigma_z0
    );
    assert!(ratio < 0.85, "sigma_z(0.5)/sigma_z(0) = {ratio}");

    // 3. A2 of the whole cloud (within r90) stays near its noise floor until t = 5:
    //    A2 <= 5 floors means no bar (a bar of the paper's kind has A2 ~ 0.1 - 0.5,
    //    ~100 floors here).
    let floor = mode_noise_floor(0.9 * spec.particles as f64);
    for (t, a2) in rec.column("time").into_iter().zip(rec.column("a2")) {
        if t <= 5.0 {
            assert!(a2 < 5.0 * floor, "A2({t}) = {a2} > 5 x floor {floor}");
        }
    }

    // 4. Figures and CSVs.
    let written = write_all(
        &[rec],
        &out,
        &FigureOptions {
            readings: vec!["relative".into()],
            figure_time: 6.0,
        },
    )
    .expect("figures");
    for p in &written {
        let len = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 100, "{} is empty", p.display());
    }
    assert!(
        written
            .iter()
            .any(|p| p.ends_with("figures/a2_relative.png"))
    );
    assert!(
        written
            .iter()
            .any(|p| p.ends_with("figures/density_relative_t6.0.png"))
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The control: the same resolution (h = 0.05, ~3.7 particles per cell) in a box 1.5
/// times the paper's (L = 4.8, 96^3), where the nearest periodic images are 4.8 away
/// instead of 3.2. The four box-aligned arms do not form; a two-armed bar (m = 2) grows
/// out of the noise instead. Relative delta = 0.1 (the largest bar of the sweep).
#[test]
fn in_a_larger_box_a_two_armed_bar_grows_instead() {
    let spec = RunSpec {
        delta: 0.1,
        reading: DispersionMode::Relative,
        particles: 125_000,
        kernel: KernelKind::Ngp,
        grid: 96,
        box_size: 4.8,
        isolated: false,
        levels: 0,
        surface: Surface::Vacuum,
        reconstruction: Reconstruction::Constant,
        until: 6.0,
        snapshot_every: 1.0,
        diag_every: 10,
        seed: vplanet::analysis::study::DEFAULT_SEED,
        code: RunCode::Vplanet,
    };
    let out = out_dir("reproduce-bigbox");
    study::run(&spec, &out, |_, _| {}).expect("run");
    let rec = study::load(&spec, &out).expect("load");
    let s = summarise(&rec, 6.0);
    eprintln!("{}", s.csv_row());
    // Measured: Z_2 = 228, Z_4 = 4.5, A2 = 0.045 = 17 floors at t = 6 (L = 6.4 at the same
    // resolution: Z_2 = 815, A2 = 0.087). Noise: Z = 0 +- 1, A2 ~ 1 floor.
    assert_eq!(s.dominant_m, 2, "{s:?}");
    assert!(s.z[1] > 50.0, "Z_2 = {}", s.z[1]);
    assert!(
        s.z[3] < 0.2 * s.z[1],
        "Z_4 = {} vs Z_2 = {}",
        s.z[3],
        s.z[1]
    );
    assert!(s.coherence[1] > 0.5, "C_2 = {}", s.coherence[1]);
    let floor = mode_noise_floor(0.9 * spec.particles as f64);
    assert!(
        s.a2_fig > 8.0 * floor,
        "A2(6) = {} vs floor {floor}",
        s.a2_fig
    );
    // The bar grows out of the noise late (t ~ 4.5 here, about four free-fall times).
    assert!(
        (3.5..6.0).contains(&s.t_a2_5floor),
        "A2 crossed 5 floors at t = {}",
        s.t_a2_5floor
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn reproduce_rejects_bad_flags_before_any_work() {
    let exe = env!("CARGO_BIN_EXE_vplanet");
    for (args, needle) in [
        (vec!["--particles", "10"], "--particles 10"),
        (vec!["--until", "-1"], "--until -1"),
        (vec!["--kernel", "sph"], "--kernel sph"),
        (vec!["--surface", "soft"], "--surface soft"),
        (vec!["--reconstruction", "cubic"], "--reconstruction cubic"),
        (vec!["--deltas", "2.5"], "--deltas 2.5"),
        (vec!["--deltas", "0.1,x"], "--deltas 0.1,x"),
        (vec!["--readings", "both"], "--readings both"),
        (vec!["--grid", "4"], "--grid 4"),
        (vec!["--box-size", "1"], "--box-size 1"),
        (vec!["--seed", "0"], "--seed 0"),
        (
            vec!["--until", "2", "--figure-time", "3"],
            "--figure-time 3",
        ),
    ] {
        let out = out_dir("reproduce-flags");
        let o = std::process::Command::new(exe)
            .arg("reproduce")
            .arg("--out")
            .arg(&out)
            .args(&args)
            .output()
            .expect("run vplanet");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} accepted");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            err.contains("allowed") || err.contains("not"),
            "{args:?}: {err}"
        );
        assert!(
            !out.exists(),
            "{args:?}: created {} before failing",
            out.display()
        );
    }
}

/// A seed other than the presets' is in the run's name (so one output directory holds
/// several realisations) and in its preset; the presets' own seed adds nothing to the
/// name, so earlier runs keep theirs; names read back to the same seed.
#[test]
fn a_seed_names_its_run_and_sets_its_preset() {
    let spec = RunSpec {
        delta: 0.5,
        reading: DispersionMode::Relative,
        particles: 125_000,
        kernel: KernelKind::Ngp,
        grid: 64,
        box_size: 3.2,
        isolated: true,
        levels: 4,
        surface: Surface::Vacuum,
        reconstruction: Reconstruction::Constant,
        until: 8.0,
        snapshot_every: 0.5,
        diag_every: 10,
        seed: 3,
        code: RunCode::Vplanet,
    };
    assert_eq!(spec.tag(), "relative-d0.5-n125000-ngp-g64-iso-lv4-s3");
    assert_eq!(spec.preset().unwrap().simulation.seed, 3);
    let back = study::parse_tag(&spec.tag()).expect("the tag reads back");
    assert_eq!((back.seed, back.levels, back.isolated), (3, 4, true));
    let default = RunSpec {
        seed: vplanet::analysis::study::DEFAULT_SEED,
        ..spec
    };
    assert_eq!(default.tag(), "relative-d0.5-n125000-ngp-g64-iso-lv4");
    assert_eq!(study::parse_tag(&default.tag()).unwrap().seed, 1);
    // Another code's run of the same configuration: its name ends in the code.
    let swift = RunSpec {
        code: RunCode::Swift,
        ..spec
    };
    assert_eq!(
        swift.tag(),
        "relative-d0.5-n125000-ngp-g64-iso-lv4-s3-swift"
    );
    let back = study::parse_tag(&swift.tag()).expect("the tag reads back");
    assert_eq!((back.code, back.seed, back.levels), (RunCode::Swift, 3, 4));
}
