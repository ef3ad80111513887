//! User systems and entities spawned in code: the schedule's order and times, a
//! particle system checked against the closed-form fall, motion blur from the velocity
//! a system writes, errors naming the system, and bad spawns.

use std::sync::{Arc, Mutex};

use kinescope::ecs::components::{Motion, Shape, Transform};
use kinescope::math::{Vec3, Vec3A};
use kinescope::{EntitySpec, FrameTime, Job, SystemOrder};

use crate::util::{make, render_job, scene, sphere_of};

fn base() -> String {
    make(
        "width: 16, height: 12, samples: 4, fps: 10, frames: (start: 0, end: 10)",
        "position: (0, 1, 8), look_at: (0, 1, 0), shutter: (open: 0, close: 0.5)",
        r#"(name: "red", diffuse: Rgb(0.8, 0.1, 0.1))"#,
        "Directional(direction: (0, -1, -1))",
        r#"(name: "floor", shape: Plane())"#,
    )
}

/// A falling body's own component: its state at time `t`.
#[derive(Clone, Copy)]
struct Body {
    p: Vec3,
    v: Vec3,
}

#[test]
fn systems_run_in_schedule_order_with_the_frames_times() {
    let mut stage = scene(&base());
    let log: Arc<Mutex<Vec<(&'static str, FrameTime)>>> = Arc::default();
    for (name, order) in [
        ("after", SystemOrder::AfterFrame),
        ("before", SystemOrder::BeforeAnimate),
        ("between", SystemOrder::AfterAnimate),
        ("before too", SystemOrder::BeforeAnimate),
    ] {
        let log = log.clone();
        stage.add_system(name, order, move |_, t| {
            log.lock().unwrap().push((name, *t));
            Ok(())
        });
    }
    let snap = stage.snapshot(3).unwrap();
    let log = log.lock().unwrap();
    let names: Vec<_> = log.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["before", "before too", "between", "after"]);
    for (_, t) in log.iter() {
        assert_eq!(
            (t.frame, t.fps, t.open, t.close),
            (3, 10.0, snap.time_open, snap.time_close)
        );
    }
    assert!((snap.time_open - 0.3).abs() < 1e-6 && (snap.time_close - 0.35).abs() < 1e-6);
}

