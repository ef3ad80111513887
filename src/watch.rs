//! `kinescope watch`: re-render whenever the scene (or a file it references) changes.
//!
//! - The parent folders of the watched files are watched (not the files), and events are
//!   filtered by path, so saves that write a temp file and rename it over the scene (vim,
//!   VS Code, JetBrains) or delete and recreate it (neovim) keep working, and editor
//!   droppings (swap, backup, temp files) never match.
//! - Events are debounced (notify-debouncer-full); then the whole file is re-read, with
//!   brief retries while it is missing or empty (the gap of a delete-then-rename save), and
//!   a reload whose content hash did not change is skipped.
//! - A new scene is built to the side; only a successful load replaces the running job. A
//!   broken edit prints its error (file:line:column) and changes nothing on disk; the first
//!   load may fail too, and the watcher still starts.
//! - Each accepted change cancels the stale render cooperatively (tiles check a flag),
//!   writes a quick preview (quarter resolution, 1 sample per pixel) to `preview.png`, then
//!   the full frames. Renders of outdated scenes are never queued.
//! - Mesh BVHs whose source did not change are reused across reloads (`scene::Loader`).
//! - `--poll` uses notify's polling watcher (every 100 ms, modification time and content) for
//!   file systems whose events do not arrive.

use std::collections::hash_map::DefaultHasher;
use std::collections::{BTreeSet, HashSet};
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use notify::{PollWatcher, RecommendedWatcher, RecursiveMode};
use notify_debouncer_full::{
    DebounceEventResult, Debouncer, NoCache, RecommendedCache, new_debouncer_opt,
};

use crate::ecs::run_frame;
use crate::error::{Error, Result};
use crate::output::write_png_atomic;
use crate::pipeline::{Hooks, Overrides, render_sequence};
use crate::render::render_frame;
use crate::scene::{Loader, Scene};

/// Debounce window: events closer together than this are merged.
pub const DEBOUNCE: Duration = Duration::from_millis(30);
/// How long to wait for a file that is momentarily missing or empty.
const REREAD_PATIENCE: Duration = Duration::from_millis(500);

/// What to watch and how to render.
#[derive(Clone, Debug)]
pub struct WatchOptions {
    /// The scene file.
    pub scene: PathBuf,
    /// Command-line overrides applied to every loaded scene.
    pub overrides: Overrides,
    /// Output folder.
    pub out_dir: PathBuf,
    /// Poll (mtime + size) instead of relying on file-system events.
    pub poll: bool,
    /// Stop after this many completed full renders (the first one included).
    pub exit_after: Option<u32>,
}

/// What the watcher did, for the CLI to print and tests to observe.
#[derive(Clone, Debug, PartialEq)]
pub enum WatchEvent {
    /// A new scene was loaded and its render started.
    Started {
        /// Counts renders started.
        generation: u32,
        /// What triggered it.
        cause: String,
        /// Mesh BVHs reused from the previous load.
        meshes_reused: usize,
    },
    /// The preview of `generation` was written.
    Preview {
        /// Which render.
        generation: u32,
        /// From the change being noticed to the preview on disk.
        latency: Duration,
    },
    /// All frames of `generation` were written.
    Finished {
        /// Which render.
        generation: u32,
        /// Frames written.
        frames: usize,
        /// From the change being noticed to the last frame on disk.
        latency: Duration,
    },
    /// `generation` was cancelled by a newer edit.
    Cancelled {
        /// Which render.
        generation: u32,
    },
    /// The scene failed to load or render; the previous frames are untouched.
    Failed {
        /// The error, with file:line:column where it applies.
        message: String,
    },
    /// The file changed on disk but its content did not.
    Unchanged,
}

