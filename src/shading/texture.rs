//! Textures: functions from a surface's `uv` to a colour.

use crate::math::{Vec2, Vec3A};

/// A colour texture.
#[derive(Clone, Copy, Debug, PartialEq)]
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
}

impl Texture {
    /// The colour at `uv`.
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Vec3A {
        match *self {
            Texture::Constant(c) => c,
            Texture::Checker { even, odd, size } => {
                let s = (uv / size).floor();
                if (s.x as i64 + s.y as i64) & 1 == 0 {
                    even
                } else {
                    odd
                }
            }
        }
    }
}
