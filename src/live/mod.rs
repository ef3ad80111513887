//! The live view (`kinescope watch --serve`): the watcher's renders, pass by pass, in a
//! browser.
//!
//! - [`Live`] is the hub: the render thread and the watcher tell it what happened (a
//!   render began, a pass or a frame is done, a save failed), it keeps the state a newly
//!   opened page needs and pushes each change to every open page as a server-sent event.
//!   Pushing never waits: each page has a short queue, and a page whose queue is full
//!   (it stopped reading) is dropped, so a slow client never slows the render.
//! - [`LiveSink`] is the sink the watcher renders into when serving: it writes frames as
//!   [`PngFolder`](crate::pipeline::PngFolder) does (the same bytes) and hands every
//!   pass's image to the hub.
//! - [`http`] serves the embedded page, the event stream and the images.
//!
//! The events, as `event: NAME` with a JSON `data:` line (times in milliseconds):
//! `hello` (on connecting: the whole state), `started` (a new scene is rendering: its
//! size, samples, frames and fps), `progress` (tiles of the running pass, at most ten a
//! second), `pass` (a pass's image is ready: frame, pass, spp, size, times, Mrays/s and
//! the image's URL), `frame` (a frame is final and on disk), `finished`, `cancelled`
//! and `failed` (a save that did not load, with its file:line:column; not `error`,
//! which is EventSource's own name for a lost connection).

pub mod http;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::error::Result;
use crate::film::Film;
use crate::frame::RenderSettings;
use crate::output::{frame_path, remove_stale_temps, write_atomic};
use crate::pipeline::{PassReport, Sink};
use crate::watch::WatchEvent;

/// Events queued for one page before it counts as not reading and is dropped.
pub const CLIENT_QUEUE: usize = 256;
/// Pages that may be connected at once (more are refused with 503).
pub const MAX_CLIENTS: usize = 32;
/// Least time between two `progress` events.
pub const PROGRESS_EVERY: Duration = Duration::from_millis(100);
/// Pass images kept for the pages to fetch (the latest ones).
pub const PASS_IMAGES: usize = 8;

/// The hub of the live view (cheap to clone: all clones are one hub).
#[derive(Clone)]
pub struct Live {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for Live {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Live")
            .field("scene", &self.inner.scene)
            .field("out_dir", &self.inner.out_dir)
            .field("clients", &self.clients())
            .finish()
    }
}

struct Inner {
    /// The scene's file name, for the page's title.
    scene: String,
    /// Where the watcher writes frames (finished frames are served from here).
    out_dir: PathBuf,
    state: Mutex<State>,
    clients: Mutex<Vec<(u64, SyncSender<Arc<str>>)>>,
    next_client: AtomicU64,
    /// Tiles done in the running pass.
    tiles_done: AtomicU64,
    /// Milliseconds after `epoch` of the last `progress` event.
    progress_sent: AtomicU64,
    epoch: Instant,
}

/// A pass's image by render, frame and pass number.
type PassKey = (u32, u32, u32);

/// What a page that connects now is told.
#[derive(Default)]
struct State {
    generation: u32,
    /// The `started` event of the current render.
    started: Option<Value>,
    /// Frames of the current render that are final.
    finished: BTreeSet<u32>,
    /// The frame range of the current render.
    frames: std::ops::Range<u32>,
    /// The running pass: generation, frame, pass number, tiles.
    pass: Option<(u32, u32, usize, u64)>,
    /// The latest passes' images by (generation, frame, pass), oldest first.
    images: std::collections::VecDeque<(PassKey, Arc<Vec<u8>>)>,
    /// The latest `pass` event.
    last_pass: Option<Value>,
    /// The error of the last save, until a save loads.
    error: Option<String>,
    /// The `finished` event of the current render, once it is done.
    done: Option<Value>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// One server-sent event.
fn sse(name: &str, data: &Value) -> Arc<str> {
    format!("event: {name}\ndata: {data}\n\n").into()
}

fn ms(d: Duration) -> f64 {
    (d.as_secs_f64() * 1e6).round() / 1e3
}

impl Live {
    /// A hub for the scene at `scene`, whose frames are written to `out_dir`.
    pub fn new(scene: &Path, out_dir: &Path) -> Live {
        Live {
            inner: Arc::new(Inner {
                scene: scene
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                out_dir: out_dir.to_path_buf(),
                state: Mutex::new(State::default()),
                clients: Mutex::new(Vec::new()),
                next_client: AtomicU64::new(0),
                tiles_done: AtomicU64::new(0),
                progress_sent: AtomicU64::new(0),
                epoch: Instant::now(),
            }),
        }
    }

