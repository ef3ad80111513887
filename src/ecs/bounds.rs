//! The bounds system: world-space bounds of each entity swept over the shutter.

use super::components::{Pose, Shape, WorldBounds};
use crate::math::{Aabb, MAX_WORLD, Vec3A, transform_aabb};
use crate::motion::Placement;
use crate::motion::{swept_bounds, swept_world_bounds};

/// Writes [`WorldBounds`] from each entity's shape and [`Pose`]: tight for static
/// entities, swept (see `motion`) for moving ones. Returns the first entity whose
/// bounds leave the working range (`|x| <= MAX_WORLD`, NaN included), if any.
pub fn compute_bounds(world: &mut hecs::World, t0: f32, t1: f32) -> Option<hecs::Entity> {
    let outside = super::par_batches(
        world.query_mut::<(&Shape, &Pose, &mut WorldBounds)>(),
        |(shape, pose, bounds)| {
            bounds.0 = shape.local_bounds().map(|local| match &pose.0 {
                Placement::Static { object_from_world } => {
                    transform_aabb(&object_from_world.inverse(), &local)
                }
                Placement::Moving {
                    base,
                    motion,
                    parent: None,
                } => swept_bounds(&local, base, motion, t0, t1),
                p => swept_world_bounds(p, &local, t0, t1),
            });
            bounds.0.as_ref().is_some_and(|b| !in_range(b))
        },
    );
    if !outside {
        return None;
    }
    // Rare: a second pass finds which (in entity order, so the message is stable).
    let mut found: Vec<_> = world
        .query_mut::<(hecs::Entity, &WorldBounds)>()
        .into_iter()
        .filter(|(_, b)| b.0.as_ref().is_some_and(|b| !in_range(b)))
        .map(|(e, _)| e)
        .collect();
    found.sort_by_key(|e| e.id());
    found.first().copied()
}

/// Whether a box lies within the working range (false for NaN).
fn in_range(b: &Aabb) -> bool {
    let lim = Vec3A::splat(MAX_WORLD);
    b.min.cmpge(-lim).all() && b.max.cmple(lim).all()
}
