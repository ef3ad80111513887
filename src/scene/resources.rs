//! Resources of a load: the files a scene references (resolved against its folder,
//! recorded as dependencies with a hash of their content, found or not), and the caches
//! of mesh BVHs and decoded images keyed by content, so a reload rebuilds only what
//! changed.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::format::V3;
use super::validate::Ctx;
use crate::error::{Error, Result};
use crate::geometry::Mesh;
use crate::shading::image::Image;

/// Default largest referenced file (mesh, image), in bytes: 1 GiB.
pub const DEFAULT_MAX_FILE_BYTES: u64 = 1 << 30;
/// Default most texels of a decoded image: 8192 × 8192 (1 GiB once decoded, up to about
/// twice that while a 16-bit or data image is converted).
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
    pub fn from_env() -> Result<Self> {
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

fn env_size(var: &str) -> Result<Option<u64>> {
    match std::env::var(var) {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Ok(v) => parse_size(&v).map(Some).ok_or_else(|| {
            Error::Usage(format!(
                "{var}={}: expected a number, optionally with K, M, G or T (powers of 1024)",
                crate::error::clip(&v, 40)
            ))
        }),
        Err(std::env::VarError::NotUnicode(_)) => {
            Err(Error::Usage(format!("{var}: not valid UTF-8")))
        }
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

/// A cache during one load: hits come from `old`, everything used goes to `used` (so
/// entries no longer referenced are dropped after a successful load). `built` and
/// `reused` count distinct entries: those made by this load and those an earlier one
/// made; entities sharing one count once.
pub(super) struct Cache<'a, T> {
    pub(super) old: &'a HashMap<u64, Arc<T>>,
    pub(super) used: HashMap<u64, Arc<T>>,
    pub(super) built: usize,
    pub(super) reused: usize,
}

impl<'a, T> Cache<'a, T> {
    pub(super) fn new(old: &'a HashMap<u64, Arc<T>>) -> Self {
        Cache {
            old,
            used: HashMap::new(),
            built: 0,
            reused: 0,
        }
    }

    pub(super) fn get_or_build<E>(
        &mut self,
        key: u64,
        build: impl FnOnce() -> std::result::Result<T, E>,
    ) -> std::result::Result<Arc<T>, E> {
        // (Shared within this load: neither built nor reused.)
        if let Some(m) = self.used.get(&key) {
            return Ok(m.clone());
        }
        if let Some(m) = self.old.get(&key) {
            self.reused += 1;
            let m = m.clone();
            self.used.insert(key, m.clone());
            return Ok(m);
        }
        let m = Arc::new(build()?);
        self.built += 1;
        self.used.insert(key, m.clone());
        Ok(m)
    }
}

/// Files and caches available while building one scene.
pub(super) struct Resources<'a> {
    /// Folder of the scene file: referenced paths are relative to it.
    pub(super) base: PathBuf,
    pub(super) meshes: Cache<'a, Mesh>,
    /// The warnings of each mesh's file, under the mesh's key.
    pub(super) mesh_notes: Cache<'a, Vec<String>>,
    pub(super) images: Cache<'a, Image>,
    /// Every file referenced, with a hash of its content as read (None: missing).
    pub(super) deps: Vec<(PathBuf, Option<u64>)>,
    /// Size limits on files and images.
    pub(super) limits: ResourceLimits,
    /// What the files' readers noticed and worked around (an OBJ's dropped triangles).
    pub(super) warnings: Vec<String>,
}

impl Resources<'_> {
    /// The warnings of the mesh under `key` that this load gives: `fresh` (what building
    /// it just now noticed) or, for a mesh an earlier load built, what that load
    /// noticed; none when this load already gave them (entities sharing the mesh). They
    /// do not name the file or node, which the caller adds as this load reached them.
    pub(super) fn mesh_warnings(&mut self, key: u64, fresh: Vec<String>) -> Vec<String> {
        let first_use = !self.mesh_notes.used.contains_key(&key);
        let notes = self
            .mesh_notes
            .get_or_build(key, || Ok::<_, std::convert::Infallible>(fresh))
            .unwrap_or_else(|never| match never {});
        if first_use {
            notes.to_vec()
        } else {
            Vec::new()
        }
    }
}

/// Hash of a file's bytes (the same function the watcher uses to detect changes).
pub fn bytes_hash(bytes: &[u8]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    h.finish()
}

/// Hash of the file at `path` now (None if it cannot be read, or is not a regular file
/// within the default size limit).
pub fn file_hash(path: &Path) -> Option<u64> {
    read_bounded(path, DEFAULT_MAX_FILE_BYTES)
        .ok()
        .map(|b| bytes_hash(&b))
}

/// Reads the file at `path` whole, if it is a regular file of at most `max` bytes.
/// The type is checked before the file is opened, so a FIFO (which would block), a
/// device (`/dev/zero` never ends) or a folder is refused with a message saying what it
/// is; the size is checked from its metadata and again while reading (a file that
/// grows).
pub fn read_bounded(path: &Path, max: u64) -> std::io::Result<Vec<u8>> {
    use std::io::{Error, ErrorKind, Read};
    let meta = std::fs::metadata(path)?;
    let kind = file_kind(&meta);
    if let Some(kind) = kind {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!("is {kind}, not a regular file"),
        ));
    }
    let too_big = |size: u64| {
        Error::new(
            ErrorKind::FileTooLarge,
            format!(
                "is {}; the limit for a scene file or a file it references is {} (raise it with {ENV_MAX_FILE_BYTES}=<bytes>)",
                human_bytes(size),
                human_bytes(max)
            ),
        )
    };
    if meta.len() > max {
        return Err(too_big(meta.len()));
    }
    // Non-blocking on Linux, so a path swapped for a FIFO after the check above cannot
    // block the open; what was opened is checked again.
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        const O_NONBLOCK: i32 = 0o4000;
        options.custom_flags(O_NONBLOCK);
    }
    let file = options.open(path)?;
    if let Some(kind) = file_kind(&file.metadata()?) {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!("is {kind}, not a regular file"),
        ));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// What a non-regular file is (`None` for a regular file).
