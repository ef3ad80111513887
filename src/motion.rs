//! Motion: how an entity's transform changes with time, and the bounds it sweeps over a
//! shutter interval.
//!
//! An entity moves by constant linear and angular velocity and/or keyframe tracks for
//! translation, rotation (quaternion slerp) and scale. [`transform_at`] is the one pure
//! function that says where an entity is at time `t`: the bounds system uses it to sweep
//! bounds and the renderer uses it per ray, so the BVH and the intersection code cannot
//! disagree, and objects blur along their real path (arcs for rotation), not a smear
//! between two poses.
//!
//! Swept bounds (limits documented here and in docs/ARCHITECTURE.md):
//! - translation only, at constant velocity: the union of the world bounds at shutter
//!   open and close. Exact, since every intermediate box is a translate between the two.
//! - constant angular velocity, sweeping at most [`MAX_STEP_ANGLE`] × [`MAX_STEPS`]: the
//!   union of the bounds at evenly spaced sub-steps, padded by `R (1 - cos(Δ/2))`, the
//!   most a point at distance `R` from the pivot strays from the chord between two
//!   sub-steps `Δ` radians apart. Conservative, and tight to within that pad.
//! - faster spins: the union of the object's bounding sphere about its pivot at open and
//!   close, which contains every orientation.
//! - keyframe tracks: the union at [`MAX_STEPS`] sub-steps, padded by half the largest
//!   distance a corner of the object's box moves between two sub-steps. This holds for any
//!   path no more than √2 times longer than its chord within one sub-step (1/32 of the
//!   shutter), i.e. anything short of a sharp turn inside a sub-step.

use std::sync::Arc;

use crate::math::{Aabb, Affine3A, Mat3A, Quat, Vec3, Vec3A, aabb_corners, transform_aabb};
use crate::transform::Transform;

/// How a track interpolates between keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// Piecewise linear (slerp for rotations).
    #[default]
    Linear,
    /// Smooth: cubic Hermite through the keys with Catmull-Rom tangents (zero at the end
    /// keys); for rotations, slerp with an ease-in/ease-out parameter per segment.
    Smooth,
    /// Each key's value holds until the next key (glTF's STEP, Blender's Constant).
    Step,
    /// Cubic Hermite with authored tangents, [`Track::tangents`] (glTF's CUBICSPLINE);
    /// rotations interpolate the quaternion's components and normalise.
    CubicSpline,
}

/// Keyframes of one channel, sorted by strictly increasing time (seconds). Before the
/// first key and after the last the value holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Track<T> {
    /// `(time, value)` pairs.
    pub keys: Vec<(f32, T)>,
    /// Interpolation between keys.
    pub interpolation: Interpolation,
    /// For [`Interpolation::CubicSpline`], each key's in- and out-tangent (value per
    /// second); empty otherwise.
    pub tangents: Vec<(T, T)>,
}

impl<T: Copy> Track<T> {
    /// A track of `keys` interpolated by `interpolation` (not `CubicSpline`, which needs
    /// tangents).
    pub fn new(keys: Vec<(f32, T)>, interpolation: Interpolation) -> Track<T> {
        Track {
            keys,
            interpolation,
            tangents: Vec::new(),
        }
    }

    /// The segment containing `t`: `(i, s)` with `keys[i].0 <= t < keys[i + 1].0` and
    /// `s` in `[0, 1)`, or the held end key.
    #[inline]
    fn locate(&self, t: f32) -> Result<(usize, f32), T> {
        let k = &self.keys;
        // Negated so that a NaN time also holds the first key.
        let after_first = t > k[0].0;
        if !after_first {
            return Err(k[0].1);
        }
        let last = k.len() - 1;
        if t >= k[last].0 {
            return Err(k[last].1);
        }
        let i = k.partition_point(|(kt, _)| *kt <= t) - 1;
        Ok((i, (t - k[i].0) / (k[i + 1].0 - k[i].0)))
    }
}

