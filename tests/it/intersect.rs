//! Ray–shape intersections against analytic values.

use kinescope::accel::{Geometry, Instance};
use kinescope::geometry::{Shape, aabox, plane, sphere, triangle};
use kinescope::math::{Quat, Ray, Vec3, Vec3A};
use kinescope::motion::Placement;
use kinescope::transform::Transform;

use crate::util::Range;

const INF: f32 = f32::INFINITY;

fn v(x: f32, y: f32, z: f32) -> Vec3A {
    Vec3A::new(x, y, z)
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 * b.abs().max(1.0)
}

#[test]
fn sphere_front_hit_distance() {
    let h = sphere::intersect(v(0., 0., -5.), v(0., 0., 1.), 1.0, INF).unwrap();
    assert!(close(h.t, 4.0), "{}", h.t);
    // An unnormalised direction scales t: the parameter, not the distance, is returned.
    let h = sphere::intersect(v(0., 0., -5.), v(0., 0., 2.), 1.0, INF).unwrap();
    assert!(close(h.t, 2.0), "{}", h.t);
    // Off-axis: x = 0.6 meets the sphere at z = -0.8.
    let h = sphere::intersect(v(0.6, 0., -5.), v(0., 0., 1.), 1.0, INF).unwrap();
    assert!(close(h.t, 4.2), "{}", h.t);
}

#[test]
fn sphere_tangent_inside_behind_and_range() {
    // Tangent ray grazes at t = 5; slightly outside misses.
    let h = sphere::intersect(v(1.0, 0., -5.), v(0., 0., 1.), 1.0, INF).unwrap();
    assert!(close(h.t, 5.0), "{}", h.t);
    assert!(sphere::intersect(v(1.001, 0., -5.), v(0., 0., 1.), 1.0, INF).is_none());
    // From the centre the only root ahead is the radius.
    let h = sphere::intersect(v(0., 0., 0.), v(0., 1., 0.), 2.5, INF).unwrap();
    assert!(close(h.t, 2.5));
    // Sphere behind the origin.
    assert!(sphere::intersect(v(0., 0., 5.), v(0., 0., 1.), 1.0, INF).is_none());
    // t_max cuts the hit off.
    assert!(sphere::intersect(v(0., 0., -5.), v(0., 0., 1.), 1.0, 3.99).is_none());
    // Far away origin: no cancellation (t = 1e4 - 1).
    let h = sphere::intersect(v(0., 0., -1e4), v(0., 0., 1.), 1.0, INF).unwrap();
    assert!(close(h.t, 9999.0), "{}", h.t);
}

#[test]
fn plane_hits_parallel_and_behind() {
    let n = Vec3A::Y;
    let h = plane::intersect(v(0., 2., 0.), v(0., -1., 0.), n, INF).unwrap();
    assert!(close(h.t, 2.0));
    let h = plane::intersect(v(3., 2., 1.), v(1., -1., 0.), n, INF).unwrap();
    assert!(close(h.t, 2.0));
    assert!(
        plane::intersect(v(0., 2., 0.), v(1., 0., 0.), n, INF).is_none(),
        "parallel"
    );
    assert!(
        plane::intersect(v(0., 2., 0.), v(0., 1., 0.), n, INF).is_none(),
        "behind"
    );
    // Seen from below the plane is hit too (it is two-sided).
    let h = plane::intersect(v(0., -1., 0.), v(0., 1., 0.), n, INF).unwrap();
    assert!(close(h.t, 1.0));
}

