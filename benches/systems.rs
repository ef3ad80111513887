//! One bench per system, parameterised by entity count, so `cargo bench` shows how cost
//! grows with work: animate, bounds, extract, top-level BVH build, primary-ray render and
//! a full Whitted + distribution frame, on fields of moving spheres.

use std::sync::atomic::AtomicBool;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use kinescope::ecs::extract::{ExtractQuery, rows};
use kinescope::ecs::{animate::animate, bounds::compute_bounds, run_frame};
use kinescope::render::render_frame;
use kinescope::scene::procedural::moving_spheres;

const COUNTS: [usize; 3] = [1_000, 10_000, 100_000];

fn systems(c: &mut Criterion) {
    let mut g = c.benchmark_group("systems");
    g.sample_size(10);
    for n in COUNTS {
        let mut s = moving_spheres(n, 160, 90, 1);
        animate(&mut s.world, 0.0, 0.02);
        compute_bounds(&mut s.world, 0.0, 0.02);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("animate", n), &n, |b, _| {
            b.iter(|| animate(&mut s.world, 0.0, 0.02))
        });
        g.bench_with_input(BenchmarkId::new("bounds", n), &n, |b, _| {
            b.iter(|| compute_bounds(&mut s.world, 0.0, 0.02))
        });
        g.bench_with_input(BenchmarkId::new("extract", n), &n, |b, _| {
            b.iter(|| {
                let mut q = s.world.query::<ExtractQuery>();
                rows(&mut q).bounds.len()
            })
        });
        g.bench_with_input(BenchmarkId::new("bvh build (top level)", n), &n, |b, _| {
            let mut q = s.world.query::<ExtractQuery>();
            let r = rows(&mut q);
            b.iter(|| r.build())
        });
    }
    g.finish();
}

fn render(c: &mut Criterion) {
    let cancel = AtomicBool::new(false);
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    for n in COUNTS {
        for (name, depth, spp) in [("primary rays", 0, 1), ("full frame", 3, 4)] {
            let mut s = moving_spheres(n, 320, 180, spp);
            s.settings.max_depth = depth;
            if depth == 0 {
                s.lights.clear();
            }
            let (snap, _) = run_frame(&mut s, 0);
            let rays = render_frame(&snap, &cancel, &|| {}).unwrap().stats.total();
            g.throughput(Throughput::Elements(rays));
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| render_frame(&snap, &cancel, &|| {}).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, systems, render);
criterion_main!(benches);
