//! Whitted-style materials: Lambertian diffuse (albedo / π) + normalised Blinn–Phong
//! specular, mirror reflection (optionally rough), transparency with Fresnel-weighted
//! refraction (optionally frosted), emission.

use super::Texture;
use crate::math::Vec3A;

/// A material, referenced by index from instances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Diffuse reflectance (albedo).
    pub diffuse: Texture,
    /// Blinn–Phong specular coefficient.
    pub specular: f32,
    /// Blinn–Phong exponent.
    pub shininess: f32,
    /// Mirror reflectance per channel.
    pub mirror: Vec3A,
    /// Fraction of light transmitted (0 opaque … 1 clear glass).
    pub transparency: f32,
    /// Index of refraction of the inside.
    pub ior: f32,
    /// Width of the reflection and refraction lobes: 0 is a perfect mirror / clear
    /// glass; GGX with `alpha = roughness²` otherwise.
    pub roughness: f32,
    /// Emitted radiance.
    pub emission: Vec3A,
    /// Whether the back side of a surface emits too (area lights emit from the front only).
    pub emit_back: bool,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            diffuse: Texture::Constant(Vec3A::splat(0.8)),
            specular: 0.0,
            shininess: 32.0,
            mirror: Vec3A::ZERO,
            transparency: 0.0,
            ior: 1.5,
            roughness: 0.0,
            emission: Vec3A::ZERO,
            emit_back: true,
        }
    }
}

/// Unpolarised Fresnel reflectance of a dielectric interface for light arriving at
/// `cos_i` (> 0) from a medium into one with relative index `eta = n_t / n_i`.
/// Returns 1 for total internal reflection.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

/// Mirror direction of `wo` (pointing away from the surface) about `n`.
#[inline]
pub fn reflect(wo: Vec3A, n: Vec3A) -> Vec3A {
    2.0 * wo.dot(n) * n - wo
}

/// Refracted direction (Snell's law) of `wo` (unit, pointing away, on the side of `n`)
/// into a medium of relative index `eta = n_t / n_i`, or `None` on total internal reflection.
#[inline]
pub fn refract(wo: Vec3A, n: Vec3A, eta: f32) -> Option<Vec3A> {
    let cos_i = wo.dot(n);
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(-wo / eta + (cos_i / eta - cos_t) * n)
}
