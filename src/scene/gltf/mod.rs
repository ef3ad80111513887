//! glTF 2.0 import: a `.gltf` or `.glb` file becomes scene entities before the
//! entities are converted, so everything downstream (parents, keys, bounds, the frame
//! loop) treats imported nodes like written ones.
//!
//! - Each node of the file's scene is an entity with the node's name (made unique), its
//!   TRS transform and `parent`; a mesh's primitives are shapes (one BVH per primitive,
//!   shared by every node that uses the mesh), a `KHR_lights_punctual` light an entity's
//!   light, the first camera the scene's camera (when importing whole).
//! - Materials are mapped onto Kinescope's model (the table in docs/GLTF.md) and named
//!   `file/material`, so a scene can replace one by defining that name.
//! - The chosen animation's channels become keyframe tracks (STEP, LINEAR with slerp,
//!   CUBICSPLINE), evaluated at every ray's time like any motion.
//!
//! Every error names the glTF file and the node, mesh, accessor or animation at fault.

mod data;

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use gltf::accessor::Dimensions;
use gltf::animation::{Interpolation as GltfInterp, Property};

use super::format::*;
use super::resources::{Resources, bytes_hash};
use super::validate::Ctx;
use crate::error::{Error, Result, quoted};
use crate::geometry::{Mesh, Shape};
use crate::math::{Quat, Vec2, Vec3, Vec3A};
use crate::motion::{Interpolation, Keys, Motion, Track};
use crate::shading::image::{Image, Wrap};
use crate::shading::texture::ImageMap;
use crate::shading::{Bump, Material, Texture};
use data::Buffers;
use glam::Mat4;

/// Photometric to radiometric: glTF's candela and lux over Kinescope's W/sr and W/m²
/// (the luminous efficacy glTF exporters, Blender's included, multiply by).
pub const LUMENS_PER_WATT: f32 = 683.0;

/// What an imported node brings that the format cannot say: its built shape and its
/// keyed motion.
pub(super) struct Extra {
    pub shape: Option<Shape>,
    pub motion: Option<Motion>,
}

/// The result of expanding a scene's glTF references.
#[derive(Default)]
pub(super) struct Imported {
    /// One per entity of the expanded list (empty when nothing was imported).
    pub extras: Vec<Option<Extra>>,
    /// The files' materials, by name (`file/material`).
    pub materials: Vec<(String, Material)>,
    /// Notes on what was approximated or left out.
    pub warnings: Vec<String>,
    /// First and last key time of the animations played, seconds.
    pub time_range: Option<(f32, f32)>,
    /// Each imported file as the scene wrote its path (its materials' names start with
    /// it and a slash).
    pub files: Vec<String>,
}

/// Replaces every entity whose shape is `Gltf(..)` by a group with the file's node tree
/// under it, and adds `file.import`'s nodes, lights and camera. `animation`: the command
/// line's choice, overriding the scene's.
pub(super) fn expand(
    file: &mut SceneFile,
    path: &Path,
    res: &mut Resources,
    animation: Option<&str>,
) -> Result<Imported> {
    let wants = |e: &EntityDesc| matches!(e.shape, Some(ShapeDesc::Gltf { .. }));
    if file.import.is_none() && !file.entities.iter().any(wants) {
        if let Some(name) = animation {
            return Err(crate::error::Error::Usage(format!(
                "--animation {}: {} imports no glTF file, so it has no animation to play",
                quoted(name),
                path.display()
            )));
        }
        return Ok(Imported::default());
    }
    let mut taken: HashSet<String> = file.entities.iter().map(|e| e.name.clone()).collect();
    let mut out = Imported::default();
    let mut docs: HashMap<String, Arc<Doc>> = HashMap::new();
    let mut material_names: HashSet<String> = HashSet::new();
    let entities = std::mem::take(&mut file.entities);
    let mut expanded = Vec::with_capacity(entities.len());
    for mut e in entities {
        let Some(ShapeDesc::Gltf {
            path: rel,
            animation: own,
        }) = e.shape.take()
        else {
            expanded.push(e);
            out.extras.push(None);
            continue;
        };
        let c = Ctx {
            path,
            context: format!("entity {}", quoted(&e.name)),
        };
        if e.light.is_some() {
            return Err(c.err("light", "an entity carries a shape or a light, not both"));
        }
        let doc = doc(&mut docs, &c, "shape.path", &rel, res)?;
        let group = e.name.clone();
        let material = e.material.take();
        expanded.push(e);
        out.extras.push(None);
        let mut spawn = Spawn {
            prefix: format!("{group}/"),
            root_parent: Some(group),
            default_material: material,
            ..Spawn::new(&doc, res, &mut taken, &mut out, &mut expanded)
        };
        spawn.scene(animation.or(own.as_deref()))?;
        spawn.materials(&mut material_names)?;
    }
    if let Some(import) = file.import.clone() {
        let c = Ctx {
            path,
            context: "import".into(),
        };
        let doc = doc(&mut docs, &c, "import.path", &import.path, res)?;
        let mut spawn = Spawn::new(&doc, res, &mut taken, &mut out, &mut expanded);
        spawn.scene(animation.or(import.animation.as_deref()))?;
        spawn.materials(&mut material_names)?;
        let no_lights = spawn.lights == 0
            && file.lights.is_empty()
            && file.render.ambient == [0.0; 3]
            && !spawn.entities.iter().any(|e| e.light.is_some());
        let (bounds, found) = (spawn.bounds, spawn.camera.is_some());
        out_frame(
            file,
            &import,
            bounds,
            found,
            no_lights,
            &mut spawn.out.warnings,
            &doc,
        );
        if let (true, Some((parent, projection, index))) = (import.camera, spawn.camera.take()) {
            let ron = &file.camera;
            let mut motion = ron.motion.clone();
            if let Some(k) = spawn.camera_keys.remove(&index) {
                let m = motion.get_or_insert_with(CameraMotionDesc::default);
                if m.fov.is_none() {
                    m.fov = Some(k);
                }
            }
            file.camera = CameraDesc {
                position: [0.0; 3],
                look_at: [0.0, 0.0, -1.0],
                up: [0.0, 1.0, 0.0],
                fov: match projection {
                    Lens::Perspective { yfov } => yfov.to_degrees(),
                    Lens::Orthographic { .. } => ron.fov,
                },
                projection: match projection {
                    Lens::Perspective { .. } => ProjectionDesc::Perspective,
                    Lens::Orthographic { height } => ProjectionDesc::Orthographic { height },
                },
                aperture: ron.aperture,
                focus_distance: ron.focus_distance,
                shutter: ron.shutter,
                motion,
                parent: Some(parent),
            };
        }
    }
    file.entities = expanded;
    if file.render.frames.is_none()
        && let Some((t0, t1)) = out.time_range
    {
        let fps = file.render.fps.clamp(MIN_FPS, MAX_FPS);
        let start = (t0 * fps).round().clamp(0.0, u32::MAX as f32 / 2.0) as u32;
        let end = ((t1 * fps).round().clamp(0.0, u32::MAX as f32 / 2.0) as u32).max(start) + 1;
        file.render.frames = Some(FrameRangeDesc { start, end });
    }
    Ok(out)
}

