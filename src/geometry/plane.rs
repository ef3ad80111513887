//! Infinite plane `n·x = 0` through the object-space origin.

use super::{LocalHit, LocalSurface};
use crate::math::{Vec2, Vec3A, orthonormal_basis};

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

/// Surface at a hit. The point is projected onto the plane; `uv` are its coordinates in
/// the plane's tangent frame (object units), so a checker of size 1 has unit squares.
#[inline]
pub fn surface(o: Vec3A, d: Vec3A, n: Vec3A, hit: &LocalHit) -> LocalSurface {
    let p = o + d * hit.t;
    let p = p - n * n.dot(p);
    let (t, b) = orthonormal_basis(n);
    LocalSurface {
        p,
        n_geom: n,
        n_shading: n,
        uv: Vec2::new(p.dot(t), p.dot(b)),
        dpdu: t,
        dpdv: b,
    }
}
