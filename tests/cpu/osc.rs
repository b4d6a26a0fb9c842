//! The OSC listener with a real UDP client on 127.0.0.1: valid commands arrive typed,
//! the explicit forms of every switch parse whatever was sent before,
//! `/vplanet/status` is answered to the sender, a burst of malformed packets is counted
//! and survived, a full channel drops instead of stalling, and the feedback reaches its
//! subscribers at 20 updates a second with no gap over 150 ms.

use std::net::UdpSocket;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};
use vplanet::osc::{
    MAX_SUBSCRIBERS, OscCommand, OscLink, OscListener, OscStatus, Subscribers, parse_bind_address,
    parse_message,
};
use vplanet::render::settings::DomeNumber;

fn send(client: &UdpSocket, to: std::net::SocketAddr, addr: &str, args: Vec<OscType>) {
    let bytes = rosc::encoder::encode(&OscPacket::Message(OscMessage {
        addr: addr.into(),
        args,
    }))
    .unwrap();
    client.send_to(&bytes, to).unwrap();
}

fn listener(
    depth: usize,
) -> (
    OscListener,
    crossbeam_channel::Receiver<OscCommand>,
    Arc<Mutex<OscStatus>>,
) {
    let (tx, rx) = crossbeam_channel::bounded(depth);
    let status = Arc::new(Mutex::new(OscStatus {
        sim_time: 1.25,
        paused: true,
        preset: "paper-delta-0.5".into(),
        fade: 0.5,
        show_time_s: None,
        commands_applied: 3,
        ..OscStatus::default()
    }));
    // Port 0: a free port; the default address is loopback.
    let l = OscListener::spawn(
        parse_bind_address("0").unwrap(),
        tx,
        status.clone(),
        Arc::new(Subscribers::default()),
    )
    .unwrap();
    assert!(l.local_addr().ip().is_loopback());
    (l, rx, status)
}

fn client() -> UdpSocket {
    let c = UdpSocket::bind("127.0.0.1:0").unwrap();
    c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    c
}

