//! glTF import: node placement against the composed TRS, each interpolation against its
//! keys, a child moving with its parent's animation, the material and light mapping on
//! a known pixel, malformed files, and the Blender-exported assets in scenes/assets/gltf.

use std::path::{Path, PathBuf};

use base64::Engine as _;
use kinescope::math::{Quat, Vec3, Vec3A};
use kinescope::motion::Placement;
use kinescope::{FrameSnapshot, Stage};
use serde_json::{Value, json};

use crate::util::{mean, render};

/// A glTF document under construction: JSON plus one binary buffer.
pub struct Gltf {
    pub json: Value,
    pub bin: Vec<u8>,
}

impl Gltf {
    pub fn new() -> Gltf {
        Gltf {
            json: json!({
                "asset": {"version": "2.0"},
                "scene": 0,
                "scenes": [{"nodes": []}],
                "nodes": [], "meshes": [], "materials": [],
                "accessors": [], "bufferViews": [], "animations": [],
            }),
            bin: Vec::new(),
        }
    }

    pub fn push(&mut self, key: &str, v: Value) -> usize {
        let a = self.json[key].as_array_mut().unwrap();
        a.push(v);
        a.len() - 1
    }

    /// An accessor of f32 values of `ty` (SCALAR, VEC2, VEC3, VEC4).
    pub fn floats(&mut self, data: &[f32], ty: &str) -> usize {
        let n = match ty {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 4,
        };
        let view = self.view(data.iter().flat_map(|v| v.to_le_bytes()));
        let mut lo = vec![f32::MAX; n];
        let mut hi = vec![f32::MIN; n];
        for e in data.chunks(n) {
            for k in 0..n {
                lo[k] = lo[k].min(e[k]);
                hi[k] = hi[k].max(e[k]);
            }
        }
        self.push(
            "accessors",
            json!({"bufferView": view, "componentType": 5126, "count": data.len() / n,
                   "type": ty, "min": lo, "max": hi}),
        )
    }

    /// A buffer view of `bytes`, appended to the buffer.
    fn view(&mut self, bytes: impl Iterator<Item = u8>) -> usize {
        let offset = self.bin.len();
        self.bin.extend(bytes);
        let length = self.bin.len() - offset;
        self.push(
            "bufferViews",
            json!({"buffer": 0, "byteOffset": offset, "byteLength": length}),
        )
    }

    pub fn indices(&mut self, data: &[u32]) -> usize {
        let view = self.view(data.iter().flat_map(|v| v.to_le_bytes()));
        self.push(
            "accessors",
            json!({"bufferView": view, "componentType": 5125, "count": data.len(), "type": "SCALAR"}),
        )
    }

    /// A mesh of one primitive: a triangle, or a square of side 2 in the xy plane.
    pub fn mesh(&mut self, square: bool, material: Option<usize>) -> usize {
        let (p, i): (Vec<f32>, Vec<u32>) = if square {
            (
                vec![-1., -1., 0., 1., -1., 0., 1., 1., 0., -1., 1., 0.],
                vec![0, 1, 2, 0, 2, 3],
            )
        } else {
            (vec![0., 0., 0., 1., 0., 0., 0., 1., 0.], vec![0, 1, 2])
        };
        let pos = self.floats(&p, "VEC3");
        let idx = self.indices(&i);
        let mut prim = json!({"attributes": {"POSITION": pos}, "indices": idx});
        if let Some(m) = material {
            prim["material"] = json!(m);
        }
        self.push("meshes", json!({"primitives": [prim]}))
    }

    pub fn node(&mut self, v: Value, root: bool) -> usize {
        let i = self.push("nodes", v);
        if root {
            self.json["scenes"][0]["nodes"]
                .as_array_mut()
                .unwrap()
                .push(json!(i));
        }
        i
    }

    /// An animation channel (in animation 0) on `node`'s `path`.
    pub fn channel(
        &mut self,
        node: usize,
        path: &str,
        times: &[f32],
        values: &[f32],
        interp: &str,
    ) {
        let ty = if path == "rotation" { "VEC4" } else { "VEC3" };
        let input = self.floats(times, "SCALAR");
        let output = self.floats(values, ty);
        if self.json["animations"].as_array().unwrap().is_empty() {
            self.push(
                "animations",
                json!({"name": "Take", "channels": [], "samplers": []}),
            );
        }
        let anim = &mut self.json["animations"][0];
        let samplers = anim["samplers"].as_array_mut().unwrap();
        samplers.push(json!({"input": input, "output": output, "interpolation": interp}));
        let s = samplers.len() - 1;
        anim["channels"]
            .as_array_mut()
            .unwrap()
            .push(json!({"sampler": s, "target": {"node": node, "path": path}}));
    }

    /// The document as .gltf text with its buffer inline.
    pub fn text(&self) -> String {
        let mut j = self.json.clone();
        j["buffers"] = json!([{
            "byteLength": self.bin.len(),
            "uri": format!("data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&self.bin)),
        }]);
        for key in ["animations", "materials", "meshes"] {
            if j[key].as_array().unwrap().is_empty() {
                j.as_object_mut().unwrap().remove(key);
            }
        }
        j.to_string()
    }

    /// Writes the file into a fresh folder; returns (folder, file path).
    pub fn write(&self, name: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, self.text()).unwrap();
        (dir, path)
    }
}

fn load(path: &Path) -> Stage {
    kinescope::load_file(path).unwrap_or_else(|e| panic!("{e}"))
}

fn load_err(path: &Path) -> String {
    match kinescope::load_file(path) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e) => e.to_string(),
    }
}

/// The placement of the mesh of entity number `object` (1-based, in list order).
fn mesh_of(snap: &FrameSnapshot, object: u32) -> &Placement {
    &snap
        .geometry
        .meshes
        .iter()
        .find(|m| m.object == object)
        .unwrap_or_else(|| panic!("no mesh for object {object}"))
        .placement
}

