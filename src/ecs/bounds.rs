//! The bounds system: world-space bounds of each entity swept over the shutter.

use super::components::{Motion, Pose, Shape, Transform, WorldBounds};
use crate::math::{Aabb, MAX_WORLD, Vec3A, transform_aabb};
use crate::motion::{swept_bounds, swept_world_bounds, transform_at};

/// Writes [`WorldBounds`] from each entity's shape and placement (its [`Pose`] where it
/// has one, else its transform and motion): tight for static entities, swept (see
/// `motion`) for moving ones. Returns the first entity whose bounds leave the working
/// range (`|x| <= MAX_WORLD`, NaN included), if any.
pub fn compute_bounds(world: &mut hecs::World, t0: f32, t1: f32) -> Option<hecs::Entity> {
    type Q<'a> = (
        &'a Shape,
        &'a Transform,
        Option<&'a Motion>,
        Option<&'a Pose>,
        &'a mut WorldBounds,
    );
    let outside = super::par_batches(
        world.query_mut::<Q>(),
        |(shape, base, motion, pose, bounds)| {
            if pose.is_none()
                && let Some(b) = sphere_bounds(shape, base, motion, t0, t1)
            {
                bounds.0 = b;
                return !in_range(&b);
            }
            let Some(local) = shape.local_bounds() else {
                *bounds = WorldBounds::UNKNOWN;
                return false;
            };
            bounds.0 = match (pose, motion) {
                (Some(pose), _) => swept_world_bounds(&pose.0, &local, t0, t1),
                // As `Placement::of` places an entity without a parent.
                (None, Some(m)) if !m.is_static() && t1 > t0 => {
                    swept_bounds(&local, base, m, t0, t1)
                }
                (None, Some(m)) => {
                    transform_aabb(&transform_at(base, m, t0).world_from_object(), &local)
                }
                (None, None) => transform_aabb(&base.world_from_object(), &local),
            };
            !in_range(&bounds.0)
        },
    );
    if !outside {
        return None;
    }
    // Rare: a second pass finds which (in entity order, so the message is stable).
    let mut found: Vec<_> = world
        .query_mut::<(hecs::Entity, &Shape, &WorldBounds)>()
        .into_iter()
        .filter(|(_, s, b)| s.local_bounds().is_some() && !in_range(&b.0))
        .map(|(e, _, _)| e)
        .collect();
    found.sort_by_key(|e| e.id());
    found.first().copied()
}

/// The swept bounds of a sphere under a uniform scale moving without keyframes, placed
/// by its own transform: its centre moves in a straight line and rotation leaves it in
/// place, so the boxes around its two end positions bound it exactly (tighter than
/// rotating its box, and a tenth of the work). `None` for anything else.
#[inline]
fn sphere_bounds(
    shape: &Shape,
    base: &Transform,
    motion: Option<&Motion>,
    t0: f32,
    t1: f32,
) -> Option<Aabb> {
    let Shape::Sphere { radius } = shape else {
        return None;
    };
    let s = base.scale.abs();
    if s.x != s.y || s.x != s.z || motion.is_some_and(|m| m.keys.is_some()) {
        return None;
    }
    let r = Vec3A::splat(radius * s.x);
    let centre = Vec3A::from(base.translation);
    let Some(v) = motion.map(|m| Vec3A::from(m.velocity)) else {
        return Some(Aabb::new(centre - r, centre + r));
    };
    let (a, b) = (centre + v * t0, centre + v * t1);
    Some(Aabb::new(a.min(b) - r, a.max(b) + r))
}

/// Whether a box lies within the working range (false for NaN).
fn in_range(b: &Aabb) -> bool {
    let lim = Vec3A::splat(MAX_WORLD);
    b.min.cmpge(-lim).all() && b.max.cmple(lim).all()
}
