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
            });
        }
        let rgb = img.to_rgb8();
        let lut: Vec<f32> = (0..256)
            .map(|i| {
                let c = i as f32 / 255.0;
                if srgb { srgb_to_linear(c) } else { c }
            })
            .collect();
        Ok(Image {
            width: rgb.width(),
            height: rgb.height(),
            texels: {
                texels.extend(rgb.pixels().map(|p| {
                    Vec3A::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize])
                }));
                texels
            },
        })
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
