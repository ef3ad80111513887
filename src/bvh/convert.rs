//! BVH2 → CWBVH conversion in parallel: obvhs 0.4's `bvh2_to_cwbvh`
//! (cwbvh/bvh2_to_cwbvh.rs) step for step — the same cost table (Ylitie et al. 2017:
//! the optimal collapse into nodes of up to eight children and leaves of up to three
//! primitives), the same child order by octant, the same quantisation and the same
//! node layout — so the tree is node for node obvhs's (a test compares them), but each
//! pass runs over subtrees in parallel where obvhs recurses on one thread (a third of a
//! top-level build at a million entities).
//!
//! Three passes, each a recursion split with `rayon::join` above [`SPLIT`] primitives:
//! the cost table (bottom-up; values in atomics, each written by one task), the number
//! of CWBVH nodes under each node (bottom-up), and the emission (top-down). obvhs lays
//! nodes out depth first — a node's internal children together, then each child's
//! subtree in turn — so with the counts, every subtree's slice of the node and
//! primitive arrays is known before it is written, and the tasks write disjoint slices.
//! Nothing depends on the thread count.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering::Relaxed};

use glam::{Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::node::CwBvhNode;

/// Subtrees of at most this many primitives are handled on one thread.
const SPLIT: u32 = 4096;
/// The cost table splits into tasks down to this depth (subtree sizes are not known
/// before it): up to 2^10 tasks.
const SPLIT_DEPTH: u32 = 10;
/// obvhs's cost of a primitive relative to a node (bvh2_to_cwbvh.rs:31).
pub(super) const PRIM_COST: f32 = 0.3;
/// 1/255: eight-bit child boxes.
const DENOM: f32 = 1.0 / 255.0;
const NONE: u32 = u32::MAX;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[repr(u8)]
enum Kind {
    Leaf = 0,
    Internal = 1,
    Distribute = 2,
}

/// One entry of the cost table: obvhs's `Decision`.
#[derive(Clone, Copy, Debug)]
struct Decision {
    cost: f32,
    kind: Kind,
    left: u8,
    right: u8,
}

impl Decision {
    fn pack(self) -> u64 {
        (u64::from(self.cost.to_bits()) << 32)
            | (self.kind as u64) << 16
            | u64::from(self.left) << 8
            | u64::from(self.right)
    }

    fn unpack(v: u64) -> Decision {
        Decision {
            cost: f32::from_bits((v >> 32) as u32),
            kind: match (v >> 16) & 0xff {
                0 => Kind::Leaf,
                1 => Kind::Internal,
                _ => Kind::Distribute,
            },
            left: (v >> 8) as u8,
            right: v as u8,
        }
    }
}

struct Converter<'a> {
    bvh2: &'a Bvh2,
    /// Per BVH2 node, its place among the internal nodes (`NONE` for a leaf, whose
    /// seven decisions are all the same leaf: computed, not stored).
    rank: Vec<u32>,
    /// Seven decisions per internal BVH2 node.
    decisions: Vec<AtomicU64>,
    /// Primitives under each BVH2 node.
    prims: Vec<AtomicU32>,
    /// CWBVH nodes under the CWBVH node made from each BVH2 node (itself excluded).
    below: Vec<AtomicU32>,
    max_prims_per_leaf: u32,
}

