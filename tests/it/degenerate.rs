//! Degenerate inputs found by fuzzing: many coincident primitives, a repeated face, one
//! huge polygon. The BVH builds (per frame for the top level, per mesh at load) must stay
//! O(n log n) and shallow on them, and must not recurse as deep as the input is long: a
//! stack overflow cannot be caught, so it would abort `kinescope render` and `watch`.
//! These run on test threads (2 MiB stacks) and rayon workers on purpose.

use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

use kinescope::math::{Ray, Vec3A};

use crate::util::{make, render, scene};

/// log2 of `n`, rounded up.
fn log2(n: usize) -> usize {
    (n as f64).log2().ceil() as usize
}

/// 100,000 unit spheres at one point: the top-level BVH builds shallow, a ray down the
/// axis hits one of them at the analytic distance (4 from z = 5), and a frame renders.
#[test]
fn a_hundred_thousand_coincident_spheres_build_shallow_and_render() {
    let n = 100_000;
    let mut entities = String::with_capacity(n * 80);
    for i in 0..n {
        writeln!(
            entities,
            "(name: \"s{i}\", shape: Sphere(radius: 1.0), transform: (translate: (0.0, 0.0, 0.0))),"
        )
        .unwrap();
    }
    let text = make(
        "width: 4, height: 4, samples: 1, max_depth: 1",
        "position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0)",
        "",
        "Point(position: (0.0, 3.0, 5.0), intensity: 10.0)",
        &entities,
    );
    let mut stage = scene(&text);
    let start = Instant::now();
    let snap = stage.snapshot(0).unwrap();
    let built = start.elapsed();
    let geom = &snap.geometry;
    assert_eq!(geom.bounded_len(), n);
    let top = geom.top.as_ref().expect("a top-level BVH");
    let depth = top.depth();
    assert!(depth <= log2(n), "top-level depth {depth} for {n} spheres");
    let ray = Ray::new(Vec3A::new(0.0, 0.0, 5.0), Vec3A::NEG_Z, snap.time_open);
    let hit = geom.intersect(&ray).expect("the spheres are hit");
    assert!((hit.local.t - 4.0).abs() < 1e-5, "t = {}", hit.local.t);
    // Every one of them is an occluder of a segment through the centre.
    let mut cache = kinescope::accel::Occluder::NONE;
    assert!(geom.occluded(&ray, &mut cache));
    // A frame: every camera ray meets all 100,000 spheres, so keep it tiny.
    let start = Instant::now();
    let (film, _) = render(&mut stage, 0);
    eprintln!(
        "{n} coincident spheres: frame build {built:?}, render {:?}",
        start.elapsed()
    );
    // The centre pixels see a lit sphere, not the (black) background.
    assert!(film.get(2, 2).max_element() > 0.0);
}

/// An OBJ of `faces` copies of `f 1 2 3` over the triangle (0,0,0), (1,0,0), (0,1,0).
fn repeated_face_obj(faces: usize) -> String {
    let mut text = String::with_capacity(faces * 8 + 64);
    text.push_str("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for _ in 0..faces {
        text.push_str("f 1 2 3\n");
    }
    text
}

/// A million copies of one face: the mesh BVH loads in seconds, O(log n) deep, and a
/// ray hits the face at the analytic distance.
#[test]
fn a_million_coincident_triangles_load_quickly_into_a_shallow_bvh() {
    let n = 1_000_000;
    let text = repeated_face_obj(n);
    let start = Instant::now();
    let (mesh, warnings) =
        kinescope::scene::obj::parse(Path::new("repeated.obj"), &text).expect("loads");
    assert!(warnings.is_empty(), "{warnings:?}");
    eprintln!("{n} repeated faces: loaded in {:?}", start.elapsed());
    assert_eq!(mesh.triangles.len(), n);
    let depth = mesh.bvh.depth();
    assert!(depth <= log2(n), "mesh BVH depth {depth} for {n} faces");
    let o = Vec3A::new(0.25, 0.25, 2.0);
    let hit = mesh.intersect(o, Vec3A::NEG_Z, f32::INFINITY).expect("hit");
    assert!((hit.t - 2.0).abs() < 1e-6, "t = {}", hit.t);
    assert!(mesh.occluder(o, Vec3A::NEG_Z, 3.0).is_some());
    assert!(
        mesh.intersect(Vec3A::new(0.75, 0.75, 2.0), Vec3A::NEG_Z, f32::INFINITY)
            .is_none()
    );
}

/// One `f` line with 100,000 vertices on a circle, fan-triangulated: its triangles'
/// boxes nest around the first vertex, which stalls PLOC the same way. It loads quickly
/// into a shallow BVH, and rays through points of the disc hit it at the right distance.
#[test]
fn a_hundred_thousand_vertex_polygon_loads_quickly_into_a_shallow_bvh() {
    let n = 100_000;
    let mut text = String::with_capacity(n * 40);
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        writeln!(text, "v {} {} 0", a.cos(), a.sin()).unwrap();
    }
    text.push('f');
    for k in 1..=n {
        write!(text, " {k}").unwrap();
    }
    text.push('\n');
    let start = Instant::now();
    let (mesh, warnings) =
        kinescope::scene::obj::parse(Path::new("polygon.obj"), &text).expect("loads");
    eprintln!("{n}-vertex polygon: loaded in {:?}", start.elapsed());
    // A few slivers at the first vertex round to degenerate and are dropped, and said to
    // be.
    assert!(
        mesh.triangles.len() > n - 100,
        "{} triangles",
        mesh.triangles.len()
    );
    let dropped = n - 2 - mesh.triangles.len();
    assert!(dropped > 0);
    assert_eq!(
        warnings,
        [format!(
            "{dropped} of its {} triangles {} degenerate (zero area) and left out",
            n - 2,
            if dropped == 1 { "is" } else { "are" }
        )]
    );
    // Logarithmic, not a chain (which would be thousands deep): the four-wide tree
    // opens its largest boxes first, and around the shared vertex those nest, so it
    // keeps more levels than a balanced tree would (20 here, against 17).
    let depth = mesh.bvh.depth();
    assert!(depth <= 2 * log2(n), "mesh BVH depth {depth} for a {n}-gon");
    for (x, y) in [(0.05, 0.2), (0.5, -0.3), (-0.9, 0.1), (0.1, 0.99)] {
        let hit = mesh.intersect(Vec3A::new(x, y, 1.5), Vec3A::NEG_Z, f32::INFINITY);
        let t = hit.unwrap_or_else(|| panic!("({x}, {y}) missed")).t;
        assert!((t - 1.5).abs() < 1e-5, "t = {t}");
    }
    assert!(
        mesh.intersect(Vec3A::new(0.8, 0.8, 1.5), Vec3A::NEG_Z, f32::INFINITY)
            .is_none()
    );
}