#[test]
fn triangle_inside_edges_and_outside() {
    let (a, b, c) = (v(0., 0., 0.), v(1., 0., 0.), v(0., 1., 0.));
    let d = v(0., 0., -1.);
    let h = triangle::intersect(v(0.25, 0.25, 1.), d, a, b, c, INF).unwrap();
    assert!(close(h.t, 1.0) && close(h.b1, 0.25) && close(h.b2, 0.25));
    // On an edge and at a vertex: still hits.
    let h = triangle::intersect(v(0.5, 0.0, 1.), d, a, b, c, INF).unwrap();
    assert!(close(h.b1, 0.5) && h.b2 == 0.0);
    assert!(triangle::intersect(v(0.0, 0.0, 2.), d, a, b, c, INF).is_some());
    // Beyond the hypotenuse and beside an edge: miss.
    assert!(triangle::intersect(v(0.6, 0.6, 1.), d, a, b, c, INF).is_none());
    assert!(triangle::intersect(v(-0.01, 0.5, 1.), d, a, b, c, INF).is_none());
    // Back side is hit as well (double-sided), parallel rays are not.
    assert!(triangle::intersect(v(0.2, 0.2, -1.), -d, a, b, c, INF).is_some());
    assert!(triangle::intersect(v(0.2, 0.2, 1.), v(1., 0., 0.), a, b, c, INF).is_none());
    // Degenerate triangles have no normal.
    assert!(triangle::normal(a, b, v(2., 0., 0.)).is_none());
}

#[test]
fn box_entry_exit_and_faces() {
    let (lo, hi) = (v(-1., -1., -1.), v(1., 1., 1.));
    let h = aabox::intersect(v(0., 0., -5.), v(0., 0., 1.), lo, hi, INF).unwrap();
    assert!(close(h.t, 4.0));
    assert_eq!(h.sub, 4, "enters through the -z face");
    let s = aabox::surface(v(0., 0., -5.), v(0., 0., 1.), lo, hi, &h);
    assert_eq!(s.n_geom, v(0., 0., -1.));
    // From inside: exits through +x.
    let h = aabox::intersect(v(0., 0., 0.), v(1., 0., 0.), lo, hi, INF).unwrap();
    assert!(close(h.t, 1.0));
    assert_eq!(h.sub, 1);
    assert!(aabox::intersect(v(0., 2., -5.), v(0., 0., 1.), lo, hi, INF).is_none());
    // A ray in the plane of a face must not produce NaN bounds.
    assert!(aabox::intersect(v(0., 1.5, -5.), v(0., 0., 1.), lo, hi, INF).is_none());
}

fn instance(shape: Shape, t: Transform) -> Instance {
    Instance {
        shape,
        placement: Placement::fixed(&t),
        material: 0,
        object: 1,
    }
}

/// A frame of the one bounded instance `inst`, with bounds that contain it at every time
/// (`reach`: how far from the origin it goes), as the renderer gets it.
fn frame_of(inst: Instance, reach: f32) -> Geometry {
    let bounds = kinescope::math::Aabb::new(Vec3A::splat(-reach), Vec3A::splat(reach));
    Geometry::build(vec![inst], &[bounds], vec![])
}

/// The nearest hit of `r` with the frame's one instance, through the production path:
/// single rays, packets (the ray in every lane) and shadow rays agree.
fn hit_t(geom: &Geometry, r: &Ray) -> Option<f32> {
    let single = geom.intersect(r).map(|h| h.local.t);
    for packet in geom.intersect4(&[*r; 4]) {
        assert_eq!(packet.map(|h| h.local.t), single, "{r:?}");
    }
    let mut cache = kinescope::accel::Occluder::NONE;
    assert_eq!(geom.occluded(r, &mut cache), single.is_some(), "{r:?}");
    single
}

#[test]
fn transformed_sphere_takes_rays_into_object_space() {
    let inst = instance(
        Shape::Sphere { radius: 1.0 },
        Transform {
            translation: Vec3::new(0., 0., 10.),
            scale: Vec3::splat(2.0),
            ..Transform::IDENTITY
        },
    );
    let r = Ray::new(Vec3A::ZERO, v(0., 0., 1.), 0.0);
    let geom = kinescope::accel::Geometry::build(
        vec![inst],
        &[kinescope::math::Aabb::new(v(-2., -2., 8.), v(2., 2., 12.))],
        vec![],
    );
    let t = hit_t(&geom, &r).unwrap();
    assert!(close(t, 8.0), "{t}");
    let hit = geom.intersect(&r).unwrap();
    let s = geom.surface(&r, &hit);
    assert!((s.p - v(0., 0., 8.)).length() < 1e-5, "{:?}", s.p);
    assert!((s.n_geom - v(0., 0., -1.)).length() < 1e-6);
}

