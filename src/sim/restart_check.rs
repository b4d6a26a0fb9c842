//! The invariants a restored run relies on, checked against a [`Checkpoint`] before the
//! first step: a restart file is untrusted input.
//!
//! The step trusts, beyond the preset: equal-length finite particle arrays; positions
//! inside the box when the boundary is periodic; no particle faster than the recorded
//! `max_speed`; a finite, non-negative clock; and, when
//! the checkpoint says the particles are sorted, slab starts that describe the particles'
//! actual order (each particle within the drift allowance of the slab it is listed in).
//! The deposit asserts its own window as well (`kernel.rs`), so a contradiction can never
//! reach undefined behaviour; checking here turns it into an error that names the field.

use super::Checkpoint;
use super::grid::GridShape;
use super::kernel::on_grid;

/// Why a checkpoint cannot be restored: the field (and particle index), its value and
/// what is allowed.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub(crate) struct CheckpointMismatch(String);

type Checked = Result<(), CheckpointMismatch>;

fn refuse(message: String) -> Checked {
    Err(CheckpointMismatch(message))
}

/// Checks `c` against the grid `shape` (periodic or `isolated`). The error names the
/// checkpoint field (and particle index) and the value, and says what was allowed.
pub(crate) fn check_checkpoint(
    c: &Checkpoint,
    shape: &GridShape,
    isolated: bool,
    ideal: bool,
) -> Checked {
    check_particle_arrays(c, shape, isolated)?;
    check_clock(c)?;
    check_thermal(c, ideal)?;
    check_max_speed(c)?;
    check_sort_state(c, shape, isolated)
}

/// Equal lengths, a positive mass, finite values, and positions inside a periodic box.
fn check_particle_arrays(c: &Checkpoint, shape: &GridShape, isolated: bool) -> Checked {
    let p = &c.particles;
    let n = p.x.len();
    for (name, len) in [
        ("y", p.y.len()),
        ("z", p.z.len()),
        ("vx", p.vx.len()),
        ("vy", p.vy.len()),
        ("vz", p.vz.len()),
        ("id", p.id.len()),
    ] {
        if len != n {
            return refuse(format!(
                "particles.{name} has {len} entries, particles.x has {n}: \
                 particle arrays of different lengths"
            ));
        }
    }
    if !(p.particle_mass.is_finite() && p.particle_mass > 0.0) {
        return refuse(format!(
            "particle_mass = {}: allowed a finite value > 0",
            p.particle_mass
        ));
    }
    let lengths = shape.box_lengths();
    for (axis, (name, v)) in [("x", &p.x), ("y", &p.y), ("z", &p.z)]
        .into_iter()
        .enumerate()
    {
        let len = lengths[axis];
        if let Some(i) = v
            .iter()
            .position(|&x| !x.is_finite() || (!isolated && !(0.0..len).contains(&x)))
        {
            let allowed = if isolated {
                "allowed a finite value".to_owned()
            } else {
                format!("allowed 0 <= {name} < {len} (periodic box)")
            };
            return refuse(format!("particles.{name}[{i}] = {}: {allowed}", v[i]));
        }
    }
    for (name, v) in [("vx", &p.vx), ("vy", &p.vy), ("vz", &p.vz)] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return refuse(format!(
                "particles.{name}[{i}] = {}: allowed a finite value",
                v[i]
            ));
        }
    }
    Ok(())
}

/// The clock and the step's recorded bounds: finite and non-negative.
fn check_clock(c: &Checkpoint) -> Checked {
    for (name, v) in [
        ("time", c.time),
        ("last_time_step", c.last_time_step),
        ("max_speed", c.max_speed),
        ("max_accel", c.max_accel),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return refuse(format!("{name} = {v}: allowed a finite value >= 0"));
        }
    }
    Ok(())
}

