//! Compositing-grade output: EXR read back against the linear film, the first-hit layers
//! (AOVs) against analytic values, coverage, display encodings and view transforms, and
//! the command line's formats, patterns, previews and JSON events.

use std::path::Path;
use std::process::{Command, Output};

use kinescope::Job;
use kinescope::film::{Film, ToneCurve, View};
use kinescope::math::{Vec2, Vec3A};
use kinescope::pipeline::render_film;

use crate::util::{make, scene};

/// A camera at the origin looking down -z (pinhole, open shutter 0..0.5 at 24 fps).
fn camera(fov: f32) -> String {
    format!("position: (0, 0, 0), look_at: (0, 0, -1), fov: {fov}")
}

fn render_aovs(text: &str, spp: u32) -> Film {
    let mut stage = scene(text);
    let job = Job {
        aovs: true,
        ..Job::new()
    }
    .spp(spp);
    render_film(&mut stage, &job, 0).expect("render").0
}

fn at(film: &Film, x: u32, y: u32) -> usize {
    (y * film.width + x) as usize
}

/// The unit direction of the pinhole ray through the centre of pixel (x, y).
fn pixel_dir(film: &Film, fov: f32, x: u32, y: u32) -> Vec3A {
    let t = (0.5 * fov.to_radians()).tan();
    let aspect = film.width as f32 / film.height as f32;
    let sx = (2.0 * (x as f32 + 0.5) / film.width as f32 - 1.0) * t * aspect;
    let sy = (1.0 - 2.0 * (y as f32 + 0.5) / film.height as f32) * t;
    Vec3A::new(sx, sy, -1.0).normalize()
}

#[test]
fn depth_of_a_plane_is_its_distance_along_each_ray() {
    let fov = 40.0;
    let text = make(
        "width: 9, height: 9",
        &camera(fov),
        "",
        "",
        r#"(name: "wall", shape: Plane(normal: (0, 0, 1)), transform: (translate: (0, 0, -4)))"#,
    );
    let film = render_aovs(&text, 64);
    let a = film.aovs.as_ref().expect("layers");
    // Each pixel's depth is the mean over its area of 4 / cos of the ray's angle: by a
    // 32 x 32 grid over the pixel.
    let t = (0.5 * fov.to_radians()).tan();
    let exact = |x: u32, y: u32| {
        let n = 32;
        let mut sum = 0.0f64;
        for k in 0..n * n {
            let fx = x as f32 + ((k % n) as f32 + 0.5) / n as f32;
            let fy = y as f32 + ((k / n) as f32 + 0.5) / n as f32;
            let d = Vec3A::new((2.0 * fx / 9.0 - 1.0) * t, (1.0 - 2.0 * fy / 9.0) * t, -1.0);
            sum += (4.0 * d.length()) as f64;
        }
        (sum / (n * n) as f64) as f32
    };
    for (x, y) in [(4, 4), (0, 0), (8, 3), (2, 7)] {
        let (got, want) = (a.depth[at(&film, x, y)], exact(x, y));
        assert!((got - want).abs() < 2e-4, "({x}, {y}): {got} vs {want}");
    }
    assert!(exact(0, 0) > 4.2, "the corner is off axis");
    assert!(
        (exact(4, 4) - 4.0).abs() < 3e-3,
        "the centre looks straight at it"
    );
    // The wall's normal faces the camera everywhere.
    assert!(a.normal.iter().all(|n| (*n - Vec3A::Z).length() < 1e-5));
    // No alpha unless asked for.
    assert!(film.alpha.is_none());
}

#[test]
fn normal_albedo_and_ids_of_a_sphere_match_the_geometry() {
    let fov = 30.0;
    let text = make(
        "width: 33, height: 33",
        &camera(fov),
        r#"(name: "grey", diffuse: Rgb(0.5, 0.5, 0.5)), (name: "green", diffuse: Rgb(0.1, 0.7, 0.2))"#,
        "",
        r#"(name: "back", shape: Plane(normal: (0, 0, 1)), material: "grey", transform: (translate: (0, 0, -20))),
           (name: "ball", shape: Sphere(radius: 1.0), material: "green", transform: (translate: (0, 0, -5)))"#,
    );
    let film = render_aovs(&text, 16);
    let a = film.aovs.as_ref().unwrap();
    let c = Vec3A::new(0.0, 0.0, -5.0);
    // Pixels well inside the silhouette: the analytic normal at the pinhole ray's hit.
    for (x, y) in [(16, 16), (19, 14), (13, 18), (18, 18)] {
        let d = pixel_dir(&film, fov, x, y);
        let b = d.dot(-c);
        let t = -b - (b * b - (c.length_squared() - 1.0)).sqrt();
        let want = (d * t - c).normalize();
        let got = a.normal[at(&film, x, y)];
        assert!((got - want).length() < 0.02, "({x}, {y}): {got} vs {want}");
        assert!(
            (a.depth[at(&film, x, y)] - t).abs() < 0.02,
            "depth at ({x}, {y})"
        );
        assert_eq!(
            a.object[at(&film, x, y)],
            2,
            "the ball is the second entity"
        );
        assert_eq!(
            a.material[at(&film, x, y)],
            2,
            "green is the second material"
        );
        let albedo = a.albedo[at(&film, x, y)];
        assert!(
            (albedo - Vec3A::new(0.1, 0.7, 0.2)).length() < 1e-6,
            "{albedo}"
        );
    }
    // The corner sees the back wall: its ids, its normal.
    let i = at(&film, 0, 0);
    assert_eq!((a.object[i], a.material[i]), (1, 1));
    // An entity without a material has the default material's id, 0.
    let text = make(
        "width: 4, height: 4",
        &camera(fov),
        "",
        "",
        r#"(name: "wall", shape: Plane(normal: (0, 0, 1)), transform: (translate: (0, 0, -3)))"#,
    );
    let film = render_aovs(&text, 1);
    let a = film.aovs.as_ref().unwrap();
    assert!(a.object.iter().all(|&o| o == 1) && a.material.iter().all(|&m| m == 0));
    assert!((a.normal[i] - Vec3A::Z).length() < 1e-5);
}

