//! BVH2 → CWBVH conversion in parallel: obvhs 0.4's `bvh2_to_cwbvh`
//! (cwbvh/bvh2_to_cwbvh.rs) step for step — the same cost table (Ylitie et al. 2017:
//! the optimal collapse into nodes of up to eight children and leaves of up to three
//! primitives), the same child order by octant, the same quantisation and the same
//! node layout — so the tree is node for node obvhs's (a test compares them), but each
//! pass runs over subtrees in parallel where obvhs recurses on one thread (a third of a
//! top-level build at a million entities), keeping 16 bytes per internal node where
//! obvhs keeps 56 per node.
//!
//! Three passes, each a recursion split with `rayon::join` above [`SPLIT`] primitives:
//! the cost table (bottom-up: a node's seven costs are computed from its children's and
//! returned to its parent, never stored; only the seven choices they lead to are kept,
//! a byte each), the number of CWBVH nodes under each node (bottom-up), and the
//! emission (top-down), which also sums the tree's surface-area cost as a refit would.
//! What the passes keep of an internal node (16 bytes) sits at the index of its pair
//! of children, so leaves take no room and no index is needed. obvhs lays nodes out
//! depth first — a node's internal children together, then each child's subtree in
//! turn — so with the counts, every subtree's slice of the node and primitive arrays
//! is known before it is written, and the tasks write disjoint slices.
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

/// One entry of the cost table (obvhs's `Decision`) without its cost: what a CWBVH
/// node made from this BVH2 node, with `i + 1` child slots to fill, does with it.
#[derive(Clone, Copy, Debug)]
struct Choice {
    kind: Kind,
    left: u8,
    right: u8,
}

impl Choice {
    /// A BVH2 leaf's choice (one primitive, the same for every count).
    const LEAF: Choice = Choice {
        kind: Kind::Leaf,
        left: 0,
        right: 0,
    };

    /// In one byte: kind in the top two bits, then the left and right counts in three
    /// bits each (`u8::MAX`, no count, as 7).
    fn pack(self) -> u64 {
        let count = |c: u8| u64::from(c.min(7));
        (self.kind as u64) << 6 | count(self.left) << 3 | count(self.right)
    }

    fn unpack(byte: u64) -> Choice {
        let count = |c: u64| if c & 7 == 7 { u8::MAX } else { (c & 7) as u8 };
        Choice {
            kind: match (byte >> 6) & 3 {
                0 => Kind::Leaf,
                1 => Kind::Internal,
                _ => Kind::Distribute,
            },
            left: count(byte >> 3),
            right: count(byte),
        }
    }
}

/// One row of obvhs's cost table: the cost of the subtree for each number of child
/// slots (1 to 7) it may fill. Rows flow up the cost pass (a parent's row needs only its
/// children's); only the choices are stored.
type Costs = [f32; 7];

/// What the passes store of an internal BVH2 node.
#[derive(Default)]
struct Row {
    /// Its seven choices, a byte each.
    choices: AtomicU64,
    /// Primitives under it.
    prims: AtomicU32,
    /// CWBVH nodes under the CWBVH node made from it (itself excluded).
    below: AtomicU32,
}

struct Converter<'a> {
    bvh2: &'a Bvh2,
    /// One row per internal BVH2 node, at the index of its pair of children: obvhs
    /// keeps siblings together at `2k + 1` and `2k + 2` (below the root at 0), so pair
    /// `k` has one parent and the table needs no index of its own. Leaves are not in
    /// it (one primitive, choices all [`Choice::LEAF`], nothing below).
    rows: Vec<Row>,
    max_prims_per_leaf: u32,
}

