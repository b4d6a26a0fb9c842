//! The HTTP server (axum on a single-threaded tokio runtime, thread `vplanet-web`):
//! the page, the status, the event stream, the preview and the actions, every request
//! through one gate (the `Host` check of a loopback remote, the token).

use std::convert::Infallible;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::Router;
use axum::body::{Body, Bytes};
use axum::extract::{Path, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, Uri, header};
use axum::middleware::{self, Next};
use axum::response::sse::{Event, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde_json::json;

use super::preview::PreviewBoard;
use super::{
    ApiError, BODY_LIMIT, EVENT_PERIOD_MS, MAX_EVENT_CLIENTS, REPLY_TIMEOUT_MS, WebAccess,
    WebCounters, WebRequest, WebStatus, parse_action,
};

/// The page, embedded (the editable copy is `assets/web/index.html`).
const PAGE: &str = include_str!("../../assets/web/index.html");
/// How long the server waits for open connections once told to stop, ms.
const STOP_GRACE_MS: u64 = 1000;

/// What the server's handlers share with the show's [`super::WebLink`].
pub(super) struct Shared {
    pub access: WebAccess,
    pub counters: WebCounters,
    /// The status as the frame loop published it last.
    pub status: Mutex<WebStatus>,
    pub preview: PreviewBoard,
    /// When a preview was last asked for (a page shows it).
    pub preview_asked: Mutex<Option<Instant>>,
    /// Pages with an open event stream.
    pub clients: AtomicUsize,
    pub commands: crossbeam_channel::Sender<WebRequest>,
    /// The show is ending: event streams close, actions are refused.
    pub stopping: AtomicBool,
}

impl Shared {
    /// The published status with the server's counts, clients and preview number.
    pub fn current_status(&self) -> WebStatus {
        let mut s = self.status.lock().map(|s| s.clone()).unwrap_or_default();
        let n = self.counters.snapshot();
        s.commands = super::CommandCounts {
            accepted: n.accepted,
            applied: n.applied,
            refused: n.refused,
            dropped: n.dropped_full,
            unauthorized: n.unauthorized,
            last_error: n.last_error,
        };
        s.clients = self.clients.load(Ordering::Relaxed);
        s.preview = self.preview.lock().map_or(0, |p| p.seq);
        s
    }
}

/// Starts the thread `vplanet-web` serving on `listener` until `stop` turns true.
pub(super) fn spawn(
    listener: std::net::TcpListener,
    shared: Arc<Shared>,
    stop: tokio::sync::watch::Receiver<bool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    listener.set_nonblocking(true)?;
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    std::thread::Builder::new()
        .name("vplanet-web".into())
        .spawn(move || runtime.block_on(serve(listener, shared, stop)))
}

async fn serve(
    listener: std::net::TcpListener,
    shared: Arc<Shared>,
    stop: tokio::sync::watch::Receiver<bool>,
) {
    let listener = match tokio::net::TcpListener::from_std(listener) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("vplanet show: web remote stopped: {e}");
            return;
        }
    };
    let stopped = |mut rx: tokio::sync::watch::Receiver<bool>| async move {
        let _ = rx.wait_for(|s| *s).await;
    };
    let server = axum::serve(listener, router(shared))
        .with_graceful_shutdown(stopped(stop.clone()))
        .into_future();
    // Open connections get a grace period once the stop comes; then they are dropped.
    let deadline = async move {
        stopped(stop).await;
        tokio::time::sleep(Duration::from_millis(STOP_GRACE_MS)).await;
    };
    futures_util::future::select(Box::pin(server), Box::pin(deadline)).await;
}

fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/", get(page))
        .route("/index.html", get(page))
        .route("/api/status", get(status))
        .route("/api/events", get(events))
        .route("/api/preview.png", get(preview))
        .route("/api/{*action}", post(command))
        .fallback(not_found)
        .layer(middleware::from_fn_with_state(shared.clone(), gate))
        .with_state(shared)
}

/// Counts every request; refuses a loopback remote's foreign `Host` (403) and a
/// missing or wrong token (401).
async fn gate(State(s): State<Arc<Shared>>, req: Request, next: Next) -> Response {
    WebCounters::count(&s.counters.requests);
    let headers = req.headers();
    let text = |name| {
        headers
            .get(name)
            .and_then(|v: &HeaderValue| v.to_str().ok())
    };
    let host = text(header::HOST);
    if !s.access.host_allowed(host) {
        return refuse(&s, ApiError::ForbiddenHost(host.unwrap_or_default().into()));
    }
    if !s
        .access
        .allows(text(header::AUTHORIZATION), req.uri().query())
    {
        let mut r = refuse(&s, ApiError::Unauthorized);
        r.headers_mut().insert(
            header::WWW_AUTHENTICATE,
            HeaderValue::from_static("Bearer realm=\"vplanet\""),
        );
        return r;
    }
    next.run(req).await
}

/// Counts `e` and answers it.
fn refuse(s: &Shared, e: ApiError) -> Response {
    s.counters.refuse(&e);
    answer_error(&e)
}

