//! Hot-reload latency: from saving an edit to the preview on disk, and to the final
//! frame on disk, through the real watcher (file-system events, debounce, reload,
//! cancel, render, atomic write); and with `--serve`, from the save to the first pass
//! and to the final image as events read by a page over HTTP.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use kinescope::Job;
use kinescope::live::{Live, http::Server};
use kinescope::watch::{WatchEvent, WatchOptions, run};

/// What a save leads to, as the bench sees it.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Seen {
    /// The first image (the preview on disk, or the first pass on the page).
    First,
    /// The final image.
    Final,
}

/// The names of the events a page reads from `addr`'s event stream, as milestones.
fn page_events(addr: std::net::SocketAddr, tx: Sender<Seen>) {
    use std::io::{BufRead, BufReader, Write};
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.write_all(b"GET /events HTTP/1.1\r\nHost: localhost\r\n\r\n")
        .unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(s).lines().map_while(Result::ok) {
            let seen = match line.strip_prefix("event: ") {
                Some("pass") => Seen::First,
                Some("finished") => Seen::Final,
                _ => continue,
            };
            if tx.send(seen).is_err() {
                return;
            }
        }
    });
}

/// Saves edits of `text` to a watched scene and times them to the first and the final
/// image, with the live view (`serve`) or without.
fn bench_scene(c: &mut Criterion, name: &str, text: &str, serve: bool) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.ron");
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("out");
    let (tx, rx): (Sender<Seen>, Receiver<Seen>) = mpsc::channel();
    let live = serve.then(|| Live::new(&scene, &out));
    let server = live
        .as_ref()
        .map(|l| Server::start("127.0.0.1:0", l.clone()).unwrap());
    let stop = Arc::new(AtomicBool::new(false));
    let opts = WatchOptions {
        scene: scene.clone(),
        job: Job::new().frame(0).unwrap(),
        out_dir: out,
        poll: false,
        exit_after: None,
        limits: Default::default(),
        animation: None,
        load_hook: None,
        live,
    };
    let s = stop.clone();
    let report_to = (!serve).then(|| tx.clone());
    let watcher = std::thread::spawn(move || {
        run(&opts, &s, &mut |e| {
            let seen = match e {
                WatchEvent::Preview { .. } => Seen::First,
                WatchEvent::Finished { .. } => Seen::Final,
                _ => return,
            };
            if let Some(tx) = &report_to {
                let _ = tx.send(seen);
            }
        })
        .unwrap()
    });
    if let Some(server) = &server {
        page_events(server.addr(), tx);
    }
    let wait = |want: Seen| loop {
        let seen = rx
            .recv_timeout(Duration::from_secs(120))
            .expect("watcher event");
        if seen == want {
            return;
        }
    };
    wait(Seen::Final);
    let mut edit = 0u32;
    // Each edit adds a different comment, so the content hash changes.
    let mut save = |scene: &Path| {
        edit += 1;
        std::fs::write(scene, format!("{text}\n// edit {edit}\n")).unwrap();
    };
    let (group, first, last) = if serve {
        (
            "live view latency",
            "save to first pass on the page",
            "save to final image on the page",
        )
    } else {
        (
            "watch latency",
            "edit to preview on disk",
            "edit to final frame on disk",
        )
    };
    let mut g = c.benchmark_group(format!("{group} ({name})"));
    g.sample_size(10);
    for (label, until) in [(first, Seen::First), (last, Seen::Final)] {
        g.bench_function(label, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let start = Instant::now();
                    save(&scene);
                    wait(until);
                    total += start.elapsed();
                    if until == Seen::First {
                        wait(Seen::Final);
                    }
                }
                total
            })
        });
    }
    g.finish();
    stop.store(true, Ordering::Relaxed);
    watcher.join().unwrap();
    drop(server);
}

fn bench_latency(c: &mut Criterion) {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for name in ["minimal.ron", "showcase.ron"] {
        let text = std::fs::read_to_string(scenes.join(name)).unwrap();
        bench_scene(c, name, &text, false);
        bench_scene(c, name, &text, true);
    }
}

criterion_group!(benches, bench_latency);
criterion_main!(benches);
