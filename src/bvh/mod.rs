//! BVH construction: obvhs 0.4's PLOC and parallel reinsertion (the first two steps of
//! its `build_cwbvh`, cwbvh/builder.rs:95-123), with a PLOC that cannot stall, then the
//! BVH2 collapsed into the wide [`Bvh`] that Kinescope traverses (eight-wide for meshes,
//! with blocks of four triangles; four-wide for the top level, with single instances;
//! see `wide`). obvhs's own CWBVH conversion and traversal are no longer used: the
//! wide layout traces faster on the CPU (docs/PERFORMANCE.md).
//!
//! **The cause, in obvhs 0.4.0.** PLOC merges two clusters only when each is the
//! other's best neighbour (ploc/mod.rs:427), and it breaks ties towards the later
//! neighbour: `cost <= best_cost` / `area <= best_cost` in `find_best_node` and
//! `find_best_node_parallel` (ploc/mod.rs:606, 615, 633, 643), and
//! `if last_cost < cost { -1 } else { 1 }` on the search-distance-1 path
//! (ploc/mod.rs:336, 362; the last cluster looks left, :382). On equal boxes (coincident
//! spheres, a repeated face) every cluster then points at its right neighbour and only
//! the last pair agrees: one merge per pass of the loop at ploc/mod.rs:394-497, so n
//! passes of O(n) work (quadratic) and a BVH2 that is a chain of depth n. Runs where the
//! pair cost falls monotonically (boxes nested around a corner, as the triangles of a
//! fan-triangulated polygon; geometrically spaced boxes) stall the same way. Such a
//! chain also defeats every depth-bounded walk (obvhs's recursive conversion and
//! checks, fixed traversal stacks).
//!
//! **The work-around.** `ploc` runs the same PLOC (same Morton sort, costs and tie
//! rule), so ordinary inputs get obvhs's tree node for node (a test checks it), and
//! follows a stalled pass with one that pairs the clusters in Morton order, halving
//! their number. A pass stalls when it merges fewer than one cluster in [`STALL`]; once a
//! pass has stalled, or the build has gone over an ordinary build's budget of work and
//! passes, when it merges fewer than one in `DEGENERATE_STALL`. So the merging is
//! O(n) work per budget and O(log n) passes deep, the whole build O(n log n). Reinsertion
//! may deepen the tree where the SAH asks (it prefers chains for geometric spacing): a
//! BVH2 deeper than [`MAX_BVH2_DEPTH`] is rebuilt by pairing alone, a balanced tree of
//! depth ⌈log2 n⌉ + 1. Nothing here recurses.

use std::borrow::Cow;
use std::mem;

use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::bvh2::{Bvh2, DEFAULT_MAX_STACK_DEPTH};
use obvhs::ploc::morton::morton_encode_u64_unorm;
use obvhs::ploc::{PlocSearchDistance, SortPrecision};
use rayon::prelude::*;

mod wide;

pub use wide::{Bvh, Bvh4, Bvh8, LEAF_SIZE, Node, Node4, Node8, PRIM_COST};

/// A PLOC pass over at least `MIN_STALL_COUNT` clusters that merges fewer than one in
/// `STALL` of them is followed by a pairing pass; once a pass has stalled or the build
/// is over budget (below), so is any pass that merges fewer than one in
/// `DEGENERATE_STALL`. The passes of ordinary inputs merge one cluster in 20 at the
/// least (late passes of a tessellated sphere; usually a sixth to a third), those of
/// equal boxes one pair, those of a chain of nested boxes one in 60 to 100.
pub const STALL: usize = 64;
const MIN_STALL_COUNT: usize = 64;
const DEGENERATE_STALL: usize = 4;

/// The budget of an ordinary build: its passes visit at most `WORK_BUDGET` times the
/// primitives in all, in at most `PASS_BUDGET` passes. Ordinary inputs stay well inside
/// (their passes visit 2.7 to 4.3 times the primitives, in 41 passes for 40,000 of
/// them), so `DEGENERATE_STALL` never applies to them.
const WORK_BUDGET: usize = 8;
const PASS_BUDGET: usize = DEFAULT_MAX_STACK_DEPTH;

/// The deepest BVH2 kept after reinsertion (obvhs's debug checks recurse once per
/// level, and deep trees trace slowly): deeper ones are rebuilt balanced.
pub const MAX_BVH2_DEPTH: usize = 256;

/// PLOC and reinsertion over `aabbs` (obvhs's, that cannot stall), collapsed into a
/// `W`-wide [`Bvh`] with leaves of at most [`LEAF_SIZE`] primitives
/// (`params.max_prims_per_leaf` is not used). A BVH2 deeper than [`MAX_BVH2_DEPTH`] is
/// rebuilt by pairing, as there.
pub fn build_bvh<const W: usize>(aabbs: &[Aabb], params: BvhBuildParams) -> Bvh<W> {
    let tree = ploc_reinserted(aabbs, &params, false);
    collapse_shallow(tree, &params, |_| Cow::Borrowed(aabbs), Bvh::collapse)
}

/// `collapse(bvh2)`, or the collapse of the balanced pairing tree over the same boxes
/// (`boxes(bvh2)`) when `bvh2` is deeper than [`MAX_BVH2_DEPTH`]. The collapsed tree's
/// levels bound the BVH2's depth (below), so only a tree of more than 36 eight-wide
/// levels (84 four-wide) pays for walking the BVH2 to measure it: on the bench's 1.3M
/// triangles that walk, its nodes scattered in memory, took 55–110 ms of a 350–450 ms
/// build, and the tree has 8 levels.
fn collapse_shallow<'a, const W: usize>(
    bvh2: Bvh2,
    params: &BvhBuildParams,
    boxes: impl Fn(&Bvh2) -> Cow<'a, [Aabb]>,
    collapse: impl Fn(&Bvh2) -> Bvh<W>,
) -> Bvh<W> {
    let wide = collapse(&bvh2);
    if depth_bound(&wide) <= MAX_BVH2_DEPTH || bvh2_depth(&bvh2) <= MAX_BVH2_DEPTH {
        // (The size test first, too: the top level's boxes are made for the check. As
        // they are its leaves' own boxes, the check there is of the tree's shape and
        // nesting; `check_build` compares them with the input boxes.)
        if cfg!(debug_assertions) && bvh2.primitive_indices.len() <= VALIDATE_MAX {
            debug_validate(&bvh2, &boxes(&bvh2));
        }
        return wide;
    }
    // The deep tree and its collapse go before the rebuild: a hostile top level keeps
    // the peak of an ordinary build.
    drop(wide);
    let aabbs = boxes(&bvh2);
    drop(bvh2);
    let balanced = ploc_reinserted(&aabbs, params, true);
    debug_validate(&balanced, &aabbs);
    collapse(&balanced)
}

/// The most levels the BVH2 that collapsed into `wide` can have. A node's children lie
/// at most W - 1 BVH2 levels below it (it opens W - 2 of its BVH2 node's descendants,
/// each one level deeper at most), so a node at wide level L lies at most
/// (W - 1)(L - 1) below the root, its children (W - 1) L; a leaf's subtree of at most
/// LEAF_SIZE primitives adds at most LEAF_SIZE - 1 levels.
fn depth_bound<const W: usize>(wide: &Bvh<W>) -> usize {
    (W - 1) * wide.levels() as usize + LEAF_SIZE
}