fn at(p: &Placement, t: f32, q: Vec3A) -> Vec3A {
    p.world_from_object(t).transform_point3a(q)
}

fn close(a: Vec3A, b: Vec3A, eps: f32) -> bool {
    (a - b).abs().max_element() <= eps
}

#[test]
fn nodes_are_placed_by_their_composed_trs_at_every_time() {
    // A parent translated, turned and scaled, animated along x; a child with its own TRS
    // turning about its z axis.
    let mut g = Gltf::new();
    let mesh = g.mesh(false, None);
    let child = g.node(
        json!({"name": "child", "mesh": mesh, "translation": [0.0, 2.0, 0.0],
               "rotation": [0.0, 0.0, 0.0, 1.0], "scale": [0.5, 0.5, 0.5]}),
        false,
    );
    let r = Quat::from_rotation_y(0.7);
    let parent = g.node(
        json!({"name": "parent", "mesh": mesh, "children": [child],
               "translation": [1.0, 0.0, -3.0], "rotation": r.to_array(), "scale": [2.0, 1.0, 1.0]}),
        true,
    );
    g.channel(
        parent,
        "translation",
        &[0.0, 1.0],
        &[0., 0., -3., 4., 0., -3.],
        "LINEAR",
    );
    let spin = |a: f32| Quat::from_rotation_z(a).to_array();
    let keys: Vec<f32> = [spin(0.0), spin(1.5)].concat();
    g.channel(child, "rotation", &[0.0, 1.0], &keys, "LINEAR");
    let (_dir, path) = g.write("tree.gltf");
    let mut stage = load(&path);
    // The parent is entity 1 and the child 2 (the parent comes first, depth first).
    let snap = stage.snapshot(0).unwrap();
    let q = Vec3A::new(1.0, 0.0, 0.0);
    for t in [0.0f32, 0.25, 0.5, 0.75] {
        let parent_m = glam::Affine3A::from_scale_rotation_translation(
            Vec3::new(2.0, 1.0, 1.0),
            r,
            Vec3::new(4.0 * t, 0.0, -3.0),
        );
        let child_m = glam::Affine3A::from_scale_rotation_translation(
            Vec3::splat(0.5),
            Quat::from_rotation_z(1.5 * t),
            Vec3::new(0.0, 2.0, 0.0),
        );
        let want_p = parent_m.transform_point3a(q);
        let want_c = (parent_m * child_m).transform_point3a(q);
        let (got_p, got_c) = (at(mesh_of(&snap, 1), t, q), at(mesh_of(&snap, 2), t, q));
        assert!(
            close(got_p, want_p, 1e-4),
            "parent at {t}: {got_p} vs {want_p}"
        );
        assert!(
            close(got_c, want_c, 1e-4),
            "child at {t}: {got_c} vs {want_c}"
        );
    }
    // One BVH for the two nodes that use the mesh.
    assert!(std::sync::Arc::ptr_eq(
        &snap.geometry.meshes[0].shape,
        &snap.geometry.meshes[1].shape
    ));
}

#[test]
fn step_holds_linear_interpolates_and_cubic_splines_follow_hermite() {
    let mut g = Gltf::new();
    let mesh = g.mesh(false, None);
    let step = g.node(json!({"name": "step", "mesh": mesh}), true);
    let linear = g.node(json!({"name": "linear", "mesh": mesh}), true);
    let cubic = g.node(json!({"name": "cubic", "mesh": mesh}), true);
    let turn = g.node(json!({"name": "turn", "mesh": mesh}), true);
    let times = [0.0f32, 0.5, 1.5];
    let xs = [0.0f32, 2.0, 1.0];
    let vec3s = |xs: &[f32]| xs.iter().flat_map(|&x| [x, 0.0, 0.0]).collect::<Vec<_>>();
    g.channel(step, "translation", &times, &vec3s(&xs), "STEP");
    g.channel(linear, "translation", &times, &vec3s(&xs), "LINEAR");
    // Splines: per key an in-tangent, the value and an out-tangent (units per second).
    let (ins, outs) = ([1.0f32, -3.0, 0.5], [4.0f32, 2.0, 0.0]);
    let spline: Vec<f32> = (0..3)
        .flat_map(|k| vec3s(&[ins[k], xs[k], outs[k]]))
        .collect();
    g.channel(cubic, "translation", &times, &spline, "CUBICSPLINE");
    // A quarter turn about y between two keys, slerped.
    let quats: Vec<f32> = [Quat::IDENTITY, Quat::from_rotation_y(1.2)]
        .iter()
        .flat_map(|q| q.to_array())
        .collect();
    g.channel(turn, "rotation", &[0.0, 1.0], &quats, "LINEAR");
    let (_dir, path) = g.write("keys.gltf");
    let mut stage = load(&path);
    let snap = stage.snapshot(0).unwrap();
    let x_of = |object: u32, t: f32| at(mesh_of(&snap, object), t, Vec3A::ZERO).x;
    let hermite = |t: f32| {
        let k = if t < 0.5 { 0 } else { 1 };
        let dt = times[k + 1] - times[k];
        let s = (t - times[k]) / dt;
        let (s2, s3) = (s * s, s * s * s);
        (2.0 * s3 - 3.0 * s2 + 1.0) * xs[k]
            + (s3 - 2.0 * s2 + s) * dt * outs[k]
            + (-2.0 * s3 + 3.0 * s2) * xs[k + 1]
            + (s3 - s2) * dt * ins[k + 1]
    };
    for t in [0.0f32, 0.1, 0.25, 0.49, 0.5, 0.8, 1.2, 1.5, 2.0] {
        let k = times.iter().rposition(|&kt| kt <= t).unwrap();
        assert_eq!(x_of(1, t), xs[k], "STEP holds key {k} at {t}");
        let lin = if k + 1 < times.len() {
            let s = (t - times[k]) / (times[k + 1] - times[k]);
            xs[k] + (xs[k + 1] - xs[k]) * s
        } else {
            xs[k]
        };
        assert!(
            (x_of(2, t) - lin).abs() < 1e-5,
            "LINEAR at {t}: {}",
            x_of(2, t)
        );
        let want = if t >= 1.5 { xs[2] } else { hermite(t) };
        assert!(
            (x_of(3, t) - want).abs() < 1e-5,
            "CUBICSPLINE at {t}: {} vs {want}",
            x_of(3, t)
        );
    }
    for t in [0.0f32, 0.3, 0.6, 1.0] {
        let got = at(mesh_of(&snap, 4), t, Vec3A::X);
        let want = Vec3A::from(Quat::from_rotation_y(1.2 * t) * Vec3::X);
        assert!(close(got, want, 1e-5), "slerp at {t}: {got} vs {want}");
    }
}

