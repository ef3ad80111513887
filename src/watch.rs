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

use crate::ecs::Stage;
use crate::error::{Error, Result};
use crate::job::Job;
use crate::live::{Live, LiveSink, Target};
use crate::pipeline::{Hooks, PngFile, PngFolder, Sink, render_sequence};
use crate::scene::Loader;
use crate::scene::ResourceLimits;
use crate::scene::load::read_bounded;

/// Debounce window: events closer together than this are merged.
pub const DEBOUNCE: Duration = Duration::from_millis(30);
/// How long to wait for a file that is momentarily missing or empty.
const REREAD_PATIENCE: Duration = Duration::from_millis(500);

/// What to watch and how to render.
#[derive(Clone, Debug)]
pub struct WatchOptions {
    /// The scene file.
    pub scene: PathBuf,
    /// What to render of every loaded scene (overrides validated against each).
    pub job: Job,
    /// Output folder.
    pub out_dir: PathBuf,
    /// Poll (every 100 ms, comparing contents) instead of relying on file-system events.
    pub poll: bool,
    /// Stop after this many completed full renders (the first one included).
    pub exit_after: Option<u32>,
    /// Size limits on the files and images a scene references.
    pub limits: ResourceLimits,
    /// The animation imported glTF files play (`--animation`).
    pub animation: Option<String>,
    /// The live view to show renders in, pass by pass (`watch --serve`): each frame is
    /// then rendered progressively ([`Job::progressive`]).
    pub live: Option<Live>,
    /// Called with the scene text before each load, on the load thread (fault injection
    /// for tests: a hook that panics stands for a bug in the loader).
    #[doc(hidden)]
    pub load_hook: Option<fn(&str)>,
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
    /// A folder to watch does not exist yet: watching it starts when it appears.
    Waiting {
        /// The folder.
        folder: PathBuf,
    },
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
            WatchEvent::Waiting { folder } => format!(
                "{}: no such folder yet; waiting for it to appear",
                folder.display()
            ),
        }
    }
}

/// What reaches the watcher's loop.
enum Msg {
    /// Files changed (absolute paths).
    Fs(Vec<PathBuf>),
    /// The preview of a render is on disk.
    Preview { generation: u32, latency: Duration },
    /// A render ended: its frame count, or why not.
    Done {
        generation: u32,
        outcome: Result<usize>,
        total: Duration,
    },
    /// The file watcher reported an error.
    WatchError(String),
    /// A load on the load thread ended.
    Loaded(Box<Loaded>),
}

/// A load's result, with the loader (and its caches) handed back.
struct Loaded {
    loader: Loader,
    outcome: LoadOutcome,
    cause: String,
    noticed: Instant,
}

/// What a load found.
enum LoadOutcome {
    /// The scene's files hold what was loaded last.
    Unchanged,
    /// The scene file could not be read (the watched files stay as they are).
    Unreadable(Error),
    /// The scene was read and loaded, or failed to: either way its referenced files (to
    /// watch) and the identity of the state read.
    Read {
        result: Result<Box<Stage>>,
        deps: Vec<PathBuf>,
        hash: u64,
    },
}