/// The primitives' boxes as PLOC's leaves hold them, one primitive a leaf, each in its
/// own box (reinsertion moves leaves but keeps them).
fn leaf_boxes(bvh2: &Bvh2) -> Vec<Aabb> {
    let mut boxes = vec![Aabb::empty(); bvh2.primitive_indices.len()];
    for node in bvh2.nodes.iter().filter(|n| n.is_leaf()) {
        assert_eq!(node.prim_count, 1, "PLOC's leaves hold one primitive");
        boxes[bvh2.primitive_indices[node.first_index as usize] as usize] = node.aabb;
    }
    boxes
}

/// [`build_bvh`] with leaves of single primitives, subtrees of up to `fold` folded
/// into one leaf ([`Bvh4::collapse_single`]): the top level's tree over instances.
/// With `free`, the bounds are freed once the BVH2 is built, before the collapse (the
/// tree keeps each leaf's box in its lane, and a million bounds are 32 MB off the
/// build's peak) and an empty vector comes back; without it, they come back emptied,
/// their pages kept for the next frame's. A tree too deep is rebuilt from its leaves'
/// boxes.
pub fn build_bvh4_single(
    mut aabbs: Vec<Aabb>,
    params: BvhBuildParams,
    fold: usize,
    free: bool,
) -> (Bvh4, Vec<Aabb>) {
    let bvh2 = ploc_reinserted(&aabbs, &params, false);
    if free {
        aabbs = Vec::new();
    } else {
        aabbs.clear();
    }
    let tree = collapse_shallow(
        bvh2,
        &params,
        |b| Cow::Owned(leaf_boxes(b)),
        |b| Bvh4::collapse_single(b, fold),
    );
    (tree, aabbs)
}

/// [`bvh2`], rebuilt by pairing when too deep, with obvhs's checks in debug builds.
#[cfg(test)]
fn checked_bvh2(aabbs: &[Aabb], params: &BvhBuildParams) -> Bvh2 {
    let bvh2 = bvh2(aabbs, params, false)
        .or_else(|| bvh2(aabbs, params, true))
        .expect("pairing alone builds a balanced tree");
    debug_validate(&bvh2, aabbs);
    bvh2
}

/// The most primitives whose trees [`debug_validate`] checks.
const VALIDATE_MAX: usize = 100_000;

/// obvhs's checks of `bvh2` over `aabbs`, in debug builds and for small trees (they
/// recurse once per level: `bvh2` must be at most [`MAX_BVH2_DEPTH`] deep).
fn debug_validate(bvh2: &Bvh2, aabbs: &[Aabb]) {
    if cfg!(debug_assertions) && aabbs.len() <= VALIDATE_MAX {
        bvh2.validate(aabbs, false, false);
    }
}

/// [`ploc_reinserted`], `None` when reinsertion made the tree deeper than
/// [`MAX_BVH2_DEPTH`] (pairing alone never does).
#[cfg(test)]
fn bvh2(aabbs: &[Aabb], params: &BvhBuildParams, pair_only: bool) -> Option<Bvh2> {
    let bvh2 = ploc_reinserted(aabbs, params, pair_only);
    (pair_only || bvh2_depth(&bvh2) <= MAX_BVH2_DEPTH).then_some(bvh2)
}

/// PLOC over `aabbs`, then reinsertion unless the input proved degenerate (or
/// `pair_only`).
fn ploc_reinserted(aabbs: &[Aabb], params: &BvhBuildParams, pair_only: bool) -> Bvh2 {
    let (mut bvh2, degenerate) = ploc_with(aabbs, params, pair_only);
    // Reinsertion searches the tree from the root for each node it moves, pruning by
    // area; on the overlapping boxes that make PLOC stall (nested around a corner)
    // nothing prunes, and it turns quadratic (obvhs 0.4.0
    // bvh2/reinsertion.rs `find_reinsertion`): such trees keep PLOC's shape.
    if !pair_only && !degenerate {
        ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
        // Its map from nodes to parents (4 bytes a node, 8 MB at a million
        // primitives) is not needed by the conversions.
        bvh2.parents = Vec::new();
    }
    bvh2
}

/// [`ploc`] with `params`' search distance.
fn ploc_with(aabbs: &[Aabb], params: &BvhBuildParams, pair_only: bool) -> (Bvh2, bool) {
    match params.ploc_search_distance {
        PlocSearchDistance::Minimum => ploc::<1>(aabbs, params, pair_only),
        PlocSearchDistance::VeryLow => ploc::<2>(aabbs, params, pair_only),
        PlocSearchDistance::Low => ploc::<6>(aabbs, params, pair_only),
        PlocSearchDistance::Medium => ploc::<14>(aabbs, params, pair_only),
        PlocSearchDistance::High => ploc::<24>(aabbs, params, pair_only),
        PlocSearchDistance::VeryHigh => ploc::<32>(aabbs, params, pair_only),
    }
}

/// Levels of nodes in `bvh` (1 for a single leaf), counted without recursion.
pub fn bvh2_depth(bvh: &Bvh2) -> usize {
    if bvh.nodes.is_empty() {
        return 0;
    }
    let mut deepest = 0;
    let mut stack = Vec::with_capacity(2 * DEFAULT_MAX_STACK_DEPTH);
    stack.push((0u32, 1u32));
    while let Some((n, depth)) = stack.pop() {
        deepest = deepest.max(depth as usize);
        let node = &bvh.nodes[n as usize];
        if !node.is_leaf() {
            stack.push((node.first_index, depth + 1));
            stack.push((node.first_index + 1, depth + 1));
        }
    }
    deepest
}

/// A primitive's Morton code and its position in the leaf list (obvhs's `Morton64`).
#[derive(Clone, Copy, Default)]
struct Morton {
    code: u64,
    index: u64,
}

