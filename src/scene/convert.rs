//! Conversion of the render, camera, light, entity (shape, transform, motion) sections
//! from format values to the engine's types, validated field by field: errors name the
//! section or entity and the field.

use std::path::Path;
use std::sync::Arc;

use super::format::*;
use super::resources::{Resources, mesh_key};
use super::validate::{Ctx, validate_settings};
use crate::camera::{CameraSetup, Projection};
use crate::ecs::components::{Motion, Shape, Transform};
use crate::error::Result;
use crate::frame::RenderSettings;
use crate::geometry::Mesh;
use crate::geometry::triangle;
use crate::math::{Quat, Vec2, Vec3, Vec3A};
use crate::motion::{Interpolation, Keys, Track};
use crate::sampling::filter::PixelFilter;
use crate::shading::{Light, LightKeys, Material, Texture};

pub(super) fn settings(r: &RenderDesc, path: &Path) -> Result<RenderSettings> {
    let c = Ctx {
        path,
        context: "render".into(),
    };
    let radius = |v: f32| c.range("filter.radius", v, MIN_FILTER_RADIUS, MAX_FILTER_RADIUS);
    let filter = match r.filter {
        FilterDesc::Box => PixelFilter::Box,
        FilterDesc::Triangle { radius: r } => PixelFilter::Triangle { radius: radius(r)? },
        FilterDesc::Gaussian { radius: r, alpha } => PixelFilter::Gaussian {
            radius: radius(r)?,
            alpha: c.positive("filter.alpha", alpha)?,
        },
        FilterDesc::Mitchell {
            radius: r,
            b,
            c: cc,
        } => PixelFilter::Mitchell {
            radius: radius(r)?,
            b: c.range("filter.b", b, MIN_FRACTION, MAX_FRACTION)?,
            c: c.range("filter.c", cc, MIN_FRACTION, MAX_FRACTION)?,
        },
        FilterDesc::BlackmanHarris { radius: r } => {
            PixelFilter::BlackmanHarris { radius: radius(r)? }
        }
    };
    let clamp = c.range("clamp_indirect", r.clamp_indirect, 0.0, f32::MAX)?;
    let s = RenderSettings {
        width: r.width,
        height: r.height,
        spp: r.samples,
        max_depth: r.max_depth,
        min_weight: c.range("min_weight", r.min_weight, MIN_FRACTION, MAX_FRACTION)?,
        fps: c.range("fps", r.fps, MIN_FPS, MAX_FPS)?,
        frames: r.frames.map_or(0..1, |f| f.start..f.end),
        seed: r.seed,
        background: c.color("background", r.background)?,
        ambient: c.color("ambient", r.ambient)?,
        alpha: r.alpha,
        view: crate::film::View {
            exposure: c.range("exposure", r.exposure, MIN_EXPOSURE, MAX_EXPOSURE)?,
            curve: match r.view {
                ViewDesc::Clamp => crate::film::ToneCurve::Clamp,
                ViewDesc::Reinhard => crate::film::ToneCurve::Reinhard,
                ViewDesc::Aces => crate::film::ToneCurve::Aces,
            },
        },
        filter,
        filter_textures: r.filter_textures,
        clamp_indirect: if clamp > 0.0 { clamp } else { f32::INFINITY },
    };
    validate_settings(&s, path)?;
    Ok(s)
}

