//! The scene file format. These serde types *are* the format, and unknown fields are
//! errors. Every field's doc ends with one line giving its default, unit and range, in the
//! form `Default: …; unit: …; range: …` (ranges quote the constants of
//! [`limits`](super::limits), re-exported here). `docs/FORMAT.md` is generated from these
//! docs, and a test (`tests/it/format_doc.rs`) checks each documented default by
//! deserialising it and each numeric range by loading scenes at its bounds.
//!
//! Vectors and colours are RON tuples `(x, y, z)`; colours are linear RGB. Angles are in
//! degrees, times in seconds, and every number must be finite. Kinds are RON enum
//! variants: `Sphere(radius: 1.0)`, `Point(position: (0, 5, 0))`. Optional values are
//! written bare (`focus_distance: 4.5`).

use serde::Deserialize;

pub use super::limits::*;

/// A 3-vector `(x, y, z)`.
pub type V3 = [f32; 3];
/// A linear RGB colour `(r, g, b)`.
pub type Rgb = [f32; 3];

/// The current format version.
pub const VERSION: u32 = 1;

/// A whole scene file: `Scene(version: 1, ...)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(rename = "Scene")]
pub struct SceneFile {
    /// Format version.
    ///
    /// Default: required; unit: —; range: = [`VERSION`].
    pub version: u32,
    /// Render settings.
    ///
    /// Default: `()`; unit: —; range: —.
    #[serde(default)]
    pub render: RenderDesc,
    /// The camera.
    ///
    /// Default: `()`; unit: —; range: —.
    #[serde(default)]
    pub camera: CameraDesc,
    /// Named materials, referenced by entities.
    ///
    /// Default: `[]`; unit: —; range: names unique.
    #[serde(default)]
    pub materials: Vec<MaterialDesc>,
    /// Light sources.
    ///
    /// Default: `[]`; unit: —; range: —.
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    /// The objects of the scene.
    ///
    /// Default: `[]`; unit: —; range: names unique.
    #[serde(default)]
    pub entities: Vec<EntityDesc>,
    /// A glTF 2.0 scene (`.gltf` or `.glb`) whose nodes join `entities` (named as in the
    /// file, made unique), with its lights and, unless told not to, its camera. The
    /// settings written here apply on top; a material named here replaces the file's
    /// material of that name.
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub import: Option<ImportDesc>,
}

/// A glTF scene imported whole (the `import` of [`SceneFile`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportDesc {
    /// The `.gltf` or `.glb` file, relative to the scene file.
    ///
    /// Default: required; unit: —; range: a glTF 2.0 file.
    pub path: String,
    /// The animation to play, by name; none: the file's first (the command line's
    /// `--animation` overrides it).
    ///
    /// Default: none; unit: —; range: a name of one of the file's animations.
    #[serde(default)]
    pub animation: Option<String>,
    /// Look through the file's camera (its first, in node order), taking its placement,
    /// field of view and projection, with the lens, focus and shutter of this scene's
    /// `camera`. A file without a camera, in a scene that does not place its camera
    /// (`position`, `look_at`, keys or `parent`), is framed: the camera looks at its
    /// meshes from the front, a little above, all in view. `false` keeps this scene's
    /// camera as written. (A file and a scene with no lights and no ambient are lit by
    /// a default sun.)
    ///
    /// Default: `true`; unit: —; range: `true` or `false`.
    #[serde(default = "default_true")]
    pub camera: bool,
}

fn default_true() -> bool {
    true
}

/// Render settings. The command line's `--width`, `--height`, `--spp`, `--seed` and
/// `--frames` override them (and are checked against the same ranges).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderDesc {
    /// Image width.
    ///
    /// Default: `640`; unit: pixels; range: [`MIN_IMAGE_SIDE`]..=[`MAX_IMAGE_SIDE`].
    pub width: u32,
    /// Image height.
    ///
    /// Default: `360`; unit: pixels; range: [`MIN_IMAGE_SIDE`]..=[`MAX_IMAGE_SIDE`].
    pub height: u32,
    /// Camera samples per pixel (stratified).
    ///
    /// Default: `16`; unit: samples; range: [`MIN_SAMPLES`]..=[`MAX_SAMPLES`].
    pub samples: u32,
    /// Deepest ray-tree level: 0 is camera rays only, with no reflection or refraction.
    ///
    /// Default: `8`; unit: levels; range: [`MIN_DEPTH`]..=[`MAX_DEPTH`].
    pub max_depth: u32,
    /// A reflection or refraction ray whose weight (the product of the coefficients along
    /// its path) is below this is not traced; the default is half an 8-bit step.
    ///
    /// Default: `0.002`; unit: —; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`].
    pub min_weight: f32,
    /// Frames per second: frame `f` starts at time `f / fps`.
    ///
    /// Default: `24.0`; unit: frames/s; range: [`MIN_FPS`]..=[`MAX_FPS`].
    pub fps: f32,
    /// Frames to render, a half-open range: `(start: 0, end: 24)` renders frames 0 to 23.
    /// None: frame 0 alone, or every frame of an imported glTF animation (from its first
    /// key's frame to its last's).
    ///
    /// Default: none; unit: frames; range: —.
    pub frames: Option<FrameRangeDesc>,
    /// Sampler seed: the same seed gives the same image.
    ///
    /// Default: `0`; unit: —; range: any.
    pub seed: u64,
    /// Colour of rays that hit nothing.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: radiance; range: >= 0 per component.
    pub background: Rgb,
    /// Ambient light, scaled by each surface's diffuse colour.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: radiance; range: >= 0 per component.
    pub ambient: Rgb,
    /// A transparent film: camera rays that hit nothing add no colour, and images get an
    /// alpha channel of each pixel's coverage (the background still shows in reflections
    /// and through glass). The command line's `--alpha` turns it on too.
    ///
    /// Default: `false`; unit: —; range: `true` or `false`.
    pub alpha: bool,
    /// Exposure of display images (PNG, GIF, MP4, the live view): linear values are
    /// multiplied by 2^exposure before the view curve. EXR files stay unscaled. The
    /// command line's `--exposure` overrides it.
    ///
    /// Default: `0.0`; unit: stops; range: [`MIN_EXPOSURE`]..=[`MAX_EXPOSURE`].
    pub exposure: f32,
    /// The tone curve of display images, after the exposure and before the sRGB encoding:
    /// `Clamp` (values above 1 clip), `Reinhard` (x / (1 + x)) or `Aces` (Narkowicz's fit of
    /// the ACES filmic curve). The command line's `--view` overrides it.
    ///
    /// Default: `Clamp`; unit: —; range: `Clamp`, `Reinhard` or `Aces`.
    pub view: ViewDesc,
    /// The pixel reconstruction filter: `Box` (each pixel averages its own area) or a
    /// wider one whose samples are spread about the pixel centre by the filter's shape
    /// and weighted by it (filter importance sampling, as pbrt-v4): `Triangle()`,
    /// `Gaussian()`, `Mitchell()` or `BlackmanHarris()`, each with its parameters.
    ///
    /// Default: `Box`; unit: —; range: `Box`, `Triangle`, `Gaussian`, `Mitchell` or `BlackmanHarris`.
    pub filter: FilterDesc,
    /// Average checker and image textures over each pixel's footprint, found by ray
    /// differentials through the camera, mirrors and glass (a filtered checkerboard,
    /// trilinear mip-mapped images), instead of sampling them at a point: distant
    /// textures fade to their mean instead of shimmering. Solid textures (noise, marble,
    /// wood) are always point sampled.
    ///
    /// Default: `true`; unit: —; range: `true` or `false`.
    pub filter_textures: bool,
    /// Most radiance a reflected or refracted ray may bring back, per channel (its colour
    /// is scaled down to fit): trades a little energy for the fireflies of rare bright
    /// paths, as Cycles' indirect clamp. 0 turns it off.
    ///
    /// Default: `0.0`; unit: radiance; range: >= 0.
    pub clamp_indirect: f32,
}