#[test]
fn a_system_drives_spawned_bodies_and_the_blur_follows_its_velocities() {
    let mut stage = scene(&base());
    let red = stage.material("red").unwrap();
    assert_eq!(stage.material("nope"), None);
    const G: f32 = 9.81;
    let starts: Vec<(Vec3, Vec3)> = (0..50)
        .map(|i| {
            let i = i as f32;
            (
                Vec3::new(i * 0.1 - 2.5, 20.0 + i * 0.05, -i * 0.02),
                Vec3::new(0.3, 1.0 + 0.1 * i, 0.0),
            )
        })
        .collect();
    for (i, &(p, v)) in starts.iter().enumerate() {
        let e = stage
            .spawn(
                EntitySpec::new(format!("body[{i}]"), Shape::Sphere { radius: 0.1 })
                    .with_transform(Transform {
                        translation: p,
                        ..Transform::default()
                    })
                    .with_material(red)
                    .with_motion(Motion::linear(v)),
            )
            .unwrap();
        stage.world_mut().insert_one(e, Body { p, v }).unwrap();
    }
    assert_eq!(stage.summary().entities, 51);
    assert_eq!(stage.entity("body[7]"), stage.entity_at(8));
    // Exact ballistic steps from time 0 to each shutter opening.
    stage.add_system("fall", SystemOrder::BeforeAnimate, |world, time| {
        for (t, m, b) in world.query_mut::<(&mut Transform, &mut Motion, &Body)>() {
            let s = time.open;
            let v = b.v - Vec3::Y * G * s;
            let p = b.p + b.v * s - Vec3::Y * (0.5 * G * s * s);
            m.velocity = v;
            t.translation = p - v * s;
        }
        Ok(())
    });
    for frame in [0u32, 4, 9] {
        let snap = stage.snapshot(frame).unwrap();
        let (t0, t1) = (snap.time_open, snap.time_close);
        for (i, &(p0, v0)) in starts.iter().enumerate() {
            let pl = sphere_of(&snap, i as u32 + 2);
            assert!(pl.is_moving());
            let v = v0 - Vec3::Y * G * t0;
            let at_open = p0 + v0 * t0 - Vec3::Y * (0.5 * G * t0 * t0);
            for t in [t0, 0.5 * (t0 + t1), t1] {
                let want = Vec3A::from(at_open + v * (t - t0));
                let got = pl.world_from_object(t).translation;
                assert!(
                    got.abs_diff_eq(want, 2e-4),
                    "frame {frame} body {i} t {t}: {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn frames_with_a_system_are_the_same_bits_on_one_thread_and_two() {
    let build = || {
        let mut stage = scene(&base());
        stage
            .spawn(EntitySpec::new("ball", Shape::Sphere { radius: 0.6 }))
            .unwrap();
        stage.add_system("sweep", SystemOrder::BeforeAnimate, |world, time| {
            for (t, m) in world.query_mut::<(&mut Transform, &mut Motion)>() {
                m.velocity = Vec3::new(40.0, 0.0, 0.0);
                t.translation = Vec3::new(-1.0 + time.open, 1.0, 0.0) - m.velocity * time.open;
            }
            Ok(())
        });
        stage
    };
    // A spawned entity without motion has no Motion component to write: give it one.
    let mut films = Vec::new();
    for threads in [1usize, 2] {
        let mut stage = build();
        let ball = stage.entity("ball").unwrap();
        stage
            .world_mut()
            .insert_one(ball, Motion::default())
            .unwrap();
        let job = Job::new()
            .threads(std::num::NonZeroUsize::new(threads).unwrap())
            .unwrap();
        films.push(render_job(&mut stage, &job, 2).0);
    }
    assert_eq!(films[0].pixels, films[1].pixels);
    // The ball moves 40 units/s over a 0.05 s shutter: its blur differs from a still
    // ball's where the shutter opened.
    let mut still = scene(&base());
    still
        .spawn(
            EntitySpec::new("ball", Shape::Sphere { radius: 0.6 }).with_transform(Transform {
                translation: Vec3::new(-0.8, 1.0, 0.0),
                ..Transform::default()
            }),
        )
        .unwrap();
    let sharp = render_job(&mut still, &Job::new(), 2).0;
    let changed = films[0]
        .pixels
        .iter()
        .zip(&sharp.pixels)
        .filter(|(a, b)| (**a - **b).abs().max_element() > 0.02)
        .count();
    assert!(changed > 4, "{changed} pixels differ");
}

#[test]
fn a_failing_system_stops_the_frame_naming_itself() {
    let mut stage = scene(&base());
    stage.add_system("fuel", SystemOrder::AfterAnimate, |_, t| {
        if t.frame >= 2 {
            return Err(format!("empty at {} s", t.open).into());
        }
        Ok(())
    });
    assert!(stage.snapshot(1).is_ok());
    assert_eq!(
        stage.snapshot(2).unwrap_err().to_string(),
        r#"test.ron: system "fuel" at frame 2: empty at 0.2 s"#
    );
}

#[test]
fn bad_spawns_are_refused_naming_the_entity() {
    let mut stage = scene(&base());
    let err =
        |stage: &mut kinescope::Stage, spec: EntitySpec| stage.spawn(spec).unwrap_err().to_string();
    let sphere = |name: &str| EntitySpec::new(name, Shape::Sphere { radius: 1.0 });
    assert_eq!(
        err(&mut stage, sphere("a").with_material(9)),
        r#"test.ron: entity "a": material: no material 9 (the stage has 2)"#
    );
    assert_eq!(
        err(&mut stage, sphere("b").with_parent(5)),
        r#"test.ron: entity "b": parent: no entity 5 (the stage has 1)"#
    );
    assert_eq!(
        err(
            &mut stage,
            EntitySpec::new("c", Shape::Sphere { radius: -1.0 })
        ),
        r#"test.ron: entity "c": shape: has no finite extent: Sphere { radius: -1.0 }"#
    );
    let far = sphere("d").with_transform(Transform {
        translation: Vec3::new(f32::NAN, 0.0, 0.0),
        ..Transform::default()
    });
    assert!(err(&mut stage, far).starts_with(r#"test.ron: entity "d": transform: must be finite"#));
    assert_eq!(stage.summary().entities, 1, "nothing was spawned");
    // A child spawned under a spawned parent follows it.
    let parent = sphere("p").with_motion(Motion::linear(Vec3::new(1.0, 0.0, 0.0)));
    stage.spawn(parent).unwrap();
    stage
        .spawn(sphere("child").with_parent(1).with_transform(Transform {
            translation: Vec3::new(0.0, 2.0, 0.0),
            ..Transform::default()
        }))
        .unwrap();
    let snap = stage.snapshot(5).unwrap();
    let child = sphere_of(&snap, 3).world_from_object(0.5).translation;
    assert!(
        child.abs_diff_eq(Vec3A::new(0.5, 2.0, 0.0), 1e-5),
        "{child}"
    );
}

/// The bench's sphere field, spawned entity by entity, is the scene its format values
/// describe: the same entities, names and frames.
#[test]
fn the_streamed_sphere_field_is_the_scene_its_description_loads() {
    use kinescope::scene::procedural::{moving_spheres, moving_spheres_desc};
    let n = 300;
    let mut streamed = moving_spheres(n, 32, 18, 1).unwrap();
    let mut loaded = kinescope::scene::load_desc(
        moving_spheres_desc(n, 32, 18, 1),
        std::path::Path::new("spheres_300.ron"),
    )
    .unwrap();
    assert_eq!(streamed.summary(), loaded.summary());
    for i in [0, 1, 150, n] {
        let name = |s: &kinescope::Stage| {
            s.world()
                .get::<&kinescope::ecs::components::Name>(s.entity_at(i).unwrap())
                .unwrap()
                .0
                .clone()
        };
        assert_eq!(name(&streamed), name(&loaded));
    }
    let job = Job::new();
    let (a, _) = render_job(&mut streamed, &job, 0);
    let (b, _) = render_job(&mut loaded, &job, 0);
    assert!(a.pixels == b.pixels, "the frames differ");
    assert!(a.pixels.iter().any(|p| p.x > 0.0));
}

/// Loads a scene whose entity `j` (after a group `rig` at 0) is of kind `kind(j)`:
/// 0 a fixed sphere, 1 a moving sphere, 2 a plane, 3 a sphere under `rig`; sphere `j`
/// has radius `0.1 + 0.001 j` and material `j % 2`. Checks that the snapshot holds each
/// entity once with its own shape, material and object id (its scene place), whatever
/// archetypes the kinds fall into and however they interleave.
fn check_extract(n: usize, kind: impl Fn(usize) -> usize) {
    let mut entities = vec![r#"(name: "rig", transform: (translate: (0, 5, 0)))"#.to_string()];
    for j in 1..=n {
        let at = format!("transform: (translate: ({}, 0, -20))", j as f32 * 3.0);
        let ball = format!(
            "shape: Sphere(radius: {}), material: \"m{}\"",
            0.1 + 0.001 * j as f32,
            j % 2
        );
        entities.push(match kind(j) {
            0 => format!("(name: \"e{j}\", {ball}, {at})"),
            1 => format!("(name: \"e{j}\", {ball}, {at}, motion: (velocity: (0, 1, 0)))"),
            2 => format!(
                "(name: \"e{j}\", shape: Plane(), material: \"m{}\", {at})",
                j % 2
            ),
            _ => format!("(name: \"e{j}\", {ball}, {at}, parent: \"rig\")"),
        });
    }
    let text = make(
        "width: 8, height: 6, samples: 1",
        "position: (0, 1, 8), look_at: (0, 1, 0), shutter: (open: 0, close: 0.5)",
        r#"(name: "m0", diffuse: Rgb(0.8, 0.1, 0.1)), (name: "m1", diffuse: Rgb(0.1, 0.8, 0.1))"#,
        "",
        &entities.join(",\n"),
    );
    let mut stage = scene(&text);
    let m = [stage.material("m0").unwrap(), stage.material("m1").unwrap()];
    assert_ne!(m[0], m[1]);
    let snap = stage.snapshot(0).unwrap();
    let g = &snap.geometry;
    let mut spheres: Vec<u32> = g.spheres.iter().map(|s| s.object).collect();
    for s in &g.spheres {
        let j = s.object - 1;
        assert!(
            (s.shape - (0.1 + 0.001 * j as f32)).abs() < 1e-6,
            "e{j}: radius {}",
            s.shape
        );
        assert_eq!(s.material, m[j as usize % 2], "e{j}");
    }
    spheres.sort_unstable();
    let want: Vec<u32> = (1..=n)
        .filter(|&j| kind(j) != 2)
        .map(|j| j as u32 + 1)
        .collect();
    assert_eq!(spheres, want);
    // Planes in scene order, each with its own material.
    let planes: Vec<u32> = g.planes.iter().map(|p| p.object).collect();
    let want: Vec<u32> = (1..=n)
        .filter(|&j| kind(j) == 2)
        .map(|j| j as u32 + 1)
        .collect();
    assert_eq!(planes, want);
    for p in &g.planes {
        assert_eq!(p.material, m[(p.object as usize - 1) % 2]);
    }
}

#[test]
fn extract_takes_every_entity_once_in_scene_order_however_archetypes_interleave() {
    // One archetype with planes among the spheres (runs split by the planes).
    check_extract(40, |j| if j % 7 == 3 { 2 } else { 0 });
    // Archetypes one after another (two runs).
    check_extract(40, |j| if j <= 20 { 0 } else { 1 });
    // Every kind interleaved: a run per entity, more than the runs looked up by search.
    check_extract(120, |j| j % 4);
    // Interleaved a few times only.
    check_extract(60, |j| (j / 15) % 4);
}
