//! `vplanet show --osc` driven by a real UDP client: a real show under
//! `xvfb-run` (lavapipe) answers `/vplanet/status`, pauses, survives a burst of malformed
//! packets, applies a fade, and `/vplanet/quit` exits 0 with the settings saved. Also:
//! `--warp` with a bad mesh is refused before any window, and the warped dome window is
//! drawn at the window's resolution. With a show loaded (`--show`) the
//! `/vplanet/show/go|pause|cue` commands run, stop and set the show clock.
//!
//! Every wait is bounded by a generous deadline whose expiry fails the test; no test
//! measures how long anything took. The window tests need `xvfb-run` (installed by
//! `.ci/run`) and fail, not skip, without it.

use crate::common;

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use rosc::{OscMessage, OscPacket, OscType};

const BIN: &str = env!("CARGO_BIN_EXE_vplanet");
/// Start-up of a show under xvfb on a loaded 2-core machine with lavapipe takes seconds
/// to tens of seconds; this only bounds a hang.
const START_DEADLINE: Duration = Duration::from_secs(180);
/// Bound for anything once the show runs (a reply, a state change, the exit).
const DEADLINE: Duration = Duration::from_secs(60);

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("oscshow", name)
}

fn send(client: &UdpSocket, to: SocketAddr, addr: &str, args: Vec<OscType>) {
    let bytes = rosc::encoder::encode(&OscPacket::Message(OscMessage {
        addr: addr.into(),
        args,
    }))
    .expect("encode");
    client.send_to(&bytes, to).expect("send");
}

/// The status reply's arguments: simulation time, paused, preset, fade, show time, the
/// commands the listener had delivered when it answered, and the commands the show had
/// carried out when it published the status.
#[derive(Debug)]
struct Status {
    sim_time: f32,
    paused: bool,
    preset: String,
    fade: f32,
    show_time: f32,
    delivered: i32,
    applied: i32,
}

impl Status {
    /// Whether the reply reflects every command the listener had delivered.
    fn acknowledged(&self) -> bool {
        self.applied >= self.delivered
    }
}

/// Asks for the status until a reply comes (UDP may lose a datagram; the show may be
/// busy for a moment), within `deadline`.
fn status(client: &UdpSocket, to: SocketAddr, deadline: Duration) -> Status {
    let until = Instant::now() + deadline;
    let mut buf = [0u8; rosc::decoder::MTU];
    loop {
        send(client, to, "/vplanet/status", vec![]);
        if let Ok((n, _)) = client.recv_from(&mut buf) {
            let (_, packet) = rosc::decoder::decode_udp(&buf[..n]).expect("the reply is OSC");
            let OscPacket::Message(m) = packet else {
                panic!("the reply is a message, got {packet:?}");
            };
            assert_eq!(m.addr, "/vplanet/status");
            match m.args.as_slice() {
                [
                    OscType::Float(t),
                    OscType::Int(p),
                    OscType::String(preset),
                    OscType::Float(fade),
                    OscType::Float(show),
                    OscType::Int(delivered),
                    OscType::Int(applied),
                ] => {
                    return Status {
                        sim_time: *t,
                        paused: *p == 1,
                        preset: preset.clone(),
                        fade: *fade,
                        show_time: *show,
                        delivered: *delivered,
                        applied: *applied,
                    };
                }
                other => panic!("status arguments must be f i s f f i i, got {other:?}"),
            }
        }
        assert!(
            Instant::now() < until,
            "no /vplanet/status reply within {deadline:?}"
        );
    }
}

