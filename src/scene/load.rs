//! Loading: RON text → [`SceneFile`] (syntax errors with file:line:column) → per-section
//! conversion and validation (`convert`, `materials`;
//! errors name the entity, material or section and the field), with the referenced files
//! from `resources` → the entities, and the [`Stage`] built from them.
//! A failed load returns an error and builds nothing.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use super::convert::{
    camera, light, light_geometry, light_in, light_keys, motion, settings, shape, transform,
};
use super::format::*;
use super::materials::{material, material_keys};
use super::resources::ResourceLimits;
use super::resources::{Cache, Resources};
use super::validate::Ctx;
use crate::ecs::{Capacity, EntitySpec, Stage, StageSetup, Summary};
use crate::error::{Error, Result, quoted};
use crate::geometry::{Mesh, Shape};
use crate::shading::image::Image;
use crate::shading::{Light, Material};
use crate::transform::Transform;

pub use super::resources::{bytes_hash, file_hash, read_bounded};
pub use super::validate::validate_settings;

/// Reads and loads the scene file at `path`.
pub fn load_file(path: &Path) -> Result<Stage> {
    Loader::default().load_file(path)
}

/// Loads scenes and keeps their expensive products — mesh BVHs and decoded images, keyed
/// by content (inline meshes by their data, files by their bytes) — across
/// loads, so reloading an edited scene rebuilds only what changed. A failed load leaves
/// the caches as they were.
#[derive(Default)]
pub struct Loader {
    meshes: HashMap<u64, Arc<Mesh>>,
    /// What reading each cached mesh's file noticed (its warnings, said again by every
    /// load that uses it).
    mesh_notes: HashMap<u64, Arc<Vec<String>>>,
    images: HashMap<u64, Arc<Image>>,
    /// Mesh BVHs built by the last load (each once, however many entities share it).
    pub meshes_built: usize,
    /// Mesh BVHs the last load took from earlier loads (each once, however many
    /// entities share it).
    pub meshes_reused: usize,
    /// Images decoded by the last load.
    pub images_decoded: usize,
    /// Images the last load took from earlier loads.
    pub images_reused: usize,
    /// Files the last load referenced (even if it failed), with the hash of the content
    /// it read (None: missing).
    pub dependencies: Vec<(PathBuf, Option<u64>)>,
    /// Size limits on the files and images a scene references.
    pub limits: ResourceLimits,
    /// Set to stop a load early (with `Error::Cancelled`): checked between entities.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Notes on the last load that are not errors (a byte-order mark skipped, what a
    /// glTF import approximated).
    pub warnings: Vec<String>,
    /// The animation every imported glTF file plays (the command line's `--animation`),
    /// overriding the scene's choice.
    pub animation: Option<String>,
}

impl Loader {
    /// A loader with no caches yet and these limits.
    pub fn with_limits(limits: ResourceLimits) -> Loader {
        Loader {
            limits,
            ..Loader::default()
        }
    }

    /// This loader, with imported glTF files playing `animation`.
    pub fn playing(mut self, animation: Option<String>) -> Loader {
        self.animation = animation;
        self
    }

    /// Reads and loads the scene file at `path`: RON, or a glTF file (`.gltf`, `.glb`)
    /// imported whole with default settings.
    pub fn load_file(&mut self, path: &Path) -> Result<Stage> {
        if is_gltf(path) {
            return self.load_str(&gltf_scene_text(path), path);
        }
        let bytes = read_bounded(path, self.limits.file_bytes).map_err(|e| Error::io(path, e))?;
        let text = scene_text(&bytes, path)?;
        self.load_str(text, path)
    }

    /// Loads a scene from RON text; `path` is used in messages, output naming and to
    /// resolve the files the scene references.
    pub fn load_str(&mut self, text: &str, path: &Path) -> Result<Stage> {
        self.dependencies.clear();
        self.warnings.clear();
        let (text, bom) = match text.strip_prefix('\u{feff}') {
            Some(rest) => (rest, true),
            None => (text, false),
        };
        if bom {
            self.warnings.push(format!(
                "{}: starts with a UTF-8 byte-order mark (U+FEFF); skipped",
                path.display()
            ));
        }
        let file = parse(text, path).map_err(|e| match e {
            // Columns of the first line count from the file's first character.
            Error::Syntax {
                path,
                line: 1,
                col,
                msg,
            } if bom => Error::Syntax {
                path,
                line: 1,
                col: col + 1,
                msg,
            },
            e => e,
        })?;
        self.load_desc(file, path)
    }

