//! The live view's HTTP server (tiny_http): the embedded page, the event stream and the
//! images, by GET only.
//!
//! Routing is an exact match on a closed set of paths ([`route`]): nothing in a URL is
//! ever turned into a file name. Paths with `..`, percent-escapes, backslashes or empty
//! segments are refused before matching (400), whatever they would decode to. A frame's
//! image is found by its number, parsed from digits, and only within the current render's
//! frame range, so no file outside the output folder, and none but a frame there, can be
//! served. When the server listens on loopback only, requests must also name a loopback
//! host (`localhost`, `127.0.0.1`, `[::1]`: any port, as `ssh -L` forwards), so a web
//! page elsewhere cannot read the renders through a DNS-rebinding name.
//!
//! Each request is answered on a thread of its own, so a slow download never holds up
//! another page; each event stream has its own thread writing its page's queue (see
//! [`Live`]).

use std::io::Write;
use std::net::{SocketAddr, TcpListener, ToSocketAddrs};
use std::sync::Arc;
use std::sync::mpsc::RecvTimeoutError;
use std::thread::JoinHandle;
use std::time::Duration;

use tiny_http::{Header, Method, Request, Response, StatusCode};

use super::Live;
use crate::error::{Error, Result};

/// The default address of `watch --serve`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8787";

/// The page.
const PAGE: &str = include_str!("page.html");
/// The page's script.
const SCRIPT: &str = include_str!("page.js");

/// How often an idle event stream sends a comment: keeps proxies from closing it, and a
/// closed tab's stream ends at the next one.
const KEEPALIVE: Duration = Duration::from_secs(15);

/// What a request asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// `/`: the page.
    Page,
    /// `/app.js`: its script.
    Script,
    /// `/events`: the event stream.
    Events,
    /// `/live.png`: the latest pass's image (any query: the page adds one per image).
    LiveImage,
    /// `/frames/N.png`: frame N as last written.
    Frame(u32),
    /// `/favicon.ico`, which browsers ask for: no content.
    Icon,
}

/// A refused request: status and a short reason.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Refusal {
    /// HTTP status.
    pub status: u16,
    /// Sent as the body.
    pub reason: &'static str,
}

const fn refuse(status: u16, reason: &'static str) -> Refusal {
    Refusal { status, reason }
}

/// The route of a request line's method and target, or why it is refused.
pub fn route(method: &str, target: &str) -> std::result::Result<Route, Refusal> {
    if method != "GET" {
        return Err(refuse(405, "only GET is served"));
    }
    // Origin form only: no absolute URLs, no `*`.
    if !target.starts_with('/') {
        return Err(refuse(400, "bad request target"));
    }
    let path = target.split_once('?').map_or(target, |(p, _)| p);
    let safe = path
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'/' | b'.' | b'_' | b'-'));
    if !safe || path.contains("..") || path.contains("//") {
        return Err(refuse(400, "bad path"));
    }
    match path {
        "/" => Ok(Route::Page),
        "/app.js" => Ok(Route::Script),
        "/events" => Ok(Route::Events),
        "/live.png" => Ok(Route::LiveImage),
        "/favicon.ico" => Ok(Route::Icon),
        _ => path
            .strip_prefix("/frames/")
            .and_then(|p| p.strip_suffix(".png"))
            .filter(|n| (1..=10).contains(&n.len()) && n.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|n| n.parse().ok())
            .map(Route::Frame)
            .ok_or(refuse(404, "not found")),
    }
}

