//! The scene file format. These serde types *are* the format: every field's default,
//! unit and range is documented here, and unknown fields are errors.
//!
//! Vectors and colours are RON tuples `(x, y, z)`; colours are linear RGB. Angles are in
//! degrees. Kinds are RON enum variants: `Sphere(radius: 1.0)`, `Point(position: (0, 5, 0))`.

use serde::Deserialize;

/// A 3-vector `(x, y, z)`.
pub type V3 = [f32; 3];
/// A linear RGB colour `(r, g, b)`.
pub type Rgb = [f32; 3];

/// The current format version.
pub const VERSION: u32 = 1;

/// A whole scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(rename = "Scene")]
pub struct SceneFile {
    /// Format version; must be 1.
    pub version: u32,
    /// Render settings (all defaulted).
    #[serde(default)]
    pub render: RenderDesc,
    /// The camera (all defaulted).
    #[serde(default)]
    pub camera: CameraDesc,
    /// Named materials, referenced by entities.
    #[serde(default)]
    pub materials: Vec<MaterialDesc>,
    /// Light sources.
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    /// The objects of the scene.
    #[serde(default)]
    pub entities: Vec<EntityDesc>,
}

/// Render settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderDesc {
    /// Image width in pixels, 1..=16384. Default 640.
    pub width: u32,
    /// Image height in pixels, 1..=16384. Default 360.
    pub height: u32,
    /// Camera samples per pixel (stratified), 1..=65536. Default 16.
    pub samples: u32,
    /// Deepest ray-tree level (0 = camera rays only, no reflection or refraction), 0..=64. Default 8.
    pub max_depth: u32,
    /// A reflection or refraction ray whose weight (product of the coefficients along its
    /// path) is below this is not traced, 0..1. Default 0.002 (half an 8-bit step).
    pub min_weight: f32,
    /// Frames per second, 0.001..=10000. Default 24.
    pub fps: f32,
    /// Frames to render: `(start: 0, end: 24)` renders frames 0..23. Default `(start: 0, end: 1)`.
    pub frames: FrameRangeDesc,
    /// Sampler seed: same seed, same image. Default 0.
    pub seed: u64,
    /// Colour of rays that hit nothing. Default (0, 0, 0).
    pub background: Rgb,
    /// Ambient light, scaled by each surface's diffuse colour. Default (0, 0, 0).
    pub ambient: Rgb,
}

impl Default for RenderDesc {
    fn default() -> Self {
        RenderDesc {
            width: 640,
            height: 360,
            samples: 16,
            max_depth: 8,
            min_weight: 0.002,
            fps: 24.0,
            frames: FrameRangeDesc { start: 0, end: 1 },
            seed: 0,
            background: [0.0; 3],
            ambient: [0.0; 3],
        }
    }
}

/// A half-open range of frame numbers, `start..end`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRangeDesc {
    /// First frame.
    pub start: u32,
    /// One past the last frame (> start).
    pub end: u32,
}

/// The camera.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraDesc {
    /// Lens centre. Default (0, 1, 5).
    pub position: V3,
    /// Point looked at. Default (0, 0, 0).
    pub look_at: V3,
    /// Up direction (not parallel to the view). Default (0, 1, 0).
    pub up: V3,
    /// Vertical field of view in degrees, 0 < fov < 180. Default 45.
    pub fov: f32,
    /// Lens radius in scene units; 0 is a pinhole (everything sharp). Default 0.
    pub aperture: f32,
    /// Distance to the plane in focus; default: the distance to `look_at`.
    pub focus_distance: Option<f32>,
    /// When the shutter is open, as fractions of the frame interval. Default 0.0..0.5
    /// (a 180° shutter).
    pub shutter: ShutterDesc,
    /// Keyframed camera motion. Default: none.
    pub motion: Option<CameraMotionDesc>,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            position: [0.0, 1.0, 5.0],
            look_at: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            fov: 45.0,
            aperture: 0.0,
            focus_distance: None,
            shutter: ShutterDesc::default(),
            motion: None,
        }
    }
}

/// Shutter interval within a frame: `open <= close`, both in 0..=1. `open == close` gives
/// a sharp frame; `(open: 0.0, close: 1.0)` exposes the whole frame interval.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShutterDesc {
    /// Default 0.0.
    pub open: f32,
    /// Default 0.5.
    pub close: f32,
}

impl Default for ShutterDesc {
    fn default() -> Self {
        ShutterDesc {
            open: 0.0,
            close: 0.5,
        }
    }
}

