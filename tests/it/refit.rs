//! The kept top-level BVH: frames refit the last frame's tree, and images do not depend on
//! which tree a frame was traced through (exact ties of nearest hits go to the earlier
//! object, filtered shadows multiply in object order), so a sequence rendered in one
//! process matches its frames rendered one by one.

use std::sync::atomic::AtomicBool;

use kinescope::accel::{Geometry, Instance, ShadowFilter, TopLevel, TreeUpdate};
use kinescope::bvh::Bvh4;
use kinescope::geometry::Shape;
use kinescope::math::{Aabb, Ray, Vec3A};
use kinescope::motion::Placement;
use kinescope::transform::Transform;

use crate::accel::brute_force;
use crate::util::{Range, scene};

/// A sphere of `radius` at `at` with `material`, numbered `object`.
fn ball(at: Vec3A, radius: f32, material: u32, object: u32) -> (Instance, Aabb) {
    let t = Transform {
        translation: at.into(),
        ..Transform::IDENTITY
    };
    let r = Vec3A::splat(radius);
    (
        Instance {
            shape: Shape::Sphere { radius },
            placement: Placement::fixed(&t),
            material,
            object,
        },
        Aabb::new(at - r, at + r),
    )
}

/// The geometry of `balls` given to the build in the order `order`.
fn build(balls: &[(Instance, Aabb)], order: &[usize]) -> Geometry {
    let (inst, bounds): (Vec<Instance>, Vec<Aabb>) =
        order.iter().map(|&i| balls[i].clone()).unzip();
    Geometry::build(inst, &bounds, Vec::new())
}

/// Entry orders of `n` balls: as listed, reversed, and shuffled.
fn orders(n: usize) -> Vec<Vec<usize>> {
    let mut shuffled: Vec<usize> = (0..n).collect();
    let mut r = fastrand::Rng::with_seed(5);
    for i in (1..n).rev() {
        shuffled.swap(i, (r.f32() * (i + 1) as f32) as usize % (i + 1));
    }
    vec![(0..n).collect(), (0..n).rev().collect(), shuffled]
}

#[test]
fn exact_ties_go_to_the_earlier_object_whatever_the_tree() {
    // Pairs of coincident spheres (as a z-fighting scene has): every ray that hits a pair
    // meets both at exactly the same distance.
    let mut balls = Vec::new();
    for k in 0..12u32 {
        let at = Vec3A::new(3.0 * (k % 4) as f32, 3.0 * (k / 4) as f32, 0.0);
        balls.push(ball(at, 1.0, 1, 2 * k + 1));
        balls.push(ball(at, 1.0, 2, 2 * k + 2));
    }
    let mut r = fastrand::Rng::with_seed(3);
    let rays: Vec<Ray> = (0..400)
        .map(|_| {
            let target = Vec3A::new(r.range(-1.0, 10.0), r.range(-1.0, 7.0), r.range(-1.0, 1.0));
            let origin = Vec3A::new(r.range(-20.0, 30.0), r.range(-20.0, 30.0), 25.0);
            Ray::new(origin, (target - origin).normalize(), 0.0)
        })
        .collect();
    let mut hits = 0;
    let mut answers: Vec<Vec<Option<(u32, u32)>>> = Vec::new();
    for order in orders(balls.len()) {
        let g = build(&balls, &order);
        assert!(g.top.is_some(), "enough balls for a top-level BVH");
        let mut mine = Vec::new();
        for (i, ray) in rays.iter().enumerate() {
            let one = g.intersect(ray);
            let four = g.intersect4(&[rays[i], rays[(i + 1) % rays.len()], *ray, *ray])[0];
            let reference = brute_force(&g, ray);
            let key = |h: Option<kinescope::accel::SceneHit>| {
                h.map(|h| (h.local.t.to_bits(), g.object(h.prim)))
            };
            assert_eq!(key(one), key(four), "ray {i}: packet and single ray");
            assert_eq!(key(one), key(reference), "ray {i}: BVH and brute force");
            if let Some((_, object)) = key(one) {
                assert_eq!(object % 2, 1, "ray {i}: the earlier of the pair");
                hits += 1;
            }
            mine.push(key(one));
        }
        answers.push(mine);
    }
    assert!(hits > 300, "{hits} hits");
    assert_eq!(answers[0], answers[1], "reversed entries");
    assert_eq!(answers[0], answers[2], "shuffled entries");
}