/// Waits (up to 5 s, polling) until `f` holds.
fn eventually(f: impl Fn() -> bool) -> bool {
    for _ in 0..500 {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

#[test]
fn commands_arrive_typed_and_status_is_answered() {
    let (l, rx, status) = listener(64);
    let c = client();
    let to = l.local_addr();
    send(&c, to, "/vplanet/pause", vec![]);
    send(&c, to, "/vplanet/dome/exposure", vec![OscType::Float(2.0)]);
    // A bundle of two.
    let bundle = OscPacket::Bundle(OscBundle {
        timetag: OscTime::from((0, 1)),
        content: vec![
            OscPacket::Message(OscMessage {
                addr: "/vplanet/fade".into(),
                args: vec![OscType::Float(0.0), OscType::Float(2.5)],
            }),
            OscPacket::Message(OscMessage {
                addr: "/vplanet/quit".into(),
                args: vec![],
            }),
        ],
    });
    c.send_to(&rosc::encoder::encode(&bundle).unwrap(), to)
        .unwrap();
    let got: Vec<OscCommand> = (0..4)
        .map(|_| rx.recv_timeout(Duration::from_secs(5)).expect("command"))
        .collect();
    assert_eq!(
        got,
        vec![
            OscCommand::Pause,
            OscCommand::Dome(DomeNumber::Exposure, 2.0),
            OscCommand::Fade {
                level: 0.0,
                seconds: 2.5
            },
            OscCommand::Quit,
        ]
    );

    status.lock().unwrap().show_time_s = Some(12.0);
    send(&c, to, "/vplanet/status", vec![]);
    let mut buf = [0u8; 1536];
    let (n, from) = c.recv_from(&mut buf).expect("a status reply");
    assert_eq!(from, to, "the reply comes from the listener's socket");
    let (_, packet) = rosc::decoder::decode_udp(&buf[..n]).unwrap();
    let OscPacket::Message(m) = packet else {
        panic!("a message")
    };
    assert_eq!(m.addr, "/vplanet/status");
    assert_eq!(
        m.args,
        vec![
            OscType::Float(1.25),
            OscType::Int(1),
            OscType::String("paper-delta-0.5".into()),
            OscType::Float(0.5),
            OscType::Float(12.0),
            // Four commands delivered before the request; the app's count as published.
            OscType::Int(4),
            OscType::Int(3),
        ]
    );
    // The counter is bumped after the send returns: wait for it.
    assert!(eventually(|| l.counts().status_replies == 1));
    let counts = l.counts();
    assert_eq!(counts.accepted, 4);
    assert_eq!(counts.malformed(), 0);
}

#[test]
fn a_burst_of_malformed_packets_is_counted_and_survived() {
    let (l, rx, _) = listener(64);
    let c = client();
    let to = l.local_addr();
    // 50 of each kind: not OSC, unknown address, wrong type tag, missing argument, out
    // of range. Sent five at a time, each group counted before the next is sent: a
    // loopback socket's receive buffer (about 200 small datagrams by default) drops
    // what an unscheduled listener has not read yet, and this test counts exactly.
    for k in 0..50u8 {
        c.send_to(&[0xff, k, 0x00, 0x13, 0x37], to).unwrap();
        send(&c, to, "/vplanet/warp/speed", vec![OscType::Float(1.0)]);
        send(
            &c,
            to,
            "/vplanet/speed",
            vec![OscType::String("fast".into())],
        );
        send(&c, to, "/vplanet/temperature", vec![]);
        send(
            &c,
            to,
            "/vplanet/dome/fade",
            vec![OscType::Float(2.0 + f32::from(k))],
        );
        let sent = 5 * (u64::from(k) + 1);
        assert!(
            eventually(|| l.counts().malformed() == sent),
            "group {k}: counts {:?}",
            l.counts()
        );
    }
    // The listener still works afterwards.
    send(&c, to, "/vplanet/resume", vec![]);
    assert_eq!(
        rx.recv_timeout(Duration::from_secs(5)).unwrap(),
        OscCommand::Resume
    );
    // The listener counts a command after handing it over (`try_send`), so receiving
    // Resume does not yet mean it is counted: wait for the count too (seen in CI: 0).
    assert!(
        eventually(|| l.counts().malformed() == 250 && l.counts().accepted == 1),
        "counts {:?}",
        l.counts()
    );
    let counts = l.counts();
    assert_eq!(counts.not_osc, 50);
    assert_eq!(counts.unknown_address, 50);
    assert_eq!(counts.wrong_type, 50);
    assert_eq!(counts.arguments, 50);
    assert_eq!(counts.out_of_range, 50);
    assert_eq!(counts.accepted, 1);
    assert!(rx.try_recv().is_err(), "nothing malformed was delivered");
    assert!(counts.last_error.is_some());
}

#[test]
fn a_full_channel_drops_instead_of_stalling() {
    let (l, rx, _) = listener(2);
    let c = client();
    let to = l.local_addr();
    for _ in 0..10 {
        send(&c, to, "/vplanet/pause", vec![]);
    }
    assert!(eventually(|| {
        let k = l.counts();
        k.accepted + k.dropped_full == 10
    }));
    assert_eq!(l.counts().accepted, 2);
    // Status is still answered while the channel is full.
    send(&c, to, "/vplanet/status", vec![]);
    let mut buf = [0u8; 1536];
    assert!(c.recv_from(&mut buf).is_ok());
    drop(rx);
}

fn parsed(addr: &str, args: Vec<OscType>) -> Result<OscCommand, String> {
    parse_message(&OscMessage {
        addr: addr.into(),
        args,
    })
    .map_err(|e| e.to_string())
}

/// Every switch has an explicit form that names the state (1 / 0, whole floats, T / F),
/// so a controller never depends on the state before; the bare forms are kept;
/// anything but 0 and 1 is refused naming the range.
#[test]
fn explicit_forms_name_the_state() {
    use OscType::{Bool, Float, Int, String as S};
    use vplanet::render::settings::ViewAxis;
    for (args, want) in [
        (vec![], OscCommand::Pause),
        (vec![Int(1)], OscCommand::Pause),
        (vec![Float(1.0)], OscCommand::Pause),
        (vec![Bool(true)], OscCommand::Pause),
        (vec![Int(0)], OscCommand::Resume),
        (vec![Bool(false)], OscCommand::Resume),
    ] {
        assert_eq!(parsed("/vplanet/pause", args.clone()), Ok(want), "{args:?}");
    }
    assert_eq!(
        parsed("/vplanet/blackout", vec![]),
        Ok(OscCommand::Blackout)
    );
    assert_eq!(
        parsed("/vplanet/blackout", vec![Int(1)]),
        Ok(OscCommand::Blackout)
    );
    assert_eq!(
        parsed("/vplanet/blackout", vec![Int(0)]),
        Ok(OscCommand::Fade {
            level: 1.0,
            seconds: 0.0
        })
    );
    for (v, on) in [(Int(1), true), (Int(0), false), (Bool(true), true)] {
        assert_eq!(
            parsed("/vplanet/freeze_range", vec![v.clone()]),
            Ok(OscCommand::FreezeRange(on))
        );
        assert_eq!(
            parsed("/vplanet/panels", vec![v]),
            Ok(OscCommand::Panels(on))
        );
    }
    for (name, axis) in [
        ("orbit", ViewAxis::Orbit),
        ("face-on", ViewAxis::FaceOn),
        ("edge-on", ViewAxis::EdgeOn),
    ] {
        assert_eq!(
            parsed("/vplanet/view", vec![S(name.into())]),
            Ok(OscCommand::View(axis))
        );
    }
    let refused = parsed("/vplanet/pause", vec![Int(2)]).unwrap_err();
    assert!(refused.contains("allowed 0 (off) or 1 (on)"), "{refused}");
    let refused = parsed("/vplanet/view", vec![S("top".into())]).unwrap_err();
    assert!(refused.contains("orbit, face-on, edge-on"), "{refused}");
    assert!(parsed("/vplanet/freeze_range", vec![]).is_err());
    assert!(parsed("/vplanet/pause", vec![S("1".into())]).is_err());
}

/// One feedback update: its arrival and its messages by address.
struct Update {
    at: std::time::Instant,
    values: std::collections::HashMap<String, OscType>,
}

/// Reads feedback updates on `socket` (an update ends with its `view` message) for
/// `span`.
fn updates(socket: &UdpSocket, span: Duration) -> Vec<Update> {
    let until = std::time::Instant::now() + span;
    let mut buf = [0u8; rosc::decoder::MTU];
    let mut out = Vec::new();
    let mut current = std::collections::HashMap::new();
    while std::time::Instant::now() < until {
        let Ok((n, _)) = socket.recv_from(&mut buf) else {
            continue;
        };
        let (_, OscPacket::Message(m)) = rosc::decoder::decode_udp(&buf[..n]).unwrap() else {
            panic!("feedback comes as messages");
        };
        let name = m
            .addr
            .strip_prefix("/vplanet/state/")
            .unwrap_or_else(|| panic!("feedback address {}", m.addr))
            .to_owned();
        assert_eq!(m.args.len(), 1, "{m:?}");
        let last = name == "view";
        current.insert(name, m.args[0].clone());
        if last {
            out.push(Update {
                at: std::time::Instant::now(),
                values: std::mem::take(&mut current),
            });
        }
    }
    out
}

/// A fixed receiver (`--osc-feedback`) gets the state for 10 s without asking: at
/// least 10 updates a second and no gap over 150 ms (the feedback sends every 50 ms
/// at the latest), every one complete and numbered in order; a published change
/// arrives in the next update.
#[test]
fn feedback_reaches_a_fixed_receiver_at_20_hz() {
    let receiver = UdpSocket::bind("127.0.0.1:0").unwrap();
    receiver
        .set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let link = OscLink::start(
        parse_bind_address("0").unwrap(),
        &[receiver.local_addr().unwrap()],
    )
    .unwrap();
    link.publish(OscStatus {
        preset: "two-arms".into(),
        delta: 0.5,
        ..OscStatus::default()
    });
    let got = updates(&receiver, Duration::from_secs(10));
    assert!(got.len() >= 100, "{} updates in 10 s", got.len());
    let mut worst = Duration::ZERO;
    for pair in got.windows(2) {
        worst = worst.max(pair[1].at - pair[0].at);
        let seq = |u: &Update| match u.values["seq"] {
            OscType::Int(i) => i,
            ref other => panic!("seq {other:?}"),
        };
        assert_eq!(
            seq(&pair[1]),
            seq(&pair[0]) + 1,
            "updates lost or reordered"
        );
    }
    assert!(worst <= Duration::from_millis(150), "a gap of {worst:?}");
    let first = &got[0].values;
    for name in [
        "applied",
        "show_time",
        "cue",
        "cue_name",
        "sim_time",
        "paused",
        "fade",
        "preset",
        "delta",
        "temperature",
        "fps",
        "freeze_range",
    ] {
        assert!(
            first.contains_key(name),
            "{name} missing: {:?}",
            first.keys()
        );
    }
    assert_eq!(first["preset"], OscType::String("two-arms".into()));
    assert_eq!(first["delta"], OscType::Float(0.5));
    assert_eq!(first["cue"], OscType::Int(-1));

    link.publish(OscStatus {
        paused: true,
        ..OscStatus::default()
    });
    let next = updates(&receiver, Duration::from_millis(300));
    assert!(
        next.iter().any(|u| u.values["paused"] == OscType::Int(1)),
        "the change did not arrive"
    );
}

/// `/vplanet/subscribe` starts the feedback to the sender (or to the port it names),
/// `/vplanet/unsubscribe` ends it, and subscribers beyond the most allowed are refused
/// and counted.
#[test]
fn subscriptions_start_stop_and_are_bounded() {
    let link = OscLink::start(parse_bind_address("0").unwrap(), &[]).unwrap();
    let to = link.local_addr();
    let c = client();
    c.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
    send(&c, to, "/vplanet/subscribe", vec![]);
    assert!(
        !updates(&c, Duration::from_millis(500)).is_empty(),
        "no feedback after subscribing"
    );
    // Another socket subscribes this one by port.
    let other = client();
    other
        .set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let port = i32::from(other.local_addr().unwrap().port());
    send(&c, to, "/vplanet/subscribe", vec![OscType::Int(port)]);
    assert!(!updates(&other, Duration::from_millis(500)).is_empty());
    assert_eq!(link.subscriber_count(), 2);

    send(&c, to, "/vplanet/unsubscribe", vec![]);
    assert!(eventually(|| link.subscriber_count() == 1));
    let _ = updates(&c, Duration::from_millis(200)); // what was in flight
    assert!(
        updates(&c, Duration::from_millis(300)).is_empty(),
        "feedback after unsubscribing"
    );

    let extra: Vec<UdpSocket> = (0..MAX_SUBSCRIBERS).map(|_| client()).collect();
    for s in &extra {
        send(s, to, "/vplanet/subscribe", vec![]);
    }
    assert!(eventually(|| link.counts().out_of_range == 1));
    assert_eq!(link.subscriber_count(), MAX_SUBSCRIBERS);
    send(&c, to, "/vplanet/subscribe", vec![OscType::Int(0)]);
    assert!(eventually(|| link.counts().out_of_range == 2));
}

/// The explorer's addresses parse into its commands; every bad argument is refused
/// naming the address, the value and the allowed range.
/// `/vplanet/compare`: the show's explorer at the paper's four δ, or at 2 ..= 6 given
/// ones; a count or a δ out of range is refused naming it.
#[test]
fn compare_takes_the_paper_deltas_or_two_to_six() {
    assert_eq!(
        parsed("/vplanet/compare", vec![]),
        Ok(OscCommand::Compare(vec![0.1, 0.3, 0.5, 0.8]))
    );
    assert_eq!(
        parsed(
            "/vplanet/compare",
            vec![OscType::Float(0.3), OscType::Double(0.8)]
        ),
        Ok(OscCommand::Compare(vec![0.3, 0.8]))
    );
    let e = parsed("/vplanet/compare", vec![OscType::Float(0.3)]).unwrap_err();
    assert!(e.contains("none, or 2 ..= 6 floats"), "{e}");
    let e = parsed(
        "/vplanet/compare",
        vec![OscType::Float(0.3), OscType::Float(11.0)],
    )
    .unwrap_err();
    assert!(e.contains("delta 11: allowed 0 ..= 10"), "{e}");
    let e = parsed("/vplanet/compare", vec![OscType::Float(0.1); 7]).unwrap_err();
    assert!(e.contains("7 argument(s)"), "{e}");
}

#[test]
fn explorer_addresses_are_typed_and_range_checked() {
    use vplanet::sim::ensemble::PlayerCommand as P;
    let ok = |addr: &str, args: Vec<OscType>, want: P| {
        assert_eq!(parsed(addr, args), Ok(OscCommand::Explore(want)), "{addr}");
    };
    ok("/vplanet/explore/play", vec![], P::Play);
    ok("/vplanet/explore/pause", vec![], P::Pause);
    ok("/vplanet/explore/pause", vec![OscType::Int(0)], P::Play);
    ok(
        "/vplanet/explore/pause",
        vec![OscType::Bool(true)],
        P::Pause,
    );
    ok("/vplanet/explore/live", vec![], P::Live);
    ok(
        "/vplanet/explore/time",
        vec![OscType::Float(2.5)],
        P::ScrubTo(2.5),
    );
    ok(
        "/vplanet/explore/delta",
        vec![OscType::Int(3), OscType::Float(0.25)],
        P::SetDelta {
            run: 3,
            delta: 0.25,
        },
    );
    ok(
        "/vplanet/explore/delta",
        vec![OscType::Float(1.0), OscType::Double(0.5)],
        P::SetDelta { run: 1, delta: 0.5 },
    );
    // A 32-bit 0.3 is δ = 0.3 (its shortest decimal), not 0.30000001192092896.
    ok(
        "/vplanet/explore/delta",
        vec![OscType::Int(1), OscType::Float(0.3)],
        P::SetDelta { run: 1, delta: 0.3 },
    );
    let refused = |addr: &str, args: Vec<OscType>, words: &str| {
        let e = parsed(addr, args).expect_err(addr);
        assert!(e.contains(addr) && e.contains(words), "{addr}: {e}");
    };
    refused(
        "/vplanet/explore/delta",
        vec![OscType::Int(6), OscType::Float(0.3)],
        "run 6: allowed 0 ..= 5",
    );
    refused(
        "/vplanet/explore/delta",
        vec![OscType::Int(-1), OscType::Float(0.3)],
        "run -1: allowed 0 ..= 5",
    );
    refused(
        "/vplanet/explore/delta",
        vec![OscType::Int(1), OscType::Float(12.0)],
        "delta 12: allowed 0 ..= 10",
    );
    refused(
        "/vplanet/explore/delta",
        vec![OscType::Int(1), OscType::Float(f32::NAN)],
        "allowed 0 ..= 10",
    );
    refused(
        "/vplanet/explore/delta",
        vec![OscType::Float(0.3)],
        "1 argument(s), expected one int (the run, 0-based) and one float",
    );
    refused(
        "/vplanet/explore/delta",
        vec![OscType::String("1".into()), OscType::Float(0.3)],
        "argument 1 has type tag s",
    );
    refused(
        "/vplanet/explore/time",
        vec![OscType::Float(-1.0)],
        "time -1: allowed 0 ..= 1000000",
    );
    refused(
        "/vplanet/explore/time",
        vec![OscType::Float(f32::INFINITY)],
        "allowed 0 ..= 1000000",
    );
    refused(
        "/vplanet/explore/live",
        vec![OscType::Int(1)],
        "expected none",
    );
    refused("/vplanet/explore/rewind", vec![], "unknown address");
}
