//! Shadow beams: one query for all the shadow rays of an area light from one point.
//!
//! Every shadow ray of one light's sample set leaves the same point and ends on the light,
//! so all of them lie inside the pyramid whose apex is the point and whose base is a quad
//! around the light (the light's [`beam_base`](crate::shading::Light::beam_base)). One
//! traversal of the top-level BVH with that pyramid gathers the few primitives that could
//! block any of the rays; each ray then tests only those, and when there are none (most
//! of a lit floor) the whole set is unoccluded without a single ray traversal. The test
//! is conservative (a primitive is dropped only when its bounds are outside one of the
//! pyramid's planes, with slack), so every ray gets exactly the answer a full traversal
//! would give.

use crate::bvh::Bvh4;

use crate::math::{Aabb, Vec3A};

/// The pyramid with apex at a shading point and a quad around a light as its base.
#[derive(Clone, Copy, Debug)]
pub struct Beam {
    /// Apex, then the four base corners.
    vertices: [Vec3A; 5],
    /// Bounding box of the vertices.
    lo: Vec3A,
    hi: Vec3A,
    /// Outward unit normals and a point on each plane: `x` is outside plane `k` when
    /// `normals[k]·(x - points[k]) > 0`.
    normals: [Vec3A; 5],
    points: [Vec3A; 5],
    /// Distance by which bounds must clear a plane to be culled (covers rounding in the
    /// ray and shape tests).
    slack: f32,
}

impl Beam {
    /// The pyramid from `apex` over the quad `base` (corners in order around it); `None`
    /// when it is degenerate (the apex in the quad's plane, or a collapsed quad), in which
    /// case the caller traces each ray on its own.
    pub fn new(apex: Vec3A, base: [Vec3A; 4]) -> Option<Beam> {
        let vertices = [apex, base[0], base[1], base[2], base[3]];
        let mut lo = apex;
        let mut hi = apex;
        let mut scale = apex.abs().max_element();
        for c in base {
            lo = lo.min(c);
            hi = hi.max(c);
            scale = scale.max(c.abs().max_element());
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return None;
        }
        let slack = 1e-4 * scale.max((hi - lo).max_element());
        let centroid = (base[0] + base[1] + base[2] + base[3]) * 0.25;
        let mut normals = [Vec3A::ZERO; 5];
        let mut points = [apex; 5];
        for k in 0..4 {
            let n = (base[k] - apex).cross(base[(k + 1) % 4] - apex);
            let len = n.length();
            if len <= 0.0 || len.is_nan() {
                return None;
            }
            let mut n = n / len;
            if n.dot(centroid - apex) > 0.0 {
                n = -n;
            }
            // Every base corner must be inside (a convex, consistently ordered quad).
            if base.iter().any(|c| n.dot(*c - apex) > slack) {
                return None;
            }
            normals[k] = n;
        }
        let n = (base[1] - base[0]).cross(base[3] - base[0]);
        let len = n.length();
        if len <= 0.0 || len.is_nan() {
            return None;
        }
        let mut n = n / len;
        if n.dot(apex - centroid) > 0.0 {
            n = -n;
        }
        if n.dot(centroid - apex) <= slack {
            // The apex (nearly) in the base's plane: the pyramid is flat.
            return None;
        }
        normals[4] = n;
        points[4] = centroid;
        Some(Beam {
            vertices,
            lo,
            hi,
            normals,
            points,
            slack,
        })
    }

