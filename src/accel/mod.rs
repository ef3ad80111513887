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

use std::sync::Arc;
use std::time::Duration;

use obvhs::{BvhBuildParams, cwbvh::CwBvh, cwbvh::builder::build_cwbvh};

use crate::geometry::packet::{Ray4, traverse4};
use crate::geometry::{LocalHit, LocalSurface, Mesh, Shape, aabox, plane, sphere, triangle};
use crate::math::{Aabb, Mat3A, Ray, Vec2, Vec3A};
use crate::motion::Placement;
use beam::{Beam, Candidates};
use glam::Vec4;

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

/// A shape of one kind placed in the world with a material: the element type of the
/// per-kind arrays of [`Geometry`].
#[derive(Clone, Debug)]
pub struct Placed<S> {
    /// Object-space shape parameters.
    pub shape: S,
    /// Where it is over time.
    pub placement: Placement,
    /// Index into the frame's materials.
    pub material: u32,
}

/// The kinds of bounded primitives; each has its own flat array in [`Geometry`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// [`Geometry::spheres`].
    Sphere,
    /// [`Geometry::cuboids`].
    Cuboid,
    /// [`Geometry::triangles`].
    Triangle,
    /// [`Geometry::meshes`].
    Mesh,
}

/// A BVH leaf slot's primitive: its kind and its index in that kind's array, in 32 bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Leaf(u32);

impl Leaf {
    const INDEX_BITS: u32 = 30;

    fn new(kind: Kind, index: usize) -> Leaf {
        assert!(
            index < 1 << Self::INDEX_BITS,
            "too many primitives of one kind"
        );
        Leaf(((kind as u32) << Self::INDEX_BITS) | index as u32)
    }

    /// The kind of primitive.
    #[inline(always)]
    pub fn kind(self) -> Kind {
        match self.0 >> Self::INDEX_BITS {
            0 => Kind::Sphere,
            1 => Kind::Cuboid,
            2 => Kind::Triangle,
            _ => Kind::Mesh,
        }
    }

    /// Index in the kind's array.
    #[inline(always)]
    pub fn index(self) -> usize {
        (self.0 & ((1 << Self::INDEX_BITS) - 1)) as usize
    }
}

/// A frame's primitives, in flat arrays grouped by kind, and the top-level BVH over the
/// bounded ones. Primitive ids (`PrimId`) are BVH leaf slots `0..leaves.len()`, then
/// planes; `leaves` maps a slot to its kind and index. Each kind's array is filled in
/// leaf order, so a traversal that walks neighbouring leaves reads neighbouring entries.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// Spheres (radius).
    pub spheres: Vec<Placed<f32>>,
    /// Boxes (object-space min and max corners).
    pub cuboids: Vec<Placed<[Vec3A; 2]>>,
    /// Single triangles (corners).
    pub triangles: Vec<Placed<[Vec3A; 3]>>,
    /// Mesh instances (shared meshes with their own BVHs).
    pub meshes: Vec<Placed<Arc<Mesh>>>,
    /// Infinite planes (unit normal), outside the BVH.
    pub planes: Vec<Placed<Vec3A>>,
    /// Per plane (the same length as `planes`), its world equation if it does not move
    /// (see [`plane::world_equation`]): such planes are tested without a transform.
    plane_eqs: Vec<Option<Vec4>>,
    /// BVH leaf slot to primitive.
    pub leaves: Vec<Leaf>,
    /// World bounds (swept over the shutter) per leaf slot.
    pub bounds: Vec<Aabb>,
    /// For frames of at most [`FLAT`] leaves, which rays test without the BVH: the
    /// bounds padded against rounding (empty otherwise).
    pub flat: Vec<Aabb>,
    /// The same padded bounds in SIMD lanes (lanes as boxes), for single rays.
    pub flat4: FlatBounds,
    /// Top-level BVH over the leaves (None when there are none).
    pub top: Option<CwBvh>,
}

/// Up to [`FLAT`] boxes in SoA form, so that one ray slab-tests all of them at once.
#[derive(Clone, Copy, Debug, Default)]
pub struct FlatBounds {
    min: [Vec4; 3],
    max: [Vec4; 3],
    /// Bit k set for the boxes that exist.
    lanes: u32,
}