/// obvhs's `PlocBuilder::build_ploc` and `build_ploc_from_leaves` (ploc/mod.rs:171-490)
/// for `REBUILD = false`, with the pairing pass after a stalled one (`pair_only`: pairing
/// passes only, a balanced tree in Morton order).
fn ploc<const SEARCH_DISTANCE: usize>(
    aabbs: &[Aabb],
    params: &BvhBuildParams,
    pair_only: bool,
) -> (Bvh2, bool) {
    let prim_count = aabbs.len();
    if prim_count == 0 {
        return (Bvh2::default(), false);
    }
    let parallel = prim_count > 100_000;
    // Every corner, as obvhs extends its bounds (in chunks of a fixed size for large
    // inputs, joined in order: the same box on any number of threads).
    let bounds = |boxes: &[Aabb]| {
        let mut total = Aabb::empty();
        for aabb in boxes {
            total.extend(aabb.min);
            total.extend(aabb.max);
        }
        total
    };
    let total = if parallel {
        let parts: Vec<Aabb> = aabbs.par_chunks(1 << 16).map(bounds).collect();
        bounds(&parts)
    } else {
        bounds(aabbs)
    };

    let nodes_count = 2 * prim_count - 1;
    let mut insert_index = nodes_count;

    // Sort by Morton code of the box centres (obvhs's `sort_nodes_by_morton`; the same
    // parallel sort, so equal codes end in the same order), then make the leaf
    // clusters in that order: one array of clusters, compacted in place by each pass.
    let scale = 1.0 / total.diagonal().as_dvec3();
    let offset = -total.min.as_dvec3() * scale;
    let morton = |(index, aabb): (usize, &Aabb)| {
        let center = aabb.center().as_dvec3() * scale + offset;
        let code = match params.sort_precision {
            SortPrecision::U64 | SortPrecision::U128 => morton_encode_u64_unorm(center),
        };
        Morton {
            code,
            index: index as u64,
        }
    };
    let mut mortons: Vec<Morton> = if parallel {
        aabbs.par_iter().enumerate().map(morton).collect()
    } else {
        aabbs.iter().enumerate().map(morton).collect()
    };
    mortons.par_sort_unstable_by_key(|m| m.code);
    // The clusters live at the front of the node array, whose back the passes fill
    // downwards: with `count` clusters left the written nodes start at `2 count - 1`, so
    // the two never meet (nor do a pass's reads and writes: see `merge_pass`), the last
    // cluster is the root at 0, and no array of clusters of its own is needed. The
    // array is written whole here, leaves and then placeholders that the passes
    // overwrite, in parallel for large inputs: a zeroed allocation of recycled memory
    // was cleared on one thread (126 MB, 18 ms of a 250 ms build at 1.3M boxes), and the
    // placeholders take the pages' first-touch faults off the one-thread passes.
    let leaf = |m: &Morton| Bvh2Node::new(aabbs[m.index as usize], 1, m.index as u32);
    let placeholders = prim_count - 1;
    let mut nodes: Vec<Bvh2Node> = Vec::with_capacity(nodes_count);
    if parallel {
        nodes.par_extend(mortons.par_iter().map(leaf));
    } else {
        nodes.extend(mortons.iter().map(leaf));
    }
    // (The codes go before the placeholders' pages are touched: 16 bytes a box.)
    drop(mortons);
    let indices = 0..prim_count as u32;
    let primitive_indices: Vec<u32> = if parallel {
        nodes.par_extend(rayon::iter::repeat_n(Bvh2Node::default(), placeholders));
        indices.into_par_iter().collect()
    } else {
        nodes.extend(std::iter::repeat_n(Bvh2Node::default(), placeholders));
        indices.collect()
    };
    let mut bvh = Bvh2 {
        nodes,
        primitive_indices,
        ..Bvh2::default()
    };

    let threads = rayon::current_num_threads();
    let mut merge = vec![0i8; prim_count];
    let mut cache = if prim_count < 4000 {
        vec![SearchCache::<SEARCH_DISTANCE>::default()]
    } else {
        vec![SearchCache::<SEARCH_DISTANCE>::default(); threads * 4]
    };

    let mut depth: usize = 0;
    // Clusters visited by the natural passes so far, and whether the input has shown to
    // be degenerate (a pass stalled, or the build went over budget).
    let mut work = 0usize;
    let mut degenerate = false;
    let mut count = prim_count;
    while count > 1 {
        let stalled = if pair_only {
            true
        } else {
            find_merges::<SEARCH_DISTANCE>(
                &bvh.nodes[..count],
                &mut merge[..count],
                &mut cache,
                threads,
                depth < params.search_depth_threshold,
            );
            let before = count;
            count = merge_pass::<SEARCH_DISTANCE>(
                &mut bvh.nodes,
                &merge[..before],
                &mut insert_index,
                threads,
            );
            depth += 1;
            work += before;
            let merged = before - count;
            degenerate |= work > WORK_BUDGET * prim_count || depth >= PASS_BUDGET;
            let stalled = (before >= MIN_STALL_COUNT && merged * STALL < before)
                || (degenerate && merged * DEGENERATE_STALL < before);
            degenerate |= stalled;
            stalled
        };
        if stalled && count > 1 {
            // Pair the clusters in Morton order: (0, 1), (2, 3), … (in place: pair k
            // lands at k, after both of its clusters were read).
            let nodes = &mut bvh.nodes;
            for k in 0..count.div_ceil(2) {
                nodes[k] = if 2 * k + 1 < count {
                    let (left, right) = (nodes[2 * k], nodes[2 * k + 1]);
                    insert_index -= 2;
                    nodes[insert_index] = left;
                    nodes[insert_index + 1] = right;
                    Bvh2Node::new(left.aabb().union(right.aabb()), 0, insert_index as u32)
                } else {
                    nodes[2 * k]
                };
            }
            count = count.div_ceil(2);
            depth += 1;
        }
    }
    debug_assert_eq!(insert_index, 1);
    bvh.max_depth = DEFAULT_MAX_STACK_DEPTH.max(depth + 1);
    bvh.children_are_ordered_after_parents = true;
    (bvh, degenerate)
}

/// Each cluster's best neighbour as an offset (obvhs's two search paths: distance 1, or
/// below `search_depth_threshold`, compares the pair costs on either side; otherwise the
/// cached search over `SEARCH_DISTANCE` neighbours each way).
fn find_merges<const SEARCH_DISTANCE: usize>(
    nodes: &[Bvh2Node],
    merge: &mut [i8],
    cache: &mut Vec<SearchCache<SEARCH_DISTANCE>>,
    threads: usize,
    shallow: bool,
) {
    let count = nodes.len();
    if SEARCH_DISTANCE == 1 || shallow {
        let pair_cost = |i: usize| nodes[i].aabb().union(nodes[i + 1].aabb()).half_area();
        let count_m1 = count - 1;
        let merge_m1 = &mut merge[..count_m1];
        if count < 300_000 {
            let mut last_cost = f32::INFINITY;
            for (i, merge_n) in merge_m1.iter_mut().enumerate() {
                let cost = pair_cost(i);
                *merge_n = if last_cost < cost { -1 } else { 1 };
                last_cost = cost;
            }
        } else {
            let chunk_size = merge_m1.len().div_ceil(threads);
            merge_m1
                .par_chunks_mut(chunk_size.max(1))
                .enumerate()
                .for_each(|(chunk_id, chunk)| {
                    let start = chunk_id * chunk_size;
                    let mut last_cost = if start == 0 {
                        f32::INFINITY
                    } else {
                        pair_cost(start - 1)
                    };
                    for (local_n, merge_n) in chunk.iter_mut().enumerate() {
                        let cost = pair_cost(local_n + start);
                        *merge_n = if last_cost < cost { -1 } else { 1 };
                        last_cost = cost;
                    }
                });
        }
        merge[count_m1] = -1;
    } else if count < 4000 {
        let cache = &mut cache[0];
        for (index, best) in merge.iter_mut().enumerate() {
            *best = cache.find_best_node(index, nodes);
        }
    } else {
        let chunk_size = count.div_ceil(cache.len());
        let chunks = merge.par_chunks_mut(chunk_size);
        if chunks.len() > cache.len() {
            cache.resize(chunks.len(), SearchCache::default());
        }
        chunks
            .zip(cache.par_iter_mut())
            .enumerate()
            .for_each(|(chunk, (bests, cache))| {
                for (i, best) in bests.iter_mut().enumerate() {
                    let index = chunk * chunk_size + i;
                    *best = cache.find_best_node_parallel(index, i, nodes);
                }
            });
    }
}

