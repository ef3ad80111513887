//! Keyed material, light and shutter values: each at and between its keys, measured in
//! the frame snapshot and in rendered pixels; errors for keys that cannot apply.

use kinescope::math::{Vec2, Vec3A};
use kinescope::shading::{Light, Texture};

use crate::util::{load_error, make, mean, render, scene};

/// Tolerance for values interpolated in f32.
fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 * b.abs().max(1.0)
}

#[test]
fn material_values_are_their_keys_at_the_shutter_midpoint() {
    let text = make(
        "width: 4, height: 4, samples: 1, fps: 2, frames: (start: 0, end: 8)",
        // Shutter 0..0.5 of a frame: frame f's midpoint is (f + 0.25) / 2 seconds.
        "position: (0, 0, 5), look_at: (0, 0, 0)",
        r#"(name: "m", diffuse: Rgb(0.5, 0.5, 0.5), mirror: (0.1, 0.1, 0.1), animate: (
              diffuse: (keys: [(time: 0.125, value: (0, 0, 0)), (time: 2.125, value: (1, 0.5, 0.25))]),
              mirror: (keys: [(time: 0.125, value: (0, 0, 0)), (time: 1.125, value: (0.8, 0.4, 0.2))]),
              emission: (keys: [(time: 1.125, value: (4, 2, 1))]),
              specular: (keys: [(time: 0.125, value: 0), (time: 1.125, value: 2)]),
              roughness: (keys: [(time: 0.125, value: 0), (time: 1.125, value: 0.5)]),
              transparency: (keys: [(time: 0.625, value: 1), (time: 1.125, value: 0)]),
              ior: (keys: [(time: 0.125, value: 1.0), (time: 1.125, value: 2.0)]),
            )),
            (name: "scroll", diffuse: Image(path: "scenes/assets/bricks.png"), bump: Normal(path: "scenes/assets/bricks_normal.png"),
             animate: (texture_offset: (keys: [(time: 0.125, value: (0, 0)), (time: 1.125, value: (1, -2))])))"#,
        "",
        r#"(name: "a", shape: Sphere(radius: 1), material: "m"), (name: "b", shape: Sphere(radius: 1), material: "scroll")"#,
    );
    let mut s = scene(&text);
    // Frames 0, 1, 2 and 4 are at 0.125, 0.625, 1.125 and 2.125 s.
    for (frame, u) in [(0u32, 0.0f32), (1, 0.5), (2, 1.0), (4, 2.0)] {
        let snap = s.snapshot(frame).unwrap();
        let (m, scroll) = (&snap.materials[1], &snap.materials[2]);
        let Texture::Constant(d) = m.diffuse else {
            panic!("diffuse {:?}", m.diffuse)
        };
        let du = (u / 2.0).min(1.0);
        assert!(
            d.abs_diff_eq(Vec3A::new(1.0, 0.5, 0.25) * du, 1e-6),
            "{frame}: {d}"
        );
        let s1 = u.min(1.0);
        assert!(m.mirror.abs_diff_eq(Vec3A::new(0.8, 0.4, 0.2) * s1, 1e-6));
        assert_eq!(m.emission, Vec3A::new(4.0, 2.0, 1.0), "a single key holds");
        assert!(close(m.specular, 2.0 * s1) && close(m.roughness, 0.5 * s1));
        assert!(close(m.ior, 1.0 + s1), "{frame}: {}", m.ior);
        let clear = if u <= 0.5 { 1.0 } else { 1.0 - (u - 0.5) * 2.0 };
        assert!(
            close(m.transparency, clear.max(0.0)),
            "{frame}: {}",
            m.transparency
        );
        // The scrolling offset moves both of the material's images.
        let want = Vec2::new(1.0, -2.0) * s1;
        let Texture::Image(map) = &scroll.diffuse else {
            panic!()
        };
        assert!(
            map.offset.abs_diff_eq(want, 1e-6),
            "{frame}: {}",
            map.offset
        );
        let Some(kinescope::shading::Bump::Normal { map, .. }) = &scroll.bump else {
            panic!()
        };
        assert!(map.offset.abs_diff_eq(want, 1e-6));
    }
}

