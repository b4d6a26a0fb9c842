//! `vplanet reproduce`: the paper's delta sweep for both readings of delta, with
//! figures, plots and CSVs.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

use vplanet::analysis::figures::{self, FigureOptions};
use vplanet::analysis::study::{self, RunCode, RunSpec};
use vplanet::sim::config::{KernelKind, Reconstruction, Surface};

/// Arguments of `vplanet reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Output directory (runs are kept there and reused when the command is run again).
    #[arg(long, value_name = "DIR", default_value = "reproduce-out")]
    out: PathBuf,
    /// Particles per run (the paper presets: 1000000).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    particles: Option<String>,
    /// End time of every run (the paper presets: 6).
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    until: Option<String>,
    /// Mass assignment kernel: ngp (the paper), cic or tsc.
    #[arg(long, value_name = "KERNEL", default_value = "ngp")]
    kernel: String,
    /// Grid cells per side (the paper: 128).
    #[arg(
        long,
        value_name = "N",
        default_value = "128",
        allow_hyphen_values = true
    )]
    grid: String,
    /// Box side (the paper: 3.2); a larger box at the same cell size moves the periodic
    /// images away.
    #[arg(
        long,
        value_name = "L",
        default_value = "3.2",
        allow_hyphen_values = true
    )]
    box_size: String,
    /// Gravity boundary: periodic (the paper) or isolated (a cloud alone in vacuum).
    #[arg(long, value_name = "BOUNDARY", default_value = "periodic")]
    boundary: String,
    /// Coarse levels around the isolated grid (`simulation.levels`, 0 ..= 5; needs
    /// `--boundary isolated`).
    #[arg(long, value_name = "N", default_value = "0")]
    levels: String,
    /// Pressure at a face touching an empty cell: vacuum (zero; momentum conserved) or
    /// literal (the paper's eq. 14 with the empty side at rho = u = 0).
    #[arg(long, value_name = "RULE", default_value = "vacuum")]
    surface: String,
    /// Face states of the pressure flux: constant (the paper's first order) or linear
    /// (limited piecewise-linear, second order).
    #[arg(long, value_name = "KIND", default_value = "constant")]
    reconstruction: String,
    /// Comma-separated deltas, each 0 ..= 2 (default: the paper's 0.1,0.3,0.5,0.8;
    /// the others run `paper-delta-0.5` with `initial.dispersion` set).
    #[arg(long, value_name = "LIST", default_value = "0.1,0.3,0.5,0.8")]
    deltas: String,
    /// Comma-separated readings of delta: absolute, relative.
    #[arg(long, value_name = "LIST", default_value = "absolute,relative")]
    readings: String,
    /// Time between snapshots (maps, spectra, the PNG sequence).
    #[arg(
        long,
        value_name = "DT",
        default_value = "0.5",
        allow_hyphen_values = true
    )]
    snapshot_every: String,
    /// Time of the 2x2 figures (default: the end time).
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    figure_time: Option<String>,
    /// The seed of the initial particles (`simulation.seed`; the presets': 1). Other
    /// seeds are other realisations of the same cloud: their runs are tagged `-s<N>`,
    /// so one output directory can hold several (docs/reproduction.md, "Seeds").
    #[arg(
        long,
        value_name = "N",
        default_value = "1",
        allow_hyphen_values = true
    )]
    seed: String,
    /// Worker threads for the simulation (default: all cores).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    threads: Option<String>,
    /// Instead of running: compare the finished runs of these output directories
    /// (comma-separated) and write the comparison CSV and figures into --out.
    #[arg(long, value_name = "DIRS")]
    compare: Option<String>,
    /// Instead of running: analyse another code's snapshots (directories or files) of a
    /// run that started from initial conditions of `vplanet ics` (`--ics`), at every
    /// `--snapshot-every`, into `--out/runs/<tag>-<code>` (docs/cross-check.md).
    #[arg(long, value_name = "DIR", num_args = 1.., requires = "ics")]
    from_snapshots: Vec<PathBuf>,
    /// The initial conditions of `--from-snapshots` (their `ics.hdf5`).
    #[arg(long, value_name = "FILE", requires = "from_snapshots")]
    ics: Option<PathBuf>,
    /// The code that wrote `--from-snapshots`: swift or gadget4.
    #[arg(long, value_name = "CODE", default_value = "swift")]
    code: String,
}

fn parse_f64(flag: &str, v: &str, lo: f64, hi: f64, lo_open: bool) -> Result<f64> {
    let range = if lo_open {
        format!("a number > {lo} and <= {hi}")
    } else {
        format!("a number {lo} ..= {hi}")
    };
    match v.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x <= hi && (x > lo || (!lo_open && x == lo)) => Ok(x),
        _ => bail!("{flag} {v}: allowed {range}"),
    }
}

