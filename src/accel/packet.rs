//! Packets of four rays against a mesh instance: the rays into the mesh's object space,
//! then through its four-wide BVH together ([`Bvh4::traverse4`](crate::bvh::Bvh4)), each
//! block of four triangles tested against the four rays (`Mesh::block4`). Camera rays
//! of neighbouring pixels are coherent, so the four mostly visit the same nodes.
//!
//! The lane kernels (triangle, sphere, world-space plane) repeat the single-ray tests'
//! operations in the same order, so a packet finds the same distances as single rays.

use super::{Best4, Placed, to_object};
use crate::geometry::Mesh;
use crate::math::{Ray, Ray4, Vec3A};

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
