//! Plain-data materials, textures and lights (closed enums, no trait objects) and their
//! evaluation. Nothing here traces rays.

pub mod image;
pub mod keys;
pub mod light;
pub mod material;
pub mod noise;
pub mod texture;

pub use keys::{LightKeys, MaterialKeys};
pub use light::{Light, LightSample, PlacedLight};
pub use material::{Bump, Material};
pub use texture::{Footprint, Texture};
