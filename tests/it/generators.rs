//! Generators: arrays and scatters expand into named copies, deterministically by seed.

use kinescope::math::Vec3A;

use crate::util::{load_error, scene};

fn with(materials: &str, entities: &str) -> String {
    format!(
        "Scene(version: 1, render: (width: 8, height: 8, samples: 1), materials: [{materials}], entities: [{entities}])"
    )
}

fn centres(text: &str) -> Vec<(u32, Vec3A, f32, u32)> {
    let snap = scene(text).snapshot(0).unwrap();
    let mut v: Vec<_> = snap
        .geometry
        .spheres
        .iter()
        .map(|s| {
            let m = s.placement.world_from_object(0.0);
            (
                s.object,
                m.transform_point3a(Vec3A::ZERO),
                m.matrix3.x_axis.length() * s.shape,
                s.material,
            )
        })
        .collect();
    v.sort_by_key(|c| c.0);
    v
}

#[test]
fn an_array_steps_its_copies() {
    let text = with(
        "",
        r#"(name: "post", shape: Sphere(radius: 0.1), transform: (translate: (1, 0, 0)), array: (count: 5, step: (0, 0, -2)))"#,
    );
    let c = centres(&text);
    assert_eq!(c.len(), 5);
    for (i, (object, p, _, _)) in c.iter().enumerate() {
        assert_eq!(*object, i as u32 + 1);
        assert!(
            (*p - Vec3A::new(1.0, 0.0, -2.0 * i as f32)).length() < 1e-6,
            "{i}: {p}"
        );
    }
}

#[test]
fn a_scatter_is_the_same_for_the_same_seed_and_stays_in_its_box() {
    let field = |seed: u64| {
        with(
            r#"(name: "a", diffuse: Rgb(1, 0, 0)), (name: "b", diffuse: Rgb(0, 1, 0))"#,
            &format!(
                r#"(name: "pebble", shape: Sphere(radius: 0.2), array: None,
                    scatter: (count: 10000, min: (-50, 0, -50), max: (50, 1, 50), seed: {seed},
                              rotate: (0, 180, 0), scale: (0.5, 2.0), materials: ["a", "b"]))"#
            ),
        )
    };
    let a = centres(&field(7));
    assert_eq!(a.len(), 10000);
    assert_eq!(a, centres(&field(7)), "the same seed, the same field");
    assert_ne!(a, centres(&field(8)));
    let mut materials = [0usize; 3];
    let (mut sx, mut sy) = (0.0f64, 0.0f64);
    for (_, p, r, m) in &a {
        assert!(
            p.x >= -50.0 && p.x <= 50.0 && p.y >= 0.0 && p.y <= 1.0 && p.z >= -50.0 && p.z <= 50.0
        );
        assert!((0.1 - 1e-6..=0.4 + 1e-6).contains(r), "radius {r}");
        materials[*m as usize] += 1;
        sx += p.x as f64;
        sy += p.y as f64;
    }
    // Uniform: means near the box's centre, both materials used about equally.
    assert!(
        (sx / 1e4).abs() < 1.5 && (sy / 1e4 - 0.5).abs() < 0.02,
        "{sx} {sy}"
    );
    assert!(materials[1].abs_diff(materials[2]) < 400, "{materials:?}");
}

#[test]
fn generated_names_are_in_messages() {
    let text = with(
        "",
        r#"(name: "rock", shape: Sphere(), scatter: (count: 3, min: (0, 0, 0), max: (1, 1, 1), materials: ["basalt"]))"#,
    );
    assert_eq!(
        load_error(&text),
        r#"test.ron: entity "rock[0]": material: no material named "basalt" (defined: none)"#
    );
    let text = with("", r#"(name: "rock", shape: Sphere(), array: (count: 0))"#);
    assert_eq!(
        load_error(&text),
        r#"test.ron: entity "rock": array.count: must be in 1..=2097152, got 0"#
    );
    let text = with(
        "",
        r#"(name: "a", shape: Sphere(), array: (count: 2000000)), (name: "b", shape: Sphere(), array: (count: 200000))"#,
    );
    assert_eq!(
        load_error(&text),
        r#"test.ron: entity "b": array.count: the scene's generators make more than 2097152 entities together"#
    );
    // The counts are all checked before any copy is made: the second generator's count
    // is the error, though the first's step (checked as it is expanded) is bad too.
    let text = with(
        "",
        r#"(name: "a", shape: Sphere(), array: (count: 2000000, step: (NaN, 0, 0))), (name: "b", shape: Sphere(), array: (count: 200000))"#,
    );
    assert_eq!(
        load_error(&text),
        r#"test.ron: entity "b": array.count: the scene's generators make more than 2097152 entities together"#
    );
    // Children may name a copy as their parent.
    let text = with(
        "",
        r#"(name: "pole", array: (count: 3, step: (2, 0, 0))), (name: "lamp", parent: "pole[2]", shape: Sphere(radius: 0.1), transform: (translate: (0, 3, 0)))"#,
    );
    let c = centres(&text);
    assert!(
        (c[0].1 - Vec3A::new(4.0, 3.0, 0.0)).length() < 1e-6,
        "{:?}",
        c[0]
    );
}
