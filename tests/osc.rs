//! The OSC listener with a real UDP client on 127.0.0.1: valid commands arrive typed,
//! `/vplanet/status` is answered to the sender, a burst of malformed packets is counted
//! and survived, and a full channel drops instead of stalling.

use std::net::UdpSocket;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};
use vplanet::osc::{OscCommand, OscListener, OscStatus, parse_bind_address};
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
    }));
    // Port 0: a free port; the default address is loopback.
    let l = OscListener::spawn(parse_bind_address("0").unwrap(), tx, status.clone()).unwrap();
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
