//! Tiny renders that measure real properties against analytic values.

use std::f32::consts::PI;

use kinescope::math::Vec3A;

use crate::util::{lum, make, mean, project, render, scene};

#[test]
fn lit_sphere_centre_matches_lambert_and_corner_is_background() {
    // Albedo 0.5 (BRDF 0.5 / π), point light of intensity 16 at the camera, 4 units from
    // the nearest point of the sphere: radiance 0.5 / π * 16 / 4² at the centre.
    let mut s = scene(&make(
        "width: 33, height: 33, samples: 16, background: (0.1, 0.2, 0.3)",
        "position: (0, 0, 5), look_at: (0, 0, 0), fov: 30",
        r#"(name: "grey", diffuse: Rgb(0.5, 0.5, 0.5))"#,
        "Point(position: (0, 0, 5), intensity: 16)",
        r#"(name: "ball", shape: Sphere(radius: 1), material: "grey")"#,
    ));
    let (film, stats) = render(&mut s, 0);
    let c = film.get(16, 16);
    for ch in c.to_array() {
        assert!((ch - 0.5 / PI).abs() < 0.002, "centre {c:?}");
    }
    assert!(
        (film.get(0, 0) - Vec3A::new(0.1, 0.2, 0.3))
            .abs()
            .max_element()
            < 1e-6
    );
    assert_eq!(stats.camera, 33 * 33 * 16);
    assert_eq!(stats.non_finite, 0);
    // Off-centre the radiance follows cos / d²: check a pixel against the analytic value
    // at its centre ray.
    let cam = s
        .camera()
        .camera(s.settings().width, s.settings().height)
        .base;
    let ray = cam.generate_ray(
        kinescope::math::Vec2::new(24.5 / 33.0, 16.5 / 33.0),
        Default::default(),
        0.0,
    );
    let t = kinescope::geometry::sphere::intersect(ray.origin, ray.dir, 1.0, f32::INFINITY)
        .unwrap()
        .t;
    let p = ray.at(t);
    let to_light = Vec3A::new(0., 0., 5.) - p;
    let expect =
        0.5 / PI * 16.0 * p.normalize().dot(to_light.normalize()) / to_light.length_squared();
    let got = film.get(24, 16).x;
    assert!(
        (got - expect).abs() < 0.02 * expect,
        "got {got}, expected {expect}"
    );
}

fn shadow_scene(light: &str) -> kinescope::Stage {
    scene(&make(
        "width: 64, height: 48, samples: 4, ambient: (0.1, 0.1, 0.1)",
        "position: (0, 3, 6), look_at: (0, 0, 0), fov: 50",
        r#"(name: "grey", diffuse: Rgb(0.5, 0.5, 0.5))"#,
        light,
        r#"(name: "floor", shape: Plane(), material: "grey"),
           (name: "ball", shape: Sphere(radius: 0.5), material: "grey", transform: (translate: (0, 1.5, 0)))"#,
    ))
}

#[test]
fn shadow_under_sphere_is_ambient_only_and_lit_floor_matches_analytic() {
    let mut s = shadow_scene("Point(position: (0, 4, 0), intensity: 16)");
    let (film, stats) = render(&mut s, 0);
    assert!(stats.shadow > 0);
    // Directly under the ball: umbra, only ambient * albedo = 0.05.
    let (x, y) = project(&s, Vec3A::ZERO);
    let c = film.get(x, y);
    assert!((c.x - 0.05).abs() < 1e-4, "umbra {c:?}");
    // At (2, 0, 0): 0.05 + 0.5 / π * 16 * cos / d² with d² = 20, cos = 4 / sqrt(20).
    let (x, y) = project(&s, Vec3A::new(2.0, 0.0, 0.0));
    let expect = 0.05 + 0.5 / PI * 16.0 * (4.0 / 20f32.sqrt()) / 20.0;
    let lit = film.get(x, y);
    assert!(
        (lit.x - expect).abs() < 0.02 * expect,
        "lit {lit:?} vs {expect}"
    );
    assert!(
        lum(lit) > 2.5 * lum(c),
        "lit region brighter than the umbra"
    );
}