/// A load running on its own thread.
struct Loading {
    cancel: Arc<AtomicBool>,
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
        let err = |e: notify::Error| Error::Watch(e.to_string());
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

/// Reads the whole file (a regular file within `max` bytes), retrying briefly while it
/// is missing or empty.
fn read_settled(path: &Path, max: u64) -> Result<Vec<u8>> {
    let start = Instant::now();
    loop {
        match read_bounded(path, max) {
            Ok(bytes) if !bytes.trim_ascii().is_empty() => return Ok(bytes),
            Ok(bytes) if start.elapsed() > REREAD_PATIENCE => return Ok(bytes),
            Err(e)
                if start.elapsed() > REREAD_PATIENCE
                    || e.kind() != std::io::ErrorKind::NotFound =>
            {
                return Err(Error::io(path, e));
            }
            _ => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}

/// The text of a panic payload.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_default()
}

/// One load, on the load thread: read the scene, skip it if nothing changed, load it and
/// validate the job's settings against it.
fn load(
    loader: &mut Loader,
    scene_path: &Path,
    scene: &Path,
    job: &Job,
    previous: (Option<u64>, &[PathBuf]),
    hook: Option<fn(&str)>,
) -> LoadOutcome {
    // A glTF file is watched through the scene that imports it (the file is then one
    // of its dependencies).
    let bytes = if crate::scene::load::is_gltf(scene_path) {
        crate::scene::load::gltf_scene_text(scene).into_bytes()
    } else {
        match read_settled(scene_path, loader.limits.file_bytes) {
            Ok(bytes) => bytes,
            Err(e) => return LoadOutcome::Unreadable(e),
        }
    };
    let text = match crate::scene::load::scene_text(&bytes, scene) {
        Ok(text) => text,
        Err(e) => {
            return LoadOutcome::Read {
                result: Err(e),
                deps: previous.1.to_vec(),
                hash: combine_bytes(&bytes, previous.1),
            };
        }
    };
    if previous.0 == Some(content_hash(text, previous.1)) {
        return LoadOutcome::Unchanged;
    }
    if let Some(hook) = hook {
        hook(text);
    }
    let result = loader
        .load_str(text, scene)
        .and_then(|stage| job.settings(&stage).map(|_| Box::new(stage)));
    for w in &loader.warnings {
        crate::cli::warn(format_args!("warning: {w}"));
    }
    // The files this load referenced, found or not, as the load read them: watch them,
    // and remember exactly what was loaded (from the text and bytes used, never a fresh
    // read that a newer save may have changed).
    let deps = &loader.dependencies;
    LoadOutcome::Read {
        result,
        deps: deps.iter().map(|(p, _)| absolute(p)).collect(),
        hash: combine(text, deps.iter().map(|(_, h)| *h)),
    }
}

/// The identity of a scene file that is not text, with its dependencies as they are.
fn combine_bytes(bytes: &[u8], deps: &[PathBuf]) -> u64 {
    let mut h = DefaultHasher::new();
    bytes.hash(&mut h);
    combine("", deps.iter().map(|d| crate::scene::load::file_hash(d))) ^ h.finish()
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

/// Reports the wait for missing folder `d`, unless `waited` says it is reported already.
fn wait_for(waited: &mut BTreeSet<PathBuf>, d: &Path, report: &mut dyn FnMut(&WatchEvent)) {
    if waited.insert(d.to_path_buf()) {
        report(&WatchEvent::Waiting {
            folder: d.to_path_buf(),
        });
    }
}

/// The watched files and the folders watched for them.
#[derive(Default)]
struct Watches {
    dirs: BTreeSet<PathBuf>,
    files: HashSet<PathBuf>,
    /// Folders that could not be watched (they do not exist yet): retried.
    missing: BTreeSet<PathBuf>,
    /// Missing folders whose wait was reported (each once until it appears).
    waited: BTreeSet<PathBuf>,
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
            if !self.missing.remove(d) {
                debouncer.unwatch(d);
            }
        }
        for d in dirs.difference(&self.dirs) {
            if !d.is_dir() {
                // Watching starts when it appears (see `retry`).
                wait_for(&mut self.waited, d, report);
                self.missing.insert(d.clone());
            } else if let Err(e) = debouncer.watch(d) {
                report(&WatchEvent::Failed {
                    message: format!("{}: cannot watch: {e}", d.display()),
                });
            }
        }
        self.dirs = dirs;
    }

    /// Starts watching the missing folders that exist now, and marks watched folders
    /// that were removed (their watch went with them) as missing. Returns the cause of a
    /// reload if either happened (files may have appeared before the watch began, or
    /// gone without an event).
    fn retry(&mut self, debouncer: &mut AnyDebouncer) -> Option<&'static str> {
        let gone: Vec<PathBuf> = self
            .dirs
            .iter()
            .filter(|d| !self.missing.contains(*d) && !d.is_dir())
            .cloned()
            .collect();
        let removed = !gone.is_empty();
        for d in gone {
            debouncer.unwatch(&d);
            self.missing.insert(d);
        }
        let appeared: Vec<PathBuf> = self
            .missing
            .iter()
            .filter(|d| d.is_dir())
            .cloned()
            .collect();
        for d in &appeared {
            if debouncer.watch(d).is_ok() {
                self.missing.remove(d);
                self.waited.remove(d);
            }
        }
        if !appeared.is_empty() {
            Some("folder appeared")
        } else if removed {
            Some("folder removed")
        } else {
            None
        }
    }
}

