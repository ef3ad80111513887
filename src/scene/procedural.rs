//! Scenes generated in code, deterministically, for `kinescope bench` and the benches:
//! fields of moving spheres and a field of icospheres (instanced or as one big mesh).

use std::path::PathBuf;
use std::sync::Arc;

use super::{CameraSetup, Scene, SceneSummary};
use crate::ecs::components::{Motion, Shape, Transform};
use crate::frame::RenderSettings;
use crate::geometry::Mesh;
use crate::geometry::generate::icosphere;
use crate::math::{Quat, Vec3, Vec3A};
use crate::sampling::sampler::hash;
use crate::shading::{Light, Material, Texture};

fn unit(seed: u32, i: u32) -> f32 {
    (hash(seed ^ hash(i)) >> 8) as f32 / (1u32 << 24) as f32
}

fn base(
    name: &str,
    width: u32,
    height: u32,
    spp: u32,
    camera: CameraSetup,
    lights: Vec<Light>,
) -> Scene {
    let mut materials = vec![Material::default()];
    let mut material_names = vec!["(default)".to_string()];
    for (i, c) in [
        (0.8, 0.3, 0.2),
        (0.2, 0.6, 0.3),
        (0.2, 0.3, 0.8),
        (0.8, 0.8, 0.8),
    ]
    .iter()
    .enumerate()
    {
        materials.push(Material {
            diffuse: Texture::Constant(Vec3A::new(c.0, c.1, c.2)),
            specular: 0.3,
            shininess: 40.0,
            mirror: if i == 3 {
                Vec3A::splat(0.5)
            } else {
                Vec3A::ZERO
            },
            ..Material::default()
        });
        material_names.push(format!("m{i}"));
    }
    Scene {
        path: PathBuf::from(format!("{name}.ron")),
        settings: RenderSettings {
            width,
            height,
            spp,
            max_depth: 3,
            min_weight: 0.002,
            fps: 24.0,
            frames: 0..1,
            seed: 0,
            background: Vec3A::new(0.5, 0.6, 0.8),
            ambient: Vec3A::splat(0.05),
        },
        camera,
        lights: lights.clone(),
        summary: SceneSummary {
            lights: lights.len(),
            materials: materials.len() - 1,
            ..Default::default()
        },
        materials,
        material_names,
        world: hecs::World::new(),
        dependencies: Vec::new(),
    }
}

fn camera(position: Vec3A, look_at: Vec3A, fov: f32) -> CameraSetup {
    CameraSetup {
        position,
        look_at,
        up: Vec3A::Y,
        fov,
        aperture: 0.0,
        focus_distance: None,
        shutter_open: 0.0,
        shutter_close: 0.5,
        position_track: None,
        look_at_track: None,
    }
}

/// `n` spheres in a cube (about 2 units apart), every one moving with its own velocity
/// and every fourth one spinning, over a ground plane.
pub fn moving_spheres(n: usize, width: u32, height: u32, spp: u32) -> Scene {
    let side = 2.0 * (n as f32).cbrt();
    let cam = camera(
        Vec3A::new(0.0, 0.6 * side, 1.3 * side),
        Vec3A::new(0.0, 0.0, 0.0),
        45.0,
    );
    let lights = vec![
        Light::Point {
            position: Vec3A::new(side, 2.0 * side, side),
            intensity: Vec3A::splat(3.0 * side * side),
        },
        Light::Directional {
            direction: Vec3A::new(0.3, -1.0, -0.2).normalize(),
            irradiance: Vec3A::splat(1.5),
        },
    ];
    let mut s = base(&format!("spheres_{n}"), width, height, spp, cam, lights);
    let w = &mut s.world;
    crate::ecs::spawn(
        w,
        0,
        "ground".into(),
        Shape::Plane { normal: Vec3A::Y },
        Transform {
            translation: Vec3::new(0.0, -0.5 * side - 1.0, 0.0),
            ..Transform::IDENTITY
        },
        4,
        None,
    );
    for i in 0..n as u32 {
        let r = |k: u32| unit(k, i);
        let p = Vec3::new(r(1) - 0.5, r(2) - 0.5, r(3) - 0.5) * side;
        let v = Vec3::new(r(4) - 0.5, r(5) - 0.5, r(6) - 0.5) * 4.0;
        let motion = Motion {
            velocity: v,
            angular_velocity: if i % 4 == 0 {
                Vec3::new(0.0, 3.0, 1.0)
            } else {
                Vec3::ZERO
            },
            ..Motion::default()
        };
        let t = Transform {
            translation: p,
            ..Transform::IDENTITY
        };
        let shape = Shape::Sphere {
            radius: 0.3 + 0.3 * r(7),
        };
        crate::ecs::spawn(w, i + 1, format!("s{i}"), shape, t, 1 + i % 4, Some(motion));
    }
    s.summary.entities = n + 1;
    s.summary.moving = n;
    s
}

