//! A `W`-wide BVH laid out for the CPU (Embree's BVH4 and BVH8, tinybvh's `BVH4_CPU` and
//! `BVH8_CPU`): each node holds its `W` children's boxes as plain floats in SoA form, one
//! SIMD lane per child, so one ray tests all its children with a few SIMD operations and
//! no decoding (obvhs's CWBVH quantises its eight child boxes to bytes, which suits GPUs,
//! and each visit decodes them). Four-wide trees ([`Bvh4`]) serve the top level, in SSE
//! lanes; eight-wide ones ([`Bvh8`]) serve meshes, in AVX2 lanes or two SSE registers
//! ([`Pair`]), which visit the same nodes in the same order. Leaves are either blocks of
//! up to [`LEAF_SIZE`] primitives that the caller tests together, one primitive per lane
//! (a mesh's `Tri4`), or single primitives in their own lanes (the top level's
//! instances; subtrees of up to three folded into one leaf on request).
//!
//! The tree is collapsed from the BVH2 that PLOC and reinsertion build
//! ([`super::build_bvh`]): each node starts from its BVH2 node's two children and opens
//! the one of largest surface area until it has `W`; a subtree of at most `LEAF_SIZE`
//! primitives becomes a leaf of blocks, and with single primitives only the BVH2's
//! leaves do (or the subtrees folded). Nodes are stored parent first, a node's inner
//! children next to each other; large trees collapse their lower subtrees in parallel
//! into exactly that layout.
//!
//! Nearest-hit traversal is ordered (nearest child first, the others pushed farthest
//! first with their entry distances, so a popped node beyond the current hit is skipped);
//! any-hit traversal pushes children unsorted. The slab test is conservative: the exit
//! distance is widened by `(1 + 2γ₃)` (Ize, "Robust BVH Ray Traversal", JCGT 2013), so a
//! primitive on a box's face is never culled by rounding. The stack holds
//! [`SHALLOW_STACK`] entries for four-wide trees of at most [`SHALLOW_LEVELS`] levels and
//! [`STACK`] beyond ([`SHALLOW_STACK8`] and [`STACK8`] for eight-wide ones), and spills
//! to the heap past that (which a tree of sane depth never needs), so no entry is ever
//! dropped.

use glam::{Vec3A, Vec4};

use crate::simd::Pair;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::node::Bvh2Node;

use crate::math::RayPacket;
use crate::simd::Wide;

/// The most primitives a leaf holds: one block, a lane each.
pub const LEAF_SIZE: usize = 4;

/// A child code with this bit set is a leaf: its block range is packed below.
const LEAF: u32 = 1 << 31;
/// Bits of a leaf code below the block count (less one).
const COUNT_SHIFT: u32 = 27;
/// The largest first block a leaf code can name.
const MAX_BLOCK: u32 = (1 << COUNT_SHIFT) - 1;

/// Entries of the fixed traversal stack: a four-wide node pushes at most three, so 64
/// entries hold 21 levels of pending siblings; an eight-wide one seven, so 96 hold 13.
const STACK: usize = 64;
const STACK8: usize = 96;

/// `1 + 2γ₃` rounded up: the slab test's exit distances carry at most three roundings
/// (Ize 2013; γₙ = nε / (1 − nε), ε = 2⁻²⁴).
const ROBUST: f32 = 1.000_000_4;

/// `W` children's boxes in SIMD lanes and what each child is.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct Node<const W: usize> {
    /// Lower corners: x, y and z, one lane per child.
    pub lo: [[f32; W]; 3],
    /// Upper corners, likewise.
    pub hi: [[f32; W]; 3],
    /// Per child: an inner node's index, or a leaf's packed block range
    /// ([`Bvh::leaf_range`]).
    pub child: [u32; W],
    /// Bit k set for the children that exist (a node has two to `W`; the root of a
    /// one-primitive tree has one).
    pub mask: u32,
}

/// A node of four children (two cache lines).
pub type Node4 = Node<4>;
/// A node of eight children (four cache lines).
pub type Node8 = Node<8>;

impl<const W: usize> Node<W> {
    const EMPTY: Node<W> = Node {
        lo: [[0.0; W]; 3],
        hi: [[0.0; W]; 3],
        child: [u32::MAX; W],
        mask: 0,
    };

    /// The box of child `lane`.
    #[inline]
    pub fn child_aabb(&self, lane: usize) -> Aabb {
        Aabb::new(
            Vec3A::new(self.lo[0][lane], self.lo[1][lane], self.lo[2][lane]),
            Vec3A::new(self.hi[0][lane], self.hi[1][lane], self.hi[2][lane]),
        )
    }

    /// The union of the children's boxes.
    fn union(&self) -> Aabb {
        let mut b = Aabb::empty();
        for lane in 0..W {
            if self.mask & (1 << lane) != 0 {
                b = b.union(&self.child_aabb(lane));
            }
        }
        b
    }

    fn set(&mut self, lane: usize, b: &Aabb, child: u32) {
        for axis in 0..3 {
            self.lo[axis][lane] = b.min[axis];
            self.hi[axis][lane] = b.max[axis];
        }
        self.child[lane] = child;
        self.mask |= 1 << lane;
    }
}

/// A `W`-wide BVH over primitives `0..n`. Its leaves are either blocks of up to
/// [`LEAF_SIZE`] primitives ([`Bvh::collapse`], for a mesh's triangles: a leaf code
/// names a run of `blocks`) or single primitives, each in its own child lane with its
/// own box, but for the subtrees folded into one leaf ([`Bvh::collapse_single`], for the
/// top level's instances, which cost too much to test without their boxes: a leaf code
/// names a run of `prims`).
#[derive(Clone, Debug)]
pub struct Bvh<const W: usize> {
    /// Nodes, the root first (none for no primitives); a node's children come after it,
    /// its inner children next to each other.
    pub nodes: Vec<Node<W>>,
    /// Leaf blocks in traversal order: each block's primitives, `u32::MAX` in the lanes
    /// it leaves empty. Every primitive is in exactly one block. Empty for a tree made
    /// by [`Bvh::collapse_single`].
    pub blocks: Vec<[u32; LEAF_SIZE]>,
    /// For a tree made by [`Bvh::collapse_single`], the primitives in leaf order (each
    /// once); empty for a tree of blocks.
    pub prims: Vec<u32>,
    /// Bounds of all primitives.
    pub bounds: Aabb,
    /// Levels of nodes (as [`Bvh::depth`] counts them), which size the traversal stack.
    levels: u32,
}

/// A four-wide BVH: the top level's, over instances.
pub type Bvh4 = Bvh<4>;
/// An eight-wide BVH: a mesh's, over its triangle blocks (a third fewer levels than
/// four-wide, so a third fewer dependent cache misses for rays that leave the cache).
pub type Bvh8 = Bvh<8>;

impl<const W: usize> Default for Bvh<W> {
    fn default() -> Bvh<W> {
        Bvh {
            nodes: Vec::new(),
            blocks: Vec::new(),
            prims: Vec::new(),
            bounds: Aabb::empty(),
            levels: 0,
        }
    }
}

