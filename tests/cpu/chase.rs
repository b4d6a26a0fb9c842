//! Timecode chase over UDP on 127.0.0.1: an Art-Net timecode stream at 30 frames per
//! second (a test sender, as a lighting console sends it) drives the chased clock
//! within ±1 frame for 60 s; a jump forward and one back are followed within 2 frames
//! of a 60 Hz show loop; malformed and foreign packets are counted and never move the
//! clock; a stopped stream makes the clock hold. MIDI timecode through a FIFO (the
//! machine has no MIDI interface: the reader takes a raw MIDI byte stream, which is
//! what an ALSA rawmidi device gives) drives it the same way.
//!
//! Timing: the sender keeps its own frame schedule; the checks compare the chased
//! clock with the time the sender's last packet named, run on to now. No test asserts
//! how long anything took.

use std::net::UdpSocket;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use vplanet::osc::timecode::{TimeSample, TimecodeReceiver};
use vplanet::show::chase::{
    Chase, ChaseOptions, ChaseSource, ChaseState, OnLoss, Timecode, TimecodeRate,
    art_timecode_packet, mtc_quarter_frames,
};

const FPS: f64 = 30.0;
const FRAME_S: f64 = 1.0 / FPS;

fn timecode(t: f64) -> Timecode {
    let frames_total = (t * FPS).round() as u64;
    let f = frames_total % 30;
    let s = frames_total / 30;
    Timecode {
        hours: (s / 3600) as u8,
        minutes: (s / 60 % 60) as u8,
        seconds: (s % 60) as u8,
        frames: f as u8,
        rate: TimecodeRate::Smpte30,
    }
}

/// What the sender last sent: the time named and when.
type Sent = Arc<Mutex<Option<(f64, Instant)>>>;

/// The show loop's side: samples into the chase, the chased time at `now`.
fn take(chase: &mut Chase, samples: Vec<TimeSample>) {
    for s in samples {
        chase.sample(s.time_s, s.at);
    }
}

#[test]
fn art_net_stream_drives_the_clock_within_a_frame() {
    let rx = TimecodeReceiver::art_net("127.0.0.1:0".parse().unwrap()).unwrap();
    let to: std::net::SocketAddr = rx.origin.trim_start_matches("Art-Net on ").parse().unwrap();
    let sent: Sent = Arc::default();
    // 60 s checked (the loop stops half a second before the stream).
    let stop_at = 60.5;
    let sender = {
        let sent = sent.clone();
        std::thread::spawn(move || {
            let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
            let start = Instant::now();
            let mut k = 0u64;
            loop {
                // The frame schedule of a console: frame k at k/30 s of its own clock.
                let due = start + Duration::from_secs_f64(k as f64 * FRAME_S);
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                let wall = k as f64 * FRAME_S;
                if wall >= stop_at {
                    return;
                }
                // Timecode 1:00:00:00 at the start; +10 s at 20 s; back to 5 s at 40 s.
                let t = 3600.0
                    + wall
                    + if wall >= 40.0 {
                        -(3600.0 + 35.0)
                    } else if wall >= 20.0 {
                        10.0
                    } else {
                        0.0
                    };
                let t = (t * FPS).round() / FPS;
                // The record is locked across the send: the loop drains the receiver
                // before it reads the record, so a packet it has taken is always on
                // record (without the lock a loop frame could take the jump's packet
                // and still read the time before it).
                let mut record = sent.lock().unwrap();
                socket
                    .send_to(&art_timecode_packet(timecode(t)), to)
                    .unwrap();
                *record = Some((t, Instant::now()));
                drop(record);
                // Noise a lighting network carries: DMX, junk, a bad timecode.
                if k.is_multiple_of(10) {
                    let mut dmx = art_timecode_packet(timecode(0.0));
                    dmx[8..10].copy_from_slice(&0x5000u16.to_le_bytes());
                    socket.send_to(&dmx, to).unwrap();
                    socket.send_to(b"\xde\xad\xbe\xef", to).unwrap();
                    let mut bad = art_timecode_packet(timecode(0.0));
                    bad[14] = 31;
                    socket.send_to(&bad, to).unwrap();
                }
                k += 1;
            }
        })
    };

    let mut chase = Chase::new(ChaseSource::ArtNet, ChaseOptions::default());
    let begin = Instant::now();
    let mut worst = 0.0f64;
    let mut checked = 0u64;
    let mut previous_named: Option<f64> = None;
    let mut since_jump = u32::MAX;
    let mut jumps_followed = 0;
    // The show loop at 60 Hz until the stream has stopped.
    while begin.elapsed() < Duration::from_secs_f64(stop_at - 0.5) {
        std::thread::sleep(Duration::from_millis(16));
        take(&mut chase, rx.drain());
        let now = Instant::now();
        let Some((named, sent_at)) = *sent.lock().unwrap() else {
            continue;
        };
        let expected = named + now.duration_since(sent_at).as_secs_f64();
        let Some(clock) = chase.time_at(now) else {
            continue;
        };
        if previous_named.is_some_and(|p| (named - p).abs() > 1.0) {
            since_jump = 0;
        }
        previous_named = Some(named);
        since_jump = since_jump.saturating_add(1);
        let error = (clock - expected).abs();
        if since_jump <= 2 {
            // The loop frame that sees a jump and the next: followed within 2 frames.
            if since_jump == 2 {
                assert!(error <= FRAME_S, "jump not followed: {clock} vs {expected}");
                jumps_followed += 1;
            }
            continue;
        }
        worst = worst.max(error);
        checked += 1;
        assert!(
            error <= FRAME_S,
            "at {:.2} s: clock {clock:.4}, source {expected:.4}",
            begin.elapsed().as_secs_f64()
        );
    }
    eprintln!("Art-Net chase: worst {worst:.4} s over {checked} loop frames");
    assert!(checked > 2500, "only {checked} loop frames checked");
    assert_eq!(jumps_followed, 2, "both jumps seen and followed");
    sender.join().unwrap();

    // The stream stopped: the clock holds (the source lost after 0.5 s).
    std::thread::sleep(Duration::from_millis(800));
    take(&mut chase, rx.drain());
    let now = Instant::now();
    assert_eq!(chase.state(now), ChaseState::Lost(OnLoss::Hold));
    let held = chase.time_at(now).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(chase.time_at(Instant::now()), Some(held), "the clock moved");

    let counts = rx.counts();
    let frames = (stop_at * FPS) as u64;
    // Noise went with every tenth frame, from the first.
    let noise = frames.div_ceil(10);
    assert!(
        counts.samples + counts.dropped_full >= frames - 30,
        "{counts:?}"
    );
    // UDP on loopback may lose a datagram under load; every one that came is counted.
    assert!(
        counts.malformed <= 2 * noise && counts.malformed >= 2 * noise - 10,
        "{counts:?}"
    );
    assert!(
        counts.ignored <= noise && counts.ignored >= noise - 5,
        "{counts:?}"
    );
}

