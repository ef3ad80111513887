//! Triangle meshes with their own object-space BVH (an eight-wide [`Bvh8`]), built once
//! when the mesh is loaded and shared by every instance and every frame. Each leaf is a
//! block of up to four triangles pre-laid for the intersection (`Tri4`: a corner and
//! two edges per triangle, a SIMD lane each), so one ray tests a leaf's triangles at
//! once; triangles are stored in block order, so a hit's triangle index reads its
//! vertices and attributes directly.

use crate::bvh::{Bvh8, LEAF_SIZE, build_bvh};
use obvhs::BvhBuildParams;

use super::{LocalHit, LocalSurface, triangle};
use crate::math::{Aabb, RayPacket, Vec2, Vec3A, Vec4, dot4};
use crate::simd::Wide;
use glam::BVec4A;

/// An indexed triangle mesh in object space.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3A>,
    /// Per-vertex normals (unit) for smooth shading, or empty for flat shading.
    pub normals: Vec<Vec3A>,
    /// Per-vertex texture coordinates, or empty (barycentrics are used).
    pub uvs: Vec<Vec2>,
    /// Per-vertex authored unit tangents with their handedness in `w` (glTF's
    /// `TANGENT`), or empty (normal maps then follow the uv parametrisation).
    pub tangents: Vec<glam::Vec4>,
    /// Vertex indices per triangle, in BVH leaf order.
    pub triangles: Vec<[u32; 3]>,
    /// The object-space BVH over `triangles`; its leaves name blocks of `tris`.
    pub bvh: Bvh8,
    /// The triangles in intersection form, one block per BVH leaf block.
    tris: Vec<Tri4>,
    /// Object-space bounds.
    pub bounds: Aabb,
}

/// Why a mesh was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshError {
    /// No triangles at all.
    Empty,
    /// A position is NaN or infinite.
    NonFinite {
        /// Vertex index.
        vertex: usize,
    },
    /// A vertex's normal or tangent is zero, NaN or infinite.
    BadDirection {
        /// `normal` or `tangent`.
        attribute: &'static str,
        /// Vertex index.
        vertex: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    IndexOutOfRange {
        /// Triangle index.
        triangle: usize,
        /// The bad vertex index.
        index: u32,
        /// Number of vertices.
        vertices: usize,
    },
    /// A triangle has zero area.
    Degenerate {
        /// Triangle index.
        triangle: usize,
    },
    /// Normals or UVs are given but not one per vertex.
    AttributeCount {
        /// `normals` or `uvs`.
        attribute: &'static str,
        /// How many were given.
        got: usize,
        /// Number of vertices.
        vertices: usize,
    },
}

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshError::Empty => write!(f, "mesh has no triangles"),
            MeshError::NonFinite { vertex } => write!(f, "vertex {vertex} is not finite"),
            MeshError::BadDirection { attribute, vertex } => write!(
                f,
                "the {attribute} of vertex {vertex} is not a direction (zero, NaN or infinite)"
            ),
            MeshError::IndexOutOfRange {
                triangle,
                index,
                vertices,
            } => write!(
                f,
                "triangle {triangle} refers to vertex {index}, but there are only {vertices} vertices"
            ),
            MeshError::Degenerate { triangle } => {
                write!(f, "triangle {triangle} is degenerate (zero area)")
            }
            MeshError::AttributeCount {
                attribute,
                got,
                vertices,
            } => write!(
                f,
                "{got} {attribute} given for {vertices} vertices (need one per vertex)"
            ),
        }
    }
}

/// Triangles from which a mesh's checks, boxes and triangle order are made on all
/// threads: on the bench's 1.31M triangles those took 50-55 ms of a 300 ms build on one.
const PARALLEL_CHECK: usize = 100_000;

/// Blocks per piece of the parallel layout of a large mesh's triangles.
const LAYOUT_RUN: usize = 4096;