/// What cluster `index` does in a merge pass: kept as it is, held back as the earlier
/// of a pair that agrees on each other, or merged with the earlier cluster `best`.
enum Step {
    Keep,
    Hold,
    Pair(usize),
}

/// The [`Step`] of cluster `index` by the merge offsets `merge`. A cluster that found
/// no neighbour (an offset of 0, which only costs that are all NaN or infinite give) is
/// kept.
#[inline(always)]
fn step(merge: &[i8], index: usize) -> Step {
    let best = (index as i64 + merge[index] as i64) as usize;
    if best == index || best as i64 + merge[best] as i64 != index as i64 {
        Step::Keep
    } else if best > index {
        Step::Hold
    } else {
        Step::Pair(best)
    }
}

/// Entries of the ring that holds the earlier cluster of each pair until its partner,
/// at most `SEARCH_DISTANCE` later, comes.
const RING: usize = 64;

/// Clusters from which a merge pass runs in parallel chunks.
const PARALLEL_MERGE: usize = 1 << 16;

/// Merges the clusters that agree on each other: the clusters are the first
/// `merge.len()` nodes; parents replace them in order at the front, with the clusters
/// kept, and the children are stored downwards from `insert_index`. Returns the number
/// of clusters left at the front. Large passes run in parallel chunks on `threads`
/// threads ([`merge_pass_chunked`]), with the one-thread pass's result, node for node.
///
/// With `b` clusters the written nodes start at `2b - 1`. After `m` merges, at least
/// `2m` clusters have been read and the next children go to `2b - 1 - 2m` and up: past
/// every unread cluster while any is left (`2m < b`), and past the `index + 1 - m`
/// parents and kept clusters compacted at the front.
fn merge_pass<const SEARCH_DISTANCE: usize>(
    nodes: &mut [Bvh2Node],
    merge: &[i8],
    insert_index: &mut usize,
    threads: usize,
) -> usize {
    if merge.len() < PARALLEL_MERGE || threads == 1 {
        return merge_pass_serial::<SEARCH_DISTANCE>(nodes, merge, insert_index);
    }
    let chunk = merge.len().div_ceil(4 * threads);
    merge_pass_chunked::<SEARCH_DISTANCE>(nodes, merge, insert_index, chunk)
        .unwrap_or_else(|| merge_pass_serial::<SEARCH_DISTANCE>(nodes, merge, insert_index))
}

/// [`merge_pass`] on one thread.
fn merge_pass_serial<const SEARCH_DISTANCE: usize>(
    nodes: &mut [Bvh2Node],
    merge: &[i8],
    insert_index: &mut usize,
) -> usize {
    // obvhs writes the next pass's clusters to a second array; here they are compacted
    // into the same one (cluster `next_idx` is written only once clusters up to
    // `index >= next_idx` are read), with the earlier cluster of each pair held back in
    // a ring. The result is obvhs's, node for node, without a second array of clusters.
    const { assert!(SEARCH_DISTANCE < RING) };
    let mut held = [Bvh2Node::default(); RING];
    let count = merge.len();
    let mut next_idx = 0;
    for index in 0..count {
        match step(merge, index) {
            Step::Keep => {
                nodes[next_idx] = nodes[index];
                next_idx += 1;
            }
            Step::Hold => held[index % RING] = nodes[index],
            Step::Pair(best) => {
                let left = nodes[index];
                let right = held[best % RING];
                *insert_index -= 2;
                // Past the unread clusters and the compacted ones (see above).
                debug_assert!(*insert_index >= count || index + 1 == count);
                debug_assert!(*insert_index > next_idx);
                nodes[*insert_index] = left;
                nodes[*insert_index + 1] = right;
                nodes[next_idx] =
                    Bvh2Node::new(left.aabb().union(right.aabb()), 0, *insert_index as u32);
                next_idx += 1;
            }
        }
    }
    next_idx
}

/// [`merge_pass_serial`] in chunks of `chunk` clusters, in parallel: a pair belongs to
/// the chunk of its later cluster, which finds the earlier one (at most
/// `SEARCH_DISTANCE` back, maybe in the chunk before) in its own ring or in a copy of the
/// clusters before it taken before the pass. A count of each chunk's pairs tells where
/// its children go (the one-thread pass's places), and each chunk compacts its clusters
/// at its own front, moved down in order afterwards. The merges and node indices are the
/// one-thread pass's. `None`, with nothing changed, for a pass that pairs every cluster
/// (its last children would land on the last cluster, which the one-thread pass reads
/// first): that one is left to [`merge_pass_serial`].
fn merge_pass_chunked<const SEARCH_DISTANCE: usize>(
    nodes: &mut [Bvh2Node],
    merge: &[i8],
    insert_index: &mut usize,
    chunk: usize,
) -> Option<usize> {
    const { assert!(SEARCH_DISTANCE < RING) };
    let count = merge.len();
    let chunks = count.div_ceil(chunk);
    let range = |c: usize| c * chunk..((c + 1) * chunk).min(count);
    let pairs: Vec<usize> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            range(c)
                .filter(|&i| matches!(step(merge, i), Step::Pair(_)))
                .count()
        })
        .collect();
    let top = *insert_index;
    let bottom = top - 2 * pairs.iter().sum::<usize>();
    if bottom < count {
        return None;
    }
    // The `SEARCH_DISTANCE` clusters before each chunk's first (where they exist).
    let before: Vec<[Bvh2Node; SEARCH_DISTANCE]> = (0..chunks)
        .map(|c| {
            let start = c * chunk;
            std::array::from_fn(|k| {
                (start + k)
                    .checked_sub(SEARCH_DISTANCE)
                    .map_or_else(Bvh2Node::default, |i| nodes[i])
            })
        })
        .collect();
    // Each chunk's clusters, and its pairs' children, the first chunk's highest.
    let (front, rest) = nodes.split_at_mut(count);
    let mut back = &mut rest[bottom - count..top - count];
    let mut jobs = Vec::with_capacity(chunks);
    for (c, clusters) in front.chunks_mut(chunk).enumerate() {
        let taken = mem::take(&mut back);
        let (below, children) = taken.split_at_mut(taken.len() - 2 * pairs[c]);
        back = below;
        jobs.push((c, clusters, children, bottom + back.len()));
    }
    let kept: Vec<usize> = jobs
        .into_par_iter()
        .map(|(c, clusters, children, base)| {
            let start = c * chunk;
            let mut held = [Bvh2Node::default(); RING];
            let (mut next, mut at) = (0, children.len());
            for local in 0..clusters.len() {
                let index = start + local;
                match step(merge, index) {
                    Step::Keep => {
                        clusters[next] = clusters[local];
                        next += 1;
                    }
                    Step::Hold => held[index % RING] = clusters[local],
                    Step::Pair(best) => {
                        let left = clusters[local];
                        let right = if best >= start {
                            held[best % RING]
                        } else {
                            before[c][best + SEARCH_DISTANCE - start]
                        };
                        at -= 2;
                        children[at] = left;
                        children[at + 1] = right;
                        let parent = left.aabb().union(right.aabb());
                        clusters[next] = Bvh2Node::new(parent, 0, (base + at) as u32);
                        next += 1;
                    }
                }
            }
            debug_assert_eq!(at, 0);
            next
        })
        .collect();
    let mut next_idx = 0;
    for (c, kept) in kept.into_iter().enumerate() {
        let start = c * chunk;
        nodes.copy_within(start..start + kept, next_idx);
        next_idx += kept;
    }
    *insert_index = bottom;
    Some(next_idx)
}