/// For a file imported whole without a camera, into a scene that does not place its
/// camera (when the import may choose the view): the scene's camera looks at the file's
/// meshes from the front and a little above, far
/// enough for their bounding sphere to fit the view. Without lights anywhere (and no
/// ambient): a sun over the camera's shoulder. Each says so in a warning.
fn out_frame(
    file: &mut SceneFile,
    import: &ImportDesc,
    bounds: Option<crate::math::Aabb>,
    has_camera: bool,
    no_lights: bool,
    warnings: &mut Vec<String>,
    doc: &Doc,
) {
    let d = CameraDesc::default();
    let c = &file.camera;
    let placed = c.position != d.position
        || c.look_at != d.look_at
        || c.parent.is_some()
        || c.motion
            .as_ref()
            .is_some_and(|m| m.position.is_some() || m.look_at.is_some());
    if import.camera
        && !has_camera
        && !placed
        && let Some(b) = bounds
    {
        let centre = Vec3::from(b.center());
        let radius = (Vec3::from(b.max) - Vec3::from(b.min)).length().max(1e-3) * 0.5;
        let half = (file.camera.fov.clamp(1.0, 170.0) * 0.5).to_radians();
        let distance = radius / half.sin() * 1.05;
        let eye = centre + Vec3::new(0.0, 0.35, 1.0).normalize() * distance;
        let c = &mut file.camera;
        (c.position, c.look_at, c.up, c.parent) =
            (eye.to_array(), centre.to_array(), [0.0, 1.0, 0.0], None);
        warnings.push(format!(
            "{}: has no camera: the view is framed on its contents",
            doc.path.display()
        ));
    }
    if no_lights && bounds.is_some() {
        let from = (Vec3::from(file.camera.position) - Vec3::from(file.camera.look_at))
            .normalize_or(Vec3::Z);
        let side = from.cross(Vec3::Y).normalize_or(Vec3::X);
        let towards = (from + Vec3::Y - side * 0.6).normalize();
        file.lights.push(LightDesc::Directional {
            direction: (-towards).to_array(),
            color: [1.0; 3],
            intensity: 3.0,
            animate: None,
        });
        warnings.push(format!(
            "{}: has no lights (nor has the scene): lit by a default sun",
            doc.path.display()
        ));
    }
}

/// A parsed glTF file and its buffers.
struct Doc {
    /// The file as named by the scene (material names start with it).
    rel: String,
    /// The file's path, for messages.
    path: PathBuf,
    /// Folder of `rel`, for the files it references.
    dir: PathBuf,
    document: gltf::Document,
    buffers: Buffers,
    /// Hash of the file's bytes and of its external buffers': cache keys of its meshes
    /// and images.
    key: u64,
    /// The `KHR_animation_pointer` channels.
    pointers: Vec<Pointer>,
}

/// A `KHR_animation_pointer` channel: animation, sampler and the property's JSON pointer.
struct Pointer {
    anim: usize,
    sampler: usize,
    pointer: String,
}

/// Takes the `KHR_animation_pointer` channels out of the document (and the extension
/// out of its required list, as it is read here).
fn take_pointers(json: &mut serde_json::Value) -> Vec<Pointer> {
    use serde_json::Value;
    let mut out = Vec::new();
    for key in ["extensionsUsed", "extensionsRequired"] {
        if let Some(list) = json.get_mut(key).and_then(Value::as_array_mut) {
            list.retain(|e| e != "KHR_animation_pointer");
        }
    }
    let Some(anims) = json.get_mut("animations").and_then(Value::as_array_mut) else {
        return out;
    };
    for (anim, a) in anims.iter_mut().enumerate() {
        let Some(channels) = a.get_mut("channels").and_then(Value::as_array_mut) else {
            continue;
        };
        channels.retain(|c| {
            let target = &c["target"];
            if target["path"] != "pointer" {
                return true;
            }
            let pointer = target["extensions"]["KHR_animation_pointer"]["pointer"].as_str();
            if let (Some(p), Some(s)) = (pointer, c["sampler"].as_u64()) {
                out.push(Pointer {
                    anim,
                    sampler: s as usize,
                    pointer: p.to_string(),
                });
            }
            false
        });
    }
    out
}

impl Doc {
    fn err(&self, context: impl Into<String>, msg: impl Into<String>) -> Error {
        Error::Gltf {
            path: self.path.clone(),
            context: context.into(),
            msg: msg.into(),
        }
    }
}

fn doc(
    docs: &mut HashMap<String, Arc<Doc>>,
    c: &Ctx,
    field: &str,
    rel: &str,
    res: &mut Resources,
) -> Result<Arc<Doc>> {
    if let Some(d) = docs.get(rel) {
        return Ok(d.clone());
    }
    let lower = rel.to_ascii_lowercase();
    if !(lower.ends_with(".gltf") || lower.ends_with(".glb")) {
        return Err(c.err(field, format!("{}: not a .gltf or .glb file", quoted(rel))));
    }
    let (path, bytes, mut key) = res.file(c, field, rel, 0x91f7)?;
    let fail = |context: &str, msg: String| Error::Gltf {
        path: path.clone(),
        context: context.into(),
        msg,
    };
    data::check_glb_header(&bytes).map_err(|m| fail("file", m))?;
    let (text, blob) = data::split_glb(&bytes).map_err(|m| fail("file", m))?;
    let mut json: serde_json::Value =
        serde_json::from_slice(text).map_err(|e| fail("file", format!("not glTF JSON: {e}")))?;
    // KHR_animation_pointer channels have no node, which the gltf crate requires: they
    // are taken out first and read here.
    let pointers = take_pointers(&mut json);
    let root: gltf::json::Root =
        serde_json::from_value(json).map_err(|e| fail("file", format!("invalid glTF: {e}")))?;
    let document = gltf::Document::from_json(root).map_err(|e| fail("file", e.to_string()))?;
    let blob = blob.map(<[u8]>::to_vec);
    drop(bytes);
    for ext in document.extensions_required() {
        if !SUPPORTED_REQUIRED.contains(&ext) {
            return Err(fail(
                "file",
                format!("requires the extension {ext}, which Kinescope cannot read"),
            ));
        }
    }
    let dir = Path::new(rel)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let mut buffers = Vec::new();
    let mut blob = blob;
    for b in document.buffers() {
        let context = format!("buffer {}", b.index());
        let bytes = match b.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                fail(
                    &context,
                    "refers to the GLB's binary chunk, which is missing".into(),
                )
            })?,
            gltf::buffer::Source::Uri(uri) => match data::data_uri(uri) {
                Some(d) => d.map_err(|m| fail(&context, m))?,
                None => {
                    let file = dir.join(data::uri_path(uri).map_err(|m| fail(&context, m))?);
                    // The meshes' cache keys cover their buffers' bytes too: a .bin
                    // changed under an unchanged .gltf is new geometry.
                    let (_, bytes, buffer_key) = res.file(c, field, &file.to_string_lossy(), 0)?;
                    key = key.rotate_left(17) ^ buffer_key;
                    bytes
                }
            },
        };
        if bytes.len() < b.length() {
            return Err(fail(
                &context,
                format!("declares {} bytes but has {}", b.length(), bytes.len()),
            ));
        }
        buffers.push(bytes);
    }
    let d = Arc::new(Doc {
        rel: rel.to_string(),
        path,
        dir,
        document,
        buffers: Buffers(buffers),
        key,
        pointers,
    });
    docs.insert(rel.to_string(), d.clone());
    Ok(d)
}

