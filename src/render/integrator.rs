//! Whitted recursive ray tracing (Whitted 1980) extended with distribution ray tracing
//! (Cook, Porter and Carpenter 1984): local shading with shadow rays per light (many per
//! area light, for soft shadows), recursive mirror reflection, and refraction by Snell's
//! law with Fresnel weighting and total internal reflection; rough surfaces spread their
//! reflection and refraction rays over a GGX lobe. Every random decision draws from the
//! camera sample's [`Sampler`], and secondary rays inherit the sample's time. The ray
//! tree ends at the maximum depth or when a ray's weight (the product of the
//! coefficients along its path) is too small to notice.
//!
//! In small steps, as tray_rust's integrator: `shade` finds the shading point, then
//! adds direct light from point and directional lights (`direct_point`) and from area
//! lights (`direct_area`), then traces the rays of specular reflection and
//! transmission (`specular_reflection`, `specular_transmission` make them). Visibility is one call into
//! `accel` per light (`occluded`, or a [`Visibility`] for an
//! area light's sample set); how it is accelerated is not this module's business.

use std::f32::consts::FRAC_1_PI;

use super::RayStats;
use crate::accel::{Occluder, SceneHit, Visibility};
use crate::cpu::OnU32x4;
use crate::frame::FrameSnapshot;
use crate::math::{Ray, RayDiff, RayDiff4, Vec2, Vec3A, Vec4, offset_ray_origin};
use crate::sampling::Sampler;
use crate::sampling::lanes::{Lanes4, Points4};
use crate::sampling::sampler::SampleSet;
use crate::sampling::warp::ggx_normal;
use crate::shading::light::LightSample;
use crate::shading::material::{BumpFrame, fresnel_dielectric, reflect, refract};
use crate::shading::{Footprint, Light, Material};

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
    diff: Option<&RayDiff>,
    hit: Option<SceneHit>,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    scratch.stats.camera += 1;
    shade(snap, ray, diff, hit, 0, 1.0, sampler, scratch)
}

/// Radiance along the four camera rays `rays` of a quad whose nearest hits `hits` lie on
/// one unmoving plane: [`shade_camera_ray`] lane by lane, the same bits, with the four
/// shading points made together in SIMD lanes (a floor fills most quads of a typical
/// frame). `diffs` makes the four rays' differentials in lanes from their origins and
/// directions per axis (called only when they are used); `samplers` gives each lane's
/// sampler. `None`, having done nothing, where the hits are
/// not on one still plane or its material is bump mapped: shade them one by one.
#[inline]
pub fn shade_camera_quad(
    snap: &FrameSnapshot,
    rays: &[Ray; 4],
    hits: &[Option<SceneHit>; 4],
    diffs: Option<impl FnOnce(&[Vec4; 3], &[Vec4; 3]) -> RayDiff4>,
    mut samplers: impl FnMut(usize) -> Sampler,
    scratch: &mut Scratch,
) -> Option<[Vec3A; 4]> {
    let materials = &snap.materials;
    let s = snap
        .geometry
        .still_plane_surfaces(rays, hits, |m| materials[m as usize].bump.is_none())?;
    let m = &materials[s.material as usize];
    let diffs = diffs
        .filter(|_| m.may_spawn_rays() || m.reads_uv())
        .map(|f| f(&s.o, &s.d));
    let quad = StillQuad::new(m, diffs.as_ref(), s);
    let mut l = [Vec3A::ZERO; 4];
    for (k, l) in l.iter_mut().enumerate() {
        scratch.stats.camera += 1;
        let sp = quad.point(k, rays[k].time);
        *l = shade_point(snap, &sp, 0, 1.0, &mut samplers(k), scratch);
    }
    Some(l)
}

/// What a camera ray first hit, for the first-hit layers ([`Aovs`](crate::film::Aovs)).
#[derive(Clone, Copy, Debug)]
pub struct FirstHit {
    /// Distance from the lens centre at the ray's time (for an orthographic camera, from
    /// the plane the rays leave).
    pub depth: f32,
    /// World shading normal, facing the camera.
    pub normal: Vec3A,
    /// The material's diffuse colour there.
    pub albedo: Vec3A,
    /// Image motion over the shutter in pixels, x right, y up.
    pub motion: Vec2,
    /// Object id (from 1).
    pub object: u32,
    /// Material id (0: the default material).
    pub material: u32,
}