/// A column of 90 glass balls in pairs that swap heights between `swap` false and true,
/// of three materials.
fn column(swap: bool) -> Vec<(Instance, Aabb)> {
    (0..90u32)
        .map(|k| {
            let side = if (k % 2 == 1) == swap { 0.3 } else { -0.3 };
            let at = Vec3A::new(
                0.01 * (k % 7) as f32,
                2.5 * (k / 2) as f32 + side,
                0.02 * (k % 5) as f32,
            );
            ball(at, 1.0, 1 + k % 3, k + 1)
        })
        .collect()
}

/// [`Geometry::build_with`] of `balls` with the tree `top` keeps.
fn build_kept(balls: &[(Instance, Aabb)], top: &mut TopLevel) -> Geometry {
    let (inst, bounds): (Vec<_>, Vec<_>) = balls.iter().cloned().unzip();
    Geometry::build_with(bounds, Vec::new(), top, &inst[..])
}

/// Tints that round differently when multiplied in different orders.
fn uneven_filters() -> Vec<Option<ShadowFilter>> {
    vec![
        None,
        Some(ShadowFilter {
            tint: Vec3A::new(0.997, 0.993, 0.991),
            eta: 1.05,
        }),
        Some(ShadowFilter {
            tint: Vec3A::new(0.9913, 0.9987, 0.9951),
            eta: 1.1,
        }),
        Some(ShadowFilter {
            tint: Vec3A::new(0.999, 0.9971, 0.9937),
            eta: 1.07,
        }),
    ]
}

/// What `g` lets through along `rays`, bit for bit.
fn kept_bits(mut g: Geometry, rays: &[Ray]) -> Vec<[u32; 3]> {
    g.set_shadow_filters(uneven_filters());
    rays.iter()
        .map(|ray| g.filtered(ray).to_array().map(f32::to_bits))
        .collect()
}

/// Shadow rays up the column of [`column`].
fn up_the_column() -> Vec<Ray> {
    let mut r = fastrand::Rng::with_seed(9);
    (0..60)
        .map(|_| {
            let origin = Vec3A::new(r.range(-0.3, 0.3), -5.0, r.range(-0.3, 0.3));
            let dir = Vec3A::new(r.range(-0.002, 0.002), 1.0, r.range(-0.002, 0.002));
            Ray {
                t_max: 400.0,
                ..Ray::new(origin, dir.normalize(), 0.0)
            }
        })
        .collect()
}

#[test]
fn filtered_shadows_multiply_the_same_whatever_the_tree() {
    // More glass than one traversal's batch takes and than are tested one by one.
    let rays = up_the_column();
    let kept = |g: Geometry| kept_bits(g, &rays);
    // The pairs' order in the tree built before they swap is the reverse of a new one's.
    let mut top = TopLevel::default();
    build_kept(&column(false), &mut top);
    let refitted = build_kept(&column(true), &mut top);
    assert!(
        matches!(top.last, TreeUpdate::Refit { .. }),
        "{:?}",
        top.last
    );
    let fresh = build_kept(&column(true), &mut TopLevel::default());
    assert_ne!(
        refitted.top.as_ref().unwrap().prims,
        fresh.top.as_ref().unwrap().prims
    );
    let swapped = column(true);
    let answers = [
        kept(refitted),
        kept(fresh),
        kept(build(&swapped, &orders(90)[1])),
        kept(build(&swapped, &orders(90)[2])),
    ];
    // Each ray crosses most of the column: two interfaces a ball.
    let first = f32::from_bits(answers[0][0][0]);
    assert!(first > 0.05 && first < 0.9, "{first}");
    assert_eq!(answers[0], answers[1], "refitted and new trees");
    assert_eq!(answers[1], answers[2], "reversed entries");
    assert_eq!(answers[1], answers[3], "shuffled entries");
}