/// A named material.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Name entities refer to; unique.
    pub name: String,
    /// Diffuse colour. Default `Rgb(0.8, 0.8, 0.8)`.
    #[serde(default = "default_diffuse")]
    pub diffuse: TextureDesc,
    /// Blinn–Phong specular coefficient, >= 0. Default 0.
    #[serde(default)]
    pub specular: f32,
    /// Texture multiplying `specular` (its channel mean). Default: none.
    #[serde(default)]
    pub specular_map: Option<TextureDesc>,
    /// Texture multiplying `mirror`. Default: none.
    #[serde(default)]
    pub mirror_map: Option<TextureDesc>,
    /// Bump or normal mapping. Default: none.
    #[serde(default)]
    pub bump: Option<BumpDesc>,
    /// Blinn–Phong exponent, > 0. Default 32.
    #[serde(default = "default_shininess")]
    pub shininess: f32,
    /// Mirror reflectance per channel, 0..=1. Default (0, 0, 0).
    #[serde(default)]
    pub mirror: Rgb,
    /// Fraction of light refracted through the surface (Fresnel-weighted), 0..=1. Default 0.
    #[serde(default)]
    pub transparency: f32,
    /// Index of refraction of the inside, > 0. Default 1.5 (glass).
    #[serde(default = "default_ior")]
    pub ior: f32,
    /// Roughness of the mirror reflection and of the refraction, 0..=1: 0 is a perfect
    /// mirror / clear glass, larger values blur reflections (GGX lobe, alpha = roughness²)
    /// and frost glass. Default 0.
    #[serde(default)]
    pub roughness: f32,
    /// Emitted radiance, >= 0. Default (0, 0, 0).
    #[serde(default)]
    pub emission: Rgb,
}

fn default_diffuse() -> TextureDesc {
    TextureDesc::Rgb(0.8, 0.8, 0.8)
}
fn default_shininess() -> f32 {
    32.0
}
fn default_ior() -> f32 {
    1.5
}
fn default_one() -> f32 {
    1.0
}
fn default_white() -> Rgb {
    [1.0; 3]
}

/// A colour texture.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum TextureDesc {
    /// A constant colour: `Rgb(0.8, 0.1, 0.1)`.
    Rgb(f32, f32, f32),
    /// A checkerboard in the surface's uv coordinates (for planes and boxes: object units;
    /// spheres: u around 0..1, v pole to pole 0..1).
    Checker {
        /// Colour of even squares.
        even: Rgb,
        /// Colour of odd squares.
        odd: Rgb,
        /// Side of a square in uv units, > 0. Default 1.
        #[serde(default = "default_one")]
        size: f32,
    },
    /// A PNG or JPEG image (sRGB, decoded to linear), bilinearly filtered, placed in uv
    /// space: `u` left to right, `v` bottom to top. Path relative to the scene file.
    Image {
        /// Image file.
        path: String,
        /// Repetitions per uv unit `(u, v)`. Default (1, 1).
        #[serde(default = "default_scale2")]
        scale: (f32, f32),
        /// Shift in uv units. Default (0, 0).
        #[serde(default)]
        offset: (f32, f32),
        /// `Repeat` (default), `Clamp` or `Mirror`.
        #[serde(default)]
        wrap: WrapDesc,
    },
    /// fBm noise blending `a` to `b`; a solid texture of the object-space point.
    Noise {
        /// Low colour.
        a: Rgb,
        /// High colour.
        b: Rgb,
        /// Features per object unit, > 0. Default 1.
        #[serde(default = "default_one")]
        scale: f32,
        /// Octaves, 1..=12. Default 4.
        #[serde(default = "default_octaves")]
        octaves: u32,
    },
    /// Marble veins (sine of x plus turbulence) blending `a` (base) to `b` (veins).
    Marble {
        /// Base colour.
        a: Rgb,
        /// Vein colour.
        b: Rgb,
        /// Vein frequency per object unit, > 0. Default 1.
        #[serde(default = "default_one")]
        scale: f32,
        /// How much the veins wander, >= 0. Default 5.
        #[serde(default = "default_turbulence")]
        turbulence: f32,
        /// Octaves of turbulence, 1..=12. Default 5.
        #[serde(default = "default_marble_octaves")]
        octaves: u32,
    },
    /// Wood rings about the object's Y axis blending `a` (early wood) to `b` (rings).
    Wood {
        /// Early-wood colour.
        a: Rgb,
        /// Ring colour.
        b: Rgb,
        /// Rings per object unit, > 0. Default 4.
        #[serde(default = "default_rings")]
        scale: f32,
        /// Ring distortion, >= 0. Default 0.3.
        #[serde(default = "default_wood_turbulence")]
        turbulence: f32,
    },
}

/// How uv coordinates outside `[0, 1)` map onto an image.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
pub enum WrapDesc {
    /// Tile.
    #[default]
    Repeat,
    /// Stretch the edge texels.
    Clamp,
    /// Tile, mirroring every other copy.
    Mirror,
}