#[test]
fn a_child_blurs_along_its_parents_animation() {
    // A square carried 4 units along x during the shutter by its animated parent group:
    // its image is a streak, and the bounds hold every pose.
    let mut g = Gltf::new();
    g.push("materials", json!({"name": "paint"}));
    let mesh = g.mesh(true, Some(0));
    let child = g.node(
        json!({"name": "square", "mesh": mesh, "scale": [0.5, 0.5, 0.5]}),
        false,
    );
    let rig = g.node(json!({"name": "rig", "children": [child]}), true);
    g.channel(
        rig,
        "translation",
        &[0.0, 1.0],
        &[-2., 0., 0., 2., 0., 0.],
        "LINEAR",
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rig.gltf"), g.text()).unwrap();
    let ron = dir.path().join("shot.ron");
    std::fs::write(
        &ron,
        r#"Scene(version: 1, render: (width: 64, height: 16, samples: 16, fps: 1, ambient: (1, 1, 1)),
  camera: (position: (0, 0, 10), look_at: (0, 0, 0), projection: Orthographic(height: 2), shutter: (open: 0, close: 1)),
  materials: [(name: "rig.gltf/paint", diffuse: Rgb(1, 1, 1))],
  import: (path: "rig.gltf"))"#,
    )
    .unwrap();
    let mut stage = load(&ron);
    let snap = stage.snapshot(0).unwrap();
    // The rig is entity 1 (a group), the square entity 2.
    let p = mesh_of(&snap, 2);
    for t in [0.0f32, 0.5, 1.0] {
        let c = at(p, t, Vec3A::ZERO);
        assert!(
            close(c, Vec3A::new(-2.0 + 4.0 * t, 0.0, 0.0), 1e-5),
            "{t}: {c}"
        );
    }
    let b = snap.geometry.slot_bounds(0).unwrap();
    assert!(b.min.x <= -2.5 && b.max.x >= 2.5, "swept bounds {b:?}");
    let (film, _) = render(&mut stage, 0);
    // (The scene's "rig.gltf/paint" replaced the file's: white under white ambient.)
    // The view is 8 wide: x from -4 to 4, 8 pixels per unit. The streak covers x in
    // -2.5..2.5 (pixels 12..52); its middle sees the square all the time, its ends
    // (the first and last half unit) part of it.
    let centre = mean(&film, 28, 6, 36, 10).x;
    let end = mean(&film, 13, 6, 15, 10).x;
    let outside = mean(&film, 2, 6, 10, 10).x;
    assert!((centre - 0.25).abs() < 0.03, "centre {centre}");
    assert!(end > 0.005 && end < 0.08, "end {end}");
    assert_eq!(outside, 0.0);
    // A replacement named for a material the file does not have is a typo, and an
    // error listing the file's.
    let text = std::fs::read_to_string(&ron)
        .unwrap()
        .replace("rig.gltf/paint", "rig.gltf/Paint");
    std::fs::write(&ron, text).unwrap();
    let Err(e) = kinescope::load_file(&ron) else {
        panic!("a replacement of no material loaded");
    };
    assert_eq!(
        e.to_string(),
        format!(
            r#"{}: material "rig.gltf/Paint": name: would replace material "Paint" of rig.gltf, which has none of that name (it has: "paint")"#,
            ron.display()
        )
    );
}

#[test]
fn a_known_material_under_a_known_sun_gives_the_expected_pixel() {
    // A square facing +z with base colour (0.5, 0.25, 0.125), metallic 0, under a sun of
    // 683 × 2 lux shining along -z: radiance = albedo / π × 2 W/m².
    let mut g = Gltf::new();
    g.push(
        "materials",
        json!({"name": "clay", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 0.125, 1.0],
               "metallicFactor": 0.0, "roughnessFactor": 1.0}}),
    );
    let mesh = g.mesh(true, Some(0));
    g.node(
        json!({"name": "wall", "mesh": mesh, "scale": [3.0, 3.0, 1.0]}),
        true,
    );
    g.json["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    g.json["extensions"] = json!({"KHR_lights_punctual": {"lights": [
        {"type": "directional", "intensity": 1366.0, "color": [1.0, 1.0, 1.0]}]}});
    // The sun node points its -z along -z (no rotation).
    let sun = g.node(
        json!({"name": "sun", "extensions": {"KHR_lights_punctual": {"light": 0}}}),
        true,
    );
    // A camera 5 units in front, looking down -z.
    g.json["cameras"] =
        json!([{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}]);
    let cam = g.node(
        json!({"name": "cam", "camera": 0, "translation": [0.0, 0.0, 5.0]}),
        true,
    );
    let _ = (sun, cam);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("wall.gltf"), g.text()).unwrap();
    let ron = dir.path().join("wall.ron");
    std::fs::write(
        &ron,
        r#"Scene(version: 1, render: (width: 16, height: 16, samples: 1), import: (path: "wall.gltf"))"#,
    )
    .unwrap();
    let mut stage = load(&ron);
    let (film, _) = render(&mut stage, 0);
    let got = mean(&film, 6, 6, 10, 10);
    // Plus the dielectric highlight seen along the normal: GGX's peak F0 / (4 π alpha²)
    // (alpha = 1) times the irradiance.
    let pi = std::f32::consts::PI;
    let want = Vec3A::new(0.5, 0.25, 0.125) * (2.0 / pi) + Vec3A::splat(0.04 / (4.0 * pi) * 2.0);
    assert!(close(got, want, 0.005 * want.x), "{got} vs {want}");
    // Factors past glTF's 0..=1 are clamped, as the scene's own colours are bounded.
    g.json["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] =
        json!([5000.0, 1e30, 0.125, 1.0]);
    std::fs::write(dir.path().join("wall.gltf"), g.text()).unwrap();
    let mut stage = load(&ron);
    let (film, _) = render(&mut stage, 0);
    let got = mean(&film, 6, 6, 10, 10);
    let want = Vec3A::new(1.0, 1.0, 0.125) * (2.0 / pi) + Vec3A::splat(0.04 / (4.0 * pi) * 2.0);
    assert!(close(got, want, 0.005 * want.x), "{got} vs {want}");
}

