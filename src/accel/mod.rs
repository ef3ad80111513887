//! Acceleration: the per-frame top-level BVH (a four-wide [`Bvh4`] of single-instance
//! leaves, folded in threes in large frames) over instance bounds swept over the
//! shutter, and the ray queries against it.
//! The renderer asks it questions (nearest hit, is this light visible, the surface here)
//! and does not know how they are answered.
//!
//! The top-level leaf test takes the ray into the instance's object space at the
//! ray's time (through the inverse transform), then intersects the shape there, which for
//! meshes means traversing the mesh's own object-space BVH (built once, see
//! `geometry::mesh`). Object-space directions are not renormalised, so `t` is the same
//! parameter in both spaces and hits of different instances compare directly.
//! Infinite planes stay outside the BVH and are tested by every ray.
//!
//! One file per query, over one shared skeleton:
//! - this file: the frame's primitives in flat arrays by kind, the build, the leaf table
//!   and the one dispatch over leaf kinds (`LeafShape` per kind, `Geometry::on_leaf`);
//! - `walk.rs`: the one walk over the bounded primitives, for single rays and for packets
//!   (small frames slab-test their few bounds at once, others traverse the BVH);
//! - `closest.rs`: nearest hits; `shadow.rs`: occlusion, the shadow cache and
//!   [`Visibility`] (beams, see `beam.rs`, and SIMD lanes behind one call);
//! - `packet.rs`: packets of rays against a mesh instance; `surface.rs`: the world-space surface
//!   at a hit.
//!
//! Depends on `geometry` (the shapes' kernels), `motion` (placements) and `math`; nothing
//! here reads the frame snapshot, materials or lights.

pub mod beam;
mod closest;
mod packet;
mod shadow;
mod surface;
mod walk;

use std::sync::{Arc, Mutex};

use crate::bvh::{Bvh4, build_bvh4_single};
use obvhs::BvhBuildParams;

use crate::geometry::{LocalHit, LocalSurface, Mesh, Shape, aabox, plane, sphere, triangle};
use crate::math::{Aabb, Ray, Ray4, RayPacket, Vec3A, Vec4};
use crate::motion::Placement;
use crate::simd::Wide;
pub use shadow::{ShadowFilter, Visibility};
use surface::StillPlane;
pub use surface::{Surface, Surfaces4};
pub use walk::FLAT;
use walk::FlatBounds;

/// A shape placed in the world with a material.
#[derive(Clone, Debug)]
pub struct Instance {
    /// Object-space shape.
    pub shape: Shape,
    /// Where it is over time.
    pub placement: Placement,
    /// Index into the frame's materials.
    pub material: u32,
    /// Object id: the entity's place in the scene file, from 1 (0 is no object).
    pub object: u32,
}

/// What a build reads of its bounded entries, by entry index: a slice of
/// [`Instance`]s, or the World's rows borrowed by the extract system.
pub trait Entries: Sync {
    /// Object-space shape of entry `i`.
    fn shape(&self, i: usize) -> &Shape;
    /// Where entry `i` is over the frame's shutter.
    fn placement(&self, i: usize) -> Placement;
    /// Material index and object id of entry `i`.
    fn ids(&self, i: usize) -> (u32, u32);
    /// Reads a word of each thing the methods above read of entry `i`, and returns
    /// them mixed: done for a few entries at once before they are copied, it brings
    /// their cache lines in together instead of one entry's after another's (the
    /// copies into leaf order read the entries in random order).
    fn touch(&self, _i: usize) -> u32 {
        0
    }
}

impl Entries for [Instance] {
    fn shape(&self, i: usize) -> &Shape {
        &self[i].shape
    }
    fn placement(&self, i: usize) -> Placement {
        self[i].placement.clone()
    }
    fn ids(&self, i: usize) -> (u32, u32) {
        (self[i].material, self[i].object)
    }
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
    /// Object id ([`Instance::object`]).
    pub object: u32,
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
    /// Per plane (the same length as `planes`), if it does not move, its world equation
    /// (tested without a transform) and what its surfaces need that stays the same
    /// (see [`StillPlane`]).
    still_planes: Vec<Option<StillPlane>>,
    /// BVH leaf slot to primitive.
    pub leaves: Vec<Leaf>,
    /// For frames of at most [`FLAT`] leaves, which rays test without the BVH: their
    /// bounds padded against rounding (empty otherwise).
    flat: FlatBounds,
    /// Top-level BVH over the leaves (None when there are none), shared with the
    /// [`TopLevel`] that keeps it for the next frame.
    pub top: Option<Arc<Bvh4>>,
    /// Per material, what shadow rays crossing it keep (`None`: it blocks them); empty
    /// when no material lets shadow rays through.
    filters: Vec<Option<ShadowFilter>>,
    /// The primitives of filtering materials (leaf slots, then planes), with the padded
    /// bounds of the bounded ones: shadow rays that miss them all pass unattenuated.
    filtering: shadow::Filtering,
    /// Where this frame's largest arrays go when it is dropped, for the next frame's
    /// build to fill again (see [`Spares`]).
    recycle: Option<Arc<Mutex<Spares>>>,
}

