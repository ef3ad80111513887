//! Loading: RON text → [`SceneFile`] (syntax errors with file:line:column) → validation
//! (errors name the entity, material or section and the field) → an [`ecs::Stage`] with
//! its World.
//!
//! [`ecs::Stage`]: crate::ecs::Stage A failed load returns an error and builds nothing.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::format::*;
use crate::camera::CameraSetup;
use crate::ecs::components::{Motion, Shape, Transform};
use crate::ecs::{EntitySpec, Stage, StageSetup, Summary};
use crate::error::{Error, Result};
use crate::frame::RenderSettings;
use crate::geometry::Mesh;
use crate::geometry::triangle;
use crate::math::{Quat, Vec2, Vec3, Vec3A};
use crate::motion::{Interpolation, Track};
use crate::shading::image::{Image, Wrap};
use crate::shading::texture::ImageMap;
use crate::shading::{Bump, Light, Material, Texture};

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
    images: HashMap<u64, Arc<Image>>,
    /// Mesh BVHs built by the last load.
    pub meshes_built: usize,
    /// Mesh BVHs reused from earlier loads (or shared within the load) by the last load.
    pub meshes_reused: usize,
    /// Images decoded by the last load.
    pub images_decoded: usize,
    /// Images reused by the last load.
    pub images_reused: usize,
    /// Files the last load referenced (even if it failed), with the hash of the content
    /// it read (None: missing).
    pub dependencies: Vec<(PathBuf, Option<u64>)>,
}

impl Loader {
    /// Reads and loads the scene file at `path`.
    pub fn load_file(&mut self, path: &Path) -> Result<Stage> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        self.load_str(&text, path)
    }

    /// Loads a scene from RON text; `path` is used in messages, output naming and to
    /// resolve the files the scene references.
    pub fn load_str(&mut self, text: &str, path: &Path) -> Result<Stage> {
        self.dependencies.clear();
        let file = parse(text, path)?;
        self.load_desc(file, path)
    }

    /// Loads a scene from format values (parsed, or generated in code); `path` is used
    /// in messages, output naming and to resolve the files the scene references.
    pub fn load_desc(&mut self, file: SceneFile, path: &Path) -> Result<Stage> {
        self.dependencies.clear();
        let mut res = Resources {
            base: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            meshes: Cache::new(&self.meshes),
            images: Cache::new(&self.images),
            deps: Vec::new(),
        };
        let built = build(file, path, &mut res);
        let Resources {
            meshes,
            images,
            deps,
            ..
        } = res;
        // Recorded on failure too: a watcher must notice a missing file appear.
        self.dependencies = deps;
        let stage = built?;
        let counts = (meshes.built, meshes.reused, images.built, images.reused);
        let (mesh_map, image_map) = (meshes.used, images.used);
        (
            self.meshes_built,
            self.meshes_reused,
            self.images_decoded,
            self.images_reused,
        ) = counts;
        self.meshes = mesh_map;
        self.images = image_map;
        Ok(stage)
    }
}

/// A cache during one load: hits come from `old`, everything used goes to `used` (so
/// entries no longer referenced are dropped after a successful load).
struct Cache<'a, T> {
    old: &'a HashMap<u64, Arc<T>>,
    used: HashMap<u64, Arc<T>>,
    built: usize,
    reused: usize,
}

impl<'a, T> Cache<'a, T> {
    fn new(old: &'a HashMap<u64, Arc<T>>) -> Self {
        Cache {
            old,
            used: HashMap::new(),
            built: 0,
            reused: 0,
        }
    }

    fn get_or_build<E>(
        &mut self,
        key: u64,
        build: impl FnOnce() -> std::result::Result<T, E>,
    ) -> std::result::Result<Arc<T>, E> {
        if let Some(m) = self.used.get(&key).or_else(|| self.old.get(&key)) {
            self.reused += 1;
            let m = m.clone();
            self.used.insert(key, m.clone());
            return Ok(m);
        }
        let m = Arc::new(build()?);
        self.built += 1;
        self.used.insert(key, m.clone());
        Ok(m)
    }
}