#[test]
fn few_filtered_shadows_multiply_the_same_in_any_entry_order() {
    // Few enough glass balls for one batch (multiplied in an order fixed once per
    // frame), and the same with more balls out of the rays' way (batch after batch per
    // ray): the rays cross the same balls, so all must keep the same bits.
    let rays = up_the_column();
    let few: Vec<_> = column(true).into_iter().take(12).collect();
    let mut more = few.clone();
    more.extend((0..8).map(|k| {
        ball(
            Vec3A::new(40.0 + 3.0 * k as f32, 0.0, 0.0),
            1.0,
            1 + k % 3,
            200 - k,
        )
    }));
    let mut answers = Vec::new();
    for balls in [&few, &more] {
        for order in orders(balls.len()) {
            answers.push(kept_bits(build(balls, &order), &rays));
        }
    }
    let first = f32::from_bits(answers[0][0][0]);
    assert!(first > 0.05 && first < 0.99, "{first}");
    for (k, a) in answers.iter().enumerate() {
        assert_eq!(*a, answers[0], "answer {k}");
    }
}

/// Moving balls: at time `t`, ball `k` has moved along its own direction.
fn drifting(n: u32, t: f32, spread: f32) -> Vec<(Instance, Aabb)> {
    let mut r = fastrand::Rng::with_seed(17);
    (0..n)
        .map(|k| {
            let home = Vec3A::new(r.range(-10., 10.), r.range(-10., 10.), r.range(-10., 10.));
            let v = Vec3A::new(r.range(-1., 1.), r.range(-1., 1.), r.range(-1., 1.));
            ball(home + v * t * spread, r.range(0.2, 0.6), 1, k + 1)
        })
        .collect()
}

#[test]
fn a_refitted_tree_finds_what_a_new_tree_finds() {
    let n = 3000;
    let mut top = TopLevel::default();
    let first = drifting(n, 0.0, 1.0);
    let (inst, bounds): (Vec<_>, Vec<_>) = first.into_iter().unzip();
    Geometry::build_with(bounds, Vec::new(), &mut top, &inst[..]);
    assert_eq!(top.last, TreeUpdate::Built);
    let moved = drifting(n, 0.25, 1.0);
    let (inst, bounds): (Vec<_>, Vec<_>) = moved.iter().cloned().unzip();
    let refitted = Geometry::build_with(bounds, Vec::new(), &mut top, &inst[..]);
    let TreeUpdate::Refit { growth } = top.last else {
        panic!("expected a refit, got {:?}", top.last);
    };
    assert!(growth > 1.0 && growth < 1.15, "{growth}");
    let fresh = build(&moved, &(0..n as usize).collect::<Vec<_>>());
    assert_ne!(
        refitted.top.as_ref().unwrap().prims,
        fresh.top.as_ref().unwrap().prims,
        "the kept tree is not the one a new build makes"
    );
    // Every ball's bounds (as the moved instances give them) lie inside the refitted
    // leaf boxes, and rays find the same.
    let bvh = refitted.top.as_ref().unwrap();
    let mut covered = 0;
    for node in &bvh.nodes {
        for c in 0..4 {
            let code = node.child[c];
            if node.mask & (1 << c) == 0 || !Bvh4::is_leaf(code) {
                continue;
            }
            let (first, count) = Bvh4::leaf_range(code);
            let leaf = node.child_aabb(c);
            for p in first..first + count {
                let b = moved[bvh.prims[p as usize] as usize].1;
                assert!(
                    leaf.min.cmple(b.min).all() && leaf.max.cmpge(b.max).all(),
                    "{b:?} outside {leaf:?}"
                );
                covered += 1;
            }
        }
    }
    assert_eq!(covered, n);
    let mut r = fastrand::Rng::with_seed(4);
    let mut hits = 0;
    for i in 0..2000 {
        let origin = Vec3A::new(r.range(-30., 30.), r.range(-30., 30.), r.range(-30., 30.));
        let target = Vec3A::new(r.range(-9., 9.), r.range(-9., 9.), r.range(-9., 9.));
        let ray = Ray::new(origin, (target - origin).normalize(), 0.0);
        let key = |g: &Geometry| {
            g.intersect(&ray)
                .map(|h| (h.local.t.to_bits(), g.object(h.prim)))
        };
        assert_eq!(key(&refitted), key(&fresh), "ray {i}");
        hits += usize::from(key(&fresh).is_some());
    }
    assert!(hits > 500, "{hits}");
}

