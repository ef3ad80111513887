//! The stage: a scene's entities in a private `hecs::World`, with what the systems and
//! the renderer need besides them (settings, camera, materials, lights). Nothing outside
//! `ecs` can reach the World: it is built by `Stage::new` from validated values (the
//! scene loader is the only caller) and read once per frame by [`Stage::run_frame`], whose
//! result, a [`FrameSnapshot`], is all the renderer sees.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::components::{
    LightSource, MaterialId, Motion, Name, Parent, Pose, Shape, SpawnOrder, Transform, WorldBounds,
};
use super::extract::{Columns, Rows};
use super::{animate, bounds};
use crate::accel::{TopLevel, TreeUpdate};
use crate::camera::CameraSetup;
use crate::error::{Error, Result};
use crate::frame::{FrameSnapshot, RenderSettings};
use crate::math::MAX_WORLD;
use crate::motion::Placement;
use crate::shading::{Light, LightKeys, Material, MaterialKeys, PlacedLight};

/// Wall time of each system for one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SystemTimings {
    /// `animate`: placements at the shutter interval.
    pub animate: Duration,
    /// `compute_bounds`: swept world bounds.
    pub bounds: Duration,
    /// `extract`: flat instance arrays.
    pub extract: Duration,
    /// Top-level BVH build or refit.
    pub accel: Duration,
    /// Whether the top-level BVH was built or refitted.
    pub tree: TreeUpdate,
    /// User systems ([`Stage::add_system`]), all together.
    pub user: Duration,
}

impl SystemTimings {
    /// All systems together.
    pub fn total(&self) -> Duration {
        self.animate + self.bounds + self.extract + self.accel + self.user
    }
}

/// Where a user system runs in the frame schedule (see [`Stage::add_system`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SystemOrder {
    /// Before the built-in systems: reads and writes the authored components
    /// (`Transform`, `Motion`, `MaterialId`, `Shape`) and the system's own. What it
    /// writes is what `animate` places for this frame's shutter.
    BeforeAnimate,
    /// After `animate`, before `compute_bounds`: reads the poses (`Pose`) of this frame;
    /// may still replace them (bounds are computed from what it leaves).
    AfterAnimate,
    /// After the snapshot is extracted: reads everything this frame computed (`Pose`,
    /// `WorldBounds`); what it writes shows from the next frame on.
    AfterFrame,
}

/// What a system knows about the frame it runs in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameTime {
    /// Frame number.
    pub frame: u32,
    /// Frames per second.
    pub fps: f32,
    /// Scene time (seconds) when the shutter opens.
    pub open: f32,
    /// Scene time when it closes.
    pub close: f32,
}

/// The error a user system returns: it stops the sequence, named in the message.
pub type SystemError = Box<dyn std::error::Error + Send + Sync>;

/// A user system: a function over the World, called once per frame.
type SystemFn =
    Box<dyn FnMut(&mut hecs::World, &FrameTime) -> std::result::Result<(), SystemError> + Send>;

/// A user system with its name and place in the schedule.
struct UserSystem {
    name: String,
    order: SystemOrder,
    run: SystemFn,
}

/// Counts for `kinescope check` and the bench tables.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Authored entities.
    pub entities: usize,
    /// Authored entities with motion.
    pub moving: usize,
    /// Triangles over all authored entities (instances counted each time).
    pub triangles: usize,
    /// Lights.
    pub lights: usize,
    /// Authored materials.
    pub materials: usize,
}

/// A validated entity, ready to spawn.
#[derive(Clone, Debug)]
pub struct EntitySpec {
    /// Name (for messages).
    pub name: String,
    /// Object-space shape; `None` for a group, which only places its children.
    pub shape: Option<Shape>,
    /// Authored placement (at time 0; relative to the parent if there is one).
    pub transform: Transform,
    /// Index into the stage's materials.
    pub material: u32,
    /// Motion, if any (relative to the parent if there is one).
    pub motion: Option<Motion>,
    /// The entity this one is placed relative to: its place in the entity list. The
    /// loader guarantees it exists and that parents form no cycle.
    pub parent: Option<u32>,
    /// A light the entity carries, in its object space (its place among the frame's
    /// lights is the scene's list, then entities' lights in order).
    pub light: Option<Light>,
    /// The visible surface of that light (an area light's): shape, transform relative to
    /// the entity, and emissive material. Spawned as a child of the entity, after every
    /// listed entity.
    pub emitter: Option<(Shape, Transform, u32)>,
}