/// A render in progress on its own thread.
struct Running {
    generation: u32,
    cancel: Arc<AtomicBool>,
    handle: JoinHandle<()>,
}

/// A loaded scene waiting for the cancelled render before it to end.
struct Queued {
    stage: Stage,
    cause: String,
    noticed: Instant,
    meshes_reused: usize,
    /// Whether this is the newest state loaded (false once a newer save has failed to
    /// load while this one waited): then its render clears the error on the page.
    clears_error: bool,
}

impl Running {
    /// Renders the preview, then the full job, of `stage` on a thread of its own,
    /// reporting both to `tx` (and every pass to `live`, if serving).
    fn start(
        q: Queued,
        job: Job,
        out_dir: PathBuf,
        generation: u32,
        tx: Sender<Msg>,
        live: Option<Live>,
    ) -> Running {
        let Queued {
            mut stage,
            noticed,
            clears_error,
            ..
        } = q;
        let cancel = Arc::new(AtomicBool::new(false));
        let c = cancel.clone();
        let handle = std::thread::spawn(move || {
            // One job into one target: with the live view, every pass goes to the page.
            let render = |stage: &mut Stage, job: &Job, target: Target| -> Result<usize> {
                // (The preview's frames are the full render's, smaller: it warns once.)
                let full = matches!(target, Target::Folder(_));
                let Some(live) = &live else {
                    let mut sink: Box<dyn Sink> = match target {
                        Target::Preview(file) => Box::new(PngFile::new(file)),
                        Target::Folder(dir) => Box::new(PngFolder::new(dir)),
                    };
                    return Ok(warned(
                        render_sequence(stage, job, &mut *sink, Hooks::cancel_on(&c))?,
                        full,
                    ));
                };
                let preview = matches!(target, Target::Preview(_));
                let mut sink = LiveSink::new(live.clone(), generation, noticed, target);
                let tick = || live.tile_done();
                let hooks = live_hooks(live, generation, &c, &tick, preview);
                Ok(warned(render_sequence(stage, job, &mut sink, hooks)?, full))
            };
            let work = std::panic::AssertUnwindSafe(|| -> Result<usize> {
                let preview = job.preview(&stage)?;
                if let Some(live) = &live {
                    live.begin(generation, &job.settings(&stage)?, clears_error);
                }
                render(
                    &mut stage,
                    &preview,
                    Target::Preview(out_dir.join("preview.png")),
                )?;
                let latency = noticed.elapsed();
                let _ = tx.send(Msg::Preview {
                    generation,
                    latency,
                });
                // Passes only where someone looks at them.
                let job = job.clone().progressive(live.is_some());
                render(&mut stage, &job, Target::Folder(out_dir.clone()))
            });
            // A bug must not silence the watcher: report a panic as a failed render.
            let outcome = std::panic::catch_unwind(work).unwrap_or_else(|p| {
                Err(Error::Internal(format!(
                    "while rendering: {}",
                    panic_text(&*p)
                )))
            });
            let _ = tx.send(Msg::Done {
                generation,
                outcome,
                total: noticed.elapsed(),
            });
        });
        Running {
            generation,
            cancel,
            handle,
        }
    }

    /// Cancels the render and waits for its thread (tiles check the flag, so this is
    /// prompt, and no temp file is left behind).
    fn stop(self) {
        self.cancel.store(true, Ordering::Relaxed);
        let _ = self.handle.join();
    }

