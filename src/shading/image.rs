//! Image textures: decoded once (sRGB to linear), sampled with bilinear filtering and a
//! wrap mode. `u` runs left to right and `v` bottom to top (the OBJ convention).

use std::path::Path;

use crate::error::{Error, Result};
use crate::math::{Vec2, Vec3A, floor};

/// How texture coordinates outside `[0, 1)` are mapped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wrap {
    /// Tile the image.
    #[default]
    Repeat,
    /// Use the edge texels.
    Clamp,
    /// Tile, mirroring every other copy.
    Mirror,
}

/// A decoded image in linear RGB.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Linear RGB, row-major from the top-left.
    pub texels: Vec<Vec3A>,
    /// The mip-map pyramid below this level, each half the size of the one before (2x2
    /// box averages), down to 1x1; empty for images that are never filtered (height and
    /// normal maps).
    pub mips: Vec<Image>,
}

/// The sRGB electro-optical transfer function (8-bit code value to linear).
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn texels_len(w: u32, h: u32) -> usize {
    w as usize * h as usize
}

impl Image {
    /// The width and height in the header of PNG or JPEG `bytes`, read without decoding.
    pub fn dimensions(path: &Path, bytes: &[u8]) -> Result<(u32, u32)> {
        image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .and_then(|r| r.into_dimensions().map_err(std::io::Error::other))
            .map_err(|e| Error::Image {
                path: path.to_path_buf(),
                msg: e.to_string(),
            })
    }

    /// Decodes PNG or JPEG `bytes` (read from `path`, named in errors). `srgb`: the file
    /// stores sRGB-encoded colour (true for colour images; false for height and normal
    /// maps, which store linear data, and keep their full precision: 16-bit height maps
    /// stay smooth). The size in the header is checked against `max_texels` before
    /// anything is decoded, and the decoder's own allocations are bounded too.
    pub fn decode(path: &Path, bytes: &[u8], srgb: bool, max_texels: u64) -> Result<Image> {
        // The image crate panics (rather than returning an error) when a conversion's
        // buffer cannot be allocated: that is an error here too, not a crash.
        std::panic::catch_unwind(|| Self::decode_within(path, bytes, srgb, max_texels))
            .unwrap_or_else(|_| {
                Err(Error::Image {
                    path: path.to_path_buf(),
                    msg: "not enough memory to decode it".into(),
                })
            })
    }

