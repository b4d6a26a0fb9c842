//! A plain binary particle state ("snapshot-like"), independent of `src/snapshot`:
//! the flagship (`two-arms`) state for the render tests and the docs/img frames.
//!
//! Layout (little endian): magic `VPSTATE2`, u64 n, f64 time, f32 box side, f32 particle
//! mass, f32 velocity scale, 3 × f32 position origin, 3 × f32 position span; then n × 3
//! u16 positions (x, y, z; value = origin + u16 / 65535 × span per axis, the span being
//! the particles' own extent: 4.9e-5 for the box L = 3.2, 500× finer than the cell
//! h = 0.025, and 8e-4 for the 50 across that the nested grids' halo can reach), n × 3 i16
//! velocities (value = i16 / 32767 × velocity scale), n × f32 cell density.
//! `VPSTATE1` files (origin 0 and span the box side on every axis, 24 bytes less
//! header) are still read; they cannot hold a particle outside the box.
//! Written by `cargo run --release --example flagship`.
#![allow(dead_code)]

use std::io::{Read, Write};
use std::path::Path;

/// One particle state.
#[derive(Clone, Debug, Default)]
pub struct State {
    pub time: f64,
    pub box_side: f32,
    pub particle_mass: f32,
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    pub vx: Vec<f32>,
    pub vy: Vec<f32>,
    pub vz: Vec<f32>,
    pub density: Vec<f32>,
}

const MAGIC: &[u8; 8] = b"VPSTATE2";
const MAGIC_BOX: &[u8; 8] = b"VPSTATE1";

impl State {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Writes the state (quantised as described in the module docs).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let n = self.len();
        let vmax = self
            .vx
            .iter()
            .chain(&self.vy)
            .chain(&self.vz)
            .fold(0.0f32, |m, v| m.max(v.abs()))
            .max(1e-30);
        let axes = [&self.x, &self.y, &self.z];
        let origin = axes.map(|c| c.iter().copied().fold(f32::INFINITY, f32::min));
        let span: [f32; 3] = std::array::from_fn(|d| {
            let top = axes[d].iter().copied().fold(f32::NEG_INFINITY, f32::max);
            (top - origin[d]).max(1e-30)
        });
        let origin = origin.map(|o| if o.is_finite() { o } else { 0.0 });
        let mut b = Vec::with_capacity(60 + n * 16);
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&(n as u64).to_le_bytes());
        b.extend_from_slice(&self.time.to_le_bytes());
        for v in [self.box_side, self.particle_mass, vmax] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in origin.iter().chain(&span) {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for (d, c) in axes.iter().enumerate() {
            for &v in c.iter() {
                let q = ((v - origin[d]) / span[d] * 65535.0)
                    .round()
                    .clamp(0.0, 65535.0) as u16;
                b.extend_from_slice(&q.to_le_bytes());
            }
        }
        for c in [&self.vx, &self.vy, &self.vz] {
            for &v in c {
                let q = (v / vmax * 32767.0).round().clamp(-32767.0, 32767.0) as i16;
                b.extend_from_slice(&q.to_le_bytes());
            }
        }
        for &d in &self.density {
            b.extend_from_slice(&d.to_le_bytes());
        }
        let tmp = path.with_extension("tmp");
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&b)?;
        f.sync_all()?;
        std::fs::rename(tmp, path)
    }

    /// Reads what [`State::write`] wrote.
    pub fn read(path: &Path) -> Result<Self, String> {
        let mut b = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut b))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let header = match b.get(..8) {
            Some(m) if m == MAGIC => 60,
            Some(m) if m == MAGIC_BOX => 36,
            _ => return Err(format!("{}: not a VPSTATE1/2 file", path.display())),
        };
        if b.len() < header {
            return Err(format!("{}: truncated header", path.display()));
        }
        let n = u64::from_le_bytes(b[8..16].try_into().unwrap()) as usize;
        if n.checked_mul(16).and_then(|s| s.checked_add(header)) != Some(b.len()) {
            return Err(format!(
                "{}: {} bytes, expected {} for {n} particles",
                path.display(),
                b.len(),
                header + n * 16
            ));
        }
        let f32_at = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        let time = f64::from_le_bytes(b[16..24].try_into().unwrap());
        let (box_side, particle_mass, vmax) = (f32_at(24), f32_at(28), f32_at(32));
        let (origin, span) = if header == 60 {
            (
                [f32_at(36), f32_at(40), f32_at(44)],
                [f32_at(48), f32_at(52), f32_at(56)],
            )
        } else {
            ([0.0; 3], [box_side; 3])
        };
        let mut o = header;
        let mut axis = 0;
        let mut pos = || {
            let (lo, span) = (origin[axis], span[axis]);
            let v: Vec<f32> = b[o..o + 2 * n]
                .chunks_exact(2)
                .map(|c| lo + f32::from(u16::from_le_bytes([c[0], c[1]])) / 65535.0 * span)
                .collect();
            o += 2 * n;
            axis += 1;
            v
        };
        let (x, y, z) = (pos(), pos(), pos());
        let mut vel = || {
            let v: Vec<f32> = b[o..o + 2 * n]
                .chunks_exact(2)
                .map(|c| f32::from(i16::from_le_bytes([c[0], c[1]])) / 32767.0 * vmax)
                .collect();
            o += 2 * n;
            v
        };
        let (vx, vy, vz) = (vel(), vel(), vel());
        let density = b[o..o + 4 * n]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        Ok(Self {
            time,
            box_side,
            particle_mass,
            x,
            y,
            z,
            vx,
            vy,
            vz,
            density,
        })
    }

    /// Every `every`-th particle by index, each carrying `every` times the mass.
    pub fn subsample(&self, every: usize) -> Self {
        let pick = |v: &Vec<f32>| v.iter().step_by(every).copied().collect::<Vec<f32>>();
        Self {
            time: self.time,
            box_side: self.box_side,
            particle_mass: self.particle_mass * every as f32,
            x: pick(&self.x),
            y: pick(&self.y),
            z: pick(&self.z),
            vx: pick(&self.vx),
            vy: pick(&self.vy),
            vz: pick(&self.vz),
            density: pick(&self.density),
        }
    }
}
