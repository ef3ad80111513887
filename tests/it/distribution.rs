//! Distribution ray tracing effects measured against analytic expectations: motion blur
//! (translation, rotation, camera), depth of field, soft shadows, glossy reflection, and
//! noise falling with the sample count.

use kinescope::film::Film;
use kinescope::math::Vec3A;

use crate::util::{make, render, scene};

const EMIT: &str = r#"(name: "emit", diffuse: Rgb(0, 0, 0), emission: (1, 1, 1))"#;

/// The red channel averaged over `rows`, per column.
fn profile(film: &Film, rows: std::ops::Range<u32>) -> Vec<f32> {
    let n = rows.len() as f32;
    (0..film.width)
        .map(|x| rows.clone().map(|y| film.get(x, y).x).sum::<f32>() / n)
        .collect()
}

/// Positions where `v` first rises through and last falls through `level` (linear
/// interpolation), in pixel units from the left edge.
fn crossings(v: &[f32], level: f32) -> (f32, f32) {
    let centre = |i: usize| i as f32 + 0.5;
    let mut rise = None;
    let mut fall = None;
    for i in 1..v.len() {
        if rise.is_none() && v[i - 1] < level && v[i] >= level {
            rise = Some(centre(i - 1) + (level - v[i - 1]) / (v[i] - v[i - 1]));
        }
        if v[i - 1] >= level && v[i] < level {
            fall = Some(centre(i - 1) + (v[i - 1] - level) / (v[i - 1] - v[i]));
        }
    }
    (
        rise.expect("no rising edge"),
        fall.expect("no falling edge"),
    )
}

/// The smear of the ball (rows 10..22, which all have their half-maximum points at the
/// centre's start and end) is 3 units of travel long, within a pixel.
fn assert_smear_is_travel(film: &Film) {
    let rows = profile(film, 10..22);
    let plateau = rows[54..74].iter().sum::<f32>() / 20.0;
    let (a, b) = crossings(&rows, plateau / 2.0);
    let travel_px = 3.0 / units_per_pixel();
    assert!(
        ((b - a) - travel_px).abs() < 1.0,
        "smear {} px, expected {travel_px}",
        b - a
    );
}

fn sum(film: &Film) -> f64 {
    film.pixels.iter().map(|p| p.x as f64).sum()
}

/// Camera 20 units from the origin looking down -z with a 6° vertical field of view over
/// 32 rows: one pixel is `2 * 20 * tan(3°) / 32` scene units at the origin.
const FAR_CAMERA: &str = "position: (0, 0, 20), look_at: (0, 0, 0), fov: 6";
fn units_per_pixel() -> f32 {
    2.0 * 20.0 * 3f32.to_radians().tan() / 32.0
}

fn moving_ball(shutter: &str) -> kinescope::Stage {
    scene(&make(
        "width: 128, height: 32, samples: 256, fps: 1",
        &format!("{FAR_CAMERA}, shutter: {shutter}"),
        EMIT,
        "",
        r#"(name: "ball", shape: Sphere(radius: 0.5), material: "emit", transform: (translate: (-1.5, 0, 0)), motion: (velocity: (3, 0, 0)))"#,
    ))
}

#[test]
fn motion_blur_smear_matches_the_projected_travel() {
    // Shutter over the whole frame: the centre moves 3 units. Along the middle row the
    // coverage is a trapezoid whose half-maximum points are the centre's start and end,
    // so the half-maximum width is the travel.
    // Every row through the disk has its half-maximum points there, so rows are averaged
    // (less noise) and the plateau is the mean over the middle columns.
    let (blurred, _) = render(&mut moving_ball("(open: 0, close: 1)"), 0);
    let centre_row = profile(&blurred, 16..17);
    let plateau_centre = centre_row[54..74].iter().sum::<f32>() / 20.0;
    assert!(
        (plateau_centre - 1.0 / 3.0).abs() < 0.02,
        "plateau {plateau_centre}: a point is covered 2r/travel of the time"
    );
    assert_smear_is_travel(&blurred);

    // Shutter open = close: a sharp disk of the sphere's diameter, only edge pixels partial.
    let (sharp, _) = render(&mut moving_ball("(open: 0, close: 0)"), 0);
    let (a, b) = crossings(&profile(&sharp, 16..17), 0.5);
    let diameter_px = 1.0 / units_per_pixel();
    assert!(
        ((b - a) - diameter_px).abs() < 1.0,
        "disk {} px, expected {diameter_px}",
        b - a
    );
    let partial = (0..128)
        .filter(|&x| (0.02..0.98).contains(&sharp.get(x, 16).x))
        .count();
    assert!(
        partial <= 2,
        "{partial} partially covered pixels in a sharp row"
    );

    // Energy is conserved: blurring spreads the disk, it does not change its total.
    let (e_blur, e_sharp) = (sum(&blurred), sum(&sharp));
    assert!(
        (e_blur / e_sharp - 1.0).abs() < 0.02,
        "{e_blur} vs {e_sharp}"
    );
}

