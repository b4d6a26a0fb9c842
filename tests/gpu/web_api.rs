//! `vplanet show --web` driven through its JSON API by a plain HTTP client: a real show
//! under `xvfb-run` (lavapipe). Every action is applied (the status says so), every bad
//! value is refused with a 4xx naming the field, a network bind refuses every request
//! without the token (401, counted), an oversized body is refused (413), bad flags are
//! refused before any window, and a burst of 1000 requests leaves the frame loop's
//! frame times within the same run's own spread with every accepted command applied.
//!
//! Every wait has a generous deadline whose expiry fails the test; the frame-time check
//! compares the run with itself, never with a fixed time. The shows run one at a time
//! (a lock), so that no test's frames compete with another show's.

use crate::common;

use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::common::web::{WebShow, get, post, request, scratch};
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_vplanet");
/// One show at a time.
static SHOWS: Mutex<()> = Mutex::new(());

fn one_show() -> std::sync::MutexGuard<'static, ()> {
    SHOWS.lock().unwrap_or_else(|e| e.into_inner())
}

fn close(a: &Value, b: f64) -> bool {
    a.as_f64().is_some_and(|a| (a - b).abs() < 1e-4)
}

/// Posts `action` with `body`, expecting 200 (carried out).
fn apply(show: &WebShow, action: &str, body: &str) {
    let r = post(show.connect_addr(), action, body, None);
    assert_eq!(r.status, 200, "{action} {body}: {}", r.text());
    assert_eq!(r.json()["applied"], true, "{action}: {}", r.text());
}