/// Files and caches available while building one scene.
struct Resources<'a> {
    /// Folder of the scene file: referenced paths are relative to it.
    base: PathBuf,
    meshes: Cache<'a, Mesh>,
    images: Cache<'a, Image>,
    /// Every file referenced, with a hash of its content as read (None: missing).
    deps: Vec<(PathBuf, Option<u64>)>,
}

/// Hash of a file's bytes (the same function the watcher uses to detect changes).
pub fn bytes_hash(bytes: &[u8]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    h.finish()
}

/// Hash of the file at `path` now (None if it cannot be read).
pub fn file_hash(path: &Path) -> Option<u64> {
    std::fs::read(path).ok().map(|b| bytes_hash(&b))
}

impl Resources<'_> {
    /// Resolves `rel` against the scene's folder, records it as a dependency (also when
    /// it is missing, so a watcher notices it appear), reads it, and returns its path,
    /// bytes and a cache key from its content (so an edit that keeps size and
    /// modification time is still seen) and `salt`.
    fn file(
        &mut self,
        c: &Ctx,
        field: &str,
        rel: &str,
        salt: u64,
    ) -> Result<(PathBuf, Vec<u8>, u64)> {
        use std::hash::{Hash, Hasher};
        let path = self.base.join(rel);
        let read = std::fs::read(&path);
        let content = read.as_ref().ok().map(|b| bytes_hash(b));
        if !self.deps.iter().any(|(p, _)| *p == path) {
            self.deps.push((path.clone(), content));
        }
        let bytes = read.map_err(|e| c.err(field, format!("{}: {e}", path.display())))?;
        let mut h = std::collections::hash_map::DefaultHasher::new();
        content.hash(&mut h);
        salt.hash(&mut h);
        Ok((path, bytes, h.finish()))
    }

    fn image(&mut self, c: &Ctx, field: &str, rel: &str, srgb: bool) -> Result<Arc<Image>> {
        let (path, bytes, key) = self.file(c, field, rel, srgb as u64)?;
        self.images
            .get_or_build(key, || Image::decode(&path, &bytes, srgb))
            .map_err(|e| c.err(field, e.to_string()))
    }
}

fn mesh_key(positions: &[V3], triangles: &[[u32; 3]], normals: &[V3], uvs: &[[f32; 2]]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    let bits = |v: &[f32], h: &mut std::collections::hash_map::DefaultHasher| {
        for x in v {
            x.to_bits().hash(h);
        }
    };
    positions.len().hash(&mut h);
    bits(positions.as_flattened(), &mut h);
    triangles.hash(&mut h);
    normals.len().hash(&mut h);
    bits(normals.as_flattened(), &mut h);
    uvs.len().hash(&mut h);
    bits(uvs.as_flattened(), &mut h);
    h.finish()
}

/// Parses RON text into the format types; `path` is used in messages.
pub fn parse(text: &str, path: &Path) -> Result<SceneFile> {
    let options =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    options
        .from_str::<SceneFile>(text)
        .map_err(|e| Error::Syntax {
            path: path.to_path_buf(),
            line: e.span.start.line,
            col: e.span.start.col,
            msg: e.code.to_string(),
        })
}

/// Loads a scene from RON text; `path` is used in messages and output naming.
pub fn load_str(text: &str, path: &Path) -> Result<Stage> {
    Loader::default().load_str(text, path)
}

/// Loads a scene from format values (see [`Loader::load_desc`]).
pub fn load_desc(file: SceneFile, path: &Path) -> Result<Stage> {
    Loader::default().load_desc(file, path)
}

/// Validation context: which item is being checked.
struct Ctx<'a> {
    path: &'a Path,
    context: String,
}