/// The largest arrays of a dropped frame, emptied, for the next frame to fill: a fresh
/// allocation of a million instances is faulted in page by page (a tenth of a
/// refitting frame at 1M), while these pages are already there. Only refitting frames
/// take the sphere and leaf arrays; a frame that rebuilds its tree lets them go first,
/// so they never add to the build's peak memory. The bounds come back as soon as the
/// tree has been refitted or built over them (the tree holds its own boxes), except
/// from a large rebuild ([`FOLD_ABOVE`]), which frees them.
#[derive(Debug, Default)]
pub struct Spares {
    spheres: Vec<Placed<f32>>,
    leaves: Vec<Leaf>,
    bounds: Vec<Aabb>,
}

impl Drop for Geometry {
    fn drop(&mut self) {
        let Some(recycle) = self.recycle.take() else {
            return;
        };
        // Emptied here, on the thread that drops the frame, not in the next build.
        self.spheres.clear();
        self.leaves.clear();
        if let Ok(mut spares) = recycle.lock() {
            spares.spheres = std::mem::take(&mut self.spheres);
            spares.leaves = std::mem::take(&mut self.leaves);
        }
    }
}

/// The top-level BVH kept from one frame to the next: refitted to each frame's bounds
/// while its surface-area cost stays within [`REBUILD_GROWTH`] of what it was when built,
/// rebuilt when the cost grows past that or the number of bounded primitives changes.
/// Frames do not depend on which tree they were traced through (nearest hits break
/// exact ties by object id, filtered shadows multiply in object order), so a sequence
/// rendered in one process and the same frames rendered by several give the same images.
#[derive(Clone, Debug, Default)]
pub struct TopLevel {
    kept: Option<Kept>,
    /// What the last frame did.
    pub last: TreeUpdate,
    /// The arrays the last frame returns when it is dropped, and the bounds the last
    /// tree was made over.
    spares: Arc<Mutex<Spares>>,
}

#[derive(Clone, Debug)]
struct Kept {
    bvh: Arc<Bvh4>,
    /// Primitives it was built over.
    len: usize,
    /// Its surface-area cost when built.
    built_cost: f32,
}

/// How a frame got its top-level BVH.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum TreeUpdate {
    /// No bounded primitives.
    #[default]
    None,
    /// Built from scratch.
    Built,
    /// The kept tree refitted; its cost relative to when it was built (1 = as built).
    Refit {
        /// Surface-area cost over the cost when built.
        growth: f32,
    },
}

/// A kept top-level tree whose surface-area cost has grown by more than this fraction
/// since it was built is rebuilt.
pub const REBUILD_GROWTH: f32 = 0.15;

/// Frames of more bounded primitives than this fold the top level's subtrees of up to
/// three primitives into single leaves ([`Bvh4::collapse_single`]): a third fewer nodes
/// (a million instances' tree takes 29 MB instead of 60), for testing up to three
/// instances where their leaf's box is crossed; and they free their bounds while the
/// tree is collapsed. Smaller frames keep every instance's own box (their trees are
/// small, and box tests are cheaper than instance tests) and their bounds' pages.
pub const FOLD_ABOVE: usize = 1 << 16;

impl TopLevel {
    /// An empty vector for the frame's bounds: the last frame's, when its tree kept
    /// them.
    pub fn bounds_vec(&self) -> Vec<Aabb> {
        self.spares
            .lock()
            .map(|mut s| std::mem::take(&mut s.bounds))
            .unwrap_or_default()
    }