pub(super) fn camera(d: &CameraDesc, path: &Path) -> Result<CameraSetup> {
    let c = Ctx {
        path,
        context: "camera".into(),
    };
    let position = c.coord("position", d.position)?;
    let look_at = c.coord("look_at", d.look_at)?;
    let forward = c
        .direction("look_at", (look_at - position).to_array())
        .map_err(|_| c.err("look_at", "must differ from position"))?;
    let up = c.direction("up", d.up)?;
    if forward.cross(up).length() < 1e-6 {
        return Err(c.err("up", "must not be parallel to the view direction"));
    }
    let fov = c.finite("fov", d.fov)?;
    if !(fov > MIN_FOV && fov < MAX_FOV) {
        return Err(c.err(
            "fov",
            format!("must be between {MIN_FOV} and {MAX_FOV} degrees, got {fov}"),
        ));
    }
    let aperture = c.range("aperture", d.aperture, 0.0, MAX_COORD)?;
    let projection = match d.projection {
        ProjectionDesc::Perspective => Projection::Perspective,
        ProjectionDesc::Orthographic { height } => Projection::Orthographic {
            height: c.length("projection.height", height)?,
        },
        ProjectionDesc::Panoramic => Projection::Panoramic,
    };
    let lens = aperture > 0.0
        || d.motion.as_ref().is_some_and(|m| {
            m.aperture
                .as_ref()
                .is_some_and(|t| t.keys.iter().any(|k| k.value > 0.0))
        });
    if lens && projection != Projection::Perspective {
        return Err(c.err(
            "aperture",
            "a thin lens needs the Perspective projection (set aperture to 0)",
        ));
    }
    let focus_distance = match d.focus_distance {
        Some(f) => Some(c.length("focus_distance", f)?),
        None => None,
    };
    let motion = d.motion.clone().unwrap_or_default();
    let position_track = motion
        .position
        .as_ref()
        .map(|t| vec_track(&c, "motion.position", t, Key::Coord))
        .transpose()?;
    let look_at_track = motion
        .look_at
        .as_ref()
        .map(|t| vec_track(&c, "motion.look_at", t, Key::Coord))
        .transpose()?;
    let scalar =
        |field: &str, t: &Option<ScalarTrackDesc>, check: &dyn Fn(&str, f32) -> Result<f32>| {
            t.as_ref()
                .map(|t| scalar_track(&c, field, t, check))
                .transpose()
        };
    let fov_track = scalar("motion.fov", &motion.fov, &|f, v| {
        if v > MIN_FOV && v < MAX_FOV {
            Ok(v)
        } else {
            Err(c.err(
                f,
                format!("must be > {MIN_FOV} and < {MAX_FOV} degrees, got {v}"),
            ))
        }
    })?;
    let aperture_track = scalar("motion.aperture", &motion.aperture, &|f, v| {
        c.range(f, v, 0.0, MAX_COORD)
    })?;
    let focus_track = scalar("motion.focus_distance", &motion.focus_distance, &|f, v| {
        c.length(f, v)
    })?;
    let fraction = |f: &str, v: f32| c.range(f, v, MIN_FRACTION, MAX_FRACTION);
    let shutter_open_track = scalar("motion.shutter_open", &motion.shutter_open, &fraction)?;
    let shutter_close_track = scalar("motion.shutter_close", &motion.shutter_close, &fraction)?;
    let open = c.range("shutter.open", d.shutter.open, MIN_FRACTION, MAX_FRACTION)?;
    let close = c.range("shutter.close", d.shutter.close, MIN_FRACTION, MAX_FRACTION)?;
    if close < open {
        return Err(c.err(
            "shutter",
            format!("close ({close}) must not be before open ({open})"),
        ));
    }
    Ok(CameraSetup {
        position,
        look_at,
        up,
        fov,
        projection,
        aperture,
        focus_distance,
        shutter_open: open,
        shutter_close: close,
        position_track,
        look_at_track,
        fov_track,
        aperture_track,
        focus_track,
        shutter_open_track,
        shutter_close_track,
    })
}

/// A keyed number, validated key by key by `check`, as a track of its `x` component.
pub(super) fn scalar_track(
    c: &Ctx,
    field: &str,
    t: &ScalarTrackDesc,
    check: &dyn Fn(&str, f32) -> Result<f32>,
) -> Result<Track<Vec3>> {
    checked_track(
        c,
        field,
        t.keys.iter().map(|k| (k.time, [k.value, 0.0, 0.0])),
        t.interpolation,
        &|f, v| Ok(Vec3::new(check(f, v[0])?, 0.0, 0.0)),
    )
}

/// A keyed colour, validated key by key by `check`.
pub(super) fn color_track(
    c: &Ctx,
    field: &str,
    t: &TrackDesc,
    check: &dyn Fn(&str, Rgb) -> Result<Vec3A>,
) -> Result<Track<Vec3>> {
    checked_track(
        c,
        field,
        t.keys.iter().map(|k| (k.time, k.value)),
        t.interpolation,
        &|f, v| check(f, v).map(Vec3::from),
    )
}