/// The surface-area cost of a primitive test, against 1 for entering a node: the weight
/// [`Bvh::cost`] gives each primitive of a leaf (obvhs's conversion cost's).
pub const PRIM_COST: f32 = 0.3;

/// Trees of at most this many levels traverse on a stack of [`SHALLOW_STACK`] entries
/// (three pending siblings a level), which is cheaper to set up than [`STACK`]'s (a
/// frame's top level over a few instances is walked several times a sample).
const SHALLOW_LEVELS: u32 = 5;
const SHALLOW_STACK: usize = 16;
const SHALLOW_STACK8: usize = 36;

/// The traversal stack: `fixed[..sp]` on top of `spill` (used only when `fixed` is
/// full), entries `(child code, entry distance)` (and for packets the lanes that reach
/// the child).
struct Stack<const N: usize, E = (u32, f32)> {
    fixed: [E; N],
    sp: usize,
    spill: Vec<E>,
}

impl<const N: usize, E: Copy + Default> Stack<N, E> {
    #[inline(always)]
    fn new() -> Stack<N, E> {
        Stack {
            fixed: [E::default(); N],
            sp: 0,
            spill: Vec::new(),
        }
    }

    #[inline(always)]
    fn push(&mut self, entry: E) {
        // `>=`, not `==`: then the store below needs no bounds check.
        if self.sp >= N {
            self.spill.extend_from_slice(&self.fixed);
            self.sp = 0;
        }
        self.fixed[self.sp] = entry;
        self.sp += 1;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<E> {
        if self.sp > 0 {
            self.sp -= 1;
            Some(self.fixed[self.sp])
        } else {
            self.spill.pop()
        }
    }
}

impl<const W: usize> Bvh<W> {
    /// The `W`-wide form of `bvh2` with leaves of blocks: each subtree of at most
    /// [`LEAF_SIZE`] primitives becomes one block (any BVH2: its leaves may hold several
    /// primitives, up to `16 · LEAF_SIZE` each).
    pub fn collapse(bvh2: &Bvh2) -> Bvh<W> {
        Self::collapse_as(bvh2, bvh2.primitive_indices.len() >= PARALLEL_PRIMS)
    }

    /// [`Bvh::collapse`], in parallel or on one thread.
    fn collapse_as(bvh2: &Bvh2, parallel: bool) -> Bvh<W> {
        if bvh2.nodes.is_empty() {
            return Bvh::default();
        }
        let nodes2 = &bvh2.nodes;
        let is_leaf =
            |n: u32| nodes2[n as usize].is_leaf() || at_most(nodes2, n, LEAF_SIZE as u32).is_some();
        let mut out = Bvh {
            blocks: Vec::with_capacity(nodes2.len() / 4 + 1),
            ..Bvh::default()
        };
        // A part's room: about twice its share of the nodes and blocks (PLOC's trees
        // over triangles have about 0.1 nodes and 0.3 blocks a primitive).
        let room = |share: usize| Bvh {
            nodes: Vec::with_capacity(share / 4),
            blocks: Vec::with_capacity(share / 2),
            ..Bvh::default()
        };
        out.collapse_into(bvh2, parallel, room, is_leaf, |_| false, Bvh::leaf);
        out
    }

    /// The `W`-wide form of `bvh2` with leaves of single primitives, each in its own
    /// lane with its own box, except that a subtree of at most `fold` primitives that
    /// its parent does not open becomes one leaf (`fold` ≤ 3; 1 folds nothing). Folding
    /// removes the nodes that would hold only two or three leaves, a third of them: it
    /// trades the boxes of up to three primitives for testing them all.
    ///
    /// It runs on one thread: collapsed in parallel, a million instances' tree built
    /// 20 ms sooner (of 250–350) but its parts, allocated on the workers' heaps, raised
    /// the frame's peak memory by 2–6 MiB, and the million-instance bench sits just under
    /// its 400 MiB budget.
    pub fn collapse_single(bvh2: &Bvh2, fold: usize) -> Bvh<W> {
        Self::collapse_single_as(bvh2, fold, false)
    }

    /// [`Bvh::collapse_single`], in parallel or on one thread.
    fn collapse_single_as(bvh2: &Bvh2, fold: usize, parallel: bool) -> Bvh<W> {
        if bvh2.nodes.is_empty() {
            return Bvh::default();
        }
        let nodes2 = &bvh2.nodes;
        let fold = fold.clamp(1, 3) as u32;
        let mut out = Bvh {
            prims: Vec::with_capacity(bvh2.primitive_indices.len()),
            ..Bvh::default()
        };
        let is_leaf = |n: u32| nodes2[n as usize].is_leaf();
        // `fold` applies to the children a node keeps, not to the ones it opens.
        let keeps = |n: u32| fold > 1 && at_most(nodes2, n, fold).is_some();
        // A part's room: about twice its share of the nodes (0.47 a primitive with
        // single-primitive leaves) and of the primitives.
        let room = |share: usize| Bvh {
            nodes: Vec::with_capacity(share),
            prims: Vec::with_capacity(2 * share),
            ..Bvh::default()
        };
        out.collapse_into(bvh2, parallel, room, is_leaf, keeps, |out, bvh2, n| {
            let first = out.prims.len() as u32;
            // A BVH2 leaf, or a subtree of at most three primitives: two inner nodes.
            let mut stack = [n; 4];
            let mut sp = 1;
            while sp > 0 {
                sp -= 1;
                let node = &bvh2.nodes[stack[sp] as usize];
                if node.is_leaf() {
                    let range =
                        node.first_index as usize..(node.first_index + node.prim_count) as usize;
                    out.prims.extend_from_slice(&bvh2.primitive_indices[range]);
                } else {
                    stack[sp] = node.first_index + 1;
                    stack[sp + 1] = node.first_index;
                    sp += 2;
                }
            }
            let count = out.prims.len() as u32 - first;
            assert!(
                (1..=16).contains(&count) && first <= MAX_BLOCK,
                "a BVH4 leaf of {count} primitives at {first}"
            );
            LEAF | (count - 1) << COUNT_SHIFT | first
        });
        out
    }