#[test]
fn a_tree_that_drifts_too_far_is_rebuilt() {
    let n = 2000;
    let mut top = TopLevel::default();
    let mut updates = Vec::new();
    for step in 0..6 {
        // Balls flying apart fast: the kept tree's boxes soon overlap.
        let balls = drifting(n, step as f32, 3.0);
        let (inst, bounds): (Vec<_>, Vec<_>) = balls.into_iter().unzip();
        Geometry::build_with(bounds, Vec::new(), &mut top, &inst[..]);
        updates.push(top.last);
    }
    assert_eq!(updates[0], TreeUpdate::Built);
    assert!(
        updates[1..].contains(&TreeUpdate::Built),
        "never rebuilt: {updates:?}"
    );
    for u in &updates {
        if let TreeUpdate::Refit { growth } = u {
            assert!(
                *growth <= 1.0 + kinescope::accel::REBUILD_GROWTH,
                "{updates:?}"
            );
        }
    }
    // A different number of primitives is always a new tree.
    let balls = drifting(n + 1, 5.0, 3.0);
    let (inst, bounds): (Vec<_>, Vec<_>) = balls.into_iter().unzip();
    Geometry::build_with(bounds, Vec::new(), &mut top, &inst[..]);
    assert_eq!(top.last, TreeUpdate::Built);
}

/// A moving field with coincident pairs (ties), a glass column (filtered shadows) and a
/// mirror floor.
fn field() -> String {
    let mut e = String::new();
    let mut r = fastrand::Rng::with_seed(23);
    for k in 0..40 {
        let (x, y, z) = (r.range(-6., 6.), r.range(0.5, 5.), r.range(-6., 2.));
        let v = (r.range(-2., 2.), r.range(-1., 1.), r.range(-2., 2.));
        for (m, tag) in [("red", "a"), ("blue", "b")] {
            e += &format!(
                "(name: \"{tag}{k}\", shape: Sphere(radius: 0.5), material: \"{m}\", transform: (translate: ({x}, {y}, {z})), motion: (velocity: ({}, {}, {}))),\n",
                v.0, v.1, v.2
            );
        }
    }
    for k in 0..70 {
        e += &format!(
            "(name: \"glass{k}\", shape: Sphere(radius: 0.3), material: \"glass\", transform: (translate: ({}, {}, -1)), motion: (velocity: (0.5, 0, 0))),\n",
            0.02 * (k % 3) as f32,
            0.5 + 0.65 * k as f32
        );
    }
    e += "(name: \"floor\", shape: Plane(normal: (0, 1, 0)), material: \"floor\"),\n";
    format!(
        r#"Scene(version: 1,
  render: (width: 40, height: 30, samples: 2, fps: 4, frames: (start: 0, end: 4)),
  camera: (position: (0, 4, 14), look_at: (0, 2, 0), fov: 60, shutter: (open: 0, close: 0.5)),
  materials: [
    (name: "red", diffuse: Rgb(0.8, 0.1, 0.1)),
    (name: "blue", diffuse: Rgb(0.1, 0.1, 0.8)),
    (name: "glass", diffuse: Rgb(0, 0, 0), transparency: 0.9, ior: 1.5, tint: (0.9, 0.95, 0.97)),
    (name: "floor", diffuse: Rgb(0.7, 0.7, 0.7), mirror: (0.3, 0.3, 0.3)),
  ],
  lights: [Point(position: (0.3, 60, -1), intensity: 4000), Point(position: (6, 9, 8), intensity: 80)],
  entities: [{e}])"#
    )
}