/// [`shade_camera_ray`] for a camera ray that hit, also returning what it first hit
/// (the surface is reconstructed once for both).
#[inline]
pub fn shade_camera_ray_recorded(
    snap: &FrameSnapshot,
    ray: &Ray,
    diff: Option<&RayDiff>,
    hit: &SceneHit,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> (Vec3A, FirstHit) {
    scratch.stats.camera += 1;
    let sp = ShadingPoint::new(snap, ray, diff, hit);
    let first = first_hit(snap, ray, hit, &sp);
    (shade_point(snap, &sp, 0, 1.0, sampler, scratch), first)
}

/// The first-hit record of camera ray `ray` at its hit `hit`, shading point `sp`.
fn first_hit(snap: &FrameSnapshot, ray: &Ray, hit: &SceneHit, sp: &ShadingPoint) -> FirstHit {
    let geom = &snap.geometry;
    let camera = snap.camera.at(ray.time);
    // The surface point carried along its object's motion, seen by the camera at each
    // end of the shutter.
    let placement = geom.placement(hit.prim);
    let still =
        matches!(placement, crate::motion::Placement::Static { .. }) && !snap.camera.is_moving();
    let motion = if still || snap.time_close <= snap.time_open {
        Vec2::ZERO
    } else {
        let (w, h) = (snap.settings.width as f32, snap.settings.height as f32);
        let seen = |t: f32| {
            let p = placement.matrices(t).1.transform_point3a(sp.p_object);
            snap.camera
                .at(t)
                .project(p)
                .map(|f| Vec2::new(f.x * w, f.y * h))
        };
        match (seen(snap.time_open), seen(snap.time_close)) {
            (Some(a), Some(b)) => Vec2::new(b.x - a.x, a.y - b.y),
            _ => Vec2::ZERO,
        }
    };
    FirstHit {
        depth: match camera.projection {
            // From the film rectangle, which the rays leave in parallel.
            crate::camera::Projection::Orthographic { .. } => {
                (sp.p - camera.position).dot(camera.forward)
            }
            _ => (sp.p - camera.position).length(),
        },
        normal: sp.n_s,
        albedo: sp.m.diffuse.eval_over(sp.uv, sp.p_object, &sp.fp),
        motion,
        object: geom.object(hit.prim),
        material: geom.material(hit.prim),
    }
}

/// Radiance along a secondary ray.
#[allow(clippy::too_many_arguments)]
fn radiance(
    snap: &FrameSnapshot,
    ray: &Ray,
    diff: Option<&RayDiff>,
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
    shade(snap, ray, diff, hit, depth, weight, sampler, scratch)
}

/// Where a ray met a surface, ready to shade: the material, and the point with its normals
/// oriented towards the viewer.
struct ShadingPoint<'a> {
    /// The material.
    m: &'a Material,
    /// Hit point.
    p: Vec3A,
    /// Shadow and reflection rays start here (the point lifted off the surface).
    p_out: Vec3A,
    /// Texture coordinates and object-space point (for textures).
    uv: Vec2,
    p_object: Vec3A,
    /// Geometric and shading normals, on the viewer's side.
    n_g: Vec3A,
    n_s: Vec3A,
    /// Unit direction towards the viewer.
    wo: Vec3A,
    /// Whether the ray came from the outside (the geometric normal's side).
    outside: bool,
    /// The ray's time, inherited by every secondary ray.
    time: f32,
    /// How far uv moves to the neighbouring pixels (zero without ray differentials).
    fp: Footprint,
    /// The point's and normal's change to the neighbouring pixels, for the differentials
    /// of the rays it spawns (`None`: the ray had none).
    diff: Option<SurfaceDiff>,
}

/// How a shading point changes from one pixel to the next (pbrt's `dpdx`, `dndx`...).
#[derive(Clone, Copy)]
struct SurfaceDiff {
    dpdx: Vec3A,
    dpdy: Vec3A,
    dndx: Vec3A,
    dndy: Vec3A,
    /// The neighbouring rays' directions (for the change of the direction towards the
    /// viewer, `-normalize(rx_dir) - wo`, needed only by spawned rays).
    rx_dir: Vec3A,
    ry_dir: Vec3A,
    /// The camera sample's place in its footprint ([`RayDiff::offset`]).
    offset: Vec2,
}

impl<'a> ShadingPoint<'a> {
    /// The shading point of `ray` at its hit `hit`, bump mapped, normals turned towards
    /// the viewer.
    fn new(
        snap: &'a FrameSnapshot,
        ray: &Ray,
        diff: Option<&RayDiff>,
        hit: &SceneHit,
    ) -> ShadingPoint<'a> {
        let geom = &snap.geometry;
        let m = &snap.materials[geom.material(hit.prim) as usize];
        let mut s = geom.surface_for(ray, hit, m.reads_uv());
        if let Some(bump) = &m.bump {
            // Perturb the outward shading normal (before orienting it to the viewer).
            s.n_shading = bump.apply(&BumpFrame {
                n: s.n_shading,
                dpdu: s.dpdu,
                dpdv: s.dpdv,
                tangent: s.tangent,
                uv: s.uv,
                p_object: s.p_object,
                normal_to_world: s.normal_to_world,
            });
        }
        // (`normalize`, written as the division that quads do in lanes: glam's SSE2
        // `normalize` divides so too, its other backends multiply by the reciprocal.)
        let wo = -(ray.dir / ray.dir.length());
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
        // Differentials serve texture lookups here and the rays spawned from here.
        let (fp, diff) = match diff.filter(|_| m.may_spawn_rays() || m.reads_uv()) {
            Some(d) => {
                let sd = surface_diff(&s, n_s, d);
                (footprint(&s, &sd, m.reads_uv()), Some(sd))
            }
            None => (Footprint::POINT, None),
        };
        ShadingPoint {
            m,
            p: s.p,
            p_out: offset_ray_origin(s.p, n_g),
            uv: s.uv,
            p_object: s.p_object,
            n_g,
            n_s,
            wo,
            outside,
            time: ray.time,
            fp,
            diff,
        }
    }

    /// The cosine of a light sample's direction if it lights the front of the surface
    /// (the geometric test keeps shading normals from leaking light through surfaces).
    #[inline]
    fn facing(&self, ls: &LightSample) -> Option<f32> {
        let cos = self.n_s.dot(ls.wi);
        // Written so that a NaN sample is traced (and its pixel sample then dropped and
        // counted as non-finite) rather than silently skipped.
        let unlit = cos <= 0.0 || self.n_g.dot(ls.wi) <= 0.0 || ls.irradiance.max_element() <= 0.0;
        (!unlit).then_some(cos)
    }

    /// A light sample's shadow ray, which stops short of the sampled point (it may lie on
    /// the light's own surface).
    #[inline]
    fn shadow_ray(&self, ls: &LightSample) -> Ray {
        Ray {
            origin: self.p_out,
            dir: ls.wi,
            time: self.time,
            t_max: ls.distance * (1.0 - 1e-4),
        }
    }
}

/// The shading points of four rays whose hits lie on one unmoving plane (a material
/// without bump mapping), made lane by lane with the same float operations in the same
/// order as [`ShadingPoint::new`] (the same bits on x86-64): `surface_diff` and
/// `footprint` in lanes. On a plane the shading normal is the geometric one, and it does not turn.
struct StillQuad<'a> {
    m: &'a Material,
    n_geom: Vec3A,
    /// Hit points, per lane.
    p: [Vec3A; 4],
    /// Hit points in object space.
    p_object: [Vec3A; 4],
    /// Unit directions towards the viewer.
    wo: [Vec3A; 4],
    /// Texture coordinates (u and v, each per lane).
    uv: [[f32; 4]; 2],
    /// Bit `k`: ray `k` came from the normal's side.
    outside: u32,
    /// With differentials: the uv footprint (change along x, along y, and shift) when the
    /// material reads uv, and what spawned rays need when it spawns rays.
    diff: Option<QuadDiff>,
}