    /// Collapses `bvh2` into `self` (empty): `is_leaf(n)` says whether BVH2 node `n`
    /// becomes a leaf (and is never opened), `folds(n)` whether an inner node that its
    /// parent keeps as a child becomes a leaf, and `leaf(self, bvh2, n)` appends the
    /// primitives under `n` and returns their leaf code. With `parallel`, the subtrees
    /// below the top [`SPLIT_LEVEL`] levels collapse in parallel, each on its own into
    /// `room(share)` (an empty tree with room for a part of `share` primitives, so
    /// that few parts grow their arrays: each growth copies one into fresh pages, two
    /// fifths of a mesh build's page faults), and are spliced in where the one-thread
    /// walk reaches them: the result is that walk's, node for node.
    #[allow(clippy::too_many_arguments)]
    fn collapse_into(
        &mut self,
        bvh2: &Bvh2,
        parallel: bool,
        room: impl Fn(usize) -> Bvh<W> + Sync,
        is_leaf: impl Fn(u32) -> bool + Sync,
        folds: impl Fn(u32) -> bool + Sync,
        leaf: impl Fn(&mut Bvh<W>, &Bvh2, u32) -> u32 + Sync,
    ) {
        // Room for the nodes of PLOC's trees (0.47 n with single-primitive leaves, far
        // fewer with blocks), so that the array is rarely grown; untouched capacity
        // costs no memory.
        self.nodes.reserve(bvh2.primitive_indices.len() / 2 + 1);
        let (is_leaf, folds, leaf) = (&is_leaf, &folds, &leaf);
        if !parallel {
            self.walk(bvh2, 0, None, is_leaf, folds, leaf, &mut |_, _, _, _| {});
            return;
        }
        // The top levels alone, to learn which subtrees they leave, in the order the
        // walk reaches them; those subtrees in parallel; then the top levels again,
        // each subtree spliced in as the walk reaches it.
        let mut deferred = Vec::new();
        Bvh::default().walk(
            bvh2,
            0,
            Some(SPLIT_LEVEL),
            is_leaf,
            folds,
            leaf,
            &mut |_, _, n, _| deferred.push(n),
        );
        use rayon::prelude::*;
        let share = bvh2.primitive_indices.len() / deferred.len().max(1);
        let parts: Vec<(u32, Bvh<W>)> = deferred
            .par_iter()
            .map(|&n| {
                let mut part = room(share);
                part.walk(bvh2, n, None, is_leaf, folds, leaf, &mut |_, _, _, _| {});
                (n, part)
            })
            .collect();
        let mut parts = parts.into_iter();
        self.walk(
            bvh2,
            0,
            Some(SPLIT_LEVEL),
            is_leaf,
            folds,
            leaf,
            &mut |out, at, n, level| {
                let (m, part) = parts.next().expect("a part for every subtree left");
                assert_eq!(m, n, "the walks reach the subtrees in the same order");
                out.splice(at, level, part);
            },
        );
        assert!(parts.next().is_none(), "every subtree spliced in");
    }

    /// The one-thread collapse of the BVH2 subtree at `root2` into `self` (empty); with
    /// `defer`, the inner nodes it reaches at that level are not collapsed but handed to
    /// `deferred(self, node index, BVH2 node, level)`.
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &mut self,
        bvh2: &Bvh2,
        root2: u32,
        defer: Option<u32>,
        is_leaf: &impl Fn(u32) -> bool,
        folds: &impl Fn(u32) -> bool,
        leaf: &impl Fn(&mut Bvh<W>, &Bvh2, u32) -> u32,
        deferred: &mut impl FnMut(&mut Bvh<W>, usize, u32, u32),
    ) {
        let nodes2 = &bvh2.nodes;
        let out = self;
        out.bounds = *nodes2[root2 as usize].aabb();
        out.nodes.push(Node::EMPTY);
        // (BVH2 node, the node that takes its children, its level).
        let mut work = vec![(root2, 0usize, 1u32)];
        while let Some((n, at, level)) = work.pop() {
            if defer == Some(level) {
                deferred(out, at, n, level);
                continue;
            }
            out.levels = out.levels.max(level);
            // The children so far, whether each is a leaf, and the area of each that
            // may be opened (-∞ for leaves): each looked up once, as it joins.
            let mut kids = [n; W];
            let mut leafy = [true; W];
            let mut area = [f32::NEG_INFINITY; W];
            let mut k = 1;
            let join = |i: usize,
                        c: u32,
                        kids: &mut [u32; W],
                        leafy: &mut [bool; W],
                        area: &mut [f32; W]| {
                kids[i] = c;
                leafy[i] = is_leaf(c);
                area[i] = if leafy[i] {
                    f32::NEG_INFINITY
                } else {
                    nodes2[c as usize].aabb().half_area()
                };
            };
            if !is_leaf(n) {
                let first = nodes2[n as usize].first_index;
                join(0, first, &mut kids, &mut leafy, &mut area);
                join(1, first + 1, &mut kids, &mut leafy, &mut area);
                k = 2;
                while k < W {
                    // Open the inner child of largest area (the first of equals).
                    let mut best = None;
                    let mut best_area = f32::NEG_INFINITY;
                    for (i, &a) in area[..k].iter().enumerate() {
                        if a > best_area {
                            best = Some(i);
                            best_area = a;
                        }
                    }
                    let Some(b) = best else {
                        break;
                    };
                    let first = nodes2[kids[b] as usize].first_index;
                    join(b, first, &mut kids, &mut leafy, &mut area);
                    join(k, first + 1, &mut kids, &mut leafy, &mut area);
                    k += 1;
                }
            }
            let mut node = Node::EMPTY;
            for (lane, &c) in kids[..k].iter().enumerate() {
                let code = if leafy[lane] || folds(c) {
                    leaf(out, bvh2, c)
                } else {
                    out.nodes.push(Node::EMPTY);
                    work.push((c, out.nodes.len() - 1, level + 1));
                    (out.nodes.len() - 1) as u32
                };
                node.set(lane, nodes2[c as usize].aabb(), code);
            }
            out.nodes[at] = node;
        }
    }

    /// Puts the collapsed subtree `part` (its root the node at index `at`, at `level`) in
    /// place: its root at `at`, its other nodes, blocks and primitives appended, their
    /// codes moved to where they now are.
    fn splice(&mut self, at: usize, level: u32, part: Bvh<W>) {
        // Part node i > 0 becomes node base + i - 1.
        let base = self.nodes.len() as u32;
        let offset = self.blocks.len() as u32 + self.prims.len() as u32;
        let moved = |mut node: Node<W>| {
            for lane in 0..W {
                let c = node.child[lane];
                if node.mask & (1 << lane) == 0 {
                    continue;
                }
                node.child[lane] = if c & LEAF == 0 {
                    base + c - 1
                } else {
                    let first = (c & MAX_BLOCK) + offset;
                    assert!(first <= MAX_BLOCK, "a BVH4 leaf at block {first}");
                    (c & !MAX_BLOCK) | first
                };
            }
            node
        };
        let mut nodes = part.nodes.into_iter();
        if let Some(root) = nodes.next() {
            self.nodes[at] = moved(root);
        }
        self.nodes.extend(nodes.map(moved));
        self.blocks.extend(part.blocks);
        self.prims.extend(part.prims);
        self.levels = self.levels.max(level - 1 + part.levels);
    }

