//! Packets of four rays traced together through an obvhs CWBVH (the top level or a mesh's):
//! each node is decoded once for the packet and its eight children are slab-tested
//! against the four rays in SSE lanes, nearest child first; mesh leaves test each
//! triangle against the four rays at once. Camera rays of neighbouring pixels are
//! coherent, so the four mostly visit the same nodes: on the 1.3M-triangle bench scene
//! this traces camera rays about 1.8x as fast as one at a time.
//!
//! The triangle test is [`triangle::intersect_t`](super::triangle::intersect_t) lane by
//! lane with the same operations in the same order, as are the lane forms of the sphere
//! and world-space plane tests (`sphere::intersect4`, `plane::intersect_world4`), so a
//! packet finds the same distances as single rays.

use glam::{BVec4A, Vec4};
use obvhs::cwbvh::CwBvh;

use super::Mesh;
use crate::math::{Aabb, Affine3A, Vec3A};

/// Four rays in SoA form (lanes are rays).
#[derive(Clone, Copy, Debug)]
pub struct Ray4 {
    /// Origins per axis.
    pub o: [Vec4; 3],
    /// Directions per axis.
    pub d: [Vec4; 3],
    inv: [Vec4; 3],
    /// Nearest hit so far per lane (initially the rays' `t_max`).
    pub t: Vec4,
}

impl Ray4 {
    /// Packs four rays (origin, direction, t_max).
    pub fn new(rays: [(Vec3A, Vec3A, f32); 4]) -> Ray4 {
        let lane = |f: &dyn Fn(&(Vec3A, Vec3A, f32)) -> f32| {
            Vec4::new(f(&rays[0]), f(&rays[1]), f(&rays[2]), f(&rays[3]))
        };
        let o = [lane(&|r| r.0.x), lane(&|r| r.0.y), lane(&|r| r.0.z)];
        // +0.0 for -0.0, as for single rays (see `math::bvh_ray`).
        let d = [
            lane(&|r| r.1.x + 0.0),
            lane(&|r| r.1.y + 0.0),
            lane(&|r| r.1.z + 0.0),
        ];
        Ray4 {
            o,
            d,
            inv: [d[0].recip(), d[1].recip(), d[2].recip()],
            t: lane(&|r| r.2),
        }
    }
}

impl Ray4 {
    /// Four rays already in SoA form (origins and directions per axis, `t_max` per lane):
    /// the same packet as [`Ray4::new`] on the rays one by one.
    #[inline(always)]
    pub fn from_lanes(o: [Vec4; 3], d: [Vec4; 3], t: Vec4) -> Ray4 {
        let d = d.map(|a| a + Vec4::ZERO);
        Ray4 {
            o,
            d,
            inv: [d[0].recip(), d[1].recip(), d[2].recip()],
            t,
        }
    }

    /// Lanes (bit k for ray k) whose segment `(0, t)` may touch the box `b` grown by
    /// `grow` per lane: the test of the single-ray small-frame path, lane by lane.
    #[inline(always)]
    pub fn may_hit(&self, b: &Aabb, grow: Vec4) -> u32 {
        let t = |lo: f32, hi: f32, axis: usize| {
            let t0 = (Vec4::splat(lo) - grow - self.o[axis]) * self.inv[axis];
            let t1 = (Vec4::splat(hi) + grow - self.o[axis]) * self.inv[axis];
            (t0.min(t1), t0.max(t1))
        };
        let (n0, f0) = t(b.min.x, b.max.x, 0);
        let (n1, f1) = t(b.min.y, b.max.y, 1);
        let (n2, f2) = t(b.min.z, b.max.z, 2);
        let near = n0.max(n1).max(n2);
        let far = f0.min(f1).min(f2);
        let miss = near.cmpgt(far) | far.cmple(Vec4::ZERO) | near.cmpge(self.t);
        !miss.bitmask() & 0xf
    }

    /// The four rays in the space `m` maps to (origins and directions), with the
    /// operations of glam's `transform_point3a` and `transform_vector3a` per lane.
    #[inline(always)]
    pub fn transformed(&self, m: &Affine3A) -> ([Vec4; 3], [Vec4; 3]) {
        let [x, y, z] = [m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis];
        let apply = |v: &[Vec4; 3], c: usize| {
            Vec4::splat(x[c]) * v[0] + Vec4::splat(y[c]) * v[1] + Vec4::splat(z[c]) * v[2]
        };
        let t = m.translation;
        (
            [
                apply(&self.o, 0) + Vec4::splat(t.x),
                apply(&self.o, 1) + Vec4::splat(t.y),
                apply(&self.o, 2) + Vec4::splat(t.z),
            ],
            [apply(&self.d, 0), apply(&self.d, 1), apply(&self.d, 2)],
        )
    }
}

#[inline(always)]
fn cross(a: [Vec4; 3], b: [Vec4; 3]) -> [Vec4; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
pub(crate) fn dot(a: [Vec4; 3], b: [Vec4; 3]) -> Vec4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn splat(v: Vec3A) -> [Vec4; 3] {
    [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)]
}