/// obvhs's `bvh2_to_cwbvh(bvh2, max_prims_per_leaf, true, false)`, in parallel. The
/// BVH2 must have one primitive per leaf (as obvhs requires).
pub fn bvh2_to_cwbvh(bvh2: &Bvh2, max_prims_per_leaf: u32) -> CwBvh {
    if bvh2.nodes.is_empty() {
        return CwBvh::default();
    }
    let n = bvh2.nodes.len();
    use rayon::prelude::*;
    // Small trees stay on this thread: no task is worth its dispatch there.
    let small = bvh2.primitive_indices.len() as u32 <= SPLIT;
    let zeroed = |len: usize| -> Vec<AtomicU32> {
        if small {
            (0..len).map(|_| AtomicU32::new(0)).collect()
        } else {
            (0..len)
                .into_par_iter()
                .map(|_| AtomicU32::new(0))
                .collect()
        }
    };
    // Internal nodes numbered in node order: counted per block, then numbered.
    const BLOCK: usize = 1 << 16;
    let internal = |nodes: &[obvhs::bvh2::node::Bvh2Node]| {
        nodes.iter().filter(|n| !n.is_leaf()).count() as u32
    };
    let counts: Vec<u32> = bvh2.nodes.par_chunks(BLOCK).map(internal).collect();
    let mut rank = vec![NONE; n];
    let mut first = Vec::with_capacity(counts.len());
    let mut total_internal = 0u32;
    for c in counts {
        first.push(total_internal);
        total_internal += c;
    }
    rank.par_chunks_mut(BLOCK)
        .zip(bvh2.nodes.par_chunks(BLOCK))
        .zip(first)
        .for_each(|((rank, nodes), mut next)| {
            for (r, node) in rank.iter_mut().zip(nodes) {
                if !node.is_leaf() {
                    *r = next;
                    next += 1;
                }
            }
        });
    let decisions = total_internal as usize * 7;
    let c = Converter {
        bvh2,
        rank,
        decisions: if small {
            (0..decisions).map(|_| AtomicU64::new(0)).collect()
        } else {
            (0..decisions)
                .into_par_iter()
                .map(|_| AtomicU64::new(0))
                .collect()
        },
        prims: zeroed(n),
        below: zeroed(n),
        max_prims_per_leaf,
    };
    c.cost(0, if small { SPLIT_DEPTH } else { 0 });
    let total = 1 + c.count_below(0) as usize;
    let mut nodes = vec![CwBvhNode::default(); total];
    let mut primitive_indices = vec![0u32; c.prims[0].load(Relaxed) as usize];
    let (root, rest) = nodes.split_at_mut(1);
    root[0] = c.emit(0, 1, 0, rest, &mut primitive_indices);
    CwBvh {
        nodes,
        primitive_indices,
        total_aabb: *bvh2.nodes[0].aabb(),
        exact_node_aabbs: None,
        uses_spatial_splits: bvh2.uses_spatial_splits,
    }
}

