//! Who may use the web remote: the bind address (`--web [ADDR:]PORT`, a bare port on
//! loopback), the token (`--web-token`, or generated) that every request must carry
//! once the remote is reachable from the network, and the `Host` check of a loopback
//! bind without a token (a page elsewhere cannot reach it by DNS rebinding).

use std::net::SocketAddr;

/// Address a bare `--web PORT` binds.
pub const DEFAULT_ADDRESS: &str = crate::osc::DEFAULT_ADDRESS;
/// Shortest token accepted by `--web-token`.
pub const MIN_TOKEN_LEN: usize = 16;
/// Longest token accepted by `--web-token`.
const MAX_TOKEN_LEN: usize = 256;

/// A `--web` or `--web-token` value refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AccessError {
    /// Neither `PORT` nor `ADDR:PORT`.
    #[error(
        "--web {0}: expected PORT or ADDR:PORT (e.g. 8090, 0.0.0.0:8090, [::1]:8090), \
         the port 0 ..= 65535 (0: any free port)"
    )]
    Address(String),
    /// A token too short, too long or with characters other than the URL-safe ones.
    #[error(
        "--web-token {given}: allowed {MIN_TOKEN_LEN} ..= {MAX_TOKEN_LEN} characters from \
         A-Z a-z 0-9 - . _ ~ (got {len})"
    )]
    Token {
        /// The token as given.
        given: String,
        /// Its length in characters.
        len: usize,
    },
}

/// Parses `[ADDR:]PORT`: a bare port binds [`DEFAULT_ADDRESS`] (the same rule as
/// `--osc`, whose parser this is; only the error names `--web`).
pub fn parse_web_address(s: &str) -> Result<SocketAddr, AccessError> {
    crate::osc::parse_bind_address(s).map_err(|e| AccessError::Address(e.given))
}

/// A new token: 128 random bits from the operating system, as 32 hex digits.
pub fn generate_token() -> String {
    use rand::TryRngCore;
    let mut bytes = [0u8; 16];
    // The OS generator does not fail on the systems the show runs on; if it ever did,
    // an all-zero token would be worse than stopping.
    rand::rngs::OsRng
        .try_fill_bytes(&mut bytes)
        .expect("the operating system's random number generator");
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Who may use the remote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WebAccess {
    /// The token every request must carry (`None`: a loopback bind without
    /// `--web-token`).
    token: Option<String>,
}

impl WebAccess {
    /// The access for a bind to `address`: `token` as given (checked), else a new one
    /// when `address` is not loopback, else none.
    pub fn for_address(address: SocketAddr, token: Option<&str>) -> Result<Self, AccessError> {
        let token = match token {
            Some(t) => Some(check_token(t)?),
            None if address.ip().is_loopback() => None,
            None => Some(generate_token()),
        };
        Ok(Self { token })
    }

    /// The token, if one is needed.
    pub fn token(&self) -> Option<&str> {
        self.token.as_deref()
    }

    /// Whether a request with this `Authorization` header and query string may pass.
    pub fn allows(&self, authorization: Option<&str>, query: Option<&str>) -> bool {
        let Some(token) = &self.token else {
            return true;
        };
        let bearer = authorization.and_then(|a| a.strip_prefix("Bearer "));
        let from_query = query.and_then(|q| {
            q.split('&')
                .find_map(|pair| pair.strip_prefix("token="))
                .map(percent_decode)
        });
        bearer.is_some_and(|b| same(b.trim(), token)) || from_query.is_some_and(|q| same(&q, token))
    }

    /// Whether `host` (the `Host` header) may reach a remote without a token: the
    /// loopback names only, so a page served by another name that resolves to
    /// 127.0.0.1 cannot read the status. With a token any host passes.
    pub fn host_allowed(&self, host: Option<&str>) -> bool {
        if self.token.is_some() {
            return true;
        }
        let Some(host) = host else {
            return false;
        };
        let name = match host.rsplit_once(':') {
            Some((name, port)) if port.bytes().all(|b| b.is_ascii_digit()) => name,
            _ => host,
        };
        matches!(name, "127.0.0.1" | "localhost" | "[::1]")
    }
}

/// `--web-token`: URL-safe characters only (it travels in a query string), at least
/// [`MIN_TOKEN_LEN`] of them.
fn check_token(t: &str) -> Result<String, AccessError> {
    let len = t.chars().count();
    let url_safe = t
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~'));
    if url_safe && (MIN_TOKEN_LEN..=MAX_TOKEN_LEN).contains(&len) {
        Ok(t.to_owned())
    } else {
        Err(AccessError::Token {
            given: t.into(),
            len,
        })
    }
}

/// Compares in time independent of where the strings differ.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// `%XX` escapes decoded (a token is URL-safe, but a client may escape it anyway).
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && let (Some(h), Some(l)) = (
                b.get(i + 1).copied().and_then(hex),
                b.get(i + 2).copied().and_then(hex),
            )
        {
            out.push((h * 16 + l) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}
