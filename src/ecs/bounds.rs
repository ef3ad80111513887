//! The bounds system: world-space bounds of each entity swept over the shutter.

use super::components::{Pose, Shape, WorldBounds};
use crate::math::transform_aabb;
use crate::motion::Placement;
use crate::motion::swept_bounds;

/// Writes [`WorldBounds`] from each entity's shape and [`Pose`]: tight for static
/// entities, swept (see `motion`) for moving ones.
pub fn compute_bounds(world: &mut hecs::World, t0: f32, t1: f32) {
    for (shape, pose, bounds) in world.query_mut::<(&Shape, &Pose, &mut WorldBounds)>() {
        bounds.0 = shape.local_bounds().map(|local| match &pose.0 {
            Placement::Static {
                world_from_object, ..
            } => transform_aabb(world_from_object, &local),
            Placement::Moving { base, motion } => swept_bounds(&local, base, motion, t0, t1),
        });
    }
}