#[test]
fn non_uniform_scale_transforms_normals_by_inverse_transpose() {
    // Ellipsoid x² + y²/4 + z² = 1; the ray y = 1 from +x hits at x = sqrt(3)/2 where the
    // normal is proportional to (x, y/4, z).
    let inst = instance(
        Shape::Sphere { radius: 1.0 },
        Transform {
            scale: Vec3::new(1., 2., 1.),
            ..Transform::IDENTITY
        },
    );
    let bounds = kinescope::math::Aabb::new(v(-1., -2., -1.), v(1., 2., 1.));
    let geom = kinescope::accel::Geometry::build(vec![inst], &[bounds], vec![]);
    let r = Ray::new(v(5., 1., 0.), v(-1., 0., 0.), 0.0);
    let hit = geom.intersect(&r).unwrap();
    let x = 0.75f32.sqrt();
    assert!(close(hit.local.t, 5.0 - x), "{}", hit.local.t);
    let s = geom.surface(&r, &hit);
    let expect = v(x, 0.25, 0.).normalize();
    assert!(
        (s.n_geom - expect).length() < 1e-5,
        "{:?} vs {:?}",
        s.n_geom,
        expect
    );
}

#[test]
fn rotated_box_presents_its_edge() {
    // A unit cube rotated 45° about Y shows its vertical edge at distance sqrt(2)/2.
    let inst = instance(
        Shape::Cuboid {
            min: Vec3::splat(-0.5),
            max: Vec3::splat(0.5),
        },
        Transform {
            rotation: Quat::from_rotation_y(45f32.to_radians()),
            ..Transform::IDENTITY
        },
    );
    let geom = frame_of(inst, 1.0);
    let t = hit_t(&geom, &Ray::new(v(0., 0., -5.), v(0., 0., 1.), 0.0)).unwrap();
    assert!(close(t, 5.0 - 0.5f32.sqrt()), "{t}");
}

#[test]
fn moving_instance_is_where_motion_puts_it_at_ray_time() {
    use kinescope::motion::Motion;
    let inst = Instance {
        shape: Shape::Sphere { radius: 1.0 },
        placement: Placement::moving(&Transform::IDENTITY, &Motion::linear(Vec3::new(2., 0., 0.))),
        material: 0,
        object: 1,
    };
    // Bounds swept over times 0 to 2 (the centre goes from x = 0 to x = 4).
    let geom = frame_of(inst, 5.0);
    // At time 1.5 the centre is at x = 3: a ray down z at x = 3 hits at t = 4.
    let t = hit_t(&geom, &Ray::new(v(3., 0., -5.), v(0., 0., 1.), 1.5)).unwrap();
    assert!(close(t, 4.0));
    assert!(hit_t(&geom, &Ray::new(v(3., 0., -5.), v(0., 0., 1.), 0.0)).is_none());
}

#[test]
fn offset_origin_escapes_the_surface_at_every_scale() {
    use kinescope::math::offset_ray_origin;
    // A point on a sphere, offset outward: a ray leaving tangentially-ish never re-hits it.
    for &(r, c) in &[(1.0f32, 0.0f32), (1000.0, 0.0), (0.001, 0.0), (1.0, 5000.0)] {
        let center = v(c, 0., 0.);
        let mut misses = 0;
        for i in 0..1000 {
            let a = i as f32 * 0.0123;
            let n = v(a.cos(), a.sin() * 0.3, a.sin()).normalize();
            let p = center + n * r;
            let o = offset_ray_origin(p, n);
            // Direction just above the tangent plane.
            let (t, _) = kinescope::math::orthonormal_basis(n);
            let d = (t + n * 0.01).normalize();
            if sphere::intersect(o - center, d, r, INF).is_none() {
                misses += 1;
            }
        }
        assert_eq!(misses, 1000, "radius {r}, centre {c}");
    }
}

