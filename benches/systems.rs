//! One bench per system, parameterised by entity count, so `cargo bench` shows how cost
//! grows with work: animate, bounds, extract, top-level BVH build, primary-ray render and
//! a full Whitted + distribution frame, on fields of moving spheres. Renders go through
//! the frame loop that ships (`render_sequence`) and are timed by its frame reports.

use std::path::Path;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use kinescope::accel::TopLevel;
use kinescope::pipeline::{Discard, Hooks, render_sequence};
use kinescope::scene::load_desc;
use kinescope::scene::procedural::{moving_spheres, moving_spheres_desc};
use kinescope::{Job, Stage};

const COUNTS: [usize; 3] = [1_000, 10_000, 100_000];

fn systems(c: &mut Criterion) {
    let mut g = c.benchmark_group("systems");
    g.sample_size(10);
    for n in COUNTS {
        let mut s = moving_spheres(n, 160, 90, 1).unwrap();
        let (t0, t1) = s.shutter_interval(0, s.settings().fps);
        s.animate(t0, t1);
        s.compute_bounds(t0, t1).unwrap();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("animate", n), &n, |b, _| {
            b.iter(|| s.animate(t0, t1))
        });
        g.bench_with_input(BenchmarkId::new("bounds", n), &n, |b, _| {
            b.iter(|| s.compute_bounds(t0, t1).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("extract", n), &n, |b, _| {
            b.iter(|| s.extract(t0, t1, |rows, _| rows.bounds.len()))
        });
        g.bench_with_input(BenchmarkId::new("bvh build (top level)", n), &n, |b, _| {
            s.extract(t0, t1, |rows, _| {
                b.iter(|| rows.clone().build(&mut TopLevel::default()))
            })
        });
        g.bench_with_input(BenchmarkId::new("bvh refit (top level)", n), &n, |b, _| {
            s.extract(t0, t1, |rows, top| {
                rows.clone().build(top);
                b.iter(|| rows.clone().build(top))
            })
        });
    }
    g.finish();
}

/// Render time of `iters` renders of frame 0 through the frame loop.
fn render_time(stage: &mut Stage, job: &Job, iters: u64) -> Duration {
    (0..iters)
        .map(|_| render_sequence(stage, job, &mut Discard, Hooks::default()).unwrap()[0].render)
        .sum()
}

fn render(c: &mut Criterion) {
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    let job = Job::new().frame(0).unwrap();
    for n in COUNTS {
        for (name, depth, spp) in [("primary rays", 0, 1), ("full frame", 3, 4)] {
            let mut desc = moving_spheres_desc(n, 320, 180, spp);
            desc.render.max_depth = depth;
            if depth == 0 {
                desc.lights.clear();
            }
            let mut s = load_desc(desc, Path::new("spheres.ron")).unwrap();
            let reports = render_sequence(&mut s, &job, &mut Discard, Hooks::default()).unwrap();
            g.throughput(Throughput::Elements(reports[0].stats.total()));
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter_custom(|iters| render_time(&mut s, &job, iters))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, systems, render);
criterion_main!(benches);
