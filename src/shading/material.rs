//! Whitted-style materials: Lambertian diffuse (albedo / π) + normalised Blinn–Phong
//! specular, mirror reflection (optionally rough), transparency with Fresnel-weighted
//! refraction (optionally frosted), emission.

use super::Texture;
use super::noise::{fbm, gradient};
use super::texture::ImageMap;
use crate::math::{Mat3A, Vec2, Vec3A};

/// A perturbation of the shading normal (the geometry, and so silhouettes, are unchanged).
#[derive(Clone, Debug, PartialEq)]
pub enum Bump {
    /// Height from fBm noise, a solid function of the object-space point: `fbm(p · scale) /
    /// scale`, so `strength` sets the slope independently of the bump size.
    Noise {
        /// Features per object unit.
        scale: f32,
        /// Octaves of detail.
        octaves: u32,
        /// Slope multiplier.
        strength: f32,
    },
    /// Height from an image's brightness (linear data), by central differences in uv.
    Height {
        /// The height image.
        map: ImageMap,
        /// Slope multiplier.
        strength: f32,
    },
    /// Tangent-space normal map: RGB = (x, y, z) * 0.5 + 0.5 along (tangent, bitangent, normal).
    Normal {
        /// The normal image.
        map: ImageMap,
        /// Scales the tangential components (1 = as authored).
        strength: f32,
    },
}

/// The local frame of a surface point needed to bump it.
#[derive(Clone, Copy, Debug)]
pub struct BumpFrame {
    /// Unit shading normal (facing the viewer).
    pub n: Vec3A,
    /// World derivative along u.
    pub dpdu: Vec3A,
    /// World derivative along v.
    pub dpdv: Vec3A,
    /// An authored world tangent with its handedness in `w` (±1), or zero.
    pub tangent: glam::Vec4,
    /// Texture coordinates.
    pub uv: Vec2,
    /// Object-space point.
    pub p_object: Vec3A,
    /// Object-to-world transform for gradients (inverse transpose).
    pub normal_to_world: Mat3A,
}

impl Bump {
    /// The perturbed unit shading normal.
    pub fn apply(&self, f: &BumpFrame) -> Vec3A {
        let n = f.n;
        // Unit tangent and bitangent in the tangent plane, right-handed with n, with the
        // bitangent on the side of dp/dv.
        // An authored tangent (glTF's: bitangent = n × t × w) wins over dp/du.
        let authored = f.tangent.w != 0.0;
        let along = if authored {
            Vec3A::from(f.tangent.truncate())
        } else {
            f.dpdu
        };
        let mut t = along - n * n.dot(along);
        if t.length_squared() < 1e-20 {
            t = crate::math::orthonormal_basis(n).0;
        }
        let t = t.normalize();
        let mut b = n.cross(t);
        if authored {
            b *= f.tangent.w.signum();
        } else if b.dot(f.dpdv) < 0.0 {
            b = -b;
        }
        let bumped = match self {
            Bump::Noise {
                scale,
                octaves,
                strength,
            } => {
                // Height fbm(p · scale) / scale: bumps keep their slope (set by `strength`)
                // whatever their size.
                let h = |q: Vec3A| fbm(q * *scale, *octaves) / *scale;
                let g = f.normal_to_world * gradient(h, f.p_object, 0.25 / scale.max(1e-6));
                let g = g - n * n.dot(g);
                n - g * *strength
            }
            Bump::Height { map, strength } => {
                let (w, h) = (map.image.width as f32, map.image.height as f32);
                let (du, dv) = (
                    0.5 / (w * map.scale.x.abs().max(1e-6)),
                    0.5 / (h * map.scale.y.abs().max(1e-6)),
                );
                let height = |uv: Vec2| {
                    let c = map.sample(uv);
                    (c.x + c.y + c.z) / 3.0
                };
                let dhdu = (height(f.uv + Vec2::new(du, 0.0)) - height(f.uv - Vec2::new(du, 0.0)))
                    / (2.0 * du);
                let dhdv = (height(f.uv + Vec2::new(0.0, dv)) - height(f.uv - Vec2::new(0.0, dv)))
                    / (2.0 * dv);
                // Slopes per uv unit, converted to per world unit along each tangent.
                let su = dhdu / f.dpdu.length().max(1e-12);
                let sv = dhdv / f.dpdv.length().max(1e-12);
                n - (t * su + b * sv) * *strength
            }
            Bump::Normal { map, strength } => {
                let c = map.sample(f.uv) * 2.0 - Vec3A::ONE;
                t * (c.x * strength) + b * (c.y * strength) + n * c.z.max(1e-3)
            }
        };
        bumped.normalize_or(n)
    }
}