/// A track of `(time, value)` keys: at least one, times finite and strictly increasing,
/// each value passing `check` (which names `field.keys[i].value` in its error).
pub(super) fn checked_track(
    c: &Ctx,
    field: &str,
    keys: impl Iterator<Item = (f32, V3)>,
    interpolation_desc: InterpolationDesc,
    check: &dyn Fn(&str, V3) -> Result<Vec3>,
) -> Result<Track<Vec3>> {
    let mut out: Vec<(f32, Vec3)> = Vec::new();
    for (i, (time, value)) in keys.enumerate() {
        let time = c.finite(&format!("{field}.keys[{i}].time"), time)?;
        let value = check(&format!("{field}.keys[{i}].value"), value)?;
        if let Some(&(prev, _)) = out.last()
            && time <= prev
        {
            return Err(c.err(
                &format!("{field}.keys[{i}].time"),
                format!("key times must increase, got {time} after {prev}"),
            ));
        }
        out.push((time, value));
    }
    if out.is_empty() {
        return Err(c.err(field, "a track needs at least one key"));
    }
    Ok(Track {
        keys: out,
        interpolation: interpolation(interpolation_desc),
        tangents: Vec::new(),
    })
}

/// What a track's key values are, for their range check.
#[derive(Clone, Copy)]
enum Key {
    Coord,
    Angle,
    Scale,
}

/// Validates a track: keys present, finite, strictly increasing in time, values in the
/// working range of their kind.
fn track_keys(c: &Ctx, field: &str, t: &TrackDesc, kind: Key) -> Result<Vec<(f32, Vec3)>> {
    let track = checked_track(
        c,
        field,
        t.keys.iter().map(|k| (k.time, k.value)),
        t.interpolation,
        &|f, v| {
            Ok(Vec3::from(match kind {
                Key::Coord => c.coord(f, v)?,
                Key::Angle => c.angles(f, v)?,
                Key::Scale => c.scale(f, v)?,
            }))
        },
    )?;
    Ok(track.keys)
}

fn interpolation(i: InterpolationDesc) -> Interpolation {
    match i {
        InterpolationDesc::Linear => Interpolation::Linear,
        InterpolationDesc::Smooth => Interpolation::Smooth,
        InterpolationDesc::Step => Interpolation::Step,
    }
}

fn vec_track(c: &Ctx, field: &str, t: &TrackDesc, kind: Key) -> Result<Track<Vec3>> {
    Ok(Track {
        keys: track_keys(c, field, t, kind)?,
        interpolation: interpolation(t.interpolation),
        tangents: Vec::new(),
    })
}

fn euler_degrees(r: Vec3) -> Quat {
    Quat::from_rotation_z(r.z.to_radians())
        * Quat::from_rotation_y(r.y.to_radians())
        * Quat::from_rotation_x(r.x.to_radians())
}

