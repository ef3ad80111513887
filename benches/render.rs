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

criterion_group!(benches, bench_showcase);
criterion_main!(benches);
