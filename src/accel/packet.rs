//! Packets of four rays traced together through an obvhs CWBVH (the top level or a mesh's):
//! each node is decoded once for the packet and its eight children are slab-tested
//! against the four rays in SSE lanes, nearest child first; mesh leaves test each
//! triangle against the four rays at once (`Mesh::triangle4`). Camera rays of
//! neighbouring pixels are coherent, so the four mostly visit the same nodes: on the
//! 1.3M-triangle bench scene this traces camera rays about 1.8x as fast as one at a time.
//!
//! The lane kernels (triangle, sphere, world-space plane) repeat the single-ray tests'
//! operations in the same order, so a packet finds the same distances as single rays.

use glam::{BVec4A, Vec4};
use obvhs::cwbvh::CwBvh;

use super::{Best4, Placed, to_object};
use crate::geometry::Mesh;
use crate::math::{Ray, Ray4, Vec3A};

/// Entries of the fixed traversal stack. A CWBVH is shallow: 64 entries hold 9 levels of
/// 7 pending siblings; deeper trees spill to the heap (see [`traverse4_with`]).
const STACK: usize = 64;

/// Traverses `bvh` with the four rays, nearest children first, calling `leaf(slot, rays,
/// lanes)` for every leaf primitive slot whose bounds some lanes' rays reach before their
/// current `t` (`lanes`: bit k for lane k). `leaf` may shorten `rays.t`.
#[inline(always)]
pub(super) fn traverse4(bvh: &CwBvh, rays: &mut Ray4, leaf: impl FnMut(u32, &mut Ray4, u32)) {
    traverse4_with::<STACK>(bvh, rays, leaf)
}

/// [`traverse4`] with a fixed stack of `N` entries. No child is ever dropped: when the
/// fixed stack is full its entries move to a heap stack beneath it (allocated only then,
/// which a CWBVH of sane depth never needs), so the visit order, and so the result, is
/// that of an unbounded stack.
#[inline(always)]
fn traverse4_with<const N: usize>(
    bvh: &CwBvh,
    rays: &mut Ray4,
    mut leaf: impl FnMut(u32, &mut Ray4, u32),
) {
    let nodes = &bvh.nodes;
    if nodes.is_empty() {
        return;
    }
    // The stack is `spill` (bottom) followed by `stack[..sp]` (top).
    let mut stack = [0u32; N];
    let mut spill: Vec<u32> = Vec::new();
    let mut sp = 1;
    loop {
        let index = if sp > 0 {
            sp -= 1;
            stack[sp]
        } else if let Some(index) = spill.pop() {
            index
        } else {
            break;
        };
        let node = &nodes[index as usize];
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
        // Push the farthest first, so the nearest is traversed next.
        let inner = &mut inner[..n_inner];
        inner.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
        for &(_, child) in inner.iter() {
            // `>=`, not `==`: then the store below needs no bounds check.
            if sp >= N {
                #[cfg(test)]
                tests::SPILLS.with(|n| n.set(n.get() + 1));
                spill.extend_from_slice(&stack);
                sp = 0;
            }
            stack[sp] = child;
            sp += 1;
        }
    }
}

/// The nearest hits of the rays of `lanes` with mesh instance `p`, for
/// `LeafShape::hit4`: the lanes into the mesh's object space (each at its own time), then
/// through its BVH as a packet; lanes that do not reach this leaf sit out with a negative
/// range.
#[inline(always)]
pub(super) fn mesh_hit4(
    p: &Placed<std::sync::Arc<Mesh>>,
    rays: &[Ray; 4],
    w: &mut Ray4,
    lanes: u32,
    out: &mut Best4,
) {
    let obj: [(Vec3A, Vec3A); 4] = std::array::from_fn(|k| to_object(&p.placement, &rays[k]));
    let mut local = Ray4::new(std::array::from_fn(|k| {
        let t = if lanes & (1 << k) != 0 { w.t[k] } else { -1.0 };
        (obj[k].0, obj[k].1, t)
    }));
    let mesh = &p.shape;
    let tri = mesh_intersect4(mesh, &mut local);
    for k in 0..4 {
        if tri[k] != u32::MAX && out.beats(k, local.t[k]) {
            let (o, d) = obj[k];
            out.set(k, mesh.hit_record(tri[k], o, d, local.t[k]), w);
        }
    }
}

