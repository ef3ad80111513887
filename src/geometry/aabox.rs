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
    // A ray parallel to a slab with its origin exactly on the slab's plane gives
    // 0 * inf = NaN: treat that axis as unbounded, explicitly (SIMD min/max do not skip NaN).
    let nan = t_lo.is_nan_mask() | t_hi.is_nan_mask();
    let t_near3 = Vec3A::select(nan, Vec3A::NEG_INFINITY, t_lo.min(t_hi));
    let t_far3 = Vec3A::select(nan, Vec3A::INFINITY, t_lo.max(t_hi));
    let t_near = t_near3.max_element();
    let t_far = t_far3.min_element();
    // Written so that a NaN (from a NaN ray) counts as a miss.
    let overlap = t_near <= t_far && t_far > 0.0;
    if !overlap {
        return None;
    }
    let (t, candidates) = if t_near > 0.0 {
        (t_near, t_near3)
    } else {
        (t_far, t_far3)
    };
    let in_range = t < t_max;
    if !in_range {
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

/// Where the line `o + t d` enters and leaves the box, each with the axis of the face
/// crossed (`None` for a line that misses).
#[inline]
pub fn crossings(o: Vec3A, d: Vec3A, min: Vec3A, max: Vec3A) -> Option<[(f32, usize); 2]> {
    let inv = d.recip();
    let t_lo = (min - o) * inv;
    let t_hi = (max - o) * inv;
    let nan = t_lo.is_nan_mask() | t_hi.is_nan_mask();
    let near3 = Vec3A::select(nan, Vec3A::NEG_INFINITY, t_lo.min(t_hi));
    let far3 = Vec3A::select(nan, Vec3A::INFINITY, t_lo.max(t_hi));
    let (near, far) = (near3.max_element(), far3.min_element());
    if near.is_nan() || far.is_nan() || near > far {
        return None;
    }
    let axis = |v: Vec3A, t: f32| {
        if v.x == t {
            0
        } else if v.y == t {
            1
        } else {
            2
        }
    };
    Some([(near, axis(near3, near)), (far, axis(far3, far))])
}

/// Surface at a hit: outward face normal; `uv` are in-face coordinates in object units,
/// oriented so that `u × v` is the outward normal and `v` points up (+Y) on side faces.
#[inline]
pub fn surface(o: Vec3A, d: Vec3A, min: Vec3A, max: Vec3A, hit: &LocalHit) -> LocalSurface {
    let axis = (hit.sub / 2) as usize;
    let max_side = hit.sub % 2 == 1;
    let mut p = (o + d * hit.t).clamp(min, max);
    p[axis] = if max_side { max[axis] } else { min[axis] };
    let mut n = Vec3A::ZERO;
    n[axis] = if max_side { 1.0 } else { -1.0 };
    // Per face: (u direction, v direction) with u × v = outward normal and v = +Y on
    // the side faces, so images stand upright and are not mirrored.
    let (du, dv) = match (axis, max_side) {
        (0, true) => (-Vec3A::Z, Vec3A::Y),
        (0, false) => (Vec3A::Z, Vec3A::Y),
        (1, true) => (Vec3A::X, -Vec3A::Z),
        (1, false) => (Vec3A::X, Vec3A::Z),
        (_, true) => (Vec3A::X, Vec3A::Y),
        (_, false) => (-Vec3A::X, Vec3A::Y),
    };
    // Coordinates from the face's corner where u and v are smallest.
    let corner = Vec3A::select(du.cmplt(Vec3A::ZERO) | dv.cmplt(Vec3A::ZERO), max, min);
    let rel = p - corner;
    LocalSurface {
        p,
        n_geom: n,
        n_shading: n,
        uv: Vec2::new(rel.dot(du), rel.dot(dv)),
        dpdu: du,
        dpdv: dv,
        tangent: glam::Vec4::ZERO,
    }
}
