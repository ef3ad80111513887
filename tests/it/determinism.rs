//! Same scene and seed, same bits: whatever the thread count or process split.

use kinescope::Job;
use kinescope::pipeline::{Films, Hooks, render_sequence};

use crate::util::{render_job, scene};

fn small_showcase() -> kinescope::Stage {
    scene(kinescope::scene::SHOWCASE)
}

fn small() -> Job {
    Job::new().size(64, 36).spp(4)
}

#[test]
fn one_and_two_threads_give_bit_identical_frames() {
    let threads = |n| {
        small()
            .threads(std::num::NonZeroUsize::new(n).unwrap())
            .unwrap()
    };
    let (a, sa) = render_job(&mut small_showcase(), &threads(1), 1);
    let (b, sb) = render_job(&mut small_showcase(), &threads(2), 1);
    let (c, _) = render_job(&mut small_showcase(), &threads(3), 1);
    assert_eq!(a.to_srgb8(), b.to_srgb8());
    assert!(a == b && b == c, "linear films differ");
    assert_eq!(sa, sb, "ray counts differ");
}

#[test]
fn a_frame_alone_equals_the_same_frame_in_a_sequence() {
    let mut films = Films::default();
    let job = Job {
        frames: Some(kinescope::frames::FrameList::range(0..3)),
        ..small()
    };
    render_sequence(&mut small_showcase(), &job, &mut films, Hooks::default()).unwrap();
    let frames: Vec<u32> = films.0.iter().map(|(f, _)| *f).collect();
    assert_eq!(frames, [0, 1, 2]);
    let (alone, _) = render_job(&mut small_showcase(), &small(), 2);
    assert!(films.0[2].1 == alone);
    assert!(films.0[1].1 != alone, "frames of a moving scene differ");
}

#[test]
fn the_seed_changes_the_noise_but_not_the_picture() {
    let mut a = small_showcase();
    let seed = a.settings().seed;
    let (fa, _) = render_job(&mut a, &small(), 0);
    let reseeded = Job {
        seed: Some(seed + 1),
        ..small()
    };
    let (fb, _) = render_job(&mut small_showcase(), &reseeded, 0);
    assert!(fa != fb, "a different seed must give different samples");
    let mean = |f: &kinescope::film::Film| {
        f.pixels.iter().map(|p| p.x + p.y + p.z).sum::<f32>() / f.pixels.len() as f32
    };
    assert!((mean(&fa) - mean(&fb)).abs() < 0.01 * mean(&fa));
}