#[test]
fn malformed_files_are_errors_naming_the_file_and_the_part() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let base = || {
        let mut g = Gltf::new();
        let mesh = g.mesh(false, None);
        g.node(json!({"name": "n", "mesh": mesh}), true);
        g
    };
    type Edit = Box<dyn Fn(&mut Gltf)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "count",
            Box::new(|g| g.json["accessors"][0]["count"] = json!(1_000_000_000u64)),
            "accessor 0: 1000000000 elements of 12 bytes every 12 from offset 0 do not fit in buffer view 0 (36 bytes)",
        ),
        (
            "index",
            Box::new(|g| {
                let off = g.json["bufferViews"][1]["byteOffset"].as_u64().unwrap() as usize;
                g.bin[off..off + 4].copy_from_slice(&9u32.to_le_bytes());
            }),
            "node \"n\": mesh \"0\" primitive 0: index 9 is out of range (3 vertices)",
        ),
        (
            "view",
            Box::new(|g| g.json["bufferViews"][0]["byteLength"] = json!(4000)),
            "buffer view 0 (bytes 0..+4000) runs past the end of buffer 0",
        ),
        (
            "points",
            Box::new(|g| g.json["meshes"][0]["primitives"][0]["mode"] = json!(0)),
            "is drawn as Points (only triangles, strips and fans can be rendered)",
        ),
        (
            "times",
            Box::new(|g| g.channel(0, "translation", &[0.0, 0.0], &[0.0; 6], "LINEAR")),
            "animation \"Take\" channel 0: key times must increase: key 1 at 0 follows 0",
        ),
        (
            "outputs",
            Box::new(|g| g.channel(0, "translation", &[0.0, 1.0], &[0.0; 3], "LINEAR")),
            "animation \"Take\" channel 0: has 2 keys but 1 output values (expected 2)",
        ),
        (
            "spline",
            Box::new(|g| g.channel(0, "translation", &[0.0], &[0.0; 9], "CUBICSPLINE")),
            "a CUBICSPLINE channel needs at least two keys",
        ),
        (
            "twice",
            Box::new(|g| {
                g.json["nodes"][0]["children"] = json!([1]);
                g.node(json!({"name": "m", "children": [0]}), false);
            }),
            "is reached twice (the node hierarchy must be a tree)",
        ),
        (
            "skin",
            Box::new(|g| {
                g.json["skins"] = json!([{"joints": [0]}]);
                g.json["nodes"][0]["skin"] = json!(0);
            }),
            "node \"n\": is skinned (skinning is not supported)",
        ),
        (
            "required",
            Box::new(|g| {
                g.json["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
                g.json["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
            }),
            "file: invalid glTF: extensionsRequired[0] = \"KHR_draco_mesh_compression\": Unsupported extension",
        ),
        (
            "nan",
            Box::new(|g| g.bin[0..4].copy_from_slice(&f32::NAN.to_le_bytes())),
            "accessor 0 element 0 is not a finite number",
        ),
    ];
    for (name, edit, want) in &cases {
        let mut g = base();
        edit(&mut g);
        let p = write(&format!("{name}.gltf"), &g.text());
        let err = load_err(&p);
        assert!(
            err.starts_with(&p.display().to_string()) && err.contains(want),
            "{name}: {err}\n(wanted {want})"
        );
    }
    // Not glTF at all, a GLB with a bad header, a missing buffer file and a missing file.
    let p = write("junk.gltf", "{ not json");
    assert!(load_err(&p).starts_with(&format!("{}: file: ", p.display())));
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(8u32.to_le_bytes());
    let p = dir.path().join("short.glb");
    std::fs::write(&p, &glb).unwrap();
    assert_eq!(
        load_err(&p),
        format!(
            "{}: file: the GLB header gives a length of 8 bytes, but the file has 12",
            p.display()
        )
    );
    let mut g = base();
    g.json["buffers"] = json!([{"byteLength": 48, "uri": "gone.bin"}]);
    let mut j = g.json.clone();
    j["buffers"] = json!([{"byteLength": 48, "uri": "gone.bin"}]);
    let p = write("nobuffer.gltf", &j.to_string());
    let err = load_err(&p);
    assert!(err.contains("gone.bin: No such file"), "{err}");
    let ron = write(
        "missing.ron",
        r#"Scene(version: 1, import: (path: "nowhere.glb"))"#,
    );
    let err = load_err(&ron);
    assert!(
        err.starts_with(&format!("{}: import: import.path: ", ron.display()))
            && err.contains("nowhere.glb"),
        "{err}"
    );
    // A texture whose image file is missing: the material and image are named, and the
    // path.
    let mut g = base();
    g.json["images"] = json!([{"uri": "gone%20away.png"}]);
    g.json["textures"] = json!([{"source": 0}]);
    g.push(
        "materials",
        json!({"name": "skin", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}),
    );
    g.json["meshes"][0]["primitives"][0]["material"] = json!(0);
    let p = write("noimage.gltf", &g.text());
    let err = load_err(&p);
    assert!(
        err.starts_with(&format!(
            "{}: material \"noimage.gltf/skin\": image 0: uri: ",
            p.display()
        )) && err.contains("gone away.png: No such file"),
        "{err}"
    );
    // An animation that is not there, named with those that are.
    let mut g = base();
    g.channel(0, "translation", &[0.0, 1.0], &[0.0; 6], "LINEAR");
    let p = write("anim.gltf", &g.text());
    let mut loader = kinescope::scene::Loader::default().playing(Some("Run".into()));
    let err = loader.load_file(&p).err().unwrap().to_string();
    assert_eq!(
        err,
        format!(
            "{}: file: has no animation named \"Run\" (it has: \"Take\")",
            p.display()
        )
    );
}

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/gltf")
}

