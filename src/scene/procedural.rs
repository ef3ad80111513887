//! Scenes generated in code, deterministically, for `kinescope bench` and the benches:
//! fields of moving spheres and a field of icospheres (instanced or as one big mesh).
//! They are written as format values and loaded like any scene file, so they pass the
//! same validation and build the same Stage (the large sphere fields entity by entity).

use std::path::Path;

use super::convert;
use super::format::*;
use super::limits::MAX_ROTATION_KEYS;
use super::load::load_desc;
use super::validate::Ctx;
use crate::ecs::{Capacity, EntitySpec, Stage};
use crate::error::{Result, quoted};
use crate::geometry::Shape;
use crate::geometry::generate::icosphere;
use crate::sampling::sampler::hash;

fn unit(seed: u32, i: u32) -> f32 {
    (hash(seed ^ hash(i)) >> 8) as f32 / (1u32 << 24) as f32
}

fn material(name: &str, diffuse: Rgb, mirror: f32) -> MaterialDesc {
    let [r, g, b] = diffuse;
    MaterialDesc {
        name: name.into(),
        diffuse: TextureDesc::Rgb(r, g, b),
        specular: 0.3,
        specular_map: None,
        mirror_map: None,
        emission_map: None,
        bump: None,
        shininess: 40.0,
        mirror: [mirror; 3],
        transparency: 0.0,
        ior: 1.5,
        tint: [1.0; 3],
        shadow: ShadowDesc::Filtered,
        roughness: 0.0,
        emission: [0.0; 3],
        animate: None,
    }
}

/// The settings, camera and materials `m0`..`m3` shared by the generated scenes.
fn base(width: u32, height: u32, spp: u32, position: V3, look_at: V3) -> SceneFile {
    SceneFile {
        version: VERSION,
        render: RenderDesc {
            width,
            height,
            samples: spp,
            max_depth: 3,
            min_weight: 0.002,
            fps: 24.0,
            frames: None,
            seed: 0,
            background: [0.5, 0.6, 0.8],
            ambient: [0.05; 3],
            ..RenderDesc::default()
        },
        camera: CameraDesc {
            position,
            look_at,
            fov: 45.0,
            ..CameraDesc::default()
        },
        materials: vec![
            material("m0", [0.8, 0.3, 0.2], 0.0),
            material("m1", [0.2, 0.6, 0.3], 0.0),
            material("m2", [0.2, 0.3, 0.8], 0.0),
            material("m3", [0.8, 0.8, 0.8], 0.5),
        ],
        lights: Vec::new(),
        entities: Vec::new(),
        import: None,
    }
}

fn entity(name: String, shape: ShapeDesc, material: &str, translate: V3) -> EntityDesc {
    EntityDesc {
        name,
        shape: Some(shape),
        parent: None,
        light: None,
        array: None,
        scatter: None,
        material: Some(material.into()),
        transform: TransformDesc {
            translate,
            ..TransformDesc::default()
        },
        motion: None,
    }
}

/// `n` spheres in a cube (about 2 units apart), every one moving with its own velocity
/// and every fourth one spinning, over a ground plane: [`moving_spheres_desc`]'s scene.
/// The spheres are converted and spawned one at a time, each by the loader's own
/// conversion and [`Stage::spawn`]'s checks, so a large field is never held twice (a
/// million descriptions would be half a gigabyte before the World holds any of it).
pub fn moving_spheres(n: usize, width: u32, height: u32, spp: u32) -> Result<Stage> {
    let path = format!("spheres_{n}.ron");
    let path = Path::new(&path);
    let mut stage = load_desc(field(n, width, height, spp), path)?;
    stage.reserve(Capacity {
        fixed: 0,
        moving: n,
    });
    let materials = MATERIALS.map(|m| stage.material(m).unwrap_or(0));
    let mut rotation_keys = MAX_ROTATION_KEYS;
    for i in 0..n as u32 {
        let e = sphere(i, n);
        let c = Ctx {
            path,
            context: format!("entity {}", quoted(&e.name)),
        };
        let (Some(ShapeDesc::Sphere { radius }), Some(m)) = (&e.shape, &e.motion) else {
            unreachable!("`sphere` makes moving spheres");
        };
        let spec = EntitySpec::new(e.name.clone(), Shape::Sphere { radius: *radius })
            .with_transform(convert::transform(&c, &e.transform)?)
            .with_material(materials[i as usize % 4])
            .with_motion(convert::motion(&c, m, &mut rotation_keys)?);
        stage.spawn(spec)?;
    }
    Ok(stage)
}

/// The format values of [`moving_spheres`] (to vary before loading).
pub fn moving_spheres_desc(n: usize, width: u32, height: u32, spp: u32) -> SceneFile {
    let mut f = field(n, width, height, spp);
    f.entities.reserve(n);
    f.entities.extend((0..n as u32).map(|i| sphere(i, n)));
    f
}

const MATERIALS: [&str; 4] = ["m0", "m1", "m2", "m3"];

