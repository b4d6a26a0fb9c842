//! Where export frames come from: the simulation, or a synthetic cloud (tests, bench).

use super::ExportError;
use crate::render::explorer::CloudSlice;
use crate::render::synthetic::SyntheticCloud;
use crate::render::{ColorQuantity, ParticleSet};
use crate::show::SimAction;
use crate::sim::ensemble::{Ensemble, EnsembleSpec};
use crate::sim::{Preset, Simulation};

/// One frame's particles, copied out of the source so the source can step on.
#[derive(Clone, Debug, Default)]
pub struct FrameData {
    /// Frame index (0-based).
    pub index: u64,
    /// Simulation time of the frame.
    pub time: f64,
    /// Box size, world units.
    pub box_size: [f32; 3],
    /// Positions.
    pub x: Vec<f32>,
    /// Positions.
    pub y: Vec<f32>,
    /// Positions.
    pub z: Vec<f32>,
    /// Raw colour quantity (empty for fixed colour).
    pub quantity: Vec<f32>,
    /// Cell density of each particle (for adaptive sprites; may be empty).
    pub density: Vec<f32>,
    /// GADGET particle type of each particle (snapshot playback; empty for a
    /// simulation): the renderer colours each type in its own colour.
    pub particle_type: Vec<u8>,
    /// Several clouds in one frame (the explorer; empty: one cloud): which particles
    /// are whose, each in its own simulation coordinates. The render stage places them
    /// on the dome by the export's `explorer_layout` (`render::explorer`).
    pub clouds: Vec<CloudSlice>,
}

impl FrameData {
    /// The frame's particles as the renderer takes them: the colour quantity, the
    /// densities and the types only where there is one per particle.
    pub fn particle_set(&self) -> ParticleSet<'_> {
        let n = self.x.len();
        let per_particle = |len: usize| len == n && n > 0;
        ParticleSet {
            x: &self.x,
            y: &self.y,
            z: &self.z,
            quantity: per_particle(self.quantity.len()).then_some(self.quantity.as_slice()),
            density: per_particle(self.density.len()).then_some(self.density.as_slice()),
            particle_type: per_particle(self.particle_type.len())
                .then_some(self.particle_type.as_slice()),
        }
    }
}

/// What the exporter asks a [`FrameSource`] to fill: the state at `time` (source time),
/// with `quantity` as the colour quantity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRequest {
    /// Source time of the frame (at most the source's current time).
    pub time: f64,
    /// The colour quantity to copy into [`FrameData::quantity`].
    pub quantity: ColorQuantity,
}

/// A deterministic sequence of particle states.
///
/// The exporter asks for frame `k` with `advance_past(t_k)` then `fill(t_k, ..)`: a
/// source advances by its own steps until it reaches or passes `t_k` (never changing
/// its steps for the frame rate) and fills the state at exactly `t_k`, so frames at
/// the same time are identical at any frame rate.
pub trait FrameSource {
    /// Advances until the source's time reaches or passes `time` (never backwards).
    /// The default does nothing: a source whose state is a function of time alone (a
    /// synthetic cloud, interpolated snapshots) has no steps to take.
    fn advance_past(&mut self, _time: f64) -> Result<(), ExportError> {
        Ok(())
    }
    /// Copies the state at `request.time` (at most the source's time, after the last
    /// `advance_past(request.time)`) into `frame`: positions, box, the colour
    /// `request.quantity`, densities.
    fn fill(&mut self, request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError>;
    /// Applies a show's simulation action at a key: a restart (time goes
    /// back to 0) or a temperature change. Sources that are not a simulation refuse.
    fn act(&mut self, action: &SimAction) -> Result<(), ExportError> {
        Err(ExportError::Source(format!(
            "this frame source cannot {}",
            match action {
                SimAction::Restart(_) => "restart",
                SimAction::Explore(_) => "start the explorer",
                SimAction::Temperature(_) => "change the temperature",
            }
        )))
    }
}

/// The simulation as a frame source: one run, or (after a show's `explore` key) the
/// explorer's runs side by side.
pub struct SimSource {
    running: Running,
    scratch: FrameData,
}

/// What a [`SimSource`] runs.
enum Running {
    One(Box<Simulation>),
    Explorer(Ensemble),
}

impl SimSource {
    /// Builds the simulation of `preset`.
    pub fn new(preset: &Preset) -> Result<Self, ExportError> {
        Ok(Self::from_simulation(Simulation::new(preset)?))
    }

    /// A simulation already built (restored from a restart file, `export --restart`).
    pub fn from_simulation(sim: Simulation) -> Self {
        Self {
            running: Running::One(Box::new(sim)),
            scratch: FrameData::default(),
        }
    }
}

impl SimSource {
    /// Current simulation time (at or after the last frame's time; the explorer: the
    /// time every run has reached).
    pub fn time(&self) -> f64 {
        match &self.running {
            Running::One(sim) => sim.time(),
            Running::Explorer(e) => e.time(),
        }
    }
}

impl FrameSource for SimSource {
    fn advance_past(&mut self, time: f64) -> Result<(), ExportError> {
        match &mut self.running {
            Running::One(sim) => Ok(sim.advance_past(time)?),
            Running::Explorer(e) => Ok(e.advance_past(time)?),
        }
    }