/// A perturbation of the shading normal; silhouettes stay as they are.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum BumpDesc {
    /// Bumps from fBm noise of the object-space point (height `fbm(p · scale) / scale`,
    /// so `strength` is the slope whatever the bump size).
    Noise {
        /// Bumps per object unit, > 0. Default 4.
        #[serde(default = "default_rings")]
        scale: f32,
        /// Octaves, 1..=12. Default 4.
        #[serde(default = "default_octaves")]
        octaves: u32,
        /// Slope multiplier, >= 0. Default 0.5.
        #[serde(default = "default_half")]
        strength: f32,
    },
    /// A height map: an image whose brightness is height (read as linear data).
    Height {
        /// Image file, relative to the scene file.
        path: String,
        /// Repetitions per uv unit. Default (1, 1).
        #[serde(default = "default_scale2")]
        scale: (f32, f32),
        /// Shift in uv units. Default (0, 0).
        #[serde(default)]
        offset: (f32, f32),
        /// Wrap mode. Default `Repeat`.
        #[serde(default)]
        wrap: WrapDesc,
        /// Height change per uv unit that tilts the normal by 45° at strength 1, >= 0.
        /// Default 0.05.
        #[serde(default = "default_height_strength")]
        strength: f32,
    },
    /// A tangent-space normal map (RGB = xyz * 0.5 + 0.5; read as linear data).
    Normal {
        /// Image file, relative to the scene file.
        path: String,
        /// Repetitions per uv unit. Default (1, 1).
        #[serde(default = "default_scale2")]
        scale: (f32, f32),
        /// Shift in uv units. Default (0, 0).
        #[serde(default)]
        offset: (f32, f32),
        /// Wrap mode. Default `Repeat`.
        #[serde(default)]
        wrap: WrapDesc,
        /// Scales the tangential part, >= 0. Default 1.
        #[serde(default = "default_one")]
        strength: f32,
    },
}

fn default_scale2() -> (f32, f32) {
    (1.0, 1.0)
}
fn default_octaves() -> u32 {
    4
}
fn default_marble_octaves() -> u32 {
    5
}
fn default_turbulence() -> f32 {
    5.0
}
fn default_rings() -> f32 {
    4.0
}
fn default_wood_turbulence() -> f32 {
    0.3
}
fn default_half() -> f32 {
    0.5
}
fn default_height_strength() -> f32 {
    0.05
}

/// A light source. Point and directional lights give hard shadows; `Rect` and `Sphere`
/// are area lights: soft shadows from `samples` shadow rays per shading point, and they
/// are visible to the camera and in reflections.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LightDesc {
    /// A point light of radiant intensity `color * intensity` (W/sr); irradiance falls
    /// off as `intensity / distance²`.
    Point {
        /// Position.
        position: V3,
        /// Colour. Default (1, 1, 1).
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color`, >= 0. Default 1.
        #[serde(default = "default_one")]
        intensity: f32,
    },
    /// A distant light (the sun): irradiance `color * intensity` on a facing surface.
    Directional {
        /// Direction the light travels in (towards the scene); non-zero.
        direction: V3,
        /// Colour. Default (1, 1, 1).
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color`, >= 0. Default 1.
        #[serde(default = "default_one")]
        intensity: f32,
    },
    /// A rectangle emitting radiance `color * intensity` from its front side.
    Rect {
        /// Centre.
        position: V3,
        /// Direction the emitting side faces; non-zero. Default (0, -1, 0) (a ceiling light).
        #[serde(default = "default_down")]
        normal: V3,
        /// Width and height. The width runs along `cross(Y, normal)` (along X when the
        /// normal is vertical), the height along `cross(normal, width)`. Both > 0.
        size: (f32, f32),
        /// Colour. Default (1, 1, 1).
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color` giving the emitted radiance, >= 0. Default 1.
        #[serde(default = "default_one")]
        intensity: f32,
        /// Shadow rays per shading point (stratified), 1..=1024. Default 16.
        #[serde(default = "default_light_samples")]
        samples: u32,
    },
    /// A sphere emitting radiance `color * intensity` from its surface.
    Sphere {
        /// Centre.
        position: V3,
        /// Radius, > 0.
        radius: f32,
        /// Colour. Default (1, 1, 1).
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color` giving the emitted radiance, >= 0. Default 1.
        #[serde(default = "default_one")]
        intensity: f32,
        /// Shadow rays per shading point (stratified), 1..=1024. Default 16.
        #[serde(default = "default_light_samples")]
        samples: u32,
    },
}

fn default_down() -> V3 {
    [0.0, -1.0, 0.0]
}
fn default_light_samples() -> u32 {
    16
}

/// An object: a shape placed by a transform, with a material and optional motion.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntityDesc {
    /// Name used in messages; unique.
    pub name: String,
    /// Geometry in object space.
    pub shape: ShapeDesc,
    /// Name of a material; default: a light grey diffuse.
    #[serde(default)]
    pub material: Option<String>,
    /// Placement. Default: identity.
    #[serde(default)]
    pub transform: TransformDesc,
    /// Motion over time. Default: none (static).
    #[serde(default)]
    pub motion: Option<MotionDesc>,
}