/// Extensions a file may require that the import understands (or may ignore).
const SUPPORTED_REQUIRED: [&str; 5] = [
    "KHR_texture_transform",
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_emissive_strength",
];

/// A material's texture: its image, the texture (for its sampler), its uv scale and
/// offset.
type MaterialTexture<'t> = (Arc<Image>, gltf::Texture<'t>, (Vec2, Vec2));

/// A camera's projection as the file gives it.
#[derive(Clone, Copy)]
enum Lens {
    Perspective { yfov: f32 },
    Orthographic { height: f32 },
}

/// Spawning one file's node tree into the entity list.
struct Spawn<'a, 'r> {
    doc: &'a Doc,
    res: &'a mut Resources<'r>,
    taken: &'a mut HashSet<String>,
    /// Prepended to node names.
    prefix: String,
    /// Parent of the scene's root nodes.
    root_parent: Option<String>,
    /// A material for primitives without one (the importing entity's).
    default_material: Option<String>,
    out: &'a mut Imported,
    entities: &'a mut Vec<EntityDesc>,
    /// The first camera met: the entity it rides, its lens and its index.
    camera: Option<(String, Lens, usize)>,
    /// Keyed `yfov` of cameras (degrees), by camera index (`KHR_animation_pointer`).
    camera_keys: HashMap<usize, ScalarTrackDesc>,
    /// Keyed colour and intensity of lights, by light index.
    light_keys: HashMap<usize, LightKeysDesc>,
    /// World bounds of the file's meshes in their rest poses.
    bounds: Option<crate::math::Aabb>,
    /// Lights met.
    lights: usize,
}

impl<'a, 'r> Spawn<'a, 'r> {
    /// Spawning `doc`'s nodes at the root of the list, unprefixed.
    fn new(
        doc: &'a Doc,
        res: &'a mut Resources<'r>,
        taken: &'a mut HashSet<String>,
        out: &'a mut Imported,
        entities: &'a mut Vec<EntityDesc>,
    ) -> Self {
        Spawn {
            doc,
            res,
            taken,
            prefix: String::new(),
            root_parent: None,
            default_material: None,
            out,
            entities,
            camera: None,
            camera_keys: HashMap::new(),
            light_keys: HashMap::new(),
            bounds: None,
            lights: 0,
        }
    }

    fn unique(&mut self, name: String) -> String {
        let mut n = name.clone();
        let mut k = 2;
        while self.taken.contains(&n) {
            n = format!("{name}#{k}");
            k += 1;
        }
        self.taken.insert(n.clone());
        n
    }

    fn material_name(&self, m: &gltf::Material) -> String {
        match (m.index(), m.name()) {
            (Some(_), Some(n)) => format!("{}/{n}", self.doc.rel),
            (i, _) => format!("{}/material {}", self.doc.rel, i.unwrap_or(0)),
        }
    }

    fn push(&mut self, e: EntityDesc, extra: Extra) {
        self.entities.push(e);
        self.out.extras.push(Some(extra));
    }

    /// The nodes of the file's default scene (or its first), depth first.
    fn scene(&mut self, animation: Option<&str>) -> Result<()> {
        let doc = self.doc;
        let scene = doc
            .document
            .default_scene()
            .or_else(|| doc.document.scenes().next())
            .ok_or_else(|| doc.err("file", "has no scene"))?;
        let motions = self.animation(animation)?;
        let mut seen = vec![false; doc.document.nodes().len()];
        let mut stack: Vec<(gltf::Node, Option<String>, Mat4)> = scene
            .nodes()
            .map(|n| (n, self.root_parent.clone(), Mat4::IDENTITY))
            .collect();
        stack.reverse();
        while let Some((node, parent, above)) = stack.pop() {
            let i = node.index();
            if std::mem::replace(&mut seen[i], true) {
                return Err(doc.err(
                    format!("node {i}"),
                    "is reached twice (the node hierarchy must be a tree)",
                ));
            }
            let world = above * Mat4::from_cols_array_2d(&node.transform().matrix());
            let name = self.node(&node, parent, motions.get(&i).cloned(), &world)?;
            let children: Vec<_> = node.children().collect();
            for child in children.into_iter().rev() {
                stack.push((child, Some(name.clone()), world));
            }
        }
        Ok(())
    }