impl WatchEvent {
    /// One line for the terminal.
    pub fn line(&self) -> String {
        match self {
            WatchEvent::Started {
                generation,
                cause,
                meshes_reused,
            } => format!("[{generation}] {cause}: rendering (mesh BVHs reused: {meshes_reused})"),
            WatchEvent::Preview {
                generation,
                latency,
            } => {
                format!("[{generation}] preview in {} ms", latency.as_millis())
            }
            WatchEvent::Finished {
                generation,
                frames,
                latency,
            } => format!(
                "[{generation}] {frames} frame(s) done {:.3} s after the change",
                latency.as_secs_f64()
            ),
            WatchEvent::Cancelled { generation } => {
                format!("[{generation}] cancelled by a newer edit")
            }
            WatchEvent::Failed { message } => {
                format!("error: {message} (last good frames kept; still watching)")
            }
            WatchEvent::Unchanged => "change without new content: skipped".into(),
        }
    }
}

enum Msg {
    /// Files changed (absolute paths).
    Fs(Vec<PathBuf>),
    /// A render job ended.
    Done {
        generation: u32,
        outcome: Result<usize>,
        preview: Option<Duration>,
        total: Duration,
    },
    /// The watcher reported an error.
    WatchError(String),
}

enum AnyDebouncer {
    Events(Debouncer<RecommendedWatcher, RecommendedCache>),
    Poll(Debouncer<PollWatcher, NoCache>),
}

impl AnyDebouncer {
    fn new(poll: bool, tx: Sender<Msg>) -> Result<AnyDebouncer> {
        let handler = move |r: DebounceEventResult| {
            let msg = match r {
                Ok(events) => Msg::Fs(events.into_iter().flat_map(|e| e.event.paths).collect()),
                Err(errors) => Msg::WatchError(
                    errors
                        .iter()
                        .map(|e| e.to_string())
                        .collect::<Vec<_>>()
                        .join("; "),
                ),
            };
            let _ = tx.send(msg);
        };
        let config = notify_debouncer_full::Config::default().with_timeout(DEBOUNCE);
        let err = |e: notify::Error| Error::Usage(format!("cannot watch files: {e}"));
        Ok(if poll {
            // Modification time plus content: a coarse mtime (1 s on some file systems)
            // must not hide a quick second edit.
            let notify_config = notify::Config::default()
                .with_poll_interval(Duration::from_millis(100))
                .with_compare_contents(true);
            AnyDebouncer::Poll(
                new_debouncer_opt(config.with_notify_config(notify_config), handler, NoCache)
                    .map_err(err)?,
            )
        } else {
            AnyDebouncer::Events(
                new_debouncer_opt(config, handler, RecommendedCache::new()).map_err(err)?,
            )
        })
    }

    fn watch(&mut self, dir: &Path) -> notify::Result<()> {
        match self {
            AnyDebouncer::Events(d) => d.watch(dir, RecursiveMode::NonRecursive),
            AnyDebouncer::Poll(d) => d.watch(dir, RecursiveMode::NonRecursive),
        }
    }

    fn unwatch(&mut self, dir: &Path) {
        let _ = match self {
            AnyDebouncer::Events(d) => d.unwatch(dir),
            AnyDebouncer::Poll(d) => d.unwatch(dir),
        };
    }
}

/// An absolute, normalised form of `p` (the file itself may not exist right now).
fn absolute(p: &Path) -> PathBuf {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    match (abs.parent(), abs.file_name()) {
        (Some(dir), Some(name)) => dir
            .canonicalize()
            .unwrap_or_else(|_| dir.to_path_buf())
            .join(name),
        _ => abs,
    }
}

