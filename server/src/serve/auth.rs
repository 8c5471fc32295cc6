//! Who may do what: the token, the page's `Origin`, and the `Host` the request names.
//!
//! [`Auth`] is built once from the config and held in `AppState::auth`. Three checks, in this
//! order, make a request [`Authorized`] to change state (schedules, activation, telemetry) and
//! guard the live socket's upgrade:
//!
//! 1. **Host** ([`Auth::check_host`], 421 `misdirected_host`): the name the request was sent to
//!    must be one of this server's: its bind address, `localhost` / `127.0.0.1` / `[::1]` when
//!    bound to loopback or to every interface (then any IP literal too: an address cannot be
//!    rebound), or a name listed in `allowed_hosts`; the port must be the bound one unless an
//!    `allowed_hosts` entry names no port. Without it a page at `http://evil.example:PORT`
//!    whose name the attacker re-points at 127.0.0.1 (DNS rebinding) is *same-origin* with
//!    this server in the browser's eyes, and the Origin check below would let it through.
//! 2. **Origin** ([`Auth::check_origin`], 403 `forbidden_origin`): a browser page must come
//!    from the server's own origin or one in `cors_origins`; clients without `Origin` pass.
//! 3. **Token** ([`Auth::token_ok`], 401 `unauthorized`): when the server requires one
//!    (always when configured; beyond loopback always), compared in constant time.
//!
//! Reads need no token, but a rebound page could still *read* what only local users can
//! reach (a loopback server's stored schedules and telemetry), so [`host_refusal`] (in the server's limits layer) checks the
//! host on every request under `/api/v1/schedules` and `/api/v1/telemetry` too, as the live
//! socket (which streams the same schedule) does. The other reads stay open: presets, the
//! catalogue, the OpenAPI document, health, metrics, the viewer's files and the solve
//! endpoints are the same for everyone (pure functions of the request, which any page can
//! already call cross-site with a POST that needs no preflight), and health probes and
//! proxies name servers in ways no list foresees.

use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use axum::http::{HeaderMap, Uri, header};
use feedtrack_api::ErrorCode;

use super::AppState;
use super::config::Config;
use super::error::HttpError;

/// The access rules of one server (see the module's documentation).
#[derive(Debug, Clone)]
pub struct Auth {
    token: Option<String>,
    token_required: bool,
    cors_origins: Vec<String>,
    /// Lower case, `host` or `host:port` (an IPv6 literal in brackets).
    allowed_hosts: Vec<String>,
    bind: std::net::SocketAddr,
}

/// A `Host` split into its name (lower case, no brackets, no trailing dot) and port (80 when
/// absent: this server speaks plain HTTP).
pub(crate) fn split_host(host: &str) -> Option<(String, Option<u16>)> {
    let host = host.trim().to_ascii_lowercase();
    let (name, port) = if let Some(rest) = host.strip_prefix('[') {
        let (name, after) = rest.split_once(']')?;
        match after {
            "" => (name.to_string(), None),
            p => (name.to_string(), Some(p.strip_prefix(':')?.parse().ok()?)),
        }
    } else {
        match host.rsplit_once(':') {
            Some((name, p)) => (name.to_string(), Some(p.parse().ok()?)),
            None => (host, None),
        }
    };
    let name = name.strip_suffix('.').unwrap_or(&name).to_string();
    (!name.is_empty()).then_some((name, port))
}

impl Auth {
    /// The rules of `config` (its `bind` is the address actually bound).
    pub fn new(config: &Config) -> Auth {
        Auth {
            token: config.token.clone(),
            token_required: config.token_required(),
            cors_origins: config.cors_origins.clone(),
            allowed_hosts: config.allowed_hosts.clone(),
            bind: config.bind,
        }
    }

