//! The one walk over a frame's bounded primitives, which every query runs with its own
//! leaf test (obvhs's `traverse_macro` idea: one skeleton, the leaf block a parameter):
//! frames of at most [`FLAT`] leaves slab-test their few padded bounds at once, larger
//! ones traverse the top-level BVH. Written once for single rays ([`Geometry::walk`]) and
//! once for packets ([`Geometry::walk_packet`]); the two small-frame tests put boxes
//! and rays in SIMD lanes respectively.

use super::Geometry;
use crate::math::{Aabb, Ray, RayPacket, Vec3A, Vec4};
use crate::simd::Wide;

/// Frames with at most this many bounded primitives skip the top-level BVH: each ray
/// slab-tests their bounds (four at once, in SIMD lanes), which costs less than setting
/// up a traversal.
pub const FLAT: usize = 8;

/// Packets of rays walk without the BVH up to this many bounded primitives (each box is
/// tested against the whole packet, one after another).
const FLAT_PACKET: usize = 4;

/// The padded bounds of a small frame's (at most [`FLAT`]) leaves, as boxes for packets
/// and in SoA form (lanes as boxes, four to a group) so that one ray slab-tests four at
/// once.
#[derive(Clone, Debug, Default)]
pub(super) struct FlatBounds {
    boxes: Vec<Aabb>,
    min: [[Vec4; 3]; 2],
    max: [[Vec4; 3]; 2],
    /// Bit k set for the boxes that exist.
    lanes: u32,
}

/// `b` grown on every axis by 1e-5 of its size plus its largest coordinate (the slab
/// tests below cannot drop a hit by rounding, even for flat boxes).
pub(super) fn padded(b: &Aabb) -> Aabb {
    let scale = (b.max - b.min).max_element() + b.min.abs().max(b.max.abs()).max_element();
    let pad = Vec3A::splat(scale * 1e-5);
    Aabb::new(b.min - pad, b.max + pad)
}

impl FlatBounds {
    /// The padded form of `bounds` (at most [`FLAT`] boxes).
    pub(super) fn new(bounds: &[Aabb]) -> FlatBounds {
        const { assert!(FLAT <= 8) };
        let boxes: Vec<Aabb> = bounds.iter().map(padded).collect();
        let axis = |g: usize, f: &dyn Fn(&Aabb) -> f32| {
            Vec4::from_array(std::array::from_fn(|k| boxes.get(4 * g + k).map_or(0.0, f)))
        };
        let group = |g: usize, lo: bool| {
            let pick = |b: &Aabb| if lo { b.min } else { b.max };
            [
                axis(g, &|b| pick(b).x),
                axis(g, &|b| pick(b).y),
                axis(g, &|b| pick(b).z),
            ]
        };
        FlatBounds {
            min: [group(0, true), group(1, true)],
            max: [group(0, false), group(1, false)],
            lanes: (1 << boxes.len()) - 1,
            boxes,
        }
    }

    /// Which boxes the segment `(0, t_max)` of the ray from `o` with inverse direction
    /// `inv` may touch (bit k for box k), each box grown further by `grow` (1e-5 of the
    /// origin's largest coordinate: far origins round more), and the distance at which it
    /// enters each; four boxes at once, in SIMD lanes.
    #[inline(always)]
    fn may_hit(&self, o: Vec3A, inv: Vec3A, t_max: f32, grow: f32) -> (u32, [Vec4; 2]) {
        let g = Vec4::splat(grow);
        let group = |k: usize| {
            let slab = |axis: usize, o: f32, inv: f32| {
                let t0 = (self.min[k][axis] - g - Vec4::splat(o)) * Vec4::splat(inv);
                let t1 = (self.max[k][axis] + g - Vec4::splat(o)) * Vec4::splat(inv);
                (t0.min(t1), t0.max(t1))
            };
            let (n0, f0) = slab(0, o.x, inv.x);
            let (n1, f1) = slab(1, o.y, inv.y);
            let (n2, f2) = slab(2, o.z, inv.z);
            let near = n0.max(n1).max(n2);
            let far = f0.min(f1).min(f2);
            let miss = near.cmpgt(far) | far.cmple(Vec4::ZERO) | near.cmpge(Vec4::splat(t_max));
            (!miss.bitmask() & 0xf, near)
        };
        let (hit0, near0) = group(0);
        if self.lanes <= 0xf {
            return (hit0 & self.lanes, [near0, Vec4::INFINITY]);
        }
        let (hit1, near1) = group(1);
        ((hit0 | hit1 << 4) & self.lanes, [near0, near1])
    }
}

