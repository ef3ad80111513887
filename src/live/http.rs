//! The live view's HTTP server: the embedded page, the event stream and the images, by
//! GET only, one request per connection.
//!
//! Built on `std::net` with `httparse` for the request head, so that every resource is
//! bounded: at most [`MAX_CONNECTIONS`] connections at once (each on its own thread),
//! a request head of at most [`MAX_HEAD`] bytes that must arrive within
//! [`HEAD_DEADLINE`], and writes that give up after [`WRITE_TIMEOUT`] (a page that
//! stops reading loses its stream, and its thread ends). Running out of file
//! descriptors makes the accept loop wait and retry, never die.
//!
//! Routing is an exact match on a closed set of paths ([`route`]): nothing in a URL is
//! ever turned into a file name. Paths with `..`, percent-escapes, backslashes or empty
//! segments are refused before matching (400), whatever they would decode to. A frame's
//! image is found by its number, parsed from digits, and only within the current
//! render's frame range, so no file outside the output folder, and none but a frame
//! there, is ever served. Requests must name this server by a name it answers to
//! ([`Hosts`]), so a web page elsewhere cannot read the renders through a DNS-rebinding
//! name.

use std::io::{Read, Write};
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::Live;
use crate::error::{Error, Result};

/// The default address of `watch --serve`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8787";
/// Connections open at once (event streams included); more are closed at once.
pub const MAX_CONNECTIONS: usize = 64;
/// Bytes a request head (request line and headers) may take.
pub const MAX_HEAD: usize = 8 * 1024;
/// Time a request head may take to arrive.
pub const HEAD_DEADLINE: Duration = Duration::from_secs(10);
/// Time one write to a page may block before the page is given up.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(10);
/// How often an idle event stream sends a comment (keeps proxies from closing it).
const KEEPALIVE: Duration = Duration::from_secs(10);
/// How often an event stream looks whether its page has closed the connection (a
/// page sends nothing after its request, so end of input means it has gone).
const CLOSED_CHECK: Duration = Duration::from_millis(500);

/// The page.
const PAGE: &str = include_str!("page.html");
/// The page's script.
const SCRIPT: &str = include_str!("page.js");

/// What a request asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// `/`: the page.
    Page,
    /// `/app.js`: its script.
    Script,
    /// `/events`: the event stream.
    Events,
    /// `/pass/G/F/P.png`: the image of pass P of frame F of render G, while it is among
    /// the latest few.
    Pass(u32, u32, u32),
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

/// A number of 1 to 10 digits that fits a `u32`.
fn number(s: &str) -> Option<u32> {
    ((1..=10).contains(&s.len()) && s.bytes().all(|b| b.is_ascii_digit()))
        .then(|| s.parse().ok())
        .flatten()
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
    let not_found = refuse(404, "not found");
    match path {
        "/" => Ok(Route::Page),
        "/app.js" => Ok(Route::Script),
        "/events" => Ok(Route::Events),
        "/favicon.ico" => Ok(Route::Icon),
        _ => {
            if let Some(n) = path
                .strip_prefix("/frames/")
                .and_then(|p| p.strip_suffix(".png"))
            {
                return number(n).map(Route::Frame).ok_or(not_found);
            }
            let parts: Vec<&str> = path
                .strip_prefix("/pass/")
                .and_then(|p| p.strip_suffix(".png"))
                .ok_or(not_found)?
                .split('/')
                .collect();
            match parts[..] {
                [g, f, p] => match (number(g), number(f), number(p)) {
                    (Some(g), Some(f), Some(p)) => Ok(Route::Pass(g, f, p)),
                    _ => Err(not_found),
                },
                _ => Err(not_found),
            }
        }
    }
}

/// The names a request's `Host` may give for this server.
///
/// Listening on loopback: `localhost` and loopback addresses only. Listening on another
/// interface: also any IP address, this machine's host name (and `NAME.local`), and the
/// host named in the address given to `--serve`. Any port: `ssh -L` forwards to another
/// one. A DNS name that an attacker controls is never among them.
#[derive(Clone, Debug)]
pub struct Hosts {
    loopback_only: bool,
    names: Vec<String>,
}

