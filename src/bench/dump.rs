//! `kinescope bench --dump DIR`: the bench's ray-pass scenes as plain binary files, for a
//! peer renderer to trace exactly the same rays over exactly the same triangles
//! (`benches/peers/embree/` reads them). Per scene, a folder (`instanced/`, `one-mesh/`)
//! holding, all little-endian:
//!
//! - `triangles.bin`: the world-space triangles, 9 `f32` each (`v0`, `v1`, `v2`, each
//!   `x y z`), in the order Kinescope numbers them: instance by instance in leaf order,
//!   each instance's triangles in its mesh's order;
//! - `camera.rays`, `bounce.rays`, `shadow.rays`: the rays of each pass, 8 `f32` each
//!   (origin `x y z`, direction `x y z` of unit length up to rounding, `t_max`, time);
//!   a ray hits what lies at a distance in `(0, t_max)`;
//! - `camera.hits`, `bounce.hits`: Kinescope's nearest hit of each ray, an `f32` distance
//!   and a `u32` triangle index, or `inf` and `u32::MAX` for a miss;
//! - `shadow.hits`: per shadow ray a `u32`, 1 if something lies in `(0, t_max)`, else 0.
//!
//! The camera packets of the bench are the camera rays in groups of consecutive rays.

use std::path::Path;

use crate::accel::{Geometry, Kind, Occluder};
use crate::error::{Error, Result};
use crate::math::Ray;
use crate::output::write_atomic;

use super::RaySets;

/// A miss in a `.hits` file.
pub const MISS: u32 = u32::MAX;

/// For each mesh instance in leaf order, the index of its first triangle in the dumped
/// list (the order of `super::world_triangles`).
fn first_triangles(geom: &Geometry) -> Vec<u32> {
    let mut first = Vec::with_capacity(geom.meshes.len());
    let mut n = 0u32;
    for m in &geom.meshes {
        first.push(n);
        n += m.shape.triangles.len() as u32;
    }
    first
}

/// The nearest hit of `r` as (distance, triangle index in the dumped list).
pub fn nearest(geom: &Geometry, first: &[u32], r: &Ray) -> (f32, u32) {
    let Some(hit) = geom.intersect(r) else {
        return (f32::INFINITY, MISS);
    };
    let leaf = geom.leaves[hit.prim as usize];
    match leaf.kind() {
        Kind::Mesh => (hit.local.t, first[leaf.index()] + hit.local.sub),
        // The ray-pass scenes hold meshes only; anything else would be a bug here.
        _ => (hit.local.t, MISS - 1),
    }
}

fn rays_bytes(rays: &[Ray]) -> Vec<u8> {
    let mut out = Vec::with_capacity(rays.len() * 32);
    for r in rays {
        for x in [
            r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, r.t_max, r.time,
        ] {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    out
}

/// Writes one scene's triangles, rays and Kinescope's hits into `dir` (created).
pub fn dump_scene(
    dir: &Path,
    geom: &Geometry,
    triangles: &[obvhs::triangle::Triangle],
    sets: &RaySets,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut tris = Vec::with_capacity(triangles.len() * 36);
    for t in triangles {
        for v in [t.v0, t.v1, t.v2] {
            for x in [v.x, v.y, v.z] {
                tris.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    write_atomic(&dir.join("triangles.bin"), &tris)?;
    let first = first_triangles(geom);
    for (name, rays) in [("camera", &sets.camera), ("bounce", &sets.bounce)] {
        write_atomic(&dir.join(format!("{name}.rays")), &rays_bytes(rays))?;
        let mut hits = Vec::with_capacity(rays.len() * 8);
        for r in rays.iter() {
            let (t, prim) = nearest(geom, &first, r);
            hits.extend_from_slice(&t.to_le_bytes());
            hits.extend_from_slice(&prim.to_le_bytes());
        }
        write_atomic(&dir.join(format!("{name}.hits")), &hits)?;
    }
    write_atomic(&dir.join("shadow.rays"), &rays_bytes(&sets.shadow))?;
    let mut cache = Occluder::NONE;
    let mut hits = Vec::with_capacity(sets.shadow.len() * 4);
    for r in &sets.shadow {
        hits.extend_from_slice(&u32::from(geom.occluded(r, &mut cache)).to_le_bytes());
    }
    write_atomic(&dir.join("shadow.hits"), &hits)
}