#[test]
fn coverage_at_a_sphere_edge_matches_its_area_and_misses_add_no_colour() {
    let fov = 30.0;
    let spp = 64;
    let text = make(
        &format!("width: 24, height: 24, background: (0.3, 0.6, 0.9), alpha: true, samples: {spp}"),
        &camera(fov),
        r#"(name: "white", diffuse: Rgb(1, 1, 1), emission: (1, 1, 1))"#,
        "",
        r#"(name: "ball", shape: Sphere(radius: 1.0), material: "white", transform: (translate: (0, 0, -5)))"#,
    );
    let mut stage = scene(&text);
    let film = render_film(&mut stage, &Job::new(), 0).unwrap().0;
    let alpha = film.alpha.as_ref().expect("alpha: true records coverage");
    // The area of each pixel inside the silhouette, by a 64 x 64 grid of pinhole rays.
    let c = Vec3A::new(0.0, 0.0, -5.0);
    let t = (0.5 * fov.to_radians()).tan();
    let hits = |fx: f32, fy: f32| {
        let d = Vec3A::new(
            (2.0 * fx / 24.0 - 1.0) * t,
            (1.0 - 2.0 * fy / 24.0) * t,
            -1.0,
        )
        .normalize();
        let b = d.dot(-c);
        b * b - (c.length_squared() - 1.0) >= 0.0
    };
    let (mut edge, mut worst, mut total) = (0, 0.0f32, 0.0f32);
    for y in 0..24 {
        for x in 0..24 {
            let n = 64;
            let inside = (0..n * n)
                .filter(|k| {
                    let (i, j) = (k % n, k / n);
                    hits(
                        x as f32 + (i as f32 + 0.5) / n as f32,
                        y as f32 + (j as f32 + 0.5) / n as f32,
                    )
                })
                .count();
            let area = inside as f32 / (n * n) as f32;
            let a = alpha[(y * 24 + x) as usize];
            if area == 0.0 || area == 1.0 {
                assert_eq!(a, area, "pixel ({x}, {y}) is wholly {area}");
            } else {
                edge += 1;
                worst = worst.max((a - area).abs());
                total += (a - area).abs();
            }
            // A transparent film: colour is premultiplied (emission 1 times coverage).
            let p = film.get(x, y);
            assert!(
                (p.x - a).abs() < 1e-5 && (p.z - a).abs() < 1e-5,
                "({x}, {y}): {p} alpha {a}"
            );
        }
    }
    assert!(edge > 20, "{edge} edge pixels");
    let mean = total / edge as f32;
    assert!(
        mean <= 1.0 / spp as f32,
        "mean coverage error {mean} over {edge} edge pixels"
    );
    assert!(worst <= 3.0 / spp as f32, "worst coverage error {worst}");
}

#[test]
fn motion_vectors_are_the_image_motion_over_the_shutter() {
    let fov = 40.0;
    // At 24 fps with the shutter open 0..0.5 of the frame: 1/48 s. The ball moves 4.8
    // units/s: 0.1 units over the shutter, at a distance of 5.
    let text = make(
        "width: 64, height: 64",
        &camera(fov),
        "",
        "",
        r#"(name: "still", shape: Plane(normal: (0, 0, 1)), transform: (translate: (0, 0, -30))),
           (name: "ball", shape: Sphere(radius: 1.0), transform: (translate: (0, 0, -5)),
            motion: (velocity: (4.8, 2.4, 0.0)))"#,
    );
    let film = render_aovs(&text, 16);
    let a = film.aovs.as_ref().unwrap();
    let focal = 32.0 / (0.5 * fov.to_radians()).tan();
    // The ball's front point is at depth 4: 0.1 units right is focal * 0.1 / 4 pixels.
    let want = Vec2::new(focal * 0.1 / 4.0, focal * 0.05 / 4.0);
    let got = a.motion[at(&film, 32, 32)];
    assert!(
        (got - want).length() / want.length() < 0.03,
        "{got} vs {want} (y up)"
    );
    // The wall does not move.
    assert_eq!(a.motion[at(&film, 1, 1)], Vec2::ZERO);
}

