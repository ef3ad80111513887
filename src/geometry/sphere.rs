//! Sphere of radius `r` centred on the object-space origin: `x·x - r² = 0`.

use super::{LocalHit, LocalSurface};
use crate::math::dot4;
use crate::math::{Vec2, Vec3A};
use glam::Vec4;
use std::f32::consts::{PI, TAU};

/// Nearest hit in `(0, t_max)` of the ray `o + t d` with the sphere, if any.
///
/// Solves `(d·d) t² + 2 (o·d) t + (o·o - r²) = 0` in a numerically careful form: the
/// discriminant is computed from the distance between the centre and the ray's closest
/// point (no cancellation for far-away origins) and the roots without subtracting nearly
/// equal numbers (pbrt-v4, §6.8.1).
#[inline]
pub fn intersect(o: Vec3A, d: Vec3A, radius: f32, t_max: f32) -> Option<LocalHit> {
    let [t0, t1] = roots(o, d, radius)?;
    let t = if t0 > 0.0 { t0 } else { t1 };
    (t > 0.0 && t < t_max).then_some(LocalHit {
        t,
        ..Default::default()
    })
}

/// Both roots of the ray `o + t d` with the sphere, nearer first (`None` for a ray that
/// misses). [`intersect`] keeps the nearer one in front.
#[inline]
pub fn roots(o: Vec3A, d: Vec3A, radius: f32) -> Option<[f32; 2]> {
    let a = d.length_squared();
    let b_half = o.dot(d);
    let c = o.length_squared() - radius * radius;
    // |o - (o·d / d·d) d|², the squared distance from the centre to the line.
    let perp = o - d * (b_half / a);
    let disc = a * (radius * radius - perp.length_squared());
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let q = if b_half < 0.0 {
        -b_half + root
    } else {
        -b_half - root
    };
    let (t0, t1) = (q / a, c / q);
    Some(if t0 > t1 { [t1, t0] } else { [t0, t1] })
}

/// [`intersect`] for four rays in SoA form (lanes as rays), the same operations per lane:
/// the hit distances and the lanes (bit k for ray k) that hit in `(0, t_max)`.
#[inline(always)]
pub fn intersect4(o: [Vec4; 3], d: [Vec4; 3], radius: f32, t_max: Vec4) -> (Vec4, u32) {
    let a = dot4(d, d);
    let b_half = dot4(o, d);
    let r2 = Vec4::splat(radius * radius);
    let c = dot4(o, o) - r2;
    let k = b_half / a;
    let perp = [o[0] - d[0] * k, o[1] - d[1] * k, o[2] - d[2] * k];
    let disc = a * (r2 - dot4(perp, perp));
    let root = disc.sqrt();
    let q = Vec4::select(b_half.cmplt(Vec4::ZERO), -b_half + root, -b_half - root);
    let (t0, t1) = (q / a, c / q);
    let swap = t0.cmpgt(t1);
    let (lo, hi) = (Vec4::select(swap, t1, t0), Vec4::select(swap, t0, t1));
    let t = Vec4::select(lo.cmpgt(Vec4::ZERO), lo, hi);
    let hit = !disc.cmplt(Vec4::ZERO) & t.cmpgt(Vec4::ZERO) & t.cmplt(t_max);
    (t, hit.bitmask())
}

/// Surface at a hit: the point is projected back onto the sphere, the normal points
/// outward and `uv = (φ / 2π, 1 - θ / π)`: `φ` around +Y from +X towards -Z (so `u` runs
/// left to right seen from outside, like an equirectangular map) and `θ` from the north
/// pole (+Y), so `v` runs from 0 at the south pole to 1 at the north pole (images are
/// upright). Without `detail` the uv and its derivatives are left at zero.
#[inline]
pub fn surface(o: Vec3A, d: Vec3A, radius: f32, hit: &LocalHit, detail: bool) -> LocalSurface {
    let p = o + d * hit.t;
    let n = p.normalize_or(Vec3A::Y);
    let p = n * radius;
    if !detail {
        // No texture or bump reads them: skip the trigonometry.
        return LocalSurface {
            p,
            n_geom: n,
            n_shading: n,
            uv: Vec2::ZERO,
            dpdu: Vec3A::ZERO,
            dpdv: Vec3A::ZERO,
            tangent: glam::Vec4::ZERO,
        };
    }
    // p = r (sinθ cosφ, cosθ, sinθ sinφ) with u = φ / 2π, v = θ / π.
    let sin_t = (n.x * n.x + n.z * n.z).sqrt();
    let (dpdu, dpdv) = if sin_t > 1e-6 {
        // p = r (sinθ cosφ, cosθ, -sinθ sinφ), u = φ / 2π, v = 1 - θ / π.
        let dp_dtheta = Vec3A::new(n.y * n.x / sin_t, -sin_t, n.y * n.z / sin_t) * radius;
        (Vec3A::new(p.z, 0.0, -p.x) * TAU, -dp_dtheta * PI)
    } else {
        crate::math::orthonormal_basis(n)
    };
    LocalSurface {
        p,
        n_geom: n,
        n_shading: n,
        uv: uv(n),
        dpdu,
        dpdv,
        tangent: glam::Vec4::ZERO,
    }
}

/// Spherical texture coordinates of the unit direction `n` from the centre.
#[inline]
pub fn uv(n: Vec3A) -> Vec2 {
    let mut phi = (-n.z).atan2(n.x);
    if phi < 0.0 {
        phi += TAU;
    }
    Vec2::new(phi / TAU, 1.0 - n.y.clamp(-1.0, 1.0).acos() / PI)
}
