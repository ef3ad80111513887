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

/// The vertical field of view must be greater than this, in degrees.
pub const MIN_FOV: f32 = 0.0;
/// The vertical field of view must be less than this, in degrees.
pub const MAX_FOV: f32 = 180.0;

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

/// Keys of a `Smooth` rotation track must turn less than this from one to the next, in
/// degrees (per Euler angle).
pub const MAX_SMOOTH_TURN: f32 = 180.0;

/// Largest magnitude of a coordinate or length in the scene file (positions, translations,
/// radii, box corners, mesh vertices, light positions and sizes, velocities per second,
/// key values), in scene units. See [`MAX_WORLD`] for why.
pub const MAX_COORD: f32 = 1.0e6;
/// Smallest magnitude of a scale component (its reciprocal is the largest).
pub const MIN_SCALE: f32 = 1.0e-6;
/// Largest magnitude of a scale component.
pub const MAX_SCALE: f32 = 1.0e6;
/// Largest magnitude of an angle (rotations, rotate keys), in degrees, and of an angular
/// velocity, in degrees per second.
pub const MAX_ANGLE: f32 = 1.0e6;
/// Most rotation keys of one track once its keys are split into steps of at most 90°
/// (a linear rotate key may turn many times; each 90° of turn costs a key).
pub const MAX_ROTATION_KEYS: usize = 1 << 20;

pub use crate::math::MAX_WORLD;

/// Default largest referenced file (mesh, image), in bytes: 1 GiB.
pub const DEFAULT_MAX_FILE_BYTES: u64 = 1 << 30;
/// Default most texels of a decoded image: 8192 × 8192 (1 GiB once decoded).
pub const DEFAULT_MAX_TEXELS: u64 = 8192 * 8192;

/// Limits on the resources a scene may claim, each with an environment variable to
/// raise (or lower) it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ResourceLimits {
    /// Largest referenced file, bytes (`KINESCOPE_MAX_FILE_BYTES`).
    pub file_bytes: u64,
    /// Most texels of one decoded image (`KINESCOPE_MAX_TEXELS`).
    pub texels: u64,
    /// Most memory a frame's film and its encoding may take, bytes
    /// (`KINESCOPE_MAX_FILM_BYTES`); `None`: the memory available to the process.
    pub film_bytes: Option<u64>,
}

impl Default for ResourceLimits {
    fn default() -> Self {
        ResourceLimits {
            file_bytes: DEFAULT_MAX_FILE_BYTES,
            texels: DEFAULT_MAX_TEXELS,
            film_bytes: None,
        }
    }
}

/// The environment variable that sets [`ResourceLimits::file_bytes`].
pub const ENV_MAX_FILE_BYTES: &str = "KINESCOPE_MAX_FILE_BYTES";
/// The environment variable that sets [`ResourceLimits::texels`].
pub const ENV_MAX_TEXELS: &str = "KINESCOPE_MAX_TEXELS";
/// The environment variable that sets [`ResourceLimits::film_bytes`].
pub const ENV_MAX_FILM_BYTES: &str = "KINESCOPE_MAX_FILM_BYTES";

impl ResourceLimits {
    /// The defaults, with any limit set in the environment. An unreadable value is an
    /// error naming the variable.
    pub fn from_env() -> crate::error::Result<Self> {
        let mut l = ResourceLimits::default();
        if let Some(v) = env_size(ENV_MAX_FILE_BYTES)? {
            l.file_bytes = v;
        }
        if let Some(v) = env_size(ENV_MAX_TEXELS)? {
            l.texels = v;
        }
        l.film_bytes = env_size(ENV_MAX_FILM_BYTES)?;
        Ok(l)
    }
}

/// Parses a size: digits with an optional `K`, `M`, `G` or `T` suffix (powers of 1024).
pub fn parse_size(s: &str) -> Option<u64> {
    let s = s.trim();
    let (digits, shift) = match s.as_bytes().last()?.to_ascii_uppercase() {
        b'K' => (&s[..s.len() - 1], 10),
        b'M' => (&s[..s.len() - 1], 20),
        b'G' => (&s[..s.len() - 1], 30),
        b'T' => (&s[..s.len() - 1], 40),
        _ => (s, 0),
    };
    digits.parse::<u64>().ok()?.checked_mul(1u64 << shift)
}

fn env_size(var: &str) -> crate::error::Result<Option<u64>> {
    match std::env::var(var) {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Ok(v) => parse_size(&v).map(Some).ok_or_else(|| {
            crate::error::Error::Usage(format!(
                "{var}={}: expected a number of bytes, optionally with K, M, G or T",
                crate::error::clip(&v, 40)
            ))
        }),
        Err(std::env::VarError::NotUnicode(_)) => Err(crate::error::Error::Usage(format!(
            "{var}: not valid UTF-8"
        ))),
    }
}

/// A size for messages: `1 GiB`, `512 MiB`, `1.5 KiB`, `17 bytes`.
pub fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["bytes", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u < UNITS.len() - 1 {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} bytes")
    } else if v.fract() == 0.0 {
        format!("{v} {}", UNITS[u])
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}
