//! Keyed material and light values: tracks over scene time, evaluated once per frame
//! at the shutter midpoint (what Cycles does for everything but transforms; a value
//! that changes within one shutter is rarely what a shot is about, and evaluating once
//! keeps the per-ray work unchanged). Values from smooth curves are kept in range.

use super::material::MAX_COEFFICIENT;
use super::texture::ImageMap;
use super::{Bump, Light, Material, Texture};
use crate::math::{Vec2, Vec3, Vec3A};
use crate::motion::Track;

/// A keyed number (in `x`) at `t`.
fn scalar(t: &Track<Vec3>, time: f32) -> f32 {
    t.eval(time).x
}

/// A keyed colour at `t`, never negative.
fn color(t: &Track<Vec3>, time: f32) -> Vec3A {
    Vec3A::from(t.eval(time)).max(Vec3A::ZERO)
}

/// Tracks on a material's values; each replaces the static value it names.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MaterialKeys {
    /// Diffuse colour (the material's diffuse texture is a constant).
    pub diffuse: Option<Track<Vec3>>,
    /// Mirror reflectance.
    pub mirror: Option<Track<Vec3>>,
    /// Emitted radiance.
    pub emission: Option<Track<Vec3>>,
    /// Blinn–Phong specular coefficient (in `x`).
    pub specular: Option<Track<Vec3>>,
    /// Roughness (in `x`).
    pub roughness: Option<Track<Vec3>>,
    /// Transparency (in `x`).
    pub transparency: Option<Track<Vec3>>,
    /// Index of refraction (in `x`).
    pub ior: Option<Track<Vec3>>,
    /// Offset of every image map (in `x`, `y`).
    pub texture_offset: Option<Track<Vec3>>,
}

impl MaterialKeys {
    /// `m` with its keyed values at scene time `t`.
    pub fn apply(&self, m: &mut Material, t: f32) {
        // Smooth keys may overshoot their values: kept within the ranges the keys were.
        if let Some(k) = &self.diffuse {
            m.diffuse = Texture::Constant(color(k, t).min(Vec3A::splat(MAX_COEFFICIENT)));
        }
        if let Some(k) = &self.mirror {
            m.mirror = color(k, t).min(Vec3A::ONE);
        }
        if let Some(k) = &self.emission {
            m.emission = color(k, t);
        }
        if let Some(k) = &self.specular {
            m.specular = scalar(k, t).clamp(0.0, MAX_COEFFICIENT);
        }
        if let Some(k) = &self.roughness {
            m.roughness = scalar(k, t).clamp(0.0, 1.0);
        }
        if let Some(k) = &self.transparency {
            m.transparency = scalar(k, t).clamp(0.0, 1.0);
        }
        if let Some(k) = &self.ior {
            m.ior = scalar(k, t).max(1e-3);
        }
        if let Some(k) = &self.texture_offset {
            let o = k.eval(t);
            let offset = Vec2::new(o.x, o.y);
            for map in image_maps(m) {
                map.offset = offset;
            }
        }
    }
}

/// Every image a material reads.
pub fn image_maps(m: &mut Material) -> impl Iterator<Item = &mut ImageMap> {
    fn texture(t: Option<&mut Texture>) -> Option<&mut ImageMap> {
        match t {
            Some(Texture::Image(map)) => Some(map),
            _ => None,
        }
    }
    let bump = match &mut m.bump {
        Some(Bump::Height { map, .. } | Bump::Normal { map, .. }) => Some(map),
        _ => None,
    };
    [
        texture(Some(&mut m.diffuse)),
        texture(m.specular_map.as_mut()),
        texture(m.mirror_map.as_mut()),
        texture(m.emission_map.as_mut()),
        bump,
    ]
    .into_iter()
    .flatten()
}

/// Tracks on a light's colour and intensity.
#[derive(Clone, Debug, PartialEq)]
pub struct LightKeys {
    /// Colour; `None` keeps `color`.
    pub color_keys: Option<Track<Vec3>>,
    /// Intensity (in `x`); `None` keeps `intensity`.
    pub intensity_keys: Option<Track<Vec3>>,
    /// The authored colour.
    pub color: Vec3A,
    /// The authored intensity.
    pub intensity: f32,
    /// The material of the light's visible surface (an area light's), whose emission
    /// follows the light's.
    pub surface: Option<u32>,
}

impl LightKeys {
    /// What the light emits at `t` (colour times intensity).
    pub fn emission(&self, t: f32) -> Vec3A {
        let c = self.color_keys.as_ref().map_or(self.color, |k| color(k, t));
        let i = self
            .intensity_keys
            .as_ref()
            .map_or(self.intensity, |k| scalar(k, t).max(0.0));
        // Finite even where a curve overshoots the largest float.
        (c * i).min(Vec3A::splat(f32::MAX))
    }
}

