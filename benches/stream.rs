//! `cargo bench --bench stream`: this machine's memory bandwidth, STREAM style (McCalpin):
//! copy `a = b`, scale `a = s b`, add `a = b + c`, triad `a = b + s c` over f32 arrays far
//! larger than the caches, on 1 thread and on all (rayon, contiguous chunks), best of
//! `STREAM_REPEATS` (default 15) passes. Bytes counted as STREAM does: every array read
//! or written once per pass (no write-allocate traffic counted). `docs/performance.md`
//! compares each step phase's bytes moved with these figures.
//!
//! Environment: `STREAM_MIB` (MiB per array, default 128), `STREAM_REPEATS`.

use std::time::Instant;

use rayon::prelude::*;

fn env<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Elements per rayon task: 1 MiB of f32, big enough that scheduling is noise.
const CHUNK: usize = 1 << 18;

fn best_gbs(bytes: usize, repeats: usize, mut pass: impl FnMut()) -> f64 {
    pass(); // first touch / warm-up
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        pass();
        best = best.min(t.elapsed().as_secs_f64());
    }
    bytes as f64 / best / 1e9
}

fn kernels(threads: usize, n: usize, repeats: usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("stream-{i}"))
        .build()
        .expect("thread pool");
    pool.install(|| {
        let mut a = vec![1.0f32; n];
        let b = vec![2.0f32; n];
        let c = vec![0.5f32; n];
        let s = std::hint::black_box(3.0f32);
        let f4 = 4 * n;
        let copy = best_gbs(2 * f4, repeats, || {
            a.par_chunks_mut(CHUNK)
                .zip(b.par_chunks(CHUNK))
                .for_each(|(a, b)| a.copy_from_slice(b));
        });
        let scale = best_gbs(2 * f4, repeats, || {
            a.par_chunks_mut(CHUNK)
                .zip(b.par_chunks(CHUNK))
                .for_each(|(a, b)| a.iter_mut().zip(b).for_each(|(a, b)| *a = s * b));
        });
        let add = best_gbs(3 * f4, repeats, || {
            a.par_chunks_mut(CHUNK)
                .zip(b.par_chunks(CHUNK).zip(c.par_chunks(CHUNK)))
                .for_each(|(a, (b, c))| {
                    a.iter_mut()
                        .zip(b.iter().zip(c))
                        .for_each(|(a, (b, c))| *a = b + c)
                });
        });
        let triad = best_gbs(3 * f4, repeats, || {
            a.par_chunks_mut(CHUNK)
                .zip(b.par_chunks(CHUNK).zip(c.par_chunks(CHUNK)))
                .for_each(|(a, (b, c))| {
                    a.iter_mut()
                        .zip(b.iter().zip(c))
                        .for_each(|(a, (b, c))| *a = b + s * c)
                });
        });
        std::hint::black_box(&a);
        println!(
            "{threads} thread(s): copy {copy:6.1} GB/s  scale {scale:6.1}  add {add:6.1}  triad {triad:6.1}"
        );
    });
}

fn main() {
    let mib: usize = env("STREAM_MIB", 128);
    let repeats: usize = env("STREAM_REPEATS", 15);
    let n = mib * (1 << 20) / 4;
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "STREAM-style bandwidth, 3 arrays of {mib} MiB f32, best of {repeats}; {cores} cores; load average {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    kernels(1, n, repeats);
    if cores > 1 {
        kernels(cores, n, repeats);
    }
}
