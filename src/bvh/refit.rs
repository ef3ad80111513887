//! Refitting a kept CWBVH to new primitive bounds: the same nodes, children and leaves,
//! each node's box recomputed bottom-up from its children's and its eight-bit child boxes
//! quantised again ([`convert::quantize`], so a refit to the bounds a tree was built on
//! gives back that tree bit for bit). It reports the tree's surface-area cost, by which
//! the caller decides when a kept tree has drifted too far and must be rebuilt.
//!
//! The tree must have [`build_cwbvh`](super::build_cwbvh)'s layout (obvhs's): a node's
//! internal children in one block at `child_base_idx`, then each internal child's
//! descendants in turn, so every subtree below a node is one run of the node array and
//! the subtrees refit in parallel on disjoint slices. A tree not laid out so is refused.

use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::node::CwBvhNode;

use super::convert::{PRIM_COST, quantize};

/// Subtrees of more nodes than this refit their children in parallel.
const SPLIT: usize = 1024;

/// Refits `bvh` to `aabbs` (the primitives' new bounds, indexed as when it was built)
/// and returns its surface-area cost relative to its root's area: the expected cost of a
/// ray through the root, 1 per node entered and [`PRIM_COST`] per primitive tested.
/// `None`, leaving `bvh` in an unspecified state, if it is not laid out as
/// `build_cwbvh` lays trees out or does not index `aabbs`' primitives.
pub fn refit(bvh: &mut CwBvh, aabbs: &[Aabb]) -> Option<f32> {
    if bvh.nodes.is_empty() {
        return aabbs.is_empty().then_some(0.0);
    }
    let prims = &bvh.primitive_indices;
    let (root, below) = bvh.nodes.split_at_mut(1);
    let (aabb, cost) = node(&mut root[0], below, 1, aabbs, prims)?;
    bvh.total_aabb = aabb;
    Some(cost / aabb.half_area().max(f32::MIN_POSITIVE))
}

/// Refits `node`, whose descendants are `below` (starting at node index `start`), and
/// returns its box and the unnormalised cost of its subtree: the half areas of its
/// nodes' boxes, plus [`PRIM_COST`] times each leaf's half area per primitive (the cost
/// obvhs's conversion minimises), from the exact boxes.
fn node(
    node: &mut CwBvhNode,
    below: &mut [CwBvhNode],
    start: u32,
    aabbs: &[Aabb],
    prims: &[u32],
) -> Option<(Aabb, f32)> {
    let k = node.imask.count_ones() as usize;
    if (k > 0 && node.child_base_idx != start) || below.len() < k {
        return None;
    }
    let parallel = below.len() > SPLIT;
    let (block, mut rest) = below.split_at_mut(k);
    // Each internal child's descendants run from its own child base to the next one's;
    // the last child's, to the end of `below`.
    let bases: Vec<u32> = block.iter().map(|c| c.child_base_idx).collect();
    let mut at = start + k as u32;
    let mut jobs = Vec::with_capacity(k);
    for (j, child) in block.iter_mut().enumerate() {
        let len = match bases.get(j + 1) {
            Some(&next) => next.checked_sub(at)? as usize,
            None => rest.len(),
        };
        if bases[j] != at || len > rest.len() {
            return None;
        }
        let (mine, r) = std::mem::take(&mut rest).split_at_mut(len);
        rest = r;
        jobs.push((child, mine, at));
        at += len as u32;
    }
    let run = |(child, mine, base): (&mut CwBvhNode, &mut [CwBvhNode], u32)| {
        self::node(child, mine, base, aabbs, prims)
    };
    let refitted: Vec<Option<(Aabb, f32)>> = if parallel {
        use rayon::prelude::*;
        jobs.into_par_iter().map(run).collect()
    } else {
        jobs.into_iter().map(run).collect()
    };
    let mut boxes = [None; 8];
    let mut aabb = Aabb::empty();
    let mut cost = 0.0f32;
    let mut internal = refitted.into_iter();
    for (slot, out) in boxes.iter_mut().enumerate() {
        if node.is_child_empty(slot) {
            continue;
        }
        let b = if node.is_leaf(slot) {
            let (first, count) = node.child_primitives(slot);
            let mut b = Aabb::empty();
            for p in first..first + count {
                b = b.union(aabbs.get(*prims.get(p as usize)? as usize)?);
            }
            cost += PRIM_COST * count as f32 * b.half_area();
            b
        } else {
            let (b, c) = internal.next()??;
            cost += c;
            b
        };
        aabb = aabb.union(&b);
        *out = Some(b);
    }
    quantize(node, &aabb, &boxes);
    Some((aabb, aabb.half_area() + cost))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::convert::tests::boxes;
    use obvhs::BvhBuildParams;

    #[test]
    fn refitting_to_the_built_bounds_gives_back_the_tree() {
        for (n, params) in [
            (20_000, BvhBuildParams::very_fast_build()),
            (5_000, BvhBuildParams::medium_build()),
            (7, BvhBuildParams::very_fast_build()),
        ] {
            let aabbs = boxes(n, n as u64);
            let built = super::super::build_cwbvh(&aabbs, params);
            let mut again = built.clone();
            let cost = refit(&mut again, &aabbs).expect("build_cwbvh's layout");
            assert!(cost > 1.0 && cost.is_finite(), "{cost}");
            assert_eq!(again.nodes, built.nodes, "{n} boxes");
            assert_eq!(again.total_aabb, built.total_aabb);
        }
    }

    #[test]
    fn a_tree_of_another_layout_is_refused() {
        let aabbs = boxes(3000, 1);
        let mut bvh = super::super::build_cwbvh(&aabbs, BvhBuildParams::very_fast_build());
        // The root's children moved one place along: not where its child base says.
        bvh.nodes[0].child_base_idx += 1;
        assert_eq!(refit(&mut bvh, &aabbs), None);
    }
}