    /// Queues `event` for every page; drops pages that stopped reading or went away.
    fn broadcast(&self, event: Arc<str>) {
        lock(&self.inner.clients).retain(|(_, c)| match c.try_send(event.clone()) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => false,
        });
    }

    /// Pages connected now.
    pub fn clients(&self) -> usize {
        lock(&self.inner.clients).len()
    }

    /// A new page: its id and its queue of events, starting with `hello` (the state
    /// now); `None` if [`MAX_CLIENTS`] are connected. The page's stream calls
    /// [`Live::unsubscribe`] when it ends.
    pub fn subscribe(&self) -> Option<(u64, Receiver<Arc<str>>)> {
        let (tx, rx) = sync_channel(CLIENT_QUEUE);
        // The state is read and the page added under the state lock, so no event falls
        // between its `hello` and its queue.
        let state = lock(&self.inner.state);
        let mut clients = lock(&self.inner.clients);
        if clients.len() >= MAX_CLIENTS {
            return None;
        }
        let hello = json!({
            "scene": self.inner.scene,
            "generation": state.generation,
            "started": state.started,
            "finished": state.finished,
            "pass": state.last_pass,
            "refining": state.pass.map(|p| p.1),
            "error": state.error,
            "done": state.done,
        });
        tx.try_send(sse("hello", &hello)).ok()?;
        let id = self.inner.next_client.fetch_add(1, Ordering::Relaxed);
        clients.push((id, tx));
        Some((id, rx))
    }

    /// A page's stream ended: its place is free.
    pub fn unsubscribe(&self, id: u64) {
        lock(&self.inner.clients).retain(|(i, _)| *i != id);
    }

    /// A render of a new scene began (on the render thread, before its first pass).
    /// `clear_error`: its scene is the newest loaded, so the error of an earlier save is
    /// gone (not so for a scene that waited for the render before it while a newer save
    /// failed).
    pub fn begin(&self, generation: u32, settings: &RenderSettings, clear_error: bool) {
        let started = json!({
            "generation": generation,
            "clears_error": clear_error,
            "width": settings.width,
            "height": settings.height,
            "spp": settings.spp,
            "frames": [settings.frames.start, settings.frames.end],
            "fps": settings.fps,
        });
        let mut state = lock(&self.inner.state);
        state.generation = generation;
        state.started = Some(started.clone());
        state.finished.clear();
        state.frames = settings.frames.clone();
        state.pass = None;
        if clear_error {
            state.error = None;
        }
        state.done = None;
        self.broadcast(sse("started", &started));
    }

    /// A pass of `frame` begins: `tiles` tiles to go.
    pub fn pass_start(&self, generation: u32, frame: u32, pass: usize, tiles: u64) {
        let mut state = lock(&self.inner.state);
        if generation != state.generation {
            return;
        }
        state.pass = Some((generation, frame, pass, tiles));
        self.inner.tiles_done.store(0, Ordering::Relaxed);
        self.broadcast(sse(
            "progress",
            &json!({"generation": generation, "frame": frame, "pass": pass, "done": 0, "tiles": tiles}),
        ));
    }

    /// A tile of the running pass is done (from render workers: one atomic add, and at
    /// most every [`PROGRESS_EVERY`] one event).
    pub fn tile_done(&self) {
        let done = self.inner.tiles_done.fetch_add(1, Ordering::Relaxed) + 1;
        let now = self.inner.epoch.elapsed().as_millis() as u64;
        let last = self.inner.progress_sent.load(Ordering::Relaxed);
        if now < last + PROGRESS_EVERY.as_millis() as u64
            || self
                .inner
                .progress_sent
                .compare_exchange(last, now, Ordering::Relaxed, Ordering::Relaxed)
                .is_err()
        {
            return;
        }
        let state = lock(&self.inner.state);
        if let Some((generation, frame, pass, tiles)) = state.pass {
            self.broadcast(sse(
                "progress",
                &json!({"generation": generation, "frame": frame, "pass": pass, "done": done.min(tiles), "tiles": tiles}),
            ));
        }
    }

    /// A pass's image (PNG bytes) is ready; `pass` 0 is the quick preview, the frame's
    /// passes count from 1.
    pub fn pass_done(&self, generation: u32, pass: &LivePass, png: Vec<u8>) {
        let mut state = lock(&self.inner.state);
        if generation != state.generation {
            return;
        }
        let r = &pass.report;
        let event = json!({
            "generation": generation,
            "frame": r.frame,
            "pass": pass.number,
            "passes": pass.of,
            "final": pass.is_final,
            "spp": r.spp,
            "width": r.width,
            "height": r.height,
            "render_ms": ms(r.render),
            "since_save_ms": ms(pass.since_save),
            "mrays_per_s": (r.mrays_per_s() * 100.0).round() / 100.0,
            "image": format!("/pass/{generation}/{}/{}.png", r.frame, pass.number),
        });
        let key = (generation, r.frame, pass.number as u32);
        if state.images.len() == PASS_IMAGES {
            state.images.pop_front();
        }
        state.images.push_back((key, Arc::new(png)));
        state.last_pass = Some(event.clone());
        self.broadcast(sse("pass", &event));
    }