/// Polls the status until `f` holds, within `deadline`, looking only at replies that
/// reflect every command delivered before them.
fn status_until(
    client: &UdpSocket,
    to: SocketAddr,
    what: &str,
    f: impl Fn(&Status) -> bool,
) -> Status {
    let until = Instant::now() + DEADLINE;
    loop {
        let s = status(client, to, DEADLINE);
        if s.acknowledged() && f(&s) {
            return s;
        }
        assert!(
            Instant::now() < until,
            "{what}: not within {DEADLINE:?}: {s:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The first status that answers a request sent after everything sent since `earlier`
/// (whose delivered count it exceeds: `marker` is a command sent last, which changes
/// nothing the caller checks) and reflects all of it.
fn status_after(client: &UdpSocket, to: SocketAddr, earlier: &Status, marker: &str) -> Status {
    send(client, to, marker, vec![]);
    status_until(client, to, &format!("the commands before {marker}"), |s| {
        s.delivered > earlier.delivered
    })
}

/// The show's stderr, line by line, read on a thread (so the pipe never fills).
fn stderr_lines(child: &mut Child) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    let err = child.stderr.take().expect("stderr piped");
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// Waits for the show's "OSC listening on ADDR" line; returns the address and the lines
/// seen so far.
fn osc_address(child: &mut Child, lines: &mpsc::Receiver<String>) -> (SocketAddr, Vec<String>) {
    let until = Instant::now() + START_DEADLINE;
    let mut seen = Vec::new();
    loop {
        match lines.recv_timeout(Duration::from_millis(200)) {
            Ok(l) => {
                if let Some(rest) = l.split("OSC listening on ").nth(1) {
                    let a = rest.split_whitespace().next().unwrap_or_default();
                    let a: SocketAddr = a.parse().expect("a socket address");
                    seen.push(l);
                    return (a, seen);
                }
                seen.push(l);
            }
            Err(_) => {
                if let Some(s) = child.try_wait().expect("wait") {
                    panic!(
                        "the show ended ({s:?}) before listening:\n{}",
                        seen.join("\n")
                    );
                }
            }
        }
        assert!(
            Instant::now() < until,
            "no OSC address within {START_DEADLINE:?}:\n{}",
            seen.join("\n")
        );
    }
}

/// A program started under OSC control, and the test's ends of it.
struct Launched {
    child: Child,
    /// Kills the program's process group if the test fails.
    _kill: common::KillGroupOnPanic,
    lines: mpsc::Receiver<String>,
    /// Where it listens.
    to: SocketAddr,
    /// The test's socket (500 ms read timeout).
    client: UdpSocket,
}

/// Starts `cmd` (a program given `--osc 0`) in its own process group, reads its stderr
/// until it logs the OSC address, and opens the test's socket.
fn launch(mut cmd: Command) -> Launched {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("start the program");
    let _kill = common::KillGroupOnPanic::of(&child);
    let lines = stderr_lines(&mut child);
    let (to, _) = osc_address(&mut child, &lines);
    let client = UdpSocket::bind("127.0.0.1:0").expect("client socket");
    client
        .set_read_timeout(Some(Duration::from_millis(500)))
        .expect("timeout");
    Launched {
        child,
        _kill,
        lines,
        to,
        client,
    }
}

/// Sends `/vplanet/quit` and waits (at most [`DEADLINE`]) for the show to exit; returns
/// its status and the stderr lines not read yet.
fn quit(
    client: &UdpSocket,
    to: SocketAddr,
    child: &mut Child,
    lines: &mpsc::Receiver<String>,
) -> (std::process::ExitStatus, Vec<String>) {
    send(client, to, "/vplanet/quit", vec![]);
    let until = Instant::now() + DEADLINE;
    let code = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if Instant::now() > until {
            let _ = child.kill();
            panic!("the show did not exit within {DEADLINE:?} of /vplanet/quit");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    (code, lines.try_iter().collect())
}

#[test]
fn osc_drives_a_real_show_status_pause_malformed_burst_fade_quit_under_xvfb() {
    let dir = scratch("drive");
    let config = dir.join("show.toml");
    let mut cmd = common::xvfb_run("1024x768x24");
    cmd.arg(BIN);
    common::small_show_args(&mut cmd, &config, "256x256");
    // Port 0: the system picks a free port; the show logs the one bound.
    cmd.args(["--osc", "0"]);
    let Launched {
        mut child,
        _kill,
        lines,
        to,
        client,
    } = launch(cmd);
    assert!(
        to.ip().is_loopback(),
        "a bare port listens on loopback: {to}"
    );

    // The status reply, once the show's frame loop has published one (the preset is
    // set from the first frame on; before that the board holds the empty default).
    let s = status_until(&client, to, "the first published status", |s| {
        !s.preset.is_empty()
    });
    assert_eq!(s.preset, "paper-delta-0.5");
    assert!(!s.paused, "the show starts running: {s:?}");
    assert_eq!(s.fade, 1.0, "the show starts at full brightness: {s:?}");
    assert_eq!(s.show_time, -1.0, "no show loaded: show time -1: {s:?}");
    assert!(s.sim_time.is_finite() && s.sim_time >= 0.0, "{s:?}");

    send(&client, to, "/vplanet/pause", vec![]);
    let paused = status_until(&client, to, "paused after /vplanet/pause", |s| s.paused);

    // A burst of malformed packets of every kind (40 each), and show commands that have
    // no show to act on. None may change the state or stop the answers.
    for k in 0..40u8 {
        client
            .send_to(&[0xde, 0xad, k, 0xbe, 0xef], to)
            .expect("send junk");
        send(
            &client,
            to,
            "/vplanet/speed",
            vec![OscType::String("fast".into())],
        );
        send(&client, to, "/vplanet/speed", vec![]);
        send(&client, to, "/vplanet/speed", vec![OscType::Float(100.0)]);
        send(&client, to, "/vplanet/fade", vec![OscType::Float(-3.0)]);
        send(&client, to, "/vplanet/nowhere", vec![]);
        send(&client, to, "/vplanet/resume", vec![OscType::Int(1)]);
        send(&client, to, "/vplanet/show/go", vec![]);
    }
    // Pause again (the show is paused: no change) and read a status that reflects the
    // whole burst.
    let after = status_after(&client, to, &paused, "/vplanet/pause");
    assert!(after.paused, "malformed input must not resume: {after:?}");
    assert_eq!(
        after.fade, 1.0,
        "an out-of-range fade is refused: {after:?}"
    );
    assert_eq!(after.preset, paused.preset);

    // A valid fade after the burst is carried out (at once: no seconds given).
    send(&client, to, "/vplanet/fade", vec![OscType::Float(0.25)]);
    let faded = status_until(&client, to, "fade 0.25", |s| s.fade == 0.25);
    assert!(faded.paused);

    let (code, rest) = quit(&client, to, &mut child, &lines);
    assert!(
        code.success(),
        "/vplanet/quit must exit 0 ({code:?}):\n{}",
        rest.join("\n")
    );
    // The quit path saves the settings: the fade set over OSC is in the file.
    let saved = std::fs::read_to_string(&config).expect("settings saved on quit");
    let table: toml::Table = saved.parse().expect("a complete TOML file");
    let fade = table
        .get("dome")
        .and_then(|d| d.get("fade"))
        .and_then(toml::Value::as_float);
    assert_eq!(fade, Some(0.25), "saved settings:\n{saved}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bad mesh is refused by the command line with file:line, before the display is
/// even looked for (no DISPLAY here: a check made after it would report that instead).
#[test]
fn show_warp_with_a_bad_mesh_is_refused_before_any_window() {
    let dir = scratch("badmesh");
    let bad = dir.join("bad.data");
    std::fs::write(&bad, "2\n2 2\n0 0 0 0 1\n0 0 0 0 x\n0 0 0 0 1\n0 0 0 0 1\n").unwrap();
    let out = Command::new(BIN)
        .args(["show", "--windowed", "--no-config", "--warp"])
        .arg(&bad)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("run vplanet");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a bad mesh must fail:\n{stderr}");
    assert!(
        stderr.contains("bad.data:4") && stderr.contains("not a number"),
        "file:line and what is wrong:\n{stderr}"
    );
    assert!(
        !stderr.contains("no display"),
        "refused before the display is looked for:\n{stderr}"
    );
    // A warp with a 360° projection is refused the same way.
    let out = Command::new(BIN)
        .args([
            "show",
            "--no-config",
            "--warp",
            "mirror-16x9",
            "--projection",
            "equirect",
        ])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("run vplanet");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("--warp"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reads an 8-bit RGB or RGBA PNG: size, channels and pixels.
fn read_png(path: &Path) -> ([u32; 2], usize, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    ));
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size().expect("png size")];
    let info = reader.next_frame(&mut buf).expect("png frame");
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("RGB(A) screenshots, got {other:?}"),
    };
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    ([info.width, info.height], channels, buf)
}

/// `show --warp` draws the mesh at the dome window's own resolution: an identity mesh
/// whose left column of nodes is "not drawn" (i = -1) leaves the window's left half
/// exactly black (the pass clears to black and draws no triangle there), while the
/// right half shows the cloud (the domemaster's right half: the cloud sits at the
/// centre of the fisheye, so pixels right of the centre are lit).
#[test]
fn show_warp_draws_the_mesh_at_the_dome_window_resolution_under_xvfb() {
    let dir = scratch("warp");
    let mesh = dir.join("half.data");
    // 3 x 2 nodes, x = -1, 0, 1 (square projector), bottom row first.
    let mut text = String::from("2\n3 2\n");
    for y in [-1.0f32, 1.0] {
        for x in [-1.0f32, 0.0, 1.0] {
            let i = if x < 0.0 { -1.0 } else { 1.0 };
            text.push_str(&format!(
                "{x} {y} {} {} {i}\n",
                (x + 1.0) / 2.0,
                (y + 1.0) / 2.0
            ));
        }
    }
    std::fs::write(&mesh, text).unwrap();
    let shots = dir.join("shots");
    let mut cmd = common::xvfb_run("1024x768x24");
    cmd.arg(BIN);
    // Not square: the warp fills the window at its own size and aspect.
    common::small_show_args(&mut cmd, &dir.join("show.toml"), "320x240");
    cmd.args(["--exit-after-frames", "3", "--warp"]);
    cmd.arg(&mesh);
    cmd.arg("--screenshot-dir").arg(&shots);
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("start the show");
    let _kill = common::KillGroupOnPanic::of(&child);
    let lines = stderr_lines(&mut child);
    let until = Instant::now() + START_DEADLINE;
    let code = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if Instant::now() > until {
            let _ = child.kill();
            panic!("the warped show did not exit within {START_DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let err: Vec<String> = lines.try_iter().collect();
    assert!(code.success(), "{code:?}:\n{}", err.join("\n"));
    let ([w, h], channels, px) = read_png(&shots.join("dome.png"));
    assert_eq!([w, h], [320, 240], "the dome window's resolution");
    let luma = |x: u32, y: u32| {
        let i = channels * (y * w + x) as usize;
        u32::from(px[i]) + u32::from(px[i + 1]) + u32::from(px[i + 2])
    };
    // Left of the centre column (minus one pixel for the rasteriser's edge rule).
    let left_max = (0..h)
        .flat_map(|y| (0..w / 2 - 1).map(move |x| (x, y)))
        .map(|(x, y)| luma(x, y))
        .max()
        .unwrap();
    assert_eq!(
        left_max, 0,
        "nodes with i < 0 are not drawn: the left half is black"
    );
    let right_lit = (0..h)
        .flat_map(|y| (w / 2 + 1..w).map(move |x| (x, y)))
        .filter(|&(x, y)| luma(x, y) > 0)
        .count();
    assert!(
        right_lit > 100,
        "the right half shows the cloud: {right_lit} lit pixels of {}",
        (w / 2 - 1) * h
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// With a show loaded (`--show`, standing by at 0): `/vplanet/show/go` runs the show
/// clock (the status' show time grows, not paused), `/vplanet/show/pause` stops it (two
/// replies agree, paused), `/vplanet/show/cue 2` sets it to key 2's time exactly, a cue
/// past the last key is refused and changes nothing; `/vplanet/quit` exits 0.
#[test]
fn osc_show_commands_act_on_a_loaded_show_under_xvfb() {
    let dir = scratch("showcmds");
    let show = dir.join("cues.toml");
    std::fs::write(
        &show,
        "[[key]]\nt = 0\nfade = 1\n[[key]]\nt = 2.5\nheading_deg = 40\n\
         [[key]]\nt = 7.25\nheading_deg = 80\n",
    )
    .unwrap();
    let mut cmd = common::xvfb_run("1024x768x24");
    cmd.arg(BIN);
    common::small_show_args(&mut cmd, &dir.join("show.toml"), "192x192");
    cmd.args(["--osc", "0", "--show"]).arg(&show);
    let Launched {
        mut child,
        _kill,
        lines,
        to,
        client,
    } = launch(cmd);

    let s = status_until(&client, to, "the first published status", |s| {
        !s.preset.is_empty()
    });
    assert_eq!(s.show_time, 0.0, "a loaded show stands by at 0: {s:?}");
    assert!(s.paused, "standing by, the simulation waits for Go: {s:?}");

    send(&client, to, "/vplanet/show/go", vec![]);
    let going = status_until(&client, to, "the show clock runs after go", |s| {
        s.show_time > 0.0 && !s.paused
    });
    send(&client, to, "/vplanet/show/pause", vec![]);
    let a = status_until(&client, to, "paused after show/pause", |s| s.paused);
    std::thread::sleep(Duration::from_millis(300));
    let b = status(&client, to, DEADLINE);
    assert!(a.show_time >= going.show_time, "{going:?} {a:?}");
    assert_eq!(a.show_time, b.show_time, "the clock stands while paused");

    send(&client, to, "/vplanet/show/cue", vec![OscType::Int(2)]);
    let cued = status_until(&client, to, "cue 2", |s| s.show_time == 7.25);
    assert!(cued.paused, "a jump keeps the show standing by: {cued:?}");
    send(&client, to, "/vplanet/show/cue", vec![OscType::Int(3)]);
    let refused = status_after(&client, to, &cued, "/vplanet/show/pause");
    assert_eq!(
        refused.show_time, 7.25,
        "cue 3 (no such key) changes nothing"
    );
    send(&client, to, "/vplanet/show/cue", vec![OscType::Float(1.0)]);
    let after = status_until(&client, to, "cue 1 after a refused cue 3", |s| {
        s.show_time == 2.5
    });
    assert!(after.paused);

    let (code, rest) = quit(&client, to, &mut child, &lines);
    assert!(code.success(), "{code:?}:\n{}", rest.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The show's state as the feedback sends it: each update's values by name (an update
/// ends with its `view` message).
fn next_update(feedback: &UdpSocket) -> Option<std::collections::HashMap<String, OscType>> {
    let mut buf = [0u8; rosc::decoder::MTU];
    let mut values = std::collections::HashMap::new();
    let until = Instant::now() + Duration::from_secs(2);
    while Instant::now() < until {
        let Ok((n, _)) = feedback.recv_from(&mut buf) else {
            continue;
        };
        let Ok((_, OscPacket::Message(m))) = rosc::decoder::decode_udp(&buf[..n]) else {
            panic!("feedback comes as OSC messages");
        };
        let name = m.addr.trim_start_matches("/vplanet/state/").to_owned();
        let last = name == "view";
        values.insert(name, m.args.into_iter().next()?);
        if last {
            return Some(values);
        }
    }
    None
}

/// Waits for a feedback update that reflects every command delivered before the
/// status request made now (its `applied` count at least the status's delivered) and
/// for which `f` holds.
fn feedback_until(
    client: &UdpSocket,
    to: SocketAddr,
    feedback: &UdpSocket,
    what: &str,
    f: impl Fn(&std::collections::HashMap<String, OscType>) -> bool,
) -> std::collections::HashMap<String, OscType> {
    let delivered = status(client, to, DEADLINE).delivered;
    let until = Instant::now() + DEADLINE;
    loop {
        if let Some(u) = next_update(feedback)
            && matches!(u.get("applied"), Some(OscType::Int(a)) if *a >= delivered)
            && f(&u)
        {
            return u;
        }
        assert!(Instant::now() < until, "{what}: not within {DEADLINE:?}");
    }
}

/// Every explicit command sets its state whatever the state before (sent twice, and
/// after the opposite), as the feedback to a `--osc-feedback` receiver reports it; the
/// receiver gets the state without asking.
#[test]
fn explicit_commands_set_their_state_whatever_it_was() {
    let dir = scratch("explicit");
    let config = dir.join("show.toml");
    let feedback = UdpSocket::bind("127.0.0.1:0").expect("feedback socket");
    feedback
        .set_read_timeout(Some(Duration::from_millis(100)))
        .expect("timeout");
    let mut cmd = common::xvfb_run("1024x768x24");
    cmd.arg(BIN);
    common::small_show_args(&mut cmd, &config, "256x256");
    cmd.args(["--osc", "0", "--osc-feedback"])
        .arg(feedback.local_addr().unwrap().to_string());
    let Launched {
        mut child,
        _kill,
        lines,
        to,
        client,
    } = launch(cmd);
    status_until(&client, to, "the first published status", |s| {
        !s.preset.is_empty()
    });
    let int = |v: i32| {
        move |u: &std::collections::HashMap<String, OscType>, k: &str| {
            u.get(k) == Some(&OscType::Int(v))
        }
    };
    for (address, args, key, want) in [
        ("/vplanet/pause", OscType::Int(1), "paused", 1),
        ("/vplanet/pause", OscType::Int(1), "paused", 1),
        ("/vplanet/pause", OscType::Int(0), "paused", 0),
        ("/vplanet/pause", OscType::Int(0), "paused", 0),
        ("/vplanet/pause", OscType::Bool(true), "paused", 1),
        ("/vplanet/freeze_range", OscType::Int(1), "freeze_range", 1),
        ("/vplanet/freeze_range", OscType::Int(1), "freeze_range", 1),
        ("/vplanet/freeze_range", OscType::Int(0), "freeze_range", 0),
        ("/vplanet/freeze_range", OscType::Int(0), "freeze_range", 0),
    ] {
        send(&client, to, address, vec![args.clone()]);
        let is = int(want);
        feedback_until(
            &client,
            to,
            &feedback,
            &format!("{address} {args:?}"),
            |u| is(u, key),
        );
    }
    for (args, want) in [
        (OscType::Int(1), 0.0),
        (OscType::Int(1), 0.0),
        (OscType::Int(0), 1.0),
        (OscType::Int(0), 1.0),
    ] {
        send(&client, to, "/vplanet/blackout", vec![args.clone()]);
        feedback_until(&client, to, &feedback, &format!("blackout {args:?}"), |u| {
            u.get("fade") == Some(&OscType::Float(want))
        });
    }
    for view in ["face-on", "face-on", "edge-on", "orbit", "orbit"] {
        send(
            &client,
            to,
            "/vplanet/view",
            vec![OscType::String(view.into())],
        );
        feedback_until(&client, to, &feedback, &format!("view {view}"), |u| {
            u.get("view") == Some(&OscType::String(view.into()))
        });
    }
    let (code, rest) = quit(&client, to, &mut child, &lines);
    assert!(code.success(), "{code:?}:\n{}", rest.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A real show chases Art-Net timecode (a test sender at 30 frames per second): the
/// show time follows the source (to within the status reply's own age, bounded here at
/// 0.25 s), the chase's lock is Go (not paused); a jump back restarts the run (the
/// simulation time falls back), and when the stream stops the show holds: paused, the
/// show time standing.
#[test]
fn a_real_show_chases_art_net_timecode() {
    use vplanet::show::chase::{Timecode, TimecodeRate, art_timecode_packet};
    let dir = scratch("chase");
    let show = dir.join("chase.toml");
    std::fs::write(
        &show,
        "[[key]]\nt = 0\nfade = 1\ntime_scale = 1\n[[key]]\nt = 30\nheading_deg = 40\n",
    )
    .unwrap();
    let mut cmd = common::xvfb_run("1024x768x24");
    cmd.arg(BIN);
    common::small_show_args(&mut cmd, &dir.join("show.toml"), "192x192");
    cmd.args(["--osc", "0", "--chase", "artnet=127.0.0.1:0", "--show"])
        .arg(&show);
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("start the show");
    let _kill = common::KillGroupOnPanic::of(&child);
    let lines = stderr_lines(&mut child);
    let (to, seen) = osc_address(&mut child, &lines);
    let artnet: SocketAddr = seen
        .iter()
        .find_map(|l| l.split("chasing Art-Net on ").nth(1))
        .unwrap_or_else(|| panic!("no chase line in:\n{}", seen.join("\n")))
        .trim()
        .parse()
        .expect("the Art-Net address");
    let client = UdpSocket::bind("127.0.0.1:0").expect("client socket");
    client
        .set_read_timeout(Some(Duration::from_millis(500)))
        .expect("timeout");
    status_until(&client, to, "the first published status", |s| {
        !s.preset.is_empty()
    });

    // The sender: source time `from + k/30` for `frames` frames, then returns.
    let send_stream = move |from: f64, frames: u64| {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let start = Instant::now();
        for k in 0..frames {
            let due = start + Duration::from_secs_f64(k as f64 / 30.0);
            if let Some(w) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(w);
            }
            let n = (from * 30.0).round() as u64 + k;
            let tc = Timecode {
                hours: 0,
                minutes: (n / 1800) as u8,
                seconds: (n / 30 % 60) as u8,
                frames: (n % 30) as u8,
                rate: TimecodeRate::Smpte30,
            };
            socket.send_to(&art_timecode_packet(tc), artnet).unwrap();
        }
    };
    let begin = Instant::now();
    let stream = std::thread::spawn(move || send_stream(2.0, 30 * 6));
    // Locked: Go, and the show time follows the source.
    let s = status_until(&client, to, "locked and playing", |s| {
        !s.paused && s.show_time >= 2.0
    });
    assert!(s.show_time < 9.0, "{s:?}");
    // (wall time asked, show time replied); the status is published once per frame,
    // so a reply is as old as the frame that wrote it: the bound below is 0.25 s plus
    // the longest interval seen between two different show times in the replies (the
    // frame period on this machine, long on a loaded software adapter).
    let mut samples: Vec<(f64, f64)> = Vec::new();
    while begin.elapsed() < Duration::from_secs(5) {
        let asked = begin.elapsed().as_secs_f64();
        let s = status(&client, to, DEADLINE);
        if s.show_time >= 2.0 {
            samples.push((asked, f64::from(s.show_time)));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(samples.len() >= 10, "{} replies checked", samples.len());
    let mut update_s = 0.0f64;
    let mut since = samples[0];
    for &(asked, show) in &samples[1..] {
        if show != since.1 {
            update_s = update_s.max(asked - since.0);
            since = (asked, show);
        }
    }
    let allowed = 0.25 + update_s;
    for &(asked, show) in &samples {
        let source = 2.0 + asked;
        assert!(
            (show - source).abs() < allowed,
            "show time {show} against the source's {source:.3} (allowed {allowed:.3} s: \
             0.25 + the longest status update interval {update_s:.3} s)"
        );
    }
    stream.join().unwrap();
    let before_jump = status(&client, to, DEADLINE);

    // A jump back to 1 s restarts the run: the simulation time falls back.
    let stream = std::thread::spawn(move || send_stream(1.0, 30 * 2));
    let back = status_until(&client, to, "the jump back", |s| {
        s.show_time < 2.5 && s.sim_time < before_jump.sim_time
    });
    assert!(!back.paused, "{back:?}");
    stream.join().unwrap();

    // The stream stopped: held (paused, the show time standing).
    let held = status_until(&client, to, "held after the stream stopped", |s| s.paused);
    std::thread::sleep(Duration::from_millis(500));
    let later = status(&client, to, DEADLINE);
    assert_eq!(later.show_time, held.show_time, "the held clock moved");
    assert!(later.paused);

    let (code, rest) = quit(&client, to, &mut child, &lines);
    assert!(code.success(), "{code:?}:\n{}", rest.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `vplanet explore --osc`: a real explorer under xvfb runs, pauses, restarts one run
/// at a new δ and scrubs back by OSC; its status names the runs with their δ and the
/// scrub time; commands of the show and bad runs are refused and change nothing; quit
/// exits 0.
#[test]
fn osc_drives_the_explorer_runs_under_xvfb() {
    let mut cmd = common::xvfb_run("2400x1200x24");
    cmd.arg(BIN)
        .args(["explore", "--deltas", "0.1,0.8", "--particles", "3000"])
        .args([
            "--set",
            "simulation.grid=32",
            "--set",
            "simulation.levels=1",
        ])
        .args(["--size", "256", "--time-scale", "3", "--osc", "0"]);
    let Launched {
        mut child,
        _kill,
        lines,
        to,
        client,
    } = launch(cmd);

    let running = status_until(&client, to, "the runs advance", |s| {
        s.preset == "explore: δ = 0.1, δ = 0.8" && s.sim_time > 0.2 && !s.paused
    });
    send(&client, to, "/vplanet/explore/pause", vec![]);
    let paused = status_after(&client, to, &running, "/vplanet/explore/pause");
    assert!(paused.paused, "{paused:?}");
    let held = paused.sim_time;
    std::thread::sleep(Duration::from_millis(300));
    let still = status(&client, to, DEADLINE);
    assert_eq!(still.sim_time, held, "paused: the shown time stays");

    send(
        &client,
        to,
        "/vplanet/explore/delta",
        vec![OscType::Int(1), OscType::Float(0.3)],
    );
    send(
        &client,
        to,
        "/vplanet/explore/time",
        vec![OscType::Float(0.1)],
    );
    let changed = status_until(&client, to, "run 1 at δ = 0.3, shown at t = 0.1", |s| {
        s.preset == "explore: δ = 0.1, δ = 0.3" && (s.sim_time - 0.1).abs() < 1e-6
    });
    assert!(changed.paused, "a scrub pauses: {changed:?}");

    // Refused, nothing changes: the show's commands, a run that is not there, a
    // negative time.
    send(&client, to, "/vplanet/show/go", vec![]);
    send(&client, to, "/vplanet/delta", vec![OscType::Float(0.5)]);
    send(
        &client,
        to,
        "/vplanet/explore/delta",
        vec![OscType::Int(4), OscType::Float(0.5)],
    );
    send(
        &client,
        to,
        "/vplanet/explore/time",
        vec![OscType::Float(-2.0)],
    );
    let after = status_after(&client, to, &changed, "/vplanet/explore/pause");
    assert_eq!(after.preset, "explore: δ = 0.1, δ = 0.3", "{after:?}");
    assert!((after.sim_time - 0.1).abs() < 1e-6, "{after:?}");

    let (code, rest) = quit(&client, to, &mut child, &lines);
    assert!(code.success(), "exit {code:?}: {}", rest.join("\n"));
    let summary = rest
        .iter()
        .find(|l| l.starts_with("explorer: t = "))
        .unwrap_or_else(|| panic!("no summary: {}", rest.join("\n")));
    assert!(
        summary.contains("paused") && summary.contains("δ = 0.3 ("),
        "{summary}"
    );
}