/// 64 icospheres (8 x 8, radius 1, `subdivisions` levels: 20·4^s triangles each) on a
/// ground quad: as 64 instances of one mesh, or as one world-space mesh of all triangles.
pub fn icosphere_field(
    subdivisions: u32,
    instanced: bool,
    width: u32,
    height: u32,
    spp: u32,
) -> Scene {
    let cam = camera(Vec3A::new(0.0, 9.0, 22.0), Vec3A::new(0.0, 0.0, 0.0), 45.0);
    let lights = vec![Light::Directional {
        direction: Vec3A::new(0.4, -1.0, -0.3).normalize(),
        irradiance: Vec3A::splat(3.0),
    }];
    let name = if instanced {
        "icospheres_instanced"
    } else {
        "icospheres_merged"
    };
    let mut s = base(name, width, height, spp, cam, lights);
    let sphere = icosphere(subdivisions);
    let centres: Vec<Vec3A> = (0..64)
        .map(|i| {
            Vec3A::new(
                (i % 8) as f32 * 3.0 - 10.5,
                1.0,
                (i / 8) as f32 * 3.0 - 10.5,
            )
        })
        .collect();
    let quad = (
        vec![
            Vec3A::new(-15., 0., -15.),
            Vec3A::new(15., 0., -15.),
            Vec3A::new(15., 0., 15.),
            Vec3A::new(-15., 0., 15.),
        ],
        vec![[0u32, 2, 1], [0, 3, 2]],
    );
    let w = &mut s.world;
    if instanced {
        let mesh = Arc::new(
            Mesh::new(sphere.positions, sphere.normals, vec![], sphere.triangles)
                .expect("valid icosphere"),
        );
        let ground = Arc::new(Mesh::new(quad.0, vec![], vec![], quad.1).expect("valid quad"));
        crate::ecs::spawn(
            w,
            0,
            "ground".into(),
            Shape::Mesh(ground),
            Transform::IDENTITY,
            4,
            None,
        );
        for (i, c) in centres.iter().enumerate() {
            let t = Transform {
                translation: (*c).into(),
                rotation: Quat::from_rotation_y(i as f32),
                scale: Vec3::ONE,
            };
            s.summary.triangles += mesh.triangles.len();
            crate::ecs::spawn(
                w,
                i as u32 + 1,
                format!("ico{i}"),
                Shape::Mesh(mesh.clone()),
                t,
                1 + i as u32 % 3,
                None,
            );
        }
        s.summary.entities = 65;
        s.summary.triangles += 2;
    } else {
        let (mut positions, mut normals, mut triangles) = (quad.0, vec![Vec3A::Y; 4], quad.1);
        for c in &centres {
            let base = positions.len() as u32;
            positions.extend(sphere.positions.iter().map(|p| *p + *c));
            normals.extend(sphere.normals.iter().copied());
            triangles.extend(sphere.triangles.iter().map(|t| t.map(|k| k + base)));
        }
        let mesh = Mesh::new(positions, normals, vec![], triangles).expect("valid field");
        s.summary.triangles = mesh.triangles.len();
        s.summary.entities = 1;
        crate::ecs::spawn(
            w,
            0,
            "field".into(),
            Shape::Mesh(Arc::new(mesh)),
            Transform::IDENTITY,
            1,
            None,
        );
    }
    s
}
