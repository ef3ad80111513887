//! Lights: where light comes from and how much arrives at a point.
//!
//! Units are radiometric and the diffuse BRDF is `albedo / π`, so emitters seen directly,
//! area lights and ambient light agree: a white surface under a uniform sky of radiance
//! `L` has radiance `L`, and a surface is never brighter than a light it reflects.
//! Area lights are sampled by area (rectangles) or by the cone they subtend (spheres);
//! the caller averages `samples` stratified shadow rays (Cook et al. 1984).

use std::f32::consts::TAU;

use crate::math::{Vec2, Vec3A, orthonormal_basis, sin_cos};

/// A light source (closed set).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// Point light of radiant `intensity` (W/sr per channel); falls off as 1/r².
    Point {
        /// World position.
        position: Vec3A,
        /// Radiant intensity per channel.
        intensity: Vec3A,
    },
    /// A point light limited to a cone about `direction`: full within `cos_inner`,
    /// fading (smoothstep in the cosine) to nothing at `cos_outer`.
    Spot {
        /// World position.
        position: Vec3A,
        /// Unit axis of the cone.
        direction: Vec3A,
        /// Radiant intensity per channel along the axis.
        intensity: Vec3A,
        /// Cosine of the cone's edge half-angle.
        cos_outer: f32,
        /// Cosine of the half-angle of full strength (>= `cos_outer`).
        cos_inner: f32,
    },
    /// Light from infinitely far away, arriving along `direction`.
    Directional {
        /// Unit direction the light travels in.
        direction: Vec3A,
        /// Irradiance per channel on a surface facing the light.
        irradiance: Vec3A,
    },
    /// A one-sided rectangle emitting `radiance` from its front (along `normal`).
    Rect {
        /// One corner.
        corner: Vec3A,
        /// First edge vector.
        edge_u: Vec3A,
        /// Second edge vector.
        edge_v: Vec3A,
        /// Unit normal of the emitting side.
        normal: Vec3A,
        /// Emitted radiance times the area (precomputed: used by every sample).
        radiance_area: Vec3A,
        /// Emitted radiance.
        radiance: Vec3A,
        /// Shadow rays per shading point.
        samples: u32,
    },
    /// A sphere emitting `radiance` from its surface.
    Sphere {
        /// Centre.
        center: Vec3A,
        /// Radius.
        radius: f32,
        /// Emitted radiance.
        radiance: Vec3A,
        /// Shadow rays per shading point.
        samples: u32,
    },
}

/// Light from a point of radiant intensity `intensity` at `position`, arriving at `p`.
#[inline]
fn point_sample(position: Vec3A, intensity: Vec3A, p: Vec3A) -> LightSample {
    let to = position - p;
    let d2 = to.length_squared().max(1e-12);
    let distance = d2.sqrt();
    LightSample {
        wi: to / distance,
        distance,
        irradiance: intensity / d2,
        pdf: f32::INFINITY,
    }
}

/// A spot light's strength at cosine `c` from its axis: 1 within `cos_inner`, 0 beyond
/// `cos_outer`, a smoothstep between (pbrt-v4's falloff).
#[inline]
pub fn spot_falloff(c: f32, cos_outer: f32, cos_inner: f32) -> f32 {
    if c >= cos_inner {
        1.0
    } else if c <= cos_outer {
        0.0
    } else {
        let s = (c - cos_outer) / (cos_inner - cos_outer);
        s * s * (3.0 - 2.0 * s)
    }
}

/// Light arriving at a point from one light sample.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the point towards the light.
    pub wi: Vec3A,
    /// Distance to the sampled point on the light (infinite for directional lights).
    pub distance: f32,
    /// Irradiance estimate on a surface facing `wi` (before the receiver's cosine and
    /// visibility): exact for point and directional lights, unbiased for area lights.
    pub irradiance: Vec3A,
    /// Probability density of drawing `wi`, per unit solid angle (infinite for point and
    /// directional lights): the radiance arriving is `irradiance * pdf`.
    pub pdf: f32,
}

const NONE: LightSample = LightSample {
    wi: Vec3A::Y,
    distance: 0.0,
    irradiance: Vec3A::ZERO,
    pdf: 0.0,
};