/// obvhs's `SearchCache` (ploc/mod.rs:560-650): pair costs computed looking forwards,
/// read back when the later cluster looks backwards.
#[derive(Clone, Copy)]
struct SearchCache<const SEARCH_DISTANCE: usize>([[f32; SEARCH_DISTANCE]; SEARCH_DISTANCE]);

impl<const SEARCH_DISTANCE: usize> Default for SearchCache<SEARCH_DISTANCE> {
    fn default() -> Self {
        SearchCache([[0.0; SEARCH_DISTANCE]; SEARCH_DISTANCE])
    }
}

// The indices address the cache as well as the nodes: obvhs's loops, kept as written.
#[allow(clippy::needless_range_loop)]
impl<const SEARCH_DISTANCE: usize> SearchCache<SEARCH_DISTANCE> {
    #[inline]
    fn back(&self, index: usize, other: usize) -> f32 {
        self.0[other % SEARCH_DISTANCE][index % SEARCH_DISTANCE]
    }

    #[inline]
    fn front(&mut self, index: usize, other: usize) -> &mut f32 {
        &mut self.0[index % SEARCH_DISTANCE][other % SEARCH_DISTANCE]
    }

    fn find_best_node_parallel(&mut self, index: usize, i: usize, nodes: &[Bvh2Node]) -> i8 {
        let mut best_node = index;
        let mut best_cost = f32::INFINITY;
        let begin = index - SEARCH_DISTANCE.min(index);
        let end = (index + SEARCH_DISTANCE + 1).min(nodes.len());
        let our_aabb = nodes[index].aabb();
        for other in begin..index {
            // The first SEARCH_DISTANCE slots of a chunk's cache are not filled yet.
            let area = if i <= SEARCH_DISTANCE {
                our_aabb.union(nodes[other].aabb()).half_area()
            } else {
                self.back(index, other)
            };
            if area <= best_cost {
                best_node = other;
                best_cost = area;
            }
        }
        for other in (index + 1)..end {
            let cost = our_aabb.union(nodes[other].aabb()).half_area();
            *self.front(index, other) = cost;
            if cost <= best_cost {
                best_node = other;
                best_cost = cost;
            }
        }
        (best_node as i64 - index as i64) as i8
    }

    fn find_best_node(&mut self, index: usize, nodes: &[Bvh2Node]) -> i8 {
        let mut best_node = index;
        let mut best_cost = f32::INFINITY;
        let begin = index - SEARCH_DISTANCE.min(index);
        let end = (index + SEARCH_DISTANCE + 1).min(nodes.len());
        for other in begin..index {
            let area = self.back(index, other);
            if area <= best_cost {
                best_node = other;
                best_cost = area;
            }
        }
        let our_aabb = nodes[index].aabb();
        for other in (index + 1)..end {
            let cost = our_aabb.union(nodes[other].aabb()).half_area();
            *self.front(index, other) = cost;
            if cost <= best_cost {
                best_node = other;
                best_cost = cost;
            }
        }
        (best_node as i64 - index as i64) as i8
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;
    use std::mem;
    use std::time::Instant;

    /// A point with coordinates drawn from `[0, scale)`.
    fn point(rng: &mut fastrand::Rng, scale: f32) -> Vec3A {
        Vec3A::new(rng.f32(), rng.f32(), rng.f32()) * scale
    }

    fn triangle_box(a: Vec3A, b: Vec3A, c: Vec3A) -> Aabb {
        Aabb::from_points(&[a, b, c])
    }

    /// Random small triangles in a cube, random boxes of mixed sizes, and a tessellated
    /// sphere (shared edges, many equal-sized neighbours): the inputs obvhs is made for.
    fn ordinary_inputs() -> Vec<Vec<Aabb>> {
        let mut rng = fastrand::Rng::with_seed(0x9e37_79b9_7f4a_7c15);
        let mut out = Vec::new();
        for n in [2, 3, 17, 200, 3_000, 40_000] {
            out.push(
                (0..n)
                    .map(|_| {
                        let a = point(&mut rng, 10.0);
                        triangle_box(a, a + point(&mut rng, 0.3), a + point(&mut rng, 0.3))
                    })
                    .collect(),
            );
        }
        out.push(
            (0..5_000)
                .map(|_| {
                    let a = point(&mut rng, 100.0);
                    let size = rng.f32().powi(4) * 20.0;
                    Aabb::new(a, a + point(&mut rng, size))
                })
                .collect(),
        );
        let (rings, segments) = (60, 120);
        let at = |i: usize, j: usize| {
            let (t, p) = (
                std::f32::consts::PI * i as f32 / rings as f32,
                std::f32::consts::TAU * j as f32 / segments as f32,
            );
            Vec3A::new(t.sin() * p.cos(), t.cos(), t.sin() * p.sin())
        };
        let mut sphere = Vec::new();
        for i in 0..rings {
            for j in 0..segments {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                sphere.push(triangle_box(a, b, c));
                sphere.push(triangle_box(a, c, d));
            }
        }
        out.push(sphere);
        out
    }

    /// The four- and eight-wide trees of every input (ordinary ones, coincident boxes,
    /// one to five boxes): each primitive in exactly one leaf block, every child box
    /// holding the boxes of all the primitives below it, two to `W` children per node
    /// (one only at a root over at most a block), leaf blocks full but for their last
    /// lanes, and no deeper than the BVH2 it came from.
    #[test]
    fn wide_trees_hold_every_primitive_once_inside_their_boxes() {
        let mut inputs = ordinary_inputs();
        inputs.push(vec![Aabb::new(Vec3A::ZERO, Vec3A::ONE); 5_000]);
        for n in 1..=5 {
            inputs.push(inputs[5][..n].to_vec());
        }
        for aabbs in &inputs {
            check_wide::<4>(aabbs);
            check_wide::<8>(aabbs);
        }
    }

    /// [`wide_trees_hold_every_primitive_once_inside_their_boxes`] for one width.
    fn check_wide<const W: usize>(aabbs: &[Aabb]) {
        {
            let params = BvhBuildParams::medium_build();
            let bvh = build_bvh::<W>(aabbs, params);
            let mut seen = vec![0u32; aabbs.len()];
            let mut blocks_seen = vec![false; bvh.blocks.len()];
            for block in &bvh.blocks {
                let filled = block.iter().take_while(|&&p| p != u32::MAX).count();
                assert!(filled > 0 && block[filled..].iter().all(|&p| p == u32::MAX));
                for &p in &block[..filled] {
                    seen[p as usize] += 1;
                }
            }
            assert!(seen.iter().all(|&k| k == 1), "every primitive once");
            // Each child's box against the primitives below it, walked from the root.
            let mut stack = vec![0u32];
            while let Some(n) = stack.pop() {
                let node = &bvh.nodes[n as usize];
                let children = node.mask.count_ones();
                assert!(
                    node.mask == (1 << children) - 1,
                    "children in the low lanes"
                );
                assert!(
                    (2..=W as u32).contains(&children) || (n == 0 && aabbs.len() <= LEAF_SIZE),
                    "{children} children"
                );
                for lane in 0..children as usize {
                    let lo = Vec3A::new(node.lo[0][lane], node.lo[1][lane], node.lo[2][lane]);
                    let hi = Vec3A::new(node.hi[0][lane], node.hi[1][lane], node.hi[2][lane]);
                    let mut below: Vec<u32> = Vec::new();
                    let mut todo = vec![node.child[lane]];
                    while let Some(c) = todo.pop() {
                        if c & (1 << 31) == 0 {
                            let inner = &bvh.nodes[c as usize];
                            todo.extend(&inner.child[..inner.mask.count_ones() as usize]);
                        } else {
                            let (first, count) = Bvh::<W>::leaf_range(c);
                            for b in first..first + count {
                                if c == node.child[lane] {
                                    assert!(!mem::replace(&mut blocks_seen[b as usize], true));
                                }
                                below.extend(
                                    bvh.blocks[b as usize].iter().filter(|&&p| p != u32::MAX),
                                );
                            }
                        }
                    }
                    for &p in &below {
                        let b = aabbs[p as usize];
                        assert!(b.min.cmpge(lo).all() && b.max.cmple(hi).all(), "box {p}");
                    }
                    if node.child[lane] & (1 << 31) == 0 {
                        stack.push(node.child[lane]);
                    }
                }
            }
            assert!(blocks_seen.iter().all(|&b| b), "every block in one leaf");
            let bvh2 = bvh2(aabbs, &params, false).unwrap();
            assert!(bvh.depth() <= bvh2_depth(&bvh2), "{} levels", bvh.depth());
        }
    }

    /// On ordinary inputs the BVH2 is obvhs's, node for node: the pairing pass never
    /// triggers and the PLOC is the same.
    #[test]
    fn ordinary_inputs_get_obvhs_s_tree() {
        for aabbs in ordinary_inputs() {
            for params in [
                BvhBuildParams::very_fast_build(),
                BvhBuildParams::fast_build(),
                BvhBuildParams::medium_build(),
            ] {
                same_as_obvhs(&aabbs, &params);
            }
        }
    }

    /// No boxes build an empty tree; one box a lone leaf, as obvhs builds it.
    #[test]
    fn no_boxes_or_one_build_the_smallest_trees() {
        let params = BvhBuildParams::fast_build();
        let empty = build_bvh::<8>(&[], params);
        assert!(empty.nodes.is_empty() && empty.blocks.is_empty());
        let (bvh2, degenerate) = ploc_with(&[], &params, false);
        assert!(bvh2.nodes.is_empty() && bvh2.primitive_indices.is_empty() && !degenerate);
        let one = [Aabb::new(Vec3A::ZERO, Vec3A::ONE)];
        let (bvh2, _) = ploc_with(&one, &params, false);
        assert_eq!((bvh2.nodes.len(), bvh2.primitive_indices.len()), (1, 1));
        same_as_obvhs(&one, &params);
    }

    /// So is a build large enough for parallel merge passes ([`PARALLEL_MERGE`]) and
    /// for the parallel bounds, leaves and placeholders (over 100,000 boxes), on two
    /// threads: a mesh's parameters over 150,000 small triangles.
    #[test]
    fn large_builds_on_two_threads_get_obvhs_s_tree() {
        let mut rng = fastrand::Rng::with_seed(0x51_7cc1_b727_220a);
        let aabbs: Vec<Aabb> = (0..150_000)
            .map(|_| {
                let a = point(&mut rng, 100.0);
                triangle_box(a, a + point(&mut rng, 1.0), a + point(&mut rng, 1.0))
            })
            .collect();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| same_as_obvhs(&aabbs, &BvhBuildParams::fast_build()));
    }