/// A pixel filter (the `filter` of [`RenderDesc`]); offsets and radii in pixels.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq)]
pub enum FilterDesc {
    /// Uniform over the pixel's square.
    #[default]
    Box,
    /// `1 - |x| / radius`, separable.
    Triangle {
        /// Half-width.
        ///
        /// Default: `1.0`; unit: pixels; range: [`MIN_FILTER_RADIUS`]..=[`MAX_FILTER_RADIUS`].
        #[serde(default = "default_one")]
        radius: f32,
    },
    /// `exp(-alpha x²) - exp(-alpha radius²)`, separable; the defaults are pbrt-v4's
    /// (a standard deviation of half a pixel).
    Gaussian {
        /// Half-width.
        ///
        /// Default: `1.5`; unit: pixels; range: [`MIN_FILTER_RADIUS`]..=[`MAX_FILTER_RADIUS`].
        #[serde(default = "default_one_and_half")]
        radius: f32,
        /// Falloff: `1 / (2 sigma²)`.
        ///
        /// Default: `2.0`; unit: 1/pixels²; range: > 0.
        #[serde(default = "default_two")]
        alpha: f32,
    },
    /// Mitchell and Netravali's cubic, separable, with negative lobes that sharpen; the
    /// defaults are pbrt's.
    Mitchell {
        /// Half-width.
        ///
        /// Default: `2.0`; unit: pixels; range: [`MIN_FILTER_RADIUS`]..=[`MAX_FILTER_RADIUS`].
        #[serde(default = "default_two")]
        radius: f32,
        /// The B parameter (blur).
        ///
        /// Default: `0.33333334`; unit: —; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`].
        #[serde(default = "default_third")]
        b: f32,
        /// The C parameter (ringing).
        ///
        /// Default: `0.33333334`; unit: —; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`].
        #[serde(default = "default_third")]
        c: f32,
    },
    /// The four-term Blackman–Harris window, separable; Cycles' default (a filter width
    /// of 1.5 pixels) is a radius of 0.75.
    BlackmanHarris {
        /// Half-width.
        ///
        /// Default: `1.5`; unit: pixels; range: [`MIN_FILTER_RADIUS`]..=[`MAX_FILTER_RADIUS`].
        #[serde(default = "default_one_and_half")]
        radius: f32,
    },
}

fn default_one_and_half() -> f32 {
    1.5
}

fn default_two() -> f32 {
    2.0
}

fn default_third() -> f32 {
    1.0 / 3.0
}

/// A tone curve for display images (the `view` of [`RenderDesc`]).
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
pub enum ViewDesc {
    /// Values clipped to `[0, 1]`.
    #[default]
    Clamp,
    /// `x / (1 + x)`.
    Reinhard,
    /// Narkowicz's fit of the ACES filmic curve.
    Aces,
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
            frames: None,
            seed: 0,
            background: [0.0; 3],
            ambient: [0.0; 3],
            alpha: false,
            exposure: 0.0,
            view: ViewDesc::Clamp,
            filter: FilterDesc::Box,
            filter_textures: true,
            clamp_indirect: 0.0,
        }
    }
}

/// A half-open range of frame numbers, `start..end`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRangeDesc {
    /// First frame.
    ///
    /// Default: required; unit: frames; range: < `end`.
    pub start: u32,
    /// One past the last frame.
    ///
    /// Default: required; unit: frames; range: > `start`.
    pub end: u32,
}

