//! Hot-reload latency: from saving an edit to the preview on disk, and to the final
//! frame on disk, through the real watcher (file-system events, debounce, reload,
//! cancel, render, atomic write); and with `--serve`, from the save to the first pass
//! and to the final image as events read by a page over HTTP.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use kinescope::Job;
use kinescope::watch::{WatchEvent, WatchOptions, run};

fn bench_scene(c: &mut Criterion, name: &str, text: &str) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.ron");
    std::fs::write(&scene, text).unwrap();
    let (tx, rx) = mpsc::channel::<WatchEvent>();
    let stop = Arc::new(AtomicBool::new(false));
    let opts = WatchOptions {
        scene: scene.clone(),
        job: Job::new().frame(0).unwrap(),
        out_dir: dir.path().join("out"),
        poll: false,
        exit_after: None,
        limits: Default::default(),
        load_hook: None,
        live: None,
    };
    let s = stop.clone();
    let watcher = std::thread::spawn(move || {
        run(&opts, &s, &mut |e| {
            let _ = tx.send(e.clone());
        })
        .unwrap()
    });
    let wait = |pred: &dyn Fn(&WatchEvent) -> bool| loop {
        let e = rx
            .recv_timeout(Duration::from_secs(120))
            .expect("watcher event");
        if pred(&e) {
            return;
        }
    };
    wait(&|e| matches!(e, WatchEvent::Finished { .. }));
    let mut edit = 0u32;
    // Each edit changes the background colour slightly, so the content hash changes.
    let mut save = |scene: &Path| {
        edit += 1;
        let t = text.replacen("seed: ", &format!("seed: {edit}{}", ""), 1);
        let t = if t == text {
            format!("{text}\n// edit {edit}\n")
        } else {
            t
        };
        std::fs::write(scene, t).unwrap();
    };
    let mut g = c.benchmark_group(format!("watch latency ({name})"));
    g.sample_size(10);
    g.bench_function("edit to preview on disk", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let start = Instant::now();
                save(&scene);
                wait(&|e| matches!(e, WatchEvent::Preview { .. }));
                total += start.elapsed();
                wait(&|e| matches!(e, WatchEvent::Finished { .. }));
            }
            total
        })
    });
    g.bench_function("edit to final frame on disk", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let start = Instant::now();
                save(&scene);
                wait(&|e| matches!(e, WatchEvent::Finished { .. }));
                total += start.elapsed();
            }
            total
        })
    });
    g.finish();
    stop.store(true, Ordering::Relaxed);
    watcher.join().unwrap();
}

/// The names of the events a page reads from `addr`'s event stream, with their
/// generation, as they arrive.
fn page_events(addr: std::net::SocketAddr) -> mpsc::Receiver<(String, u64)> {
    use std::io::{BufRead, BufReader, Write};
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.write_all(b"GET /events HTTP/1.1\r\nHost: localhost\r\n\r\n")
        .unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut name = String::new();
        for line in BufReader::new(s).lines().map_while(Result::ok) {
            if let Some(n) = line.strip_prefix("event: ") {
                name = n.to_string();
            } else if let Some(d) = line.strip_prefix("data: ") {
                let v: serde_json::Value = serde_json::from_str(d).unwrap();
                let g = v["generation"].as_u64().unwrap_or(0);
                if tx.send((std::mem::take(&mut name), g)).is_err() {
                    return;
                }
            }
        }
    });
    rx
}

fn bench_served(c: &mut Criterion, name: &str, text: &str) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.ron");
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("out");
    let live = kinescope::live::Live::new(&scene, &out);
    let server = kinescope::live::http::Server::start("127.0.0.1:0", live.clone()).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let opts = WatchOptions {
        scene: scene.clone(),
        job: Job::new().frame(0).unwrap(),
        out_dir: out,
        poll: false,
        exit_after: None,
        limits: Default::default(),
        load_hook: None,
        live: Some(live),
    };
    let s = stop.clone();
    let watcher = std::thread::spawn(move || run(&opts, &s, &mut |_| {}).unwrap());
    let events = page_events(server.addr());
    let mut generation = 0;
    let wait = |what: &str, generation: u64| loop {
        let (n, g) = events
            .recv_timeout(Duration::from_secs(120))
            .expect("page event");
        if n == what && g == generation {
            return;
        }
    };
    generation += 1;
    wait("finished", generation);
    let mut edit = 0u32;
    let mut save = |scene: &Path| {
        edit += 1;
        std::fs::write(scene, format!("{text}\n// edit {edit}\n")).unwrap();
    };
    let mut g = c.benchmark_group(format!("live view latency ({name})"));
    g.sample_size(10);
    g.bench_function("save to first pass on the page", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let start = Instant::now();
                save(&scene);
                generation += 1;
                wait("pass", generation);
                total += start.elapsed();
                wait("finished", generation);
            }
            total
        })
    });
    g.bench_function("save to final image on the page", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let start = Instant::now();
                save(&scene);
                generation += 1;
                wait("finished", generation);
                total += start.elapsed();
            }
            total
        })
    });
    g.finish();
    stop.store(true, Ordering::Relaxed);
    watcher.join().unwrap();
    drop(server);
}

fn bench_latency(c: &mut Criterion) {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for name in ["minimal.ron", "showcase.ron"] {
        let text = std::fs::read_to_string(scenes.join(name)).unwrap();
        bench_scene(c, name, &text);
        bench_served(c, name, &text);
    }
}

criterion_group!(benches, bench_latency);
criterion_main!(benches);