    fn decode_within(path: &Path, bytes: &[u8], srgb: bool, max_texels: u64) -> Result<Image> {
        let (w, h) = Self::dimensions(path, bytes)?;
        let err = |msg: String| Error::Image {
            path: path.to_path_buf(),
            msg,
        };
        let texels = w as u64 * h as u64;
        if texels > max_texels {
            return Err(err(format!(
                "{w}x{h} is {texels} texels; the limit is {max_texels}"
            )));
        }
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| err(e.to_string()))?;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(w);
        limits.max_image_height = Some(h);
        // The decoded image at up to 16 bytes a texel (16-bit RGBA), and some slack.
        limits.max_alloc = Some(texels.saturating_mul(16).saturating_add(1 << 20));
        reader.limits(limits);
        let img = reader.decode().map_err(|e| err(e.to_string()))?;
        // The texels are the largest allocation: reserved first, so an image too big for
        // memory is an error, not an abort.
        let mut texels: Vec<Vec3A> = Vec::new();
        texels.try_reserve_exact(texels_len(w, h)).map_err(|_| {
            err(format!(
                "{w}x{h}: not enough memory for its {} MiB of decoded texels",
                (texels_len(w, h) * std::mem::size_of::<Vec3A>()) >> 20
            ))
        })?;
        if !srgb {
            let f = img.to_rgb32f();
            return Ok(Image {
                width: f.width(),
                height: f.height(),
                texels: {
                    texels.extend(f.pixels().map(|p| Vec3A::new(p[0], p[1], p[2])));
                    texels
                },
                mips: Vec::new(),
            });
        }
        let rgb = img.to_rgb8();
        let lut: Vec<f32> = (0..256)
            .map(|i| {
                let c = i as f32 / 255.0;
                if srgb { srgb_to_linear(c) } else { c }
            })
            .collect();
        let mut image = Image {
            width: rgb.width(),
            height: rgb.height(),
            texels: {
                texels.extend(rgb.pixels().map(|p| {
                    Vec3A::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize])
                }));
                texels
            },
            mips: Vec::new(),
        };
        image.mips = image
            .pyramid()
            .ok_or_else(|| err(format!("{w}x{h}: not enough memory for its mip-map levels")))?;
        Ok(image)
    }

    /// An image from linear texels (row-major from the top-left), with its mip-map
    /// pyramid. `None` if `texels` is not `width * height` long.
    pub fn from_texels(width: u32, height: u32, texels: Vec<Vec3A>) -> Option<Image> {
        if width == 0 || height == 0 || texels.len() != texels_len(width, height) {
            return None;
        }
        let mut image = Image {
            width,
            height,
            texels,
            mips: Vec::new(),
        };
        image.mips = image.pyramid()?;
        Some(image)
    }

    /// The levels below this one: each the 2x2 box average of the one above (an odd
    /// last row or column averaged with the edge repeated), down to 1x1. `None` if they
    /// do not fit in memory (about a third of this level's size).
    fn pyramid(&self) -> Option<Vec<Image>> {
        let mut levels: Vec<Image> = Vec::new();
        loop {
            let above = levels.last().unwrap_or(self);
            let (w, h) = (above.width, above.height);
            if w == 1 && h == 1 {
                return Some(levels);
            }
            let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
            let mut texels = Vec::new();
            texels.try_reserve_exact(texels_len(nw, nh)).ok()?;
            let at = |x: u32, y: u32| above.texels[(y.min(h - 1) * w + x.min(w - 1)) as usize];
            for y in 0..nh {
                for x in 0..nw {
                    let (x2, y2) = (2 * x, 2 * y);
                    let sum = at(x2, y2) + at(x2 + 1, y2) + at(x2, y2 + 1) + at(x2 + 1, y2 + 1);
                    texels.push(sum * 0.25);
                }
            }
            levels.push(Image {
                width: nw,
                height: nh,
                texels,
                mips: Vec::new(),
            });
        }
    }

    /// The colour over a footprint `width` texels of this level wide about `uv`:
    /// trilinear interpolation between the two mip levels whose texels are nearest that
    /// width (pbrt's trilinear lookup), the bilinear [`Image::sample`] for footprints of
    /// a texel or less and for images without levels.
    #[inline]
    pub fn sample_filtered(&self, uv: Vec2, wrap: Wrap, width: f32) -> Vec3A {
        if width.is_nan() || width <= 1.0 || self.mips.is_empty() {
            return self.sample(uv, wrap);
        }
        let lod = width.log2().min(self.mips.len() as f32);
        let below = lod.floor();
        let t = lod - below;
        let level = |i: usize| {
            if i == 0 {
                self
            } else {
                &self.mips[(i - 1).min(self.mips.len() - 1)]
            }
        };
        let i = below as usize;
        let a = level(i).sample(uv, wrap);
        if t == 0.0 || i >= self.mips.len() {
            return a;
        }
        a.lerp(level(i + 1).sample(uv, wrap), t)
    }

    #[inline]
    fn texel(&self, x: i64, y: i64, wrap: Wrap) -> Vec3A {
        let fix = |i: i64, n: i64| -> i64 {
            match wrap {
                Wrap::Repeat => i.rem_euclid(n),
                Wrap::Clamp => i.clamp(0, n - 1),
                Wrap::Mirror => {
                    let m = i.rem_euclid(2 * n);
                    if m < n { m } else { 2 * n - 1 - m }
                }
            }
        };
        let (w, h) = (self.width as i64, self.height as i64);
        self.texels[(fix(y, h) * w + fix(x, w)) as usize]
    }

    /// Bilinearly filtered colour at `uv`. Texel centres sit at `((i + 0.5) / width,
    /// 1 - (j + 0.5) / height)`, where they return the texel exactly.
    #[inline]
    pub fn sample(&self, uv: Vec2, wrap: Wrap) -> Vec3A {
        let x = uv.x * self.width as f32 - 0.5;
        let y = (1.0 - uv.y) * self.height as f32 - 0.5;
        let (x0, y0) = (floor(x), floor(y));
        let (fx, fy) = (x - x0, y - y0);
        let (ix, iy) = (x0 as i64, y0 as i64);
        // Saturating: coordinates far out (a huge uv scale) reach i64::MAX.
        let (jx, jy) = (ix.saturating_add(1), iy.saturating_add(1));
        let a = self.texel(ix, iy, wrap).lerp(self.texel(jx, iy, wrap), fx);
        let b = self.texel(ix, jy, wrap).lerp(self.texel(jx, jy, wrap), fx);
        a.lerp(b, fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pyramid_averages_down_to_one_texel() {
        // 5 x 3: odd sizes repeat their last row and column.
        let texels: Vec<Vec3A> = (0..15).map(|i| Vec3A::splat(i as f32)).collect();
        let img = Image::from_texels(5, 3, texels).unwrap();
        let sizes: Vec<(u32, u32)> = img.mips.iter().map(|m| (m.width, m.height)).collect();
        assert_eq!(sizes, [(3, 2), (2, 1), (1, 1)]);
        // Top-left of level 1: texels 0, 1, 5, 6.
        assert_eq!(img.mips[0].texels[0].x, 3.0);
        // Its right column: texels 4, 4, 9, 9 (the edge repeated).
        assert_eq!(img.mips[0].texels[2].x, 6.5);
        assert!(Image::from_texels(2, 2, vec![Vec3A::ZERO; 3]).is_none());
    }

    #[test]
    fn wide_footprints_read_coarser_levels() {
        // A 64 x 64 checker of single texels: its mean is 0.5.
        let texels = (0..64 * 64)
            .map(|i| Vec3A::splat(((i % 64 + i / 64) % 2) as f32))
            .collect();
        let img = Image::from_texels(64, 64, texels).unwrap();
        let uv = Vec2::new(0.3, 0.6);
        // A texel-wide footprint is the bilinear lookup itself.
        assert_eq!(
            img.sample_filtered(uv, Wrap::Repeat, 1.0),
            img.sample(uv, Wrap::Repeat)
        );
        for width in [2.0, 3.0, 16.0, 1000.0] {
            let c = img.sample_filtered(uv, Wrap::Repeat, width).x;
            assert!((c - 0.5).abs() < 1e-6, "width {width}: {c}");
        }
    }
}
