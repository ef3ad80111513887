//! Rays per second on the showcase scene: the per-frame systems, and the render of the
//! snapshot (criterion reports the throughput in rays/s: "elem/s").

use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kinescope::pipeline::{Discard, Hooks, render_sequence};
use kinescope::{Job, Stage};

/// Render time of `iters` renders of the job's frame through the frame loop.
fn render_time(stage: &mut Stage, job: &Job, iters: u64) -> Duration {
    (0..iters)
        .map(|_| render_sequence(stage, job, &mut Discard, Hooks::default()).unwrap()[0].render)
        .sum()
}

/// Rays of one render of the job's frame.
fn rays(stage: &mut Stage, job: &Job) -> u64 {
    render_sequence(stage, job, &mut Discard, Hooks::default()).unwrap()[0]
        .stats
        .total()
}

fn bench_showcase(c: &mut Criterion) {
    let mut stage =
        kinescope::load_str(kinescope::scene::SHOWCASE, Path::new("showcase.ron")).unwrap();
    let job = Job::new().size(320, 180).spp(4).frame(1).unwrap();
    let settings = job.settings(&stage).unwrap();
    let rays = rays(&mut stage, &job);

    let mut g = c.benchmark_group("showcase");
    g.sample_size(10);
    g.bench_function("systems (animate, bounds, extract, accel)", |b| {
        b.iter(|| stage.run_frame(1, &settings).unwrap())
    });
    g.throughput(Throughput::Elements(rays));
    g.bench_function("render 320x180x4 (rays)", |b| {
        b.iter_custom(|iters| render_time(&mut stage, &job, iters))
    });
    g.finish();
}

/// A field of `n` spheres of which one in a hundred moves, with the given shutter.
fn mostly_static(n: usize, shutter: &str) -> kinescope::Stage {
    let mut e = String::from("(name: \"floor\", shape: Plane()),");
    let side = (n as f32).sqrt().ceil() as usize;
    for i in 0..n {
        let (x, z) = ((i % side) as f32 - side as f32 / 2.0, (i / side) as f32);
        let motion = if i % 100 == 0 {
            ", motion: (velocity: (2, 0, 0))"
        } else {
            ""
        };
        e += &format!(
            "(name: \"s{i}\", shape: Sphere(radius: 0.3), transform: (translate: ({x}, 0.3, {})){motion}),",
            -z
        );
    }
    let text = format!(
        "Scene(version: 1, render: (width: 160, height: 90, samples: 4), camera: (position: (0, 4, 6), look_at: (0, 0, -10), shutter: {shutter}), lights: [Point(position: (0, 10, 0), intensity: 300)], entities: [{e}])"
    );
    kinescope::load_str(&text, Path::new("field.ron")).unwrap()
}

fn bench_motion_overhead(c: &mut Criterion) {
    // Static entities must not pay for motion: the same frame with the shutter open
    // (1 % of the spheres blur) and closed (everything static).
    let mut g = c.benchmark_group("motion overhead (10k spheres, 1% moving)");
    let job = Job::new().frame(1).unwrap();
    g.sample_size(10);
    for (name, shutter) in [
        ("shutter closed", "(open: 0, close: 0)"),
        ("shutter open", "(open: 0, close: 0.5)"),
    ] {
        let mut scene = mostly_static(10_000, shutter);
        g.throughput(Throughput::Elements(rays(&mut scene, &job)));
        g.bench_function(name, |b| {
            b.iter_custom(|iters| render_time(&mut scene, &job, iters))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_showcase, bench_motion_overhead);
criterion_main!(benches);
