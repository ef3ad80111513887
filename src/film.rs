//! The film: linear radiance per pixel, and its encoding to 8-bit sRGB.

use crate::math::Vec3A;

/// A frame's pixels in linear RGB, row-major from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear radiance, `width * height` entries.
    pub pixels: Vec<Vec3A>,
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in `[0, 1]`.
#[inline]
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

impl Film {
    /// A black film.
    pub fn new(width: u32, height: u32) -> Film {
        Film {
            width,
            height,
            pixels: vec![Vec3A::ZERO; (width * height) as usize],
        }
    }

    /// The pixel at `(x, y)`.
    pub fn get(&self, x: u32, y: u32) -> Vec3A {
        self.pixels[(y * self.width + x) as usize]
    }

    /// 8-bit sRGB bytes (RGB, row-major): values clamped to `[0, 1]`, encoded, rounded.
    pub fn to_srgb8(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixels.len() * 3);
        for p in &self.pixels {
            for c in p.to_array() {
                let c = if c.is_finite() {
                    c.clamp(0.0, 1.0)
                } else {
                    0.0
                };
                out.push((linear_to_srgb(c) * 255.0 + 0.5) as u8);
            }
        }
        out
    }
}