/// The camera: a pinhole, or a thin lens when `aperture > 0`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraDesc {
    /// Lens centre.
    ///
    /// Default: `(0.0, 1.0, 5.0)`; unit: scene units; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
    pub position: V3,
    /// Point looked at.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: scene units; range: not `position`, components within ±[`MAX_COORD`].
    pub look_at: V3,
    /// Up direction.
    ///
    /// Default: `(0.0, 1.0, 0.0)`; unit: —; range: not parallel to the view.
    pub up: V3,
    /// Vertical field of view.
    ///
    /// Default: `45.0`; unit: degrees; range: > [`MIN_FOV`] and < [`MAX_FOV`].
    pub fov: f32,
    /// How the camera maps directions to the image: `Perspective` (a pinhole or thin
    /// lens of field of view `fov`), `Orthographic(height: h)` (parallel rays along the
    /// view through a rectangle `h` scene units tall, for technical views) or `Panoramic`
    /// (equirectangular: longitude across the width, latitude down the height, the whole
    /// sphere of directions about `position`, for 360° video and environment maps).
    ///
    /// Default: `Perspective`; unit: —; range: `Perspective`, `Orthographic(height)` with height in [`MIN_LENGTH`]..=[`MAX_COORD`], or `Panoramic`.
    pub projection: ProjectionDesc,
    /// Lens radius; 0 is a pinhole (everything sharp). Perspective only.
    ///
    /// Default: `0.0`; unit: scene units; range: 0..=[`MAX_COORD`].
    pub aperture: f32,
    /// Distance to the plane in focus; none: the distance to `look_at`.
    ///
    /// Default: none; unit: scene units; range: [`MIN_LENGTH`]..=[`MAX_COORD`].
    pub focus_distance: Option<f32>,
    /// When the shutter is open within each frame; the default is a 180° shutter.
    ///
    /// Default: `(open: 0.0, close: 0.5)`; unit: —; range: —.
    pub shutter: ShutterDesc,
    /// Keyframed camera motion.
    ///
    /// Default: none; unit: —; range: —.
    pub motion: Option<CameraMotionDesc>,
    /// An entity the camera is mounted on: its position, look-at point, up direction and
    /// keys are in the entity's space at every time, so it moves (and blurs) with a
    /// moving rig.
    ///
    /// Default: none; unit: —; range: a name in `entities`.
    pub parent: Option<String>,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            position: [0.0, 1.0, 5.0],
            look_at: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            fov: 45.0,
            projection: ProjectionDesc::Perspective,
            aperture: 0.0,
            focus_distance: None,
            shutter: ShutterDesc::default(),
            motion: None,
            parent: None,
        }
    }
}

/// A camera's projection (the `projection` of [`CameraDesc`]).
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq)]
pub enum ProjectionDesc {
    /// Rays from the lens centre (or a thin lens) through an image plane of field of view
    /// `fov`.
    #[default]
    Perspective,
    /// Parallel rays along the view direction; `fov` and the lens play no part.
    Orthographic {
        /// Height of the viewed rectangle (its width follows the image's aspect).
        ///
        /// Default: required; unit: scene units; range: [`MIN_LENGTH`]..=[`MAX_COORD`].
        height: f32,
    },
    /// Equirectangular: the image's x is the longitude from -180° (left edge) through
    /// the view direction (centre) to 180°, its y the latitude from 90° (top, along `up`)
    /// to -90°; `fov` and the lens play no part. A 2:1 image has square pixels.
    Panoramic,
}

/// Shutter interval within a frame, as fractions of the frame interval. `open == close`
/// gives a sharp frame; `(open: 0.0, close: 1.0)` exposes the whole frame interval.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShutterDesc {
    /// Opening time; not after `close`.
    ///
    /// Default: `0.0`; unit: frame intervals; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`].
    pub open: f32,
    /// Closing time; not before `open`.
    ///
    /// Default: `0.5`; unit: frame intervals; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`].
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

/// A named material: a normalised Blinn–Phong surface with optional mirror reflection,
/// refraction and emission.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Name entities refer to.
    ///
    /// Default: required; unit: —; range: unique.
    pub name: String,
    /// Diffuse colour (albedo).
    ///
    /// Default: `Rgb(0.8, 0.8, 0.8)`; unit: reflectance; range: —.
    #[serde(default = "default_diffuse")]
    pub diffuse: TextureDesc,
    /// Blinn–Phong specular coefficient.
    ///
    /// Default: `0.0`; unit: —; range: 0..=[`MAX_COEFFICIENT`].
    #[serde(default)]
    pub specular: f32,
    /// Texture multiplying `specular` (its channel mean).
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub specular_map: Option<TextureDesc>,
    /// Texture multiplying `mirror`.
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub mirror_map: Option<TextureDesc>,
    /// Texture multiplying `emission` per channel (a lit sign, a screen).
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub emission_map: Option<TextureDesc>,
    /// Bump or normal mapping.
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub bump: Option<BumpDesc>,
    /// Blinn–Phong exponent: larger is a smaller, sharper highlight.
    ///
    /// Default: `32.0`; unit: —; range: > 0 and <= [`MAX_SHININESS`].
    #[serde(default = "default_shininess")]
    pub shininess: f32,
    /// Mirror reflectance per channel.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: reflectance; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`] per component.
    #[serde(default)]
    pub mirror: Rgb,
    /// Fraction of light refracted through the surface (Fresnel-weighted).
    ///
    /// Default: `0.0`; unit: —; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`].
    #[serde(default)]
    pub transparency: f32,
    /// Index of refraction of the inside; 1.5 is glass.
    ///
    /// Default: `1.5`; unit: —; range: > 0.
    #[serde(default = "default_ior")]
    pub ior: f32,
    /// Colour of the light a transparent material lets through, taken at every interface
    /// crossed: refracted rays and shadow rays take it on the way in and again on the way
    /// out, so a closed glass object tints by its square.
    ///
    /// Default: `(1.0, 1.0, 1.0)`; unit: transmittance; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`] per component.
    #[serde(default = "default_white")]
    pub tint: Rgb,
    /// What a transparent material does to shadow rays: `Filtered` lets light through,
    /// weighted by `transparency`, `tint` and the Fresnel transmittance of each interface
    /// (not bent: no caustics), as Whitted and POV-Ray's filtered glass; `Opaque` blocks
    /// it like any other surface.
    ///
    /// Default: `Filtered`; unit: —; range: `Filtered` or `Opaque`.
    #[serde(default)]
    pub shadow: ShadowDesc,
    /// Roughness of the mirror reflection and of the refraction: 0 is a perfect mirror
    /// and clear glass, larger values blur reflections (GGX lobe, alpha = roughness²) and
    /// frost glass.
    ///
    /// Default: `0.0`; unit: —; range: [`MIN_FRACTION`]..=[`MAX_FRACTION`].
    #[serde(default)]
    pub roughness: f32,
    /// Emitted radiance: seen by the camera, in reflections and through glass, but
    /// lighting nothing else (lights do: `Rect` and `Sphere` are visible area lights).
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: radiance; range: >= 0 per component.
    #[serde(default)]
    pub emission: Rgb,
    /// Keyed values, evaluated at each frame's shutter midpoint (Cycles' convention for
    /// everything but transforms); each replaces the static value above.
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub animate: Option<MaterialKeysDesc>,
}

