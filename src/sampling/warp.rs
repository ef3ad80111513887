//! Warps from the unit square to other domains.

use crate::math::{Vec2, Vec3A, orthonormal_basis, sin_cos, sin_cos_quarter};
use crate::simd::F32Lanes;
use std::f32::consts::{FRAC_PI_4, TAU};

/// Maps `[0,1)²` to the unit disk preserving stratification (Shirley and Chiu's concentric
/// mapping, 1997).
#[inline]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    concentric_disk_lanes(u.x, u.y).into()
}

/// [`concentric_disk`] of the points `(x, y)`, per lane.
#[inline(always)]
pub fn concentric_disk_lanes<F: F32Lanes>(x: F, y: F) -> (F, F) {
    let (one, zero) = (F::splat(1.0), F::splat(0.0));
    let (ox, oy) = (F::splat(2.0) * x - one, F::splat(2.0) * y - one);
    // Wedge |y| ≤ |x|: θ = π/4 · y/x; otherwise θ = π/2 − φ with φ = π/4 · x/y, and
    // (cos θ, sin θ) = (sin φ, cos φ). Written as selects: the wedge is a coin flip per
    // sample, which a branch would mispredict half the time.
    let x_major = ox.abs().gt(oy.abs());
    let r = F::select(x_major, ox, oy);
    let other = F::select(x_major, oy, ox);
    let (s, c) = sin_cos_quarter(F::splat(FRAC_PI_4) * (other / r));
    let (a, b) = (F::select(x_major, c, s), F::select(x_major, s, c));
    let centre = r.eq(zero);
    (
        F::select(centre, zero, r * a),
        F::select(centre, zero, r * b),
    )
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

#[cfg(test)]
mod tests {
    use super::concentric_disk_lanes;
    use glam::Vec4;

    /// The disk at four lanes equals the disk at width 1, lane by lane: the centre (r = 0),
    /// the square's corners and edges, the wedge diagonals, and random points.
    #[test]
    fn disk_lanes_equal_width_1() {
        let edges = [
            0.0f32,
            0.25,
            0.5,
            0.75,
            1.0 - f32::EPSILON / 2.0,
            0.5 + f32::EPSILON,
        ];
        let mut points: Vec<(f32, f32)> = edges
            .iter()
            .flat_map(|&x| edges.iter().map(move |&y| (x, y)))
            .collect();
        let mut s = 1u32;
        points.extend((0..40_000).map(|_| {
            s = crate::sampling::sampler::hash(s);
            let x = (s >> 8) as f32 / (1u32 << 24) as f32;
            s = crate::sampling::sampler::hash(s);
            (x, (s >> 8) as f32 / (1u32 << 24) as f32)
        }));
        for p in points.chunks_exact(4) {
            let x = Vec4::from_array(std::array::from_fn(|k| p[k].0));
            let y = Vec4::from_array(std::array::from_fn(|k| p[k].1));
            let (dx, dy) = concentric_disk_lanes(x, y);
            for (k, &(px, py)) in p.iter().enumerate() {
                let (ex, ey) = concentric_disk_lanes(px, py);
                assert_eq!(
                    [dx[k].to_bits(), dy[k].to_bits()],
                    [ex.to_bits(), ey.to_bits()]
                );
            }
        }
    }
}
