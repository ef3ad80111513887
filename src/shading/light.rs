//! Lights: where light comes from and how much arrives at a point.

use crate::math::Vec3A;

/// A light source (closed set).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// Point light radiating `intensity` (colour × power) in every direction; falls off as 1/r².
    Point {
        /// World position.
        position: Vec3A,
        /// Radiant intensity per channel.
        intensity: Vec3A,
    },
    /// Light from infinitely far away, arriving along `direction`.
    Directional {
        /// Unit direction the light travels in.
        direction: Vec3A,
        /// Irradiance per channel on a surface facing the light.
        irradiance: Vec3A,
    },
}

/// Light arriving at a point from one light sample.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the point towards the light.
    pub wi: Vec3A,
    /// Distance to the sampled point on the light (infinite for directional lights).
    pub distance: f32,
    /// Irradiance arriving on a surface facing `wi`, before the cosine and visibility.
    pub irradiance: Vec3A,
}

impl Light {
    /// Light arriving at `p`.
    #[inline]
    pub fn sample(&self, p: Vec3A) -> LightSample {
        match *self {
            Light::Point {
                position,
                intensity,
            } => {
                let to = position - p;
                let d2 = to.length_squared().max(1e-12);
                let distance = d2.sqrt();
                LightSample {
                    wi: to / distance,
                    distance,
                    irradiance: intensity / d2,
                }
            }
            Light::Directional {
                direction,
                irradiance,
            } => LightSample {
                wi: -direction,
                distance: f32::INFINITY,
                irradiance,
            },
        }
    }
}
