//! Shapes in object space: intersection, bounds, surface frames and UVs, one file per
//! shape. Everything here is generic (a unit of work on one shape in its own coordinate
//! system); placing shapes in the world is the instance's job (see `accel` and
//! `motion::Placement`).

pub mod aabox;
pub mod generate;
pub mod mesh;
pub mod plane;
pub mod sphere;
pub mod triangle;

use std::sync::Arc;

use crate::math::{Aabb, Vec2, Vec3, Vec3A};
pub use mesh::Mesh;

/// A shape in its object space. Closed set: the renderer `match`es on it.
///
/// Every renderable entity carries one, so its fields are packed `Vec3`s (40 bytes in
/// all, not the 64 that 16-byte-aligned vectors would take: 24 MB at a million
/// entities); the frame's arrays hold the aligned forms the intersection code reads.
#[derive(Clone, Debug)]
pub enum Shape {
    /// Sphere of `radius` centred on the origin.
    Sphere {
        /// Radius (> 0).
        radius: f32,
    },
    /// Infinite plane through the origin with unit `normal`. Kept out of the BVH.
    Plane {
        /// Unit normal.
        normal: Vec3,
    },
    /// A single triangle (double-sided).
    Triangle {
        /// Corners, counter-clockwise seen from the front.
        v: [Vec3; 3],
    },
    /// Axis-aligned box between `min` and `max` in object space.
    Cuboid {
        /// Lower corner.
        min: Vec3,
        /// Upper corner.
        max: Vec3,
    },
    /// A triangle mesh with its own object-space BVH, shared by every instance.
    Mesh(Arc<Mesh>),
}

impl Shape {
    /// Object-space bounds, or `None` for unbounded shapes (planes).
    pub fn local_bounds(&self) -> Option<Aabb> {
        match self {
            Shape::Sphere { radius } => {
                Some(Aabb::new(Vec3A::splat(-*radius), Vec3A::splat(*radius)))
            }
            Shape::Plane { .. } => None,
            Shape::Triangle { v } => Some(Aabb::from_points(&v.map(Vec3A::from))),
            Shape::Cuboid { min, max } => Some(Aabb::new((*min).into(), (*max).into())),
            Shape::Mesh(m) => Some(m.bounds),
        }
    }

    /// Number of triangles (0 for analytic shapes).
    pub fn triangle_count(&self) -> usize {
        match self {
            Shape::Triangle { .. } => 1,
            Shape::Mesh(m) => m.triangles.len(),
            _ => 0,
        }
    }
}

/// Where a ray met a shape, in the shape's own terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LocalHit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// First barycentric (triangles) or unused.
    pub b1: f32,
    /// Second barycentric (triangles) or unused.
    pub b2: f32,
    /// Sub-primitive: triangle index within a mesh, face index of a box.
    pub sub: u32,
}

/// The surface at a hit, in object space.
#[derive(Clone, Copy, Debug)]
pub struct LocalSurface {
    /// Hit point, refined onto the surface where the shape allows.
    pub p: Vec3A,
    /// Geometric normal (unit, outward for closed shapes, front side for triangles).
    pub n_geom: Vec3A,
    /// Shading normal (unit; interpolated for smooth meshes).
    pub n_shading: Vec3A,
    /// Texture coordinates.
    pub uv: Vec2,
    /// Derivative of the point with respect to `u` (tangent), object space.
    pub dpdu: Vec3A,
    /// Derivative of the point with respect to `v` (bitangent), object space.
    pub dpdv: Vec3A,
    /// An authored unit tangent (object space) with its handedness in `w` (±1), for
    /// normal maps; zero when the shape has none (the tangent then follows `dpdu`).
    pub tangent: glam::Vec4,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A million renderable entities carry a million shapes: the packed layout saves
    /// 24 MB at that size, and this keeps it from growing back unnoticed.
    #[test]
    fn a_shape_takes_forty_bytes() {
        assert_eq!(std::mem::size_of::<Shape>(), 40);
    }
}