#[test]
fn directional_light_shadow_falls_along_its_direction() {
    // Light travelling straight down: the shadow is directly below the ball.
    let mut s = shadow_scene("Directional(direction: (0, -1, 0), intensity: 1)");
    let (film, _) = render(&mut s, 0);
    let (x, y) = project(&s, Vec3A::ZERO);
    assert!((film.get(x, y).x - 0.05).abs() < 1e-4);
    let (x, y) = project(&s, Vec3A::new(1.5, 0.0, 0.0));
    assert!(
        (film.get(x, y).x - (0.05 + 0.5 / PI)).abs() < 1e-3,
        "{:?}",
        film.get(x, y)
    );
}

#[test]
fn mirror_shows_the_colour_of_what_it_faces() {
    // A mirror ball facing the camera reflects the red emitter behind the camera.
    let mut s = scene(&make(
        "width: 33, height: 33, samples: 4",
        "position: (0, 0, 5), look_at: (0, 0, 0), fov: 30",
        r#"(name: "mirror", diffuse: Rgb(0, 0, 0), mirror: (0.9, 0.9, 0.9)),
           (name: "red", diffuse: Rgb(0, 0, 0), emission: (1, 0, 0))"#,
        "",
        r#"(name: "ball", shape: Sphere(radius: 1), material: "mirror"),
           (name: "behind camera", shape: Sphere(radius: 3), material: "red", transform: (translate: (0, 0, 12)))"#,
    ));
    let (film, stats) = render(&mut s, 0);
    let c = film.get(16, 16);
    assert!(
        (c.x - 0.9).abs() < 1e-3 && c.y == 0.0 && c.z == 0.0,
        "{c:?}"
    );
    assert!(stats.reflection > 0);
    // Without the mirror term the ball is black.
    let mut s2 = scene(&make(
        "width: 33, height: 33, samples: 4",
        "position: (0, 0, 5), look_at: (0, 0, 0), fov: 30",
        r#"(name: "black", diffuse: Rgb(0, 0, 0)), (name: "red", diffuse: Rgb(0, 0, 0), emission: (1, 0, 0))"#,
        "",
        r#"(name: "ball", shape: Sphere(radius: 1), material: "black"),
           (name: "behind camera", shape: Sphere(radius: 3), material: "red", transform: (translate: (0, 0, 12)))"#,
    ));
    assert_eq!(render(&mut s2, 0).0.get(16, 16), Vec3A::ZERO);
}

#[test]
fn glass_sphere_flips_the_image_behind_it() {
    // Red above the axis, blue below, far behind a glass ball: a ball lens inverts the
    // image, so the upper half of the ball shows blue and the lower half red.
    let mut s = scene(&make(
        "width: 33, height: 33, samples: 4",
        "position: (0, 0, 6), look_at: (0, 0, 0), fov: 30",
        r#"(name: "glass", diffuse: Rgb(0, 0, 0), transparency: 1, ior: 1.5),
           (name: "red", diffuse: Rgb(0, 0, 0), emission: (1, 0, 0)),
           (name: "blue", diffuse: Rgb(0, 0, 0), emission: (0, 0, 1))"#,
        "",
        r#"(name: "ball", shape: Sphere(radius: 1), material: "glass"),
           (name: "top", shape: Box(min: (-8, 0.2, -6.1), max: (8, 8, -6)), material: "red"),
           (name: "bottom", shape: Box(min: (-8, -8, -6.1), max: (8, -0.2, -6)), material: "blue")"#,
    ));
    let (film, stats) = render(&mut s, 0);
    assert!(stats.refraction > 0);
    let upper_ball = film.get(16, 11);
    let lower_ball = film.get(16, 21);
    let above = film.get(16, 1);
    let below = film.get(16, 31);
    assert!(
        upper_ball.z > 0.5 && upper_ball.z > 5.0 * upper_ball.x,
        "upper half {upper_ball:?}"
    );
    assert!(
        lower_ball.x > 0.5 && lower_ball.x > 5.0 * lower_ball.z,
        "lower half {lower_ball:?}"
    );
    assert!(
        above.x > 0.99 && above.z == 0.0,
        "direct view above {above:?}"
    );
    assert!(
        below.z > 0.99 && below.x == 0.0,
        "direct view below {below:?}"
    );
}

