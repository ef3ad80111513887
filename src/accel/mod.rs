//! Acceleration: the per-frame top-level BVH (obvhs CWBVH) over instance bounds swept
//! over the shutter, and ray queries against it.
//!
//! obvhs's built-in TLAS/BLAS traversal does not move rays into instance space, so the
//! top-level closure here does: it takes the ray into the instance's object space at the
//! ray's time (through the inverse transform), then intersects the shape there, which for
//! meshes means traversing the mesh's own object-space BVH (built once, see
//! `geometry::mesh`). Object-space directions are not renormalised, so `t` is the same
//! parameter in both spaces and hits of different instances compare directly.
//! Infinite planes stay outside the BVH and are tested by every ray.

pub mod beam;

use std::time::Duration;

use obvhs::{BvhBuildParams, cwbvh::CwBvh, cwbvh::builder::build_cwbvh};

use crate::frame::Placement;
use crate::geometry::{LocalHit, LocalSurface, Shape, aabox, plane, sphere, triangle};
use crate::math::{Aabb, Mat3A, Ray, Vec2, Vec3A};
use beam::{Beam, Candidates};

/// A shape placed in the world with a material.
#[derive(Clone, Debug)]
pub struct Instance {
    /// Object-space shape.
    pub shape: Shape,
    /// Where it is over time.
    pub placement: Placement,
    /// Index into the frame's materials.
    pub material: u32,
}

/// Identifies a primitive: `0..bounded.len()` are BVH instances (in BVH order), the
/// following ids are planes.
pub type PrimId = u32;

/// No primitive.
pub const NO_PRIM: PrimId = u32::MAX;

/// The shadow cache entry of one light: the primitive (and, for meshes, the triangle)
/// that last blocked a shadow ray to it (the lecture's "cache of shadowing objects").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Occluder {
    /// Primitive id, or [`NO_PRIM`].
    pub prim: PrimId,
    /// Triangle within a mesh.
    pub sub: u32,
}

impl Occluder {
    /// Nothing cached.
    pub const NONE: Occluder = Occluder {
        prim: NO_PRIM,
        sub: 0,
    };
}

/// The nearest hit of a ray.
#[derive(Clone, Copy, Debug)]
pub struct SceneHit {
    /// Which primitive.
    pub prim: PrimId,
    /// Shape-level hit data.
    pub local: LocalHit,
}

/// The surface at a hit, in world space.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Hit point.
    pub p: Vec3A,
    /// Unit geometric normal (outward / front).
    pub n_geom: Vec3A,
    /// Unit shading normal.
    pub n_shading: Vec3A,
    /// Texture coordinates.
    pub uv: Vec2,
    /// Hit point in object space (for solid textures).
    pub p_object: Vec3A,
    /// World-space derivative of the point along `u`.
    pub dpdu: Vec3A,
    /// World-space derivative of the point along `v`.
    pub dpdv: Vec3A,
    /// Takes object-space normals and gradients to world space (inverse transpose).
    pub normal_to_world: Mat3A,
    /// Material index.
    pub material: u32,
}

/// All instances of a frame and the top-level BVH over the bounded ones.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// Bounded instances, in BVH leaf order.
    pub bounded: Vec<Instance>,
    /// World bounds of `bounded` (swept over the shutter), in the same order.
    pub bounds: Vec<Aabb>,
    /// Infinite planes.
    pub planes: Vec<Instance>,
    /// Top-level BVH over `bounded` (None when there are none).
    pub top: Option<CwBvh>,
}

/// Frames with at most this many bounded instances skip the top-level BVH: each ray tests
/// the instances' bounds in a loop, which costs less than setting up a traversal.
pub const FLAT: usize = 4;