/// Largest specular coefficient and diffuse (or texture) colour component a material
/// takes: a real surface reflects at most 1, and with bright lights larger values
/// overflow shading's arithmetic. The loader refuses larger values, and keyed values
/// that overshoot their keys are clamped to it.
pub const MAX_COEFFICIENT: f32 = 1000.0;

/// A material, referenced by index from instances.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Diffuse reflectance (albedo).
    pub diffuse: Texture,
    /// Multiplies `specular` (e.g. a grey-scale image); `None` = 1.
    pub specular_map: Option<Texture>,
    /// Multiplies `mirror`; `None` = 1.
    pub mirror_map: Option<Texture>,
    /// Multiplies `emission` (a glowing sign, a screen); `None` = 1.
    pub emission_map: Option<Texture>,
    /// Shading-normal perturbation.
    pub bump: Option<Bump>,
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
    /// Colour of transmitted light per interface crossed (refraction and shadow rays).
    pub tint: Vec3A,
    /// Whether shadow rays pass a transparent surface (attenuated by its transmission)
    /// instead of stopping at it.
    pub filters_shadows: bool,
    /// Width of the reflection and refraction lobes: 0 is a perfect mirror / clear
    /// glass; GGX with `alpha = roughness²` otherwise.
    pub roughness: f32,
    /// Emitted radiance.
    pub emission: Vec3A,
    /// Whether the back side of a surface emits too (area lights emit from the front only).
    pub emit_back: bool,
    /// For the visible surface of an area light, that light's index: it never blocks its
    /// own shadow rays (they stop just short of it), so beam queries skip it.
    pub light: Option<u32>,
}

impl Material {
    /// What shadow rays crossing this material's surface keep, if they pass it at all:
    /// transparent materials that filter shadows.
    pub fn shadow_filter(&self) -> Option<crate::accel::ShadowFilter> {
        (self.filters_shadows && self.transparency > 0.0).then(|| crate::accel::ShadowFilter {
            tint: self.tint * self.transparency,
            // Fresnel as for light arriving from the outside (see `ShadowFilter`).
            eta: self.ior.max(1.0 / self.ior),
        })
    }

    /// True if a texture of this material is filtered over the pixel's footprint
    /// (checkers and images; see [`Texture::eval_over`]).
    pub fn filters_textures(&self) -> bool {
        let filtered = |t: &Texture| matches!(t, Texture::Checker { .. } | Texture::Image(_));
        filtered(&self.diffuse)
            || self.specular_map.as_ref().is_some_and(filtered)
            || self.mirror_map.as_ref().is_some_and(filtered)
            || self.emission_map.as_ref().is_some_and(filtered)
    }

    /// True unless the material neither reflects nor refracts (no mirror, no mirror map,
    /// no transparency): then its points spawn no secondary rays.
    #[inline]
    pub fn may_spawn_rays(&self) -> bool {
        self.mirror_map.is_some() || self.mirror.max_element() > 0.0 || self.transparency > 0.0
    }

    /// True if shading reads texture coordinates or their derivatives (a texture other
    /// than a constant, or a bump map).
    #[inline]
    pub fn reads_uv(&self) -> bool {
        let textured = |t: &Texture| !matches!(t, Texture::Constant(_));
        textured(&self.diffuse)
            || self.specular_map.as_ref().is_some_and(textured)
            || self.mirror_map.as_ref().is_some_and(textured)
            || self.emission_map.as_ref().is_some_and(textured)
            || self.bump.is_some()
    }
}

impl Default for Material {
    fn default() -> Self {
        Material {
            diffuse: Texture::Constant(Vec3A::splat(0.8)),
            specular_map: None,
            mirror_map: None,
            emission_map: None,
            bump: None,
            specular: 0.0,
            shininess: 32.0,
            mirror: Vec3A::ZERO,
            transparency: 0.0,
            ior: 1.5,
            tint: Vec3A::ONE,
            filters_shadows: true,
            roughness: 0.0,
            emission: Vec3A::ZERO,
            emit_back: true,
            light: None,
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
