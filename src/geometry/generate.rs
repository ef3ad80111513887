//! Procedural meshes for examples, tests and benchmarks: icospheres and tori, and a
//! Wavefront OBJ writer for them.

use std::f32::consts::TAU;
use std::fmt::Write;

use crate::math::{Vec2, Vec3A};

/// Indexed triangle mesh data (before a BVH is built).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions.
    pub positions: Vec<Vec3A>,
    /// Per-vertex unit normals (may be empty).
    pub normals: Vec<Vec3A>,
    /// Per-vertex uvs (may be empty).
    pub uvs: Vec<Vec2>,
    /// Counter-clockwise triangles.
    pub triangles: Vec<[u32; 3]>,
}

/// A unit icosphere: an icosahedron with each face split into 4^`subdivisions`
/// triangles, vertices projected onto the sphere; normals are the positions.
/// `20 * 4^subdivisions` triangles.
pub fn icosphere(subdivisions: u32) -> MeshData {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3A> = [
        (-1., t, 0.),
        (1., t, 0.),
        (-1., -t, 0.),
        (1., -t, 0.),
        (0., -1., t),
        (0., 1., t),
        (0., -1., -t),
        (0., 1., -t),
        (t, 0., -1.),
        (t, 0., 1.),
        (-t, 0., -1.),
        (-t, 0., 1.),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3A::new(x, y, z).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut midpoints = std::collections::HashMap::new();
        let mut mid = |a: u32, b: u32, positions: &mut Vec<Vec3A>| -> u32 {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                positions.push(((positions[a as usize] + positions[b as usize]) * 0.5).normalize());
                positions.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(triangles.len() * 4);
        for [a, b, c] in triangles {
            let (ab, bc, ca) = (
                mid(a, b, &mut positions),
                mid(b, c, &mut positions),
                mid(c, a, &mut positions),
            );
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    MeshData {
        normals: positions.clone(),
        positions,
        uvs: Vec::new(),
        triangles,
    }
}

/// A torus around the Y axis with ring radius `major` and tube radius `minor`, `nu`
/// segments around the ring and `nv` around the tube, with normals and uvs (u around the
/// ring, v around the tube). `2 * nu * nv` triangles.
pub fn torus(major: f32, minor: f32, nu: u32, nv: u32) -> MeshData {
    let mut m = MeshData::default();
    for i in 0..=nu {
        for j in 0..=nv {
            let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
            let (cu, su) = ((u * TAU).cos(), (u * TAU).sin());
            let (cv, sv) = ((v * TAU).cos(), (v * TAU).sin());
            let n = Vec3A::new(cu * cv, sv, su * cv);
            m.positions
                .push(Vec3A::new(cu * major, 0.0, su * major) + n * minor);
            m.normals.push(n);
            m.uvs.push(Vec2::new(u, v));
        }
    }
    let row = nv + 1;
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (
                i * row + j,
                (i + 1) * row + j,
                (i + 1) * row + j + 1,
                i * row + j + 1,
            );
            m.triangles.push([a, c, b]);
            m.triangles.push([a, d, c]);
        }
    }
    m
}

/// The mesh as Wavefront OBJ text (1-based indices, `v/vt/vn` when present).
pub fn to_obj(m: &MeshData, comment: &str) -> String {
    let mut s = String::new();
    for line in comment.lines() {
        let _ = writeln!(s, "# {line}");
    }
    for p in &m.positions {
        let _ = writeln!(s, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
    }
    for t in &m.uvs {
        let _ = writeln!(s, "vt {:.6} {:.6}", t.x, t.y);
    }
    for n in &m.normals {
        let _ = writeln!(s, "vn {:.6} {:.6} {:.6}", n.x, n.y, n.z);
    }
    let (has_uv, has_n) = (!m.uvs.is_empty(), !m.normals.is_empty());
    for t in &m.triangles {
        let corner = |k: u32| match (has_uv, has_n) {
            (true, true) => format!("{0}/{0}/{0}", k + 1),
            (true, false) => format!("{0}/{0}", k + 1),
            (false, true) => format!("{0}//{0}", k + 1),
            (false, false) => format!("{}", k + 1),
        };
        let _ = writeln!(s, "f {} {} {}", corner(t[0]), corner(t[1]), corner(t[2]));
    }
    s
}