impl Ctx<'_> {
    fn err(&self, field: &str, msg: impl Into<String>) -> Error {
        Error::Invalid {
            path: self.path.to_path_buf(),
            context: self.context.clone(),
            field: field.to_string(),
            msg: msg.into(),
        }
    }

    fn finite(&self, field: &str, v: f32) -> Result<f32> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be a finite number, got {v}")))
        }
    }

    fn vec3(&self, field: &str, v: V3) -> Result<Vec3A> {
        for x in v {
            if !x.is_finite() {
                return Err(self.err(field, format!("must be finite, got {v:?}")));
            }
        }
        Ok(Vec3A::from_array(v))
    }

    fn direction(&self, field: &str, v: V3) -> Result<Vec3A> {
        let d = self.vec3(field, v)?;
        let len = d.length();
        if len == 0.0 || !len.is_finite() {
            return Err(self.err(field, "must be a non-zero direction"));
        }
        Ok(d / len)
    }

    fn positive(&self, field: &str, v: f32) -> Result<f32> {
        let v = self.finite(field, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be positive, got {v}")))
        }
    }

    fn range(&self, field: &str, v: f32, lo: f32, hi: f32) -> Result<f32> {
        let v = self.finite(field, v)?;
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be in {lo}..={hi}, got {v}")))
        }
    }

    fn color(&self, field: &str, c: Rgb) -> Result<Vec3A> {
        let v = self.vec3(field, c)?;
        if v.min_element() < 0.0 {
            return Err(self.err(field, format!("colour components must be >= 0, got {c:?}")));
        }
        Ok(v)
    }

    fn int_range(&self, field: &str, v: u32, lo: u32, hi: u32) -> Result<u32> {
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be in {lo}..={hi}, got {v}")))
        }
    }
}

/// Validates image size, samples and depth (also used for command-line overrides).
pub fn validate_settings(s: &RenderSettings, path: &Path) -> Result<()> {
    let c = Ctx {
        path,
        context: "render".into(),
    };
    c.int_range("width", s.width, MIN_IMAGE_SIDE, MAX_IMAGE_SIDE)?;
    c.int_range("height", s.height, MIN_IMAGE_SIDE, MAX_IMAGE_SIDE)?;
    c.int_range("samples", s.spp, MIN_SAMPLES, MAX_SAMPLES)?;
    c.int_range("max_depth", s.max_depth, MIN_DEPTH, MAX_DEPTH)?;
    if s.frames.start >= s.frames.end {
        return Err(c.err(
            "frames",
            format!("frame range {}..{} is empty", s.frames.start, s.frames.end),
        ));
    }
    Ok(())
}

fn settings(r: &RenderDesc, path: &Path) -> Result<RenderSettings> {
    let c = Ctx {
        path,
        context: "render".into(),
    };
    let s = RenderSettings {
        width: r.width,
        height: r.height,
        spp: r.samples,
        max_depth: r.max_depth,
        min_weight: c.range("min_weight", r.min_weight, MIN_FRACTION, MAX_FRACTION)?,
        fps: c.range("fps", r.fps, MIN_FPS, MAX_FPS)?,
        frames: r.frames.start..r.frames.end,
        seed: r.seed,
        background: c.color("background", r.background)?,
        ambient: c.color("ambient", r.ambient)?,
    };
    validate_settings(&s, path)?;
    Ok(s)
}

fn camera(d: &CameraDesc, path: &Path) -> Result<CameraSetup> {
    let c = Ctx {
        path,
        context: "camera".into(),
    };
    let position = c.vec3("position", d.position)?;
    let look_at = c.vec3("look_at", d.look_at)?;
    let forward = c
        .direction("look_at", (look_at - position).to_array())
        .map_err(|_| c.err("look_at", "must differ from position"))?;
    let up = c.direction("up", d.up)?;
    if forward.cross(up).length() < 1e-6 {
        return Err(c.err("up", "must not be parallel to the view direction"));
    }
    let fov = c.finite("fov", d.fov)?;
    if !(fov > MIN_FOV && fov < MAX_FOV) {
        return Err(c.err(
            "fov",
            format!("must be between {MIN_FOV} and {MAX_FOV} degrees, got {fov}"),
        ));
    }
    let aperture = c.finite("aperture", d.aperture)?;
    if aperture < 0.0 {
        return Err(c.err("aperture", format!("must be >= 0, got {aperture}")));
    }
    let focus_distance = match d.focus_distance {
        Some(f) => Some(c.positive("focus_distance", f)?),
        None => None,
    };
    let motion = d.motion.clone().unwrap_or_default();
    let position_track = motion
        .position
        .as_ref()
        .map(|t| vec_track(&c, "motion.position", t, false))
        .transpose()?;
    let look_at_track = motion
        .look_at
        .as_ref()
        .map(|t| vec_track(&c, "motion.look_at", t, false))
        .transpose()?;
    let open = c.range("shutter.open", d.shutter.open, MIN_FRACTION, MAX_FRACTION)?;
    let close = c.range("shutter.close", d.shutter.close, MIN_FRACTION, MAX_FRACTION)?;
    if close < open {
        return Err(c.err(
            "shutter",
            format!("close ({close}) must not be before open ({open})"),
        ));
    }
    Ok(CameraSetup {
        position,
        look_at,
        up,
        fov,
        aperture,
        focus_distance,
        shutter_open: open,
        shutter_close: close,
        position_track,
        look_at_track,
    })
}