/// `rotation_keys`: how many rotation keys the scene may still add (the budget is for the
/// whole scene, so many tracks cannot add up to an unbounded allocation).
pub(super) fn motion(c: &Ctx, m: &MotionDesc, rotation_keys: &mut usize) -> Result<Motion> {
    let rotation = match &m.rotate {
        Some(t) => {
            let authored = track_keys(c, "motion.rotate", t, Key::Angle)?;
            // Slerp takes the short arc, so a turn of 180° or more between two keys would
            // be lost (0° -> 360° is no motion at all). Linear tracks get sub-keys at most
            // 90° apart, interpolated in Euler angles as authored; smooth tracks, whose
            // easing is per segment, must be keyed less than 180° apart.
            let mut keys: Vec<(f32, Vec3)> = Vec::with_capacity(authored.len());
            for (i, &(time, e)) in authored.iter().enumerate() {
                if let Some(&(t0, e0)) = keys.last() {
                    let turn = (e - e0).abs().max_element();
                    if matches!(t.interpolation, InterpolationDesc::Smooth)
                        && turn >= MAX_SMOOTH_TURN
                    {
                        return Err(c.err(
                            &format!("motion.rotate.keys[{i}].value"),
                            format!("turns {turn}° from the previous key: keys of a Smooth rotation must be less than {MAX_SMOOTH_TURN}° apart (add keys, or use Linear)"),
                        ));
                    }
                    // A step holds each key: nothing in between to follow.
                    let steps = if matches!(t.interpolation, InterpolationDesc::Step) {
                        1
                    } else {
                        (turn / 90.0).ceil().max(1.0) as usize
                    };
                    if steps > *rotation_keys {
                        return Err(c.err(
                            &format!("motion.rotate.keys[{i}].value"),
                            format!("the scene's rotations turn too far: split into steps of at most 90° they need more than {MAX_ROTATION_KEYS} keys in all (use angular_velocity for a steady spin)"),
                        ));
                    }
                    *rotation_keys -= steps;
                    for s in 1..steps {
                        let f = s as f32 / steps as f32;
                        keys.push((t0 + (time - t0) * f, e0.lerp(e, f)));
                    }
                }
                keys.push((time, e));
            }
            // Keep consecutive keys in the same hemisphere so slerp takes the short arc.
            let mut quats: Vec<(f32, Quat)> = Vec::with_capacity(keys.len());
            for (time, e) in keys {
                let mut q = euler_degrees(e);
                if let Some(&(_, prev)) = quats.last()
                    && prev.dot(q) < 0.0
                {
                    q = -q;
                }
                quats.push((time, q));
            }
            Some(Track {
                keys: quats,
                interpolation: interpolation(t.interpolation),
                tangents: Vec::new(),
            })
        }
        None => None,
    };
    let keys = Keys {
        translation: m
            .translate
            .as_ref()
            .map(|t| vec_track(c, "motion.translate", t, Key::Coord))
            .transpose()?,
        rotation,
        scale: m
            .scale
            .as_ref()
            .map(|t| vec_track(c, "motion.scale", t, Key::Scale))
            .transpose()?,
    };
    let keyed = keys.translation.is_some() || keys.rotation.is_some() || keys.scale.is_some();
    Ok(Motion {
        velocity: Vec3::from(c.coord("motion.velocity", m.velocity)?),
        angular_velocity: Vec3::from(c.angles("motion.angular_velocity", m.angular_velocity)?)
            .to_array()
            .map(f32::to_radians)
            .into(),
        keys: keyed.then(|| Arc::new(keys)),
    })
}

pub(super) fn light(i: usize, d: &LightDesc, path: &Path) -> Result<Light> {
    light_in(
        &Ctx {
            path,
            context: format!("light {i}"),
        },
        d,
    )
}

/// A light in the space of `c`'s subject (the world, or an entity's object space).
pub(super) fn light_in(c: &Ctx, d: &LightDesc) -> Result<Light> {
    Ok(match d {
        LightDesc::Point {
            position,
            color,
            intensity,
            ..
        } => Light::Point {
            position: c.coord("position", *position)?,
            intensity: c.radiance(*color, *intensity)?,
        },
        LightDesc::Spot {
            position,
            direction,
            outer,
            inner,
            color,
            intensity,
            ..
        } => {
            let outer = *outer;
            if !(outer > MIN_SPOT_ANGLE && outer <= MAX_SPOT_ANGLE) {
                return Err(c.err(
                    "outer",
                    format!("{outer} must be > {MIN_SPOT_ANGLE} and <= {MAX_SPOT_ANGLE} degrees"),
                ));
            }
            let inner = c.range("inner", *inner, 0.0, MAX_SPOT_ANGLE)?.min(outer);
            Light::Spot {
                position: c.coord("position", *position)?,
                direction: c.direction("direction", *direction)?,
                intensity: c.radiance(*color, *intensity)?,
                cos_outer: outer.to_radians().cos(),
                cos_inner: inner.to_radians().cos(),
            }
        }
        LightDesc::Directional {
            direction,
            color,
            intensity,
            ..
        } => Light::Directional {
            direction: c.direction("direction", *direction)?,
            irradiance: c.radiance(*color, *intensity)?,
        },
        LightDesc::Rect {
            position,
            normal,
            size,
            color,
            intensity,
            samples,
            ..
        } => {
            let center = c.coord("position", *position)?;
            let normal = c.direction("normal", *normal)?;
            let w = c.length("size", size.0)?;
            let h = c.length("size", size.1)?;
            let hint = if normal.cross(Vec3A::Y).length() < 1e-3 {
                Vec3A::Z
            } else {
                Vec3A::Y
            };
            let du = hint.cross(normal).normalize() * w;
            let dv = normal.cross(du).normalize() * h;
            let radiance = c.radiance(*color, *intensity)?;
            if !(radiance * (w * h)).is_finite() {
                return Err(c.err("intensity", "the light's power (radiance × area) overflows"));
            }
            Light::Rect {
                corner: center - 0.5 * (du + dv),
                edge_u: du,
                edge_v: dv,
                normal,
                radiance_area: radiance * (w * h),
                radiance,
                samples: c.int_range("samples", *samples, MIN_LIGHT_SAMPLES, MAX_LIGHT_SAMPLES)?,
            }
        }
        LightDesc::Sphere {
            position,
            radius,
            color,
            intensity,
            samples,
            ..
        } => Light::Sphere {
            center: c.coord("position", *position)?,
            radius: c.length("radius", *radius)?,
            radiance: c.radiance(*color, *intensity)?,
            samples: c.int_range("samples", *samples, MIN_LIGHT_SAMPLES, MAX_LIGHT_SAMPLES)?,
        },
    })
}

