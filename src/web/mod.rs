//! The web remote (`vplanet show --web`): one touch page embedded in the binary
//! (`assets/web/index.html`) and a JSON API under `/api/`, served over HTTP/1.1 by axum
//! on one named thread (`vplanet-web`, a single-threaded tokio runtime). The API is in
//! `docs/web.md`.
//!
//! Every action is an OSC command ([`crate::osc::OscCommand`]): the JSON body is turned
//! into the arguments of the matching `/vplanet/...` message and parsed by
//! [`crate::osc::parse_message`], so the web, OSC and the console's widgets share one
//! set of range checks. Commands go to the show through a bounded channel
//! ([`CHANNEL_DEPTH`]; full: refused with 503 and counted), drained once per frame into
//! `Console::apply_remote`; each request waits (at most [`REPLY_TIMEOUT_MS`]) for the
//! frame loop's verdict and answers with it.
//!
//! Depends on the OSC command vocabulary, the renderer's settings table and the
//! simulation's presets; no window, no UI: the app owns a [`WebLink`].

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

mod access;
mod api;
mod link;
mod preview;
mod server;
mod status;

pub use access::{
    AccessError, DEFAULT_ADDRESS, MIN_TOKEN_LEN, WebAccess, generate_token, parse_web_address,
};
pub use api::{ACTIONS, ApiError, Arg, Kind, action_args, parse_action};
pub use link::{WebLink, WebRequest};
pub use preview::{PREVIEW_MAX_PX, PreviewFrame, downscale};
pub use status::{CommandCounts, Cue, ShowStatus, WebStatus};

/// Longest request body, bytes; a longer one is refused with 413 before it is read.
pub const BODY_LIMIT: usize = 16 * 1024;
/// Depth of the command channel to the frame loop.
pub const CHANNEL_DEPTH: usize = 64;
/// How long a request waits for the frame loop to carry out its command, ms; past it
/// the answer is 202 (queued: it is carried out when the frame loop drains it).
pub const REPLY_TIMEOUT_MS: u64 = 2000;
/// Period of the status events pushed to each page, ms (10 a second).
pub const EVENT_PERIOD_MS: u64 = 100;
/// Most pages with an open event stream at once; one more is refused with 503.
pub const MAX_EVENT_CLIENTS: usize = 32;
/// Period of the dome preview while anyone watches, ms.
pub const PREVIEW_PERIOD_MS: u64 = 1000;

/// Errors starting the web remote.
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// The address could not be bound.
    #[error("web remote: cannot listen on {address}: {source}")]
    Bind {
        /// The address.
        address: std::net::SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A thread or the runtime could not be started.
    #[error("web remote: cannot start {what}: {source}")]
    Start {
        /// The thread or runtime.
        what: &'static str,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// Counts of what the server received and what became of it (read with
/// [`WebCounters::snapshot`]).
#[derive(Debug, Default)]
pub struct WebCounters {
    requests: AtomicU64,
    unauthorized: AtomicU64,
    forbidden_host: AtomicU64,
    too_large: AtomicU64,
    bad_request: AtomicU64,
    out_of_range: AtomicU64,
    accepted: AtomicU64,
    dropped_full: AtomicU64,
    applied: AtomicU64,
    refused: AtomicU64,
    last_error: Mutex<Option<String>>,
}

/// A copy of the counters.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct WebCounts {
    /// HTTP requests received (all of them, refused ones too).
    pub requests: u64,
    /// Refused for a missing or wrong token (401).
    pub unauthorized: u64,
    /// Refused for a `Host` other than the loopback names on a loopback bind (403).
    pub forbidden_host: u64,
    /// Bodies over [`BODY_LIMIT`] (413).
    pub too_large: u64,
    /// Malformed requests: not JSON, unknown action or field, wrong type (400, 404, 415).
    pub bad_request: u64,
    /// Values outside their range (422).
    pub out_of_range: u64,
    /// Commands handed to the frame loop.
    pub accepted: u64,
    /// Commands refused because the channel was full (503).
    pub dropped_full: u64,
    /// Commands the frame loop carried out.
    pub applied: u64,
    /// Commands the frame loop refused (no show loaded, a cue past the last key,
    /// parameters while playing snapshots).
    pub refused: u64,
    /// The last refusal of any kind, in words.
    pub last_error: Option<String>,
}

impl WebCounters {
    /// A copy of the counts.
    pub fn snapshot(&self) -> WebCounts {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        WebCounts {
            requests: g(&self.requests),
            unauthorized: g(&self.unauthorized),
            forbidden_host: g(&self.forbidden_host),
            too_large: g(&self.too_large),
            bad_request: g(&self.bad_request),
            out_of_range: g(&self.out_of_range),
            accepted: g(&self.accepted),
            dropped_full: g(&self.dropped_full),
            applied: g(&self.applied),
            refused: g(&self.refused),
            last_error: self.last_error.lock().ok().and_then(|e| e.clone()),
        }
    }

    /// Counts a refused request by its kind and keeps it as the last error.
    pub fn refuse(&self, e: &ApiError) {
        let c = match e {
            ApiError::Unauthorized => &self.unauthorized,
            ApiError::ForbiddenHost(_) => &self.forbidden_host,
            ApiError::TooLarge { .. } => &self.too_large,
            ApiError::OutOfRange { .. } => &self.out_of_range,
            ApiError::Full => &self.dropped_full,
            ApiError::Refused { .. } => &self.refused,
            ApiError::Gone => return,
            _ => &self.bad_request,
        };
        c.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut last) = self.last_error.lock() {
            *last = Some(e.to_string());
        }
    }

    fn count(counter: &AtomicU64) {
        counter.fetch_add(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests;