    /// Appends the blocks of the primitives under BVH2 node `n` (in the BVH2's order:
    /// a BVH2 leaf's own range, or the leaves of a subtree of at most `LEAF_SIZE`
    /// primitives) and returns their leaf code.
    fn leaf(&mut self, bvh2: &Bvh2, n: u32) -> u32 {
        let node = &bvh2.nodes[n as usize];
        let first = self.blocks.len() as u32;
        if node.is_leaf() {
            let range = node.first_index as usize..(node.first_index + node.prim_count) as usize;
            let prims = &bvh2.primitive_indices[range];
            let blocks = prims.len().div_ceil(LEAF_SIZE) as u32;
            assert!(
                (1..=16).contains(&blocks) && first <= MAX_BLOCK,
                "a BVH4 leaf of {} primitives at block {first}",
                prims.len()
            );
            for chunk in prims.chunks(LEAF_SIZE) {
                let mut block = [u32::MAX; LEAF_SIZE];
                block[..chunk.len()].copy_from_slice(chunk);
                self.blocks.push(block);
            }
            return LEAF | (blocks - 1) << COUNT_SHIFT | first;
        }
        // A subtree of at most LEAF_SIZE primitives, so of fewer than 2 · LEAF_SIZE
        // nodes: walked on a fixed stack.
        let mut block = [u32::MAX; LEAF_SIZE];
        let mut filled = 0;
        let mut stack = [0u32; 2 * LEAF_SIZE];
        stack[0] = n;
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let node = &bvh2.nodes[stack[sp] as usize];
            if node.is_leaf() {
                for k in 0..node.prim_count {
                    block[filled] = bvh2.primitive_indices[(node.first_index + k) as usize];
                    filled += 1;
                }
            } else {
                stack[sp] = node.first_index + 1;
                stack[sp + 1] = node.first_index;
                sp += 2;
            }
        }
        assert!(first <= MAX_BLOCK, "a BVH4 leaf at block {first}");
        self.blocks.push(block);
        LEAF | first
    }

    /// True if child code `code` is a leaf's (else it is an inner node's index).
    #[inline(always)]
    pub fn is_leaf(code: u32) -> bool {
        code & LEAF != 0
    }

    /// The first block (or primitive, in a tree of single-primitive leaves) and the
    /// number of them of a leaf code.
    #[inline(always)]
    pub fn leaf_range(code: u32) -> (u32, u32) {
        (code & MAX_BLOCK, ((code & !LEAF) >> COUNT_SHIFT) + 1)
    }

    /// The primitives of the leaf with code `code`.
    #[inline]
    pub fn leaf_prims(&self, code: u32) -> impl Iterator<Item = u32> + '_ {
        let (first, n) = Self::leaf_range(code);
        let (first, n) = (first as usize, n as usize);
        let blocks = self.blocks.get(first..first + n).unwrap_or(&[]);
        let prims = if self.prims.is_empty() {
            &[]
        } else {
            &self.prims[first..first + n]
        };
        blocks
            .iter()
            .flatten()
            .copied()
            .filter(|&p| p != u32::MAX)
            .chain(prims.iter().copied())
    }

    /// In a tree made by [`Bvh::collapse_single`], the box of the leaf holding each of
    /// `slots` (positions in [`Bvh::prims`], ascending): the primitive's own bounds, as
    /// built or refitted, when its leaf holds only it (PLOC's leaves do, unless folded),
    /// else the union of its leaf's. One pass over the
    /// nodes.
    pub fn leaf_boxes(&self, slots: &[u32]) -> Vec<Aabb> {
        debug_assert!(slots.is_sorted());
        let mut out = vec![Aabb::empty(); slots.len()];
        for node in &self.nodes {
            for lane in 0..W {
                let code = node.child[lane];
                if node.mask & (1 << lane) == 0 || code & LEAF == 0 {
                    continue;
                }
                let (first, n) = Self::leaf_range(code);
                for slot in first..first + n {
                    if let Ok(i) = slots.binary_search(&slot) {
                        out[i] = node.child_aabb(lane);
                    }
                }
            }
        }
        out
    }

    /// The tree's surface-area cost relative to its root's area: the expected cost of a
    /// ray through the root, 1 per node entered and [`PRIM_COST`] per primitive tested
    /// (obvhs's conversion cost, from the nodes' boxes). Summed in node order, so the
    /// same tree always gives the same figure.
    pub fn cost(&self) -> f32 {
        let mut cost = self.bounds.half_area();
        for node in &self.nodes {
            // The children's half areas, all lanes at once.
            let d: [[f32; W]; 3] = std::array::from_fn(|axis| {
                std::array::from_fn(|l| node.hi[axis][l] - node.lo[axis][l])
            });
            let areas: [f32; W] =
                std::array::from_fn(|l| d[0][l] * d[1][l] + d[1][l] * d[2][l] + d[2][l] * d[0][l]);
            for (lane, (&c, &area)) in node.child.iter().zip(&areas).enumerate() {
                if node.mask & (1 << lane) == 0 {
                    continue;
                }
                cost += if c & LEAF == 0 {
                    area
                } else {
                    PRIM_COST * self.leaf_prims(c).count() as f32 * area
                };
            }
        }
        cost / self.bounds.half_area().max(f32::MIN_POSITIVE)
    }

    /// Refits the tree to `aabbs` (its primitives' new bounds, indexed as when it was
    /// built): the same nodes, children and leaves, each child box recomputed from its
    /// primitives' or its node's children's. The subtrees of the top levels refit in
    /// parallel, each of the rest in one pass from its last node to its first
    /// (children come after their parents). A refit to the bounds it was built on gives
    /// back the tree bit for bit. Returns the refitted tree's [`Bvh::cost`].
    ///
    /// # Panics
    /// If a primitive of the tree has no entry in `aabbs`.
    pub fn refit(&mut self, aabbs: &[Aabb]) -> f32 {
        let mut nodes = std::mem::take(&mut self.nodes);
        if let Some((root, below)) = nodes.split_first_mut() {
            let this = &*self;
            let leaf_box = |code: u32| {
                this.leaf_prims(code)
                    .fold(Aabb::empty(), |b, p| b.union(&aabbs[p as usize]))
            };
            refit_subtree(root, below, 1, &leaf_box);
        }
        self.bounds = nodes.first().map_or(Aabb::empty(), Node::union);
        self.nodes = nodes;
        self.cost()
    }

    /// Levels of nodes as the collapse counted them ([`Bvh::depth`], without a walk).
    pub fn levels(&self) -> u32 {
        self.levels
    }

    /// Levels of nodes (1 for a root with only leaves; 0 for no primitives).
    pub fn depth(&self) -> usize {
        let mut depth = vec![0u32; self.nodes.len()];
        let mut deepest = 0;
        for (n, node) in self.nodes.iter().enumerate() {
            let d = depth[n].max(1);
            deepest = deepest.max(d);
            for lane in 0..W {
                let c = node.child[lane];
                if node.mask & (1 << lane) != 0 && c & LEAF == 0 {
                    assert!(c as usize > n, "a BVH4 child before its parent");
                    depth[c as usize] = d + 1;
                }
            }
        }
        deepest as usize
    }

    /// Walks the leaves that the ray from `o` along `d` may reach in `(0, t_max)`,
    /// calling `leaf(first, n, t)` for each (its blocks or primitives): it tests the
    /// leaf's primitives up to `t` and returns the distance of a hit it accepts
    /// (infinity for none). For the nearest hit (`ANY = false`) leaves come nearest
    /// first and each accepted hit shortens the walk; for any hit (`ANY = true`) the
    /// first ends it, and children are not sorted (7 % faster shadow rays on the bench
    /// meshes). True if a hit was accepted.
    /// The walk with the node's lanes in `L` (`W` of them: [`Vec4`] for four, [`Pair`]
    /// or AVX2's register for eight). Every lane type gives the same walk.
    #[inline(always)]
    pub fn traverse_lanes<const ANY: bool, L: Wide>(
        &self,
        o: Vec3A,
        d: Vec3A,
        t_max: f32,
        leaf: impl FnMut(u32, u32, f32) -> f32,
    ) -> bool {
        self.traverse_from::<ANY, L>(0, o, d, t_max, leaf)
    }

    /// [`Bvh::traverse_lanes`] below node `start` (0 for the root): the subtree a
    /// packet walk hands to its rays one at a time once few of them are left in it.
    #[inline(always)]
    pub fn traverse_from<const ANY: bool, L: Wide>(
        &self,
        start: u32,
        o: Vec3A,
        d: Vec3A,
        t_max: f32,
        leaf: impl FnMut(u32, u32, f32) -> f32,
    ) -> bool {
        debug_assert_eq!(L::LANES, W);
        // Three pending siblings a level for four-wide trees, seven for eight-wide.
        match (W, self.levels <= SHALLOW_LEVELS) {
            (4, true) => self.traverse_on::<ANY, L, SHALLOW_STACK>(start, o, d, t_max, leaf),
            (4, false) => self.traverse_on::<ANY, L, STACK>(start, o, d, t_max, leaf),
            (_, true) => self.traverse_on::<ANY, L, SHALLOW_STACK8>(start, o, d, t_max, leaf),
            (_, false) => self.traverse_on::<ANY, L, STACK8>(start, o, d, t_max, leaf),
        }
    }

    /// [`Bvh::traverse`] on a fixed stack of `N` entries.
    #[inline(always)]
    fn traverse_on<const ANY: bool, L: Wide, const N: usize>(
        &self,
        start: u32,
        o: Vec3A,
        d: Vec3A,
        t_max: f32,
        mut leaf: impl FnMut(u32, u32, f32) -> f32,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        // +0.0 for -0.0, so an axis-parallel ray's inverse is +∞, as in `math::bvh_ray`.
        let inv = (d + Vec3A::ZERO).recip();
        let o = [L::splat(o.x), L::splat(o.y), L::splat(o.z)];
        let inv = [L::splat(inv.x), L::splat(inv.y), L::splat(inv.z)];
        let mut t = t_max;
        let mut found = false;
        let mut stack = Stack::<N>::new();
        let mut code = start;
        loop {
            if code & LEAF == 0 {
                let node = &self.nodes[code as usize];
                let (near, mask) = slab::<L, W>(node, &o, &inv, t);
                if mask != 0 {
                    if mask.is_power_of_two() {
                        code = node.child[mask.trailing_zeros() as usize];
                        continue;
                    }
                    code = if ANY {
                        push_unsorted(node, mask, &mut stack)
                    } else {
                        push_sorted(node, |c| near.lane(c), mask, &mut stack)
                    };
                    continue;
                }
            } else {
                let (first, blocks) = Self::leaf_range(code);
                let h = leaf(first, blocks, t);
                if ANY {
                    if h < f32::INFINITY {
                        return true;
                    }
                } else if h < t {
                    t = h;
                    found = true;
                }
            }
            // The next pending child that the ray may still reach before its hit.
            loop {
                match stack.pop() {
                    Some((c, near)) if ANY || near <= t => {
                        code = c;
                        break;
                    }
                    Some(_) => {}
                    None => return found,
                }
            }
        }
    }

    /// [`Bvh::traverse`] for a packet of rays ([`Ray4`](crate::math::Ray4), or eight): calls `leaf(first_block, blocks,
    /// rays, lanes)` for the leaves that the rays of `lanes` (bit k for ray k) may reach
    /// before their current `rays.t`, which `leaf` may shorten. A lane whose `t` is
    /// negative takes no part. A node's leaves are tested as soon as it is, nearest
    /// first; its inner children are pushed, farthest first.
    #[inline(always)]
    pub fn traverse_packet<L: Wide>(
        &self,
        rays: &mut RayPacket<L>,
        mut leaf: impl FnMut(u32, u32, &mut RayPacket<L>, u32),
    ) {
        self.traverse_hybrid(
            rays,
            0,
            &mut (),
            #[inline(always)]
            |_, first, blocks, rays, lanes| leaf(first, blocks, rays, lanes),
            #[inline(always)]
            |_, _, _, _| unreachable!("a switch at 0 lanes never hands a subtree over"),
        );
    }

    /// [`Bvh::traverse_packet`] that hands a subtree to its rays one at a time once at
    /// most `switch` of the packet's lanes reach it (Embree's hybrid traversal; `switch`
    /// 0: never): `single(state, code, lanes, rays)` walks node `code` for each ray of
    /// `lanes` (with [`Bvh::traverse_from`]), shortening their `rays.t`, as `leaf(state,
    /// first_block, blocks, rays, lanes)` does for the packet. A few rays left in a
    /// subtree would otherwise pay for every lane at each of its nodes.
    #[inline(always)]
    pub fn traverse_hybrid<L: Wide, S: ?Sized>(
        &self,
        rays: &mut RayPacket<L>,
        switch: u32,
        state: &mut S,
        leaf: impl FnMut(&mut S, u32, u32, &mut RayPacket<L>, u32),
        single: impl FnMut(&mut S, u32, u32, &mut RayPacket<L>),
    ) {
        match (W, self.levels <= SHALLOW_LEVELS) {
            (4, true) => {
                self.traverse_packet_on::<L, S, SHALLOW_STACK>(rays, switch, state, leaf, single)
            }
            (4, false) => self.traverse_packet_on::<L, S, STACK>(rays, switch, state, leaf, single),
            (_, true) => {
                self.traverse_packet_on::<L, S, SHALLOW_STACK8>(rays, switch, state, leaf, single)
            }
            (_, false) => {
                self.traverse_packet_on::<L, S, STACK8>(rays, switch, state, leaf, single)
            }
        }
    }

    /// [`Bvh::traverse_hybrid`] on a fixed stack of `N` entries.
    #[inline(always)]
    fn traverse_packet_on<L: Wide, S: ?Sized, const N: usize>(
        &self,
        rays: &mut RayPacket<L>,
        switch: u32,
        state: &mut S,
        mut leaf: impl FnMut(&mut S, u32, u32, &mut RayPacket<L>, u32),
        mut single: impl FnMut(&mut S, u32, u32, &mut RayPacket<L>),
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = Stack::<N, (u32, f32, u32)>::new();
        let mut code = 0u32;
        // The lanes that may reach node `code`.
        let mut active = L::splat(0.0).le(rays.t);
        loop {
            if active.count_ones() <= switch {
                single(state, code, active, rays);
            } else {
                let node = &self.nodes[code as usize];
                // Per inner child, the nearest entry of the lanes that reach it and
                // those lanes; the leaves reached, nearest first, with their lanes.
                let mut near = [(f32::INFINITY, 0u32); W];
                let mut inner = 0u32;
                let mut leaves = [(0.0f32, 0u32, 0u32); W];
                let mut n_leaves = 0;
                let mut m = node.mask;
                while m != 0 {
                    let c = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let lo = [node.lo[0][c], node.lo[1][c], node.lo[2][c]];
                    let hi = [node.hi[0][c], node.hi[1][c], node.hi[2][c]];
                    let (entry, lanes) = slab_packet(rays, lo, hi);
                    let lanes = lanes & active;
                    if lanes == 0 {
                        continue;
                    }
                    let nearest = entry.min_of(lanes);
                    if node.child[c] & LEAF == 0 {
                        near[c] = (nearest, lanes);
                        inner |= 1 << c;
                    } else {
                        let mut j = n_leaves;
                        while j > 0 && leaves[j - 1].0 > nearest {
                            leaves[j] = leaves[j - 1];
                            j -= 1;
                        }
                        leaves[j] = (nearest, node.child[c], lanes);
                        n_leaves += 1;
                    }
                }
                for &(_, c, lanes) in &leaves[..n_leaves] {
                    let (first, blocks) = Self::leaf_range(c);
                    leaf(state, first, blocks, rays, lanes);
                }
                if inner != 0 {
                    (code, active) = if inner.is_power_of_two() {
                        let c = inner.trailing_zeros() as usize;
                        (node.child[c], near[c].1)
                    } else {
                        push_sorted_lanes(node, &near, inner, &mut stack)
                    };
                    continue;
                }
            }
            // The next pending node that some lane may still reach before its hit.
            loop {
                match stack.pop() {
                    Some((c, entry, lanes)) => {
                        let live = lanes & L::splat(entry).le(rays.t);
                        if live != 0 {
                            (code, active) = (c, live);
                            break;
                        }
                    }
                    None => return,
                }
            }
        }
    }
}