/// The [`Footprint`]s of four lanes, and their [`SurfaceDiff`]s (without the turn of the
/// normal: there is none) when rays are spawned.
struct QuadDiff {
    fp: Option<[[[f32; 4]; 2]; 3]>,
    spawn: Option<QuadSpawn>,
}

/// [`SurfaceDiff`]'s parts per lane.
struct QuadSpawn {
    dpdx: [Vec3A; 4],
    dpdy: [Vec3A; 4],
    rx_dir: [Vec3A; 4],
    ry_dir: [Vec3A; 4],
    offset: [[f32; 4]; 2],
}

impl<'a> StillQuad<'a> {
    /// The quad of rays with surfaces `s` (the rays in it) on a plane of material `m`, and
    /// differentials `d` when they serve.
    #[inline(always)]
    fn new(m: &'a Material, d: Option<&RayDiff4>, s: crate::accel::Surfaces4) -> StillQuad<'a> {
        use crate::math::{dot4, from_lanes3, splat3};
        let n = splat3(s.n_geom);
        // `-(ray.dir / ray.dir.length())`, and which side each ray came from.
        let dir = s.d;
        let len = dot4(dir, dir).sqrt();
        let wo = [0, 1, 2].map(|a| -(dir[a] / len));
        let outside = dot4(n, wo).cmpge(Vec4::ZERO).bitmask();
        let diff = d.map(|d| {
            let plane = dot4(n, s.p);
            let meet = |o: [Vec4; 3], dir: [Vec4; 3]| {
                let t = (plane - dot4(n, o)) / dot4(n, dir);
                let q = [0, 1, 2].map(|a| o[a] + dir[a] * t - s.p[a]);
                // A grazing neighbour: no usable difference.
                let finite = q[0].is_finite_mask() & q[1].is_finite_mask() & q[2].is_finite_mask();
                q.map(|c| Vec4::select(finite, c, Vec4::ZERO))
            };
            let dpdx = meet(d.rx_origin, d.rx_dir);
            let dpdy = meet(d.ry_origin, d.ry_dir);
            let fp = m.reads_uv().then(|| {
                let (du, dv) = (s.dpdu, s.dpdv);
                let (a00, a01, a11) = (du.dot(du), du.dot(dv), dv.dot(dv));
                let det = a00 * a11 - a01 * a01;
                let inv = Vec4::splat(if det.is_normal() { 1.0 / det } else { 0.0 });
                let [a00, a01, a11] = [a00, a01, a11].map(Vec4::splat);
                let solve = |dp: [Vec4; 3]| {
                    let (b0, b1) = (dot4(splat3(du), dp), dot4(splat3(dv), dp));
                    let uv = [(a11 * b0 - a01 * b1) * inv, (a00 * b1 - a01 * b0) * inv];
                    let finite = uv[0].is_finite_mask() & uv[1].is_finite_mask();
                    uv.map(|c| {
                        let c = c.max(Vec4::splat(-1e8)).min(Vec4::splat(1e8));
                        Vec4::select(finite, c, Vec4::ZERO)
                    })
                };
                let (dx, dy) = (solve(dpdx), solve(dpdy));
                let off = d.offset;
                let shift = [0, 1].map(|a| -(dx[a] * off[0] + dy[a] * off[1]));
                [dx, dy, shift].map(|v| v.map(|c| c.to_array()))
            });
            // (Only spawned rays read a shading point's differentials.)
            let spawn = m.may_spawn_rays().then(|| QuadSpawn {
                dpdx: from_lanes3(dpdx),
                dpdy: from_lanes3(dpdy),
                rx_dir: from_lanes3(d.rx_dir),
                ry_dir: from_lanes3(d.ry_dir),
                offset: d.offset.map(|c| c.to_array()),
            });
            QuadDiff { fp, spawn }
        });
        StillQuad {
            m,
            n_geom: s.n_geom,
            p: from_lanes3(s.p),
            p_object: from_lanes3(s.p_object),
            wo: from_lanes3(wo),
            uv: s.uv.map(|c| c.to_array()),
            outside,
            diff,
        }
    }

    /// The shading point of lane `k`, whose ray has time `time`.
    #[inline(always)]
    fn point(&self, k: usize, time: f32) -> ShadingPoint<'a> {
        let v2 = |v: &[[f32; 4]; 2]| Vec2::new(v[0][k], v[1][k]);
        let outside = self.outside & (1 << k) != 0;
        let n_g = if outside { self.n_geom } else { -self.n_geom };
        let p = self.p[k];
        let q = self.diff.as_ref();
        let fp = q
            .and_then(|q| q.fp.as_ref())
            .map_or(Footprint::POINT, |[dx, dy, shift]| Footprint {
                duv_dx: v2(dx),
                duv_dy: v2(dy),
                shift: v2(shift),
            });
        let diff = q.and_then(|q| q.spawn.as_ref()).map(|s| SurfaceDiff {
            dpdx: s.dpdx[k],
            dpdy: s.dpdy[k],
            dndx: Vec3A::ZERO,
            dndy: Vec3A::ZERO,
            rx_dir: s.rx_dir[k],
            ry_dir: s.ry_dir[k],
            offset: v2(&s.offset),
        });
        ShadingPoint {
            m: self.m,
            p,
            p_out: offset_ray_origin(p, n_g),
            uv: v2(&self.uv),
            p_object: self.p_object[k],
            n_g,
            n_s: n_g,
            wo: self.wo[k],
            outside,
            time,
            fp,
            diff,
        }
    }
}