#[test]
fn box_ray_in_a_face_plane_gives_no_nan() {
    // Parallel to y with the origin exactly on the max-y plane: 0 * inf = NaN in that
    // lane must not leak out as a NaN hit (nor drop the other slabs).
    let (lo, hi) = (v(-1., -1., -1.), v(1., 1., 1.));
    let h =
        aabox::intersect(v(0., 1., -5.), v(0., 0., 1.), lo, hi, INF).expect("grazes the top face");
    assert_eq!(h.t, 4.0);
    assert!(
        aabox::intersect(v(3., 1., -5.), v(0., 0., 1.), lo, hi, INF).is_none(),
        "outside in x"
    );
    assert!(
        aabox::intersect(v(0., 1., -5.), v(0., 0., 1.), lo, hi, 2.0).is_none(),
        "beyond t_max"
    );
}

#[test]
fn frame_ranges_parse_and_reject_overflow() {
    use kinescope::cli::parse_frames;
    let bounds = |s| parse_frames(s).map(|f| f.bounds());
    assert_eq!(bounds("3..7"), Ok(3..7));
    assert_eq!(bounds("3..=7"), Ok(3..8));
    assert_eq!(bounds("9"), Ok(9..10));
    assert!(parse_frames("4294967295").is_err());
    assert!(parse_frames("0..=4294967295").is_err());
    assert!(parse_frames("5..5").unwrap_err().contains("empty"));
    assert!(
        parse_frames("a..b")
            .unwrap_err()
            .contains("is not a frame number")
    );
}

/// An unmoving plane is tested in world space, from its world equation: the same
/// distances as in object space, for a tilted, scaled and moved plane, in single rays and
/// packets alike.
#[test]
fn placed_planes_hit_where_their_transform_puts_them() {
    // The plane y = 0 tilted 30° about z, squashed, and lifted to pass through (0, 2, 0):
    // its world normal is (-sin 30°, cos 30°, 0).
    let t = Transform {
        translation: Vec3::new(0., 2., 0.),
        rotation: Quat::from_rotation_z(30f32.to_radians()),
        scale: Vec3::new(3.0, 0.5, 2.0),
    };
    let geom = kinescope::accel::Geometry::build(
        vec![],
        &[],
        vec![instance(Shape::Plane { normal: Vec3::Y }, t)],
    );
    let n = v(-0.5, 3f32.sqrt() / 2.0, 0.0);
    let rays = [
        Ray::new(v(0., 10., 0.), v(0., -1., 0.), 0.0),
        Ray::new(v(4., 7., 1.), v(-0.3, -1., 0.2), 0.0),
        Ray::new(v(-5., -3., 2.), v(0.1, 1., -0.4), 0.0),
        // Parallel to the plane: no hit.
        Ray::new(v(0., 5., 0.), v(n.y, -n.x, 0.), 0.0),
    ];
    let packet = geom.intersect4(&rays);
    for (r, p) in rays.iter().zip(packet) {
        let expect = (n.dot(v(0., 2., 0.)) - n.dot(r.origin)) / n.dot(r.dir);
        let single = geom.intersect(r).map(|h| h.local.t);
        assert_eq!(single, p.map(|h| h.local.t), "{r:?}");
        match single {
            Some(t) => assert!((t - expect).abs() < 1e-5 * expect.abs(), "{t} vs {expect}"),
            None => assert!(!expect.is_finite() || expect <= 0.0, "{r:?}: {expect}"),
        }
        // The object-space test agrees.
        let object = plane::intersect(
            t.object_from_world().transform_point3a(r.origin),
            t.object_from_world().transform_vector3a(r.dir),
            v(0., 1., 0.),
            INF,
        );
        assert_eq!(object.is_some(), single.is_some());
        if let (Some(a), Some(b)) = (object, single) {
            assert!((a.t - b).abs() < 1e-5 * b, "{} vs {b}", a.t);
        }
    }
    assert!(packet[..3].iter().all(|h| h.is_some()) && packet[3].is_none());
}