impl EntitySpec {
    /// A renderable entity of `shape` at the origin, with the default material.
    pub fn new(name: impl Into<String>, shape: Shape) -> EntitySpec {
        EntitySpec {
            name: name.into(),
            shape: Some(shape),
            transform: Transform::default(),
            material: 0,
            motion: None,
            parent: None,
            light: None,
            emitter: None,
        }
    }

    /// The entity placed by `transform`.
    pub fn with_transform(mut self, transform: Transform) -> EntitySpec {
        self.transform = transform;
        self
    }

    /// The entity with material `material` ([`Stage::material`] finds one by name).
    pub fn with_material(mut self, material: u32) -> EntitySpec {
        self.material = material;
        self
    }

    /// The entity moving by `motion`.
    pub fn with_motion(mut self, motion: Motion) -> EntitySpec {
        self.motion = Some(motion);
        self
    }

    /// The entity placed relative to the entity spawned `order`-th.
    pub fn with_parent(mut self, order: u32) -> EntitySpec {
        self.parent = Some(order);
        self
    }
}

/// The components of a renderable entity without motion and outside any hierarchy.
type Fixed = (Name, SpawnOrder, Shape, Transform, MaterialId, WorldBounds);
/// The components of a renderable entity with motion and outside any hierarchy.
type Moving = (
    Name,
    SpawnOrder,
    Shape,
    Transform,
    MaterialId,
    WorldBounds,
    Motion,
);

/// Gives `e` a [`Pose`] if it has none (a parent or the camera's mount: the entities
/// under it read its placement).
fn ensure_pose(world: &mut hecs::World, e: hecs::Entity) {
    if world.get::<&Pose>(e).is_err() {
        let pose = world
            .get::<&Transform>(e)
            .map(|t| Pose(Placement::fixed(&t)))
            .ok();
        if let Some(p) = pose {
            let _ = world.insert_one(e, p);
        }
    }
}

/// How many entities a stage is about to receive, with and without motion (room is made
/// for them up front; a wrong guess costs only time).
#[derive(Clone, Copy, Debug, Default)]
pub struct Capacity {
    /// Entities without motion.
    pub fixed: usize,
    /// Entities with motion.
    pub moving: usize,
}

/// Everything a stage holds besides its entities, validated.
#[derive(Clone, Debug)]
pub struct StageSetup {
    /// The scene file it came from (for messages and output naming).
    pub path: PathBuf,
    /// The scene's render settings (a job may override some).
    pub settings: RenderSettings,
    /// Camera.
    pub camera: CameraSetup,
    /// Materials; entities refer to them by index.
    pub materials: Vec<Material>,
    /// Material names, parallel to `materials`.
    pub material_names: Vec<String>,
    /// Lights.
    pub lights: Vec<Light>,
    /// Counts.
    pub summary: Summary,
    /// Files the scene references (meshes, textures), for the watcher.
    pub dependencies: Vec<PathBuf>,
    /// The entity the camera is mounted on: its place in the entity list.
    pub camera_parent: Option<u32>,
    /// Keyed materials: index into `materials` and the tracks.
    pub material_keys: Vec<(u32, MaterialKeys)>,
    /// Keyed lights: place among the frame's lights (the list's, then entities', in
    /// order) and the tracks.
    pub light_keys: Vec<(u32, LightKeys)>,
}

/// A loaded scene: its entities in a private World, plus settings, camera, materials and
/// lights. The systems run on it once per frame ([`Stage::run_frame`]).
pub struct Stage {
    world: hecs::World,
    setup: StageSetup,
    /// The entities with a parent, by depth below their root, grouped by parent: the
    /// order the animate system places them in.
    levels: Vec<Vec<hecs::Entity>>,
    /// The entity the camera is mounted on.
    camera_parent: Option<hecs::Entity>,
    /// Every entity by spawn order (its place in the scene file, then spawned ones).
    handles: Vec<hecs::Entity>,
    /// Each entity's parent, by spawn order (empty while no entity has one).
    parent_of: Vec<Option<usize>>,
    /// User systems, in the order they were added.
    systems: Vec<UserSystem>,
    /// The top-level BVH kept for the next frame.
    top_level: TopLevel,
}

