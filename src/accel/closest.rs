//! Nearest hits: of one ray ([`Geometry::intersect`]) and of four or eight rays traced as
//! a packet ([`Geometry::intersect4`], [`Geometry::intersect8`]), which find the same
//! distances. Planes first (every ray
//! tests them), then the walk over the bounded primitives.

use super::{
    Best, Geometry, LeafShape, Placed, PrimId, PrimQuery, SceneHit, hit_one, nearer, plane,
    to_object,
};
use crate::geometry::LocalHit;
use crate::math::{Ray, Ray4, RayPacket};
use crate::simd::Wide;

impl Geometry {
    /// Nearest hit of `r` in `(0, t_max)` with the primitive in leaf slot `slot`.
    #[inline(always)]
    fn hit_leaf(&self, slot: usize, r: &Ray, t_max: f32) -> Option<LocalHit> {
        self.hit_leaf_object(slot, r, t_max).map(|(h, _)| h)
    }

    /// [`Geometry::hit_leaf`], with the primitive's object id.
    #[inline(always)]
    fn hit_leaf_object(&self, slot: usize, r: &Ray, t_max: f32) -> Option<(LocalHit, u32)> {
        struct Hit<'r>(&'r Ray, f32);
        impl PrimQuery<'_> for Hit<'_> {
            type Out = Option<(LocalHit, u32)>;
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &Placed<S>) -> Option<(LocalHit, u32)> {
                hit_one(p, self.0, self.1).map(|h| (h, p.object))
            }
        }
        self.on_leaf(slot, Hit(r, t_max))
    }

    /// Nearest hit of `r` in `(0, t_max)` with plane `i`: unmoving planes by their world
    /// equation (no transform), moving ones in object space.
    #[inline(always)]
    pub(super) fn hit_plane(&self, i: usize, r: &Ray, t_max: f32) -> Option<LocalHit> {
        if let Some(eq) = self.plane_eq(i) {
            return plane::intersect_world(eq, r.origin, r.dir, t_max);
        }
        let p = &self.planes[i];
        let (o, d) = to_object(&p.placement, r);
        plane::intersect(o, d, p.shape, t_max)
    }

    /// Nearest hit of `r` in `(0, t_max)` with primitive `prim`.
    #[inline]
    pub(super) fn hit_prim(&self, prim: PrimId, r: &Ray, t_max: f32) -> Option<LocalHit> {
        let i = prim as usize;
        if i < self.leaves.len() {
            self.hit_leaf(i, r, t_max)
        } else {
            self.hit_plane(i - self.leaves.len(), r, t_max)
        }
    }

    /// The nearest hit of `r` in `(0, r.t_max)`; of hits at exactly the same distance,
    /// that of the earliest entity (see `nearer`), so the answer does not depend on the
    /// tree.
    #[inline]
    pub fn intersect(&self, r: &Ray) -> Option<SceneHit> {
        let mut best: Option<SceneHit> = None;
        let (mut best_t, mut best_object) = (f32::INFINITY, u32::MAX);
        // Each test searches up to just past the best so far, so a tie gets through.
        let mut t_max = r.t_max;
        let n = self.leaves.len() as u32;
        for i in 0..self.planes.len() {
            if let Some(h) = self.hit_plane(i, r, t_max)
                && nearer(h.t, self.planes[i].object, best_t, best_object)
            {
                (best_t, best_object) = (h.t, self.planes[i].object);
                t_max = h.t.next_up();
                best = Some(SceneHit {
                    prim: n + i as u32,
                    local: h,
                });
            }
        }
        self.walk::<false>(r, t_max, |slot, t| match self.hit_leaf_object(slot, r, t) {
            Some((h, object)) if nearer(h.t, object, best_t, best_object) => {
                (best_t, best_object) = (h.t, object);
                best = Some(SceneHit {
                    prim: slot as u32,
                    local: h,
                });
                h.t.next_up()
            }
            _ => f32::INFINITY,
        });
        best
    }

    /// The nearest hits of four rays, traced as a packet: the same hits as
    /// [`Geometry::intersect`] on each ray (up to which of two triangles of one mesh at
    /// exactly the same distance wins), faster when the rays are coherent (camera rays of
    /// neighbouring pixels).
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
        let mut objects = [u32::MAX; 4];
        let n = self.leaves.len() as u32;
        for i in 0..self.planes.len() {
            let eq = self.plane_eq(i);
            let mut out = Best {
                prim: n + i as u32,
                object: self.planes[i].object,
                best: &mut best,
                objects: &mut objects,
            };
            match eq {
                Some(eq) => {
                    let (t, hit) = plane::intersect_world4(eq, world.o, world.d, world.t);
                    for k in 0..4 {
                        if hit & (1 << k) != 0 && out.beats(k, t[k]) {
                            let local = LocalHit {
                                t: t[k],
                                ..Default::default()
                            };
                            out.set(k, local, &mut world);
                        }
                    }
                }
                None => {
                    for (k, r) in rays.iter().enumerate() {
                        if let Some(h) = self.hit_plane(i, r, world.t[k])
                            && out.beats(k, h.t)
                        {
                            out.set(k, h, &mut world);
                        }
                    }
                }
            }
        }
        /// The leaf's hits of the packet's lanes, as its kind tests four rays.
        struct Hit4<'a> {
            rays: &'a [Ray; 4],
            w: &'a mut Ray4,
            lanes: u32,
            out: Best<'a>,
        }
        impl PrimQuery<'_> for Hit4<'_> {
            type Out = ();
            #[inline(always)]
            fn run<S: LeafShape>(mut self, p: &Placed<S>) {
                self.out.object = p.object;
                S::hit4(p, self.rays, self.w, self.lanes, &mut self.out)
            }
        }
        self.walk_packet(&mut world, |slot, w, lanes| {
            let out = Best::leaf(slot, &mut best, &mut objects);
            self.on_leaf(
                slot as usize,
                Hit4 {
                    rays,
                    w,
                    lanes,
                    out,
                },
            );
        });
        best
    }

    /// The nearest hits of eight rays: the hits of [`Geometry::intersect4`] on each
    /// half. Where the CPU has AVX2 ([`crate::cpu`]) the eight are traced as one packet,
    /// one 256-bit register per lane set; elsewhere as two packets of four.
    pub fn intersect8(&self, rays: &[Ray; 8]) -> [Option<SceneHit>; 8] {
        crate::cpu::intersect8(self, rays)
    }

    /// Which of four shadow rays something opaque blocks (bit k for `rays[k]`): the
    /// answers of [`Geometry::occluded`], the rays traced as one packet.
    pub fn occluded4(&self, rays: &[Ray; 4]) -> u32 {
        self.occluded_wide::<glam::Vec4, 4>(rays)
    }

    /// [`Geometry::occluded4`] for eight rays: one packet where the CPU has AVX2
    /// ([`crate::cpu`]), two of four elsewhere.
    pub fn occluded8(&self, rays: &[Ray; 8]) -> u32 {
        crate::cpu::occluded8(self, rays)
    }

    /// The nearest hits of the `L::LANES` rays `rays` traced as one packet of lanes `L`
    /// (the body of `crate::cpu`'s AVX2 version).
    #[inline(always)]
    pub(crate) fn intersect_wide<L: Wide, const N: usize>(
        &self,
        rays: &[Ray; N],
    ) -> [Option<SceneHit>; N] {
        const { assert!(N <= 8) };
        debug_assert_eq!(N, L::LANES);
        let mut world = RayPacket::<L>::of(rays);
        let mut best: [Option<SceneHit>; N] = [None; N];
        let mut objects = [u32::MAX; N];
        let n = self.leaves.len() as u32;
        for i in 0..self.planes.len() {
            let mut out = Best {
                prim: n + i as u32,
                object: self.planes[i].object,
                best: &mut best,
                objects: &mut objects,
            };
            for (k, r) in rays.iter().enumerate() {
                if let Some(h) = self.hit_plane(i, r, world.t.lane(k))
                    && out.beats(k, h.t)
                {
                    out.set(k, h, &mut world);
                }
            }
        }
        /// The leaf's hits of the packet's lanes, as its kind tests wide packets.
        struct HitWide<'a, L> {
            rays: &'a [Ray],
            w: &'a mut RayPacket<L>,
            lanes: u32,
            out: Best<'a>,
        }
        impl<L: Wide> PrimQuery<'_> for HitWide<'_, L> {
            type Out = ();
            #[inline(always)]
            fn run<S: LeafShape>(mut self, p: &Placed<S>) {
                self.out.object = p.object;
                S::hit_wide(p, self.rays, self.w, self.lanes, &mut self.out)
            }
        }
        self.walk_packet(
            &mut world,
            #[inline(always)]
            |slot, w, lanes| {
                let out = Best::leaf(slot, &mut best, &mut objects);
                self.on_leaf(
                    slot as usize,
                    HitWide {
                        rays,
                        w,
                        lanes,
                        out,
                    },
                );
            },
        );
        best
    }
}