    /// The spare arrays of the last frame, taken (empty when it is still alive).
    fn take_spares(&self) -> Spares {
        self.spares
            .lock()
            .map(|mut s| Spares {
                spheres: std::mem::take(&mut s.spheres),
                leaves: std::mem::take(&mut s.leaves),
                bounds: Vec::new(),
            })
            .unwrap_or_default()
    }

    /// The tree over `bounds`: the kept one refitted, or a new one. `bounds` is kept,
    /// emptied, for the next frame, except by a rebuild of more than [`FOLD_ABOVE`]
    /// primitives, which frees it as soon as its BVH2 is built.
    fn tree(&mut self, mut bounds: Vec<Aabb>) -> Arc<Bvh4> {
        if let Some(k) = &mut self.kept
            && k.len == bounds.len()
        {
            // In place when the last frame's snapshot has let go of it.
            let cost = Arc::make_mut(&mut k.bvh).refit(&bounds);
            let growth = cost / k.built_cost.max(f32::MIN_POSITIVE);
            if growth <= 1.0 + REBUILD_GROWTH {
                self.last = TreeUpdate::Refit { growth };
                bounds.clear();
                if let Ok(mut s) = self.spares.lock() {
                    s.bounds = bounds;
                }
                return k.bvh.clone();
            }
        }
        // The spares are not needed by a frame that rebuilds (it is rare) and would only
        // add to the build's peak.
        drop(self.take_spares());
        if let Ok(mut s) = self.spares.lock() {
            s.bounds = Vec::new();
        }
        let len = bounds.len();
        // Favour build speed (PLOC, light reinsertion): most frames refit it. Large
        // frames trade the next frame's page faults on its bounds for a lower peak.
        let large = len > FOLD_ABOVE;
        let fold = if large { 3 } else { 1 };
        let (bvh, bounds) =
            build_bvh4_single(bounds, BvhBuildParams::very_fast_build(), fold, large);
        if let Ok(mut s) = self.spares.lock() {
            s.bounds = bounds;
        }
        let built_cost = bvh.cost();
        let bvh = Arc::new(bvh);
        self.kept = Some(Kept {
            bvh: bvh.clone(),
            len,
            built_cost,
        });
        self.last = TreeUpdate::Built;
        bvh
    }
}

/// Entries touched together ahead of their copies ([`Entries::touch`]): as many as
/// the processor's out-of-order window holds the reads of.
const TOUCH: usize = 8;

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

/// [`tabulate`] into `into` (emptied first), whose allocation is kept when it is large
/// enough.
fn tabulate_into<U: Send>(
    mut into: Vec<U>,
    n: usize,
    f: impl Fn(usize) -> U + Sync + Send,
) -> Vec<U> {
    use rayon::prelude::*;
    into.clear();
    if n >= 4096 {
        into.par_extend((0..n).into_par_iter().map(f));
    } else {
        into.extend((0..n).map(f));
    }
    into
}

/// Ray `r` in the object space of `placement`.
#[inline(always)]
fn to_object(placement: &Placement, r: &Ray) -> (Vec3A, Vec3A) {
    let m = placement.object_from_world(r.time);
    (m.transform_point3a(r.origin), m.transform_vector3a(r.dir))
}

impl Geometry {
    /// Builds the top-level BVH over `bounded` with their world `bounds` (swept over the
    /// shutter) and sorts the instances into the per-kind arrays in BVH leaf order.
    pub fn build(bounded: Vec<Instance>, bounds: &[Aabb], planes: Vec<Instance>) -> Geometry {
        assert_eq!(bounded.len(), bounds.len());
        Self::build_with(
            bounds.to_vec(),
            planes,
            &mut TopLevel::default(),
            &bounded[..],
        )
    }

