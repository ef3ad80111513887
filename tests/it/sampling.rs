//! The sampler: stratified in every pair of dimensions, decorrelated between pixels.

use kinescope::math::Vec2;
use kinescope::sampling::{Sampler, warp::concentric_disk};

fn points(pixel: (u32, u32), pair: usize, n: u32) -> Vec<Vec2> {
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(42, 3, pixel.0, pixel.1, i);
            let mut p = Vec2::ZERO;
            for _ in 0..=pair {
                p = s.next_2d();
            }
            p
        })
        .collect()
}

#[test]
fn every_pair_of_dimensions_is_a_0_2_net() {
    // 16 points: exactly one in every elementary interval of area 1/16 (16x1, 8x2, 4x4,
    // 2x8, 1x16 cells), in every dimension pair, for several pixels.
    for pixel in [(0, 0), (5, 9), (1000, 3)] {
        for pair in 0..4 {
            let pts = points(pixel, pair, 16);
            for k in 0..=4 {
                let (nx, ny) = (1usize << k, 1usize << (4 - k));
                let mut cells = vec![0; 16];
                for p in &pts {
                    assert!((0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y));
                    let cx = (p.x * nx as f32) as usize;
                    let cy = (p.y * ny as f32) as usize;
                    cells[cy * nx + cx] += 1;
                }
                assert!(
                    cells.iter().all(|&c| c == 1),
                    "pixel {pixel:?} pair {pair} {nx}x{ny}: {cells:?}"
                );
            }
        }
    }
}

#[test]
fn pixels_and_pairs_are_decorrelated() {
    let a = points((0, 0), 0, 16);
    let b = points((1, 0), 0, 16);
    let c = points((0, 0), 1, 16);
    assert_ne!(a, b);
    assert_ne!(a, c);
    // Same key, same values.
    assert_eq!(a, points((0, 0), 0, 16));
}

#[test]
fn concentric_disk_stays_in_the_disk_and_preserves_area() {
    let n = 64;
    let mut inner = 0;
    for i in 0..n {
        for j in 0..n {
            let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            let d = concentric_disk(u);
            assert!(d.length() <= 1.0 + 1e-6);
            if d.length() < 0.5 {
                inner += 1;
            }
        }
    }
    // The inner disk of radius 1/2 has a quarter of the area.
    let frac = inner as f32 / (n * n) as f32;
    assert!((frac - 0.25).abs() < 0.01, "{frac}");
}