    /// Asserts that our BVH2 over `aabbs` is obvhs's PLOC and reinsertion, node for node.
    fn same_as_obvhs(aabbs: &[Aabb], params: &BvhBuildParams) {
        let ours = bvh2(aabbs, params, false).unwrap();
        let mut theirs = obvhs::ploc::PlocBuilder::with_capacity(aabbs.len()).build(
            params.ploc_search_distance,
            aabbs,
            (0..aabbs.len() as u32).collect::<Vec<_>>(),
            params.sort_precision,
            params.search_depth_threshold,
        );
        ReinsertionOptimizer::default().run(&mut theirs, params.reinsertion_batch_ratio, None);
        assert!(
            ours.primitive_indices == theirs.primitive_indices,
            "{} boxes",
            aabbs.len()
        );
        let nodes = |b: &Bvh2| -> Vec<(Aabb, u32, u32)> {
            b.nodes
                .iter()
                .map(|n| (*n.aabb(), n.prim_count, n.first_index))
                .collect()
        };
        assert!(nodes(&ours) == nodes(&theirs), "{} boxes", aabbs.len());
    }

    /// Merge passes in parallel chunks give the one-thread pass's nodes, bit for bit,
    /// whatever the chunk size (one cluster, shorter than the search distance, longer),
    /// over every pass of a build: random boxes and the ordinary inputs, each in the
    /// order given (pairs across chunk edges at every distance), at every search
    /// distance PLOC offers; only passes that pair every cluster are left to the
    /// one-thread code.
    #[test]
    fn chunked_merge_passes_are_the_one_thread_pass() {
        fn run<const SD: usize>(aabbs: &[Aabb], shallow: bool) {
            let n = aabbs.len();
            let mut nodes = vec![Bvh2Node::default(); 2 * n - 1];
            for (i, aabb) in aabbs.iter().enumerate() {
                nodes[i] = Bvh2Node::new(*aabb, 1, i as u32);
            }
            let (mut count, mut insert) = (n, 2 * n - 1);
            let mut merge = vec![0i8; n];
            let mut cache = vec![SearchCache::<SD>::default(); 8];
            let bits = |nodes: &[Bvh2Node]| -> Vec<[u32; 8]> {
                let b = |v: Vec3A| v.to_array().map(f32::to_bits);
                nodes
                    .iter()
                    .map(|n| {
                        let (lo, hi) = (b(n.aabb().min), b(n.aabb().max));
                        [
                            lo[0],
                            lo[1],
                            lo[2],
                            hi[0],
                            hi[1],
                            hi[2],
                            n.prim_count,
                            n.first_index,
                        ]
                    })
                    .collect()
            };
            // The one-thread build, and one in chunks of each size: after every pass the
            // clusters and the children written so far are the same, and so is the
            // finished tree (stale nodes in between are overwritten by later passes).
            let sizes = [1, 2, SD.max(2) - 1, SD + 1, 97, 1000];
            let mut ours = vec![(nodes.clone(), insert); sizes.len()];
            let mut chunked_passes = 0;
            while count > 1 {
                find_merges::<SD>(&nodes[..count], &mut merge[..count], &mut cache, 2, shallow);
                let kept = merge_pass_serial::<SD>(&mut nodes, &merge[..count], &mut insert);
                for ((ours, ours_insert), chunk) in ours.iter_mut().zip(sizes) {
                    let ours_kept =
                        match merge_pass_chunked::<SD>(ours, &merge[..count], ours_insert, chunk) {
                            Some(kept) => {
                                chunked_passes += 1;
                                kept
                            }
                            None => {
                                assert_eq!(2 * kept, count, "left to one thread: all pair");
                                merge_pass_serial::<SD>(ours, &merge[..count], ours_insert)
                            }
                        };
                    assert_eq!((ours_kept, *ours_insert), (kept, insert), "chunk {chunk}");
                    let live = |n: &[Bvh2Node]| [bits(&n[..kept]), bits(&n[insert..])];
                    assert!(live(ours) == live(&nodes), "{n} boxes, chunk {chunk}");
                }
                assert!(kept < count, "a pass merges");
                count = kept;
            }
            for (ours, _) in &ours {
                assert!(bits(ours) == bits(&nodes), "{n} boxes");
            }
            assert!(chunked_passes > 0);
        }
        let mut rng = fastrand::Rng::with_seed(0x2545_f491_4f6c_dd1d);
        let random: Vec<Aabb> = (0..3000)
            .map(|_| {
                let a = point(&mut rng, 100.0);
                Aabb::new(a, a + point(&mut rng, 4.0))
            })
            .collect();
        for aabbs in ordinary_inputs()
            .iter()
            .filter(|a| a.len() >= 200)
            .chain([&random])
        {
            let aabbs = &aabbs[..aabbs.len().min(3000)];
            run::<1>(aabbs, false);
            run::<2>(aabbs, false);
            run::<6>(aabbs, false);
            run::<6>(aabbs, true);
            run::<14>(aabbs, false);
            run::<24>(aabbs, false);
            run::<32>(aabbs, false);
        }
    }