fn file_kind(meta: &std::fs::Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a folder");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

impl Resources<'_> {
    /// Resolves `rel` against the scene's folder, records it as a dependency (also when
    /// it is missing, so a watcher notices it appear), reads it, and returns its path,
    /// bytes and a cache key from its content (so an edit that keeps size and
    /// modification time is still seen) and `salt`.
    pub(super) fn file(
        &mut self,
        c: &Ctx,
        field: &str,
        rel: &str,
        salt: u64,
    ) -> Result<(PathBuf, Vec<u8>, u64)> {
        use std::hash::{Hash, Hasher};
        let path = self.base.join(rel);
        let read = read_bounded(&path, self.limits.file_bytes);
        let content = read.as_ref().ok().map(|b| bytes_hash(b));
        if !self.deps.iter().any(|(p, _)| *p == path) {
            self.deps.push((path.clone(), content));
        }
        // A path is repeated in full unless it is absurdly long.
        let shown = crate::error::clip(&path.display().to_string(), 4 * crate::error::MAX_ECHO);
        let bytes = read.map_err(|e| c.err(field, format!("{shown}: {e}")))?;
        let mut h = std::collections::hash_map::DefaultHasher::new();
        content.hash(&mut h);
        salt.hash(&mut h);
        Ok((path, bytes, h.finish()))
    }

    pub(super) fn image(
        &mut self,
        c: &Ctx,
        field: &str,
        rel: &str,
        srgb: bool,
    ) -> Result<Arc<Image>> {
        let (path, bytes, key) = self.file(c, field, rel, srgb as u64)?;
        let max = self.limits.texels;
        let (w, h) = Image::dimensions(&path, &bytes).map_err(|e| c.err(field, e.to_string()))?;
        if w as u64 * h as u64 > max {
            return Err(c.err(
                field,
                format!(
                    "{}: {w}x{h} is {} texels; the limit is {max} (raise it with {ENV_MAX_TEXELS}=<texels>)",
                    path.display(),
                    w as u64 * h as u64
                ),
            ));
        }
        self.images
            .get_or_build(key, || {
                Image::decode(&path, &bytes, srgb, self.limits.texels)
            })
            .map_err(|e| c.err(field, e.to_string()))
    }
}

pub(super) fn mesh_key(
    positions: &[V3],
    triangles: &[[u32; 3]],
    normals: &[V3],
    uvs: &[[f32; 2]],
) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    // The values' bytes a kilobyte per write: one write per value made an inline mesh
    // named by many entities (each entity's copy is hashed) cost more to key than to
    // build.
    fn words(mut v: impl Iterator<Item = u32>, h: &mut impl Hasher) {
        let mut buf = [0u8; 1024];
        loop {
            let mut n = 0;
            for w in v.by_ref().take(buf.len() / 4) {
                buf[n..n + 4].copy_from_slice(&w.to_le_bytes());
                n += 4;
            }
            if n == 0 {
                break;
            }
            h.write(&buf[..n]);
        }
    }
    positions.len().hash(&mut h);
    words(positions.as_flattened().iter().map(|x| x.to_bits()), &mut h);
    triangles.len().hash(&mut h);
    words(triangles.as_flattened().iter().copied(), &mut h);
    normals.len().hash(&mut h);
    words(normals.as_flattened().iter().map(|x| x.to_bits()), &mut h);
    uvs.len().hash(&mut h);
    words(uvs.as_flattened().iter().map(|x| x.to_bits()), &mut h);
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::mesh_key;

    /// Equal contents give equal keys; a change to any one value, or a value moved from
    /// one attribute to the next, gives another key.
    #[test]
    fn mesh_keys_follow_every_value() {
        let positions: Vec<[f32; 3]> = (0..700).map(|i| [i as f32, 0.5, -(i as f32)]).collect();
        let triangles: Vec<[u32; 3]> = (0..698).map(|i| [i, i + 1, i + 2]).collect();
        let normals = vec![[0.0, 1.0, 0.0]; 700];
        let uvs = vec![[0.25, 0.75]; 700];
        let key =
            |p: &[[f32; 3]], t: &[[u32; 3]], n: &[[f32; 3]], u: &[[f32; 2]]| mesh_key(p, t, n, u);
        let base = key(&positions, &triangles, &normals, &uvs);
        assert_eq!(
            base,
            key(&positions.clone(), &triangles.clone(), &normals, &uvs)
        );
        // The last position (past the first kilobyte's write), a triangle, a normal's
        // sign, a uv.
        let mut p = positions.clone();
        p[699][2] = -698.0;
        let mut t = triangles.clone();
        t[697][2] = 0;
        let mut n = normals.clone();
        n[3][0] = -0.0;
        let mut u = uvs.clone();
        u[699][1] = 0.5;
        let changed = [
            key(&p, &triangles, &normals, &uvs),
            key(&positions, &t, &normals, &uvs),
            key(&positions, &triangles, &n, &uvs),
            key(&positions, &triangles, &normals, &u),
            key(&positions, &triangles, &normals, &[]),
            key(&positions[..699], &triangles, &normals, &uvs),
        ];
        for (i, k) in changed.iter().enumerate() {
            assert_ne!(*k, base, "change {i}");
        }
        // The same values split differently between normals and nothing.
        assert_ne!(
            key(&positions, &triangles, &normals, &[]),
            key(&positions, &triangles, &[], &[])
        );
    }
}
