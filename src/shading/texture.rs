//! Textures: functions from a surface point (its `uv` and object-space position) to a
//! colour. Closed set, evaluated with a `match`.

use std::sync::Arc;

use super::image::{Image, Wrap};
use super::noise::{fbm, turbulence};
use crate::math::{Vec2, Vec3A, Vec4, floor, floor4};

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

    /// The colour over the footprint `fp` about `uv` (trilinear mip-mapping).
    #[inline]
    pub fn sample_over(&self, uv: Vec2, fp: &Footprint) -> Vec3A {
        let texels = Vec2::new(self.image.width as f32, self.image.height as f32) * self.scale;
        let width = (fp.duv_dx * texels)
            .length()
            .max((fp.duv_dy * texels).length());
        self.image
            .sample_filtered(uv * self.scale + self.offset, self.wrap, width)
    }
}

/// How far texture coordinates move from one pixel to the next at a shading point (ray
/// differentials, Igehy 1999): the area a texture lookup should average over. Zero is a
/// point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Footprint {
    /// Change of uv one pixel to the right.
    pub duv_dx: Vec2,
    /// Change of uv one pixel down.
    pub duv_dy: Vec2,
    /// Where the footprint is centred, from the looked-up point: the pixel centre for a
    /// box-filtered image (so that every sample of a pixel averages the texture over the
    /// same square, the pixel's), zero to centre it on the sample.
    pub shift: Vec2,
}

impl Footprint {
    /// A point: textures are sampled, not filtered.
    pub const POINT: Footprint = Footprint {
        duv_dx: Vec2::ZERO,
        duv_dy: Vec2::ZERO,
        shift: Vec2::ZERO,
    };
}

