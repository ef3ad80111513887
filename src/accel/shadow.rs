//! Shadow rays: is anything between a point and a light? One ray at a time
//! ([`Geometry::occluded`], with the light's shadow cache), or the set of rays from one
//! point to one area light ([`Visibility`], pbrt-v4's `Unoccluded` for a whole sample
//! set). Behind that one call the set's rays share a beam query (`beam.rs`: the few
//! primitives that could block any of them), test the cached blocker first, and test
//! unmoving spheres and planes four rays at a time in SIMD lanes; every answer is the one
//! a full traversal of that ray would give.
//!
//! Transparent materials may filter shadow rays instead of blocking them
//! ([`ShadowFilter`], set per frame by [`Geometry::set_shadow_filters`]): then occlusion
//! asks only the opaque primitives (the shadow cache and the beams never hold a filtering
//! one), and [`Geometry::filtered`] multiplies what each filtering interface along the
//! ray lets through.

use super::beam::{self, Beam, Candidates};
use super::walk::padded;
use super::{Geometry, LeafShape, NO_PRIM, Occluder, Placed, PrimId, PrimQuery, plane, to_object};
use crate::math::{Aabb, Ray, Ray4, RayPacket, Vec3A};
use crate::shading::material::fresnel_dielectric;
use crate::simd::Wide;

/// What a shadow ray keeps crossing one interface of a material that filters shadows
/// (Whitted's and POV-Ray's transmitted shadow rays: attenuated, not bent).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowFilter {
    /// Transmittance per channel before Fresnel (transparency times tint).
    pub tint: Vec3A,
    /// Relative index of refraction (>= 1) for the Fresnel transmittance, which is taken
    /// as for light arriving from the rarer side: Fresnel is reciprocal, so an unbent ray
    /// crossing a ball keeps the `(1 - F)²` a refracted one would, with no total internal
    /// reflection.
    pub eta: f32,
}

impl ShadowFilter {
    /// What crossing the interface at cosine `cos` (either sign) to its normal keeps.
    #[inline]
    pub fn transmittance(&self, cos: f32) -> Vec3A {
        self.tint * (1.0 - fresnel_dielectric(cos.abs(), self.eta))
    }
}

/// The frame's filtering primitives, for the shadow rays that cross none of them.
#[derive(Clone, Debug, Default)]
pub(super) struct Filtering {
    /// Leaf slots of bounded filtering primitives, ascending (rays multiply their
    /// crossings in object order).
    slots: Vec<u32>,
    /// Their bounds (their leaves' boxes in the top-level tree: a superset of several
    /// where it folds them), padded against rounding.
    bounds: Vec<Aabb>,
    /// Indices of filtering planes.
    planes: Vec<u32>,
    /// Bit `prim` set for every filtering primitive (leaf slots, then planes): the
    /// occlusion walks' test, without looking up the material.
    bits: Vec<u64>,
    /// In a frame of at most [`FLAT`](super::walk::FLAT) bounded primitives and no
    /// filtering plane, bit k set for each filtering leaf slot k: rays whose box test
    /// reaches none of these need no filtering. `None` otherwise, and when no material
    /// filters at all (then nothing needs filtering anyway).
    flat_slots: Option<u32>,
    /// When all the filtering primitives fit in one [`Batch`] of the few-filters path:
    /// that batch's primitives, in its order, with their filters (the same for every
    /// ray, so made once per frame); else empty.
    order: Vec<(PrimId, ShadowFilter)>,
}

/// What the crossings of a world ray with one filtering primitive let through.
struct Crossings<'r> {
    r: &'r Ray,
    filter: ShadowFilter,
}

impl PrimQuery<'_> for Crossings<'_> {
    type Out = Vec3A;
    #[inline(always)]
    fn run<S: LeafShape>(self, p: &Placed<S>) -> Vec3A {
        let object_from_world = p.placement.object_from_world(self.r.time);
        let o = object_from_world.transform_point3a(self.r.origin);
        let d = object_from_world.transform_vector3a(self.r.dir);
        let to_world = object_from_world.matrix3.transpose();
        let dir = self.r.dir.normalize();
        let mut kept = Vec3A::ONE;
        p.shape.crossings(o, d, self.r.t_max, &mut |n| {
            let n = (to_world * n).normalize_or_zero();
            kept *= self.filter.transmittance(n.dot(dir));
        });
        kept
    }
}

