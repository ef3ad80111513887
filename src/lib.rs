//! Kinescope ray traces animation sequences from scenes kept in an ECS.
//!
//! Data flows one way, each stage reading only the one before it:
//!
//! ```text
//! scene.ron -> scene::load -> hecs::World -> ecs::run_frame -> FrameSnapshot -> render -> Film -> output
//! ```
//!
//! The renderer sees only the immutable [`frame::FrameSnapshot`]; the World is private to
//! the systems in [`ecs`]. [`pipeline::render_sequence`] holds the only frame loop.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod accel;
pub mod bench;
pub mod camera;
pub mod cli;
pub mod ecs;
pub mod error;
pub mod film;
pub mod frame;
pub mod geometry;
pub mod math;
pub mod motion;
pub mod output;
pub mod pipeline;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shading;
pub mod transform;
pub mod watch;

pub use error::{Error, Result};
pub use frame::FrameSnapshot;
pub use scene::{Scene, load_file, load_str};
