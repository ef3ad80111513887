//! The extract system: copies what the renderer needs out of the World into flat arrays,
//! in scene-file order.

use super::components::{MaterialId, Pose, Shape, SpawnOrder, WorldBounds};
use crate::accel::{Geometry, Instance};
use crate::math::Aabb;

/// Instances pulled out of the World, before the acceleration structure is built.
#[derive(Debug, Default)]
pub struct Extracted {
    /// Bounded instances in scene order.
    pub bounded: Vec<Instance>,
    /// Their swept world bounds.
    pub bounds: Vec<Aabb>,
    /// Infinite planes.
    pub planes: Vec<Instance>,
}

impl Extracted {
    /// Builds the top-level BVH (the acceleration-structure system).
    pub fn build(self) -> Geometry {
        Geometry::build(self.bounded, &self.bounds, self.planes)
    }
}

/// Reads every renderable entity.
pub fn extract(world: &hecs::World) -> Extracted {
    let mut query = world.query::<(&SpawnOrder, &Shape, &Pose, &MaterialId, &WorldBounds)>();
    let mut rows: Vec<_> = query.iter().collect();
    rows.sort_unstable_by_key(|(order, ..)| **order);
    let mut out = Extracted::default();
    for (_, shape, pose, material, bounds) in rows {
        let inst = Instance {
            shape: shape.clone(),
            placement: pose.0.clone(),
            material: material.0,
        };
        if matches!(shape, Shape::Plane { .. }) {
            out.planes.push(inst);
        } else {
            // The bounds system runs first in `run_frame`; without it, stay correct.
            debug_assert!(bounds.0.is_some(), "extract before compute_bounds");
            out.bounded.push(inst);
            out.bounds.push(bounds.0.unwrap_or(Aabb::LARGEST));
        }
    }
    out
}
