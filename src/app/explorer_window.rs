//! `vplanet explore`: the δ explorer's dome window. Several runs of one family
//! (`sim::ensemble`) on one dome (`render::explorer`), live.
//!
//! Threads: `vplanet-explore-sim` owns the ensemble inside its own rayon pool
//! (`sim-worker-N`: the runs stepped in turn, each step parallel) and hands each frame
//! (every run's state at the frame's time, `export::EnsembleSource`) to the window
//! through a bounded channel of one frame: it computes the next frame while the window
//! shows this one, and waits when the window has not taken it yet, so the show runs at
//! the slower of the two and no run ever gets ahead of the others. The main thread
//! places, renders and presents the newest frame each redraw. Frame `k` shows
//! simulation time `k × time_scale / 30` (30 frames per second of show).
//!
//! No console yet: Escape or Q quits.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crossbeam_channel::{Receiver, Sender, bounded};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::AppError;
use super::surface::{Gpu, WindowSurface, open_for_window};
use crate::export::{EnsembleSource, FrameData, FrameRequest, FrameSource};
use crate::render::explorer::{Explorer, ExplorerLayout};
use crate::render::{ColorQuantity, DomeRenderer, DomeSettings};
use crate::sim::ensemble::{Ensemble, RunSpec};
use crate::threads::JoinedPool;

/// Frames per second of show: frame `k` is at `k × time_scale / FRAMES_PER_S`.
const FRAMES_PER_S: f64 = 30.0;

/// What `vplanet explore` opens.
pub struct ExplorerOptions {
    /// The runs, loaded and checked.
    pub runs: Vec<RunSpec>,
    /// Where the clouds go.
    pub layout: ExplorerLayout,
    /// How they look (one camera rule for all).
    pub settings: DomeSettings,
    /// Simulation worker threads (0: one per core).
    pub sim_threads: usize,
    /// Simulation time per second of show.
    pub time_scale: f64,
    /// Window size, pixels.
    pub size_px: [u32; 2],
    /// Quit after this many presented frames (tests).
    pub exit_after_frames: Option<u64>,
}

/// The window's GPU side.
struct Screen {
    renderer: DomeRenderer,
    explorer: Explorer,
    surface: WindowSurface,
    gpu: Gpu,
}

/// The simulation thread and its ends.
struct SimThread {
    frames: Receiver<FrameData>,
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<Result<(), String>>>,
}

impl SimThread {
    /// Stops the thread (its channel end dropped, so a waiting send returns) and joins
    /// it; returns its error, if any.
    fn finish(mut self) -> Option<String> {
        self.stop.store(true, Ordering::SeqCst);
        let handle = self.handle.take();
        drop(self.frames);
        match handle.map(std::thread::JoinHandle::join) {
            Some(Ok(Err(e))) => Some(e),
            Some(Err(_)) => Some("the simulation thread panicked".into()),
            _ => None,
        }
    }
}

struct ExplorerApp {
    options: ExplorerOptions,
    sim: Option<SimThread>,
    screen: Option<Screen>,
    frame: Option<FrameData>,
    presented: u64,
    error: Option<AppError>,
}

