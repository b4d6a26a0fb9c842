//! The OSC listener thread: binds the UDP socket, receives packets, hands typed commands
//! to the app through the bounded channel and answers status requests.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use rosc::{OscMessage, OscPacket};

use super::{
    OscCommand, OscCounters, OscCounts, OscRejection, POLL_MS, StatusBoard, Subscribers,
    is_status_request, parse_message, status_message, subscription_request,
};

/// The listener: a named thread bound to a UDP socket. Dropping it stops and joins the
/// thread (within `POLL_MS` ms).
pub struct OscListener {
    local: SocketAddr,
    /// A handle on the socket for sending (the feedback thread's).
    socket: UdpSocket,
    counters: Arc<OscCounters>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// Errors starting the listener.
#[derive(Debug, thiserror::Error)]
pub enum OscError {
    /// The address could not be bound.
    #[error("OSC: cannot listen on {address}: {source}")]
    Bind {
        /// The address.
        address: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An `--osc-feedback` address refused.
    #[error("--osc-feedback: {0}")]
    Feedback(String),
}

impl OscListener {
    /// Binds `address` and starts the thread `vplanet-osc`. Commands go to `commands`
    /// (`try_send`: a full channel drops and counts); status requests are answered from
    /// `status`; subscriptions go to `subscribers`.
    pub fn spawn(
        address: SocketAddr,
        commands: crossbeam_channel::Sender<OscCommand>,
        status: StatusBoard,
        subscribers: Arc<Subscribers>,
    ) -> Result<Self, OscError> {
        let bind_err = |source| OscError::Bind { address, source };
        let socket = UdpSocket::bind(address).map_err(bind_err)?;
        socket
            .set_read_timeout(Some(Duration::from_millis(POLL_MS)))
            .map_err(bind_err)?;
        let local = socket.local_addr().map_err(bind_err)?;
        let counters = Arc::new(OscCounters::default());
        let stop = Arc::new(AtomicBool::new(false));
        let (c, s) = (counters.clone(), stop.clone());
        let sender = socket.try_clone().map_err(bind_err)?;
        let ends = Ends {
            commands,
            status,
            subscribers,
        };
        let thread = std::thread::Builder::new()
            .name("vplanet-osc".into())
            .spawn(move || listen(&socket, &ends, &c, &s))
            .map_err(bind_err)?;
        Ok(Self {
            local,
            socket: sender,
            counters,
            stop,
            thread: Some(thread),
        })
    }

    /// Another handle on the bound socket (for sending from the listener's port).
    pub fn socket(&self) -> std::io::Result<UdpSocket> {
        self.socket.try_clone()
    }

    /// The address actually bound (port 0 picks a free one).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// The counters (shared with the thread).
    pub fn counts(&self) -> OscCounts {
        self.counters.snapshot()
    }

    /// Counts a refusal made by the app (a delivered command it cannot carry out, e.g.
    /// [`OscRejection::NoShow`]) with the listener's own.
    pub fn refuse(&self, r: &OscRejection) {
        self.counters.refuse(r);
    }
}

impl Drop for OscListener {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Where the listener hands what it receives.
struct Ends {
    commands: crossbeam_channel::Sender<OscCommand>,
    status: StatusBoard,
    subscribers: Arc<Subscribers>,
}

fn listen(socket: &UdpSocket, ends: &Ends, counters: &OscCounters, stop: &AtomicBool) {
    let Ends {
        commands,
        status,
        subscribers,
    } = ends;
    let mut buf = vec![0u8; rosc::decoder::MTU];
    while !stop.load(Ordering::Relaxed) {
        let (len, from) = match socket.recv_from(&mut buf) {
            Ok(r) => r,
            // Timeouts (WouldBlock/TimedOut) and transient errors: look at the stop flag.
            Err(_) => continue,
        };
        let packet = match rosc::decoder::decode_udp(&buf[..len]) {
            Ok((_, p)) => p,
            Err(e) => {
                counters.refuse(&OscRejection::NotOsc(format!("{e:?}")));
                continue;
            }
        };
        let mut messages = Vec::new();
        flatten(packet, &mut messages);
        for msg in messages {
            match subscription_request(&msg, from) {
                Some(Ok((true, addr))) => {
                    match subscribers.subscribe(addr, std::time::Instant::now()) {
                        Ok(()) => {
                            counters.subscriptions.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(r) => counters.refuse(&r),
                    }
                    continue;
                }
                Some(Ok((false, addr))) => {
                    subscribers.unsubscribe(addr);
                    continue;
                }
                Some(Err(r)) => {
                    counters.refuse(&r);
                    continue;
                }
                None => {}
            }
            if is_status_request(&msg) {
                if !msg.args.is_empty() {
                    counters.refuse(&OscRejection::Arguments {
                        address: msg.addr.clone(),
                        found: msg.args.len(),
                        expected: "none",
                    });
                    continue;
                }
                let snapshot = status.lock().map(|s| s.clone()).unwrap_or_default();
                let delivered = counters.accepted.load(Ordering::Relaxed);
                if let Ok(bytes) =
                    rosc::encoder::encode(&OscPacket::Message(status_message(&snapshot, delivered)))
                    && socket.send_to(&bytes, from).is_ok()
                {
                    counters.status_replies.fetch_add(1, Ordering::Relaxed);
                }
                continue;
            }
            match parse_message(&msg) {
                Ok(cmd) => match commands.try_send(cmd) {
                    Ok(()) => {
                        counters.accepted.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(crossbeam_channel::TrySendError::Full(_)) => {
                        counters.dropped_full.fetch_add(1, Ordering::Relaxed);
                    }
                    // The app is gone: stop listening.
                    Err(crossbeam_channel::TrySendError::Disconnected(_)) => return,
                },
                Err(r) => counters.refuse(&r),
            }
        }
    }
}

/// Messages of a packet, bundles opened (nested bundles too, in order; time tags are
/// ignored: every command applies on arrival).
fn flatten(p: OscPacket, out: &mut Vec<OscMessage>) {
    match p {
        OscPacket::Message(m) => out.push(m),
        OscPacket::Bundle(b) => {
            for q in b.content {
                flatten(q, out);
            }
        }
    }
}