#[test]
fn a_cancelled_render_stops_and_says_so() {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let mut s = small_showcase();
    let cancel = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let tile_done = || {
        if done.fetch_add(1, Ordering::Relaxed) == 1 {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let hooks = Hooks {
        tile_done: &tile_done,
        ..Hooks::cancel_on(&cancel)
    };
    let r = render_sequence(
        &mut s,
        &small().frame(0).unwrap(),
        &mut Films::default(),
        hooks,
    );
    assert!(matches!(r, Err(kinescope::Error::Cancelled)), "{r:?}");
    assert!(done.load(Ordering::Relaxed) < kinescope::render::tile_count(64, 36) as usize);
}

/// Tiles add to their pixels of the film in place: two passes (0..2, then 2..4) give the
/// bits of one (0..4) on two threads, and a pass cancelled part way empties the film (no samples, every
/// pixel zero) rather than leaving its tiles at different sample counts; rendered again,
/// the emptied film gives the same bits as a new one.
#[test]
fn passes_add_in_place_and_a_cancelled_pass_empties_the_film() {
    use kinescope::render::{Accum, render_samples};
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let mut stage = small_showcase();
    let mut settings = stage.settings().clone();
    // Tiles cut short on both edges (16-pixel tiles).
    (settings.width, settings.height) = (37, 20);
    let (snap, _) = stage.run_frame(0, &settings).unwrap();
    let (w, h) = (settings.width, settings.height);
    let go = AtomicBool::new(false);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let render = |accum: &mut Accum, spp, cancel: &AtomicBool, tile_done: &(dyn Fn() + Sync)| {
        pool.install(|| render_samples(&snap, accum, spp, cancel, tile_done))
    };
    let mut whole = Accum::new(w, h);
    render(&mut whole, 4, &go, &|| {}).unwrap();
    let whole = whole.resolve().pixels;
    let mut passes = Accum::new(w, h);
    render(&mut passes, 2, &go, &|| {}).unwrap();
    render(&mut passes, 4, &go, &|| {}).unwrap();
    assert_eq!(passes.spp(), 4);
    assert!(
        passes.resolve().pixels == whole,
        "two passes differ from one"
    );

    let mut accum = Accum::new(w, h);
    render(&mut accum, 2, &go, &|| {}).unwrap();
    let (cancel, done) = (AtomicBool::new(false), AtomicUsize::new(0));
    let tile_done = || {
        if done.fetch_add(1, Ordering::Relaxed) == 2 {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let r = render(&mut accum, 4, &cancel, &tile_done);
    assert!(matches!(r, Err(kinescope::Error::Cancelled)), "{r:?}");
    assert_eq!(accum.spp(), 0);
    assert!(
        accum
            .resolve()
            .pixels
            .iter()
            .all(|p| *p == glam::Vec3A::ZERO)
    );
    render(&mut accum, 4, &go, &|| {}).unwrap();
    assert!(
        accum.resolve().pixels == whole,
        "the emptied film renders differently"
    );
}

/// The real binary renders the same bytes with its AVX2 paths (where the CPU has them:
/// eight-wide walks, the sampler's SSE4.1 and SSSE3 lanes for camera rays and area
/// lights) as with `KINESCOPE_SIMD=portable`, on scenes with a lens, area lights, motion
/// blur, meshes and glass: their float films and layers, bit for bit.
#[test]
fn avx2_and_portable_paths_render_the_same_bytes() {
    let scenes = env!("CARGO_MANIFEST_DIR").to_string() + "/scenes/";
    let tmp = tempfile::tempdir().unwrap();
    for name in [
        "depth_of_field",
        "soft_shadows",
        "motion_blur",
        "showcase",
        "focal_balls",
    ] {
        let scene = format!("{scenes}{name}.ron");
        let render = |simd: Option<&str>| {
            let out = tmp
                .path()
                .join(format!("{name}-{}", simd.unwrap_or("best")));
            let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_kinescope"));
            c.args([
                "render", &scene, "--width", "48", "--height", "32", "--spp", "4",
            ])
            // Linear 32-bit float EXR: every bit of the film, not 8-bit sRGB.
            .args(["--frame", "0", "--format", "exr", "--exr-float"])
            .args(["--quiet", "--out"])
            .arg(&out)
            .env_remove("KINESCOPE_SIMD");
            if let Some(v) = simd {
                c.env("KINESCOPE_SIMD", v);
            }
            let o = c.output().expect("run kinescope");
            assert!(
                o.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            std::fs::read(out.join("frame_0000.exr")).expect("the frame")
        };
        let best = render(None);
        let portable = render(Some("portable"));
        assert!(best.len() > 100, "{name}: an EXR");
        assert!(best == portable, "{name}: AVX2 and portable frames differ");
    }
}

/// A quad of camera rays on one still plane is shaded with its four shading points made
/// together in lanes (`shade_camera_quad`): the bits and ray counts of shading each ray
/// alone, for planes that are turned, unevenly scaled and moved, seen from both sides,
/// with and without differentials, under a checker (filtered), a mirror (rays spawned
/// with differentials, seeing a filtered ball), a rough mirror (random numbers drawn) and
/// a checkered mirror, each ray at its own time (the ball moves). A quad with a miss, a
/// bump-mapped plane and hits on two primitives are left to the one-by-one path.
#[test]
fn quads_on_a_still_plane_shade_as_their_rays_one_by_one() {
    use kinescope::accel::SceneHit;
    use kinescope::math::{Ray, RayDiff, RayDiff4, Vec2, Vec3A, Vec4};
    use kinescope::render::integrator::{Scratch, shade_camera_quad, shade_camera_ray};
    use kinescope::sampling::Sampler;
    /// No differentials.
    type NoDiffs = Option<fn(&[Vec4; 3], &[Vec4; 3]) -> RayDiff4>;

    let materials = [
        r#"diffuse: Checker(even: (0.9, 0.8, 0.7), odd: (0.1, 0.2, 0.3), size: 0.7), specular: 0.4, shininess: 40.0"#,
        r#"diffuse: Rgb(0.1, 0.1, 0.1), mirror: (0.8, 0.8, 0.8)"#,
        r#"diffuse: Rgb(0.0, 0.0, 0.0), mirror: (0.9, 0.9, 0.9), roughness: 0.3"#,
        r#"diffuse: Checker(even: (0.5, 0.5, 0.4), odd: (0.1, 0.1, 0.2), size: 0.3), mirror: (0.6, 0.6, 0.6)"#,
    ];
    let mut rng = fastrand::Rng::with_seed(0x9e37_79b9);
    let mut next = move || rng.f32();
    let (mut quads, mut misses) = (0, 0);
    for (mi, material) in materials.iter().enumerate() {
        let text = crate::util::make(
            "width: 32, height: 24, samples: 1, max_depth: 3",
            "position: (0.0, 3.0, 6.0), look_at: (0.0, 0.0, 0.0)",
            // (A filtered ball, seen in the mirrors: reflected rays' differentials count.)
            &format!(
                r#"(name: "floor", {material}), (name: "ball", diffuse: Checker(even: (0.8, 0.3, 0.2), odd: (0.2, 0.3, 0.8), size: 0.15))"#
            ),
            "Point(position: (-2.0, 4.0, 2.0), intensity: 60.0), Point(position: (3.0, -2.0, 1.0), intensity: 20.0)",
            r#"(name: "floor", shape: Plane(), material: "floor", transform: (translate: (0.2, -0.3, 0.1), rotate: (20.0, 30.0, -10.0), scale: (1.5, 1.0, 0.6))),
               (name: "ball", shape: Sphere(radius: 0.6), material: "ball", transform: (translate: (0.3, 0.9, 0.2)), motion: (velocity: (2.0, 0.0, 1.0)))"#,
        );
        let snap = crate::util::scene(&text).snapshot(0).unwrap();
        let lights = snap.lights.len();
        let (open, shutter) = (snap.time_open, snap.time_close - snap.time_open);
        assert!(shutter > 0.0);
        for _ in 0..300 {
            // Four neighbouring rays from above or below the plane.
            let (below, away) = (next() < 0.3, next() < 0.1);
            let origin = Vec3A::new(
                next() * 4.0 - 2.0,
                if below { -4.0 } else { 4.0 },
                next() * 4.0 - 2.0,
            );
            let aim = Vec3A::new(next() * 4.0 - 2.0, 0.0, next() * 4.0 - 2.0);
            let rays: [Ray; 4] = std::array::from_fn(|k| {
                let d = aim + Vec3A::new(k as f32 * 0.01, 0.0, next() * 0.01) - origin;
                // Sometimes one ray looks away (and misses).
                let d = if away && k == 3 { -d } else { d };
                // (Each its own time: the ball moves, and so do its shadows.)
                Ray::new(origin, d, open + next() * shutter)
            });
            let diffs: [RayDiff; 4] = std::array::from_fn(|k| RayDiff {
                rx_origin: rays[k].origin + Vec3A::new(next() * 0.01, 0.0, 0.0),
                rx_dir: rays[k].dir + Vec3A::new(0.004, next() * 0.001, 0.0),
                ry_origin: rays[k].origin,
                ry_dir: rays[k].dir + Vec3A::new(0.0, -0.003, 0.004 * next()),
                offset: Vec2::new(next() - 0.5, next() - 0.5),
            });
            let found = rays.map(|r| snap.geometry.intersect(&r));
            let Some(hits) = found.iter().copied().collect::<Option<Vec<SceneHit>>>() else {
                // A lane that misses: one by one.
                let none: NoDiffs = None;
                let sampler = |_| Sampler::for_pixel(0, 0);
                let quad = shade_camera_quad(
                    &snap,
                    &rays,
                    &found,
                    none,
                    sampler,
                    &mut Scratch::new(lights),
                );
                assert!(quad.is_none());
                misses += 1;
                continue;
            };
            // (The floor is the first entity, object 1.)
            let on_floor = hits.iter().all(|h| h.prim == hits[0].prim)
                && snap.geometry.object(hits[0].prim) == 1;
            for with_diffs in [true, false] {
                let sampler =
                    |k: usize| Sampler::for_pixel(k as u32 * 977 + quads, 5).at_dimension(3);
                let mut together = Scratch::new(lights);
                let quad = shade_camera_quad(
                    &snap,
                    &rays,
                    &found,
                    with_diffs.then_some(|_: &[Vec4; 3], _: &[Vec4; 3]| RayDiff4::of(&diffs)),
                    sampler,
                    &mut together,
                );
                let mut alone = Scratch::new(lights);
                let one_by_one: [Vec3A; 4] = std::array::from_fn(|k| {
                    let d = with_diffs.then_some(&diffs[k]);
                    shade_camera_ray(
                        &snap,
                        &rays[k],
                        d,
                        Some(hits[k]),
                        &mut sampler(k),
                        &mut alone,
                    )
                });
                assert_eq!(quad.is_some(), on_floor, "{hits:?}");
                let Some(quad) = quad else {
                    continue;
                };
                quads += 1;
                for k in 0..4 {
                    let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
                    assert_eq!(
                        bits(quad[k]),
                        bits(one_by_one[k]),
                        "material {mi}, lane {k}: {quad:?} {one_by_one:?}"
                    );
                }
                assert_eq!(together.stats, alone.stats);
            }
        }
    }
    assert!(
        quads > 600 && misses > 10,
        "{quads} quads compared, {misses} with a miss"
    );

    // Whether a quad is left to the one-by-one path.
    let left_one_by_one = |snap: &kinescope::FrameSnapshot, rays: &[Ray; 4], hits: &_| {
        let none: NoDiffs = None;
        let sampler = |_| Sampler::for_pixel(1, 0);
        shade_camera_quad(snap, rays, hits, none, sampler, &mut Scratch::new(1)).is_none()
    };

    // Two lanes on the ball, two on the floor: one by one.
    let text = crate::util::make(
        "width: 8, height: 8, samples: 1",
        "position: (0.0, 3.0, 6.0), look_at: (0.0, 0.0, 0.0)",
        r#"(name: "floor", diffuse: Rgb(0.5, 0.5, 0.5))"#,
        "Point(position: (0.0, 4.0, 0.0), intensity: 10.0)",
        r#"(name: "floor", shape: Plane(), material: "floor"), (name: "ball", shape: Sphere(radius: 0.5), material: "floor", transform: (translate: (0.0, 1.0, 0.0)))"#,
    );
    let snap = crate::util::scene(&text).snapshot(0).unwrap();
    let o = Vec3A::new(0.0, 4.0, 0.0);
    let rays = [0.0, 0.1, 2.0, 2.1].map(|x| Ray::new(o, Vec3A::new(x, -1.0, 0.0), 0.0));
    let hits = rays.map(|r| snap.geometry.intersect(&r));
    let objects = hits.map(|h| snap.geometry.object(h.unwrap().prim));
    assert_eq!(objects, [2, 2, 1, 1]);
    assert!(left_one_by_one(&snap, &rays, &hits));

    // Bump mapping is left to the one-by-one path.
    let text = crate::util::make(
        "width: 8, height: 8, samples: 1",
        "position: (0.0, 3.0, 6.0), look_at: (0.0, 0.0, 0.0)",
        r#"(name: "floor", diffuse: Rgb(0.5, 0.5, 0.5), bump: Noise(scale: 3.0, strength: 0.25))"#,
        "Point(position: (0.0, 4.0, 0.0), intensity: 10.0)",
        r#"(name: "floor", shape: Plane(), material: "floor")"#,
    );
    let snap = crate::util::scene(&text).snapshot(0).unwrap();
    let rays: [Ray; 4] =
        std::array::from_fn(|k| Ray::new(Vec3A::new(k as f32 * 0.1, 2.0, 0.0), -Vec3A::Y, 0.0));
    let hits = rays.map(|r| snap.geometry.intersect(&r));
    assert!(hits.iter().all(Option::is_some));
    assert!(left_one_by_one(&snap, &rays, &hits));
}
