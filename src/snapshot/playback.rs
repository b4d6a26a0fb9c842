//! Playing a snapshot sequence: positions at any time, interpolated between consecutive
//! snapshots and matched by `ParticleIDs`; damaged snapshots are reported and skipped.

use std::path::{Path, PathBuf};

use super::read::{ReadOptions, find_snapshots, read_header, read_snapshot};
use super::{
    Header, SnapshotError, Subsample, TYPE_DARK_MATTER, TYPE_GAS, TYPE_STARS, TimeSource, Units,
};
use crate::export::{ExportError, FrameData, FrameRequest, FrameSource};
use crate::render::ColorQuantity;
use crate::sim::grid::minimum_image;

/// Default particle budget of playback (the subsample kept from big snapshots).
pub const DEFAULT_PARTICLE_BUDGET: u64 = 2_000_000;

/// How a sequence is played.
#[derive(Clone, Debug)]
pub struct PlaybackOptions {
    /// At most about this many particles are kept (a deterministic subsample by ID,
    /// the same particles in every snapshot).
    pub budget: u64,
    /// Particle types shown (default gas 0, dark matter 1, stars 4).
    pub types: Vec<u8>,
    /// Units used where the files carry none.
    pub fallback_units: Option<Units>,
}

impl Default for PlaybackOptions {
    fn default() -> Self {
        Self {
            budget: DEFAULT_PARTICLE_BUDGET,
            types: vec![TYPE_GAS, TYPE_DARK_MATTER, TYPE_STARS],
            fallback_units: None,
        }
    }
}

/// Positions of the shown particles at one time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlaybackFrame {
    /// The snapshot time shown.
    pub time: f64,
    /// Positions in display coordinates ([`Playback::box_size`]).
    pub x: Vec<f32>,
    /// Positions.
    pub y: Vec<f32>,
    /// Positions.
    pub z: Vec<f32>,
    /// GADGET particle type of each particle.
    pub ptype: Vec<u8>,
    /// `ParticleIDs`.
    pub ids: Vec<u64>,
}

pub use crate::render::particles::type_color_coordinate;

struct Entry {
    path: PathBuf,
    time: f64,
}

/// One snapshot in memory, sorted by ID.
struct Loaded {
    path: PathBuf,
    time: f64,
    ids: Vec<u64>,
    pos: Vec<[f64; 3]>,
    ptype: Vec<u8>,
}

type Reporter = Box<dyn FnMut(&SnapshotError) + Send>;

/// A snapshot sequence as positions at any time. Built once, then
/// [`Playback::frame_at`] is called with non-decreasing (or any) times; at most two
/// snapshots are in memory. Used by `vplanet export --snapshots` (through
/// [`SnapshotSource`]) and meant for the live show.
pub struct Playback {
    entries: Vec<Entry>,
    read: ReadOptions,
    box_size: [f64; 3],
    periodic: bool,
    offset: [f64; 3],
    units: Option<Units>,
    units_from_file: bool,
    loaded: Vec<Loaded>,
    skipped: Vec<String>,
    notes: Vec<String>,
    reporter: Option<Reporter>,
}

