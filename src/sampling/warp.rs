//! Warps from the unit square to other domains.

use crate::math::{Vec2, Vec3A, orthonormal_basis, sin_cos};
use std::f32::consts::{FRAC_PI_4, TAU};

/// Maps `[0,1)²` to the unit disk preserving stratification (Shirley and Chiu's concentric
/// mapping, 1997).
#[inline]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, 2.0 * FRAC_PI_4 - FRAC_PI_4 * (o.x / o.y))
    };
    let (sin, cos) = sin_cos(theta);
    Vec2::new(r * cos, r * sin)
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