/// MIDI timecode as a raw MIDI byte stream (quarter frames at 30 fps, a full-frame
/// jump) through a FIFO drives the clock; a malformed full frame is counted.
#[cfg(unix)]
#[test]
fn mtc_through_a_fifo_drives_the_clock() {
    let dir = std::env::temp_dir().join(format!("vplanet-mtc-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("midi");
    let status = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo (coreutils)");
    assert!(status.success());
    let rx = TimecodeReceiver::mtc(&fifo).unwrap();
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            use std::io::Write;
            let mut f = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
            let start = Instant::now();
            // Two seconds from 00:00:10:00, eight quarter frames per two frames.
            for k in 0..30u64 {
                let due = start + Duration::from_secs_f64(k as f64 * 2.0 * FRAME_S);
                if let Some(w) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(w);
                }
                f.write_all(&mtc_quarter_frames(timecode(
                    10.0 + k as f64 * 2.0 * FRAME_S,
                )))
                .unwrap();
            }
            // A jump: full frame 00:01:00:00; then a malformed one (minutes 61).
            f.write_all(&[0xF0, 0x7F, 0x7F, 0x01, 0x01, 0x60, 1, 0, 0, 0xF7])
                .unwrap();
            f.write_all(&[0xF0, 0x7F, 0x7F, 0x01, 0x01, 0x60, 61, 0, 0, 0xF7])
                .unwrap();
        })
    };
    writer.join().unwrap();
    std::thread::sleep(Duration::from_millis(200));
    let samples = rx.drain();
    let mut chase = Chase::new(ChaseSource::Mtc, ChaseOptions::default());
    take(&mut chase, samples.clone());
    assert_eq!(samples.len(), 31, "{samples:?}");
    // Quarter frames complete two frames after the time they name.
    assert!((samples[0].time_s - (10.0 + 2.0 * FRAME_S)).abs() < 1e-9);
    assert_eq!(samples[30].time_s, 60.0);
    let counts = rx.counts();
    assert_eq!((counts.samples, counts.malformed), (31, 1), "{counts:?}");
    drop(rx);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped `two-arms` show chased from a timecode stream (30 frames per second)
/// writes, frame by frame, exactly what the free-running show writes at the same show
/// times: the dome settings, the show's frame (caption, time scale), the simulation
/// actions and the keys passed. The dome frame is a function of these and of the
/// simulation's state, so the chased show draws the free-running show's frames.
#[test]
fn chased_show_writes_the_free_running_shows_values() {
    use vplanet::render::DomeSettings;
    use vplanet::show::{Base, LiveShow, Show};
    let file = vplanet::show::load_file("two-arms").unwrap();
    let show = Show::new(file, Base::default());
    let presets = show
        .load_presets(None, &["simulation.particles=4096".into()])
        .unwrap();
    let mut free = LiveShow::new(show.clone(), presets.clone(), None);
    let mut chased = LiveShow::new(show.clone(), presets, None);
    chased.chase = Some(Chase::new(ChaseSource::ArtNet, ChaseOptions::default()));
    free.go();
    let (mut dome_free, mut dome_chased) = (DomeSettings::default(), DomeSettings::default());
    // Samples whose arrival is still to come: the chased clock is exactly the source's
    // time (no run-on between sample and tick), so both clocks meet exactly.
    let arrival = Instant::now() + Duration::from_secs(3600);
    let frames = (show.duration_s() * FPS).ceil() as u64 + 30;
    let mut passed = 0;
    for k in 0..=frames {
        let t = k as f64 / FPS;
        assert!(
            chased.chase_sample(t, arrival).is_empty(),
            "not a jump at {t}"
        );
        let c = chased.tick(1.0 / FPS, &mut dome_chased, 1.0);
        assert_eq!(chased.clock.time_s, t);
        let wall = t - free.clock.time_s;
        let f = free.tick(wall, &mut dome_free, 1.0);
        assert_eq!(free.clock.time_s, t, "the free clock at frame {k}");
        assert_eq!(c, f, "frame {k} (t = {t})");
        assert_eq!(dome_chased, dome_free, "dome settings at t = {t}");
        passed += c.passed.len();
    }
    assert_eq!(
        passed,
        show.file.keys.len(),
        "every key passed once, in both"
    );
}