#[test]
fn blenders_interpolations_hold_step_linear_and_bezier_keys() {
    // keys.glb: cubes keyed x = 0, 2, 0 at Blender frames 1, 25, 49 (t = f / 24 s) with
    // Constant, Linear and Bezier interpolation: STEP, LINEAR and CUBICSPLINE channels.
    let mut stage = load(&assets().join("keys.glb"));
    let s = stage.settings().clone();
    assert_eq!(
        (s.fps, s.frames.clone()),
        (24.0, 1..50),
        "frames from the animation"
    );
    let snap = stage.snapshot(0).unwrap();
    let x = |object: u32, t: f32| at(mesh_of(&snap, object), t, Vec3A::ZERO).x;
    let f = |frame: f32| frame / 24.0;
    for frame in [1.0f32, 13.0, 24.9, 25.0, 37.0, 49.0] {
        let t = f(frame);
        let step = if frame < 25.0 {
            0.0
        } else if frame < 49.0 {
            2.0
        } else {
            0.0
        };
        assert_eq!(x(1, t), step, "step at frame {frame}");
        let lin = if frame <= 25.0 {
            2.0 * (frame - 1.0) / 24.0
        } else {
            2.0 * (49.0 - frame) / 24.0
        };
        assert!(
            (x(2, t) - lin).abs() < 1e-4,
            "linear at frame {frame}: {}",
            x(2, t)
        );
    }
    // The Bezier passes its keys, eases (flat at the peak) and is symmetric about it.
    assert!(x(3, f(1.0)).abs() < 1e-5 && (x(3, f(25.0)) - 2.0).abs() < 1e-5);
    assert!((x(3, f(13.0)) - 1.0).abs() < 0.02, "{}", x(3, f(13.0)));
    assert!((x(3, f(7.0)) - x(3, f(43.0))).abs() < 1e-3);
    assert!(x(3, f(24.0)) > 1.98, "flat at the peak: {}", x(3, f(24.0)));
    // The fourth cube turns 90° about Blender's z (glTF's y) over frames 1..25.
    let p = at(mesh_of(&snap, 4), f(13.0), Vec3A::X) - at(mesh_of(&snap, 4), f(13.0), Vec3A::ZERO);
    let want = Vec3A::from(Quat::from_rotation_y(45f32.to_radians()) * Vec3::X);
    assert!(close(p, want, 1e-4), "{p} vs {want}");
}

#[test]
fn the_blender_rig_loads_with_its_hierarchy_materials_lights_and_camera() {
    let path = assets().join("rig.glb");
    let mut loader = kinescope::scene::Loader::default();
    let mut stage = loader.load_file(&path).unwrap();
    assert_eq!(stage.summary().lights, 2);
    let s = stage.settings().clone();
    assert_eq!(s.frames, 1..26);
    // The wheels ride the body: a wheel's centre keeps its offset from the body's.
    let names: Vec<(String, u32)> = stage
        .world()
        .query::<(
            &kinescope::ecs::components::Name,
            &kinescope::ecs::components::SpawnOrder,
        )>()
        .iter()
        .map(|(n, o)| (n.0.to_string(), o.0 + 1))
        .collect();
    let id = |n: &str| {
        names
            .iter()
            .find(|(m, _)| m == n)
            .unwrap_or_else(|| panic!("{n}: {names:?}"))
            .1
    };
    let snap = stage.snapshot(13).unwrap();
    let body = mesh_of(&snap, id("Body"));
    let wheel = mesh_of(&snap, id("Wheel0"));
    let (t0, t1) = (13.0 / 24.0, 14.0 / 24.0);
    let offset = |t: f32| at(wheel, t, Vec3A::ZERO) - at(body, t, Vec3A::ZERO);
    assert!(
        close(offset(t0), offset(t1), 1e-4),
        "{} vs {}",
        offset(t0),
        offset(t1)
    );
    // The car (the body's parent) drives: Blender keyed x = -3, 0, 3 at frames 1, 13, 25 (and y 0, 1, 0,
    // glTF's -z).
    let c = at(body, 13.0 / 24.0, Vec3A::ZERO);
    assert!(close(c, Vec3A::new(0.0, 0.7, -1.0), 1e-4), "{c}");
    // The wheel spins two turns in 24 frames, 30° a frame: a point on its rim turns
    // about the axle by that.
    let rim = |t: f32| at(wheel, t, Vec3A::new(0.35, 0.0, 0.0)) - at(wheel, t, Vec3A::ZERO);
    let turned = rim(t0).angle_between(rim(t1)).to_degrees();
    assert!((turned - 30.0).abs() < 0.5, "{turned}°");
    // The camera zooms from 35 to 50 mm (a KHR_animation_pointer channel on its yfov):
    // with a 36 mm sensor across a 16:9 frame, tan(yfov / 2) = 18 / (lens × 16/9).
    for (frame, lens) in [(1.0f32, 35.0f32), (25.0, 50.0)] {
        let cam = snap.camera.at(frame / 24.0);
        let want = 18.0 / (lens * 16.0 / 9.0);
        assert!(
            (cam.tan_half_fov - want).abs() < 1e-4,
            "frame {frame}: {} vs {want}",
            cam.tan_half_fov
        );
    }
    // No errors, and the spot-free file warns of nothing.
    assert!(loader.warnings.is_empty(), "{:?}", loader.warnings);
}

