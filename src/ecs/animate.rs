//! The animate system: each entity's placement over the shutter interval `[t0, t1]`,
//! parents before their children.

use std::sync::Arc;

use super::components::{Motion, Parent, Pose, Transform};
use crate::motion::Placement;

/// Writes [`Pose`] for every entity: first those without a parent, then each level of
/// the hierarchy in turn (`levels[d]` holds the entities `d + 1` links below a root,
/// grouped by parent), each relative to its parent's pose. An entity that does not move
/// during the shutter (no motion, zero velocities, or a closed shutter `t0 == t1`), and
/// whose parents do not, gets a static placement with precomputed matrices, so it costs
/// nothing extra per ray.
pub fn animate(world: &mut hecs::World, levels: &[Vec<hecs::Entity>], t0: f32, t1: f32) {
    type Roots<'a> = hecs::Without<(&'a Transform, Option<&'a Motion>, &'a mut Pose), &'a Parent>;
    super::par_batches(world.query_mut::<Roots>(), |(base, motion, pose)| {
        pose.0 = Placement::of(base, motion, t0, t1, None);
        false
    });
    for level in levels {
        // Siblings are adjacent: each parent's pose is shared, not copied per child.
        let mut last: Option<(hecs::Entity, Arc<Placement>)> = None;
        for &e in level {
            let Ok(parent) = world.get::<&Parent>(e).map(|p| p.0) else {
                continue;
            };
            let shared = match &last {
                Some((p, pose)) if *p == parent => pose.clone(),
                _ => {
                    let Ok(pose) = world.get::<&Pose>(parent).map(|p| Arc::new(p.0.clone())) else {
                        continue;
                    };
                    last = Some((parent, pose.clone()));
                    pose
                }
            };
            let placement = {
                let Ok(base) = world.get::<&Transform>(e) else {
                    continue;
                };
                let motion = world.get::<&Motion>(e).ok();
                Placement::of(&base, motion.as_deref(), t0, t1, Some(&shared))
            };
            if let Ok(mut pose) = world.get::<&mut Pose>(e) {
                pose.0 = placement;
            }
        }
    }
}