/// Validates a track: keys present, finite, strictly increasing in time; `nonzero` for scale.
fn track_keys(c: &Ctx, field: &str, t: &TrackDesc, nonzero: bool) -> Result<Vec<(f32, Vec3)>> {
    if t.keys.is_empty() {
        return Err(c.err(field, "a track needs at least one key"));
    }
    let mut keys = Vec::with_capacity(t.keys.len());
    for (i, k) in t.keys.iter().enumerate() {
        let time = c.finite(&format!("{field}.keys[{i}].time"), k.time)?;
        let value = Vec3::from(c.vec3(&format!("{field}.keys[{i}].value"), k.value)?);
        if nonzero && value.abs().min_element() == 0.0 {
            return Err(c.err(
                &format!("{field}.keys[{i}].value"),
                "scale components must be non-zero",
            ));
        }
        if let Some(&(prev, _)) = keys.last()
            && time <= prev
        {
            return Err(c.err(
                &format!("{field}.keys[{i}].time"),
                format!("key times must increase, got {time} after {prev}"),
            ));
        }
        keys.push((time, value));
    }
    Ok(keys)
}

fn interpolation(i: InterpolationDesc) -> Interpolation {
    match i {
        InterpolationDesc::Linear => Interpolation::Linear,
        InterpolationDesc::Smooth => Interpolation::Smooth,
    }
}

fn vec_track(c: &Ctx, field: &str, t: &TrackDesc, nonzero: bool) -> Result<Track<Vec3>> {
    Ok(Track {
        keys: track_keys(c, field, t, nonzero)?,
        interpolation: interpolation(t.interpolation),
    })
}

fn euler_degrees(r: Vec3) -> Quat {
    Quat::from_rotation_z(r.z.to_radians())
        * Quat::from_rotation_y(r.y.to_radians())
        * Quat::from_rotation_x(r.x.to_radians())
}

