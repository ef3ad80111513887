//! The BVH path agrees with a brute-force loop over all primitives, including moving
//! instances whose bounds are swept over the shutter.

use kinescope::accel::{Geometry, Kind, SceneHit};
use kinescope::geometry::{LocalHit, aabox, plane, sphere, triangle};
use kinescope::math::{Ray, Vec3A};
use kinescope::motion::Placement;

use crate::util::{Range, scene};

/// The nearest hit of `r` found by testing every primitive with its shape's own kernel
/// over the ray's whole range (the reference every accelerated path must match exactly):
/// bounded primitives, then planes, unmoving ones by their world equation as the renderer
/// tests them; of hits at exactly the same distance, the one of least object id.
pub fn brute_force(geom: &Geometry, r: &Ray) -> Option<SceneHit> {
    let to_object = |p: &Placement| {
        let m = p.object_from_world(r.time);
        (m.transform_point3a(r.origin), m.transform_vector3a(r.dir))
    };
    let mut best: Option<(SceneHit, u32)> = None;
    let t_max = r.t_max;
    let mut keep = |prim: usize, hit: Option<LocalHit>, object: u32| {
        if let Some(h) = hit
            && best.is_none_or(|(b, o)| h.t < b.local.t || (h.t == b.local.t && object < o))
        {
            best = Some((
                SceneHit {
                    prim: prim as u32,
                    local: h,
                },
                object,
            ));
        }
    };
    for (slot, leaf) in geom.leaves.iter().enumerate() {
        let k = leaf.index();
        let hit = match leaf.kind() {
            Kind::Sphere => {
                let (o, d) = to_object(&geom.spheres[k].placement);
                sphere::intersect(o, d, geom.spheres[k].shape, t_max)
            }
            Kind::Cuboid => {
                let (o, d) = to_object(&geom.cuboids[k].placement);
                let [lo, hi] = geom.cuboids[k].shape;
                aabox::intersect(o, d, lo, hi, t_max)
            }
            Kind::Triangle => {
                let (o, d) = to_object(&geom.triangles[k].placement);
                let [a, b, c] = geom.triangles[k].shape;
                triangle::intersect(o, d, a, b, c, t_max)
            }
            Kind::Mesh => {
                let (o, d) = to_object(&geom.meshes[k].placement);
                geom.meshes[k].shape.intersect(o, d, t_max)
            }
        };
        keep(slot, hit, geom.object(slot as u32));
    }
    for (i, p) in geom.planes.iter().enumerate() {
        let hit = match &p.placement {
            Placement::Static {
                object_from_world, ..
            } => {
                let eq = plane::world_equation(object_from_world, p.shape);
                plane::intersect_world(eq, r.origin, r.dir, t_max)
            }
            Placement::Moving { .. } | Placement::Child(_) => {
                let (o, d) = to_object(&p.placement);
                plane::intersect(o, d, p.shape, t_max)
            }
        };
        keep(geom.leaves.len() + i, hit, p.object);
    }
    best.map(|(h, _)| h)
}

/// A random scene of `n` entities of every bounded kind, some moving and spinning.
pub fn random_scene(n: usize, seed: u64) -> String {
    let mut r = fastrand::Rng::with_seed(seed);
    let mut e = String::new();
    for i in 0..n {
        let shape = match i % 4 {
            0 => format!("Sphere(radius: {})", r.range(0.2, 1.0)),
            1 => "Box(min: (-0.5, -0.3, -0.2), max: (0.4, 0.5, 0.6))".to_string(),
            2 => "Triangle(a: (0, 0, 0), b: (1, 0.2, 0), c: (0.1, 1, 0.3))".to_string(),
            _ => "Mesh(positions: [(0,0,0), (1,0,0), (0,1,0), (0,0,1)], triangles: [(0,2,1), (0,1,3), (0,3,2), (1,2,3)])".to_string(),
        };
        let motion = match i % 3 {
            0 => String::new(),
            1 => format!(
                ", motion: (velocity: ({}, {}, {}))",
                r.range(-3., 3.),
                r.range(-3., 3.),
                r.range(-3., 3.)
            ),
            _ => format!(
                ", motion: (velocity: ({}, 0, 0), angular_velocity: ({}, {}, {}))",
                r.range(-2., 2.),
                r.range(-400., 400.),
                r.range(-400., 400.),
                r.range(-2000., 2000.)
            ),
        };
        e += &format!(
            "(name: \"e{i}\", shape: {shape}, transform: (translate: ({}, {}, {}), rotate: ({}, {}, {}), scale: ({}, {}, {})){motion}),\n",
            r.range(-8., 8.),
            r.range(-8., 8.),
            r.range(-8., 8.),
            r.range(0., 360.),
            r.range(0., 360.),
            r.range(0., 360.),
            r.range(0.3, 2.),
            r.range(0.3, 2.),
            r.range(0.3, 2.),
        );
    }
    e += "(name: \"ground\", shape: Plane(normal: (0.1, 1, 0)), transform: (translate: (0, -9, 0))),\n";
    format!(
        "Scene(version: 1, render: (fps: 1), camera: (shutter: (open: 0, close: 1)), entities: [{e}])"
    )
}

