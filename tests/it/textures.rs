//! UV parametrisations, image textures (texel centres, bilinear, wrap, sRGB), procedural
//! textures, bump and normal mapping, and OBJ meshes.

use kinescope::accel::{Geometry, Instance};
use kinescope::geometry::Shape;
use kinescope::math::{Aabb, Ray, Vec2, Vec3, Vec3A};
use kinescope::motion::Placement;
use kinescope::shading::image::{Image, Wrap, srgb_to_linear};
use kinescope::transform::Transform;

use crate::util::{load_error, make, render, scene};

/// The surface where a ray from `origin` along `dir` meets `shape` (untransformed).
fn surface_at(shape: Shape, origin: Vec3A, dir: Vec3A) -> kinescope::accel::Surface {
    let bounds = shape.local_bounds();
    let inst = Instance {
        shape,
        placement: Placement::fixed(&Transform::IDENTITY),
        material: 0,
        object: 1,
    };
    let geom = match bounds {
        Some(b) => Geometry::build(vec![inst], &[b], vec![]),
        None => Geometry::build(vec![], &[], vec![inst]),
    };
    let r = Ray::new(origin, dir, 0.0);
    let hit = geom.intersect(&r).expect("hit");
    geom.surface(&r, &hit)
}

fn close2(a: Vec2, b: Vec2) -> bool {
    (a - b).abs().max_element() < 1e-5
}