fn motion(c: &Ctx, m: &MotionDesc) -> Result<Motion> {
    let rotation = match &m.rotate {
        Some(t) => {
            let authored = track_keys(c, "motion.rotate", t, false)?;
            // Slerp takes the short arc, so a turn of 180° or more between two keys would
            // be lost (0° -> 360° is no motion at all). Linear tracks get sub-keys at most
            // 90° apart, interpolated in Euler angles as authored; smooth tracks, whose
            // easing is per segment, must be keyed less than 180° apart.
            let mut keys: Vec<(f32, Vec3)> = Vec::with_capacity(authored.len());
            for (i, &(time, e)) in authored.iter().enumerate() {
                if let Some(&(t0, e0)) = keys.last() {
                    let turn = (e - e0).abs().max_element();
                    if matches!(t.interpolation, InterpolationDesc::Smooth)
                        && turn >= MAX_SMOOTH_TURN
                    {
                        return Err(c.err(
                            &format!("motion.rotate.keys[{i}].value"),
                            format!("turns {turn}° from the previous key: keys of a Smooth rotation must be less than {MAX_SMOOTH_TURN}° apart (add keys, or use Linear)"),
                        ));
                    }
                    let steps = (turn / 90.0).ceil().max(1.0) as u32;
                    for s in 1..steps {
                        let f = s as f32 / steps as f32;
                        keys.push((t0 + (time - t0) * f, e0.lerp(e, f)));
                    }
                }
                keys.push((time, e));
            }
            // Keep consecutive keys in the same hemisphere so slerp takes the short arc.
            let mut quats: Vec<(f32, Quat)> = Vec::with_capacity(keys.len());
            for (time, e) in keys {
                let mut q = euler_degrees(e);
                if let Some(&(_, prev)) = quats.last()
                    && prev.dot(q) < 0.0
                {
                    q = -q;
                }
                quats.push((time, q));
            }
            Some(Track {
                keys: quats,
                interpolation: interpolation(t.interpolation),
            })
        }
        None => None,
    };
    Ok(Motion {
        velocity: Vec3::from(c.vec3("motion.velocity", m.velocity)?),
        angular_velocity: Vec3::from(c.vec3("motion.angular_velocity", m.angular_velocity)?)
            .to_array()
            .map(f32::to_radians)
            .into(),
        translation: m
            .translate
            .as_ref()
            .map(|t| vec_track(c, "motion.translate", t, false))
            .transpose()?,
        rotation,
        scale: m
            .scale
            .as_ref()
            .map(|t| vec_track(c, "motion.scale", t, true))
            .transpose()?,
    })
}

fn wrap(w: WrapDesc) -> Wrap {
    match w {
        WrapDesc::Repeat => Wrap::Repeat,
        WrapDesc::Clamp => Wrap::Clamp,
        WrapDesc::Mirror => Wrap::Mirror,
    }
}

#[allow(clippy::too_many_arguments)]
fn image_map(
    c: &Ctx,
    field: &str,
    res: &mut Resources,
    path: &str,
    scale: (f32, f32),
    offset: (f32, f32),
    w: WrapDesc,
    srgb: bool,
) -> Result<ImageMap> {
    let scale = Vec2::new(
        c.finite(&format!("{field}.scale"), scale.0)?,
        c.finite(&format!("{field}.scale"), scale.1)?,
    );
    if scale.x == 0.0 || scale.y == 0.0 {
        return Err(c.err(&format!("{field}.scale"), "must be non-zero"));
    }
    Ok(ImageMap {
        image: res.image(c, &format!("{field}.path"), path, srgb)?,
        scale,
        offset: Vec2::new(
            c.finite(&format!("{field}.offset"), offset.0)?,
            c.finite(&format!("{field}.offset"), offset.1)?,
        ),
        wrap: wrap(w),
    })
}

fn octaves(c: &Ctx, field: &str, n: u32) -> Result<u32> {
    c.int_range(field, n, MIN_OCTAVES, MAX_OCTAVES)
}

fn texture(c: &Ctx, field: &str, t: &TextureDesc, res: &mut Resources) -> Result<Texture> {
    let f = |name: &str| format!("{field}.{name}");
    Ok(match t {
        TextureDesc::Rgb(r, g, b) => Texture::Constant(c.color(field, [*r, *g, *b])?),
        TextureDesc::Checker { even, odd, size } => Texture::Checker {
            even: c.color(&f("even"), *even)?,
            odd: c.color(&f("odd"), *odd)?,
            size: c.positive(&f("size"), *size)?,
        },
        TextureDesc::Image {
            path,
            scale,
            offset,
            wrap,
        } => Texture::Image(image_map(
            c, field, res, path, *scale, *offset, *wrap, true,
        )?),
        TextureDesc::Noise {
            a,
            b,
            scale,
            octaves: o,
        } => Texture::Noise {
            a: c.color(&f("a"), *a)?,
            b: c.color(&f("b"), *b)?,
            scale: c.positive(&f("scale"), *scale)?,
            octaves: octaves(c, &f("octaves"), *o)?,
        },
        TextureDesc::Marble {
            a,
            b,
            scale,
            turbulence,
            octaves: o,
        } => Texture::Marble {
            a: c.color(&f("a"), *a)?,
            b: c.color(&f("b"), *b)?,
            scale: c.positive(&f("scale"), *scale)?,
            turbulence: c.range(&f("turbulence"), *turbulence, 0.0, f32::MAX)?,
            octaves: octaves(c, &f("octaves"), *o)?,
        },
        TextureDesc::Wood {
            a,
            b,
            scale,
            turbulence,
        } => Texture::Wood {
            a: c.color(&f("a"), *a)?,
            b: c.color(&f("b"), *b)?,
            scale: c.positive(&f("scale"), *scale)?,
            turbulence: c.range(&f("turbulence"), *turbulence, 0.0, f32::MAX)?,
        },
    })
}