    /// Builds the top-level BVH over `bounds` (swept over the shutter) and copies each
    /// of the `entries` (entry `i` has bounds `bounds[i]`) once, in parallel, into its
    /// kind's array in BVH leaf order.
    pub fn build_with<E: Entries + ?Sized>(
        bounds: Vec<Aabb>,
        planes: Vec<Instance>,
        top: &mut TopLevel,
        entries: &E,
    ) -> Geometry {
        let mut g = Geometry::default();
        g.planes = planes
            .into_iter()
            .filter_map(|p| match p.shape {
                Shape::Plane { normal } => Some(Placed {
                    shape: normal.into(),
                    placement: p.placement,
                    material: p.material,
                    object: p.object,
                }),
                _ => {
                    debug_assert!(false, "a bounded shape among the planes");
                    None
                }
            })
            .collect();
        g.still_planes = g.planes.iter().map(StillPlane::of).collect();
        if bounds.is_empty() {
            top.last = TreeUpdate::None;
            return g;
        }
        let recycle = top.spares.clone();
        let tree = top.tree(bounds);
        let spares = top.take_spares();
        g.recycle = Some(recycle);
        let top = tree;
        let order = &top.prims;
        let kind = |shape: &Shape| match shape {
            Shape::Cuboid { .. } => Kind::Cuboid,
            Shape::Triangle { .. } => Kind::Triangle,
            Shape::Mesh(_) => Kind::Mesh,
            // Planes never get bounds; a sphere of radius 0 keeps the slot valid anyway.
            Shape::Sphere { .. } | Shape::Plane { .. } => Kind::Sphere,
        };
        // Kinds in entry order first (a sequential read of the entries), so the passes
        // below in leaf order only touch each entry once, for its own kind.
        let by_entry: Vec<Kind> = tabulate(order.len(), |i| kind(entries.shape(i)));
        // Per kind, the entries of that kind in leaf order.
        let mut of_kind: [Vec<u32>; 4] = Default::default();
        g.leaves = spares.leaves;
        g.leaves.extend(order.iter().map(|&i| {
            let k = by_entry[i as usize];
            let list = &mut of_kind[k as usize];
            list.push(i);
            Leaf::new(k, list.len() - 1)
        }));
        if order.len() <= FLAT {
            let slots: Vec<u32> = (0..order.len() as u32).collect();
            g.flat = FlatBounds::new(&top.leaf_boxes(&slots));
        }
        // Each kind's array in leaf order, copied in parallel (an indexed collect).
        fn fill<S: Send, E: Entries + ?Sized>(
            into: Vec<Placed<S>>,
            of_kind: &[u32],
            entries: &E,
            shape: impl Fn(&Shape) -> S + Sync,
        ) -> Vec<Placed<S>> {
            tabulate_into(into, of_kind.len(), |k| {
                if k % TOUCH == 0 {
                    let batch = &of_kind[k..of_kind.len().min(k + TOUCH)];
                    let touched = batch.iter().fold(0, |a, &i| a ^ entries.touch(i as usize));
                    std::hint::black_box(touched);
                }
                let i = of_kind[k] as usize;
                let (material, object) = entries.ids(i);
                Placed {
                    shape: shape(entries.shape(i)),
                    placement: entries.placement(i),
                    material,
                    object,
                }
            })
        }
        let [spheres, cuboids, triangles, meshes] = &of_kind;
        // Each list holds only its kind (as `kind` sorts them), so the fallbacks below
        // are never taken; they keep the code total.
        g.spheres = fill(spares.spheres, spheres, entries, |s| match s {
            Shape::Sphere { radius } => *radius,
            _ => 0.0,
        });
        g.cuboids = fill(Vec::new(), cuboids, entries, |s| match s {
            Shape::Cuboid { min, max } => [(*min).into(), (*max).into()],
            _ => [Vec3A::ZERO; 2],
        });
        g.triangles = fill(Vec::new(), triangles, entries, |s| match s {
            Shape::Triangle { v } => v.map(Vec3A::from),
            _ => [Vec3A::ZERO; 3],
        });
        // Meshes carry their `Arc`: filter, so no placeholder mesh is needed.
        g.meshes = tabulate(meshes.len(), |k| {
            let i = meshes[k] as usize;
            let Shape::Mesh(m) = entries.shape(i) else {
                return None;
            };
            let (material, object) = entries.ids(i);
            Some(Placed {
                shape: m.clone(),
                placement: entries.placement(i),
                material,
                object,
            })
        })
        .into_iter()
        .flatten()
        .collect();
        g.top = Some(top);
        g
    }