#[test]
fn bvh_matches_brute_force_on_a_random_moving_scene() {
    let mut s = scene(&random_scene(400, 1));
    let snap = s.snapshot(3).unwrap();
    let geom = &snap.geometry;
    assert_eq!(geom.bounded_len(), 400);
    assert_eq!(geom.planes.len(), 1);
    // Flat arrays grouped by kind: a quarter of the entities each.
    let kinds = [
        geom.spheres.len(),
        geom.cuboids.len(),
        geom.triangles.len(),
        geom.meshes.len(),
    ];
    assert_eq!(kinds, [100; 4]);
    // Each kind's array is in leaf order: walking the leaves visits indices 0, 1, 2, …
    let mut next = [0usize; 4];
    for leaf in &geom.leaves {
        assert_eq!(leaf.index(), next[leaf.kind() as usize]);
        next[leaf.kind() as usize] += 1;
    }
    let mut r = fastrand::Rng::with_seed(2);
    let (mut hits, mut occluded) = (0, 0);
    for _ in 0..4000 {
        let origin = Vec3A::new(r.range(-12., 12.), r.range(-12., 12.), r.range(-12., 12.));
        let dir = Vec3A::new(r.range(-1., 1.), r.range(-1., 1.), r.range(-1., 1.));
        let time = r.range(snap.time_open, snap.time_close);
        let mut ray = Ray::new(origin, dir, time);
        let a = geom.intersect(&ray);
        let b = brute_force(geom, &ray);
        match (a, b) {
            (Some(a), Some(b)) => {
                assert_eq!(a.prim, b.prim, "ray {ray:?}");
                assert_eq!(a.local.t, b.local.t);
                hits += 1;
            }
            (None, None) => {}
            _ => panic!("BVH {a:?} vs brute force {b:?} for {ray:?}"),
        }
        // Occlusion over a finite segment agrees with the brute-force nearest hit.
        ray.t_max = r.range(0.5, 10.0);
        let mut cache = kinescope::accel::Occluder::NONE;
        let blocked = geom.occluded(&ray, &mut cache);
        assert_eq!(blocked, brute_force(geom, &ray).is_some(), "{ray:?}");
        if blocked {
            occluded += 1;
            // The cache now holds a blocker; asking again gives the same answer.
            assert!(geom.occluded(&ray, &mut cache));
        }
    }
    assert!(
        hits > 1000 && occluded > 200,
        "hits {hits}, occluded {occluded}"
    );
    // Axis-aligned directions with negative zeros (as produced by negating a light
    // direction) must traverse correctly too.
    for i in 0..2000 {
        let origin = Vec3A::new(r.range(-9., 9.), r.range(-9., 9.), r.range(-9., 9.));
        let axis = i % 3;
        let mut d = [-0.0f32; 3];
        d[axis] = if i % 2 == 0 { 1.0 } else { -1.0 };
        let ray = Ray::new(origin, Vec3A::from_array(d), snap.time_open);
        let a = geom.intersect(&ray).map(|h| h.prim);
        assert_eq!(a, brute_force(geom, &ray).map(|h| h.prim), "{ray:?}");
        let mut cache = kinescope::accel::Occluder::NONE;
        assert_eq!(geom.occluded(&ray, &mut cache), a.is_some());
    }
}

