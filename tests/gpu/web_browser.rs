//! The web remote in a real browser: Debian's `chromium` headless, driven by
//! `chromedriver` (WebDriver over plain HTTP) on a phone-sized viewport (390x844 CSS
//! pixels), loads the page from a real `vplanet show --web 0.0.0.0:0 --web-token ...
//! --show two-arms` under `xvfb-run`, presses Go, sets δ, and the show's state changes
//! accordingly (`/api/status`); the page's own status shows the new run's simulation
//! time and δ; a screenshot of the page is saved (`VPLANET_WEB_SCREENSHOT=FILE` also
//! copies it there, e.g. docs/img/web_remote_phone.png).
//!
//! Fails, never skips, without chromium and chromedriver (`.ci/run` installs them).
//! Every wait has a generous deadline whose expiry fails the test.

use std::net::SocketAddr;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::web::{DEADLINE, WebShow, get, request, scratch};
use serde_json::{Value, json};

const BIN: &str = env!("CARGO_BIN_EXE_vplanet");
const TOKEN: &str = "browser-test-token-0123456789";
/// The W3C WebDriver key of an element reference.
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

fn require(program: &str) {
    let found = Command::new("sh")
        .args(["-c", &format!("command -v {program}")])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        found,
        "{program} is needed for the browser test: apt-get install -y chromium chromium-driver \
         (.ci/run does)"
    );
}

/// chromedriver on a free port, its session and the browser it started.
struct Browser {
    driver: Child,
    to: SocketAddr,
    session: String,
}