/// Lanes (bit k for ray k) of `rays` whose segment `(0, t)` may touch the box `b` grown
/// by `grow` per lane: the test of [`FlatBounds::may_hit`], lane by lane.
#[inline(always)]
fn may_hit_packet<L: Wide>(rays: &RayPacket<L>, b: &Aabb, grow: L) -> u32 {
    // A function, not a closure: a closure is not inlined into the AVX2 instantiations
    // (`cpu.rs`), and compiled without their target features it called each intrinsic
    // out of line.
    #[inline(always)]
    fn t<L: Wide>(rays: &RayPacket<L>, grow: L, lo: f32, hi: f32, axis: usize) -> (L, L) {
        let t0 = (L::splat(lo) - grow - rays.o[axis]) * rays.inv[axis];
        let t1 = (L::splat(hi) + grow - rays.o[axis]) * rays.inv[axis];
        (t0.min(t1), t0.max(t1))
    }
    let (n0, f0) = t(rays, grow, b.min.x, b.max.x, 0);
    let (n1, f1) = t(rays, grow, b.min.y, b.max.y, 1);
    let (n2, f2) = t(rays, grow, b.min.z, b.max.z, 2);
    let near = n0.max(n1).max(n2);
    let far = f0.min(f1).min(f2);
    let miss = near.gt(far) | far.le(L::splat(0.0)) | rays.t.le(near);
    !miss & L::ALL
}

impl Geometry {
    /// In a frame of at most [`FLAT`] bounded primitives, the leaf slots whose padded
    /// boxes `r` may reach in `(0, t_max)` (bit k for slot k), with the distances at which
    /// it enters them; `None` in a larger frame. A primitive outside the mask cannot meet
    /// the ray in that range.
    #[inline(always)]
    pub(super) fn flat_reach(&self, r: &Ray, t_max: f32) -> Option<(u32, [Vec4; 2])> {
        (self.leaves.len() <= FLAT).then(|| {
            let grow = 1e-5 * r.origin.abs().max_element();
            self.flat.may_hit(r.origin, r.dir.recip(), t_max, grow)
        })
    }

    /// Walks the bounded primitives that `r` may reach in `(0, t_max)`, calling
    /// `leaf(slot, t)` for each: it tests the primitive in leaf slot `slot` up to `t` and
    /// returns the distance of a hit it accepts (infinity for none). For the nearest hit
    /// (`ANY = false`) every accepted hit shortens the walk; for any hit (`ANY = true`,
    /// shadow rays) the first one ends it. True if a hit was accepted.
    #[inline(always)]
    pub(super) fn walk<const ANY: bool>(
        &self,
        r: &Ray,
        t_max: f32,
        leaf: impl FnMut(usize, f32) -> f32,
    ) -> bool {
        self.walk_reach::<ANY>(r, t_max, leaf).0
    }

    /// [`Geometry::walk`], also returning, in a frame of at most [`FLAT`] primitives, the
    /// leaves the ray may reach ([`Geometry::flat_reach`]'s mask).
    #[inline(always)]
    pub(super) fn walk_reach<const ANY: bool>(
        &self,
        r: &Ray,
        t_max: f32,
        mut leaf: impl FnMut(usize, f32) -> f32,
    ) -> (bool, Option<u32>) {
        if let Some((reach, near)) = self.flat_reach(r, t_max) {
            let mut boxes = reach;
            let mut t = t_max;
            let mut found = false;
            while boxes != 0 {
                let i = boxes.trailing_zeros() as usize;
                boxes &= boxes - 1;
                if ANY {
                    if leaf(i, t_max) < f32::INFINITY {
                        return (true, Some(reach));
                    }
                } else if near[i / 4][i % 4] < t {
                    let h = leaf(i, t);
                    if h < t {
                        t = h;
                        found = true;
                    }
                }
            }
            return (found, Some(reach));
        }
        let Some(top) = &self.top else {
            return (false, None);
        };
        let found = top.traverse::<ANY>(r.origin, r.dir, t_max, |first, n, mut t| {
            let mut best = f32::INFINITY;
            for slot in first..first + n {
                let h = leaf(slot as usize, t);
                if h < t {
                    if ANY {
                        return h;
                    }
                    t = h;
                    best = h;
                }
            }
            best
        });
        (found, None)
    }

    /// [`Geometry::walk`] for the nearest hits of a packet of rays: calls
    /// `leaf(slot, rays, lanes)` for the leaves that the rays of `lanes` (bit k for ray k)
    /// may reach before their current `rays.t`, which `leaf` may shorten.
    #[inline(always)]
    pub(super) fn walk_packet<L: Wide>(
        &self,
        rays: &mut RayPacket<L>,
        mut leaf: impl FnMut(u32, &mut RayPacket<L>, u32),
    ) {
        if self.leaves.len() <= FLAT_PACKET {
            let [ox, oy, oz] = rays.o;
            let grow = L::splat(1e-5) * ox.abs().max(oy.abs()).max(oz.abs());
            for (slot, b) in self.flat.boxes.iter().enumerate() {
                let lanes = may_hit_packet(rays, b, grow);
                if lanes != 0 {
                    leaf(slot as u32, rays, lanes);
                }
            }
        } else if let Some(top) = &self.top {
            top.traverse_packet(
                rays,
                #[inline(always)]
                |first, n, rays, lanes| {
                    for slot in first..first + n {
                        leaf(slot, rays, lanes);
                    }
                },
            );
        }
    }
}