impl Hosts {
    /// The names for a server listening on `local`, asked for as `addr`.
    pub fn new(local: SocketAddr, addr: &str) -> Hosts {
        let mut names = Vec::new();
        if !local.ip().is_loopback() {
            let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
                .ok()
                .or_else(|| std::env::var("HOSTNAME").ok());
            if let Some(h) = host.map(|h| h.trim().to_ascii_lowercase())
                && !h.is_empty()
            {
                names.push(format!("{h}.local"));
                names.push(h);
            }
            if let Some((name, _)) = addr.rsplit_once(':') {
                names.push(name.trim_matches(['[', ']']).to_ascii_lowercase());
            }
        }
        Hosts {
            loopback_only: local.ip().is_loopback(),
            names,
        }
    }

    /// Whether a `Host` header value names this server.
    pub fn allows(&self, host: &str) -> bool {
        let name = match host.strip_prefix('[') {
            Some(rest) => match rest.split_once(']') {
                Some((n, port)) if port.is_empty() || port.starts_with(':') => n,
                _ => return false,
            },
            None => host.rsplit_once(':').map_or(host, |(n, _)| n),
        };
        let name = name.to_ascii_lowercase();
        if name == "localhost" {
            return true;
        }
        match name.parse::<IpAddr>() {
            Ok(ip) => ip.is_loopback() || !self.loopback_only,
            Err(_) => !self.loopback_only && self.names.contains(&name),
        }
    }
}

/// The live view's server, answering on its own threads until dropped.
pub struct Server {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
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
        let hosts = Arc::new(Hosts::new(local, addr));
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::Builder::new()
            .name("live-http".into())
            .spawn(move || accept_loop(&listener, &live, &hosts, &s))
            .map_err(|e| err(e.to_string()))?;
        Ok(Server {
            addr: local,
            stop,
            thread: Some(thread),
        })
    }

    /// The address listened on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's URL (on this machine, when listening on every interface).
    pub fn url(&self) -> String {
        format!("http://{}/", self.local_addr())
    }

    /// The address to connect to from this machine.
    fn local_addr(&self) -> SocketAddr {
        let ip = match self.addr.ip() {
            IpAddr::V4(ip) if ip.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
            IpAddr::V6(ip) if ip.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
            ip => ip,
        };
        SocketAddr::new(ip, self.addr.port())
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Wakes the accept loop, which then sees `stop`.
        let _ = TcpStream::connect_timeout(&self.local_addr(), Duration::from_millis(200));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// One of a server's open connections, counted while it lives.
struct Slot(Arc<AtomicUsize>);

impl Slot {
    /// A slot, if fewer than [`MAX_CONNECTIONS`] are open.
    fn take(open: &Arc<AtomicUsize>) -> Option<Slot> {
        open.fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| {
            (n < MAX_CONNECTIONS).then_some(n + 1)
        })
        .ok()
        .map(|_| Slot(open.clone()))
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::AcqRel);
    }
}

fn accept_loop(listener: &TcpListener, live: &Live, hosts: &Arc<Hosts>, stop: &AtomicBool) {
    let open = Arc::new(AtomicUsize::new(0));
    while !stop.load(Ordering::Relaxed) {
        let stream = match listener.accept() {
            Ok((stream, _)) => stream,
            // Out of file descriptors, or a connection reset before it was taken:
            // wait a little and go on (the listener stays open).
            Err(_) => {
                std::thread::sleep(Duration::from_millis(50));
                continue;
            }
        };
        if stop.load(Ordering::Relaxed) {
            return;
        }
        // Over the limit: closed at once, costing no thread.
        let Some(slot) = Slot::take(&open) else {
            continue;
        };
        let (live, hosts) = (live.clone(), hosts.clone());
        let _ = std::thread::Builder::new()
            .name("live-conn".into())
            .spawn(move || {
                let _slot = slot;
                connection(stream, &live, &hosts);
            });
    }
}

/// Reads the request head: up to the blank line, at most [`MAX_HEAD`] bytes, within
/// [`HEAD_DEADLINE`]. `Err` with a status to send, or `None` to just close.
fn read_head(stream: &mut TcpStream) -> std::result::Result<Vec<u8>, Option<u16>> {
    let start = Instant::now();
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 1024];
    loop {
        let left = HEAD_DEADLINE.saturating_sub(start.elapsed());
        if left.is_zero() {
            return Err(Some(408));
        }
        let _ = stream.set_read_timeout(Some(left));
        let n = match stream.read(&mut buf) {
            Ok(0) | Err(_) => return Err(None),
            Ok(n) => n,
        };
        let from = head.len().saturating_sub(3);
        head.extend_from_slice(&buf[..n]);
        if head[from..].windows(4).any(|w| w == b"\r\n\r\n") {
            return Ok(head);
        }
        if head.len() > MAX_HEAD {
            return Err(Some(431));
        }
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        204 => "No Content",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    }
}