/// Keyed material values: `animate: (emission: (keys: [(time: 0.0, value: (0, 0, 0)),
/// (time: 1.0, value: (4, 3, 2))]))`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialKeysDesc {
    /// Keyed diffuse colour; the material's `diffuse` must be a constant `Rgb`.
    ///
    /// Default: none; unit: reflectance; range: keys 0..=[`MAX_COEFFICIENT`] per component.
    pub diffuse: Option<TrackDesc>,
    /// Keyed mirror reflectance.
    ///
    /// Default: none; unit: reflectance; range: keys [`MIN_FRACTION`]..=[`MAX_FRACTION`] per component.
    pub mirror: Option<TrackDesc>,
    /// Keyed emitted radiance.
    ///
    /// Default: none; unit: radiance; range: keys >= 0 per component.
    pub emission: Option<TrackDesc>,
    /// Keyed Blinn–Phong specular coefficient.
    ///
    /// Default: none; unit: —; range: keys 0..=[`MAX_COEFFICIENT`].
    pub specular: Option<ScalarTrackDesc>,
    /// Keyed roughness.
    ///
    /// Default: none; unit: —; range: keys [`MIN_FRACTION`]..=[`MAX_FRACTION`].
    pub roughness: Option<ScalarTrackDesc>,
    /// Keyed transparency.
    ///
    /// Default: none; unit: —; range: keys [`MIN_FRACTION`]..=[`MAX_FRACTION`].
    pub transparency: Option<ScalarTrackDesc>,
    /// Keyed index of refraction.
    ///
    /// Default: none; unit: —; range: keys > 0.
    pub ior: Option<ScalarTrackDesc>,
    /// Keyed `offset` of every image the material reads (diffuse, specular and mirror
    /// maps, bump maps): a scrolling texture. The material must have an image.
    ///
    /// Default: none; unit: uv units; range: keys within ±[`MAX_COORD`].
    pub texture_offset: Option<UvTrackDesc>,
}

/// Keyed light values.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LightKeysDesc {
    /// Keyed colour; replaces `color`.
    ///
    /// Default: none; unit: —; range: keys >= 0 per component.
    pub color: Option<TrackDesc>,
    /// Keyed intensity; replaces `intensity` (a flicker, a fade).
    ///
    /// Default: none; unit: the light's; range: keys >= 0.
    pub intensity: Option<ScalarTrackDesc>,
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

/// A colour texture. Every colour in it must be within 0..=[`MAX_COEFFICIENT`] per component.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum TextureDesc {
    /// A constant colour: `Rgb(0.8, 0.1, 0.1)`.
    Rgb(f32, f32, f32),
    /// A checkerboard in the surface's uv coordinates (for planes and boxes: object units;
    /// spheres: u around 0..1, v pole to pole 0..1).
    Checker {
        /// Colour of even squares.
        ///
        /// Default: required; unit: —; range: 0..=[`MAX_COEFFICIENT`] per component.
        even: Rgb,
        /// Colour of odd squares.
        ///
        /// Default: required; unit: —; range: 0..=[`MAX_COEFFICIENT`] per component.
        odd: Rgb,
        /// Side of a square.
        ///
        /// Default: `1.0`; unit: uv units; range: > 0.
        #[serde(default = "default_one")]
        size: f32,
    },
    /// A PNG or JPEG image (sRGB, decoded to linear), bilinearly filtered, placed in uv
    /// space: `u` left to right, `v` bottom to top.
    Image {
        /// Image file, relative to the scene file.
        ///
        /// Default: required; unit: —; range: a PNG or JPEG file.
        path: String,
        /// Repetitions per uv unit `(u, v)`.
        ///
        /// Default: `(1.0, 1.0)`; unit: —; range: non-zero.
        #[serde(default = "default_scale2")]
        scale: (f32, f32),
        /// Shift.
        ///
        /// Default: `(0.0, 0.0)`; unit: uv units; range: any.
        #[serde(default)]
        offset: (f32, f32),
        /// What lies outside `[0, 1)`.
        ///
        /// Default: `Repeat`; unit: —; range: —.
        #[serde(default)]
        wrap: WrapDesc,
    },
    /// fBm noise blending `a` to `b`; a solid texture of the object-space point.
    Noise {
        /// Low colour.
        ///
        /// Default: required; unit: —; range: 0..=[`MAX_COEFFICIENT`] per component.
        a: Rgb,
        /// High colour.
        ///
        /// Default: required; unit: —; range: 0..=[`MAX_COEFFICIENT`] per component.
        b: Rgb,
        /// Features per object unit.
        ///
        /// Default: `1.0`; unit: 1/object unit; range: > 0.
        #[serde(default = "default_one")]
        scale: f32,
        /// Octaves.
        ///
        /// Default: `4`; unit: —; range: [`MIN_OCTAVES`]..=[`MAX_OCTAVES`].
        #[serde(default = "default_octaves")]
        octaves: u32,
    },
    /// Marble veins (sine of x plus turbulence) blending `a` (base) to `b` (veins); a solid
    /// texture.
    Marble {
        /// Base colour.
        ///
        /// Default: required; unit: —; range: 0..=[`MAX_COEFFICIENT`] per component.
        a: Rgb,
        /// Vein colour.
        ///
        /// Default: required; unit: —; range: 0..=[`MAX_COEFFICIENT`] per component.
        b: Rgb,
        /// Vein frequency.
        ///
        /// Default: `1.0`; unit: 1/object unit; range: > 0.
        #[serde(default = "default_one")]
        scale: f32,
        /// How much the veins wander.
        ///
        /// Default: `5.0`; unit: —; range: >= 0.
        #[serde(default = "default_turbulence")]
        turbulence: f32,
        /// Octaves of turbulence.
        ///
        /// Default: `5`; unit: —; range: [`MIN_OCTAVES`]..=[`MAX_OCTAVES`].
        #[serde(default = "default_marble_octaves")]
        octaves: u32,
    },
    /// Wood rings about the object's Y axis blending `a` (early wood) to `b` (rings); a
    /// solid texture.
    Wood {
        /// Early-wood colour.
        ///
        /// Default: required; unit: —; range: 0..=[`MAX_COEFFICIENT`] per component.
        a: Rgb,
        /// Ring colour.
        ///
        /// Default: required; unit: —; range: 0..=[`MAX_COEFFICIENT`] per component.
        b: Rgb,
        /// Rings per object unit.
        ///
        /// Default: `4.0`; unit: 1/object unit; range: > 0.
        #[serde(default = "default_rings")]
        scale: f32,
        /// Ring distortion.
        ///
        /// Default: `0.3`; unit: —; range: >= 0.
        #[serde(default = "default_wood_turbulence")]
        turbulence: f32,
    },
}

