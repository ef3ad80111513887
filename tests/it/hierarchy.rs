//! Parents: entities placed relative to others at every time, groups, swept bounds of
//! composed motion against brute force, and the load errors of bad hierarchies.

use kinescope::math::{Quat, Vec3, Vec3A};

use crate::util::{Range, load_error, scene, sphere_of};

/// A scene of `entities` with a shutter over the whole frame at 1 fps.
fn with(entities: &str) -> String {
    format!(
        "Scene(version: 1, render: (fps: 1, width: 32, height: 24, samples: 2), camera: (position: (0, 2, 12), look_at: (0, 0, 0), shutter: (open: 0, close: 1)), entities: [{entities}])"
    )
}

#[test]
fn a_child_is_placed_by_its_parent_at_every_time() {
    // A car driving along +x at 2 units/s; a wheel 1 unit ahead of it spinning about
    // the car's z axis at 90°/s; a bolt on the wheel's rim (a grandchild).
    let text = with(
        r#"(name: "car", transform: (translate: (0, 0, 0)), motion: (velocity: (2, 0, 0))),
           (name: "wheel", parent: "car", shape: Sphere(radius: 0.5), transform: (translate: (1, 0, 0)), motion: (angular_velocity: (0, 0, 90))),
           (name: "bolt", parent: "wheel", shape: Sphere(radius: 0.1), transform: (translate: (0.5, 0, 0)))"#,
    );
    let mut stage = scene(&text);
    let snap = stage.snapshot(0).unwrap();
    assert_eq!(
        snap.geometry.spheres.len(),
        2,
        "the car is a group: nothing to draw"
    );
    for t in [0.0f32, 0.25, 0.5, 0.9] {
        let car = Vec3A::new(2.0 * t, 0.0, 0.0);
        let spin = Quat::from_rotation_z((90.0 * t).to_radians());
        let wheel = car + Vec3A::new(1.0, 0.0, 0.0);
        let got = sphere_of(&snap, 2)
            .world_from_object(t)
            .transform_point3a(Vec3A::ZERO);
        assert!((got - wheel).length() < 1e-5, "wheel at {t}: {got}");
        let bolt = wheel + Vec3A::from(spin * Vec3::new(0.5, 0.0, 0.0));
        let got = sphere_of(&snap, 3)
            .world_from_object(t)
            .transform_point3a(Vec3A::ZERO);
        assert!((got - bolt).length() < 1e-5, "bolt at {t}: {got} vs {bolt}");
        // And back: world to object inverts it.
        let back = sphere_of(&snap, 3)
            .object_from_world(t)
            .transform_point3a(bolt);
        assert!(back.length() < 1e-5, "{back}");
    }
    // Children of a parent that does not move are static, their matrices composed once.
    let text = with(
        r#"(name: "table", transform: (translate: (0, 1, 0), scale: (2, 2, 2))),
           (name: "cup", parent: "table", shape: Sphere(radius: 0.2), transform: (translate: (0.5, 0.1, 0)))"#,
    );
    let snap = scene(&text).snapshot(0).unwrap();
    let cup = sphere_of(&snap, 2);
    assert!(!cup.is_moving());
    let p = cup.world_from_object(0.3).transform_point3a(Vec3A::ZERO);
    assert!((p - Vec3A::new(1.0, 1.2, 0.0)).length() < 1e-6, "{p}");
}

#[test]
fn parents_may_come_after_their_children() {
    let text = with(
        r#"(name: "moon", parent: "planet", shape: Sphere(radius: 0.2), transform: (translate: (2, 0, 0))),
           (name: "planet", parent: "sun", shape: Sphere(radius: 0.5), transform: (translate: (4, 0, 0))),
           (name: "sun", shape: Sphere(radius: 1), motion: (angular_velocity: (0, 180, 0)))"#,
    );
    let snap = scene(&text).snapshot(0).unwrap();
    // Half a turn about y after 1 s: the moon is at -6 on x.
    let p = sphere_of(&snap, 1)
        .world_from_object(1.0)
        .transform_point3a(Vec3A::ZERO);
    assert!((p - Vec3A::new(-6.0, 0.0, 0.0)).length() < 1e-4, "{p}");
}

