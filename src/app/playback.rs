//! The render side of the state exchange: the last few states seen ([`MAX_KEYFRAMES`],
//! subsampled to the rendered-particle budget), the display clock, and interpolation
//! between the two that bracket the displayed time.
//!
//! The display clock runs at the requested speed (simulation time per real second)
//! when the simulation keeps up. It never passes the newest state (nothing is
//! extrapolated); when the simulation is slower than requested, the clock runs at the
//! simulation's measured rate instead, one state behind, so motion stays continuous
//! rather than run-stop-run.

use std::time::Instant;

use super::exchange::SimState;
use crate::render::explorer::CloudSlice;
use crate::sim::grid::minimum_image;
use crate::sim::initial::wrap_position;

/// A deterministic subsample of one published state (the render side's own copy): a
/// [`SimState`] holding the subsample's particles, in id order.
pub type Keyframe = SimState;

/// Indices of a deterministic subsample of `budget` of `n` particles, evenly strided
/// over the id order (ids are in generation order, so this is a fair sample of a random
/// cloud and a regular thinning of a lattice). `budget == 0` or `budget >= n` keeps all.
pub fn subsample_index(k: usize, n: usize, budget: usize) -> usize {
    if budget == 0 || budget >= n {
        k
    } else {
        // k * n / budget < n for k < budget; u128 avoids overflow for huge n.
        ((k as u128 * n as u128) / budget as u128) as usize
    }
}

/// The subsample indices whose particles lie in `range` of the `n`: contiguous,
/// since [`subsample_index`] is increasing in k (the first k with
/// `k n / budget >= start` is `ceil(start budget / n)`).
pub fn subsample_range(
    range: std::ops::Range<usize>,
    n: usize,
    budget: usize,
) -> std::ops::Range<usize> {
    if budget == 0 || budget >= n {
        return range;
    }
    let first = |i: usize| (i as u128 * budget as u128).div_ceil(n as u128) as usize;
    first(range.start)..first(range.end.min(n))
}

/// Number of particles the subsample of `n` with `budget` holds.
pub fn subsample_len(n: usize, budget: usize) -> usize {
    if budget == 0 { n } else { n.min(budget) }
}

impl Keyframe {
    /// Copies `state` into `self`, keeping the `budget` subsample.
    pub fn copy_from(&mut self, state: &SimState, budget: usize) {
        let n = state.len();
        let m = subsample_len(n, budget);
        self.generation = state.generation;
        self.time = state.time;
        self.step = state.step;
        self.box_size = state.box_size;
        self.stats.clone_from(&state.stats);
        fn pick<T: Copy>(src: &[T], dst: &mut Vec<T>, n: usize, m: usize, budget: usize) {
            dst.clear();
            if src.len() != n {
                return;
            }
            if m == n {
                dst.extend_from_slice(src);
            } else {
                dst.extend((0..m).map(|k| src[subsample_index(k, n, budget)]));
            }
        }
        pick(&state.x, &mut self.x, n, m, budget);
        pick(&state.y, &mut self.y, n, m, budget);
        pick(&state.z, &mut self.z, n, m, budget);
        pick(&state.density, &mut self.density, n, m, budget);
        pick(&state.speed, &mut self.speed, n, m, budget);
        pick(&state.particle_type, &mut self.particle_type, n, m, budget);
        pick(&state.drift.vx, &mut self.drift.vx, n, m, budget);
        pick(&state.drift.vy, &mut self.drift.vy, n, m, budget);
        pick(&state.drift.vz, &mut self.drift.vz, n, m, budget);
        self.drift.time_step = state.drift.time_step;
        self.drift.isolated = state.drift.isolated;
        self.clouds.clear();
        self.clouds.extend(state.clouds.iter().map(|c| CloudSlice {
            label: c.label.clone(),
            range: subsample_range(c.range.clone(), n, budget),
        }));
    }

    /// Whether `t` lies inside the step that produced this keyframe, with the drift
    /// velocities known: its positions at `t` are then predicted exactly
    /// ([`Keyframe::predict_into`]).
    pub fn spans(&self, t: f64) -> bool {
        let d = &self.drift;
        let n = self.x.len();
        d.time_step > 0.0
            && d.vx.len() == n
            && d.vy.len() == n
            && d.vz.len() == n
            && t <= self.time
            && t >= self.time - d.time_step
    }

    /// The positions at `t` (inside the step, [`Keyframe::spans`]) along the step's
    /// drift, `x - (time - t) v`, wrapped into the box when periodic: the same
    /// arithmetic as `Simulation::predicted_particles`, so the live show displays the
    /// very positions a snapshot or export frame at `t` holds.
    pub fn predict_into(&self, t: f64, out: &mut DisplayFrame) {
        let back = (self.time - t) as f32;
        let d = &self.drift;
        for (k, (dst, (x, v))) in [&mut out.x, &mut out.y, &mut out.z]
            .into_iter()
            .zip([(&self.x, &d.vx), (&self.y, &d.vy), (&self.z, &d.vz)])
            .enumerate()
        {
            let side = self.box_size[k];
            dst.clear();
            dst.extend(x.iter().zip(v).map(|(&x, &v)| {
                let p = x - back * v;
                if d.isolated {
                    p
                } else {
                    wrap_position(p, side)
                }
            }));
        }
    }
}