/// How shadow rays treat a transparent material (the `shadow` of [`MaterialDesc`]).
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
pub enum ShadowDesc {
    /// Light passes, attenuated by the material's transmission.
    #[default]
    Filtered,
    /// Light is blocked.
    Opaque,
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

/// A perturbation of the shading normal; silhouettes stay as they are, and a shading
/// normal never lets light or a reflection through the geometric surface.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum BumpDesc {
    /// Bumps from fBm noise of the object-space point (height `fbm(p · scale) / scale`,
    /// so `strength` is the slope whatever the bump size).
    Noise {
        /// Bumps per object unit.
        ///
        /// Default: `4.0`; unit: 1/object unit; range: > 0.
        #[serde(default = "default_rings")]
        scale: f32,
        /// Octaves.
        ///
        /// Default: `4`; unit: —; range: [`MIN_OCTAVES`]..=[`MAX_OCTAVES`].
        #[serde(default = "default_octaves")]
        octaves: u32,
        /// Slope multiplier.
        ///
        /// Default: `0.5`; unit: —; range: >= 0.
        #[serde(default = "default_half")]
        strength: f32,
    },
    /// A height map: an image whose brightness is height (read as linear data).
    Height {
        /// Image file, relative to the scene file.
        ///
        /// Default: required; unit: —; range: a PNG or JPEG file.
        path: String,
        /// Repetitions per uv unit `(u, v)`.
        ///
        /// Default: `(1.0, 1.0)`; unit: —; range: non-zero.
        #[serde(default = "default_scale2")]
        scale: (f32, f32),
        /// Shift.
        ///
        /// Default: `(0.0, 0.0)`; unit: uv units; range: any.
        #[serde(default)]
        offset: (f32, f32),
        /// What lies outside `[0, 1)`.
        ///
        /// Default: `Repeat`; unit: —; range: —.
        #[serde(default)]
        wrap: WrapDesc,
        /// Height change per uv unit that tilts the normal by 45° at strength 1.
        ///
        /// Default: `0.05`; unit: —; range: >= 0.
        #[serde(default = "default_height_strength")]
        strength: f32,
    },
    /// A tangent-space normal map (RGB = xyz * 0.5 + 0.5; read as linear data).
    Normal {
        /// Image file, relative to the scene file.
        ///
        /// Default: required; unit: —; range: a PNG or JPEG file.
        path: String,
        /// Repetitions per uv unit `(u, v)`.
        ///
        /// Default: `(1.0, 1.0)`; unit: —; range: non-zero.
        #[serde(default = "default_scale2")]
        scale: (f32, f32),
        /// Shift.
        ///
        /// Default: `(0.0, 0.0)`; unit: uv units; range: any.
        #[serde(default)]
        offset: (f32, f32),
        /// What lies outside `[0, 1)`.
        ///
        /// Default: `Repeat`; unit: —; range: —.
        #[serde(default)]
        wrap: WrapDesc,
        /// Scales the tangential part of the mapped normal.
        ///
        /// Default: `1.0`; unit: —; range: >= 0.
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
    /// A point light of radiant intensity `color * intensity`; irradiance falls off as
    /// `intensity / distance²`.
    Point {
        /// Position (in the entity's space for an entity's light).
        ///
        /// Default: `(0.0, 0.0, 0.0)`; unit: scene units; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
        #[serde(default)]
        position: V3,
        /// Colour.
        ///
        /// Default: `(1.0, 1.0, 1.0)`; unit: —; range: >= 0 per component.
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color`.
        ///
        /// Default: `1.0`; unit: radiant intensity; range: >= 0.
        #[serde(default = "default_one")]
        intensity: f32,
        /// Keyed colour and intensity, evaluated at each frame's shutter midpoint.
        ///
        /// Default: none; unit: —; range: —.
        #[serde(default)]
        animate: Option<LightKeysDesc>,
    },
    /// A spot light: a point light whose light fills a cone about `direction`, at full
    /// strength within `inner` of the axis and fading smoothly (a smoothstep in the
    /// cosine, as pbrt's) to nothing at `outer`.
    Spot {
        /// Position (in the entity's space for an entity's light).
        ///
        /// Default: `(0.0, 0.0, 0.0)`; unit: scene units; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
        #[serde(default)]
        position: V3,
        /// Axis of the cone: the direction the light shines in.
        ///
        /// Default: `(0.0, -1.0, 0.0)`; unit: —; range: non-zero.
        #[serde(default = "default_down")]
        direction: V3,
        /// Half-angle of the cone's edge, where the light ends.
        ///
        /// Default: `45.0`; unit: degrees; range: > [`MIN_SPOT_ANGLE`] and <= [`MAX_SPOT_ANGLE`].
        #[serde(default = "default_spot_outer")]
        outer: f32,
        /// Half-angle within which the light is at full strength (taken as `outer` when
        /// larger).
        ///
        /// Default: `0.0`; unit: degrees; range: 0..=[`MAX_SPOT_ANGLE`].
        #[serde(default)]
        inner: f32,
        /// Colour.
        ///
        /// Default: `(1.0, 1.0, 1.0)`; unit: —; range: >= 0 per component.
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color`: the radiant intensity along the axis.
        ///
        /// Default: `1.0`; unit: radiant intensity; range: >= 0.
        #[serde(default = "default_one")]
        intensity: f32,
        /// Keyed colour and intensity, evaluated at each frame's shutter midpoint.
        ///
        /// Default: none; unit: —; range: —.
        #[serde(default)]
        animate: Option<LightKeysDesc>,
    },
    /// A distant light (the sun): irradiance `color * intensity` on a facing surface.
    Directional {
        /// Direction the light travels in (towards the scene).
        ///
        /// Default: required; unit: —; range: non-zero.
        direction: V3,
        /// Colour.
        ///
        /// Default: `(1.0, 1.0, 1.0)`; unit: —; range: >= 0 per component.
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color`.
        ///
        /// Default: `1.0`; unit: irradiance; range: >= 0.
        #[serde(default = "default_one")]
        intensity: f32,
        /// Keyed colour and intensity, evaluated at each frame's shutter midpoint.
        ///
        /// Default: none; unit: —; range: —.
        #[serde(default)]
        animate: Option<LightKeysDesc>,
    },
    /// A rectangle emitting radiance `color * intensity` from its front side.
    Rect {
        /// Centre (in the entity's space for an entity's light).
        ///
        /// Default: `(0.0, 0.0, 0.0)`; unit: scene units; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
        #[serde(default)]
        position: V3,
        /// Direction the emitting side faces; the default is a ceiling light.
        ///
        /// Default: `(0.0, -1.0, 0.0)`; unit: —; range: non-zero.
        #[serde(default = "default_down")]
        normal: V3,
        /// Width and height. The width runs along `cross(Y, normal)` (along X when the
        /// normal is vertical), the height along `cross(normal, width)`.
        ///
        /// Default: required; unit: scene units; range: [`MIN_LENGTH`]..=[`MAX_COORD`] each.
        size: (f32, f32),
        /// Colour.
        ///
        /// Default: `(1.0, 1.0, 1.0)`; unit: —; range: >= 0 per component.
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color` giving the emitted radiance.
        ///
        /// Default: `1.0`; unit: radiance; range: >= 0.
        #[serde(default = "default_one")]
        intensity: f32,
        /// Keyed colour and intensity, evaluated at each frame's shutter midpoint.
        ///
        /// Default: none; unit: —; range: —.
        #[serde(default)]
        animate: Option<LightKeysDesc>,
        /// Shadow rays per shading point (stratified).
        ///
        /// Default: `16`; unit: rays; range: [`MIN_LIGHT_SAMPLES`]..=[`MAX_LIGHT_SAMPLES`].
        #[serde(default = "default_light_samples")]
        samples: u32,
    },
    /// A sphere emitting radiance `color * intensity` from its surface.
    Sphere {
        /// Centre (in the entity's space for an entity's light).
        ///
        /// Default: `(0.0, 0.0, 0.0)`; unit: scene units; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
        #[serde(default)]
        position: V3,
        /// Radius.
        ///
        /// Default: required; unit: scene units; range: [`MIN_LENGTH`]..=[`MAX_COORD`].
        radius: f32,
        /// Colour.
        ///
        /// Default: `(1.0, 1.0, 1.0)`; unit: —; range: >= 0 per component.
        #[serde(default = "default_white")]
        color: Rgb,
        /// Multiplier of `color` giving the emitted radiance.
        ///
        /// Default: `1.0`; unit: radiance; range: >= 0.
        #[serde(default = "default_one")]
        intensity: f32,
        /// Keyed colour and intensity, evaluated at each frame's shutter midpoint.
        ///
        /// Default: none; unit: —; range: —.
        #[serde(default)]
        animate: Option<LightKeysDesc>,
        /// Shadow rays per shading point (stratified).
        ///
        /// Default: `16`; unit: rays; range: [`MIN_LIGHT_SAMPLES`]..=[`MAX_LIGHT_SAMPLES`].
        #[serde(default = "default_light_samples")]
        samples: u32,
    },
}

fn default_down() -> V3 {
    [0.0, -1.0, 0.0]
}
fn default_spot_outer() -> f32 {
    45.0
}
fn default_light_samples() -> u32 {
    16
}

/// An object: a shape placed by a transform, with a material and optional motion.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntityDesc {
    /// Name used in messages.
    ///
    /// Default: required; unit: —; range: unique.
    pub name: String,
    /// Geometry in object space; none: a group, which draws nothing and places the
    /// entities that name it as their `parent` (a rig, a car carrying its wheels).
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub shape: Option<ShapeDesc>,
    /// The entity this one is placed relative to: its transform and motion are in the
    /// parent's space at every time, so a wheel spinning on a moving car blurs along its
    /// cycloid. Parents may come before or after their children in the list; a cycle is
    /// an error.
    ///
    /// Default: none; unit: —; range: a name in `entities`.
    #[serde(default)]
    pub parent: Option<String>,
    /// A light carried by the entity instead of a shape: placed by the entity's
    /// transform, motion and parent like a shape (its position, direction and size are in
    /// the entity's space), and sampled at each ray's time, so a light moving during the
    /// shutter blurs its shadows and highlights. An area light's surface moves with it.
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub light: Option<LightDesc>,
    /// Copies in a row: this entity stands for `count` entities named `name[0]` …,
    /// copy `i` moved by `i` steps.
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub array: Option<ArrayDesc>,
    /// Copies scattered over a box: this entity stands for `count` entities named
    /// `name[0]` …, each at a seeded random place, turn, size and material.
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub scatter: Option<ScatterDesc>,
    /// Name of a material; none: a light grey diffuse (`Rgb(0.8, 0.8, 0.8)`).
    ///
    /// Default: none; unit: —; range: a name in `materials`.
    #[serde(default)]
    pub material: Option<String>,
    /// Placement; the default is the identity.
    ///
    /// Default: `()`; unit: —; range: —.
    #[serde(default)]
    pub transform: TransformDesc,
    /// Motion over time; none: static.
    ///
    /// Default: none; unit: —; range: —.
    #[serde(default)]
    pub motion: Option<MotionDesc>,
}