impl Track<Vec3> {
    /// The value at time `t`.
    #[inline]
    pub fn eval(&self, t: f32) -> Vec3 {
        let (i, s) = match self.locate(t) {
            Ok(seg) => seg,
            Err(held) => return held,
        };
        let k = &self.keys;
        let (t0, p0) = k[i];
        let (t1, p1) = k[i + 1];
        match self.interpolation {
            Interpolation::Linear => p0.lerp(p1, s),
            Interpolation::Step => p0,
            Interpolation::CubicSpline => {
                let dt = t1 - t0;
                let (m0, m1) = (self.tangents[i].1 * dt, self.tangents[i + 1].0 * dt);
                hermite(p0, m0, p1, m1, s)
            }
            Interpolation::Smooth => {
                // Catmull-Rom tangents for non-uniform key times; zero at the ends.
                let tangent = |j: usize| -> Vec3 {
                    if j == 0 || j == k.len() - 1 {
                        Vec3::ZERO
                    } else {
                        (k[j + 1].1 - k[j - 1].1) / (k[j + 1].0 - k[j - 1].0)
                    }
                };
                let dt = t1 - t0;
                hermite(p0, tangent(i) * dt, p1, tangent(i + 1) * dt, s)
            }
        }
    }
}

/// The cubic Hermite curve from `p0` (tangent `m0`) to `p1` (tangent `m1`) at `s` in
/// `[0, 1]`, tangents per unit of `s` (glTF's spline formula).
#[inline]
fn hermite<T>(p0: T, m0: T, p1: T, m1: T, s: f32) -> T
where
    T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    let (s2, s3) = (s * s, s * s * s);
    p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
        + m0 * (s3 - 2.0 * s2 + s)
        + p1 * (-2.0 * s3 + 3.0 * s2)
        + m1 * (s3 - s2)
}

impl Track<Quat> {
    /// The orientation at time `t`.
    #[inline]
    pub fn eval(&self, t: f32) -> Quat {
        let (i, s) = match self.locate(t) {
            Ok(seg) => seg,
            Err(held) => return held,
        };
        let (q0, q1) = (self.keys[i].1, self.keys[i + 1].1);
        let s = match self.interpolation {
            Interpolation::Linear => s,
            Interpolation::Smooth => s * s * (3.0 - 2.0 * s),
            Interpolation::Step => return q0,
            Interpolation::CubicSpline => {
                let dt = self.keys[i + 1].0 - self.keys[i].0;
                let (m0, m1) = (self.tangents[i].1 * dt, self.tangents[i + 1].0 * dt);
                let q = hermite(q0, m0, q1, m1, s);
                // A curve through the origin (opposed tangents) falls back to the key.
                return if q.length_squared() > 1e-12 {
                    q.normalize()
                } else {
                    q0
                };
            }
        };
        q0.slerp(q1, s)
    }
}

/// How an entity moves: constant velocities plus optional keyframe tracks. Small and
/// cheap to copy (the tracks are shared), so it is a component of its own that systems
/// may rewrite every frame without allocating.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Motion {
    /// Velocity of the entity's origin (scene units per second), from its authored
    /// translation at time 0: the origin is at `translation + velocity · t`.
    pub velocity: Vec3,
    /// Rotation axis times rate (radians per second), in world space, about the entity's origin.
    pub angular_velocity: Vec3,
    /// Keyframe tracks, shared by every copy.
    pub keys: Option<Arc<Keys>>,
}

/// Keyframe tracks of a motion; each replaces the authored value it names.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Keys {
    /// Keyed translation.
    pub translation: Option<Track<Vec3>>,
    /// Keyed rotation.
    pub rotation: Option<Track<Quat>>,
    /// Keyed scale.
    pub scale: Option<Track<Vec3>>,
}

impl Motion {
    /// A motion at constant `velocity`.
    pub fn linear(velocity: Vec3) -> Motion {
        Motion {
            velocity,
            ..Motion::default()
        }
    }

    /// True when the motion changes nothing.
    pub fn is_static(&self) -> bool {
        self.velocity == Vec3::ZERO && self.angular_velocity == Vec3::ZERO && !self.has_tracks()
    }

    /// True when any keyframe track is present.
    pub fn has_tracks(&self) -> bool {
        self.keys
            .as_ref()
            .is_some_and(|k| k.translation.is_some() || k.rotation.is_some() || k.scale.is_some())
    }
}

/// Largest angle between two sub-steps of the swept-bounds computation (radians).
pub const MAX_STEP_ANGLE: f32 = std::f32::consts::PI / 16.0;
/// Most sub-steps before falling back to the bounding sphere (and the number of sub-steps
/// for keyframed motion).
pub const MAX_STEPS: u32 = 32;