    /// Loads a scene from format values (parsed, or generated in code); `path` is used
    /// in messages, output naming and to resolve the files the scene references.
    pub fn load_desc(&mut self, file: SceneFile, path: &Path) -> Result<Stage> {
        self.dependencies.clear();
        let mut res = Resources {
            base: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            meshes: Cache::new(&self.meshes),
            mesh_notes: Cache::new(&self.mesh_notes),
            images: Cache::new(&self.images),
            deps: Vec::new(),
            limits: self.limits,
            warnings: Vec::new(),
        };
        let mut warnings = Vec::new();
        let built = build(
            file,
            path,
            &mut res,
            self.cancel.as_deref(),
            self.animation.as_deref(),
            &mut warnings,
        );
        self.warnings.append(&mut warnings);
        let Resources {
            meshes,
            mesh_notes,
            images,
            deps,
            warnings: mut read,
            ..
        } = res;
        self.warnings.append(&mut read);
        // Recorded on failure too: a watcher must notice a missing file appear.
        self.dependencies = deps;
        let stage = built?;
        let counts = (meshes.built, meshes.reused, images.built, images.reused);
        let (mesh_map, image_map, notes_map) = (meshes.used, images.used, mesh_notes.used);
        (
            self.meshes_built,
            self.meshes_reused,
            self.images_decoded,
            self.images_reused,
        ) = counts;
        self.meshes = mesh_map;
        self.mesh_notes = notes_map;
        self.images = image_map;
        Ok(stage)
    }
}

/// True if `path` names a glTF file (by its extension).
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
}

/// The scene `kinescope render file.glb` renders, as RON text: the file imported
/// whole (its camera, lights and first animation) with the default settings.
pub fn gltf_scene_text(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Debug quoting escapes as RON reads it.
    format!("Scene(version: {VERSION}, import: (path: {name:?}))\n")
}

/// The text of a scene file: UTF-8, or a syntax error at the line and column of the
/// first byte that is not.
pub fn scene_text<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| {
        let good = &bytes[..e.valid_up_to()];
        // Valid up to here, so this cannot fail; lines and columns count characters.
        let before = std::str::from_utf8(good).unwrap_or_default();
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
        Error::Syntax {
            path: path.to_path_buf(),
            line,
            col,
            msg: format!(
                "not valid UTF-8 (byte 0x{:02X}); scene files are UTF-8 text",
                bytes[e.valid_up_to()]
            ),
        }
    })
}

/// Parses RON text into the format types; `path` is used in messages.
pub fn parse(text: &str, path: &Path) -> Result<SceneFile> {
    let options =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    options.from_str::<SceneFile>(text).map_err(|e| {
        let (line, col) = (e.span.start.line, e.span.start.col);
        let said = crate::error::clip_tokens(&e.code.to_string());
        // (ron suggests a raw identifier, `r#0.8`, where a number stands for a name: no
        // scene needs one.)
        let msg = match (value_hint(text, line, col, &e.code), &e.code) {
            (Some(hint), ron::Error::SuggestRawIdentifier(_)) => hint,
            (Some(hint), _) => format!("{said}: {hint}"),
            (None, ron::Error::SuggestRawIdentifier(found)) => format!(
                "Found `{}` where a name (of a field or a variant) was expected",
                crate::error::clip(found, crate::error::MAX_ECHO)
            ),
            (None, _) => said,
        };
        Error::Syntax {
            path: path.to_path_buf(),
            line,
            col,
            msg,
        }
    })
}

/// Fields whose value is a texture ([`TextureDesc`]).
const TEXTURE_FIELDS: [&str; 4] = ["diffuse", "specular_map", "mirror_map", "emission_map"];

/// Fields whose value is a colour ([`Rgb`]); not the solid textures' `a` and `b`, which
/// name a `Triangle`'s corners too.
const COLOUR_FIELDS: [&str; 8] = [
    "background",
    "ambient",
    "mirror",
    "tint",
    "emission",
    "color",
    "even",
    "odd",
];