/// Interpolated positions of one displayed frame.
#[derive(Clone, Debug, Default)]
pub struct DisplayFrame {
    /// Positions along x.
    pub x: Vec<f32>,
    /// See `x`.
    pub y: Vec<f32>,
    /// See `x`.
    pub z: Vec<f32>,
}

/// Linear interpolation of one periodic coordinate: from `a` towards the nearest image
/// of `b`, by fraction `s`, wrapped back into `[0, box_side)`. When either end lies
/// outside `[0, box_side)` the coordinate is not periodic (an isolated run, a
/// non-periodic snapshot's display box): plain linear interpolation, no wrapping.
pub fn lerp_periodic(a: f32, b: f32, s: f32, box_side: f32) -> f32 {
    let inside = |v: f32| (0.0..box_side).contains(&v);
    if !(inside(a) && inside(b)) {
        return a + (b - a) * s;
    }
    // (The separation of two f32 positions is exact in f64; back in f32 it is the
    // correctly rounded f32 difference.)
    let d = minimum_image(f64::from(b) - f64::from(a), f64::from(box_side)) as f32;
    let mut x = a + d * s;
    if x >= box_side {
        x -= box_side;
    } else if x < 0.0 {
        x += box_side;
    }
    x
}

/// Positions at time `t` between keyframes `a` (earlier) and `b` (later). When `t` lies
/// inside the step that produced `b` ([`Keyframe::spans`]) they are predicted along
/// that step's drift, exactly as the simulation's outputs are. Otherwise
/// (states of snapshot playback, or states skipped between `a` and `b`): linear
/// interpolation, exact for particles that move in straight lines at constant speed
/// between them (minimum image across the periodic box; a particle can move at most
/// half a box between two states). Outside `[a.time, b.time]` the nearer keyframe is
/// returned. Falls back to `b` when the two do not match (different run or particle
/// count).
pub fn interpolate(a: &Keyframe, b: &Keyframe, t: f64, out: &mut DisplayFrame) {
    if b.spans(t) {
        b.predict_into(t, out);
        return;
    }
    let matching = a.generation == b.generation && a.len() == b.len() && b.time > a.time;
    let s = if matching {
        ((t - a.time) / (b.time - a.time)).clamp(0.0, 1.0) as f32
    } else {
        1.0
    };
    let axis = |pa: &[f32], pb: &[f32], side: f32, dst: &mut Vec<f32>| {
        dst.clear();
        if s >= 1.0 || !matching {
            dst.extend_from_slice(pb);
        } else if s <= 0.0 {
            dst.extend_from_slice(pa);
        } else {
            dst.extend(
                pa.iter()
                    .zip(pb)
                    .map(|(&xa, &xb)| lerp_periodic(xa, xb, s, side)),
            );
        }
    };
    axis(&a.x, &b.x, b.box_size[0], &mut out.x);
    axis(&a.y, &b.y, b.box_size[1], &mut out.y);
    axis(&a.z, &b.z, b.box_size[2], &mut out.z);
}

/// The display clock (simulation time shown on the dome).
#[derive(Clone, Debug)]
pub struct PlaybackClock {
    /// Simulation time being displayed.
    pub display_time: f64,
    /// Requested simulation time per real second.
    pub sim_seconds_per_second: f64,
    /// Frozen (pause): the clock shows the newest state.
    pub paused: bool,
    /// Measured simulation rate (sim time per real second between the last states;
    /// smoothed), `None` until two states of one run arrived.
    sim_rate: Option<f64>,
    last_arrival: Option<(Instant, f64, u64)>,
}

impl PlaybackClock {
    /// A clock at time 0 running at `sim_seconds_per_second`.
    pub fn new(sim_seconds_per_second: f64) -> Self {
        Self {
            display_time: 0.0,
            sim_seconds_per_second,
            paused: false,
            sim_rate: None,
            last_arrival: None,
        }
    }

    /// Records the arrival of a new state (time `time` of run `generation`) at `now`.
    pub fn on_state(&mut self, now: Instant, time: f64, generation: u64) {
        match self.last_arrival {
            Some((t0, time0, g0)) if g0 == generation && time > time0 => {
                let wall = now.duration_since(t0).as_secs_f64().max(1e-4);
                let rate = (time - time0) / wall;
                self.sim_rate = Some(match self.sim_rate {
                    Some(r) => 0.7 * r + 0.3 * rate,
                    None => rate,
                });
            }
            Some((_, _, g0)) if g0 == generation => {}
            _ => {
                // A new run starts at its first state.
                self.sim_rate = None;
                self.display_time = time;
            }
        }
        self.last_arrival = Some((now, time, generation));
    }