/// How the point and normal at surface `s` (shading normal `n_s`) change towards the
/// neighbouring pixels, from the ray differentials `d` of the ray that arrived there
/// (pbrt-v4's `SurfaceInteraction::ComputeDifferentials`): the neighbouring rays meet
/// the tangent plane at `p + dpdx` and `p + dpdy`.
#[inline]
fn surface_diff(s: &crate::accel::Surface, n_s: Vec3A, d: &RayDiff) -> SurfaceDiff {
    let n = s.n_geom;
    let plane = n.dot(s.p);
    // Both neighbours' distances to the plane in one division.
    let t = Vec4::new(
        plane - n.dot(d.rx_origin),
        plane - n.dot(d.ry_origin),
        1.0,
        1.0,
    ) / Vec4::new(n.dot(d.rx_dir), n.dot(d.ry_dir), 1.0, 1.0);
    let meet = |o: Vec3A, dir: Vec3A, t: f32| {
        let q = o + dir * t - s.p;
        // Parallel to the plane (a grazing neighbour): no usable difference.
        if q.is_finite() { q } else { Vec3A::ZERO }
    };
    let dpdx = meet(d.rx_origin, d.rx_dir, t.x);
    let dpdy = meet(d.ry_origin, d.ry_dir, t.y);
    // The normal turns with the point over a curved surface (world curvature: the
    // object's over the transform's mean scale, `|det|^(1/3)`, the normal matrix's
    // reciprocal).
    let (dndx, dndy) = if s.curvature != 0.0 {
        // (No cube root where the determinant is exactly 1: translations, axis swaps.)
        let det = s.normal_to_world.determinant().abs();
        let k = s.curvature * if det == 1.0 { 1.0 } else { det.cbrt() };
        let turn = |dp: Vec3A| (dp - n_s * n_s.dot(dp)) * k;
        (turn(dpdx), turn(dpdy))
    } else {
        (Vec3A::ZERO, Vec3A::ZERO)
    };
    SurfaceDiff {
        dpdx,
        dpdy,
        dndx,
        dndy,
        rx_dir: d.rx_dir,
        ry_dir: d.ry_dir,
        offset: d.offset,
    }
}

/// The uv footprint of a shading point (its change towards the neighbouring pixels, by
/// least squares on the tangents), when the material reads uv.
#[inline]
fn footprint(s: &crate::accel::Surface, d: &SurfaceDiff, reads_uv: bool) -> Footprint {
    if !reads_uv {
        return Footprint::POINT;
    }
    let (a00, a01, a11) = (s.dpdu.dot(s.dpdu), s.dpdu.dot(s.dpdv), s.dpdv.dot(s.dpdv));
    let det = a00 * a11 - a01 * a01;
    let inv = if det.is_normal() { 1.0 / det } else { 0.0 };
    let solve = |dp: Vec3A| {
        let (b0, b1) = (s.dpdu.dot(dp), s.dpdv.dot(dp));
        let uv = Vec2::new(a11 * b0 - a01 * b1, a00 * b1 - a01 * b0) * inv;
        if uv.is_finite() {
            uv.clamp(Vec2::splat(-1e8), Vec2::splat(1e8))
        } else {
            Vec2::ZERO
        }
    };
    let (duv_dx, duv_dy) = (solve(d.dpdx), solve(d.dpdy));
    Footprint {
        duv_dx,
        duv_dy,
        shift: -(duv_dx * d.offset.x + duv_dy * d.offset.y),
    }
}

/// The differentials of a ray spawned at `sp`: from the neighbouring points, in the
/// directions `along(dwo, dn)` gives for the change of the view direction and normal
/// towards each neighbour.
#[inline]
fn spawned(sp: &ShadingPoint, d: &SurfaceDiff, along: impl Fn(Vec3A, Vec3A) -> Vec3A) -> RayDiff {
    let dwo = |dir: Vec3A| -dir.normalize_or_zero() - sp.wo;
    RayDiff {
        rx_origin: sp.p + d.dpdx,
        rx_dir: along(dwo(d.rx_dir), d.dndx),
        ry_origin: sp.p + d.dpdy,
        ry_dir: along(dwo(d.ry_dir), d.dndy),
        offset: d.offset,
    }
}

/// The differentials of the ray reflected at `sp` about normal `n` into `wi` (pbrt-v4's
/// specular reflection case of `SurfaceInteraction::SpawnRay`).
#[inline]
fn reflected_diff(sp: &ShadingPoint, d: &SurfaceDiff, n: Vec3A, wi: Vec3A) -> RayDiff {
    let wo = sp.wo;
    let cos = wo.dot(n);
    let along = |dwo: Vec3A, dn: Vec3A| {
        let dcos = dwo.dot(n) + wo.dot(dn);
        wi - dwo + 2.0 * (cos * dn + dcos * n)
    };
    spawned(sp, d, along)
}

/// The differentials of the ray refracted at `sp` about normal `n` (on the viewer's
/// side) into `wi` (pbrt's specular transmission case, by the derivative of Snell's law).
#[inline]
fn refracted_diff(sp: &ShadingPoint, d: &SurfaceDiff, n: Vec3A, wi: Vec3A) -> RayDiff {
    let wo = sp.wo;
    // Relative index, incident over transmitted.
    let e = if sp.outside { 1.0 / sp.m.ior } else { sp.m.ior };
    let cos_i = wo.dot(n);
    let cos_t = wi.dot(n).abs().max(1e-6);
    let mu = e * cos_i - cos_t;
    let along = |dwo: Vec3A, dn: Vec3A| {
        let dcos = dwo.dot(n) + wo.dot(dn);
        let dmu = (e - e * e * cos_i / cos_t) * dcos;
        wi - e * dwo + mu * dn + dmu * n
    };
    spawned(sp, d, along)
}

/// The local reflection model at a shading point: Lambert plus normalised Blinn–Phong.
struct Lobes {
    /// Diffuse reflectance over π.
    diffuse: Vec3A,
    /// Normalised specular coefficient (0: no highlight).
    spec_norm: f32,
    shininess: f32,
}

impl Lobes {
    /// What a light sample, unblocked, arriving at cosine `cos`, reflects towards the
    /// viewer at `sp`.
    #[inline]
    fn reflected(&self, sp: &ShadingPoint, ls: &LightSample, cos: f32) -> Vec3A {
        // powf is costly: skip the highlight where there is none.
        let spec = if self.spec_norm > 0.0 {
            let h = (ls.wi + sp.wo).normalize();
            self.spec_norm * sp.n_s.dot(h).max(0.0).powf(self.shininess)
        } else {
            0.0
        };
        ls.irradiance * ((self.diffuse + Vec3A::splat(spec)) * cos)
    }
}