/// What the value of the field named just before line `line`, column `col` of `text`
/// (1-based, in characters) is written as, when the parser's error `code` there says
/// that value has the wrong form and the field is a texture or a colour: the usual
/// slips are a colour where a texture goes (`diffuse: (1, 0, 0)`) and the reverse.
fn value_hint(text: &str, line: usize, col: usize, code: &ron::Error) -> Option<String> {
    let row = text.lines().nth(line.checked_sub(1)?)?;
    let at = row
        .char_indices()
        .nth(col.checked_sub(1)?)
        .map_or(row.len(), |(i, _)| i);
    let before = row[..at].trim_end().strip_suffix(':')?.trim_end();
    // (Split, not sliced: the character before the name may be any width.)
    let field = before
        .rsplit(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .next()
        .unwrap_or("");
    let texture = TEXTURE_FIELDS.contains(&field)
        && matches!(
            code,
            ron::Error::ExpectedIdentifier | ron::Error::SuggestRawIdentifier(_)
        );
    let colour = COLOUR_FIELDS.contains(&field)
        && matches!(
            code,
            ron::Error::ExpectedStructLike | ron::Error::ExpectedArray
        );
    if texture {
        Some(format!(
            "`{field}` is a texture: Rgb(r, g, b), Checker(even: (r, g, b), odd: (r, g, b)), \
             Image(path: \"file.png\"), Noise(..), Marble(..) or Wood(..)"
        ))
    } else if colour {
        Some(format!("`{field}` is a colour, written (r, g, b)"))
    } else {
        None
    }
}

/// Loads a scene from RON text; `path` is used in messages and output naming.
pub fn load_str(text: &str, path: &Path) -> Result<Stage> {
    Loader::default().load_str(text, path)
}

/// Loads a scene from format values (see [`Loader::load_desc`]).
pub fn load_desc(file: SceneFile, path: &Path) -> Result<Stage> {
    Loader::default().load_desc(file, path)
}

fn build(
    mut file: SceneFile,
    path: &Path,
    res: &mut Resources,
    cancel: Option<&AtomicBool>,
    animation: Option<&str>,
    warnings: &mut Vec<String>,
) -> Result<Stage> {
    file.entities = super::generate::expand(path, std::mem::take(&mut file.entities))?;
    let super::gltf::Imported {
        extras: mut imported,
        materials: imported_materials,
        warnings: mut notes,
        files: imported_files,
        ..
    } = super::gltf::expand(&mut file, path, res, animation)?;
    warnings.append(&mut notes);
    if file.version != VERSION {
        return Err(Error::Invalid {
            path: path.to_path_buf(),
            context: "scene".into(),
            field: "version".into(),
            msg: format!(
                "unsupported version {} (this build reads version {VERSION})",
                file.version
            ),
        });
    }
    let settings = settings(&file.render, path)?;
    let camera = camera(&file.camera, path)?;
    let camera_desc_parent = file.camera.parent.clone();

    let mut material_keys_list = Vec::new();
    let mut light_keys_list = Vec::new();
    let mut materials = vec![Material::default()];
    let mut material_names = vec![String::from("(default)")];
    let mut by_name = HashMap::new();
    for d in &file.materials {
        if by_name
            .insert(d.name.clone(), materials.len() as u32)
            .is_some()
        {
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                context: format!("material {}", quoted(&d.name)),
                field: "name".into(),
                msg: "defined twice".into(),
            });
        }
        let mut m = material(d, path, res)?;
        if let Some(k) = material_keys(d, &mut m, path)? {
            material_keys_list.push((materials.len() as u32, k));
        }
        materials.push(m);
        material_names.push(d.name.clone());
    }
    // A scene material named for an imported file's material replaces it: one named for
    // a material the file does not have is a typo.
    for d in &file.materials {
        for f in &imported_files {
            let Some(rest) = d
                .name
                .strip_prefix(f.as_str())
                .and_then(|r| r.strip_prefix('/'))
            else {
                continue;
            };
            if imported_materials.iter().any(|(n, _)| *n == d.name) {
                continue;
            }
            let theirs: Vec<String> = imported_materials
                .iter()
                .filter_map(|(n, _)| n.strip_prefix(f.as_str())?.strip_prefix('/'))
                .map(quoted)
                .collect();
            let theirs = listed(theirs.into_iter());
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                context: format!("material {}", quoted(&d.name)),
                field: "name".into(),
                msg: format!(
                    "would replace material {} of {f}, which has none of that name (it has: {theirs})",
                    quoted(rest),
                ),
            });
        }
    }
    // An imported file's materials, unless the scene defines one of the same name.
    let mut imported_count = 0;
    for (name, m) in imported_materials {
        if let std::collections::hash_map::Entry::Vacant(v) = by_name.entry(name.clone()) {
            imported_count += 1;
            v.insert(materials.len() as u32);
            materials.push(m);
            material_names.push(name);
        }
    }

    let lights = file
        .lights
        .iter()
        .enumerate()
        .map(|(i, d)| light(i, d, path))
        .collect::<Result<Vec<_>>>()?;

    // Area lights are visible: each gets an emissive entity after the authored ones.
    let mut emitters = Vec::new();
    for (i, l) in lights.iter().enumerate() {
        let mut surface = None;
        if let Some((shape, transform, material)) = light_geometry(i as u32, l) {
            materials.push(material);
            material_names.push(format!("(light {i})"));
            surface = Some(materials.len() as u32 - 1);
            emitters.push(EntitySpec {
                name: format!("light {i}"),
                shape: Some(shape),
                transform,
                material: materials.len() as u32 - 1,
                motion: None,
                parent: None,
                light: None,
                emitter: None,
            });
        }
        let c = Ctx {
            path,
            context: format!("light {i}"),
        };
        if let Some(k) = light_keys(&c, &file.lights[i], surface)? {
            light_keys_list.push((i as u32, k));
        }
    }

    // Lights carried by entities, after the list's: converted first, so their surfaces'
    // materials join the list before the stage takes it.
    let mut carried: Vec<Option<(Light, Option<Emitter>)>> = Vec::new();
    if file.entities.iter().any(|e| e.light.is_some()) {
        carried = vec![None; file.entities.len()];
        let mut index = lights.len() as u32;
        for (i, e) in file.entities.iter().enumerate() {
            let Some(d) = &e.light else { continue };
            let c = Ctx {
                path,
                context: format!("entity {}", quoted(&e.name)),
            };
            if e.shape.is_some() {
                return Err(c.err("light", "an entity carries a shape or a light, not both"));
            }
            if e.material.is_some() {
                return Err(c.err(
                    "material",
                    "a light's entity has no material (its colour and intensity are the light's)",
                ));
            }
            let light = light_in(
                &Ctx {
                    path,
                    context: format!("entity {} light", quoted(&e.name)),
                },
                d,
            )?;
            let emitter = light_geometry(index, &light).map(|(shape, transform, material)| {
                materials.push(material);
                material_names.push(format!("(light of {})", quoted(&e.name)));
                (shape, transform, materials.len() as u32 - 1)
            });
            let keyed = Ctx {
                path,
                context: format!("entity {} light", quoted(&e.name)),
            };
            if let Some(k) = light_keys(&keyed, d, emitter.as_ref().map(|e| e.2))? {
                light_keys_list.push((index, k));
            }
            carried[i] = Some((light, emitter));
            index += 1;
        }
    }
    let carried_lights = carried.iter().flatten().count();
    let SceneFile {
        entities: descs,
        materials: material_descs,
        ..
    } = file;
    let duplicate = first_duplicate(&descs);
    let parents = resolve_parents(path, &descs)?;
    let camera_parent = match &camera_desc_parent {
        None => None,
        Some(p) => Some(
            descs
                .iter()
                .position(|e| e.name == *p)
                .ok_or_else(|| Error::Invalid {
                    path: path.to_path_buf(),
                    context: "camera".into(),
                    field: "parent".into(),
                    msg: format!("no entity named {}", quoted(p)),
                })? as u32,
        ),
    };
    let moving = descs.iter().filter(|e| e.motion.is_some()).count();
    let capacity = Capacity {
        fixed: descs.len() - moving + emitters.len(),
        moving,
    };
    let mut summary = Summary {
        lights: lights.len() + carried_lights,
        materials: material_descs.len() + imported_count,
        ..Default::default()
    };
    let setup = StageSetup {
        path: path.to_path_buf(),
        settings,
        camera,
        materials,
        material_names,
        lights,
        summary,
        dependencies: Vec::new(),
        camera_parent,
        material_keys: material_keys_list,
        light_keys: light_keys_list,
    };
    // Entities are converted as they are spawned, each description consumed (its name
    // moves into the World): a large scene is never held twice. The first error stops
    // the conversion, and the half-built stage is dropped.
    let mut failed = None;
    let mut rotation_keys = MAX_ROTATION_KEYS;
    let mut entity = |i: usize, e: EntityDesc| -> Result<EntitySpec> {
        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(Error::Cancelled);
        }
        let c = Ctx {
            path,
            context: format!("entity {}", quoted(&e.name)),
        };
        if duplicate == Some(i) {
            return Err(c.err("name", "defined twice"));
        }
        let material = match &e.material {
            None => 0,
            Some(m) => *by_name.get(m).ok_or_else(|| {
                c.err(
                    "material",
                    format!(
                        "no material named {} (defined: {})",
                        quoted(m),
                        list(&material_descs)
                    ),
                )
            })?,
        };
        let extra = imported.get_mut(i).and_then(Option::take);
        let (shape, imported_motion) = match extra {
            Some(x) => (x.shape, x.motion),
            None => (
                e.shape.as_ref().map(|d| shape(&c, d, res)).transpose()?,
                None,
            ),
        };
        let transform = transform(&c, &e.transform)?;
        summary.entities += 1;
        summary.triangles += shape.as_ref().map_or(0, |s| s.triangle_count());
        let motion = match imported_motion {
            Some(m) => Some(m),
            None => e
                .motion
                .as_ref()
                .map(|m| motion(&c, m, &mut rotation_keys))
                .transpose()?,
        };
        if motion.as_ref().is_some_and(|m| !m.is_static()) {
            summary.moving += 1;
        }
        let (light, emitter) = match carried.get_mut(i).and_then(Option::take) {
            Some((l, em)) => (Some(l), em),
            None => (None, None),
        };
        Ok(EntitySpec {
            name: e.name,
            shape,
            transform,
            material,
            motion,
            parent: parents.get(i).copied().flatten(),
            light,
            emitter,
        })
    };
    let authored = descs
        .into_iter()
        .enumerate()
        .map_while(|(i, e)| entity(i, e).map_err(|e| failed = Some(e)).ok());
    let stage = Stage::new(setup, authored.chain(emitters), capacity);
    if let Some(e) = failed {
        return Err(e);
    }
    let dependencies = res.deps.iter().map(|(p, _)| p.clone()).collect();
    Ok(stage.with_summary(summary, dependencies))
}

