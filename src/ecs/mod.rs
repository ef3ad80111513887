//! The ECS side: components and the per-frame systems, run in one visible order by
//! [`run_frame`]. Systems are plain functions over the `hecs::World`; per-frame inputs
//! (the shutter interval) are explicit arguments. The result is a [`FrameSnapshot`]: after
//! `run_frame` returns, nothing reads the World until the next frame.

pub mod animate;
pub mod bounds;
pub mod components;
pub mod extract;

use std::time::{Duration, Instant};

use crate::frame::FrameSnapshot;
use crate::scene::Scene;

/// Wall time of each system for one frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct SystemTimings {
    /// `animate`: placements at the shutter interval.
    pub animate: Duration,
    /// `compute_bounds`: swept world bounds.
    pub bounds: Duration,
    /// `extract`: flat instance arrays.
    pub extract: Duration,
    /// Top-level BVH build.
    pub accel: Duration,
}

/// Spawns a renderable entity with its authored components (and the computed ones the
/// systems write each frame). `order` is its position in the scene: extraction sorts by it.
pub fn spawn(
    world: &mut hecs::World,
    order: u32,
    name: String,
    shape: components::Shape,
    transform: components::Transform,
    material: u32,
    motion: Option<components::Motion>,
) -> hecs::Entity {
    use components::*;
    let mut b = hecs::EntityBuilder::new();
    b.add(Name(name))
        .add(SpawnOrder(order))
        .add(shape)
        .add(transform)
        .add(MaterialId(material))
        .add(Pose(crate::motion::Placement::fixed(&transform)))
        .add(WorldBounds(None));
    if let Some(m) = motion {
        b.add(std::sync::Arc::new(m));
    }
    world.spawn(b.build())
}

/// Scene time (seconds) of the shutter interval of `frame`.
pub fn shutter_interval(scene: &Scene, frame: u32) -> (f32, f32) {
    let dt = 1.0 / scene.settings.fps;
    let start = frame as f32 * dt;
    (
        start + scene.camera.shutter_open * dt,
        start + scene.camera.shutter_close * dt,
    )
}

/// Runs the systems for `frame` and returns its snapshot: animate → bounds → extract →
/// accel build.
pub fn run_frame(scene: &mut Scene, frame: u32) -> (FrameSnapshot, SystemTimings) {
    let (t0, t1) = shutter_interval(scene, frame);
    let mut timings = SystemTimings::default();

    let start = Instant::now();
    animate::animate(&mut scene.world, t0, t1);
    timings.animate = start.elapsed();

    let start = Instant::now();
    bounds::compute_bounds(&mut scene.world, t0, t1);
    timings.bounds = start.elapsed();

    let start = Instant::now();
    let mut query = scene.world.query::<extract::ExtractQuery>();
    let rows = extract::rows(&mut query);
    timings.extract = start.elapsed();

    let start = Instant::now();
    let geometry = rows.build();
    timings.accel = start.elapsed();
    drop(rows);
    drop(query);

    let snapshot = FrameSnapshot {
        frame,
        time_open: t0,
        time_close: t1,
        settings: scene.settings.clone(),
        camera: scene.camera.camera(&scene.settings),
        materials: scene.materials.clone(),
        lights: scene.lights.clone(),
        geometry,
    };
    (snapshot, timings)
}