/// A row (or grid line) of copies of an entity ([`EntityDesc`]'s `array`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArrayDesc {
    /// How many copies.
    ///
    /// Default: required; unit: entities; range: 1..=[`MAX_GENERATED`].
    pub count: u32,
    /// Added to the translation of each copy after the one before.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: scene units; range: the copies stay within ±[`MAX_COORD`].
    #[serde(default)]
    pub step: V3,
    /// Added to the rotation of each copy after the one before.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: degrees; range: the copies stay within ±[`MAX_ANGLE`].
    #[serde(default)]
    pub rotate_step: V3,
}

/// Copies of an entity scattered over a box ([`EntityDesc`]'s `scatter`), the same for
/// the same seed.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScatterDesc {
    /// How many copies.
    ///
    /// Default: required; unit: entities; range: 1..=[`MAX_GENERATED`].
    pub count: u32,
    /// One corner of the box the copies' positions are drawn from (uniformly; added to
    /// the entity's translation).
    ///
    /// Default: required; unit: scene units; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
    pub min: V3,
    /// The opposite corner.
    ///
    /// Default: required; unit: scene units; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
    pub max: V3,
    /// Seed of the draws: the same seed, the same copies.
    ///
    /// Default: `0`; unit: —; range: any.
    #[serde(default)]
    pub seed: u64,
    /// Largest turn about each axis, drawn uniformly in `-rotate..=rotate` and added to
    /// the entity's rotation.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: degrees; range: 0..=[`MAX_ANGLE`] per component.
    #[serde(default)]
    pub rotate: V3,
    /// Uniform scale drawn from `(least, most)`, multiplying the entity's scale.
    ///
    /// Default: `(1.0, 1.0)`; unit: —; range: [`MIN_SCALE`]..=[`MAX_SCALE`], least <= most.
    #[serde(default = "default_unit_range")]
    pub scale: (f32, f32),
    /// Materials drawn from uniformly; empty: the entity's own.
    ///
    /// Default: `[]`; unit: —; range: names in `materials`.
    #[serde(default)]
    pub materials: Vec<String>,
}