impl Converter<'_> {
    #[inline]
    fn decision(&self, node: usize, i: usize) -> Decision {
        match self.rank[node] {
            NONE => Self::leaf(self.bvh2.nodes[node].aabb().half_area()),
            r => Decision::unpack(self.decisions[r as usize * 7 + i].load(Relaxed)),
        }
    }

    /// A BVH2 leaf's decision (one primitive, the same for every count).
    #[inline]
    fn leaf(half_area: f32) -> Decision {
        Decision {
            cost: half_area * PRIM_COST,
            kind: Kind::Leaf,
            left: 0,
            right: 0,
        }
    }

    /// Sets decision `i` of internal node `node`.
    fn set(&self, node: usize, i: usize, d: Decision) {
        let r = self.rank[node] as usize;
        self.decisions[r * 7 + i].store(d.pack(), Relaxed);
    }

    /// The cost table of the subtree at `node` (obvhs's `calculate_cost_impl`);
    /// returns its primitive count.
    fn cost(&self, node_index: usize, depth: u32) -> u32 {
        let node = &self.bvh2.nodes[node_index];
        let half_area = node.aabb().half_area();
        let first = node.first_index as usize;
        let num_primitives = if node.prim_count != 0 {
            assert_eq!(node.prim_count, 1, "one primitive per BVH2 leaf");
            1
        } else {
            let (a, b) = if depth < SPLIT_DEPTH {
                rayon::join(
                    || self.cost(first, depth + 1),
                    || self.cost(first + 1, depth + 1),
                )
            } else {
                (self.cost(first, depth + 1), self.cost(first + 1, depth + 1))
            };
            let num_primitives = a + b;
            let cost_leaf = if num_primitives <= self.max_prims_per_leaf {
                num_primitives as f32 * half_area * PRIM_COST
            } else {
                f32::INFINITY
            };
            let (mut cost_distribute, mut left, mut right) = (f32::INFINITY, u8::MAX, u8::MAX);
            for k in 0..7 {
                let c = self.decision(first, k).cost + self.decision(first + 1, 6 - k).cost;
                if c < cost_distribute {
                    cost_distribute = c;
                    left = k as u8;
                    right = 6 - k as u8;
                }
            }
            let cost_internal = cost_distribute + half_area;
            let (kind, cost) = if cost_leaf < cost_internal {
                (Kind::Leaf, cost_leaf)
            } else {
                (Kind::Internal, cost_internal)
            };
            let mut prev = Decision {
                cost,
                kind,
                left,
                right,
            };
            self.set(node_index, 0, prev);
            for i in 1..7 {
                let mut cost_distribute = prev.cost;
                let (mut left, mut right) = (u8::MAX, u8::MAX);
                for k in 0..i {
                    let c = self.decision(first, k).cost + self.decision(first + 1, i - k - 1).cost;
                    if c < cost_distribute {
                        cost_distribute = c;
                        left = k as u8;
                        right = (i - k - 1) as u8;
                    }
                }
                let d = if left != u8::MAX {
                    Decision {
                        cost: cost_distribute,
                        kind: Kind::Distribute,
                        left,
                        right,
                    }
                } else {
                    prev
                };
                self.set(node_index, i, d);
                prev = d;
            }
            num_primitives
        };
        self.prims[node_index].store(num_primitives, Relaxed);
        num_primitives
    }

    /// The children a CWBVH node made from BVH2 node `node` gets (obvhs's
    /// `get_children`), in BVH2 order.
    fn children(&self, node_index: usize, i: usize, out: &mut [u32; 8], count: &mut usize) {
        let node = &self.bvh2.nodes[node_index];
        if node.is_leaf() {
            out[*count] = node_index as u32;
            *count += 1;
            return;
        }
        let d = self.decision(node_index, i);
        for (child, k) in [
            (node.first_index as usize, d.left),
            (node.first_index as usize + 1, d.right),
        ] {
            if self.decision(child, k as usize).kind == Kind::Distribute {
                self.children(child, k as usize, out, count);
            } else {
                out[*count] = child as u32;
                *count += 1;
            }
        }
    }

    /// The children in their slots, ordered by octant (obvhs's `order_children`).
    fn ordered_children(&self, node_index: usize) -> [u32; 8] {
        let mut children = [NONE; 8];
        let mut count = 0;
        self.children(node_index, 0, &mut children, &mut count);
        let p = self.bvh2.nodes[node_index].aabb().center();
        let mut cost = [[f32::MAX; 8]; 8];
        for (s, d) in (0..8).map(|s| {
            let sign = |bit: usize| if s & bit != 0 { -1.0 } else { 1.0 };
            (s, Vec3A::new(sign(0b100), sign(0b010), sign(0b001)))
        }) {
            for c in 0..count {
                let v = self.bvh2.nodes[children[c] as usize].aabb().center() - p;
                cost[c][s] = d.dot(v);
            }
        }
        let mut assignment = [usize::MAX; 8];
        let mut filled = [false; 8];
        loop {
            let (mut min_cost, mut min_slot, mut min_index) = (f32::MAX, usize::MAX, usize::MAX);
            for c in 0..count {
                if assignment[c] == usize::MAX {
                    for s in 0..8 {
                        if !filled[s] && cost[c][s] < min_cost {
                            min_cost = cost[c][s];
                            min_slot = s;
                            min_index = c;
                        }
                    }
                }
            }
            if min_slot == usize::MAX {
                break;
            }
            filled[min_slot] = true;
            assignment[min_index] = min_slot;
        }
        let mut slots = [NONE; 8];
        for c in 0..count {
            slots[assignment[c]] = children[c];
        }
        slots
    }

    fn is_internal_child(&self, child: u32) -> bool {
        self.decision(child as usize, 0).kind == Kind::Internal
    }

    /// CWBVH nodes under the node made from `node_index`, stored in `below`.
    fn count_below(&self, node_index: usize) -> u32 {
        let mut children = [NONE; 8];
        let mut count = 0;
        self.children(node_index, 0, &mut children, &mut count);
        let internal: Vec<u32> = children[..count]
            .iter()
            .copied()
            .filter(|&c| self.is_internal_child(c))
            .collect();
        let below: u32 = if self.prims[node_index].load(Relaxed) > SPLIT {
            use rayon::prelude::*;
            internal
                .par_iter()
                .map(|&c| 1 + self.count_below(c as usize))
                .sum()
        } else {
            internal
                .iter()
                .map(|&c| 1 + self.count_below(c as usize))
                .sum()
        };
        self.below[node_index].store(below, Relaxed);
        below
    }

    /// Pushes the primitives under `node_index` in depth-first order (obvhs's
    /// `count_primitives`).
    fn leaf_prims(&self, node_index: usize, out: &mut [u32], at: &mut usize) {
        let node = &self.bvh2.nodes[node_index];
        if node.is_leaf() {
            out[*at] = self.bvh2.primitive_indices[node.first_index as usize];
            *at += 1;
        } else {
            self.leaf_prims(node.first_index as usize, out, at);
            self.leaf_prims(node.first_index as usize + 1, out, at);
        }
    }

    /// The node made from `node_index`, whose internal children go at `child_base` and
    /// its primitives at `prim_base`; writes what lies under it into `below` (the
    /// nodes from `child_base` on) and `prims` (from `prim_base` on).
    fn emit(
        &self,
        node_index: usize,
        child_base: u32,
        prim_base: u32,
        below: &mut [CwBvhNode],
        prims: &mut [u32],
    ) -> CwBvhNode {
        let aabb = self.bvh2.nodes[node_index].aabb();
        let slots = self.ordered_children(node_index);
        let mut node = CwBvhNode {
            primitive_base_idx: prim_base,
            child_base_idx: child_base,
            ..CwBvhNode::default()
        };
        let mut boxes = [None; 8];
        let mut internal = Vec::with_capacity(8);
        let mut num_primitives = 0u32;
        for (i, &child) in slots.iter().enumerate() {
            if child == NONE {
                continue;
            }
            boxes[i] = Some(*self.bvh2.nodes[child as usize].aabb());
            if self.is_internal_child(child) {
                node.imask |= 1 << i;
                node.child_meta[i] = (24 + i as u8) | 0b0010_0000;
                internal.push(child);
            } else {
                let mut at = num_primitives as usize;
                self.leaf_prims(child as usize, prims, &mut at);
                let count = at as u32 - num_primitives;
                node.child_meta[i] = num_primitives as u8
                    | match count {
                        1 => 0b0010_0000,
                        2 => 0b0110_0000,
                        _ => 0b1110_0000,
                    };
                num_primitives = at as u32;
            }
        }
        quantize(&mut node, aabb, &boxes);
        // The children's block, then each internal child's subtree in slot order.
        let k = internal.len();
        let (block, mut rest) = below.split_at_mut(k);
        let (_, mut prims_rest) = prims.split_at_mut(num_primitives as usize);
        let mut next_child = child_base + k as u32;
        let mut next_prim = prim_base + num_primitives;
        let mut jobs = Vec::with_capacity(k);
        for &child in &internal {
            let n_below = self.below[child as usize].load(Relaxed) as usize;
            let n_prims = self.prims[child as usize].load(Relaxed) as usize;
            let (mine, r) = rest.split_at_mut(n_below);
            let (my_prims, pr) = prims_rest.split_at_mut(n_prims);
            jobs.push((child, next_child, next_prim, mine, my_prims));
            next_child += n_below as u32;
            next_prim += n_prims as u32;
            rest = r;
            prims_rest = pr;
        }
        let run =
            |(child, cb, pb, mine, my_prims): (u32, u32, u32, &mut [CwBvhNode], &mut [u32])| {
                self.emit(child as usize, cb, pb, mine, my_prims)
            };
        if self.prims[node_index].load(Relaxed) > SPLIT {
            use rayon::prelude::*;
            let made: Vec<CwBvhNode> = jobs.into_par_iter().map(run).collect();
            block.copy_from_slice(&made);
        } else {
            for (slot, job) in block.iter_mut().zip(jobs) {
                *slot = run(job);
            }
        }
        node
    }
}

