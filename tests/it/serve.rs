//! The live view (`watch --serve`): progressive passes that end in the bits `render`
//! writes, the event stream over real HTTP, errors on the page, refused requests, and
//! clients that stop reading.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use kinescope::film::Film;
use kinescope::pipeline::{Films, Hooks, PassReport, Sink, render_sequence};
use kinescope::{Job, Stage};
use serde_json::Value;

use crate::util::scene;

/// How long any one step may take before the test fails (a loaded 2-core machine).
const DEADLINE: Duration = Duration::from_secs(90);

/// A small scene whose colour `tint` is edited between saves: motion blur, a lens and
/// glossy reflection, so every sampler dimension is in play.
fn text(tint: f32, spp: u32, frames: u32) -> String {
    format!(
        r#"Scene(
    version: 1,
    render: (width: 40, height: 24, samples: {spp}, frames: (start: 0, end: {frames}), background: (0.5, 0.6, 0.8)),
    camera: (position: (0.0, 1.0, 4.0), look_at: (0.0, 0.5, 0.0), aperture: 0.05),
    materials: [
        (name: "ball", diffuse: Rgb({tint}, 0.2, 0.1), mirror: (0.3, 0.3, 0.3), roughness: 0.2),
        (name: "floor", diffuse: Checker(even: (0.8, 0.8, 0.8), odd: (0.2, 0.2, 0.2), size: 0.5)),
    ],
    lights: [Sphere(position: (2.0, 4.0, 3.0), radius: 0.5, color: (1.0, 1.0, 1.0), intensity: 60.0)],
    entities: [
        (name: "ground", shape: Plane(normal: (0.0, 1.0, 0.0)), material: "floor"),
        (name: "ball", shape: Sphere(radius: 0.5), material: "ball",
         transform: (translate: (0.0, 0.5, 0.0)), motion: (velocity: (1.0, 0.0, 0.0))),
    ],
)
"#
    )
}

/// Keeps every pass a sink is shown.
#[derive(Default)]
struct Passes {
    reports: Vec<PassReport>,
    films: Films,
}

impl Sink for Passes {
    fn pass(&mut self, report: &PassReport, film: &Film) -> kinescope::Result<()> {
        assert_eq!(film.width, report.width);
        self.reports.push(report.clone());
        Ok(())
    }

    fn frame(&mut self, frame: u32, film: Film) -> kinescope::Result<Option<PathBuf>> {
        self.films.frame(frame, film)
    }
}

fn bits(film: &Film) -> Vec<[u32; 3]> {
    film.pixels
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

fn frames_of(stage: &mut Stage, job: &Job) -> (Vec<(u32, Film)>, Vec<PassReport>) {
    let mut sink = Passes::default();
    render_sequence(stage, job, &mut sink, Hooks::default()).unwrap();
    (sink.films.0, sink.reports)
}

#[test]
fn progressive_passes_add_up_to_the_bits_of_one_pass() {
    for spp in [1, 5, 16, 37] {
        let mut stage = scene(&text(0.8, spp, 2));
        let (one, one_passes) = frames_of(&mut stage, &Job::new());
        let (many, passes) = frames_of(&mut stage, &Job::new().progressive(true));
        assert_eq!(
            one_passes.len(),
            2,
            "one pass per frame when not progressive"
        );
        let expected: Vec<u32> = [1, 4, 16, 64]
            .into_iter()
            .filter(|&n| n < spp)
            .chain([spp])
            .collect();
        let per_frame: Vec<(u32, u32)> = passes.iter().map(|p| (p.spp_from, p.spp)).collect();
        let mut want = Vec::new();
        for _ in 0..2 {
            let mut from = 0;
            for &n in &expected {
                want.push((from, n));
                from = n;
            }
        }
        assert_eq!(per_frame, want, "spp {spp}");
        assert!(passes.iter().filter(|p| p.is_last()).count() == 2);
        assert_eq!(one.len(), 2);
        for ((fa, a), (fb, b)) in one.iter().zip(&many) {
            assert_eq!(fa, fb);
            assert!(
                bits(a) == bits(b),
                "spp {spp} frame {fa}: progressive film differs"
            );
        }
        // The sums really are shared: rays of all passes together are one pass's rays.
        let rays = |r: &[PassReport]| r.iter().map(|p| p.stats.camera).sum::<u64>();
        assert_eq!(rays(&one_passes), rays(&passes), "spp {spp}");
    }
}

/// `kinescope watch scene.ron ARGS` on `scene_text` in a temp folder: the folder, the
/// child, and its output lines (stdout and stderr).
fn spawn_watch(scene_text: &str, args: &[&str]) -> (tempfile::TempDir, Child, Receiver<String>) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.ron"), scene_text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["watch", "scene.ron"])
        .args(args)
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, lines) = channel();
    let stdout = child.stdout.take().unwrap();
    let stderr = child.stderr.take().unwrap();
    for stream in [Box::new(stdout) as Box<dyn Read + Send>, Box::new(stderr)] {
        let tx = tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stream).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
    }
    (dir, child, lines)
}