impl Mesh {
    /// Validates the data and builds the object-space BVH.
    pub fn new(
        positions: Vec<Vec3A>,
        normals: Vec<Vec3A>,
        uvs: Vec<Vec2>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Mesh, MeshError> {
        if triangles.is_empty() {
            return Err(MeshError::Empty);
        }
        use rayon::prelude::*;
        let n = positions.len();
        // Large meshes are checked on all threads; `position_first` finds the first
        // offender whatever the thread count, so the error is the one-thread walk's.
        let parallel = triangles.len() >= PARALLEL_CHECK;
        let first = |bad: &(dyn Fn(usize) -> bool + Sync), len: usize| {
            if parallel {
                (0..len).into_par_iter().position_first(bad)
            } else {
                (0..len).position(bad)
            }
        };
        if let Some(vertex) = first(&|i| !positions[i].is_finite(), n) {
            return Err(MeshError::NonFinite { vertex });
        }
        for (attribute, got) in [("normals", normals.len()), ("uvs", uvs.len())] {
            if got != 0 && got != n {
                return Err(MeshError::AttributeCount {
                    attribute,
                    got,
                    vertices: n,
                });
            }
        }
        let bad_normal = |i: usize| !normals[i].is_finite() || normals[i] == Vec3A::ZERO;
        if let Some(vertex) = first(&bad_normal, normals.len()) {
            return Err(MeshError::BadDirection {
                attribute: "normal",
                vertex,
            });
        }
        // Huge normals are scaled down first (their squared length would overflow).
        let unit = |v: Vec3A| {
            if v.length_squared().is_finite() {
                v.normalize()
            } else {
                (v / v.abs().max_element()).normalize()
            }
        };
        let normals: Vec<Vec3A> = if parallel {
            normals.into_par_iter().map(unit).collect()
        } else {
            normals.into_iter().map(unit).collect()
        };
        let corners = |tri: &[u32; 3]| tri.map(|k| positions[k as usize]);
        let out_of_range = |tri: &[u32; 3]| tri.iter().find(|&&k| k as usize >= n).copied();
        let bad_triangle = |i: usize| {
            let tri = &triangles[i];
            out_of_range(tri).is_some() || {
                let [a, b, c] = corners(tri);
                triangle::normal(a, b, c).is_none()
            }
        };
        if let Some(i) = first(&bad_triangle, triangles.len()) {
            return Err(match out_of_range(&triangles[i]) {
                Some(index) => MeshError::IndexOutOfRange {
                    triangle: i,
                    index,
                    vertices: n,
                },
                None => MeshError::Degenerate { triangle: i },
            });
        }
        let bounds = |tri: &[u32; 3]| Aabb::from_points(&corners(tri));
        let aabbs: Vec<Aabb> = if parallel {
            triangles.par_iter().map(bounds).collect()
        } else {
            triangles.iter().map(bounds).collect()
        };
        // obvhs's "fast" PLOC (search distance 6, light reinsertion): on the bench's 1.3M
        // triangles it builds in 400-415 ms against "medium"'s 490-520 and traces as fast
        // (docs/PERFORMANCE.md).
        let bvh = build_bvh::<8>(&aabbs, BvhBuildParams::fast_build());
        // Triangles in block order; each block's lanes name them in that order. The
        // blocks are laid out in parallel, each from where the blocks before it end.
        let mut starts = Vec::with_capacity(bvh.blocks.len());
        let mut end = 0u32;
        for block in &bvh.blocks {
            starts.push(end);
            end += block.iter().filter(|&&i| i != u32::MAX).count() as u32;
        }
        assert_eq!(end as usize, triangles.len(), "every triangle in one block");
        let all = &triangles;
        let in_block = |block: &[u32; LEAF_SIZE]| {
            (*block)
                .into_iter()
                .filter(|&i| i != u32::MAX)
                .map(move |i| all[i as usize])
        };
        let ordered: Vec<[u32; 3]> = if parallel {
            // Written in place, runs of blocks on all threads (collected, the pieces
            // would be copied together on one): a zeroed vector takes fresh pages,
            // which the writers touch first.
            let mut ordered = vec![[0u32; 3]; triangles.len()];
            let mut rest = &mut ordered[..];
            let mut runs = Vec::new();
            for (blocks, first) in bvh
                .blocks
                .chunks(LAYOUT_RUN)
                .zip(starts.iter().step_by(LAYOUT_RUN))
            {
                let next = starts.get(runs.len() * LAYOUT_RUN + blocks.len()).copied();
                let len = next.unwrap_or(end) - first;
                let (run, tail) = std::mem::take(&mut rest).split_at_mut(len as usize);
                runs.push((blocks, run));
                rest = tail;
            }
            runs.into_par_iter().for_each(|(blocks, run)| {
                for (slot, tri) in run.iter_mut().zip(blocks.iter().flat_map(in_block)) {
                    *slot = tri;
                }
            });
            ordered
        } else {
            bvh.blocks.iter().flat_map(in_block).collect()
        };
        let tris = bvh
            .blocks
            .par_iter()
            .zip(&starts)
            .map(|(block, &start)| {
                let mut next = start;
                Tri4::new(block.map(|i| {
                    (i != u32::MAX).then(|| {
                        next += 1;
                        let tri = triangles[i as usize];
                        (next - 1, tri.map(|k| positions[k as usize]))
                    })
                }))
            })
            .collect();
        let bounds = bvh.bounds;
        Ok(Mesh {
            positions,
            normals,
            uvs,
            tangents: Vec::new(),
            triangles: ordered,
            bvh,
            tris,
            bounds,
        })
    }

    /// This mesh with per-vertex tangents (xyz a direction, w the handedness ±1), one per
    /// vertex; a zero or non-finite tangent is refused like a bad normal.
    pub fn with_tangents(mut self, tangents: Vec<glam::Vec4>) -> Result<Mesh, MeshError> {
        if tangents.len() != self.positions.len() {
            return Err(MeshError::AttributeCount {
                attribute: "tangents",
                got: tangents.len(),
                vertices: self.positions.len(),
            });
        }
        if let Some(vertex) = tangents
            .iter()
            .position(|t| !t.is_finite() || t.truncate().length_squared() == 0.0)
        {
            return Err(MeshError::BadDirection {
                attribute: "tangent",
                vertex,
            });
        }
        self.tangents = tangents
            .into_iter()
            .map(|t| {
                t.truncate()
                    .normalize()
                    .extend(if t.w < 0.0 { -1.0 } else { 1.0 })
            })
            .collect();
        Ok(self)
    }

    #[inline(always)]
    pub(crate) fn corners(&self, i: usize) -> [Vec3A; 3] {
        self.triangles[i].map(|k| self.positions[k as usize])
    }

    /// The hit record of ray `(o, d)` on triangle `i` at distance `t`: barycentrics
    /// computed once for the winning triangle (shared by [`Mesh::intersect`] and packets).
    #[inline]
    pub fn hit_record(&self, i: u32, o: Vec3A, d: Vec3A, t: f32) -> LocalHit {
        let [a, b, c] = self.corners(i as usize);
        let (b1, b2) = triangle::barycentrics(o, d, a, b, c);
        LocalHit {
            t,
            b1: b1.clamp(0.0, 1.0),
            b2: b2.clamp(0.0, 1.0 - b1.clamp(0.0, 1.0)),
            sub: i,
        }
    }

    /// Nearest hit in `(0, t_max)`; `sub` is the triangle index (BVH order). The walk
    /// tests a node's eight boxes in AVX2 lanes where the CPU has them
    /// ([`crate::cpu`]), else in two SSE registers: the same walk either way.
    #[inline]
    pub fn intersect(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit> {
        crate::cpu::mesh_nearest_from(self, 0, o, d, t_max)
            .map(|(t, tri)| self.hit_record(tri, o, d, t))
    }

    /// The nearest hit in `(0, t_max)` below BVH node `start` (0: the whole mesh): its
    /// distance and triangle, with the nodes' lanes in `L`.
    #[inline(always)]
    pub(crate) fn nearest_from<L: Wide>(
        &self,
        start: u32,
        o: Vec3A,
        d: Vec3A,
        t_max: f32,
    ) -> Option<(f32, u32)> {
        let ray = Ray1::new(o, d);
        let mut best = (f32::INFINITY, u32::MAX);
        let found =
            self.bvh
                .traverse_from::<false, L>(start, o, d, t_max, |first, blocks, mut t| {
                    let mut hit = f32::INFINITY;
                    for tri in &self.tris[first as usize..(first + blocks) as usize] {
                        if let Some((h, id)) = tri.nearest(&ray, t) {
                            (t, hit, best) = (h, h, (h, id));
                        }
                    }
                    hit
                });
        found.then_some(best)
    }

    /// The first triangle found that is hit in `(0, t_max)` (any hit, not the nearest:
    /// traversal stops there), walked as [`Mesh::intersect`] is.
    #[inline]
    pub fn occluder(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<u32> {
        crate::cpu::mesh_occluder_from(self, 0, o, d, t_max)
    }

    /// [`Mesh::occluder`] below BVH node `start` (0: the whole mesh), with the nodes'
    /// lanes in `L`.
    #[inline(always)]
    pub(crate) fn occluder_from<L: Wide>(
        &self,
        start: u32,
        o: Vec3A,
        d: Vec3A,
        t_max: f32,
    ) -> Option<u32> {
        let ray = Ray1::new(o, d);
        let mut found = None;
        self.bvh
            .traverse_from::<true, L>(start, o, d, t_max, |first, blocks, t| {
                for tri in &self.tris[first as usize..(first + blocks) as usize] {
                    let lanes = tri.hits(&ray, t);
                    if lanes != 0 {
                        found = Some(tri.id[lanes.trailing_zeros() as usize]);
                        return 0.0;
                    }
                }
                f32::INFINITY
            });
        found
    }

    /// Calls `f` with the corners of every triangle hit in `(0, t_max)`, in the BVH's
    /// traversal order (one traversal that accepts no hit, so visits them all).
    #[inline]
    pub fn for_each_crossing(&self, o: Vec3A, d: Vec3A, t_max: f32, mut f: impl FnMut([Vec3A; 3])) {
        let ray = Ray1::new(o, d);
        self.bvh.traverse::<true>(o, d, t_max, |first, blocks, t| {
            for tri in &self.tris[first as usize..(first + blocks) as usize] {
                let mut lanes = tri.hits(&ray, t);
                while lanes != 0 {
                    f(self.corners(tri.id[lanes.trailing_zeros() as usize] as usize));
                    lanes &= lanes - 1;
                }
            }
            f32::INFINITY
        });
    }

    /// True if triangle `i` is hit in `(0, t_max)`.
    #[inline]
    pub fn triangle_hit(&self, i: u32, o: Vec3A, d: Vec3A, t_max: f32) -> bool {
        let [a, b, c] = self.corners(i as usize);
        triangle::intersect_t(o, d, a, b, c, t_max) < t_max
    }

    /// Surface at a hit: interpolated point, flat geometric normal, interpolated shading
    /// normal when the mesh has normals, interpolated UVs when it has them.
    #[inline]
    pub fn surface(&self, hit: &LocalHit) -> LocalSurface {
        let i = hit.sub as usize;
        let v = self.corners(i);
        let mut s = triangle::surface(&v, hit);
        let idx = self.triangles[i].map(|k| k as usize);
        let b0 = 1.0 - hit.b1 - hit.b2;
        if !self.normals.is_empty() {
            let n = self.normals[idx[0]] * b0
                + self.normals[idx[1]] * hit.b1
                + self.normals[idx[2]] * hit.b2;
            let n = n.normalize_or(s.n_geom);
            // Keep the geometric normal on the side the authored normals point to.
            if n.dot(s.n_geom) < 0.0 {
                s.n_geom = -s.n_geom;
            }
            s.n_shading = n;
        }
        if !self.uvs.is_empty() {
            let t = idx.map(|k| self.uvs[k]);
            s.uv = t[0] * b0 + t[1] * hit.b1 + t[2] * hit.b2;
            // Tangents from the uv parametrisation: [dpdu dpdv] [duv1 duv2] = [e1 e2].
            let (d1, d2) = (t[1] - t[0], t[2] - t[0]);
            let det = d1.x * d2.y - d1.y * d2.x;
            if det.abs() > 1e-12 {
                let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
                let inv = 1.0 / det;
                s.dpdu = (e1 * d2.y - e2 * d1.y) * inv;
                s.dpdv = (e2 * d1.x - e1 * d2.x) * inv;
            }
        }
        if !self.tangents.is_empty() {
            let t = idx.map(|k| self.tangents[k]);
            let xyz = t[0].truncate() * b0 + t[1].truncate() * hit.b1 + t[2].truncate() * hit.b2;
            if xyz.length_squared() > 1e-12 {
                s.tangent = xyz.normalize().extend(t[0].w);
            }
        }
        s
    }

    /// The nearest hits of the rays of `rays` (object space; lanes with a negative `t`
    /// take no part) in `(0, t)`: each hit lane's `t` shortened to its hit and its
    /// triangle in `tri`. A subtree that at most a quarter of the lanes reach is
    /// walked by those rays one at a time.
    #[inline(always)]
    pub(crate) fn nearest_packet<L: Wide>(&self, rays: &mut RayPacket<L>, tri: &mut [u32]) {
        self.nearest_packet_with(rays, tri, switch(L::LANES));
    }

    /// [`Mesh::nearest_packet`] switching to single rays at `switch` lanes.
    #[inline(always)]
    fn nearest_packet_with<L: Wide>(&self, rays: &mut RayPacket<L>, tri: &mut [u32], switch: u32) {
        self.bvh.traverse_hybrid(
            rays,
            switch,
            tri,
            #[inline(always)]
            |tri, first, blocks, rays, _| {
                for block in first..first + blocks {
                    self.block_packet(block, rays, tri);
                }
            },
            #[inline(always)]
            |tri, code, lanes, rays| {
                for_each_lane(
                    lanes,
                    rays,
                    #[inline(always)]
                    |k, o, d, t| {
                        crate::cpu::mesh_nearest_from(self, code, o, d, t).map(|(h, id)| {
                            tri[k] = id;
                            h
                        })
                    },
                );
            },
        );
    }

    /// The lanes of `rays` (object space; lanes with a negative `t` take no part) that
    /// some triangle blocks in `(0, t)`: an any-hit walk of the packet, each blocked
    /// lane leaving it (its `t` set to -1); subtrees handed to single rays as in
    /// [`Mesh::nearest_packet`].
    #[inline(always)]
    pub(crate) fn blocked_packet<L: Wide>(&self, rays: &mut RayPacket<L>) -> u32 {
        self.blocked_packet_with(rays, switch(L::LANES))
    }

    /// [`Mesh::blocked_packet`] switching to single rays at `switch` lanes.
    #[inline(always)]
    fn blocked_packet_with<L: Wide>(&self, rays: &mut RayPacket<L>, switch: u32) -> u32 {
        let mut blocked = 0;
        self.bvh.traverse_hybrid(
            rays,
            switch,
            &mut blocked,
            #[inline(always)]
            |blocked, first, blocks, rays, _| {
                for block in first..first + blocks {
                    let mut tri = [u32::MAX; 8];
                    self.block_packet(block, rays, &mut tri[..L::LANES]);
                    let hit = (0..L::LANES).fold(0, |b, k| b | ((tri[k] != u32::MAX) as u32) << k);
                    if hit != 0 {
                        *blocked |= hit;
                        rays.t = L::select(hit, L::splat(-1.0), rays.t);
                    }
                }
            },
            #[inline(always)]
            |blocked, code, lanes, rays| {
                for_each_lane(
                    lanes,
                    rays,
                    #[inline(always)]
                    |k, o, d, t| {
                        let hit = crate::cpu::mesh_occluder_from(self, code, o, d, t).is_some();
                        *blocked |= (hit as u32) << k;
                        hit.then_some(-1.0)
                    },
                );
            },
        );
        blocked
    }

    /// The triangles of leaf block `block` against the packet's rays in SIMD lanes, one
    /// triangle at a time: the single-ray test ([`triangle::intersect_t`]) with the same
    /// operations in the same order per lane, so a packet finds the same distances.
    /// Shortens `rays.t` and records the triangle index in `prim` for the lanes a
    /// triangle hits.
    #[inline(always)]
    pub(crate) fn block_packet<L: Wide>(
        &self,
        block: u32,
        rays: &mut RayPacket<L>,
        prim: &mut [u32],
    ) {
        let tri = &self.tris[block as usize];
        for k in 0..LEAF_SIZE {
            let i = tri.id[k];
            if i == u32::MAX {
                continue;
            }
            // A function, not a closure (see `cpu.rs`: the AVX2 walks instantiate this).
            #[inline(always)]
            fn lane<L: Wide>(v: &[Vec4; 3], k: usize) -> [L; 3] {
                [L::splat(v[0][k]), L::splat(v[1][k]), L::splat(v[2][k])]
            }
            let (a, e1, e2, n) = (
                lane::<L>(&tri.v0, k),
                lane::<L>(&tri.e1, k),
                lane::<L>(&tri.e2, k),
                lane::<L>(&tri.n, k),
            );
            let cv = [a[0] - rays.o[0], a[1] - rays.o[1], a[2] - rays.o[2]];
            let r = cross_l(rays.d, cv);
            let inv_det = L::splat(1.0) / dot_l(n, rays.d);
            let u = dot_l(r, e2) * inv_det;
            let v = dot_l(r, e1) * inv_det;
            let w = L::splat(1.0) - u - v;
            let t = dot_l(n, cv) * inv_det;
            // As in the single-ray test: all three sign bits clear (so -0 is outside).
            let inside = !(u.negative() | v.negative() | w.negative());
            let hit = t.gt(L::splat(0.0)) & t.lt(rays.t) & inv_det.finite() & inside & L::ALL;
            if hit == 0 {
                continue;
            }
            rays.t = L::select(hit, t, rays.t);
            for (lane, p) in prim.iter_mut().enumerate() {
                if hit & (1 << lane) != 0 {
                    *p = i;
                }
            }
        }
    }
}

/// A ray's origin and direction in every lane, for tests against four triangles.
struct Ray1 {
    o: [Vec4; 3],
    d: [Vec4; 3],
}

impl Ray1 {
    #[inline(always)]
    fn new(o: Vec3A, d: Vec3A) -> Ray1 {
        Ray1 {
            o: splat(o),
            d: splat(d),
        }
    }
}

/// Up to four triangles laid out for the intersection (Embree's `Triangle4`): per lane a
/// corner `v0`, the edges `v0 − v1` and `v2 − v0` and their cross product, as
/// [`triangle::intersect_t`] computes them, so the lanes give its distances bit for bit. An empty lane has zero
/// edges, which no ray hits (its determinant is zero).
#[derive(Clone, Copy, Debug)]
struct Tri4 {
    v0: [Vec4; 3],
    e1: [Vec4; 3],
    e2: [Vec4; 3],
    /// The normals `e1 × e2`, as the test computes them (stored: a packet would
    /// otherwise compute each triangle's in every lane, and a single ray each block's).
    n: [Vec4; 3],
    /// Per lane, the triangle's index in `Mesh::triangles` (`u32::MAX`: empty).
    id: [u32; 4],
}

impl Tri4 {
    /// The block of the given lanes' triangles (index and corners).
    fn new(lanes: [Option<(u32, [Vec3A; 3])>; 4]) -> Tri4 {
        let mut tri = Tri4 {
            v0: [Vec4::ZERO; 3],
            e1: [Vec4::ZERO; 3],
            e2: [Vec4::ZERO; 3],
            n: [Vec4::ZERO; 3],
            id: [u32::MAX; 4],
        };
        for (k, lane) in lanes.iter().enumerate() {
            let Some((id, [a, b, c])) = *lane else {
                continue;
            };
            let (e1, e2) = (a - b, c - a);
            let n = e1.cross(e2);
            for axis in 0..3 {
                tri.v0[axis][k] = a[axis];
                tri.e1[axis][k] = e1[axis];
                tri.e2[axis][k] = e2[axis];
                tri.n[axis][k] = n[axis];
            }
            tri.id[k] = id;
        }
        tri
    }

    /// Per lane, the distance of the ray's hit and (bit k for lane k) the lanes hit in
    /// `(0, t_max)`.
    #[inline(always)]
    fn distances(&self, r: &Ray1, t_max: f32) -> (Vec4, u32) {
        let n = self.n;
        let c = [
            self.v0[0] - r.o[0],
            self.v0[1] - r.o[1],
            self.v0[2] - r.o[2],
        ];
        let rc = cross_l(r.d, c);
        let inv_det = Vec4::ONE / dot4(n, r.d);
        let u = dot4(rc, self.e2) * inv_det;
        let v = dot4(rc, self.e1) * inv_det;
        let w = Vec4::ONE - u - v;
        let t = dot4(n, c) * inv_det;
        let inside = !(u.is_negative_bitmask() | v.is_negative_bitmask() | w.is_negative_bitmask());
        let hit = (t.cmpgt(Vec4::ZERO) & t.cmplt(Vec4::splat(t_max)) & inv_det.is_finite_mask())
            .bitmask()
            & inside
            & 0xf;
        (t, hit)
    }

    /// The lanes whose triangles the ray hits in `(0, t_max)`.
    #[inline(always)]
    fn hits(&self, r: &Ray1, t_max: f32) -> u32 {
        self.distances(r, t_max).1
    }

    /// The nearest hit in `(0, t_max)`: its distance and triangle (the lowest lane of
    /// equals, as a test of the lanes in order would keep).
    #[inline(always)]
    fn nearest(&self, r: &Ray1, t_max: f32) -> Option<(f32, u32)> {
        let (t, hit) = self.distances(r, t_max);
        if hit == 0 {
            return None;
        }
        let t = Vec4::select(lanes(hit), t, Vec4::INFINITY);
        let best = t.min_element();
        let lane = (t.cmpeq(Vec4::splat(best)).bitmask() & hit).trailing_zeros();
        Some((best, self.id[lane as usize]))
    }
}

/// Calls `f(k, origin, direction, t)` for each ray `k` of `lanes` in `rays`, setting its
/// `t` to what `f` returns (if anything): a subtree's walk ray by ray.
#[inline(always)]
fn for_each_lane<L: Wide>(
    mut lanes: u32,
    rays: &mut RayPacket<L>,
    mut f: impl FnMut(usize, Vec3A, Vec3A, f32) -> Option<f32>,
) {
    let lane = |v: &[L; 3], k: usize| Vec3A::new(v[0].lane(k), v[1].lane(k), v[2].lane(k));
    while lanes != 0 {
        let k = lanes.trailing_zeros() as usize;
        lanes &= lanes - 1;
        if let Some(t) = f(k, lane(&rays.o, k), lane(&rays.d, k), rays.t.lane(k)) {
            rays.t.set_lane(k, t);
        }
    }
}

/// A packet of `lanes` rays hands a subtree to its rays one at a time once at most a
/// quarter of them reach it (two of eight; one of four). Measured on the bench's
/// 1.31M-triangle mesh (docs/PERFORMANCE.md): at two of eight, camera packets take 12 %
/// fewer instructions and shadow packets 23 % fewer; handing over sooner saves more
/// instructions but loses more to the nodes each ray then fetches alone.
#[inline(always)]
fn switch(lanes: usize) -> u32 {
    lanes as u32 / 4
}

/// The lanes of bit mask `bits` (bit k for lane k) as a SIMD mask.
#[inline(always)]
fn lanes(bits: u32) -> BVec4A {
    BVec4A::new(bits & 1 != 0, bits & 2 != 0, bits & 4 != 0, bits & 8 != 0)
}

#[inline(always)]
fn cross_l<L: Wide>(a: [L; 3], b: [L; 3]) -> [L; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `a·b` lane by lane (lanes as rays).
#[inline(always)]
fn dot_l<L: Wide>(a: [L; 3], b: [L; 3]) -> L {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn splat(v: Vec3A) -> [Vec4; 3] {
    [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Ray;
    use crate::simd::Pair;

    /// A grid of `side` by `side` quads, two triangles each, over a wavy surface.
    fn grid(side: u32) -> (Vec<Vec3A>, Vec<[u32; 3]>) {
        let v = side + 1;
        let positions = (0..v * v)
            .map(|k| {
                let (x, z) = ((k % v) as f32, (k / v) as f32);
                Vec3A::new(x, (x * 0.3).sin() + (z * 0.2).cos(), z)
            })
            .collect();
        let mut triangles = Vec::new();
        for j in 0..side {
            for i in 0..side {
                let k = j * v + i;
                triangles.push([k, k + 1, k + v + 1]);
                triangles.push([k, k + v + 1, k + v]);
            }
        }
        (positions, triangles)
    }

    /// A mesh large enough to be checked and ordered on all threads keeps its triangles
    /// in the blocks' order, and its errors name the first offender, as a small mesh's
    /// one-thread checks do.
    #[test]
    fn large_meshes_are_checked_and_ordered_as_small_ones() {
        let (p, t) = grid(230);
        assert!(t.len() >= PARALLEL_CHECK, "{} triangles", t.len());
        let mesh = Mesh::new(p.clone(), vec![], vec![], t.clone()).unwrap();
        let in_blocks: Vec<[u32; 3]> = mesh
            .bvh
            .blocks
            .iter()
            .flatten()
            .filter(|&&i| i != u32::MAX)
            .map(|&i| t[i as usize])
            .collect();
        assert_eq!(mesh.triangles, in_blocks);
        let new = |p: Vec<Vec3A>, n: Vec<Vec3A>, t: Vec<[u32; 3]>| {
            Mesh::new(p, n, vec![], t).map(|_| ()).unwrap_err()
        };
        let mut bad = p.clone();
        bad[40_000].y = f32::NAN;
        bad[30_000].x = f32::INFINITY;
        assert_eq!(
            new(bad, vec![], t.clone()),
            MeshError::NonFinite { vertex: 30_000 }
        );
        let mut normals = vec![Vec3A::Y; p.len()];
        normals[45_000] = Vec3A::ZERO;
        normals[20_000] = Vec3A::splat(f32::NAN);
        assert_eq!(
            new(p.clone(), normals, t.clone()),
            MeshError::BadDirection {
                attribute: "normal",
                vertex: 20_000
            }
        );
        // A triangle with a vertex out of range before a degenerate one, and the other
        // way round.
        let mut tris = t.clone();
        tris[90_000] = [1, 1, 2];
        tris[60_000][2] = u32::MAX;
        assert_eq!(
            new(p.clone(), vec![], tris.clone()),
            MeshError::IndexOutOfRange {
                triangle: 60_000,
                index: u32::MAX,
                vertices: p.len()
            }
        );
        tris[50_000] = [7, 8, 7];
        assert_eq!(
            new(p.clone(), vec![], tris),
            MeshError::Degenerate { triangle: 50_000 }
        );
    }

    /// Packets of four and eight rays find the single rays' nearest distances and
    /// blocked lanes whatever the lane count at which they hand subtrees to single rays
    /// (0: never; the packet's width: from the root), for coherent rays (which keep
    /// together deep into the tree) and unrelated ones (which part at once).
    #[test]
    fn packets_agree_with_single_rays_at_every_switch() {
        fn check<L: Wide>(mesh: &Mesh, unit: &mut impl FnMut() -> f32) -> (u32, u32) {
            let (mut hits, mut blocked) = (0, 0);
            let point = |r: f32, unit: &mut dyn FnMut() -> f32| {
                Vec3A::new(unit() - 0.5, unit() - 0.5, unit() - 0.5) * 2.0 * r
            };
            for i in 0..600 {
                let o = point(3.0, unit);
                let aim = point(0.8, unit);
                let rays: Vec<Ray> = (0..L::LANES)
                    .map(|k| {
                        let (o, d) = if i % 2 == 0 {
                            let jitter = Vec3A::new((k % 4) as f32, (k / 4) as f32, 0.0) * 0.004;
                            (o, aim - o + jitter)
                        } else {
                            let o = point(3.0, unit);
                            (o, point(0.8, unit) - o)
                        };
                        let mut ray = Ray::new(o, d, 0.0);
                        if k % 3 == 2 {
                            ray.t_max = 0.2 + unit() * 0.8;
                        }
                        ray
                    })
                    .collect();
                let single: Vec<Option<(f32, u32)>> = rays
                    .iter()
                    .map(|r| mesh.nearest_from::<Pair>(0, r.origin, r.dir + 0.0, r.t_max))
                    .collect();
                let occluded = rays.iter().enumerate().fold(0, |b, (k, r)| {
                    let hit = mesh.occluder_from::<Pair>(0, r.origin, r.dir + 0.0, r.t_max);
                    b | (hit.is_some() as u32) << k
                });
                for switch in 0..=L::LANES as u32 {
                    let mut packet = RayPacket::<L>::of(&rays);
                    let mut tri = [u32::MAX; 8];
                    mesh.nearest_packet_with(&mut packet, &mut tri[..L::LANES], switch);
                    for (k, s) in single.iter().enumerate() {
                        let got = (tri[k] != u32::MAX).then(|| packet.t.lane(k));
                        assert_eq!(got, s.map(|s| s.0), "ray {i} lane {k} switch {switch}");
                    }
                    let mut packet = RayPacket::<L>::of(&rays);
                    assert_eq!(
                        mesh.blocked_packet_with(&mut packet, switch),
                        occluded,
                        "ray {i} switch {switch}"
                    );
                }
                hits += single.iter().filter(|s| s.is_some()).count() as u32;
                blocked += occluded.count_ones();
            }
            (hits, blocked)
        }
        let data = crate::geometry::generate::icosphere(4);
        let mesh = Mesh::new(data.positions, data.normals, data.uvs, data.triangles).unwrap();
        let mut rng = fastrand::Rng::with_seed(0x2545_f491);
        let mut unit = move || rng.f32();
        for (lanes, (hits, blocked)) in [
            (4, check::<Vec4>(&mesh, &mut unit)),
            (8, check::<Pair>(&mesh, &mut unit)),
        ] {
            let rays = 600 * lanes;
            assert!(hits > rays / 3 && hits < rays, "{hits} of {rays} hit");
            assert_eq!(blocked, hits, "a ray is blocked where it hits");
        }
    }
}
