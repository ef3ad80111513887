//! The animate system: each entity's placement over the shutter interval `[t0, t1]`.

use super::components::{Pose, SharedMotion, Transform};
use crate::motion::Placement;
use crate::motion::transform_at;

/// Writes [`Pose`] for every entity. An entity that does not move during the shutter
/// (no motion, zero velocities, or a closed shutter `t0 == t1`) gets a static placement
/// with precomputed matrices, so it costs nothing extra per ray.
pub fn animate(world: &mut hecs::World, t0: f32, t1: f32) {
    for (base, motion, pose) in world.query_mut::<(&Transform, Option<&SharedMotion>, &mut Pose)>()
    {
        pose.0 = match motion {
            Some(m) if !m.is_static() && t1 > t0 => Placement::Moving {
                base: *base,
                motion: m.clone(),
            },
            Some(m) => Placement::fixed(&transform_at(base, m, t0)),
            None => Placement::fixed(base),
        };
    }
}
