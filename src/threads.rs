//! Worker pools whose threads are joined when the pool is dropped.
//!
//! Dropping a [`rayon::ThreadPool`] only *asks* its workers to stop: they wind down on their
//! own, after `drop` has returned. When that happens at the end of a command, `main` can
//! return and the C runtime start its exit handlers (`_dl_fini`, unloading Mesa) while a
//! worker is still inside glibc's thread teardown (`__nptl_deallocate_tsd`): a race that
//! shows as `double free or corruption` or a segmentation fault after all work is done.
//! A [`JoinedPool`] spawns the workers itself (`spawn_handler`), keeps their
//! join handles, and on drop terminates the pool and joins every worker, so no thread of
//! ours is alive, or half-dead, when the process exits.

use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;

/// Why a pool could not be started.
#[derive(Debug, thiserror::Error)]
#[error("starting the worker pool {name:?} ({threads} threads)")]
pub struct PoolError {
    /// The pool's thread-name prefix.
    pub name: String,
    /// Threads asked for (0: one per core).
    pub threads: usize,
    /// What rayon reported.
    #[source]
    pub source: rayon::ThreadPoolBuildError,
}

/// A rayon pool with named workers that are joined on drop.
pub struct JoinedPool {
    /// `Some` until dropped: taking it out first terminates the pool.
    pool: Option<rayon::ThreadPool>,
    handles: Arc<Mutex<Vec<JoinHandle<()>>>>,
}

impl JoinedPool {
    /// A pool of `threads` workers (0: one per core) named `{name}-{i}`; `on_start` runs on
    /// each worker when it starts (e.g. to lower its priority).
    pub fn new(
        name: &str,
        threads: usize,
        on_start: impl Fn(usize) + Send + Sync + 'static,
    ) -> Result<Self, PoolError> {
        let handles = Arc::new(Mutex::new(Vec::new()));
        let spawned = handles.clone();
        let prefix = name.to_owned();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .start_handler(on_start)
            .spawn_handler(move |worker| {
                let mut builder =
                    std::thread::Builder::new().name(format!("{prefix}-{}", worker.index()));
                if let Some(size) = worker.stack_size() {
                    builder = builder.stack_size(size);
                }
                let handle = builder.spawn(move || worker.run())?;
                spawned
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .push(handle);
                Ok(())
            })
            .build()
            .map_err(|source| PoolError {
                name: name.to_owned(),
                threads,
                source,
            })?;
        Ok(Self {
            pool: Some(pool),
            handles,
        })
    }

    /// The pool, to `install` work into.
    pub fn pool(&self) -> &rayon::ThreadPool {
        self.pool
            .as_ref()
            .expect("the pool exists until JoinedPool is dropped")
    }

    /// Runs `op` inside the pool (see [`rayon::ThreadPool::install`]).
    pub fn install<R: Send>(&self, op: impl FnOnce() -> R + Send) -> R {
        self.pool().install(op)
    }

    /// Number of worker threads.
    pub fn current_num_threads(&self) -> usize {
        self.pool().current_num_threads()
    }

    /// Terminates the pool and waits until every worker thread has exited.
    pub fn shut_down(mut self) {
        self.join_all();
    }

    fn join_all(&mut self) {
        // Dropping the ThreadPool tells the workers to finish; then wait for each one.
        drop(self.pool.take());
        let handles =
            std::mem::take(&mut *self.handles.lock().unwrap_or_else(PoisonError::into_inner));
        let me = std::thread::current().id();
        for h in handles {
            // A worker never drops its own pool, but never join oneself regardless.
            if h.thread().id() != me {
                let _ = h.join();
            }
        }
    }
}

impl Drop for JoinedPool {
    fn drop(&mut self) {
        self.join_all();
    }
}

impl std::fmt::Debug for JoinedPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JoinedPool")
            .field(
                "threads",
                &self.pool.as_ref().map(|p| p.current_num_threads()),
            )
            .finish()
    }
}
