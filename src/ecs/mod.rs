//! The ECS side: components, the per-frame systems, and the [`Stage`] that owns the World
//! and runs the systems in one visible order ([`Stage::run_frame`]). Systems are plain
//! functions over the `hecs::World`; per-frame inputs (the shutter interval) are explicit
//! arguments. The result is a [`FrameSnapshot`](crate::frame::FrameSnapshot): after
//! `run_frame` returns, nothing reads the World until the next frame.
//!
//! Depends on the frame and shape types below it, never on `scene` (which builds stages)
//! or on `render` (which reads snapshots).

pub mod animate;
pub mod bounds;
pub mod components;
pub mod extract;
pub mod stage;

pub use stage::{
    Capacity, EntitySpec, FrameTime, Stage, StageSetup, Summary, SystemError, SystemOrder,
    SystemTimings,
};