#[test]
fn swept_bounds_contain_the_object_at_every_time() {
    use kinescope::math::aabb_corners;
    use kinescope::motion::{Motion, swept_bounds, transform_at};
    use kinescope::transform::Transform;
    let local = kinescope::math::Aabb::new(Vec3A::new(-1., -0.2, -0.5), Vec3A::new(2., 0.3, 0.5));
    let base = Transform {
        translation: kinescope::math::Vec3::new(1., 2., 3.),
        rotation: kinescope::math::Quat::from_rotation_x(0.3),
        scale: kinescope::math::Vec3::new(1.5, 1., 0.7),
    };
    for (w, tight) in [(0.0f32, true), (2.0, true), (30.0, false)] {
        let m = Motion {
            velocity: kinescope::math::Vec3::new(3., -1., 0.5),
            angular_velocity: kinescope::math::Vec3::new(0.2, 1., 0.1).normalize() * w,
            ..Motion::default()
        };
        let b = swept_bounds(&local, &base, &m, 0.25, 0.75);
        for i in 0..=1000 {
            let t = 0.25 + 0.5 * i as f32 / 1000.0;
            let xf = transform_at(&base, &m, t).world_from_object();
            for c in aabb_corners(&local) {
                let p = xf.transform_point3a(c);
                assert!(
                    p.cmpge(b.min - 1e-4).all() && p.cmple(b.max + 1e-4).all(),
                    "w {w} t {t}: {p:?} outside {b:?}"
                );
            }
        }
        if tight {
            // Sub-stepped bounds stay close to the exact sweep: the diagonal is at most 5 %
            // larger than that of the union of the 1000 sampled boxes.
            let mut exact = kinescope::math::Aabb::empty();
            for i in 0..=1000 {
                let t = 0.25 + 0.5 * i as f32 / 1000.0;
                let xf = transform_at(&base, &m, t).world_from_object();
                exact = exact.union(&kinescope::math::transform_aabb(&xf, &local));
            }
            assert!(b.diagonal().length() <= 1.05 * exact.diagonal().length());
        }
    }
}

#[test]
fn static_entities_get_tight_bounds_and_static_placements() {
    let mut s = scene(
        "Scene(version: 1, entities: [(name: \"s\", shape: Sphere(radius: 2), transform: (translate: (1, 2, 3)))])",
    );
    let snap = s.snapshot(5).unwrap();
    let top = snap.geometry.top.as_ref().unwrap();
    assert_eq!(top.bounds.min, Vec3A::new(-1., 0., 1.));
    assert_eq!(top.bounds.max, Vec3A::new(3., 4., 5.));
    assert!(matches!(
        snap.geometry.spheres[0].placement,
        Placement::Static { .. }
    ));
}

