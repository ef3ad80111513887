//! Rays per second on the showcase scene: the per-frame systems, and the render of the
//! snapshot (criterion reports the throughput in rays/s: "elem/s").

use std::path::Path;
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kinescope::ecs::run_frame;
use kinescope::render::render_frame;

fn showcase(width: u32, height: u32, spp: u32) -> kinescope::Scene {
    let mut s = kinescope::load_str(kinescope::scene::SHOWCASE, Path::new("showcase.ron")).unwrap();
    s.settings.width = width;
    s.settings.height = height;
    s.settings.spp = spp;
    s
}

fn bench_showcase(c: &mut Criterion) {
    let cancel = AtomicBool::new(false);
    let mut scene = showcase(320, 180, 4);
    let (snap, _) = run_frame(&mut scene, 1);
    let rays = render_frame(&snap, &cancel, &|| {}).unwrap().stats.total();

    let mut g = c.benchmark_group("showcase");
    g.sample_size(10);
    g.bench_function("systems (animate, bounds, extract, accel)", |b| {
        b.iter(|| run_frame(&mut scene, 1))
    });
    g.throughput(Throughput::Elements(rays));
    g.bench_function("render 320x180x4 (rays)", |b| {
        b.iter(|| render_frame(&snap, &cancel, &|| {}).unwrap())
    });
    g.finish();
}

/// A field of `n` spheres of which one in a hundred moves, with the given shutter.
fn mostly_static(n: usize, shutter: &str) -> kinescope::Scene {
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
    let cancel = AtomicBool::new(false);
    let mut g = c.benchmark_group("motion overhead (10k spheres, 1% moving)");
    g.sample_size(10);
    for (name, shutter) in [
        ("shutter closed", "(open: 0, close: 0)"),
        ("shutter open", "(open: 0, close: 0.5)"),
    ] {
        let mut scene = mostly_static(10_000, shutter);
        let (snap, _) = run_frame(&mut scene, 1);
        let rays = render_frame(&snap, &cancel, &|| {}).unwrap().stats.total();
        g.throughput(Throughput::Elements(rays));
        g.bench_function(name, |b| {
            b.iter(|| render_frame(&snap, &cancel, &|| {}).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench_showcase, bench_motion_overhead);
criterion_main!(benches);