    /// Spawns `node` (and its primitives and light); returns its entity's name.
    fn node(
        &mut self,
        node: &gltf::Node,
        parent: Option<String>,
        motion: Option<Motion>,
        world: &Mat4,
    ) -> Result<String> {
        let doc = self.doc;
        let label = match node.name() {
            Some(n) => n.to_string(),
            None => format!("node {}", node.index()),
        };
        let context = format!("node {}", quoted(&label));
        if node.skin().is_some() {
            return Err(doc.err(context, "is skinned (skinning is not supported)"));
        }
        let name = self.unique(format!("{}{label}", self.prefix));
        let transform = match node.transform() {
            gltf::scene::Transform::Matrix { matrix } => {
                let (s, r, t) = Mat4::from_cols_array_2d(&matrix).to_scale_rotation_translation();
                trs(t, r, s)
            }
            gltf::scene::Transform::Decomposed {
                translation,
                rotation,
                scale,
            } => trs(
                Vec3::from(translation),
                Quat::from_array(rotation),
                Vec3::from(scale),
            ),
        };
        let mut entity = EntityDesc {
            name: name.clone(),
            shape: None,
            parent,
            light: None,
            array: None,
            scatter: None,
            material: None,
            transform,
            motion: None,
        };
        let mut shapes = Vec::new();
        if let Some(mesh) = node.mesh() {
            for p in mesh.primitives() {
                shapes.push(self.primitive(&context, &mesh, &p)?);
            }
        }
        for (shape, _) in &shapes {
            if let Shape::Mesh(m) = shape {
                let b = crate::math::transform_aabb(&glam::Affine3A::from_mat4(*world), &m.bounds);
                self.bounds = Some(self.bounds.map_or(b, |a| a.union(&b)));
            }
        }
        let light = node.light().map(|l| self.light(&l));
        self.lights += light.is_some() as usize;
        if let Some(cam) = node.camera()
            && self.camera.is_none()
        {
            let lens = match cam.projection() {
                gltf::camera::Projection::Perspective(p) => Lens::Perspective { yfov: p.yfov() },
                gltf::camera::Projection::Orthographic(o) => Lens::Orthographic {
                    height: 2.0 * o.ymag().abs(),
                },
            };
            self.camera = Some((name.clone(), lens, cam.index()));
        }
        // One primitive and no light: the node's entity carries it. Otherwise each
        // primitive (and the light) is a child at the node's origin.
        let alone = shapes.len() == 1 && light.is_none();
        let child = |me: &mut Self, what: String| EntityDesc {
            name: me.unique(format!("{name}/{what}")),
            shape: None,
            parent: Some(name.clone()),
            light: None,
            array: None,
            scatter: None,
            material: None,
            transform: TransformDesc::default(),
            motion: None,
        };
        entity.motion = motion.as_ref().map(|_| MotionDesc::default());
        let mut shape = None;
        if alone && let Some((s, m)) = shapes.pop() {
            (shape, entity.material) = (Some(s), m);
        }
        let mut light = light;
        if shapes.is_empty() && shape.is_none() {
            entity.light = light.take();
        }
        self.push(entity, Extra { shape, motion });
        for (k, (shape, material)) in shapes.into_iter().enumerate() {
            let mut e = child(self, format!("primitive {k}"));
            e.material = material;
            self.push(
                e,
                Extra {
                    shape: Some(shape),
                    motion: None,
                },
            );
        }
        if let Some(l) = light {
            let mut e = child(self, "light".into());
            e.light = Some(l);
            self.push(
                e,
                Extra {
                    shape: None,
                    motion: None,
                },
            );
        }
        Ok(name)
    }

    fn light(&self, l: &gltf::khr_lights_punctual::Light) -> LightDesc {
        let color = l.color();
        let intensity = l.intensity() / LUMENS_PER_WATT;
        let keys = self.light_keys.get(&l.index()).cloned();
        match l.kind() {
            gltf::khr_lights_punctual::Kind::Directional => LightDesc::Directional {
                direction: [0.0, 0.0, -1.0],
                color,
                intensity,
                animate: keys,
            },
            gltf::khr_lights_punctual::Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => LightDesc::Spot {
                position: [0.0; 3],
                direction: [0.0, 0.0, -1.0],
                outer: outer_cone_angle.to_degrees(),
                inner: inner_cone_angle.to_degrees(),
                color,
                intensity,
                animate: keys,
            },
            gltf::khr_lights_punctual::Kind::Point => LightDesc::Point {
                position: [0.0; 3],
                color,
                intensity,
                animate: keys,
            },
        }
    }