    /// World bounds (swept over the shutter) of the primitive in leaf slot `slot`, as
    /// the top-level tree holds them (its leaf's box: the union of several above
    /// [`FOLD_ABOVE`] primitives): a search of the tree, for tests and inspection.
    pub fn slot_bounds(&self, slot: usize) -> Option<Aabb> {
        let top = self.top.as_ref()?;
        (slot < self.leaves.len()).then(|| top.leaf_boxes(&[slot as u32])[0])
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

    /// The world equation of plane `i` if it does not move ([`plane::world_equation`]).
    #[inline(always)]
    fn plane_eq(&self, i: usize) -> Option<Vec4> {
        self.still_planes[i].as_ref().map(|s| s.eq)
    }

    /// Runs `query` on primitive `prim` as its own kind: planes here, bounded
    /// primitives by [`Geometry::on_leaf`].
    #[inline(always)]
    fn on_prim<'g, Q: PrimQuery<'g>>(&'g self, prim: PrimId, query: Q) -> Q::Out {
        let i = prim as usize;
        match i.checked_sub(self.leaves.len()) {
            Some(plane) => query.run(&self.planes[plane]),
            None => self.on_leaf(i, query),
        }
    }

    /// Runs `query` on the primitive in leaf slot `slot` as its own kind: the one place
    /// where a slot is looked up in the leaf table and its kind's array.
    #[inline(always)]
    fn on_leaf<'g, Q: PrimQuery<'g>>(&'g self, slot: usize, query: Q) -> Q::Out {
        let leaf = self.leaves[slot];
        let k = leaf.index();
        match leaf.kind() {
            Kind::Sphere => query.run(&self.spheres[k]),
            Kind::Cuboid => query.run(&self.cuboids[k]),
            Kind::Triangle => query.run(&self.triangles[k]),
            Kind::Mesh => query.run(&self.meshes[k]),
        }
    }

    /// Material index of primitive `prim`.
    #[inline]
    pub fn material(&self, prim: PrimId) -> u32 {
        struct Material;
        impl PrimQuery<'_> for Material {
            type Out = u32;
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &Placed<S>) -> u32 {
                p.material
            }
        }
        self.on_prim(prim, Material)
    }

    /// Object id of primitive `prim` ([`Instance::object`]).
    #[inline]
    pub fn object(&self, prim: PrimId) -> u32 {
        struct Object;
        impl PrimQuery<'_> for Object {
            type Out = u32;
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &Placed<S>) -> u32 {
                p.object
            }
        }
        self.on_prim(prim, Object)
    }

    /// Where primitive `prim` is over time.
    #[inline]
    pub fn placement(&self, prim: PrimId) -> &Placement {
        struct Where;
        impl<'g> PrimQuery<'g> for Where {
            type Out = &'g Placement;
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &'g Placed<S>) -> &'g Placement {
                &p.placement
            }
        }
        self.on_prim(prim, Where)
    }
}

/// A question about one placed primitive, asked of it as its own kind (`run` is generic
/// over the shape, which a closure cannot be); [`Geometry::on_prim`] dispatches it.
trait PrimQuery<'g> {
    /// The answer.
    type Out;
    /// Answers for primitive `p`.
    fn run<S: LeafShape>(self, p: &'g Placed<S>) -> Self::Out;
}