/// True if the segment `(0, t_max)` of the ray from `o` with inverse direction `inv` may
/// touch `b` (a slab test on bounds padded by a relative 1e-5, so rounding never drops a
/// hit the shape test would find; NaN from 0·∞ lets the ray through).
#[inline(always)]
fn may_hit(b: &Aabb, o: Vec3A, inv: Vec3A, t_max: f32) -> bool {
    let pad = (b.max - b.min + b.min.abs().max(b.max.abs())) * 1e-5;
    let t0 = (b.min - pad - o) * inv;
    let t1 = (b.max + pad - o) * inv;
    let near = t0.min(t1).max_element();
    let far = t0.max(t1).min_element();
    !(near > far || far <= 0.0 || near >= t_max)
}

/// Ray `r` in an instance's object space.
#[inline(always)]
fn to_object(inst: &Instance, r: &Ray) -> (Vec3A, Vec3A) {
    let m = inst.placement.object_from_world(r.time);
    (m.transform_point3a(r.origin), m.transform_vector3a(r.dir))
}

/// Nearest hit of `r` with one instance in `(0, t_max)`.
#[inline]
pub fn intersect_instance(inst: &Instance, r: &Ray, t_max: f32) -> Option<LocalHit> {
    let (o, d) = to_object(inst, r);
    match &inst.shape {
        Shape::Sphere { radius } => sphere::intersect(o, d, *radius, t_max),
        Shape::Plane { normal } => plane::intersect(o, d, *normal, t_max),
        Shape::Triangle { v } => triangle::intersect(o, d, v[0], v[1], v[2], t_max),
        Shape::Cuboid { min, max } => aabox::intersect(o, d, *min, *max, t_max),
        Shape::Mesh(m) => m.intersect(o, d, t_max),
    }
}

/// If `r` hits the instance in `(0, t_max)`, the blocking sub-primitive (the triangle of
/// a mesh, 0 otherwise).
#[inline]
pub fn occluder(inst: &Instance, r: &Ray, t_max: f32) -> Option<u32> {
    match &inst.shape {
        Shape::Mesh(m) => {
            let (o, d) = to_object(inst, r);
            m.occluder(o, d, t_max)
        }
        _ => intersect_instance(inst, r, t_max).map(|_| 0),
    }
}

/// True if `r` hits the cached occluder (for meshes: just the cached triangle).
#[inline]
fn hits_cached(inst: &Instance, sub: u32, r: &Ray) -> bool {
    match &inst.shape {
        Shape::Mesh(m) => {
            let (o, d) = to_object(inst, r);
            m.triangle_hit(sub, o, d, r.t_max)
        }
        _ => intersect_instance(inst, r, r.t_max).is_some(),
    }
}

impl Geometry {
    /// Builds the top-level BVH over `bounded` with their world `bounds` (swept over the
    /// shutter) and reorders the instances into BVH leaf order.
    pub fn build(bounded: Vec<Instance>, bounds: &[Aabb], planes: Vec<Instance>) -> Geometry {
        assert_eq!(bounded.len(), bounds.len());
        Self::build_with(bounds, planes, |i| bounded[i].clone())
    }

    /// Builds the top-level BVH over `bounds` (swept over the shutter) and materialises
    /// instance `i` of the bounds list with `instance(i)` directly in BVH leaf order, in
    /// parallel: one copy per instance per frame, no indirection at traversal.
    pub fn build_with(
        bounds: &[Aabb],
        planes: Vec<Instance>,
        instance: impl Fn(usize) -> Instance + Sync,
    ) -> Geometry {
        use rayon::prelude::*;
        if bounds.is_empty() {
            return Geometry {
                bounded: Vec::new(),
                bounds: Vec::new(),
                planes,
                top: None,
            };
        }
        // Rebuilt every frame: favour build speed (PLOC, light reinsertion).
        let top = build_cwbvh(
            bounds,
            BvhBuildParams::very_fast_build(),
            &mut Duration::default(),
        );
        let bounded = top
            .primitive_indices
            .par_iter()
            .map(|&i| instance(i as usize))
            .collect();
        let bounds = top
            .primitive_indices
            .iter()
            .map(|&i| bounds[i as usize])
            .collect();
        Geometry {
            bounded,
            bounds,
            planes,
            top: Some(top),
        }
    }

