//! The ranges the loader validates, named once.
//!
//! [`load`](super::load) checks scene values (and command-line overrides) against these
//! constants, the field docs in [`format`](super::format) quote them by name, and
//! `docs/FORMAT.md` shows their values (a test regenerates it from the field docs and
//! probes the loader at each bound). Ranges that are only a sign (`> 0`, `>= 0`) or a
//! relation between fields (`close >= open`) are stated in the field docs and need no
//! constant.

/// Smallest image width or height, in pixels.
pub const MIN_IMAGE_SIDE: u32 = 1;
/// Largest image width or height, in pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Fewest camera samples per pixel.
pub const MIN_SAMPLES: u32 = 1;
/// Most camera samples per pixel.
pub const MAX_SAMPLES: u32 = 65536;

/// Shallowest ray tree: camera rays only.
pub const MIN_DEPTH: u32 = 0;
/// Deepest ray tree (reflection and refraction levels below the camera ray).
pub const MAX_DEPTH: u32 = 64;

/// Smallest frame rate, frames per second.
pub const MIN_FPS: f32 = 0.001;
/// Largest frame rate, frames per second.
pub const MAX_FPS: f32 = 10_000.0;
/// Most copies the generators (`array`, `scatter`) of one scene make together.
pub const MAX_GENERATED: u32 = 1 << 21;
/// Least exposure of display images, in stops.
pub const MIN_EXPOSURE: f32 = -64.0;
/// Greatest exposure of display images, in stops.
pub const MAX_EXPOSURE: f32 = 64.0;

/// The vertical field of view must be greater than this, in degrees.
pub const MIN_FOV: f32 = 0.0;
/// The vertical field of view must be less than this, in degrees.
pub const MAX_FOV: f32 = 180.0;

/// A spot light's cone half-angle must be greater than this, in degrees.
pub const MIN_SPOT_ANGLE: f32 = 0.0;
/// Largest half-angle of a spot light's cone, in degrees (a hemisphere).
pub const MAX_SPOT_ANGLE: f32 = 90.0;

/// Lower bound of a fraction (`min_weight`, shutter times, `transparency`, `roughness`,
/// `mirror` components).
pub const MIN_FRACTION: f32 = 0.0;
/// Upper bound of a fraction.
pub const MAX_FRACTION: f32 = 1.0;

/// Fewest shadow rays per shading point of an area light.
pub const MIN_LIGHT_SAMPLES: u32 = 1;
/// Most shadow rays per shading point of an area light.
pub const MAX_LIGHT_SAMPLES: u32 = 1024;

/// Fewest octaves of a noise (fBm, marble turbulence, noise bumps).
pub const MIN_OCTAVES: u32 = 1;
/// Most octaves of a noise.
pub const MAX_OCTAVES: u32 = 12;

/// Largest specular coefficient, and largest component of a texture's colours (a
/// diffuse colour, a map's): a real surface reflects at most 1, and with bright lights
/// larger values overflow shading's arithmetic (whose samples would then be left out).
/// (The material model's own bound, which keyed values are clamped to as well.)
pub const MAX_COEFFICIENT: f32 = crate::shading::material::MAX_COEFFICIENT;
/// Largest Blinn–Phong exponent (its highlight is a point long before).
pub const MAX_SHININESS: f32 = 1.0e6;

/// Smallest radius of a pixel filter, in pixels (a pixel's own half-width).
pub const MIN_FILTER_RADIUS: f32 = 0.5;
/// Largest radius of a pixel filter, in pixels.
pub const MAX_FILTER_RADIUS: f32 = 8.0;

/// Keys of a `Smooth` rotation track must turn less than this from one to the next, in
/// degrees (per Euler angle).
pub const MAX_SMOOTH_TURN: f32 = 180.0;

/// Largest magnitude of a coordinate or length in the scene file (positions, translations,
/// radii, box corners, mesh vertices, light positions and sizes, velocities per second,
/// key values), in scene units. See [`MAX_WORLD`] for why.
pub const MAX_COORD: f32 = 1.0e6;
/// Smallest length (a radius, a light's size, a focus distance), in scene units: below it
/// the normalisations that build frames and normals from it lose all precision.
pub const MIN_LENGTH: f32 = 1.0e-6;
/// Smallest magnitude of a scale component (its reciprocal is the largest).
pub const MIN_SCALE: f32 = 1.0e-6;
/// Largest magnitude of a scale component.
pub const MAX_SCALE: f32 = 1.0e6;
/// Largest magnitude of an angle (rotations, rotate keys), in degrees, and of an angular
/// velocity, in degrees per second.
pub const MAX_ANGLE: f32 = 1.0e6;
/// Most rotation keys of a scene's tracks, all together, once their keys are split into
/// steps of at most 90° (a linear rotate key may turn many times; each 90° of turn costs
/// a key of 20 bytes, so this bounds them to 80 MiB).
pub const MAX_ROTATION_KEYS: usize = 1 << 22;

pub use crate::math::MAX_WORLD;