fn bump(c: &Ctx, d: &BumpDesc, res: &mut Resources) -> Result<Bump> {
    Ok(match d {
        BumpDesc::Noise {
            scale,
            octaves: o,
            strength,
        } => Bump::Noise {
            scale: c.positive("bump.scale", *scale)?,
            octaves: octaves(c, "bump.octaves", *o)?,
            strength: c.range("bump.strength", *strength, 0.0, f32::MAX)?,
        },
        BumpDesc::Height {
            path,
            scale,
            offset,
            wrap,
            strength,
        } => Bump::Height {
            map: image_map(c, "bump", res, path, *scale, *offset, *wrap, false)?,
            strength: c.range("bump.strength", *strength, 0.0, f32::MAX)?,
        },
        BumpDesc::Normal {
            path,
            scale,
            offset,
            wrap,
            strength,
        } => Bump::Normal {
            map: image_map(c, "bump", res, path, *scale, *offset, *wrap, false)?,
            strength: c.range("bump.strength", *strength, 0.0, f32::MAX)?,
        },
    })
}

fn material(d: &MaterialDesc, path: &Path, res: &mut Resources) -> Result<Material> {
    let c = Ctx {
        path,
        context: format!("material {:?}", d.name),
    };
    let mirror = c.color("mirror", d.mirror)?;
    if mirror.max_element() > MAX_FRACTION {
        return Err(c.err(
            "mirror",
            format!("components must be <= {MAX_FRACTION}, got {:?}", d.mirror),
        ));
    }
    Ok(Material {
        diffuse: texture(&c, "diffuse", &d.diffuse, res)?,
        specular_map: d
            .specular_map
            .as_ref()
            .map(|t| texture(&c, "specular_map", t, res))
            .transpose()?,
        mirror_map: d
            .mirror_map
            .as_ref()
            .map(|t| texture(&c, "mirror_map", t, res))
            .transpose()?,
        bump: d.bump.as_ref().map(|b| bump(&c, b, res)).transpose()?,
        specular: c.range("specular", d.specular, 0.0, f32::MAX)?,
        shininess: c.positive("shininess", d.shininess)?,
        mirror,
        transparency: c.range("transparency", d.transparency, MIN_FRACTION, MAX_FRACTION)?,
        ior: c.positive("ior", d.ior)?,
        roughness: c.range("roughness", d.roughness, MIN_FRACTION, MAX_FRACTION)?,
        emission: c.color("emission", d.emission)?,
        emit_back: true,
        light: None,
    })
}