    /// The measured simulation rate, if known.
    pub fn sim_rate(&self) -> Option<f64> {
        self.sim_rate
    }

    /// Advances by `wall_s` real seconds and clamps into `[a_time, b_time]`, the span
    /// the two keyframes cover. Returns the new display time.
    pub fn advance(&mut self, wall_s: f64, a_time: f64, b_time: f64) -> f64 {
        if self.paused {
            self.display_time = b_time;
            return b_time;
        }
        let rate = match self.sim_rate {
            // Slightly under the simulation's own rate: stays one state behind, smooth.
            Some(r) if r < self.sim_seconds_per_second => 0.97 * r,
            _ => self.sim_seconds_per_second,
        };
        self.display_time = (self.display_time + rate * wall_s).clamp(a_time, b_time.max(a_time));
        self.display_time
    }
}

/// Most keyframes kept: the simulation may run a little ahead of the display.
pub const MAX_KEYFRAMES: usize = 4;

/// The render side's keyframes and clock together.
#[derive(Debug)]
pub struct DisplayPlayback {
    /// Keyframes of the current run, oldest first (times increasing).
    keyframes: std::collections::VecDeque<Keyframe>,
    /// Allocations of dropped keyframes, reused.
    spare: Vec<Keyframe>,
    /// The display clock.
    pub clock: PlaybackClock,
}

impl DisplayPlayback {
    /// Empty, with the given speed.
    pub fn new(speed: f64) -> Self {
        Self {
            keyframes: Default::default(),
            spare: Vec::new(),
            clock: PlaybackClock::new(speed),
        }
    }

    /// Takes a newly published state (subsampled to `budget`) that arrived at `now`.
    /// A state of a new run replaces everything; an older-or-equal time is ignored.
    pub fn receive(&mut self, state: &SimState, budget: usize, now: Instant) {
        let new_run = self
            .keyframes
            .back()
            .is_none_or(|k| k.generation != state.generation);
        if new_run {
            self.spare.extend(self.keyframes.drain(..));
        } else if self.keyframes.back().is_some_and(|k| k.time >= state.time) {
            return;
        }
        while self.keyframes.len() >= MAX_KEYFRAMES {
            if let Some(k) = self.keyframes.pop_front() {
                self.spare.push(k);
            }
        }
        let mut k = self.spare.pop().unwrap_or_default();
        k.copy_from(state, budget);
        self.keyframes.push_back(k);
        self.clock.on_state(now, state.time, state.generation);
    }

    /// Re-subsamples with a new budget on the next state: drops all but the newest
    /// keyframe's timing (callers re-`receive` the current state).
    pub fn clear(&mut self) {
        self.spare.extend(self.keyframes.drain(..));
    }

    /// Advances the clock by `wall_s` real seconds (clamped to the keyframes) and drops
    /// keyframes that lie entirely behind it. Returns the display time.
    pub fn advance(&mut self, wall_s: f64) -> f64 {
        let (Some(first), Some(last)) = (self.keyframes.front(), self.keyframes.back()) else {
            return self.clock.display_time;
        };
        let t = self.clock.advance(wall_s, first.time, last.time);
        while self.keyframes.len() > 2 && self.keyframes[1].time <= t {
            if let Some(k) = self.keyframes.pop_front() {
                self.spare.push(k);
            }
        }
        t
    }

    /// The keyframe nearest ahead of the display time (its density and speed colour the
    /// frame), or `None` before any state.
    pub fn colour_keyframe(&self) -> Option<&Keyframe> {
        let t = self.clock.display_time;
        self.keyframes
            .iter()
            .find(|k| k.time >= t)
            .or(self.keyframes.back())
    }

    /// Interpolated positions at the display time into `out`; false before any state.
    pub fn frame(&self, out: &mut DisplayFrame) -> bool {
        let t = self.clock.display_time;
        let n = self.keyframes.len();
        if n == 0 {
            return false;
        }
        let j = (1..n)
            .find(|&j| self.keyframes[j].time >= t)
            .unwrap_or(n - 1);
        let i = j.saturating_sub(1);
        interpolate(&self.keyframes[i], &self.keyframes[j], t, out);
        true
    }

    /// Newest keyframe's time (`None` before any state).
    pub fn newest_time(&self) -> Option<f64> {
        self.keyframes.back().map(|k| k.time)
    }

    /// Newest keyframe (`None` before any state).
    pub fn newest(&self) -> Option<&Keyframe> {
        self.keyframes.back()
    }

    /// Keyframes held.
    pub fn keyframe_count(&self) -> usize {
        self.keyframes.len()
    }
}
