//! The manifest of an output folder: what was rendered there, from which scene and
//! settings, so a re-run can skip what is done (`render --resume`) and a pipeline can
//! check what it got.
//!
//! `manifest.json` (or `manifest.shard-I-of-N.json` for one shard of a sharded run, so
//! shards sharing a folder never write the same file) holds the Kinescope version and
//! commit, the scene's path and content hash (the scene file and every file it
//! references, SHA-256), the effective settings (outputs included) and their hash, and
//! per frame its files (one per format) with each file's SHA-256 and size, its render
//! time and its rays. It is rewritten atomically after every frame. `--resume` reads
//! every manifest in the folder: a frame is done when an entry of the same scene hash
//! and settings names the files this run would write, each still there with the
//! recorded size and hash.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::film::Film;
use crate::film::View;
use crate::frame::RenderSettings;
use crate::frames::Shard;
use crate::output::{Outputs, remove_stale_temps, write_atomic};
use crate::pipeline::{PassReport, Sink};

/// The manifest's format version.
pub const FORMAT: u32 = 2;

/// One file of a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileEntry {
    /// The file, in the manifest's folder.
    pub file: String,
    /// SHA-256 of the file, hex.
    pub sha256: String,
    /// The file's size.
    pub bytes: u64,
}

impl FileEntry {
    /// The entry of `bytes` written as `file`.
    pub fn of(file: String, bytes: &[u8]) -> FileEntry {
        FileEntry {
            file,
            sha256: sha256(bytes),
            bytes: bytes.len() as u64,
        }
    }

    /// Whether the file is in `dir` with the recorded size and hash.
    pub fn holds(&self, dir: &Path) -> bool {
        std::fs::read(dir.join(&self.file))
            .is_ok_and(|b| b.len() as u64 == self.bytes && sha256(&b) == self.sha256)
    }
}

/// One frame in a manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameEntry {
    /// Its files, one per format.
    pub files: Vec<FileEntry>,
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

/// The settings a frame's files depend on (its number aside), as JSON.
pub fn settings_value(s: &RenderSettings, outputs: &Outputs) -> serde_json::Value {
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
        "alpha": s.alpha,
        "exposure": s.view.exposure,
        "view": s.view.curve.name(),
        "formats": outputs.formats.iter().map(|f| f.name()).collect::<Vec<_>>(),
        "exr": if outputs.exr_float { "float" } else { "half" },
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
        outputs: &Outputs,
        shard: Option<Shard>,
    ) -> Manifest {
        let settings = settings_value(settings, outputs);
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
        read_named(dir).into_iter().map(|(_, m)| m).collect()
    }

    /// Whether `frame` is done in `dir` for this run's scene and settings, by any of
    /// `manifests`: an entry of the same hashes with the files `names`, each there,
    /// unchanged.
    pub fn is_done(
        &self,
        dir: &Path,
        manifests: &[Manifest],
        frame: u32,
        names: &[String],
    ) -> bool {
        manifests
            .iter()
            .filter(|m| m.scene_hash == self.scene_hash && m.settings_hash == self.settings_hash)
            .filter_map(|m| m.frames.get(&frame))
            .any(|e| {
                e.files.len() == names.len()
                    && e.files
                        .iter()
                        .zip(names)
                        .all(|(f, n)| f.file == *n && f.holds(dir))
            })
    }

    /// `manifests` (of shards sharing a folder) as one: the first's header, every frame
    /// of those with its scene and settings hashes, and no shard. An error names a
    /// manifest of another scene or settings.
    pub fn merge(manifests: &[(String, Manifest)]) -> Result<Manifest> {
        let Some((_, first)) = manifests.first() else {
            return Err(Error::Usage("no manifests to merge".into()));
        };
        let mut out = Manifest {
            shard: None,
            frames: BTreeMap::new(),
            ..first.clone()
        };
        for (name, m) in manifests {
            if m.scene_hash != first.scene_hash || m.settings_hash != first.settings_hash {
                return Err(Error::Usage(format!(
                    "{name} records another scene or other settings than {} (scene {} vs {}, settings {} vs {})",
                    manifests[0].0,
                    &m.scene_hash[..12.min(m.scene_hash.len())],
                    &first.scene_hash[..12.min(first.scene_hash.len())],
                    &m.settings_hash[..12.min(m.settings_hash.len())],
                    &first.settings_hash[..12.min(first.settings_hash.len())],
                )));
            }
            for (&f, e) in &m.frames {
                out.frames.entry(f).or_insert_with(|| e.clone());
            }
        }
        Ok(out)
    }

    /// Writes the manifest to `dir` atomically.
    pub fn write(&self, dir: &Path, shard: Option<Shard>) -> Result<()> {
        let json = serde_json::to_vec_pretty(self).map_err(|e| Error::Report(e.to_string()))?;
        write_atomic(&dir.join(file_name(shard)), &json)
    }
}

