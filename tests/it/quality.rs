//! Image quality against measurements: light through glass (shadow rays filtered by
//! transparent surfaces).

use std::f32::consts::PI;

use kinescope::math::Vec3A;

use crate::util::{make, project, render, scene};

/// The floor's radiance right under a ball of material `m` (its fields; `None`: no
/// ball), lit from straight above by `light`, with no ambient light.
fn under_ball(light: &str, m: Option<&str>) -> Vec3A {
    let materials = match m {
        Some(m) => format!(r#"(name: "grey", diffuse: Rgb(0.5, 0.5, 0.5)), (name: "ball", {m})"#),
        None => r#"(name: "grey", diffuse: Rgb(0.5, 0.5, 0.5))"#.to_string(),
    };
    let ball = if m.is_some() {
        r#", (name: "ball", shape: Sphere(radius: 0.5), material: "ball", transform: (translate: (0, 1.5, 0)))"#
    } else {
        ""
    };
    let mut s = scene(&make(
        "width: 64, height: 48, samples: 4, ambient: (0, 0, 0)",
        "position: (0, 3, 6), look_at: (0, 0, 0), fov: 50",
        &materials,
        light,
        &format!(r#"(name: "floor", shape: Plane(), material: "grey"){ball}"#),
    ));
    let (film, _) = render(&mut s, 0);
    let (x, y) = project(&s, Vec3A::ZERO);
    film.get(x, y)
}

const POINT: &str = "Point(position: (0, 4, 0), intensity: 16)";
const CLEAR: &str = "diffuse: Rgb(0, 0, 0), transparency: 1.0, ior: 1.5";

/// Normal-incidence Fresnel reflectance of glass of index 1.5.
const R0: f32 = 0.04;

#[test]
fn floor_under_clear_glass_keeps_the_fresnel_transmittance_squared() {
    let free = under_ball(POINT, None);
    // 0.5 / π * 16 / 4², straight down.
    let direct = 0.5 / PI;
    // (the pixel holding the point is centred a little off it)
    assert!(
        (free.x - direct).abs() < 1e-2 * direct,
        "{free:?} vs {direct}"
    );
    let glass = under_ball(POINT, Some(CLEAR));
    let expect = (1.0 - R0) * (1.0 - R0);
    for c in glass.to_array() {
        let kept = c / direct;
        assert!(
            (kept - expect).abs() < 0.02 * expect,
            "kept {kept} of the light, want {expect}"
        );
    }
}

#[test]
fn coloured_glass_tints_its_shadow_once_per_interface() {
    let tint = Vec3A::new(1.0, 0.5, 0.25);
    let glass = under_ball(POINT, Some(&format!("{CLEAR}, tint: (1.0, 0.5, 0.25)")));
    let direct = 0.5 / PI;
    let expect = tint * tint * ((1.0 - R0) * (1.0 - R0) * direct);
    for k in 0..3 {
        assert!(
            (glass[k] - expect[k]).abs() < 0.02 * expect[k],
            "channel {k}: {glass:?} vs {expect:?}"
        );
    }
}

#[test]
fn opaque_shadow_switch_and_partial_transparency() {
    let blocked = under_ball(POINT, Some(&format!("{CLEAR}, shadow: Opaque")));
    assert_eq!(blocked, Vec3A::ZERO);
    // Half transparent: each interface keeps half of (1 - R0).
    let half = under_ball(
        POINT,
        Some("diffuse: Rgb(0.2, 0.2, 0.2), transparency: 0.5"),
    );
    let expect = 0.25 * (1.0 - R0) * (1.0 - R0) * 0.5 / PI;
    assert!(
        (half.x - expect).abs() < 0.02 * expect,
        "{half:?} vs {expect}"
    );
    // An opaque ball still casts a black shadow.
    assert_eq!(
        under_ball(POINT, Some("diffuse: Rgb(0.5, 0.5, 0.5)")),
        Vec3A::ZERO
    );
}

#[test]
fn area_light_shadow_rays_pass_glass_too() {
    // A small ceiling light sampled 16 times per point: the beam path, which must leave
    // the glass out of its blockers and attenuate the rays crossing it.
    let light = "Rect(position: (0, 4, 0), size: (0.2, 0.2), intensity: 16, samples: 16)";
    let free = under_ball(light, None);
    let glass = under_ball(light, Some(CLEAR));
    let kept = glass.x / free.x;
    let expect = (1.0 - R0) * (1.0 - R0);
    assert!(
        (kept - expect).abs() < 0.02 * expect,
        "kept {kept}, want {expect}"
    );
    let opaque = under_ball(light, Some(&format!("{CLEAR}, shadow: Opaque")));
    assert_eq!(opaque, Vec3A::ZERO);
}

/// Columns of row `y` brighter than half of `level`: the width of a lit disc there.
fn lit_width(film: &kinescope::film::Film, y: u32, level: f32) -> u32 {
    (0..film.width)
        .filter(|&x| film.get(x, y).x > 0.5 * level)
        .count() as u32
}

#[test]
fn orthographic_camera_keeps_sizes_whatever_the_distance() {
    // Two glowing balls of radius 0.5, one near and one far, seen by a camera 8 units
    // tall on an image 160 x 80: both are 0.5 / 8 * 80 * 2 = 10 pixels across.
    let text = |projection: &str| {
        make(
            "width: 160, height: 80, samples: 16, background: (0, 0, 0)",
            &format!("position: (0, 0, 10), look_at: (0, 0, 0), {projection}"),
            r#"(name: "glow", diffuse: Rgb(0, 0, 0), emission: (1, 1, 1))"#,
            "",
            r#"(name: "near", shape: Sphere(radius: 0.5), material: "glow", transform: (translate: (-4, 0, 8))),
               (name: "far", shape: Sphere(radius: 0.5), material: "glow", transform: (translate: (4, 0, -40)))"#,
        )
    };
    let mut s = scene(&text("projection: Orthographic(height: 8.0)"));
    let (film, _) = render(&mut s, 0);
    let row = 40;
    let near = (0..80).filter(|&x| film.get(x, row).x > 0.5).count();
    let far = (80..160).filter(|&x| film.get(x, row).x > 0.5).count();
    assert_eq!((near, far), (10, 10));
    // Centred where the parallel projection puts them: x = -4 at column 40, 4 at 120.
    assert!(film.get(40, row).x > 0.99 && film.get(120, row).x > 0.99);
    // A perspective camera at the same place shows the far ball 50 units away a few
    // pixels wide.
    let mut p = scene(&text("fov: 60"));
    let (persp, _) = render(&mut p, 0);
    assert!(lit_width(&persp, 40, 1.0) < 4);
    // Projection is the inverse of the ray mapping.
    let cam = s.camera().camera(160, 80).at(0.0);
    assert_eq!(
        cam.project(Vec3A::new(-4.0, 0.0, 8.0))
            .map(|f| (f * 160.0).x),
        Some(40.0)
    );
}

#[test]
fn panoramic_camera_sees_every_direction_where_equirectangular_maps_it() {
    // Glowing balls right (+x), left, behind, above and ahead of a camera at the origin
    // looking along -z: on a 2:1 panorama they sit at longitudes 90°, -90°, ±180°, the
    // top row and the centre.
    let mut s = scene(&make(
        "width: 128, height: 64, samples: 4, background: (0, 0, 0)",
        "position: (0, 0, 0), look_at: (0, 0, -1), projection: Panoramic",
        r#"(name: "red", diffuse: Rgb(0, 0, 0), emission: (1, 0, 0)),
           (name: "green", diffuse: Rgb(0, 0, 0), emission: (0, 1, 0)),
           (name: "blue", diffuse: Rgb(0, 0, 0), emission: (0, 0, 1))"#,
        "",
        r#"(name: "right", shape: Sphere(radius: 1), material: "red", transform: (translate: (10, 0, 0))),
           (name: "left", shape: Sphere(radius: 1), material: "green", transform: (translate: (-10, 0, 0))),
           (name: "behind", shape: Sphere(radius: 1), material: "blue", transform: (translate: (0, 0, 10))),
           (name: "ahead", shape: Sphere(radius: 1), material: "red", transform: (translate: (0, 0, -10))),
           (name: "above", shape: Sphere(radius: 1), material: "green", transform: (translate: (0, 10, 0)))"#,
    ));
    let (film, _) = render(&mut s, 0);
    let at = |x: u32, y: u32| film.get(x, y);
    assert_eq!(at(96, 32), Vec3A::new(1.0, 0.0, 0.0), "right at 90°");
    assert_eq!(at(32, 32), Vec3A::new(0.0, 1.0, 0.0), "left at -90°");
    assert_eq!(at(64, 32), Vec3A::new(1.0, 0.0, 0.0), "ahead at the centre");
    assert_eq!(
        at(0, 32),
        Vec3A::new(0.0, 0.0, 1.0),
        "behind at the left edge"
    );
    assert_eq!(
        at(127, 32),
        Vec3A::new(0.0, 0.0, 1.0),
        "and at the right edge"
    );
    assert_eq!(
        at(17, 0),
        Vec3A::new(0.0, 1.0, 0.0),
        "above along the top row"
    );
    assert_eq!(at(80, 32), Vec3A::ZERO, "nothing at 45°");
    // A ball of angular radius asin(1/10) spans 2 * 5.74° of longitude: 4.1 pixels.
    let red = (64..128).filter(|&x| at(x, 32).x > 0.5 && x > 80).count();
    assert_eq!(red, 4);
    // Projection is the inverse of the ray mapping.
    let cam = s.camera().camera(128, 64).at(0.0);
    let f = cam.project(Vec3A::new(10.0, 0.0, 0.0)).unwrap();
    assert!(
        (f.x - 0.75).abs() < 1e-6 && (f.y - 0.5).abs() < 1e-6,
        "{f:?}"
    );
}

#[test]
fn lens_needs_the_perspective_projection() {
    let e = crate::util::load_error(&make(
        "",
        "projection: Panoramic, aperture: 0.1",
        "",
        "",
        "",
    ));
    assert!(
        e.ends_with(
            "camera: aperture: a thin lens needs the Perspective projection (set aperture to 0)"
        ),
        "{e}"
    );
    let e = crate::util::load_error(&make(
        "",
        "projection: Orthographic(height: 0.0)",
        "",
        "",
        "",
    ));
    assert!(e.contains("projection.height"), "{e}");
}

/// The image of a step edge through `filter`: a glowing half-plane x < 0 seen by an
/// orthographic camera at one scene unit per pixel, the edge on the border between
/// columns 7 and 8 of a 16-pixel row.
fn step_edge(filter: &str, spp: u32) -> Vec<f32> {
    let mut s = scene(&make(
        &format!("width: 16, height: 2, samples: {spp}, background: (0, 0, 0), filter: {filter}"),
        "position: (0, 0, 10), look_at: (0, 0, 0), projection: Orthographic(height: 2.0)",
        r#"(name: "glow", diffuse: Rgb(0, 0, 0), emission: (1, 1, 1))"#,
        "",
        r#"(name: "half", shape: Box(min: (-100, -100, -1), max: (0, 100, 0)), material: "glow")"#,
    ));
    let (film, _) = render(&mut s, 0);
    (0..16).map(|x| film.get(x, 0).x).collect()
}

/// The step convolved with the 1D filter `f` at column `c`: the share of the filter's
/// weight left of the edge, by a fine midpoint sum.
fn convolved(f: &kinescope::sampling::filter::PixelFilter, c: u32) -> f32 {
    let centre = c as f64 - 8.0 + 0.5;
    let r = f.radius() as f64;
    let n = 100_000;
    let (mut left, mut all) = (0.0, 0.0);
    for k in 0..n {
        let u = -r + (k as f64 + 0.5) * 2.0 * r / n as f64;
        let v = f64::from(f.eval(u as f32));
        all += v;
        if centre + u < 0.0 {
            left += v;
        }
    }
    (left / all).max(0.0) as f32
}

#[test]
fn a_step_edge_is_the_analytic_convolution_of_the_step_with_each_filter() {
    use kinescope::sampling::filter::PixelFilter;
    let cases = [
        ("Box", PixelFilter::Box),
        ("Triangle()", PixelFilter::Triangle { radius: 1.0 }),
        (
            "Gaussian(radius: 2.0, alpha: 1.0)",
            PixelFilter::Gaussian {
                radius: 2.0,
                alpha: 1.0,
            },
        ),
        (
            "Mitchell()",
            PixelFilter::Mitchell {
                radius: 2.0,
                b: 1.0 / 3.0,
                c: 1.0 / 3.0,
            },
        ),
        (
            "BlackmanHarris(radius: 3.0)",
            PixelFilter::BlackmanHarris { radius: 3.0 },
        ),
    ];
    for (text, filter) in cases {
        let image = step_edge(text, 4096);
        for (c, &got) in image.iter().enumerate() {
            let want = convolved(&filter, c as u32);
            assert!(
                (got - want).abs() < 0.005,
                "{text}: column {c} is {got}, the convolution {want}\n{image:?}"
            );
        }
        // Wider filters reach further: the box keeps the edge inside one pixel border.
        let spread = image.iter().filter(|&&v| v > 0.002 && v < 0.998).count();
        let radius = filter.radius();
        assert!(
            spread as f32 <= 2.0 * radius + 1.0,
            "{text}: {spread} columns in the ramp"
        );
    }
    // Mitchell's negative lobe overshoots next to the edge, on the bright side.
    assert!(step_edge("Mitchell()", 4096)[6] > 1.0);
}

#[test]
fn filtered_frames_are_bit_identical_across_threads_and_passes() {
    let text = kinescope::scene::SHOWCASE.replace("render: (", "render: (filter: Gaussian(), ");
    assert_ne!(text, kinescope::scene::SHOWCASE);
    let job = |n| {
        kinescope::Job::new()
            .size(48, 27)
            .spp(4)
            .threads(std::num::NonZeroUsize::new(n).unwrap())
            .unwrap()
    };
    let (a, _) = crate::util::render_job(&mut scene(&text), &job(1), 0);
    let (b, _) = crate::util::render_job(&mut scene(&text), &job(2), 0);
    assert!(a == b, "filtered films differ across thread counts");
    let (boxed, _) = crate::util::render_job(&mut scene(kinescope::scene::SHOWCASE), &job(2), 0);
    assert!(a != boxed, "the filter changes the image");
}

#[test]
fn the_indirect_clamp_caps_what_reflections_bring_back() {
    // A rough mirror floor under a tiny, very bright glowing ball out of view: the
    // reflection rays that find the ball are fireflies.
    let text = |clamp: &str| {
        make(
            &format!("width: 32, height: 16, samples: 4, background: (0, 0, 0){clamp}"),
            "position: (0, 1, 6), look_at: (0, 0, 0), fov: 30",
            r#"(name: "rough", diffuse: Rgb(0, 0, 0), mirror: (1, 1, 1), roughness: 0.4),
               (name: "glow", diffuse: Rgb(0, 0, 0), emission: (100, 50, 25))"#,
            "",
            r#"(name: "floor", shape: Plane(), material: "rough"),
               (name: "sun", shape: Sphere(radius: 0.3), material: "glow", transform: (translate: (0, 3, -6)))"#,
        )
    };
    let brightest = |text: &str| {
        let (film, _) = render(&mut scene(text), 0);
        film.pixels
            .iter()
            .map(|p| p.max_element())
            .fold(0.0f32, f32::max)
    };
    let free = brightest(&text(""));
    assert!(
        free > 10.0,
        "without a clamp some pixel sees the ball: {free}"
    );
    let capped = brightest(&text(", clamp_indirect: 1.0"));
    assert!(capped <= 1.0 + 1e-6 && capped > 0.2, "{capped}");
    // Off (0) is the same as leaving it out.
    assert_eq!(brightest(&text(", clamp_indirect: 0.0")), free);
}

/// The mean and the farthest-from-0.5 pixel over a ball of material `m` in a white
/// furnace (background 0.5, no lights, no ambient): a surface that neither absorbs nor
/// emits must vanish into it.
fn furnace(m: &str, spp: u32, depth: Option<u32>) -> (f32, f32) {
    let depth = depth.map_or(String::new(), |d| format!(", max_depth: {d}"));
    let mut s = scene(&make(
        &format!("width: 40, height: 40, samples: {spp}, background: (0.5, 0.5, 0.5){depth}"),
        "position: (0, 0, 4), look_at: (0, 0, 0), fov: 35",
        &format!(r#"(name: "ball", diffuse: Rgb(0, 0, 0), {m})"#),
        "",
        r#"(name: "ball", shape: Sphere(radius: 1), material: "ball")"#,
    ));
    let (film, _) = render(&mut s, 0);
    let cam = s.camera().camera(40, 40).at(0.0);
    // Pixels whose whole square lies inside the ball's outline (its silhouette circle
    // seen from 4 units: angular radius asin(1/4)).
    let half = (0.25f32).asin().tan() / cam.tan_half_fov * 20.0 - 1.5;
    let (mut sum, mut n, mut worst) = (0.0, 0, 0.5f32);
    for y in 0..40 {
        for x in 0..40 {
            let (dx, dy) = (x as f32 + 0.5 - 20.0, y as f32 + 0.5 - 20.0);
            if (dx * dx + dy * dy).sqrt() < half {
                let v = film.get(x, y).x;
                sum += v;
                n += 1;
                if (v - 0.5).abs() > (worst - 0.5).abs() {
                    worst = v;
                }
            }
        }
    }
    (sum / n as f32, worst)
}

#[test]
fn rough_glass_and_metal_vanish_in_a_white_furnace() {
    for roughness in [0.0, 0.1, 0.2, 0.3, 0.5] {
        for m in [
            format!("transparency: 1.0, ior: 1.5, roughness: {roughness}"),
            format!("mirror: (1, 1, 1), roughness: {roughness}"),
        ] {
            let (mean, worst) = furnace(&m, 256, None);
            eprintln!("{m}: mean {mean}, worst {worst}");
            assert!((mean - 0.5).abs() < 0.01, "{m}: mean {mean}");
            assert!((worst - 0.5).abs() < 0.025, "{m}: worst pixel {worst}");
        }
    }
}

/// A 160 x 90 image of `entities` lit by ambient light alone (radiance = albedo), with
/// `settings` added to the render block, seen from `camera`; the material "checker"
/// has white and black squares of side 1, and `materials` adds others.
fn checker_floor(
    settings: &str,
    camera: &str,
    materials: &str,
    entities: &str,
) -> kinescope::film::Film {
    let mut s = scene(&make(
        &format!("width: 160, height: 90, ambient: (1, 1, 1), background: (0, 0, 0), {settings}"),
        camera,
        &format!(
            r#"(name: "checker", diffuse: Checker(even: (1, 1, 1), odd: (0, 0, 0), size: 1.0)){materials}"#
        ),
        "",
        entities,
    ));
    render(&mut s, 0).0
}

/// Root-mean-square difference of two films' red channels over rows `rows`.
fn rms(a: &kinescope::film::Film, b: &kinescope::film::Film, rows: std::ops::Range<u32>) -> f32 {
    let mut sum = 0.0;
    let n = rows.len() as f32 * a.width as f32;
    for y in rows {
        for x in 0..a.width {
            let d = a.get(x, y).x - b.get(x, y).x;
            sum += d * d;
        }
    }
    (sum / n).sqrt()
}

const LOW: &str = "position: (0, 1, 0), look_at: (0, 0.75, -10), fov: 40";
const FLOOR: &str = r#"(name: "floor", shape: Plane(), material: "checker")"#;

#[test]
fn a_checker_floor_fades_to_the_horizon_at_one_sample_per_pixel() {
    // The reference: 1024 point samples per pixel. The horizon is at row 41.
    let reference = checker_floor("samples: 1024, filter_textures: false", LOW, "", FLOOR);
    let point = checker_floor("samples: 1, filter_textures: false", LOW, "", FLOOR);
    let filtered = checker_floor("samples: 1", LOW, "", FLOOR);
    let (far, near) = (41..65, 65..90);
    let (e_point, e_filtered) = (
        rms(&point, &reference, far.clone()),
        rms(&filtered, &reference, far),
    );
    assert!(
        e_filtered * 4.0 <= e_point,
        "far half: {e_filtered} filtered, {e_point} point sampled"
    );
    // Near, the squares stay as sharp as the reference's: each edge across a row is at
    // most one grey pixel wide, and the near half is no further from the reference.
    assert!(rms(&filtered, &reference, near.clone()) <= rms(&point, &reference, near));
    for y in [75, 85] {
        let grey = |f: &kinescope::film::Film| {
            (0..160)
                .filter(|&x| (0.05..0.95).contains(&f.get(x, y).x))
                .count()
        };
        let edges = (1..160)
            .filter(|&x| (reference.get(x, y).x > 0.5) != (reference.get(x - 1, y).x > 0.5))
            .count();
        assert!(grey(&filtered) <= grey(&reference) + edges, "row {y}");
        assert!(edges >= 3, "row {y} crosses squares: {edges}");
    }
}

#[test]
fn a_flat_mirror_carries_the_pixel_footprint_unchanged() {
    // A mirror floor at y = 0 reflecting a checker ceiling at y = 2 shows what a camera
    // sees of a checker floor at y = -2 (the ceiling's mirror image), footprints and all.
    let mirrored = |settings: &str| {
        checker_floor(
            settings,
            LOW,
            r#", (name: "mirror", diffuse: Rgb(0, 0, 0), mirror: (1, 1, 1))"#,
            r#"(name: "mirror", shape: Plane(), material: "mirror"),
               (name: "ceiling", shape: Plane(normal: (0, -1, 0)), material: "checker", transform: (translate: (0, 2, 0)))"#,
        )
    };
    let direct = checker_floor(
        "samples: 1",
        LOW,
        "",
        r#"(name: "below", shape: Plane(normal: (0, -1, 0)), material: "checker", transform: (translate: (0, -2, 0)))"#,
    );
    let e = rms(&mirrored("samples: 1"), &direct, 47..90);
    assert!(e < 0.01, "{e}");
    // Without the footprint both alias, differently.
    let point = rms(
        &mirrored("samples: 1, filter_textures: false"),
        &direct,
        47..90,
    );
    assert!(point > 10.0 * e.max(1e-3), "{point} vs {e}");
}

#[test]
fn clear_glass_of_index_one_carries_the_footprint_unchanged() {
    let through = checker_floor(
        "samples: 1",
        LOW,
        r#", (name: "pane", diffuse: Rgb(0, 0, 0), transparency: 1.0, ior: 1.0)"#,
        &format!(
            r#"{FLOOR}, (name: "pane", shape: Plane(), material: "pane", transform: (translate: (0, 0.5, 0)))"#
        ),
    );
    let direct = checker_floor("samples: 1", LOW, "", FLOOR);
    let e = rms(&through, &direct, 47..90);
    assert!(e < 0.01, "{e}");
}

/// A rough mirror floor under a square ceiling lamp, seen at `spp`: the lamp as a light
/// (`lamp`), or as a glowing slab the reflected rays alone can find (`!lamp`).
fn rough_mirror(lamp: bool, spp: u32) -> kinescope::film::Film {
    let (lights, glow) = if lamp {
        (
            "Rect(position: (0, 3, 0), size: (1, 1), intensity: 10, samples: 16)",
            "",
        )
    } else {
        (
            "",
            r#", (name: "slab", shape: Box(min: (-0.5, 3.0, -0.5), max: (0.5, 3.0001, 0.5)), material: "glow")"#,
        )
    };
    let mut s = scene(&make(
        &format!("width: 48, height: 32, samples: {spp}, background: (0, 0, 0)"),
        "position: (0, 1.5, 5), look_at: (0, 0, 0), fov: 40",
        r#"(name: "rough", diffuse: Rgb(0, 0, 0), mirror: (1, 1, 1), roughness: 0.3),
           (name: "glow", diffuse: Rgb(0, 0, 0), emission: (10, 10, 10))"#,
        lights,
        &format!(r#"(name: "floor", shape: Plane(), material: "rough"){glow}"#),
    ));
    render(&mut s, 0).0
}

#[test]
fn light_samples_and_reflected_rays_share_a_rough_mirror_highlight() {
    let mean = |f: &kinescope::film::Film| {
        f.pixels.iter().map(|p| p.x).sum::<f32>() / f.pixels.len() as f32
    };
    let truth = rough_mirror(false, 2048);
    let mis = rough_mirror(true, 2048);
    // The same light arrives whichever way it is found.
    assert!(
        (mean(&mis) - mean(&truth)).abs() < 0.02 * mean(&truth),
        "{} vs {}",
        mean(&mis),
        mean(&truth)
    );
    // With few samples, the lamp's light samples take the fireflies out.
    let noise =
        |f: &kinescope::film::Film, reference: &kinescope::film::Film| rms(f, reference, 0..32);
    let (with_mis, without) = (
        noise(&rough_mirror(true, 16), &mis),
        noise(&rough_mirror(false, 16), &truth),
    );
    assert!(
        with_mis * 10.0 < without,
        "noise {with_mis} with light samples, {without} without"
    );
}

#[test]
fn boxes_and_meshes_filter_shadows_as_spheres_do() {
    // A glass cube between the light and the floor, as a box and as a closed mesh of
    // twelve triangles: the light crosses two faces at normal incidence.
    let cube_mesh = r#"Mesh(positions: [(-0.5, 1, -0.5), (0.5, 1, -0.5), (0.5, 2, -0.5), (-0.5, 2, -0.5),
        (-0.5, 1, 0.5), (0.5, 1, 0.5), (0.5, 2, 0.5), (-0.5, 2, 0.5)],
        triangles: [(0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7), (0, 1, 5), (0, 5, 4),
                    (3, 7, 6), (3, 6, 2), (0, 4, 7), (0, 7, 3), (1, 2, 6), (1, 6, 5)])"#;
    for shape in ["Box(min: (-0.5, 1, -0.5), max: (0.5, 2, 0.5))", cube_mesh] {
        let mut s = scene(&make(
            "width: 64, height: 48, samples: 4, ambient: (0, 0, 0)",
            "position: (0, 3, 6), look_at: (0, 0, 0), fov: 50",
            &format!(r#"(name: "grey", diffuse: Rgb(0.5, 0.5, 0.5)), (name: "glass", {CLEAR})"#),
            POINT,
            &format!(
                r#"(name: "floor", shape: Plane(), material: "grey"), (name: "cube", shape: {shape}, material: "glass")"#
            ),
        ));
        let (film, _) = render(&mut s, 0);
        let (x, y) = project(&s, Vec3A::ZERO);
        let kept = film.get(x, y).x / (0.5 / PI);
        let expect = (1.0 - R0) * (1.0 - R0);
        assert!(
            (kept - expect).abs() < 0.02 * expect,
            "{shape}: kept {kept}, want {expect}"
        );
    }
}

#[test]
fn orthographic_and_panoramic_cameras_blur_with_motion_over_the_shutter() {
    // A glowing ball moving 2 units along x while the shutter is open (velocity 2 units/s
    // for a whole second): seen orthographically at 10 pixels a unit, its row is lit over
    // its diameter plus the 20 pixels of travel, the middle fully and the ends by half.
    let text = |camera: &str| {
        make(
            "width: 80, height: 40, samples: 64, fps: 1, background: (0, 0, 0)",
            &format!(
                "position: (0, 0, 10), look_at: (0, 0, 0), {camera}, shutter: (open: 0, close: 1)"
            ),
            r#"(name: "glow", diffuse: Rgb(0, 0, 0), emission: (1, 1, 1))"#,
            "",
            r#"(name: "ball", shape: Sphere(radius: 0.5), material: "glow", transform: (translate: (-1, 0, 0)), motion: (velocity: (2, 0, 0)))"#,
        )
    };
    let (film, _) = render(
        &mut scene(&text("projection: Orthographic(height: 4.0)")),
        0,
    );
    let row: Vec<f32> = (0..80).map(|x| film.get(x, 20).x).collect();
    let lit = row.iter().filter(|&&v| v > 0.01).count();
    assert!((29..=31).contains(&lit), "{lit} pixels lit: {row:?}");
    // The ball covers the path's middle while its centre is within half a unit of it:
    // half of the shutter.
    assert!((row[40] - 0.5).abs() < 0.05, "{}", row[40]);
    // A still ball stays sharp: the blur comes from the shutter, not the projection.
    let still = text("projection: Orthographic(height: 4.0)")
        .replace("velocity: (2, 0, 0)", "velocity: (0, 0, 0)");
    let (sharp, _) = render(&mut scene(&still), 0);
    assert_eq!((0..80).filter(|&x| sharp.get(x, 20).x > 0.01).count(), 10);
    // The panorama smears it along the longitude it sweeps (from -5.7° to +5.7° about
    // the view direction: a few pixels either side of the centre), the still one not.
    let (pano, _) = render(&mut scene(&text("projection: Panoramic")), 0);
    let (pano_still, _) = render(
        &mut scene(&still.replace(
            "projection: Orthographic(height: 4.0)",
            "projection: Panoramic",
        )),
        0,
    );
    let width = |f: &kinescope::film::Film| (0..80).filter(|&x| f.get(x, 20).x > 0.01).count();
    assert!(
        width(&pano) > width(&pano_still) + 1,
        "{} vs {}",
        width(&pano),
        width(&pano_still)
    );
}

#[test]
fn a_rough_mirror_reflects_a_distant_light_by_its_ggx_lobe() {
    // A white rough mirror seen straight down under a sun straight down: the camera
    // sees the lobe's peak, tint × E × D(n) / 4 with D(n) = 1 / (π alpha²), alpha =
    // roughness² (the reflected rays themselves find only the black sky).
    for roughness in [0.3f32, 0.5, 0.7] {
        let text = make(
            "width: 8, height: 8, samples: 4",
            "position: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), projection: Orthographic(height: 1)",
            &format!(
                "(name: \"m\", diffuse: Rgb(0, 0, 0), mirror: (1, 1, 1), roughness: {roughness})"
            ),
            "Directional(direction: (0, -1, 0), intensity: 0.5)",
            "(name: \"floor\", shape: Plane(), material: \"m\")",
        );
        let (film, _) = render(&mut scene(&text), 0);
        let got = crate::util::mean(&film, 0, 0, 8, 8).x;
        let alpha = roughness * roughness;
        let want = 0.5 / (4.0 * PI * alpha * alpha);
        assert!(
            (got - want).abs() < 1e-3 * want,
            "roughness {roughness}: {got} vs {want}"
        );
    }
}

#[test]
fn a_spot_light_fills_its_cone_and_fades_between_inner_and_outer() {
    // A spot 2 units above a white floor, pointing down, full within 20°, nothing past
    // 40°; an orthographic camera looks straight down at 8 pixels per unit.
    let text = make(
        "width: 64, height: 64, samples: 64",
        "position: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), projection: Orthographic(height: 8)",
        "(name: \"white\", diffuse: Rgb(1, 1, 1))",
        "Spot(position: (0, 2, 0), direction: (0, -1, 0), outer: 40.0, inner: 20.0, intensity: 8.0)",
        "(name: \"floor\", shape: Plane(), material: \"white\")",
    );
    let (film, _) = render(&mut scene(&text), 0);
    let (cos_outer, cos_inner) = (40f32.to_radians().cos(), 20f32.to_radians().cos());
    for px in [32u32, 34, 36, 38, 40, 42, 44] {
        // The pixel's centre on the floor, and the radiance there: rho / pi × I cos θ /
        // d² × the falloff.
        let x = (px as f32 + 0.5) / 8.0 - 4.0;
        let d2 = 4.0 + x * x;
        let c = 2.0 / d2.sqrt();
        let falloff = kinescope::shading::light::spot_falloff(c, cos_outer, cos_inner);
        let want = 8.0 * c / d2 * falloff / PI;
        let got = crate::util::mean(&film, px, 31, px + 1, 33).x;
        assert!(
            (got - want).abs() <= 0.03 * want.max(0.05),
            "x = {x} (cos {c}): {got} vs {want}"
        );
        if c >= cos_inner {
            assert!(falloff == 1.0);
        }
    }
    // Past the edge of the cone (40° at x = 1.68), nothing.
    assert_eq!(crate::util::mean(&film, 46, 31, 64, 33).x, 0.0);
}
