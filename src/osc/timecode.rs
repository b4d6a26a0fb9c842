//! The receivers of an external clock for the show's chase (`vplanet show --chase`):
//! Art-Net timecode over UDP (thread `vplanet-artnet`) and MIDI timecode read from a
//! raw MIDI device (thread `vplanet-mtc`, e.g. ALSA's `/dev/snd/midiC1D0`: the bytes as
//! the interface sends them, no MIDI library needed). Each hands timestamped samples
//! to the show through a bounded channel (a full channel drops the oldest sample's
//! successor and counts it: the newest time matters, not every frame); malformed input
//! is counted and never becomes a sample. The chase logic is `crate::show::chase`.

use std::io::Read;
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::show::chase::{MtcDecoder, parse_art_timecode};

/// Samples that may wait for the frame loop (at 30 fps, four seconds of a stalled loop).
pub const SAMPLE_CHANNEL_DEPTH: usize = 128;
/// The Art-Net port.
pub const ART_NET_PORT: u16 = 6454;

/// One time received: the source's time, seconds, and when it arrived.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeSample {
    /// The source's time, seconds.
    pub time_s: f64,
    /// When it arrived.
    pub at: Instant,
}

/// What a receiver counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimecodeCounts {
    /// Samples handed to the show.
    pub samples: u64,
    /// Input refused (not Art-Net, a short packet, a timecode out of range, a
    /// malformed MIDI timecode message).
    pub malformed: u64,
    /// Packets of another kind the source's protocol carries (Art-Net DMX, polls).
    pub ignored: u64,
    /// Samples dropped because the channel was full.
    pub dropped_full: u64,
    /// The last refusal, in words.
    pub last_error: Option<String>,
}

#[derive(Debug, Default)]
struct Counters {
    samples: AtomicU64,
    malformed: AtomicU64,
    ignored: AtomicU64,
    dropped_full: AtomicU64,
    last_error: Mutex<Option<String>>,
}

impl Counters {
    fn snapshot(&self) -> TimecodeCounts {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        TimecodeCounts {
            samples: g(&self.samples),
            malformed: g(&self.malformed),
            ignored: g(&self.ignored),
            dropped_full: g(&self.dropped_full),
            last_error: self.last_error.lock().ok().and_then(|e| e.clone()),
        }
    }

    fn refuse(&self, why: String) {
        self.malformed.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut e) = self.last_error.lock() {
            *e = Some(why);
        }
    }

    fn deliver(&self, tx: &crossbeam_channel::Sender<TimeSample>, s: TimeSample) -> bool {
        match tx.try_send(s) {
            Ok(()) => {
                self.samples.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(crossbeam_channel::TrySendError::Full(_)) => {
                self.dropped_full.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(crossbeam_channel::TrySendError::Disconnected(_)) => false,
        }
    }
}

/// Errors starting a receiver.
#[derive(Debug, thiserror::Error)]
pub enum TimecodeError {
    /// The Art-Net address could not be bound.
    #[error("--chase artnet: cannot listen on {address}: {source}")]
    Bind {
        /// The address.
        address: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The MIDI device could not be opened.
    #[error("--chase mtc: cannot open {}: {source}", path.display())]
    Open {
        /// The device.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The thread could not start.
    #[error("--chase: cannot start the receiver thread: {0}")]
    Thread(std::io::Error),
}

/// A running receiver; dropping it stops and joins its thread (within its read timeout
/// or poll).
pub struct TimecodeReceiver {
    counters: Arc<Counters>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// Where it listens or reads, in words.
    pub origin: String,
    samples: crossbeam_channel::Receiver<TimeSample>,
}

impl TimecodeReceiver {
    /// Listens for ArtTimeCode on `address` (e.g. `0.0.0.0:6454`, the port lighting
    /// consoles broadcast to).
    pub fn art_net(address: SocketAddr) -> Result<Self, TimecodeError> {
        let bind_err = |source| TimecodeError::Bind { address, source };
        let socket = UdpSocket::bind(address).map_err(bind_err)?;
        socket
            .set_read_timeout(Some(Duration::from_millis(100)))
            .map_err(bind_err)?;
        let local = socket.local_addr().map_err(bind_err)?;
        Self::spawn(
            "vplanet-artnet",
            format!("Art-Net on {local}"),
            move |c, tx, stop| {
                let mut buf = [0u8; 1024];
                while !stop.load(Ordering::Relaxed) {
                    let Ok((n, _)) = socket.recv_from(&mut buf) else {
                        continue;
                    };
                    let at = Instant::now();
                    match parse_art_timecode(&buf[..n]) {
                        Ok(Some(tc)) => {
                            if !c.deliver(
                                tx,
                                TimeSample {
                                    time_s: tc.seconds(),
                                    at,
                                },
                            ) {
                                return;
                            }
                        }
                        Ok(None) => {
                            c.ignored.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(why) => c.refuse(why),
                    }
                }
            },
        )
    }

    /// Reads MIDI timecode from the raw MIDI device (or FIFO) at `path`.
    pub fn mtc(path: &Path) -> Result<Self, TimecodeError> {
        let mut options = std::fs::OpenOptions::new();
        options.read(true);
        // Non-blocking, so the reader sees its stop flag while the device is silent.
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NONBLOCK);
        let mut file = options.open(path).map_err(|source| TimecodeError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        Self::spawn(
            "vplanet-mtc",
            format!("MIDI timecode from {}", path.display()),
            move |c, tx, stop| {
                let mut decoder = MtcDecoder::default();
                let mut buf = [0u8; 256];
                while !stop.load(Ordering::Relaxed) {
                    let n = match file.read(&mut buf) {
                        Ok(n) if n > 0 => n,
                        // Nothing yet (would block), a FIFO with no writer, an error:
                        // look again shortly (MTC quarter frames come every 8 ms).
                        _ => {
                            std::thread::sleep(Duration::from_millis(2));
                            continue;
                        }
                    };
                    let at = Instant::now();
                    for r in decoder.feed(&buf[..n]) {
                        match r {
                            Ok(tc) => {
                                if !c.deliver(
                                    tx,
                                    TimeSample {
                                        time_s: tc.seconds(),
                                        at,
                                    },
                                ) {
                                    return;
                                }
                            }
                            Err(why) => c.refuse(why),
                        }
                    }
                }
            },
        )
    }

    fn spawn(
        name: &str,
        origin: String,
        body: impl FnOnce(&Counters, &crossbeam_channel::Sender<TimeSample>, &AtomicBool)
        + Send
        + 'static,
    ) -> Result<Self, TimecodeError> {
        let (tx, samples) = crossbeam_channel::bounded(SAMPLE_CHANNEL_DEPTH);
        let counters = Arc::new(Counters::default());
        let stop = Arc::new(AtomicBool::new(false));
        let (c, s) = (counters.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || body(&c, &tx, &s))
            .map_err(TimecodeError::Thread)?;
        Ok(Self {
            counters,
            stop,
            thread: Some(thread),
            origin,
            samples,
        })
    }

    /// The samples received since the last call (never waits).
    pub fn drain(&self) -> Vec<TimeSample> {
        self.samples.try_iter().collect()
    }

    /// The counts.
    pub fn counts(&self) -> TimecodeCounts {
        self.counters.snapshot()
    }
}

impl Drop for TimecodeReceiver {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