impl Playback {
    /// Opens the snapshots in `inputs` (directories and files; multi-file snapshots by
    /// any of their parts). Every header is read now: damaged files are reported to
    /// `reporter` (and listed in [`Self::skipped`]) and skipped. The first snapshot is
    /// loaded. Fails only when no snapshot is usable.
    pub fn open(
        inputs: &[PathBuf],
        opts: &PlaybackOptions,
        reporter: Option<Reporter>,
    ) -> Result<Self, SnapshotError> {
        let paths = find_snapshots(inputs)?;
        let count = paths.len();
        let mut pb = Self {
            entries: Vec::new(),
            read: ReadOptions {
                types: opts.types.clone(),
                subsample: Subsample::ALL,
                velocities: false,
                extras: false,
            },
            box_size: [0.0; 3],
            periodic: false,
            offset: [0.0; 3],
            units: opts.fallback_units,
            units_from_file: false,
            loaded: Vec::new(),
            skipped: Vec::new(),
            notes: Vec::new(),
            reporter,
        };
        let mut first: Option<Header> = None;
        let mut max_total = 0u64;
        for path in paths {
            match read_header(&path) {
                Ok(h) => {
                    if let Some(e) = pb.entries.iter().find(|e| e.time == h.time) {
                        let err = SnapshotError::Invalid {
                            file: path.clone(),
                            object: "Header/Time".into(),
                            reason: format!("{} is also the time of {}", h.time, e.path.display()),
                        };
                        pb.report(err);
                        continue;
                    }
                    match &h.time_source {
                        TimeSource::Header => {}
                        TimeSource::ParameterFile(param) => pb.notes.push(format!(
                            "{}: no Header/Time (initial conditions); read as t = {} from {}",
                            path.display(),
                            h.time,
                            param.display()
                        )),
                        TimeSource::Zero => pb.notes.push(format!(
                            "{}: no Header/Time (initial conditions) and no parameter file \
                             beside it; read as t = 0",
                            path.display()
                        )),
                    }
                    max_total = max_total.max(h.total_of(&opts.types));
                    if first.is_none() {
                        first = Some(h.clone());
                    }
                    pb.entries.push(Entry { path, time: h.time });
                }
                Err(e) => pb.report(e),
            }
        }
        let Some(first) = first else {
            return Err(SnapshotError::AllDamaged { count });
        };
        pb.entries.sort_by(|a, b| a.time.total_cmp(&b.time));
        pb.read.subsample = Subsample::for_budget(opts.budget.max(1), max_total);
        if let Some(u) = first.units {
            pb.units = Some(u);
            pb.units_from_file = true;
        }
        // A positive BoxSize is periodic unless the file says otherwise (SWIFT writes its
        // box for non-periodic runs too).
        pb.periodic = first.periodic.unwrap_or(true)
            && first.box_size.iter().all(|&s| s > 0.0 && s.is_finite());
        pb.box_size = first.box_size;
        // Load the first usable snapshot (skipping damaged ones).
        let t0 = pb.start_time();
        pb.ensure_loaded_near(t0)?;
        if !pb.periodic {
            pb.fit_display_box();
        }
        Ok(pb)
    }

    fn report(&mut self, e: SnapshotError) {
        self.skipped.push(e.chain());
        if let Some(r) = &mut self.reporter {
            r(&e);
        }
    }

    /// What was assumed while opening (a time read from a parameter file, ...), one
    /// line each, for the log.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Snapshots reported and skipped so far (messages).
    pub fn skipped(&self) -> &[String] {
        &self.skipped
    }

    /// Times of the usable snapshots, ascending.
    pub fn times(&self) -> Vec<f64> {
        self.entries.iter().map(|e| e.time).collect()
    }

    /// Paths of the usable snapshots (part 0 for multi-file ones), by time.
    pub fn paths(&self) -> Vec<&Path> {
        self.entries.iter().map(|e| e.path.as_path()).collect()
    }

    /// Time of the first snapshot.
    pub fn start_time(&self) -> f64 {
        self.entries.first().map_or(0.0, |e| e.time)
    }

    /// Time of the last snapshot.
    pub fn end_time(&self) -> f64 {
        self.entries.last().map_or(0.0, |e| e.time)
    }

    /// The display box: `BoxSize` for periodic snapshots; for non-periodic ones
    /// (`BoxSize` 0) a cube around the first snapshot's particles (positions are
    /// shifted by a constant offset into it).
    pub fn box_size(&self) -> [f32; 3] {
        self.box_size.map(|s| s as f32)
    }

    /// Whether the snapshots are periodic (positions wrap in the box).
    pub fn is_periodic(&self) -> bool {
        self.periodic
    }

    /// The units (from the files where present, else the fallback) and whether they
    /// came from the files.
    pub fn units(&self) -> (Option<Units>, bool) {
        (self.units, self.units_from_file)
    }