/// A light of a frame: fixed in the world, or carried by a moving entity and placed at
/// each ray's time.
#[derive(Clone, Debug)]
pub struct PlacedLight {
    /// The light in world space (`placement` `None`), or in its entity's object space.
    pub light: Light,
    /// Where the entity carrying it is during the shutter, when it moves.
    pub placement: Option<crate::motion::Placement>,
}

impl PlacedLight {
    /// A light that does not move.
    pub fn fixed(light: Light) -> PlacedLight {
        PlacedLight {
            light,
            placement: None,
        }
    }

    /// The light in world space at time `t` (out of line: the shading loop stays small
    /// for the common fixed lights).
    #[inline(never)]
    pub fn at(&self, t: f32) -> Light {
        match &self.placement {
            None => self.light,
            Some(p) => self.light.transformed(&p.world_from_object(t)),
        }
    }
}

impl Light {
    /// The light taken into the space `m` maps to: positions and corners as points,
    /// directions and edges as vectors (a rectangle's area, and so its power, follows the
    /// scale); a sphere's radius grows by the largest axis scale.
    pub fn transformed(&self, m: &crate::math::Affine3A) -> Light {
        match *self {
            Light::Point {
                position,
                intensity,
            } => Light::Point {
                position: m.transform_point3a(position),
                intensity,
            },
            Light::Spot {
                position,
                direction,
                intensity,
                cos_outer,
                cos_inner,
            } => Light::Spot {
                position: m.transform_point3a(position),
                direction: m.transform_vector3a(direction).normalize_or(direction),
                intensity,
                cos_outer,
                cos_inner,
            },
            Light::Directional {
                direction,
                irradiance,
            } => Light::Directional {
                direction: m.transform_vector3a(direction).normalize_or(direction),
                irradiance,
            },
            Light::Rect {
                corner,
                edge_u,
                edge_v,
                radiance,
                samples,
                ..
            } => {
                let (u, v) = (m.transform_vector3a(edge_u), m.transform_vector3a(edge_v));
                let n = u.cross(v);
                Light::Rect {
                    corner: m.transform_point3a(corner),
                    edge_u: u,
                    edge_v: v,
                    normal: n.normalize_or(Vec3A::Y),
                    radiance_area: radiance * n.length(),
                    radiance,
                    samples,
                }
            }
            Light::Sphere {
                center,
                radius,
                radiance,
                samples,
            } => {
                let scale = m
                    .matrix3
                    .x_axis
                    .length()
                    .max(m.matrix3.y_axis.length())
                    .max(m.matrix3.z_axis.length());
                Light::Sphere {
                    center: m.transform_point3a(center),
                    radius: radius * scale,
                    radiance,
                    samples,
                }
            }
        }
    }

    /// True for lights with extent (sampled with random numbers).
    #[inline]
    pub fn is_area(&self) -> bool {
        matches!(self, Light::Rect { .. } | Light::Sphere { .. })
    }