/// Radiance leaving the nearest hit `hit` of `ray` (the background if none): emission,
/// ambient, direct light from every light, then the specular ray tree.
#[inline]
#[allow(clippy::too_many_arguments)]
fn shade(
    snap: &FrameSnapshot,
    ray: &Ray,
    diff: Option<&RayDiff>,
    hit: Option<SceneHit>,
    depth: u32,
    weight: f32,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    match hit {
        Some(hit) => {
            let sp = ShadingPoint::new(snap, ray, diff, &hit);
            shade_point(snap, &sp, depth, weight, sampler, scratch)
        }
        None => snap.settings.background,
    }
}

/// Radiance leaving shading point `sp` towards the viewer (see [`shade`]).
fn shade_point(
    snap: &FrameSnapshot,
    sp: &ShadingPoint,
    depth: u32,
    weight: f32,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    let settings = &snap.settings;
    let m = sp.m;
    let glossy = Glossy::at(sp, depth, weight, settings);
    let mut l = local_light(snap, sp, glossy.as_ref(), sampler, scratch);
    if depth >= settings.max_depth {
        // Inside a transparent object a hard cut would lose the light of every path
        // still bouncing there: past the depth limit such a path goes on as one ray.
        if !sp.outside && m.transparency > 0.0 {
            l += interior_walk(snap, sp, weight, sampler, scratch);
        }
        return l;
    }
    if !m.may_spawn_rays() {
        // `Specular::at` would give no rays (and draw no sample).
        return l;
    }
    let spec = Specular::at(sp, sampler);
    let min = settings.min_weight;
    let most = settings.clamp_indirect;
    if let Some((r, w)) = specular_reflection(sp, &spec, weight, min) {
        let d = sp.diff.map(|d| reflected_diff(sp, &d, spec.m_n, r.dir));
        let arriving = match &glossy {
            Some(g) if g.mis => {
                glossy_reflection(snap, sp, g, &r, d.as_ref(), depth + 1, w, sampler, scratch)
            }
            _ => radiance(
                snap,
                &r,
                d.as_ref(),
                depth + 1,
                w,
                Kind::Reflection,
                sampler,
                scratch,
            ),
        };
        l += spec.kr * clamped(arriving, most);
    }
    if let Some((r, w)) = specular_transmission(sp, &spec, weight, min) {
        let d = sp.diff.map(|d| refracted_diff(sp, &d, spec.m_n, r.dir));
        let arriving = radiance(
            snap,
            &r,
            d.as_ref(),
            depth + 1,
            w,
            Kind::Refraction,
            sampler,
            scratch,
        );
        l += spec.kt * clamped(arriving, most);
    }
    l
}

/// The light leaving `sp` towards the viewer by itself: emission, ambient and direct
/// light from every light (not the reflected and refracted rays).
fn local_light(
    snap: &FrameSnapshot,
    sp: &ShadingPoint,
    glossy: Option<&Glossy>,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    let settings = &snap.settings;
    let m = sp.m;
    let mut l = if sp.outside || m.emit_back {
        match &m.emission_map {
            None => m.emission,
            Some(t) => m.emission * t.eval_over(sp.uv, sp.p_object, &sp.fp),
        }
    } else {
        Vec3A::ZERO
    };

    // Local illumination: ambient + per light Lambert and normalised Blinn–Phong, with
    // `samples` stratified shadow rays per area light (umbra and penumbra).
    let kd = m.diffuse.eval_over(sp.uv, sp.p_object, &sp.fp) * (1.0 - m.transparency);
    l += settings.ambient * kd;
    if kd.max_element() > 0.0 || m.specular > 0.0 || glossy.is_some() {
        let ks = match &m.specular_map {
            Some(t) => {
                m.specular
                    * t.eval_over(sp.uv, sp.p_object, &sp.fp)
                        .dot(Vec3A::splat(1.0 / 3.0))
            }
            None => m.specular,
        };
        let lobes = Lobes {
            diffuse: kd * FRAC_1_PI,
            spec_norm: ks * (m.shininess + 8.0) * (0.125 * FRAC_1_PI),
            shininess: m.shininess,
        };
        for (i, placed) in snap.lights.iter().enumerate() {
            let moved;
            let light = match &placed.placement {
                None => &placed.light,
                // A moving light where it is at this ray's time.
                Some(_) => {
                    moved = placed.at(sp.time);
                    &moved
                }
            };
            if !light.is_area() {
                if let Some(c) = direct_point(snap, sp, &lobes, glossy, light, i, scratch) {
                    l += c;
                }
            } else {
                l += direct_area(snap, sp, &lobes, glossy, light, i, sampler, scratch);
            }
        }
    }

    l
}

/// Bounces an interior path may take past the depth limit. Russian roulette ends most
/// paths long before, but not those trapped by total internal reflection, which keep
/// all their weight: in a rough glass ball they need hundreds of bounces to find a way
/// out, and cutting them darkens its rim.
const MAX_INTERIOR: u32 = 1024;