#[test]
fn swept_bounds_of_composed_motion_hold_every_sampled_pose() {
    let mut rng = fastrand::Rng::with_seed(7);
    for case in 0..40 {
        let mut v = |s: f32| {
            format!(
                "({:.3}, {:.3}, {:.3})",
                rng.range(-s, s),
                rng.range(-s, s),
                rng.range(-s, s)
            )
        };
        // Three levels: translation and spin, keyframes, spin; boxes off their pivots.
        let text = with(&format!(
            r#"(name: "rig", transform: (translate: {}), motion: (velocity: {}, angular_velocity: {})),
               (name: "arm", parent: "rig", transform: (translate: {}, rotate: {}),
                motion: (translate: (keys: [(time: 0, value: {}), (time: 0.5, value: {}), (time: 1, value: {})]))),
               (name: "hand", parent: "arm", shape: Box(min: (0.2, -0.1, -0.3), max: (0.9, 0.4, 0.2)),
                transform: (translate: {}, scale: (1.5, 0.5, 1)), motion: (angular_velocity: {}))"#,
            v(3.0),
            v(4.0),
            v(200.0),
            v(2.0),
            v(90.0),
            v(1.0),
            v(1.0),
            v(1.0),
            v(1.0),
            v(400.0),
        ));
        let snap = scene(&text).snapshot(0).unwrap();
        let hand = &snap.geometry.cuboids[0];
        let bounds = snap.geometry.slot_bounds(0).unwrap();
        let [lo, hi] = hand.shape;
        for k in 0..=400 {
            let t = k as f32 / 400.0;
            let m = hand.placement.world_from_object(t);
            for c in 0..8 {
                let corner = Vec3A::new(
                    if c & 1 == 0 { lo.x } else { hi.x },
                    if c & 2 == 0 { lo.y } else { hi.y },
                    if c & 4 == 0 { lo.z } else { hi.z },
                );
                let p = m.transform_point3a(corner);
                let inside = p.cmpge(bounds.min - 1e-4).all() && p.cmple(bounds.max + 1e-4).all();
                assert!(
                    inside,
                    "case {case}: corner {c} at t = {t} is {p}, outside {bounds:?}\n{text}"
                );
            }
        }
    }
}