fn light(i: usize, d: &LightDesc, path: &Path) -> Result<Light> {
    let c = Ctx {
        path,
        context: format!("light {i}"),
    };
    Ok(match d {
        LightDesc::Point {
            position,
            color,
            intensity,
        } => Light::Point {
            position: c.vec3("position", *position)?,
            intensity: c.color("color", *color)?
                * c.range("intensity", *intensity, 0.0, f32::MAX)?,
        },
        LightDesc::Directional {
            direction,
            color,
            intensity,
        } => Light::Directional {
            direction: c.direction("direction", *direction)?,
            irradiance: c.color("color", *color)?
                * c.range("intensity", *intensity, 0.0, f32::MAX)?,
        },
        LightDesc::Rect {
            position,
            normal,
            size,
            color,
            intensity,
            samples,
        } => {
            let center = c.vec3("position", *position)?;
            let normal = c.direction("normal", *normal)?;
            let w = c.positive("size", size.0)?;
            let h = c.positive("size", size.1)?;
            let hint = if normal.cross(Vec3A::Y).length() < 1e-3 {
                Vec3A::Z
            } else {
                Vec3A::Y
            };
            let du = hint.cross(normal).normalize() * w;
            let dv = normal.cross(du).normalize() * h;
            let radiance =
                c.color("color", *color)? * c.range("intensity", *intensity, 0.0, f32::MAX)?;
            Light::Rect {
                corner: center - 0.5 * (du + dv),
                edge_u: du,
                edge_v: dv,
                normal,
                radiance_area: radiance * (w * h),
                radiance,
                samples: c.int_range("samples", *samples, MIN_LIGHT_SAMPLES, MAX_LIGHT_SAMPLES)?,
            }
        }
        LightDesc::Sphere {
            position,
            radius,
            color,
            intensity,
            samples,
        } => Light::Sphere {
            center: c.vec3("position", *position)?,
            radius: c.positive("radius", *radius)?,
            radiance: c.color("color", *color)?
                * c.range("intensity", *intensity, 0.0, f32::MAX)?,
            samples: c.int_range("samples", *samples, MIN_LIGHT_SAMPLES, MAX_LIGHT_SAMPLES)?,
        },
    })
}

/// The visible surface of an area light: its shape, transform and emissive material.
fn light_geometry(index: u32, light: &Light) -> Option<(Shape, Transform, Material)> {
    let emitter = |radiance: Vec3A, emit_back: bool| Material {
        diffuse: Texture::Constant(Vec3A::ZERO),
        emission: radiance,
        emit_back,
        light: Some(index),
        ..Material::default()
    };
    match *light {
        Light::Rect {
            corner,
            edge_u,
            edge_v,
            radiance,
            ..
        } => {
            // Counter-clockwise seen from the emitting side (u x v points along the normal).
            let positions = vec![
                corner,
                corner + edge_u,
                corner + edge_u + edge_v,
                corner + edge_v,
            ];
            let mesh = Mesh::new(positions, vec![], vec![], vec![[0, 1, 2], [0, 2, 3]]).ok()?;
            Some((
                Shape::Mesh(Arc::new(mesh)),
                Transform::IDENTITY,
                emitter(radiance, false),
            ))
        }
        Light::Sphere {
            center,
            radius,
            radiance,
            ..
        } => Some((
            Shape::Sphere { radius },
            Transform {
                translation: center.into(),
                ..Transform::IDENTITY
            },
            emitter(radiance, true),
        )),
        _ => None,
    }
}

fn shape(c: &Ctx, d: &ShapeDesc, res: &mut Resources) -> Result<Shape> {
    Ok(match d {
        ShapeDesc::Obj { path } => {
            let (file, bytes, key) = res.file(c, "shape.path", path, 0)?;
            let mesh = res
                .meshes
                .get_or_build(key, || {
                    super::obj::parse(&file, &String::from_utf8_lossy(&bytes))
                })
                .map_err(|e| c.err("shape.path", e))?;
            Shape::Mesh(mesh)
        }
        ShapeDesc::Sphere { radius } => Shape::Sphere {
            radius: c.positive("shape.radius", *radius)?,
        },
        ShapeDesc::Plane { normal } => Shape::Plane {
            normal: c.direction("shape.normal", *normal)?,
        },
        ShapeDesc::Triangle { a, b, c: cc } => {
            let v = [
                c.vec3("shape.a", *a)?,
                c.vec3("shape.b", *b)?,
                c.vec3("shape.c", *cc)?,
            ];
            if triangle::normal(v[0], v[1], v[2]).is_none() {
                return Err(c.err("shape", "triangle is degenerate (zero area)"));
            }
            Shape::Triangle { v }
        }
        ShapeDesc::Box { min, max } => {
            let (lo, hi) = (c.vec3("shape.min", *min)?, c.vec3("shape.max", *max)?);
            if lo.cmpge(hi).any() {
                return Err(c.err(
                    "shape",
                    format!("box max {max:?} must exceed min {min:?} on every axis"),
                ));
            }
            Shape::Cuboid { min: lo, max: hi }
        }
        ShapeDesc::Mesh {
            positions,
            triangles,
            normals,
            uvs,
        } => {
            let key = mesh_key(positions, triangles, normals, uvs);
            let mesh = res
                .meshes
                .get_or_build(key, || {
                    Mesh::new(
                        positions.iter().map(|p| Vec3A::from_array(*p)).collect(),
                        normals.iter().map(|p| Vec3A::from_array(*p)).collect(),
                        uvs.iter().map(|p| Vec2::from_array(*p)).collect(),
                        triangles.clone(),
                    )
                })
                .map_err(|e| c.err("shape", e.to_string()))?;
            Shape::Mesh(mesh)
        }
    })
}