#[test]
fn keyframe_tracks_interpolate_and_their_swept_bounds_contain_the_path() {
    use kinescope::math::{Quat, Vec3, aabb_corners};
    use kinescope::motion::{Interpolation, Motion, Track, swept_bounds, transform_at};
    use kinescope::transform::Transform;
    let keys = vec![
        (0.0, Vec3::ZERO),
        (1.0, Vec3::new(2., 0., 0.)),
        (3.0, Vec3::new(2., 4., 0.)),
    ];
    let linear = Track {
        keys: keys.clone(),
        interpolation: Interpolation::Linear,
        tangents: Vec::new(),
    };
    let smooth = Track {
        keys,
        interpolation: Interpolation::Smooth,
        tangents: Vec::new(),
    };
    assert_eq!(linear.eval(0.5), Vec3::new(1., 0., 0.));
    assert_eq!(linear.eval(2.0), Vec3::new(2., 2., 0.));
    assert_eq!(linear.eval(-1.0), Vec3::ZERO, "holds before the first key");
    assert_eq!(
        linear.eval(9.0),
        Vec3::new(2., 4., 0.),
        "holds after the last key"
    );
    for (t, v) in [
        (0.0, Vec3::ZERO),
        (1.0, Vec3::new(2., 0., 0.)),
        (3.0, Vec3::new(2., 4., 0.)),
    ] {
        assert!(
            (smooth.eval(t) - v).length() < 1e-6,
            "smooth passes through its keys"
        );
    }
    // Catmull-Rom tangent at the middle key is (p2 - p0) / (t2 - t0) = (2/3, 4/3, 0):
    // just after t = 1 the curve moves along it.
    let d = (smooth.eval(1.001) - smooth.eval(1.0)) / 0.001;
    assert!(
        (d - Vec3::new(2. / 3., 4. / 3., 0.)).length() < 0.01,
        "{d:?}"
    );
    let rot = Track {
        keys: vec![(0.0, Quat::IDENTITY), (1.0, Quat::from_rotation_y(1.0))],
        interpolation: Interpolation::Linear,
        tangents: Vec::new(),
    };
    assert!(
        rot.eval(0.5).angle_between(Quat::from_rotation_y(0.5)) < 1e-5,
        "slerp"
    );

    let motion = Motion {
        keys: Some(std::sync::Arc::new(kinescope::motion::Keys {
            translation: Some(smooth),
            rotation: Some(Track {
                keys: vec![(0.0, Quat::IDENTITY), (3.0, Quat::from_rotation_z(3.0))],
                interpolation: Interpolation::Smooth,
                tangents: Vec::new(),
            }),
            scale: None,
        })),
        ..Motion::default()
    };
    let local = kinescope::math::Aabb::new(Vec3A::new(-1., -0.1, -0.1), Vec3A::new(1., 0.1, 0.1));
    for (t0, t1) in [(0.0, 3.0), (0.8, 1.3), (2.5, 2.6)] {
        let b = swept_bounds(&local, &Transform::IDENTITY, &motion, t0, t1);
        for i in 0..=2000 {
            let t = t0 + (t1 - t0) * i as f32 / 2000.0;
            let xf = transform_at(&Transform::IDENTITY, &motion, t).world_from_object();
            for c in aabb_corners(&local) {
                let p = xf.transform_point3a(c);
                assert!(
                    p.cmpge(b.min).all() && p.cmple(b.max).all(),
                    "{t}: {p:?} outside {b:?}"
                );
            }
        }
    }
}

#[test]
fn bvh_matches_brute_force_with_keyframed_entities() {
    let mut e = String::new();
    let mut r = fastrand::Rng::with_seed(7);
    for i in 0..120 {
        e += &format!(
            "(name: \"k{i}\", shape: Box(min: (-0.6, -0.1, -0.1), max: (0.6, 0.1, 0.1)), motion: (translate: (keys: [(time: 0, value: ({}, {}, {})), (time: 0.5, value: ({}, {}, {})), (time: 1, value: ({}, {}, {}))], interpolation: Smooth), rotate: (keys: [(time: 0, value: (0, 0, 0)), (time: 1, value: ({}, {}, {}))]))),\n",
            r.range(-6., 6.),
            r.range(-6., 6.),
            r.range(-6., 6.),
            r.range(-6., 6.),
            r.range(-6., 6.),
            r.range(-6., 6.),
            r.range(-6., 6.),
            r.range(-6., 6.),
            r.range(-6., 6.),
            r.range(-300., 300.),
            r.range(-300., 300.),
            r.range(-300., 300.),
        );
    }
    let mut s = scene(&format!(
        "Scene(version: 1, render: (fps: 1), camera: (shutter: (open: 0, close: 1)), entities: [{e}])"
    ));
    let snap = s.snapshot(0).unwrap();
    let mut hits = 0;
    for _ in 0..4000 {
        let origin = Vec3A::new(r.range(-8., 8.), r.range(-8., 8.), r.range(-8., 8.));
        let dir = Vec3A::new(r.range(-1., 1.), r.range(-1., 1.), r.range(-1., 1.));
        let ray = Ray::new(origin, dir, r.range(0.0, 1.0));
        let a = snap.geometry.intersect(&ray).map(|h| (h.prim, h.local.t));
        assert_eq!(
            a,
            brute_force(&snap.geometry, &ray).map(|h| (h.prim, h.local.t))
        );
        hits += a.is_some() as u32;
    }
    assert!(hits > 150, "{hits}");
}