#[test]
fn a_keyed_emission_is_what_the_camera_sees() {
    // An emitting black sphere filling the view, nothing else: each pixel is the emission.
    let text = make(
        "width: 6, height: 6, samples: 2, fps: 1, frames: (start: 0, end: 3), ambient: (0, 0, 0)",
        "position: (0, 0, 3), look_at: (0, 0, 0), fov: 10, shutter: (open: 0, close: 0)",
        r#"(name: "glow", diffuse: Rgb(0, 0, 0), animate: (emission: (keys: [(time: 0, value: (1, 0, 0)), (time: 2, value: (0, 0, 3))], interpolation: Smooth)))"#,
        "",
        r#"(name: "ball", shape: Sphere(radius: 1), material: "glow")"#,
    );
    let mut s = scene(&text);
    for (frame, want) in [
        (0, Vec3A::new(1.0, 0.0, 0.0)),
        // Smooth with zero end tangents: half way at the midpoint.
        (1, Vec3A::new(0.5, 0.0, 1.5)),
        (2, Vec3A::new(0.0, 0.0, 3.0)),
    ] {
        let film = render(&mut s, frame).0;
        let got = mean(&film, 0, 0, 6, 6);
        assert!(got.abs_diff_eq(want, 1e-5), "frame {frame}: {got}");
    }
}