/// The object-space kernels of one kind of primitive (implemented by its shape data, the
/// element type of its array in [`Geometry`]): the one place per kind that says how it is
/// hit, how it blocks shadow rays and what its surface is. The defaults hold for every
/// shape without a cheaper way.
trait LeafShape: Sized {
    /// Nearest hit of the object-space ray `(o, d)` in `(0, t_max)`.
    fn hit(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit>;

    /// If `(o, d)` is blocked in `(0, t_max)`, the blocking sub-primitive (any, not the
    /// nearest).
    #[inline(always)]
    fn occluder(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<u32> {
        self.hit(o, d, t_max).map(|_| 0)
    }

    /// [`LeafShape::occluder`] for the world ray `r` and the placed `p`; by default out
    /// of line (see [`hit_one`]).
    #[inline(always)]
    fn occluder_of(p: &Placed<Self>, r: &Ray, t_max: f32) -> Option<u32> {
        occluder_one(p, r, t_max)
    }

    /// True if sub-primitive `sub` (a cached occluder) blocks `(o, d)` in `(0, t_max)`.
    #[inline(always)]
    fn blocks_again(&self, _sub: u32, o: Vec3A, d: Vec3A, t_max: f32) -> bool {
        self.hit(o, d, t_max).is_some()
    }

    /// The object-space surface at a hit of `(o, d)`; without `detail`, uv and its
    /// derivatives may be left at zero where they cost extra.
    fn surface(&self, o: Vec3A, d: Vec3A, hit: &LocalHit, detail: bool) -> LocalSurface;

    /// One over the radius of curvature (object space; 0: flat, or not known).
    #[inline(always)]
    fn curvature(&self) -> f32 {
        0.0
    }

    /// Calls `f` with the object-space normal (either orientation) of every crossing of
    /// `(o, d)` with the surface in `(0, t_max)`, in no particular but a fixed order (for
    /// shadow rays filtered by transparent surfaces). By default the nearest hit only,
    /// which is all there is for flat shapes.
    #[inline(always)]
    fn crossings(&self, o: Vec3A, d: Vec3A, t_max: f32, f: &mut impl FnMut(Vec3A)) {
        if let Some(h) = self.hit(o, d, t_max) {
            f(self.surface(o, d, &h, false).n_geom);
        }
    }

    /// Nearest hits of the rays of `lanes` (bit k for ray k, `w` the rays as a packet)
    /// before `w.t`: shortens `w.t` and records the hits in `out`. The default takes the
    /// rays one at a time.
    #[inline(always)]
    fn hit4(p: &Placed<Self>, rays: &[Ray; 4], w: &mut Ray4, lanes: u32, out: &mut Best) {
        hit_by_ray(p, rays, w, lanes, out)
    }

    /// The lanes of `pending` (of `rays`, `w` the packet) that `p` blocks in `(0, t)`
    /// (each lane's `t` in `w`): by default one ray at a time.
    #[inline(always)]
    fn blocks_wide<L: Wide>(p: &Placed<Self>, rays: &[Ray], w: &RayPacket<L>, pending: u32) -> u32 {
        let mut blocked = 0;
        for (k, r) in rays.iter().enumerate() {
            if pending & (1 << k) != 0 && Self::occluder_of(p, r, w.t.lane(k)).is_some() {
                blocked |= 1 << k;
            }
        }
        blocked
    }

    /// [`LeafShape::hit4`] for wider packets (the eight-ray AVX2 packets of
    /// `crate::cpu`); by default one ray at a time.
    #[inline(always)]
    fn hit_wide<L: Wide>(
        p: &Placed<Self>,
        rays: &[Ray],
        w: &mut RayPacket<L>,
        lanes: u32,
        out: &mut Best,
    ) {
        hit_by_ray(p, rays, w, lanes, out)
    }

    /// The rays of `pending` (bit k for ray k, `w` the rays as a packet) that `p` blocks,
    /// and the sub-primitive of the last one blocked. The default takes the rays one at
    /// a time.
    #[inline(always)]
    fn blocks4(p: &Placed<Self>, rays: &[Ray; 4], _w: &Ray4, pending: u32) -> (u32, u32) {
        blocks4_by_ray(p, rays, pending)
    }
}

/// The nearest hits of a packet so far, and the leaf being tested, into which
/// [`LeafShape::hit4`] records what it finds.
pub(super) struct Best<'a> {
    /// The leaf slot being tested.
    pub(super) prim: PrimId,
    /// Its object id.
    pub(super) object: u32,
    /// Per lane, the nearest hit so far.
    pub(super) best: &'a mut [Option<SceneHit>],
    /// Per lane, the object id of that hit (`u32::MAX` for none).
    pub(super) objects: &'a mut [u32],
}

impl<'a> Best<'a> {
    /// For the hits of leaf slot `slot` (its object id set by the shape's query).
    #[inline(always)]
    fn leaf(slot: PrimId, best: &'a mut [Option<SceneHit>], objects: &'a mut [u32]) -> Best<'a> {
        Best {
            prim: slot,
            object: u32::MAX,
            best,
            objects,
        }
    }

    /// Whether lane `k` hitting the leaf at `t` (no farther than the lane's best: the
    /// packet's `t` is kept just past it) replaces the best: see [`nearer`].
    #[inline(always)]
    fn beats(&self, k: usize, t: f32) -> bool {
        let best = self.best[k].map_or(f32::INFINITY, |h| h.local.t);
        nearer(t, self.object, best, self.objects[k])
    }

    /// Lane `k` hits the leaf at `local`, which [`Best::beats`] the lane's best: records
    /// it and keeps the lane's range just past it.
    #[inline(always)]
    fn set<L: Wide>(&mut self, k: usize, local: LocalHit, w: &mut RayPacket<L>) {
        w.t.set_lane(k, local.t.next_up());
        self.objects[k] = self.object;
        self.best[k] = Some(SceneHit {
            prim: self.prim,
            local,
        });
    }
}