    /// `frame` of the current render is final and on disk.
    pub fn frame_done(&self, generation: u32, frame: u32) {
        let mut state = lock(&self.inner.state);
        if generation != state.generation {
            return;
        }
        state.finished.insert(frame);
        self.broadcast(sse(
            "frame",
            &json!({"generation": generation, "frame": frame, "image": format!("/frames/{frame}.png?g={generation}")}),
        ));
    }

    /// What the watcher reports: failed saves, finished and cancelled renders.
    pub fn event(&self, e: &WatchEvent) {
        match e {
            WatchEvent::Failed { message } => {
                lock(&self.inner.state).error = Some(message.clone());
                self.broadcast(sse("failed", &json!({ "message": message })));
            }
            WatchEvent::Finished {
                generation,
                frames,
                latency,
            } => {
                let done = json!({"generation": generation, "frames": frames, "since_save_ms": ms(*latency)});
                let mut state = lock(&self.inner.state);
                if *generation == state.generation {
                    state.pass = None;
                    state.done = Some(done.clone());
                }
                self.broadcast(sse("finished", &done));
            }
            WatchEvent::Cancelled { generation } => {
                self.broadcast(sse("cancelled", &json!({ "generation": generation })))
            }
            // (The page shows a wait where it shows errors: there is nothing to see yet.)
            WatchEvent::Waiting { .. } => {
                let message = e.line();
                lock(&self.inner.state).error = Some(message.clone());
                self.broadcast(sse("failed", &json!({ "message": message })));
            }
            WatchEvent::Started { .. } | WatchEvent::Preview { .. } | WatchEvent::Unchanged => {}
        }
    }

    /// The PNG of pass `pass` of `frame` of render `generation`, if it is among the
    /// latest [`PASS_IMAGES`].
    pub fn pass_image(&self, generation: u32, frame: u32, pass: u32) -> Option<Arc<Vec<u8>>> {
        lock(&self.inner.state)
            .images
            .iter()
            .find(|(k, _)| *k == (generation, frame, pass))
            .map(|(_, png)| png.clone())
    }

    /// The file of `frame` in the output folder, if it is a frame of the current render
    /// (final, or from an earlier render of the scene while this one gets to it).
    pub fn frame_file(&self, frame: u32) -> Option<PathBuf> {
        let state = lock(&self.inner.state);
        state
            .frames
            .contains(&frame)
            .then(|| frame_path(&self.inner.out_dir, frame))
    }
}

/// A pass as the page numbers it.
pub struct LivePass {
    /// The pipeline's report of it.
    pub report: PassReport,
    /// 0 for the quick preview, then 1, 2, … for the frame's passes.
    pub number: usize,
    /// The frame's passes (the preview not counted).
    pub of: usize,
    /// Whether its image is the frame's final one.
    pub is_final: bool,
    /// From the save being noticed to this image.
    pub since_save: Duration,
}

/// Where a [`LiveSink`] writes its frames.
#[derive(Clone, Debug)]
pub enum Target {
    /// The quick preview: every frame to this file.
    Preview(PathBuf),
    /// Frames as `frame_NNNN.png` in this folder.
    Folder(PathBuf),
}

/// The watcher's sink when serving: frames are written as [`crate::pipeline::PngFolder`]
/// writes them (the same bytes), and every pass's image goes to the [`Live`] hub.
pub struct LiveSink {
    live: Live,
    generation: u32,
    noticed: Instant,
    target: Target,
    /// The report of the frame's last pass, until the frame arrives.
    last: Option<PassReport>,
    /// The view transform of the frames' PNGs.
    view: crate::film::View,
}

impl LiveSink {
    /// A sink for render `generation` of a save noticed at `noticed`.
    pub fn new(live: Live, generation: u32, noticed: Instant, target: Target) -> LiveSink {
        LiveSink {
            live,
            generation,
            noticed,
            target,
            last: None,
            view: crate::film::View::default(),
        }
    }

    fn is_preview(&self) -> bool {
        matches!(self.target, Target::Preview(_))
    }