/// Answers `e` (its status, its JSON body) without counting it.
fn answer_error(e: &ApiError) -> Response {
    let status = StatusCode::from_u16(e.status()).unwrap_or(StatusCode::BAD_REQUEST);
    (status, no_store(), axum::Json(e.body())).into_response()
}

fn no_store() -> [(header::HeaderName, &'static str); 1] {
    [(header::CACHE_CONTROL, "no-store")]
}

async fn page() -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        PAGE,
    )
        .into_response()
}

async fn status(State(s): State<Arc<Shared>>) -> Response {
    (no_store(), axum::Json(s.current_status())).into_response()
}

async fn not_found(State(s): State<Arc<Shared>>, uri: Uri) -> Response {
    refuse(&s, ApiError::NotFound(uri.path().into()))
}

async fn preview(State(s): State<Arc<Shared>>) -> Response {
    if let Ok(mut at) = s.preview_asked.lock() {
        *at = Some(Instant::now());
    }
    let png = s
        .preview
        .lock()
        .ok()
        .filter(|p| p.seq > 0)
        .map(|p| p.png.clone());
    match png {
        Some(png) => (
            [
                (header::CONTENT_TYPE, "image/png"),
                (header::CACHE_CONTROL, "no-store"),
            ],
            Bytes::from(png.as_ref().clone()),
        )
            .into_response(),
        // Not counted: the first preview comes within a second of being asked for.
        None => answer_error(&ApiError::NotFound(
            "/api/preview.png: no preview yet (one comes within a second)".into(),
        )),
    }
}

/// A page's event stream: the status every [`EVENT_PERIOD_MS`] ms, as `status` events.
async fn events(State(s): State<Arc<Shared>>) -> Response {
    let Some(guard) = Client::join(s.clone()) else {
        return refuse(&s, ApiError::TooManyClients);
    };
    let mut interval = tokio::time::interval(Duration::from_millis(EVENT_PERIOD_MS));
    interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let stream = futures_util::stream::unfold((guard, interval), |(guard, mut interval)| async {
        interval.tick().await;
        if guard.0.stopping.load(Ordering::Relaxed) {
            return None;
        }
        let data = serde_json::to_string(&guard.0.current_status()).unwrap_or_default();
        let event = Event::default().event("status").data(data);
        Some((Ok::<_, Infallible>(event), (guard, interval)))
    });
    Sse::new(stream).into_response()
}

/// One page with an open event stream, counted while its stream lives.
struct Client(Arc<Shared>);

impl Client {
    fn join(s: Arc<Shared>) -> Option<Self> {
        s.clients
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| {
                (n < MAX_EVENT_CLIENTS).then_some(n + 1)
            })
            .ok()
            .map(|_| Self(s))
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        self.0.clients.fetch_sub(1, Ordering::Relaxed);
    }
}

/// `POST /api/<action>`.
async fn command(
    State(s): State<Arc<Shared>>,
    Path(action): Path<String>,
    headers: HeaderMap,
    body: Body,
) -> Response {
    match carry_out(&s, &action, &headers, body).await {
        Ok(r) => r,
        // The show's own refusals are counted where they are made (the frame loop).
        Err(e @ ApiError::Refused { .. }) => answer_error(&e),
        Err(e) => refuse(&s, e),
    }
}

/// Checks the request, hands the command to the frame loop and waits for its verdict.
async fn carry_out(
    s: &Shared,
    action: &str,
    headers: &HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default();
    // A JSON content type makes a browser ask first (CORS preflight) before a page of
    // another origin may post: the server never allows it, so no page elsewhere can.
    if !content_type
        .to_ascii_lowercase()
        .starts_with("application/json")
    {
        return Err(ApiError::ContentType(content_type.into()));
    }
    let too_large = ApiError::TooLarge { limit: BODY_LIMIT };
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > BODY_LIMIT as u64) {
        return Err(too_large);
    }
    let bytes = axum::body::to_bytes(body, BODY_LIMIT)
        .await
        .map_err(|_| too_large)?;
    let command = parse_action(action, &bytes)?;
    if s.stopping.load(Ordering::Relaxed) {
        return Err(ApiError::Gone);
    }
    let (reply, verdict) = tokio::sync::oneshot::channel();
    let request = WebRequest {
        action: action.into(),
        command,
        reply,
    };
    match s.commands.try_send(request) {
        Ok(()) => WebCounters::count(&s.counters.accepted),
        Err(crossbeam_channel::TrySendError::Full(_)) => return Err(ApiError::Full),
        Err(crossbeam_channel::TrySendError::Disconnected(_)) => return Err(ApiError::Gone),
    }
    let wait = Duration::from_millis(REPLY_TIMEOUT_MS);
    match tokio::time::timeout(wait, verdict).await {
        Ok(Ok(Ok(()))) => Ok((
            no_store(),
            axum::Json(json!({ "applied": true, "action": action })),
        )
            .into_response()),
        Ok(Ok(Err(r))) => Err(ApiError::refused(action, &r)),
        Ok(Err(_)) => Err(ApiError::Gone),
        // Still queued: carried out when the frame loop drains it.
        Err(_) => Ok((
            StatusCode::ACCEPTED,
            no_store(),
            axum::Json(json!({ "queued": true, "action": action })),
        )
            .into_response()),
    }
}