#[test]
fn bad_hierarchies_are_load_errors_naming_the_entities() {
    let one = |e: &str| load_error(&with(e));
    assert_eq!(
        one(r#"(name: "wheel", parent: "car", shape: Sphere())"#),
        r#"test.ron: entity "wheel": parent: no entity named "car""#
    );
    assert_eq!(
        one(
            r#"(name: "a", parent: "b"), (name: "b", parent: "c"), (name: "c", parent: "a", shape: Sphere())"#
        ),
        r#"test.ron: entity "a": parent: the parents form a cycle: "a" -> "b" -> "c" -> "a""#
    );
    assert_eq!(
        one(r#"(name: "me", parent: "me", shape: Sphere())"#),
        r#"test.ron: entity "me": parent: the parents form a cycle: "me" -> "me""#
    );
}

#[test]
fn a_child_of_a_moving_parent_blurs_with_it() {
    // The ball sits on a cart moving right during the shutter: its image is smeared
    // exactly as a ball given the cart's velocity itself.
    let cart = r#"(name: "cart", motion: (velocity: (3, 0, 0))),
                  (name: "ball", parent: "cart", shape: Sphere(radius: 1))"#;
    let alone = r#"(name: "spacer"), (name: "ball", shape: Sphere(radius: 1), motion: (velocity: (3, 0, 0)))"#;
    let render = |e: &str| {
        let text = with(e).replace(
            "entities: [",
            r#"materials: [(name: "glow", diffuse: Rgb(0, 0, 0), emission: (1, 1, 1))], entities: ["#,
        );
        let text = text
            .replace(
                "shape: Sphere(radius: 1)",
                r#"shape: Sphere(radius: 1), material: "glow""#,
            )
            .replace("samples: 2", "samples: 32");
        let mut s = scene(&text);
        crate::util::render(&mut s, 0).0
    };
    let (a, b) = (render(cart), render(alone));
    let diff = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| (*x - *y).abs().max_element())
        .fold(0.0f32, f32::max);
    assert!(diff < 1e-4, "largest difference {diff}");
    // And it is smeared: the row through the middle is lit over more than the ball's width.
    let lit = (0..32)
        .filter(|&x| a.get(x, 11).max_element() > 0.0)
        .count();
    let still = render(r#"(name: "ball", shape: Sphere(radius: 1))"#);
    let lit_still = (0..32)
        .filter(|&x| still.get(x, 11).max_element() > 0.0)
        .count();
    assert!(lit > lit_still + 4, "{lit} vs {lit_still} pixels");
}

/// Ratio of the floor's light with a fixed occluder to without it, along the image's
/// middle row, with its floor x: the fraction of the shutter a floor point sees the
/// light (weighted by the light's radiance, nearly constant here).
fn shadow_profile(light: &str) -> Vec<(f32, f32)> {
    let render = |occluder: &str| {
        let text = format!(
            r#"Scene(version: 1, render: (fps: 1, width: 160, height: 40, samples: 64),
                camera: (position: (8, 10, 0), look_at: (0, 0, 0), up: (0, 0, -1), fov: 15, shutter: (open: 0, close: 1)),
                entities: [
                    (name: "floor", shape: Plane()),
                    {light}
                    {occluder}
                ])"#
        );
        let mut s = scene(&text);
        let film = crate::util::render(&mut s, 0).0;
        (film, s)
    };
    let (lit, stage) = render("");
    let (shadowed, _) =
        render(r#"(name: "wall", shape: Box(min: (-10, 0.999, -10), max: (0, 1.0, 10))),"#);
    (0..160)
        .map(|x| {
            // The floor point of this pixel's centre, by the camera looking straight down.
            let x_floor = (0..4000)
                .map(|k| -6.0 + 12.0 * k as f32 / 4000.0)
                .min_by(|a, b| {
                    let pa = crate::util::project(&stage, Vec3A::new(*a, 0.0, 0.0)).0 as f32;
                    let pb = crate::util::project(&stage, Vec3A::new(*b, 0.0, 0.0)).0 as f32;
                    (pa - x as f32).abs().total_cmp(&(pb - x as f32).abs())
                })
                .unwrap();
            let r = shadowed.get(x, 20).x / lit.get(x, 20).x.max(1e-9);
            (x_floor, r)
        })
        .collect()
}

#[test]
fn a_moving_light_smears_a_shadow_edge_by_similar_triangles() {
    // A point light 3 above the floor moving from x = -1 to x = 1 during the shutter; a
    // thin wall at height 1 ending at x = 0. The edge's shadow moves from
    // -1 + (0 + 1) * 3 / 2 = 0.5 to 1 + (0 - 1) * 3 / 2 = -0.5: a smear 2 * 1 / (3 - 1) = 1
    // wide.
    let moving = shadow_profile(
        r#"(name: "lamp", light: Point(intensity: 20), transform: (translate: (-1, 3, 0)), motion: (velocity: (2, 0, 0))),"#,
    );
    // (The camera, up and to the right, sees the floor from x = -0.9 past the wall.)
    let partial: Vec<f32> = moving
        .iter()
        .filter(|(x, r)| *x > -0.85 && *r > 0.03 && *r < 0.97)
        .map(|(x, _)| *x)
        .collect();
    assert!(
        moving
            .iter()
            .any(|(x, r)| *x > -0.85 && *x < -0.6 && *r < 0.03),
        "fully shadowed left of the smear"
    );
    let (lo, hi) = (partial[0], partial[partial.len() - 1]);
    let px = 12.0 / 160.0 * 1.2;
    assert!(
        (lo - -0.5).abs() < 2.0 * px && (hi - 0.5).abs() < 2.0 * px,
        "smear from {lo} to {hi}"
    );
    // Half-way across, the light is seen half the time.
    let mid = moving
        .iter()
        .min_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
        .unwrap();
    assert!((mid.1 - 0.5).abs() < 0.08, "{mid:?}");
    // A still light at the path's middle: a hard edge at x = 0.
    let still = shadow_profile(
        r#"(name: "lamp", light: Point(intensity: 20), transform: (translate: (0, 3, 0))),"#,
    );
    let soft = still
        .iter()
        .filter(|(x, r)| *x > -0.85 && *r > 0.03 && *r < 0.97)
        .count();
    assert!(soft <= 2, "{soft} partly lit pixels under a still light");
}

#[test]
fn lights_carried_by_entities_follow_their_parents() {
    // A lamp on a rig: its listed twin at the same world place gives the same image.
    let text = |lights: &str, entities: &str| {
        format!(
            r#"Scene(version: 1, render: (width: 24, height: 16, samples: 4),
                camera: (position: (0, 4, 8), look_at: (1, 0, 0)), {lights}
                entities: [(name: "floor", shape: Plane()), (name: "ball", shape: Sphere(radius: 0.7), transform: (translate: (1.5, 0.7, 0))), {entities}])"#
        )
    };
    // The rig turns the lamp's (0, 3, 1) about y by 90° to (1, 3, 0), then moves it by
    // (1, 0, 0).
    let rig = r#"(name: "rig", transform: (translate: (1, 0, 0), rotate: (0, 90, 0))),"#;
    let a = crate::util::render(
        &mut scene(&text("", &format!(r#"{rig} (name: "lamp", parent: "rig", light: Point(position: (0, 3, 1), intensity: 30)),"#))),
        0,
    )
    .0;
    let b = crate::util::render(
        &mut scene(&text(
            r#"lights: [Point(position: (2, 3, 0), intensity: 30)],"#,
            "",
        )),
        0,
    )
    .0;
    let worst = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| (*x - *y).abs().max_element())
        .fold(0.0f32, f32::max);
    let bright = b
        .pixels
        .iter()
        .map(|p| p.max_element())
        .fold(0.0f32, f32::max);
    assert!(bright > 0.1, "the scene is lit");
    assert!(worst < 1e-4 * bright, "largest difference {worst}");
    // An area light on the rig: the light and its visible surface are where the rig
    // puts them.
    let mut s = scene(&text(
        "",
        &format!(
            r#"{rig} (name: "panel", parent: "rig", light: Rect(position: (0, 3, 1), size: (1, 0.5), intensity: 5)),"#
        ),
    ));
    let snap = s.snapshot(0).unwrap();
    let kinescope::shading::Light::Rect {
        corner,
        edge_u,
        edge_v,
        normal,
        ..
    } = snap.lights[0].light
    else {
        panic!("a rectangle light");
    };
    // Width along x (turned to -z), height along z (turned to x).
    assert!(
        (edge_u - Vec3A::new(0.0, 0.0, -1.0)).length() < 1e-5,
        "{edge_u}"
    );
    assert!(
        (edge_v - Vec3A::new(0.5, 0.0, 0.0)).length() < 1e-5,
        "{edge_v}"
    );
    assert!(
        (corner - Vec3A::new(1.75, 3.0, 0.5)).length() < 1e-5,
        "{corner}"
    );
    assert!((normal - -Vec3A::Y).length() < 1e-5);
    let surface = &snap.geometry.meshes[0];
    assert_eq!(surface.object, 5, "the surface follows the listed entities");
    let b = snap
        .geometry
        .slot_bounds(
            snap.geometry
                .leaves
                .iter()
                .position(|l| l.kind() == kinescope::accel::Kind::Mesh)
                .unwrap(),
        )
        .unwrap();
    assert!(
        (b.min - Vec3A::new(1.75, 3.0, -0.5)).abs().max_element() < 1e-4,
        "{b:?}"
    );
    assert!(
        (b.max - Vec3A::new(2.25, 3.0, 0.5)).abs().max_element() < 1e-4,
        "{b:?}"
    );
    // A light and a shape on one entity, or a light with a material, are refused.
    let both = with(r#"(name: "x", shape: Sphere(), light: Point())"#);
    assert_eq!(
        load_error(&both),
        r#"test.ron: entity "x": light: an entity carries a shape or a light, not both"#
    );
}

#[test]
fn a_camera_mounted_on_a_rig_moves_with_it() {
    let text = |rig: &str| {
        format!(
            r#"Scene(version: 1, render: (fps: 1, width: 16, height: 16, samples: 1),
                camera: (position: (0, 1, 5), look_at: (0, 1, 0), parent: "dolly", shutter: (open: 0, close: 1)),
                entities: [{rig}, (name: "ball", shape: Sphere())])"#
        )
    };
    // A dolly driving along +x and turning about y at 90°/s.
    let mut s = scene(&text(
        r#"(name: "dolly", transform: (translate: (1, 0, 0)), motion: (velocity: (2, 0, 0), angular_velocity: (0, 90, 0)))"#,
    ));
    let snap = s.snapshot(0).unwrap();
    assert!(snap.camera.is_moving());
    for t in [0.0f32, 0.5, 1.0] {
        let turn = Quat::from_rotation_y((90.0 * t).to_radians());
        let origin = Vec3A::new(1.0 + 2.0 * t, 0.0, 0.0);
        let cam = snap.camera.at(t);
        let want = origin + Vec3A::from(turn * Vec3::new(0.0, 1.0, 5.0));
        assert!(
            (cam.position - want).length() < 1e-4,
            "{t}: {} vs {want}",
            cam.position
        );
        let forward = Vec3A::from(turn * Vec3::new(0.0, 0.0, -1.0));
        assert!(
            (cam.forward - forward).length() < 1e-4,
            "{t}: {}",
            cam.forward
        );
        assert!((cam.up - Vec3A::Y).length() < 1e-4);
        assert!((cam.focus_distance - 5.0).abs() < 1e-4);
    }
    // On a fixed parent the camera does not move, and is placed once.
    let mut s = scene(&text(
        r#"(name: "dolly", transform: (translate: (0, 2, 0)))"#,
    ));
    let snap = s.snapshot(0).unwrap();
    assert!(!snap.camera.is_moving());
    assert!((snap.camera.at(0.3).position - Vec3A::new(0.0, 3.0, 5.0)).length() < 1e-6);
    // An unknown parent is a load error.
    assert_eq!(
        load_error(&text(r#"(name: "crane")"#)),
        r#"test.ron: camera: parent: no entity named "dolly""#
    );
}

#[test]
fn keyed_fov_aperture_and_focus_are_the_keys_at_each_time() {
    let text = |motion: &str| {
        format!(
            r#"Scene(version: 1, render: (fps: 1, width: 24, height: 16, samples: 4),
                camera: (position: (0, 1, 6), look_at: (0, 0.5, 0), fov: 40, shutter: (open: 0, close: 1), motion: ({motion})),
                lights: [Point(position: (2, 4, 3), intensity: 30)],
                entities: [(name: "floor", shape: Plane()), (name: "ball", shape: Sphere(radius: 0.5), transform: (translate: (0, 0.5, 0)))])"#
        )
    };
    let mut s = scene(&text(
        "focus_distance: (keys: [(time: 0, value: 2), (time: 1, value: 6)]), \
         fov: (keys: [(time: 0, value: 30), (time: 0.5, value: 50)]), \
         aperture: (keys: [(time: 0.5, value: 0), (time: 1, value: 0.2)])",
    ));
    let snap = s.snapshot(0).unwrap();
    assert!(snap.camera.is_moving() && snap.camera.has_lens());
    for (t, focus, fov, aperture) in [
        (0.0f32, 2.0f32, 30.0f32, 0.0f32),
        (0.25, 3.0, 40.0, 0.0),
        (0.5, 4.0, 50.0, 0.0),
        (0.75, 5.0, 50.0, 0.1),
        (1.0, 6.0, 50.0, 0.2),
    ] {
        let c = snap.camera.at(t);
        assert!(
            (c.focus_distance - focus).abs() < 1e-5,
            "focus at {t}: {}",
            c.focus_distance
        );
        let want = (0.5 * fov.to_radians()).tan();
        assert!((c.tan_half_fov - want).abs() < 1e-5, "fov at {t}");
        assert!(
            (c.aperture - aperture).abs() < 1e-6,
            "aperture at {t}: {}",
            c.aperture
        );
    }
    // A lens keyed open during the shutter blurs what a pinhole keeps sharp.
    let pinhole = crate::util::render(&mut scene(&text("")), 0).0;
    let mut opened = scene(&text(
        "aperture: (keys: [(time: 0, value: 0.3)]), focus_distance: (keys: [(time: 0, value: 1.5)])",
    ));
    let blurred = crate::util::render(&mut opened, 0).0;
    let differ = pinhole
        .pixels
        .iter()
        .zip(&blurred.pixels)
        .filter(|(a, b)| (**a - **b).abs().max_element() > 0.02)
        .count();
    assert!(differ > 20, "{differ} pixels changed");
    // Keys out of range are load errors naming the key.
    let bad = text("fov: (keys: [(time: 0, value: 180)])");
    assert_eq!(
        load_error(&bad),
        "test.ron: camera: motion.fov.keys[0].value: must be > 0 and < 180 degrees, got 180"
    );
}
