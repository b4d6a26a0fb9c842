//! What the live show holds of the web remote ([`WebLink`]): the server thread, the
//! receiving end of its bounded command channel (drained once per frame), the status
//! it answers from and the preview encoder.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::preview::{Preview, spawn_encoder};
use super::server::{Shared, spawn};
use super::{
    ApiError, CHANNEL_DEPTH, PreviewFrame, WebAccess, WebCounters, WebCounts, WebError, WebStatus,
};
use crate::osc::{OscCommand, OscRejection};

/// How long after the last preview request (or while any page is connected) the frame
/// loop keeps reading the dome back.
const PREVIEW_INTEREST: Duration = Duration::from_secs(5);

/// One command from the network, waiting for the frame loop's verdict.
#[derive(Debug)]
pub struct WebRequest {
    /// The action as named in the request (`delta`, `show/go`, ...).
    pub action: String,
    /// The command, range-checked.
    pub command: OscCommand,
    /// Where the verdict goes (the request waits for it).
    pub(super) reply: tokio::sync::oneshot::Sender<Result<(), OscRejection>>,
}

/// The show's side of the web remote. Dropping it stops the server (open connections
/// get a second) and joins its threads.
pub struct WebLink {
    shared: Arc<Shared>,
    commands: crossbeam_channel::Receiver<WebRequest>,
    local: SocketAddr,
    stop: tokio::sync::watch::Sender<bool>,
    server: Option<std::thread::JoinHandle<()>>,
    /// Frames to the encoder (bounded(1)); `None` once stopping.
    frames: Option<crossbeam_channel::Sender<PreviewFrame>>,
    encoder: Option<std::thread::JoinHandle<()>>,
    published: u64,
}

impl WebLink {
    /// Binds `address` and starts the server thread (`vplanet-web`) with a command
    /// channel of [`CHANNEL_DEPTH`], and the preview encoder (`vplanet-web-preview`).
    pub fn start(address: SocketAddr, access: WebAccess) -> Result<Self, WebError> {
        let listener = std::net::TcpListener::bind(address)
            .map_err(|source| WebError::Bind { address, source })?;
        let local = listener
            .local_addr()
            .map_err(|source| WebError::Bind { address, source })?;
        let (tx, commands) = crossbeam_channel::bounded(CHANNEL_DEPTH);
        let preview = Arc::new(Mutex::new(Preview::default()));
        let (frames, frames_rx) = crossbeam_channel::bounded(1);
        let encoder =
            spawn_encoder(frames_rx, preview.clone()).map_err(|source| WebError::Start {
                what: "the preview encoder",
                source,
            })?;
        let shared = Arc::new(Shared {
            access,
            counters: WebCounters::default(),
            status: Mutex::new(WebStatus::default()),
            preview,
            preview_asked: Mutex::new(None),
            clients: AtomicUsize::new(0),
            commands: tx,
            stopping: AtomicBool::new(false),
        });
        let (stop, stop_rx) = tokio::sync::watch::channel(false);
        let server =
            spawn(listener, shared.clone(), stop_rx).map_err(|source| WebError::Start {
                what: "the server thread",
                source,
            })?;
        Ok(Self {
            shared,
            commands,
            local,
            stop,
            server: Some(server),
            frames: Some(frames),
            encoder: Some(encoder),
            published: 0,
        })
    }

    /// The commands received since the last call (never waits). The caller carries
    /// out (or refuses) each and hands the verdict to [`WebLink::finish`].
    pub fn drain(&self) -> Vec<WebRequest> {
        self.commands.try_iter().collect()
    }

    /// Counts the verdict on `request` and answers its client.
    pub fn finish(&self, request: WebRequest, verdict: Result<(), OscRejection>) {
        let c = &self.shared.counters;
        match &verdict {
            Ok(()) => WebCounters::count(&c.applied),
            Err(r) => c.refuse(&ApiError::refused(&request.action, r)),
        }
        // A client that stopped waiting (202, or gone) needs no answer.
        let _ = request.reply.send(verdict);
    }

    /// Replaces what the status and the event streams answer.
    pub fn publish(&mut self, status: WebStatus) {
        self.published += 1;
        let status = WebStatus {
            seq: self.published,
            ..status
        };
        if let Ok(mut s) = self.shared.status.lock() {
            *s = status;
        }
    }

    /// Whether anyone watches the preview: a page is connected, or a preview was asked
    /// for in the last [`PREVIEW_INTEREST`].
    pub fn preview_wanted(&self) -> bool {
        self.clients() > 0
            || self
                .shared
                .preview_asked
                .lock()
                .ok()
                .and_then(|t| *t)
                .is_some_and(|t| t.elapsed() < PREVIEW_INTEREST)
    }

    /// Hands a dome image to the encoder; dropped when it is still busy.
    pub fn offer_preview(&self, frame: PreviewFrame) {
        if let Some(f) = &self.frames {
            let _ = f.try_send(frame);
        }
    }

    /// Pages with an open event stream now.
    pub fn clients(&self) -> usize {
        self.shared.clients.load(Ordering::Relaxed)
    }

    /// The server's counts.
    pub fn counts(&self) -> WebCounts {
        self.shared.counters.snapshot()
    }

    /// The token every request must carry, if any.
    pub fn token(&self) -> Option<&str> {
        self.shared.access.token()
    }

    /// The address bound (port 0 picks a free one).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }
}

impl Drop for WebLink {
    fn drop(&mut self) {
        self.shared.stopping.store(true, Ordering::Relaxed);
        let _ = self.stop.send(true);
        // Requests still queued are answered "the show is ending" (their verdict
        // channel closes), so the server's connections end at once.
        drop(self.drain());
        if let Some(t) = self.server.take() {
            let _ = t.join();
        }
        drop(self.frames.take());
        if let Some(t) = self.encoder.take() {
            let _ = t.join();
        }
    }
}