impl FlatBounds {
    fn new(boxes: &[Aabb]) -> FlatBounds {
        const { assert!(FLAT <= 4) };
        let axis = |f: &dyn Fn(&Aabb) -> f32| {
            Vec4::from_array(std::array::from_fn(|k| boxes.get(k).map_or(0.0, f)))
        };
        FlatBounds {
            min: [axis(&|b| b.min.x), axis(&|b| b.min.y), axis(&|b| b.min.z)],
            max: [axis(&|b| b.max.x), axis(&|b| b.max.y), axis(&|b| b.max.z)],
            lanes: (1 << boxes.len()) - 1,
        }
    }

    /// Which boxes the segment `(0, t_max)` of the ray from `o` with inverse direction
    /// `inv` may touch (bit k for box k), each box grown further by `grow` (1e-5 of the
    /// origin's largest coordinate: far origins round more), and the distance at which it
    /// enters each; all boxes at once, in SIMD lanes.
    #[inline(always)]
    fn may_hit(&self, o: Vec3A, inv: Vec3A, t_max: f32, grow: f32) -> (u32, Vec4) {
        let g = Vec4::splat(grow);
        let slab = |axis: usize, o: f32, inv: f32| {
            let t0 = (self.min[axis] - g - Vec4::splat(o)) * Vec4::splat(inv);
            let t1 = (self.max[axis] + g - Vec4::splat(o)) * Vec4::splat(inv);
            (t0.min(t1), t0.max(t1))
        };
        let (n0, f0) = slab(0, o.x, inv.x);
        let (n1, f1) = slab(1, o.y, inv.y);
        let (n2, f2) = slab(2, o.z, inv.z);
        let near = n0.max(n1).max(n2);
        let far = f0.min(f1).min(f2);
        let miss = near.cmpgt(far) | far.cmple(Vec4::ZERO) | near.cmpge(Vec4::splat(t_max));
        (!miss.bitmask() & self.lanes, near)
    }
}

/// Frames with at most this many bounded primitives skip the top-level BVH: each ray
/// slab-tests their bounds (all at once, in SIMD lanes), which costs less than setting up
/// a traversal.
pub const FLAT: usize = 4;

/// `b` grown on every axis by 1e-5 of its size plus its largest coordinate (the slab
/// test of [`FlatBounds::may_hit`] on it cannot drop a hit by rounding, even for flat boxes).
fn padded(b: &Aabb) -> Aabb {
    let scale = (b.max - b.min).max_element() + b.min.abs().max(b.max.abs()).max_element();
    let pad = Vec3A::splat(scale * 1e-5);
    Aabb::new(b.min - pad, b.max + pad)
}

/// `(0..n).map(f)` collected, in parallel when `n` is large enough to repay rayon's
/// dispatch (a frame of a few entities must not pay tens of microseconds for it).
fn tabulate<U: Send>(n: usize, f: impl Fn(usize) -> U + Sync + Send) -> Vec<U> {
    use rayon::prelude::*;
    if n >= 4096 {
        (0..n).into_par_iter().map(f).collect()
    } else {
        (0..n).map(f).collect()
    }
}

/// Ray `r` in the object space of `placement`.
#[inline(always)]
fn to_object(placement: &Placement, r: &Ray) -> (Vec3A, Vec3A) {
    let m = placement.object_from_world(r.time);
    (m.transform_point3a(r.origin), m.transform_vector3a(r.dir))
}

/// Nearest hit of `r` with one instance in `(0, t_max)`.
#[inline]
pub fn intersect_instance(inst: &Instance, r: &Ray, t_max: f32) -> Option<LocalHit> {
    let (o, d) = to_object(&inst.placement, r);
    match &inst.shape {
        Shape::Sphere { radius } => sphere::intersect(o, d, *radius, t_max),
        Shape::Plane { normal } => plane::intersect(o, d, *normal, t_max),
        Shape::Triangle { v } => triangle::intersect(o, d, v[0], v[1], v[2], t_max),
        Shape::Cuboid { min, max } => aabox::intersect(o, d, *min, *max, t_max),
        Shape::Mesh(m) => m.intersect(o, d, t_max),
    }
}

impl Geometry {
    /// Builds the top-level BVH over `bounded` with their world `bounds` (swept over the
    /// shutter) and sorts the instances into the per-kind arrays in BVH leaf order.
    pub fn build(bounded: Vec<Instance>, bounds: &[Aabb], planes: Vec<Instance>) -> Geometry {
        assert_eq!(bounded.len(), bounds.len());
        Self::build_with(bounds, planes, |i| {
            let b = &bounded[i];
            (&b.shape, &b.placement, b.material)
        })
    }