/// The tracks on a light's colour and intensity, if it has any; `surface` is the
/// material of its visible surface.
pub(super) fn light_keys(
    c: &Ctx,
    d: &LightDesc,
    surface: Option<u32>,
) -> Result<Option<LightKeys>> {
    let (LightDesc::Point {
        color,
        intensity,
        animate,
        ..
    }
    | LightDesc::Spot {
        color,
        intensity,
        animate,
        ..
    }
    | LightDesc::Directional {
        color,
        intensity,
        animate,
        ..
    }
    | LightDesc::Rect {
        color,
        intensity,
        animate,
        ..
    }
    | LightDesc::Sphere {
        color,
        intensity,
        animate,
        ..
    }) = d;
    let Some(a) = animate else {
        return Ok(None);
    };
    let color_keys = a
        .color
        .as_ref()
        .map(|t| color_track(c, "animate.color", t, &|f, v| c.color(f, v)))
        .transpose()?;
    let intensity_keys = a
        .intensity
        .as_ref()
        .map(|t| {
            scalar_track(c, "animate.intensity", t, &|f, v| {
                c.range(f, v, 0.0, f32::MAX)
            })
        })
        .transpose()?;
    if color_keys.is_none() && intensity_keys.is_none() {
        return Ok(None);
    }
    Ok(Some(LightKeys {
        color_keys,
        intensity_keys,
        color: Vec3A::from_array(*color),
        intensity: *intensity,
        surface,
    }))
}

/// The visible surface of an area light: its shape, transform and emissive material.
pub(super) fn light_geometry(index: u32, light: &Light) -> Option<(Shape, Transform, Material)> {
    let emitter = |radiance: Vec3A, emit_back: bool| Material {
        diffuse: Texture::Constant(Vec3A::ZERO),
        emission: radiance,
        emit_back,
        light: Some(index),
        ..Material::default()
    };
    match *light {
        Light::Rect {
            corner,
            edge_u,
            edge_v,
            radiance,
            ..
        } => {
            // Counter-clockwise seen from the emitting side (u x v points along the normal).
            let positions = vec![
                corner,
                corner + edge_u,
                corner + edge_u + edge_v,
                corner + edge_v,
            ];
            let mesh = Mesh::new(positions, vec![], vec![], vec![[0, 1, 2], [0, 2, 3]]).ok()?;
            Some((
                Shape::Mesh(Arc::new(mesh)),
                Transform::IDENTITY,
                emitter(radiance, false),
            ))
        }
        Light::Sphere {
            center,
            radius,
            radiance,
            ..
        } => Some((
            Shape::Sphere { radius },
            Transform {
                translation: center.into(),
                ..Transform::IDENTITY
            },
            emitter(radiance, true),
        )),
        _ => None,
    }
}