#[test]
fn total_internal_reflection_keeps_light_inside_dense_medium() {
    // Looking out of a glass slab at grazing angles, Fresnel is 1: nothing of the
    // emitter outside the slab reaches the eye through the top face.
    use kinescope::shading::material::{fresnel_dielectric, refract};
    let critical = (1.0f32 / 1.5).asin();
    let cos_below = (critical - 0.01).cos();
    let cos_beyond = (critical + 0.01).cos();
    assert!(fresnel_dielectric(cos_below, 1.0 / 1.5) < 1.0);
    assert_eq!(fresnel_dielectric(cos_beyond, 1.0 / 1.5), 1.0);
    let n = Vec3A::Y;
    let wo = |c: f32| Vec3A::new((1.0 - c * c).sqrt(), c, 0.0);
    assert!(refract(wo(cos_beyond), n, 1.0 / 1.5).is_none());
    // Snell: sin_t = sin_i / eta.
    let t = refract(wo(0.8), n, 1.5).unwrap();
    assert!((t.length() - 1.0).abs() < 1e-5);
    assert!((t.x.abs() - 0.6 / 1.5).abs() < 1e-5, "{t:?}");
    // Normal incidence: ((n - 1) / (n + 1))² = 0.04.
    assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
}

#[test]
fn ray_tree_stops_at_max_depth_and_min_weight() {
    // Two facing mirrors: the ray count is bounded by max_depth.
    let text = |depth: u32, min_weight: f32| {
        make(
            &format!(
                "width: 8, height: 8, samples: 1, max_depth: {depth}, min_weight: {min_weight}"
            ),
            "position: (0, 0, 0), look_at: (0, 0, -1), fov: 10",
            r#"(name: "m", diffuse: Rgb(0, 0, 0), mirror: (0.5, 0.5, 0.5))"#,
            "",
            r#"(name: "a", shape: Plane(normal: (0, 0, 1)), material: "m", transform: (translate: (0, 0, -1))),
               (name: "b", shape: Plane(normal: (0, 0, 1)), material: "m", transform: (translate: (0, 0, 1)))"#,
        )
    };
    let (_, st) = render(&mut scene(&text(5, 0.0)), 0);
    assert_eq!(st.reflection, 64 * 5);
    // Weight halves per bounce: 0.5^k >= 0.1 for k <= 3.
    let (_, st) = render(&mut scene(&text(20, 0.1)), 0);
    assert_eq!(st.reflection, 64 * 3);
    let (_, st) = render(&mut scene(&text(0, 0.0)), 0);
    assert_eq!(st.reflection, 0);
}

#[test]
fn moving_sphere_is_sharp_at_the_frame_time_with_a_closed_shutter() {
    // Velocity 1 unit/s, 24 fps, shutter open = close: frame 24 shows it moved by 1.
    let text = make(
        "width: 64, height: 32, samples: 4, fps: 24",
        "position: (0, 0, 10), look_at: (0, 0, 0), fov: 30, shutter: (open: 0, close: 0)",
        r#"(name: "white", diffuse: Rgb(0, 0, 0), emission: (1, 1, 1))"#,
        "",
        r#"(name: "ball", shape: Sphere(radius: 0.5), material: "white", motion: (velocity: (1, 0, 0)))"#,
    );
    let mut s = scene(&text);
    let centroid = |film: &kinescope::film::Film| {
        let (mut sx, mut sw) = (0.0, 0.0);
        for y in 0..film.height {
            for x in 0..film.width {
                let w = film.get(x, y).x;
                sx += w * (x as f32 + 0.5);
                sw += w;
            }
        }
        sx / sw
    };
    let (f0, _) = render(&mut s, 0);
    let (f24, _) = render(&mut s, 24);
    let px_per_unit = 32.0 / (2.0 * 10.0 * 15f32.to_radians().tan());
    assert!(
        (centroid(&f24) - centroid(&f0) - px_per_unit).abs() < 0.1,
        "{} {}",
        centroid(&f0),
        centroid(&f24)
    );
    // Sharp: every pixel far inside the disk is fully covered.
    assert_eq!(mean(&f0, 31, 15, 33, 17), Vec3A::ONE);
}