    /// Cancels the render and waits at most `patience` for its thread to end; true if it
    /// did (a very slow tile is left to finish on its own while the process exits).
    fn stop_within(self, patience: Duration) -> bool {
        self.cancel.store(true, Ordering::Relaxed);
        let start = Instant::now();
        while !self.handle.is_finished() {
            if start.elapsed() > patience {
                return false;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let _ = self.handle.join();
        true
    }
}

/// The loop's hooks when serving: cancellation, and each pass's tiles to the live view.
fn live_hooks<'a>(
    live: &'a Live,
    generation: u32,
    cancel: &'a AtomicBool,
    tile_done: &'a (dyn Fn() + Sync),
    preview: bool,
) -> Hooks<'a> {
    let mut hooks = Hooks::cancel_on(cancel);
    hooks.tile_done = tile_done;
    // Numbered as the page numbers passes: 0 the preview, then the frame's from 1.
    let first = if preview { 0 } else { 1 };
    hooks.pass_start =
        Box::new(move |frame, pass, tiles| live.pass_start(generation, frame, pass + first, tiles));
    hooks
}

/// Whether the watcher goes on after a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Flow {
    Continue,
    Stop,
}

/// How long Ctrl-C waits for the render thread to stop before the watcher returns anyway.
const STOP_PATIENCE: Duration = Duration::from_millis(100);
/// How often folders that did not exist are looked for again.
const RETRY_EVERY: Duration = Duration::from_millis(200);

/// The watcher: reloads the scene when its files change and keeps one render running.
/// Loads run on a thread of their own (a slow or stuck load never makes the watcher
/// deaf, and a newer save cancels it); renders on another.
pub struct Watcher<'a> {
    opts: &'a WatchOptions,
    /// `opts.job` on a pool of its own: loads (whose BVH builds use rayon's global pool)
    /// never wait behind a render's tiles.
    job: Job,
    report: &'a mut dyn FnMut(&WatchEvent),
    scene_path: PathBuf,
    tx: Sender<Msg>,
    rx: Receiver<Msg>,
    debouncer: AnyDebouncer,
    watches: Watches,
    /// The loader and its caches, here between loads, on the load thread during one.
    loader: Option<Loader>,
    loading: Option<Loading>,
    /// The referenced files of the last load (absolute).
    deps: Vec<PathBuf>,
    /// The identity of the last scene state read ([`combine`]).
    last_hash: Option<u64>,
    running: Option<Running>,
    /// The next scene to render, once the cancelled `running` has ended.
    queued: Option<Queued>,
    generation: u32,
    completed: u32,
    /// A change noticed and not yet loaded: its cause and when it was noticed.
    pending: Option<(String, Instant)>,
}

impl<'a> Watcher<'a> {
    /// Starts watching `opts.scene` (its folder: the file need not exist yet, nor the
    /// folder); events go to `report`. The first load happens in [`Watcher::run`].
    pub fn new(opts: &'a WatchOptions, report: &'a mut dyn FnMut(&WatchEvent)) -> Result<Self> {
        let (tx, rx) = mpsc::channel();
        let debouncer = AnyDebouncer::new(opts.poll, tx.clone())?;
        let mut job = opts.job.clone();
        if job.pool.is_none() {
            job.pool = Some(Arc::new(crate::job::thread_pool(None)?));
        }
        let mut w = Watcher {
            opts,
            job,
            report,
            scene_path: absolute(&opts.scene),
            tx,
            rx,
            debouncer,
            watches: Watches::default(),
            loader: Some(Loader::with_limits(opts.limits).playing(opts.animation.clone())),
            loading: None,
            deps: Vec::new(),
            last_hash: None,
            running: None,
            queued: None,
            generation: 0,
            completed: 0,
            pending: Some(("initial load".into(), Instant::now())),
        };
        let files = [w.scene_path.clone()];
        w.watches.update(&files, &mut w.debouncer, w.report);
        Ok(w)
    }