    /// The instance with id `prim`.
    #[inline]
    pub fn instance(&self, prim: PrimId) -> &Instance {
        let i = prim as usize;
        if i < self.bounded.len() {
            &self.bounded[i]
        } else {
            &self.planes[i - self.bounded.len()]
        }
    }

    /// Number of primitives (bounded + planes).
    pub fn len(&self) -> usize {
        self.bounded.len() + self.planes.len()
    }

    /// True when the frame has no geometry.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The nearest hit of `r` in `(0, r.t_max)`, through the BVH.
    #[inline]
    pub fn intersect(&self, r: &Ray) -> Option<SceneHit> {
        let mut best: Option<SceneHit> = None;
        let mut t_max = r.t_max;
        let n = self.bounded.len() as u32;
        for (i, p) in self.planes.iter().enumerate() {
            if let Some(h) = intersect_instance(p, r, t_max) {
                t_max = h.t;
                best = Some(SceneHit {
                    prim: n + i as u32,
                    local: h,
                });
            }
        }
        if self.bounded.len() <= FLAT {
            let inv = r.dir.recip();
            for (i, (inst, b)) in self.bounded.iter().zip(&self.bounds).enumerate() {
                if may_hit(b, r.origin, inv, t_max)
                    && let Some(h) = intersect_instance(inst, r, t_max)
                {
                    t_max = h.t;
                    best = Some(SceneHit {
                        prim: i as u32,
                        local: h,
                    });
                }
            }
            return best;
        }
        if let Some(top) = &self.top {
            let bray = crate::math::bvh_ray(r.origin, r.dir, t_max);
            let mut hit = obvhs::ray::RayHit::none();
            top.ray_traverse(bray, &mut hit, |br, i| {
                match intersect_instance(&self.bounded[i], r, br.tmax) {
                    Some(h) if h.t < br.tmax => {
                        best = Some(SceneHit {
                            prim: i as u32,
                            local: h,
                        });
                        h.t
                    }
                    _ => f32::INFINITY,
                }
            });
        }
        best
    }

    /// The nearest hit by testing every primitive (reference for tests).
    pub fn intersect_brute_force(&self, r: &Ray) -> Option<SceneHit> {
        let mut best: Option<SceneHit> = None;
        let mut t_max = r.t_max;
        for prim in 0..self.len() as u32 {
            if let Some(h) = intersect_instance(self.instance(prim), r, t_max) {
                t_max = h.t;
                best = Some(SceneHit { prim, local: h });
            }
        }
        best
    }

    /// True if anything blocks `r` in `(0, r.t_max)`. Tests the cached occluder first
    /// (one primitive, or one triangle of a mesh) and stores the blocker found, so coherent
    /// shadow rays to one light usually need a single test. The answer does not depend on
    /// the cache.
    #[inline]
    pub fn occluded(&self, r: &Ray, cache: &mut Occluder) -> bool {
        if cache.prim != NO_PRIM && hits_cached(self.instance(cache.prim), cache.sub, r) {
            return true;
        }
        let n = self.bounded.len() as u32;
        for (i, p) in self.planes.iter().enumerate() {
            if occluder(p, r, r.t_max).is_some() {
                *cache = Occluder {
                    prim: n + i as u32,
                    sub: 0,
                };
                return true;
            }
        }
        if self.bounded.len() <= FLAT {
            let inv = r.dir.recip();
            for (i, (inst, b)) in self.bounded.iter().zip(&self.bounds).enumerate() {
                if may_hit(b, r.origin, inv, r.t_max)
                    && let Some(sub) = occluder(inst, r, r.t_max)
                {
                    *cache = Occluder {
                        prim: i as u32,
                        sub,
                    };
                    return true;
                }
            }
            return false;
        }
        if let Some(top) = &self.top {
            let bray = crate::math::bvh_ray(r.origin, r.dir, r.t_max);
            let mut found = Occluder::NONE;
            let miss =
                top.ray_traverse_miss(bray, |_, i| match occluder(&self.bounded[i], r, r.t_max) {
                    Some(sub) => {
                        found = Occluder {
                            prim: i as u32,
                            sub,
                        };
                        0.0
                    }
                    None => f32::INFINITY,
                });
            if !miss {
                *cache = found;
                return true;
            }
        }
        false
    }

