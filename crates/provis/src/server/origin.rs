//! Which `Host` and `Origin` a request may carry. Without these checks any web page the
//! user visits could open the session's WebSocket (browsers let a page connect a
//! WebSocket anywhere, sending its own `Origin`) or, through DNS rebinding (a name of the
//! attacker's resolving to 127.0.0.1), read the HTTP routes (the browser then sends the
//! attacker's name as `Host`). So every request must name one of the server's own hosts,
//! and a request that carries an `Origin` (every browser WebSocket does) must come from one
//! of the allowed origins: by default the server's own address (with `localhost` and the
//! loopback addresses when it listens on one), plus those given with `--allow-origin`.

use std::net::SocketAddr;

use axum::extract::{Request, State};
use axum::http::{header, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// The hosts and origins the server answers (module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Allowed {
    /// `host:port`, lower case.
    hosts: Vec<String>,
    /// `scheme://host:port`, lower case.
    origins: Vec<String>,
}

impl Allowed {
    /// For a server bound to `bound`, with the extra origins `extra` (such as
    /// `https://provis.example.org`, for a server behind a proxy of that name).
    pub fn new(bound: SocketAddr, extra: &[String]) -> Allowed {
        let port = bound.port();
        let mut hosts = vec![match bound {
            SocketAddr::V4(a) => format!("{}:{port}", a.ip()),
            SocketAddr::V6(a) => format!("[{}]:{port}", a.ip()),
        }];
        if bound.ip().is_loopback() || bound.ip().is_unspecified() {
            for h in ["localhost", "127.0.0.1", "[::1]"] {
                hosts.push(format!("{h}:{port}"));
            }
        }
        let mut origins: Vec<String> = hosts.iter().map(|h| format!("http://{h}")).collect();
        for o in extra.iter().filter_map(|o| normalize_origin(o)) {
            if let Some((_, host)) = o.split_once("://") {
                hosts.push(host.to_string());
            }
            origins.push(o);
        }
        hosts.sort();
        hosts.dedup();
        origins.sort();
        origins.dedup();
        Allowed { hosts, origins }
    }

    /// A `Host` header the server answers (missing: refused; a default port may be left
    /// out, as browsers do).
    pub fn host_ok(&self, host: Option<&str>) -> bool {
        let Some(host) = host.map(str::to_ascii_lowercase) else {
            return false;
        };
        if has_port(&host) {
            return self.hosts.contains(&host);
        }
        [80, 443]
            .iter()
            .any(|port| self.hosts.contains(&format!("{host}:{port}")))
    }

    /// An `Origin` header the server answers: none (not a browser), or an allowed one
    /// (`null`, sent by sandboxed pages and files, is refused).
    pub fn origin_ok(&self, origin: Option<&str>) -> bool {
        match origin {
            None => true,
            Some(o) => normalize_origin(o).is_some_and(|o| self.origins.contains(&o)),
        }
    }
}

/// `scheme://host:port` in lower case, the default port made explicit; `None` for what is
/// not an origin (`null`, a path, no scheme).
fn normalize_origin(o: &str) -> Option<String> {
    let o = o.trim().trim_end_matches('/').to_ascii_lowercase();
    let (scheme, rest) = o.split_once("://")?;
    let default = match scheme {
        "http" => 80,
        "https" => 443,
        _ => return None,
    };
    if rest.is_empty() || rest.contains(['/', '?', '#', '@']) {
        return None;
    }
    Some(if has_port(rest) {
        format!("{scheme}://{rest}")
    } else {
        format!("{scheme}://{rest}:{default}")
    })
}

/// Whether `host:port` names its port (an IPv6 address's colons are inside brackets).
fn has_port(host: &str) -> bool {
    match host.rfind(']') {
        Some(i) => host[i..].contains(':'),
        None => host.contains(':'),
    }
}

/// Refuses (403) a request whose `Host` or `Origin` is not allowed (module docs).
pub(crate) async fn guard(
    State(allowed): State<Allowed>,
    request: Request,
    next: Next,
) -> Response {
    let (host, origin) = {
        let text = |name| {
            request
                .headers()
                .get(name)
                .map(|v| v.to_str().unwrap_or("\u{fffd}").to_string())
        };
        let host = text(header::HOST).or_else(|| request.uri().authority().map(|a| a.to_string()));
        (host, text(header::ORIGIN))
    };
    if !allowed.host_ok(host.as_deref()) {
        let msg = format!(
            "host {:?} is not one of this server's (start it with --allow-origin for another name)",
            host.unwrap_or_default()
        );
        return (StatusCode::FORBIDDEN, msg).into_response();
    }
    if !allowed.origin_ok(origin.as_deref()) {
        let msg = format!(
            "origin {:?} is not allowed (start the server with --allow-origin to allow it)",
            origin.unwrap_or_default()
        );
        return (StatusCode::FORBIDDEN, msg).into_response();
    }
    next.run(request).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_hosts_and_origins_only() {
        let a = Allowed::new("127.0.0.1:8080".parse().unwrap(), &[]);
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "LOCALHOST:8080",
            "[::1]:8080",
        ] {
            assert!(a.host_ok(Some(ok)), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "evil.example",
            "127.0.0.1:8081",
            "localhost",
        ] {
            assert!(!a.host_ok(Some(bad)), "{bad}");
        }
        assert!(!a.host_ok(None));
        assert!(a.origin_ok(None));
        for ok in ["http://127.0.0.1:8080", "http://localhost:8080/"] {
            assert!(a.origin_ok(Some(ok)), "{ok}");
        }
        for bad in [
            "http://evil.example",
            "null",
            "https://127.0.0.1:8080",
            "http://127.0.0.1:9999",
            "",
        ] {
            assert!(!a.origin_ok(Some(bad)), "{bad}");
        }
        // Behind a proxy of another name.
        let b = Allowed::new(
            "0.0.0.0:8080".parse().unwrap(),
            &["https://provis.example.org/".into()],
        );
        assert!(b.origin_ok(Some("https://provis.example.org")));
        assert!(b.host_ok(Some("provis.example.org")));
        assert!(b.host_ok(Some("provis.example.org:443")));
        assert!(b.host_ok(Some("localhost:8080")));
        assert!(!b.origin_ok(Some("http://provis.example.org.evil.example")));
        assert!(
            !b.origin_ok(Some("http://provis.example.org")),
            "another scheme"
        );
        assert!(b.origin_ok(Some("https://provis.example.org:443")));
        assert!(!b.host_ok(Some("evil.example")));
        // Bound to another address: that address only.
        let c = Allowed::new("192.0.2.7:80".parse().unwrap(), &[]);
        assert!(c.host_ok(Some("192.0.2.7")) && c.host_ok(Some("192.0.2.7:80")));
        assert!(!c.host_ok(Some("localhost:80")));
        assert!(c.origin_ok(Some("http://192.0.2.7")));
    }
}
