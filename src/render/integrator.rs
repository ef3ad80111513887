//! Whitted recursive ray tracing (Whitted 1980): local Blinn–Phong shading with shadow
//! rays per light, recursive mirror reflection, and refraction by Snell's law with
//! Fresnel weighting and total internal reflection. The ray tree ends at the maximum depth
//! or when a ray's weight (the product of the coefficients along its path) is too small
//! to notice.

use super::RayStats;
use crate::accel::{NO_PRIM, PrimId};
use crate::frame::FrameSnapshot;
use crate::math::{Ray, Vec3A, offset_ray_origin};
use crate::sampling::Sampler;
use crate::shading::material::{fresnel_dielectric, reflect, refract};

/// Per-tile mutable state: created once per tile, never per ray.
pub struct Scratch {
    /// Last occluder found for each light (the shadow cache).
    pub shadow_cache: Vec<PrimId>,
    /// Ray counters.
    pub stats: RayStats,
}

impl Scratch {
    /// Scratch for a frame with `lights` lights.
    pub fn new(lights: usize) -> Scratch {
        Scratch {
            shadow_cache: vec![NO_PRIM; lights],
            stats: RayStats::default(),
        }
    }
}

/// Which kind of ray is being traced (for the counters).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Camera,
    Reflection,
    Refraction,
}

/// Radiance along a camera ray.
#[inline]
pub fn trace_camera_ray(
    snap: &FrameSnapshot,
    ray: &Ray,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    radiance(snap, ray, 0, 1.0, Kind::Camera, sampler, scratch)
}

#[allow(clippy::only_used_in_recursion)] // the sampler feeds distribution effects
fn radiance(
    snap: &FrameSnapshot,
    ray: &Ray,
    depth: u32,
    weight: f32,
    kind: Kind,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    match kind {
        Kind::Camera => scratch.stats.camera += 1,
        Kind::Reflection => scratch.stats.reflection += 1,
        Kind::Refraction => scratch.stats.refraction += 1,
    }
    let geom = &snap.geometry;
    let settings = &snap.settings;
    let Some(hit) = geom.intersect(ray) else {
        return settings.background;
    };
    let s = geom.surface(ray, &hit);
    let m = &snap.materials[s.material as usize];
    let wo = -ray.dir.normalize();

    // Orient both normals towards the incoming ray; remember which side it came from.
    let outside = s.n_geom.dot(wo) >= 0.0;
    let (n_g, mut n_s) = if outside {
        (s.n_geom, s.n_shading)
    } else {
        (-s.n_geom, -s.n_shading)
    };
    if n_s.dot(wo) <= 0.0 {
        // Interpolated normals can face away from the viewer near silhouettes.
        n_s = n_g;
    }

    let mut l = m.emission;

    // Local illumination: ambient + per light diffuse and Blinn–Phong specular.
    let kd = m.diffuse.eval(s.uv) * (1.0 - m.transparency);
    l += settings.ambient * kd;
    let p_out = offset_ray_origin(s.p, n_g);
    if kd.max_element() > 0.0 || m.specular > 0.0 {
        for (i, light) in snap.lights.iter().enumerate() {
            let ls = light.sample(p_out);
            let cos = n_s.dot(ls.wi);
            // The geometric test keeps shading normals from leaking light through surfaces.
            if cos <= 0.0 || n_g.dot(ls.wi) <= 0.0 || ls.irradiance.max_element() <= 0.0 {
                continue;
            }
            scratch.stats.shadow += 1;
            let shadow = Ray {
                origin: p_out,
                dir: ls.wi,
                time: ray.time,
                t_max: ls.distance,
            };
            if geom.occluded(&shadow, &mut scratch.shadow_cache[i]) {
                continue;
            }
            let h = (ls.wi + wo).normalize();
            let spec = m.specular * n_s.dot(h).max(0.0).powf(m.shininess);
            l += ls.irradiance * (kd * cos + Vec3A::splat(spec));
        }
    }

    if depth >= settings.max_depth {
        return l;
    }

    // Reflection and refraction weights (Fresnel for transparent materials).
    let mut kr = m.mirror;
    let mut kt = 0.0;
    let mut refracted = None;
    if m.transparency > 0.0 {
        let eta = if outside { m.ior } else { 1.0 / m.ior };
        let cos_i = wo.dot(n_s);
        let f = fresnel_dielectric(cos_i, eta);
        kr += Vec3A::splat(m.transparency * f);
        kt = m.transparency * (1.0 - f);
        if kt > 0.0 {
            refracted = refract(wo, n_s, eta).filter(|t| t.dot(n_g) < 0.0);
        }
    }

    let wr = weight * kr.max_element();
    if wr >= settings.min_weight && wr > 0.0 {
        let mut dir = reflect(wo, n_s);
        if dir.dot(n_g) <= 0.0 {
            dir = reflect(wo, n_g);
        }
        let r = Ray::new(p_out, dir, ray.time);
        l += kr * radiance(snap, &r, depth + 1, wr, Kind::Reflection, sampler, scratch);
    }
    if let Some(dir) = refracted {
        let wt = weight * kt;
        if wt >= settings.min_weight {
            let r = Ray::new(offset_ray_origin(s.p, -n_g), dir, ray.time);
            l += kt * radiance(snap, &r, depth + 1, wt, Kind::Refraction, sampler, scratch);
        }
    }
    l
}
