//! The published simulation state and the triple buffer that hands it from the
//! simulation thread to the render thread without either ever waiting for the other.
//!
//! Three slots: the writer owns one, the reader owns one, the third is the "middle"
//! slot, whose index lives in an atomic with a `FRESH` bit. Publishing swaps the
//! writer's slot with the middle one (marking it fresh); fetching swaps the middle slot
//! with the reader's one when it is fresh. Each slot is behind a `Mutex`, but by this
//! protocol a slot is only ever locked by its current owner, so every lock is
//! uncontended (`try_lock` is used, and a failure would be reported, not waited on).

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

use crate::protocol::StepStats;
use crate::render::explorer::CloudSlice;

/// Bit of [`Shared::middle`] set when the middle slot holds a state the reader has not
/// taken yet.
const FRESH: u8 = 0b100;
/// Bits of [`Shared::middle`] holding the slot index.
const INDEX: u8 = 0b011;

/// One finished simulation state as the render side sees it. Arrays are in particle
/// id order (the simulation sorts particles by cell; publishing undoes that), so two
/// states can be interpolated particle by particle.
#[derive(Clone, Debug, Default)]
pub struct SimState {
    /// Which run this belongs to: incremented on every restart.
    pub generation: u64,
    /// Simulation time (code units).
    pub time: f64,
    /// Completed steps.
    pub step: u64,
    /// Box side lengths (world units).
    pub box_size: [f32; 3],
    /// Positions along x, by particle id.
    pub x: Vec<f32>,
    /// Positions along y.
    pub y: Vec<f32>,
    /// Positions along z.
    pub z: Vec<f32>,
    /// Density of each particle's grid cell (colour quantity and adaptive sprites).
    pub density: Vec<f32>,
    /// Speed |v| of each particle (half-step velocity; colour quantity).
    pub speed: Vec<f32>,
    /// The drift of the step that produced this state (the simulation; empty for
    /// snapshot playback): by id, the half-step velocities.
    pub drift: Drift,
    /// GADGET particle type of each particle (snapshot playback; empty for a
    /// simulation): the renderer colours each type in its own colour.
    pub particle_type: Vec<u8>,
    /// Several clouds in one state (the explorer's runs): which particles are whose,
    /// each run in its own simulation coordinates and in its own id order. Empty: one
    /// cloud.
    pub clouds: Vec<CloudSlice>,
    /// Timings.
    pub stats: StepStats,
}

/// The straight-line drift of the step that produced a state: for `s` in
/// `[0, time_step]` the positions at `time - s` are `x - s v` (wrapped into the box
/// when periodic), exactly as `Simulation::predict` gives them, so the render side can
/// show any time inside the step without the simulation landing on it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drift {
    /// Velocities along x, by particle id (empty: no drift known).
    pub vx: Vec<f32>,
    /// See `vx`.
    pub vy: Vec<f32>,
    /// See `vx`.
    pub vz: Vec<f32>,
    /// Length of the step (0: the state is not the end of a step, e.g. a new run).
    pub time_step: f64,
    /// Isolated boundaries: the predicted positions are not wrapped.
    pub isolated: bool,
}

impl SimState {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// A slot lock that failed: by the exchange protocol this cannot happen; it is reported
/// instead of waited on.
#[derive(Debug, thiserror::Error)]
#[error("state exchange slot {0} was busy (protocol violation)")]
pub struct SlotBusy(pub usize);

struct Shared {
    slots: [Mutex<SimState>; 3],
    middle: AtomicU8,
}

/// The simulation side of the exchange.
pub struct StatePublisher {
    shared: Arc<Shared>,
    write: usize,
}

/// The render side of the exchange.
pub struct StateReader {
    shared: Arc<Shared>,
    read: usize,
    has_state: bool,
}

/// A new exchange: slot 0 to the writer, 1 in the middle, 2 to the reader.
pub fn state_exchange() -> (StatePublisher, StateReader) {
    let shared = Arc::new(Shared {
        slots: Default::default(),
        middle: AtomicU8::new(1),
    });
    (
        StatePublisher {
            shared: shared.clone(),
            write: 0,
        },
        StateReader {
            shared,
            read: 2,
            has_state: false,
        },
    )
}

fn lock(slot: &Mutex<SimState>, index: usize) -> Result<MutexGuard<'_, SimState>, SlotBusy> {
    match slot.try_lock() {
        Ok(g) => Ok(g),
        // A panic while a slot was held leaves valid (if partial) data: keep going.
        Err(TryLockError::Poisoned(p)) => Ok(p.into_inner()),
        Err(TryLockError::WouldBlock) => Err(SlotBusy(index)),
    }
}

impl StatePublisher {
    /// Fills the writer's slot with `fill` (which may reuse its allocations) and makes
    /// it the latest state. Never waits for the reader.
    pub fn publish_with(&mut self, fill: impl FnOnce(&mut SimState)) -> Result<(), SlotBusy> {
        {
            let mut slot = lock(&self.shared.slots[self.write], self.write)?;
            fill(&mut slot);
        }
        let old = self
            .shared
            .middle
            .swap(self.write as u8 | FRESH, Ordering::AcqRel);
        self.write = (old & INDEX) as usize;
        Ok(())
    }
}

impl StateReader {
    /// Takes the latest published state if there is a new one; returns whether it did.
    /// Never waits for the writer.
    pub fn fetch(&mut self) -> bool {
        if self.shared.middle.load(Ordering::Acquire) & FRESH == 0 {
            return false;
        }
        let old = self.shared.middle.swap(self.read as u8, Ordering::AcqRel);
        self.read = (old & INDEX) as usize;
        self.has_state = true;
        true
    }

    /// The state taken by the last successful [`Self::fetch`] (`None` before any).
    pub fn current(&self) -> Result<Option<MutexGuard<'_, SimState>>, SlotBusy> {
        if !self.has_state {
            return Ok(None);
        }
        lock(&self.shared.slots[self.read], self.read).map(Some)
    }
}
