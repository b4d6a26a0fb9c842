//! The web remote's test helpers: a plain HTTP/1.1 client (one connection a request,
//! `Connection: close`, read to the end) and a real `vplanet show --web` under
//! `xvfb-run`, ended with SIGTERM to its process group (the show quits as on Quit).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Start-up of a show under xvfb on a loaded 2-core machine with lavapipe takes
/// seconds to tens of seconds; this only bounds a hang.
pub const START_DEADLINE: Duration = Duration::from_secs(180);
/// Bound for anything once the show runs.
pub const DEADLINE: Duration = Duration::from_secs(60);

/// An HTTP response.
#[derive(Debug, Clone)]
pub struct Response {
    /// The status code.
    pub status: u16,
    /// Header lines, names lower-cased.
    pub headers: Vec<(String, String)>,
    /// The body.
    pub body: Vec<u8>,
}

impl Response {
    /// The body as JSON (panics with the body when it is not).
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "HTTP {}: body is not JSON ({e}): {}",
                self.status,
                String::from_utf8_lossy(&self.body)
            )
        })
    }

    /// The body as text.
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    /// A header's value.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// One request: `method path` with `headers` and `body`, on a new connection.
pub fn request(
    to: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> std::io::Result<Response> {
    let mut s = TcpStream::connect_timeout(&to, Duration::from_secs(10))?;
    s.set_read_timeout(Some(DEADLINE))?;
    let mut head = format!(
        "{method} {path} HTTP/1.1\r\nConnection: close\r\nContent-Length: {}\r\n",
        body.len()
    );
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        head.push_str(&format!("Host: {to}\r\n"));
    }
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes())?;
    s.write_all(body)?;
    parse_response(&read_response(&mut s)?)
}

/// Reads one response: to its `Content-Length`, or to the end of the connection (some
/// servers keep it open after `Connection: close`, so the length decides).
fn read_response(s: &mut TcpStream) -> std::io::Result<Vec<u8>> {
    let mut raw = Vec::new();
    let mut buf = [0u8; 16 * 1024];
    loop {
        if let Some(end) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&raw[..end]).to_ascii_lowercase();
            let length = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length:"))
                .and_then(|v| v.trim().parse::<usize>().ok());
            if let Some(n) = length {
                while raw.len() < end + 4 + n {
                    let k = s.read(&mut buf)?;
                    if k == 0 {
                        break;
                    }
                    raw.extend_from_slice(&buf[..k]);
                }
                return Ok(raw);
            }
            s.read_to_end(&mut raw)?;
            return Ok(raw);
        }
        let k = s.read(&mut buf)?;
        if k == 0 {
            return Ok(raw);
        }
        raw.extend_from_slice(&buf[..k]);
    }
}

fn parse_response(raw: &[u8]) -> std::io::Result<Response> {
    let bad = |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, what.to_owned());
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .ok_or_else(|| bad("no end of the header"))?;
    let head = String::from_utf8_lossy(&raw[..split]);
    let mut lines = head.lines();
    let status = lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| bad("no status line"))?;
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    if headers
        .iter()
        .any(|(k, v)| k == "transfer-encoding" && v.contains("chunked"))
    {
        body = dechunk(&body);
    }
    Ok(Response {
        status,
        headers,
        body,
    })
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = b.windows(2).position(|w| w == b"\r\n") {
        let size = usize::from_str_radix(String::from_utf8_lossy(&b[..eol]).trim(), 16)
            .unwrap_or_default();
        if size == 0 || b.len() < eol + 2 + size {
            break;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + size]);
        b = &b[(eol + 4 + size).min(b.len())..];
    }
    out
}

/// `GET path` (with `Authorization: Bearer token` when given).
pub fn get(to: SocketAddr, path: &str, token: Option<&str>) -> Response {
    let auth = token.map(|t| format!("Bearer {t}"));
    let headers: Vec<(&str, &str)> = auth
        .as_deref()
        .map(|a| vec![("Authorization", a)])
        .unwrap_or_default();
    request(to, "GET", path, &headers, b"").unwrap_or_else(|e| panic!("GET {path}: {e}"))
}

/// `POST /api/<action>` with a JSON body (and the token when given).
pub fn post(to: SocketAddr, action: &str, body: &str, token: Option<&str>) -> Response {
    let auth = token.map(|t| format!("Bearer {t}"));
    let mut headers = vec![("Content-Type", "application/json")];
    if let Some(a) = auth.as_deref() {
        headers.push(("Authorization", a));
    }
    request(
        to,
        "POST",
        &format!("/api/{action}"),
        &headers,
        body.as_bytes(),
    )
    .unwrap_or_else(|e| panic!("POST /api/{action} {body}: {e}"))
}

/// A scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    super::scratch("web", name)
}

/// A running `vplanet show --web ...` under xvfb-run.
pub struct WebShow {
    child: Child,
    /// The address the remote listens on.
    pub addr: SocketAddr,
    /// The page's address as the show printed it (with the token, if any).
    pub url: String,
    /// The show's stderr lines so far.
    pub lines: Vec<String>,
    rx: mpsc::Receiver<String>,
}