/// The manifests in `dir` that parse, with their file names, in name order.
fn read_named(dir: &Path) -> Vec<(String, Manifest)> {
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
            all.push((name, m));
        }
    }
    all.sort_by(|a, b| a.0.cmp(&b.0));
    all
}

/// The manifests of `dir` (its shards', and a merged one if any) as one
/// ([`Manifest::merge`]); an error if there are none.
pub fn merge_folder(dir: &Path) -> Result<Manifest> {
    let all = read_named(dir);
    if all.is_empty() {
        return Err(Error::Usage(format!(
            "{}: no manifest of this version (manifest.json, manifest.shard-I-of-N.json) to merge",
            dir.display()
        )));
    }
    Manifest::merge(&all)
}

/// Frames as files of each format of an [`Outputs`] (8-bit PNGs with the bytes
/// `PngFolder` writes), each frame recorded in the folder's manifest once its files are
/// written. Entries of earlier runs of the same scene and settings are kept.
pub struct ManifestFolder {
    outputs: Outputs,
    manifest: Manifest,
    shard: Option<Shard>,
    view: View,
    /// The frame's render time and rays so far (its passes).
    pending: (f64, u64),
}

impl ManifestFolder {
    /// A sink writing `outputs`, recording into `manifest` (with the entries of an
    /// earlier run of the same scene and settings already in it, when resuming).
    pub fn new(outputs: Outputs, manifest: Manifest, shard: Option<Shard>) -> ManifestFolder {
        ManifestFolder {
            outputs,
            manifest,
            shard,
            view: View::default(),
            pending: (0.0, 0),
        }
    }
}

impl Sink for ManifestFolder {
    fn start(&mut self, settings: &RenderSettings) -> Result<()> {
        self.view = settings.view;
        remove_stale_temps(self.outputs.naming.dir(), std::time::SystemTime::now());
        Ok(())
    }

    fn pass(&mut self, report: &PassReport, _film: &Film) -> Result<()> {
        self.pending.0 += report.render.as_secs_f64();
        self.pending.1 += report.stats.total();
        Ok(())
    }

    fn frame(&mut self, frame: u32, film: Film) -> Result<Option<PathBuf>> {
        let o = &self.outputs;
        let mut files = Vec::with_capacity(o.formats.len());
        let mut first = None;
        for &format in &o.formats {
            let name = o.naming.file_name(frame, format);
            let path = o.naming.dir().join(&name);
            let bytes = crate::encode::encode(&path, &film, format, &self.view, o.exr_float)?;
            write_atomic(&path, &bytes)?;
            files.push(FileEntry::of(name, &bytes));
            first.get_or_insert(path);
        }
        let (render_s, rays) = std::mem::take(&mut self.pending);
        self.manifest.frames.insert(
            frame,
            FrameEntry {
                files,
                render_s: (render_s * 1e6).round() / 1e6,
                rays,
            },
        );
        self.manifest.write(o.naming.dir(), self.shard)?;
        Ok(first)
    }
}