/// Filtering primitives a shadow ray multiplies per traversal; a ray that may meet more
/// traverses again for the next ones.
const BATCH: usize = 16;

/// The [`BATCH`] filtering primitives of least object id after `after` that a shadow ray
/// may meet, ascending: `(object, prim)`.
struct Batch {
    after: u32,
    items: [(u32, PrimId); BATCH],
    len: usize,
    /// Whether some were left out (another pass takes them).
    more: bool,
}

impl Batch {
    fn after(after: u32) -> Batch {
        Batch {
            after,
            items: [(0, 0); BATCH],
            len: 0,
            more: false,
        }
    }

    /// Takes `prim` of `object` if it is among the least after `after`.
    #[inline]
    fn offer(&mut self, object: u32, prim: PrimId) {
        if object <= self.after {
            return;
        }
        if self.len == BATCH {
            self.more = true;
            if object >= self.items[BATCH - 1].0 {
                return;
            }
            self.len -= 1;
        }
        let at = self.items[..self.len].partition_point(|&(o, _)| o < object);
        self.items.copy_within(at..self.len, at + 1);
        self.items[at] = (object, prim);
        self.len += 1;
    }

    /// The last object taken, when some were left for another pass.
    fn rest(&self) -> Option<u32> {
        (self.more && self.len > 0).then(|| self.items[self.len - 1].0)
    }
}

/// More filtering primitives than this are found by traversing the BVH, not one by one.
const FEW_FILTERS: usize = 64;

/// A shadow ray keeping less than this of its light is taken as blocked (and so is one
/// whose attenuation is not a number).
const DARK: f32 = 1e-4;

/// What a shadow ray keeps, `kept`, or zero if that is below [`DARK`] (or not a number).
#[inline]
fn visible(kept: Vec3A) -> Vec3A {
    if kept.max_element() >= DARK {
        kept
    } else {
        Vec3A::ZERO
    }
}

impl Geometry {
    /// Sets what shadow rays keep crossing each material (indexed as instances'
    /// `material`; `None` for those that block them, the default for all).
    pub fn set_shadow_filters(&mut self, filters: Vec<Option<ShadowFilter>>) {
        if filters.iter().all(Option::is_none) {
            self.filters = Vec::new();
            self.filtering = Filtering::default();
            return;
        }
        self.filters = filters;
        let slots: Vec<u32> = (0..self.leaves.len() as u32)
            .filter(|&s| self.filter_of(s).is_some())
            .collect();
        let n = self.leaves.len() as u32;
        let planes: Vec<u32> = (0..self.planes.len() as u32)
            .filter(|&i| self.filter_of(n + i).is_some())
            .collect();
        let flat_slots = (self.leaves.len() <= super::walk::FLAT && planes.is_empty())
            .then(|| slots.iter().fold(0, |m, &s| m | 1 << s));
        self.filtering = Filtering {
            bounds: match &self.top {
                Some(top) if slots.len() <= FEW_FILTERS => {
                    top.leaf_boxes(&slots).iter().map(padded).collect()
                }
                _ => Vec::new(),
            },
            slots,
            planes,
            flat_slots,
            bits: Vec::new(),
            order: Vec::new(),
        };
        let mut bits = vec![0u64; (self.len()).div_ceil(64)];
        let prims = self.filtering.slots.iter().copied();
        for prim in prims.chain(self.filtering.planes.iter().map(|&i| n + i)) {
            bits[prim as usize / 64] |= 1 << (prim % 64);
        }
        self.filtering.bits = bits;
        if self.filtering.slots.len() <= FEW_FILTERS {
            let mut batch = Batch::after(0);
            self.offer_planes(&mut batch);
            self.offer_slots(&mut batch);
            if batch.rest().is_none() {
                let items = batch.items[..batch.len].iter();
                let order = items.filter_map(|&(_, prim)| Some((prim, self.filter_of(prim)?)));
                self.filtering.order = order.collect();
            }
        }
    }