/// Reads the whole file, retrying briefly while it is missing or empty.
fn read_settled(path: &Path) -> Result<String> {
    let start = Instant::now();
    loop {
        match std::fs::read_to_string(path) {
            Ok(text) if !text.trim().is_empty() => return Ok(text),
            Ok(text) if start.elapsed() > REREAD_PATIENCE => return Ok(text),
            Err(e) if start.elapsed() > REREAD_PATIENCE => return Err(Error::io(path, e)),
            _ => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}

/// Identity of a scene state: its text and the contents of the files it references.
fn combine(text: &str, deps: impl Iterator<Item = Option<u64>>) -> u64 {
    let mut h = DefaultHasher::new();
    text.hash(&mut h);
    for d in deps {
        d.hash(&mut h);
    }
    h.finish()
}

/// The identity of the scene state on disk now (same function of the same inputs as
/// [`combine`] over what a load read).
fn content_hash(text: &str, deps: &[PathBuf]) -> u64 {
    combine(text, deps.iter().map(|d| crate::scene::load::file_hash(d)))
}

/// The watched files and the folders watched for them.
#[derive(Default)]
struct Watches {
    dirs: BTreeSet<PathBuf>,
    files: HashSet<PathBuf>,
}

impl Watches {
    fn update(
        &mut self,
        files: &[PathBuf],
        debouncer: &mut AnyDebouncer,
        report: &mut dyn FnMut(&WatchEvent),
    ) {
        self.files = files.iter().cloned().collect();
        let dirs: BTreeSet<PathBuf> = self
            .files
            .iter()
            .filter_map(|f| f.parent().map(Path::to_path_buf))
            .collect();
        for d in self.dirs.difference(&dirs) {
            debouncer.unwatch(d);
        }
        for d in dirs.difference(&self.dirs) {
            if let Err(e) = debouncer.watch(d) {
                report(&WatchEvent::Failed {
                    message: format!("{}: cannot watch: {e}", d.display()),
                });
            }
        }
        self.dirs = dirs;
    }
}

struct Job {
    cancel: Arc<AtomicBool>,
    handle: JoinHandle<()>,
}

fn start_job(
    mut scene: Scene,
    out_dir: PathBuf,
    generation: u32,
    noticed: Instant,
    pool: Arc<rayon::ThreadPool>,
    tx: Sender<Msg>,
) -> Job {
    let cancel = Arc::new(AtomicBool::new(false));
    let c = cancel.clone();
    let handle = std::thread::spawn(move || {
        let mut preview = None;
        let work = std::panic::AssertUnwindSafe(|| {
            pool.install(|| -> Result<usize> {
                // Preview: quarter resolution, 1 sample per pixel, first frame.
                let full = scene.settings.clone();
                scene.settings.width = (full.width / 4).max(1);
                scene.settings.height = (full.height / 4).max(1);
                scene.settings.spp = 1;
                let (snap, _) = run_frame(&mut scene, full.frames.start);
                scene.settings = full;
                let r = render_frame(&snap, &c, &|| {})?;
                write_png_atomic(
                    &out_dir.join("preview.png"),
                    r.film.width,
                    r.film.height,
                    &r.film.to_srgb8(),
                )?;
                preview = Some(noticed.elapsed());
                let _ = tx.send(Msg::Done {
                    generation,
                    outcome: Ok(0),
                    preview,
                    total: Duration::ZERO,
                });
                let reports = render_sequence(
                    &mut scene,
                    &out_dir,
                    Hooks {
                        cancel: &c,
                        tile_done: &|| {},
                        frame_start: &mut |_| {},
                        frame_done: &mut |_| {},
                    },
                )?;
                Ok(reports.len())
            })
        });
        // A bug must not silence the watcher: report a panic as a failed render.
        let outcome = std::panic::catch_unwind(work).unwrap_or_else(|p| {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(Error::Usage(format!(
                "internal error while rendering: {what}"
            )))
        });
        let _ = tx.send(Msg::Done {
            generation,
            outcome,
            preview: None,
            total: noticed.elapsed(),
        });
    });
    Job { cancel, handle }
}

/// Runs the watcher until `stop` is set (Ctrl-C) or `exit_after` renders completed.
/// Never returns an error for bad scene content: that is reported and watching goes on.
pub fn run(
    opts: &WatchOptions,
    stop: &AtomicBool,
    report: &mut dyn FnMut(&WatchEvent),
) -> Result<()> {
    if opts.overrides.threads == Some(0) {
        return Err(Error::Usage("--threads must be at least 1".into()));
    }
    let scene_path = absolute(&opts.scene);
    let mut threads = rayon::ThreadPoolBuilder::new();
    if let Some(n) = opts.overrides.threads {
        threads = threads.num_threads(n);
    }
    let pool = Arc::new(
        threads
            .build()
            .map_err(|e| Error::Usage(format!("thread pool: {e}")))?,
    );
    let (tx, rx): (Sender<Msg>, Receiver<Msg>) = mpsc::channel();
    let mut debouncer = AnyDebouncer::new(opts.poll, tx.clone())?;

    let mut loader = Loader::default();
    let mut watches = Watches::default();
    let mut deps: Vec<PathBuf> = Vec::new();
    let mut last_hash: Option<u64> = None;
    let mut job: Option<Job> = None;
    let mut generation = 0u32;
    let mut completed = 0u32;
    watches.update(std::slice::from_ref(&scene_path), &mut debouncer, report);

    let mut pending: Option<(String, Instant)> = Some(("initial load".into(), Instant::now()));
    loop {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if let Some((cause, noticed)) = pending.take() {
            match read_settled(&scene_path) {
                Err(e) => {
                    last_hash = None;
                    report(&WatchEvent::Failed {
                        message: e.to_string(),
                    });
                }
                Ok(text) if last_hash == Some(content_hash(&text, &deps)) => {
                    report(&WatchEvent::Unchanged)
                }
                Ok(text) => {
                    let loaded = loader.load_str(&text, &opts.scene).and_then(|mut scene| {
                        opts.overrides.apply(&mut scene)?;
                        Ok(scene)
                    });
                    // The files this load referenced, found or not, as the load read them:
                    // watch them, and remember exactly what was loaded (from the text and
                    // bytes used, never a fresh read that a newer save may have changed).
                    deps = loader
                        .dependencies
                        .iter()
                        .map(|(p, _)| absolute(p))
                        .collect();
                    last_hash = Some(combine(&text, loader.dependencies.iter().map(|(_, h)| *h)));
                    let mut files = deps.clone();
                    files.push(scene_path.clone());
                    watches.update(&files, &mut debouncer, report);
                    match loaded {
                        Err(e) => report(&WatchEvent::Failed {
                            message: e.to_string(),
                        }),
                        Ok(scene) => {
                            if let Some(j) = job.take() {
                                j.cancel.store(true, Ordering::Relaxed);
                                let _ = j.handle.join();
                            }
                            generation += 1;
                            report(&WatchEvent::Started {
                                generation,
                                cause,
                                meshes_reused: loader.meshes_reused,
                            });
                            job = Some(start_job(
                                scene,
                                opts.out_dir.clone(),
                                generation,
                                noticed,
                                pool.clone(),
                                tx.clone(),
                            ));
                        }
                    }
                }
            }
        }
        let msg = match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(m) => m,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        match msg {
            Msg::Fs(paths) => {
                let hits: Vec<&PathBuf> = paths
                    .iter()
                    .filter(|p| watches.files.contains(&absolute(p)))
                    .collect();
                if let Some(p) = hits.first() {
                    let name = p
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    pending = Some((format!("{name} changed"), Instant::now()));
                }
            }
            Msg::WatchError(e) => report(&WatchEvent::Failed { message: e }),
            Msg::Done {
                generation: g,
                outcome,
                preview,
                total,
            } => {
                if let Some(latency) = preview {
                    report(&WatchEvent::Preview {
                        generation: g,
                        latency,
                    });
                    continue;
                }
                match outcome {
                    Ok(frames) => {
                        report(&WatchEvent::Finished {
                            generation: g,
                            frames,
                            latency: total,
                        });
                        completed += 1;
                        if opts.exit_after.is_some_and(|n| completed >= n) {
                            break;
                        }
                    }
                    Err(Error::Cancelled) => report(&WatchEvent::Cancelled { generation: g }),
                    Err(e) => report(&WatchEvent::Failed {
                        message: e.to_string(),
                    }),
                }
            }
        }
    }
    if let Some(j) = job.take() {
        j.cancel.store(true, Ordering::Relaxed);
        let _ = j.handle.join();
    }
    Ok(())
}
