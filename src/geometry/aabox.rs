//! Axis-aligned box in object space, by the slab method (Kay and Kajiya, 1986).

use super::{LocalHit, LocalSurface};
use crate::math::{Vec2, Vec3A};

/// Nearest hit in `(0, t_max)` with the box `[min, max]`: the entry point from outside, or
/// the exit point for a ray starting inside. `sub` is the face: axis * 2 + (1 if max side).
#[inline]
pub fn intersect(o: Vec3A, d: Vec3A, min: Vec3A, max: Vec3A, t_max: f32) -> Option<LocalHit> {
    let inv = d.recip();
    let t_lo = (min - o) * inv;
    let t_hi = (max - o) * inv;
    let t_near3 = t_lo.min(t_hi);
    let t_far3 = t_lo.max(t_hi);
    // NaN (0 * inf for a ray in a slab's plane) must not widen the interval: max/min skip NaN.
    let t_near = t_near3.max_element();
    let t_far = t_far3.min_element();
    if t_near > t_far || t_far <= 0.0 {
        return None;
    }
    let (t, candidates) = if t_near > 0.0 {
        (t_near, t_near3)
    } else {
        (t_far, t_far3)
    };
    if t >= t_max {
        return None;
    }
    let axis = if candidates.x == t {
        0
    } else if candidates.y == t {
        1
    } else {
        2
    };
    let max_side = if t_near > 0.0 {
        d[axis] < 0.0
    } else {
        d[axis] > 0.0
    };
    Some(LocalHit {
        t,
        b1: 0.0,
        b2: 0.0,
        sub: axis as u32 * 2 + max_side as u32,
    })
}

/// Surface at a hit: outward face normal; `uv` are the two in-face coordinates (object
/// units) measured from the face's lower corner.
#[inline]
pub fn surface(o: Vec3A, d: Vec3A, min: Vec3A, max: Vec3A, hit: &LocalHit) -> LocalSurface {
    let axis = (hit.sub / 2) as usize;
    let max_side = hit.sub % 2 == 1;
    let mut p = (o + d * hit.t).clamp(min, max);
    p[axis] = if max_side { max[axis] } else { min[axis] };
    let mut n = Vec3A::ZERO;
    n[axis] = if max_side { 1.0 } else { -1.0 };
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    let (mut dpdu, mut dpdv) = (Vec3A::ZERO, Vec3A::ZERO);
    dpdu[a] = 1.0;
    dpdv[b] = 1.0;
    LocalSurface {
        p,
        n_geom: n,
        n_shading: n,
        uv: Vec2::new(p[a] - min[a], p[b] - min[b]),
        dpdu,
        dpdv,
    }
}