/// Sets `node`'s origin, scale and eight-bit child boxes (obvhs's quantisation: child
/// boxes rounded outwards) for its box `aabb` and the boxes of the children in its slots.
pub(super) fn quantize(node: &mut CwBvhNode, aabb: &Aabb, boxes: &[Option<Aabb>; 8]) {
    node.p = Vec3::from(aabb.min);
    let e = ((aabb.max - aabb.min).max(Vec3A::splat(1e-20)) * DENOM)
        .log2()
        .ceil()
        .exp2();
    let rcp_e = 1.0 / e;
    node.e = [e.x, e.y, e.z].map(|c| (c.to_bits() >> 23) as u8);
    for (i, b) in boxes.iter().enumerate() {
        let Some(b) = b else { continue };
        let lo = ((b.min - aabb.min) * rcp_e)
            .floor()
            .clamp(Vec3A::ZERO, Vec3A::splat(255.0));
        let hi = ((b.max - aabb.min) * rcp_e)
            .ceil()
            .clamp(Vec3A::ZERO, Vec3A::splat(255.0));
        node.child_min_x[i] = lo.x as u8;
        node.child_min_y[i] = lo.y as u8;
        node.child_min_z[i] = lo.z as u8;
        node.child_max_x[i] = hi.x as u8;
        node.child_max_y[i] = hi.y as u8;
        node.child_max_z[i] = hi.z as u8;
    }
}