    /// A primitive's mesh (built once per file, mesh and primitive) and material name.
    fn primitive(
        &mut self,
        context: &str,
        mesh: &gltf::Mesh,
        p: &gltf::Primitive,
    ) -> Result<(Shape, Option<String>)> {
        let doc = self.doc;
        let here = format!(
            "{context}: mesh {} primitive {}",
            quoted(mesh.name().unwrap_or(&mesh.index().to_string())),
            p.index()
        );
        if p.morph_targets().next().is_some() {
            return Err(doc.err(here, "has morph targets (not supported)"));
        }
        // Without a material: the importing entity's, else Kinescope's default.
        let material = match p.material().index() {
            None => self.default_material.clone(),
            Some(_) => Some(self.material_name(&p.material())),
        };
        let key = {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            (doc.key, mesh.index(), p.index(), "gltf mesh").hash(&mut h);
            h.finish()
        };
        let buffers = &doc.buffers;
        let mut dropped = 0;
        // What building the mesh set aside: its normals, its tangents (a zero one).
        let mut notes = Vec::new();
        let mesh = self.res.meshes.get_or_build(key, || -> Result<Mesh> {
            let fail = |m: String| doc.err(here.clone(), m);
            let positions = p
                .get(&gltf::Semantic::Positions)
                .ok_or_else(|| fail("has no POSITION attribute".into()))?;
            let (pos, _) = buffers
                .floats(&positions, &[Dimensions::Vec3])
                .map_err(fail)?;
            let positions: Vec<Vec3A> = pos
                .chunks_exact(3)
                .map(|v| Vec3A::new(v[0], v[1], v[2]))
                .collect();
            let n = positions.len();
            let normals = match p.get(&gltf::Semantic::Normals) {
                Some(a) => {
                    let (v, _) = buffers.floats(&a, &[Dimensions::Vec3]).map_err(fail)?;
                    v.chunks_exact(3)
                        .map(|v| Vec3A::new(v[0], v[1], v[2]))
                        .collect()
                }
                None => Vec::new(),
            };
            // A zero normal (which some exporters write) becomes flat shading.
            let normals = if normals.iter().any(|n: &Vec3A| n.length_squared() == 0.0) {
                notes.push("a NORMAL is zero: none are used, and the mesh is flat shaded");
                Vec::new()
            } else {
                normals
            };
            let uvs = match p.get(&gltf::Semantic::TexCoords(0)) {
                Some(a) => {
                    let (v, _) = buffers.floats(&a, &[Dimensions::Vec2]).map_err(fail)?;
                    // glTF's v runs down the image; Kinescope's up.
                    v.chunks_exact(2)
                        .map(|v| Vec2::new(v[0], 1.0 - v[1]))
                        .collect()
                }
                None => Vec::new(),
            };
            let indices = match p.indices() {
                Some(a) => buffers.indices(&a).map_err(fail)?,
                None => (0..n as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
                return Err(fail(format!("index {bad} is out of range ({n} vertices)")));
            }
            let triangles = triangles(p.mode(), &indices).map_err(fail)?;
            let mut kept = Vec::with_capacity(triangles.len());
            for t in triangles {
                let [a, b, c] = t.map(|k| positions[k as usize]);
                if crate::geometry::triangle::normal(a, b, c).is_some() {
                    kept.push(t);
                } else {
                    dropped += 1;
                }
            }
            if let Some(i) = positions
                .iter()
                .position(|v| v.abs().max_element() > MAX_COORD)
            {
                return Err(fail(format!("vertex {i} lies outside ±{MAX_COORD}")));
            }
            // Authored tangents (with their handedness) steer normal maps, where the mesh
            // has normals too.
            let tangents = match p.get(&gltf::Semantic::Tangents) {
                Some(a) if !normals.is_empty() => {
                    let (v, _) = buffers.floats(&a, &[Dimensions::Vec4]).map_err(fail)?;
                    v.chunks_exact(4).map(glam::Vec4::from_slice).collect()
                }
                _ => Vec::new(),
            };
            // Likewise a zero tangent: normal maps then take their tangents from the uvs.
            let tangents = if tangents
                .iter()
                .any(|t| t.truncate().length_squared() == 0.0)
            {
                notes.push(
                    "a TANGENT is zero: none are used, and normal maps take their tangents \
                     from the texture coordinates",
                );
                Vec::new()
            } else {
                tangents
            };
            let mesh = Mesh::new(positions, normals, uvs, kept).map_err(|e| fail(e.to_string()))?;
            if tangents.is_empty() {
                Ok(mesh)
            } else {
                mesh.with_tangents(tangents)
                    .map_err(|e| fail(format!("TANGENT: {e}")))
            }
        })?;
        if p.get(&gltf::Semantic::Colors(0)).is_some() {
            self.out.warnings.push(format!(
                "{}: {here}: vertex colours (COLOR_0) are not used",
                doc.path.display()
            ));
        }
        // Said by every load that uses the mesh (a cached one was built by an earlier
        // load, which counted its dropped triangles), once a load.
        let mut fresh: Vec<String> = notes.into_iter().map(str::to_string).collect();
        if dropped > 0 {
            let s = if dropped == 1 { "" } else { "s" };
            fresh.push(format!("{dropped} degenerate triangle{s} dropped"));
        }
        for note in self.res.mesh_warnings(key, fresh) {
            let at = format!("{}: {here}: {note}", doc.path.display());
            self.out.warnings.push(at);
        }
        Ok((Shape::Mesh(mesh), material))
    }

    /// The keyed motion of each node the chosen animation moves.
    fn animation(&mut self, wanted: Option<&str>) -> Result<HashMap<usize, Motion>> {
        let doc = self.doc;
        let mut anims = doc.document.animations();
        let anim = match wanted {
            None => match anims.next() {
                Some(a) => a,
                None => return Ok(HashMap::new()),
            },
            Some(w) => match doc.document.animations().find(|a| a.name() == Some(w)) {
                Some(a) => a,
                None => {
                    let names: Vec<String> = doc
                        .document
                        .animations()
                        .map(|a| quoted(a.name().unwrap_or("(unnamed)")))
                        .collect();
                    return Err(doc.err(
                        "file",
                        format!(
                            "has no animation named {} (it has: {})",
                            quoted(w),
                            super::load::listed(names.into_iter())
                        ),
                    ));
                }
            },
        };
        let label = quoted(anim.name().unwrap_or("(unnamed)"));
        self.pointer_keys(&anim, &label)?;
        let mut keys: HashMap<usize, Keys> = HashMap::new();
        for (ci, ch) in anim.channels().enumerate() {
            let here = format!("animation {label} channel {ci}");
            let fail = |m: String| doc.err(here.clone(), m);
            let s = ch.sampler();
            let (times, _) = doc
                .buffers
                .floats(&s.input(), &[Dimensions::Scalar])
                .map_err(fail)?;
            if times.is_empty() {
                return Err(fail("has no keys".into()));
            }
            if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
                return Err(fail(format!(
                    "key times must increase: key {} at {} follows {}",
                    k + 1,
                    times[k + 1],
                    times[k]
                )));
            }
            let interp = match s.interpolation() {
                GltfInterp::Linear => Interpolation::Linear,
                GltfInterp::Step => Interpolation::Step,
                GltfInterp::CubicSpline => Interpolation::CubicSpline,
            };
            let per_key = if interp == Interpolation::CubicSpline {
                if times.len() < 2 {
                    return Err(fail("a CUBICSPLINE channel needs at least two keys".into()));
                }
                3
            } else {
                1
            };
            let property = ch.target().property();
            let dims = match property {
                Property::Rotation => Dimensions::Vec4,
                Property::MorphTargetWeights => {
                    self.out.warnings.push(format!(
                        "{}: {here}: morph target weights are not animated",
                        doc.path.display()
                    ));
                    continue;
                }
                _ => Dimensions::Vec3,
            };
            let (values, n) = doc.buffers.floats(&s.output(), &[dims]).map_err(fail)?;
            if values.len() != times.len() * per_key * n {
                return Err(fail(format!(
                    "has {} keys but {} output values (expected {})",
                    times.len(),
                    values.len() / n,
                    times.len() * per_key
                )));
            }
            let (t0, t1) = (times[0], times[times.len() - 1]);
            self.out.time_range = Some(match self.out.time_range {
                None => (t0, t1),
                Some((a, b)) => (a.min(t0), b.max(t1)),
            });
            let entry = keys.entry(ch.target().node().index()).or_default();
            // Element `j` of key `k`: the value (j = 1 for splines) or a tangent.
            let at = |k: usize, j: usize| &values[(k * per_key + j) * n..(k * per_key + j + 1) * n];
            let vj = if per_key == 3 { 1 } else { 0 };
            match property {
                Property::Rotation => {
                    let mut qs: Vec<(f32, Quat)> = Vec::with_capacity(times.len());
                    for (k, &t) in times.iter().enumerate() {
                        let q = Quat::from_slice(at(k, vj));
                        if q.length_squared().is_nan() || q.length_squared() <= 1e-12 {
                            return Err(fail(format!("key {k} is a zero quaternion")));
                        }
                        qs.push((t, q.normalize()));
                    }
                    let tangents = if per_key == 3 {
                        (0..times.len())
                            .map(|k| (Quat::from_slice(at(k, 0)), Quat::from_slice(at(k, 2))))
                            .collect()
                    } else {
                        Vec::new()
                    };
                    entry.rotation = Some(Track {
                        keys: qs,
                        interpolation: interp,
                        tangents,
                    });
                }
                _ => {
                    let scale = property == Property::Scale;
                    let v = |s: &[f32]| {
                        let v = Vec3::from_slice(s);
                        if scale {
                            // A zero scale (a vanishing object) cannot be inverted.
                            v.signum() * v.abs().max(Vec3::splat(MIN_SCALE))
                        } else {
                            v
                        }
                    };
                    let mut vs = Vec::with_capacity(times.len());
                    for (k, &t) in times.iter().enumerate() {
                        let x = v(at(k, vj));
                        if x.abs().max_element() > MAX_COORD.min(MAX_SCALE.max(MAX_COORD)) {
                            return Err(fail(format!("key {k} lies outside ±{MAX_COORD}")));
                        }
                        vs.push((t, x));
                    }
                    let tangents = if per_key == 3 {
                        (0..times.len())
                            .map(|k| (Vec3::from_slice(at(k, 0)), Vec3::from_slice(at(k, 2))))
                            .collect()
                    } else {
                        Vec::new()
                    };
                    let track = Track {
                        keys: vs,
                        interpolation: interp,
                        tangents,
                    };
                    if scale {
                        entry.scale = Some(track);
                    } else {
                        entry.translation = Some(track);
                    }
                }
            }
        }
        Ok(keys
            .into_iter()
            .map(|(node, k)| {
                (
                    node,
                    Motion {
                        keys: Some(Arc::new(k)),
                        ..Motion::default()
                    },
                )
            })
            .collect())
    }