#[test]
fn uv_at_known_points_of_every_shape() {
    let sphere = || Shape::Sphere { radius: 2.0 };
    // Sphere: u = φ / 2π around +Y from +X towards -Z, v = 1 - θ / π (1 at the north pole).
    let s = surface_at(sphere(), Vec3A::new(5., 0., 0.), -Vec3A::X);
    assert!(close2(s.uv, Vec2::new(0.0, 0.5)), "{:?}", s.uv);
    let s = surface_at(sphere(), Vec3A::new(0., 0., 5.), -Vec3A::Z);
    assert!(close2(s.uv, Vec2::new(0.75, 0.5)), "{:?}", s.uv);
    // Seen from +Z, u grows to the right (+X) and v upwards (+Y): an upright, unmirrored map.
    assert!(
        s.dpdu.x > 0.0 && s.dpdv.y > 0.0,
        "{:?} {:?}",
        s.dpdu,
        s.dpdv
    );
    let s = surface_at(sphere(), Vec3A::new(0., 5., 0.), -Vec3A::Y);
    assert!((s.uv.y - 1.0).abs() < 1e-5, "north pole {:?}", s.uv);
    let s = surface_at(sphere(), Vec3A::new(-5., 1e-4, 0.), Vec3A::X);
    assert!((s.uv.x - 0.5).abs() < 1e-4);
    // Plane y = 0: uv are coordinates in its tangent frame (x, -z).
    let s = surface_at(
        Shape::Plane { normal: Vec3::Y },
        Vec3A::new(2., 1., -3.),
        -Vec3A::Y,
    );
    assert!(close2(s.uv, Vec2::new(2.0, 3.0)), "{:?}", s.uv);
    // Box: per face, u × v = outward normal and v = +Y on side faces. On +X, u runs
    // along -Z: (0.5, 0.2, -0.1) has u = 0.5 - (-0.1), v = 0.2 - (-0.5).
    let cube = || Shape::Cuboid {
        min: Vec3::splat(-0.5),
        max: Vec3::splat(0.5),
    };
    let s = surface_at(cube(), Vec3A::new(3., 0.2, -0.1), -Vec3A::X);
    assert!(close2(s.uv, Vec2::new(0.6, 0.7)), "{:?}", s.uv);
    for (o, d) in [
        (Vec3A::X, -Vec3A::X),
        (-Vec3A::X, Vec3A::X),
        (Vec3A::Y, -Vec3A::Y),
        (-Vec3A::Y, Vec3A::Y),
        (Vec3A::Z, -Vec3A::Z),
        (-Vec3A::Z, Vec3A::Z),
    ] {
        let s = surface_at(cube(), o * 3.0 + Vec3A::new(0.1, 0.1, 0.1), d);
        assert!(
            (s.dpdu.cross(s.dpdv) - s.n_geom).length() < 1e-6,
            "face {o:?}"
        );
        assert!(
            s.uv.cmpge(Vec2::ZERO).all() && s.uv.cmple(Vec2::ONE).all(),
            "face {o:?}: {:?}",
            s.uv
        );
    }
    // Triangle: barycentrics of the second and third corners.
    let tri = Shape::Triangle {
        v: [Vec3::ZERO, Vec3::X, Vec3::Y],
    };
    let s = surface_at(tri, Vec3A::new(0.2, 0.3, 1.), -Vec3A::Z);
    assert!(close2(s.uv, Vec2::new(0.2, 0.3)), "{:?}", s.uv);
    // Mesh with uvs: interpolated.
    let mesh = kinescope::geometry::Mesh::new(
        vec![Vec3A::ZERO, Vec3A::new(2., 0., 0.), Vec3A::new(0., 2., 0.)],
        vec![],
        vec![
            Vec2::new(0.5, 0.5),
            Vec2::new(1.0, 0.5),
            Vec2::new(0.5, 1.0),
        ],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let s = surface_at(
        Shape::Mesh(std::sync::Arc::new(mesh)),
        Vec3A::new(1.0, 0.5, 1.),
        -Vec3A::Z,
    );
    assert!(close2(s.uv, Vec2::new(0.75, 0.625)), "{:?}", s.uv);
}

fn checker_png(dir: &std::path::Path) -> std::path::PathBuf {
    // 2 x 2: red, green / blue, white (top row first).
    let img = image::RgbImage::from_fn(2, 2, |x, y| match (x, y) {
        (0, 0) => image::Rgb([255, 0, 0]),
        (1, 0) => image::Rgb([0, 255, 0]),
        (0, 1) => image::Rgb([0, 0, 255]),
        _ => image::Rgb([255, 255, 255]),
    });
    let p = dir.join("tex.png");
    img.save(&p).unwrap();
    p
}

#[test]
fn image_lookups_at_texel_centres_between_them_and_across_the_edge() {
    let dir = tempfile::tempdir().unwrap();
    let img = load_image(&checker_png(dir.path()), true).unwrap();
    let (red, green, blue, white) = (Vec3A::X, Vec3A::Y, Vec3A::Z, Vec3A::ONE);
    // Texel centres (v up: the top row is at v = 0.75).
    assert_eq!(img.sample(Vec2::new(0.25, 0.75), Wrap::Clamp), red);
    assert_eq!(img.sample(Vec2::new(0.75, 0.75), Wrap::Clamp), green);
    assert_eq!(img.sample(Vec2::new(0.25, 0.25), Wrap::Clamp), blue);
    assert_eq!(img.sample(Vec2::new(0.75, 0.25), Wrap::Clamp), white);
    // Half-way between red and green, and at the centre of all four.
    assert!((img.sample(Vec2::new(0.5, 0.75), Wrap::Clamp) - (red + green) * 0.5).length() < 1e-6);
    assert!(
        (img.sample(Vec2::new(0.5, 0.5), Wrap::Clamp) - (red + green + blue + white) * 0.25)
            .length()
            < 1e-6
    );
    // At the left edge: clamp keeps red, repeat blends with the right column (green).
    assert_eq!(img.sample(Vec2::new(0.0, 0.75), Wrap::Clamp), red);
    assert!((img.sample(Vec2::new(0.0, 0.75), Wrap::Repeat) - (red + green) * 0.5).length() < 1e-6);
    assert_eq!(img.sample(Vec2::new(1.25, 0.75), Wrap::Repeat), red);
    assert_eq!(img.sample(Vec2::new(1.25, 0.75), Wrap::Mirror), green);
}

#[test]
fn srgb_images_are_decoded_to_linear() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("grey.png");
    image::RgbImage::from_pixel(1, 1, image::Rgb([128, 188, 255]))
        .save(&p)
        .unwrap();
    let srgb = load_image(&p, true).unwrap().texels[0];
    // IEC 61966-2-1: 128 -> 0.21586, 188 -> 0.50289.
    assert!(
        (srgb.x - 0.215_86).abs() < 1e-5 && (srgb.y - 0.502_89).abs() < 1e-5 && srgb.z == 1.0,
        "{srgb:?}"
    );
    assert_eq!(srgb.x, srgb_to_linear(128.0 / 255.0));
    let raw = load_image(&p, false).unwrap().texels[0];
    assert!(
        (raw.x - 128.0 / 255.0).abs() < 1e-7,
        "data images stay linear"
    );
}