    /// Runs until `stop` is set (Ctrl-C) or `exit_after` renders completed; returns
    /// within about 150 ms of `stop` whatever is loading or rendering. Bad scene
    /// content is reported and watching goes on.
    pub fn run(mut self, stop: &AtomicBool) -> Result<()> {
        let mut retried = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            if self.loading.is_none()
                && let Some((cause, noticed)) = self.pending.take()
            {
                self.reload(cause, noticed);
            }
            match self.rx.recv_timeout(Duration::from_millis(40)) {
                Ok(msg) => {
                    if self.on_msg(msg) == Flow::Stop {
                        break;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if retried.elapsed() >= RETRY_EVERY {
                retried = Instant::now();
                if let Some(what) = self.watches.retry(&mut self.debouncer)
                    && self.pending.is_none()
                {
                    self.pending = Some((what.into(), Instant::now()));
                }
            }
        }
        if let Some(l) = self.loading.take() {
            l.cancel.store(true, Ordering::Relaxed);
        }
        if let Some(r) = self.running.take()
            && !r.stop_within(STOP_PATIENCE)
        {
            crate::output::remove_temps_in_flight();
        }
        Ok(())
    }

    /// Starts loading the scene on the load thread (the result arrives as a message);
    /// if a load is already running, cancels it and loads again once it has ended.
    pub fn reload(&mut self, cause: String, noticed: Instant) {
        // Canonical once its folder exists (which may be a symlink made after start), as
        // the paths of events are.
        self.scene_path = absolute(&self.opts.scene);
        let Some(mut loader) = self.loader.take() else {
            if let Some(l) = &self.loading {
                l.cancel.store(true, Ordering::Relaxed);
            }
            self.pending = Some((cause, noticed));
            return;
        };
        let cancel = Arc::new(AtomicBool::new(false));
        loader.cancel = Some(cancel.clone());
        self.loading = Some(Loading {
            cancel: cancel.clone(),
        });
        let (scene_path, scene) = (self.scene_path.clone(), self.opts.scene.clone());
        let (job, hook, tx) = (self.opts.job.clone(), self.opts.load_hook, self.tx.clone());
        let (last_hash, deps) = (self.last_hash, self.deps.clone());
        std::thread::spawn(move || {
            let work = std::panic::AssertUnwindSafe(|| {
                load(
                    &mut loader,
                    &scene_path,
                    &scene,
                    &job,
                    (last_hash, &deps),
                    hook,
                )
            });
            // A bug must not silence the watcher: a panic is reported like a broken
            // save, and the loader starts afresh (its caches may be half updated).
            let outcome = std::panic::catch_unwind(work).unwrap_or_else(|p| {
                loader = Loader::with_limits(loader.limits).playing(loader.animation.clone());
                LoadOutcome::Read {
                    result: Err(Error::Internal(format!(
                        "while loading {}: {}",
                        scene.display(),
                        panic_text(&*p)
                    ))),
                    deps,
                    hash: 0,
                }
            });
            let _ = tx.send(Msg::Loaded(Box::new(Loaded {
                loader,
                outcome,
                cause,
                noticed,
            })));
        });
    }

    /// A load ended: start rendering what it loaded, or report why not.
    fn loaded(&mut self, l: Loaded) {
        let Loaded {
            mut loader,
            outcome,
            cause,
            noticed,
        } = l;
        loader.cancel = None;
        let meshes_reused = loader.meshes_reused;
        self.loader = Some(loader);
        let superseded = self
            .loading
            .take()
            .is_some_and(|l| l.cancel.load(Ordering::Relaxed));
        if superseded {
            // A newer change is pending; its load starts next.
            return;
        }
        let stage = match outcome {
            LoadOutcome::Unchanged => return (self.report)(&WatchEvent::Unchanged),
            LoadOutcome::Unreadable(e) => {
                self.last_hash = None;
                // A scene in a folder not made yet (or removed): a wait, not an error.
                if let Some(d) = self.scene_path.parent().filter(|d| !d.is_dir()) {
                    return wait_for(&mut self.watches.waited, d, self.report);
                }
                return self.load_failed(e);
            }
            LoadOutcome::Read { result, deps, hash } => {
                self.deps = deps;
                self.last_hash = Some(hash);
                let mut files = self.deps.clone();
                files.push(self.scene_path.clone());
                self.watches
                    .update(&files, &mut self.debouncer, self.report);
                match result {
                    Ok(stage) => *stage,
                    Err(e) => return self.load_failed(e),
                }
            }
        };
        let queued = Queued {
            stage,
            cause,
            noticed,
            meshes_reused,
            clears_error: true,
        };
        match &self.running {
            // The stale render stops at its next tile; the new one starts when it has
            // (two renders must not write the same frames). The watcher never waits.
            Some(r) => {
                r.cancel.store(true, Ordering::Relaxed);
                self.queued = Some(queued);
            }
            None => self.start(queued),
        }
    }

    /// Starts rendering a loaded scene.
    fn start(&mut self, q: Queued) {
        self.generation += 1;
        (self.report)(&WatchEvent::Started {
            generation: self.generation,
            cause: q.cause.clone(),
            meshes_reused: q.meshes_reused,
        });
        self.running = Some(Running::start(
            q,
            self.job.clone(),
            self.opts.out_dir.clone(),
            self.generation,
            self.tx.clone(),
            self.opts.live.clone(),
        ));
    }

    /// Handles one message from the file watcher, the load thread or the render thread.
    fn on_msg(&mut self, msg: Msg) -> Flow {
        match msg {
            Msg::Fs(paths) => {
                let hit = paths
                    .iter()
                    .find(|p| self.watches.files.contains(&absolute(p)));
                if let Some(p) = hit {
                    let name = p
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    self.pending = Some((format!("{name} changed"), Instant::now()));
                    // A load of an older state is wasted work: stop it.
                    if let Some(l) = &self.loading {
                        l.cancel.store(true, Ordering::Relaxed);
                    }
                }
            }
            Msg::Loaded(l) => self.loaded(*l),
            Msg::WatchError(message) => (self.report)(&WatchEvent::Failed { message }),
            Msg::Preview {
                generation,
                latency,
            } => (self.report)(&WatchEvent::Preview {
                generation,
                latency,
            }),
            Msg::Done {
                generation,
                outcome,
                total,
            } => {
                let current = self
                    .running
                    .as_ref()
                    .is_some_and(|r| r.generation == generation);
                if current {
                    // Its thread sends `Done` last: joining is immediate.
                    if let Some(r) = self.running.take() {
                        r.stop();
                    }
                }
                // Its end is reported before the next render starts.
                let flow = self.on_done(generation, outcome, total);
                if current
                    && flow == Flow::Continue
                    && let Some(q) = self.queued.take()
                {
                    self.start(q);
                }
                return flow;
            }
        }
        Flow::Continue
    }

    /// Reports the end of a render.
    fn on_done(&mut self, generation: u32, outcome: Result<usize>, total: Duration) -> Flow {
        match outcome {
            Ok(frames) => {
                (self.report)(&WatchEvent::Finished {
                    generation,
                    frames,
                    latency: total,
                });
                self.completed += 1;
                if self.opts.exit_after.is_some_and(|n| self.completed >= n) {
                    return Flow::Stop;
                }
            }
            Err(Error::Cancelled) => (self.report)(&WatchEvent::Cancelled { generation }),
            Err(e) => self.fail(e),
        }
        Flow::Continue
    }

    /// A save did not load: reported, and a scene still waiting to render is now older
    /// than the state on disk.
    fn load_failed(&mut self, e: Error) {
        if let Some(q) = &mut self.queued {
            q.clears_error = false;
        }
        self.fail(e);
    }

    fn fail(&mut self, e: Error) {
        (self.report)(&WatchEvent::Failed {
            message: e.to_string(),
        });
    }
}

/// Runs the watcher until `stop` is set (Ctrl-C) or `exit_after` renders completed.
/// Never returns an error for bad scene content: that is reported and watching goes on.
pub fn run(
    opts: &WatchOptions,
    stop: &AtomicBool,
    report: &mut dyn FnMut(&WatchEvent),
) -> Result<()> {
    match &opts.live {
        Some(live) => {
            let mut both = |e: &WatchEvent| {
                live.event(e);
                report(e)
            };
            Watcher::new(opts, &mut both)?.run(stop)
        }
        None => Watcher::new(opts, report)?.run(stop),
    }
}

/// The number of frames of `reports`, after warning (with `warn`) of any whose samples
/// were not finite.
fn warned(reports: Vec<crate::pipeline::FrameReport>, warn: bool) -> usize {
    for r in reports.iter().filter(|_| warn) {
        if let Some(w) = crate::progress::non_finite_warning(r) {
            crate::cli::warn(format_args!("warning: {w}"));
        }
    }
    reports.len()
}