impl std::fmt::Debug for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stage")
            .field("path", &self.setup.path)
            .field("settings", &self.setup.settings)
            .field("summary", &self.setup.summary)
            .finish_non_exhaustive()
    }
}

/// The entities with a parent (`parent_of[i]`, by place in the list) by depth below
/// their root, each level grouped by parent. An entity in a cycle (which the loader
/// refuses) is left out.
fn hierarchy_levels(
    parent_of: &[Option<usize>],
    handles: &[hecs::Entity],
) -> Vec<Vec<hecs::Entity>> {
    let n = parent_of.len();
    // Depth by walking up, memoised; a walk longer than n is a cycle.
    let mut depth: Vec<Option<usize>> = vec![None; n];
    for i in 0..n {
        let mut chain = Vec::new();
        let mut at = i;
        let base = loop {
            if let Some(d) = depth[at] {
                break Some(d);
            }
            match parent_of[at] {
                None => break Some(0),
                Some(p) if chain.len() <= n => {
                    chain.push(at);
                    at = p;
                }
                Some(_) => break None,
            }
        };
        let Some(mut d) = base else { continue };
        if depth[at].is_none() {
            depth[at] = Some(d);
        }
        for &c in chain.iter().rev() {
            d += 1;
            depth[c] = Some(d);
        }
    }
    let deepest = depth.iter().flatten().copied().max().unwrap_or(0);
    let mut levels: Vec<Vec<(usize, hecs::Entity)>> = vec![Vec::new(); deepest];
    for i in 0..n {
        if let (Some(d), Some(p)) = (depth[i], parent_of[i])
            && d > 0
        {
            levels[d - 1].push((p, handles[i]));
        }
    }
    levels
        .into_iter()
        .map(|mut l| {
            l.sort_by_key(|&(p, _)| p);
            l.into_iter().map(|(_, e)| e).collect()
        })
        .collect()
}

/// Spawns one entity with its authored components (not its parent link) and the
/// computed ones the systems fill. A [`Pose`] goes to those that need one stored: an
/// entity placed under a parent, a group (which places children) and one carrying a
/// light; [`ensure_pose`] adds it to parents and the camera's mount later.
fn spawn_one(world: &mut hecs::World, order: usize, e: EntitySpec) -> hecs::Entity {
    let posed = e.parent.is_some() || e.light.is_some() || e.shape.is_none();
    let pose = Pose(Placement::fixed(&e.transform));
    let common = (Name(e.name.into()), SpawnOrder(order as u32), e.transform);
    let entity = match (e.shape, e.motion) {
        (Some(shape), None) => {
            let (a, b, c) = common;
            world.spawn((a, b, shape, c, MaterialId(e.material), WorldBounds::UNKNOWN))
        }
        (Some(shape), Some(m)) => {
            let (a, b, c) = common;
            world.spawn((
                a,
                b,
                shape,
                c,
                MaterialId(e.material),
                WorldBounds::UNKNOWN,
                m,
            ))
        }
        (None, None) => world.spawn(common),
        (None, Some(m)) => {
            let (a, b, c) = common;
            world.spawn((a, b, c, m))
        }
    };
    if posed {
        let _ = world.insert_one(entity, pose);
    }
    if let Some(l) = e.light {
        let _ = world.insert_one(entity, LightSource(l));
    }
    entity
}