    /// False only if no point of `b` is inside the pyramid (conservative).
    #[inline]
    pub fn overlaps(&self, b: &Aabb) -> bool {
        let bmin: Vec3A = b.min;
        let bmax: Vec3A = b.max;
        let s = Vec3A::splat(self.slack);
        if (bmin - s).cmpgt(self.hi).any() || (bmax + s).cmplt(self.lo).any() {
            return false;
        }
        for k in 0..5 {
            let n = self.normals[k];
            // The box's corner deepest inside the plane, relative to a point on it. The
            // dot product's rounding grows with its terms (a huge box far from the beam):
            // the bound γ·Σ|nᵢdᵢ| is added to the slack, so no box is culled by rounding.
            let d = Vec3A::select(n.cmpgt(Vec3A::ZERO), bmin, bmax) - self.points[k];
            if n.dot(d) > self.slack + 1e-6 * n.abs().dot(d.abs()) {
                return false;
            }
        }
        true
    }

    /// False only if no segment from the apex to the base can cross the surface
    /// `side(x) = 0` of an infinite plane in the object space that `side` maps to. The
    /// apex side is taken exactly (it is computed as the ray test computes it: a ray
    /// starting on the plane's positive side can only hit it by going negative), the
    /// corners with slack.
    #[inline]
    pub fn crosses(&self, side: impl Fn(Vec3A) -> f32) -> bool {
        let apex = side(self.vertices[0]);
        if apex == 0.0 || !apex.is_finite() {
            return true;
        }
        // Scale of the (affine) object-space plane function, for the slack of the corners:
        // steps as large as the apex's coordinates, so they register however far it is.
        let v = self.vertices[0];
        let step = v.abs().max_element().max(1.0);
        let unit = (side(v + Vec3A::X * step) - apex)
            .abs()
            .max((side(v + Vec3A::Y * step) - apex).abs())
            .max((side(v + Vec3A::Z * step) - apex).abs())
            / step;
        let slack = self.slack * unit;
        self.vertices[1..]
            .iter()
            .any(|&v| side(v) * apex.signum() < slack)
    }
}

/// At most this many candidate blockers per beam; beyond it rays traverse the BVH alone
/// (testing a long list per ray would cost more than the traversal).
pub(crate) const MAX_CANDIDATES: usize = 16;

/// The primitives that may block some ray of a beam.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Candidates {
    len: usize,
    ids: [u32; MAX_CANDIDATES],
}

impl Candidates {
    /// No candidates.
    pub const EMPTY: Candidates = Candidates {
        len: 0,
        ids: [0; MAX_CANDIDATES],
    };

    /// The candidate primitive ids.
    #[inline]
    pub fn ids(&self) -> &[u32] {
        &self.ids[..self.len]
    }

    /// Adds `id`; false when full.
    #[inline]
    pub fn push(&mut self, id: u32) -> bool {
        if self.len == MAX_CANDIDATES {
            return false;
        }
        self.ids[self.len] = id;
        self.len += 1;
        true
    }
}

/// Collects into `out` the primitives of `bvh` (a [`Bvh4::collapse_single`] tree) whose
/// leaf boxes overlap `beam` and that pass `keep` (a leaf's box is its primitive's own
/// bounds unless the tree folds several into it, which only adds candidates); false if
/// there are more than fit.
pub(crate) fn gather(
    bvh: &Bvh4,
    beam: &Beam,
    out: &mut Candidates,
    keep: impl Fn(usize) -> bool,
) -> bool {
    const STACK: usize = 96;
    if bvh.nodes.is_empty() {
        return true;
    }
    let mut stack = [0u32; STACK];
    let mut top = 1;
    // Node 0 is the root.
    while top > 0 {
        top -= 1;
        let node = &bvh.nodes[stack[top] as usize];
        for child in 0..4 {
            if node.mask & (1 << child) == 0 || !beam.overlaps(&node.child_aabb(child)) {
                continue;
            }
            let code = node.child[child];
            if Bvh4::is_leaf(code) {
                let (start, count) = Bvh4::leaf_range(code);
                for id in start..start + count {
                    if keep(id as usize) && !out.push(id) {
                        return false;
                    }
                }
            } else {
                // A full stack gives up (the caller then traces each ray on its own).
                if top == STACK {
                    return false;
                }
                stack[top] = code;
                top += 1;
            }
        }
    }
    true
}