#[test]
fn a_full_turn_between_two_keys_is_followed() {
    use kinescope::motion::transform_at;
    let mut s = scene(
        "Scene(version: 1, render: (fps: 1), camera: (shutter: (open: 0, close: 1)), entities: [(name: \"bar\", shape: Box(), motion: (rotate: (keys: [(time: 0, value: (0, 0, 0)), (time: 1, value: (0, 0, 360))])))])",
    );
    let snap = s.snapshot(0).unwrap();
    let Some((base, motion)) = snap.geometry.cuboids[0].placement.parts() else {
        panic!("a keyed rotation moves");
    };
    let (base, motion) = (&base, &motion);
    // Half-way through, the bar has turned 180° about Z: +X maps to -X.
    let x = transform_at(base, motion, 0.5)
        .world_from_object()
        .transform_vector3a(Vec3A::X);
    assert!((x - -Vec3A::X).length() < 1e-4, "{x:?}");
    let x = transform_at(base, motion, 0.25)
        .world_from_object()
        .transform_vector3a(Vec3A::X);
    assert!((x - Vec3A::Y).length() < 1e-4, "{x:?}");
    let e = crate::util::load_error(
        "Scene(version: 1, entities: [(name: \"bar\", shape: Box(), motion: (rotate: (interpolation: Smooth, keys: [(time: 0, value: (0, 0, 0)), (time: 1, value: (0, 0, 270))])))])",
    );
    assert!(e.starts_with("test.ron: entity \"bar\": motion.rotate.keys[1].value: turns 270° from the previous key"), "{e}");
}

/// Visibility queries (one beam traversal for all shadow rays of an area light from a
/// point, then SIMD lanes) give every ray exactly the answer of its own traversal, and of
/// brute force, on a random moving scene, for rect and sphere lights.
#[test]
fn shadow_beams_agree_with_per_ray_occlusion() {
    use kinescope::accel::Occluder;
    use kinescope::math::Vec2;
    use kinescope::shading::Light;
    let mut s = scene(&random_scene(60, 7));
    let snap = s.snapshot(2).unwrap();
    let geom = &snap.geometry;
    let mut r = fastrand::Rng::with_seed(9);
    let (mut empty, mut some, mut rays, mut blocked) = (0, 0, 0, 0);
    for k in 0..600 {
        let mut apex = Vec3A::new(r.range(-10., 10.), r.range(-10., 10.), r.range(-10., 10.));
        if k % 3 == 0 {
            // On the tilted ground plane (0.1 x + y + 9 = 0), lifted off it as shading
            // points are: the beam must judge the plane exactly as its rays do.
            let n = Vec3A::new(0.1, 1.0, 0.0).normalize();
            apex.y = -9.0 - 0.1 * apex.x;
            apex = kinescope::math::offset_ray_origin(apex, n);
        }
        let centre = Vec3A::new(r.range(-10., 10.), r.range(-10., 10.), r.range(-10., 10.));
        let light = if k % 2 == 0 {
            let edge_u = Vec3A::new(r.range(-2., 2.), r.range(-2., 2.), r.range(-2., 2.));
            let edge_v = Vec3A::new(r.range(-2., 2.), r.range(-2., 2.), r.range(-2., 2.));
            let normal = edge_u.cross(edge_v).normalize();
            // Face the apex, so that samples reach it.
            let (edge_u, edge_v, normal) = if normal.dot(apex - centre) < 0.0 {
                (edge_v, edge_u, -normal)
            } else {
                (edge_u, edge_v, normal)
            };
            Light::Rect {
                corner: centre,
                edge_u,
                edge_v,
                normal,
                radiance_area: Vec3A::ONE,
                radiance: Vec3A::ONE,
                samples: 16,
            }
        } else {
            Light::Sphere {
                center: centre,
                radius: r.range(0.1, 2.0),
                radiance: Vec3A::ONE,
                samples: 16,
            }
        };
        let time = r.range(snap.time_open, snap.time_close);
        let (mut ray_cache, mut four_cache) = (Occluder::NONE, Occluder::NONE);
        // The renderer's path: one visibility query for the light's rays from the apex.
        let mut visibility = geom.visibility(
            apex,
            16,
            || light.beam_base(apex),
            |_| false,
            &mut four_cache,
        );
        let Some(candidates) = visibility.beam_candidates() else {
            continue;
        };
        if candidates == 0 {
            empty += 1;
        } else {
            some += 1;
        }
        let mut answers = Vec::new();
        for _ in 0..16 {
            let ls = light.sample(apex, Vec2::new(r.f32(), r.f32()));
            if ls.irradiance.max_element() <= 0.0 {
                continue;
            }
            let mut ray = Ray::new(apex, ls.wi, time);
            ray.t_max = ls.distance * (1.0 - 1e-4);
            let a = geom.occluded(&ray, &mut ray_cache);
            assert_eq!(a, brute_force(geom, &ray).is_some(), "{ray:?}");
            answers.push((ray, a));
            rays += 1;
            blocked += a as u32;
        }
        // Four rays at a time (SIMD for unmoving spheres and planes), with partly filled
        // groups: the answers of the rays one by one.
        for group in answers.chunks(4) {
            let four: [Ray; 4] = std::array::from_fn(|k| group[k.min(group.len() - 1)].0);
            let lanes = (1u32 << group.len()) - 1;
            let lit = visibility.unoccluded4(&four, lanes);
            let want = group
                .iter()
                .enumerate()
                .fold(0, |m, (k, (_, b))| m | (u32::from(!*b) << k));
            assert_eq!(lit, want, "{light:?} {candidates}");
        }
    }
    // Both paths were exercised: beams with nothing to test and beams with blockers.
    assert!(
        empty > 30 && some > 100 && rays > 4000 && blocked > 400,
        "empty {empty}, some {some}, rays {rays}, blocked {blocked}"
    );
}