#[test]
fn layers_are_the_same_whatever_the_passes() {
    let text = make(
        "width: 20, height: 12, alpha: true",
        &camera(50.0),
        "",
        r#"Point(position: (2, 3, 0), intensity: 20)"#,
        r#"(name: "a", shape: Sphere(radius: 1.0), transform: (translate: (-0.6, 0, -5))),
           (name: "b", shape: Sphere(radius: 1.0), transform: (translate: (0.6, 0.2, -5.5)), motion: (velocity: (3, 0, 0)))"#,
    );
    let mut stage = scene(&text);
    let job = Job {
        aovs: true,
        ..Job::new()
    }
    .spp(16);
    let one = render_film(&mut stage, &job, 0).unwrap().0;
    let passes = render_film(&mut stage, &job.clone().progressive(true), 0)
        .unwrap()
        .0;
    assert_eq!(one, passes);
}

/// The samples of a channel of an EXR file, by name.
fn exr_channels(bytes: &[u8]) -> Vec<(String, Vec<f32>, bool)> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .expect("a valid EXR");
    image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| {
            let half = matches!(c.sample_data, FlatSamples::F16(_));
            (
                c.name.to_string(),
                c.sample_data.values_as_f32().collect(),
                half,
            )
        })
        .collect()
}

#[test]
fn exr_holds_the_linear_film_within_half_precision_and_the_layers_exactly() {
    let text = make(
        "width: 16, height: 10, background: (0.2, 3.5, 40.0)",
        &camera(45.0),
        r#"(name: "hot", diffuse: Rgb(0.8, 0.4, 0.1), emission: (12.0, 0.01, 0.0001))"#,
        r#"Point(position: (0, 3, 0), intensity: 30)"#,
        r#"(name: "ball", shape: Sphere(radius: 1.0), material: "hot", transform: (translate: (0.3, 0, -4)))"#,
    );
    let film = render_aovs(&text, 4);
    let path = Path::new("test.exr");
    let half = kinescope::encode::exr(path, &film, false).unwrap();
    let names: Vec<String> = exr_channels(&half).into_iter().map(|c| c.0).collect();
    assert_eq!(
        names,
        [
            "A",
            "B",
            "G",
            "R",
            "albedo.B",
            "albedo.G",
            "albedo.R",
            "depth.Z",
            "material.id",
            "motion.X",
            "motion.Y",
            "normal.X",
            "normal.Y",
            "normal.Z",
            "object.id"
        ]
    );
    let a = film.aovs.as_ref().unwrap();
    for (name, values, is_half) in exr_channels(&half) {
        let want: Vec<f32> = match name.as_str() {
            "R" => film.pixels.iter().map(|p| p.x).collect(),
            "G" => film.pixels.iter().map(|p| p.y).collect(),
            "B" => film.pixels.iter().map(|p| p.z).collect(),
            // No alpha asked for: opaque (the background is in the colour).
            "A" => vec![1.0; film.pixels.len()],
            "depth.Z" => a.depth.clone(),
            "normal.X" => a.normal.iter().map(|n| n.x).collect(),
            "object.id" => a.object.iter().map(|&i| i as f32).collect(),
            _ => continue,
        };
        assert_eq!(
            is_half,
            name.len() == 1,
            "{name}: colour in half, layers in float"
        );
        for (i, (&got, &w)) in values.iter().zip(&want).enumerate() {
            if is_half {
                // Half keeps 11 significant bits: relative error at most 2^-11 (values
                // here are all above half's subnormals, or zero).
                let tol = (w.abs() * (2.0f32).powi(-11)).max(6.0e-8);
                assert!((got - w).abs() <= tol, "{name}[{i}]: {got} vs {w}");
            } else {
                assert_eq!(got.to_bits(), w.to_bits(), "{name}[{i}]");
            }
        }
    }
    // Float colour is exact.
    let float = kinescope::encode::exr(path, &film, true).unwrap();
    for (name, values, is_half) in exr_channels(&float) {
        if name == "R" {
            assert!(!is_half);
            assert!(
                values
                    .iter()
                    .zip(&film.pixels)
                    .all(|(v, p)| v.to_bits() == p.x.to_bits())
            );
        }
    }
    // Without layers: colour and alpha only.
    let plain = Film::from_pixels(film.width, film.height, film.pixels.clone());
    let bytes = kinescope::encode::exr(path, &plain, false).unwrap();
    assert_eq!(exr_channels(&bytes).len(), 4);
}