/// Object-space geometry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ShapeDesc {
    /// Sphere centred on the origin.
    Sphere {
        /// Radius, > 0. Default 1.
        #[serde(default = "default_one")]
        radius: f32,
    },
    /// Infinite plane through the origin.
    Plane {
        /// Normal (non-zero). Default (0, 1, 0).
        #[serde(default = "default_up")]
        normal: V3,
    },
    /// One triangle (double-sided); corners counter-clockwise seen from the front.
    Triangle {
        /// First corner.
        a: V3,
        /// Second corner.
        b: V3,
        /// Third corner.
        c: V3,
    },
    /// Axis-aligned box (in object space; rotate it with the transform).
    Box {
        /// Lower corner. Default (-0.5, -0.5, -0.5).
        #[serde(default = "default_box_min")]
        min: V3,
        /// Upper corner, > min on every axis. Default (0.5, 0.5, 0.5).
        #[serde(default = "default_box_max")]
        max: V3,
    },
    /// A Wavefront OBJ file (path relative to the scene file): every object in it, with
    /// its normals (smooth shading) and uvs when present. Entities naming the same file
    /// share one mesh and one BVH.
    Obj {
        /// The .obj file.
        path: String,
    },
    /// An inline indexed triangle mesh.
    Mesh {
        /// Vertex positions.
        positions: Vec<V3>,
        /// Triangles as vertex index triples, counter-clockwise front.
        triangles: Vec<[u32; 3]>,
        /// Per-vertex normals for smooth shading; default none (flat).
        #[serde(default)]
        normals: Vec<V3>,
        /// Per-vertex texture coordinates; default none.
        #[serde(default)]
        uvs: Vec<[f32; 2]>,
    },
}

fn default_up() -> V3 {
    [0.0, 1.0, 0.0]
}
fn default_box_min() -> V3 {
    [-0.5; 3]
}
fn default_box_max() -> V3 {
    [0.5; 3]
}

/// Translation, rotation and scale; points are scaled, rotated, then translated.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransformDesc {
    /// Translation. Default (0, 0, 0).
    pub translate: V3,
    /// Rotation as Euler angles in degrees, applied about X, then Y, then Z. Default (0, 0, 0).
    pub rotate: V3,
    /// Scale per axis, each non-zero. Default (1, 1, 1).
    pub scale: V3,
}

impl Default for TransformDesc {
    fn default() -> Self {
        TransformDesc {
            translate: [0.0; 3],
            rotate: [0.0; 3],
            scale: [1.0; 3],
        }
    }
}

/// How an entity moves. Constant velocities start from the authored transform at time 0;
/// a keyframe track replaces the authored value of its channel. Times are in seconds
/// (frame `f` starts at `f / fps`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionDesc {
    /// Velocity in scene units per second. Default (0, 0, 0).
    pub velocity: V3,
    /// Angular velocity in degrees per second about each world axis through the entity's
    /// origin (the vector's direction is the axis). Default (0, 0, 0).
    pub angular_velocity: V3,
    /// Keyed translation. Default: none.
    pub translate: Option<TrackDesc>,
    /// Keyed rotation as Euler angles in degrees (X, then Y, then Z), interpolated as
    /// quaternions (slerp). Turns of any size between `Linear` keys are followed (they are
    /// split into sub-keys at most 90° apart); `Smooth` keys must be less than 180° apart.
    /// Default: none.
    pub rotate: Option<TrackDesc>,
    /// Keyed scale (components non-zero). Default: none.
    pub scale: Option<TrackDesc>,
}

/// A keyframe track: `(keys: [(time: 0.0, value: (0, 0, 0)), (time: 1.0, value: (2, 0, 0))])`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackDesc {
    /// Keys with strictly increasing times; at least one. Values hold outside the range.
    pub keys: Vec<KeyDesc>,
    /// `Linear` (default) or `Smooth` (Catmull-Rom through the keys; eased slerp for rotations).
    #[serde(default)]
    pub interpolation: InterpolationDesc,
}

/// One key of a track.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyDesc {
    /// Time in seconds.
    pub time: f32,
    /// Value at that time.
    pub value: V3,
}

/// Interpolation between keys.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
pub enum InterpolationDesc {
    /// Piecewise linear (slerp for rotations).
    #[default]
    Linear,
    /// Smooth through the keys.
    Smooth,
}

/// Camera animation: keyed position and look-at point (times in seconds).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraMotionDesc {
    /// Keyed lens position; replaces `position`.
    pub position: Option<TrackDesc>,
    /// Keyed look-at point; replaces `look_at`.
    pub look_at: Option<TrackDesc>,
}