    /// The subsample in use.
    pub fn subsample(&self) -> Subsample {
        self.read.subsample
    }

    fn fit_display_box(&mut self) {
        let Some(a) = self.loaded.first() else {
            return;
        };
        let stride = (a.pos.len() / 65_536).max(1);
        let mut side = 0.0f64;
        let mut mid = [0.0; 3];
        for (k, m) in mid.iter_mut().enumerate() {
            let mut v: Vec<f64> = a.pos.iter().step_by(stride).map(|p| p[k]).collect();
            v.sort_by(f64::total_cmp);
            if v.is_empty() {
                continue;
            }
            let lo = v[v.len() / 100];
            let hi = v[(v.len() * 99 / 100).min(v.len() - 1)];
            *m = 0.5 * (lo + hi);
            side = side.max(hi - lo);
        }
        let side = if side > 0.0 { 1.25 * side } else { 1.0 };
        self.box_size = [side; 3];
        self.offset = mid.map(|m| 0.5 * side - m);
    }

    fn load(&self, entry: &Entry) -> Result<Loaded, SnapshotError> {
        let snap = read_snapshot(&entry.path, &self.read)?;
        let n: usize = snap.parts.iter().map(|p| p.len()).sum();
        let mut ids = Vec::with_capacity(n);
        let mut pos = Vec::with_capacity(n);
        let mut ptype = Vec::with_capacity(n);
        for p in &snap.parts {
            ids.extend_from_slice(&p.ids);
            pos.extend(p.coordinates.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
            ptype.extend(std::iter::repeat_n(p.ptype, p.len()));
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| ids[i]);
        Ok(Loaded {
            path: entry.path.clone(),
            time: entry.time,
            ids: order.iter().map(|&i| ids[i]).collect(),
            pos: order.iter().map(|&i| pos[i]).collect(),
            ptype: order.iter().map(|&i| ptype[i]).collect(),
        })
    }

    /// Makes sure the snapshots bracketing `t` are loaded; returns their entry indices.
    fn ensure_loaded_near(&mut self, t: f64) -> Result<(usize, usize), SnapshotError> {
        loop {
            if self.entries.is_empty() {
                return Err(SnapshotError::AllDamaged {
                    count: self.skipped.len(),
                });
            }
            let last = self.entries.len() - 1;
            let i = self
                .entries
                .iter()
                .rposition(|e| e.time <= t)
                .unwrap_or(0)
                .min(last.saturating_sub(1));
            let j = (i + 1).min(last);
            let wanted = [i, j];
            // Drop what is no longer needed, then load what is missing.
            let keep: Vec<PathBuf> = wanted
                .iter()
                .map(|&k| self.entries[k].path.clone())
                .collect();
            self.loaded.retain(|l| keep.contains(&l.path));
            let mut failed = None;
            for &k in &wanted {
                if self.loaded.iter().any(|l| l.path == self.entries[k].path) {
                    continue;
                }
                match self.load(&self.entries[k]) {
                    Ok(l) => self.loaded.push(l),
                    Err(e) => {
                        failed = Some((k, e));
                        break;
                    }
                }
            }
            match failed {
                None => return Ok((i, j)),
                Some((k, e)) => {
                    self.report(e);
                    self.entries.remove(k);
                }
            }
        }
    }

    fn loaded_of(&self, k: usize) -> Option<&Loaded> {
        let path = &self.entries.get(k)?.path;
        self.loaded.iter().find(|l| &l.path == path)
    }

    /// The particles at snapshot time `t` (clamped to the first and last snapshot):
    /// linear interpolation between the two bracketing snapshots of the positions of
    /// the particles present in both (periodic: along the shortest image, wrapped back
    /// into the box); a particle present in only one of them is shown at its position
    /// there during the half of the interval nearer to it. A snapshot that fails to load
    /// is reported and skipped.
    pub fn frame_at(&mut self, t: f64, out: &mut PlaybackFrame) -> Result<(), SnapshotError> {
        let t = t.clamp(self.start_time(), self.end_time());
        let (i, j) = self.ensure_loaded_near(t)?;
        out.time = t;
        out.x.clear();
        out.y.clear();
        out.z.clear();
        out.ptype.clear();
        out.ids.clear();
        let (Some(a), Some(b)) = (self.loaded_of(i), self.loaded_of(j)) else {
            return Err(SnapshotError::AllDamaged {
                count: self.skipped.len(),
            });
        };
        let s = if b.time > a.time {
            ((t - a.time) / (b.time - a.time)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (periodic, l, off) = (self.periodic, self.box_size, self.offset);
        let mut push = |p: [f64; 3], ptype: u8, id: u64| {
            let mut q = [0.0f64; 3];
            for k in 0..3 {
                q[k] = p[k] + off[k];
                if periodic {
                    q[k] = q[k].rem_euclid(l[k]);
                }
            }
            out.x.push(q[0] as f32);
            out.y.push(q[1] as f32);
            out.z.push(q[2] as f32);
            out.ptype.push(ptype);
            out.ids.push(id);
        };
        let (mut ia, mut ib) = (0, 0);
        while ia < a.ids.len() || ib < b.ids.len() {
            let ida = a.ids.get(ia).copied().unwrap_or(u64::MAX);
            let idb = b.ids.get(ib).copied().unwrap_or(u64::MAX);
            if ia < a.ids.len() && ib < b.ids.len() && ida == idb {
                let (pa, pb) = (a.pos[ia], b.pos[ib]);
                let mut p = [0.0; 3];
                for k in 0..3 {
                    let mut d = pb[k] - pa[k];
                    if periodic {
                        d = minimum_image(d, l[k]);
                    }
                    p[k] = pa[k] + s * d;
                }
                let ptype = if s < 0.5 { a.ptype[ia] } else { b.ptype[ib] };
                push(p, ptype, ida);
                ia += 1;
                ib += 1;
            } else if ib >= b.ids.len() || (ia < a.ids.len() && ida < idb) {
                if s < 0.5 {
                    push(a.pos[ia], a.ptype[ia], ida);
                }
                ia += 1;
            } else {
                if s >= 0.5 {
                    push(b.pos[ib], b.ptype[ib], idb);
                }
                ib += 1;
            }
        }
        Ok(())
    }
}

/// A snapshot sequence as the exporter's frame source: source time 0 is the first
/// snapshot, source time `t` shows snapshot time `start + t`. Each particle's type is
/// given by name ([`FrameData::particle_type`]); the renderer colours each type in its
/// own colour ([`type_color_coordinate`] on 0..1) unless the colour is fixed. No
/// densities are given (adaptive sprites stay at their base size).
pub struct SnapshotSource {
    playback: Playback,
    frame: PlaybackFrame,
}

impl SnapshotSource {
    /// Wraps an opened sequence.
    pub fn new(playback: Playback) -> Self {
        Self {
            playback,
            frame: PlaybackFrame::default(),
        }
    }

    /// The sequence.
    pub fn playback(&self) -> &Playback {
        &self.playback
    }
}

fn export_error(e: &SnapshotError) -> ExportError {
    ExportError::Source(format!("snapshots: {}", e.chain()))
}

impl FrameSource for SnapshotSource {
    fn fill(&mut self, request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError> {
        // Interpolated between the snapshots at exactly `time` (playback.rs).
        let t = self.playback.start_time() + request.time;
        self.playback
            .frame_at(t, &mut self.frame)
            .map_err(|e| export_error(&e))?;
        frame.box_size = self.playback.box_size();
        frame.x.clone_from(&self.frame.x);
        frame.y.clone_from(&self.frame.y);
        frame.z.clone_from(&self.frame.z);
        frame.density.clear();
        frame.quantity.clear();
        frame.particle_type.clear();
        if request.quantity != ColorQuantity::Fixed {
            frame.particle_type.clone_from(&self.frame.ptype);
        }
        Ok(())
    }
}
