//! Components: small plain types. Authored ones come from the scene file; computed ones
//! are written by the systems each frame.
//!
//! Authored: [`Name`], [`SpawnOrder`], `Transform`, `Shape` and [`MaterialId`] (not on
//! group entities, which only place their children), `Motion` and [`Parent`]
//! (optional). Computed: [`Pose`] (animate, where stored), [`WorldBounds`] (bounds).

use crate::math::Aabb;
use crate::motion::Placement;

pub use crate::geometry::Shape;
pub use crate::motion::Motion;
pub use crate::transform::Transform;

/// The entity's name from the scene file (used in messages), stored inline when it is
/// at most 24 bytes long (`s123456`, `pebble[17]`): a million names then take no
/// allocation of their own.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Name(pub compact_str::CompactString);

/// Position of the entity in the scene file: extraction sorts by it, so snapshots do not
/// depend on the World's storage order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct SpawnOrder(pub u32);

/// Index of the entity's material in the scene's material list.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MaterialId(pub u32);

/// The entity this one is placed relative to: its transform and motion are in the
/// parent's space at every time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Parent(pub hecs::Entity);

/// A light carried by the entity, in its object space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSource(pub crate::shading::Light);

/// Where the entity is during the current frame's shutter (written by `animate`), kept
/// on the entities whose placement others read or that compose their parent's: those
/// placed under a parent, parents, groups, the camera's mount and entities carrying a
/// light. Every other entity is placed by its own `Transform` and `Motion`, which the
/// systems read directly (a million of them then store no copy); a user system may
/// give any entity a `Pose`, which then places it.
#[derive(Clone, Debug)]
pub struct Pose(pub Placement);

/// World bounds swept over the current frame's shutter (written by `compute_bounds`);
/// [`WorldBounds::UNKNOWN`] for unbounded shapes (planes) and before the first frame.
#[derive(Clone, Copy, Debug)]
pub struct WorldBounds(pub Aabb);

impl WorldBounds {
    /// Not computed, or unbounded: the largest box.
    pub const UNKNOWN: WorldBounds = WorldBounds(Aabb::LARGEST);
}