#[test]
fn the_shipped_files_render_the_same_on_one_and_two_threads() {
    for file in ["rig.glb", "keys.glb"] {
        let path = assets().join(file);
        let frames: Vec<Vec<u8>> = [1usize, 2]
            .iter()
            .map(|&threads| {
                let mut stage = load(&path);
                let job = kinescope::Job::new()
                    .threads(std::num::NonZeroUsize::new(threads).unwrap())
                    .unwrap()
                    .size(48, 27)
                    .spp(2);
                let (film, _) = crate::util::render_job(&mut stage, &job, 13);
                film.pixels
                    .iter()
                    .flat_map(|p| p.to_array())
                    .flat_map(f32::to_le_bytes)
                    .collect()
            })
            .collect();
        assert_eq!(frames[0], frames[1], "{file}");
        if file == "rig.glb" {
            assert!(
                frames[0].iter().any(|&b| b != 0),
                "{file} renders something"
            );
        }
    }
}

#[test]
fn a_gltf_spot_light_is_kinescopes_spot() {
    // A KHR_lights_punctual spot (inner 0.2, outer 0.5 rad, 8 × 683 cd) on a node 2
    // above a floor, its -z turned to point down, against the same spot written in RON.
    let mut g = Gltf::new();
    g.push("materials", json!({"name": "white"}));
    let mesh = g.mesh(true, Some(0));
    let down = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2).to_array();
    g.node(
        json!({"name": "floor", "mesh": mesh, "rotation": down, "scale": [5.0, 5.0, 5.0]}),
        true,
    );
    g.json["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    g.json["extensions"] = json!({"KHR_lights_punctual": {"lights": [{"type": "spot",
        "intensity": 8.0 * 683.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}}]}});
    g.node(
        json!({"name": "spot", "translation": [0.0, 2.0, 0.0], "rotation": down,
                  "extensions": {"KHR_lights_punctual": {"light": 0}}}),
        true,
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("spot.gltf"), g.text()).unwrap();
    let common = r#"render: (width: 48, height: 48, samples: 4),
  camera: (position: (0, 5, 0), look_at: (0, 0, 0), up: (0, 0, -1), projection: Orthographic(height: 6))"#;
    let imported = dir.path().join("imported.ron");
    std::fs::write(
        &imported,
        format!(r#"Scene(version: 1, {common}, materials: [(name: "spot.gltf/white", diffuse: Rgb(1, 1, 1))], import: (path: "spot.gltf"))"#),
    )
    .unwrap();
    let written = format!(
        r#"Scene(version: 1, {common}, materials: [(name: "white", diffuse: Rgb(1, 1, 1))],
  lights: [Spot(position: (0, 2, 0), direction: (0, -1, 0), inner: {}, outer: {}, intensity: 8.0)],
  entities: [(name: "floor", shape: Plane(), material: "white")])"#,
        0.2f32.to_degrees(),
        0.5f32.to_degrees()
    );
    let (a, _) = render(&mut load(&imported), 0);
    let (b, _) = render(&mut crate::util::scene(&written), 0);
    let peak = b.pixels.iter().map(|p| p.x).fold(0.0, f32::max);
    assert!(peak > 0.5, "the spot lights the floor: {peak}");
    for (i, (p, q)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        assert!(
            (*p - *q).abs().max_element() < 1e-3,
            "pixel {i}: {p} vs {q}"
        );
    }
}

#[test]
fn a_file_without_camera_or_lights_is_framed_and_lit() {
    // A square far from the origin, and nothing else: the view is aimed at it and a
    // default sun lights it (each with a warning).
    let mut g = Gltf::new();
    let mesh = g.mesh(true, None);
    g.node(json!({"name": "far", "mesh": mesh, "translation": [100.0, 50.0, -30.0], "scale": [10.0, 10.0, 10.0]}), true);
    let (_dir, path) = g.write("far.gltf");
    let mut loader = kinescope::scene::Loader::default();
    let mut stage = loader.load_file(&path).unwrap();
    assert_eq!(loader.warnings.len(), 2, "{:?}", loader.warnings);
    assert!(
        loader.warnings[0].ends_with("far.gltf: has no camera: the view is framed on its contents")
    );
    let job = kinescope::Job::new().size(32, 18).spp(1);
    let (film, _) = crate::util::render_job(&mut stage, &job, 0);
    // The square (20 units wide) fills the middle of the view, lit.
    let centre = mean(&film, 14, 7, 18, 11);
    assert!(centre.min_element() > 0.2, "{centre}");
}

/// A 4x4 PNG of four 2x2 quadrants: red, green (top row), blue, yellow.
fn quadrants_png() -> Vec<u8> {
    let colours = [[255u8, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0]];
    let mut rgb = Vec::new();
    for y in 0..4 {
        for x in 0..4 {
            rgb.extend(colours[(y / 2) * 2 + x / 2]);
        }
    }
    let mut png = Vec::new();
    {
        let mut e = ::png::Encoder::new(&mut png, 4, 4);
        e.set_color(::png::ColorType::Rgb);
        e.write_header().unwrap().write_image_data(&rgb).unwrap();
    }
    png
}

