//! Feedback for show-control systems: the show's state sent as OSC messages to every
//! subscriber on every change and at least every [`FEEDBACK_PERIOD_MS`], from the
//! thread `vplanet-osc-feedback`, through the listener's own socket (so replies come
//! from the port a controller sends to).
//!
//! Subscribers are the `--osc-feedback HOST:PORT` addresses (for the whole show) and
//! whoever sends `/vplanet/subscribe [port]` (for [`SUBSCRIPTION_TTL_S`] seconds,
//! renewed by subscribing again; `/vplanet/unsubscribe [port]` ends it early), at most
//! [`MAX_SUBSCRIBERS`] in all.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rosc::{OscMessage, OscPacket, OscType};

use super::{OscRejection, OscStatus, StatusBoard};

/// Most subscribers at once (fixed and by request): each costs a dozen packets per
/// frame, and a theatre has a few controllers, not dozens.
pub const MAX_SUBSCRIBERS: usize = 8;
/// How long a `/vplanet/subscribe` lasts unless renewed, seconds. A controller renews
/// by sending it again (Companion and QLab can repeat a message on a timer); one that
/// goes away stops costing packets within a minute.
pub const SUBSCRIPTION_TTL_S: u64 = 60;
/// The longest time between two state updates, milliseconds (20 per second: twice the
/// 10 a controller's live panel needs, with room for a busy frame loop).
pub const FEEDBACK_PERIOD_MS: u64 = 50;

#[derive(Clone, Copy, Debug)]
struct Subscriber {
    addr: SocketAddr,
    /// `None`: for the whole show (`--osc-feedback`).
    expires: Option<Instant>,
}

/// The subscribers, shared by the listener (which adds them) and the feedback thread.
#[derive(Debug, Default)]
pub struct Subscribers {
    list: Mutex<Vec<Subscriber>>,
}

impl Subscribers {
    /// Adds an address for the whole show (`--osc-feedback`).
    pub fn add_fixed(&self, addr: SocketAddr) -> Result<(), OscRejection> {
        self.insert(addr, None)
    }

    /// Subscribes (or renews) `addr` until `now + SUBSCRIPTION_TTL_S`.
    pub fn subscribe(&self, addr: SocketAddr, now: Instant) -> Result<(), OscRejection> {
        self.insert(addr, Some(now + Duration::from_secs(SUBSCRIPTION_TTL_S)))
    }

    fn insert(&self, addr: SocketAddr, expires: Option<Instant>) -> Result<(), OscRejection> {
        let Ok(mut list) = self.list.lock() else {
            return Ok(());
        };
        if let Some(s) = list.iter_mut().find(|s| s.addr == addr) {
            // A fixed subscriber stays fixed.
            if s.expires.is_some() {
                s.expires = expires;
            }
            return Ok(());
        }
        if list.len() >= MAX_SUBSCRIBERS {
            return Err(OscRejection::OutOfRange {
                address: "/vplanet/subscribe".into(),
                reason: format!("{MAX_SUBSCRIBERS} subscribers already (the most allowed)"),
            });
        }
        list.push(Subscriber { addr, expires });
        Ok(())
    }

    /// Ends the subscription of `addr` (a fixed one stays).
    pub fn unsubscribe(&self, addr: SocketAddr) {
        if let Ok(mut list) = self.list.lock() {
            list.retain(|s| s.addr != addr || s.expires.is_none());
        }
    }

    /// The subscribers still live at `now` (the expired ones are dropped).
    pub fn live(&self, now: Instant) -> Vec<SocketAddr> {
        let Ok(mut list) = self.list.lock() else {
            return Vec::new();
        };
        list.retain(|s| s.expires.is_none_or(|t| t > now));
        list.iter().map(|s| s.addr).collect()
    }

    /// How many there are (expired ones included until the next send).
    pub fn count(&self) -> usize {
        self.list.lock().map_or(0, |l| l.len())
    }
}