/// Headers of every answer: no sniffing, no framing, nothing from elsewhere.
const GUARDS: &str = "X-Content-Type-Options: nosniff\r\nX-Frame-Options: DENY\r\nReferrer-Policy: no-referrer\r\nContent-Security-Policy: default-src 'self'; img-src 'self'; style-src 'self' 'unsafe-inline'\r\n";

/// Writes a whole response and closes.
fn respond(
    stream: &mut TcpStream,
    status: u16,
    content_type: &str,
    cache: &str,
    extra: &str,
    body: &[u8],
) {
    let head = format!(
        "HTTP/1.1 {status} {}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nCache-Control: {cache}\r\n{GUARDS}{extra}Connection: close\r\n\r\n",
        reason(status),
        body.len()
    );
    let _ = stream
        .write_all(head.as_bytes())
        .and_then(|_| stream.write_all(body))
        .and_then(|_| stream.flush());
    linger(stream);
}

/// Closes after the answer is sent: input the request left unread (a refused body) is
/// read away briefly first, as closing over unread input would reset the connection and
/// could lose the answer.
fn linger(stream: &mut TcpStream) {
    let _ = stream.shutdown(std::net::Shutdown::Write);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
    let mut sink = [0u8; 4096];
    for _ in 0..16 {
        match stream.read(&mut sink) {
            Ok(n) if n > 0 => {}
            _ => break,
        }
    }
}

fn text(stream: &mut TcpStream, status: u16, why: &str, extra: &str) {
    let body = format!("{why}\n");
    respond(
        stream,
        status,
        "text/plain; charset=utf-8",
        "no-store",
        extra,
        body.as_bytes(),
    );
}

/// Answers the one request of a connection.
fn connection(mut stream: TcpStream, live: &Live, hosts: &Hosts) {
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    let _ = stream.set_nodelay(true);
    let head = match read_head(&mut stream) {
        Ok(head) => head,
        Err(Some(status)) => return text(&mut stream, status, reason(status), ""),
        Err(None) => return,
    };
    let mut headers = [httparse::EMPTY_HEADER; 32];
    let mut request = httparse::Request::new(&mut headers);
    let (method, target) = match request.parse(&head) {
        Ok(httparse::Status::Complete(_)) => (
            request.method.unwrap_or_default().to_string(),
            request.path.unwrap_or_default().to_string(),
        ),
        Err(httparse::Error::TooManyHeaders) => {
            return text(&mut stream, 431, "too many headers", "");
        }
        _ => return text(&mut stream, 400, "malformed request", ""),
    };
    let host = request
        .headers
        .iter()
        .find(|h| h.name.eq_ignore_ascii_case("host"))
        .map(|h| String::from_utf8_lossy(h.value).into_owned());
    match host {
        None => return text(&mut stream, 400, "no Host header", ""),
        Some(h) if !hosts.allows(&h) => {
            return text(
                &mut stream,
                403,
                "this server does not answer to that name",
                "",
            );
        }
        Some(_) => {}
    }
    let route = match route(&method, &target) {
        Ok(r) => r,
        Err(r) => {
            let allow = if r.status == 405 {
                "Allow: GET\r\n"
            } else {
                ""
            };
            return text(&mut stream, r.status, r.reason, allow);
        }
    };
    let png = |stream: &mut TcpStream, bytes: Option<&[u8]>, cache: &str| match bytes {
        Some(b) => respond(stream, 200, "image/png", cache, "", b),
        None => text(stream, 404, "no such image", ""),
    };
    match route {
        Route::Page => respond(
            &mut stream,
            200,
            "text/html; charset=utf-8",
            "no-cache",
            "",
            PAGE.as_bytes(),
        ),
        Route::Script => respond(
            &mut stream,
            200,
            "text/javascript; charset=utf-8",
            "no-cache",
            "",
            SCRIPT.as_bytes(),
        ),
        Route::Icon => respond(&mut stream, 204, "image/x-icon", "max-age=86400", "", b""),
        // A pass's image never changes: the browser may keep it.
        Route::Pass(g, f, p) => png(
            &mut stream,
            live.pass_image(g, f, p).as_deref().map(|v| &v[..]),
            "max-age=3600",
        ),
        Route::Frame(n) => {
            let bytes = live.frame_file(n).and_then(|p| std::fs::read(p).ok());
            png(&mut stream, bytes.as_deref(), "no-cache")
        }
        Route::Events => stream_events(stream, live),
    }
}