impl WebShow {
    /// Starts a small, fast show (paper-delta-0.5, 2000 particles, a 32³ grid, a
    /// 256x256 dome) with `extra` arguments (which include `--web ...`), settings in
    /// `dir`, and waits for the remote's address on stderr.
    pub fn start(bin: &str, dir: &Path, extra: &[&str]) -> Self {
        use std::os::unix::process::CommandExt;
        let mut cmd = super::xvfb_run("1024x768x24");
        cmd.arg(bin);
        super::small_show_args(&mut cmd, &dir.join("show.toml"), "256x256");
        cmd.args(extra);
        // Its own process group: the end signals the show and xvfb together.
        cmd.process_group(0);
        let mut child = cmd
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the show");
        let (tx, rx) = mpsc::channel();
        let err = child.stderr.take().expect("stderr piped");
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut show = Self {
            child,
            addr: "127.0.0.1:0".parse().unwrap(),
            url: String::new(),
            lines: Vec::new(),
            rx,
        };
        show.wait_for_address();
        show
    }

    fn wait_for_address(&mut self) {
        let until = Instant::now() + START_DEADLINE;
        loop {
            match self.rx.recv_timeout(Duration::from_millis(200)) {
                Ok(l) => {
                    self.lines.push(l.clone());
                    // "web remote listening on ADDR[ (...)]: URL"
                    if let Some(rest) = l.split("web remote listening on ").nth(1) {
                        let a = rest.split_whitespace().next().unwrap_or_default();
                        self.addr = a.trim_end_matches(':').parse().expect("a socket address");
                        self.url = rest.rsplit(": ").next().unwrap_or_default().to_owned();
                        return;
                    }
                }
                Err(_) => {
                    if let Some(s) = self.child.try_wait().expect("wait") {
                        panic!(
                            "the show ended ({s:?}) before listening:\n{}",
                            self.lines.join("\n")
                        );
                    }
                }
            }
            assert!(
                Instant::now() < until,
                "no web address within {START_DEADLINE:?}:\n{}",
                self.lines.join("\n")
            );
        }
    }

    /// The address to connect to (a bind to 0.0.0.0 is reached on 127.0.0.1).
    pub fn connect_addr(&self) -> SocketAddr {
        let mut a = self.addr;
        if a.ip().is_unspecified() {
            a.set_ip([127, 0, 0, 1].into());
        }
        a
    }

    /// The token the show printed in the page's address, if any.
    pub fn token(&self) -> Option<String> {
        self.url.split("token=").nth(1).map(str::to_owned)
    }

    /// Polls `GET /api/status` until `f` holds (within [`DEADLINE`]).
    pub fn status_until(
        &self,
        token: Option<&str>,
        what: &str,
        f: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let until = Instant::now() + DEADLINE;
        loop {
            let r = get(self.connect_addr(), "/api/status", token);
            assert_eq!(r.status, 200, "status: {}", r.text());
            let s = r.json();
            if f(&s) {
                return s;
            }
            assert!(
                Instant::now() < until,
                "{what}: not within {DEADLINE:?}: {s}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Ends the show with SIGTERM to the `vplanet` process (settings saved, exit 0, as
    /// the Quit dialog; xvfb-run then ends) and returns xvfb-run's exit status.
    pub fn stop(mut self) -> std::process::ExitStatus {
        self.terminate()
    }

    fn terminate(&mut self) -> std::process::ExitStatus {
        let pid = self
            .show_pid()
            .expect("the vplanet process in the show's process group");
        // SAFETY: kill(2) on the process this test started; no memory is involved.
        unsafe { libc::kill(pid, libc::SIGTERM) };
        let until = Instant::now() + DEADLINE;
        loop {
            if let Some(s) = self.child.try_wait().expect("wait") {
                return s;
            }
            assert!(
                Instant::now() < until,
                "the show did not end within {DEADLINE:?} of SIGTERM"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// The `vplanet` process under xvfb-run: the one named so in this child's
    /// process group (from /proc).
    fn show_pid(&self) -> Option<i32> {
        let group = self.child.id() as i32;
        std::fs::read_dir("/proc").ok()?.find_map(|e| {
            let pid: i32 = e.ok()?.file_name().to_str()?.parse().ok()?;
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
            // pid (comm) state ppid pgrp ...
            let (comm, rest) = stat.split_once(" (")?.1.rsplit_once(") ")?;
            let pgrp: i32 = rest.split_whitespace().nth(2)?.parse().ok()?;
            (comm == "vplanet" && pgrp == group).then_some(pid)
        })
    }
}

impl Drop for WebShow {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let pgid = self.child.id() as i32;
            // SAFETY: kill(2) on the group this test started.
            unsafe { libc::kill(-pgid, libc::SIGKILL) };
            let _ = self.child.wait();
        }
    }
}