#[test]
fn keyed_light_intensity_and_colour_light_the_floor_by_the_keys() {
    // A white floor seen straight down, under a point light 2 above its centre:
    // L = (0.8 / π) · I / 2² at the centre.
    let text = |lights: &str, entities: &str| {
        make(
            "width: 5, height: 5, samples: 1, fps: 1, frames: (start: 0, end: 3), ambient: (0, 0, 0)",
            "position: (0, 6, 0), look_at: (0, 0, 0), up: (0, 0, -1), fov: 1, shutter: (open: 0, close: 0)",
            r#"(name: "white", diffuse: Rgb(0.8, 0.8, 0.8))"#,
            lights,
            &format!(r#"(name: "floor", shape: Plane(), material: "white"){entities}"#),
        )
    };
    let expect = |i: Vec3A| i * (0.8 / std::f32::consts::PI / 4.0);
    let listed = text(
        "Point(position: (0, 2, 0), intensity: 5, animate: (intensity: (keys: [(time: 0, value: 4), (time: 2, value: 12)])))",
        "",
    );
    let carried = text(
        "",
        r#", (name: "lamp", light: Point(intensity: 8, animate: (color: (keys: [(time: 0, value: (1, 0, 0)), (time: 2, value: (0, 1, 1))]))), transform: (translate: (0, 2, 0)))"#,
    );
    for (frame, listed_i, carried_i) in [
        (0u32, Vec3A::splat(4.0), Vec3A::new(8.0, 0.0, 0.0)),
        (1, Vec3A::splat(8.0), Vec3A::new(4.0, 4.0, 4.0)),
        (2, Vec3A::splat(12.0), Vec3A::new(0.0, 8.0, 8.0)),
    ] {
        for (text, i) in [(&listed, listed_i), (&carried, carried_i)] {
            let film = render(&mut scene(text), frame).0;
            let got = film.get(2, 2);
            let want = expect(i);
            assert!(
                (got - want).abs().max_element() < 2e-4 * want.max_element(),
                "frame {frame}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn an_area_lights_surface_glows_with_its_keyed_intensity() {
    let text = make(
        "fps: 1, frames: (start: 0, end: 3)",
        "position: (0, 1, 5), look_at: (0, 0, 0), shutter: (open: 0, close: 0)",
        "",
        "Rect(position: (0, 3, 0), size: (2, 1), color: (1, 0.5, 0.5), intensity: 1, animate: (intensity: (keys: [(time: 0, value: 2), (time: 2, value: 6)])))",
        r#"(name: "bulb", light: Sphere(radius: 0.5, animate: (color: (keys: [(time: 0, value: (0, 1, 0))]))), transform: (translate: (2, 2, 0)))"#,
    );
    let mut s = scene(&text);
    let snap = s.snapshot(1).unwrap();
    let Light::Rect {
        radiance,
        radiance_area,
        ..
    } = snap.lights[0].light
    else {
        panic!()
    };
    let want = Vec3A::new(4.0, 2.0, 2.0);
    assert!(radiance.abs_diff_eq(want, 1e-5), "{radiance}");
    assert!(
        radiance_area.abs_diff_eq(want * 2.0, 1e-4),
        "{radiance_area}"
    );
    let Light::Sphere { radiance: bulb, .. } = snap.lights[1].light else {
        panic!()
    };
    assert_eq!(bulb, Vec3A::new(0.0, 1.0, 0.0));
    // The visible surfaces' materials follow (they come after the authored ones).
    let glowing: Vec<Vec3A> = snap
        .materials
        .iter()
        .filter(|m| m.light.is_some())
        .map(|m| m.emission)
        .collect();
    assert_eq!(glowing.len(), 2);
    assert!(glowing[0].abs_diff_eq(want, 1e-5) && glowing[1] == bulb);
}

#[test]
fn a_keyed_shutter_opens_and_closes_by_its_keys() {
    let text = make(
        "fps: 10, frames: (start: 0, end: 20)",
        "position: (0, 1, 5), look_at: (0, 0, 0), shutter: (open: 0, close: 0.5), \
         motion: (shutter_close: (keys: [(time: 0, value: 0), (time: 1, value: 1)]), \
                  shutter_open: (keys: [(time: 1, value: 0), (time: 1.5, value: 0.8)]))",
        "",
        "",
        r#"(name: "ball", shape: Sphere(radius: 1))"#,
    );
    let mut s = scene(&text);
    // (frame, open, close) as fractions of the frame, keys evaluated at the frame start.
    for (frame, open, close) in [
        (0u32, 0.0f32, 0.0f32),
        (5, 0.0, 0.5),
        (10, 0.0, 1.0),
        // Open 0.8 after close 1.0 holds; between, a close before the open is the open.
        (15, 0.8, 1.0),
    ] {
        let snap = s.snapshot(frame).unwrap();
        let start = frame as f32 / 10.0;
        assert!(close_to(snap.time_open, start + open / 10.0), "{frame}");
        assert!(
            close_to(snap.time_close, start + close / 10.0),
            "{frame}: {}",
            snap.time_close
        );
    }
    fn close_to(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-6
    }
}

#[test]
fn keys_that_cannot_apply_are_load_errors_naming_the_field() {
    let with = |material: &str| {
        make(
            "",
            "position: (0, 1, 5), look_at: (0, 0, 0)",
            material,
            "",
            r#"(name: "ball", shape: Sphere(radius: 1))"#,
        )
    };
    assert_eq!(
        load_error(&with(
            r#"(name: "c", diffuse: Checker(even: (1, 1, 1), odd: (0, 0, 0)), animate: (diffuse: (keys: [(time: 0, value: (1, 0, 0))])))"#
        )),
        r#"test.ron: material "c": animate.diffuse: keys a constant colour: the material's `diffuse` must be `Rgb(..)`, not a texture"#
    );
    assert_eq!(
        load_error(&with(
            r#"(name: "p", animate: (texture_offset: (keys: [(time: 0, value: (1, 0))])))"#
        )),
        r#"test.ron: material "p": animate.texture_offset: moves the material's images, and it has none (an `Image` texture or a height or normal map)"#
    );
    assert_eq!(
        load_error(&with(
            r#"(name: "r", animate: (roughness: (keys: [(time: 0, value: 0.5), (time: 1, value: 1.5)])))"#
        )),
        r#"test.ron: material "r": animate.roughness.keys[1].value: must be in 0..=1, got 1.5"#
    );
    assert_eq!(
        load_error(&with(
            r#"(name: "m", animate: (mirror: (keys: [(time: 0, value: (0.5, 2, 0))])))"#
        )),
        r#"test.ron: material "m": animate.mirror.keys[0].value: components must be <= 1, got [0.5, 2.0, 0.0]"#
    );
    assert_eq!(
        load_error(&with(
            r#"(name: "e", animate: (emission: (keys: [(time: 1, value: (1, 1, 1)), (time: 1, value: (2, 2, 2))])))"#
        )),
        r#"test.ron: material "e": animate.emission.keys[1].time: key times must increase, got 1 after 1"#
    );
    assert_eq!(
        load_error(&with(r#"(name: "i", animate: (ior: (keys: [])))"#)),
        r#"test.ron: material "i": animate.ior: a track needs at least one key"#
    );
    let light = make(
        "",
        "position: (0, 1, 5), look_at: (0, 0, 0)",
        "",
        "Point(position: (0, 3, 0), animate: (intensity: (keys: [(time: 0, value: -1)])))",
        "",
    );
    assert_eq!(
        load_error(&light),
        "test.ron: light 0: animate.intensity.keys[0].value: must be >= 0, got -1"
    );
}
