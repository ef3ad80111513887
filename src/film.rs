//! The film: linear radiance per pixel, with its optional coverage and first-hit layers
//! (AOVs), and its encodings for display (exposure, a tone curve, then 8- or 16-bit
//! sRGB).

use crate::math::{Vec2, Vec3A};

/// A frame's pixels in linear RGB, row-major from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear radiance, `width * height` entries; premultiplied by `alpha` when there is
    /// one (camera rays that hit nothing added no colour).
    pub pixels: Vec<Vec3A>,
    /// Coverage per pixel: the fraction of its camera samples that hit a surface (when the
    /// render asked for it).
    pub alpha: Option<Vec<f32>>,
    /// First-hit layers (when the render asked for them).
    pub aovs: Option<Box<Aovs>>,
}

/// What the camera rays of each pixel first hit, per pixel (row-major, as the film).
/// The conventions are those of docs/OUTPUT.md.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Aovs {
    /// Mean distance from the lens centre to the first hit, over the samples that hit
    /// (scene units); `f32::INFINITY` where none did.
    pub depth: Vec<f32>,
    /// World-space shading normal (bump mapped, facing the camera), the mean over the
    /// samples that hit, renormalised; zero where none did.
    pub normal: Vec<Vec3A>,
    /// Diffuse colour of the first hit's material (texture applied), the mean over all
    /// samples (a miss adds zero, so it is premultiplied by coverage).
    pub albedo: Vec<Vec3A>,
    /// Screen-space motion of the first hit over the shutter, in pixels, x right and y
    /// up: where the surface point is at shutter close less where it was at shutter open
    /// (camera motion included); the mean over the samples that hit.
    pub motion: Vec<Vec2>,
    /// Object id of the nearest first hit among the pixel's samples: the entity's place
    /// in the scene file from 1 (area lights' surfaces follow the file's entities); 0
    /// where nothing was hit.
    pub object: Vec<u32>,
    /// Material id of that hit: the material's place in the scene file from 1 (area
    /// lights' follow); 0 for the default material and where nothing was hit.
    pub material: Vec<u32>,
}

/// A tone curve applied to display images after the exposure ([`View`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ToneCurve {
    /// Values clipped to `[0, 1]` by the encoding.
    #[default]
    Clamp,
    /// `x / (1 + x)` per channel.
    Reinhard,
    /// Narkowicz's fit of the ACES filmic curve, per channel:
    /// `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`.
    Aces,
}

impl ToneCurve {
    /// The curve's name as the scene file and the command line write it.
    pub fn name(self) -> &'static str {
        match self {
            ToneCurve::Clamp => "clamp",
            ToneCurve::Reinhard => "reinhard",
            ToneCurve::Aces => "aces",
        }
    }

    /// Parses a curve name (any case).
    pub fn parse(s: &str) -> Option<ToneCurve> {
        match s.to_ascii_lowercase().as_str() {
            "clamp" => Some(ToneCurve::Clamp),
            "reinhard" => Some(ToneCurve::Reinhard),
            "aces" => Some(ToneCurve::Aces),
            _ => None,
        }
    }
}

/// The view transform of display images: linear values times 2^`exposure`, then the
/// tone `curve`, then the sRGB encoding. Scene-referred outputs (EXR) do not use it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct View {
    /// Stops: values are multiplied by 2^exposure.
    pub exposure: f32,
    /// The tone curve.
    pub curve: ToneCurve,
}

impl View {
    /// Whether the view leaves values as they are (then the encoding only clamps).
    pub fn is_identity(&self) -> bool {
        self.exposure == 0.0 && self.curve == ToneCurve::Clamp
    }

    /// A linear value after exposure and curve (non-finite values give 0).
    #[inline]
    pub fn apply(&self, c: f32) -> f32 {
        let x = if c.is_finite() { c.max(0.0) } else { 0.0 } * self.exposure.exp2();
        match self.curve {
            ToneCurve::Clamp => x,
            ToneCurve::Reinhard => x / (1.0 + x),
            ToneCurve::Aces => {
                let y = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
                if y.is_finite() {
                    y.clamp(0.0, 1.0)
                } else {
                    1.0
                }
            }
        }
    }
}

/// Encodes a display value in `[0, 1]` (clamped) to 16-bit sRGB, rounded to nearest,
/// in double precision.
#[inline]
pub fn encode_srgb16(c: f32) -> u16 {
    let c = if c.is_finite() {
        c.clamp(0.0, 1.0)
    } else {
        0.0
    } as f64;
    let v = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (v * 65535.0).round().clamp(0.0, 65535.0) as u16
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
        Film::from_pixels(width, height, vec![Vec3A::ZERO; (width * height) as usize])
    }

    /// A film of these pixels, without coverage or layers.
    pub fn from_pixels(width: u32, height: u32, pixels: Vec<Vec3A>) -> Film {
        Film {
            width,
            height,
            pixels,
            alpha: None,
            aovs: None,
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

    /// Display samples, row-major, RGB or (when the film has coverage) RGBA with
    /// straight alpha: each pixel's colour divided by its coverage, put through `view`,
    /// and encoded by `encode`; alpha is encoded linearly by `linear`.
    fn display<T: Copy + Default + Send>(
        &self,
        view: &View,
        encode: impl Fn(f32) -> T + Sync,
        linear: impl Fn(f32) -> T + Sync,
    ) -> Vec<T> {
        use rayon::prelude::*;
        let channels = self.channels();
        let row = self.width.max(1) as usize;
        let mut out = vec![T::default(); self.pixels.len() * channels];
        let alpha = self.alpha.as_deref();
        out.par_chunks_mut(row * channels)
            .enumerate()
            .for_each(|(y, samples)| {
                for (x, s) in samples.chunks_exact_mut(channels).enumerate() {
                    let i = y * row + x;
                    let mut c = self.pixels[i];
                    if let Some(a) = alpha {
                        let a = a[i];
                        c = if a > 0.0 { c / a } else { Vec3A::ZERO };
                        s[3] = linear(a);
                    }
                    for (s, c) in s.iter_mut().zip(c.to_array()) {
                        *s = encode(view.apply(c));
                    }
                }
            });
        out
    }

    /// Channels of display images: 3 (RGB), or 4 (RGBA) when the film has coverage.
    pub fn channels(&self) -> usize {
        if self.alpha.is_some() { 4 } else { 3 }
    }

    /// 8-bit display bytes through `view` ([`Film::channels`] per pixel). With the
    /// identity view and no coverage, the bytes of [`Film::to_srgb8`].
    pub fn to_display8(&self, view: &View) -> Vec<u8> {
        if view.is_identity() && self.alpha.is_none() {
            return self.to_srgb8();
        }
        self.display(view, encode_srgb8, |a| {
            (a.clamp(0.0, 1.0) * 255.0).round() as u8
        })
    }

    /// 16-bit display samples through `view` ([`Film::channels`] per pixel).
    pub fn to_display16(&self, view: &View) -> Vec<u16> {
        self.display(view, encode_srgb16, |a| {
            (a.clamp(0.0, 1.0) * 65535.0).round() as u16
        })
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