/// The ideal gas's thermal state (u or A): one per particle, finite and >= 0 (the
/// pressure `(gamma - 1) rho u` or `A rho^gamma` and the sound speed need it); the
/// other models carry none.
fn check_thermal(c: &Checkpoint, ideal: bool) -> Checked {
    let n = c.particles.x.len();
    let t = &c.particles.thermal;
    if ideal && t.len() != n {
        return refuse(format!(
            "particles.thermal has {} entries, particles.x has {n}: allowed one thermal \
             state (u or A) per particle for model = \"ideal\"",
            t.len()
        ));
    }
    if !ideal && !t.is_empty() {
        return refuse(format!(
            "particles.thermal has {} entries: only model = \"ideal\" carries a thermal \
             state per particle (allowed: none)",
            t.len()
        ));
    }
    if let Some(i) = t.iter().position(|&v| !(v.is_finite() && v >= 0.0)) {
        return refuse(format!(
            "particles.thermal[{i}] = {}: allowed a finite value >= 0",
            t[i]
        ));
    }
    Ok(())
}

/// `max_speed` is the largest |v| of these velocities (the f32 reduction of the kick):
/// the next Courant step and the sort's drift bound rely on it, so a faster particle
/// (a damaged velocity) would move further in one step than both allow.
fn check_max_speed(c: &Checkpoint) -> Checked {
    let p = &c.particles;
    let mut fastest = (0usize, 0.0f32);
    for i in 0..p.x.len() {
        let (vx, vy, vz) = (p.vx[i], p.vy[i], p.vz[i]);
        let v2 = vx * vx + vy * vy + vz * vz;
        if v2 > fastest.1 {
            fastest = (i, v2);
        }
    }
    let (i, v2) = fastest;
    let speed = (v2.sqrt()) as f64;
    // The relative slack only absorbs rounding (the recorded value is this very number).
    if speed > c.max_speed * (1.0 + 1e-6) {
        return refuse(format!(
            "particles.v[{i}] = ({}, {}, {}): |v| = {speed} exceeds max_speed = {}, the \
             largest speed the checkpoint records: the velocities do not match it",
            p.vx[i], p.vy[i], p.vz[i], c.max_speed
        ));
    }
    Ok(())
}

/// When the checkpoint says the particles are sorted: slab starts that describe their
/// order, every particle within the drift allowance of the slab it is listed in (what
/// the deposit's slab groups are built on).
fn check_sort_state(c: &Checkpoint, shape: &GridShape, isolated: bool) -> Checked {
    let p = &c.particles;
    let n = p.x.len();
    let drift = c.drift_since_sort;
    if drift.is_nan() || drift < 0.0 {
        return refuse(format!(
            "drift_since_sort = {drift}: allowed >= 0 (infinite: never sorted)"
        ));
    }
    if drift.is_infinite() {
        return Ok(());
    }
    let nx = shape.cells[0];
    let starts = &c.slab_starts;
    if starts.len() != nx + 1
        || starts.first() != Some(&0)
        || starts.last() != Some(&n)
        || starts.windows(2).any(|w| w[0] > w[1])
    {
        return refuse(format!(
            "slab_starts ({} entries) must be {} non-decreasing particle indices from 0 to {n}",
            starts.len(),
            nx + 1
        ));
    }
    let allowance = drift.ceil();
    if allowance >= nx as f64 {
        return Ok(()); // no slab group can use so old a sort: the deposit re-groups
    }
    let allowance = allowance as usize;
    let slab_len = shape.slab_len();
    for s in 0..nx {
        for i in starts[s]..starts[s + 1] {
            if isolated && !on_grid(shape, p.x[i], p.y[i], p.z[i]) {
                continue; // not deposited
            }
            let now = shape.cell_of(p.x[i], p.y[i], p.z[i]) / slab_len;
            let d = now.abs_diff(s);
            let d = if isolated { d } else { d.min(nx - d) };
            if d > allowance {
                return refuse(format!(
                    "slab_starts: particle {i} is listed in x-slab {s} but is in slab {now} \
                     (x = {}), more than the {allowance} slab(s) drift_since_sort = {drift} \
                     allows: the particle order does not match the sort state",
                    p.x[i]
                ));
            }
        }
    }
    Ok(())
}