impl Browser {
    fn start(profile: &std::path::Path) -> Self {
        require("chromium");
        require("chromedriver");
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let driver = Command::new("chromedriver")
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start chromedriver");
        let to: SocketAddr = ([127, 0, 0, 1], port).into();
        // Owned from here: a failure below still ends chromedriver (Drop).
        let mut b = Self {
            driver,
            to,
            session: String::new(),
        };
        let until = Instant::now() + DEADLINE;
        while request(to, "GET", "/status", &[], b"").is_err() {
            assert!(Instant::now() < until, "chromedriver did not answer");
            std::thread::sleep(Duration::from_millis(100));
        }
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": "/usr/bin/chromium",
                "args": ["--headless=new", "--no-sandbox", "--disable-gpu",
                         "--disable-dev-shm-usage", "--hide-scrollbars",
                         format!("--user-data-dir={}", profile.display())],
                "mobileEmulation": {"deviceMetrics":
                    {"width": 390, "height": 844, "pixelRatio": 2.0, "touch": true}}
            }
        }}});
        let r = b.call("POST", "/session", Some(caps));
        b.session = r["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session: {r}"))
            .to_owned();
        b
    }

    /// One WebDriver command; returns its `value`.
    fn call(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let body = body.map(|b| b.to_string()).unwrap_or_default();
        let headers = [("Content-Type", "application/json")];
        let r = request(self.to, method, path, &headers, body.as_bytes())
            .unwrap_or_else(|e| panic!("WebDriver {method} {path}: {e}"));
        let j = r.json();
        assert_eq!(r.status, 200, "WebDriver {method} {path}: {j}");
        j.get("value").cloned().unwrap_or(Value::Null)
    }

    fn in_session(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        self.call(method, &format!("/session/{}{path}", self.session), body)
    }

    fn element(&self, css: &str) -> String {
        let v = self.in_session(
            "POST",
            "/element",
            Some(json!({"using": "css selector", "value": css})),
        );
        v[ELEMENT].as_str().expect("an element").to_owned()
    }

    fn click(&self, css: &str) {
        let e = self.element(css);
        self.in_session("POST", &format!("/element/{e}/click"), Some(json!({})));
    }

    fn type_into(&self, css: &str, text: &str) {
        let e = self.element(css);
        self.in_session("POST", &format!("/element/{e}/clear"), Some(json!({})));
        self.in_session(
            "POST",
            &format!("/element/{e}/value"),
            Some(json!({ "text": text })),
        );
    }

    fn script(&self, js: &str) -> Value {
        self.in_session(
            "POST",
            "/execute/sync",
            Some(json!({"script": js, "args": []})),
        )
    }

    fn text(&self, id: &str) -> String {
        let js = format!("return document.getElementById('{id}').textContent");
        self.script(&js).as_str().unwrap_or_default().to_owned()
    }

    /// Polls the page until `f` holds of `js`'s value.
    fn until(&self, what: &str, js: &str, f: impl Fn(&Value) -> bool) -> Value {
        let until = Instant::now() + DEADLINE;
        loop {
            let v = self.script(js);
            if f(&v) {
                return v;
            }
            assert!(
                Instant::now() < until,
                "page: {what}: not within {DEADLINE:?}: {v}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn screenshot(&self) -> Vec<u8> {
        let v = self.in_session("GET", "/screenshot", None);
        base64_decode(v.as_str().expect("base64"))
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let path = format!("/session/{}", self.session);
            let _ = request(self.to, "DELETE", &path, &[], b"");
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let sextets: Vec<u8> = s.bytes().filter_map(value).collect();
    sextets
        .chunks(4)
        .flat_map(|c| {
            let n = c
                .iter()
                .enumerate()
                .fold(0u32, |n, (i, &v)| n | u32::from(v) << (18 - 6 * i));
            let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
            bytes.into_iter().take(c.len().saturating_sub(1))
        })
        .collect()
}

fn status(show: &WebShow) -> Value {
    get(show.connect_addr(), "/api/status", Some(TOKEN)).json()
}

#[test]
fn chromium_presses_go_and_sets_delta_and_the_show_follows() {
    let dir = scratch("browser");
    let show = WebShow::start(
        BIN,
        &dir,
        &[
            "--web",
            "0.0.0.0:0",
            "--web-token",
            TOKEN,
            "--show",
            "two-arms",
        ],
    );
    let browser = Browser::start(&dir.join("profile"));
    let port = show.addr.port();
    let page = format!("http://127.0.0.1:{port}/?token={TOKEN}");
    browser.in_session("POST", "/url", Some(json!({ "url": page })));
    // Connected: the event stream delivers the status (the page kept the token).
    browser.until(
        "connected",
        "return document.getElementById('link').className",
        |v| v == "on",
    );
    let s = show.status_until(Some(TOKEN), "one page", |s| s["clients"] == 1);
    assert_eq!(s["show"]["playing"], false, "standing by for Go");

    browser.click("#go");
    show.status_until(Some(TOKEN), "Go", |s| s["show"]["playing"] == true);
    browser.until(
        "the show time runs",
        "return document.getElementById('show-time').textContent",
        |v| v.as_str().is_some_and(|t| t.ends_with('▶')),
    );

    browser.type_into("#delta-input", "0.7");
    browser.click("#delta-set");
    let s = show.status_until(Some(TOKEN), "δ = 0.7", |s| {
        s["delta"].as_f64().is_some_and(|d| (d - 0.7).abs() < 1e-9)
    });
    let restarted_at = s["sim_time"].as_f64().unwrap();
    // The page shows the new run: its δ, and a simulation time of that run (at or past
    // the status read after the restart).
    browser.until(
        "δ on the page",
        "return document.getElementById('delta').textContent",
        |v| v == "0.70",
    );
    let shown = browser.until(
        "the new simulation time on the page",
        "return Number(document.getElementById('sim-time').textContent)",
        |v| v.as_f64().is_some_and(|t| t >= restarted_at - 1e-3),
    );
    let now = status(&show)["sim_time"].as_f64().unwrap();
    let page_t = shown.as_f64().unwrap();
    assert!(
        page_t <= now + 1e-3,
        "the page's time {page_t} is one the show had reached ({now})"
    );
    eprintln!(
        "page sim time {page_t} (run restarted by δ at status time {restarted_at}); \
         page text {:?}",
        browser.text("sim-time")
    );
    // The preview arrives, then the screenshot.
    browser.until(
        "the dome preview",
        "return document.getElementById('preview').naturalWidth",
        |v| v.as_u64().is_some_and(|w| w > 0 && w <= 512),
    );
    // The top of the page: the status, the preview and the show's buttons.
    browser.script("window.scrollTo(0, 0); document.activeElement.blur(); return 0");
    std::thread::sleep(Duration::from_millis(300));
    let png = browser.screenshot();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "a PNG screenshot");
    let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
    assert_eq!(width, 780, "390 CSS pixels at pixel ratio 2");
    let out = dir.join("web_remote_phone.png");
    std::fs::write(&out, &png).expect("save the screenshot");
    eprintln!("screenshot: {}", out.display());
    if let Ok(copy) = std::env::var("VPLANET_WEB_SCREENSHOT") {
        std::fs::write(&copy, &png).expect("copy the screenshot");
    }
    drop(browser);
    assert!(show.stop().success(), "the show exits 0");
}