/// The visible surface of an area light is skipped by its own beams: a floor point under
/// a rect light in an empty scene has nothing to test, a ball between them is the one
/// candidate, and the light's own emitter is there only if not skipped.
#[test]
fn beams_skip_the_lights_own_surface() {
    let text = |ball: &str| {
        format!(
            "Scene(version: 1, lights: [Rect(position: (0, 4, 0), size: (2, 2), intensity: 1, samples: 16)], \
             entities: [(name: \"floor\", shape: Plane()){ball}])"
        )
    };
    for (ball, expected) in [
        ("", 0),
        (
            ", (name: \"ball\", shape: Sphere(radius: 0.5), transform: (translate: (0, 2, 0)))",
            1,
        ),
    ] {
        let mut s = scene(&text(ball));
        let snap = s.snapshot(0).unwrap();
        let geom = &snap.geometry;
        let light = &snap.lights[0].light;
        let apex = Vec3A::new(0.2, 1e-3, -0.1);
        let own = |material: u32| snap.materials[material as usize].light == Some(0);
        let count = |skip: &dyn Fn(u32) -> bool| {
            let mut cache = kinescope::accel::Occluder::NONE;
            geom.visibility(apex, 16, || light.beam_base(apex), skip, &mut cache)
                .beam_candidates()
        };
        assert_eq!(count(&own), Some(expected), "{ball}");
        assert_eq!(count(&|_| false), Some(expected + 1), "{ball}");
    }
}

/// Frames with few bounded instances skip the top-level BVH (`accel::FLAT`): their rays
/// still agree with brute force, for moving and spinning instances, nearest hits and
/// occlusion alike, and rays aimed at the bounds' edges do not slip through.
#[test]
fn small_frames_without_a_top_level_bvh_match_brute_force() {
    let mut r = fastrand::Rng::with_seed(11);
    let (mut hits, mut blocked) = (0, 0);
    for n in 1..=kinescope::accel::FLAT {
        let mut s = scene(&random_scene(n, 20 + n as u64));
        let snap = s.snapshot(1).unwrap();
        let geom = &snap.geometry;
        assert_eq!(geom.bounded_len(), n);
        for k in 0..3000 {
            let b = geom.slot_bounds(k % n).unwrap();
            // Aim at a point in (or just around) the bounds, often on their faces.
            let mut target = b.min
                + (b.max - b.min)
                    * Vec3A::new(r.range(-0.1, 1.1), r.range(-0.1, 1.1), r.range(-0.1, 1.1));
            let axis = k % 3;
            if k % 2 == 0 {
                target[axis] = if k % 4 == 0 { b.min[axis] } else { b.max[axis] };
            }
            let origin = Vec3A::new(r.range(-14., 14.), r.range(-14., 14.), r.range(-14., 14.));
            let time = r.range(snap.time_open, snap.time_close);
            let mut ray = Ray::new(origin, target - origin, time);
            let a = geom.intersect(&ray).map(|h| (h.prim, h.local.t));
            let e = brute_force(geom, &ray).map(|h| (h.prim, h.local.t));
            assert_eq!(a, e, "{ray:?}");
            hits += a.is_some() as u32;
            ray.t_max = r.range(0.3, 1.2);
            let mut cache = kinescope::accel::Occluder::NONE;
            let o = geom.occluded(&ray, &mut cache);
            assert_eq!(o, brute_force(geom, &ray).is_some(), "{ray:?}");
            blocked += o as u32;
        }
    }
    assert!(
        hits > 6000 && blocked > 2000,
        "hits {hits}, blocked {blocked}"
    );
}

