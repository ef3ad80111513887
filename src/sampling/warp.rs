//! Warps from the unit square to other domains.

use super::lanes::Points4;
use crate::math::{Vec2, Vec3A, orthonormal_basis, sin_cos, sin_cos_quarter, sin_cos_quarter4};
use glam::Vec4;
use std::f32::consts::{FRAC_PI_4, TAU};

/// Maps `[0,1)²` to the unit disk preserving stratification (Shirley and Chiu's concentric
/// mapping, 1997).
#[inline]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    // Wedge |y| ≤ |x|: θ = π/4 · y/x; otherwise θ = π/2 − φ with φ = π/4 · x/y, and
    // (cos θ, sin θ) = (sin φ, cos φ). Written as selects: the wedge is a coin flip per
    // sample, which a branch would mispredict half the time.
    let x_major = o.x.abs() > o.y.abs();
    let (r, other) = if x_major { (o.x, o.y) } else { (o.y, o.x) };
    let (s, c) = sin_cos_quarter(FRAC_PI_4 * (other / r));
    let (a, b) = if x_major { (c, s) } else { (s, c) };
    if r == 0.0 {
        return Vec2::ZERO;
    }
    Vec2::new(r * a, r * b)
}

/// [`concentric_disk`] of four points (lanes as points), the same values bit for bit.
#[inline]
pub fn concentric_disk4(u: Points4) -> Points4 {
    let ox = Vec4::splat(2.0) * u.x - Vec4::ONE;
    let oy = Vec4::splat(2.0) * u.y - Vec4::ONE;
    let x_major = ox.abs().cmpgt(oy.abs());
    let r = Vec4::select(x_major, ox, oy);
    let other = Vec4::select(x_major, oy, ox);
    let (s, c) = sin_cos_quarter4(Vec4::splat(FRAC_PI_4) * (other / r));
    let a = Vec4::select(x_major, c, s);
    let b = Vec4::select(x_major, s, c);
    let zero = r.cmpeq(Vec4::ZERO);
    Points4 {
        x: Vec4::select(zero, Vec4::ZERO, r * a),
        y: Vec4::select(zero, Vec4::ZERO, r * b),
    }
}

/// A microfacet normal around the unit normal `n`, distributed as the GGX (Trowbridge–
/// Reitz) distribution of width `alpha` weighted by the cosine (`D(m) cos θm`), from `u`
/// in `[0,1)²` (Walter et al., "Microfacet Models for Refraction", 2007).
#[inline]
pub fn ggx_normal(n: Vec3A, alpha: f32, u: Vec2) -> Vec3A {
    let tan2 = alpha * alpha * u.x / (1.0 - u.x).max(1e-7);
    let cos_t = 1.0 / (1.0 + tan2).sqrt();
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = TAU * u.y;
    let (t, b) = orthonormal_basis(n);
    let (sin_p, cos_p) = sin_cos(phi);
    (t * (sin_t * cos_p) + b * (sin_t * sin_p) + n * cos_t).normalize()
}