/// The light along the rest of a path that reached the depth limit at `sp`, inside a
/// transparent object, with weight `weight`: one ray at a time (a loop, not recursion),
/// reflected or refracted with probabilities in proportion to their weights, kept with
/// probability `min(1, weight)` (Russian roulette); each choice is divided out, so the
/// estimate is unbiased. It ends where the path leaves for a surface that is not an
/// interior one (shaded there by its local light only, as at the depth limit).
fn interior_walk(
    snap: &FrameSnapshot,
    first: &ShadingPoint,
    weight: f32,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    let mut sum = Vec3A::ZERO;
    let mut throughput = Vec3A::ONE;
    let mut weight = weight;
    let mut here;
    let mut sp = first;
    for _ in 0..MAX_INTERIOR {
        let spec = Specular::at(sp, sampler);
        let u = sampler.next_2d();
        let survive = weight.min(1.0);
        // (A NaN weight ends the path too.)
        if u.x >= survive || survive.is_nan() {
            break;
        }
        let (r, t) = (spec.kr.max_element(), spec.kt.max_element());
        let p_reflect = if spec.refracted.is_some() && r + t > 0.0 {
            r / (r + t)
        } else {
            1.0
        };
        let next = if u.y < p_reflect {
            specular_reflection(sp, &spec, 1.0, 0.0)
                .map(|(ray, _)| (ray, spec.kr, Kind::Reflection, p_reflect))
        } else {
            specular_transmission(sp, &spec, 1.0, 0.0)
                .map(|(ray, _)| (ray, spec.kt, Kind::Refraction, 1.0 - p_reflect))
        };
        let Some((ray, coefficient, kind, p)) = next else {
            break;
        };
        match kind {
            Kind::Reflection => scratch.stats.reflection += 1,
            Kind::Refraction => scratch.stats.refraction += 1,
        }
        // The path's weight from here on includes the roulette's boost (so that roulette
        // does not boost the same path twice).
        let step = coefficient / (p * survive);
        throughput *= step;
        weight *= step.max_element();
        let Some(hit) = snap.geometry.intersect(&ray) else {
            sum += throughput * snap.settings.background;
            break;
        };
        here = ShadingPoint::new(snap, &ray, None, &hit);
        sp = &here;
        sum += throughput * local_light(snap, sp, None, sampler, scratch);
        if sp.outside || sp.m.transparency <= 0.0 {
            break;
        }
    }
    sum
}

/// Radiance `c` scaled down, keeping its hue, so that no channel exceeds `most` (the
/// indirect clamp; infinity leaves every value as it is).
#[inline]
fn clamped(c: Vec3A, most: f32) -> Vec3A {
    let m = c.max_element();
    if m > most { c * (most / m) } else { c }
}

/// Light reflected from point or directional light `light` (number `i`): one exact
/// shadow ray, no random numbers. `None` when it is unlit or blocked.
fn direct_point(
    snap: &FrameSnapshot,
    sp: &ShadingPoint,
    lobes: &Lobes,
    glossy: Option<&Glossy>,
    light: &Light,
    i: usize,
    scratch: &mut Scratch,
) -> Option<Vec3A> {
    let ls = light.sample(sp.p_out, Vec2::ZERO);
    let cos = sp.facing(&ls)?;
    // Outside a spot light's cone: nothing to trace.
    if ls.irradiance.max_element() <= 0.0 {
        return None;
    }
    scratch.stats.shadow += 1;
    let kept = snap
        .geometry
        .transmittance(&sp.shadow_ray(&ls), &mut scratch.shadow_cache[i]);
    (kept.max_element() > 0.0).then(|| {
        let mut c = lobes.reflected(sp, &ls, cos);
        // A rough mirror's highlight: reflected rays never find a point or distant light
        // (its density is a delta), so the light sample takes the whole lobe.
        if let Some(g) = glossy {
            c += g.light_sample(sp, &ls, 1);
        }
        c * kept
    })
}

/// The rough mirror lobe of a shading point, sampled two ways: by the reflected ray
/// (its GGX microfacet normal) and by area lights' samples. Each way alone is noisy
/// where the other is good: a small bright light seen in a rough mirror is found by few
/// reflected rays (fireflies), and a near-perfect mirror by few light samples. Multiple
/// importance sampling (Veach and Guibas 1995, the power heuristic) weights each by how
/// likely it was to find the direction.
struct Glossy {
    /// Mirror reflectance.
    tint: Vec3A,
    /// GGX width (`roughness²`).
    alpha: f32,
    /// Whether a reflected ray is traced too (not at the depth limit, nor when too faint):
    /// without it the light samples take the whole lobe.
    mis: bool,
}

impl Glossy {
    /// The lobe of `sp` reached at `depth` with path weight `weight`: opaque rough
    /// mirrors only (glass keeps its Fresnel-weighted rays alone).
    fn at(
        sp: &ShadingPoint,
        depth: u32,
        weight: f32,
        settings: &crate::frame::RenderSettings,
    ) -> Option<Glossy> {
        let m = sp.m;
        if m.roughness <= 0.0 || m.transparency > 0.0 {
            return None;
        }
        let tint = match &m.mirror_map {
            Some(t) => m.mirror * t.eval_over(sp.uv, sp.p_object, &sp.fp),
            None => m.mirror,
        };
        let wr = weight * tint.max_element();
        (tint.max_element() > 0.0).then_some(Glossy {
            tint,
            alpha: m.roughness * m.roughness,
            mis: depth < settings.max_depth && wr >= settings.min_weight && wr > 0.0,
        })
    }

    /// Density of the reflected ray's direction `wi` at `sp` (the GGX normal density
    /// `D(m) cos θm` over the reflection Jacobian `4 |wo · m|`).
    #[inline]
    fn pdf(&self, sp: &ShadingPoint, wi: Vec3A) -> f32 {
        let h = (sp.wo + wi).normalize_or_zero();
        let cos_h = sp.n_s.dot(h);
        if cos_h.is_nan() || cos_h <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let c2 = cos_h * cos_h;
        let denom = c2 * (a2 - 1.0) + 1.0;
        let d = a2 / (std::f32::consts::PI * denom * denom);
        d * cos_h / (4.0 * sp.wo.dot(h).abs().max(1e-8))
    }

    /// What light sample `ls` (one of `n` of its light) reflects by this lobe, weighted
    /// against the reflected ray. The lobe's BRDF times the cosine is `tint · pdf`, as
    /// the reflected ray's estimate (its arriving radiance times `tint`) implies.
    #[inline]
    fn light_sample(&self, sp: &ShadingPoint, ls: &LightSample, n: u32) -> Vec3A {
        let p = self.pdf(sp, ls.wi);
        if p.is_nan() || p <= 0.0 {
            return Vec3A::ZERO;
        }
        let w = if self.mis {
            let q = n as f32 * ls.pdf;
            let (p2, q2) = (p * p, q * q);
            if q2.is_finite() { q2 / (q2 + p2) } else { 1.0 }
        } else {
            1.0
        };
        self.tint * ls.irradiance * (p * w)
    }
}

