//! Starting a show: the settings file merged with the command line, and the thread
//! that feeds the show (the simulation, or snapshot playback).

use std::path::PathBuf;

use super::sim_thread::SimHandle;
use super::{AppError, ShowOptions};
use crate::protocol::settings::{ShowSettings, default_path};

impl ShowSettings {
    /// Puts the `vplanet show` flags over saved settings: the preset, and where given
    /// the particle budget (then the operator's choice: the software-adapter default no
    /// longer replaces it), the speed, the dome monitor and the projection.
    pub fn apply_cli(&mut self, options: &ShowOptions) {
        let c = &mut self.console;
        c.preset = options.preset_name.clone();
        if let Some(b) = options.particle_budget {
            c.particle_budget = b;
            c.budget_set_for_software = true;
        }
        if let Some(s) = options.sim_seconds_per_second {
            c.sim_seconds_per_second = s;
        }
        if let Some(m) = options.dome_monitor {
            c.dome_monitor = Some(m);
        }
        if let Some(p) = options.projection {
            self.dome.projection = p;
        }
    }
}

/// The settings a show starts with: the file's (unless `--no-settings`) with the flags
/// over them. Returns the file to save to, the settings, and messages for the operator
/// (a malformed file, unknown dome keys; the show prints them after its adapter line).
pub fn load_settings(options: &ShowOptions) -> (Option<PathBuf>, ShowSettings, Vec<String>) {
    let path = if options.no_settings {
        None
    } else {
        options.settings_path.clone().or_else(default_path)
    };
    let mut messages = Vec::new();
    let mut settings = match &path {
        Some(p) => {
            let (s, err) = ShowSettings::load(p);
            if let Some(e) = err {
                messages.push(e.to_string());
            }
            for key in ShowSettings::unknown_dome_keys(p) {
                let m = format!(
                    "settings file {}: unknown dome setting `{key}` ignored (saved by another \
                     version?); allowed: {}",
                    p.display(),
                    crate::render::DomeSettings::keys().join(", ")
                );
                messages.push(m);
            }
            s
        }
        None => ShowSettings::default(),
    };
    settings.apply_cli(options);
    (path, settings, messages)
}

/// Starts the thread that feeds the show: the simulation of the preset, or with
/// `--snapshots` the playback thread in its place.
pub fn spawn_source(options: &ShowOptions, settings: &ShowSettings) -> Result<SimHandle, AppError> {
    let speed = settings.console.sim_seconds_per_second;
    match &options.snapshots {
        None => {
            let mut sim_options = options.sim.clone();
            sim_options.speed = speed;
            SimHandle::spawn(options.preset.clone(), sim_options)
        }
        Some(snapshots) => spawn_playback(snapshots, speed),
    }
}

/// The snapshot playback thread in the simulation thread's place.
#[cfg(feature = "snapshots")]
fn spawn_playback(s: &super::SnapshotShowOptions, speed: f64) -> Result<SimHandle, AppError> {
    use super::snapshot_thread::{PlaybackThreadOptions, spawn_playback};
    spawn_playback(PlaybackThreadOptions {
        inputs: s.inputs.clone(),
        budget: s.max_particles,
        fallback_units: s.fallback_units.map(|[l, m, v]| crate::snapshot::Units {
            length_cm: l,
            mass_g: m,
            velocity_cm_per_s: v,
        }),
        speed,
        free_run: false,
    })
}

#[cfg(not(feature = "snapshots"))]
fn spawn_playback(_s: &super::SnapshotShowOptions, _speed: f64) -> Result<SimHandle, AppError> {
    Err(AppError::Unsupported(
        "--snapshots: this vplanet was built without the `snapshots` feature (HDF5)".into(),
    ))
}