fn default_unit_range() -> (f32, f32) {
    (1.0, 1.0)
}

/// Object-space geometry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ShapeDesc {
    /// Sphere centred on the origin.
    Sphere {
        /// Radius.
        ///
        /// Default: `1.0`; unit: object units; range: [`MIN_LENGTH`]..=[`MAX_COORD`].
        #[serde(default = "default_one")]
        radius: f32,
    },
    /// Infinite plane through the origin (kept out of the BVH).
    Plane {
        /// Normal.
        ///
        /// Default: `(0.0, 1.0, 0.0)`; unit: —; range: non-zero.
        #[serde(default = "default_up")]
        normal: V3,
    },
    /// One triangle (double-sided), corners counter-clockwise seen from the front; it
    /// must not be degenerate (zero area).
    Triangle {
        /// First corner.
        ///
        /// Default: required; unit: object units; range: components within ±[`MAX_COORD`].
        a: V3,
        /// Second corner.
        ///
        /// Default: required; unit: object units; range: components within ±[`MAX_COORD`].
        b: V3,
        /// Third corner.
        ///
        /// Default: required; unit: object units; range: components within ±[`MAX_COORD`].
        c: V3,
    },
    /// Axis-aligned box (in object space; rotate it with the transform).
    Box {
        /// Lower corner.
        ///
        /// Default: `(-0.5, -0.5, -0.5)`; unit: object units; range: components within ±[`MAX_COORD`].
        #[serde(default = "default_box_min")]
        min: V3,
        /// Upper corner.
        ///
        /// Default: `(0.5, 0.5, 0.5)`; unit: object units; range: > `min` on every axis, components within ±[`MAX_COORD`].
        #[serde(default = "default_box_max")]
        max: V3,
    },
    /// A Wavefront OBJ file: every object in it, with its normals (smooth shading) and uvs
    /// when every face gives them (otherwise none are used, with a warning). Degenerate
    /// triangles are left out with a warning. Entities naming the same file share one mesh
    /// and one BVH.
    Obj {
        /// The .obj file, relative to the scene file.
        ///
        /// Default: required; unit: —; range: an OBJ file.
        path: String,
    },
    /// A glTF 2.0 file (`.gltf` or `.glb`): its node tree placed under this entity (which
    /// becomes a group), each node an entity named `entity/node`, its meshes, materials
    /// and lights, and its animation; a mesh used by several nodes is one BVH.
    Gltf {
        /// The file, relative to the scene file.
        ///
        /// Default: required; unit: —; range: a glTF 2.0 file.
        path: String,
        /// The animation to play, by name; none: the file's first (the command line's
        /// `--animation` overrides it).
        ///
        /// Default: none; unit: —; range: a name of one of the file's animations.
        #[serde(default)]
        animation: Option<String>,
    },
    /// An inline indexed triangle mesh; entities with identical meshes share one BVH.
    Mesh {
        /// Vertex positions.
        ///
        /// Default: required; unit: object units; range: components within ±[`MAX_COORD`].
        positions: Vec<V3>,
        /// Triangles as vertex index triples, counter-clockwise front; none degenerate.
        ///
        /// Default: required; unit: —; range: at least one; indices < `positions.len()`.
        triangles: Vec<[u32; 3]>,
        /// Per-vertex normals for smooth shading; none: flat.
        ///
        /// Default: `[]`; unit: —; range: none or one per position, non-zero.
        #[serde(default)]
        normals: Vec<V3>,
        /// Per-vertex texture coordinates.
        ///
        /// Default: `[]`; unit: uv units; range: none or one per position, components within ±[`MAX_COORD`].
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
    /// Translation.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: scene units; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
    pub translate: V3,
    /// Rotation as Euler angles, applied about X, then Y, then Z.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: degrees; range: -[`MAX_ANGLE`]..=[`MAX_ANGLE`] per component.
    pub rotate: V3,
    /// Scale per axis (non-uniform allowed).
    ///
    /// Default: `(1.0, 1.0, 1.0)`; unit: —; range: magnitudes [`MIN_SCALE`]..=[`MAX_SCALE`] per component.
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
    /// Velocity.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: scene units/s; range: -[`MAX_COORD`]..=[`MAX_COORD`] per component.
    pub velocity: V3,
    /// Angular velocity as a rotation vector: the entity turns about the axis along this
    /// vector through its own origin, at the vector's length in degrees per second.
    ///
    /// Default: `(0.0, 0.0, 0.0)`; unit: degrees/s; range: -[`MAX_ANGLE`]..=[`MAX_ANGLE`] per component.
    pub angular_velocity: V3,
    /// Keyed translation.
    ///
    /// Default: none; unit: scene units; range: keys' components within ±[`MAX_COORD`].
    pub translate: Option<TrackDesc>,
    /// Keyed rotation as Euler angles (X, then Y, then Z), interpolated as quaternions
    /// (slerp). Turns of any size between `Linear` keys are followed (they are split into
    /// sub-keys at most 90° apart); `Smooth` keys must turn less than
    /// [`MAX_SMOOTH_TURN`] degrees from one to the next.
    ///
    /// Default: none; unit: degrees; range: keys within ±[`MAX_ANGLE`]; the scene's rotate tracks at most [`MAX_ROTATION_KEYS`] keys in all once split into steps of 90°.
    pub rotate: Option<TrackDesc>,
    /// Keyed scale.
    ///
    /// Default: none; unit: —; range: keys non-zero, magnitudes [`MIN_SCALE`]..=[`MAX_SCALE`] per component.
    pub scale: Option<TrackDesc>,
}

