//! The HTTP server: a small synchronous one (`tiny_http`), a few request threads,
//! each with its own read-only connection to the store. A request is parsed into a
//! route ([`super::routes`]) and answered; a panic while answering is caught and
//! becomes a 500, so one bad request never stops the server.
//!
//! Bound to a loopback address (the default), a request must name a loopback host
//! (`localhost`, `127.x.y.z`, `[::1]`) in its `Host` header: a web page elsewhere
//! cannot then read the store through a DNS name pointed at 127.0.0.1 (DNS
//! rebinding). Another address is served only when asked for with `--bind`.

use std::net::{IpAddr, SocketAddr, ToSocketAddrs};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::error::ServeError;
use super::reply::Reply;
use super::routes;
use super::sources::Sources;

/// Request threads.
pub const THREADS: usize = 4;

/// A bound server, not yet serving.
pub struct Server {
    http: Arc<tiny_http::Server>,
    db: PathBuf,
    addr: SocketAddr,
    note: Option<String>,
}

/// Whether `host` (a `Host` header: name or address, optional port) is a loopback
/// host.
fn loopback_host(host: &str) -> bool {
    let name = if let Some(rest) = host.strip_prefix('[') {
        rest.split(']').next().unwrap_or("")
    } else {
        host.rsplit_once(':').map_or(host, |(h, _)| h)
    };
    name.eq_ignore_ascii_case("localhost")
        || name.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// Parses `addr` (`HOST:PORT`; a host name is resolved, its first address taken).
pub fn parse_bind(addr: &str) -> Result<SocketAddr, ServeError> {
    let bad = |reason: String| ServeError::BadAddress {
        addr: addr.to_string(),
        reason,
    };
    if let Ok(a) = addr.parse::<SocketAddr>() {
        return Ok(a);
    }
    if !addr.contains(':') {
        return Err(bad("no port: give HOST:PORT".into()));
    }
    let mut found = addr
        .to_socket_addrs()
        .map_err(|e| bad(format!("not an address and port ({e})")))?;
    found
        .next()
        .ok_or_else(|| bad("the name resolves to no address".into()))
}

impl Server {
    /// Opens `db` read-only (a clear error if it does not exist or is not a shatter
    /// database; a folder: the databases in it, see [`Sources`]) and listens on
    /// `addr`.
    pub fn bind(db: &Path, addr: SocketAddr) -> Result<Server, ServeError> {
        let sources = Sources::open(db)?;
        let notes = sources.notes();
        let note = (!notes.is_empty()).then(|| notes.join("\nnote: "));
        drop(sources);
        let http = tiny_http::Server::http(addr).map_err(|e| ServeError::Bind {
            addr: addr.to_string(),
            reason: e.to_string(),
        })?;
        let addr = http.server_addr().to_ip().unwrap_or(addr);
        Ok(Server {
            http: Arc::new(http),
            db: db.to_path_buf(),
            addr,
            note,
        })
    }

    /// The address it listens on (with the port chosen, for port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// What the user should know about how the database was opened, if anything.
    pub fn note(&self) -> Option<&str> {
        self.note.as_deref()
    }

    /// Serves until the process ends.
    pub fn run(self) {
        let loopback = self.addr.ip().is_loopback();
        let workers: Vec<_> = (0..THREADS)
            .map(|_| {
                let http = Arc::clone(&self.http);
                let db = self.db.clone();
                std::thread::spawn(move || worker(&http, &db, loopback))
            })
            .collect();
        for w in workers {
            let _ = w.join();
        }
    }
}

/// One request thread: its own read-only connections (opened again after a
/// failure; a folder listed again at each request), requests until the server
/// socket closes.
fn worker(http: &tiny_http::Server, db: &Path, loopback: bool) {
    let mut store: Option<Sources> = None;
    while let Ok(req) = http.recv() {
        match &mut store {
            Some(s) => s.refresh(),
            None => match Sources::open(db) {
                Ok(s) => store = Some(s),
                Err(e) => tracing::error!("{e}"),
            },
        }
        let host = req
            .headers()
            .iter()
            .find(|h| h.field.equiv("Host"))
            .map(|h| h.value.as_str().to_string());
        let method = req.method().as_str().to_string();
        let reply = answer(
            store.as_ref(),
            &method,
            req.url(),
            host.as_deref(),
            loopback,
        );
        let mut resp = tiny_http::Response::from_data(reply.body)
            .with_status_code(tiny_http::StatusCode(reply.status));
        let mut headers = vec![
            ("Content-Type", reply.content_type),
            ("Cache-Control", "no-store"),
            ("X-Content-Type-Options", "nosniff"),
            (
                "Content-Security-Policy",
                "default-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data:",
            ),
        ];
        if reply.status == 405 {
            headers.push(("Allow", "GET, HEAD"));
        }
        for (k, v) in headers {
            if let Ok(h) = tiny_http::Header::from_bytes(k.as_bytes(), v.as_bytes()) {
                resp.add_header(h);
            }
        }
        if let Err(e) = req.respond(resp) {
            tracing::debug!("writing a reply: {e}");
        }
    }
}

/// The reply to one request (`store` is `None` where the database could not be
/// opened: then 503).
pub fn answer(
    store: Option<&Sources>,
    method: &str,
    url: &str,
    host: Option<&str>,
    loopback: bool,
) -> Reply {
    let json = url.starts_with("/api/");
    if let (true, Some(h)) = (loopback, host) {
        if !loopback_host(h) {
            return Reply::error(
                403,
                &format!("Host `{h}` is not served: this server listens on loopback only"),
                json,
            );
        }
    }
    let route = match routes::parse(method, url) {
        Ok(r) => r,
        Err(reply) => return reply,
    };
    let Some(store) = store else {
        return Reply::error(503, "the database cannot be opened now; try again", json);
    };
    catch_unwind(AssertUnwindSafe(|| routes::respond(store, &route)))
        .unwrap_or_else(|_| Reply::error(500, &format!("internal error answering {url}"), json))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_hosts_are_recognised() {
        for h in [
            "localhost",
            "localhost:8000",
            "127.0.0.1:1",
            "127.3.4.5",
            "[::1]:80",
            "[::1]",
        ] {
            assert!(loopback_host(h), "{h}");
        }
        for h in [
            "example.com",
            "evil.localhost.com:80",
            "10.0.0.1:8000",
            "[::2]:80",
            "",
        ] {
            assert!(!loopback_host(h), "{h}");
        }
    }

    #[test]
    fn bind_addresses_parse_or_say_why_not() {
        assert_eq!(
            parse_bind("127.0.0.1:8000").unwrap(),
            "127.0.0.1:8000".parse().unwrap()
        );
        assert!(parse_bind("[::1]:0").unwrap().ip().is_loopback());
        let e = parse_bind("127.0.0.1").unwrap_err().to_string();
        assert!(e.contains("no port"), "{e}");
        let e = parse_bind("127.0.0.1:http").unwrap_err().to_string();
        assert!(e.starts_with("--bind `127.0.0.1:http`"), "{e}");
    }

    #[test]
    fn foreign_hosts_are_refused_on_loopback_only() {
        let r = answer(None, "GET", "/", Some("evil.example:8000"), true);
        assert_eq!(r.status, 403);
        // Not bound to loopback: the host is not checked (here: no store, 503).
        assert_eq!(
            answer(None, "GET", "/", Some("evil.example"), false).status,
            503
        );
        assert_eq!(
            answer(None, "GET", "/", Some("127.0.0.1:5"), true).status,
            503
        );
        assert_eq!(answer(None, "POST", "/", None, true).status, 405);
    }
}
