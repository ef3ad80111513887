//! Triangle meshes with their own object-space BVH (obvhs CWBVH), built once when the mesh
//! is loaded and shared by every instance and every frame. Triangles are stored in BVH
//! leaf order, so traversal indexes them directly with no indirection.

use crate::bvh::build_cwbvh;
use obvhs::{BvhBuildParams, cwbvh::CwBvh};

use super::{LocalHit, LocalSurface, triangle};
use crate::math::{Aabb, Ray4, Vec2, Vec3A, Vec4, dot4};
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
    /// The object-space BVH over `triangles`.
    pub bvh: CwBvh,
    /// Object-space bounds.
    pub bounds: Aabb,
}

/// Why a mesh was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshError {
    /// No triangles at all.
    Empty,
    /// A position or normal is NaN or infinite.
    NonFinite {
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
        let n = positions.len();
        if let Some(vertex) = positions.iter().position(|p| !p.is_finite()) {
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
        if let Some(vertex) = normals
            .iter()
            .position(|p| !p.is_finite() || *p == Vec3A::ZERO)
        {
            return Err(MeshError::NonFinite { vertex });
        }
        // Huge normals are scaled down first (their squared length would overflow).
        let normals = normals
            .into_iter()
            .map(|v| {
                if v.length_squared().is_finite() {
                    v.normalize()
                } else {
                    (v / v.abs().max_element()).normalize()
                }
            })
            .collect();
        let mut aabbs = Vec::with_capacity(triangles.len());
        for (i, tri) in triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&k| k as usize >= n) {
                return Err(MeshError::IndexOutOfRange {
                    triangle: i,
                    index,
                    vertices: n,
                });
            }
            let [a, b, c] = tri.map(|k| positions[k as usize]);
            if triangle::normal(a, b, c).is_none() {
                return Err(MeshError::Degenerate { triangle: i });
            }
            aabbs.push(Aabb::from_points(&[a, b, c]));
        }
        let bvh = build_cwbvh(&aabbs, BvhBuildParams::medium_build());
        let triangles = bvh
            .primitive_indices
            .iter()
            .map(|&i| triangles[i as usize])
            .collect();
        let bounds = bvh.total_aabb;
        Ok(Mesh {
            positions,
            normals,
            uvs,
            tangents: Vec::new(),
            triangles,
            bvh,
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
            return Err(MeshError::NonFinite { vertex });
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

    /// Nearest hit in `(0, t_max)`; `sub` is the triangle index (BVH order).
    #[inline]
    pub fn intersect(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<LocalHit> {
        let ray = crate::math::bvh_ray(o, d, t_max);
        let mut hit = obvhs::ray::RayHit::none();
        if !self.bvh.ray_traverse(ray, &mut hit, |r, i| {
            let [a, b, c] = self.corners(i);
            triangle::intersect_t(r.origin, r.direction, a, b, c, r.tmax)
        }) {
            return None;
        }
        Some(self.hit_record(hit.primitive_id, o, d, hit.t))
    }

    /// The first triangle found that is hit in `(0, t_max)` (any hit, not the nearest:
    /// traversal stops there).
    #[inline]
    pub fn occluder(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<u32> {
        let ray = crate::math::bvh_ray(o, d, t_max);
        let mut found = None;
        let miss = self.bvh.ray_traverse_miss(ray, |r, i| {
            let [a, b, c] = self.corners(i);
            let t = triangle::intersect_t(r.origin, r.direction, a, b, c, r.tmax);
            if t < r.tmax {
                found = Some(i as u32);
            }
            t
        });
        if miss { None } else { found }
    }

    /// Calls `f` with the corners of every triangle hit in `(0, t_max)`, in the BVH's
    /// traversal order (one traversal that accepts no hit, so visits them all).
    #[inline]
    pub fn for_each_crossing(&self, o: Vec3A, d: Vec3A, t_max: f32, mut f: impl FnMut([Vec3A; 3])) {
        let ray = crate::math::bvh_ray(o, d, t_max);
        self.bvh.ray_traverse_miss(ray, |r, i| {
            let v = self.corners(i);
            let [a, b, c] = v;
            if triangle::intersect_t(r.origin, r.direction, a, b, c, r.tmax) < r.tmax {
                f(v);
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

    /// Triangle `i` against the four rays in SIMD lanes: the single-ray test
    /// ([`triangle::intersect_t`]) with the same operations in the same order per lane, so
    /// a packet finds the same distances. Shortens `rays.t` and records `i` in `prim` for
    /// the lanes it hits.
    #[inline(always)]
    pub(crate) fn triangle4(&self, i: u32, rays: &mut Ray4, prim: &mut [u32; 4]) {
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
        let inv_det = Vec4::ONE / dot4(n, rays.d);
        let u = dot4(r, e2) * inv_det;
        let v = dot4(r, e1) * inv_det;
        let w = Vec4::ONE - u - v;
        let t = dot4(n, cv) * inv_det;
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

#[inline(always)]
fn cross(a: [Vec4; 3], b: [Vec4; 3]) -> [Vec4; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn splat(v: Vec3A) -> [Vec4; 3] {
    [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)]
}