/// obvhs's `bvh2_to_cwbvh(bvh2, max_prims_per_leaf, true, false)`, in parallel, with
/// the tree's surface-area cost as [`refit`](super::refit) reports it. The BVH2 must
/// have one primitive per leaf (as obvhs requires).
pub fn convert(bvh2: &Bvh2, max_prims_per_leaf: u32) -> (CwBvh, f32) {
    if bvh2.nodes.is_empty() {
        return (CwBvh::default(), 0.0);
    }
    let n = bvh2.nodes.len();
    use rayon::prelude::*;
    // Small trees stay on this thread: no task is worth its dispatch there.
    let small = bvh2.primitive_indices.len() as u32 <= SPLIT;
    let pairs = n / 2;
    let c = Converter {
        bvh2,
        rows: if small {
            (0..pairs).map(|_| Row::default()).collect()
        } else {
            (0..pairs).into_par_iter().map(|_| Row::default()).collect()
        },
        max_prims_per_leaf,
    };
    let (_, prims) = c.cost(0, if small { SPLIT_DEPTH } else { 0 });
    let total = 1 + c.count_below(0) as usize;
    let mut nodes = vec![CwBvhNode::default(); total];
    let mut primitive_indices = vec![0u32; prims as usize];
    let (root, rest) = nodes.split_at_mut(1);
    let cost;
    (root[0], cost) = c.emit(0, 1, 0, rest, &mut primitive_indices);
    let total_aabb = *bvh2.nodes[0].aabb();
    let bvh = CwBvh {
        nodes,
        primitive_indices,
        total_aabb,
        exact_node_aabbs: None,
        uses_spatial_splits: bvh2.uses_spatial_splits,
    };
    (bvh, cost / total_aabb.half_area().max(f32::MIN_POSITIVE))
}