/// A keyframe track: `(keys: [(time: 0.0, value: (0, 0, 0)), (time: 1.0, value: (2, 0, 0))])`.
/// Values hold outside the keyed range.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackDesc {
    /// The keys.
    ///
    /// Default: required; unit: —; range: at least one; times strictly increasing.
    pub keys: Vec<KeyDesc>,
    /// How values are interpolated between keys.
    ///
    /// Default: `Linear`; unit: —; range: —.
    #[serde(default)]
    pub interpolation: InterpolationDesc,
}

/// One key of a track.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyDesc {
    /// Time.
    ///
    /// Default: required; unit: seconds; range: any.
    pub time: f32,
    /// Value at that time.
    ///
    /// Default: required; unit: the track's; range: any.
    pub value: V3,
}

/// Interpolation between keys.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
pub enum InterpolationDesc {
    /// Piecewise linear (slerp for rotations).
    #[default]
    Linear,
    /// Smooth through the keys (Catmull-Rom; eased slerp for rotations).
    Smooth,
    /// Each key's value holds until the next key (a cut; Blender's Constant).
    Step,
}

/// Camera animation: keyed position and look-at point (times in seconds).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraMotionDesc {
    /// Keyed lens position; replaces `position`.
    ///
    /// Default: none; unit: scene units; range: keys' components within ±[`MAX_COORD`].
    pub position: Option<TrackDesc>,
    /// Keyed look-at point; replaces `look_at`.
    ///
    /// Default: none; unit: scene units; range: keys' components within ±[`MAX_COORD`].
    pub look_at: Option<TrackDesc>,
    /// Keyed vertical field of view (a zoom); replaces `fov`. Evaluated at each camera
    /// ray's time, so a zoom during the shutter blurs radially.
    ///
    /// Default: none; unit: degrees; range: keys > [`MIN_FOV`] and < [`MAX_FOV`].
    pub fov: Option<ScalarTrackDesc>,
    /// Keyed lens radius; replaces `aperture`. Evaluated at each camera ray's time.
    ///
    /// Default: none; unit: scene units; range: keys 0..=[`MAX_COORD`].
    pub aperture: Option<ScalarTrackDesc>,
    /// Keyed focus distance (a rack focus); replaces `focus_distance`. Evaluated at each
    /// camera ray's time.
    ///
    /// Default: none; unit: scene units; range: keys [`MIN_LENGTH`]..=[`MAX_COORD`].
    pub focus_distance: Option<ScalarTrackDesc>,
    /// Keyed shutter opening; replaces `shutter.open`. Evaluated at each frame's start
    /// (frame / fps).
    ///
    /// Default: none; unit: frames; range: keys [`MIN_FRACTION`]..=[`MAX_FRACTION`].
    pub shutter_open: Option<ScalarTrackDesc>,
    /// Keyed shutter closing; replaces `shutter.close` (a close before the open is taken
    /// as the open: an instant). Evaluated at each frame's start.
    ///
    /// Default: none; unit: frames; range: keys [`MIN_FRACTION`]..=[`MAX_FRACTION`].
    pub shutter_close: Option<ScalarTrackDesc>,
}

/// Keyframes of one number.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalarTrackDesc {
    /// The keys.
    ///
    /// Default: required; unit: —; range: at least one; times strictly increasing.
    pub keys: Vec<ScalarKeyDesc>,
    /// How values are interpolated between keys (smooth curves are kept within the
    /// value's range).
    ///
    /// Default: `Linear`; unit: —; range: —.
    #[serde(default)]
    pub interpolation: InterpolationDesc,
}

/// Keyframes of a pair of numbers (texture coordinates).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UvTrackDesc {
    /// The keys.
    ///
    /// Default: required; unit: —; range: at least one; times strictly increasing.
    pub keys: Vec<UvKeyDesc>,
    /// How values are interpolated between keys.
    ///
    /// Default: `Linear`; unit: —; range: —.
    #[serde(default)]
    pub interpolation: InterpolationDesc,
}

/// One key of a pair's track.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UvKeyDesc {
    /// Time.
    ///
    /// Default: required; unit: seconds; range: any.
    pub time: f32,
    /// Value at that time, `(u, v)`.
    ///
    /// Default: required; unit: the track's; range: the track's.
    pub value: (f32, f32),
}

/// One key of a number's track.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalarKeyDesc {
    /// Time.
    ///
    /// Default: required; unit: seconds; range: any.
    pub time: f32,
    /// Value at that time.
    ///
    /// Default: required; unit: the track's; range: the track's.
    pub value: f32,
}