    fn publish(&self, report: PassReport, png: Vec<u8>, is_final: bool) {
        let (number, of) = if self.is_preview() {
            (0, 0)
        } else {
            (report.index + 1, report.count)
        };
        let pass = LivePass {
            report,
            number,
            of,
            is_final,
            since_save: self.noticed.elapsed(),
        };
        self.live.pass_done(self.generation, &pass, png);
    }
}

impl Sink for LiveSink {
    fn start(&mut self, settings: &crate::frame::RenderSettings) -> Result<()> {
        self.view = settings.view;
        if let Target::Folder(dir) = &self.target {
            remove_stale_temps(dir, std::time::SystemTime::now());
        }
        Ok(())
    }

    fn pass(&mut self, report: &PassReport, film: &Film) -> Result<()> {
        if report.is_last() {
            // Encoded once, with the frame.
            self.last = Some(report.clone());
            return Ok(());
        }
        let png = crate::encode::png8(Path::new("live.png"), film, &self.view)?;
        self.publish(report.clone(), png, false);
        Ok(())
    }

    fn frame(&mut self, frame: u32, film: Film) -> Result<Option<PathBuf>> {
        let path = match &self.target {
            Target::Preview(p) => p.clone(),
            Target::Folder(dir) => frame_path(dir, frame),
        };
        let png = crate::encode::png8(&path, &film, &self.view)?;
        write_atomic(&path, &png)?;
        if let Some(report) = self.last.take() {
            let is_final = !self.is_preview();
            self.publish(report, png, is_final);
        }
        if !self.is_preview() {
            self.live.frame_done(self.generation, frame);
        }
        Ok(Some(path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_page_that_stops_reading_is_dropped_without_waiting() {
        let live = Live::new(Path::new("scene.ron"), Path::new("out"));
        let (_, stalled) = live.subscribe().unwrap();
        let (_, reading) = live.subscribe().unwrap();
        let (_, gone) = live.subscribe().unwrap();
        drop(gone);
        assert_eq!(live.clients(), 3);
        let start = Instant::now();
        let mut got = 0;
        for frame in 0..10 * CLIENT_QUEUE as u32 {
            live.frame_done(0, frame);
            got += reading.try_iter().count();
        }
        assert!(start.elapsed() < Duration::from_secs(5));
        // The page that read everything got every event; the closed one went at the
        // first event, the stalled one when its queue was full: it keeps what was queued
        // (its `hello` included) and then sees the end of its stream.
        assert_eq!(got, 1 + 10 * CLIENT_QUEUE);
        assert_eq!(live.clients(), 1);
        assert_eq!(stalled.try_iter().count(), CLIENT_QUEUE);
        assert!(stalled.recv().is_err(), "dropped by the hub");
    }

    #[test]
    fn a_new_page_is_told_the_state_and_no_more_than_max_clients_are_kept() {
        let live = Live::new(Path::new("dir/scene.ron"), Path::new("out"));
        live.event(&WatchEvent::Failed {
            message: "scene.ron:3:9: expected `)`".into(),
        });
        let (_, rx) = live.subscribe().unwrap();
        let hello = rx.try_recv().unwrap();
        assert!(hello.starts_with("event: hello\ndata: {"), "{hello}");
        assert!(
            hello.contains(r#""error":"scene.ron:3:9: expected `)`""#),
            "{hello}"
        );
        assert!(hello.contains(r#""scene":"scene.ron""#), "{hello}");
        let more: Vec<_> = (1..MAX_CLIENTS)
            .map(|_| live.subscribe().unwrap())
            .collect();
        assert!(live.subscribe().is_none());
        drop(more);
        // A load clears the error for pages that connect afterwards.
        let settings = RenderSettings {
            width: 4,
            height: 2,
            spp: 1,
            max_depth: 1,
            min_weight: 0.0,
            fps: 24.0,
            frames: 3..5,
            seed: 0,
            background: crate::math::Vec3A::ZERO,
            ambient: crate::math::Vec3A::ZERO,
            alpha: false,
            view: Default::default(),
            filter: crate::sampling::filter::PixelFilter::Box,
            filter_textures: true,
            clamp_indirect: f32::INFINITY,
        };
        // A render of a scene older than the failed save keeps the error; one of a newer
        // load clears it.
        live.begin(1, &settings, false);
        let hello = live.subscribe().unwrap().1.try_recv().unwrap();
        assert!(hello.contains(r#""error":"scene.ron:3:9"#), "{hello}");
        live.begin(2, &settings, true);
        let hello = live.subscribe().unwrap().1.try_recv().unwrap();
        assert!(hello.contains(r#""error":null"#), "{hello}");
        assert!(live.frame_file(settings.frames.start).is_some());
        assert!(live.frame_file(settings.frames.end).is_none());
    }
}