#[test]
fn view_transforms_and_display_encodings() {
    let v = |exposure, curve| View { exposure, curve };
    assert_eq!(v(0.0, ToneCurve::Clamp).apply(0.25), 0.25);
    assert_eq!(v(1.0, ToneCurve::Clamp).apply(0.25), 0.5);
    assert_eq!(v(-2.0, ToneCurve::Clamp).apply(1.0), 0.25);
    assert_eq!(v(0.0, ToneCurve::Reinhard).apply(1.0), 0.5);
    assert_eq!(v(0.0, ToneCurve::Reinhard).apply(3.0), 0.75);
    let aces = v(0.0, ToneCurve::Aces);
    assert_eq!(aces.apply(0.0), 0.0);
    assert!((aces.apply(1.0) - 2.54 / 3.16).abs() < 1e-6);
    assert_eq!(aces.apply(1e9), 1.0);
    assert_eq!(aces.apply(f32::NAN), 0.0);
    // Monotonic.
    let mut last = -1.0;
    for i in 0..1000 {
        let y = aces.apply(i as f32 * 0.02);
        assert!(y >= last);
        last = y;
    }
    // 16-bit sRGB: the ends and the transfer function's value at 0.5 (0.735357).
    use kinescope::film::encode_srgb16;
    assert_eq!(encode_srgb16(0.0), 0);
    assert_eq!(encode_srgb16(1.0), 65535);
    assert_eq!(encode_srgb16(2.0), 65535);
    assert_eq!(
        encode_srgb16(0.5),
        (0.735_356_6f64 * 65535.0).round() as u16
    );
    // Straight alpha in display images: colour divided by coverage.
    let mut film = Film::from_pixels(2, 1, vec![Vec3A::splat(0.25), Vec3A::splat(0.7)]);
    film.alpha = Some(vec![0.5, 0.0]);
    let bytes = film.to_display8(&View::default());
    let half_grey = kinescope::film::encode_srgb8(0.5);
    assert_eq!(bytes, [half_grey, half_grey, half_grey, 128, 0, 0, 0, 0]);
    let wide = film.to_display16(&View::default());
    assert_eq!(wide[3], 32768);
    assert_eq!(wide[0], encode_srgb16(0.5));
}

// The command line.

const SCENE: &str = r#"Scene(
    version: 1,
    render: (width: 24, height: 16, samples: 2, frames: (start: 0, end: 3), background: (0.2, 0.3, 0.4)),
    camera: (position: (0, 1, 4), look_at: (0, 0, 0)),
    materials: [(name: "red", diffuse: Rgb(0.8, 0.1, 0.1))],
    lights: [Point(position: (2, 4, 3), intensity: 20)],
    entities: [
        (name: "ball", shape: Sphere(radius: 0.8), material: "red", motion: (velocity: (1, 0, 0))),
    ],
)
"#;