#[test]
fn a_panning_camera_blurs_a_static_object_by_its_travel() {
    let mut s = scene(&make(
        "width: 128, height: 32, samples: 256, fps: 1",
        &format!(
            "{FAR_CAMERA}, shutter: (open: 0, close: 1), motion: (position: (keys: [(time: 0, value: (-1.5, 0, 20)), (time: 1, value: (1.5, 0, 20))]), look_at: (keys: [(time: 0, value: (-1.5, 0, 0)), (time: 1, value: (1.5, 0, 0))]))"
        ),
        EMIT,
        "",
        r#"(name: "ball", shape: Sphere(radius: 0.5), material: "emit")"#,
    ));
    let (film, _) = render(&mut s, 0);
    assert_smear_is_travel(&film);
}

#[test]
fn a_spinning_bar_blurs_along_arcs_and_its_centre_stays_sharp() {
    // A 2 x 0.1 bar spinning a quarter turn about the view axis during the shutter.
    let mut s = scene(&make(
        "width: 65, height: 65, samples: 64, fps: 1",
        "position: (0, 0, 20), look_at: (0, 0, 0), fov: 8, shutter: (open: 0, close: 1)",
        EMIT,
        "",
        r#"(name: "bar", shape: Box(min: (-1, -0.05, -0.05), max: (1, 0.05, 0.05)), material: "emit", motion: (angular_velocity: (0, 0, 90)))"#,
    ));
    let (film, _) = render(&mut s, 0);
    let upp = 2.0 * 20.0 * 4f32.to_radians().tan() / 65.0;
    let at = |r: f32, deg: f32| {
        let (x, y) = (r * deg.to_radians().cos(), r * deg.to_radians().sin());
        film.get((32.5 + x / upp) as u32, (32.5 - y / upp) as u32).x
    };
    assert!(at(0.0, 0.0) > 0.99, "centre {}", at(0.0, 0.0));
    // Half-way along the swept arc at radius 0.8 the bar covers 2 atan(0.05 / 0.8) of
    // the 90° sweep.
    let expect = 2.0 * (0.05f32 / 0.8).atan() / std::f32::consts::FRAC_PI_2;
    let got = at(0.8, 45.0);
    assert!(
        (got - expect).abs() < 0.35 * expect,
        "arc {got} vs {expect}"
    );
    assert!(at(0.5, 30.0) > 0.0 && at(0.5, 60.0) > 0.0 && at(0.8, 20.0) < 0.5);
    // Outside the sweep and beyond the bar's end: nothing.
    assert_eq!(at(0.8, 135.0), 0.0);
    assert_eq!(at(1.3, 45.0), 0.0);
}

/// Diameter of the uniform disk with the same radial second moment as the image
/// (convolution adds second moments, so this measures blur without thresholds).
fn moment_diameter(film: &Film) -> f32 {
    let (mut w, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
    for y in 0..film.height {
        for x in 0..film.width {
            let v = film.get(x, y).x as f64;
            w += v;
            sx += v * (x as f64 + 0.5);
            sy += v * (y as f64 + 0.5);
        }
    }
    let (cx, cy) = (sx / w, sy / w);
    let mut m2 = 0.0f64;
    for y in 0..film.height {
        for x in 0..film.width {
            let v = film.get(x, y).x as f64;
            m2 += v * ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2));
        }
    }
    // Uniform disk of diameter D: E[r²] = D² / 8; pixels add 1/6 px² of their own.
    ((8.0 * (m2 / w - 1.0 / 6.0)).max(0.0)).sqrt() as f32
}

fn dof_scene(depth: f32) -> kinescope::Stage {
    // Thin lens of radius 0.25 focused at 10 units; a tiny emitter at `depth`.
    scene(&make(
        "width: 64, height: 64, samples: 256",
        "position: (0, 0, 0), look_at: (0, 0, -1), fov: 10, aperture: 0.25, focus_distance: 10",
        EMIT,
        "",
        &format!(
            r#"(name: "dot", shape: Sphere(radius: 0.02), material: "emit", transform: (translate: (0, 0, -{depth})))"#
        ),
    ))
}

