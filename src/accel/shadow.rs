//! Shadow rays: is anything between a point and a light? One ray at a time
//! ([`Geometry::occluded`], with the light's shadow cache), or the set of rays from one
//! point to one area light ([`Visibility`], pbrt-v4's `Unoccluded` for a whole sample
//! set). Behind that one call the set's rays share a beam query (`beam.rs`: the few
//! primitives that could block any of them), test the cached blocker first, and test
//! unmoving spheres and planes four rays at a time in SIMD lanes; every answer is the one
//! a full traversal of that ray would give.

use super::beam::{self, Beam, Candidates};
use super::{Geometry, LeafShape, NO_PRIM, Occluder, Placed, PrimId, PrimQuery, plane, to_object};
use crate::math::{Ray, Ray4, Vec3A};

impl Geometry {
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
        let mut found = Occluder::NONE;
        let blocked = self.walk::<true>(r, r.t_max, |slot, t| {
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
        // Many rays to one light: gather their possible blockers once (a beam query).
        let candidates = if rays > 1 {
            base()
                .and_then(|base| Beam::new(apex, base))
                .and_then(|beam| self.beam_candidates(&beam, &own))
        } else {
            None
        };
        // A light's own surface never blocks its beam; the cache may still hold it from a
        // rounding-level self-hit of a ray traced alone.
        if candidates.is_some() && cache.prim != NO_PRIM && own(self.material(cache.prim)) {
            *cache = Occluder::NONE;
        }
        Visibility {
            geom: self,
            candidates,
            cache,
        }
    }

    /// The primitives that could block some ray inside `beam` (see [`beam`]), leaving
    /// out those whose material `skip` names; `None` when there are too many to be worth
    /// testing one by one, in which case each ray uses [`Geometry::occluded`].
    fn beam_candidates(&self, beam: &Beam, skip: impl Fn(u32) -> bool) -> Option<Candidates> {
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
            } else if let Some(eq) = self.plane_eqs[i - n] {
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

    /// How many primitives the rays' beam found that could block them, or `None` when the
    /// rays are traced one by one (a single ray, a degenerate beam, too many candidates):
    /// what the shadow test costs, for benches and tests.
    pub fn beam_candidates(&self) -> Option<usize> {
        self.candidates.as_ref().map(|c| c.ids().len())
    }
}