/// `kinescope watch scene.ron --serve 127.0.0.1:0 --out out` on a scene in a temp
/// folder (also used by the browser test).
pub struct Served {
    pub dir: tempfile::TempDir,
    pub child: Child,
    pub addr: SocketAddr,
    lines: Receiver<String>,
}

impl Served {
    pub fn start(scene_text: &str) -> Served {
        let (dir, child, lines) =
            spawn_watch(scene_text, &["--serve", "127.0.0.1:0", "--out", "out"]);
        let deadline = Instant::now() + DEADLINE;
        let addr = loop {
            let line = lines
                .recv_timeout(deadline.saturating_duration_since(Instant::now()))
                .expect("the watcher prints its URL");
            if let Some(url) = line.strip_prefix("live view at http://") {
                break url.trim_end_matches('/').parse().unwrap();
            }
        };
        Served {
            dir,
            child,
            addr,
            lines,
        }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Saves the scene as editors do: a temp file renamed over it.
    fn save(&self, text: &str) {
        let tmp = self.path(".scene.ron.swp");
        std::fs::write(&tmp, text).unwrap();
        std::fs::rename(tmp, self.path("scene.ron")).unwrap();
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        while self.lines.try_recv().is_ok() {}
    }
}

/// One raw HTTP/1.1 request: status, headers (lower-case names) and body.
fn request(addr: SocketAddr, raw: &str) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(DEADLINE)).unwrap();
    s.write_all(raw.as_bytes()).unwrap();
    let mut bytes = Vec::new();
    let _ = s.read_to_end(&mut bytes);
    let split = bytes
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a complete response head");
    let head = String::from_utf8_lossy(&bytes[..split]).to_lowercase();
    let status = head[9..12].parse().unwrap();
    (status, head, bytes[split + 4..].to_vec())
}

/// The status of a GET, read from the response's first line only (an event stream
/// does not end).
fn status_of(addr: SocketAddr, target: &str) -> u16 {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(DEADLINE)).unwrap();
    s.write_all(format!("GET {target} HTTP/1.1\r\nHost: localhost\r\n\r\n").as_bytes())
        .unwrap();
    let mut line = String::new();
    BufReader::new(s).read_line(&mut line).unwrap();
    line[9..12].parse().unwrap()
}

fn get(addr: SocketAddr, target: &str) -> (u16, String, Vec<u8>) {
    request(
        addr,
        &format!("GET {target} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"),
    )
}

/// A page's event stream: (event name, data) in order of arrival. Dropping it closes
/// the connection.
struct Stream {
    events: Receiver<(String, Value)>,
    socket: TcpStream,
}

impl Drop for Stream {
    fn drop(&mut self) {
        let _ = self.socket.shutdown(std::net::Shutdown::Both);
    }
}

impl Stream {
    fn open(addr: SocketAddr) -> Stream {
        let mut s = TcpStream::connect(addr).unwrap();
        s.write_all(
            b"GET /events HTTP/1.1\r\nHost: localhost:8787\r\nAccept: text/event-stream\r\n\r\n",
        )
        .unwrap();
        let (tx, events) = channel();
        let reader = s.try_clone().unwrap();
        std::thread::spawn(move || {
            let mut name = String::new();
            let mut r = BufReader::new(reader);
            let mut line = String::new();
            let mut head = true;
            while r.read_line(&mut line).is_ok_and(|n| n > 0) {
                let l = line.trim_end_matches(['\r', '\n']).to_string();
                line.clear();
                if head {
                    head = !l.is_empty();
                    if l.starts_with("HTTP/1.1") {
                        assert!(l.contains("200"), "{l}");
                    }
                    continue;
                }
                if let Some(n) = l.strip_prefix("event: ") {
                    name = n.to_string();
                } else if let Some(d) = l.strip_prefix("data: ") {
                    let v: Value = serde_json::from_str(d).unwrap();
                    if tx.send((std::mem::take(&mut name), v)).is_err() {
                        return;
                    }
                }
            }
        });
        Stream { events, socket: s }
    }