fn kinescope(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(args)
        .current_dir(dir)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .expect("run kinescope")
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn patterns_and_formats_name_the_files() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let o = kinescope(
        tmp.path(),
        &[
            "render",
            "s.ron",
            "--out",
            "shots/sc010_####.exr",
            "--format",
            "exr,png16",
            "--frames",
            "1-2",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        files(&tmp.path().join("shots")),
        [
            "sc010_####.manifest.json",
            "sc010_0001.exr",
            "sc010_0001.png",
            "sc010_0002.exr",
            "sc010_0002.png"
        ]
    );
    // The 16-bit PNG decodes as 16-bit RGB of the scene's size.
    let png = image::open(tmp.path().join("shots/sc010_0001.png")).unwrap();
    assert_eq!(png.color(), image::ColorType::Rgb16);
    assert_eq!((png.width(), png.height()), (24, 16));
    // The extension alone picks the format; more digits where the number needs them.
    let o = kinescope(
        tmp.path(),
        &[
            "render",
            "s.ron",
            "--out",
            "seq/f_#.png",
            "--frames",
            "9..=10",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        files(&tmp.path().join("seq")),
        ["f_#.manifest.json", "f_10.png", "f_9.png"]
    );
    // Contradictions are errors, before anything is written.
    std::fs::create_dir(tmp.path().join("x")).unwrap();
    for (args, want) in [
        (
            &["--out", "x/a_##.exr", "--format", "png"][..],
            "error: --out x/a_##.exr names .exr files, and --format asks for png\n",
        ),
        (
            &["--format", "png,png16"][..],
            "error: --format png and png16 would write the same .png files: choose one\n",
        ),
        (
            &["--out", "x/a_##_#.png"][..],
            "error: --out `x/a_##_#.png`: the frame number is one run of # (sc010_####.exr)\n",
        ),
        (
            &["--out", "x/shot.exr"][..],
            "error: --out `x/shot.exr` names one file, and 3 frames need one each: write the frame number as # (shot_####.exr) or give a folder\n",
        ),
        (
            &["--out", "x/sc_####.jpg"][..],
            "error: --out `x/sc_####.jpg`: Kinescope writes frames as .png and .exr files, not .jpg\n",
        ),
        (
            &["--out", "x/shot.JPG"][..],
            "error: --out `x/shot.JPG`: Kinescope writes frames as .png and .exr files, not .JPG\n",
        ),
        (
            &["--out", "x/anim.gif"][..],
            "error: --out `x/anim.gif`: Kinescope writes frames as .png and .exr files, not .gif (for an animation of the frames, give --gif FILE or --mp4 FILE)\n",
        ),
        (
            &["--out", "x/new", "--gif", "x/new"][..],
            "error: --gif x/new: is the output folder the frames go in, or holds it (name a file beside it)\n",
        ),
        (
            &["--out", "x/new/sub", "--gif", "./x/new"][..],
            "error: --gif ./x/new: is the output folder the frames go in, or holds it (name a file beside it)\n",
        ),
        (
            &["--out", "x/sc_####.mp4"][..],
            "error: --out `x/sc_####.mp4`: Kinescope writes frames as .png and .exr files, not .mp4 (for an animation of the frames, give --gif FILE or --mp4 FILE)\n",
        ),
        (
            &["--out", "x/##/a.exr"][..],
            "error: --out `x/##/a.exr`: the # of the frame number go in the file name, not in a folder\n",
        ),
        (
            &["--gif", "x"][..],
            "error: --gif x: is a folder (name the file to write)\n",
        ),
        (
            &["--exposure", "nan"][..],
            "error: --exposure: must be a number of stops in -64..=64, got NaN\n",
        ),
        (
            &["--exposure", "-inf"][..],
            "error: --exposure: must be a number of stops in -64..=64, got -inf\n",
        ),
    ] {
        let mut all = vec!["render", "s.ron"];
        all.extend_from_slice(args);
        let o = kinescope(tmp.path(), &all);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert_eq!(stderr(&o), want);
    }
    assert!(
        std::fs::read_dir(tmp.path().join("x"))
            .unwrap()
            .next()
            .is_none(),
        "nothing written"
    );
    // An upper-case format name is a format name.
    let o = kinescope(
        tmp.path(),
        &[
            "render", "s.ron", "--format", "EXR", "--frame", "0", "--out", "up",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(tmp.path().join("up/frame_0000.exr").exists());
    let o = kinescope(tmp.path(), &["render", "s.ron", "--format", "tiff"]);
    assert!(
        stderr(&o).contains("`tiff`: the formats are png, png16 and exr"),
        "{}",
        stderr(&o)
    );
}

/// `--out shot.png` for one frame writes that file (and `shot.exr` beside it for a
/// second format), with a manifest that a resume reads; rendering another frame to the
/// same file replaces its manifest entry.
#[test]
fn one_frame_goes_to_the_one_file_out_names() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let run = |args: &[&str]| {
        let mut all = vec!["render", "s.ron", "--quiet"];
        all.extend_from_slice(args);
        let o = kinescope(tmp.path(), &all);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    };
    run(&["--out", "one/shot.png", "--frame", "1"]);
    assert_eq!(
        files(&tmp.path().join("one")),
        ["shot.manifest.json", "shot.png"]
    );
    // The same bytes as the frame in a folder.
    run(&["--out", "dir", "--frame", "1"]);
    let read = |p: &str| std::fs::read(tmp.path().join(p)).unwrap();
    assert_eq!(read("one/shot.png"), read("dir/frame_0001.png"));
    let frames = |p: &str| -> Vec<String> {
        let m: serde_json::Value = serde_json::from_slice(&read(p)).unwrap();
        m["frames"].as_object().unwrap().keys().cloned().collect()
    };
    assert_eq!(frames("one/shot.manifest.json"), ["1"]);
    // A resume finds it done.
    let o = kinescope(
        tmp.path(),
        &[
            "render",
            "s.ron",
            "--out",
            "one/shot.png",
            "--frame",
            "1",
            "--resume",
            "--json",
        ],
    );
    assert!(o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stdout).contains(r#""done":1,"event":"resume","of":1"#),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // Another frame replaces the file and its entry.
    run(&["--out", "one/shot.png", "--frame", "2"]);
    assert_eq!(frames("one/shot.manifest.json"), ["2"]);
    run(&["--out", "dir", "--frame", "2"]);
    assert_eq!(read("one/shot.png"), read("dir/frame_0002.png"));
    // Two formats: one file of each.
    run(&[
        "--out",
        "two/shot.exr",
        "--format",
        "exr,png",
        "--frame",
        "0",
    ]);
    assert_eq!(
        files(&tmp.path().join("two")),
        ["shot.exr", "shot.manifest.json", "shot.png"]
    );
}

#[test]
fn alpha_exposure_and_view_change_the_png() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec!["render", "s.ron", "--frame", "0", "--out", out];
        args.extend_from_slice(extra);
        let o = kinescope(tmp.path(), &args);
        assert!(o.status.success(), "{}", stderr(&o));
        image::open(tmp.path().join(out).join("frame_0000.png")).unwrap()
    };
    let plain = run("plain", &[]).into_rgb8();
    let alpha = run("alpha", &["--alpha"]);
    assert_eq!(alpha.color(), image::ColorType::Rgba8);
    let alpha = alpha.into_rgba8();
    // The corner misses the ball: transparent, no background colour.
    assert_eq!(alpha.get_pixel(0, 0).0, [0, 0, 0, 0]);
    assert_ne!(plain.get_pixel(0, 0).0, [0, 0, 0]);
    // The ball's middle is covered and the same colour as without alpha.
    assert_eq!(alpha.get_pixel(12, 9).0[3], 255);
    assert_eq!(alpha.get_pixel(12, 9).0[..3], plain.get_pixel(12, 9).0);
    // One stop down: half the linear value of the background.
    let dark = run("dark", &["--exposure", "-1"]).into_rgb8();
    let bg = kinescope::film::encode_srgb8(0.2 * 0.5);
    assert_eq!(dark.get_pixel(0, 0).0[0], bg);
    let aces = run("aces", &["--view", "aces"]).into_rgb8();
    assert_ne!(aces.get_pixel(0, 0).0, plain.get_pixel(0, 0).0);
    // The settings are in the manifest, so a resume with another view re-renders.
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("aces/manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["settings"]["view"], "aces");
    assert_eq!(m["settings"]["formats"], serde_json::json!(["png"]));
}

#[test]
fn gif_and_mp4_previews() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let o = kinescope(
        tmp.path(),
        &["render", "s.ron", "--format", "exr", "--gif", "prev.gif"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    use image::AnimationDecoder;
    let gif = std::fs::File::open(tmp.path().join("prev.gif")).unwrap();
    let frames = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(gif))
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    assert_eq!(frames.len(), 3, "the scene's three frames");
    // 24 fps: a delay of 1/24 s (GIF keeps hundredths: 4 or 5 of them).
    let (n, d) = frames[0].delay().numer_denom_ms();
    let ms = n as f32 / d as f32;
    assert!((40.0..=50.0).contains(&ms), "{ms} ms");
    assert_eq!(frames[0].buffer().dimensions(), (24, 16));
    // The ball moves: frames differ.
    assert_ne!(frames[0].buffer(), frames[2].buffer());

    // Without ffmpeg: a plain error, before any frame is rendered.
    let o = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["render", "s.ron", "--out", "nompeg", "--mp4", "a.mp4"])
        .env("KINESCOPE_FFMPEG", "/nonexistent/ffmpeg")
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        stderr(&o),
        "error: --mp4: KINESCOPE_FFMPEG names /nonexistent/ffmpeg, which cannot be run (No such file or directory (os error 2))\n"
    );
    let o = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["render", "s.ron", "--out", "nompeg", "--mp4", "a.mp4"])
        .env("PATH", "/nonexistent")
        .env_remove("KINESCOPE_FFMPEG")
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert_eq!(
        stderr(&o),
        "error: --mp4 needs ffmpeg on PATH, and there is none: install it (apt-get install ffmpeg, brew install ffmpeg) or use --gif\n"
    );
    assert!(!tmp.path().join("nompeg").exists());
    // With ffmpeg (CI installs it): an MP4 of the frames.
    if Command::new("ffmpeg").arg("-version").output().is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI installs ffmpeg for this test"
        );
        eprintln!("ffmpeg is not installed: the MP4 half of this test was skipped");
        return;
    }
    let o = kinescope(
        tmp.path(),
        &[
            "render", "s.ron", "--resume", "--format", "exr", "--mp4", "prev.mp4",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let mp4 = std::fs::read(tmp.path().join("prev.mp4")).unwrap();
    assert_eq!(&mp4[4..8], b"ftyp", "an MP4 starts with its ftyp box");
    let probe = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=nb_read_frames,width,height,codec_name",
            "-of",
            "csv=p=0",
        ])
        .arg(tmp.path().join("prev.mp4"))
        .output()
        .unwrap();
    // Padded to even sizes for yuv420p.
    assert_eq!(
        String::from_utf8_lossy(&probe.stdout).trim(),
        "h264,24,16,3"
    );
}