#[test]
fn every_action_is_applied_and_shown_in_the_status() {
    let _one = one_show();
    let dir = scratch("actions");
    let show = WebShow::start(BIN, &dir, &["--web", "0", "--show", "two-arms"]);
    assert!(show.addr.ip().is_loopback(), "a bare port is loopback");
    let st = |what: &str, f: &dyn Fn(&Value) -> bool| show.status_until(None, what, f);
    st("the first state", &|s| s["seq"].as_u64() > Some(0));

    apply(&show, "show/go", "{}");
    st("show playing", &|s| s["show"]["playing"] == true);
    apply(&show, "show/pause", "{}");
    st("show standing", &|s| s["show"]["playing"] == false);
    apply(&show, "show/cue", r#"{"cue": 2}"#);
    st("cue 2", &|s| {
        s["show"]["cue"] == 2 && close(&s["show"]["time_s"], 14.0)
    });
    apply(&show, "pause", r#"{"paused": true}"#);
    st("paused", &|s| s["paused"] == true);
    apply(&show, "resume", "{}");
    st("running", &|s| s["paused"] == false);
    apply(&show, "pause", "{}");
    st("paused (bare form)", &|s| s["paused"] == true);
    apply(&show, "pause", r#"{"paused": false}"#);
    apply(&show, "speed", r#"{"value": 0.75}"#);
    st("speed", &|s| close(&s["speed"], 0.75));
    apply(&show, "fade", r#"{"level": 0.25}"#);
    st("fade at once", &|s| close(&s["fade"], 0.25));
    apply(&show, "fade", r#"{"level": 0.75, "seconds": 60}"#);
    st("fade in progress", &|s| close(&s["fading_to"], 0.75));
    apply(&show, "blackout", "{}");
    st("blackout", &|s| {
        close(&s["fade"], 0.0) && s["fading_to"].is_null()
    });
    apply(&show, "blackout", r#"{"on": false}"#);
    st("blackout off", &|s| close(&s["fade"], 1.0));
    apply(&show, "dome/fade", r#"{"value": 0.5}"#);
    st("dome/fade", &|s| close(&s["fade"], 0.5));
    apply(&show, "freeze_range", r#"{"on": true}"#);
    st("frozen", &|s| s["freeze_range"] == true);
    apply(&show, "freeze_range", r#"{"on": false}"#);
    st("released", &|s| s["freeze_range"] == false);
    for view in ["face-on", "edge-on", "orbit"] {
        apply(&show, "view", &format!(r#"{{"name": "{view}"}}"#));
        st(view, &|s| s["view"] == view);
    }
    apply(&show, "temperature", r#"{"value": 0.2}"#);
    st("temperature", &|s| close(&s["temperature"], 0.2));
    apply(&show, "delta", r#"{"value": 0.3}"#);
    st("delta", &|s| close(&s["delta"], 0.3));
    apply(&show, "preset", r#"{"name": "paper-delta-0.8"}"#);
    st("preset", &|s| {
        s["preset"] == "paper-delta-0.8" && close(&s["delta"], 0.8)
    });
    let before = st("time runs", &|s| s["sim_time"].as_f64() > Some(0.05));
    apply(&show, "restart", "{}");
    st("restarted", &|s| {
        s["sim_time"].as_f64() < before["sim_time"].as_f64()
    });
    apply(&show, "panels", r#"{"on": false}"#);
    apply(&show, "panels", r#"{"on": true}"#);
    // The page and the preview.
    let page = get(show.connect_addr(), "/", None);
    assert_eq!(page.status, 200);
    assert!(page.text().contains("/api/events"), "the page");
    let until = Instant::now() + common::web::DEADLINE;
    let png = loop {
        let r = get(show.connect_addr(), "/api/preview.png", None);
        if r.status == 200 {
            break r;
        }
        assert!(Instant::now() < until, "no preview: {}", r.text());
        std::thread::sleep(Duration::from_millis(200));
    };
    assert_eq!(png.header("content-type"), Some("image/png"));
    assert_eq!(&png.body[1..4], b"PNG");
    let s = st("counts", &|s| s["commands"]["applied"] == 24);
    assert_eq!(s["commands"]["refused"], 0, "{s}");
    assert!(show.stop().success(), "the show exits 0 on SIGTERM");
}

/// `(action, body, status, field)`: a bad value or a malformed request.
const BAD: &[(&str, &str, u16, Option<&str>)] = &[
    ("delta", r#"{"value": 20}"#, 422, Some("value")),
    ("delta", r#"{"value": -1}"#, 422, Some("value")),
    ("delta", r#"{"value": "a lot"}"#, 400, Some("value")),
    ("delta", r#"{}"#, 400, Some("value")),
    ("temperature", r#"{"value": -0.5}"#, 422, Some("value")),
    ("temperature", r#"{"value": 2e6}"#, 422, Some("value")),
    ("speed", r#"{"value": 0}"#, 422, Some("value")),
    ("speed", r#"{"value": 50}"#, 422, Some("value")),
    ("fade", r#"{"level": 1.5}"#, 422, Some("level")),
    (
        "fade",
        r#"{"level": 0.5, "seconds": 601}"#,
        422,
        Some("seconds"),
    ),
    ("fade", r#"{"seconds": 1}"#, 400, Some("level")),
    ("blackout", r#"{"on": 2}"#, 422, Some("on")),
    ("pause", r#"{"paused": "yes"}"#, 400, Some("paused")),
    ("freeze_range", r#"{"on": 0.5}"#, 422, Some("on")),
    ("view", r#"{"name": "sideways"}"#, 422, Some("name")),
    ("panels", r#"{}"#, 400, Some("on")),
    ("preset", r#"{"name": "/etc/passwd"}"#, 422, Some("name")),
    (
        "preset",
        r#"{"name": "../presets/two-arms.toml"}"#,
        422,
        Some("name"),
    ),
    ("show/cue", r#"{"cue": -1}"#, 422, Some("cue")),
    ("show/cue", r#"{"cue": 1.5}"#, 400, Some("cue")),
    ("dome/exposure", r#"{"value": -1}"#, 422, Some("value")),
    ("dome/tilt_deg", r#"{"value": 500}"#, 422, Some("value")),
    ("delta", r#"{"value": 0.5, "also": 1}"#, 400, Some("also")),
    ("delta", "[0.5]", 400, None),
    ("delta", "{not json", 400, None),
    ("quit", "{}", 404, None),
    ("dome/nonsense", r#"{"value": 1}"#, 404, None),
];

#[test]
fn every_bad_value_is_refused_naming_the_field() {
    let _one = one_show();
    let dir = scratch("bad");
    let show = WebShow::start(BIN, &dir, &["--web", "0", "--show", "two-arms"]);
    let to = show.connect_addr();
    let before = show.status_until(None, "the first state", |s| s["seq"].as_u64() > Some(0));
    for (action, body, status, field) in BAD {
        let r = post(to, action, body, None);
        assert_eq!(r.status, *status, "{action} {body}: {}", r.text());
        let j = r.json();
        let error = j["error"].as_str().expect("an error in words");
        assert_eq!(j["field"].as_str(), *field, "{action} {body}: {j}");
        if let Some(f) = field {
            assert!(
                error.contains(f),
                "{action} {body}: the field in words: {error}"
            );
        }
        if *status == 422 {
            // The value given and the allowed values, in words.
            let given = &j["value"];
            assert!(!given.is_null(), "{action} {body}: the value: {j}");
            assert!(
                error.contains("allowed") || error.contains("outside") || error.contains(">="),
                "{action} {body}: the allowed range in words: {error}"
            );
        }
    }
    // Refused by the show itself: a cue past the last key (422) names the range.
    let r = post(to, "show/cue", r#"{"cue": 99}"#, None);
    assert_eq!(r.status, 422, "{}", r.text());
    assert!(
        r.json()["error"].as_str().unwrap().contains("99"),
        "{}",
        r.text()
    );
    // Not JSON by its content type; a GET of an action; no such page.
    let r = request(
        to,
        "POST",
        "/api/pause",
        &[("Content-Type", "text/plain")],
        b"{}",
    )
    .unwrap();
    assert_eq!(r.status, 415, "{}", r.text());
    assert_eq!(get(to, "/api/pause", None).status, 405);
    assert_eq!(get(to, "/etc/passwd", None).status, 404);
    let up = get(to, "/../../etc/passwd", None).status;
    assert!(matches!(up, 400 | 404), "{up}");
    // A foreign Host on a loopback remote without a token.
    let r = request(
        to,
        "GET",
        "/api/status",
        &[("Host", "attacker.example")],
        b"",
    )
    .unwrap();
    assert_eq!(r.status, 403, "{}", r.text());
    // Nothing refused changed the state.
    let after = show.status_until(None, "after", |s| s["commands"]["refused"] == 1);
    for k in [
        "paused",
        "preset",
        "delta",
        "temperature",
        "speed",
        "view",
        "freeze_range",
    ] {
        assert_eq!(before[k], after[k], "{k}");
    }
    assert_eq!(after["commands"]["applied"], 0, "{after}");
    assert!(show.stop().success());
}

#[test]
fn a_network_bind_refuses_every_request_without_the_token_and_oversized_bodies() {
    let _one = one_show();
    let dir = scratch("token");
    let token = "test-token-0123456789abcdef";
    let show = WebShow::start(BIN, &dir, &["--web", "0.0.0.0:0", "--web-token", token]);
    assert!(show.addr.ip().is_unspecified(), "{}", show.addr);
    assert_eq!(
        show.token().as_deref(),
        Some(token),
        "the printed address has it"
    );
    let to = show.connect_addr();
    let json = [("Content-Type", "application/json")];
    let wrong = [
        ("Content-Type", "application/json"),
        ("Authorization", "Bearer test-token-0123456789abcdeX"),
    ];
    let refused = [
        request(to, "GET", "/", &[], b"").unwrap(),
        request(to, "GET", "/api/status", &[], b"").unwrap(),
        request(to, "GET", "/api/events", &[], b"").unwrap(),
        request(to, "GET", "/api/preview.png", &[], b"").unwrap(),
        request(to, "POST", "/api/pause", &json, b"{}").unwrap(),
        request(to, "POST", "/api/pause", &wrong, b"{}").unwrap(),
        request(to, "GET", "/api/status?token=nope", &[], b"").unwrap(),
        request(to, "POST", "/api/nonsense", &json, b"{}").unwrap(),
    ];
    for r in &refused {
        assert_eq!(r.status, 401, "{}", r.text());
        assert!(r.header("www-authenticate").is_some());
    }
    let q = format!("/?token={token}");
    assert_eq!(get(to, &q, None).status, 200, "the page with ?token=");
    let s = show.status_until(Some(token), "counted", |s| s["seq"].as_u64() > Some(0));
    assert_eq!(s["commands"]["unauthorized"], 8, "{s}");
    assert_eq!(s["paused"], false, "nothing refused was applied");
    let r = post(to, "pause", "{}", Some(token));
    assert_eq!(r.status, 200, "{}", r.text());
    show.status_until(Some(token), "paused", |s| s["paused"] == true);
    // Oversized bodies: a real one, and a declared length never sent.
    let big = format!(r#"{{"value": 0.5, "pad": "{}"}}"#, "x".repeat(20_000));
    let r = post(to, "delta", &big, Some(token));
    assert_eq!(r.status, 413, "{}", r.text());
    let bearer = format!("Bearer {token}");
    let r = raw_declared_length(to, &bearer, 1 << 40);
    assert!(r.starts_with("HTTP/1.1 413"), "{r}");
    let s = get(to, "/api/status", Some(token)).json();
    assert_eq!(s["delta"], 0.5, "no oversized body was applied: {s}");
    assert!(show.stop().success());
}

/// A POST that declares `length` bytes and sends 2: the answer, read at once.
fn raw_declared_length(to: std::net::SocketAddr, bearer: &str, length: u64) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(to).unwrap();
    s.set_read_timeout(Some(common::web::DEADLINE)).unwrap();
    write!(
        s,
        "POST /api/delta HTTP/1.1\r\nHost: x\r\nAuthorization: {bearer}\r\n\
         Content-Type: application/json\r\nContent-Length: {length}\r\n\r\n{{}}"
    )
    .unwrap();
    let mut buf = [0u8; 512];
    let n = s.read(&mut buf).unwrap();
    String::from_utf8_lossy(&buf[..n]).into_owned()
}

#[test]
fn bad_flags_are_refused_before_any_window() {
    for (args, words) in [
        (
            &["--web", "nonsense"][..],
            &["--web", "nonsense", "PORT"][..],
        ),
        (&["--web", "0.0.0.0:99999"], &["--web", "99999", "65535"]),
        (
            &["--web", "0.0.0.0:0", "--web-token", "short"],
            &["--web-token", "short", "16"],
        ),
        (
            &["--web", "0", "--web-token", "with space and long enough"],
            &["--web-token", "A-Z"],
        ),
        (&["--web-token", "0123456789abcdef0123"], &["--web"]),
    ] {
        let out = std::process::Command::new(BIN)
            .arg("show")
            .args(args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .expect("run vplanet");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} must be refused");
        for w in words {
            assert!(err.contains(w), "{args:?}: {w:?} in {err}");
        }
        assert!(
            !err.contains("no display"),
            "{args:?}: refused up front: {err}"
        );
    }
}

/// The frame log's `wall_ms` column from row `from` on.
fn frame_times(path: &std::path::Path, from: usize) -> Vec<f64> {
    let text = std::fs::read_to_string(path).expect("the frame log");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let col = header
        .iter()
        .position(|c| *c == "wall_ms")
        .expect("wall_ms");
    lines
        .filter(|l| l.split(',').count() == header.len())
        .skip(from)
        .filter_map(|l| l.split(',').nth(col)?.parse().ok())
        .collect()
}

fn rows(path: &std::path::Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |t| t.lines().count().saturating_sub(1))
}

fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn a_burst_of_1000_requests_keeps_frame_times_in_their_spread_and_applies_every_accepted_one() {
    let _one = one_show();
    let dir = scratch("burst");
    let log = dir.join("frames.csv");
    let log_arg = log.display().to_string();
    let show = WebShow::start(BIN, &dir, &["--web", "0", "--frame-log", &log_arg]);
    let to = show.connect_addr();
    show.status_until(None, "running", |s| s["sim_time"].as_f64() > Some(0.1));
    // The baseline: the same run's frames over a few seconds without requests.
    let start = rows(&log);
    std::thread::sleep(Duration::from_secs(6));
    let burst_start = rows(&log);
    let before = get(to, "/api/status", None).json();
    // 1000 requests from 50 clients at once, each a new connection.
    let results: Vec<u16> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..50)
            .map(|t| {
                scope.spawn(move || {
                    (0..20)
                        .map(|i| {
                            let level = f64::from(t * 20 + i) / 1000.0;
                            post(to, "fade", &format!(r#"{{"level": {level}}}"#), None).status
                        })
                        .collect::<Vec<u16>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let burst_end = rows(&log);
    let count = |c: u16| results.iter().filter(|&&s| s == c).count() as u64;
    let (ok, queued, full) = (count(200), count(202), count(503));
    assert_eq!(
        ok + queued + full,
        1000,
        "only 200, 202 and 503: {results:?}"
    );
    // Every accepted command is carried out (the 202s by a later frame), none lost.
    let after = show.status_until(None, "the burst drained", |s| {
        let c = &s["commands"];
        c["accepted"].as_u64()
            == Some(c["applied"].as_u64().unwrap() + c["refused"].as_u64().unwrap())
    });
    let delta =
        |k: &str| after["commands"][k].as_u64().unwrap() - before["commands"][k].as_u64().unwrap();
    assert_eq!(delta("applied"), ok + queued, "{after}");
    assert_eq!(delta("dropped"), full, "{after}");
    apply(&show, "fade", r#"{"level": 1}"#);
    show.status_until(None, "the last fade", |s| close(&s["fade"], 1.0));
    // The frame times during the burst, against the baseline's own spread.
    let all = frame_times(&log, start);
    let (base, burst) = all.split_at(burst_start - start);
    let burst = &burst[..(burst_end - burst_start).min(burst.len())];
    assert!(
        base.len() >= 20 && !burst.is_empty(),
        "{} / {} frames",
        base.len(),
        burst.len()
    );
    let (b50, b90, bmax) = (
        quantile(base, 0.5),
        quantile(base, 0.9),
        quantile(base, 1.0),
    );
    let (x50, x90, xmax) = (
        quantile(burst, 0.5),
        quantile(burst, 0.9),
        quantile(burst, 1.0),
    );
    eprintln!(
        "frame wall_ms: baseline {} frames median {b50:.1} p90 {b90:.1} max {bmax:.1}; \
         burst {} frames median {x50:.1} p90 {x90:.1} max {xmax:.1}; \
         200: {ok}, 202: {queued}, 503: {full}",
        base.len(),
        burst.len()
    );
    // The burst does not stall the frame loop. A stall (the loop waiting on the server,
    // or on the burst's backlog at once) is the burst's time, seconds, in one frame;
    // what else moves the frame times is the machine: the client's 50 threads share
    // its cores with the show, and the other tests of this binary start and stop
    // beside it (on 2 cores a software adapter's frame can take twice as long from one
    // moment to the next). So the bounds are against the quiet run's longest frame:
    // nine in ten of the burst's frames within twice it, none over three times it.
    assert!(
        x90 <= 2.0 * bmax,
        "burst p90 {x90:.1} ms over 2 x the baseline's max {bmax:.1} ms"
    );
    assert!(
        xmax <= 3.0 * bmax,
        "burst max {xmax:.1} ms over 3 x baseline max {bmax:.1} ms"
    );
    assert!(show.stop().success());
}