    /// Offers every filtering plane to `batch`.
    fn offer_planes(&self, batch: &mut Batch) {
        let n = self.leaves.len() as u32;
        for &i in &self.filtering.planes {
            batch.offer(self.planes[i as usize].object, n + i);
        }
    }

    /// Offers every bounded filtering primitive to `batch`, by leaf slot (the path for
    /// at most [`FEW_FILTERS`] of them).
    fn offer_slots(&self, batch: &mut Batch) {
        for &slot in &self.filtering.slots {
            batch.offer(self.object(slot), slot);
        }
    }

    /// Whether primitive `prim` filters shadow rays (rather than blocking them).
    #[inline(always)]
    fn filters_shadows(&self, prim: PrimId) -> bool {
        let bits = &self.filtering.bits;
        bits.get(prim as usize / 64)
            .is_some_and(|w| w >> (prim % 64) & 1 != 0)
    }

    /// What shadow rays keep crossing primitive `prim`, if it lets them through.
    #[inline]
    fn filter_of(&self, prim: PrimId) -> Option<ShadowFilter> {
        if self.filters.is_empty() {
            return None;
        }
        self.filters
            .get(self.material(prim) as usize)
            .copied()
            .flatten()
    }

    /// The light a shadow ray `r` keeps: zero if something opaque blocks it in
    /// `(0, r.t_max)`, else what the filtering surfaces on the way let through (one
    /// with none). See [`Geometry::occluded`] for the cache.
    #[inline]
    pub fn transmittance(&self, r: &Ray, cache: &mut Occluder) -> Vec3A {
        let (blocked, reach) = self.occluded_reach(r, cache);
        if blocked {
            return Vec3A::ZERO;
        }
        match reach {
            // A small frame's box test already found the ray short of every filtering
            // primitive (and the frame has no filtering plane).
            Some(boxes) if self.filtering.flat_slots.is_some_and(|f| boxes & f == 0) => Vec3A::ONE,
            _ if self.filters.is_empty() => Vec3A::ONE,
            _ => self.filtered(r),
        }
    }

    /// The product of what each filtering interface crossed by `r` in `(0, r.t_max)`
    /// lets through (one with none); opaque surfaces are not looked at. Every filtering
    /// primitive the ray may meet lists its crossings once (a mesh in one traversal of its
    /// BVH), and the primitives multiply in object order, `BATCH` at a time: the
    /// product (rounding included) does not depend on the order a tree visits them in.
    pub fn filtered(&self, r: &Ray) -> Vec3A {
        if self.filters.is_empty() || !self.may_cross_filter(r) {
            return Vec3A::ONE;
        }
        let f = &self.filtering;
        let mut kept = Vec3A::ONE;
        if !f.order.is_empty() {
            // One batch, the same for every ray.
            for &(prim, filter) in &f.order {
                kept *= self.on_prim(prim, Crossings { r, filter });
            }
            return visible(kept);
        }
        let mut after = 0;
        loop {
            let mut batch = Batch::after(after);
            self.offer_planes(&mut batch);
            if f.slots.len() <= FEW_FILTERS {
                self.offer_slots(&mut batch);
            } else {
                // Visit every leaf the ray reaches, accepting none.
                self.walk::<false>(r, r.t_max, |slot, _| {
                    if self.filter_of(slot as PrimId).is_some() {
                        batch.offer(self.object(slot as PrimId), slot as PrimId);
                    }
                    f32::INFINITY
                });
            }
            for &(_, prim) in &batch.items[..batch.len] {
                if let Some(filter) = self.filter_of(prim) {
                    kept *= self.on_prim(prim, Crossings { r, filter });
                }
            }
            match batch.rest() {
                Some(last) => after = last,
                None => break,
            }
        }
        visible(kept)
    }

    /// False if `r` misses every filtering primitive's bounds (when there are few).
    #[inline]
    fn may_cross_filter(&self, r: &Ray) -> bool {
        let f = &self.filtering;
        if !f.planes.is_empty() || f.slots.len() > FEW_FILTERS {
            return true;
        }
        let inv = r.dir.recip();
        f.bounds.iter().any(|b| {
            let t0 = (b.min - r.origin) * inv;
            let t1 = (b.max - r.origin) * inv;
            let near = t0.min(t1).max_element();
            let far = t0.max(t1).min_element();
            !(near > far || far <= 0.0 || near >= r.t_max)
        })
    }

