//! Motion: how an entity's transform changes with time, and the bounds it sweeps over a
//! shutter interval.
//!
//! [`transform_at`] is the one pure function that says where an entity is at time `t`.
//! The bounds system uses it to sweep bounds and the renderer uses it per ray, so the BVH
//! and the intersection code cannot disagree.
//!
//! Swept bounds (limits documented here and in the README):
//! - no rotation: the union of the world bounds at shutter open and close. This is exact
//!   for linear motion, since every intermediate box is a translate between the two.
//! - rotation of at most [`MAX_STEP_ANGLE`] × [`MAX_STEPS`]: the union of the bounds at
//!   evenly spaced sub-steps, padded by `R (1 - cos(Δ/2))`, the most a point at distance `R`
//!   from the pivot can stray from the chord between two sub-steps `Δ` radians apart.
//!   Conservative, and tight to within that pad.
//! - faster spins: the union of the object's bounding sphere about its pivot at open and
//!   close, which contains every orientation.

use crate::math::{Aabb, Quat, Vec3, Vec3A, transform_aabb};
use crate::transform::Transform;

/// Linear and angular velocity of an entity, in scene units and radians per second.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    /// Velocity of the entity's origin.
    pub velocity: Vec3,
    /// Rotation axis times rate (radians per second), in world space, about the entity's origin.
    pub angular_velocity: Vec3,
}

impl Motion {
    /// True when the motion changes nothing.
    pub fn is_static(&self) -> bool {
        self.velocity == Vec3::ZERO && self.angular_velocity == Vec3::ZERO
    }
}

/// Largest angle between two sub-steps of the swept-bounds computation (radians).
pub const MAX_STEP_ANGLE: f32 = std::f32::consts::PI / 16.0;
/// Most sub-steps before falling back to the bounding sphere.
pub const MAX_STEPS: u32 = 32;

/// The transform of an entity with authored transform `base` and `motion` at time `t`
/// (seconds from scene time zero, where the entity is at `base`).
#[inline]
pub fn transform_at(base: &Transform, motion: &Motion, t: f32) -> Transform {
    Transform {
        translation: base.translation + motion.velocity * t,
        rotation: (Quat::from_scaled_axis(motion.angular_velocity * t) * base.rotation).normalize(),
        scale: base.scale,
    }
}

/// World-space bounds of an object with object-space bounds `local` swept over `[t0, t1]`.
pub fn swept_bounds(local: &Aabb, base: &Transform, motion: &Motion, t0: f32, t1: f32) -> Aabb {
    let at = |t: f32| transform_aabb(&transform_at(base, motion, t).world_from_object(), local);
    let angle = motion.angular_velocity.length() * (t1 - t0).abs();
    if angle == 0.0 {
        return at(t0).union(&at(t1));
    }
    // Radius of the object about its pivot (the entity origin), in world units.
    let radius = crate::math::aabb_corners(local)
        .iter()
        .map(|c| (*c * Vec3A::from(base.scale)).length())
        .fold(0.0f32, f32::max);
    let steps = (angle / MAX_STEP_ANGLE).ceil() as u32;
    if steps > MAX_STEPS {
        let sphere = |t: f32| {
            let c = Vec3A::from(transform_at(base, motion, t).translation);
            Aabb::new(c - radius, c + radius)
        };
        return sphere(t0).union(&sphere(t1));
    }
    let mut b = at(t0);
    for i in 1..=steps {
        let t = t0 + (t1 - t0) * (i as f32 / steps as f32);
        b = b.union(&at(t));
    }
    let step = angle / steps as f32;
    let pad = radius * (1.0 - (0.5 * step).cos()) * 1.001 + 1e-6 * radius;
    Aabb::new(b.min - pad, b.max + pad)
}