/// The order of nearest hits: by distance, and between hits at exactly the same distance
/// (coincident faces, a shared edge) by object id, the earlier entity first. So the
/// nearest hit is a function of the primitives alone, whatever order a tree visits them
/// in: each query searches up to just past its best (`next_up`) and lets a tie through.
#[inline(always)]
pub(super) fn nearer(t: f32, object: u32, best_t: f32, best_object: u32) -> bool {
    t < best_t || (t == best_t && object < best_object)
}

/// [`LeafShape::hit4`] one ray at a time (out of line, as [`hit_one`]).
#[inline(never)]
fn hit_by_ray<S: LeafShape, L: Wide>(
    p: &Placed<S>,
    rays: &[Ray],
    w: &mut RayPacket<L>,
    lanes: u32,
    out: &mut Best,
) {
    for (k, r) in rays.iter().enumerate() {
        if lanes & (1 << k) != 0
            && let Some(h) = hit_one(p, r, w.t.lane(k))
            && out.beats(k, h.t)
        {
            out.set(k, h, w);
        }
    }
}

/// [`LeafShape::blocks4`] one ray at a time.
#[inline(always)]
fn blocks4_by_ray<S: LeafShape>(p: &Placed<S>, rays: &[Ray; 4], pending: u32) -> (u32, u32) {
    let (mut blocked, mut sub) = (0, 0);
    for (k, r) in rays.iter().enumerate() {
        if pending & (1 << k) != 0
            && let Some(s) = S::occluder_of(p, r, r.t_max)
        {
            blocked |= 1 << k;
            sub = s;
        }
    }
    (blocked, sub)
}

/// Nearest hit of `r` in `(0, t_max)` with `p`. Not inlined: folded into the traversal
/// closures it slowed camera rays by 6–8 %.
#[inline(never)]
fn hit_one<S: LeafShape>(p: &Placed<S>, r: &Ray, t_max: f32) -> Option<LocalHit> {
    let (o, d) = to_object(&p.placement, r);
    p.shape.hit(o, d, t_max)
}

/// [`LeafShape::occluder`] of `r` in `(0, t_max)` with `p`, kept out of the traversal
/// closures as [`hit_one`] is.
#[inline(never)]
fn occluder_one<S: LeafShape>(p: &Placed<S>, r: &Ray, t_max: f32) -> Option<u32> {
    let (o, d) = to_object(&p.placement, r);
    p.shape.occluder(o, d, t_max)
}

/// The lanes of `w` (among `lanes`) that hit the unmoving sphere `p` in SIMD lanes, with
/// their distances: the single-ray test lane by lane. `None` if the sphere moves.
#[inline(always)]
fn sphere4(p: &Placed<f32>, w: &Ray4) -> Option<(Vec4, u32)> {
    match &p.placement {
        Placement::Static {
            object_from_world, ..
        } => {
            let (o, d) = w.transformed(object_from_world);
            Some(sphere::intersect4(o, d, p.shape, w.t))
        }
        Placement::Moving { .. } | Placement::Child(_) => None,
    }
}