#[cfg(test)]
pub(super) mod tests {
    use obvhs::BvhBuildParams;
    use obvhs::aabb::Aabb;
    use obvhs::bvh2::reinsertion::ReinsertionOptimizer;

    /// Boxes of random sizes at random places (a fixed LCG: the same boxes every run);
    /// also the refit tests' input.
    pub(in crate::bvh) fn boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut s = seed;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let c = glam::Vec3A::new(next(), next(), next()) * 100.0;
                let h = glam::Vec3A::new(next(), next(), next()) * 2.0 + 0.01;
                Aabb::new(c - h, c + h)
            })
            .collect()
    }

    #[test]
    fn the_parallel_conversion_is_obvhs_conversion_node_for_node() {
        let params = BvhBuildParams::very_fast_build();
        let equal = vec![Aabb::new(glam::Vec3A::ZERO, glam::Vec3A::ONE); 300];
        let cases = [
            boxes(1, 1),
            boxes(2, 2),
            boxes(9, 3),
            boxes(1000, 4),
            // Above the split sizes: the parallel paths run.
            boxes(40_000, 5),
            equal,
        ];
        for (k, aabbs) in cases.iter().enumerate() {
            for pair_only in [false, true] {
                let (mut bvh2, degenerate) = super::super::ploc_with(aabbs, &params, pair_only);
                if !pair_only && !degenerate {
                    ReinsertionOptimizer::default().run(
                        &mut bvh2,
                        params.reinsertion_batch_ratio,
                        None,
                    );
                }
                for max_prims in 1..=3 {
                    let ours = super::bvh2_to_cwbvh(&bvh2, max_prims);
                    let theirs =
                        obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh(&bvh2, max_prims, true, false);
                    assert_eq!(
                        ours.nodes.len(),
                        theirs.nodes.len(),
                        "case {k}, {max_prims} per leaf"
                    );
                    assert!(
                        ours == theirs,
                        "case {k}, pairing {pair_only}, {max_prims} per leaf"
                    );
                }
            }
        }
    }
}