pub(super) fn shape(c: &Ctx, d: &ShapeDesc, res: &mut Resources) -> Result<Shape> {
    Ok(match d {
        ShapeDesc::Obj { path } => {
            let (file, bytes, key) = res.file(c, "shape.path", path, 0)?;
            let mut noticed = Vec::new();
            let mesh = res
                .meshes
                .get_or_build(key, || {
                    let (mesh, w) = super::obj::parse(&file, &String::from_utf8_lossy(&bytes))?;
                    noticed = w;
                    Ok(mesh)
                })
                .map_err(|e: String| c.err("shape.path", e))?;
            // The file's warnings once a load, also when its mesh was read by an earlier
            // load (`kinescope watch`), naming the file as this load reached it.
            for note in res.mesh_warnings(key, noticed) {
                res.warnings.push(format!("{}: {note}", file.display()));
            }
            Shape::Mesh(mesh)
        }
        ShapeDesc::Gltf { .. } => {
            // Expanded into its node tree before the entities are converted.
            return Err(c.err("shape", "a glTF shape was not expanded"));
        }
        ShapeDesc::Sphere { radius } => Shape::Sphere {
            radius: c.length("shape.radius", *radius)?,
        },
        ShapeDesc::Plane { normal } => Shape::Plane {
            normal: c.direction("shape.normal", *normal)?.into(),
        },
        ShapeDesc::Triangle { a, b, c: cc } => {
            let v = [
                c.coord("shape.a", *a)?,
                c.coord("shape.b", *b)?,
                c.coord("shape.c", *cc)?,
            ];
            if triangle::normal(v[0], v[1], v[2]).is_none() {
                return Err(c.err("shape", "triangle is degenerate (zero area)"));
            }
            Shape::Triangle {
                v: v.map(Vec3::from),
            }
        }
        ShapeDesc::Box { min, max } => {
            let (lo, hi) = (c.coord("shape.min", *min)?, c.coord("shape.max", *max)?);
            if lo.cmpge(hi).any() {
                return Err(c.err(
                    "shape",
                    format!("box max {max:?} must exceed min {min:?} on every axis"),
                ));
            }
            Shape::Cuboid {
                min: lo.into(),
                max: hi.into(),
            }
        }
        ShapeDesc::Mesh {
            positions,
            triangles,
            normals,
            uvs,
        } => {
            // The field is named (a String made) only for the value that fails.
            let inside = |v: &[f32]| v.iter().all(|x| x.is_finite() && x.abs() <= MAX_COORD);
            if let Some(i) = positions.iter().position(|p| !inside(p)) {
                c.coord(&format!("shape.positions[{i}]"), positions[i])?;
            }
            if let Some(i) = uvs.iter().position(|uv| !inside(uv)) {
                let uv = uvs[i];
                return Err(c.err(
                    &format!("shape.uvs[{i}]"),
                    if uv.iter().all(|x| x.is_finite()) {
                        format!("{uv:?} is outside the working range: components must be within ±{MAX_COORD:e}")
                    } else {
                        format!("must be finite, got {uv:?}")
                    },
                ));
            }
            let key = mesh_key(positions, triangles, normals, uvs);
            let mesh = res
                .meshes
                .get_or_build(key, || {
                    Mesh::new(
                        positions.iter().map(|p| Vec3A::from_array(*p)).collect(),
                        normals.iter().map(|p| Vec3A::from_array(*p)).collect(),
                        uvs.iter().map(|p| Vec2::from_array(*p)).collect(),
                        triangles.clone(),
                    )
                })
                .map_err(|e| c.err("shape", e.to_string()))?;
            Shape::Mesh(mesh)
        }
    })
}

pub(super) fn transform(c: &Ctx, d: &TransformDesc) -> Result<Transform> {
    let translation = Vec3::from(c.coord("transform.translate", d.translate)?);
    let r = Vec3::from(c.angles("transform.rotate", d.rotate)?);
    let scale = Vec3::from(c.scale("transform.scale", d.scale)?);
    let rotation = euler_degrees(r);
    Ok(Transform {
        translation,
        rotation,
        scale,
    })
}