#[test]
fn an_image_texture_colours_a_plane_in_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    checker_png(dir.path());
    // Looking straight down at the plane y = 0 over [0,1]²: uv = (x, -z).
    let text = make(
        "width: 32, height: 32, samples: 4, ambient: (1, 1, 1)",
        "position: (0.5, 1, -0.5), look_at: (0.5, 0, -0.5), up: (0, 0, -1), fov: 53.13",
        r#"(name: "tex", diffuse: Image(path: "tex.png", wrap: Clamp))"#,
        "",
        r#"(name: "floor", shape: Plane(), material: "tex")"#,
    );
    let path = dir.path().join("s.ron");
    std::fs::write(&path, &text).unwrap();
    let mut s = kinescope::load_file(&path).unwrap();
    assert_eq!(s.dependencies(), vec![dir.path().join("tex.png")]);
    let (film, _) = render(&mut s, 0);
    // Image top-left (red) appears at the top-left of the frame (far -z = up).
    let tl = film.get(4, 4);
    assert!(tl.x > 0.9 && tl.y < 0.1 && tl.z < 0.1, "{tl:?}");
    let br = film.get(27, 27);
    assert!(br.min_element() > 0.9, "{br:?}");
}

#[test]
fn procedural_textures_vary_and_stay_in_their_colour_range() {
    use kinescope::shading::Texture;
    let (a, b) = (Vec3A::new(0.9, 0.9, 0.85), Vec3A::new(0.2, 0.2, 0.25));
    for t in [
        Texture::Marble {
            a,
            b,
            scale: 2.0,
            turbulence: 5.0,
            octaves: 5,
        },
        Texture::Wood {
            a,
            b,
            scale: 4.0,
            turbulence: 0.3,
        },
        Texture::Noise {
            a,
            b,
            scale: 3.0,
            octaves: 4,
        },
    ] {
        let vals: Vec<Vec3A> = (0..500)
            .map(|i| {
                let p = Vec3A::new(
                    i as f32 * 0.037,
                    (i as f32 * 0.71).sin(),
                    (i as f32 * 0.013).cos(),
                );
                t.eval(Vec2::ZERO, p)
            })
            .collect();
        let lo = b.min(a) - 1e-5;
        let hi = b.max(a) + 1e-5;
        assert!(
            vals.iter().all(|v| v.cmpge(lo).all() && v.cmple(hi).all()),
            "{t:?} out of range"
        );
        let mean = vals.iter().fold(Vec3A::ZERO, |s, v| s + *v) / vals.len() as f32;
        let var = vals.iter().map(|v| (*v - mean).x.powi(2)).sum::<f32>() / vals.len() as f32;
        assert!(var > 1e-3, "{t:?} is nearly constant: {var}");
    }
}