/// Nearest hits of four object-space rays with `mesh`: shortens `rays.t` and returns the
/// triangle hit per lane (`u32::MAX` for none).
#[inline]
fn mesh_intersect4(mesh: &Mesh, rays: &mut Ray4) -> [u32; 4] {
    let mut tri = [u32::MAX; 4];
    mesh.bvh.traverse4(rays, |first, blocks, rays, _| {
        for block in first..first + blocks {
            mesh.block4(block, rays, &mut tri);
        }
    });
    tri
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;
    use std::time::Duration;

    use obvhs::{BvhBuildParams, cwbvh::builder::build_cwbvh};

    use super::*;
    use crate::math::Aabb;

    thread_local! {
        /// How often a traversal on this thread filled its fixed stack.
        pub(super) static SPILLS: Cell<usize> = const { Cell::new(0) };
    }

    /// For each lane, the leaf slots `traverse` visits (in order) and the boxes it finds
    /// hit, nearest first; the leaf test never shortens the rays, so every box a ray
    /// crosses must be visited.
    fn visits(
        bvh: &CwBvh,
        boxes: &[Aabb],
        rays: [(Vec3A, Vec3A); 4],
        traverse: impl Fn(&CwBvh, &mut Ray4, &mut dyn FnMut(u32, &mut Ray4, u32)),
    ) -> (Vec<u32>, [Vec<(f32, u32)>; 4]) {
        let mut packet = Ray4::new(rays.map(|(o, d)| (o, d, f32::INFINITY)));
        let mut order = Vec::new();
        let mut hits: [Vec<(f32, u32)>; 4] = Default::default();
        traverse(bvh, &mut packet, &mut |slot, _, lanes| {
            order.push(slot);
            let id = bvh.primitive_indices[slot as usize];
            for (k, &(o, d)) in rays.iter().enumerate() {
                if lanes & (1 << k) != 0
                    && let Some(t) = slab(&boxes[id as usize], o, d)
                {
                    hits[k].push((t, id));
                }
            }
        });
        for h in &mut hits {
            h.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        (order, hits)
    }

    /// Entry distance of the ray `(o, d)` into `b`, if it crosses it ahead of `o`.
    fn slab(b: &Aabb, o: Vec3A, d: Vec3A) -> Option<f32> {
        let inv = d.recip();
        let (t0, t1) = ((b.min - o) * inv, (b.max - o) * inv);
        let near = t0.min(t1).max_element().max(0.0);
        let far = t0.max(t1).min_element();
        (near <= far).then_some(near)
    }

    /// The boxes each ray crosses, by testing all of them, nearest first.
    fn brute_force(boxes: &[Aabb], rays: [(Vec3A, Vec3A); 4]) -> [Vec<(f32, u32)>; 4] {
        rays.map(|(o, d)| {
            let mut h: Vec<(f32, u32)> = (0..boxes.len() as u32)
                .filter_map(|i| slab(&boxes[i as usize], o, d).map(|t| (t, i)))
                .collect();
            h.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            h
        })
    }

    fn build(boxes: &[Aabb]) -> CwBvh {
        build_cwbvh(
            boxes,
            BvhBuildParams::very_fast_build(),
            &mut Duration::default(),
        )
    }

    /// Rays along +z from just off the origin, a hair apart.
    fn axis_rays() -> [(Vec3A, Vec3A); 4] {
        std::array::from_fn(|k| {
            let e = 1e-3 * (k as f32 + 1.0);
            (Vec3A::new(e, -e, 0.0), Vec3A::new(e * 1e-3, 0.0, 1.0))
        })
    }

    /// A BVH deeper than the fixed stack: nested levels, each eight times the size of the
    /// one inside it, with seven groups of 32 boxes (too many for leaves: inner nodes)
    /// across the z axis beyond the inner levels. Rays along the axis descend the inner levels first, nearest first, while
    /// every level's groups wait on the stack: far more than its 64 entries. Every box
    /// the rays cross is still visited (nothing is dropped), as brute force finds them.
    #[test]
    fn a_bvh_deeper_than_the_stack_loses_no_child() {
        let mut boxes = Vec::new();
        for level in 0..14 {
            let s = 8f32.powi(level);
            for group in 1..=7 {
                for j in 0..32 {
                    let z = s * (group as f32 + 0.02 * j as f32);
                    boxes.push(Aabb::new(
                        Vec3A::new(-s, -s, z),
                        Vec3A::new(s, s, z + 0.01 * s),
                    ));
                }
            }
        }
        let bvh = build(&boxes);
        let rays = axis_rays();
        SPILLS.with(|n| n.set(0));
        let (_, hits) = visits(&bvh, &boxes, rays, |b, r, f| traverse4(b, r, f));
        assert!(SPILLS.with(Cell::get) > 0, "the fixed stack never filled");
        let expected = brute_force(&boxes, rays);
        assert_eq!(expected[0].len(), boxes.len(), "the rays cross every box");
        assert_eq!(hits, expected);
    }

    /// A small fixed stack that spills all the time visits the same leaves in the same
    /// order as the real one (the spill is the bottom of one stack), on random boxes.
    #[test]
    fn a_spilling_stack_keeps_the_traversal_order() {
        let mut x = 0x9E37_79B9u32;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 8) as f32 / (1u32 << 24) as f32 * 20.0 - 10.0
        };
        let boxes: Vec<Aabb> = (0..3000)
            .map(|_| {
                let c = Vec3A::new(next(), next(), next());
                let h = Vec3A::new(next(), next(), next()).abs() * 0.05;
                Aabb::new(c - h, c + h)
            })
            .collect();
        let bvh = build(&boxes);
        SPILLS.with(|n| n.set(0));
        for _ in 0..200 {
            let o = Vec3A::new(next(), next(), next()) * 2.0;
            let target = Vec3A::new(next(), next(), next()) * 0.3;
            let rays: [(Vec3A, Vec3A); 4] = std::array::from_fn(|k| {
                let d = target - o + Vec3A::new(0.02 * k as f32, 0.0, -0.01 * k as f32);
                (o, d)
            });
            let wide = visits(&bvh, &boxes, rays, |b, r, f| traverse4(b, r, f));
            let narrow = visits(&bvh, &boxes, rays, |b, r, f| traverse4_with::<2>(b, r, f));
            assert_eq!(wide, narrow);
            assert_eq!(wide.1, brute_force(&boxes, rays));
        }
        assert!(SPILLS.with(Cell::get) > 0);
    }
}
