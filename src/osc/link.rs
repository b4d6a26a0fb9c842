//! What the live show holds of OSC: the listener, the receiving end of its bounded
//! command channel (drained once per frame) and the status board it answers from.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};

use super::feedback::Feedback;
use super::{
    CHANNEL_DEPTH, OscCommand, OscCounts, OscError, OscListener, OscRejection, OscStatus,
    StatusBoard, Subscribers,
};

/// The show's side of the OSC listener.
pub struct OscLink {
    /// Dropped first: the feedback thread stops before the listener's socket closes.
    _feedback: Feedback,
    listener: OscListener,
    subscribers: std::sync::Arc<Subscribers>,
    /// Wakes the feedback thread on a new status.
    changed: crossbeam_channel::Sender<()>,
    commands: crossbeam_channel::Receiver<OscCommand>,
    board: StatusBoard,
    /// Commands handed out by [`OscLink::drain`] so far.
    drained: AtomicU64,
}

impl OscLink {
    /// Binds `address` and starts the listener thread (`vplanet-osc`), with a channel of
    /// [`CHANNEL_DEPTH`] commands, and the feedback thread (`vplanet-osc-feedback`)
    /// sending the state to `feedback` (for the whole show) and to whoever subscribes.
    pub fn start(address: SocketAddr, feedback: &[SocketAddr]) -> Result<Self, OscError> {
        let (tx, commands) = crossbeam_channel::bounded(CHANNEL_DEPTH);
        let board = StatusBoard::default();
        let subscribers = std::sync::Arc::new(Subscribers::default());
        for &to in feedback {
            subscribers
                .add_fixed(to)
                .map_err(|r| OscError::Feedback(r.to_string()))?;
        }
        let listener = OscListener::spawn(address, tx, board.clone(), subscribers.clone())?;
        let (changed, wake) = crossbeam_channel::bounded(1);
        let bind_err = |source| OscError::Bind { address, source };
        let socket = listener.socket().map_err(bind_err)?;
        let feedback =
            Feedback::spawn(socket, board.clone(), subscribers.clone(), wake).map_err(bind_err)?;
        Ok(Self {
            _feedback: feedback,
            listener,
            subscribers,
            changed,
            commands,
            board,
            drained: AtomicU64::new(0),
        })
    }

    /// The commands received since the last call (never waits). The caller carries out
    /// (or refuses) each before its next [`OscLink::publish`].
    pub fn drain(&self) -> Vec<OscCommand> {
        let commands: Vec<OscCommand> = self.commands.try_iter().collect();
        self.drained
            .fetch_add(commands.len() as u64, Ordering::Relaxed);
        commands
    }

    /// Replaces what `/vplanet/status` answers; its `commands_applied` is the count of
    /// commands drained so far.
    pub fn publish(&self, status: OscStatus) {
        let status = OscStatus {
            commands_applied: self.drained.load(Ordering::Relaxed),
            ..status
        };
        if let Ok(mut s) = self.board.lock() {
            *s = status;
        }
        let _ = self.changed.try_send(());
    }

    /// Replaces what `/vplanet/status` answers, keeping its `commands_applied`: for a
    /// mode that carries commands out on another thread (the explorer) and counts them
    /// itself, so a reply never claims a command that has not taken effect yet.
    pub fn publish_counted(&self, status: OscStatus) {
        if let Ok(mut s) = self.board.lock() {
            *s = status;
        }
        let _ = self.changed.try_send(());
    }

    /// Subscribers now (fixed and by request).
    pub fn subscriber_count(&self) -> usize {
        self.subscribers.count()
    }

    /// Counts a refusal made by the show (see [`OscListener::refuse`]).
    pub fn refuse(&self, r: &OscRejection) {
        self.listener.refuse(r);
    }

    /// The listener's counts.
    pub fn counts(&self) -> OscCounts {
        self.listener.counts()
    }

    /// The address bound.
    pub fn local_addr(&self) -> SocketAddr {
        self.listener.local_addr()
    }
}