    /// The `KHR_animation_pointer` channels of `anim` that Kinescope animates: a
    /// camera's `yfov` and a light's `intensity` and `color` (others are a warning).
    fn pointer_keys(&mut self, anim: &gltf::Animation, label: &str) -> Result<()> {
        let doc = self.doc;
        for (k, p) in doc
            .pointers
            .iter()
            .filter(|p| p.anim == anim.index())
            .enumerate()
        {
            let here = format!("animation {label} pointer channel {k} ({})", p.pointer);
            let fail = |m: String| doc.err(here.clone(), m);
            let parts: Vec<&str> = p.pointer.trim_start_matches('/').split('/').collect();
            let index = |i: usize| parts.get(i).and_then(|s| s.parse::<usize>().ok());
            enum Target {
                Fov(usize),
                Intensity(usize),
                Color(usize),
            }
            let target = match parts.as_slice() {
                ["cameras", _, "perspective", "yfov"] => index(1).map(Target::Fov),
                [
                    "extensions",
                    "KHR_lights_punctual",
                    "lights",
                    _,
                    "intensity",
                ] => index(3).map(Target::Intensity),
                ["extensions", "KHR_lights_punctual", "lights", _, "color"] => {
                    index(3).map(Target::Color)
                }
                _ => None,
            };
            let Some(target) = target else {
                self.out.warnings.push(format!(
                    "{}: {here}: not animated (Kinescope animates camera yfov and light colour and intensity)",
                    doc.path.display()
                ));
                continue;
            };
            let sampler = anim
                .samplers()
                .nth(p.sampler)
                .ok_or_else(|| fail(format!("sampler {} does not exist", p.sampler)))?;
            let (times, _) = doc
                .buffers
                .floats(&sampler.input(), &[Dimensions::Scalar])
                .map_err(fail)?;
            if times.is_empty() || times.windows(2).any(|w| w[1] <= w[0]) {
                return Err(fail("key times must increase".into()));
            }
            let dims = if matches!(target, Target::Color(_)) {
                Dimensions::Vec3
            } else {
                Dimensions::Scalar
            };
            let (values, n) = doc
                .buffers
                .floats(&sampler.output(), &[dims])
                .map_err(fail)?;
            let per_key = match sampler.interpolation() {
                GltfInterp::CubicSpline => 3,
                _ => 1,
            };
            if values.len() != times.len() * per_key * n {
                return Err(fail(format!(
                    "has {} keys but {} output values",
                    times.len(),
                    values.len() / n
                )));
            }
            // Splines keep their values, interpolated smoothly (their tangents are
            // not used for these).
            let interpolation = match sampler.interpolation() {
                GltfInterp::Step => InterpolationDesc::Step,
                GltfInterp::Linear => InterpolationDesc::Linear,
                GltfInterp::CubicSpline => InterpolationDesc::Smooth,
            };
            let value = |k: usize| &values[(k * per_key + per_key / 2) * n..][..n];
            self.out.time_range = Some(match self.out.time_range {
                None => (times[0], times[times.len() - 1]),
                Some((a, b)) => (a.min(times[0]), b.max(times[times.len() - 1])),
            });
            let scalar = |f: &dyn Fn(f32) -> f32| ScalarTrackDesc {
                keys: times
                    .iter()
                    .enumerate()
                    .map(|(k, &time)| ScalarKeyDesc {
                        time,
                        value: f(value(k)[0]),
                    })
                    .collect(),
                interpolation,
            };
            match target {
                Target::Fov(c) => {
                    self.camera_keys.insert(c, scalar(&|v: f32| v.to_degrees()));
                }
                Target::Intensity(l) => {
                    self.light_keys.entry(l).or_default().intensity =
                        Some(scalar(&|v: f32| v / LUMENS_PER_WATT));
                }
                Target::Color(l) => {
                    self.light_keys.entry(l).or_default().color = Some(TrackDesc {
                        keys: times
                            .iter()
                            .enumerate()
                            .map(|(k, &time)| KeyDesc {
                                time,
                                value: [value(k)[0], value(k)[1], value(k)[2]],
                            })
                            .collect(),
                        interpolation,
                    });
                }
            }
        }
        Ok(())
    }

    /// Converts the file's materials (once per file and load).
    fn materials(&mut self, done: &mut HashSet<String>) -> Result<()> {
        let doc = self.doc;
        if !self.out.files.contains(&doc.rel) {
            self.out.files.push(doc.rel.clone());
        }
        for m in doc.document.materials() {
            let name = self.material_name(&m);
            if done.insert(name.clone()) {
                let material = self.material(&name, &m)?;
                self.out.materials.push((name, material));
            }
        }
        Ok(())
    }

