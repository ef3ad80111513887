//! Conversion of the materials section: textures, image maps (one description for image
//! textures and height/normal maps), bumps and materials, validated field by field.

use std::path::Path;

use super::convert::{checked_track, color_track, scalar_track};
use super::format::*;
use super::resources::Resources;
use super::validate::Ctx;
use crate::error::Result;
use crate::math::{Vec2, Vec3A};
use crate::shading::image::Wrap;
use crate::shading::keys::image_maps;
use crate::shading::texture::ImageMap;
use crate::shading::{Bump, Material, MaterialKeys, Texture};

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

/// A colour of a texture: each component within `0..=MAX_COEFFICIENT`.
fn coefficient(c: &Ctx, field: &str, v: Rgb) -> Result<Vec3A> {
    let col = c.color(field, v)?;
    if col.max_element() > MAX_COEFFICIENT {
        return Err(c.err(
            field,
            format!("components must be <= {MAX_COEFFICIENT}, got {v:?}"),
        ));
    }
    Ok(col)
}

fn texture(c: &Ctx, field: &str, t: &TextureDesc, res: &mut Resources) -> Result<Texture> {
    let f = |name: &str| format!("{field}.{name}");
    Ok(match t {
        TextureDesc::Rgb(r, g, b) => Texture::Constant(coefficient(c, field, [*r, *g, *b])?),
        TextureDesc::Checker { even, odd, size } => Texture::Checker {
            even: coefficient(c, &f("even"), *even)?,
            odd: coefficient(c, &f("odd"), *odd)?,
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
            a: coefficient(c, &f("a"), *a)?,
            b: coefficient(c, &f("b"), *b)?,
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
            a: coefficient(c, &f("a"), *a)?,
            b: coefficient(c, &f("b"), *b)?,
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
            a: coefficient(c, &f("a"), *a)?,
            b: coefficient(c, &f("b"), *b)?,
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

/// A Blinn–Phong exponent: positive, at most `MAX_SHININESS`.
fn shininess(c: &Ctx, v: f32) -> Result<f32> {
    let v = c.positive("shininess", v)?;
    if v > MAX_SHININESS {
        return Err(c.err(
            "shininess",
            format!("must be <= {MAX_SHININESS:e}, got {v:e}"),
        ));
    }
    Ok(v)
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
    let tint = c.color("tint", d.tint)?;
    if tint.max_element() > MAX_FRACTION {
        return Err(c.err(
            "tint",
            format!("components must be <= {MAX_FRACTION}, got {:?}", d.tint),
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
        emission_map: d
            .emission_map
            .as_ref()
            .map(|t| texture(&c, "emission_map", t, res))
            .transpose()?,
        bump: d.bump.as_ref().map(|b| bump(&c, b, res)).transpose()?,
        specular: c.range("specular", d.specular, 0.0, MAX_COEFFICIENT)?,
        shininess: shininess(&c, d.shininess)?,
        mirror,
        transparency: c.range("transparency", d.transparency, MIN_FRACTION, MAX_FRACTION)?,
        ior: c.positive("ior", d.ior)?,
        tint,
        filters_shadows: d.shadow == ShadowDesc::Filtered,
        roughness: c.range("roughness", d.roughness, MIN_FRACTION, MAX_FRACTION)?,
        emission: c.color("emission", d.emission)?,
        emit_back: true,
        light: None,
    })
}

/// The tracks on a material's values, if it has any, checked against the material `m`
/// they animate.
pub(super) fn material_keys(
    d: &MaterialDesc,
    m: &mut Material,
    path: &Path,
) -> Result<Option<MaterialKeys>> {
    let Some(a) = &d.animate else {
        return Ok(None);
    };
    let c = Ctx {
        path,
        context: format!("material {}", crate::error::quoted(&d.name)),
    };
    let fraction = |f: &str, v: f32| c.range(f, v, MIN_FRACTION, MAX_FRACTION);
    let colors = |field: &str, t: &Option<TrackDesc>, most: f32| {
        t.as_ref()
            .map(|t| {
                color_track(&c, field, t, &|f, v| {
                    let col = c.color(f, v)?;
                    if col.max_element() > most {
                        return Err(c.err(f, format!("components must be <= {most}, got {v:?}")));
                    }
                    Ok(col)
                })
            })
            .transpose()
    };
    let numbers =
        |field: &str, t: &Option<ScalarTrackDesc>, check: &dyn Fn(&str, f32) -> Result<f32>| {
            t.as_ref()
                .map(|t| scalar_track(&c, field, t, check))
                .transpose()
        };
    if a.diffuse.is_some() && !matches!(m.diffuse, Texture::Constant(_)) {
        return Err(c.err(
            "animate.diffuse",
            "keys a constant colour: the material's `diffuse` must be `Rgb(..)`, not a texture",
        ));
    }
    let texture_offset = match &a.texture_offset {
        None => None,
        Some(t) => {
            if image_maps(m).next().is_none() {
                return Err(c.err(
                    "animate.texture_offset",
                    "moves the material's images, and it has none (an `Image` texture or a height or normal map)",
                ));
            }
            Some(checked_track(
                &c,
                "animate.texture_offset",
                t.keys.iter().map(|k| (k.time, [k.value.0, k.value.1, 0.0])),
                t.interpolation,
                &|f, v| {
                    let p = c.coord(f, v)?;
                    Ok(crate::math::Vec3::from(p))
                },
            )?)
        }
    };
    Ok(Some(MaterialKeys {
        diffuse: colors("animate.diffuse", &a.diffuse, MAX_COEFFICIENT)?,
        mirror: colors("animate.mirror", &a.mirror, MAX_FRACTION)?,
        emission: colors("animate.emission", &a.emission, f32::MAX)?,
        specular: numbers("animate.specular", &a.specular, &|f, v| {
            c.range(f, v, 0.0, MAX_COEFFICIENT)
        })?,
        roughness: numbers("animate.roughness", &a.roughness, &fraction)?,
        transparency: numbers("animate.transparency", &a.transparency, &fraction)?,
        ior: numbers("animate.ior", &a.ior, &|f, v| c.positive(f, v))?,
        texture_offset,
    }))
}
