//! Errors of the live show.

/// Everything that can stop the live show from starting or running.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// No display server to open windows on.
    #[error(
        "no display to open the show windows on ({reason}).\n\
         The live show needs a desktop session (X11 or Wayland). Without one, render the \
         show to a PNG sequence instead, e.g.\n  \
         vplanet export {export_args}\n\
         or run under a virtual display: xvfb-run -a vplanet show --windowed"
    )]
    NoDisplay {
        /// Why no display was found (the environment or winit's message).
        reason: String,
        /// The `vplanet export` arguments that render the same show.
        export_args: String,
    },
    /// The windowing system (or a window's surface) failed.
    #[error("window system: {context}: {source}")]
    Window {
        /// What the show was doing.
        context: &'static str,
        /// The cause (winit's or wgpu's error).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The GPU could not be opened or failed.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// The preset could not be loaded.
    #[error(transparent)]
    Config(#[from] crate::sim::ConfigError),
    /// The GPU reported errors while the show ran (the dome output may have been
    /// black or wrong).
    #[error(
        "the GPU reported {count} error(s) during the show; the dome output may have been \
         black or wrong. Last: {last}. `vplanet adapters` lists what runs on which adapter"
    )]
    GpuErrors {
        /// How many.
        count: u64,
        /// The last one's message.
        last: String,
    },
    /// A feature this build lacks was asked for.
    #[error("{0}")]
    Unsupported(String),
    /// A thread could not be started.
    #[error("could not start the {0} thread")]
    Thread(&'static str),
    /// The quit-signal handlers could not be installed.
    #[error("installing the handler for signal {signal}")]
    Signals {
        /// The signal number.
        signal: i32,
        /// What the system reported.
        #[source]
        source: std::io::Error,
    },
    /// Writing a screenshot or the frame log failed.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: std::path::PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The OSC listener could not be started (`--osc`).
    #[error(transparent)]
    Osc(#[from] crate::osc::OscError),
    /// The web remote could not be started (`--web`).
    #[error(transparent)]
    Web(#[from] crate::web::WebError),
    /// The receiver of a chased clock could not be started (`--chase`).
    #[error("{0}")]
    Timecode(String),
    /// Writing a screenshot failed (encoding or the atomic write).
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
}
