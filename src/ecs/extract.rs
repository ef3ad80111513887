//! The extract system: reads what the renderer needs out of the World, in scene-file
//! order: references to each entity's shape and pose plus its swept bounds. The
//! acceleration-structure build then copies each instance once, straight into BVH leaf
//! order ([`Rows::build`]).

use super::components::{MaterialId, Pose, Shape, SpawnOrder, WorldBounds};
use crate::accel::{Geometry, Instance};
use crate::math::Aabb;

/// One renderable entity, borrowed from the World.
#[derive(Clone, Copy, Debug)]
pub struct Row<'w> {
    shape: &'w Shape,
    pose: &'w Pose,
    material: u32,
    /// The entity's place in the scene file (its object id, less one).
    order: u32,
}

impl Row<'_> {
    /// The instance the renderer reads.
    pub fn instance(&self) -> Instance {
        Instance {
            shape: self.shape.clone(),
            placement: self.pose.0.clone(),
            material: self.material,
            object: self.order + 1,
        }
    }
}

/// The renderable entities of a frame, in scene order.
#[derive(Debug, Default)]
pub struct Rows<'w> {
    /// Bounded entities.
    pub bounded: Vec<Row<'w>>,
    /// Their swept world bounds (parallel to `bounded`).
    pub bounds: Vec<Aabb>,
    /// Infinite planes.
    pub planes: Vec<Row<'w>>,
}

impl Rows<'_> {
    /// Builds the top-level BVH and the flat instance arrays (the acceleration-structure
    /// system).
    pub fn build(&self) -> Geometry {
        let planes = self.planes.iter().map(Row::instance).collect();
        Geometry::build_with(&self.bounds, planes, |i| {
            let r = &self.bounded[i];
            (r.shape, &r.pose.0, r.material, r.order + 1)
        })
    }
}

/// The query the extract system runs.
pub type ExtractQuery<'a> = (
    &'a SpawnOrder,
    &'a Shape,
    &'a Pose,
    &'a MaterialId,
    &'a WorldBounds,
);

/// Reads every renderable entity from a prepared query.
pub fn rows<'w>(query: &'w mut hecs::QueryBorrow<'_, ExtractQuery<'_>>) -> Rows<'w> {
    let mut all: Vec<_> = query.iter().collect();
    all.sort_unstable_by_key(|(order, ..)| **order);
    let mut out = Rows {
        bounded: Vec::with_capacity(all.len()),
        bounds: Vec::with_capacity(all.len()),
        planes: Vec::new(),
    };
    for (order, shape, pose, material, bounds) in all {
        let row = Row {
            shape,
            pose,
            material: material.0,
            order: order.0,
        };
        if matches!(shape, Shape::Plane { .. }) {
            out.planes.push(row);
        } else {
            // The bounds system runs first in `Stage::run_frame`; without it, stay correct.
            debug_assert!(bounds.0.is_some(), "extract before compute_bounds");
            out.bounded.push(row);
            out.bounds.push(bounds.0.unwrap_or(Aabb::LARGEST));
        }
    }
    out
}