#[test]
fn depth_of_field_circle_of_confusion_matches_the_thin_lens() {
    let px_per_radian = 64.0 / (2.0 * 5f32.to_radians().tan());
    for depth in [5.0f32, 20.0] {
        let (film, _) = render(&mut dof_scene(depth), 0);
        // On the focus plane the blur circle is 2 A |f - d| / d, seen at angle / f.
        let coc = 2.0 * 0.25 * (10.0 - depth).abs() / depth / 10.0 * px_per_radian;
        let own = 2.0 * 0.02 / depth * px_per_radian;
        let expect = (coc * coc + own * own).sqrt();
        let got = moment_diameter(&film);
        assert!(
            (got - expect).abs() < 1.0,
            "depth {depth}: blur {got} px, thin lens {expect} px"
        );
    }
    // On the focus plane: as sharp as the pinhole image.
    let (film, _) = render(&mut dof_scene(10.0), 0);
    let own = 2.0 * 0.02 / 10.0 * px_per_radian;
    assert!(
        (moment_diameter(&film) - own).abs() < 0.5,
        "{}",
        moment_diameter(&film)
    );
}

/// Ground seen straight down from 1 unit above by a 120° camera: ground x maps linearly
/// to pixel columns. A plate at height 2 covers x < 0; the light is at height 4.
fn shadow_scene(light: &str, plate: bool) -> kinescope::Stage {
    let plate = if plate {
        r#"(name: "plate", shape: Box(min: (-20, 2, -20), max: (0, 2.05, 20)))"#
    } else {
        ""
    };
    scene(&make(
        "width: 160, height: 32, samples: 64",
        "position: (0, 1, 0), look_at: (0, 0, 0), up: (0, 0, -1), fov: 120",
        "",
        light,
        &format!(r#"(name: "ground", shape: Plane()), {plate}"#),
    ))
}

fn ground_x(col: f32) -> f32 {
    let units_per_px = 2.0 * 60f32.to_radians().tan() / 32.0;
    (col - 80.0) * units_per_px
}

#[test]
fn soft_shadow_penumbra_matches_similar_triangles() {
    // Light of width W = 2 at height H = 4, occluder edge at h = 2:
    // penumbra width W h / (H - h) = 2, from x = -1 (umbra) to x = +1 (fully lit).
    let light = "Rect(position: (0, 4, 0), size: (2, 0.5), intensity: 5, samples: 64)";
    let (shadowed, _) = render(&mut shadow_scene(light, true), 0);
    let (free, _) = render(&mut shadow_scene(light, false), 0);
    let visible: Vec<f32> = (0..160)
        .map(|x| shadowed.get(x, 16).x / free.get(x, 16).x)
        .collect();
    let cross = |level: f32| {
        let i = (1..160)
            .find(|&i| visible[i - 1] < level && visible[i] >= level)
            .unwrap();
        let f = (level - visible[i - 1]) / (visible[i] - visible[i - 1]);
        ground_x(i as f32 - 0.5 + f)
    };
    // Visible fraction grows linearly across the penumbra: 10 % to 90 % spans 0.8 of it.
    let width = (cross(0.9) - cross(0.1)) / 0.8;
    let px = 2.0 * 60f32.to_radians().tan() / 32.0;
    assert!(
        (width - 2.0).abs() < 2.0 * px,
        "penumbra {width} units, expected 2"
    );
    assert!(
        cross(0.5).abs() < 1.5 * px,
        "penumbra centred on the edge: {}",
        cross(0.5)
    );
    // Umbra: where the light is fully hidden the ground is black.
    let umbra_col = (80.0 - 1.3 / px) as u32;
    assert_eq!(shadowed.get(umbra_col, 16), Vec3A::ZERO);
    let lit_col = (80.0 + 1.3 / px) as u32;
    assert!((visible[lit_col as usize] - 1.0).abs() < 1e-6);
}

#[test]
fn a_point_light_gives_a_hard_shadow_edge() {
    let (film, _) = render(
        &mut shadow_scene("Point(position: (0, 4, 0), intensity: 20)", true),
        0,
    );
    let partial = (0..160).filter(|&x| {
        let v = film.get(x, 16).x;
        v > 0.0 && v < 0.95 * film.get(100, 16).x
    });
    // Only the pixel straddling x = 0 (and the 1/r² falloff near it) is partial.
    let partial: Vec<u32> = partial.filter(|&x| (60..100).contains(&x)).collect();
    assert!(partial.len() <= 2, "{partial:?}");
}

fn glossy_scene(roughness: Option<f32>) -> kinescope::Stage {
    let r = roughness.map_or(String::new(), |r| format!(", roughness: {r}"));
    // The camera looks at a mirror wall; behind the camera an emitter covers x < 0.
    scene(&make(
        "width: 256, height: 32, samples: 32, max_depth: 2",
        "position: (0, 0, 0), look_at: (0, 0, -1), fov: 10",
        &format!(r#"(name: "mirror", diffuse: Rgb(0, 0, 0), mirror: (1, 1, 1){r}), {EMIT}"#),
        "",
        r#"(name: "wall", shape: Plane(normal: (0, 0, 1)), material: "mirror", transform: (translate: (0, 0, -5))),
           (name: "half", shape: Box(min: (-30, -30, 5), max: (0, 30, 5.1)), material: "emit")"#,
    ))
}

#[test]
fn glossy_reflection_of_an_edge_widens_with_roughness() {
    let (mirror, _) = render(&mut glossy_scene(None), 0);
    let (zero, _) = render(&mut glossy_scene(Some(0.0)), 0);
    assert_eq!(
        mirror.to_srgb8(),
        zero.to_srgb8(),
        "roughness 0 is the mirror"
    );
    let mut last = 0.0;
    for r in [0.0f32, 0.15, 0.25, 0.35] {
        let (film, _) = render(&mut glossy_scene(Some(r)), 0);
        // The emitter appears on the left; the edge width is the number of columns
        // between 10 % and 90 %.
        let row = profile(&film, 0..32);
        assert!(
            row[0] > 0.9 && row[255] < 0.1,
            "roughness {r}: {} .. {}",
            row[0],
            row[255]
        );
        let width = row.iter().filter(|&&v| v > 0.1 && v < 0.9).count() as f32;
        if r == 0.0 {
            assert!(width <= 1.0, "mirror edge {width} px");
        } else {
            assert!(
                width > last,
                "roughness {r}: edge {width} px, not wider than {last}"
            );
        }
        last = width;
    }
}

#[test]
fn noise_falls_like_one_over_sqrt_spp_or_better() {
    // Soft shadow + motion blur + depth of field together, against a 1024 spp reference.
    let text = |spp: u32| {
        make(
            &format!("width: 24, height: 16, samples: {spp}, fps: 1"),
            "position: (0, 2, 4), look_at: (0, 0.3, 0), fov: 40, aperture: 0.05, shutter: (open: 0, close: 0.5)",
            r#"(name: "grey", diffuse: Rgb(0.7, 0.7, 0.7))"#,
            "Rect(position: (0, 3, 0), size: (1.5, 1.5), intensity: 8, samples: 4)",
            r#"(name: "floor", shape: Plane(), material: "grey"),
               (name: "ball", shape: Sphere(radius: 0.4), material: "grey", transform: (translate: (-0.4, 0.4, 0)), motion: (velocity: (1.6, 0, 0)))"#,
        )
    };
    let (reference, _) = render(&mut scene(&text(1024)), 0);
    let rmse = |spp: u32| {
        let (f, _) = render(&mut scene(&text(spp)), 0);
        let se: f64 = f
            .pixels
            .iter()
            .zip(&reference.pixels)
            .map(|(a, b)| ((*a - *b).length_squared()) as f64)
            .sum();
        (se / f.pixels.len() as f64).sqrt()
    };
    let (e4, e16, e64) = (rmse(4), rmse(16), rmse(64));
    assert!(e4 > e16 && e16 > e64, "{e4} {e16} {e64}");
    // 1/sqrt(spp) would give a ratio of 4 from 4 to 64 spp.
    assert!(
        e4 / e64 > 3.5,
        "rmse {e4} at 4 spp vs {e64} at 64 spp: ratio {}",
        e4 / e64
    );
}

#[test]
fn sphere_light_irradiance_matches_the_analytic_value() {
    // A floor point facing a sphere light of radiance L and radius R at distance d sees
    // E = π L (R/d)², so a Lambertian floor of albedo ρ has radiance ρ L (R/d)².
    let mut s = scene(&make(
        "width: 33, height: 33, samples: 16",
        "position: (0, 1, 0), look_at: (0, 0, 0), up: (0, 0, -1), fov: 20",
        r#"(name: "grey", diffuse: Rgb(0.5, 0.5, 0.5))"#,
        "Sphere(position: (0, 3, 0), radius: 0.5, intensity: 4, samples: 16)",
        r#"(name: "floor", shape: Plane(), material: "grey")"#,
    ));
    let (film, _) = render(&mut s, 0);
    let expect = 0.5 * 4.0 * (0.5f32 / 3.0).powi(2);
    let got = film.get(16, 16).x;
    assert!((got - expect).abs() < 0.01 * expect, "{got} vs {expect}");
}

#[test]
fn area_lights_are_visible_emitters_from_their_front_only() {
    let text = |normal: &str| {
        make(
            "width: 9, height: 9, samples: 4",
            "position: (0, 0, 0), look_at: (0, 1, 0), up: (0, 0, -1), fov: 20",
            "",
            &format!(
                "Rect(position: (0, 3, 0), normal: {normal}, size: (4, 4), color: (1, 0.5, 0.25), intensity: 2)"
            ),
            "",
        )
    };
    let (front, _) = render(&mut scene(&text("(0, -1, 0)")), 0);
    assert_eq!(front.get(4, 4), Vec3A::new(2.0, 1.0, 0.5));
    let (back, _) = render(&mut scene(&text("(0, 1, 0)")), 0);
    assert_eq!(back.get(4, 4), Vec3A::ZERO);
}