impl Bvh4 {
    /// [`Bvh::traverse_lanes`] in SSE lanes.
    #[inline(always)]
    pub fn traverse<const ANY: bool>(
        &self,
        o: Vec3A,
        d: Vec3A,
        t_max: f32,
        leaf: impl FnMut(u32, u32, f32) -> f32,
    ) -> bool {
        self.traverse_lanes::<ANY, Vec4>(o, d, t_max, leaf)
    }
}

impl Bvh8 {
    /// [`Bvh::traverse_lanes`] in two SSE registers a row of lanes (the portable form;
    /// `crate::cpu` walks in AVX2 lanes where the CPU has them).
    #[inline(always)]
    pub fn traverse<const ANY: bool>(
        &self,
        o: Vec3A,
        d: Vec3A,
        t_max: f32,
        leaf: impl FnMut(u32, u32, f32) -> f32,
    ) -> bool {
        self.traverse_lanes::<ANY, Pair>(o, d, t_max, leaf)
    }
}

/// Trees over at least this many primitives collapse in parallel below their top
/// [`SPLIT_LEVEL`] levels (up to 4^(SPLIT_LEVEL - 1) subtrees).
const PARALLEL_PRIMS: usize = 1 << 15;
const SPLIT_LEVEL: u32 = 4;

