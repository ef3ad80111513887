//! Kinescope ray traces animation sequences from scenes kept in an ECS.
//!
//! Data flows one way, each stage reading only the one before it:
//!
//! ```text
//! scene.ron -> scene::load -> ecs::Stage (World) -> Stage::run_frame -> FrameSnapshot -> render -> Film -> Sink
//! ```
//!
//! The renderer sees only the immutable [`frame::FrameSnapshot`]; the World is private to
//! the [`ecs::Stage`]. A [`job::Job`] says what to render, and
//! [`pipeline::render_sequence`] holds the only frame loop.
// No unsafe code outside `cpu`, the one audited module that needs it (its header says
// why each use is sound).
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod accel;
pub mod bench;
pub mod bvh;
pub mod camera;
pub mod cli;
pub mod cpu;
pub mod ecs;
pub mod encode;
pub mod error;
pub mod film;
pub mod frame;
pub mod frames;
pub mod geometry;
pub mod job;
#[cfg(test)]
mod lane_checks;
pub mod live;
pub mod manifest;
pub mod math;
pub mod motion;
pub mod output;
pub mod pipeline;
pub mod preview;
pub mod progress;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shading;
pub mod simd;
pub mod transform;
pub mod watch;

pub use ecs::{EntitySpec, FrameTime, Stage, SystemError, SystemOrder};
pub use error::{Error, Result};
pub use frame::FrameSnapshot;
/// The ECS the stage keeps its entities in, for user systems and components.
pub use hecs;
pub use job::Job;
pub use scene::{load_file, load_str};

/// The git commit this library was built from (`unknown` outside a git checkout).
pub const COMMIT: &str = env!("KINESCOPE_COMMIT");