/// `∫₀ˣ odd(t) dt` for the square wave `odd(t) = floor(t) mod 2` (1 on odd cells), in
/// each lane.
#[inline]
fn odd_integral4(x: Vec4) -> Vec4 {
    let half = x * 0.5;
    let f = floor4(half);
    f + 2.0 * (half - f - 0.5).max(Vec4::ZERO)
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
    /// The colour averaged over the footprint `fp` about a surface point with texture
    /// coordinates `uv` and object-space position `p`: checkers by their box-filtered
    /// closed form, images by trilinear mip-mapping; solid textures are point sampled.
    /// A zero footprint is [`Texture::eval`].
    #[inline]
    pub fn eval_over(&self, uv: Vec2, p: Vec3A, fp: &Footprint) -> Vec3A {
        match self {
            // The common case without a call.
            Texture::Constant(c) => *c,
            _ => self.eval_over_varying(uv, p, fp),
        }
    }

    /// [`Texture::eval_over`] of a texture that varies.
    #[inline(never)]
    fn eval_over_varying(&self, uv: Vec2, p: Vec3A, fp: &Footprint) -> Vec3A {
        if *fp == Footprint::POINT {
            return self.eval(uv, p);
        }
        match self {
            Texture::Checker { even, odd, size } => {
                // The point and the extent per axis of the footprint's parallelogram in
                // squares, in one division.
                let (c, e) = (uv + fp.shift, fp.duv_dx.abs() + fp.duv_dy.abs());
                let q = Vec4::new(c.x, c.y, e.x, e.y) / *size;
                let s = Vec2::new(q.x, q.y);
                // Half the extent; an axis without one (zero or not a number) is point
                // sampled.
                let r = Vec2::new(q.z, q.w) * 0.5;
                let r = Vec2::new(
                    if r.x > 0.0 { r.x } else { 0.0 },
                    if r.y > 0.0 { r.y } else { 0.0 },
                );
                // The footprint's ends on both axes, floored in one go: `x - 0` is `x`,
                // and where the ends share a square so does every point between them.
                let ends = Vec4::new(s.x - r.x, s.x + r.x, s.y - r.y, s.y + r.y);
                let f = floor4(ends).to_array();
                if (r.x == 0.0 || f[0] == f[1]) && (r.y == 0.0 || f[2] == f[3]) {
                    // Inside one square: its colour ([`Texture::eval`]'s parity).
                    return if (f[0] as i64 ^ f[2] as i64) & 1 == 0 {
                        *even
                    } else {
                        *odd
                    };
                }
                // An odd square is odd in exactly one of its coordinates.
                let oi = odd_integral4(ends).to_array();
                let share1 = |lo: usize, r: f32| {
                    if r > 0.0 {
                        ((oi[lo + 1] - oi[lo]) / (2.0 * r)).clamp(0.0, 1.0)
                    } else {
                        (f[lo] as i64 & 1) as f32
                    }
                };
                let (a, b) = (share1(0, r.x), share1(2, r.y));
                let share = a + b - 2.0 * a * b;
                even.lerp(*odd, share)
            }
            Texture::Image(m) => m.sample_over(uv + fp.shift, fp),
            _ => self.eval(uv, p),
        }
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    const CHECKER: Texture = Texture::Checker {
        even: Vec3A::ONE,
        odd: Vec3A::ZERO,
        size: 1.0,
    };

    fn over(uv: Vec2, dx: Vec2, dy: Vec2) -> f32 {
        let fp = Footprint {
            duv_dx: dx,
            duv_dy: dy,
            shift: Vec2::ZERO,
        };
        CHECKER.eval_over(uv, Vec3A::ZERO, &fp).x
    }

    #[test]
    fn the_filtered_checker_is_the_share_of_even_squares_under_the_box() {
        // Inside one square: the square's colour.
        assert_eq!(over(Vec2::new(0.5, 0.5), Vec2::X * 0.2, Vec2::Y * 0.2), 1.0);
        assert_eq!(over(Vec2::new(1.5, 0.5), Vec2::X * 0.2, Vec2::Y * 0.2), 0.0);
        // Straddling a vertical edge: the box [0.8, 1.2] is half even.
        assert!((over(Vec2::new(1.0, 0.5), Vec2::X * 0.4, Vec2::Y * 0.2) - 0.5).abs() < 1e-6);
        // A quarter over the edge: [0.9, 1.3] is 1/4 even.
        assert!((over(Vec2::new(1.1, 0.5), Vec2::X * 0.4, Vec2::Y * 0.2) - 0.25).abs() < 1e-5);
        // An axis without extent (zero, or not a number) is point sampled on its own.
        for dy in [Vec2::ZERO, Vec2::new(0.0, f32::NAN)] {
            let v = over(Vec2::new(1.1, 0.5), Vec2::X * 0.4, dy);
            assert!((v - 0.25).abs() < 1e-5, "{dy}: {v}");
            let v = over(Vec2::new(1.1, 1.5), Vec2::X * 0.4, dy);
            assert!((v - 0.75).abs() < 1e-5, "{dy}: {v}");
        }
        // Over a corner the four squares share equally.
        assert!((over(Vec2::new(1.0, 1.0), Vec2::X * 0.4, Vec2::Y * 0.4) - 0.5).abs() < 1e-6);
        // A box of whole periods is the mean, however it is placed; far out too.
        for c in [Vec2::new(0.3, 0.7), Vec2::new(1234.5, -987.25)] {
            assert!(
                (over(c, Vec2::X * 4.0, Vec2::Y * 4.0) - 0.5).abs() < 1e-3,
                "{c}"
            );
        }
        // Against brute force: a fine grid of point samples over the box.
        let (c, dx, dy) = (
            Vec2::new(0.37, 2.81),
            Vec2::new(0.9, 0.3),
            Vec2::new(-0.2, 1.3),
        );
        let r = (dx.abs() + dy.abs()) * 0.5;
        let n = 400;
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let p = c - r + Vec2::new(i as f32 + 0.5, j as f32 + 0.5) / n as f32 * 2.0 * r;
                sum += CHECKER.eval(p, Vec3A::ZERO).x;
            }
        }
        let brute = sum / (n * n) as f32;
        assert!(
            (over(c, dx, dy) - brute).abs() < 2e-3,
            "{} vs {brute}",
            over(c, dx, dy)
        );
    }

    #[test]
    fn the_shift_moves_the_footprint() {
        let fp = Footprint {
            duv_dx: Vec2::X * 0.2,
            duv_dy: Vec2::Y * 0.2,
            shift: Vec2::new(1.0, 0.0),
        };
        // Looked up at (0.5, 0.5), centred on (1.5, 0.5): an odd square.
        assert_eq!(CHECKER.eval_over(Vec2::splat(0.5), Vec3A::ZERO, &fp).x, 0.0);
    }
}
