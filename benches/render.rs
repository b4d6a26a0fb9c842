//! `cargo bench --bench render`: the rendering / export benchmark.
//!
//! Environment: `BENCH_PARTICLES` (default 1000000), `BENCH_SIZES` (default
//! `1024,2048,4096`), `BENCH_REPEATS` (5), `BENCH_EXPORT_FRAMES` (12),
//! `BENCH_EXPORT_SIZE` (2048).

use vplanet::export::bench::{BenchOptions, run};

fn env<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn main() {
    let mut o = BenchOptions::default();
    if let Some(n) = env("BENCH_PARTICLES") {
        o.particles = n;
    }
    if let Ok(s) = std::env::var("BENCH_SIZES") {
        o.sizes_px = s.split(',').filter_map(|v| v.trim().parse().ok()).collect();
    }
    if let Some(n) = env("BENCH_REPEATS") {
        o.repeats = n;
    }
    if let Some(n) = env("BENCH_EXPORT_FRAMES") {
        o.export_frames = n;
    }
    if let Some(n) = env("BENCH_EXPORT_SIZE") {
        o.export_size_px = n;
    }
    match run(&o) {
        Ok(report) => print!("{report}"),
        Err(e) => {
            eprintln!("benchmark failed: {e}");
            std::process::exit(1);
        }
    }
}