/// Traverses `bvh` with the four rays, nearest children first, calling `leaf(slot, rays,
/// lanes)` for every leaf primitive slot whose bounds some lanes' rays reach before their
/// current `t` (`lanes`: bit k for lane k). `leaf` may shorten `rays.t`.
#[inline(always)]
pub fn traverse4(bvh: &CwBvh, rays: &mut Ray4, mut leaf: impl FnMut(u32, &mut Ray4, u32)) {
    let nodes = &bvh.nodes;
    if nodes.is_empty() {
        return;
    }
    let mut stack = [0u32; 64];
    let mut sp = 1;
    while sp > 0 {
        sp -= 1;
        let node = &nodes[stack[sp] as usize];
        let e = node.compute_extent();
        let p = Vec3A::from(node.p);
        // Children to descend, with the nearest entry distance over the lanes.
        let mut inner: [(f32, u32); 8] = [(0.0, 0); 8];
        let mut n_inner = 0;
        for c in 0..8 {
            if node.is_child_empty(c) {
                continue;
            }
            let lo = p + e * Vec3A::new(
                node.child_min_x[c] as f32,
                node.child_min_y[c] as f32,
                node.child_min_z[c] as f32,
            );
            let hi = p + e * Vec3A::new(
                node.child_max_x[c] as f32,
                node.child_max_y[c] as f32,
                node.child_max_z[c] as f32,
            );
            let t0x = (Vec4::splat(lo.x) - rays.o[0]) * rays.inv[0];
            let t1x = (Vec4::splat(hi.x) - rays.o[0]) * rays.inv[0];
            let t0y = (Vec4::splat(lo.y) - rays.o[1]) * rays.inv[1];
            let t1y = (Vec4::splat(hi.y) - rays.o[1]) * rays.inv[1];
            let t0z = (Vec4::splat(lo.z) - rays.o[2]) * rays.inv[2];
            let t1z = (Vec4::splat(hi.z) - rays.o[2]) * rays.inv[2];
            let near = t0x
                .min(t1x)
                .max(t0y.min(t1y))
                .max(t0z.min(t1z).max(Vec4::ZERO));
            let far = t0x.max(t1x).min(t0y.max(t1y)).min(t0z.max(t1z)).min(rays.t);
            let hit: BVec4A = near.cmple(far);
            let lanes = hit.bitmask();
            if lanes == 0 {
                continue;
            }
            if node.is_leaf(c) {
                let (start, count) = node.child_primitives(c);
                for slot in start..start + count {
                    leaf(slot, rays, lanes);
                }
            } else {
                let nearest = Vec4::select(hit, near, Vec4::INFINITY).min_element();
                inner[n_inner] = (nearest, node.child_node_index(c));
                n_inner += 1;
            }
        }
        // Push the farthest first, so the nearest is traversed next. A CWBVH is shallow:
        // 64 entries hold 9 levels of 7 pending siblings.
        let inner = &mut inner[..n_inner];
        inner.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
        for &(_, child) in inner.iter() {
            if sp < stack.len() {
                stack[sp] = child;
                sp += 1;
            }
        }
    }
}

impl Mesh {
    /// Nearest hits of four rays in object space: shortens `rays.t` and returns the
    /// triangle hit per lane (`u32::MAX` for none).
    #[inline]
    pub fn intersect4(&self, rays: &mut Ray4) -> [u32; 4] {
        let mut prim = [u32::MAX; 4];
        traverse4(&self.bvh, rays, |i, rays, _| {
            self.triangle4(i, rays, &mut prim)
        });
        prim
    }

    #[inline(always)]
    fn triangle4(&self, i: u32, rays: &mut Ray4, prim: &mut [u32; 4]) {
        let [a, b, c] = self.corners(i as usize);
        let e1 = splat(a - b);
        let e2 = splat(c - a);
        let n = cross(e1, e2);
        let cv = [
            Vec4::splat(a.x) - rays.o[0],
            Vec4::splat(a.y) - rays.o[1],
            Vec4::splat(a.z) - rays.o[2],
        ];
        let r = cross(rays.d, cv);
        let inv_det = Vec4::ONE / dot(n, rays.d);
        let u = dot(r, e2) * inv_det;
        let v = dot(r, e1) * inv_det;
        let w = Vec4::ONE - u - v;
        let t = dot(n, cv) * inv_det;
        // As in the single-ray test: all three sign bits clear (so -0 is outside).
        let inside = !(u.is_negative_bitmask() | v.is_negative_bitmask() | w.is_negative_bitmask());
        let hit = (t.cmpgt(Vec4::ZERO) & t.cmplt(rays.t) & inv_det.is_finite_mask()).bitmask()
            & inside
            & 0xf;
        if hit == 0 {
            return;
        }
        let mask = BVec4A::new(hit & 1 != 0, hit & 2 != 0, hit & 4 != 0, hit & 8 != 0);
        rays.t = Vec4::select(mask, t, rays.t);
        for (lane, p) in prim.iter_mut().enumerate() {
            if hit & (1 << lane) != 0 {
                *p = i;
            }
        }
    }
}
