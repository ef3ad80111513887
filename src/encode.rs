//! Image encodings of a film: display PNGs (8- or 16-bit sRGB after the view transform,
//! RGB or RGBA with straight alpha) and scene-referred OpenEXR (linear, premultiplied
//! RGBA in half or float, with the first-hit layers as named channels). Each returns the
//! file's bytes, so the caller can hash them and write them atomically. The channel
//! conventions are documented in docs/OUTPUT.md.

use std::path::Path;

use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, Text,
    WritableImage, f16,
};

use crate::error::{Error, Result};
use crate::film::{Film, View};
use crate::output::{Format, encode_png_as};

/// The bytes of `film` as a file of `format` (`path` names it in errors): display
/// formats through `view`; EXR colour in float when `exr_float`, else half.
pub fn encode(
    path: &Path,
    film: &Film,
    format: Format,
    view: &View,
    exr_float: bool,
) -> Result<Vec<u8>> {
    match format {
        Format::Png => png8(path, film, view),
        Format::Png16 => png16(path, film, view),
        Format::Exr => exr(path, film, exr_float),
    }
}

/// An 8-bit sRGB PNG of `film` through `view` (RGBA when it has coverage).
pub fn png8(path: &Path, film: &Film, view: &View) -> Result<Vec<u8>> {
    let color = if film.alpha.is_some() {
        image::ExtendedColorType::Rgba8
    } else {
        image::ExtendedColorType::Rgb8
    };
    encode_png_as(
        path,
        film.width,
        film.height,
        &film.to_display8(view),
        color,
    )
}

/// A 16-bit sRGB PNG of `film` through `view` (RGBA when it has coverage).
pub fn png16(path: &Path, film: &Film, view: &View) -> Result<Vec<u8>> {
    let color = if film.alpha.is_some() {
        image::ExtendedColorType::Rgba16
    } else {
        image::ExtendedColorType::Rgb16
    };
    let bytes: Vec<u8> = film
        .to_display16(view)
        .iter()
        .flat_map(|v| v.to_ne_bytes())
        .collect();
    encode_png_as(path, film.width, film.height, &bytes, color)
}

/// An OpenEXR file of `film`: one part, ZIP-compressed scan lines, linear colour
/// premultiplied by coverage in `R`, `G`, `B` and `A` (half, with values clamped to
/// ±65504, or float when `float`; `A` is 1 where the film has no coverage), and when the film has first-hit layers, float
/// channels `depth.Z`, `normal.X/Y/Z`, `albedo.R/G/B`, `motion.X/Y`, `object.id` and
/// `material.id`.
pub fn exr(path: &Path, film: &Film, float: bool) -> Result<Vec<u8>> {
    let n = film.pixels.len();
    let colour = |name: &str, v: Vec<f32>| {
        let samples = if float {
            FlatSamples::F32(v)
        } else {
            // Beyond half's range is clamped to its largest value, not written as
            // infinity (which spreads through a compositor's filters).
            FlatSamples::F16(
                v.into_iter()
                    .map(|x| f16::from_f32(x.clamp(-f16::MAX.to_f32(), f16::MAX.to_f32())))
                    .collect(),
            )
        };
        AnyChannel::new(name, samples)
    };
    let plane = |f: &dyn Fn(usize) -> f32| (0..n).map(f).collect::<Vec<f32>>();
    let p = &film.pixels;
    let mut channels = vec![
        colour("R", plane(&|i| p[i].x)),
        colour("G", plane(&|i| p[i].y)),
        colour("B", plane(&|i| p[i].z)),
        colour(
            "A",
            match &film.alpha {
                Some(a) => a.clone(),
                None => vec![1.0; n],
            },
        ),
    ];
    if let Some(a) = &film.aovs {
        let float = |name: &str, v: Vec<f32>| AnyChannel::new(name, FlatSamples::F32(v));
        channels.extend([
            float("depth.Z", a.depth.clone()),
            float("normal.X", plane(&|i| a.normal[i].x)),
            float("normal.Y", plane(&|i| a.normal[i].y)),
            float("normal.Z", plane(&|i| a.normal[i].z)),
            float("albedo.R", plane(&|i| a.albedo[i].x)),
            float("albedo.G", plane(&|i| a.albedo[i].y)),
            float("albedo.B", plane(&|i| a.albedo[i].z)),
            float("motion.X", plane(&|i| a.motion[i].x)),
            float("motion.Y", plane(&|i| a.motion[i].y)),
            // Ids as floats (exact below 2^24), as compositors read them.
            float("object.id", plane(&|i| a.object[i] as f32)),
            float("material.id", plane(&|i| a.material[i] as f32)),
        ]);
    }
    let attributes = LayerAttributes {
        software_name: Some(Text::from(concat!("kinescope ", env!("CARGO_PKG_VERSION")))),
        ..LayerAttributes::default()
    };
    let layer = Layer::new(
        (film.width as usize, film.height as usize),
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into_iter().collect()),
    );
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut bytes)
        .map_err(|e| Error::Image {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })?;
    Ok(bytes.into_inner())
}