    /// True when `token` may change state: always when the server requires no token, else
    /// when it equals the configured one (compared in constant time).
    pub fn token_ok(&self, token: Option<&str>) -> bool {
        use subtle::ConstantTimeEq;
        if !self.token_required {
            return true;
        }
        match (&self.token, token) {
            (Some(a), Some(b)) => bool::from(a.as_bytes().ct_eq(b.as_bytes())),
            _ => false,
        }
    }

    /// True when the server has a token configured (for the wording of refusals).
    pub fn has_token(&self) -> bool {
        self.token.is_some()
    }

    /// True when `host` (a `Host` header's value) names this server.
    pub fn host_ok(&self, host: &str) -> bool {
        let Some((name, port)) = split_host(host) else {
            return false;
        };
        let port_or_80 = port.unwrap_or(80);
        let listed = self.allowed_hosts.iter().any(|a| match split_host(a) {
            Some((a_name, None)) => a_name == name,
            Some((a_name, Some(a_port))) => a_name == name && a_port == port_or_80,
            None => false,
        });
        if listed {
            return true;
        }
        if port_or_80 != self.bind.port() {
            return false;
        }
        let ip = self.bind.ip();
        let literal = name.parse::<std::net::IpAddr>().ok();
        if literal == Some(ip) {
            return true;
        }
        let local = ip.is_loopback() || ip.is_unspecified();
        let loopback_name = name == "localhost" || literal.is_some_and(|l| l.is_loopback());
        // Bound to every interface, any address of this machine may be asked for; an IP
        // literal cannot be the product of DNS rebinding (that needs a name).
        (local && loopback_name) || (ip.is_unspecified() && literal.is_some())
    }

    /// The `Host` must name this server (421 `misdirected_host` otherwise); over HTTP/2 the
    /// request's authority stands in for it. A request naming no host at all passes: browsers
    /// always send one, so it is not a page under a rebound name (and in-process callers of
    /// the router send none).
    pub fn check_host(&self, headers: &HeaderMap, uri: &Uri) -> Result<(), HttpError> {
        match request_host(headers, uri) {
            None => Ok(()),
            Some(h) if self.host_ok(h) => Ok(()),
            Some(h) => Err(HttpError::new(
                ErrorCode::MisdirectedHost,
                format!(
                    "this server is {bind} and does not answer to the host {h:?} (a page whose \
                     name points here, e.g. by DNS rebinding, may not use it); if the name is \
                     this server's, list it in allowed_hosts",
                    bind = self.bind
                ),
            )),
        }
    }

    /// A browser page's `Origin` must be the server's own or one listed in `cors_origins`;
    /// clients without an `Origin` (not browsers) pass. `what` completes "a page from … may
    /// not …". Call [`Auth::check_host`] first: "own origin" trusts the `Host`.
    pub fn check_origin(
        &self,
        headers: &HeaderMap,
        uri: &Uri,
        what: &str,
    ) -> Result<(), HttpError> {
        let Some(origin) = headers.get(header::ORIGIN) else {
            return Ok(());
        };
        let host = request_host(headers, uri).unwrap_or("");
        let origin = origin.to_str().unwrap_or("");
        let same = origin
            .strip_prefix("http://")
            .or_else(|| origin.strip_prefix("https://"))
            .is_some_and(|o| o.eq_ignore_ascii_case(host));
        if same || self.cors_origins.iter().any(|o| o == origin) {
            return Ok(());
        }
        Err(HttpError::new(
            ErrorCode::ForbiddenOrigin,
            format!(
                "a page from {origin:?} may not {what} {host:?} (same origin only, or list it \
                 in cors_origins)"
            ),
        ))
    }
}

/// The host a request names: `Host`, or the URI's authority (HTTP/2).
fn request_host<'a>(headers: &'a HeaderMap, uri: &'a Uri) -> Option<&'a str> {
    match headers.get(header::HOST) {
        // A Host that is not text names no server of ours (and must not pass as absent).
        Some(v) => Some(v.to_str().unwrap_or("\u{fffd}")),
        None => uri.authority().map(|a| a.as_str()),
    }
}