#[test]
fn json_events_and_check_json() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let o = kinescope(
        tmp.path(),
        &["render", "s.ron", "--json", "--frames", "0,2"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let events: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect();
    let kinds: Vec<&str> = events
        .iter()
        .map(|e| e["event"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        [
            "start",
            "frame_start",
            "frame_done",
            "frame_start",
            "frame_done",
            "done"
        ]
    );
    assert_eq!(events[0]["frames"], 2);
    assert_eq!(events[2]["frame"], 0);
    assert_eq!(events[4]["frame"], 2);
    assert_eq!(events[4]["index"], 2);
    assert_eq!(
        events[4]["files"],
        serde_json::json!(["out/s/frame_0002.png"])
    );
    assert!(events[4]["rays"].as_u64().unwrap() > 24 * 16 * 2);
    // An error is an event too (and still on stderr, with the exit code).
    let o = kinescope(tmp.path(), &["render", "missing.ron", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let last: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(last["event"], "error");
    assert!(
        last["message"].as_str().unwrap().contains("missing.ron"),
        "{last}"
    );
    // --quiet prints nothing on success.
    let o = kinescope(tmp.path(), &["render", "s.ron", "--quiet", "--out", "q"]);
    assert!(o.status.success());
    assert!(o.stdout.is_empty() && o.stderr.is_empty(), "{}", stderr(&o));
    // check --json.
    let o = kinescope(tmp.path(), &["check", "s.ron", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ok"], true);
    assert_eq!(v["entities"], 1);
    assert_eq!(v["moving"], 1);
    assert_eq!(v["frames"]["count"], 3);
    assert_eq!(
        (v["width"].as_u64(), v["spp"].as_u64()),
        (Some(24), Some(2))
    );
}

#[test]
fn a_log_gets_sequence_progress_lines() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["render", "s.ron", "--width", "64", "--height", "48"])
        .env("KINESCOPE_PROGRESS_EVERY", "0")
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(o.status.success());
    let err = stderr(&o);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("frame ")).collect();
    assert!(
        lines.iter().any(|l| l.starts_with("frame 3/3 (2): ")),
        "{err}"
    );
    assert!(lines.iter().all(|l| l.contains("elapsed, eta ")), "{err}");
}

#[test]
fn exr_shards_resume_and_merge() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let base = ["render", "s.ron", "--format", "png,exr", "--frames", "0-3"];
    let run = |extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let o = kinescope(tmp.path(), &args);
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    run(&["--out", "one"]);
    run(&["--out", "split", "--shard", "0/3"]);
    run(&["--out", "split", "--shard", "1/3"]);
    run(&[
        "--out",
        "split",
        "--shard",
        "2/3",
        "--shard-mode",
        "interleave",
    ]);
    // Shards write the bytes of one process, EXRs included.
    for f in 0..4 {
        for ext in ["png", "exr"] {
            let name = format!("frame_{f:04}.{ext}");
            let a = std::fs::read(tmp.path().join("one").join(&name)).unwrap();
            let b = std::fs::read(tmp.path().join("split").join(&name)).unwrap();
            assert!(
                a == b,
                "{name} differs between one process and three shards"
            );
        }
    }
    // The shards' manifests merge into one naming every frame's two files.
    let o = kinescope(tmp.path(), &["manifest", "merge", "split"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "4 frame(s) in split/manifest.json\n"
    );
    let merged: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("split/manifest.json")).unwrap())
            .unwrap();
    let one: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("one/manifest.json")).unwrap())
            .unwrap();
    assert_eq!(merged["shard"], serde_json::Value::Null);
    assert_eq!(merged["settings_hash"], one["settings_hash"]);
    for f in 0..4 {
        let k = f.to_string();
        assert_eq!(
            merged["frames"][&k]["files"], one["frames"][&k]["files"],
            "frame {f}"
        );
    }
    // Resume checks every file of a frame: a missing EXR re-renders that frame only.
    std::fs::remove_file(tmp.path().join("one/frame_0002.exr")).unwrap();
    let out = run(&["--out", "one", "--resume"]);
    assert!(
        out.contains("resume: 3 of 4 frame(s) already rendered in one"),
        "{out}"
    );
    assert!(out.contains("frame    2"), "{out}");
    assert!(!out.contains("frame    1"), "{out}");
    // Another format set is other settings: everything again.
    let out = run(&["--out", "one", "--resume", "--exr-float"]);
    assert!(out.contains("resume: 0 of 4 frame(s)"), "{out}");
    // A manifest of another scene does not merge.
    std::fs::write(
        tmp.path().join("s.ron"),
        SCENE.replace("0.8), material", "0.7), material"),
    )
    .unwrap();
    run(&["--out", "split", "--shard", "0/3"]);
    let o = kinescope(tmp.path(), &["manifest", "merge", "split"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).starts_with(
            "error: manifest.shard-1-of-3.json and manifest.shard-0-of-3.json record different renders: the scene's contents\n"
        ),
        "{}",
        stderr(&o)
    );
}