/// The radiance along the reflected ray `r` of the rough mirror `g` at `sp`: where it
/// meets the visible surface of an area light, that light's emission weighted against
/// its light samples (see [`Glossy`]).
#[allow(clippy::too_many_arguments)]
fn glossy_reflection(
    snap: &FrameSnapshot,
    sp: &ShadingPoint,
    g: &Glossy,
    r: &Ray,
    diff: Option<&RayDiff>,
    depth: u32,
    weight: f32,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    scratch.stats.reflection += 1;
    let hit = snap.geometry.intersect(r);
    let l = shade(snap, r, diff, hit, depth, weight, sampler, scratch);
    let Some(hit) = hit else {
        return l;
    };
    let Some(j) = snap.materials[snap.geometry.material(hit.prim) as usize].light else {
        return l;
    };
    let Some(placed) = snap.lights.get(j as usize) else {
        return l;
    };
    let light = match &placed.placement {
        None => placed.light,
        Some(_) => placed.at(sp.time),
    };
    let q = r.origin + r.dir * hit.local.t;
    let p_light = light.samples() as f32 * light.pdf_towards(r.origin, q);
    let p = g.pdf(sp, r.dir.normalize());
    let (p2, q2) = (p * p, p_light * p_light);
    if p2 + q2 > 0.0 && q2.is_finite() {
        l * (p2 / (p2 + q2))
    } else {
        l
    }
}

/// Light reflected from area light `light` (number `i`): the mean over its stratified
/// sample set, whose shadow rays are answered together by one
/// [`Visibility`](crate::accel::Visibility).
#[allow(clippy::too_many_arguments)]
fn direct_area(
    snap: &FrameSnapshot,
    sp: &ShadingPoint,
    lobes: &Lobes,
    glossy: Option<&Glossy>,
    light: &Light,
    i: usize,
    sampler: &mut Sampler,
    scratch: &mut Scratch,
) -> Vec3A {
    let n = light.samples();
    let set = sampler.next_2d_set(n);
    // The light's own visible surface (it never blocks its own shadow rays).
    let own = |material: u32| snap.materials[material as usize].light == Some(i as u32);
    let mut visibility = snap.geometry.visibility(
        sp.p_out,
        n,
        || light.beam_base(sp.p_out),
        own,
        &mut scratch.shadow_cache[i],
    );
    crate::cpu::with_u32x4(AreaSamples {
        sp,
        lobes,
        glossy,
        light,
        set,
        n,
        visibility: &mut visibility,
        stats: &mut scratch.stats,
    })
}

/// The loop over an area light's samples in [`direct_area`], as
/// [`with_u32x4`](crate::cpu::with_u32x4) runs it (the sample set's scrambles in the
/// CPU's best form of four integer lanes).
struct AreaSamples<'a, 'g> {
    sp: &'a ShadingPoint<'a>,
    lobes: &'a Lobes,
    glossy: Option<&'a Glossy>,
    light: &'a Light,
    set: SampleSet,
    n: u32,
    visibility: &'a mut Visibility<'g>,
    stats: &'a mut RayStats,
}

impl OnU32x4 for AreaSamples<'_, '_> {
    type Out = Vec3A;

    #[inline(always)]
    fn run<L: Lanes4>(self) -> Vec3A {
        let AreaSamples {
            sp,
            lobes,
            glossy,
            light,
            set,
            n,
            visibility,
            stats,
        } = self;
        let mut sum = Vec3A::ZERO;
        // Four samples at a time: their points are scrambled side by side and their
        // shadow rays asked together.
        for j in (0..n).step_by(4) {
            let count = (n - j).min(4) as usize;
            let us = if count == 4 {
                set.points4_in::<L>(j)
            } else {
                Points4::from_points(std::array::from_fn(|k| {
                    set.point((j + k as u32).min(n - 1))
                }))
            };
            let samples: [LightSample; 4] =
                std::array::from_fn(|k| light.sample(sp.p_out, us.get(k)));
            let mut cos = [0.0f32; 4];
            let mut lanes = 0u32;
            for k in 0..count {
                if let Some(c) = sp.facing(&samples[k]) {
                    cos[k] = c;
                    lanes |= 1 << k;
                }
            }
            stats.shadow += u64::from(lanes.count_ones());
            let rays = samples.each_ref().map(|ls| sp.shadow_ray(ls));
            let lit = visibility.unoccluded4(&rays, lanes);
            for k in 0..count {
                if lit & (1 << k) != 0 {
                    let mut c = lobes.reflected(sp, &samples[k], cos[k]);
                    if let Some(g) = glossy {
                        c += g.light_sample(sp, &samples[k], n);
                    }
                    sum += c * visibility.filtered(&rays[k]);
                }
            }
        }
        sum / n as f32
    }
}

/// The specular part of a shading point: the weights of its reflected and refracted rays
/// and the directions they leave about.
struct Specular {
    /// Reflection weight (mirror plus Fresnel).
    kr: Vec3A,
    /// Refraction weight per channel.
    kt: Vec3A,
    /// The normal rays reflect about: a GGX microfacet normal on rough surfaces.
    m_n: Vec3A,
    /// The refracted direction (none under total internal reflection).
    refracted: Option<Vec3A>,
}