    /// Builds over `aabbs` and checks the result: a build in `secs`, every primitive
    /// once, a PLOC tree of depth within `2 log2 n + 16` (O(log n): once degenerate, a
    /// pass that does not merge a quarter is followed by a pairing pass), a BVH2 after
    /// reinsertion (which may deepen it where the SAH asks) within [`MAX_BVH2_DEPTH`],
    /// four-wide trees no deeper, and the cost a refit to the same bounds reports, to
    /// the bit.
    fn check_build(aabbs: &[Aabb], params: BvhBuildParams, secs: f32) {
        let n = aabbs.len();
        let start = Instant::now();
        let bvh2 = checked_bvh2(aabbs, &params);
        let wide = Bvh4::collapse(&bvh2);
        let single = Bvh4::collapse_single(&bvh2, 3);
        let took = start.elapsed();
        assert!(took.as_secs_f32() < secs, "{n} boxes took {took:?}");
        let eight = Bvh8::collapse(&bvh2);
        // The mesh and top-level builds, which check the depth on the collapsed tree:
        // the same trees.
        same_tree(&build_bvh::<8>(aabbs, params), &eight);
        let (top, _) = build_bvh4_single(aabbs.to_vec(), params, 3, true);
        same_tree(&top, &single);
        assert_eq!(top.prims, single.prims);
        assert_eq!(
            leaf_boxes(&bvh2)
                .iter()
                .map(|b| (b.min, b.max))
                .collect::<Vec<_>>(),
            aabbs.iter().map(|b| (b.min, b.max)).collect::<Vec<_>>(),
        );
        assert_eq!(
            eight.clone().refit(aabbs).to_bits(),
            eight.cost().to_bits(),
            "{n} boxes"
        );
        for bvh in [&wide, &single] {
            assert_eq!(
                bvh.clone().refit(aabbs).to_bits(),
                bvh.cost().to_bits(),
                "{n} boxes"
            );
            let mut seen = vec![false; n];
            let prims = bvh.blocks.iter().flatten().chain(&bvh.prims);
            for &i in prims.filter(|&&i| i != u32::MAX) {
                assert!(!mem::replace(&mut seen[i as usize], true), "{i} twice");
            }
            assert!(seen.iter().all(|&s| s), "a primitive is missing");
        }
        let log2 = (n as f64).log2().ceil() as usize;
        let depth = bvh2_depth(&ploc_with(aabbs, &params, false).0);
        assert!(depth <= 2 * log2 + 16, "{n} boxes: PLOC depth {depth}");
        let depth = bvh2_depth(&bvh2);
        assert!(depth <= MAX_BVH2_DEPTH, "{n} boxes: BVH2 depth {depth}");
        assert!(wide.depth() <= depth && single.depth() <= depth);
    }

    /// Identical boxes (coincident spheres, a repeated face): obvhs's PLOC merges one
    /// pair per pass (quadratic, a chain of depth n); here O(log n) deep, quickly.
    #[test]
    fn coincident_boxes_build_a_shallow_tree_quickly() {
        let b = Aabb::new(Vec3A::splat(-1.0), Vec3A::splat(1.0));
        check_build(&vec![b; 100_000], BvhBuildParams::very_fast_build(), 2.0);
        check_build(&vec![b; 300_000], BvhBuildParams::medium_build(), 4.0);
        // An ordinary scene with a clump of coincident copies in it.
        let mut rng = fastrand::Rng::with_seed(3);
        let mut mixed: Vec<Aabb> = (0..50_000)
            .map(|_| {
                let a = point(&mut rng, 100.0);
                Aabb::new(a, a + point(&mut rng, 1.0))
            })
            .collect();
        mixed.extend(std::iter::repeat_n(b, 50_000));
        for params in [
            BvhBuildParams::very_fast_build(),
            BvhBuildParams::medium_build(),
        ] {
            check_build(&mixed, params, 2.0);
        }
    }

    /// Runs where the pair cost falls monotonically, so each cluster's best neighbour is
    /// on the same side and few agree: boxes nested around a common corner (the
    /// triangles of a fan), and geometrically spaced boxes along a line.
    #[test]
    fn chains_of_nested_or_spaced_boxes_build_shallow_trees_quickly() {
        let n = 50_000;
        let fan: Vec<Aabb> = (0..n)
            .map(|i| {
                let angle = |k: usize| std::f32::consts::TAU * k as f32 / (n + 2) as f32;
                let p = |k: usize| Vec3A::new(angle(k).cos(), angle(k).sin(), 0.0);
                triangle_box(p(0), p(i + 1), p(i + 2))
            })
            .collect();
        let spaced: Vec<Aabb> = (0..4_000)
            .map(|i| {
                let x = 1.02f32.powi(i - 2_000);
                Aabb::new(Vec3A::new(x, 0.0, 0.0), Vec3A::new(x * 1.001, 1.0, 1.0))
            })
            .collect();
        // Triangles sharing a corner, each 1.0001 times the last (sizes 1e-6 to 1e6):
        // every box contains the ones before it, so reinsertion could not prune (found
        // in review: 600,000 of them took 19 s).
        let nested: Vec<Aabb> = (0..300_000)
            .map(|i| {
                let s = 1e-6 * 1e12f32.powf(i as f32 / 299_999.0);
                triangle_box(
                    Vec3A::ZERO,
                    Vec3A::new(s, 0.0, 0.0),
                    Vec3A::new(0.0, s, 0.0),
                )
            })
            .collect();
        for aabbs in [fan, spaced, nested] {
            for params in [
                BvhBuildParams::very_fast_build(),
                BvhBuildParams::medium_build(),
            ] {
                check_build(&aabbs, params, 2.0);
            }
        }
    }