fn render(snap: &kinescope::FrameSnapshot) -> Vec<u32> {
    let cancel = AtomicBool::new(false);
    let done = kinescope::render::render_frame(snap, &cancel, &|| {}).expect("render");
    done.film
        .pixels
        .iter()
        .flat_map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

#[test]
fn a_sequence_that_refits_matches_its_frames_rendered_alone() {
    let text = field();
    let mut sequence = scene(&text);
    let settings = sequence.settings().clone();
    for frame in 0..4 {
        let (kept, timings) = sequence.run_frame(frame, &settings).unwrap();
        if frame == 0 {
            assert_eq!(timings.tree, TreeUpdate::Built);
        } else {
            assert!(
                matches!(timings.tree, TreeUpdate::Refit { .. }),
                "frame {frame}: {:?}",
                timings.tree
            );
        }
        let alone = scene(&text).snapshot(frame).unwrap();
        if frame == 3 {
            assert_ne!(
                kept.geometry.top.as_ref().unwrap().prims,
                alone.geometry.top.as_ref().unwrap().prims,
                "frame 3 traced through a different tree"
            );
        }
        assert!(
            render(&kept) == render(&alone),
            "frame {frame}: the kept tree's image differs"
        );
    }
}

#[test]
fn a_refitting_frame_fills_the_arrays_the_last_frame_let_go_of() {
    let n = 5000;
    let mut top = TopLevel::default();
    let (inst, bounds): (Vec<_>, Vec<_>) = drifting(n, 0.0, 1.0).into_iter().unzip();
    let first = Geometry::build_with(bounds, Vec::new(), &mut top, &inst[..]);
    let kept = first.spheres.as_ptr();
    // While the last frame is alive, the next one gets arrays of its own.
    let (inst, bounds): (Vec<_>, Vec<_>) = drifting(n, 0.1, 1.0).into_iter().unzip();
    let second = Geometry::build_with(bounds, Vec::new(), &mut top, &inst[..]);
    assert!(
        matches!(top.last, TreeUpdate::Refit { .. }),
        "{:?}",
        top.last
    );
    assert_ne!(second.spheres.as_ptr(), kept);
    drop(first);
    drop(second);
    let bounds = top.bounds_vec();
    assert!(bounds.is_empty() && bounds.capacity() >= n as usize);
    // Once dropped, its arrays are filled again, with this frame's instances.
    let (inst, bounds): (Vec<_>, Vec<_>) = drifting(n, 0.2, 1.0).into_iter().unzip();
    let fresh = Geometry::build(inst.clone(), &bounds, Vec::new());
    let third = Geometry::build_with(bounds, Vec::new(), &mut top, &inst[..]);
    assert!(
        matches!(top.last, TreeUpdate::Refit { .. }),
        "{:?}",
        top.last
    );
    let reused = third.spheres.as_ptr();
    drop(third);
    let (inst, bounds): (Vec<_>, Vec<_>) = drifting(n, 0.2, 1.0).into_iter().unzip();
    let fourth = Geometry::build_with(bounds, Vec::new(), &mut top, &inst[..]);
    assert_eq!(fourth.spheres.as_ptr(), reused);
    let objects = |g: &Geometry| -> Vec<u32> {
        let mut o: Vec<u32> = g.spheres.iter().map(|s| s.object).collect();
        o.sort_unstable();
        o
    };
    assert_eq!(objects(&fourth), objects(&fresh));
    for s in &fourth.spheres {
        let want = &inst[s.object as usize - 1];
        assert_eq!(
            s.placement.object_from_world(0.0),
            want.placement.object_from_world(0.0)
        );
        assert!(matches!(want.shape, Shape::Sphere { radius } if radius == s.shape));
    }
}

#[test]
fn a_small_frames_shadow_rays_keep_what_occlusion_and_filtering_say() {
    // In a frame of at most `FLAT` primitives a shadow ray's one box test serves both
    // questions (is it blocked, what does glass on the way let through): the answer is
    // that of asking them apart, bit for bit, with and without a filtering plane, and in a
    // larger frame too. The last ball, glass, moves over the shutter.
    use kinescope::accel::{FLAT, Occluder};
    use kinescope::motion::Motion;
    let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
    for (n, plane) in [(6u32, false), (FLAT as u32, false), (5, true), (12, false)] {
        let mut r = fastrand::Rng::with_seed(21 + n as u64);
        let mut balls: Vec<(Instance, Aabb)> = (0..n - 1)
            .map(|k| {
                let at = Vec3A::new(r.range(-3.0, 3.0), r.range(-3.0, 3.0), r.range(-3.0, 3.0));
                ball(at, r.range(0.8, 1.8), k % 4, k + 1)
            })
            .collect();
        let (mut moving, _) = ball(Vec3A::ZERO, 1.0, 1, n);
        let velocity = kinescope::math::Vec3::new(2.0, 0.5, 0.0);
        moving.placement = Placement::moving(&Transform::IDENTITY, &Motion::linear(velocity));
        let swept = Aabb::new(Vec3A::splat(-1.0), Vec3A::new(3.0, 1.5, 1.0));
        balls.push((moving, swept));
        let planes = if plane {
            let t = Transform {
                translation: kinescope::math::Vec3::new(0.0, -2.5, 0.0),
                ..Transform::IDENTITY
            };
            vec![Instance {
                shape: Shape::Plane {
                    normal: kinescope::math::Vec3::Y,
                },
                placement: Placement::fixed(&t),
                material: 2,
                object: n + 1,
            }]
        } else {
            Vec::new()
        };
        let (inst, bounds): (Vec<Instance>, Vec<Aabb>) = balls.into_iter().unzip();
        let mut g = Geometry::build(inst, &bounds, planes);
        g.set_shadow_filters(uneven_filters());
        let (mut a, mut b) = (Occluder::NONE, Occluder::NONE);
        let (mut blocked, mut filtered, mut clear) = (0, 0, 0);
        for _ in 0..20_000 {
            let origin = Vec3A::new(r.range(-5.0, 5.0), r.range(-5.0, 5.0), r.range(-5.0, 5.0));
            let dir = Vec3A::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), r.range(-1.0, 1.0));
            let ray = Ray {
                t_max: r.range(0.0, 12.0),
                ..Ray::new(origin, dir.normalize_or(Vec3A::X), r.range(0.0, 1.0))
            };
            let apart = if g.occluded(&ray, &mut b) {
                Vec3A::ZERO
            } else {
                g.filtered(&ray)
            };
            assert_eq!(
                bits(g.transmittance(&ray, &mut a)),
                bits(apart),
                "{n} {plane} {ray:?}"
            );
            match apart {
                v if v == Vec3A::ZERO => blocked += 1,
                v if v == Vec3A::ONE => clear += 1,
                _ => filtered += 1,
            }
        }
        assert!(
            blocked > 500 && filtered > 500 && clear > 500,
            "{n} {plane}: {blocked} {filtered} {clear}"
        );
    }
}