impl Converter<'_> {
    /// The row of `node`, or `None` for a leaf.
    #[inline]
    fn row(&self, node: usize) -> Option<&Row> {
        let node = &self.bvh2.nodes[node];
        if node.is_leaf() {
            return None;
        }
        let first = node.first_index as usize;
        assert!(first % 2 == 1, "BVH2 siblings at odd and even indices");
        Some(&self.rows[first / 2])
    }

    /// Choice `i` of `node`.
    #[inline]
    fn choice(&self, node: usize, i: usize) -> Choice {
        match self.row(node) {
            None => Choice::LEAF,
            Some(row) => Choice::unpack(row.choices.load(Relaxed) >> (8 * i)),
        }
    }

    /// Primitives under `node`.
    #[inline]
    fn prims(&self, node: usize) -> u32 {
        self.row(node).map_or(1, |r| r.prims.load(Relaxed))
    }

    /// CWBVH nodes under the CWBVH node made from `node`.
    #[inline]
    fn below(&self, node: usize) -> u32 {
        self.row(node).map_or(0, |r| r.below.load(Relaxed))
    }

    /// The cost table of the subtree at `node` (obvhs's `calculate_cost_impl`): stores
    /// its choices and primitive count, returns its costs and primitive count.
    fn cost(&self, node_index: usize, depth: u32) -> (Costs, u32) {
        let node = &self.bvh2.nodes[node_index];
        let half_area = node.aabb().half_area();
        let first = node.first_index as usize;
        if node.prim_count != 0 {
            assert_eq!(node.prim_count, 1, "one primitive per BVH2 leaf");
            return ([half_area * PRIM_COST; 7], 1);
        }
        let ((left_costs, a), (right_costs, b)) = if depth < SPLIT_DEPTH {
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
            let c = left_costs[k] + right_costs[6 - k];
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
        let mut costs = [cost; 7];
        let mut prev = Choice { kind, left, right };
        let mut packed = prev.pack();
        for i in 1..7 {
            let mut cost_distribute = costs[i - 1];
            let (mut left, mut right) = (u8::MAX, u8::MAX);
            for k in 0..i {
                let c = left_costs[k] + right_costs[i - k - 1];
                if c < cost_distribute {
                    cost_distribute = c;
                    left = k as u8;
                    right = (i - k - 1) as u8;
                }
            }
            if left != u8::MAX {
                costs[i] = cost_distribute;
                prev = Choice {
                    kind: Kind::Distribute,
                    left,
                    right,
                };
            } else {
                costs[i] = costs[i - 1];
            }
            packed |= prev.pack() << (8 * i);
        }
        let row = self.row(node_index).expect("an internal node");
        row.choices.store(packed, Relaxed);
        row.prims.store(num_primitives, Relaxed);
        (costs, num_primitives)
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
        let d = self.choice(node_index, i);
        for (child, k) in [
            (node.first_index as usize, d.left),
            (node.first_index as usize + 1, d.right),
        ] {
            if self.choice(child, k as usize).kind == Kind::Distribute {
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
        // obvhs assigns greedily: of the pairs (child, slot) still free, the one of least
        // cost `d · v` (the first in child-major order among equals), until none is left
        // below `f32::MAX`. Here each pair is one integer key ordered as (cost, child,
        // slot), so each round is a branch-free minimum over 64 keys, and a taken pair
        // retires its child's and its slot's keys. Costs not below `f32::MAX` (and NaN)
        // are never taken, as there; -0 is +0, as `<` sees them.
        let mut keys = [u64::MAX; 64];
        for c in 0..count {
            let v = self.bvh2.nodes[children[c] as usize].aabb().center() - p;
            for s in 0..8 {
                let sign = |bit: usize| if s & bit != 0 { -1.0 } else { 1.0 };
                let d = Vec3A::new(sign(0b100), sign(0b010), sign(0b001));
                let cost = d.dot(v) + 0.0;
                if cost < f32::MAX {
                    keys[c * 8 + s] = (u64::from(ordered_bits(cost)) << 6) | (c * 8 + s) as u64;
                }
            }
        }
        let mut assignment = [usize::MAX; 8];
        loop {
            let min = keys.iter().copied().fold(u64::MAX, u64::min);
            if min == u64::MAX {
                break;
            }
            let (c, s) = ((min as usize >> 3) & 7, min as usize & 7);
            assignment[c] = s;
            for k in 0..8 {
                keys[c * 8 + k] = u64::MAX;
                keys[k * 8 + s] = u64::MAX;
            }
        }
        let mut slots = [NONE; 8];
        for c in 0..count {
            slots[assignment[c]] = children[c];
        }
        slots
    }

    fn is_internal_child(&self, child: u32) -> bool {
        self.choice(child as usize, 0).kind == Kind::Internal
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
        let below: u32 = if self.prims(node_index) > SPLIT {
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
        if let Some(row) = self.row(node_index) {
            row.below.store(below, Relaxed);
        }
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
    /// its primitives at `prim_base`, with the surface-area cost of its subtree as
    /// [`refit`](super::refit) sums it (the same terms in the same order, so the same
    /// bits); writes what lies under it into `below` (the nodes from `child_base` on)
    /// and `prims` (from `prim_base` on).
    fn emit(
        &self,
        node_index: usize,
        child_base: u32,
        prim_base: u32,
        below: &mut [CwBvhNode],
        prims: &mut [u32],
    ) -> (CwBvhNode, f32) {
        let aabb = self.bvh2.nodes[node_index].aabb();
        let slots = self.ordered_children(node_index);
        let mut node = CwBvhNode {
            primitive_base_idx: prim_base,
            child_base_idx: child_base,
            ..CwBvhNode::default()
        };
        let mut boxes = [None; 8];
        let mut leaf_costs = [None; 8];
        let mut internal = Vec::with_capacity(8);
        let mut num_primitives = 0u32;
        for (i, &child) in slots.iter().enumerate() {
            if child == NONE {
                continue;
            }
            let b = *self.bvh2.nodes[child as usize].aabb();
            boxes[i] = Some(b);
            if self.is_internal_child(child) {
                node.imask |= 1 << i;
                node.child_meta[i] = (24 + i as u8) | 0b0010_0000;
                internal.push(child);
            } else {
                let mut at = num_primitives as usize;
                self.leaf_prims(child as usize, prims, &mut at);
                let count = at as u32 - num_primitives;
                leaf_costs[i] = Some(PRIM_COST * count as f32 * b.half_area());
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
            let n_below = self.below(child as usize) as usize;
            let n_prims = self.prims(child as usize) as usize;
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
        let mut costs = [0.0f32; 8];
        if self.prims(node_index) > SPLIT {
            use rayon::prelude::*;
            let made: Vec<(CwBvhNode, f32)> = jobs.into_par_iter().map(run).collect();
            for ((slot, cost), (made, c)) in block.iter_mut().zip(&mut costs).zip(made) {
                (*slot, *cost) = (made, c);
            }
        } else {
            for ((slot, cost), job) in block.iter_mut().zip(&mut costs).zip(jobs) {
                (*slot, *cost) = run(job);
            }
        }
        // Slot by slot: a leaf's cost, or the next internal child's subtree.
        let mut internal_costs = costs[..k].iter();
        let mut cost = 0.0f32;
        for (i, b) in boxes.iter().enumerate() {
            if b.is_some() {
                cost += match leaf_costs[i] {
                    Some(c) => c,
                    None => internal_costs.next().copied().unwrap_or(0.0),
                };
            }
        }
        (node, aabb.half_area() + cost)
    }
}

/// The bits of `x` as an integer in the order of the floats (negatives below
/// positives): sign-magnitude to offset binary.
#[inline]
fn ordered_bits(x: f32) -> u32 {
    let b = x.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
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
                    let ours = super::convert(&bvh2, max_prims).0;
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
