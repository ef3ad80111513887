//! Infinite plane `n·x = 0` through the object-space origin.

use super::{LocalHit, LocalSurface};
use crate::math::dot4;
use crate::math::{Affine3A, Vec2, Vec3A, orthonormal_basis};
use glam::Vec4;

/// Hit in `(0, t_max)` with the plane of unit normal `n`; none if the ray is parallel.
#[inline]
pub fn intersect(o: Vec3A, d: Vec3A, n: Vec3A, t_max: f32) -> Option<LocalHit> {
    let denom = n.dot(d);
    if denom == 0.0 {
        return None;
    }
    let t = -n.dot(o) / denom;
    (t > 0.0 && t < t_max).then_some(LocalHit {
        t,
        ..Default::default()
    })
}

/// [`intersect`] for a plane that does not move, in world space: `eq` holds the plane's
/// world equation `w·x + k = 0` as `(w, k)` (see [`world_equation`]), so the ray needs no
/// transform.
#[inline(always)]
pub fn intersect_world(eq: Vec4, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit> {
    let w = Vec3A::from_vec4(eq);
    let denom = w.dot(d);
    if denom == 0.0 {
        return None;
    }
    let t = -(w.dot(o) + eq.w) / denom;
    (t > 0.0 && t < t_max).then_some(LocalHit {
        t,
        ..Default::default()
    })
}

/// [`intersect_world`] for four rays in SoA form, the same operations per lane: the hit
/// distances and the lanes (bit k for ray k) that hit before their `t_max`.
#[inline(always)]
pub fn intersect_world4(eq: Vec4, o: [Vec4; 3], d: [Vec4; 3], t_max: Vec4) -> (Vec4, u32) {
    let w = [Vec4::splat(eq.x), Vec4::splat(eq.y), Vec4::splat(eq.z)];
    let denom = dot4(w, d);
    let t = -(dot4(w, o) + Vec4::splat(eq.w)) / denom;
    let hit = denom.cmpne(Vec4::ZERO) & t.cmpgt(Vec4::ZERO) & t.cmplt(t_max);
    (t, hit.bitmask())
}

/// The world equation `(w, k)`, `w·x + k = 0`, of the plane of unit object normal `n`
/// placed by `object_from_world` (`w` is not normalised: distances along a ray come out
/// the same as in object space).
pub fn world_equation(object_from_world: &Affine3A, n: Vec3A) -> Vec4 {
    let w = object_from_world.matrix3.transpose() * n;
    w.extend(n.dot(object_from_world.translation))
}

/// Surface at a hit. The point is projected onto the plane; `uv` are its coordinates in
/// the plane's tangent frame (object units), so a checker of size 1 has unit squares.
#[inline]
pub fn surface(o: Vec3A, d: Vec3A, n: Vec3A, hit: &LocalHit) -> LocalSurface {
    surface_in(o, d, n, orthonormal_basis(n), hit)
}

/// [`surface`] with the plane's tangent frame `(t, b)` ([`orthonormal_basis`] of `n`)
/// given, for planes that keep theirs.
#[inline]
pub fn surface_in(
    o: Vec3A,
    d: Vec3A,
    n: Vec3A,
    (t, b): (Vec3A, Vec3A),
    hit: &LocalHit,
) -> LocalSurface {
    let p = o + d * hit.t;
    let p = p - n * n.dot(p);
    LocalSurface {
        p,
        n_geom: n,
        n_shading: n,
        uv: Vec2::new(p.dot(t), p.dot(b)),
        dpdu: t,
        dpdv: b,
        tangent: glam::Vec4::ZERO,
    }
}