    fn same_tree<const W: usize>(a: &Bvh<W>, b: &Bvh<W>) {
        assert_eq!(format!("{:?}", a.nodes), format!("{:?}", b.nodes));
        assert_eq!((&a.blocks, a.levels()), (&b.blocks, b.levels()));
    }

    /// Boxes along x and their BVH2 as a chain `depth` deep: each inner node a leaf
    /// beside the rest (the shape reinsertion could leave on hostile input).
    fn chain(depth: usize) -> (Vec<Aabb>, Bvh2) {
        let n = depth;
        let aabbs: Vec<Aabb> = (0..n)
            .map(|i| {
                let x = i as f32;
                Aabb::new(Vec3A::new(x, 0.0, 0.0), Vec3A::new(x + 1.0, 1.0, 1.0))
            })
            .collect();
        let mut nodes = Vec::new();
        for k in 0..n - 1 {
            // Node 2k: the leaf of box k (2k + 1) and the rest of the chain (2k + 2).
            let rest = Aabb::new(aabbs[k].min, aabbs[n - 1].max);
            nodes.push(Bvh2Node::new(rest, 0, 2 * k as u32 + 1));
            nodes.push(Bvh2Node::new(aabbs[k], 1, k as u32));
        }
        nodes.push(Bvh2Node::new(aabbs[n - 1], 1, n as u32 - 1));
        let bvh2 = Bvh2 {
            nodes,
            primitive_indices: (0..n as u32).collect(),
            max_depth: depth + 1,
            ..Bvh2::default()
        };
        assert_eq!(bvh2_depth(&bvh2), depth);
        (aabbs, bvh2)
    }

    /// A spine `spine` nodes deep, each with a side subtree of six primitives (two
    /// leaves of three) whose box is larger than the rest of the spine's, and a last
    /// leaf: the collapse opens each side subtree before going down the spine, so its
    /// levels are several times fewer than the BVH2's over seven, and the bound from
    /// them over-counts the depth (spine + 2).
    fn comb(spine: usize) -> (Vec<Aabb>, Bvh2) {
        let cube =
            |x0: f32, x1: f32, h: f32| Aabb::new(Vec3A::new(x0, 0.0, 0.0), Vec3A::new(x1, h, h));
        let mut aabbs = Vec::new();
        let mut leaf = |b: Aabb, n: u32| {
            let node = Bvh2Node::new(b, n, aabbs.len() as u32);
            aabbs.extend(std::iter::repeat_n(b, n as usize));
            node
        };
        // Spine node k at `at`; its children (side k, spine node k + 1) at `side` and
        // `side + 1`, the side's two leaves after them. Side k spans x in [k, k + 1] and
        // is (spine - k)² high; the rest of the spine, (spine - k - 1)² high and
        // spine - k long, has the smaller area.
        let mut nodes = vec![Bvh2Node::default()];
        let mut at = 0;
        for k in 0..spine {
            let (x, h) = (k as f32, ((spine - k) as f32).powi(2));
            let side = nodes.len();
            nodes[at] = Bvh2Node::new(Aabb::empty(), 0, side as u32);
            nodes.push(Bvh2Node::new(Aabb::empty(), 0, side as u32 + 2));
            nodes.push(Bvh2Node::default());
            nodes.push(leaf(cube(x, x + 0.5, h), 3));
            nodes.push(leaf(cube(x + 0.5, x + 1.0, h), 3));
            at = side + 1;
        }
        nodes[at] = leaf(cube(spine as f32, spine as f32 + 1.0, 1.0), 1);
        // Inner boxes from their children, which come after them.
        for i in (0..nodes.len()).rev() {
            if !nodes[i].is_leaf() {
                let c = nodes[i].first_index as usize;
                nodes[i].aabb = nodes[c].aabb.union(&nodes[c + 1].aabb);
            }
        }
        let n = aabbs.len();
        let bvh2 = Bvh2 {
            nodes,
            primitive_indices: (0..n as u32).collect(),
            max_depth: spine + 3,
            ..Bvh2::default()
        };
        assert_eq!(bvh2_depth(&bvh2), spine + 2);
        (aabbs, bvh2)
    }

    /// A BVH2 deeper than MAX_BVH2_DEPTH is collapsed from the balanced pairing tree
    /// instead; one within it is collapsed as it is. A chain's collapse takes seven of
    /// its levels a node (the most the bound allows), so the deepest chain allowed is
    /// just inside the bound that spares the walk, and one level more just outside.
    #[test]
    fn trees_too_deep_are_collapsed_balanced() {
        let params = BvhBuildParams::fast_build();
        let bound = depth_bound::<8>;
        for depth in [MAX_BVH2_DEPTH + 1, 400] {
            let (aabbs, deep) = chain(depth);
            assert!(bound(&Bvh8::collapse(&deep)) > MAX_BVH2_DEPTH);
            let balanced = ploc_reinserted(&aabbs, &params, true);
            let got = collapse_shallow(
                deep.clone(),
                &params,
                |_| Cow::Borrowed(&aabbs),
                Bvh8::collapse,
            );
            same_tree(&got, &Bvh8::collapse(&balanced));
            assert!(got.levels() <= 4, "{} levels", got.levels());
            // The top level's, from the leaves' boxes.
            let single = |b: &Bvh2| Bvh4::collapse_single(b, 3);
            let got = collapse_shallow(deep, &params, |b| Cow::Owned(leaf_boxes(b)), single);
            same_tree(&got, &single(&balanced));
            assert_eq!(got.prims, single(&balanced).prims);
        }
        // Within the depth, though the bound from the levels says it may not be: the
        // walk measures it, and the tree is kept.
        let (aabbs, comb) = comb(MAX_BVH2_DEPTH - 2);
        let as_is = Bvh8::collapse(&comb);
        assert!(bound(&as_is) > MAX_BVH2_DEPTH, "{} levels", as_is.levels());
        let got = collapse_shallow(comb, &params, |_| Cow::Borrowed(&aabbs), Bvh8::collapse);
        same_tree(&got, &as_is);
        for depth in [40, MAX_BVH2_DEPTH] {
            let (aabbs, shallow) = chain(depth);
            let as_is = Bvh8::collapse(&shallow);
            assert!(bound(&as_is) <= MAX_BVH2_DEPTH);
            let got = collapse_shallow(shallow, &params, |_| Cow::Borrowed(&aabbs), Bvh8::collapse);
            same_tree(&got, &as_is);
        }
    }

    /// The last resort: pairing alone gives a balanced binary tree over the Morton order.
    #[test]
    fn pairing_alone_is_balanced() {
        let mut rng = fastrand::Rng::with_seed(7);
        for n in [1, 2, 5, 1_000, 4_097] {
            let aabbs: Vec<Aabb> = (0..n)
                .map(|_| {
                    let a = point(&mut rng, 1.0);
                    Aabb::new(a, a + point(&mut rng, 0.1))
                })
                .collect();
            let (bvh, _) = ploc::<14>(&aabbs, &BvhBuildParams::medium_build(), true);
            let balanced = (n as f64).log2().ceil() as usize + 1;
            assert_eq!(bvh2_depth(&bvh), balanced, "{n} boxes");
            bvh.validate(&aabbs, false, false);
        }
    }
}