    /// The primitives that could block some ray inside `beam` (see [`beam`]); `None`
    /// when there are too many to be worth testing one by one, in which case each ray
    /// should use [`Geometry::occluded`].
    pub fn beam_candidates(
        &self,
        beam: &Beam,
        skip: impl Fn(&Instance) -> bool,
    ) -> Option<Candidates> {
        let mut out = Candidates::EMPTY;
        let n = self.bounded.len() as u32;
        for (i, p) in self.planes.iter().enumerate() {
            let maybe = match (&p.shape, &p.placement) {
                (
                    Shape::Plane { normal },
                    Placement::Static {
                        object_from_world, ..
                    },
                ) => beam.crosses(|v| normal.dot(object_from_world.transform_point3a(v))),
                _ => true,
            };
            if maybe && !out.push(n + i as u32) {
                return None;
            }
        }
        if let Some(top) = &self.top
            && !beam::gather(top, beam, &mut out, |id| {
                !skip(&self.bounded[id]) && beam.overlaps(&self.bounds[id])
            })
        {
            return None;
        }
        Some(out)
    }

    /// [`Geometry::occluded`] for a ray inside the beam that gave `candidates`: tests the
    /// cached occluder, then only the candidates. Same answer, far fewer tests.
    #[inline]
    pub fn occluded_among(&self, r: &Ray, candidates: &Candidates, cache: &mut Occluder) -> bool {
        let ids = candidates.ids();
        if ids.is_empty() {
            return false;
        }
        if cache.prim != NO_PRIM && hits_cached(self.instance(cache.prim), cache.sub, r) {
            return true;
        }
        for &prim in ids {
            if let Some(sub) = occluder(self.instance(prim), r, r.t_max) {
                *cache = Occluder { prim, sub };
                return true;
            }
        }
        false
    }

    /// The world-space surface at a hit of `r`.
    #[inline]
    pub fn surface(&self, r: &Ray, hit: &SceneHit) -> Surface {
        self.surface_for(r, hit, true)
    }

    /// The world-space surface at a hit of `r`; without `detail`, texture coordinates and
    /// their derivatives may be left at zero where they cost extra (for materials that
    /// read neither, see [`Material::reads_uv`](crate::shading::Material::reads_uv)).
    #[inline]
    pub fn surface_for(&self, r: &Ray, hit: &SceneHit, detail: bool) -> Surface {
        let inst = self.instance(hit.prim);
        let (object_from_world, world_from_object) = inst.placement.matrices(r.time);
        let o = object_from_world.transform_point3a(r.origin);
        let d = object_from_world.transform_vector3a(r.dir);
        let s: LocalSurface = match &inst.shape {
            Shape::Sphere { radius } => sphere::surface(o, d, *radius, &hit.local, detail),
            Shape::Plane { normal } => plane::surface(o, d, *normal, &hit.local),
            Shape::Triangle { v } => triangle::surface(v, &hit.local),
            Shape::Cuboid { min, max } => aabox::surface(o, d, *min, *max, &hit.local),
            Shape::Mesh(m) => m.surface(&hit.local),
        };
        let normal_matrix = object_from_world.matrix3.transpose();
        let n_geom = (normal_matrix * s.n_geom).normalize();
        Surface {
            p: world_from_object.transform_point3a(s.p),
            n_geom,
            n_shading: if s.n_shading == s.n_geom {
                n_geom
            } else {
                (normal_matrix * s.n_shading).normalize()
            },
            uv: s.uv,
            p_object: s.p,
            dpdu: world_from_object.transform_vector3a(s.dpdu),
            dpdv: world_from_object.transform_vector3a(s.dpdv),
            normal_to_world: normal_matrix,
            material: inst.material,
        }
    }
}