fn parse_int(flag: &str, v: &str, lo: i64, hi: i64) -> Result<usize> {
    match v.trim().parse::<i64>() {
        Ok(n) if (lo..=hi).contains(&n) => Ok(n as usize),
        _ => bail!("{flag} {v}: allowed an integer {lo} ..= {hi}"),
    }
}

/// The validated study plan.
struct Plan {
    specs: Vec<RunSpec>,
    readings: Vec<String>,
    figure_time: f64,
    threads: usize,
}

fn plan(a: &ReproduceArgs) -> Result<Plan> {
    let particles = match &a.particles {
        Some(v) => parse_int("--particles", v, 1000, 50_000_000)?,
        None => 1_000_000,
    };
    let until = match &a.until {
        Some(v) => parse_f64("--until", v, 0.0, 50.0, true)?,
        None => 6.0,
    };
    let Some(kernel) = study::parse_kernel(&a.kernel) else {
        bail!(
            "--kernel {}: allowed {}",
            a.kernel,
            study::allowed_names::<KernelKind>()
        );
    };
    let grid = parse_int("--grid", &a.grid, 8, 512)?;
    let box_size = parse_f64("--box-size", &a.box_size, 2.5, 12.8, false)?;
    let isolated = match a.boundary.trim().to_ascii_lowercase().as_str() {
        "periodic" => false,
        "isolated" => true,
        _ => bail!("--boundary {}: allowed periodic or isolated", a.boundary),
    };
    let levels = parse_int("--levels", &a.levels, 0, 5)? as u32;
    let Some(surface) = study::parse_surface(&a.surface) else {
        bail!(
            "--surface {}: allowed {}",
            a.surface,
            study::allowed_names::<Surface>()
        );
    };
    let Some(reconstruction) = study::parse_reconstruction(&a.reconstruction) else {
        bail!(
            "--reconstruction {}: allowed {}",
            a.reconstruction,
            study::allowed_names::<Reconstruction>()
        );
    };
    let snapshot_every = parse_f64("--snapshot-every", &a.snapshot_every, 0.0, until, true)
        .with_context(|| format!("the snapshot interval must not exceed --until {until}"))?;
    if until / snapshot_every > 200.0 {
        bail!(
            "--snapshot-every {}: allowed at most 200 snapshots up to --until {until} (>= {})",
            a.snapshot_every,
            until / 200.0
        );
    }
    let figure_time = match &a.figure_time {
        Some(v) => parse_f64("--figure-time", v, 0.0, until, false)?,
        None => until,
    };
    let mut deltas = Vec::new();
    for d in a.deltas.split(',') {
        match d.trim().parse::<f64>() {
            Ok(x) if study::DELTA_RANGE.contains(&x) => {
                if !deltas.contains(&x) {
                    deltas.push(x)
                }
            }
            _ => bail!(
                "--deltas {}: '{}' is not a delta in 0 ..= 2 (the paper's: 0.1, 0.3, 0.5, 0.8)",
                a.deltas,
                d.trim()
            ),
        }
    }
    deltas.sort_by(f64::total_cmp);
    let mut readings = Vec::new();
    for r in a.readings.split(',') {
        let r = r.trim().to_ascii_lowercase();
        if r != "absolute" && r != "relative" {
            bail!(
                "--readings {}: '{r}' is not absolute or relative",
                a.readings
            );
        }
        if !readings.contains(&r) {
            readings.push(r);
        }
    }
    let seed = parse_int("--seed", &a.seed, 1, 1_000_000)? as i64;
    let threads = match &a.threads {
        None => 0,
        Some(t) => parse_int("--threads", t, 1, 256)?,
    };
    let mut specs = Vec::new();
    for r in &readings {
        for &delta in &deltas {
            let spec = RunSpec {
                delta,
                reading: study::parse_reading(r).context("checked above")?,
                particles,
                kernel,
                grid,
                box_size,
                isolated,
                levels,
                surface,
                reconstruction,
                until,
                snapshot_every,
                diag_every: 10,
                seed,
                code: RunCode::Vplanet,
            };
            // Builds (and so validates) every preset before any work.
            spec.preset()
                .with_context(|| format!("preset {} for run {}", spec.preset_name(), spec.tag()))?;
            specs.push(spec);
        }
    }
    Ok(Plan {
        specs,
        readings,
        figure_time,
        threads,
    })
}

