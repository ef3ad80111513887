//! Hot-reload latency: from saving an edit to the preview on disk, and to the final
//! frame on disk, through the real watcher (file-system events, debounce, reload,
//! cancel, render, atomic write).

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

fn bench_latency(c: &mut Criterion) {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for name in ["minimal.ron", "showcase.ron"] {
        let text = std::fs::read_to_string(scenes.join(name)).unwrap();
        bench_scene(c, name, &text);
    }
}

criterion_group!(benches, bench_latency);
criterion_main!(benches);
