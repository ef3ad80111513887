//! Whitted recursive ray tracing (Whitted 1980) extended with distribution ray tracing
//! (Cook, Porter and Carpenter 1984): local shading with shadow rays per light (many per
//! area light, for soft shadows), recursive mirror reflection, and refraction by Snell's
//! law with Fresnel weighting and total internal reflection; rough surfaces spread their
//! reflection and refraction rays over a GGX lobe. Every random decision draws from the
//! camera sample's [`Sampler`], and secondary rays inherit the sample's time. The ray tree ends at the maximum depth
//! or when a ray's weight (the product of the coefficients along its path) is too small
//! to notice.

use std::f32::consts::FRAC_1_PI;

use super::RayStats;
use crate::accel::{Occluder, SceneHit};
use crate::frame::FrameSnapshot;
use crate::math::{Ray, Vec2, Vec3A, offset_ray_origin};
use crate::sampling::Sampler;
use crate::sampling::lanes::Points4;
use crate::sampling::warp::ggx_normal;
use crate::shading::light::LightSample;
use crate::shading::material::{BumpFrame, fresnel_dielectric, reflect, refract};

/// Per-tile mutable state: created once per tile, never per ray.
pub struct Scratch {
    /// Last occluder found for each light (the shadow cache).
    pub shadow_cache: Vec<Occluder>,
    /// Ray counters.
    pub stats: RayStats,
}

impl Scratch {
    /// Scratch for a frame with `lights` lights.
    pub fn new(lights: usize) -> Scratch {
        Scratch {
            shadow_cache: vec![Occluder::NONE; lights],
            stats: RayStats::default(),
        }
    }
}

/// Which kind of secondary ray is being traced (for the counters).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Reflection,
    Refraction,
}

/// Radiance along a camera ray whose nearest hit `hit` is already known (traced in a
/// packet, see [`Geometry::intersect4`](crate::accel::Geometry::intersect4)).
#[inline]
pub fn shade_camera_ray(
    snap: &FrameSnapshot,
    ray: &Ray,
    hit: Option<SceneHit>,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    scratch.stats.camera += 1;
    shade(snap, ray, hit, 0, 1.0, sampler, scratch)
}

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
        Kind::Reflection => scratch.stats.reflection += 1,
        Kind::Refraction => scratch.stats.refraction += 1,
    }
    let hit = snap.geometry.intersect(ray);
    shade(snap, ray, hit, depth, weight, sampler, scratch)
}

