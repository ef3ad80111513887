//! Warps from the unit square to other domains.

use crate::math::Vec2;
use std::f32::consts::FRAC_PI_4;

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
    Vec2::new(r * theta.cos(), r * theta.sin())
}
