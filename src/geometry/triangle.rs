//! Triangles: the Möller–Trumbore test (Möller and Trumbore, 1997), double-sided.

use super::{LocalHit, LocalSurface};
use crate::math::{Vec2, Vec3A};

/// Hit in `(0, t_max)` with triangle `(v0, v1, v2)`; `b1`, `b2` are the barycentrics of
/// `v1` and `v2`.
#[inline(always)]
pub fn intersect(
    o: Vec3A,
    d: Vec3A,
    v0: Vec3A,
    v1: Vec3A,
    v2: Vec3A,
    t_max: f32,
) -> Option<LocalHit> {
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let pvec = d.cross(e2);
    let det = e1.dot(pvec);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let tvec = o - v0;
    let b1 = tvec.dot(pvec) * inv;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let qvec = tvec.cross(e1);
    let b2 = d.dot(qvec) * inv;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = e2.dot(qvec) * inv;
    (t > 0.0 && t < t_max).then_some(LocalHit { t, b1, b2, sub: 0 })
}

/// Distance-only test of the same triangle (infinity on a miss): the hot path of mesh
/// traversal, branch-free (after obvhs and Embree's Möller–Trumbore); barycentrics are
/// recomputed once for the nearest triangle with [`barycentrics`].
#[inline(always)]
pub fn intersect_t(o: Vec3A, d: Vec3A, v0: Vec3A, v1: Vec3A, v2: Vec3A, t_max: f32) -> f32 {
    let e1 = v0 - v1;
    let e2 = v2 - v0;
    let n = e1.cross(e2);
    let c = v0 - o;
    let r = d.cross(c);
    let inv_det = 1.0 / n.dot(d);
    let u = r.dot(e2) * inv_det;
    let v = r.dot(e1) * inv_det;
    let w = 1.0 - u - v;
    // All three barycentrics non-negative: their sign bits are all clear.
    let inside = (u.to_bits() | v.to_bits() | w.to_bits()) & 0x8000_0000 == 0;
    let t = n.dot(c) * inv_det;
    if inside && inv_det.is_finite() && t > 0.0 && t < t_max {
        t
    } else {
        f32::INFINITY
    }
}

/// Barycentrics `(b1, b2)` of `v1` and `v2` where the line `o + t d` meets the plane of
/// the triangle (no range checks: for a hit already found).
#[inline]
pub fn barycentrics(o: Vec3A, d: Vec3A, v0: Vec3A, v1: Vec3A, v2: Vec3A) -> (f32, f32) {
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let pvec = d.cross(e2);
    let inv = 1.0 / e1.dot(pvec);
    let tvec = o - v0;
    let qvec = tvec.cross(e1);
    (tvec.dot(pvec) * inv, d.dot(qvec) * inv)
}

/// Geometric normal of `(v0, v1, v2)` (unit; counter-clockwise front), or `None` when the
/// triangle is degenerate (zero area or non-finite).
pub fn normal(v0: Vec3A, v1: Vec3A, v2: Vec3A) -> Option<Vec3A> {
    let n = (v1 - v0).cross(v2 - v0);
    let len = n.length();
    (len > 0.0 && len.is_finite()).then(|| n / len)
}

/// Surface at a hit: the point is interpolated from the vertices (more precise than
/// `o + t d`); default `uv` are the barycentrics.
#[inline]
pub fn surface(v: &[Vec3A; 3], hit: &LocalHit) -> LocalSurface {
    let b0 = 1.0 - hit.b1 - hit.b2;
    let p = v[0] * b0 + v[1] * hit.b1 + v[2] * hit.b2;
    let n = normal(v[0], v[1], v[2]).unwrap_or(Vec3A::Y);
    LocalSurface {
        p,
        n_geom: n,
        n_shading: n,
        uv: Vec2::new(hit.b1, hit.b2),
        dpdu: v[1] - v[0],
        dpdv: v[2] - v[0],
        tangent: glam::Vec4::ZERO,
    }
}