    /// True if anything opaque blocks `r` in `(0, r.t_max)` (anything at all when no
    /// material filters shadows). Tests the cached occluder first (one primitive, or one
    /// triangle of a mesh) and stores the blocker found, so coherent shadow rays to one
    /// light usually need a single test. The answer does not depend on the cache.
    #[inline]
    pub fn occluded(&self, r: &Ray, cache: &mut Occluder) -> bool {
        self.occluded_reach(r, cache).0
    }

    /// [`Geometry::occluded`], and when it walked a small frame's boxes, the leaves the ray
    /// may reach ([`Geometry::flat_reach`]).
    #[inline(always)]
    fn occluded_reach(&self, r: &Ray, cache: &mut Occluder) -> (bool, Option<u32>) {
        if cache.prim != NO_PRIM && self.hits_cached(*cache, r) {
            return (true, None);
        }
        let n = self.leaves.len() as u32;
        for i in 0..self.planes.len() {
            if self.filters_shadows(n + i as u32) {
                continue;
            }
            if self.hit_plane(i, r, r.t_max).is_some() {
                *cache = Occluder {
                    prim: n + i as u32,
                    sub: 0,
                };
                return (true, None);
            }
        }
        let mut found = Occluder::NONE;
        let (blocked, reach) = self.walk_reach::<true>(r, r.t_max, |slot, t| {
            if self.filters_shadows(slot as PrimId) {
                return f32::INFINITY;
            }
            match self.occluder(slot as PrimId, r, t) {
                Some(sub) => {
                    found = Occluder {
                        prim: slot as PrimId,
                        sub,
                    };
                    0.0
                }
                None => f32::INFINITY,
            }
        });
        if blocked {
            *cache = found;
        }
        (blocked, reach)
    }