/// Radiance leaving the nearest hit `hit` of `ray` (the background if none).
fn shade(
    snap: &FrameSnapshot,
    ray: &Ray,
    hit: Option<SceneHit>,
    depth: u32,
    weight: f32,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    let geom = &snap.geometry;
    let settings = &snap.settings;
    let Some(hit) = hit else {
        return settings.background;
    };
    let m = &snap.materials[geom.material(hit.prim) as usize];
    let mut s = geom.surface_for(ray, &hit, m.reads_uv());
    if let Some(bump) = &m.bump {
        // Perturb the outward shading normal (before orienting it to the viewer).
        s.n_shading = bump.apply(&BumpFrame {
            n: s.n_shading,
            dpdu: s.dpdu,
            dpdv: s.dpdv,
            uv: s.uv,
            p_object: s.p_object,
            normal_to_world: s.normal_to_world,
        });
    }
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

    let mut l = if outside || m.emit_back {
        m.emission
    } else {
        Vec3A::ZERO
    };

    // Local illumination: ambient + per light Lambert and normalised Blinn–Phong, with
    // `samples` stratified shadow rays per area light (umbra and penumbra).
    let kd = m.diffuse.eval(s.uv, s.p_object) * (1.0 - m.transparency);
    l += settings.ambient * kd;
    let p_out = offset_ray_origin(s.p, n_g);
    if kd.max_element() > 0.0 || m.specular > 0.0 {
        let diffuse = kd * FRAC_1_PI;
        let ks = match &m.specular_map {
            Some(t) => m.specular * t.eval(s.uv, s.p_object).dot(Vec3A::splat(1.0 / 3.0)),
            None => m.specular,
        };
        let spec_norm = ks * (m.shininess + 8.0) * (0.125 * FRAC_1_PI);
        // The cosine of a light sample's direction if it lights the front of the surface
        // (the geometric test keeps shading normals from leaking light through surfaces).
        let facing = |ls: &LightSample| {
            let cos = n_s.dot(ls.wi);
            // Written so that a NaN sample is traced (and its pixel sample then dropped
            // and counted as non-finite) rather than silently skipped.
            let unlit = cos <= 0.0 || n_g.dot(ls.wi) <= 0.0 || ls.irradiance.max_element() <= 0.0;
            (!unlit).then_some(cos)
        };
        // Its shadow ray, which stops short of the sampled point (it may lie on the
        // light's own surface).
        let shadow_ray = |ls: &LightSample| Ray {
            origin: p_out,
            dir: ls.wi,
            time: ray.time,
            t_max: ls.distance * (1.0 - 1e-4),
        };
        // What it reflects towards the viewer when unblocked.
        let reflected = |ls: &LightSample, cos: f32| {
            // powf is costly: skip the highlight where there is none.
            let spec = if spec_norm > 0.0 {
                let h = (ls.wi + wo).normalize();
                spec_norm * n_s.dot(h).max(0.0).powf(m.shininess)
            } else {
                0.0
            };
            ls.irradiance * ((diffuse + Vec3A::splat(spec)) * cos)
        };
        for (i, light) in snap.lights.iter().enumerate() {
            if !light.is_area() {
                // Point and directional lights: one exact shadow ray, no random numbers.
                let ls = light.sample(p_out, Vec2::ZERO);
                if let Some(cos) = facing(&ls) {
                    scratch.stats.shadow += 1;
                    if !geom.occluded(&shadow_ray(&ls), &mut scratch.shadow_cache[i]) {
                        l += reflected(&ls, cos);
                    }
                }
                continue;
            }
            let n = light.samples();
            let set = sampler.next_2d_set(n);
            // The light's own visible surface (it never blocks its own shadow rays).
            let own = |material: u32| snap.materials[material as usize].light == Some(i as u32);
            // The light's rays from this point are answered together (beams, the shadow
            // cache and SIMD lanes are accel's business).
            let mut visibility = geom.visibility(
                p_out,
                n,
                || light.beam_base(p_out),
                own,
                &mut scratch.shadow_cache[i],
            );
            let mut sum = Vec3A::ZERO;
            // Four samples at a time: their points are scrambled side by side and, inside
            // a beam, their shadow rays asked together.
            for j in (0..n).step_by(4) {
                let count = (n - j).min(4) as usize;
                let us = if count == 4 {
                    set.points4(j)
                } else {
                    Points4::from_points(std::array::from_fn(|k| {
                        set.point((j + k as u32).min(n - 1))
                    }))
                };
                let samples: [LightSample; 4] =
                    std::array::from_fn(|k| light.sample(p_out, us.get(k)));
                let mut cos = [0.0f32; 4];
                let mut lanes = 0u32;
                for k in 0..count {
                    if let Some(c) = facing(&samples[k]) {
                        cos[k] = c;
                        lanes |= 1 << k;
                    }
                }
                scratch.stats.shadow += u64::from(lanes.count_ones());
                let rays = samples.each_ref().map(&shadow_ray);
                let lit = visibility.unoccluded4(&rays, lanes);
                for k in 0..count {
                    if lit & (1 << k) != 0 {
                        sum += reflected(&samples[k], cos[k]);
                    }
                }
            }
            l += sum / n as f32;
        }
    }

    if depth >= settings.max_depth {
        return l;
    }

    // The mirror shares the light left by transparency, so mirror + Fresnel never
    // reflect more than arrives.
    let mut kr = match &m.mirror_map {
        Some(t) => m.mirror * t.eval(s.uv, s.p_object),
        None => m.mirror,
    } * (1.0 - m.transparency);
    // Rough surfaces reflect and refract about a microfacet normal drawn from GGX
    // (distribution ray tracing of glossy reflection); smooth ones about the normal.
    let m_n = if m.roughness > 0.0 && (kr.max_element() > 0.0 || m.transparency > 0.0) {
        let mf = ggx_normal(n_s, m.roughness * m.roughness, sampler.next_2d());
        if mf.dot(wo) > 0.0 { mf } else { n_s }
    } else {
        n_s
    };

    // Reflection and refraction weights (Fresnel for transparent materials).
    let mut kt = 0.0;
    let mut refracted = None;
    if m.transparency > 0.0 {
        let eta = if outside { m.ior } else { 1.0 / m.ior };
        let cos_i = wo.dot(m_n);
        let f = fresnel_dielectric(cos_i, eta);
        kr += Vec3A::splat(m.transparency * f);
        kt = m.transparency * (1.0 - f);
        if kt > 0.0 {
            refracted = refract(wo, m_n, eta).filter(|t| t.dot(n_g) < 0.0);
        }
    }

    let wr = weight * kr.max_element();
    if wr >= settings.min_weight && wr > 0.0 {
        let mut dir = reflect(wo, m_n);
        if dir.dot(n_g) <= 0.0 {
            // Below the surface (grazing lobe or bent normal): mirror it back above.
            dir -= 2.0 * dir.dot(n_g) * n_g;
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
