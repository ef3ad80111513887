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
use crate::output::{Format, Naming, Outputs, remove_stale_temps, write_atomic};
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
    let mut v = serde_json::json!({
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
        "formats": outputs.formats.iter().map(|f| f.name()).collect::<Vec<_>>(),
    });
    // Only what changes the files this run writes: the view transform for display
    // formats, precision and layers for EXR.
    let o = v.as_object_mut().expect("an object");
    if outputs.formats.iter().any(|f| f.is_display()) {
        // `+ 0.0` makes -0 and 0 one setting.
        o.insert("exposure".into(), (s.view.exposure + 0.0).into());
        o.insert("view".into(), s.view.curve.name().into());
    }
    if outputs.formats.contains(&Format::Exr) {
        o.insert(
            "exr".into(),
            if outputs.exr_float { "float" } else { "half" }.into(),
        );
        o.insert("aovs".into(), outputs.aovs.into());
    }
    v
}

/// The file name of the manifest of `shard` (or of an unsplit run) of the frames named by
/// `naming`: `manifest.json` in a folder of `frame_NNNN` files, `sc010_####.manifest.json`
/// for a pattern (so sequences of several patterns can share a folder), with
/// `.shard-I-of-N` before `.json` for one shard.
pub fn file_name(naming: &Naming, shard: Option<Shard>) -> String {
    let prefix = naming.manifest_prefix();
    match shard {
        Some(s) if s.count > 1 => {
            format!("{prefix}manifest.shard-{}-of-{}.json", s.index, s.count)
        }
        _ => format!("{prefix}manifest.json"),
    }
}

/// Whether `name` is a manifest of the frames `naming` names; `Some(true)` for a
/// shard's.
fn manifest_kind(naming: &Naming, name: &str) -> Option<bool> {
    let rest = name.strip_prefix(&naming.manifest_prefix())?;
    if rest == "manifest.json" {
        Some(false)
    } else {
        (rest.starts_with("manifest.shard-") && rest.ends_with(".json")).then_some(true)
    }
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

    /// Every manifest of the frames `naming` names that parses, and a warning for each
    /// one that does not (it records nothing this version can resume).
    pub fn read_all(naming: &Naming) -> (Vec<Manifest>, Vec<String>) {
        let (all, bad) = read_named(naming);
        (all.into_iter().map(|(_, m)| m).collect(), bad)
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
                let mut what = Vec::new();
                if m.scene_hash != first.scene_hash {
                    what.push("the scene's contents".to_string());
                }
                if let (Some(a), Some(b)) = (m.settings.as_object(), first.settings.as_object()) {
                    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
                    keys.sort();
                    keys.dedup();
                    for k in keys {
                        if a.get(k) != b.get(k) {
                            what.push(format!(
                                "{k} ({} against {})",
                                a.get(k).map_or("none".into(), |v| v.to_string()),
                                b.get(k).map_or("none".into(), |v| v.to_string())
                            ));
                        }
                    }
                }
                return Err(Error::Usage(format!(
                    "{name} and {} record different renders: {}",
                    manifests[0].0,
                    crate::error::clip(&what.join(", "), 400)
                )));
            }
            for (&f, e) in &m.frames {
                out.frames.entry(f).or_insert_with(|| e.clone());
            }
        }
        Ok(out)
    }

    /// Writes the manifest of the frames `naming` names atomically.
    pub fn write(&self, naming: &Naming, shard: Option<Shard>) -> Result<()> {
        let json = serde_json::to_vec_pretty(self).map_err(|e| Error::Report(e.to_string()))?;
        write_atomic(&naming.dir().join(file_name(naming, shard)), &json)
    }
}

/// The manifests of the frames `naming` names that parse, with their file names, in
/// name order; and a warning for each that does not.
fn read_named(naming: &Naming) -> (Vec<(String, Manifest)>, Vec<String>) {
    let dir = naming.dir();
    let (mut all, mut bad) = (Vec::new(), Vec::new());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return (all, bad);
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if manifest_kind(naming, &name).is_none() {
            continue;
        }
        let parsed = crate::scene::load::read_bounded(&e.path(), 256 << 20)
            .map_err(|e| e.to_string())
            .and_then(|b| serde_json::from_slice::<Manifest>(&b).map_err(|e| e.to_string()));
        match parsed {
            Ok(m) if m.format == FORMAT => all.push((name, m)),
            Ok(m) => bad.push(format!(
                "{}: a manifest of format {} (this version reads {FORMAT}) is ignored",
                e.path().display(),
                m.format
            )),
            Err(msg) => bad.push(format!(
                "{}: not a manifest this version reads ({}), ignored",
                e.path().display(),
                crate::error::clip(&msg, 120)
            )),
        }
    }
    all.sort_by(|a, b| a.0.cmp(&b.0));
    (all, bad)
}

/// What `kinescope manifest merge` found: the merged manifest, and warnings.
pub struct Merged {
    /// The manifests as one.
    pub manifest: Manifest,
    /// Manifests ignored, and shards missing.
    pub warnings: Vec<String>,
}

/// The manifests of the frames `naming` names, as one ([`Manifest::merge`]): the shards'
/// when there are any (a merged manifest beside them is the output, not an input), else
/// the folder's one. Missing shards are warnings; no manifest is an error.
pub fn merge_folder(naming: &Naming) -> Result<Merged> {
    let dir = naming.dir();
    if !dir.is_dir() {
        return Err(Error::Usage(format!("{}: no such folder", dir.display())));
    }
    let (mut all, mut warnings) = read_named(naming);
    if all.iter().any(|(_, m)| m.shard.is_some()) {
        all.retain(|(_, m)| m.shard.is_some());
        // Shards missing of their count.
        let shards: Vec<(u32, u32)> = all
            .iter()
            .filter_map(|(_, m)| {
                let (i, n) = m.shard.as_deref()?.split_once('/')?;
                Some((i.parse().ok()?, n.parse().ok()?))
            })
            .collect();
        if let Some(&(_, n)) = shards.first() {
            let missing: Vec<String> = (0..n)
                .filter(|i| !shards.iter().any(|&(j, m)| j == *i && m == n))
                .map(|i| i.to_string())
                .collect();
            if !missing.is_empty() {
                warnings.push(format!(
                    "no manifest of shard(s) {} of {n}: their frames are not in the merge",
                    crate::error::clip(&missing.join(", "), 120)
                ));
            }
        }
    }
    if all.is_empty() {
        let prefix = naming.manifest_prefix();
        return Err(Error::Usage(format!(
            "{}: no manifest of this version ({}, {prefix}manifest.shard-I-of-N.json) to merge",
            dir.display(),
            file_name(naming, None),
        )));
    }
    Ok(Merged {
        manifest: Manifest::merge(&all)?,
        warnings,
    })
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
        // A frame whose files this one just overwrote (one file named for every frame,
        // `--out shot.png`, rendered again at another frame) is no longer on disk.
        self.manifest.frames.retain(|&f, entry| {
            f == frame
                || !entry
                    .files
                    .iter()
                    .any(|e| files.iter().any(|n| n.file == e.file))
        });
        self.manifest.frames.insert(
            frame,
            FrameEntry {
                files,
                render_s: (render_s * 1e6).round() / 1e6,
                rays,
            },
        );
        self.manifest.write(&o.naming, self.shard)?;
        Ok(first)
    }
}