/// Whether a `Host` header value names this machine's loopback interface.
pub fn is_loopback_host(host: &str) -> bool {
    let name = match host.strip_prefix('[') {
        Some(rest) => rest.split_once(']').map_or(rest, |(n, _)| n),
        None => host.rsplit_once(':').map_or(host, |(n, _)| n),
    };
    name.eq_ignore_ascii_case("localhost")
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// The live view's server, answering on its own threads until dropped.
pub struct Server {
    http: Arc<tiny_http::Server>,
    addr: SocketAddr,
    thread: Option<JoinHandle<()>>,
}

impl Server {
    /// Listens on `addr` (`host:port`; port 0 picks a free one) and serves `live`.
    pub fn start(addr: &str, live: Live) -> Result<Server> {
        let err = |msg: String| Error::Serve {
            addr: addr.to_string(),
            msg,
        };
        let addrs: Vec<SocketAddr> = addr
            .to_socket_addrs()
            .map_err(|e| err(format!("not a host:port address ({e})")))?
            .collect();
        let listener = TcpListener::bind(&addrs[..]).map_err(|e| err(e.to_string()))?;
        let local = listener.local_addr().map_err(|e| err(e.to_string()))?;
        let http = Arc::new(
            tiny_http::Server::from_listener(listener, None).map_err(|e| err(e.to_string()))?,
        );
        let loopback_only = local.ip().is_loopback();
        let h = http.clone();
        let thread = std::thread::Builder::new()
            .name("live-http".into())
            .spawn(move || {
                for request in h.incoming_requests() {
                    let live = live.clone();
                    let _ = std::thread::Builder::new()
                        .name("live-request".into())
                        .spawn(move || answer(request, &live, loopback_only));
                }
            })
            .map_err(|e| err(e.to_string()))?;
        Ok(Server {
            http,
            addr: local,
            thread: Some(thread),
        })
    }

    /// The address listened on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's URL.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.http.unblock();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn header(name: &str, value: &str) -> Header {
    Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("ASCII header")
}

/// Headers of every answer: no sniffing, no framing, nothing from elsewhere.
fn guarded<R: std::io::Read>(r: Response<R>) -> Response<R> {
    r.with_header(header("X-Content-Type-Options", "nosniff"))
        .with_header(header("X-Frame-Options", "DENY"))
        .with_header(header("Referrer-Policy", "no-referrer"))
        .with_header(header(
            "Content-Security-Policy",
            "default-src 'self'; img-src 'self'; style-src 'self' 'unsafe-inline'",
        ))
}

fn body(
    status: u16,
    content_type: &str,
    cache: &str,
    data: Vec<u8>,
) -> Response<std::io::Cursor<Vec<u8>>> {
    guarded(
        Response::from_data(data)
            .with_status_code(StatusCode(status))
            .with_header(header("Content-Type", content_type))
            .with_header(header("Cache-Control", cache)),
    )
}

fn text(status: u16, reason: &str) -> Response<std::io::Cursor<Vec<u8>>> {
    body(
        status,
        "text/plain; charset=utf-8",
        "no-store",
        format!("{reason}\n").into_bytes(),
    )
}

/// Answers one request.
fn answer(request: Request, live: &Live, loopback_only: bool) {
    if loopback_only {
        let host = request
            .headers()
            .iter()
            .find(|h| h.field.equiv("Host"))
            .map(|h| h.value.as_str().to_string());
        if host.is_some_and(|h| !is_loopback_host(&h)) {
            let _ = request.respond(text(403, "this server answers to localhost only"));
            return;
        }
    }
    let method = match request.method() {
        Method::Get => "GET",
        _ => "other",
    };
    let response = match route(method, request.url()) {
        Err(r) => {
            let mut resp = text(r.status, r.reason);
            if r.status == 405 {
                resp = resp.with_header(header("Allow", "GET"));
            }
            resp
        }
        Ok(Route::Page) => body(200, "text/html; charset=utf-8", "no-cache", PAGE.into()),
        Ok(Route::Script) => body(
            200,
            "text/javascript; charset=utf-8",
            "no-cache",
            SCRIPT.into(),
        ),
        Ok(Route::LiveImage) => match live.image() {
            Some(png) => body(200, "image/png", "no-store", png.as_ref().clone()),
            None => text(404, "no image yet"),
        },
        Ok(Route::Frame(n)) => match live.frame_file(n).and_then(|p| std::fs::read(p).ok()) {
            Some(png) => body(200, "image/png", "no-cache", png),
            None => text(404, "no such frame"),
        },
        Ok(Route::Icon) => body(204, "image/x-icon", "max-age=86400", Vec::new()),
        Ok(Route::Events) => return stream_events(request, live),
    };
    let _ = request.respond(response);
}

/// Streams `live`'s events to one page until it goes away or is dropped for not reading.
fn stream_events(request: Request, live: &Live) {
    let Some(events) = live.subscribe() else {
        let _ = request.respond(text(503, "too many pages open"));
        return;
    };
    let mut out = request.into_writer();
    let head = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\nX-Content-Type-Options: nosniff\r\nX-Accel-Buffering: no\r\n\r\nretry: 1000\n\n";
    let mut write = |bytes: &[u8]| out.write_all(bytes).and_then(|_| out.flush()).is_ok();
    if !write(head.as_bytes()) {
        return;
    }
    loop {
        let ok = match events.recv_timeout(KEEPALIVE) {
            Ok(event) => write(event.as_bytes()),
            Err(RecvTimeoutError::Timeout) => write(b": keepalive\n\n"),
            // Dropped by the hub (it stopped reading), or the hub is gone.
            Err(RecvTimeoutError::Disconnected) => false,
        };
        if !ok {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routes_are_exact() {
        assert_eq!(route("GET", "/"), Ok(Route::Page));
        assert_eq!(route("GET", "/app.js"), Ok(Route::Script));
        assert_eq!(route("GET", "/events"), Ok(Route::Events));
        assert_eq!(route("GET", "/live.png?g=3&f=0&p=2"), Ok(Route::LiveImage));
        assert_eq!(route("GET", "/frames/12.png?g=1"), Ok(Route::Frame(12)));
        assert_eq!(route("GET", "/frames/0012.png"), Ok(Route::Frame(12)));
        for bad in [
            "/frames/-1.png",
            "/frames/.png",
            "/frames/99999999999.png",
            "/frames/4294967296.png",
            "/index.html",
            "/frames/1.PNG",
            "/frames/1.png/x",
        ] {
            assert_eq!(route("GET", bad).map_err(|r| r.status), Err(404), "{bad}");
        }
    }

    #[test]
    fn traversal_and_other_methods_are_refused() {
        for bad in [
            "/../Cargo.toml",
            "/frames/../../Cargo.toml",
            "/%2e%2e%2fCargo.toml",
            "/%2E%2E/Cargo.toml",
            "/..%2fCargo.toml",
            "/frames/%2e%2e%2f1.png",
            "/frames\\..\\1.png",
            "//etc/passwd",
            "/frames//1.png",
        ] {
            assert_eq!(route("GET", bad).map_err(|r| r.status), Err(400), "{bad}");
        }
        for bad in ["http://localhost/", "*", "Cargo.toml", "/etc/passwd"] {
            assert!(route("GET", bad).is_err(), "{bad}");
        }
        for m in ["POST", "PUT", "DELETE", "HEAD", "OPTIONS", "TRACE"] {
            assert_eq!(route(m, "/").map_err(|r| r.status), Err(405));
        }
    }

    #[test]
    fn loopback_hosts() {
        for ok in [
            "localhost",
            "localhost:8787",
            "LOCALHOST:1",
            "127.0.0.1:8787",
            "127.1.2.3",
            "[::1]:8787",
            "[::1]",
        ] {
            assert!(is_loopback_host(ok), "{ok}");
        }
        for bad in [
            "evil.example:8787",
            "192.168.1.2:8787",
            "localhost.evil.example",
            "[::2]:80",
            "",
        ] {
            assert!(!is_loopback_host(bad), "{bad}");
        }
    }
}