/// Subtrees of fewer nodes than this refit on one thread.
const REFIT_SPLIT: usize = 4096;

/// Refits `node` and its descendants `below` (the nodes from index `base` on). The
/// collapse places a node's inner children in one block at the start of its
/// descendants, followed by each inner child's own descendants, the last child's first
/// (its work list is a stack): so each child's subtree is a run of `below`, and large
/// subtrees refit their children's runs in parallel.
fn refit_subtree<const W: usize>(
    node: &mut Node<W>,
    below: &mut [Node<W>],
    base: usize,
    leaf_box: &(impl Fn(u32) -> Aabb + Sync),
) {
    if below.len() < REFIT_SPLIT {
        // Children after parents: the last node first.
        for n in (0..below.len()).rev() {
            let (head, tail) = below.split_at_mut(n + 1);
            refit_node(&mut head[n], tail, base + n + 1, leaf_box);
        }
    } else {
        let k = (0..W)
            .filter(|&l| node.mask & (1 << l) != 0 && node.child[l] & LEAF == 0)
            .count();
        let end = base + below.len();
        let (block, mut rest) = below.split_at_mut(k);
        // Where each inner child's descendants start (its own block), in the order
        // their runs follow the block: the last child's first.
        let starts: Vec<Option<usize>> = block
            .iter()
            .rev()
            .map(|c| {
                (0..W)
                    .filter(|&l| c.mask & (1 << l) != 0 && c.child[l] & LEAF == 0)
                    .map(|l| c.child[l] as usize)
                    .min()
            })
            .collect();
        let mut jobs = Vec::with_capacity(k);
        let mut at = base + k;
        for (i, child) in block.iter_mut().rev().enumerate() {
            let len = match starts[i] {
                None => 0,
                Some(start) => {
                    assert_eq!(start, at, "a BVH4 not laid out as collapsed");
                    starts[i + 1..]
                        .iter()
                        .flatten()
                        .next()
                        .copied()
                        .unwrap_or(end)
                        - at
                }
            };
            let (run, r) = std::mem::take(&mut rest).split_at_mut(len);
            rest = r;
            jobs.push((child, run, at));
            at += len;
        }
        use rayon::prelude::*;
        jobs.into_par_iter()
            .for_each(|(child, run, at)| refit_subtree(child, run, at, leaf_box));
    }
    refit_node(node, below, base, leaf_box);
}

/// Sets `node`'s child boxes: its leaves' from `leaf_box`, its inner children's from
/// their (refitted) nodes, which are in `after` (the nodes from index `base` on).
#[inline]
fn refit_node<const W: usize>(
    node: &mut Node<W>,
    after: &[Node<W>],
    base: usize,
    leaf_box: &impl Fn(u32) -> Aabb,
) {
    for lane in 0..W {
        if node.mask & (1 << lane) == 0 {
            continue;
        }
        let c = node.child[lane];
        let b = if c & LEAF == 0 {
            after[c as usize - base].union()
        } else {
            leaf_box(c)
        };
        node.set(lane, &b, c);
    }
}

/// The number of primitives under BVH2 node `n`, if at most `limit` (at most 8): a walk
/// that stops as soon as more are pending, so it reads at most `2 · limit` nodes.
#[inline]
fn at_most(nodes2: &[Bvh2Node], n: u32, limit: u32) -> Option<u32> {
    let mut total = 0;
    let mut stack = [n; 8];
    let mut sp = 1;
    while sp > 0 {
        sp -= 1;
        let node = &nodes2[stack[sp] as usize];
        if node.is_leaf() {
            total += node.prim_count;
        } else if sp + 2 <= (limit as usize).min(stack.len()) {
            // Each pending node holds a primitive at least.
            stack[sp] = node.first_index;
            stack[sp + 1] = node.first_index + 1;
            sp += 2;
        } else {
            return None;
        }
        if total + sp as u32 > limit {
            return None;
        }
    }
    Some(total)
}

/// The slab test of one ray (origin and inverse direction splatted) against a node's
/// `W` boxes, in lanes `L` (`W` of them): each child's entry distance and the children
/// the segment `(0, t)` may reach.
#[inline(always)]
fn slab<L: Wide, const W: usize>(node: &Node<W>, o: &[L; 3], inv: &[L; 3], t: f32) -> (L, u32) {
    let t0x = (L::load(&node.lo[0]) - o[0]) * inv[0];
    let t1x = (L::load(&node.hi[0]) - o[0]) * inv[0];
    let t0y = (L::load(&node.lo[1]) - o[1]) * inv[1];
    let t1y = (L::load(&node.hi[1]) - o[1]) * inv[1];
    let t0z = (L::load(&node.lo[2]) - o[2]) * inv[2];
    let t1z = (L::load(&node.hi[2]) - o[2]) * inv[2];
    let near = t0x
        .min(t1x)
        .max(t0y.min(t1y))
        .max(t0z.min(t1z).max(L::splat(0.0)));
    let far =
        (t0x.max(t1x).min(t0y.max(t1y)).min(t0z.max(t1z)) * L::splat(ROBUST)).min(L::splat(t));
    (near, near.le(far) & node.mask)
}

