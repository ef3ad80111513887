//! The manifest of an output folder: what was rendered there, from which scene and
//! settings, so a re-run can skip what is done (`render --resume`) and a pipeline can
//! check what it got.
//!
//! `manifest.json` (or `manifest.shard-I-of-N.json` for one shard of a sharded run, so
//! shards sharing a folder never write the same file) holds the Kinescope version and
//! commit, the scene's path and content hash (the scene file and every file it
//! references, SHA-256), the effective settings and their hash, and per frame its file,
//! the file's SHA-256 and size, its render time and its rays. It is rewritten
//! atomically after every frame. `--resume` reads every manifest in the folder: a frame
//! is done when an entry of the same scene hash and settings names a file that is still
//! there with the recorded size and hash.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::film::Film;
use crate::frame::RenderSettings;
use crate::frames::Shard;
use crate::output::{encode_png, frame_file_name, remove_stale_temps, write_atomic};
use crate::pipeline::{PassReport, Sink};

/// The manifest's format version.
pub const FORMAT: u32 = 1;

/// One frame in a manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameEntry {
    /// The file, in the manifest's folder.
    pub file: String,
    /// SHA-256 of the file, hex.
    pub sha256: String,
    /// The file's size.
    pub bytes: u64,
    /// Seconds rendering it (all passes).
    pub render_s: f64,
    /// Rays traced.
    pub rays: u64,
}

/// An output folder's record of what it holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: u32,
    /// Kinescope's version.
    pub kinescope: String,
    /// The commit it was built from.
    pub commit: String,
    /// The scene file, as given.
    pub scene: String,
    /// SHA-256 over the scene and the files it references, hex.
    pub scene_hash: String,
    /// The effective settings (frames aside).
    pub settings: serde_json::Value,
    /// SHA-256 of `settings`, hex.
    pub settings_hash: String,
    /// The shard this file records, as `I/N`, if the run was split.
    pub shard: Option<String>,
    /// Frames by number.
    pub frames: BTreeMap<u32, FrameEntry>,
}

fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of bytes, hex.
pub fn sha256(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// The content hash of a scene: its text and the bytes of every file it references, in
/// order (a missing file counts as missing).
pub fn scene_hash(scene: &[u8], dependencies: &[PathBuf]) -> String {
    let mut h = Sha256::new();
    h.update(b"kinescope scene\0");
    h.update((scene.len() as u64).to_le_bytes());
    h.update(scene);
    for d in dependencies {
        match std::fs::read(d) {
            Ok(bytes) => {
                h.update([1]);
                h.update((bytes.len() as u64).to_le_bytes());
                h.update(&bytes);
            }
            Err(_) => h.update([0]),
        }
    }
    hex(&h.finalize())
}

/// The settings a frame's pixels depend on (its number aside), as JSON.
pub fn settings_value(s: &RenderSettings) -> serde_json::Value {
    serde_json::json!({
        "width": s.width,
        "height": s.height,
        "samples": s.spp,
        "max_depth": s.max_depth,
        "min_weight": s.min_weight,
        "fps": s.fps,
        "seed": s.seed,
        "background": s.background.to_array(),
        "ambient": s.ambient.to_array(),
    })
}

/// The file name of the manifest of `shard` (or of an unsplit run).
pub fn file_name(shard: Option<Shard>) -> String {
    match shard {
        Some(s) if s.count > 1 => format!("manifest.shard-{}-of-{}.json", s.index, s.count),
        _ => "manifest.json".into(),
    }
}

fn is_manifest_name(name: &str) -> bool {
    name == "manifest.json" || (name.starts_with("manifest.shard-") && name.ends_with(".json"))
}

impl Manifest {
    /// An empty manifest for a run.
    pub fn new(
        scene: &str,
        scene_hash: String,
        settings: &RenderSettings,
        shard: Option<Shard>,
    ) -> Manifest {
        let settings = settings_value(settings);
        Manifest {
            format: FORMAT,
            kinescope: env!("CARGO_PKG_VERSION").into(),
            commit: env!("KINESCOPE_COMMIT").into(),
            scene: scene.into(),
            scene_hash,
            settings_hash: sha256(settings.to_string().as_bytes()),
            settings,
            shard: shard
                .filter(|s| s.count > 1)
                .map(|s| format!("{}/{}", s.index, s.count)),
            frames: BTreeMap::new(),
        }
    }

    /// Every manifest in `dir` that parses (others are ignored: they belong to nothing
    /// this version can resume).
    pub fn read_all(dir: &Path) -> Vec<Manifest> {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return Vec::new();
        };
        let mut all = Vec::new();
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if !is_manifest_name(&name) {
                continue;
            }
            let parsed = crate::scene::load::read_bounded(&e.path(), 256 << 20)
                .ok()
                .and_then(|b| serde_json::from_slice::<Manifest>(&b).ok());
            if let Some(m) = parsed.filter(|m| m.format == FORMAT) {
                all.push(m);
            }
        }
        all
    }

    /// Whether `frame` is done in `dir` for this run's scene and settings, by any of
    /// `manifests`: an entry of the same hashes whose file is there, unchanged.
    pub fn is_done(&self, dir: &Path, manifests: &[Manifest], frame: u32) -> bool {
        manifests
            .iter()
            .filter(|m| m.scene_hash == self.scene_hash && m.settings_hash == self.settings_hash)
            .filter_map(|m| m.frames.get(&frame))
            .any(|e| {
                e.file == frame_file_name(frame)
                    && std::fs::read(dir.join(&e.file))
                        .is_ok_and(|b| b.len() as u64 == e.bytes && sha256(&b) == e.sha256)
            })
    }

    /// Writes the manifest to `dir` atomically.
    pub fn write(&self, dir: &Path, shard: Option<Shard>) -> Result<()> {
        let json = serde_json::to_vec_pretty(self).map_err(|e| Error::Report(e.to_string()))?;
        write_atomic(&dir.join(file_name(shard)), &json)
    }
}

/// Frames as 8-bit sRGB PNGs in a folder (the bytes `PngFolder` writes), each recorded
/// in the folder's manifest as it is written. Entries of earlier runs of the same scene
/// and settings are kept.
pub struct ManifestFolder {
    dir: PathBuf,
    manifest: Manifest,
    shard: Option<Shard>,
    /// The frame's render time and rays so far (its passes).
    pending: (f64, u64),
}

impl ManifestFolder {
    /// A sink writing into `dir`, recording into `manifest` (with the entries of an
    /// earlier run of the same scene and settings already in it, when resuming).
    pub fn new(dir: PathBuf, manifest: Manifest, shard: Option<Shard>) -> ManifestFolder {
        ManifestFolder {
            dir,
            manifest,
            shard,
            pending: (0.0, 0),
        }
    }
}

impl Sink for ManifestFolder {
    fn start(&mut self) -> Result<()> {
        remove_stale_temps(&self.dir, std::time::SystemTime::now());
        Ok(())
    }

    fn pass(&mut self, report: &PassReport, _film: &Film) -> Result<()> {
        self.pending.0 += report.render.as_secs_f64();
        self.pending.1 += report.stats.total();
        Ok(())
    }

    fn frame(&mut self, frame: u32, film: Film) -> Result<Option<PathBuf>> {
        let name = frame_file_name(frame);
        let path = self.dir.join(&name);
        let png = encode_png(&path, film.width, film.height, &film.to_srgb8())?;
        write_atomic(&path, &png)?;
        let (render_s, rays) = std::mem::take(&mut self.pending);
        self.manifest.frames.insert(
            frame,
            FrameEntry {
                file: name,
                sha256: sha256(&png),
                bytes: png.len() as u64,
                render_s: (render_s * 1e6).round() / 1e6,
                rays,
            },
        );
        self.manifest.write(&self.dir, self.shard)?;
        Ok(Some(path))
    }
}