    fn image(&mut self, context: &str, tex: &gltf::Texture, srgb: bool) -> Result<Arc<Image>> {
        let doc = self.doc;
        let img = tex.source();
        let here = format!("{context}: image {}", img.index());
        let bytes = match img.source() {
            gltf::image::Source::View { view, .. } => {
                let buf = doc.buffers.0.get(view.buffer().index());
                let end = view.offset().checked_add(view.length());
                match (buf, end) {
                    (Some(b), Some(end)) if end <= b.len() => b[view.offset()..end].to_vec(),
                    _ => {
                        return Err(doc.err(
                            here,
                            format!("buffer view {} runs past its buffer", view.index()),
                        ));
                    }
                }
            }
            gltf::image::Source::Uri { uri, .. } => match data::data_uri(uri) {
                Some(d) => d.map_err(|m| doc.err(here.clone(), m))?,
                None => {
                    let rel = doc
                        .dir
                        .join(data::uri_path(uri).map_err(|m| doc.err(here.clone(), m))?);
                    let c = Ctx {
                        path: &doc.path,
                        context: here.clone(),
                    };
                    self.res.file(&c, "uri", &rel.to_string_lossy(), 0)?.1
                }
            },
        };
        let shown = PathBuf::from(format!("{}#image{}", doc.path.display(), img.index()));
        let fail = |e: Error| doc.err(here.clone(), e.to_string());
        let (w, h) = Image::dimensions(&shown, &bytes).map_err(fail)?;
        let max = self.res.limits.texels;
        if w as u64 * h as u64 > max {
            return Err(doc.err(
                here,
                format!("{w}x{h} is more than the limit of {max} texels"),
            ));
        }
        let key = bytes_hash(&bytes) ^ (srgb as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        self.res
            .images
            .get_or_build(key, || Image::decode(&shown, &bytes, srgb, max))
            .map_err(fail)
    }

    /// A material's texture: its decoded image (`srgb`: colour data), the texture (for
    /// its sampler) and its uv scale and offset.
    fn texture<'t>(
        &mut self,
        context: &str,
        info: Option<gltf::texture::Info<'t>>,
        srgb: bool,
    ) -> Result<Option<MaterialTexture<'t>>> {
        let Some(i) = info else {
            return Ok(None);
        };
        let image = self.image(context, &i.texture(), srgb)?;
        let uv = self.uv_transform(context, i.texture_transform());
        Ok(Some((image, i.texture(), uv)))
    }

    /// A `KHR_texture_transform` as the scale and offset of Kinescope's uvs (whose v
    /// runs up): glTF's `(s u + o_u, s_v v + o_v)` with `v` down is
    /// `(s_u u + o_u, s_v v' + 1 - s_v - o_v)` with `v' = 1 - v`. A rotation is left out
    /// (a warning).
    fn uv_transform(
        &mut self,
        context: &str,
        t: Option<gltf::texture::TextureTransform>,
    ) -> (Vec2, Vec2) {
        let Some(t) = t else {
            return (Vec2::ONE, Vec2::ZERO);
        };
        let (s, o) = (Vec2::from(t.scale()), Vec2::from(t.offset()));
        if t.rotation() != 0.0 {
            self.out.warnings.push(format!(
                "{}: {context}: KHR_texture_transform's rotation is not applied",
                self.doc.path.display()
            ));
        }
        if !(s.is_finite() && o.is_finite()) || s.x == 0.0 || s.y == 0.0 {
            return (Vec2::ONE, Vec2::ZERO);
        }
        (s, Vec2::new(o.x, 1.0 - s.y - o.y))
    }

    fn map(
        &mut self,
        context: &str,
        info_tex: &gltf::Texture,
        image: Arc<Image>,
        (scale, offset): (Vec2, Vec2),
    ) -> ImageMap {
        let s = info_tex.sampler();
        let wrap = |m: gltf::texture::WrappingMode| match m {
            gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        if s.wrap_s() != s.wrap_t() {
            self.out.warnings.push(format!(
                "{}: {context}: different wrap modes across and up ({:?}, {:?}); {:?} is used for both",
                self.doc.path.display(),
                s.wrap_s(),
                s.wrap_t(),
                s.wrap_s()
            ));
        }
        ImageMap {
            image,
            scale,
            offset,
            wrap: wrap(s.wrap_s()),
        }
    }

    fn material(&mut self, name: &str, m: &gltf::Material) -> Result<Material> {
        let doc = self.doc;
        let context = format!("material {}", quoted(name));
        let bad = |what: &str, v: f32| -> Result<f32> {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(doc.err(context.clone(), format!("{what} is not a finite number")))
            }
        };
        let pbr = m.pbr_metallic_roughness();
        let f = pbr.base_color_factor();
        for v in f {
            bad("baseColorFactor", v)?;
        }
        // glTF's factors are fractions (0..=1); larger ones are clamped, as the scene's
        // own colours are bounded.
        let base = Vec3A::new(f[0], f[1], f[2]).clamp(Vec3A::ZERO, Vec3A::ONE);
        let alpha = f[3].clamp(0.0, 1.0);
        let metallic = bad("metallicFactor", pbr.metallic_factor())?.clamp(0.0, 1.0);
        let roughness = bad("roughnessFactor", pbr.roughness_factor())?.clamp(0.0, 1.0);
        let transmission = bad(
            "transmissionFactor",
            m.transmission().map_or(0.0, |t| t.transmission_factor()),
        )?
        .clamp(0.0, 1.0);
        let ior = bad("ior", m.ior().unwrap_or(1.5))?;
        let ior = if ior >= 1.0 { ior } else { 1.5 };
        let mut warn = |msg: &str| {
            self.out
                .warnings
                .push(format!("{}: {context}: {msg}", doc.path.display()))
        };
        let uses_set = |i: &gltf::texture::Info| i.tex_coord();
        for (what, set) in [
            (
                "baseColorTexture",
                pbr.base_color_texture().map(|i| uses_set(&i)),
            ),
            (
                "metallicRoughnessTexture",
                pbr.metallic_roughness_texture().map(|i| uses_set(&i)),
            ),
            ("normalTexture", m.normal_texture().map(|n| n.tex_coord())),
        ] {
            if set.is_some_and(|s| s != 0) {
                warn(&format!(
                    "{what} reads texture coordinates {} (only set 0 is read)",
                    set.unwrap_or(0)
                ));
            }
        }
        if pbr.metallic_roughness_texture().is_some() {
            warn(
                "the roughness of metallicRoughnessTexture is not mapped (roughnessFactor is used)",
            );
        }
        if m.occlusion_texture().is_some() {
            warn("occlusionTexture is not used (occlusion is traced)");
        }
        let base_tex = self.texture(&context, pbr.base_color_texture(), true)?;
        let metal_tex = self.texture(&context, pbr.metallic_roughness_texture(), false)?;
        // Metallic splits the base colour between diffuse (1 - m) and the mirror (m).
        let (diffuse, mirror, mirror_map) = match (&base_tex, &metal_tex) {
            (None, None) => (
                Texture::Constant(base * (1.0 - metallic)),
                base * metallic,
                None,
            ),
            _ => {
                // Both images are built once per content (a reload reuses them).
                let key = {
                    use std::hash::{Hash, Hasher};
                    let mut h = std::collections::hash_map::DefaultHasher::new();
                    for t in [&base_tex, &metal_tex] {
                        t.as_ref().map(|t| Arc::as_ptr(&t.0) as usize).hash(&mut h);
                    }
                    (base.to_array().map(f32::to_bits), metallic.to_bits()).hash(&mut h);
                    h.finish()
                };
                let images = |res: &mut Resources| -> Result<(Arc<Image>, Arc<Image>)> {
                    let split = || {
                        split_metal(
                            base_tex.as_ref().map(|t| &*t.0),
                            metal_tex.as_ref().map(|t| &*t.0),
                            base,
                            metallic,
                        )
                        .ok_or_else(|| {
                            doc.err(context.clone(), "its textures are too large to combine")
                        })
                    };
                    let mut pair = None;
                    let d = res.images.get_or_build(key, || {
                        split().map(|(d, m)| {
                            pair = Some(m);
                            d
                        })
                    })?;
                    let m = res.images.get_or_build(key ^ 0x6d69_7272_6f72, || {
                        pair.take().map_or_else(|| split().map(|(_, m)| m), Ok)
                    })?;
                    Ok((d, m))
                };
                let (diffuse_img, mirror_img) = images(self.res)?;
                let (sampler, uv) = base_tex
                    .as_ref()
                    .or(metal_tex.as_ref())
                    .map(|t| (t.1.clone(), t.2))
                    .unwrap_or_else(|| unreachable!());
                let d = self.map(&context, &sampler, diffuse_img, uv);
                let any_metal = metallic > 0.0;
                let mm =
                    any_metal.then(|| Texture::Image(self.map(&context, &sampler, mirror_img, uv)));
                (
                    Texture::Image(d),
                    if any_metal { Vec3A::ONE } else { Vec3A::ZERO },
                    mm,
                )
            }
        };
        let bump = match m.normal_texture() {
            Some(n) => {
                let img = self.image(&context, &n.texture(), false)?;
                Some(Bump::Normal {
                    map: self.map(&context, &n.texture(), img, (Vec2::ONE, Vec2::ZERO)),
                    strength: bad("normalTexture.scale", n.scale())?.max(0.0),
                })
            }
            None => None,
        };
        let strength = bad("emissiveStrength", m.emissive_strength().unwrap_or(1.0))?.max(0.0);
        let e = m.emissive_factor();
        for v in e {
            bad("emissiveFactor", v)?;
        }
        let emission = Vec3A::from(e).max(Vec3A::ZERO) * strength;
        // (Not read when nothing is emitted.)
        let glowing = m
            .emissive_texture()
            .filter(|_| emission.max_element() > 0.0);
        let emission_map = self
            .texture(&context, glowing, true)?
            .map(|(img, tex, uv)| Texture::Image(self.map(&context, &tex, img, uv)));
        // Blend and mask let light through unbent (a cut-out, a veil).
        let (mut transparency, mut ior, mut tint) = (transmission * (1.0 - metallic), ior, base);
        match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => {}
            gltf::material::AlphaMode::Blend => {
                if alpha < 1.0 {
                    transparency = transparency.max(1.0 - alpha);
                    (ior, tint) = (1.0, Vec3A::ONE);
                }
            }
            gltf::material::AlphaMode::Mask => {
                if alpha < m.alpha_cutoff().unwrap_or(0.5) {
                    (transparency, ior, tint) = (1.0, 1.0, Vec3A::ONE);
                }
            }
        }
        if m.alpha_mode() != gltf::material::AlphaMode::Opaque && base_tex.is_some() {
            self.out.warnings.push(format!(
                "{}: {context}: the base colour texture's alpha is not used (only baseColorFactor's)",
                doc.path.display()
            ));
        }
        // The dielectric part's highlight: glTF's F0 of 0.04 in a normalised Blinn–Phong
        // lobe whose exponent gives the GGX lobe's width (2 / alpha² - 2, alpha =
        // roughness²), scaled so that its peak is GGX's, F0 / (4 π alpha²).
        let a2 = (roughness * roughness).powi(2).max(1e-4);
        let shininess = (2.0 / a2 - 2.0).clamp(1.0, 10_000.0);
        let specular = 0.04 * (1.0 - metallic) * 2.0 / (a2 * (shininess + 8.0));
        Ok(Material {
            diffuse,
            specular_map: None,
            mirror_map,
            emission_map,
            bump,
            specular,
            shininess,
            mirror,
            transparency: transparency.clamp(0.0, 1.0),
            ior,
            tint: tint.min(Vec3A::ONE),
            filters_shadows: true,
            roughness,
            emission,
            emit_back: false,
            light: None,
        })
    }
}