    /// The lanes of `rays` (bit k for `rays[k]`) that something opaque blocks: the
    /// answers of [`Geometry::occluded`] ray by ray, the rays traced as one packet of
    /// lanes `L` (no shadow cache: coherent rays share the walk instead). A blocked lane
    /// leaves the walk, which ends when all have.
    #[inline(always)]
    pub(crate) fn occluded_wide<L: Wide, const N: usize>(&self, rays: &[Ray; N]) -> u32 {
        debug_assert_eq!(N, L::LANES);
        let n = self.leaves.len() as u32;
        let mut blocked = 0u32;
        for i in 0..self.planes.len() {
            if self.filters_shadows(n + i as u32) {
                continue;
            }
            for (k, r) in rays.iter().enumerate() {
                if blocked & (1 << k) == 0 && self.hit_plane(i, r, r.t_max).is_some() {
                    blocked |= 1 << k;
                }
            }
        }
        let all = L::ALL;
        if blocked == all {
            return blocked;
        }
        let mut w = RayPacket::<L>::of(rays);
        w.t = L::select(blocked, L::splat(-1.0), w.t);
        /// The lanes a leaf blocks, as its kind tests packets.
        struct BlocksWide<'a, L>(&'a [Ray], &'a RayPacket<L>, u32);
        impl<L: Wide> PrimQuery<'_> for BlocksWide<'_, L> {
            type Out = u32;
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &Placed<S>) -> u32 {
                S::blocks_wide(p, self.0, self.1, self.2)
            }
        }
        self.walk_packet(
            &mut w,
            #[inline(always)]
            |slot, w, lanes| {
                let pending = lanes & !blocked;
                if pending == 0 || self.filters_shadows(slot) {
                    return;
                }
                let b = self.on_leaf(slot as usize, BlocksWide(rays, w, pending));
                if b != 0 {
                    blocked |= b;
                    w.t = L::select(b, L::splat(-1.0), w.t);
                }
            },
        );
        blocked
    }

    /// If `r` hits primitive `prim` in `(0, t_max)`, the blocking sub-primitive (the
    /// triangle of a mesh, 0 otherwise).
    #[inline]
    fn occluder(&self, prim: PrimId, r: &Ray, t_max: f32) -> Option<u32> {
        if prim as usize >= self.leaves.len() {
            return self.hit_prim(prim, r, t_max).map(|_| 0);
        }
        struct Blocker<'r>(&'r Ray, f32);
        impl PrimQuery<'_> for Blocker<'_> {
            type Out = Option<u32>;
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &Placed<S>) -> Option<u32> {
                S::occluder_of(p, self.0, self.1)
            }
        }
        self.on_leaf(prim as usize, Blocker(r, t_max))
    }

    /// True if `r` hits the cached occluder (for meshes: just the cached triangle).
    #[inline]
    fn hits_cached(&self, cache: Occluder, r: &Ray) -> bool {
        if cache.prim as usize >= self.leaves.len() {
            return self.hit_prim(cache.prim, r, r.t_max).is_some();
        }
        struct Again<'r>(&'r Ray, u32);
        impl PrimQuery<'_> for Again<'_> {
            type Out = bool;
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &Placed<S>) -> bool {
                let (o, d) = to_object(&p.placement, self.0);
                p.shape.blocks_again(self.1, o, d, self.0.t_max)
            }
        }
        self.on_leaf(cache.prim as usize, Again(r, cache.sub))
    }

    /// The shadow rays from `apex` to one light (`rays` of them; `base`: the quad around
    /// the light that bounds them, see
    /// [`Light::beam_base`](crate::shading::Light::beam_base)), to be asked four at a
    /// time with [`Visibility::unoccluded4`]. `own` names the materials of the light's
    /// own surface, which never block its rays; `cache` is the light's shadow cache.
    /// Out of line: once per point and light, and the beam's traversal would otherwise
    /// crowd the integrator's loop over samples.
    #[inline(never)]
    pub fn visibility<'g>(
        &'g self,
        apex: Vec3A,
        rays: u32,
        base: impl FnOnce() -> Option<[Vec3A; 4]>,
        own: impl Fn(u32) -> bool,
        cache: &'g mut Occluder,
    ) -> Visibility<'g> {
        // Many rays to one light: gather their possible blockers once (a beam query);
        // filtering surfaces never block, they attenuate (see `Visibility::filtered`).
        let filtering = !self.filters.is_empty();
        let passes = |m: u32| {
            own(m) || (filtering && self.filters.get(m as usize).is_some_and(Option::is_some))
        };
        let beam = if rays > 1 {
            base().and_then(|base| Beam::new(apex, base))
        } else {
            None
        };
        let candidates = beam
            .as_ref()
            .and_then(|beam| self.beam_candidates(beam, passes));
        let filters = filtering
            && match (&beam, &candidates) {
                (Some(beam), Some(_)) => self.beam_may_cross_filter(beam),
                _ => true,
            };
        // A light's own surface never blocks its beam; the cache may still hold it from a
        // rounding-level self-hit of a ray traced alone.
        if candidates.is_some() && cache.prim != NO_PRIM && own(self.material(cache.prim)) {
            *cache = Occluder::NONE;
        }
        Visibility {
            geom: self,
            candidates,
            filters,
            cache,
        }
    }

    /// False if no filtering primitive can meet a ray inside `beam` (when there are few).
    fn beam_may_cross_filter(&self, beam: &Beam) -> bool {
        let f = &self.filtering;
        f.slots.len() > FEW_FILTERS
            || f.bounds.iter().any(|b| beam.overlaps(b))
            || f.planes.iter().any(|&i| match self.plane_eq(i as usize) {
                Some(eq) => beam.crosses(|v| Vec3A::from_vec4(eq).dot(v) + eq.w),
                None => true,
            })
    }

    /// The primitives that could block some ray inside `beam` (see [`beam`]), leaving
    /// out those whose material `skip` names; `None` when there are too many to be worth
    /// testing one by one, in which case each ray uses [`Geometry::occluded`].
    fn beam_candidates(&self, beam: &Beam, skip: impl Fn(u32) -> bool) -> Option<Candidates> {
        let mut out = Candidates::EMPTY;
        let n = self.leaves.len() as u32;
        for i in 0..self.planes.len() {
            let eq = self.plane_eq(i);
            // The side of an unmoving plane as its ray test computes it (`w·x + k`).
            let maybe = !skip(self.planes[i].material)
                && match eq {
                    Some(eq) => beam.crosses(|v| Vec3A::from_vec4(eq).dot(v) + eq.w),
                    None => true,
                };
            if maybe && !out.push(n + i as u32) {
                return None;
            }
        }
        if let Some(top) = &self.top
            && !beam::gather(top, beam, &mut out, |id| !skip(self.material(id as u32)))
        {
            return None;
        }
        Some(out)
    }

    /// [`Geometry::occluded`] for up to four rays inside the beam that gave `candidates`
    /// (`lanes`: bit k for ray k): the lanes whose rays are blocked. Tests the cached
    /// occluder, then only the candidates, unmoving spheres and planes against the four
    /// rays in SIMD lanes; the answers are those of the rays one at a time.
    fn occluded_among4(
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
        /// The lanes a leaf blocks, as its kind tests four rays.
        struct Blocks4<'a>(&'a [Ray; 4], &'a Ray4, u32);
        impl PrimQuery<'_> for Blocks4<'_> {
            type Out = (u32, u32);
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &Placed<S>) -> (u32, u32) {
                S::blocks4(p, self.0, self.1, self.2)
            }
        }
        let n = self.leaves.len();
        for &prim in ids {
            if pending == 0 {
                break;
            }
            let i = prim as usize;
            let (blocked, sub) = if i < n {
                self.on_leaf(i, Blocks4(rays, &packet, pending))
            } else if let Some(eq) = self.plane_eq(i - n) {
                let hit = plane::intersect_world4(eq, packet.o, packet.d, packet.t).1;
                (hit & pending, 0)
            } else {
                let mut blocked = 0;
                for (k, r) in rays.iter().enumerate() {
                    if pending & (1 << k) != 0 && self.hit_plane(i - n, r, r.t_max).is_some() {
                        blocked |= 1 << k;
                    }
                }
                (blocked, 0)
            };
            if blocked != 0 {
                *cache = Occluder { prim, sub };
                pending &= !blocked;
            }
        }
        lanes & !pending
    }
}