/// The slab test of a packet's rays against one box: their entry distances and which
/// lanes may reach it before their `t`.
#[inline(always)]
fn slab_packet<L: Wide>(rays: &RayPacket<L>, lo: [f32; 3], hi: [f32; 3]) -> (L, u32) {
    let t0x = (L::splat(lo[0]) - rays.o[0]) * rays.inv[0];
    let t1x = (L::splat(hi[0]) - rays.o[0]) * rays.inv[0];
    let t0y = (L::splat(lo[1]) - rays.o[1]) * rays.inv[1];
    let t1y = (L::splat(hi[1]) - rays.o[1]) * rays.inv[1];
    let t0z = (L::splat(lo[2]) - rays.o[2]) * rays.inv[2];
    let t1z = (L::splat(hi[2]) - rays.o[2]) * rays.inv[2];
    let near = t0x
        .min(t1x)
        .max(t0y.min(t1y))
        .max(t0z.min(t1z).max(L::splat(0.0)));
    let far = (t0x.max(t1x).min(t0y.max(t1y)).min(t0z.max(t1z)) * L::splat(ROBUST)).min(rays.t);
    (near, near.le(far))
}

/// Of the children in `mask` (two or more), pushes all but the first and returns its
/// code: for any-hit walks, where the order does not matter and sorting costs more
/// than it saves.
#[inline(always)]
fn push_unsorted<const W: usize, const N: usize>(
    node: &Node<W>,
    mut mask: u32,
    stack: &mut Stack<N>,
) -> u32 {
    let first = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    while mask != 0 {
        let c = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        stack.push((node.child[c], 0.0));
    }
    node.child[first]
}

/// Of the children in `mask` (two or more), pushes all but the nearest, farthest first,
/// and returns the nearest's code; equal distances keep lane order. `near(c)` is child
/// `c`'s entry distance.
#[inline(always)]
fn push_sorted<const W: usize, const N: usize>(
    node: &Node<W>,
    near: impl Fn(usize) -> f32,
    mut mask: u32,
    stack: &mut Stack<N>,
) -> u32 {
    let mut hits = [(0.0f32, 0u32); W];
    let mut n = 0;
    while mask != 0 {
        let c = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        // Insertion into the sorted prefix (at most three moves).
        let mut j = n;
        let d = near(c);
        while j > 0 && hits[j - 1].0 > d {
            hits[j] = hits[j - 1];
            j -= 1;
        }
        hits[j] = (d, node.child[c]);
        n += 1;
    }
    for &h in hits[1..n].iter().rev() {
        stack.push((h.1, h.0));
    }
    hits[0].1
}