fn transform(c: &Ctx, d: &TransformDesc) -> Result<Transform> {
    let translation = Vec3::from(c.vec3("transform.translate", d.translate)?);
    let r = Vec3::from(c.vec3("transform.rotate", d.rotate)?);
    let scale = Vec3::from(c.vec3("transform.scale", d.scale)?);
    if scale.abs().min_element() == 0.0 {
        return Err(c.err(
            "transform.scale",
            format!("components must be non-zero, got {:?}", d.scale),
        ));
    }
    let rotation = euler_degrees(r);
    Ok(Transform {
        translation,
        rotation,
        scale,
    })
}

fn build(file: SceneFile, path: &Path, res: &mut Resources) -> Result<Stage> {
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
                context: format!("material {:?}", d.name),
                field: "name".into(),
                msg: "defined twice".into(),
            });
        }
        materials.push(material(d, path, res)?);
        material_names.push(d.name.clone());
    }

    let lights = file
        .lights
        .iter()
        .enumerate()
        .map(|(i, d)| light(i, d, path))
        .collect::<Result<Vec<_>>>()?;

    let mut entities = Vec::with_capacity(file.entities.len() + lights.len());
    let mut names = HashMap::with_capacity(file.entities.len());
    let mut summary = Summary {
        lights: lights.len(),
        materials: file.materials.len(),
        ..Default::default()
    };
    for (i, e) in file.entities.iter().enumerate() {
        let c = Ctx {
            path,
            context: format!("entity {:?}", e.name),
        };
        if names.insert(e.name.clone(), i).is_some() {
            return Err(c.err("name", "defined twice"));
        }
        let material = match &e.material {
            None => 0,
            Some(m) => *by_name.get(m).ok_or_else(|| {
                c.err(
                    "material",
                    format!(
                        "no material named {m:?} (defined: {})",
                        list(&file.materials)
                    ),
                )
            })?,
        };
        let shape = shape(&c, &e.shape, res)?;
        let transform = transform(&c, &e.transform)?;
        summary.entities += 1;
        summary.triangles += shape.triangle_count();
        let motion = e.motion.as_ref().map(|m| motion(&c, m)).transpose()?;
        if motion.as_ref().is_some_and(|m| !m.is_static()) {
            summary.moving += 1;
        }
        entities.push(EntitySpec {
            name: e.name.clone(),
            shape,
            transform,
            material,
            motion,
        });
    }

    // Area lights are visible: each gets an emissive entity after the authored ones.
    for (i, l) in lights.iter().enumerate() {
        if let Some((shape, transform, material)) = light_geometry(i as u32, l) {
            materials.push(material);
            material_names.push(format!("(light {i})"));
            entities.push(EntitySpec {
                name: format!("light {i}"),
                shape,
                transform,
                material: materials.len() as u32 - 1,
                motion: None,
            });
        }
    }

    let setup = StageSetup {
        path: path.to_path_buf(),
        settings,
        camera,
        materials,
        material_names,
        lights,
        summary,
        dependencies: res.deps.iter().map(|(p, _)| p.clone()).collect(),
    };
    Ok(Stage::new(setup, entities))
}

fn list(materials: &[MaterialDesc]) -> String {
    if materials.is_empty() {
        return "none".into();
    }
    materials
        .iter()
        .map(|m| format!("{:?}", m.name))
        .collect::<Vec<_>>()
        .join(", ")
}
