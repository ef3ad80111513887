//! Scenes: the RON format ([`format`](mod@format)), loading and validation ([`load`]), scenes
//! generated in code ([`procedural`], through the same format values and validation),
//! and the showcase embedded in the binary. Loading ends in an [`ecs::Stage`], which
//! owns the World.
//!
//! [`ecs::Stage`]: crate::ecs::Stage

mod convert;
pub mod format;
mod generate;
mod gltf;
pub mod limits;
pub mod load;
mod materials;
pub mod obj;
pub mod procedural;
mod resources;
mod validate;

pub use load::{Loader, load_desc, load_file, load_str};
pub use resources::{
    DEFAULT_MAX_FILE_BYTES, DEFAULT_MAX_TEXELS, ENV_MAX_FILE_BYTES, ENV_MAX_FILM_BYTES,
    ENV_MAX_TEXELS, ResourceLimits, human_bytes, parse_size,
};

/// The showcase scene rendered by `kinescope` with no arguments (also scenes/showcase.ron).
pub const SHOWCASE: &str = include_str!("../../scenes/showcase.ron");
