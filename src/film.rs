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

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in `[0, 1]` (the
/// reference for [`encode_srgb8`]).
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

    /// 8-bit sRGB bytes (RGB, row-major): values clamped to `[0, 1]` (non-finite ones
    /// to 0), encoded and rounded to the nearest level ([`encode_srgb8`]); rows in
    /// parallel.
    pub fn to_srgb8(&self) -> Vec<u8> {
        use rayon::prelude::*;
        let mut out = vec![0u8; self.pixels.len() * 3];
        let row = self.width.max(1) as usize;
        out.par_chunks_mut(row * 3)
            .zip(self.pixels.par_chunks(row))
            .for_each(|(bytes, pixels)| {
                for (b, p) in bytes.chunks_exact_mut(3).zip(pixels) {
                    for (b, c) in b.iter_mut().zip(p.to_array()) {
                        *b = encode_srgb8(c);
                    }
                }
            });
        out
    }
}

/// `SRGB_LEVELS[k - 1]` is the smallest `f32` whose sRGB encoding rounds to level `k` or
/// above (`k` in 1..=255): the inverse transfer function of the level's lower edge
/// `(k - 1/2) / 255`, in `f64` and rounded up.
static SRGB_LEVELS: std::sync::LazyLock<[f32; 255]> = std::sync::LazyLock::new(|| {
    std::array::from_fn(|i| {
        let v = (i as f64 + 0.5) / 255.0;
        let c = if v <= 0.040_45 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        };
        let t = c as f32;
        if (t as f64) < c { t.next_up() } else { t }
    })
});

/// The 8-bit sRGB level of a linear value: clamped to `[0, 1]` (non-finite values give
/// 0), encoded and rounded to nearest, by a branch-free binary search over the level
/// edges. Exact (the edges are computed in double precision), and the same on every
/// machine, unlike a single-precision `powf`, which also costs several times more.
#[inline]
pub fn encode_srgb8(c: f32) -> u8 {
    let levels = &*SRGB_LEVELS;
    let c = if c.is_finite() { c } else { 0.0 };
    let mut i = 0;
    for step in [128, 64, 32, 16, 8, 4, 2, 1] {
        if c >= levels[i + step - 1] {
            i += step;
        }
    }
    i as u8
}