/// An area light's visible surface: shape, transform relative to the light, material.
type Emitter = (Shape, Transform, u32);

/// Each entity's parent as its place in the list (empty when no entity has one): an
/// error names an entity whose parent is not in the list, or the first cycle.
fn resolve_parents(path: &Path, descs: &[EntityDesc]) -> Result<Vec<Option<u32>>> {
    if descs.iter().all(|e| e.parent.is_none()) {
        return Ok(Vec::new());
    }
    let index: HashMap<&str, u32> = descs
        .iter()
        .enumerate()
        .map(|(i, e)| (e.name.as_str(), i as u32))
        .rev() // the first of a duplicated name (which is an error of its own)
        .collect();
    let err = |e: &EntityDesc, msg: String| Error::Invalid {
        path: path.to_path_buf(),
        context: format!("entity {}", quoted(&e.name)),
        field: "parent".into(),
        msg,
    };
    let mut parents = Vec::with_capacity(descs.len());
    for e in descs {
        parents.push(match &e.parent {
            None => None,
            Some(p) => Some(
                *index
                    .get(p.as_str())
                    .ok_or_else(|| err(e, format!("no entity named {}", quoted(p))))?,
            ),
        });
    }
    // Cycles: walk up from each entity, colouring the walk; meeting the walk's own
    // colour is a cycle.
    let mut mark = vec![u32::MAX; descs.len()];
    for start in 0..descs.len() {
        let mut at = start;
        while mark[at] == u32::MAX {
            mark[at] = start as u32;
            match parents[at] {
                Some(p) => at = p as usize,
                None => break,
            }
        }
        if mark[at] == start as u32 && parents[at].is_some() {
            // `at` is on a cycle: name it from there.
            let mut names = vec![quoted(&descs[at].name)];
            let mut k = parents[at].unwrap_or(0) as usize;
            while k != at && names.len() < 8 {
                names.push(quoted(&descs[k].name));
                k = parents[k].unwrap_or(0) as usize;
            }
            names.push(quoted(&descs[at].name));
            return Err(err(
                &descs[at],
                format!("the parents form a cycle: {}", names.join(" -> ")),
            ));
        }
    }
    Ok(parents)
}

/// The index of the first entity whose name an earlier one already has.
fn first_duplicate(entities: &[EntityDesc]) -> Option<usize> {
    let mut seen = HashMap::with_capacity(entities.len());
    entities
        .iter()
        .enumerate()
        .find_map(|(i, e)| seen.insert(e.name.as_str(), ()).map(|_| i))
}

fn list(materials: &[MaterialDesc]) -> String {
    listed(materials.iter().map(|m| quoted(&m.name)))
}

/// Names for a message: `"a", "b"`, the first few of many and how many more, or `none`.
pub(super) fn listed(names: impl ExactSizeIterator<Item = String>) -> String {
    let total = names.len();
    if total == 0 {
        return "none".into();
    }
    // A few names, not thousands.
    const SHOWN: usize = 8;
    let mut shown: Vec<String> = names.take(SHOWN).collect();
    if total > SHOWN {
        shown.push(format!("and {} more", total - SHOWN));
    }
    shown.join(", ")
}