/// [`push_sorted`] for a packet: of the children in `mask` (two or more), with their
/// nearest entries and lanes in `near`, pushes all but the nearest, farthest first, and
/// returns the nearest's code and lanes.
#[inline(always)]
fn push_sorted_lanes<const W: usize, const N: usize>(
    node: &Node<W>,
    near: &[(f32, u32); W],
    mut mask: u32,
    stack: &mut Stack<N, (u32, f32, u32)>,
) -> (u32, u32) {
    let mut hits = [(0.0f32, 0u32, 0u32); W];
    let mut n = 0;
    while mask != 0 {
        let c = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        let mut j = n;
        let (d, lanes) = near[c];
        while j > 0 && hits[j - 1].0 > d {
            hits[j] = hits[j - 1];
            j -= 1;
        }
        hits[j] = (d, node.child[c], lanes);
        n += 1;
    }
    for &(d, c, lanes) in hits[1..n].iter().rev() {
        stack.push((c, d, lanes));
    }
    (hits[0].1, hits[0].2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::build_bvh4_single;
    use crate::math::Ray4;
    use obvhs::BvhBuildParams;

    /// Entry distance of the ray `(o, d)` into `b`, if it crosses it ahead of `o`.
    fn crossing(b: &Aabb, o: Vec3A, d: Vec3A) -> Option<f32> {
        let inv = d.recip();
        let (t0, t1) = ((b.min - o) * inv, (b.max - o) * inv);
        let near = t0.min(t1).max_element().max(0.0);
        let far = t0.max(t1).min_element();
        (near <= far).then_some(near)
    }

    /// The boxes the ray crosses, by testing all of them.
    fn brute_force(boxes: &[Aabb], (o, d): (Vec3A, Vec3A)) -> Vec<u32> {
        (0..boxes.len() as u32)
            .filter(|&i| crossing(&boxes[i as usize], o, d).is_some())
            .collect()
    }

    /// The boxes that the ray crosses among the leaves a single-ray walk visits, and
    /// the same for each lane of a packet walk (the leaf test accepts nothing, so
    /// every leaf a ray may reach must be visited).
    fn visits(bvh: &Bvh4, boxes: &[Aabb], rays: [(Vec3A, Vec3A); 4]) -> [[Vec<u32>; 4]; 2] {
        let prims = |first: u32, n: u32| (first..first + n).map(|s| bvh.prims[s as usize]);
        let single = rays.map(|(o, d)| {
            let mut seen = Vec::new();
            bvh.traverse::<false>(o, d, f32::INFINITY, |first, n, _| {
                seen.extend(
                    prims(first, n).filter(|&i| crossing(&boxes[i as usize], o, d).is_some()),
                );
                f32::INFINITY
            });
            seen.sort_unstable();
            seen
        });
        let mut packet: [Vec<u32>; 4] = Default::default();
        let mut r4 = Ray4::new(rays.map(|(o, d)| (o, d, f32::INFINITY)));
        bvh.traverse_packet(&mut r4, |first, n, _, lanes| {
            for (k, &(o, d)) in rays.iter().enumerate() {
                if lanes & (1 << k) != 0 {
                    packet[k].extend(
                        prims(first, n).filter(|&i| crossing(&boxes[i as usize], o, d).is_some()),
                    );
                }
            }
        });
        for p in &mut packet {
            p.sort_unstable();
        }
        [single, packet]
    }

    /// A reproducible stream of numbers in [-10, 10).
    fn stream(seed: u32) -> impl FnMut() -> f32 {
        let mut rng = fastrand::Rng::with_seed(seed.into());
        move || rng.f32() * 20.0 - 10.0
    }

    /// Random small boxes in a 20-unit cube.
    fn random_boxes(n: usize, seed: u32) -> Vec<Aabb> {
        let mut next = stream(seed);
        (0..n)
            .map(|_| {
                let c = Vec3A::new(next(), next(), next());
                let h = Vec3A::new(next(), next(), next()).abs() * 0.05;
                Aabb::new(c - h, c + h)
            })
            .collect()
    }

    /// `boxes` moved by `shift(i)`, their upper corners by `grow` times that.
    fn moved(boxes: &[Aabb], shift: impl Fn(usize) -> Vec3A, grow: f32) -> Vec<Aabb> {
        boxes
            .iter()
            .enumerate()
            .map(|(i, b)| Aabb::new(b.min + shift(i), b.max + shift(i) * grow))
            .collect()
    }

    fn tree(boxes: &[Aabb], fold: usize) -> Bvh4 {
        build_bvh4_single(
            boxes.to_vec(),
            BvhBuildParams::very_fast_build(),
            fold,
            true,
        )
        .0
    }

    /// A tree deeper than the fixed stack (nested levels, each eight times the size of
    /// the one inside it, with groups of boxes across the axis at every level): rays
    /// along the axis reach every box, single and in packets, with and without folding.
    #[test]
    fn walks_reach_every_box_a_ray_crosses_even_past_the_stack() {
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
        let rays: [(Vec3A, Vec3A); 4] = std::array::from_fn(|k| {
            let e = 1e-3 * (k as f32 + 1.0);
            (Vec3A::new(e, -e, 0.0), Vec3A::new(e * 1e-3, 0.0, 1.0))
        });
        for fold in [1, 3] {
            let bvh = tree(&boxes, fold);
            let all: Vec<u32> = (0..boxes.len() as u32).collect();
            for walk in visits(&bvh, &boxes, rays) {
                for seen in walk {
                    assert_eq!(seen, all, "fold {fold}");
                }
            }
        }
    }

    /// The parallel collapse gives the one-thread collapse's tree, node for node, block
    /// for block, in both leaf forms.
    #[test]
    fn parallel_collapses_are_the_one_thread_collapse() {
        let boxes = random_boxes(60_000, 0x68E3_1DA5);
        let bvh2 = super::super::checked_bvh2(&boxes, &BvhBuildParams::medium_build());
        let same = |a: &Bvh4, b: &Bvh4| {
            assert_eq!(format!("{:?}", a.nodes), format!("{:?}", b.nodes));
            assert_eq!(a.blocks, b.blocks);
            assert_eq!(a.prims, b.prims);
            assert_eq!((a.levels, a.bounds), (b.levels, b.bounds));
            assert_eq!(a.levels as usize, a.depth());
        };
        let parallel = Bvh4::collapse_as(&bvh2, true);
        assert!(parallel.nodes.len() > 1000 && parallel.levels > SPLIT_LEVEL);
        same(&parallel, &Bvh4::collapse_as(&bvh2, false));
        for fold in [1, 3] {
            same(
                &Bvh4::collapse_single_as(&bvh2, fold, true),
                &Bvh4::collapse_single_as(&bvh2, fold, false),
            );
        }
    }

    /// Trees large enough to refit their top levels in parallel get the boxes of one
    /// pass over every node from the last to the first, to the bit.
    #[test]
    fn parallel_refits_match_one_pass() {
        let boxes = random_boxes(40_000, 0x2545_F491);
        let moved = moved(
            &boxes,
            |i| Vec3A::new((i % 5) as f32 * 0.1, 0.07, -((i % 11) as f32) * 0.02),
            1.25,
        );
        for fold in [1, 3] {
            let built = tree(&boxes, fold);
            assert!(
                built.nodes.len() > 2 * REFIT_SPLIT,
                "{} nodes",
                built.nodes.len()
            );
            let mut parallel = built.clone();
            let cost = parallel.refit(&moved);
            let mut one_pass = built.clone();
            let leaf_box = |code: u32| {
                built
                    .leaf_prims(code)
                    .fold(Aabb::empty(), |b, p| b.union(&moved[p as usize]))
            };
            for n in (0..one_pass.nodes.len()).rev() {
                let (head, tail) = one_pass.nodes.split_at_mut(n + 1);
                refit_node(&mut head[n], tail, n + 1, &leaf_box);
            }
            assert_eq!(
                format!("{:?}", parallel.nodes),
                format!("{:?}", one_pass.nodes)
            );
            one_pass.bounds = one_pass.nodes[0].union();
            assert_eq!(cost.to_bits(), one_pass.cost().to_bits());
            let mut same = built.clone();
            same.refit(&boxes);
            assert_eq!(format!("{:?}", same.nodes), format!("{:?}", built.nodes));
        }
    }

    /// On random boxes, both walks find exactly the boxes that testing every one finds,
    /// for trees as built and refitted to moved boxes; a refit to the built boxes gives
    /// back the tree bit for bit, and folding leaves every primitive in one leaf.
    #[test]
    fn walks_and_refits_agree_with_brute_force() {
        let boxes = random_boxes(3000, 0x9E37_79B9);
        let moved = moved(
            &boxes,
            |i| Vec3A::new((i % 7) as f32 * 0.03, -0.02, (i % 3) as f32 * 0.05),
            1.5,
        );
        let mut next = stream(0x1234_5677);
        for fold in [1, 3] {
            let built = tree(&boxes, fold);
            let mut prims = built.prims.clone();
            prims.sort_unstable();
            assert_eq!(prims, (0..boxes.len() as u32).collect::<Vec<_>>());
            let mut same = built.clone();
            assert_eq!(same.refit(&boxes).to_bits(), built.cost().to_bits());
            assert_eq!(format!("{:?}", same.nodes), format!("{:?}", built.nodes));
            let mut refitted = built.clone();
            let cost = refitted.refit(&moved);
            assert!(cost.is_finite() && cost >= 1.0, "{cost}");
            for (bvh, boxes) in [(&built, &boxes), (&refitted, &moved)] {
                for _ in 0..100 {
                    let o = Vec3A::new(next(), next(), next()) * 2.0;
                    let target = Vec3A::new(next(), next(), next()) * 0.3;
                    let rays: [(Vec3A, Vec3A); 4] = std::array::from_fn(|k| {
                        (
                            o,
                            target - o + Vec3A::new(0.02 * k as f32, 0.0, -0.01 * k as f32),
                        )
                    });
                    let expected = rays.map(|r| brute_force(boxes, r));
                    let [single, packet] = visits(bvh, boxes, rays);
                    assert_eq!(single, expected, "fold {fold}");
                    assert_eq!(packet, expected, "fold {fold}");
                }
            }
        }
        // Folding removes the nodes of two or three leaves.
        assert!(tree(&boxes, 3).nodes.len() < tree(&boxes, 1).nodes.len() * 3 / 4);
    }

    /// Past its fixed entries the stack spills to the heap and still pops every entry, in
    /// the order pushed, reversed.
    #[test]
    fn the_stack_spills_and_keeps_every_entry() {
        fn check<const N: usize>() {
            let mut stack = Stack::<N>::new();
            for k in 0..5 * N as u32 + 3 {
                stack.push((k, k as f32));
            }
            for k in (0..5 * N as u32 + 3).rev() {
                assert_eq!(stack.pop(), Some((k, k as f32)));
            }
            assert_eq!(stack.pop(), None);
        }
        check::<STACK>();
        check::<SHALLOW_STACK>();
    }

    /// Leaf codes name the blocks they were given.
    #[test]
    fn leaf_codes_round_trip() {
        for (first, count) in [(0, 1), (7, 4), (MAX_BLOCK, 16), (123_456, 9)] {
            let code = LEAF | (count - 1) << COUNT_SHIFT | first;
            assert_eq!(Bvh4::leaf_range(code), (first, count));
        }
    }
}