    /// Shadow rays to trace per shading point.
    #[inline]
    pub fn samples(&self) -> u32 {
        match self {
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. } => 1,
            Light::Rect { samples, .. } | Light::Sphere { samples, .. } => *samples,
        }
    }

    /// A quad (corners in order) such that every point this light's samples can reach
    /// from `p` lies in the pyramid from `p` over it: the rectangle itself, or for a
    /// sphere the square through its centre that circumscribes the cone it subtends.
    /// `None` for lights without extent, or when `p` is inside a sphere light.
    #[inline]
    pub fn beam_base(&self, p: Vec3A) -> Option<[Vec3A; 4]> {
        match *self {
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. } => None,
            Light::Rect {
                corner,
                edge_u,
                edge_v,
                ..
            } => Some([
                corner,
                corner + edge_u,
                corner + edge_u + edge_v,
                corner + edge_v,
            ]),
            Light::Sphere { center, radius, .. } => {
                // Sampled points lie on the near cap, inside the cone and short of the
                // plane through the centre; enlarge a little for rounding.
                let to = center - p;
                let dc2 = to.length_squared();
                let r2 = radius * radius;
                if dc2 <= r2 * 1.0001 {
                    return None;
                }
                let half = 1.001 * radius * (dc2 / (dc2 - r2)).sqrt();
                let (t, b) = orthonormal_basis(to / dc2.sqrt());
                let (t, b) = (t * half, b * half);
                Some([
                    center - t - b,
                    center + t - b,
                    center + t + b,
                    center - t + b,
                ])
            }
        }
    }

    /// Light arriving at `p` through the sample `u` in `[0,1)²` (ignored by point and
    /// directional lights).
    #[inline]
    pub fn sample(&self, p: Vec3A, u: Vec2) -> LightSample {
        match *self {
            Light::Point {
                position,
                intensity,
            } => point_sample(position, intensity, p),
            Light::Spot {
                position,
                direction,
                intensity,
                cos_outer,
                cos_inner,
            } => {
                let mut ls = point_sample(position, intensity, p);
                ls.irradiance *= spot_falloff(-ls.wi.dot(direction), cos_outer, cos_inner);
                ls
            }
            Light::Directional {
                direction,
                irradiance,
            } => LightSample {
                wi: -direction,
                distance: f32::INFINITY,
                irradiance,
                pdf: f32::INFINITY,
            },
            Light::Rect {
                corner,
                edge_u,
                edge_v,
                normal,
                radiance_area,
                ..
            } => {
                let q = corner + edge_u * u.x + edge_v * u.y;
                let to = q - p;
                let d2 = to.length_squared();
                if d2 <= 0.0 {
                    return NONE;
                }
                let distance = d2.sqrt();
                let wi = to / distance;
                let cos_light = -normal.dot(wi);
                if cos_light <= 0.0 {
                    return NONE;
                }
                LightSample {
                    wi,
                    distance,
                    irradiance: radiance_area * (cos_light / d2),
                    pdf: d2 / (cos_light * edge_u.cross(edge_v).length()),
                }
            }
            Light::Sphere {
                center,
                radius,
                radiance,
                ..
            } => {
                // Uniform sampling of the cone of directions the sphere subtends.
                let to = center - p;
                let dc2 = to.length_squared();
                let r2 = radius * radius;
                if dc2 <= r2 {
                    return NONE;
                }
                let dc = dc2.sqrt();
                let axis = to / dc;
                // 1 - cos θmax without cancellation for small, distant spheres (pbrt-v4).
                let sin2_max = r2 / dc2;
                let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
                let one_minus_cos_max = sin2_max / (1.0 + cos_max);
                let one_minus_cos_t = u.x * one_minus_cos_max;
                let cos_t = 1.0 - one_minus_cos_t;
                let sin_t = (one_minus_cos_t * (2.0 - one_minus_cos_t)).max(0.0).sqrt();
                let phi = TAU * u.y;
                let (t, b) = orthonormal_basis(axis);
                let (sin_p, cos_p) = sin_cos(phi);
                let wi = (t * (sin_t * cos_p) + b * (sin_t * sin_p) + axis * cos_t).normalize();
                // Distance to the near side of the sphere along wi.
                let disc = (r2 - dc2 * sin_t * sin_t).max(0.0);
                let distance = dc * cos_t - disc.sqrt();
                let solid_angle = TAU * one_minus_cos_max;
                LightSample {
                    wi,
                    distance,
                    irradiance: radiance * solid_angle,
                    pdf: 1.0 / solid_angle,
                }
            }
        }
    }

    /// The density (per unit solid angle) with which [`Light::sample`] from `p` draws the
    /// direction towards `q`, a point on the light's surface; 0 for lights without extent
    /// and for directions it never draws.
    pub fn pdf_towards(&self, p: Vec3A, q: Vec3A) -> f32 {
        match *self {
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. } => 0.0,
            Light::Rect {
                edge_u,
                edge_v,
                normal,
                ..
            } => {
                let to = q - p;
                let d2 = to.length_squared();
                let cos_light = -normal.dot(to) / d2.sqrt();
                let area = edge_u.cross(edge_v).length();
                if cos_light > 0.0 && area > 0.0 {
                    d2 / (cos_light * area)
                } else {
                    0.0
                }
            }
            Light::Sphere { center, radius, .. } => {
                let dc2 = (center - p).length_squared();
                let r2 = radius * radius;
                if dc2 <= r2 {
                    return 0.0;
                }
                let sin2_max = r2 / dc2;
                let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
                1.0 / (TAU * (sin2_max / (1.0 + cos_max)))
            }
        }
    }
}