impl Specular {
    /// The reflection and refraction weights at `sp` (Fresnel for transparent
    /// materials), drawing the microfacet normal of a rough surface from `sampler`.
    fn at(sp: &ShadingPoint, sampler: &mut Sampler) -> Specular {
        let m = sp.m;
        // The mirror shares the light left by transparency, so mirror + Fresnel never
        // reflect more than arrives.
        let mut kr = match &m.mirror_map {
            Some(t) => m.mirror * t.eval_over(sp.uv, sp.p_object, &sp.fp),
            None => m.mirror,
        } * (1.0 - m.transparency);
        // Rough surfaces reflect and refract about a microfacet normal drawn from GGX
        // (distribution ray tracing of glossy reflection); smooth ones about the normal.
        let m_n = if m.roughness > 0.0 && (kr.max_element() > 0.0 || m.transparency > 0.0) {
            let mf = ggx_normal(sp.n_s, m.roughness * m.roughness, sampler.next_2d());
            if mf.dot(sp.wo) > 0.0 { mf } else { sp.n_s }
        } else {
            sp.n_s
        };
        let mut kt = Vec3A::ZERO;
        let mut refracted = None;
        if m.transparency > 0.0 {
            let eta = if sp.outside { m.ior } else { 1.0 / m.ior };
            let cos_i = sp.wo.dot(m_n);
            let f = fresnel_dielectric(cos_i, eta);
            kr += Vec3A::splat(m.transparency * f);
            kt = m.tint * (m.transparency * (1.0 - f));
            if kt.max_element() > 0.0 {
                // A microfacet may bend the ray back above the surface (where the
                // microsurface would scatter it again): mirrored below, it keeps its
                // energy instead of being dropped.
                refracted = refract(sp.wo, m_n, eta).map(|t| {
                    let below = t.dot(sp.n_g);
                    if below < 0.0 {
                        t
                    } else {
                        (t - 2.0 * below * sp.n_g).normalize_or(-sp.n_g)
                    }
                });
            }
        }
        Specular {
            kr,
            kt,
            m_n,
            refracted,
        }
    }
}

/// The reflected ray and its weight along the path; `None` if that is too small to
/// notice.
fn specular_reflection(
    sp: &ShadingPoint,
    spec: &Specular,
    weight: f32,
    min: f32,
) -> Option<(Ray, f32)> {
    let wr = weight * spec.kr.max_element();
    if !(wr >= min && wr > 0.0) {
        return None;
    }
    let mut dir = reflect(sp.wo, spec.m_n);
    if dir.dot(sp.n_g) <= 0.0 {
        // Below the surface (grazing lobe or bent normal): mirror it back above.
        dir -= 2.0 * dir.dot(sp.n_g) * sp.n_g;
    }
    Some((Ray::new(sp.p_out, dir, sp.time), wr))
}

/// The refracted ray and its weight along the path; `None` under total internal
/// reflection or if the weight is too small to notice.
fn specular_transmission(
    sp: &ShadingPoint,
    spec: &Specular,
    weight: f32,
    min: f32,
) -> Option<(Ray, f32)> {
    let dir = spec.refracted?;
    let wt = weight * spec.kt.max_element();
    (wt >= min).then(|| (Ray::new(offset_ray_origin(sp.p, -sp.n_g), dir, sp.time), wt))
}

/// Every field of a shading point, as bits (`None` differentials as no bits).
#[cfg(test)]
fn point_bits(sp: &ShadingPoint) -> Vec<u32> {
    let mut v: Vec<f32> = vec![];
    for a in [sp.p, sp.p_out, sp.p_object, sp.n_g, sp.n_s, sp.wo] {
        v.extend(a.to_array());
    }
    for a in [sp.uv, sp.fp.duv_dx, sp.fp.duv_dy, sp.fp.shift] {
        v.extend(a.to_array());
    }
    v.push(sp.time);
    if let Some(d) = &sp.diff {
        for a in [d.dpdx, d.dpdy, d.dndx, d.dndy, d.rx_dir, d.ry_dir] {
            v.extend(a.to_array());
        }
        v.extend(d.offset.to_array());
    }
    let mut b: Vec<u32> = v.into_iter().map(f32::to_bits).collect();
    b.push(sp.outside as u32);
    b.push(sp.diff.is_some() as u32);
    b
}

/// Checks that a quad's shading points on the still plane of `snap` (its only entity, of
/// the frame's first material, which reads uv or spawns rays) are [`ShadingPoint::new`]'s,
/// field by field and bit for bit (the differentials spawned rays carry included; a
/// material that spawns none keeps none, and nothing reads them then), for 200 quads of
/// rays from both sides at their own times drawn from `next`; returns how many quads
/// were compared (`lane_checks` calls it).
#[cfg(test)]
pub(crate) fn check_still_quads(snap: &FrameSnapshot, mut next: impl FnMut() -> f32) -> usize {
    let m = &snap.materials[1];
    assert!(m.reads_uv() || m.may_spawn_rays());
    let mut compared = 0;
    for _ in 0..200 {
        let y = if next() < 0.3 { -4.0 } else { 4.0 };
        let origin = Vec3A::new(next() * 4.0 - 2.0, y, next() * 4.0 - 2.0);
        let rays: [Ray; 4] = std::array::from_fn(|_| {
            let aim = Vec3A::new(next() * 4.0 - 2.0, 0.0, next() * 4.0 - 2.0);
            Ray::new(origin, aim - origin, next())
        });
        let diffs: [RayDiff; 4] = std::array::from_fn(|k| RayDiff {
            rx_origin: rays[k].origin + Vec3A::new(next() * 0.01, 0.0, 0.0),
            rx_dir: rays[k].dir + Vec3A::new(0.004, next() * 0.001, 0.0),
            ry_origin: rays[k].origin + Vec3A::new(0.0, 0.0, next() * 0.01),
            ry_dir: rays[k].dir + Vec3A::new(-0.001, -0.003, 0.004 * next()),
            offset: Vec2::new(next() - 0.5, next() - 0.5),
        });
        let hits = rays.map(|r| snap.geometry.intersect(&r));
        let Some(s) = snap.geometry.still_plane_surfaces(&rays, &hits, |_| true) else {
            continue;
        };
        assert_eq!(s.material, 1, "the scene's material");
        let quad = StillQuad::new(m, Some(&RayDiff4::of(&diffs)), s);
        for (k, (ray, hit)) in rays.iter().zip(&hits).enumerate() {
            let Some(hit) = hit else {
                unreachable!("a quad of hits")
            };
            let mut one = ShadingPoint::new(snap, ray, Some(&diffs[k]), hit);
            let lanes = quad.point(k, ray.time);
            if !m.may_spawn_rays() {
                // The one-ray path keeps differentials that nothing reads.
                assert!(lanes.diff.is_none());
                one.diff = None;
            }
            assert_eq!(point_bits(&lanes), point_bits(&one), "lane {k}");
        }
        compared += 1;
    }
    compared
}