/// A mesh's four-wide BVH, its triangle blocks and its packets find what testing every
/// triangle finds: the same nearest distance to the bit (with a triangle at that
/// distance), an occluder exactly when something is hit, and every crossing once. The
/// mesh mixes a flat grid of shared-edge quads (boxes of zero thickness), a fan
/// around one vertex and a random soup; the rays include axis-parallel ones, rays along
/// the grid's plane and rays through its vertices.
#[test]
fn a_mesh_bvh_finds_what_testing_every_triangle_finds() {
    let mut rng = fastrand::Rng::with_seed(0x9E37_79B9_7F4A_7C15);
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    // A 12 x 12 grid of quads in z = 0 over [-3, 3]².
    let n = 12;
    for j in 0..=n {
        for i in 0..=n {
            positions.push(v(-3.0 + 0.5 * i as f32, -3.0 + 0.5 * j as f32, 0.0));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    // A fan of 40 slivers around (0, 0, 1).
    let hub = positions.len() as u32;
    positions.push(v(0.0, 0.0, 1.0));
    for k in 0..=40 {
        let a = k as f32 / 40.0 * std::f32::consts::PI;
        positions.push(v(2.0 * a.cos(), 1.0, 1.0 + 2.0 * a.sin()));
    }
    for k in 0..40 {
        triangles.push([hub, hub + 1 + k, hub + 2 + k]);
    }
    // A soup of 1,500 random triangles in [-4, 4]³.
    for _ in 0..1500 {
        let c = v(rng.range(-4., 4.), rng.range(-4., 4.), rng.range(-4., 4.));
        let s = rng.range(0.05, 0.8);
        let base = positions.len() as u32;
        for _ in 0..3 {
            positions.push(c + v(rng.range(-s, s), rng.range(-s, s), rng.range(-s, s)));
        }
        triangles.push([base, base + 1, base + 2]);
    }
    let mesh =
        kinescope::geometry::Mesh::new(positions, vec![], vec![], triangles).expect("a valid mesh");
    let corners = |i: usize| mesh.triangles[i].map(|k| mesh.positions[k as usize]);
    let brute = |o: Vec3A, d: Vec3A, t_max: f32| -> Vec<(f32, usize)> {
        (0..mesh.triangles.len())
            .filter_map(|i| {
                let [a, b, c] = corners(i);
                let t = triangle::intersect_t(o, d, a, b, c, t_max);
                (t < t_max).then_some((t, i))
            })
            .collect()
    };

    let mut rays = Vec::new();
    for k in 0..3000 {
        let o = v(rng.range(-6., 6.), rng.range(-6., 6.), rng.range(-6., 6.));
        let d = match k % 6 {
            // Axis-parallel: two components zero.
            0 => [Vec3A::X, Vec3A::NEG_Y, Vec3A::Z][k / 6 % 3],
            // Through a grid vertex.
            1 => {
                let target = v(
                    -3.0 + 0.5 * (k / 6 % 13) as f32,
                    -3.0 + 0.5 * (k / 78 % 13) as f32,
                    0.0,
                );
                target - o
            }
            // In the grid's plane.
            2 => v(rng.range(-1., 1.), rng.range(-1., 1.), 0.0),
            _ => v(rng.range(-1., 1.), rng.range(-1., 1.), rng.range(-1., 1.)),
        };
        let o = if k % 6 == 2 { v(o.x, o.y, 0.0) } else { o };
        let t_max = if k % 5 == 0 { rng.range(1., 8.) } else { INF };
        rays.push((o, d, t_max));
    }
    let (mut hits, mut crossings) = (0, 0);
    for &(o, d, t_max) in &rays {
        let all = brute(o, d, t_max);
        let nearest = all.iter().map(|h| h.0).fold(INF, f32::min);
        let found = mesh.intersect(o, d, t_max);
        assert_eq!(
            found.map(|h| h.t.to_bits()),
            (nearest < INF).then_some(nearest.to_bits()),
            "nearest hit of ({o}, {d}, {t_max})"
        );
        if let Some(h) = found {
            hits += 1;
            let [a, b, c] = corners(h.sub as usize);
            assert_eq!(
                triangle::intersect_t(o, d, a, b, c, t_max),
                h.t,
                "its triangle"
            );
        }
        let occluder = mesh.occluder(o, d, t_max);
        assert_eq!(
            occluder.is_some(),
            !all.is_empty(),
            "occluder of ({o}, {d}, {t_max})"
        );
        if let Some(i) = occluder {
            assert!(all.iter().any(|h| h.1 == i as usize), "a real occluder");
        }
        let mut seen = Vec::new();
        mesh.for_each_crossing(o, d, t_max, |v| seen.push(v.map(|p| p.to_array())));
        let mut expected: Vec<_> = all
            .iter()
            .map(|h| corners(h.1).map(|p| p.to_array()))
            .collect();
        let key = |v: &[[f32; 3]; 3]| v.map(|p| p.map(f32::to_bits));
        seen.sort_by_key(key);
        expected.sort_by_key(key);
        assert_eq!(seen, expected, "crossings of ({o}, {d}, {t_max})");
        crossings += seen.len();
    }
    // The rays do meet the mesh, often several times.
    assert!(
        hits > 1000 && crossings > 2000,
        "{hits} hits, {crossings} crossings"
    );

    // Packets through the production path, against the same mesh's single rays.
    let geom = frame_of(
        instance(
            Shape::Mesh(std::sync::Arc::new(mesh.clone())),
            Transform::IDENTITY,
        ),
        10.0,
    );
    for quad in rays.chunks_exact(4) {
        let rays: [Ray; 4] = std::array::from_fn(|k| {
            let (o, d, t_max) = quad[k];
            Ray {
                t_max,
                ..Ray::new(o, d, 0.0)
            }
        });
        let packet = geom.intersect4(&rays);
        for (r, p) in rays.iter().zip(packet) {
            let single = mesh.intersect(r.origin, r.dir, r.t_max);
            assert_eq!(
                p.map(|h| h.local.t.to_bits()),
                single.map(|h| h.t.to_bits()),
                "packet lane {r:?}"
            );
        }
    }
}

#[test]
fn a_still_placement_inverts_its_matrix_to_the_bit_as_glam_does() {
    // The inverse a still placement gives for every hit (by a stored reciprocal
    // determinant) is glam's, bit for bit, for rotations, scales, shears and mirrors.
    let mut rng = fastrand::Rng::with_seed(0x9e37_79b9);
    let mut rnd = || rng.range(-1.0, 1.0);
    for i in 0..20_000 {
        let m = if i % 3 == 0 {
            Transform {
                translation: Vec3::new(rnd() * 50.0, rnd() * 50.0, rnd() * 50.0),
                rotation: Quat::from_xyzw(rnd(), rnd(), rnd(), rnd()).normalize(),
                scale: Vec3::new(rnd() * 4.0, rnd() * 0.1 + 1.0, rnd() * 4.0 + 4.5),
            }
            .object_from_world()
        } else {
            // Any matrix, sheared and mirrored ones included.
            kinescope::math::Affine3A::from_cols_array(&std::array::from_fn(|_| rnd() * 3.0))
        };
        let (ofw, wfo) = Placement::fixed_matrix(m).matrices(0.5);
        assert_eq!(ofw, m);
        let bits = |a: kinescope::math::Affine3A| a.to_cols_array().map(f32::to_bits);
        assert_eq!(bits(wfo), bits(m.inverse()), "{m:?}");
    }
}

#[test]
fn a_placement_stays_eighty_bytes() {
    // A million moving spheres hold one each: the stored reciprocal determinant of a still
    // placement fits in the moving one's size.
    assert_eq!(std::mem::size_of::<Placement>(), 80);
}