fn grazing_plane(bump: &str) -> Vec<f32> {
    let mut s = scene(&make(
        "width: 48, height: 32, samples: 4",
        "position: (0, 3, 3), look_at: (0, 0, 0), fov: 40",
        &format!(r#"(name: "m", diffuse: Rgb(0.8, 0.8, 0.8){bump})"#),
        "Directional(direction: (1, -0.15, 0), intensity: 3)",
        r#"(name: "floor", shape: Plane(), material: "m")"#,
    ));
    let (film, _) = render(&mut s, 0);
    film.pixels.iter().map(|p| p.x).collect()
}

fn variance(v: &[f32]) -> f32 {
    let m = v.iter().sum::<f32>() / v.len() as f32;
    v.iter().map(|x| (x - m).powi(2)).sum::<f32>() / v.len() as f32
}

#[test]
fn bump_mapping_varies_brightness_under_a_grazing_light() {
    let flat = grazing_plane("");
    let bumpy = grazing_plane(", bump: Noise(scale: 6, strength: 1.0)");
    assert!(
        variance(&flat) < 1e-9,
        "a flat plane under a directional light is uniform"
    );
    assert!(variance(&bumpy) > 1e-3, "bumps show: {}", variance(&bumpy));
}

#[test]
fn bump_mapping_leaves_the_silhouette_pixel_identical() {
    let text = |bump: &str| {
        make(
            "width: 40, height: 40, samples: 4, background: (0, 1, 0)",
            "position: (0, 0, 5), look_at: (0, 0, 0), fov: 30",
            &format!(r#"(name: "m", diffuse: Rgb(0.8, 0.2, 0.2){bump})"#),
            "Point(position: (3, 3, 5), intensity: 60)",
            r#"(name: "ball", shape: Sphere(radius: 1), material: "m")"#,
        )
    };
    let (plain, _) = render(&mut scene(&text("")), 0);
    let (bumpy, _) = render(&mut scene(&text(", bump: Noise(scale: 8, strength: 2)")), 0);
    let bg = Vec3A::new(0.0, 1.0, 0.0);
    let mask = |f: &kinescope::film::Film| f.pixels.iter().map(|p| *p == bg).collect::<Vec<bool>>();
    assert_eq!(mask(&plain), mask(&bumpy));
    assert!(plain.pixels != bumpy.pixels, "the shading did change");
}

#[test]
fn height_and_normal_maps_load_and_perturb_shading() {
    let assets = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/assets");
    let text = |bump: &str| {
        format!(
            r#"Scene(version: 1, render: (width: 32, height: 32, samples: 4),
            camera: (position: (0.5, 1, -0.5), look_at: (0.5, 0, -0.5), up: (0, 0, -1), fov: 53.13),
            materials: [(name: "m", diffuse: Rgb(0.8, 0.8, 0.8){bump})],
            lights: [Directional(direction: (1, -0.3, 0.2), intensity: 3)],
            entities: [(name: "floor", shape: Plane(), material: "m")])"#
        )
    };
    let render_at = |bump: &str| {
        let path = std::path::Path::new(assets).join("test_bump.ron");
        let mut s = kinescope::load_str(&text(bump), &path).unwrap();
        render(&mut s, 0)
            .0
            .pixels
            .iter()
            .map(|p| p.x)
            .collect::<Vec<f32>>()
    };
    let flat = render_at("");
    let height = render_at(r#", bump: Height(path: "bricks_height.png", strength: 0.05)"#);
    let normal = render_at(r#", bump: Normal(path: "bricks_normal.png")"#);
    assert!(variance(&flat) < 1e-9);
    assert!(variance(&height) > 1e-4, "{}", variance(&height));
    assert!(variance(&normal) > 1e-4, "{}", variance(&normal));
}

const CUBE_OBJ: &str = "# unit cube
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 4 8 7 3
f 1 5 8 4
f 2 3 7 6
";

fn obj_scene(dir: &std::path::Path, obj: &str, entities: &str) -> Result<kinescope::Stage, String> {
    std::fs::write(dir.join("cube.obj"), obj).unwrap();
    let text = make("width: 16, height: 16, samples: 1", "", "", "", entities);
    let path = dir.join("s.ron");
    std::fs::write(&path, &text).unwrap();
    kinescope::load_file(&path).map_err(|e| e.to_string())
}

#[test]
fn obj_meshes_load_with_counts_bounds_and_hits_and_instances_share_one_bvh() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = obj_scene(
        dir.path(),
        CUBE_OBJ,
        r#"(name: "a", shape: Obj(path: "cube.obj")), (name: "b", shape: Obj(path: "cube.obj"), transform: (translate: (5, 0, 0)))"#,
    )
    .unwrap();
    assert_eq!(s.summary().triangles, 24, "two instances of 12 triangles");
    let snap = s.snapshot(0).unwrap();
    let meshes: Vec<&std::sync::Arc<kinescope::geometry::Mesh>> =
        snap.geometry.meshes.iter().map(|i| &i.shape).collect();
    assert_eq!(meshes.len(), 2);
    assert!(
        std::sync::Arc::ptr_eq(meshes[0], meshes[1]),
        "instances share one mesh and BVH"
    );
    assert_eq!(meshes[0].triangles.len(), 12);
    assert_eq!(
        meshes[0].bounds,
        Aabb::new(Vec3A::splat(-1.0), Vec3A::splat(1.0))
    );
    let r = Ray::new(Vec3A::new(5.0, 0.25, -4.0), Vec3A::Z, 0.0);
    let hit = snap.geometry.intersect(&r).unwrap();
    assert!((hit.local.t - 3.0).abs() < 1e-5);
    let surf = snap.geometry.surface(&r, &hit);
    assert!(
        (surf.n_geom - Vec3A::new(0., 0., -1.)).length() < 1e-5,
        "outward face normal {:?}",
        surf.n_geom
    );
}

#[test]
fn obj_errors_name_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let ent = r#"(name: "mesh", shape: Obj(path: "cube.obj"))"#;
    let d = dir.path().display().to_string();
    let e = obj_scene(dir.path(), &CUBE_OBJ.replace("v 1 1 -1", "v 1 one -1"), ent).unwrap_err();
    assert_eq!(
        e.split(" (").next().unwrap(),
        format!(r#"{d}/s.ron: entity "mesh": shape.path: {d}/cube.obj:4: `one` is not a number"#)
    );
    let e = obj_scene(dir.path(), &CUBE_OBJ.replace("f 2 3 7 6", "f 2 3 7 9"), ent).unwrap_err();
    assert!(
        e.contains("cube.obj:15: vertex index 9 is out of range (1..=8 defined so far)"),
        "{e}"
    );
    let e = obj_scene(dir.path(), &CUBE_OBJ.replace("v 1 1 1", "v 1 nan 1"), ent).unwrap_err();
    assert!(
        e.contains("cube.obj:8: coordinate `nan` is not finite"),
        "{e}"
    );
    let e = load_error(&make(
        "",
        "",
        "",
        "",
        r#"(name: "mesh", shape: Obj(path: "missing.obj"))"#,
    ));
    assert!(
        e.starts_with(r#"test.ron: entity "mesh": shape.path: missing.obj: No such file"#),
        "{e}"
    );
}

/// Film bytes are the exact nearest sRGB level: every level edge (computed in double
/// precision) is where the byte steps up, and single-precision `powf` agrees everywhere
/// except within rounding of a half level.
#[test]
fn srgb_encoding_rounds_to_the_nearest_level() {
    use kinescope::film::{encode_srgb8, linear_to_srgb};
    let exact = |c: f32| {
        let c = c as f64;
        let v = if c <= 0.003_130_8 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        };
        v * 255.0
    };
    // The byte steps exactly at each level's lower edge.
    let mut edges = 0;
    let mut c = 0.0f32;
    for k in 1..=255u32 {
        // Bisect for the edge of level k over the bit patterns of [0, 1].
        let (mut lo, mut hi) = (c.to_bits(), 1.0f32.to_bits());
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if u32::from(encode_srgb8(f32::from_bits(mid))) >= k {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let (below, at) = (f32::from_bits(lo), f32::from_bits(hi));
        assert_eq!(u32::from(encode_srgb8(at)), k, "level {k}");
        assert_eq!(u32::from(encode_srgb8(below)), k - 1, "level {k}");
        assert!(
            exact(at) >= k as f64 - 0.5 && exact(below) < k as f64 - 0.5,
            "level {k}"
        );
        edges += 1;
        c = at;
    }
    assert_eq!(edges, 255);
    // Against the single-precision formula on a million values spread over [0, 1].
    let mut near_ties = 0;
    for i in 0..1_000_000u32 {
        let c = f32::from_bits((i as u64 * 0x3f80_0000 / 1_000_000) as u32);
        let reference = (linear_to_srgb(c) * 255.0 + 0.5) as u8;
        let got = encode_srgb8(c);
        if got != reference {
            let e = exact(c);
            assert!(
                got.abs_diff(reference) == 1 && (e - e.floor() - 0.5).abs() < 1e-4,
                "{c}: {got} vs {reference}"
            );
            near_ties += 1;
        }
    }
    assert!(near_ties < 100, "{near_ties}");
    // Clamping and non-finite values.
    assert_eq!(
        [
            -1.0,
            0.0,
            1.0,
            2.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY
        ]
        .map(encode_srgb8),
        [0, 0, 255, 255, 0, 0, 0]
    );
}

fn load_image(path: &std::path::Path, srgb: bool) -> kinescope::Result<Image> {
    let bytes = std::fs::read(path).unwrap();
    Image::decode(path, &bytes, srgb, kinescope::scene::DEFAULT_MAX_TEXELS)
}

#[test]
fn an_emission_map_multiplies_the_emission_per_channel() {
    // A glowing floor seen from above, no lights: each checker square glows in its own
    // colour times the emission.
    let text = crate::util::make(
        "width: 16, height: 16, samples: 1, filter_textures: false",
        "position: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), projection: Orthographic(height: 2)",
        "(name: \"sign\", diffuse: Rgb(0, 0, 0), emission: (2, 2, 2), emission_map: Checker(even: (1, 0, 0), odd: (0, 0.5, 1), size: 1.0))",
        "",
        "(name: \"floor\", shape: Plane(), material: \"sign\")",
    );
    let (film, _) = crate::util::render(&mut crate::util::scene(&text), 0);
    // The view spans four squares; diagonal ones are alike, one pair each colour.
    let at = |px: u32, py: u32| film.get(px, py);
    let even = kinescope::math::Vec3A::new(2.0, 0.0, 0.0);
    let odd = kinescope::math::Vec3A::new(0.0, 1.0, 2.0);
    let (a, b) = (at(4, 4), at(12, 4));
    assert_eq!((a, b), (at(12, 12), at(4, 12)), "diagonals alike");
    assert!(
        (a == even && b == odd) || (a == odd && b == even),
        "{a} and {b}, against {even} and {odd}"
    );
}

/// An OBJ whose faces give texture coordinates or normals only in part loads without
/// them, and the loader says so, naming the file; a whole set of them loads silently.
#[test]
fn obj_attributes_that_only_some_faces_give_are_dropped_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n";
    // Two entities share the file, and the file's mesh.
    let ent = r#"(name: "m", shape: Obj(path: "m.obj")), (name: "n", shape: Obj(path: "m.obj"))"#;
    let path = dir.path().join("s.ron");
    let text = make("width: 8, height: 8, samples: 1", "", "", "", ent);
    std::fs::write(&path, text).unwrap();
    let mut loader = kinescope::scene::Loader::default();
    let mut load = |obj: &str| {
        std::fs::write(dir.path().join("m.obj"), obj).unwrap();
        loader.load_file(&path).unwrap();
        (loader.warnings.clone(), loader.meshes_reused)
    };
    let whole = format!("{quad}f 1/1/1 2/2/1 3/3/1 4/4/1\n");
    // (Reused counts meshes an earlier load built: none yet, though two entities share
    // this one.)
    assert_eq!(load(&whole), (Vec::<String>::new(), 0));
    // A second face without `vt` and `vn`.
    let part = format!("{quad}v 2 0 0\nf 1/1/1 2/2/1 3/3/1 4/4/1\nf 2 5 3\n");
    let m = dir.path().join("m.obj").display().to_string();
    let some = |what: &str| format!("{m}: only some faces give {what}");
    let want = vec![
        some(
            "texture coordinates (vt): none are used, and textures fall back to the triangles' own coordinates",
        ),
        some("normals (vn): none are used, and the mesh is flat shaded"),
    ];
    // Said once, though two entities use the mesh.
    assert_eq!(load(&part), (want.clone(), 0));
    // Loaded again by the same loader (as `kinescope watch` does), the mesh comes from
    // the cache, and its warnings with it.
    assert_eq!(load(&part), (want, 1));
    // A zero normal, and a degenerate triangle.
    let bad = format!("{quad}vn 0 0 0\nf 1/1/2 2/2/1 3/3/1 4/4/1\nf 1 2 4\nf 1 2 1\n");
    let (warnings, _) = load(&bad);
    assert_eq!(
        warnings,
        [
            some(
                "texture coordinates (vt): none are used, and textures fall back to the triangles' own coordinates"
            ),
            some("normals (vn): none are used, and the mesh is flat shaded"),
            format!("{m}: 1 of its 4 triangles is degenerate (zero area) and left out"),
        ]
    );
    let whole_bad = format!("{quad}vn 0 0 0\nf 1/1/2 2/2/1 3/3/1 4/4/1\n");
    let (warnings, _) = load(&whole_bad);
    assert_eq!(
        warnings,
        [format!(
            "{m}: a normal (vn) is zero or not finite: none are used, and the mesh is flat shaded"
        )]
    );
    // The same bytes under another name, read by the same loader (the mesh comes from
    // its cache): the warnings name the file the scene now reads.
    std::fs::write(dir.path().join("other.obj"), &whole_bad).unwrap();
    let renamed = std::fs::read_to_string(&path)
        .unwrap()
        .replace("m.obj", "other.obj");
    std::fs::write(&path, renamed).unwrap();
    loader.load_file(&path).unwrap();
    assert_eq!(loader.meshes_reused, 1);
    let other = dir.path().join("other.obj").display().to_string();
    assert_eq!(
        loader.warnings,
        [format!(
            "{other}: a normal (vn) is zero or not finite: none are used, and the mesh is flat shaded"
        )]
    );
    let back = std::fs::read_to_string(&path)
        .unwrap()
        .replace("other.obj", "m.obj");
    std::fs::write(&path, back).unwrap();
    // All degenerate: an error that says so.
    std::fs::write(
        dir.path().join("m.obj"),
        "v 0 0 0\nv 1 0 0\nf 1 2 1\nf 2 2 1\n",
    )
    .unwrap();
    let e = kinescope::load_file(&path)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with(&format!(
            "{m}: all 2 of its triangles are degenerate (zero area)"
        )),
        "{e}"
    );
}