#[test]
fn manifests_keep_earlier_frames_and_name_their_settings() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let run = |args: &[&str]| {
        let mut all = vec!["render", "s.ron"];
        all.extend_from_slice(args);
        let o = kinescope(tmp.path(), &all);
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    // A run without --resume adds to what the folder's manifest records.
    run(&["--frames", "0-1", "--out", "acc"]);
    run(&["--frames", "2", "--out", "acc"]);
    let out = run(&["--frames", "0-2", "--out", "acc", "--resume"]);
    assert!(
        out.contains("resume: 3 of 3 frame(s) already rendered"),
        "{out}"
    );
    // --no-aovs writes other EXRs: a resume without it renders again.
    run(&[
        "--frame",
        "0",
        "--format",
        "exr",
        "--no-aovs",
        "--out",
        "na",
    ]);
    let out = run(&["--frame", "0", "--format", "exr", "--out", "na", "--resume"]);
    assert!(out.contains("resume: 0 of 1"), "{out}");
    // The view transform does not change EXRs: no re-render for it.
    let out = run(&[
        "--frame",
        "0",
        "--format",
        "exr",
        "--out",
        "na",
        "--resume",
        "--exposure",
        "2",
    ]);
    assert!(out.contains("resume: 1 of 1"), "{out}");
    // Two patterns share a folder, each with its own manifest.
    run(&["--frame", "0", "--out", "shots/a_####.png"]);
    run(&["--frame", "0", "--out", "shots/b_####.png", "--spp", "1"]);
    let out = run(&["--frame", "0", "--out", "shots/a_####.png", "--resume"]);
    assert!(out.contains("resume: 1 of 1"), "{out}");
    // A manifest that does not parse is named in a warning, not silently ignored.
    std::fs::write(tmp.path().join("acc/manifest.json"), "{").unwrap();
    let o = kinescope(
        tmp.path(),
        &[
            "render", "s.ron", "--frame", "0", "--out", "acc", "--resume",
        ],
    );
    assert!(
        stderr(&o).contains("warning: acc/manifest.json: not a manifest this version reads"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn half_exr_clamps_to_its_largest_value() {
    let text = make(
        "width: 4, height: 4",
        &camera(45.0),
        r#"(name: "sun", diffuse: Rgb(0, 0, 0), emission: (100000.0, 1.0, 0.5))"#,
        "",
        r#"(name: "wall", shape: Plane(normal: (0, 0, 1)), material: "sun", transform: (translate: (0, 0, -3)))"#,
    );
    let film = render_aovs(&text, 1);
    assert!(film.pixels[0].x > 65504.0);
    let bytes = kinescope::encode::exr(Path::new("t.exr"), &film, false).unwrap();
    let r = exr_channels(&bytes)
        .into_iter()
        .find(|c| c.0 == "R")
        .unwrap()
        .1;
    assert!(r.iter().all(|&v| v == 65504.0), "{r:?}");
}

#[test]
fn machine_readable_errors_and_a_closed_log() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    // check --json on a bad scene: a JSON object with the error, exit 1.
    std::fs::write(tmp.path().join("bad.ron"), "Scene(version: 1, nope: 3)").unwrap();
    let o = kinescope(tmp.path(), &["check", "bad.ron", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ok"], false);
    assert!(
        v["error"].as_str().unwrap().starts_with("bad.ron:1:"),
        "{v}"
    );
    // A usage error under --json is an error event too.
    let o = kinescope(
        tmp.path(),
        &["render", "s.ron", "--json", "--format", "tiff"],
    );
    assert_eq!(o.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["event"], "error");
    assert!(v["message"].as_str().unwrap().contains("tiff"), "{v}");
    // `bench --json` names a file: its usage errors are text alone.
    let o = kinescope(tmp.path(), &["bench", "--quick", "--json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: a value is required for '--json <FILE>'"),
        "{err}"
    );
    // A resume with nothing to do still starts and ends.
    let run = |args: &[&str]| kinescope(tmp.path(), args);
    assert!(run(&["render", "s.ron", "--out", "r"]).status.success());
    let o = run(&["render", "s.ron", "--out", "r", "--resume", "--json"]);
    let kinds: Vec<String> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["event"].to_string())
        .collect();
    assert_eq!(kinds, [r#""resume""#, r#""start""#, r#""done""#]);
    // A log collector that goes away does not stop the render.
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args([
            "render", "s.ron", "--out", "closed", "--width", "64", "--height", "48",
        ])
        .env("KINESCOPE_PROGRESS_EVERY", "0")
        .current_dir(tmp.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    assert!(child.wait().unwrap().success());
    assert_eq!(
        files(&tmp.path().join("closed")).len(),
        4,
        "three frames and the manifest"
    );
}

#[test]
fn watch_refuses_a_bad_command_line_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    for (args, want) in [
        (
            &["--exposure", "nan"][..],
            "error: --exposure: must be a number of stops in -64..=64, got NaN\n",
        ),
        (
            &["--spp", "0"][..],
            "error: --spp: must be in 1..=65536, got 0\n",
        ),
        (
            &["--out", "shots/a_####.exr"][..],
            "error: --out shots/a_####.exr: watch writes frame_NNNN.png files into a folder (patterns and single files are for render)\n",
        ),
        (
            &["--out", "still.png"][..],
            "error: --out still.png: watch writes frame_NNNN.png files into a folder (patterns and single files are for render)\n",
        ),
        (
            &["--out", "x.jpg"][..],
            "error: --out `x.jpg`: Kinescope writes frames as .png and .exr files, not .jpg\n",
        ),
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_kinescope"))
            .args(["watch", "s.ron"])
            .args(args)
            .current_dir(tmp.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if std::time::Instant::now() > deadline {
                child.kill().unwrap();
                panic!("watch {args:?} kept watching");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        let mut err = String::new();
        use std::io::Read;
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert_eq!(status.code(), Some(1), "{args:?}");
        assert_eq!(err, want);
    }
}

#[test]
fn merge_names_missing_shards_and_missing_folders() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    for i in ["0/3", "2/3"] {
        let o = kinescope(
            tmp.path(),
            &["render", "s.ron", "--out", "p/f_###.png", "--shard", i],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = kinescope(tmp.path(), &["manifest", "merge", "p/f_###.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "warning: no manifest of shard(s) 1 of 3: their frames are not in the merge\n"
    );
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "2 frame(s) in p/f_###.manifest.json\n"
    );
    let o = kinescope(tmp.path(), &["manifest", "merge", "nowhere"]);
    assert_eq!(stderr(&o), "error: nowhere: no such folder\n");
    let o = kinescope(tmp.path(), &["manifest", "merge", "p"]);
    assert_eq!(
        stderr(&o),
        "error: p: no manifest of this version (manifest.json, manifest.shard-I-of-N.json) to merge\n"
    );
}