/// The shadow rays from one point to one light, made by [`Geometry::visibility`]: the
/// integrator asks which of them are unblocked and does not learn how (beams, the shadow
/// cache and SIMD lanes stay in here).
pub struct Visibility<'g> {
    geom: &'g Geometry,
    /// The beam's candidate blockers, or `None`: each ray is traced alone.
    candidates: Option<Candidates>,
    /// Whether a filtering surface may lie across some of the rays.
    filters: bool,
    cache: &'g mut Occluder,
}

impl Visibility<'_> {
    /// Of the rays in `lanes` (bit k for `rays[k]`, each from the apex towards the light
    /// and ending short of it), those that nothing blocks: the answers of
    /// [`Geometry::occluded`] ray by ray.
    #[inline]
    pub fn unoccluded4(&mut self, rays: &[Ray; 4], lanes: u32) -> u32 {
        let blocked = match &self.candidates {
            Some(c) => self.geom.occluded_among4(rays, lanes, c, self.cache),
            None => {
                let mut blocked = 0;
                for (k, r) in rays.iter().enumerate() {
                    if lanes & (1 << k) != 0 && self.geom.occluded(r, self.cache) {
                        blocked |= 1 << k;
                    }
                }
                blocked
            }
        };
        lanes & !blocked
    }

    /// What the filtering surfaces across `r`, one of the rays found unoccluded by
    /// [`Visibility::unoccluded4`], let through ([`Geometry::filtered`]).
    #[inline]
    pub fn filtered(&self, r: &Ray) -> Vec3A {
        if self.filters {
            self.geom.filtered(r)
        } else {
            Vec3A::ONE
        }
    }

    /// How many primitives the rays' beam found that could block them, or `None` when the
    /// rays are traced one by one (a single ray, a degenerate beam, too many candidates):
    /// what the shadow test costs, for benches and tests.
    pub fn beam_candidates(&self) -> Option<usize> {
        self.candidates.as_ref().map(|c| c.ids().len())
    }
}