/// A box far larger than the beam, reaching only a little into it, is not culled by
/// rounding (its plane distances cancel between terms of order 10⁵): found in review.
#[test]
fn beams_keep_huge_boxes_that_reach_in() {
    use kinescope::accel::beam::Beam;
    use kinescope::math::Aabb;
    let apex = Vec3A::new(0.0, 1.0, 0.0);
    let quad = [
        Vec3A::new(-0.5, 3.0, -0.5),
        Vec3A::new(0.5, 3.0, -0.5),
        Vec3A::new(0.5, 3.0, 0.5),
        Vec3A::new(-0.5, 3.0, 0.5),
    ];
    let beam = Beam::new(apex, quad).unwrap();
    let huge = Aabb::new(
        Vec3A::new(0.23556, -479_896.3, -1.0),
        Vec3A::new(942_796.5, 2.0, 1.0),
    );
    // The segment to (0.49, 3, 0) runs through it for s in (0.481, 0.5) (x = 0.49 s is
    // past 0.23556 while y = 1 + 2 s is still below 2).
    let p = apex + (Vec3A::new(0.49, 3.0, 0.0) - apex) * 0.49;
    assert!(p.cmpge(huge.min).all() && p.cmple(huge.max).all(), "{p:?}");
    assert!(beam.overlaps(&huge));
    // And a box clearly outside is still culled.
    let outside = Aabb::new(Vec3A::new(2.0, 0.0, -1.0), Vec3A::new(3.0, 2.0, 1.0));
    assert!(!beam.overlaps(&outside));
}

