//! Packets of rays (four, or eight on AVX2) against a mesh instance: the rays into the
//! mesh's object space, then through its eight-wide BVH together
//! ([`Bvh::traverse_packet`](crate::bvh::Bvh)), each block of four triangles tested
//! against the packet's rays (`Mesh::block_packet`). Camera rays of neighbouring pixels
//! are coherent, so a packet's rays mostly visit the same nodes.
//!
//! The lane kernels (triangle, sphere, world-space plane) repeat the single-ray tests'
//! operations in the same order, so a packet finds the same distances as single rays.

use super::{Best, Placed, to_object};
use crate::geometry::Mesh;
use crate::math::{Ray, RayPacket, Vec3A, map3, transform_lanes};
use crate::motion::Placement;
use crate::simd::Wide;

/// The nearest hits of the rays of `lanes` with mesh instance `p`, for
/// `LeafShape::hit4` and `hit_wide`: the lanes into the mesh's object space (each at its own
/// time), then through its BVH as a packet; lanes that do not reach this leaf sit out
/// with a negative range.
#[inline(always)]
pub(super) fn mesh_hit<L: Wide>(
    p: &Placed<std::sync::Arc<Mesh>>,
    rays: &[Ray],
    w: &mut RayPacket<L>,
    lanes: u32,
    out: &mut Best,
) {
    let (mut local, o, d) = to_mesh(p, rays, w, lanes);
    let mesh = &p.shape;
    let mut tri = [u32::MAX; 8];
    mesh.nearest_packet(&mut local, &mut tri[..L::LANES]);
    for (k, &tri) in tri[..L::LANES].iter().enumerate() {
        if tri != u32::MAX && out.beats(k, local.t.lane(k)) {
            let lane = |v: &[L; 3]| Vec3A::new(v[0].lane(k), v[1].lane(k), v[2].lane(k));
            let (o, d) = (lane(&o), lane(&d));
            out.set(k, mesh.hit_record(tri, o, d, local.t.lane(k)), w);
        }
    }
}

/// The lanes of `lanes` (of `rays`, `w` as a packet) that mesh instance `p` blocks in
/// `(0, t)`, for `LeafShape::blocks_wide`.
#[inline(always)]
pub(super) fn mesh_blocked<L: Wide>(
    p: &Placed<std::sync::Arc<Mesh>>,
    rays: &[Ray],
    w: &RayPacket<L>,
    lanes: u32,
) -> u32 {
    let (mut local, _, _) = to_mesh(p, rays, w, lanes);
    p.shape.blocked_packet(&mut local)
}

/// The packet `w` of `rays` in the object space of mesh instance `p` (lanes outside
/// `lanes` sitting out with a negative range), with the origins and directions as
/// `to_object` gives them ray by ray (the directions from the rays as given, before the
/// walk's `+0.0`, as the single-ray hit record takes them).
#[inline(always)]
fn to_mesh<L: Wide>(
    p: &Placed<std::sync::Arc<Mesh>>,
    rays: &[Ray],
    w: &RayPacket<L>,
    lanes: u32,
) -> (RayPacket<L>, [L; 3], [L; 3]) {
    // Unmoving instances take the packet across in lanes, moving ones ray by ray (each
    // at its own time): the same operations per lane either way.
    let (o, d) = match &p.placement {
        Placement::Static {
            object_from_world, ..
        } => {
            let d = map3([0, 1, 2], |a| L::gather(|k| rays[k].dir[a]));
            transform_lanes(object_from_world, &w.o, &d)
        }
        _ => {
            let mut obj = [(Vec3A::ZERO, Vec3A::ZERO); 8];
            for k in 0..L::LANES {
                obj[k] = to_object(&p.placement, &rays[k]);
            }
            (
                map3([0, 1, 2], |a| L::gather(|k| obj[k].0[a])),
                map3([0, 1, 2], |a| L::gather(|k| obj[k].1[a])),
            )
        }
    };
    // (+0.0 for -0.0 in the walk, as for single rays; the hit record takes `d` as is.)
    let walk_d = map3(d, |d| d + L::splat(0.0));
    let local = RayPacket {
        o,
        d: walk_d,
        inv: map3(walk_d, |d| L::splat(1.0) / d),
        t: L::select(lanes, w.t, L::splat(-1.0)),
    };
    (local, o, d)
}