/// Runs the explorer window until the operator quits (or `exit_after_frames`).
pub fn run(options: ExplorerOptions) -> Result<(), AppError> {
    let event_loop = EventLoop::new().map_err(|e| AppError::NoDisplay {
        reason: e.to_string(),
        export_args: "--explore --out frames --size 2048".into(),
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let sim = spawn_sim(&options)?;
    let mut app = ExplorerApp {
        options,
        sim: Some(sim),
        screen: None,
        frame: None,
        presented: 0,
        error: None,
    };
    let ran = event_loop.run_app(&mut app).map_err(|e| AppError::Window {
        context: "running the event loop",
        source: Box::new(e),
    });
    // The GPU goes before the thread is joined (it may be waiting on the channel).
    app.screen = None;
    let sim_error = app.sim.take().and_then(SimThread::finish);
    ran?;
    if let Some(e) = app.error {
        return Err(e);
    }
    match sim_error {
        Some(e) => Err(AppError::Window {
            context: "running the explorer's simulation",
            source: e.into(),
        }),
        None => Ok(()),
    }
}

fn spawn_sim(options: &ExplorerOptions) -> Result<SimThread, AppError> {
    let (tx, rx) = bounded::<FrameData>(1);
    let stop = Arc::new(AtomicBool::new(false));
    let (runs, threads, time_scale) = (
        options.runs.clone(),
        options.sim_threads,
        options.time_scale,
    );
    let flag = stop.clone();
    let handle = std::thread::Builder::new()
        .name("vplanet-explore-sim".into())
        .spawn(move || simulate(runs, threads, time_scale, &tx, &flag))
        .map_err(|_| AppError::Thread("vplanet-explore-sim"))?;
    Ok(SimThread {
        frames: rx,
        stop,
        handle: Some(handle),
    })
}

/// The simulation thread: builds the runs, then every frame advances them together to
/// its time and sends their states, until stopped or the window is gone.
fn simulate(
    runs: Vec<RunSpec>,
    threads: usize,
    time_scale: f64,
    tx: &Sender<FrameData>,
    stop: &AtomicBool,
) -> Result<(), String> {
    let pool = JoinedPool::new("sim-worker", threads, |_| {}).map_err(|e| e.to_string())?;
    pool.install(|| {
        let ensemble = Ensemble::from_runs(runs).map_err(|e| e.to_string())?;
        let mut source = EnsembleSource::from_ensemble(ensemble);
        for k in 0u64.. {
            if stop.load(Ordering::SeqCst) {
                break;
            }
            let time = k as f64 * time_scale / FRAMES_PER_S;
            source.advance_past(time).map_err(|e| chain(&e))?;
            let mut frame = FrameData {
                index: k,
                time,
                ..FrameData::default()
            };
            let request = FrameRequest {
                time,
                quantity: ColorQuantity::Density,
            };
            source.fill(request, &mut frame).map_err(|e| chain(&e))?;
            if tx.send(frame).is_err() {
                break;
            }
        }
        Ok(())
    })
}

/// An error and its causes, one after the other.
fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        out.push_str(": ");
        out.push_str(&c.to_string());
        cause = c.source();
    }
    out
}

impl ExplorerApp {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: AppError) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), AppError> {
        let [w, h] = self.options.size_px;
        let labels: Vec<String> = self
            .options
            .runs
            .iter()
            .map(|r| r.label.replace('\n', " "))
            .collect();
        let attrs = Window::default_attributes()
            .with_title(format!(
                "Virtual Planetarium — explorer: {}",
                labels.join(", ")
            ))
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| AppError::Window {
                    context: "opening the explorer window",
                    source: Box::new(e),
                })?,
        );
        let (gpu, surface, _errors) = open_for_window(event_loop, window.clone())?;
        let surface = WindowSurface::with_surface(&gpu, window, surface, true)?;
        let mut renderer = DomeRenderer::new(&gpu.device, &gpu.queue, surface.config.format)?;
        renderer.set_settings(self.options.settings.clone())?;
        self.screen = Some(Screen {
            renderer,
            explorer: Explorer::new(self.options.layout),
            surface,
            gpu,
        });
        Ok(())
    }

    /// Takes the newest frame, places and draws it, presents.
    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<(), AppError> {
        let mut newest = None;
        if let Some(sim) = &self.sim {
            while let Ok(f) = sim.frames.try_recv() {
                newest = Some(f);
            }
        }
        let Some(screen) = self.screen.as_mut() else {
            return Ok(());
        };
        if let Some(frame) = newest {
            let particles = frame.particle_set();
            screen.explorer.upload(
                &mut screen.renderer,
                &screen.gpu.device,
                &screen.gpu.queue,
                &particles,
                &frame.clouds,
                frame.box_size,
            )?;
            self.frame = Some(frame);
        }
        if self.frame.is_none() {
            return Ok(());
        }
        let Some(texture) = screen.surface.acquire(&screen.gpu) else {
            return Ok(());
        };
        let view = texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let size = screen.surface.size_px();
        screen
            .renderer
            .render(&screen.gpu.device, &screen.gpu.queue, &view, size)?;
        screen.surface.window.pre_present_notify();
        screen.gpu.queue.present(texture);
        self.presented += 1;
        if self
            .options
            .exit_after_frames
            .is_some_and(|n| self.presented >= n)
        {
            event_loop.exit();
        }
        Ok(())
    }
}

impl ApplicationHandler for ExplorerApp {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.screen.is_some() || self.error.is_some() {
            return;
        }
        if let Err(e) = self.open(event_loop) {
            self.fail(event_loop, e);
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::KeyboardInput { event, .. } if event.state.is_pressed() => {
                let quit = match &event.logical_key {
                    Key::Named(NamedKey::Escape) => true,
                    Key::Character(c) => c.eq_ignore_ascii_case("q"),
                    _ => false,
                };
                if quit {
                    event_loop.exit();
                }
            }
            WindowEvent::Resized(size) => {
                if let Some(s) = self.screen.as_mut() {
                    s.surface.resize(&s.gpu, size);
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(s) = &self.screen {
            s.surface.window.request_redraw();
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.screen = None;
    }
}