/// Streams `live`'s events to one page until it goes away, stops reading (a write
/// blocks past [`WRITE_TIMEOUT`]) or is dropped by the hub for falling behind.
fn stream_events(mut stream: TcpStream, live: &Live) {
    let Some((id, events)) = live.subscribe() else {
        return text(
            &mut stream,
            503,
            "too many pages open",
            "Retry-After: 2\r\n",
        );
    };
    let head = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nX-Accel-Buffering: no\r\nConnection: close\r\n\r\nretry: 1000\n\n";
    let mut last_write = Instant::now();
    if stream.write_all(head.as_bytes()).is_ok() {
        loop {
            let wrote = match events.recv_timeout(CLOSED_CHECK) {
                Ok(event) => stream.write_all(event.as_bytes()),
                Err(RecvTimeoutError::Timeout) if last_write.elapsed() >= KEEPALIVE => {
                    stream.write_all(b": keepalive\n\n")
                }
                Err(RecvTimeoutError::Timeout) if peer_closed(&stream) => break,
                Err(RecvTimeoutError::Timeout) => continue,
                // Dropped by the hub, or the hub is gone.
                Err(RecvTimeoutError::Disconnected) => break,
            };
            if wrote.is_err() {
                break;
            }
            last_write = Instant::now();
        }
    }
    live.unsubscribe(id);
}

/// Whether the page closed its end (end of input, without blocking).
fn peer_closed(stream: &TcpStream) -> bool {
    if stream.set_nonblocking(true).is_err() {
        return true;
    }
    let mut byte = [0u8; 1];
    let closed = match stream.peek(&mut byte) {
        Ok(n) => n == 0,
        Err(e) => e.kind() != std::io::ErrorKind::WouldBlock,
    };
    let _ = stream.set_nonblocking(false);
    closed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routes_are_exact() {
        assert_eq!(route("GET", "/"), Ok(Route::Page));
        assert_eq!(route("GET", "/app.js"), Ok(Route::Script));
        assert_eq!(route("GET", "/events"), Ok(Route::Events));
        assert_eq!(route("GET", "/pass/3/0/2.png"), Ok(Route::Pass(3, 0, 2)));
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
            "/pass/1/2.png",
            "/pass/1/2/3/4.png",
            "/pass/1/x/3.png",
            "/live.png",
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
            "/pass/1/../1.png",
        ] {
            assert_eq!(route("GET", bad).map_err(|r| r.status), Err(400), "{bad}");
        }
        for bad in ["http://localhost/", "*", "Cargo.toml", "/etc/passwd"] {
            assert!(route("GET", bad).is_err(), "{bad}");
        }
        for m in ["POST", "PUT", "DELETE", "HEAD", "OPTIONS", "TRACE", "get"] {
            assert_eq!(route(m, "/").map_err(|r| r.status), Err(405));
        }
    }

    #[test]
    fn hosts_on_loopback_are_loopback_names_only() {
        let hosts = Hosts::new("127.0.0.1:8787".parse().unwrap(), "127.0.0.1:8787");
        for ok in [
            "localhost",
            "localhost:8787",
            "LOCALHOST:1",
            "127.0.0.1:8787",
            "127.1.2.3",
            "[::1]:8787",
            "[::1]",
        ] {
            assert!(hosts.allows(ok), "{ok}");
        }
        for bad in [
            "evil.example:8787",
            "192.168.1.2:8787",
            "localhost.evil.example",
            "[::2]:80",
            "",
            "[::1]evil",
            "[::1",
        ] {
            assert!(!hosts.allows(bad), "{bad}");
        }
    }

    #[test]
    fn hosts_on_other_interfaces_are_addresses_and_this_machine() {
        let hosts = Hosts::new("0.0.0.0:8787".parse().unwrap(), "render-box:8787");
        for ok in [
            "localhost:8787",
            "192.168.1.2:8787",
            "10.0.0.1",
            "[fe80::1]:8787",
            "render-box:8787",
            "RENDER-BOX",
        ] {
            assert!(hosts.allows(ok), "{ok}");
        }
        for bad in [
            "evil.example:8787",
            "render-box.evil.example",
            "localhost.evil.example",
            "",
        ] {
            assert!(!hosts.allows(bad), "{bad}");
        }
    }
}