/// Paths whose every request checks the host: the stored data (see the module's notes).
pub fn host_checked(path: &str) -> bool {
    ["/api/v1/schedules", "/api/v1/telemetry"].iter().any(|p| {
        path.strip_prefix(p)
            .is_some_and(|rest| rest.is_empty() || rest.starts_with('/'))
    })
}

/// Middleware: the host check on [`host_checked`] paths, before any handler runs.
pub fn host_refusal(app: &AppState, req: &axum::extract::Request) -> Option<HttpError> {
    if !host_checked(req.uri().path()) {
        return None;
    }
    app.auth.check_host(req.headers(), req.uri()).err()
}

/// The bearer token of `Authorization` (the scheme in any case).
pub fn bearer(headers: &HeaderMap) -> Option<&str> {
    let v = headers.get(header::AUTHORIZATION)?.to_str().ok()?.trim();
    let (scheme, token) = v.split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

/// The request may change state: it names this server as its host, a browser sent it from
/// the server's own origin (or one in `cors_origins`), and it carries the token
/// (`Authorization: Bearer …`) when the server requires one (always when one is configured;
/// beyond loopback always).
pub struct Authorized;

impl FromRequestParts<AppState> for Authorized {
    type Rejection = HttpError;

    async fn from_request_parts(parts: &mut Parts, app: &AppState) -> Result<Self, HttpError> {
        let auth = &app.auth;
        // DNS rebinding: a page of another site under a name that points here.
        auth.check_host(&parts.headers, &parts.uri)?;
        // A web page of another site may not change anything here (cross-site request
        // forgery: a browser sends such a POST without asking first).
        auth.check_origin(&parts.headers, &parts.uri, "change the state of")?;
        if auth.token_ok(bearer(&parts.headers)) {
            Ok(Authorized)
        } else {
            Err(HttpError::new(
                ErrorCode::Unauthorized,
                if auth.has_token() {
                    "this changes the server's state: send the token (Authorization: Bearer …)"
                } else {
                    "changes are disabled on this server: it listens beyond loopback and no \
                     FEEDTRACK_TOKEN is configured"
                },
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn auth(bind: &str, allowed: &[&str]) -> Auth {
        Auth {
            token: None,
            token_required: false,
            cors_origins: vec![],
            allowed_hosts: allowed.iter().map(|s| s.to_string()).collect(),
            bind: bind.parse().unwrap(),
        }
    }

    #[test]
    fn checked_paths() {
        for p in [
            "/api/v1/schedules",
            "/api/v1/schedules/3/activate",
            "/api/v1/telemetry",
        ] {
            assert!(host_checked(p), "{p}");
        }
        for p in ["/api/v1/schedulesx", "/api/v1/inverse", "/", "/api/v1/live"] {
            assert!(!host_checked(p), "{p}");
        }
    }

    #[test]
    fn hosts() {
        let a = auth("127.0.0.1:8080", &["telescope.lan", "ops.example.org:443"]);
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "LOCALHOST:8080",
            "localhost.:8080",
            "[::1]:8080",
            "telescope.lan:9999",
            "telescope.lan",
            "ops.example.org:443",
        ] {
            assert!(a.host_ok(ok), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "localhost:8081",
            "localhost",
            "10.0.0.5:8080",
            "ops.example.org",
            "ops.example.org:8080",
            "",
            "[::1",
            "localhost:80x",
            "sub.telescope.lan:8080",
        ] {
            assert!(!a.host_ok(bad), "{bad}");
        }
        let any = auth("0.0.0.0:80", &[]);
        assert!(any.host_ok("192.168.1.5"));
        assert!(any.host_ok("localhost"));
        assert!(any.host_ok("[fe80::1]:80"));
        assert!(!any.host_ok("evil.example"));
        let lan = auth("192.168.1.5:8080", &[]);
        assert!(lan.host_ok("192.168.1.5:8080"));
        assert!(!lan.host_ok("localhost:8080"));
        assert!(!lan.host_ok("192.168.1.6:8080"));
    }
}