impl Light {
    /// The light emitting `e` (colour times intensity) instead: intensity, irradiance or
    /// radiance by kind.
    pub fn with_emission(self, e: Vec3A) -> Light {
        match self {
            Light::Point { position, .. } => Light::Point {
                position,
                intensity: e,
            },
            Light::Spot {
                position,
                direction,
                cos_outer,
                cos_inner,
                ..
            } => Light::Spot {
                position,
                direction,
                intensity: e,
                cos_outer,
                cos_inner,
            },
            Light::Directional { direction, .. } => Light::Directional {
                direction,
                irradiance: e,
            },
            Light::Rect {
                corner,
                edge_u,
                edge_v,
                normal,
                samples,
                ..
            } => Light::Rect {
                corner,
                edge_u,
                edge_v,
                normal,
                radiance_area: (e * edge_u.cross(edge_v).length()).min(Vec3A::splat(f32::MAX)),
                radiance: e,
                samples,
            },
            Light::Sphere {
                center,
                radius,
                samples,
                ..
            } => Light::Sphere {
                center,
                radius,
                radiance: e,
                samples,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Interpolation;

    fn track(keys: &[(f32, f32)], interpolation: Interpolation) -> Track<Vec3> {
        Track {
            keys: keys
                .iter()
                .map(|&(t, v)| (t, Vec3::new(v, v * 0.5, 0.0)))
                .collect(),
            interpolation,
            tangents: Vec::new(),
        }
    }

    #[test]
    fn material_values_follow_their_keys_and_stay_in_range() {
        let keys = MaterialKeys {
            roughness: Some(track(&[(0.0, 0.0), (1.0, 1.0)], Interpolation::Linear)),
            emission: Some(track(&[(0.0, 2.0), (2.0, 4.0)], Interpolation::Linear)),
            // A smooth curve through 0.9, 1.0, 0.0 overshoots 1 between the first keys.
            transparency: Some(track(
                &[(0.0, 0.9), (1.0, 1.0), (2.0, 0.0)],
                Interpolation::Smooth,
            )),
            ..MaterialKeys::default()
        };
        let mut m = Material::default();
        keys.apply(&mut m, 0.25);
        assert_eq!(m.roughness, 0.25);
        assert_eq!(m.emission, Vec3A::new(2.25, 1.125, 0.0));
        for i in 0..=40 {
            keys.apply(&mut m, i as f32 * 0.05);
            assert!((0.0..=1.0).contains(&m.transparency), "{}", m.transparency);
        }
        keys.apply(&mut m, 1.0);
        assert_eq!(m.transparency, 1.0);
        // Held after the last key.
        keys.apply(&mut m, 9.0);
        assert_eq!((m.roughness, m.transparency), (1.0, 0.0));
    }

    #[test]
    fn smooth_colours_and_highlights_stop_at_the_materials_bound() {
        // Keyed at the bound, a smooth curve through 900, 1000, 0 overshoots it.
        let over = || {
            track(
                &[(0.0, 900.0), (1.0, MAX_COEFFICIENT), (2.0, 0.0)],
                Interpolation::Smooth,
            )
        };
        let keys = MaterialKeys {
            diffuse: Some(over()),
            specular: Some(over()),
            ..MaterialKeys::default()
        };
        let overshoots = (1..20).any(|i| over().eval(i as f32 * 0.05).x > MAX_COEFFICIENT);
        assert!(overshoots, "the curve reaches past the bound");
        let mut m = Material::default();
        for i in 0..=40 {
            keys.apply(&mut m, i as f32 * 0.05);
            let Texture::Constant(kd) = m.diffuse else {
                panic!("a keyed diffuse colour is constant");
            };
            assert!(kd.max_element() <= MAX_COEFFICIENT, "{kd}");
            assert!(m.specular <= MAX_COEFFICIENT, "{}", m.specular);
        }
        keys.apply(&mut m, 1.0);
        assert_eq!(m.specular, MAX_COEFFICIENT);
    }

    #[test]
    fn a_rect_lights_power_follows_its_radiance() {
        let l = Light::Rect {
            corner: Vec3A::ZERO,
            edge_u: Vec3A::X * 2.0,
            edge_v: Vec3A::Z * 3.0,
            normal: Vec3A::NEG_Y,
            radiance_area: Vec3A::splat(6.0),
            radiance: Vec3A::ONE,
            samples: 4,
        };
        let Light::Rect {
            radiance,
            radiance_area,
            ..
        } = l.with_emission(Vec3A::new(1.0, 2.0, 0.5))
        else {
            unreachable!()
        };
        assert_eq!(radiance, Vec3A::new(1.0, 2.0, 0.5));
        assert_eq!(radiance_area, Vec3A::new(6.0, 12.0, 3.0));
    }
}
