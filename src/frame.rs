//! The frame snapshot: everything the renderer may read about one frame, extracted from
//! the World once, immutable, `Send + Sync`, with no reference to the ECS.

use crate::accel::Geometry;
use crate::camera::CameraRig;
use crate::math::Vec3A;
use crate::shading::{Material, PlacedLight};

/// Render parameters that apply to the whole frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Camera samples per pixel.
    pub spp: u32,
    /// Deepest ray-tree level (camera rays are depth 0).
    pub max_depth: u32,
    /// A secondary ray whose weight falls below this is not traced.
    pub min_weight: f32,
    /// Frames per second of the animation.
    pub fps: f32,
    /// Frames to render (half-open).
    pub frames: std::ops::Range<u32>,
    /// Sampler seed.
    pub seed: u64,
    /// Radiance of rays that hit nothing.
    pub background: Vec3A,
    /// Ambient light, multiplied by the diffuse colour.
    pub ambient: Vec3A,
    /// A transparent film: camera rays that miss add no colour, and the film records
    /// coverage.
    pub alpha: bool,
    /// The view transform of display images.
    pub view: crate::film::View,
    /// The pixel reconstruction filter.
    pub filter: crate::sampling::filter::PixelFilter,
    /// Whether textures are averaged over each pixel's footprint (by ray differentials)
    /// rather than sampled at a point.
    pub filter_textures: bool,
    /// Most radiance per channel a reflected or refracted ray brings back (infinity: no
    /// clamp).
    pub clamp_indirect: f32,
}

/// One frame, ready to render.
#[derive(Clone, Debug)]
pub struct FrameSnapshot {
    /// Absolute frame number.
    pub frame: u32,
    /// Scene time (seconds) when the shutter opens.
    pub time_open: f32,
    /// Scene time when the shutter closes (>= `time_open`).
    pub time_close: f32,
    /// Whole-frame settings.
    pub settings: RenderSettings,
    /// The camera (possibly moving).
    pub camera: CameraRig,
    /// Materials, indexed by instances' `material`.
    pub materials: Vec<Material>,
    /// Lights: the scene's list, then those carried by entities, in scene order.
    pub lights: Vec<PlacedLight>,
    /// Instances and acceleration structures.
    pub geometry: Geometry,
}
