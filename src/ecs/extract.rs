//! The extract system: reads what the renderer needs out of the World, in scene-file
//! order: references to each entity's shape and pose plus its swept bounds. The
//! acceleration-structure build then copies each instance once, straight into BVH leaf
//! order ([`Rows::build`]).

use super::components::{MaterialId, Pose, Shape, SpawnOrder, WorldBounds};
use crate::accel::{Geometry, Instance, TopLevel};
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
#[derive(Clone, Debug, Default)]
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
    pub fn build(self, top: &mut TopLevel) -> Geometry {
        let planes = self.planes.iter().map(Row::instance).collect();
        let bounded = self.bounded;
        Geometry::build_with(self.bounds, planes, top, |i| {
            let r = &bounded[i];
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

/// Reads every renderable entity from a prepared query, in scene order: the query's
/// order when it already is (one archetype, or archetypes in spawn order), else placed
/// by spawn order in O(n) (spawn orders are unique).
pub fn rows<'w>(query: &'w mut hecs::QueryBorrow<'_, ExtractQuery<'_>>) -> Rows<'w> {
    let all: Vec<_> = query.iter().collect();
    let in_order = all.windows(2).all(|w| w[0].0 < w[1].0);
    let mut out = Rows {
        bounded: Vec::with_capacity(all.len()),
        bounds: Vec::with_capacity(all.len()),
        planes: Vec::new(),
    };
    let mut push = |(order, shape, pose, material, bounds): ExtractItem<'w>| {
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
    };
    if in_order {
        all.into_iter().for_each(&mut push);
    } else {
        let end = all.iter().map(|r| r.0.0 as usize + 1).max().unwrap_or(0);
        let mut slot = vec![u32::MAX; end];
        for (i, r) in all.iter().enumerate() {
            slot[r.0.0 as usize] = i as u32;
        }
        for i in slot.into_iter().filter(|&i| i != u32::MAX) {
            push(all[i as usize]);
        }
    }
    out
}

/// One item of the extract query.
type ExtractItem<'w> = (
    &'w SpawnOrder,
    &'w Shape,
    &'w Pose,
    &'w MaterialId,
    &'w WorldBounds,
);