impl Stage {
    /// A stage of `entities` (in scene order: extraction sorts by it, so snapshots do not
    /// depend on the World's storage order) with their authored components and the
    /// computed ones the systems write each frame. Only the scene loader calls it, on
    /// validated values: every stage, parsed or generated, passes the same validation.
    pub(crate) fn new(
        setup: StageSetup,
        entities: impl IntoIterator<Item = EntitySpec>,
        expected: Capacity,
    ) -> Stage {
        let mut world = hecs::World::new();
        // Room for every entity up front: the archetypes' columns never grow (and copy)
        // while a large scene is spawned.
        world.reserve::<Fixed>(expected.fixed as u32);
        world.reserve::<Moving>(expected.moving as u32);
        let mut handles = Vec::with_capacity(expected.fixed + expected.moving);
        let mut links = Vec::new();
        let mut emitters = Vec::new();
        for (order, mut e) in entities.into_iter().enumerate() {
            let (parent, emitter) = (e.parent, e.emitter.take());
            let entity = spawn_one(&mut world, order, e);
            if let Some(p) = parent {
                links.push((order, p as usize));
            }
            if let Some(em) = emitter {
                emitters.push((order, em));
            }
            handles.push(entity);
        }
        // Lights' surfaces, children of their lights, numbered after every listed entity.
        for (light, (shape, transform, material)) in emitters {
            let order = handles.len();
            let name = world
                .get::<&Name>(handles[light])
                .map(|n| format!("{} (surface)", n.0))
                .unwrap_or_default();
            handles.push(world.spawn((
                Name(name.into()),
                SpawnOrder(order as u32),
                Pose(Placement::fixed(&transform)),
                shape,
                transform,
                MaterialId(material),
                WorldBounds::UNKNOWN,
            )));
            links.push((order, light));
        }
        // Parents may come later in the file than their children: linked once all are in.
        let mut parent_of = vec![None; handles.len()];
        links.sort_unstable();
        for &(child, parent) in &links {
            if let (Some(&c), Some(&p)) = (handles.get(child), handles.get(parent)) {
                let _ = world.insert_one(c, Parent(p));
                ensure_pose(&mut world, c);
                ensure_pose(&mut world, p);
                parent_of[child] = Some(parent);
            }
        }
        let levels = hierarchy_levels(&parent_of, &handles);
        let camera_parent = setup
            .camera_parent
            .and_then(|i| handles.get(i as usize).copied());
        if let Some(c) = camera_parent {
            ensure_pose(&mut world, c);
        }
        if links.is_empty() {
            parent_of = Vec::new();
        }
        Stage {
            world,
            setup,
            levels,
            camera_parent,
            handles,
            parent_of,
            systems: Vec::new(),
            top_level: TopLevel::default(),
        }
    }

    /// Adds a user system to the frame schedule: `run` is called once per frame with the
    /// World and the frame's times, at `order` among the built-in systems; systems at
    /// the same place run in the order they were added. An error stops the frame (and
    /// the sequence) with a message naming the system and the frame.
    ///
    /// A system may add its own components to any entity, and read or write the
    /// built-in ones as [`SystemOrder`] says. Spawn renderable entities with
    /// [`Stage::spawn`] (which gives them the computed components the systems fill).
    pub fn add_system(
        &mut self,
        name: &str,
        order: SystemOrder,
        run: impl FnMut(&mut hecs::World, &FrameTime) -> std::result::Result<(), SystemError>
        + Send
        + 'static,
    ) -> &mut Stage {
        self.systems.push(UserSystem {
            name: name.to_string(),
            order,
            run: Box::new(run),
        });
        self
    }

    /// The World, to read entities and add components to them outside the schedule.
    pub fn world(&self) -> &hecs::World {
        &self.world
    }

    /// The World, mutably (see [`Stage::add_system`] for what may change).
    pub fn world_mut(&mut self) -> &mut hecs::World {
        &mut self.world
    }

    /// The entity spawned `order`-th: its place in the scene file, then spawned ones.
    pub fn entity_at(&self, order: usize) -> Option<hecs::Entity> {
        self.handles.get(order).copied()
    }

    /// The first entity named `name` (a scan: for set-up, not per frame).
    pub fn entity(&self, name: &str) -> Option<hecs::Entity> {
        self.handles
            .iter()
            .copied()
            .find(|&e| self.world.get::<&Name>(e).is_ok_and(|n| n.0 == name))
    }

    /// Index of the material named `name`, for [`EntitySpec::material`].
    pub fn material(&self, name: &str) -> Option<u32> {
        self.setup
            .material_names
            .iter()
            .position(|n| n == name)
            .map(|i| i as u32)
    }

    /// Room for `more` entities besides those the World holds, so that spawning many
    /// one at a time does not grow (and copy) the archetypes' columns.
    pub fn reserve(&mut self, more: Capacity) {
        self.world.reserve::<Fixed>(more.fixed as u32);
        self.world.reserve::<Moving>(more.moving as u32);
        self.handles.reserve(more.fixed + more.moving);
    }