/// The diffuse and mirror images of a base colour and metallic texture (either may be
/// missing): diffuse `base (1 - m)`, mirror `base m`, where `m` is the metallic factor
/// times the metallic texture's blue channel. The result has the base texture's size
/// (else the metallic one's), the other sampled at each texel's centre. `None` if it
/// does not fit in memory.
fn split_metal(
    base: Option<&Image>,
    metal: Option<&Image>,
    factor: Vec3A,
    metallic: f32,
) -> Option<(Image, Image)> {
    let grid = base.or(metal)?;
    let (w, h) = (grid.width, grid.height);
    let n = w as usize * h as usize;
    let mut diffuse = Vec::new();
    let mut mirror = Vec::new();
    diffuse.try_reserve_exact(n).ok()?;
    mirror.try_reserve_exact(n).ok()?;
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let uv = Vec2::new(
                (x as f32 + 0.5) / w as f32,
                1.0 - (y as f32 + 0.5) / h as f32,
            );
            let b = match base {
                Some(b) if std::ptr::eq(b, grid) => b.texels[i],
                Some(b) => b.sample(uv, Wrap::Repeat),
                None => Vec3A::ONE,
            } * factor;
            let m = metallic
                * match metal {
                    Some(m) if std::ptr::eq(m, grid) => m.texels[i].z,
                    Some(m) => m.sample(uv, Wrap::Repeat).z,
                    None => 1.0,
                };
            diffuse.push(b * (1.0 - m));
            mirror.push(b * m);
        }
    }
    Some((
        Image::from_texels(w, h, diffuse)?,
        Image::from_texels(w, h, mirror)?,
    ))
}

/// A node's TRS as the format's transform (Euler angles X, then Y, then Z).
fn trs(t: Vec3, r: Quat, s: Vec3) -> TransformDesc {
    let r = if r.length_squared() > 0.0 {
        r.normalize()
    } else {
        Quat::IDENTITY
    };
    let (z, y, x) = r.to_euler(glam::EulerRot::ZYX);
    TransformDesc {
        translate: t.to_array(),
        rotate: [x.to_degrees(), y.to_degrees(), z.to_degrees()],
        scale: s.to_array(),
    }
}

/// Triangles of a primitive's indices in its mode (lists, strips and fans).
fn triangles(mode: gltf::mesh::Mode, idx: &[u32]) -> std::result::Result<Vec<[u32; 3]>, String> {
    use gltf::mesh::Mode;
    Ok(match mode {
        Mode::Triangles => {
            if !idx.len().is_multiple_of(3) {
                return Err(format!("{} indices do not make whole triangles", idx.len()));
            }
            idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
        }
        Mode::TriangleStrip => (2..idx.len())
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i - 2], idx[i - 1], idx[i]]
                } else {
                    [idx[i - 1], idx[i - 2], idx[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..idx.len())
            .map(|i| [idx[0], idx[i - 1], idx[i]])
            .collect(),
        other => {
            return Err(format!(
                "is drawn as {other:?} (only triangles, strips and fans can be rendered)"
            ));
        }
    })
}
