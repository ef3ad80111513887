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

/// The renderer makes camera rays four at a time in SIMD lanes; they must be the rays one
/// at a time, bit for bit (pinhole and thin lens, any film, lens and time sample).
#[test]
fn four_lane_camera_rays_equal_single_rays() {
    use glam::Vec4;
    use kinescope::camera::Camera;
    use kinescope::math::Vec3A;
    use kinescope::sampling::lanes::Points4;
    use kinescope::sampling::sampler::hash;
    use kinescope::sampling::warp::concentric_disk_lanes;

    let mut seed = 7u32;
    let mut unit = || {
        seed = hash(seed);
        (seed >> 8) as f32 / (1u32 << 24) as f32
    };
    let mut pinhole = Camera::look_at(
        Vec3A::new(0.3, 2.2, 7.5),
        Vec3A::new(-0.1, 0.8, 0.0),
        Vec3A::Y,
        55.0,
        4.0 / 3.0,
    );
    let mut lens = pinhole;
    lens.aperture = 0.15;
    lens.focus_distance = 6.74;
    pinhole.aperture = 0.0;
    for cam in [pinhole, lens] {
        for i in 0..5000 {
            let mut four = || Vec4::new(unit(), unit(), unit(), unit());
            let (mut fx, mut fy, t) = (four(), four(), four());
            if i % 4 == 0 {
                // The film's corners, edges and centre.
                let edges = Vec4::new(0.0, 0.5, 1.0 - f32::EPSILON / 2.0, 0.25);
                (fx, fy) = (edges, Vec4::new(edges.w, edges.z, edges.y, edges.x));
            }
            // Corners of the lens square and its centre (the disk's r = 0 case) as well.
            let lens_u = Points4 {
                x: Vec4::new(0.5, 0.0, unit(), unit()),
                y: Vec4::new(0.5, 0.0, unit(), 1.0 - f32::EPSILON / 2.0),
            };
            let disk = concentric_disk_lanes(lens_u.x, lens_u.y);
            let (rays, packet) = cam.generate_rays4(fx, fy, lens_u, t);
            // The packet is the rays' own packet.
            let own = kinescope::math::Ray4::new(rays.map(|r| (r.origin, r.dir, r.t_max)));
            for axis in 0..3 {
                assert_eq!(packet.o[axis].to_array(), own.o[axis].to_array());
                assert_eq!(packet.d[axis].to_array(), own.d[axis].to_array());
            }
            assert_eq!(packet.t.to_array(), own.t.to_array());
            for k in 0..4 {
                assert_eq!(
                    [disk.0[k].to_bits(), disk.1[k].to_bits()],
                    concentric_disk(lens_u.get(k)).to_array().map(f32::to_bits)
                );
                let one = cam.generate_ray(Vec2::new(fx[k], fy[k]), lens_u.get(k), t[k]);
                let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
                assert_eq!(bits(rays[k].origin), bits(one.origin));
                assert_eq!(bits(rays[k].dir), bits(one.dir));
                assert_eq!(rays[k].time.to_bits(), one.time.to_bits());
            }
        }
    }
}