/// The transform at time `t` (seconds) of an entity with authored transform `base` (where
/// constant velocities start from at time 0) and `motion`.
#[inline]
pub fn transform_at(base: &Transform, motion: &Motion, t: f32) -> Transform {
    parts_at(
        base,
        motion.velocity,
        motion.angular_velocity,
        motion.keys.as_deref(),
        t,
    )
}

/// [`transform_at`] of a motion given by its parts.
#[inline]
fn parts_at(
    base: &Transform,
    velocity: Vec3,
    angular_velocity: Vec3,
    keys: Option<&Keys>,
    t: f32,
) -> Transform {
    let Some(keys) = keys else {
        return velocity_at(base, velocity, angular_velocity, t);
    };
    let translation = match &keys.translation {
        Some(track) => track.eval(t),
        None => base.translation,
    } + velocity * t;
    let rotation = match &keys.rotation {
        Some(track) => track.eval(t),
        None => base.rotation,
    };
    let rotation = if angular_velocity == Vec3::ZERO {
        rotation
    } else {
        (Quat::from_scaled_axis(angular_velocity * t) * rotation).normalize()
    };
    let scale = match &keys.scale {
        Some(track) => track.eval(t),
        None => base.scale,
    };
    Transform {
        translation,
        rotation,
        scale,
    }
}

/// [`transform_at`] of a motion without keys.
#[inline]
fn velocity_at(base: &Transform, velocity: Vec3, angular_velocity: Vec3, t: f32) -> Transform {
    let rotation = if angular_velocity == Vec3::ZERO {
        base.rotation
    } else {
        (Quat::from_scaled_axis(angular_velocity * t) * base.rotation).normalize()
    };
    Transform {
        translation: base.translation + velocity * t,
        rotation,
        scale: base.scale,
    }
}