    /// Spawns an entity after the existing ones, with the computed components the
    /// systems fill, and returns it. Its `parent` is a spawn order
    /// ([`Stage::entity_at`]). Fails, naming the entity, for a material or parent that
    /// does not exist or a shape or transform that is not finite and in range.
    pub fn spawn(&mut self, spec: EntitySpec) -> Result<hecs::Entity> {
        self.check_spec(&spec)?;
        let order = self.handles.len();
        let parent = spec.parent;
        let moving = spec.motion.as_ref().is_some_and(|m| !m.is_static());
        let triangles = spec.shape.as_ref().map_or(0, Shape::triangle_count);
        let e = spawn_one(&mut self.world, order, spec);
        self.handles.push(e);
        self.setup.summary.entities += 1;
        self.setup.summary.moving += usize::from(moving);
        self.setup.summary.triangles += triangles;
        if let Some(p) = parent {
            let p = p as usize;
            let _ = self.world.insert_one(e, Parent(self.handles[p]));
            ensure_pose(&mut self.world, self.handles[p]);
            self.parent_of.resize(self.handles.len(), None);
            self.parent_of[order] = Some(p);
            self.levels = hierarchy_levels(&self.parent_of, &self.handles);
        } else if !self.parent_of.is_empty() {
            self.parent_of.push(None);
        }
        Ok(e)
    }