    /// The events up to and including the first that `stop` accepts.
    fn until(&self, what: &str, stop: impl Fn(&str, &Value) -> bool) -> Vec<(String, Value)> {
        let deadline = Instant::now() + DEADLINE;
        let mut seen = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.events.recv_timeout(left) {
                Ok((n, v)) => {
                    let done = stop(&n, &v);
                    seen.push((n, v));
                    if done {
                        return seen;
                    }
                }
                Err(_) => panic!("no {what} within {DEADLINE:?}; saw {seen:?}"),
            }
        }
    }
}

fn finished(generation: u64) -> impl Fn(&str, &Value) -> bool {
    move |n, v| n == "finished" && v["generation"] == generation
}

#[test]
fn the_page_sees_each_pass_of_an_edit_in_order_ending_in_the_bits_render_writes() {
    let served = Served::start(&text(0.8, 20, 1));
    let (status, head, page) = get(served.addr, "/");
    assert_eq!(status, 200);
    assert!(head.contains("content-type: text/html"));
    let page = String::from_utf8(page).unwrap();
    assert!(
        page.contains("<script src=\"/app.js\">") && !page.contains("http"),
        "no CDN"
    );
    let (status, _, script) = get(served.addr, "/app.js");
    assert_eq!(status, 200);
    assert!(
        String::from_utf8(script)
            .unwrap()
            .contains("new EventSource(\"/events\")")
    );

    let stream = Stream::open(served.addr);
    let (name, hello) = stream.until("hello", |_, _| true).remove(0);
    assert_eq!(name, "hello");
    assert_eq!(hello["scene"], "scene.ron");
    stream.until("the first render", finished(1));

    served.save(&text(0.2, 20, 1));
    let events = stream.until("the edit's render", finished(2));
    let names: Vec<&str> = events
        .iter()
        .map(|(n, _)| n.as_str())
        .filter(|n| *n != "progress")
        .collect();
    assert_eq!(
        names,
        [
            "started", "pass", "pass", "pass", "pass", "pass", "frame", "finished"
        ],
        "{events:?}"
    );
    let passes: Vec<&Value> = events
        .iter()
        .filter(|(n, _)| n == "pass")
        .map(|(_, v)| v)
        .collect();
    // The quick preview at a quarter of the size, then the frame at 1, 4, 16, 20 spp.
    let shape: Vec<(u64, u64, u64, bool)> = passes
        .iter()
        .map(|p| {
            (
                p["pass"].as_u64().unwrap(),
                p["spp"].as_u64().unwrap(),
                p["width"].as_u64().unwrap(),
                p["final"].as_bool().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        shape,
        [
            (0, 1, 10, false),
            (1, 1, 40, false),
            (2, 4, 40, false),
            (3, 16, 40, false),
            (4, 20, 40, true)
        ]
    );
    for p in &passes {
        assert_eq!(p["generation"], 2);
        assert!(p["mrays_per_s"].as_f64().unwrap() > 0.0);
        assert!(p["render_ms"].as_f64().unwrap() > 0.0);
    }
    let times: Vec<f64> = passes
        .iter()
        .map(|p| p["since_save_ms"].as_f64().unwrap())
        .collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
    // Progress events belong to the passes they fall between.
    for (n, v) in &events {
        if n == "progress" {
            assert!(v["done"].as_u64().unwrap() <= v["tiles"].as_u64().unwrap());
        }
    }

    // The last pass's image is the frame on disk, and both are what `render` writes.
    let (status, head, live) = get(served.addr, passes[4]["image"].as_str().unwrap());
    assert_eq!(status, 200);
    assert!(head.contains("content-type: image/png"));
    let on_disk = std::fs::read(served.path("out/frame_0000.png")).unwrap();
    assert!(live == on_disk, "the final pass is the file");
    let (status, _, served_frame) = get(served.addr, "/frames/0.png?g=2");
    assert_eq!(status, 200);
    assert!(served_frame == on_disk);
    let out = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["render", "scene.ron", "--out", "rendered"])
        .current_dir(served.dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rendered = std::fs::read(served.path("rendered/frame_0000.png")).unwrap();
    assert!(
        rendered == on_disk,
        "watch --serve and render write the same bytes"
    );
    let (status, _, _) = get(served.addr, "/frames/1.png");
    assert_eq!(status, 404, "frame 1 is not in the scene's range");
}

#[test]
fn a_save_cancels_the_passes_of_the_render_before_it() {
    // Far more samples than can render before the save is seen.
    let served = Served::start(&text(0.8, 16384, 1));
    let stream = Stream::open(served.addr);
    // (A page that connects late hears of the passes so far in its hello.)
    let full = |v: &Value| v["pass"].as_u64().is_some_and(|p| p >= 1);
    stream.until("a full-size pass", |n, v| {
        (n == "pass" && full(v)) || (n == "hello" && full(&v["pass"]))
    });
    served.save(&text(0.2, 4, 1));
    let events = stream.until("the edit's render", finished(2));
    let names: Vec<(&str, u64)> = events
        .iter()
        .filter(|(n, _)| n != "progress")
        .map(|(n, v)| (n.as_str(), v["generation"].as_u64().unwrap()))
        .collect();
    let cancelled = names
        .iter()
        .position(|e| *e == ("cancelled", 1))
        .unwrap_or_else(|| panic!("{names:?}"));
    assert!(
        names[..cancelled].iter().all(|(n, _)| *n == "pass"),
        "{names:?}"
    );
    assert_eq!(names[cancelled + 1], ("started", 2), "{names:?}");
    assert!(
        !names.contains(&("frame", 1)),
        "the cancelled render wrote no frame"
    );
}

#[test]
fn a_save_during_a_long_render_loads_at_once_without_waiting_for_its_tiles() {
    // One pass of minutes (no --serve); the edit moves a mesh vertex, so its load builds
    // a BVH with rayon, which must not wait behind the render's tiles.
    let scene = |z: f32, spp: u32| {
        // A strip of 4000 triangles: big enough that its BVH build goes parallel.
        let n = 4000;
        let positions: Vec<String> = (0..n + 2)
            .map(|i| {
                format!(
                    "({}, {}, {z})",
                    i as f32 * 0.001 - 2.0,
                    (i % 2) as f32 * 0.1
                )
            })
            .collect();
        let triangles: Vec<String> = (0..n)
            .map(|i| format!("({i}, {}, {})", i + 1, i + 2))
            .collect();
        let mesh = format!(
            "(name: \"strip\", shape: Mesh(positions: [{}], triangles: [{}]), material: \"ball\"),",
            positions.join(", "),
            triangles.join(", ")
        );
        text(0.8, spp, 1)
            .replace("width: 40, height: 24", "width: 160, height: 90")
            .replace("entities: [", &format!("entities: [\n        {mesh}"))
    };
    let (dir, mut child, lines) = spawn_watch(&scene(0.0, 65536), &["--out", "out"]);
    let found = |what: &str, limit: Duration| -> bool {
        let deadline = Instant::now() + limit;
        while let Ok(l) = lines.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            if l.contains(what) {
                return true;
            }
        }
        false
    };
    assert!(found("[1] preview in", DEADLINE), "the first render began");
    std::thread::sleep(Duration::from_millis(300));
    let tmp = dir.path().join(".scene.tmp");
    std::fs::write(&tmp, scene(0.5, 1)).unwrap();
    std::fs::rename(&tmp, dir.path().join("scene.ron")).unwrap();
    let saved = Instant::now();
    let ok = found("[1] cancelled by a newer edit", Duration::from_secs(30));
    let took = saved.elapsed();
    let _ = child.kill();
    let _ = child.wait();
    assert!(ok, "the save was not loaded within 30 s");
    assert!(took < Duration::from_secs(30), "{took:?}");
}

#[test]
fn a_broken_save_shows_its_position_and_the_fix_clears_it() {
    let served = Served::start(&text(0.8, 4, 1));
    let stream = Stream::open(served.addr);
    stream.until("the first render", finished(1));
    let broken = text(0.8, 4, 1).replace("samples: 4,", "samples: 4,,");
    served.save(&broken);
    let events = stream.until("the error", |n, _| n == "failed");
    let message = events.last().unwrap().1["message"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(message.starts_with("scene.ron:3:"), "{message}");
    // A page opened now is told of the error too.
    let late = Stream::open(served.addr);
    let (_, hello) = late.until("hello", |_, _| true).remove(0);
    assert_eq!(hello["error"].as_str(), Some(message.as_str()));
    assert_eq!(hello["generation"], 1, "the last good render stays");

    served.save(&text(0.3, 4, 1));
    let events = stream.until("the fixed render", finished(2));
    assert_eq!(events[0].0, "started", "{events:?}");
    let late = Stream::open(served.addr);
    let (_, hello) = late.until("hello", |_, _| true).remove(0);
    assert!(hello["error"].is_null(), "{hello}");
}

#[test]
fn only_get_of_the_known_paths_is_served_and_traversal_is_refused() {
    let served = Served::start(&text(0.8, 1, 1));
    let secret = std::fs::read_to_string(served.path("scene.ron")).unwrap();
    let targets = [
        "/../Cargo.toml",
        "/../../Cargo.toml",
        "/%2e%2e%2fCargo.toml",
        "/%2E%2E%2F%2E%2E%2FCargo.toml",
        "/..%2f..%2fCargo.toml",
        "/%252e%252e%252fCargo.toml",
        "/frames/../scene.ron",
        "/frames/..%2fscene.ron",
        "/frames/0.png/../../scene.ron",
        "/frames/%2e%2e/scene.ron",
        "/..\\scene.ron",
        "//etc/passwd",
        "/etc/passwd",
        "/scene.ron",
        "/out/frame_0000.png",
        "/preview.png",
        "http://127.0.0.1/../scene.ron",
        "/%00",
    ];
    for target in targets {
        let (status, _, body) = get(served.addr, target);
        assert!([400, 403, 404].contains(&status), "{target}: {status}");
        let body = String::from_utf8_lossy(&body);
        assert!(
            !body.contains("Scene(") && !body.contains("[package]") && !body.contains("root:"),
            "{target}"
        );
        assert!(!secret.is_empty());
    }
    for method in ["POST", "PUT", "DELETE", "HEAD", "OPTIONS", "PATCH"] {
        let (status, head, _) = request(
            served.addr,
            &format!(
                "{method} / HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
            ),
        );
        assert_eq!(status, 405, "{method}");
        assert!(head.contains("allow: get"), "{method}");
    }
    // A refused body is read away, so the answer arrives instead of a reset.
    let body = "x".repeat(100_000);
    let (status, _, _) = request(
        served.addr,
        &format!(
            "POST /events HTTP/1.1\r\nHost: localhost\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        ),
    );
    assert_eq!(status, 405);
    // Another name for this server (DNS rebinding) is refused while it listens on
    // loopback.
    let (status, _, _) = request(
        served.addr,
        "GET / HTTP/1.1\r\nHost: attacker.example:8787\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(status, 403);
    let (status, _, _) = request(
        served.addr,
        "GET / HTTP/1.1\r\nHost: localhost:9000\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(
        status, 200,
        "any port of localhost (ssh -L forwards another one)"
    );
    let (status, _, _) = request(served.addr, "GET / HTTP/1.1\r\nConnection: close\r\n\r\n");
    assert_eq!(status, 400, "no Host");
    let (status, _, _) = request(served.addr, "GET / HTTP/1.0\r\n\r\n");
    assert_eq!(status, 400, "no Host");
    let long = format!(
        "GET /{} HTTP/1.1\r\nHost: localhost\r\n\r\n",
        "a".repeat(20_000)
    );
    let (status, _, _) = request(served.addr, &long);
    assert_eq!(status, 431, "a request head past 8 KiB");
    let many: String = (0..40).map(|i| format!("X-{i}: y\r\n")).collect();
    let (status, _, _) = request(
        served.addr,
        &format!("GET / HTTP/1.1\r\nHost: localhost\r\n{many}\r\n"),
    );
    assert_eq!(status, 431, "more than 32 headers");
}

#[test]
fn closed_pages_free_their_places_and_idle_connections_are_capped() {
    let served = Served::start(&text(0.8, 1, 1));
    let stream = Stream::open(served.addr);
    stream.until("the first render", finished(1));
    // As many pages as may be open at once, and one more, which is refused.
    let pages: Vec<Stream> = (1..kinescope::live::MAX_CLIENTS)
        .map(|_| Stream::open(served.addr))
        .collect();
    for p in &pages {
        p.until("hello", |n, _| n == "hello");
    }
    let (status, head, _) = get(served.addr, "/events");
    assert_eq!(status, 503, "{head}");
    assert!(head.contains("retry-after: 2"), "{head}");
    // Closed pages free their places while nothing renders (no event is sent).
    drop(pages);
    let deadline = Instant::now() + DEADLINE;
    while status_of(served.addr, "/events") == 503 {
        assert!(Instant::now() < deadline, "closed pages keep their places");
        std::thread::sleep(Duration::from_millis(50));
    }
    // Connections that never send a request hold at most 64 places; beyond that a
    // connection is closed at once.
    let idle: Vec<TcpStream> = (0..70)
        .map(|_| TcpStream::connect(served.addr).unwrap())
        .collect();
    let mut extra = TcpStream::connect(served.addr).unwrap();
    extra.set_read_timeout(Some(DEADLINE)).unwrap();
    let _ = extra.write_all(b"GET / HTTP/1.1\r\nHost: localhost\r\n\r\n");
    let mut buf = Vec::new();
    let _ = extra.read_to_end(&mut buf);
    assert!(buf.is_empty(), "over the limit: closed without an answer");
    drop(idle);
    let deadline = Instant::now() + DEADLINE;
    loop {
        // The places come back as the server sees the idle connections close.
        let mut s = TcpStream::connect(served.addr).unwrap();
        s.set_read_timeout(Some(DEADLINE)).unwrap();
        let _ = s.write_all(b"GET / HTTP/1.1\r\nHost: localhost\r\n\r\n");
        let mut buf = Vec::new();
        let _ = s.read_to_end(&mut buf);
        if buf.starts_with(b"HTTP/1.1 200") {
            break;
        }
        assert!(Instant::now() < deadline, "no place came back");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_page_that_stops_reading_does_not_hold_up_the_render() {
    // Many frames, each in passes: hundreds of events, more than the stalled page's
    // queue and socket take.
    let served = Served::start(&text(0.8, 64, 40));
    let stalled = TcpStream::connect(served.addr).unwrap();
    (&stalled)
        .write_all(b"GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .unwrap();
    let reading = Stream::open(served.addr);
    let events = reading.until("the first render", finished(1));
    let frames = events.iter().filter(|(n, _)| n == "frame").count();
    assert_eq!(frames, 40);
    let passes = events.iter().filter(|(n, _)| n == "pass").count();
    assert!(passes >= 40 * 4, "{passes}");
    // The render went on while one page read nothing; the watcher still answers.
    let (status, _, _) = get(served.addr, "/");
    assert_eq!(status, 200);
    drop(stalled);
}

#[test]
fn ctrl_c_stops_the_watcher_and_its_server_promptly_with_pages_open() {
    // A long render: many frames at many samples.
    let mut served = Served::start(&text(0.8, 4096, 40));
    let stream = Stream::open(served.addr);
    stream.until("a pass", |n, _| n == "pass");
    let sent = Command::new("kill")
        .args(["-INT", &served.child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = served.child.try_wait().unwrap() {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "still running after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(status.code(), Some(0));
    let temps: Vec<_> = std::fs::read_dir(served.path("out"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(temps.is_empty(), "{temps:?}");
    assert!(
        TcpStream::connect(served.addr).is_err(),
        "the port is closed"
    );
}

#[test]
fn a_taken_port_is_a_clear_error() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.ron"), text(0.8, 1, 1)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["watch", "scene.ron", "--serve", &addr])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("cannot serve the live view on {addr}: ")) && err.contains("in use"),
        "{err}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["watch", "scene.ron", "--serve", "no-port"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot serve the live view on no-port: not a host:port address"),
        "{err}"
    );
    drop(listener);
}
