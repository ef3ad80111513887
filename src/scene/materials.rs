//! Conversion of the materials section: textures, image maps (one description for image
//! textures and height/normal maps), bumps and materials, validated field by field.

use std::path::Path;

use super::format::*;
use super::resources::Resources;
use super::validate::Ctx;
use crate::error::Result;
use crate::math::Vec2;
use crate::shading::image::Wrap;
use crate::shading::texture::ImageMap;
use crate::shading::{Bump, Material, Texture};

fn wrap(w: WrapDesc) -> Wrap {
    match w {
        WrapDesc::Repeat => Wrap::Repeat,
        WrapDesc::Clamp => Wrap::Clamp,
        WrapDesc::Mirror => Wrap::Mirror,
    }
}

/// The image-map fields that `Image` textures and `Height`/`Normal` bump maps share, as
/// one description (the file keeps them flat in each variant, as version 1 wrote them).
struct ImageMapDesc<'a> {
    path: &'a str,
    scale: &'a (f32, f32),
    offset: &'a (f32, f32),
    wrap: &'a WrapDesc,
}

/// The image map `d` describes, its image decoded (`srgb`: colour data, decoded to
/// linear) or shared from the cache; errors name `field`.
fn image_map(
    c: &Ctx,
    field: &str,
    d: &ImageMapDesc,
    srgb: bool,
    res: &mut Resources,
) -> Result<ImageMap> {
    let scale = Vec2::new(
        c.finite(&format!("{field}.scale"), d.scale.0)?,
        c.finite(&format!("{field}.scale"), d.scale.1)?,
    );
    if scale.x == 0.0 || scale.y == 0.0 {
        return Err(c.err(&format!("{field}.scale"), "must be non-zero"));
    }
    Ok(ImageMap {
        image: res.image(c, &format!("{field}.path"), d.path, srgb)?,
        scale,
        offset: Vec2::new(
            c.finite(&format!("{field}.offset"), d.offset.0)?,
            c.finite(&format!("{field}.offset"), d.offset.1)?,
        ),
        wrap: wrap(*d.wrap),
    })
}

fn octaves(c: &Ctx, field: &str, n: u32) -> Result<u32> {
    c.int_range(field, n, MIN_OCTAVES, MAX_OCTAVES)
}

fn texture(c: &Ctx, field: &str, t: &TextureDesc, res: &mut Resources) -> Result<Texture> {
    let f = |name: &str| format!("{field}.{name}");
    Ok(match t {
        TextureDesc::Rgb(r, g, b) => Texture::Constant(c.color(field, [*r, *g, *b])?),
        TextureDesc::Checker { even, odd, size } => Texture::Checker {
            even: c.color(&f("even"), *even)?,
            odd: c.color(&f("odd"), *odd)?,
            size: c.positive(&f("size"), *size)?,
        },
        TextureDesc::Image {
            path,
            scale,
            offset,
            wrap,
        } => {
            let m = ImageMapDesc {
                path,
                scale,
                offset,
                wrap,
            };
            Texture::Image(image_map(c, field, &m, true, res)?)
        }
        TextureDesc::Noise {
            a,
            b,
            scale,
            octaves: o,
        } => Texture::Noise {
            a: c.color(&f("a"), *a)?,
            b: c.color(&f("b"), *b)?,
            scale: c.positive(&f("scale"), *scale)?,
            octaves: octaves(c, &f("octaves"), *o)?,
        },
        TextureDesc::Marble {
            a,
            b,
            scale,
            turbulence,
            octaves: o,
        } => Texture::Marble {
            a: c.color(&f("a"), *a)?,
            b: c.color(&f("b"), *b)?,
            scale: c.positive(&f("scale"), *scale)?,
            turbulence: c.range(&f("turbulence"), *turbulence, 0.0, f32::MAX)?,
            octaves: octaves(c, &f("octaves"), *o)?,
        },
        TextureDesc::Wood {
            a,
            b,
            scale,
            turbulence,
        } => Texture::Wood {
            a: c.color(&f("a"), *a)?,
            b: c.color(&f("b"), *b)?,
            scale: c.positive(&f("scale"), *scale)?,
            turbulence: c.range(&f("turbulence"), *turbulence, 0.0, f32::MAX)?,
        },
    })
}

fn bump(c: &Ctx, d: &BumpDesc, res: &mut Resources) -> Result<Bump> {
    Ok(match d {
        BumpDesc::Noise {
            scale,
            octaves: o,
            strength,
        } => Bump::Noise {
            scale: c.positive("bump.scale", *scale)?,
            octaves: octaves(c, "bump.octaves", *o)?,
            strength: c.range("bump.strength", *strength, 0.0, f32::MAX)?,
        },
        BumpDesc::Height {
            path,
            scale,
            offset,
            wrap,
            strength,
        }
        | BumpDesc::Normal {
            path,
            scale,
            offset,
            wrap,
            strength,
        } => {
            let m = ImageMapDesc {
                path,
                scale,
                offset,
                wrap,
            };
            let map = image_map(c, "bump", &m, false, res)?;
            let strength = c.range("bump.strength", *strength, 0.0, f32::MAX)?;
            match d {
                BumpDesc::Height { .. } => Bump::Height { map, strength },
                _ => Bump::Normal { map, strength },
            }
        }
    })
}

pub(super) fn material(d: &MaterialDesc, path: &Path, res: &mut Resources) -> Result<Material> {
    let c = Ctx {
        path,
        context: format!("material {}", crate::error::quoted(&d.name)),
    };
    let mirror = c.color("mirror", d.mirror)?;
    if mirror.max_element() > MAX_FRACTION {
        return Err(c.err(
            "mirror",
            format!("components must be <= {MAX_FRACTION}, got {:?}", d.mirror),
        ));
    }
    Ok(Material {
        diffuse: texture(&c, "diffuse", &d.diffuse, res)?,
        specular_map: d
            .specular_map
            .as_ref()
            .map(|t| texture(&c, "specular_map", t, res))
            .transpose()?,
        mirror_map: d
            .mirror_map
            .as_ref()
            .map(|t| texture(&c, "mirror_map", t, res))
            .transpose()?,
        bump: d.bump.as_ref().map(|b| bump(&c, b, res)).transpose()?,
        specular: c.range("specular", d.specular, 0.0, f32::MAX)?,
        shininess: c.positive("shininess", d.shininess)?,
        mirror,
        transparency: c.range("transparency", d.transparency, MIN_FRACTION, MAX_FRACTION)?,
        ior: c.positive("ior", d.ior)?,
        roughness: c.range("roughness", d.roughness, MIN_FRACTION, MAX_FRACTION)?,
        emission: c.color("emission", d.emission)?,
        emit_back: true,
        light: None,
    })
}