    fn fill(&mut self, request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError> {
        match &self.running {
            Running::One(sim) => {
                frame.clouds.clear();
                fill_from_simulation(sim, request, frame)
            }
            Running::Explorer(e) => fill_from_ensemble(e, request, &mut self.scratch, frame),
        }
    }

    fn act(&mut self, action: &SimAction) -> Result<(), ExportError> {
        match action {
            SimAction::Restart(preset) => {
                self.running = Running::One(Box::new(Simulation::new(preset)?))
            }
            SimAction::Explore(runs) => {
                self.running = Running::Explorer(Ensemble::from_runs(runs.to_vec())?);
            }
            SimAction::Temperature(t) => match &mut self.running {
                Running::One(sim) => sim.set_temperature(*t)?,
                Running::Explorer(e) => e.set_temperature(*t)?,
            },
        }
        Ok(())
    }
}

/// Copies the state of `sim` at simulation time `request.time` (inside its last step)
/// into `frame`: the positions predicted at that time
/// ([`Simulation::predicted_particles`]), the box, and, from the step state, the cell
/// densities and the colour `request.quantity` (the cell density, the speed |v| of the
/// half-step velocity, or nothing when fixed).
pub fn fill_from_simulation(
    sim: &Simulation,
    request: FrameRequest,
    frame: &mut FrameData,
) -> Result<(), ExportError> {
    let mut predicted = crate::sim::Particles {
        x: std::mem::take(&mut frame.x),
        y: std::mem::take(&mut frame.y),
        z: std::mem::take(&mut frame.z),
        ..Default::default()
    };
    sim.predicted_particles(request.time, &mut predicted)?;
    frame.x = predicted.x;
    frame.y = predicted.y;
    frame.z = predicted.z;
    frame.box_size = sim.box_size();
    sim.particle_cell_density(&mut frame.density);
    match request.quantity {
        ColorQuantity::Density => frame.quantity.clone_from(&frame.density),
        ColorQuantity::Speed => sim.particles().speeds(&mut frame.quantity),
        ColorQuantity::Fixed => frame.quantity.clear(),
    }
    Ok(())
}

/// An ensemble of runs (`sim::ensemble`) as a frame source: every run advanced to the
/// frame time together, each run's state at that time appended in run order, one
/// [`CloudSlice`] per run labelled by its run.
pub struct EnsembleSource {
    ensemble: Ensemble,
    scratch: FrameData,
}

impl EnsembleSource {
    /// The runs of `spec`, built.
    pub fn new(spec: &EnsembleSpec) -> Result<Self, ExportError> {
        Ok(Self::from_ensemble(Ensemble::new(spec)?))
    }

    /// An ensemble already built.
    pub fn from_ensemble(ensemble: Ensemble) -> Self {
        Self {
            ensemble,
            scratch: FrameData::default(),
        }
    }

    /// The ensemble.
    pub fn ensemble(&self) -> &Ensemble {
        &self.ensemble
    }
}

impl FrameSource for EnsembleSource {
    fn advance_past(&mut self, time: f64) -> Result<(), ExportError> {
        Ok(self.ensemble.advance_past(time)?)
    }

    fn fill(&mut self, request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError> {
        fill_from_ensemble(&self.ensemble, request, &mut self.scratch, frame)
    }
}

/// Fills `frame` with every run of `ensemble` at `request.time` (each run inside its
/// last step: advance it past the time first), appended in run order, one
/// [`CloudSlice`] per run labelled by its run; `scratch` holds one run's state on the way.
pub fn fill_from_ensemble(
    ensemble: &Ensemble,
    request: FrameRequest,
    scratch: &mut FrameData,
    frame: &mut FrameData,
) -> Result<(), ExportError> {
    for v in [
        &mut frame.x,
        &mut frame.y,
        &mut frame.z,
        &mut frame.quantity,
    ] {
        v.clear();
    }
    frame.density.clear();
    frame.particle_type.clear();
    frame.clouds.clear();
    for run in ensemble.runs() {
        let one = &mut *scratch;
        fill_from_simulation(run.simulation(), request, one)?;
        let start = frame.x.len();
        frame.x.extend_from_slice(&one.x);
        frame.y.extend_from_slice(&one.y);
        frame.z.extend_from_slice(&one.z);
        frame.quantity.extend_from_slice(&one.quantity);
        frame.density.extend_from_slice(&one.density);
        frame.box_size = one.box_size;
        frame.clouds.push(CloudSlice {
            label: run.label().to_string(),
            range: start..frame.x.len(),
        });
    }
    Ok(())
}

/// A synthetic rotating cloud ([`SyntheticCloud`]) as a frame source: `time` is its
/// rotation time. Deterministic for the same `(particles, seed)`.
pub struct SyntheticSource {
    particles: usize,
    seed: u64,
    box_size: f32,
}

impl SyntheticSource {
    /// `particles` particles from `seed` in a box of side 3.2.
    pub fn new(particles: usize, seed: u64) -> Self {
        Self {
            particles,
            seed,
            box_size: 3.2,
        }
    }
}

impl FrameSource for SyntheticSource {
    fn fill(&mut self, request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError> {
        let t = request.time as f32;
        let c = SyntheticCloud::new(self.particles, self.seed, t, self.box_size);
        frame.box_size = [self.box_size; 3];
        frame.quantity = match request.quantity {
            ColorQuantity::Density => c.density.clone(),
            ColorQuantity::Speed => {
                let mut v = Vec::new();
                c.particles.speeds(&mut v);
                v
            }
            ColorQuantity::Fixed => Vec::new(),
        };
        frame.x = c.particles.x;
        frame.y = c.particles.y;
        frame.z = c.particles.z;
        frame.density = c.density;
        Ok(())
    }
}