impl LeafShape for f32 {
    #[inline(always)]
    fn hit(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit> {
        sphere::intersect(o, d, *self, t_max)
    }

    #[inline(always)]
    fn curvature(&self) -> f32 {
        if *self > 0.0 { 1.0 / *self } else { 0.0 }
    }

    /// Both roots.
    #[inline(always)]
    fn crossings(&self, o: Vec3A, d: Vec3A, t_max: f32, f: &mut impl FnMut(Vec3A)) {
        for t in sphere::roots(o, d, *self).into_iter().flatten() {
            if t > 0.0 && t < t_max {
                f(o + d * t);
            }
        }
    }

    #[inline(always)]
    fn surface(&self, o: Vec3A, d: Vec3A, hit: &LocalHit, detail: bool) -> LocalSurface {
        sphere::surface(o, d, *self, hit, detail)
    }

    /// An unmoving sphere: the four rays at once, in SIMD lanes.
    #[inline(always)]
    fn hit4(p: &Placed<f32>, rays: &[Ray; 4], w: &mut Ray4, lanes: u32, out: &mut Best) {
        let Some((t, hit)) = sphere4(p, w) else {
            return hit_by_ray(p, rays, w, lanes, out);
        };
        for k in 0..4 {
            if hit & lanes & (1 << k) != 0 && out.beats(k, t[k]) {
                let local = LocalHit {
                    t: t[k],
                    ..Default::default()
                };
                out.set(k, local, w);
            }
        }
    }

    #[inline(always)]
    fn blocks4(p: &Placed<f32>, rays: &[Ray; 4], w: &Ray4, pending: u32) -> (u32, u32) {
        match sphere4(p, w) {
            Some((_, hit)) => (hit & pending, 0),
            None => blocks4_by_ray(p, rays, pending),
        }
    }
}

impl LeafShape for [Vec3A; 2] {
    #[inline(always)]
    fn hit(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit> {
        aabox::intersect(o, d, self[0], self[1], t_max)
    }

    /// Entry and exit.
    #[inline(always)]
    fn crossings(&self, o: Vec3A, d: Vec3A, t_max: f32, f: &mut impl FnMut(Vec3A)) {
        for (t, axis) in aabox::crossings(o, d, self[0], self[1])
            .into_iter()
            .flatten()
        {
            if t > 0.0 && t < t_max {
                f(Vec3A::AXES[axis]);
            }
        }
    }

    #[inline(always)]
    fn surface(&self, o: Vec3A, d: Vec3A, hit: &LocalHit, _detail: bool) -> LocalSurface {
        aabox::surface(o, d, self[0], self[1], hit)
    }
}

impl LeafShape for [Vec3A; 3] {
    #[inline(always)]
    fn hit(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit> {
        let [a, b, c] = *self;
        triangle::intersect(o, d, a, b, c, t_max)
    }

    #[inline(always)]
    fn surface(&self, _o: Vec3A, _d: Vec3A, hit: &LocalHit, _detail: bool) -> LocalSurface {
        triangle::surface(self, hit)
    }
}

impl LeafShape for Arc<Mesh> {
    #[inline(always)]
    fn hit(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit> {
        self.intersect(o, d, t_max)
    }

    /// The mesh's own any-hit traversal.
    #[inline(always)]
    fn occluder(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<u32> {
        Mesh::occluder(self, o, d, t_max)
    }

    /// Inline: the mesh's traversal is the work, not the call.
    #[inline(always)]
    fn occluder_of(p: &Placed<Self>, r: &Ray, t_max: f32) -> Option<u32> {
        let (o, d) = to_object(&p.placement, r);
        p.shape.occluder(o, d, t_max)
    }

    /// Just the cached triangle.
    #[inline(always)]
    fn blocks_again(&self, sub: u32, o: Vec3A, d: Vec3A, t_max: f32) -> bool {
        self.triangle_hit(sub, o, d, t_max)
    }

    /// Every triangle crossed, in one traversal of the mesh's BVH.
    #[inline(always)]
    fn crossings(&self, o: Vec3A, d: Vec3A, t_max: f32, f: &mut impl FnMut(Vec3A)) {
        self.for_each_crossing(o, d, t_max, |[a, b, c]| f((b - a).cross(c - a)));
    }

    #[inline(always)]
    fn surface(&self, _o: Vec3A, _d: Vec3A, hit: &LocalHit, _detail: bool) -> LocalSurface {
        Mesh::surface(self, hit)
    }

    /// The four rays through the mesh's BVH as a packet (see `packet.rs`).
    #[inline(always)]
    fn hit4(p: &Placed<Self>, rays: &[Ray; 4], w: &mut Ray4, lanes: u32, out: &mut Best) {
        packet::mesh_hit(p, rays, w, lanes, out)
    }

    #[inline(always)]
    fn hit_wide<L: Wide>(
        p: &Placed<Self>,
        rays: &[Ray],
        w: &mut RayPacket<L>,
        lanes: u32,
        out: &mut Best,
    ) {
        packet::mesh_hit(p, rays, w, lanes, out)
    }

    #[inline(always)]
    fn blocks_wide<L: Wide>(p: &Placed<Self>, rays: &[Ray], w: &RayPacket<L>, pending: u32) -> u32 {
        packet::mesh_blocked(p, rays, w, pending)
    }
}

/// Planes (unit normal) in object space; the queries test unmoving planes by their world
/// equation instead (see `Geometry::hit_plane`).
impl LeafShape for Vec3A {
    #[inline(always)]
    fn hit(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit> {
        plane::intersect(o, d, *self, t_max)
    }

    #[inline(always)]
    fn surface(&self, o: Vec3A, d: Vec3A, hit: &LocalHit, _detail: bool) -> LocalSurface {
        plane::surface(o, d, *self, hit)
    }
}