    /// Builds the top-level BVH over `bounds` (swept over the shutter) and copies each
    /// instance (`parts(i)`: shape, placement and material of entry `i` of the bounds list)
    /// once, in parallel, into its kind's array in BVH leaf order.
    pub fn build_with<'a>(
        bounds: &[Aabb],
        planes: Vec<Instance>,
        parts: impl Fn(usize) -> (&'a Shape, &'a Placement, u32) + Sync,
    ) -> Geometry {
        let mut g = Geometry {
            planes: planes
                .into_iter()
                .filter_map(|p| match p.shape {
                    Shape::Plane { normal } => Some(Placed {
                        shape: normal,
                        placement: p.placement,
                        material: p.material,
                    }),
                    _ => {
                        debug_assert!(false, "a bounded shape among the planes");
                        None
                    }
                })
                .collect(),
            ..Geometry::default()
        };
        g.plane_eqs = g
            .planes
            .iter()
            .map(|p| match &p.placement {
                Placement::Static {
                    object_from_world, ..
                } => Some(plane::world_equation(object_from_world, p.shape)),
                Placement::Moving { .. } => None,
            })
            .collect();
        if bounds.is_empty() {
            return g;
        }
        // Rebuilt every frame: favour build speed (PLOC, light reinsertion).
        let top = build_cwbvh(
            bounds,
            BvhBuildParams::very_fast_build(),
            &mut Duration::default(),
        );
        let order = &top.primitive_indices;
        let kind = |shape: &Shape| match shape {
            Shape::Cuboid { .. } => Kind::Cuboid,
            Shape::Triangle { .. } => Kind::Triangle,
            Shape::Mesh(_) => Kind::Mesh,
            // Planes never get bounds; a sphere of radius 0 keeps the slot valid anyway.
            Shape::Sphere { .. } | Shape::Plane { .. } => Kind::Sphere,
        };
        // Kinds in entry order first (a sequential read of the entries), so the passes
        // below in leaf order only touch each entry once, for its own kind.
        let by_entry: Vec<Kind> = tabulate(bounds.len(), |i| kind(parts(i).0));
        // Per kind, the entries of that kind in leaf order.
        let mut of_kind: [Vec<u32>; 4] = Default::default();
        g.leaves = order
            .iter()
            .map(|&i| {
                let k = by_entry[i as usize];
                let list = &mut of_kind[k as usize];
                list.push(i);
                Leaf::new(k, list.len() - 1)
            })
            .collect();
        g.bounds = tabulate(order.len(), |slot| bounds[order[slot] as usize]);
        if g.bounds.len() <= FLAT {
            g.flat = g.bounds.iter().map(padded).collect();
            g.flat4 = FlatBounds::new(&g.flat);
        }
        // Each kind's array in leaf order, copied in parallel (an indexed collect).
        fn fill<'a, S: Send>(
            entries: &[u32],
            parts: &(impl Fn(usize) -> (&'a Shape, &'a Placement, u32) + Sync),
            shape: impl Fn(&Shape) -> S + Sync,
        ) -> Vec<Placed<S>> {
            tabulate(entries.len(), |k| {
                let (s, placement, material) = parts(entries[k] as usize);
                Placed {
                    shape: shape(s),
                    placement: placement.clone(),
                    material,
                }
            })
        }
        let [spheres, cuboids, triangles, meshes] = &of_kind;
        // Each list holds only its kind (as `kind` sorts them), so the fallbacks below
        // are never taken; they keep the code total.
        g.spheres = fill(spheres, &parts, |s| match s {
            Shape::Sphere { radius } => *radius,
            _ => 0.0,
        });
        g.cuboids = fill(cuboids, &parts, |s| match s {
            Shape::Cuboid { min, max } => [*min, *max],
            _ => [Vec3A::ZERO; 2],
        });
        g.triangles = fill(triangles, &parts, |s| match s {
            Shape::Triangle { v } => *v,
            _ => [Vec3A::ZERO; 3],
        });
        // Meshes carry their `Arc`: filter, so no placeholder mesh is needed.
        g.meshes = tabulate(meshes.len(), |k| match parts(meshes[k] as usize) {
            (Shape::Mesh(m), placement, material) => Some(Placed {
                shape: m.clone(),
                placement: placement.clone(),
                material,
            }),
            _ => None,
        })
        .into_iter()
        .flatten()
        .collect();
        g.top = Some(top);
        g
    }

    /// Number of bounded primitives (BVH leaves).
    #[inline]
    pub fn bounded_len(&self) -> usize {
        self.leaves.len()
    }

    /// Number of primitives (bounded + planes).
    pub fn len(&self) -> usize {
        self.leaves.len() + self.planes.len()
    }

    /// True when the frame has no geometry.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Placement and material of primitive `prim`.
    #[inline]
    fn parts(&self, prim: PrimId) -> (&Placement, u32) {
        let i = prim as usize;
        let Some(&leaf) = self.leaves.get(i) else {
            let p = &self.planes[i - self.leaves.len()];
            return (&p.placement, p.material);
        };
        let k = leaf.index();
        match leaf.kind() {
            Kind::Sphere => (&self.spheres[k].placement, self.spheres[k].material),
            Kind::Cuboid => (&self.cuboids[k].placement, self.cuboids[k].material),
            Kind::Triangle => (&self.triangles[k].placement, self.triangles[k].material),
            Kind::Mesh => (&self.meshes[k].placement, self.meshes[k].material),
        }
    }

    /// Material index of primitive `prim`.
    #[inline]
    pub fn material(&self, prim: PrimId) -> u32 {
        self.parts(prim).1
    }

    /// Placement of primitive `prim`.
    pub fn placement(&self, prim: PrimId) -> &Placement {
        self.parts(prim).0
    }

    /// The object-space shape of primitive `prim` (for tools and tests; meshes share
    /// their `Arc`).
    pub fn shape(&self, prim: PrimId) -> Shape {
        let i = prim as usize;
        let Some(&leaf) = self.leaves.get(i) else {
            return Shape::Plane {
                normal: self.planes[i - self.leaves.len()].shape,
            };
        };
        let k = leaf.index();
        match leaf.kind() {
            Kind::Sphere => Shape::Sphere {
                radius: self.spheres[k].shape,
            },
            Kind::Cuboid => Shape::Cuboid {
                min: self.cuboids[k].shape[0],
                max: self.cuboids[k].shape[1],
            },
            Kind::Triangle => Shape::Triangle {
                v: self.triangles[k].shape,
            },
            Kind::Mesh => Shape::Mesh(self.meshes[k].shape.clone()),
        }
    }

    /// Nearest hit of `r` in `(0, t_max)` with the primitive in leaf slot `slot`. Not
    /// inlined: folded into the traversal closures it slowed camera rays by 6–8 %.
    #[inline(never)]
    fn hit_leaf(&self, slot: usize, r: &Ray, t_max: f32) -> Option<LocalHit> {
        let leaf = self.leaves[slot];
        let k = leaf.index();
        match leaf.kind() {
            Kind::Sphere => {
                let p = &self.spheres[k];
                let (o, d) = to_object(&p.placement, r);
                sphere::intersect(o, d, p.shape, t_max)
            }
            Kind::Cuboid => {
                let p = &self.cuboids[k];
                let (o, d) = to_object(&p.placement, r);
                aabox::intersect(o, d, p.shape[0], p.shape[1], t_max)
            }
            Kind::Triangle => {
                let p = &self.triangles[k];
                let (o, d) = to_object(&p.placement, r);
                let [a, b, c] = p.shape;
                triangle::intersect(o, d, a, b, c, t_max)
            }
            Kind::Mesh => {
                let p = &self.meshes[k];
                let (o, d) = to_object(&p.placement, r);
                p.shape.intersect(o, d, t_max)
            }
        }
    }

    /// Nearest hit of `r` in `(0, t_max)` with plane `i`.
    #[inline(always)]
    fn hit_plane(&self, i: usize, r: &Ray, t_max: f32) -> Option<LocalHit> {
        if let Some(eq) = self.plane_eqs[i] {
            return plane::intersect_world(eq, r.origin, r.dir, t_max);
        }
        let p = &self.planes[i];
        let (o, d) = to_object(&p.placement, r);
        plane::intersect(o, d, p.shape, t_max)
    }

    /// Nearest hit of `r` in `(0, t_max)` with primitive `prim`.
    #[inline]
    pub fn hit_prim(&self, prim: PrimId, r: &Ray, t_max: f32) -> Option<LocalHit> {
        let i = prim as usize;
        if i < self.leaves.len() {
            self.hit_leaf(i, r, t_max)
        } else {
            self.hit_plane(i - self.leaves.len(), r, t_max)
        }
    }

    /// If `r` hits primitive `prim` in `(0, t_max)`, the blocking sub-primitive (the
    /// triangle of a mesh, 0 otherwise).
    #[inline]
    fn occluder(&self, prim: PrimId, r: &Ray, t_max: f32) -> Option<u32> {
        if let Some(&leaf) = self.leaves.get(prim as usize)
            && leaf.kind() == Kind::Mesh
        {
            let p = &self.meshes[leaf.index()];
            let (o, d) = to_object(&p.placement, r);
            return p.shape.occluder(o, d, t_max);
        }
        self.hit_prim(prim, r, t_max).map(|_| 0)
    }

    /// True if `r` hits the cached occluder (for meshes: just the cached triangle).
    #[inline]
    fn hits_cached(&self, cache: Occluder, r: &Ray) -> bool {
        if let Some(&leaf) = self.leaves.get(cache.prim as usize)
            && leaf.kind() == Kind::Mesh
        {
            let p = &self.meshes[leaf.index()];
            let (o, d) = to_object(&p.placement, r);
            return p.shape.triangle_hit(cache.sub, o, d, r.t_max);
        }
        self.hit_prim(cache.prim, r, r.t_max).is_some()
    }

    /// The nearest hit of `r` in `(0, r.t_max)`, through the BVH.
    #[inline]
    pub fn intersect(&self, r: &Ray) -> Option<SceneHit> {
        let mut best: Option<SceneHit> = None;
        let mut t_max = r.t_max;
        let n = self.leaves.len() as u32;
        for i in 0..self.planes.len() {
            if let Some(h) = self.hit_plane(i, r, t_max) {
                t_max = h.t;
                best = Some(SceneHit {
                    prim: n + i as u32,
                    local: h,
                });
            }
        }
        if self.leaves.len() <= FLAT {
            let grow = 1e-5 * r.origin.abs().max_element();
            let (mut boxes, near) = self.flat4.may_hit(r.origin, r.dir.recip(), t_max, grow);
            while boxes != 0 {
                let i = boxes.trailing_zeros() as usize;
                boxes &= boxes - 1;
                if near[i] < t_max
                    && let Some(h) = self.hit_leaf(i, r, t_max)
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
            top.ray_traverse(bray, &mut hit, |br, i| match self.hit_leaf(i, r, br.tmax) {
                Some(h) if h.t < br.tmax => {
                    best = Some(SceneHit {
                        prim: i as u32,
                        local: h,
                    });
                    h.t
                }
                _ => f32::INFINITY,
            });
        }
        best
    }

    /// The nearest hits of four rays, traced as a packet (see [`geometry::packet`]): the
    /// same hits as [`Geometry::intersect`] on each ray (up to which of two triangles at
    /// exactly the same distance wins), faster when the rays are coherent (camera rays of
    /// neighbouring pixels).
    ///
    /// [`geometry::packet`]: crate::geometry::packet
    pub fn intersect4(&self, rays: &[Ray; 4]) -> [Option<SceneHit>; 4] {
        let packet = Ray4::new(std::array::from_fn(|k| {
            (rays[k].origin, rays[k].dir, rays[k].t_max)
        }));
        self.intersect4_packet(rays, packet)
    }

    /// [`Geometry::intersect4`] of `rays` given also as the packet `world` (the camera
    /// makes its rays in that form).
    pub fn intersect4_packet(&self, rays: &[Ray; 4], mut world: Ray4) -> [Option<SceneHit>; 4] {
        let mut best: [Option<SceneHit>; 4] = [None; 4];
        let n = self.leaves.len() as u32;
        for (i, eq) in self.plane_eqs.iter().enumerate() {
            let prim = n + i as u32;
            match eq {
                Some(eq) => {
                    let (t, hit) = plane::intersect_world4(*eq, world.o, world.d, world.t);
                    for k in 0..4 {
                        if hit & (1 << k) != 0 {
                            world.t[k] = t[k];
                            best[k] = Some(SceneHit {
                                prim,
                                local: LocalHit {
                                    t: t[k],
                                    ..Default::default()
                                },
                            });
                        }
                    }
                }
                None => {
                    for (k, r) in rays.iter().enumerate() {
                        if let Some(h) = self.hit_plane(i, r, world.t[k]) {
                            world.t[k] = h.t;
                            best[k] = Some(SceneHit { prim, local: h });
                        }
                    }
                }
            }
        }
        if self.leaves.is_empty() {
            return best;
        }
        let mut visit = |slot: u32, w: &mut Ray4, lanes: u32| {
            let leaf = self.leaves[slot as usize];
            if leaf.kind() == Kind::Mesh {
                // The lanes into the mesh's object space (each at its own time); lanes
                // that do not reach this leaf sit out with a negative range.
                let p = &self.meshes[leaf.index()];
                let obj: [(Vec3A, Vec3A); 4] =
                    std::array::from_fn(|k| to_object(&p.placement, &rays[k]));
                let mut local = Ray4::new(std::array::from_fn(|k| {
                    let t = if lanes & (1 << k) != 0 { w.t[k] } else { -1.0 };
                    (obj[k].0, obj[k].1, t)
                }));
                let tri = p.shape.intersect4(&mut local);
                for k in 0..4 {
                    if tri[k] != u32::MAX {
                        let (o, d) = obj[k];
                        w.t[k] = local.t[k];
                        best[k] = Some(SceneHit {
                            prim: slot,
                            local: p.shape.hit_record(tri[k], o, d, local.t[k]),
                        });
                    }
                }
            } else if leaf.kind() == Kind::Sphere
                && let Placement::Static {
                    object_from_world, ..
                } = &self.spheres[leaf.index()].placement
            {
                // A sphere that does not move: the four rays at once, in SIMD lanes.
                let (o, d) = w.transformed(object_from_world);
                let (t, hit) = sphere::intersect4(o, d, self.spheres[leaf.index()].shape, w.t);
                for k in 0..4 {
                    if hit & lanes & (1 << k) != 0 {
                        w.t[k] = t[k];
                        best[k] = Some(SceneHit {
                            prim: slot,
                            local: LocalHit {
                                t: t[k],
                                ..Default::default()
                            },
                        });
                    }
                }
            } else {
                for (k, r) in rays.iter().enumerate() {
                    if lanes & (1 << k) != 0
                        && let Some(h) = self.hit_leaf(slot as usize, r, w.t[k])
                    {
                        w.t[k] = h.t;
                        best[k] = Some(SceneHit {
                            prim: slot,
                            local: h,
                        });
                    }
                }
            }
        };
        if self.leaves.len() <= FLAT {
            let [ox, oy, oz] = world.o;
            let grow = Vec4::splat(1e-5) * ox.abs().max(oy.abs()).max(oz.abs());
            for (slot, b) in self.flat.iter().enumerate() {
                let lanes = world.may_hit(b, grow);
                if lanes != 0 {
                    visit(slot as u32, &mut world, lanes);
                }
            }
        } else if let Some(top) = &self.top {
            traverse4(top, &mut world, visit);
        }
        best
    }

    /// The nearest hit by testing every primitive (reference for tests).
    pub fn intersect_brute_force(&self, r: &Ray) -> Option<SceneHit> {
        let mut best: Option<SceneHit> = None;
        let mut t_max = r.t_max;
        for prim in 0..self.len() as u32 {
            if let Some(h) = self.hit_prim(prim, r, t_max) {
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
        if cache.prim != NO_PRIM && self.hits_cached(*cache, r) {
            return true;
        }
        let n = self.leaves.len() as u32;
        for i in 0..self.planes.len() {
            if self.hit_plane(i, r, r.t_max).is_some() {
                *cache = Occluder {
                    prim: n + i as u32,
                    sub: 0,
                };
                return true;
            }
        }
        if self.leaves.len() <= FLAT {
            let grow = 1e-5 * r.origin.abs().max_element();
            let (mut boxes, _) = self.flat4.may_hit(r.origin, r.dir.recip(), r.t_max, grow);
            while boxes != 0 {
                let i = boxes.trailing_zeros() as usize;
                boxes &= boxes - 1;
                if let Some(sub) = self.occluder(i as u32, r, r.t_max) {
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
                top.ray_traverse_miss(bray, |_, i| match self.occluder(i as u32, r, r.t_max) {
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

    /// The primitives that could block some ray inside `beam` (see [`beam`]), leaving
    /// out those whose material `skip` names (a light's own surface); `None` when there
    /// are too many to be worth testing one by one, in which case each ray should use
    /// [`Geometry::occluded`].
    pub fn beam_candidates(&self, beam: &Beam, skip: impl Fn(u32) -> bool) -> Option<Candidates> {
        let mut out = Candidates::EMPTY;
        let n = self.leaves.len() as u32;
        for (i, eq) in self.plane_eqs.iter().enumerate() {
            // The side of an unmoving plane as its ray test computes it (`w·x + k`).
            let maybe = match eq {
                Some(eq) => beam.crosses(|v| Vec3A::from_vec4(*eq).dot(v) + eq.w),
                None => true,
            };
            if maybe && !out.push(n + i as u32) {
                return None;
            }
        }
        if let Some(top) = &self.top
            && !beam::gather(top, beam, &mut out, |id| {
                !skip(self.material(id as u32)) && beam.overlaps(&self.bounds[id])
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
        if cache.prim != NO_PRIM && self.hits_cached(*cache, r) {
            return true;
        }
        for &prim in ids {
            if let Some(sub) = self.occluder(prim, r, r.t_max) {
                *cache = Occluder { prim, sub };
                return true;
            }
        }
        false
    }

    /// [`Geometry::occluded_among`] for up to four rays of one beam at once (`lanes`: bit
    /// k for ray k): the lanes whose rays are blocked. Unmoving spheres and planes among
    /// the candidates are tested against the four rays in SIMD lanes; the answers are
    /// those of the rays one at a time.
    pub fn occluded_among4(
        &self,
        rays: &[Ray; 4],
        lanes: u32,
        candidates: &Candidates,
        cache: &mut Occluder,
    ) -> u32 {
        let ids = candidates.ids();
        if ids.is_empty() || lanes == 0 {
            return 0;
        }
        let mut pending = lanes;
        if cache.prim != NO_PRIM {
            for (k, r) in rays.iter().enumerate() {
                if pending & (1 << k) != 0 && self.hits_cached(*cache, r) {
                    pending &= !(1 << k);
                }
            }
        }
        let packet = Ray4::new(std::array::from_fn(|k| {
            (rays[k].origin, rays[k].dir, rays[k].t_max)
        }));
        let n = self.leaves.len();
        for &prim in ids {
            if pending == 0 {
                break;
            }
            let i = prim as usize;
            // The lanes this candidate blocks, four at once where its kind allows.
            let simd = match self.leaves.get(i) {
                Some(leaf) if leaf.kind() == Kind::Sphere => {
                    let p = &self.spheres[leaf.index()];
                    match &p.placement {
                        Placement::Static {
                            object_from_world, ..
                        } => {
                            let (o, d) = packet.transformed(object_from_world);
                            Some(sphere::intersect4(o, d, p.shape, packet.t).1)
                        }
                        Placement::Moving { .. } => None,
                    }
                }
                None => self.plane_eqs[i - n]
                    .map(|eq| plane::intersect_world4(eq, packet.o, packet.d, packet.t).1),
                _ => None,
            };
            let mut blocked = 0;
            let mut sub = 0;
            match simd {
                Some(hit) => blocked = hit & pending,
                None => {
                    for (k, r) in rays.iter().enumerate() {
                        if pending & (1 << k) != 0
                            && let Some(s) = self.occluder(prim, r, r.t_max)
                        {
                            blocked |= 1 << k;
                            sub = s;
                        }
                    }
                }
            }
            if blocked != 0 {
                *cache = Occluder { prim, sub };
                pending &= !blocked;
            }
        }
        lanes & !pending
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
        let (placement, material) = self.parts(hit.prim);
        let (object_from_world, world_from_object) = placement.matrices(r.time);
        let o = object_from_world.transform_point3a(r.origin);
        let d = object_from_world.transform_vector3a(r.dir);
        let i = hit.prim as usize;
        let s: LocalSurface = match self.leaves.get(i) {
            None => plane::surface(o, d, self.planes[i - self.leaves.len()].shape, &hit.local),
            Some(leaf) => {
                let k = leaf.index();
                match leaf.kind() {
                    Kind::Sphere => {
                        sphere::surface(o, d, self.spheres[k].shape, &hit.local, detail)
                    }
                    Kind::Cuboid => {
                        let [min, max] = self.cuboids[k].shape;
                        aabox::surface(o, d, min, max, &hit.local)
                    }
                    Kind::Triangle => triangle::surface(&self.triangles[k].shape, &hit.local),
                    Kind::Mesh => self.meshes[k].shape.surface(&hit.local),
                }
            }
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
            material,
        }
    }
}
