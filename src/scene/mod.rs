//! Scenes: the RON format ([`format`]), loading and validation ([`load`]), and the
//! showcase embedded in the binary. A loaded [`Scene`] owns the hecs World.

pub mod format;
pub mod limits;
pub mod load;
pub mod obj;
pub mod procedural;

use std::path::PathBuf;

use crate::camera::CameraRig;
use crate::frame::RenderSettings;
use crate::math::Vec3;
use crate::math::Vec3A;
use crate::motion::Track;
use crate::shading::{Light, Material};

pub use load::{Loader, load_file, load_str};

/// The showcase scene rendered by `kinescope` with no arguments (also scenes/showcase.ron).
pub const SHOWCASE: &str = include_str!("../../scenes/showcase.ron");

/// The validated camera parameters (the camera itself also needs the image aspect).
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSetup {
    /// Lens centre.
    pub position: Vec3A,
    /// Point looked at.
    pub look_at: Vec3A,
    /// Up hint.
    pub up: Vec3A,
    /// Vertical field of view, degrees.
    pub fov: f32,
    /// Lens radius.
    pub aperture: f32,
    /// Distance to the focus plane; `None`: the distance to the look-at point.
    pub focus_distance: Option<f32>,
    /// Shutter open, fraction of the frame interval.
    pub shutter_open: f32,
    /// Shutter close, fraction of the frame interval.
    pub shutter_close: f32,
    /// Keyed position.
    pub position_track: Option<Track<Vec3>>,
    /// Keyed look-at point.
    pub look_at_track: Option<Track<Vec3>>,
}

impl CameraSetup {
    /// The camera for images of the given settings.
    pub fn camera(&self, settings: &RenderSettings) -> CameraRig {
        let aspect = settings.width as f32 / settings.height as f32;
        let mut base =
            crate::camera::Camera::look_at(self.position, self.look_at, self.up, self.fov, aspect);
        base.aperture = self.aperture;
        base.focus_distance = self
            .focus_distance
            .unwrap_or((self.look_at - self.position).length());
        CameraRig {
            base,
            up: self.up,
            fov: self.fov,
            focus_distance: self.focus_distance,
            position: self.position_track.clone(),
            look_at: self.look_at_track.clone(),
            look_at_point: self.look_at,
        }
    }
}

/// Counts for `kinescope check`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SceneSummary {
    /// Entities.
    pub entities: usize,
    /// Entities with motion.
    pub moving: usize,
    /// Triangles over all entities (instances counted each time).
    pub triangles: usize,
    /// Lights.
    pub lights: usize,
    /// Materials.
    pub materials: usize,
}

/// A loaded, validated scene: settings plus the World of entities.
pub struct Scene {
    /// The file it came from (for messages and output naming).
    pub path: PathBuf,
    /// Render settings.
    pub settings: RenderSettings,
    /// Camera.
    pub camera: CameraSetup,
    /// Materials; entities refer to them by index.
    pub materials: Vec<Material>,
    /// Material names, parallel to `materials`.
    pub material_names: Vec<String>,
    /// Lights.
    pub lights: Vec<Light>,
    /// Entities and their components.
    pub world: hecs::World,
    /// Counts.
    pub summary: SceneSummary,
    /// Files the scene references (meshes, textures), for the watcher.
    pub dependencies: Vec<PathBuf>,
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("path", &self.path)
            .field("settings", &self.settings)
            .field("summary", &self.summary)
            .finish_non_exhaustive()
    }
}