/// The state messages of one update (docs/osc.md, "Feedback"), in this order:
/// `/vplanet/state/seq i` (counts updates), `applied i` (commands carried out, as in
/// the status reply), `show_time f` (−1 without a show), `cue i`
/// (−1 before the first key or without a show), `cue_name s`, `sim_time f`,
/// `paused i`, `fade f`, `preset s`, `delta f`, `temperature f`, `fps f`,
/// `freeze_range i`, `view s` (last: a receiver can take it as the update's end).
pub fn state_messages(s: &OscStatus, seq: u64) -> Vec<OscMessage> {
    let msg = |name: &str, arg: OscType| OscMessage {
        addr: format!("/vplanet/state/{name}"),
        args: vec![arg],
    };
    let int = |v: i64| OscType::Int(i32::try_from(v).unwrap_or(i32::MAX));
    vec![
        msg("seq", int(seq as i64)),
        msg("applied", int(s.commands_applied as i64)),
        msg("show_time", OscType::Float(s.show_time_s.unwrap_or(-1.0))),
        msg("cue", int(s.cue.map_or(-1, i64::from))),
        msg("cue_name", OscType::String(s.cue_name.clone())),
        msg("sim_time", OscType::Float(s.sim_time)),
        msg("paused", int(i64::from(s.paused))),
        msg("fade", OscType::Float(s.fade)),
        msg("preset", OscType::String(s.preset.clone())),
        msg("delta", OscType::Float(s.delta as f32)),
        msg("temperature", OscType::Float(s.temperature as f32)),
        msg("fps", OscType::Float(s.fps)),
        msg("freeze_range", int(i64::from(s.freeze_range))),
        msg("view", OscType::String(s.view.clone())),
    ]
}

/// The feedback thread; dropping it stops and joins the thread.
pub(super) struct Feedback {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Feedback {
    /// Starts `vplanet-osc-feedback`: it sends the board's state to every live
    /// subscriber when `changed` signals a new state that differs from the last one
    /// sent, and at least every [`FEEDBACK_PERIOD_MS`].
    pub(super) fn spawn(
        socket: UdpSocket,
        board: StatusBoard,
        subscribers: Arc<Subscribers>,
        changed: crossbeam_channel::Receiver<()>,
    ) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::Builder::new()
            .name("vplanet-osc-feedback".into())
            .spawn(move || send_loop(&socket, &board, &subscribers, &changed, &s))?;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Feedback {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn send_loop(
    socket: &UdpSocket,
    board: &StatusBoard,
    subscribers: &Subscribers,
    changed: &crossbeam_channel::Receiver<()>,
    stop: &AtomicBool,
) {
    let period = Duration::from_millis(FEEDBACK_PERIOD_MS);
    let mut last: Option<(Instant, OscStatus)> = None;
    let mut seq = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let wait = last.as_ref().map_or(Duration::ZERO, |(at, _)| {
            period.saturating_sub(at.elapsed())
        });
        // A new state (or the app gone: then only the period paces the loop).
        let signalled = match changed.recv_timeout(wait) {
            Ok(()) => true,
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => false,
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => {
                std::thread::sleep(wait.min(period));
                false
            }
        };
        let state = board.lock().map(|s| s.clone()).unwrap_or_default();
        let due = last
            .as_ref()
            .is_none_or(|(at, sent)| at.elapsed() >= period || (signalled && *sent != state));
        if !due {
            continue;
        }
        let now = Instant::now();
        let targets = subscribers.live(now);
        if !targets.is_empty() {
            let packets: Vec<Vec<u8>> = state_messages(&state, seq)
                .into_iter()
                .filter_map(|m| rosc::encoder::encode(&OscPacket::Message(m)).ok())
                .collect();
            for to in &targets {
                for p in &packets {
                    // A subscriber that is gone is not an error of the show.
                    let _ = socket.send_to(p, to);
                }
            }
            seq += 1;
        }
        last = Some((now, state));
    }
}