/// Packets of four rays, and of eight in both versions (AVX2 where this CPU has it, and
/// the portable one), find exactly the distances single rays find (the triangle test is
/// the same arithmetic lane by lane), and block exactly the shadow rays single rays
/// find blocked, on a large moving scene (top-level BVH), on small ones (no top-level
/// BVH), and on moving and unmoving meshes, for coherent and for unrelated rays.
#[test]
fn packets_match_single_rays() {
    use kinescope::accel::Occluder;
    use kinescope::cpu::{Simd, intersect8_with, occluded8_with};
    use kinescope::geometry::generate::icosphere;
    let mesh = {
        let m = icosphere(3);
        let pos: Vec<String> = m
            .positions
            .iter()
            .map(|p| format!("({}, {}, {})", p.x, p.y, p.z))
            .collect();
        let tri: Vec<String> = m
            .triangles
            .iter()
            .map(|t| format!("({}, {}, {})", t[0], t[1], t[2]))
            .collect();
        format!(
            "Scene(version: 1, render: (fps: 1), camera: (shutter: (open: 0, close: 1)), entities: [\
             (name: \"m\", shape: Mesh(positions: [{}], triangles: [{}]), transform: (scale: (3, 2, 3)), motion: (velocity: (0.5, 0, 0))),\
             (name: \"n\", shape: Mesh(positions: [{}], triangles: [{}]), transform: (translate: (1, 3, 0)))])",
            pos.join(","),
            tri.join(","),
            pos.join(","),
            tri.join(",")
        )
    };
    let mut r = fastrand::Rng::with_seed(31);
    // A fifth of the entities (of every kind) and the ground glass: shadow rays pass
    // them (filtered, not blocked). The same scene opaque, with the same rays, blocks more.
    let opaque = random_scene(200, 5);
    let glassy = opaque
        .replace(
            "entities: [",
            "materials: [(name: \"glass\", transparency: 1.0, ior: 1.5)], entities: [",
        )
        .replace("0\", shape:", "0\", material: \"glass\", shape:")
        .replace("3\", shape:", "3\", material: \"glass\", shape:")
        .replace(
            "\"ground\", shape:",
            "\"ground\", material: \"glass\", shape:",
        );
    eprintln!("eight-ray packets here: {}", kinescope::cpu::simd().name());
    let (mut rays_hit, mut prim_ties) = (0u32, 0u32);
    let mut blocked = [0u32; 5];
    let texts = [
        random_scene(400, 3),
        random_scene(3, 4),
        mesh,
        opaque,
        glassy,
    ];
    for (scene_i, text) in texts.iter().enumerate() {
        // The last two scenes see the same rays.
        if scene_i >= 3 {
            r = fastrand::Rng::with_seed(32);
        }
        let mut s = scene(text);
        let snap = s.snapshot(1).unwrap();
        let geom = &snap.geometry;
        for k in 0..3000 {
            let origin = Vec3A::new(r.range(-14., 14.), r.range(-14., 14.), r.range(-14., 14.));
            let target = Vec3A::new(r.range(-4., 4.), r.range(-4., 4.), r.range(-4., 4.));
            let time = r.range(snap.time_open, snap.time_close);
            let rays: [Ray; 8] = std::array::from_fn(|lane| {
                if k % 2 == 0 {
                    // Coherent: one origin, directions a pixel or so apart.
                    let jitter =
                        Vec3A::new((lane % 4) as f32 * 0.01, (lane / 2) as f32 * 0.01, 0.0);
                    Ray::new(origin, target - origin + jitter, time)
                } else {
                    let o = Vec3A::new(r.range(-14., 14.), r.range(-14., 14.), r.range(-14., 14.));
                    let mut ray = Ray::new(o, target - o, r.range(snap.time_open, snap.time_close));
                    ray.t_max = if lane % 4 == 3 {
                        r.range(1.0, 20.0)
                    } else {
                        f32::INFINITY
                    };
                    ray
                }
            });
            let half = |h: usize| -> [Ray; 4] { std::array::from_fn(|i| rays[4 * h + i]) };
            // As shadow rays (any hit), each ending somewhere along its way.
            let shadow: [Ray; 8] = std::array::from_fn(|lane| Ray {
                t_max: r.range(0.5, 30.0),
                ..rays[lane]
            });
            let shadow_half = |h: usize| -> [Ray; 4] { std::array::from_fn(|i| shadow[4 * h + i]) };
            let single: u32 = (0..8).fold(0, |b, k| {
                b | (geom.occluded(&shadow[k], &mut Occluder::NONE.clone()) as u32) << k
            });
            blocked[scene_i] += single.count_ones();
            assert_eq!(
                geom.occluded4(&shadow_half(0)) | geom.occluded4(&shadow_half(1)) << 4,
                single
            );
            assert_eq!(occluded8_with(Simd::Avx2, geom, &shadow), single);
            assert_eq!(occluded8_with(Simd::Portable, geom, &shadow), single);
            let fours = [geom.intersect4(&half(0)), geom.intersect4(&half(1))];
            let avx2 = intersect8_with(Simd::Avx2, geom, &rays);
            let portable = intersect8_with(Simd::Portable, geom, &rays);
            for (lane, ray) in rays.iter().enumerate() {
                let single = geom.intersect(ray);
                for p in [fours[lane / 4][lane % 4], avx2[lane], portable[lane]] {
                    assert_eq!(p.map(|h| h.local.t), single.map(|h| h.local.t), "{ray:?}");
                    if let (Some(a), Some(b)) = (p, single) {
                        rays_hit += 1;
                        if a.prim != b.prim || a.local.sub != b.local.sub {
                            prim_ties += 1;
                        } else {
                            assert_eq!((a.local.b1, a.local.b2), (b.local.b1, b.local.b2));
                        }
                    }
                }
            }
        }
    }
    assert!(rays_hit > 10_000, "hits {rays_hit}");
    assert!(blocked.iter().all(|&b| b > 1000), "blocked {blocked:?}");
    assert!(
        blocked[4] < blocked[3],
        "glass blocks no fewer: {blocked:?}"
    );
    assert!(
        prim_ties * 1000 < rays_hit,
        "ties {prim_ties} of {rays_hit}"
    );
}
