//! What the console and the window layer hand each other: the window's requests
//! ([`WindowAction`]), the simulation's last report ([`SimStatus`]), the window's
//! measurements ([`FrameStats`], with the GPU error banner) and the per-frame bundle
//! ([`WindowState`]).

use crate::protocol::StepStats;
use crate::sim::Preset;

use super::{ExportRequest, ExportStatus, OscPanel, WebPanel};

/// What the console asks of the window layer.
#[derive(Clone, Debug, PartialEq)]
pub enum WindowAction {
    /// Toggle the dome window between fullscreen (on the chosen monitor) and windowed.
    ToggleDomeFullscreen,
    /// Put the dome fullscreen on this monitor (`None`: windowed).
    SetDomeMonitor(Option<usize>),
    /// Open the dome window again after it was closed.
    OpenDomeWindow,
    /// The rendered-particle budget changed: resample the current state.
    BudgetChanged,
    /// Record a PNG sequence (the export panel's Record button).
    StartExport(Box<ExportRequest>),
    /// Stop the running export after the frames in flight.
    CancelExport,
    /// Quit the show (confirmed).
    Quit,
}

/// What the simulation reported last.
#[derive(Clone, Debug, Default)]
pub struct SimStatus {
    /// Current run.
    pub generation: u64,
    /// Initial conditions are being generated.
    pub generating: bool,
    /// The preset of the current run (the explorer: its first run's).
    pub running: Option<Preset>,
    /// The explorer's runs by label, when it runs (empty: one run).
    pub exploring: Vec<String>,
    /// Simulation time of the newest state.
    pub time: f64,
    /// Steps of the newest state.
    pub step: u64,
    /// Particles in the run.
    pub particles: usize,
    /// Grid cells per axis.
    pub grid: [usize; 3],
    /// Timings of the newest state.
    pub stats: StepStats,
    /// Wall time of the last generation, ms.
    pub generate_ms: f64,
    /// Last error of the simulation.
    pub error: Option<String>,
    /// Whether the simulation confirmed a pause.
    pub paused: bool,
}

/// Measurements of the window layer, shown in the console (the window's own record,
/// handed to the console every frame with [`super::Console::set_window_state`]).
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    /// Render loop frame time, ms (smoothed).
    pub frame_ms: f64,
    /// Dome render (upload + draw) time, ms (smoothed).
    pub dome_ms: f64,
    /// Displayed simulation time.
    pub display_time: f64,
    /// Particles drawn.
    pub drawn_particles: usize,
    /// Dome image size, pixels.
    pub dome_size_px: [u32; 2],
    /// Adapter name and backend.
    pub adapter: String,
    /// Whether the adapter is a software rasteriser.
    pub software: bool,
    /// Uncaptured GPU errors (validation, out of memory) since the show started.
    pub gpu_errors: u64,
    /// The last GPU error's message.
    pub last_gpu_error: Option<String>,
    /// The frame in which the error count last grew.
    pub gpu_error_frame: u64,
    /// The current frame's number.
    pub frame_index: u64,
    /// Monitor names (for the dome monitor picker).
    pub monitors: Vec<String>,
    /// Whether the dome window is open.
    pub dome_open: bool,
}

/// What the window layer hands the console every frame.
#[derive(Clone, Debug, Default)]
pub struct WindowState {
    /// Its measurements.
    pub frame: FrameStats,
    /// The dome image registered with the egui renderer (`None` in tests).
    pub preview: Option<egui::TextureId>,
    /// The running or last export.
    pub export: ExportStatus,
    /// The OSC listener (`vplanet show --osc`), `None` without.
    pub osc: Option<OscPanel>,
    /// The web remote (`vplanet show --web`), `None` without.
    pub web: Option<WebPanel>,
    /// The chased clock's receiver (`--chase artnet|mtc`): where it listens and its
    /// counts; `None` without.
    pub timecode: Option<(String, crate::osc::timecode::TimecodeCounts)>,
}

/// The console's banner for GPU errors: how many, the dome output's state (failing now,
/// or how many frames since the last error) and the last message.
pub fn gpu_error_banner(f: &FrameStats) -> String {
    let since = f.frame_index.saturating_sub(f.gpu_error_frame);
    let state = if since <= 1 {
        "dome output: FAILING (errors this frame; it may be black)".to_string()
    } else {
        format!("dome output: no new error for {since} frames")
    };
    format!(
        "GPU errors: {} — {state} — last: {}",
        f.gpu_errors,
        f.last_gpu_error.as_deref().unwrap_or("?")
    )
}