    /// The checks [`Stage::spawn`] makes (the loader's, for values built in code).
    fn check_spec(&self, spec: &EntitySpec) -> Result<()> {
        let err = |field: &str, msg: String| Error::Invalid {
            path: self.setup.path.clone(),
            context: format!("entity {}", crate::error::quoted(&spec.name)),
            field: field.into(),
            msg,
        };
        if spec.material as usize >= self.setup.materials.len() {
            return Err(err(
                "material",
                format!(
                    "no material {} (the stage has {})",
                    spec.material,
                    self.setup.materials.len()
                ),
            ));
        }
        if let Some(p) = spec.parent
            && p as usize >= self.handles.len()
        {
            return Err(err(
                "parent",
                format!("no entity {p} (the stage has {})", self.handles.len()),
            ));
        }
        if spec.light.is_some() || spec.emitter.is_some() {
            return Err(err(
                "light",
                "lights are set up by the scene, not spawned".into(),
            ));
        }
        let t = &spec.transform;
        let scale_ok = t.scale.is_finite() && t.scale.abs().min_element() > 0.0;
        let rotation_ok = t.rotation.is_finite() && (t.rotation.length() - 1.0).abs() < 1e-3;
        if !t.translation.is_finite()
            || t.translation.abs().max_element() > MAX_WORLD
            || !scale_ok
            || !rotation_ok
        {
            return Err(err(
                "transform",
                format!(
                    "must be finite, in range, with a unit rotation and non-zero scale, got {t:?}"
                ),
            ));
        }
        if let Some(shape) = &spec.shape
            && let Some(b) = shape.local_bounds()
            && !(b.min.is_finite() && b.max.is_finite() && b.min.cmple(b.max).all())
        {
            return Err(err("shape", format!("has no finite extent: {shape:?}")));
        }
        if let Some(Shape::Sphere { radius }) = &spec.shape
            && radius.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            return Err(err(
                "shape",
                format!("a sphere's radius must be positive, got {radius}"),
            ));
        }
        if let Some(m) = &spec.motion
            && !(m.velocity.is_finite() && m.angular_velocity.is_finite())
        {
            return Err(err("motion", "velocities must be finite".into()));
        }
        Ok(())
    }

    /// Runs the user systems at `order`.
    fn run_systems(&mut self, order: SystemOrder, time: &FrameTime) -> Result<()> {
        for s in self.systems.iter_mut().filter(|s| s.order == order) {
            (s.run)(&mut self.world, time).map_err(|e| Error::System {
                path: self.setup.path.clone(),
                system: s.name.clone(),
                frame: time.frame,
                msg: e.to_string(),
            })?;
        }
        Ok(())
    }

    /// The stage with its counts and referenced files, known once every entity is in.
    pub(crate) fn with_summary(mut self, summary: Summary, dependencies: Vec<PathBuf>) -> Stage {
        self.setup.summary = summary;
        self.setup.dependencies = dependencies;
        self
    }

    /// The scene file the stage was loaded from.
    pub fn path(&self) -> &Path {
        &self.setup.path
    }

    /// The scene's own render settings.
    pub fn settings(&self) -> &RenderSettings {
        &self.setup.settings
    }

    /// The camera.
    pub fn camera(&self) -> &CameraSetup {
        &self.setup.camera
    }

    /// Counts.
    pub fn summary(&self) -> Summary {
        self.setup.summary
    }

    /// Files the scene references (meshes, textures).
    pub fn dependencies(&self) -> &[PathBuf] {
        &self.setup.dependencies
    }

    /// Scene time (seconds) of the shutter interval of `frame` at `fps`.
    pub fn shutter_interval(&self, frame: u32, fps: f32) -> (f32, f32) {
        let dt = 1.0 / fps;
        let start = frame as f32 * dt;
        let (open, close) = self.setup.camera.shutter_at(start);
        (start + open * dt, start + close * dt)
    }

    /// The animate system over the shutter interval `[t0, t1]`.
    pub fn animate(&mut self, t0: f32, t1: f32) {
        animate::animate(&mut self.world, &self.levels, t0, t1);
    }

    /// The bounds system over the shutter interval `[t0, t1]`. Fails, naming the entity,
    /// if an entity's bounds leave the working range (`|x| <= MAX_WORLD`): the BVH
    /// arithmetic downstream assumes they do not.
    pub fn compute_bounds(&mut self, t0: f32, t1: f32) -> Result<()> {
        self.bounds_of(None, t0, t1)
    }

    /// The bounds system; an error names `frame` when given (else the scene times).
    fn bounds_of(&mut self, frame: Option<u32>, t0: f32, t1: f32) -> Result<()> {
        let Some(e) = bounds::compute_bounds(&mut self.world, t0, t1) else {
            return Ok(());
        };
        let name = self
            .world
            .get::<&Name>(e)
            .map(|n| crate::error::quoted(&n.0))
            .unwrap_or_default();
        let reach = self
            .world
            .get::<&WorldBounds>(e)
            .map(|b| b.0.min.abs().max(b.0.max.abs()).max_element())
            .unwrap_or(f32::NAN);
        Err(Error::Invalid {
            path: self.setup.path.clone(),
            context: format!("entity {name}"),
            field: "transform".into(),
            msg: format!(
                "{} its bounds reach {reach:e}, outside the working range ±{MAX_WORLD:e} (move or scale it less)",
                match frame {
                    Some(f) => format!("at frame {f}"),
                    None => format!("between scene times {t0} s and {t1} s"),
                }
            ),
        })
    }

    /// Runs the animate and bounds systems over the shutter intervals of `frames` at
    /// `fps` (at most `samples` of them, evenly spaced, first and last included): the
    /// check `kinescope check` makes, failing where a render of those frames would.
    pub fn check_frames(&mut self, frames: Range<u32>, fps: f32, samples: u32) -> Result<()> {
        let n = frames.end.saturating_sub(frames.start);
        if n == 0 {
            return Ok(());
        }
        let count = n.min(samples.max(2));
        for k in 0..count {
            let offset = if count == 1 {
                0
            } else {
                (u64::from(k) * u64::from(n - 1) / u64::from(count - 1)) as u32
            };
            let (t0, t1) = self.shutter_interval(frames.start + offset, fps);
            self.animate(t0, t1);
            self.bounds_of(Some(frames.start + offset), t0, t1)?;
        }
        Ok(())
    }

    /// The extract system for the shutter `[t0, t1]`: `f` receives the renderable
    /// entities in scene order (borrowed from the World, which stays locked while `f`
    /// runs) and the top-level tree kept from the last frame, for [`Rows::build`].
    pub fn extract<R>(
        &mut self,
        t0: f32,
        t1: f32,
        f: impl FnOnce(Rows<'_>, &mut TopLevel) -> R,
    ) -> R {
        let columns = Columns::borrow(&self.world);
        let bounds = self.top_level.bounds_vec();
        f(Rows::new(&columns, t0, t1, bounds), &mut self.top_level)
    }

    /// The frame's lights: the scene's list, then the lights entities carry (in scene
    /// order), placed by their poses (written by `animate`).
    fn lights(&self) -> Vec<PlacedLight> {
        let mut lights: Vec<PlacedLight> = self
            .setup
            .lights
            .iter()
            .copied()
            .map(PlacedLight::fixed)
            .collect();
        let mut carried: Vec<(SpawnOrder, PlacedLight)> = self
            .world
            .query::<(&SpawnOrder, &LightSource, &Pose)>()
            .iter()
            .map(|(order, l, pose)| {
                let placed = match &pose.0 {
                    Placement::Static {
                        object_from_world, ..
                    } => PlacedLight::fixed(l.0.transformed(&object_from_world.inverse())),
                    moving => PlacedLight {
                        light: l.0,
                        placement: Some(moving.clone()),
                    },
                };
                (*order, placed)
            })
            .collect();
        carried.sort_unstable_by_key(|(order, _)| *order);
        lights.extend(carried.into_iter().map(|(_, l)| l));
        lights
    }

    /// The snapshot of `frame` at the scene's own settings (for tools and tests that
    /// query a frame's geometry; frames are rendered by `pipeline::render_sequence`).
    pub fn snapshot(&mut self, frame: u32) -> Result<FrameSnapshot> {
        let settings = self.setup.settings.clone();
        Ok(self.run_frame(frame, &settings)?.0)
    }

    /// Runs the systems for `frame` and returns its snapshot, rendered with `settings`
    /// (the scene's own, or a job's with its overrides): animate → bounds → extract →
    /// acceleration-structure build. After it returns, nothing reads the World until the
    /// next frame.
    pub fn run_frame(
        &mut self,
        frame: u32,
        settings: &RenderSettings,
    ) -> Result<(FrameSnapshot, SystemTimings)> {
        let (t0, t1) = self.shutter_interval(frame, settings.fps);
        let mut timings = SystemTimings::default();
        let time = FrameTime {
            frame,
            fps: settings.fps,
            open: t0,
            close: t1,
        };
        let users = !self.systems.is_empty();

        if users {
            let start = Instant::now();
            self.run_systems(SystemOrder::BeforeAnimate, &time)?;
            timings.user += start.elapsed();
        }

        let start = Instant::now();
        self.animate(t0, t1);
        timings.animate = start.elapsed();

        if users {
            let start = Instant::now();
            self.run_systems(SystemOrder::AfterAnimate, &time)?;
            timings.user += start.elapsed();
        }

        let start = Instant::now();
        self.bounds_of(Some(frame), t0, t1)?;
        timings.bounds = start.elapsed();

        let start = Instant::now();
        let geometry = self.extract(t0, t1, |rows, top| {
            timings.extract = start.elapsed();
            let start = Instant::now();
            let geometry = rows.build(top);
            timings.accel = start.elapsed();
            timings.tree = top.last;
            geometry
        });

        let s = &self.setup;
        // Keyed values at the shutter midpoint; an area light's surface glows with it.
        let mid = 0.5 * (t0 + t1);
        let mut materials = s.materials.clone();
        for (i, keys) in &s.material_keys {
            keys.apply(&mut materials[*i as usize], mid);
        }
        let mut lights = self.lights();
        for (i, keys) in &s.light_keys {
            let e = keys.emission(mid);
            let l = &mut lights[*i as usize].light;
            *l = l.with_emission(e);
            if let Some(m) = keys.surface {
                materials[m as usize].emission = e;
            }
        }
        let mut geometry = geometry;
        geometry.set_shadow_filters(materials.iter().map(Material::shadow_filter).collect());
        let snapshot = FrameSnapshot {
            frame,
            time_open: t0,
            time_close: t1,
            settings: settings.clone(),
            camera: s.camera.camera(settings.width, settings.height).mounted(
                self.camera_parent
                    .and_then(|e| self.world.get::<&Pose>(e).ok().map(|p| p.0.clone())),
            ),
            materials,
            lights,
            geometry,
        };
        if users {
            let start = Instant::now();
            self.run_systems(SystemOrder::AfterFrame, &time)?;
            timings.user += start.elapsed();
        }
        Ok((snapshot, timings))
    }
}