/// Side of the cube that holds `n` spheres.
fn side(n: usize) -> f32 {
    2.0 * (n as f32).cbrt()
}

/// Everything of the moving-sphere field but the spheres: settings, camera, lights and
/// the ground.
fn field(n: usize, width: u32, height: u32, spp: u32) -> SceneFile {
    let side = side(n);
    let mut f = base(width, height, spp, [0.0, 0.6 * side, 1.3 * side], [0.0; 3]);
    f.lights = vec![
        LightDesc::Point {
            position: [side, 2.0 * side, side],
            color: [1.0; 3],
            intensity: 3.0 * side * side,
            animate: None,
        },
        LightDesc::Directional {
            direction: [0.3, -1.0, -0.2],
            color: [1.0; 3],
            intensity: 1.5,
            animate: None,
        },
    ];
    f.entities.push(entity(
        "ground".into(),
        ShapeDesc::Plane {
            normal: [0.0, 1.0, 0.0],
        },
        "m3",
        [0.0, -0.5 * side - 1.0, 0.0],
    ));
    f
}

/// Sphere `i` of a field of `n`.
fn sphere(i: u32, n: usize) -> EntityDesc {
    let side = side(n);
    let r = |k: u32| unit(k, i);
    let p = [r(1) - 0.5, r(2) - 0.5, r(3) - 0.5].map(|c| c * side);
    let shape = ShapeDesc::Sphere {
        radius: 0.3 + 0.3 * r(7),
    };
    let mut e = entity(format!("s{i}"), shape, MATERIALS[i as usize % 4], p);
    e.motion = Some(MotionDesc {
        velocity: [r(4) - 0.5, r(5) - 0.5, r(6) - 0.5].map(|c| c * 4.0),
        angular_velocity: if i.is_multiple_of(4) {
            [0.0, 3.0f32.to_degrees(), 1.0f32.to_degrees()]
        } else {
            [0.0; 3]
        },
        ..MotionDesc::default()
    });
    e
}

/// 64 icospheres (8 x 8, radius 1, `subdivisions` levels: 20·4^s triangles each) on a
/// ground quad: as 64 instances of one mesh, or as one world-space mesh of all triangles.
pub fn icosphere_field(
    subdivisions: u32,
    instanced: bool,
    width: u32,
    height: u32,
    spp: u32,
) -> Result<Stage> {
    let mut f = base(width, height, spp, [0.0, 9.0, 22.0], [0.0; 3]);
    f.lights = vec![LightDesc::Directional {
        direction: [0.4, -1.0, -0.3],
        color: [1.0; 3],
        intensity: 3.0,
        animate: None,
    }];
    let sphere = icosphere(subdivisions);
    let positions: Vec<V3> = sphere.positions.iter().map(|p| p.to_array()).collect();
    let normals: Vec<V3> = sphere.normals.iter().map(|n| n.to_array()).collect();
    let centre = |i: usize| {
        [
            (i % 8) as f32 * 3.0 - 10.5,
            1.0,
            (i / 8) as f32 * 3.0 - 10.5,
        ]
    };
    let quad_positions = vec![
        [-15., 0., -15.],
        [15., 0., -15.],
        [15., 0., 15.],
        [-15., 0., 15.],
    ];
    let quad_triangles = vec![[0, 2, 1], [0, 3, 2]];
    let name = if instanced {
        let quad = ShapeDesc::Mesh {
            positions: quad_positions,
            triangles: quad_triangles,
            normals: Vec::new(),
            uvs: Vec::new(),
        };
        f.entities
            .push(entity("ground".into(), quad, "m3", [0.0; 3]));
        // One inline mesh named 64 times: the loader builds its BVH once (keyed by
        // content) and every instance shares it.
        let ico = ShapeDesc::Mesh {
            positions,
            triangles: sphere.triangles.clone(),
            normals,
            uvs: Vec::new(),
        };
        for i in 0..64 {
            let mut e = entity(
                format!("ico{i}"),
                ico.clone(),
                ["m0", "m1", "m2"][i % 3],
                centre(i),
            );
            e.transform.rotate = [0.0, (i as f32).to_degrees(), 0.0];
            f.entities.push(e);
        }
        "icospheres_instanced"
    } else {
        let (mut all, mut tris) = (quad_positions, quad_triangles);
        let mut all_normals = vec![[0.0, 1.0, 0.0]; all.len()];
        for i in 0..64 {
            let c = centre(i);
            let first = all.len() as u32;
            all.extend(
                positions
                    .iter()
                    .map(|p| [p[0] + c[0], p[1] + c[1], p[2] + c[2]]),
            );
            all_normals.extend(normals.iter().copied());
            tris.extend(sphere.triangles.iter().map(|t| t.map(|k| k + first)));
        }
        let field = ShapeDesc::Mesh {
            positions: all,
            triangles: tris,
            normals: all_normals,
            uvs: Vec::new(),
        };
        f.entities
            .push(entity("field".into(), field, "m0", [0.0; 3]));
        "icospheres_merged"
    };
    load_desc(f, Path::new(&format!("{name}.ron")))
}