/// World-space bounds of an object with object-space bounds `local` swept over `[t0, t1]`.
pub fn swept_bounds(local: &Aabb, base: &Transform, motion: &Motion, t0: f32, t1: f32) -> Aabb {
    let at = |t: f32| transform_aabb(&transform_at(base, motion, t).world_from_object(), local);
    let span = (t1 - t0).abs();
    if motion.has_tracks() {
        let steps = MAX_STEPS;
        let corners = aabb_corners(local);
        let mut b = Aabb::empty();
        let mut prev: Option<[Vec3A; 8]> = None;
        let mut chord = 0.0f32;
        for i in 0..=steps {
            let t = t0 + (t1 - t0) * (i as f32 / steps as f32);
            let xf = transform_at(base, motion, t).world_from_object();
            let pts = corners.map(|c| xf.transform_point3a(c));
            if let Some(p) = prev {
                for (a, c) in p.iter().zip(pts.iter()) {
                    chord = chord.max(a.distance(*c));
                }
            }
            b = b.union(&transform_aabb(&xf, local));
            prev = Some(pts);
        }
        let pad = 0.5 * chord;
        return Aabb::new(b.min - pad, b.max + pad);
    }
    let angle = motion.angular_velocity.length() * span;
    if angle == 0.0 {
        // Only the translation moves: one matrix, the same bits as two.
        let m0 = transform_at(base, motion, t0).world_from_object();
        let m1 = Affine3A {
            translation: transform_at(base, motion, t1).translation.into(),
            ..m0
        };
        return transform_aabb(&m0, local).union(&transform_aabb(&m1, local));
    }
    // Radius of the object about its pivot (the entity origin), in world units.
    let radius = aabb_corners(local)
        .iter()
        // In three lanes (see `Transform::object_from_world`: a widened `scale` may carry
        // memory garbage in its fourth lane, whose square can be denormal and slow).
        .map(|c| (Vec3::from(*c) * base.scale).length())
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

/// The inverse of `m` given one over its matrix's determinant: glam's
/// `Affine3A::inverse`, operation for operation (so the same bits), less its division.
#[inline(always)]
fn inverse_by(m: &Affine3A, inv_det: f32) -> Affine3A {
    let a = &m.matrix3;
    let inv = Vec3A::splat(inv_det);
    let tmp0 = a.y_axis.cross(a.z_axis);
    let tmp1 = a.z_axis.cross(a.x_axis);
    let tmp2 = a.x_axis.cross(a.y_axis);
    let matrix3 = Mat3A::from_cols(tmp0 * inv, tmp1 * inv, tmp2 * inv).transpose();
    Affine3A {
        matrix3,
        translation: -(matrix3 * m.translation),
    }
}

/// World-space bounds of an object with object-space bounds `local` at `placement` over
/// `[t0, t1]`: [`swept_bounds`] in its own (parent's) space, then those bounds swept by
/// the parent's placement, and so on up the chain. Conservative whenever each link is
/// (a point's path lies in the child's swept box at every time, and the parent's sweep
/// of that box holds its image at every time).
pub fn swept_world_bounds(placement: &Placement, local: &Aabb, t0: f32, t1: f32) -> Aabb {
    match placement {
        Placement::Static {
            object_from_world, ..
        } => transform_aabb(&object_from_world.inverse(), local),
        Placement::Moving { .. } => {
            let (base, motion) = placement.parts().expect("a moving placement");
            swept_bounds(local, &base, &motion, t0, t1)
        }
        Placement::Child(c) => {
            let b = swept_bounds(local, &c.base, &c.motion, t0, t1);
            swept_world_bounds(&c.parent, &b, t0, t1)
        }
    }
}

/// Where an instance is at a given time.
#[derive(Clone, Debug)]
pub enum Placement {
    /// Does not move during the frame's shutter: its world → object matrix precomputed,
    /// the one rays need (object → world, needed once per hit, is its inverse). Made by
    /// [`Placement::fixed`] or [`Placement::fixed_matrix`] (outside the crate only so).
    #[non_exhaustive]
    Static {
        /// World → object.
        object_from_world: Affine3A,
        /// One over its matrix's determinant, so that its inverse (object → world, per
        /// hit) needs no division: made only by [`Placement::fixed_matrix`].
        inv_det: f32,
    },
    /// Moves during the shutter, in world space: its authored transform (at time 0) and
    /// its motion, field by field, evaluated per ray with [`transform_at`]. Inline, not
    /// as a `Transform` and a `Motion`, because the tag then fits in the transform's
    /// padding: 80 bytes instead of 96, a sixth of a million moving spheres' instances.
    Moving {
        /// Authored orientation.
        rotation: Quat,
        /// Authored translation.
        translation: Vec3,
        /// Authored scale.
        scale: Vec3,
        /// [`Motion::velocity`].
        velocity: Vec3,
        /// [`Motion::angular_velocity`].
        angular_velocity: Vec3,
        /// [`Motion::keys`].
        keys: Option<Arc<Keys>>,
    },
    /// Placed relative to a parent (moving during the shutter, or under a parent that
    /// does): its transform and motion in the parent's space, composed with the
    /// parent's placement at the same time.
    Child(Arc<Child>),
}

/// A placement relative to a parent ([`Placement::Child`]).
#[derive(Clone, Debug)]
pub struct Child {
    /// Transform in the parent's space (at time 0, or at the shutter's open if it does
    /// not move itself).
    pub base: Transform,
    /// Motion in the parent's space.
    pub motion: Motion,
    /// Where the parent is over the shutter.
    pub parent: Arc<Placement>,
}

impl Placement {
    /// A placement that does not move.
    pub fn fixed(t: &Transform) -> Placement {
        Placement::fixed_matrix(t.object_from_world())
    }

    /// A placement that does not move, by its world → object matrix.
    pub fn fixed_matrix(object_from_world: Affine3A) -> Placement {
        let m = &object_from_world.matrix3;
        Placement::Static {
            object_from_world,
            // As glam's inverse divides, for the same bits.
            inv_det: 1.0 / m.x_axis.dot(m.y_axis.cross(m.z_axis)),
        }
    }

    /// Where an entity with authored transform `base` and `motion` is over the shutter
    /// `[t0, t1]`, relative to `parent` if it has one: static (matrices precomputed,
    /// composed with a static parent's) when nothing along the chain moves during the
    /// shutter, moving otherwise.
    pub fn of(
        base: &Transform,
        motion: Option<&Motion>,
        t0: f32,
        t1: f32,
        parent: Option<&Arc<Placement>>,
    ) -> Placement {
        let moves = motion.is_some_and(|m| !m.is_static()) && t1 > t0;
        let at_open = match motion {
            Some(m) if !moves => transform_at(base, m, t0),
            _ => *base,
        };
        if let (
            false,
            Some(Placement::Static {
                object_from_world, ..
            }),
        ) = (moves, parent.map(|p| &**p))
        {
            return Placement::fixed_matrix(at_open.object_from_world() * *object_from_world);
        }
        match (moves, parent) {
            (false, None) => Placement::fixed(&at_open),
            (true, None) => Placement::moving(base, motion.unwrap_or(&Motion::default())),
            (moves, Some(p)) => Placement::Child(Arc::new(Child {
                base: at_open,
                motion: match motion {
                    Some(m) if moves => m.clone(),
                    _ => Motion::default(),
                },
                parent: p.clone(),
            })),
        }
    }

    /// An entity with authored transform `base` moving by `motion`, in world space.
    pub fn moving(base: &Transform, motion: &Motion) -> Placement {
        Placement::Moving {
            rotation: base.rotation,
            translation: base.translation,
            scale: base.scale,
            velocity: motion.velocity,
            angular_velocity: motion.angular_velocity,
            keys: motion.keys.clone(),
        }
    }

    /// The authored transform and motion of a [`Placement::Moving`].
    pub fn parts(&self) -> Option<(Transform, Motion)> {
        match self {
            Placement::Moving {
                rotation,
                translation,
                scale,
                velocity,
                angular_velocity,
                keys,
            } => Some((
                Transform {
                    translation: *translation,
                    rotation: *rotation,
                    scale: *scale,
                },
                Motion {
                    velocity: *velocity,
                    angular_velocity: *angular_velocity,
                    keys: keys.clone(),
                },
            )),
            _ => None,
        }
    }

    /// The transform at `time` of a [`Placement::Moving`] ([`transform_at`] of its
    /// parts, without copying its keys); the identity for other placements, which
    /// do not call it.
    #[inline(always)]
    fn moving_at(&self, time: f32) -> Transform {
        match self {
            &Placement::Moving {
                rotation,
                translation,
                scale,
                velocity,
                angular_velocity,
                ref keys,
            } => {
                let base = Transform {
                    translation,
                    rotation,
                    scale,
                };
                parts_at(&base, velocity, angular_velocity, keys.as_deref(), time)
            }
            _ => Transform::IDENTITY,
        }
    }

    /// World → object at `time`.
    #[inline(always)]
    pub fn object_from_world(&self, time: f32) -> Affine3A {
        match self {
            Placement::Static {
                object_from_world, ..
            } => *object_from_world,
            Placement::Moving { .. } => self.moving_at(time).object_from_world(),
            Placement::Child(_) => self.object_from_world_composed(time),
        }
    }

    /// World → object at `time` of a placement under a parent (out of line, as
    /// [`Placement::matrices_composed`]).
    #[inline(never)]
    fn object_from_world_composed(&self, time: f32) -> Affine3A {
        match self {
            Placement::Static {
                object_from_world, ..
            } => *object_from_world,
            Placement::Moving { .. } => self.object_from_world(time),
            Placement::Child(c) => {
                let ofw = transform_at(&c.base, &c.motion, time).object_from_world();
                ofw * c.parent.object_from_world_composed(time)
            }
        }
    }

    /// (world → object, object → world) at `time` of a placement under a parent: the
    /// child's transform composed with the parent's (out of line, so the common cases
    /// above stay small where they are inlined into intersection code).
    #[inline(never)]
    fn matrices_composed(&self, time: f32) -> (Affine3A, Affine3A) {
        match self {
            Placement::Static {
                object_from_world,
                inv_det,
            } => (*object_from_world, inverse_by(object_from_world, *inv_det)),
            Placement::Moving { .. } => self.matrices(time),
            Placement::Child(c) => {
                let t = transform_at(&c.base, &c.motion, time);
                let (ofw, wfo) = (t.object_from_world(), t.world_from_object());
                let (p_ofw, p_wfo) = c.parent.matrices_composed(time);
                (ofw * p_ofw, p_wfo * wfo)
            }
        }
    }

    /// Object → world at `time`.
    #[inline]
    pub fn world_from_object(&self, time: f32) -> Affine3A {
        self.matrices(time).1
    }

    /// Whether the placement changes during the shutter.
    pub fn is_moving(&self) -> bool {
        !matches!(self, Placement::Static { .. })
    }

    /// (world → object, object → world) at `time`.
    #[inline]
    pub fn matrices(&self, time: f32) -> (Affine3A, Affine3A) {
        match self {
            Placement::Static {
                object_from_world,
                inv_det,
            } => (*object_from_world, inverse_by(object_from_world, *inv_det)),
            Placement::Moving { .. } => {
                let t = self.moving_at(time);
                (t.object_from_world(), t.world_from_object())
            }
            Placement::Child(_) => self.matrices_composed(time),
        }
    }
}
