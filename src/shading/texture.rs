//! Textures: functions from a surface point (its `uv` and object-space position) to a
//! colour. Closed set, evaluated with a `match`.

use std::sync::Arc;

use super::image::{Image, Wrap};
use super::noise::{fbm, turbulence};
use crate::math::{Vec2, Vec3A, floor};

/// A placement of an image in uv space: `uv' = uv * scale + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageMap {
    /// The decoded image (shared between materials and reloads).
    pub image: Arc<Image>,
    /// Repetitions per uv unit.
    pub scale: Vec2,
    /// Shift in uv units.
    pub offset: Vec2,
    /// Outside `[0, 1)`.
    pub wrap: Wrap,
}

impl ImageMap {
    /// Filtered colour at `uv`.
    #[inline]
    pub fn sample(&self, uv: Vec2) -> Vec3A {
        self.image.sample(uv * self.scale + self.offset, self.wrap)
    }
}

/// A colour texture.
#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    /// The same colour everywhere.
    Constant(Vec3A),
    /// Squares of side `size` (in uv units) alternating between `even` and `odd`.
    Checker {
        /// Colour of squares whose integer coordinates sum to an even number.
        even: Vec3A,
        /// Colour of the other squares.
        odd: Vec3A,
        /// Side of a square in uv units (> 0).
        size: f32,
    },
    /// An image, bilinearly filtered.
    Image(ImageMap),
    /// fBm noise blending `a` (low) to `b` (high), a solid texture in object space.
    Noise {
        /// Colour at the lowest values.
        a: Vec3A,
        /// Colour at the highest values.
        b: Vec3A,
        /// Features per object unit.
        scale: f32,
        /// Octaves of detail.
        octaves: u32,
    },
    /// Marble: veins `sin(x · scale + turbulence)` blending `a` to `b`.
    Marble {
        /// Base colour.
        a: Vec3A,
        /// Vein colour.
        b: Vec3A,
        /// Veins per object unit (times 2π).
        scale: f32,
        /// Strength of the turbulence that bends the veins.
        turbulence: f32,
        /// Octaves of turbulence.
        octaves: u32,
    },
    /// Wood: rings around the object's Y axis, `scale` rings per unit, perturbed by noise.
    Wood {
        /// Early wood colour.
        a: Vec3A,
        /// Late wood (ring) colour.
        b: Vec3A,
        /// Rings per object unit.
        scale: f32,
        /// Ring distortion.
        turbulence: f32,
    },
}

impl Texture {
    /// The colour at a surface point with texture coordinates `uv` and object-space
    /// position `p`.
    #[inline]
    pub fn eval(&self, uv: Vec2, p: Vec3A) -> Vec3A {
        match self {
            Texture::Constant(c) => *c,
            Texture::Checker { even, odd, size } => {
                let s = uv / *size;
                // The parity of the sum, without the sum (which could overflow far out).
                if (floor(s.x) as i64 ^ floor(s.y) as i64) & 1 == 0 {
                    *even
                } else {
                    *odd
                }
            }
            Texture::Image(m) => m.sample(uv),
            Texture::Noise {
                a,
                b,
                scale,
                octaves,
            } => {
                let t = (0.5 + fbm(p * *scale, *octaves)).clamp(0.0, 1.0);
                a.lerp(*b, t)
            }
            Texture::Marble {
                a,
                b,
                scale,
                turbulence: k,
                octaves,
            } => {
                let q = p * *scale;
                let t = 0.5 + 0.5 * crate::math::sin_cos(q.x + *k * turbulence(q, *octaves)).0;
                a.lerp(*b, t * t * t)
            }
            Texture::Wood {
                a,
                b,
                scale,
                turbulence: k,
            } => {
                let q = p * *scale;
                let r = (q.x * q.x + q.z * q.z).sqrt() + *k * fbm(q, 3);
                let t = r.fract();
                {
                    let s = t * t * (3.0 - 2.0 * t);
                    a.lerp(*b, (s * s) * (s * s))
                }
            }
        }
    }
}
