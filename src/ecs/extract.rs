//! The extract system: reads what the renderer needs out of the World, in scene-file
//! order: references to each entity's shape and placement (its pose, or its transform
//! and motion) plus its swept bounds. The acceleration-structure build then copies each
//! instance once, straight into BVH leaf order ([`Rows::build`]).

use super::components::{MaterialId, Motion, Pose, Shape, SpawnOrder, Transform, WorldBounds};
use crate::accel::{Entries, Geometry, Instance, TopLevel};
use crate::math::Aabb;
use crate::motion::Placement;

/// Where a row's entity is: its stored pose, or (for an entity outside any hierarchy)
/// its own transform and motion.
#[derive(Clone, Copy, Debug)]
enum Place<'w> {
    Pose(&'w Pose),
    Own(&'w Transform, Option<&'w Motion>),
}

/// One renderable entity, borrowed from the World.
#[derive(Clone, Copy, Debug)]
pub struct Row<'w> {
    shape: &'w Shape,
    place: Place<'w>,
    material: u32,
    /// The entity's place in the scene file (its object id, less one).
    order: u32,
}

impl Row<'_> {
    /// Its placement over the shutter `[t0, t1]` (what `animate` would have stored).
    fn placement(&self, t0: f32, t1: f32) -> Placement {
        match self.place {
            Place::Pose(p) => p.0.clone(),
            Place::Own(base, motion) => Placement::of(base, motion, t0, t1, None),
        }
    }

    /// The instance the renderer reads, over the shutter `[t0, t1]`.
    pub fn instance(&self, t0: f32, t1: f32) -> Instance {
        Instance {
            shape: self.shape.clone(),
            placement: self.placement(t0, t1),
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
    /// The shutter interval.
    pub shutter: (f32, f32),
}

impl Rows<'_> {
    /// Builds the top-level BVH and the flat instance arrays (the acceleration-structure
    /// system).
    pub fn build(self, top: &mut TopLevel) -> Geometry {
        let (t0, t1) = self.shutter;
        let planes = self.planes.iter().map(|r| r.instance(t0, t1)).collect();
        let bounded = Bounded {
            rows: &self.bounded,
            shutter: self.shutter,
        };
        Geometry::build_with(self.bounds, planes, top, &bounded)
    }
}

/// The bounded rows as the build reads them.
struct Bounded<'r, 'w> {
    rows: &'r [Row<'w>],
    shutter: (f32, f32),
}

impl Entries for Bounded<'_, '_> {
    fn shape(&self, i: usize) -> &Shape {
        self.rows[i].shape
    }
    fn placement(&self, i: usize) -> Placement {
        self.rows[i].placement(self.shutter.0, self.shutter.1)
    }
    fn ids(&self, i: usize) -> (u32, u32) {
        (self.rows[i].material, self.rows[i].order + 1)
    }
}

/// The query the extract system runs.
pub type ExtractQuery<'a> = (
    &'a SpawnOrder,
    &'a Shape,
    &'a Transform,
    Option<&'a Motion>,
    Option<&'a Pose>,
    &'a MaterialId,
    &'a WorldBounds,
);

/// Reads every renderable entity from a prepared query, in scene order (for the shutter
/// `[t0, t1]`): the query's order when it already is (one archetype, or archetypes in
/// spawn order), else placed by spawn order in O(n) (spawn orders are unique).
pub fn rows<'w>(
    query: &'w mut hecs::QueryBorrow<'_, ExtractQuery<'_>>,
    t0: f32,
    t1: f32,
) -> Rows<'w> {
    let (mut count, mut last, mut in_order) = (0, None, true);
    for item in query.iter() {
        in_order &= last < Some(item.0.0);
        last = Some(item.0.0);
        count += 1;
    }
    let mut out = Rows {
        bounded: Vec::with_capacity(count),
        bounds: Vec::with_capacity(count),
        planes: Vec::new(),
        shutter: (t0, t1),
    };
    let mut push = |(order, shape, base, motion, pose, material, bounds): ExtractItem<'w>| {
        let row = Row {
            shape,
            place: match pose {
                Some(p) => Place::Pose(p),
                None => Place::Own(base, motion),
            },
            material: material.0,
            order: order.0,
        };
        if matches!(shape, Shape::Plane { .. }) {
            out.planes.push(row);
        } else {
            out.bounded.push(row);
            out.bounds.push(bounds.0);
        }
    };
    if in_order {
        query.iter().for_each(&mut push);
    } else {
        let all: Vec<_> = query.iter().collect();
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
    &'w Transform,
    Option<&'w Motion>,
    Option<&'w Pose>,
    &'w MaterialId,
    &'w WorldBounds,
);