/// Runs `vplanet reproduce`.
pub fn run(a: &ReproduceArgs) -> Result<()> {
    if let Some(dirs) = &a.compare {
        return compare(a, dirs);
    }
    if let Some(ics) = &a.ics {
        return from_snapshots(a, ics);
    }
    let plan = plan(a)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("--out {}: cannot create the directory", a.out.display()))?;
    write_provenance(&a.out, &plan)?;
    let pool = vplanet::threads::JoinedPool::new("sim-worker", plan.threads, |_| {})?;
    let start = Instant::now();
    for (k, spec) in plan.specs.iter().enumerate() {
        eprintln!(
            "[{}/{}] {} (preset {}, until t = {})",
            k + 1,
            plan.specs.len(),
            spec.tag(),
            spec.preset_name(),
            spec.until
        );
        let cost = pool.install(|| {
            study::run(spec, &a.out, |t, steps| {
                eprintln!(
                    "    t = {t:.2}  steps {steps}  ({:.0} s)",
                    start.elapsed().as_secs_f64()
                )
            })
        })?;
        if cost.reused {
            eprintln!(
                "    reused the finished run in {}",
                spec.dir(&a.out).display()
            );
        } else {
            eprintln!("    {} steps in {:.0} s", cost.steps, cost.wall_s);
        }
    }
    let mut records = Vec::new();
    for spec in &plan.specs {
        records.push(study::load(spec, &a.out)?);
    }
    let written = figures::write_all(
        &records,
        &a.out,
        &FigureOptions {
            readings: plan.readings.clone(),
            figure_time: plan.figure_time,
        },
    )?;
    for p in written {
        println!("{}", p.display());
    }
    Ok(())
}

/// Appends to `out/provenance.txt` what made the runs: the command line, the program's
/// version and git commit (when run from a checkout), and each run's tag.
fn write_provenance(out: &std::path::Path, plan: &Plan) -> Result<()> {
    use std::io::Write;
    let commit = std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=40"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_else(|| "unknown (not run from a git checkout)".into());
    let args: Vec<String> = std::env::args().collect();
    let mut text = format!(
        "command: {}\nversion: {}\ncommit: {commit}\n",
        args.join(" "),
        env!("CARGO_PKG_VERSION")
    );
    for spec in &plan.specs {
        text.push_str(&format!("run: {}\n", spec.tag()));
    }
    text.push('\n');
    let path = out.join("provenance.txt");
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .with_context(|| format!("writing {}", path.display()))
}

fn compare(a: &ReproduceArgs, dirs: &str) -> Result<()> {
    let mut records = Vec::new();
    for d in dirs.split(',').filter(|d| !d.trim().is_empty()) {
        let found = study::discover(std::path::Path::new(d.trim()))
            .with_context(|| format!("--compare {dirs}: reading the runs of {d}"))?;
        if found.is_empty() {
            bail!("--compare {dirs}: no finished run in {d}/runs");
        }
        records.extend(found);
    }
    if records.is_empty() {
        bail!("--compare {dirs}: allowed a comma-separated list of output directories");
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("--out {}: cannot create the directory", a.out.display()))?;
    for p in figures::write_comparison(&records, &a.out)? {
        println!("{}", p.display());
    }
    Ok(())
}

fn from_snapshots(a: &ReproduceArgs, ics: &std::path::Path) -> Result<()> {
    let code = match RunCode::parse(a.code.trim()) {
        Some(c) if c != RunCode::Vplanet => c,
        _ => bail!("--code {}: allowed swift or gadget4", a.code),
    };
    let snapshot_every = parse_f64("--snapshot-every", &a.snapshot_every, 0.0, 50.0, true)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("--out {}: cannot create the directory", a.out.display()))?;
    let start = Instant::now();
    let run = vplanet::analysis::analyse_snapshots(
        ics,
        &a.from_snapshots,
        code,
        &a.out,
        snapshot_every,
        |t| eprintln!("    t = {t:.2}  ({:.0} s)", start.elapsed().as_secs_f64()),
    )
    .with_context(|| format!("--from-snapshots with --ics {}", ics.display()))?;
    eprintln!(
        "{}: {} snapshots up to t = {:.3}, {} particles at the start and {} in the last; {:.0} s",
        run.spec.dir(&a.out).display(),
        run.used.len(),
        run.spec.until,
        run.particles.0,
        run.particles.1,
        run.cost.wall_s
    );
    // The study's own tables and figures of this one run (modes.csv and summary.csv feed
    // docs/data/two_arms_criterion.py as for our runs).
    let record = study::load(&run.spec, &a.out)?;
    let written = figures::write_all(
        &[record],
        &a.out,
        &FigureOptions {
            readings: vec![run.spec.reading_name().to_string()],
            figure_time: run.spec.until.min(6.0),
        },
    )?;
    for p in written
        .iter()
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
    {
        println!("{}", p.display());
    }
    Ok(())
}