/// A .gltf of a square (side 2, facing +z, uvs over the image) with `material` (its
/// textures may use image 0, the `png` given), and a RON scene with no lights looking
/// at it; the rendered 16x16 film.
fn render_square(png: &[u8], material: Value, extensions: Option<Value>) -> kinescope::film::Film {
    let mut g = Gltf::new();
    let pos = g.floats(
        &[-1., -1., 0., 1., -1., 0., 1., 1., 0., -1., 1., 0.],
        "VEC3",
    );
    let uv = g.floats(&[0., 1., 1., 1., 1., 0., 0., 0.], "VEC2");
    let idx = g.indices(&[0, 1, 2, 0, 2, 3]);
    g.push("meshes", json!({"primitives": [{"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": idx, "material": 0}]}));
    g.node(json!({"mesh": 0}), true);
    if let Some(e) = extensions {
        g.json["extensionsUsed"] = e;
    }
    g.json["images"] = json!([{"uri": format!("data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(png))}]);
    g.json["textures"] = json!([{"source": 0}]);
    g.push("materials", material);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("t.gltf"), g.text()).unwrap();
    std::fs::write(
        dir.path().join("t.ron"),
        r#"Scene(version: 1, render: (width: 16, height: 16, samples: 1, ambient: (1, 1, 1)),
  camera: (position: (0, 0, 5), look_at: (0, 0, 0), projection: Orthographic(height: 2)),
  import: (path: "t.gltf"))"#,
    )
    .unwrap();
    render(&mut load(&dir.path().join("t.ron")), 0).0
}

#[test]
fn an_emissive_texture_glows_in_its_own_colours() {
    // A black dielectric glowing through the quadrant image at strength 2 (the ambient
    // light adds nothing to a black surface).
    let film = render_square(
        &quadrants_png(),
        json!({"emissiveFactor": [1.0, 1.0, 1.0], "emissiveTexture": {"index": 0},
               "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}},
               "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0}}),
        Some(json!(["KHR_materials_emissive_strength"])),
    );
    for ((x, y), want) in [
        ((3, 3), [2.0, 0.0, 0.0]),
        ((12, 3), [0.0, 2.0, 0.0]),
        ((3, 12), [0.0, 0.0, 2.0]),
        ((12, 12), [2.0, 2.0, 0.0]),
    ] {
        assert!(
            close(film.get(x, y), Vec3A::from(want), 0.04),
            "({x}, {y}): {}",
            film.get(x, y)
        );
    }
}

#[test]
fn texture_transforms_and_flipped_v_put_the_image_where_the_file_says() {
    // A 4x4 PNG of four 2x2 quadrants (glTF's v runs down the image: the first row is
    // its top), on a square whose uvs span the image; KHR_texture_transform scales by
    // a half and offsets u by a half, so the square shows the top-right quadrant.
    let png = quadrants_png();
    let render_with = |transform: Option<Value>| {
        let mut info = json!({"index": 0});
        if let Some(t) = &transform {
            info["extensions"] = json!({"KHR_texture_transform": t});
        }
        let material =
            json!({"pbrMetallicRoughness": {"baseColorTexture": info, "metallicFactor": 0.0}});
        render_square(
            &png,
            material,
            transform.map(|_| json!(["KHR_texture_transform"])),
        )
    };
    // Without a transform: the image as drawn, its top-left quadrant (red) top left.
    let plain = render_with(None);
    let near = |c: Vec3A, want: [f32; 3]| close(c, Vec3A::from(want), 0.02);
    assert!(
        near(plain.get(3, 3), [1.0, 0.0, 0.0]),
        "{}",
        plain.get(3, 3)
    );
    assert!(
        near(plain.get(12, 3), [0.0, 1.0, 0.0]),
        "{}",
        plain.get(12, 3)
    );
    assert!(
        near(plain.get(3, 12), [0.0, 0.0, 1.0]),
        "{}",
        plain.get(3, 12)
    );
    assert!(
        near(plain.get(12, 12), [1.0, 1.0, 0.0]),
        "{}",
        plain.get(12, 12)
    );
    // Scaled by a half and offset by half a width: the top-right quadrant everywhere.
    let moved = render_with(Some(json!({"scale": [0.5, 0.5], "offset": [0.5, 0.0]})));
    for (x, y) in [(4, 4), (8, 8), (11, 4), (4, 11)] {
        assert!(
            near(moved.get(x, y), [0.0, 1.0, 0.0]),
            "({x}, {y}): {}",
            moved.get(x, y)
        );
    }
}

#[test]
fn authored_tangents_orient_normal_maps() {
    // A square facing +z with a normal map tilting the normal 37° along the tangent
    // (tangent-space (0.6, 0, 0.8)). Its uvs run along x, but its TANGENT says y: the
    // normal then tilts towards +y and faces a sun shining from there (cos 1), where
    // the uv tangent would tilt it along x (cos 0.64).
    let mut png = Vec::new();
    {
        let texel = [204u8, 128, 230];
        let mut e = ::png::Encoder::new(&mut png, 2, 2);
        e.set_color(::png::ColorType::Rgb);
        e.write_header()
            .unwrap()
            .write_image_data(&texel.repeat(4))
            .unwrap();
    }
    // `first`: the first vertex's tangent, or no TANGENT attribute.
    let render_with = |first: Option<[f32; 4]>| {
        let mut g = Gltf::new();
        let pos = g.floats(
            &[-1., -1., 0., 1., -1., 0., 1., 1., 0., -1., 1., 0.],
            "VEC3",
        );
        let nrm = g.floats(&[0., 0., 1.].repeat(4), "VEC3");
        let uv = g.floats(&[0., 1., 1., 1., 1., 0., 0., 0.], "VEC2");
        let idx = g.indices(&[0, 1, 2, 0, 2, 3]);
        let mut attributes = json!({"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv});
        if let Some(t) = first {
            let mut tangents = [0., 1., 0., 1.].repeat(4);
            tangents[..4].copy_from_slice(&t);
            attributes["TANGENT"] = json!(g.floats(&tangents, "VEC4"));
        }
        g.push(
            "meshes",
            json!({"primitives": [{"attributes": attributes, "indices": idx, "material": 0}]}),
        );
        g.node(json!({"mesh": 0}), true);
        g.json["images"] = json!([{"uri": format!("data:image/png;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&png))}]);
        g.json["textures"] = json!([{"source": 0}]);
        g.push(
            "materials",
            json!({"name": "m", "normalTexture": {"index": 0}, "pbrMetallicRoughness": {"metallicFactor": 0.0}}),
        );
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("n.gltf"), g.text()).unwrap();
        std::fs::write(
            dir.path().join("n.ron"),
            r#"Scene(version: 1, render: (width: 8, height: 8, samples: 1),
  camera: (position: (0, 0, 5), look_at: (0, 0, 0), projection: Orthographic(height: 1)),
  lights: [Directional(direction: (0, -0.6, -0.8), intensity: 1.0)],
  import: (path: "n.gltf"))"#,
        )
        .unwrap();
        let mut loader = kinescope::scene::Loader::default();
        let mut stage = loader.load_file(&dir.path().join("n.ron")).unwrap();
        let (film, _) = render(&mut stage, 0);
        (mean(&film, 2, 2, 6, 6).x, loader.warnings)
    };
    // A white dielectric (its faint highlight aside): radiance is cos / π.
    let ((with, _), (without, _)) = (render_with(Some([0., 1., 0., 1.])), render_with(None));
    assert!((with - 1.0 / std::f32::consts::PI).abs() < 0.01, "{with}");
    let ratio = without / with;
    assert!(
        (ratio - 0.64).abs() < 0.02,
        "uv tangent {without}, authored {with}: {ratio}"
    );
    // A zero tangent anywhere: the uvs' tangents, with a warning.
    let (zero, warnings) = render_with(Some([0.0; 4]));
    assert_eq!(zero, without);
    assert!(
        warnings.len() == 1
            && warnings[0].ends_with(
                ": mesh \"0\" primitive 0: a TANGENT is zero: none are used, and normal \
                 maps take their tangents from the texture coordinates"
            ),
        "{warnings:?}"
    );
}

/// A primitive's degenerate triangles are dropped with a warning, which every load that
/// uses the mesh gives (the second from the loader's cache), once however many nodes
/// share it.
#[test]
fn dropped_triangles_are_warned_of_by_every_load() {
    let mut g = Gltf::new();
    let pos = g.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0., 2., 0., 0.], "VEC3");
    // The second triangle's corners lie on a line.
    let idx = g.indices(&[0, 1, 2, 0, 1, 3]);
    let mesh = g.push(
        "meshes",
        json!({"primitives": [{"attributes": {"POSITION": pos}, "indices": idx}]}),
    );
    g.node(json!({"name": "a", "mesh": mesh}), true);
    g.node(
        json!({"name": "b", "mesh": mesh, "translation": [3.0, 0.0, 0.0]}),
        true,
    );
    let (_dir, path) = g.write("flat.gltf");
    let mut loader = kinescope::scene::Loader::default();
    let dropped = |w: &[String]| {
        w.iter()
            .filter(|w| w.ends_with(": 1 degenerate triangle dropped"))
            .count()
    };
    loader.load_file(&path).unwrap();
    assert_eq!(dropped(&loader.warnings), 1, "{:?}", loader.warnings);
    assert_eq!((loader.meshes_built, loader.meshes_reused), (1, 0));
    loader.load_file(&path).unwrap();
    assert_eq!(
        (loader.meshes_built, loader.meshes_reused),
        (0, 1),
        "the second load reuses the mesh both nodes share"
    );
    assert_eq!(dropped(&loader.warnings), 1, "{:?}", loader.warnings);
}

#[test]
fn a_changed_external_buffer_is_read_again_by_a_reused_loader() {
    // `kinescope watch` keeps one loader, whose cache keys a glTF's meshes by its bytes:
    // those of its .bin too, or an edited .bin would leave the old triangles.
    let dir = tempfile::tempdir().unwrap();
    let mut g = Gltf::new();
    let mesh = g.mesh(false, None);
    g.node(json!({"name": "n", "mesh": mesh}), true);
    let mut j = g.json.clone();
    j["buffers"] = json!([{"byteLength": g.bin.len(), "uri": "m.bin"}]);
    for key in ["animations", "materials"] {
        j.as_object_mut().unwrap().remove(key);
    }
    let path = dir.path().join("m.gltf");
    std::fs::write(&path, j.to_string()).unwrap();
    std::fs::write(dir.path().join("m.bin"), &g.bin).unwrap();
    let mut loader = kinescope::scene::Loader::default();
    let rightmost = |loader: &mut kinescope::scene::Loader| {
        let mut stage = loader.load_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let snap = stage.snapshot(0).unwrap();
        let m = &snap.geometry.meshes[0].shape;
        let mut p = m.positions.clone();
        p.sort_by(|a, b| a.x.total_cmp(&b.x));
        p[2]
    };
    assert_eq!(rightmost(&mut loader), Vec3A::X);
    // The positions lead the buffer: vertex 1 (1, 0, 0) moves to (0.5, 0, 0).
    let mut bin = g.bin.clone();
    bin[12..16].copy_from_slice(&0.5f32.to_le_bytes());
    std::fs::write(dir.path().join("m.bin"), &bin).unwrap();
    assert_eq!(rightmost(&mut loader), Vec3A::new(0.5, 0.0, 0.0));
}

#[test]
fn a_zero_normal_gives_flat_shading_with_a_warning() {
    let mut g = Gltf::new();
    let pos = g.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3");
    let nrm = g.floats(&[0., 0., 1., 0., 0., 0., 0., 0., 1.], "VEC3");
    let idx = g.indices(&[0, 1, 2]);
    let mesh = g.push(
        "meshes",
        json!({"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm}, "indices": idx}]}),
    );
    g.node(json!({"name": "n", "mesh": mesh}), true);
    let (_dir, path) = g.write("z.gltf");
    let mut loader = kinescope::scene::Loader::default();
    let mut stage = loader.load_file(&path).unwrap();
    assert_eq!(
        loader.warnings[0],
        format!(
            "{}: node \"n\": mesh \"0\" primitive 0: a NORMAL is zero: none are used, and the mesh is flat shaded",
            path.display()
        )
    );
    let snap = stage.snapshot(0).unwrap();
    assert!(snap.geometry.meshes[0].shape.normals.is_empty());
}
